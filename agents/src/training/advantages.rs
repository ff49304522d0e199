//! Generalized advantage estimation (Schulman et al., 2016) over one slot's steps in time order.

use crate::{AgentError, AgentResult};

/// How a rollout step ended, which decides the value that follows it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum StepEnd {
    /// The episode goes on: the next step's value is the next entry's value, or the rollout's
    /// `next_value` after the last entry.
    Continues,
    /// The episode truly ended (the agent stopped): nothing follows, so nothing is bootstrapped.
    Terminal,
    /// The step limit cut the episode short: the return is bootstrapped from the value of the
    /// state the agent was in, `bootstrap_value`.
    Truncated {
        /// The critic's value of the state where the episode was cut.
        bootstrap_value: f32,
    },
}

/// The generalized advantages `A_t = Σ_k (γλ)^k δ_{t+k}` of one slot's steps in time order,
/// where `δ_t = r_t + γ V_next − V_t` is the one-step temporal-difference error, and the returns
/// `A_t + V_t` the critic is trained towards. Returns `(advantages, returns)`.
///
/// `V_next` is given by `ends[t]` (see [`StepEnd`]). The sum stops at the end of an episode:
/// after a [`StepEnd::Terminal`] or [`StepEnd::Truncated`] step the next entry starts a new
/// episode, and after the last entry the rollout ends. `rewards`, `values` and `ends` must have
/// the same length, and `gamma` and `lambda` must lie in `0..=1`.
pub fn generalized_advantages(
    rewards: &[f32],
    values: &[f32],
    ends: &[StepEnd],
    next_value: f32,
    gamma: f32,
    lambda: f32,
) -> AgentResult<(Vec<f32>, Vec<f32>)> {
    if values.len() != rewards.len() || ends.len() != rewards.len() {
        return Err(AgentError::Training(format!(
            "generalized advantages need as many values and step ends as rewards, found {} \
             rewards, {} values and {} step ends",
            rewards.len(),
            values.len(),
            ends.len()
        )));
    }
    for (name, factor) in [("gamma", gamma), ("lambda", lambda)] {
        if !(0.0..=1.0).contains(&factor) {
            return Err(AgentError::Training(format!(
                "generalized advantages need {name} from 0 to 1, found {factor}"
            )));
        }
    }
    let mut advantages = vec![0.0; rewards.len()];
    let mut following_advantage = 0.0;
    let mut following_value = next_value;
    for step in (0..rewards.len()).rev() {
        let (bootstrap, carried_advantage) = match ends[step] {
            StepEnd::Continues => (following_value, following_advantage),
            StepEnd::Terminal => (0.0, 0.0),
            StepEnd::Truncated { bootstrap_value } => (bootstrap_value, 0.0),
        };
        let temporal_difference = rewards[step] + gamma * bootstrap - values[step];
        following_advantage = temporal_difference + gamma * lambda * carried_advantage;
        following_value = values[step];
        advantages[step] = following_advantage;
    }
    let returns = advantages
        .iter()
        .zip(values)
        .map(|(advantage, value)| advantage + value)
        .collect();
    Ok((advantages, returns))
}

#[cfg(test)]
mod tests {
    use super::*;

    const REWARDS: [f32; 6] = [1.0, 0.0, 2.0, -1.0, 0.5, 1.0];
    const VALUES: [f32; 6] = [0.5, 1.0, 1.5, 0.2, 0.4, 0.8];
    const ENDS: [StepEnd; 6] = [
        StepEnd::Continues,
        StepEnd::Terminal,
        StepEnd::Continues,
        StepEnd::Truncated {
            bootstrap_value: 2.0,
        },
        StepEnd::Continues,
        StepEnd::Continues,
    ];
    const NEXT_VALUE: f32 = 1.0;

    fn assert_close(actual: &[f32], expected: &[f64]) {
        assert_eq!(actual.len(), expected.len());
        for (index, (actual, expected)) in actual.iter().zip(expected).enumerate() {
            assert!(
                (f64::from(*actual) - expected).abs() < 1e-5,
                "entry {index}: {actual} instead of {expected}"
            );
        }
    }

