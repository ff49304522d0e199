//! PPO's clipped loss (Schulman et al., 2017) on flattened rollout rows, with the terms and
//! statistics habitat-baselines reports.

use candle_core::{D, DType, Tensor};
use serde::{Deserialize, Serialize};
use vxn_components::{ConfigChecks, ConfigError};

use crate::{AgentError, AgentResult};

/// The PPO loss settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PpoLossConfig {
    /// How far the probability ratio (and, with `clip_value_loss`, the value) may move from the
    /// rollout's before the objective stops rewarding it.
    pub clip: f64,
    /// The weight of the value loss in the total.
    pub value_coefficient: f64,
    /// The weight of the entropy bonus subtracted from the total.
    pub entropy_coefficient: f64,
    /// Whether the value loss is the larger of the plain and the clipped squared errors.
    pub clip_value_loss: bool,
}

impl Default for PpoLossConfig {
    /// habitat-baselines' PPO settings: clip 0.2, value coefficient 0.5, entropy coefficient
    /// 0.01, clipped value loss.
    fn default() -> Self {
        Self {
            clip: 0.2,
            value_coefficient: 0.5,
            entropy_coefficient: 0.01,
            clip_value_loss: true,
        }
    }
}

impl PpoLossConfig {
    /// Checks that the clip lies strictly between 0 and 1 and the coefficients are finite and
    /// not negative.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let mut checks = ConfigChecks::default();
        checks.require(
            "clip",
            self.clip > 0.0 && self.clip < 1.0,
            "a number above 0 and below 1",
        );
        for (key, coefficient) in [
            ("value_coefficient", self.value_coefficient),
            ("entropy_coefficient", self.entropy_coefficient),
        ] {
            checks.require(
                key,
                coefficient.is_finite() && coefficient >= 0.0,
                "a finite number, 0 or more",
            );
        }
        checks.finish()
    }
}

/// Rollout rows flattened to one dimension of `n` rows, as PPO's loss reads them. Every tensor
/// but `actions` is f32.
#[derive(Clone, Copy, Debug)]
pub struct PpoRows<'a> {
    /// The current policy's action logits, `[n, actions]`.
    pub logits: &'a Tensor,
    /// The current critic's values, `[n]`.
    pub values: &'a Tensor,
    /// The actions taken in the rollout, `[n]` u32.
    pub actions: &'a Tensor,
    /// The log-probabilities of those actions under the rollout's policy, `[n]`.
    pub old_log_probs: &'a Tensor,
    /// The rollout critic's values, `[n]`.
    pub old_values: &'a Tensor,
    /// The advantages of the actions taken, `[n]` (normalised or not, as the caller chooses).
    pub advantages: &'a Tensor,
    /// The returns the critic is trained towards, `[n]`.
    pub returns: &'a Tensor,
}

/// The PPO loss of a batch of rows: the differentiable total and its terms as numbers.
#[derive(Clone, Debug)]
pub struct PpoLoss {
    /// `policy_loss + value_coefficient · value_loss − entropy_coefficient · entropy`, a scalar
    /// that gradients flow back from.
    pub total: Tensor,
    /// `−mean(min(ρ A, clamp(ρ, 1 − c, 1 + c) A))` with the probability ratio
    /// `ρ = exp(log π(a) − log π_old(a))`.
    pub policy_loss: f32,
    /// `0.5 · mean((V − R)²)`, or with value clipping
    /// `0.5 · mean(max((V − R)², (V_old + clamp(V − V_old, −c, c) − R)²))`.
    pub value_loss: f32,
    /// The mean over rows of the policy's categorical entropy.
    pub entropy: f32,
    /// `mean((ρ − 1) − log ρ)`, an estimate of the KL divergence from the rollout's policy to
    /// the current one that is never negative.
    pub approximate_kl: f32,
    /// The fraction of rows whose ratio moved more than the clip, `|ρ − 1| > c`.
    pub clip_fraction: f32,
}

/// `log π(a)` per row: the log-softmax of `logits` `[n, actions]` at `actions` `[n]` u32.
pub fn log_probabilities(logits: &Tensor, actions: &Tensor) -> AgentResult<Tensor> {
    let rows = logit_rows(logits)?;
    check_row_vector("actions", actions, rows, DType::U32)?;
    let log_softmax = candle_nn::ops::log_softmax(logits, D::Minus1)?;
    chosen(&log_softmax, actions)
}

/// The categorical entropy `−Σ_a π(a) log π(a)` per row of `logits` `[n, actions]`, `[n]`.
pub fn entropy(logits: &Tensor) -> AgentResult<Tensor> {
    logit_rows(logits)?;
    let log_softmax = candle_nn::ops::log_softmax(logits, D::Minus1)?;
    row_entropy(&log_softmax)
}

/// PPO's clipped loss over `rows` (see [`PpoLoss`] for each term), as habitat-baselines
/// computes it.
pub fn ppo_loss(rows: &PpoRows, config: &PpoLossConfig) -> AgentResult<PpoLoss> {
    config
        .validate()
        .map_err(|error| AgentError::Config(format!("PPO loss: {error}")))?;
    let count = logit_rows(rows.logits)?;
    check_row_vector("actions", rows.actions, count, DType::U32)?;
    for (name, tensor) in [
        ("values", rows.values),
        ("old_log_probs", rows.old_log_probs),
        ("old_values", rows.old_values),
        ("advantages", rows.advantages),
        ("returns", rows.returns),
    ] {
        check_row_vector(name, tensor, count, DType::F32)?;
    }
    let clip = config.clip;
    let log_softmax = candle_nn::ops::log_softmax(rows.logits, D::Minus1)?;
    let log_ratio = (chosen(&log_softmax, rows.actions)? - rows.old_log_probs)?;
    let ratio = log_ratio.exp()?;
    let unclipped_objective = (&ratio * rows.advantages)?;
    let clipped_objective = (ratio.clamp(1.0 - clip, 1.0 + clip)? * rows.advantages)?;
    let policy_loss = unclipped_objective
        .minimum(&clipped_objective)?
        .mean_all()?
        .neg()?;

    let mut squared_errors = (rows.values - rows.returns)?.sqr()?;
    if config.clip_value_loss {
        let clipped_values =
            (rows.old_values + (rows.values - rows.old_values)?.clamp(-clip, clip)?)?;
        let clipped_errors = (clipped_values - rows.returns)?.sqr()?;
        squared_errors = squared_errors.maximum(&clipped_errors)?;
    }
    let value_loss = (squared_errors.mean_all()? * 0.5)?;
    let entropy = row_entropy(&log_softmax)?.mean_all()?;
    let total = ((&policy_loss + (&value_loss * config.value_coefficient)?)?
        - (&entropy * config.entropy_coefficient)?)?;

    let log_ratio = log_ratio.detach();
    let ratio_change = ratio.detach().affine(1.0, -1.0)?;
    let approximate_kl = (&ratio_change - log_ratio)?.mean_all()?;
    let clip_fraction = ratio_change
        .abs()?
        .gt(clip)?
        .to_dtype(DType::F32)?
        .mean_all()?;
    let statistics = Tensor::stack(
        &[
            policy_loss,
            value_loss,
            entropy,
            approximate_kl,
            clip_fraction,
        ],
        0,
    )?
    .detach()
    .to_vec1::<f32>()?;
    Ok(PpoLoss {
        total,
        policy_loss: statistics[0],
        value_loss: statistics[1],
        entropy: statistics[2],
        approximate_kl: statistics[3],
        clip_fraction: statistics[4],
    })
}

/// The row count of f32 `logits` `[n, actions]` with at least one row and one action.
fn logit_rows(logits: &Tensor) -> AgentResult<usize> {
    match logits.dims() {
        [rows, actions] if *rows > 0 && *actions > 0 && logits.dtype() == DType::F32 => Ok(*rows),
        dims => Err(AgentError::Training(format!(
            "logits must be a non-empty f32 [rows, actions] tensor, found {:?} {dims:?}",
            logits.dtype()
        ))),
    }
}

/// Checks that `tensor` (called `name`) is a `[rows]` vector of `dtype`.
fn check_row_vector(name: &str, tensor: &Tensor, rows: usize, dtype: DType) -> AgentResult<()> {
    if tensor.dims() != [rows] || tensor.dtype() != dtype {
        return Err(AgentError::Training(format!(
            "{name} must be a {dtype:?} [{rows}] tensor to match the logits, found {:?} {:?}",
            tensor.dtype(),
            tensor.dims()
        )));
    }
    Ok(())
}