    #[test]
    fn a_rollout_with_an_end_a_truncation_and_a_cut_matches_hand_computed_advantages() {
        // With γ = 0.99 and γλ = 0.99 · 0.95 = 0.9405, backwards from the rollout's end:
        // step 5 continues into next_value 1.0: δ5 = 1 + 0.99 · 1.0 − 0.8 = 1.19, A5 = 1.19.
        // step 4 continues into V5 = 0.8: δ4 = 0.5 + 0.792 − 0.4 = 0.892,
        //   A4 = 0.892 + 0.9405 · 1.19 = 2.011195.
        // step 3 is truncated, bootstrapped from 2.0: δ3 = −1 + 1.98 − 0.2 = 0.78, A3 = 0.78.
        // step 2 continues into V3 = 0.2: δ2 = 2 + 0.198 − 1.5 = 0.698,
        //   A2 = 0.698 + 0.9405 · 0.78 = 1.43159.
        // step 1 is terminal: δ1 = 0 − 1.0 = −1, A1 = −1.
        // step 0 continues into V1 = 1.0: δ0 = 1 + 0.99 − 0.5 = 1.49,
        //   A0 = 1.49 + 0.9405 · (−1) = 0.5495.
        let (advantages, returns) =
            generalized_advantages(&REWARDS, &VALUES, &ENDS, NEXT_VALUE, 0.99, 0.95).unwrap();
        assert_close(&advantages, &[0.5495, -1.0, 1.43159, 0.78, 2.011195, 1.19]);
        // The returns are A + V: the terminal step's return is its reward, the truncated one's
        // is −1 + 0.99 · 2.0.
        assert_close(&returns, &[1.0495, 0.0, 2.93159, 0.98, 2.411195, 1.99]);
    }

    /// The value after `step`'s episode ends, and the index of its last step.
    fn episode_end(step: usize) -> (f64, usize) {
        (step..ENDS.len())
            .find_map(|last| match ENDS[last] {
                StepEnd::Continues => None,
                StepEnd::Terminal => Some((0.0, last)),
                StepEnd::Truncated { bootstrap_value } => Some((f64::from(bootstrap_value), last)),
            })
            .unwrap_or((f64::from(NEXT_VALUE), ENDS.len() - 1))
    }

    #[test]
    fn lambda_one_gives_discounted_returns_minus_values() {
        let gamma = 0.9_f64;
        let (advantages, returns) =
            generalized_advantages(&REWARDS, &VALUES, &ENDS, NEXT_VALUE, gamma as f32, 1.0)
                .unwrap();
        // G_t = Σ_{k=t}^{T} γ^{k−t} r_k + γ^{T+1−t} V_after, summed forwards to the episode's
        // last step T.
        let discounted: Vec<f64> = (0..REWARDS.len())
            .map(|step| {
                let (after, last) = episode_end(step);
                let rewards: f64 = (step..=last)
                    .map(|k| gamma.powi((k - step) as i32) * f64::from(REWARDS[k]))
                    .sum();
                rewards + gamma.powi((last + 1 - step) as i32) * after
            })
            .collect();
        assert_close(&returns, &discounted);
        let minus_values: Vec<f64> = discounted
            .iter()
            .zip(VALUES)
            .map(|(discounted, value)| discounted - f64::from(value))
            .collect();
        assert_close(&advantages, &minus_values);
    }

    #[test]
    fn lambda_zero_gives_one_step_temporal_differences() {
        let gamma = 0.9_f64;
        let (advantages, _) =
            generalized_advantages(&REWARDS, &VALUES, &ENDS, NEXT_VALUE, gamma as f32, 0.0)
                .unwrap();
        let next_values = [1.0, 0.0, 0.2, 2.0, 0.8, 1.0];
        let temporal_differences: Vec<f64> = (0..REWARDS.len())
            .map(|step| {
                f64::from(REWARDS[step]) + gamma * next_values[step] - f64::from(VALUES[step])
            })
            .collect();
        assert_close(&advantages, &temporal_differences);
    }

    #[test]
    fn mismatched_lengths_or_factors_outside_zero_to_one_are_refused() {
        let error =
            generalized_advantages(&REWARDS, &VALUES[..5], &ENDS, 0.0, 0.99, 0.95).unwrap_err();
        assert!(error.to_string().contains("5 values"), "{error}");
        let error =
            generalized_advantages(&REWARDS, &VALUES, &ENDS[..4], 0.0, 0.99, 0.95).unwrap_err();
        assert!(error.to_string().contains("4 step ends"), "{error}");
        let error = generalized_advantages(&REWARDS, &VALUES, &ENDS, 0.0, 1.5, 0.95).unwrap_err();
        assert!(error.to_string().contains("gamma"), "{error}");
        let error =
            generalized_advantages(&REWARDS, &VALUES, &ENDS, 0.0, 0.99, f32::NAN).unwrap_err();
        assert!(error.to_string().contains("lambda"), "{error}");
    }
}