/// The entries of `log_softmax` `[n, actions]` at `actions` `[n]`, after checking that each
/// action is one of the columns.
fn chosen(log_softmax: &Tensor, actions: &Tensor) -> AgentResult<Tensor> {
    let columns = log_softmax.dim(1)?;
    let taken = actions.to_vec1::<u32>()?;
    if let Some((row, action)) = taken
        .iter()
        .enumerate()
        .find(|(_, action)| **action as usize >= columns)
    {
        return Err(AgentError::Training(format!(
            "action {action} in row {row} is not one of the {columns} actions"
        )));
    }
    Ok(log_softmax.gather(&actions.unsqueeze(1)?, 1)?.squeeze(1)?)
}

/// `−Σ_a π(a) log π(a)` per row, from the log-softmax of the logits.
fn row_entropy(log_softmax: &Tensor) -> AgentResult<Tensor> {
    Ok((log_softmax.exp()? * log_softmax)?.sum(D::Minus1)?.neg()?)
}

#[cfg(test)]
mod tests {
    use super::*;
    use candle_core::{Device, Var};

    const ACTIONS: usize = 13;
    const CHOSEN: [u32; 3] = [2, 12, 7];
    /// The probability ratios the rows are built to have: inside the clip, above it, below it.
    const RATIOS: [f64; 3] = [1.1, 1.5, 0.6];
    const ADVANTAGES: [f64; 3] = [0.5, 2.0, -1.0];
    const VALUES: [f64; 3] = [1.0, 0.5, -0.3];
    const OLD_VALUES: [f64; 3] = [0.9, 1.0, -0.2];
    const RETURNS: [f64; 3] = [2.0, 0.4, 0.0];

    /// Distinct, unevenly spread logits for each of the three rows.
    fn logits() -> Vec<[f64; ACTIONS]> {
        (0..3)
            .map(|row| {
                std::array::from_fn(|action| {
                    let (row, action) = (row as f64, action as f64);
                    0.3 * (row + 1.0) * (action * 0.7 + row).sin() + 0.05 * action
                })
            })
            .collect()
    }

    /// `log π(a)` for each action of one row of logits, in f64.
    fn log_softmax(logits: &[f64; ACTIONS]) -> [f64; ACTIONS] {
        let largest = logits.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let normaliser = largest
            + logits
                .iter()
                .map(|logit| (logit - largest).exp())
                .sum::<f64>()
                .ln();
        logits.map(|logit| logit - normaliser)
    }

    fn entropy_of(logits: &[f64; ACTIONS]) -> f64 {
        -log_softmax(logits)
            .iter()
            .map(|log_probability| log_probability.exp() * log_probability)
            .sum::<f64>()
    }

    /// The old log-probabilities that give the rows the ratios `RATIOS`.
    fn old_log_probs(logits: &[[f64; ACTIONS]]) -> Vec<f64> {
        logits
            .iter()
            .zip(CHOSEN)
            .zip(RATIOS)
            .map(|((row, action), ratio)| log_softmax(row)[action as usize] - ratio.ln())
            .collect()
    }

    fn vector(values: &[f64]) -> Tensor {
        let values: Vec<f32> = values.iter().map(|value| *value as f32).collect();
        Tensor::new(values, &Device::Cpu).unwrap()
    }

    fn matrix(rows: &[[f64; ACTIONS]]) -> Tensor {
        let flat: Vec<f64> = rows.iter().flatten().copied().collect();
        vector(&flat).reshape((rows.len(), ACTIONS)).unwrap()
    }

    /// The rows' tensors other than the logits.
    struct RowTensors {
        values: Tensor,
        actions: Tensor,
        old_log_probs: Tensor,
        old_values: Tensor,
        advantages: Tensor,
        returns: Tensor,
    }

    impl RowTensors {
        fn new(old_log_probs: Tensor) -> Self {
            Self {
                values: vector(&VALUES),
                actions: Tensor::new(&CHOSEN, &Device::Cpu).unwrap(),
                old_log_probs,
                old_values: vector(&OLD_VALUES),
                advantages: vector(&ADVANTAGES),
                returns: vector(&RETURNS),
            }
        }

        fn rows<'a>(&'a self, logits: &'a Tensor) -> PpoRows<'a> {
            PpoRows {
                logits,
                values: &self.values,
                actions: &self.actions,
                old_log_probs: &self.old_log_probs,
                old_values: &self.old_values,
                advantages: &self.advantages,
                returns: &self.returns,
            }
        }
    }

    fn assert_close(actual: f32, expected: f64, what: &str) {
        assert!(
            (f64::from(actual) - expected).abs() < 1e-5,
            "{what}: {actual} instead of {expected}"
        );
    }

    #[test]
    fn every_term_matches_its_closed_form_on_three_rows() {
        let logits = logits();
        let tensors = RowTensors::new(vector(&old_log_probs(&logits)));
        let logit_tensor = matrix(&logits);
        let rows = tensors.rows(&logit_tensor);
        // Row 0: ρ = 1.1 lies inside [0.8, 1.2], so both objectives are 1.1 · 0.5 = 0.55.
        // Row 1: ρ = 1.5 is clipped to 1.2; min(1.5 · 2, 1.2 · 2) = 2.4.
        // Row 2: ρ = 0.6 is clipped to 0.8; min(0.6 · −1, 0.8 · −1) = −0.8.
        let policy_loss = -(0.55 + 2.4 - 0.8) / 3.0;
        // (ρ − 1) − ln ρ per row: 0.1 − ln 1.1, 0.5 − ln 1.5, −0.4 − ln 0.6.
        let approximate_kl = RATIOS
            .iter()
            .map(|ratio| (ratio - 1.0) - ratio.ln())
            .sum::<f64>()
            / 3.0;
        // Two of the three ratios moved more than 0.2.
        let clip_fraction = 2.0 / 3.0;
        // Row 0: V − V_old = 0.1 is inside the clip, (1.0 − 2.0)² = 1 either way.
        // Row 1: V − V_old = −0.5 is clipped to −0.2, V_clipped = 0.8:
        //   max((0.5 − 0.4)², (0.8 − 0.4)²) = 0.16.
        // Row 2: V − V_old = −0.1 is inside the clip, (−0.3 − 0)² = 0.09 either way.
        let clipped_value_loss = 0.5 * (1.0 + 0.16 + 0.09) / 3.0;
        let plain_value_loss = 0.5 * (1.0 + 0.01 + 0.09) / 3.0;
        let entropy = logits.iter().map(entropy_of).sum::<f64>() / 3.0;

        let config = PpoLossConfig::default();
        let loss = ppo_loss(&rows, &config).unwrap();
        assert_close(loss.policy_loss, policy_loss, "policy loss");
        assert_close(loss.value_loss, clipped_value_loss, "value loss");
        assert_close(loss.entropy, entropy, "entropy");
        assert_close(loss.approximate_kl, approximate_kl, "approximate KL");
        assert_close(loss.clip_fraction, clip_fraction, "clip fraction");
        let total = policy_loss + 0.5 * clipped_value_loss - 0.01 * entropy;
        assert_close(loss.total.to_scalar::<f32>().unwrap(), total, "total");

        let plain = PpoLossConfig {
            clip_value_loss: false,
            ..config
        };
        let loss = ppo_loss(&rows, &plain).unwrap();
        assert_close(loss.value_loss, plain_value_loss, "plain value loss");
    }

    #[test]
    fn log_probabilities_and_entropy_match_their_closed_forms() {
        let logits = logits();
        let actions = Tensor::new(&CHOSEN, &Device::Cpu).unwrap();
        let log_probabilities = log_probabilities(&matrix(&logits), &actions)
            .unwrap()
            .to_vec1::<f32>()
            .unwrap();
        let entropies = entropy(&matrix(&logits)).unwrap().to_vec1::<f32>().unwrap();
        for (row, logits) in logits.iter().enumerate() {
            let expected = log_softmax(logits)[CHOSEN[row] as usize];
            assert_close(log_probabilities[row], expected, "log-probability");
            assert_close(entropies[row], entropy_of(logits), "entropy");
        }
        // Equal logits are the uniform distribution, whose entropy is ln 13.
        let uniform = entropy(&Tensor::zeros((1, ACTIONS), DType::F32, &Device::Cpu).unwrap())
            .unwrap()
            .to_vec1::<f32>()
            .unwrap();
        assert_close(uniform[0], (ACTIONS as f64).ln(), "uniform entropy");
    }

    #[test]
    fn the_gradient_of_the_total_matches_finite_differences() {
        let logits = logits();
        let tensors = RowTensors::new(vector(&old_log_probs(&logits)));
        let config = PpoLossConfig::default();
        let variable = Var::from_tensor(&matrix(&logits)).unwrap();
        let loss = ppo_loss(&tensors.rows(variable.as_tensor()), &config).unwrap();
        let gradient = loss
            .total
            .backward()
            .unwrap()
            .get(variable.as_tensor())
            .unwrap()
            .to_vec2::<f32>()
            .unwrap();
        // A central difference in f32 with a step of 0.01: far enough from f32 rounding and
        // small enough that no ratio crosses a clip boundary (the nearest is 0.1 away in ρ).
        let step = 0.01;
        let total_at = |row: usize, action: usize, offset: f64| {
            let mut shifted = logits.clone();
            shifted[row][action] += offset;
            let shifted = matrix(&shifted);
            let loss = ppo_loss(&tensors.rows(&shifted), &config).unwrap();
            f64::from(loss.total.to_scalar::<f32>().unwrap())
        };
        for (row, row_gradient) in gradient.iter().enumerate() {
            for (action, derivative) in row_gradient.iter().enumerate() {
                let difference =
                    (total_at(row, action, step) - total_at(row, action, -step)) / (2.0 * step);
                assert!(
                    (f64::from(*derivative) - difference).abs() < 1e-3,
                    "row {row} action {action}: gradient {derivative}, finite difference \
                     {difference}"
                );
            }
        }
        // The unclipped row's chosen action carries the policy gradient −A/3 · ρ (1 − π(a)),
        // which dwarfs the entropy term.
        let probability = log_softmax(&logits[0])[CHOSEN[0] as usize].exp();
        let policy_part = -ADVANTAGES[0] / 3.0 * RATIOS[0] * (1.0 - probability);
        assert!((f64::from(gradient[0][CHOSEN[0] as usize]) - policy_part).abs() < 5e-3);
    }

    #[test]
    fn an_unchanged_policy_has_ratio_one_no_divergence_and_no_clipping() {
        let logit_tensor = matrix(&logits());
        let actions = Tensor::new(&CHOSEN, &Device::Cpu).unwrap();
        let tensors = RowTensors::new(log_probabilities(&logit_tensor, &actions).unwrap());
        let loss = ppo_loss(&tensors.rows(&logit_tensor), &PpoLossConfig::default()).unwrap();
        let mean_advantage = ADVANTAGES.iter().sum::<f64>() / 3.0;
        assert_close(loss.policy_loss, -mean_advantage, "policy loss");
        assert_eq!(loss.approximate_kl, 0.0);
        assert_eq!(loss.clip_fraction, 0.0);
    }

    #[test]
    fn mismatched_rows_actions_out_of_range_and_bad_settings_are_refused() {
        let logit_tensor = matrix(&logits());
        let tensors = RowTensors::new(vector(&[0.0, 0.0]));
        let error = ppo_loss(&tensors.rows(&logit_tensor), &PpoLossConfig::default()).unwrap_err();
        assert!(
            error.to_string().contains("old_log_probs") && error.to_string().contains("[2]"),
            "{error}"
        );
        let out_of_range = Tensor::new(&[0u32, 13, 1], &Device::Cpu).unwrap();
        let error = log_probabilities(&logit_tensor, &out_of_range).unwrap_err();
        assert!(error.to_string().contains("action 13 in row 1"), "{error}");
        let floats = vector(&[0.0, 1.0, 2.0]);
        let error = log_probabilities(&logit_tensor, &floats).unwrap_err();
        assert!(
            error.to_string().contains("actions must be a U32"),
            "{error}"
        );
        let error = entropy(&vector(&[0.0, 1.0])).unwrap_err();
        assert!(error.to_string().contains("logits"), "{error}");
        let tensors = RowTensors::new(vector(&[0.0, 0.0, 0.0]));
        let config = PpoLossConfig {
            clip: 1.5,
            ..PpoLossConfig::default()
        };
        let error = ppo_loss(&tensors.rows(&logit_tensor), &config).unwrap_err();
        assert!(error.to_string().contains("clip"), "{error}");
    }
}
