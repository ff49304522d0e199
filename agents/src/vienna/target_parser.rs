use candle_core::{D, Result, Tensor};
use candle_nn::{Linear, Module, VarBuilder, linear, linear_no_bias};

use super::vienna_config::ViennaConfig;
use crate::AgentResult;
use crate::inputs::Targets;
use crate::nn::{LayerNorm, Mlp};
use crate::perception::{IntraModalEncoders, TargetEmbedding, TargetEmbeddingEncoder};

/// The target parser (§4.2): builds the augmented target embedding `G` once per episode and,
/// at every step, reads it as `N` target queries conditioned on the history,
/// `Q_t = f_Mha(avg(ẽ_{1:t}), G)` (Eq. 8) — an `N`-head attention whose heads each give one
/// query.
#[derive(Clone, Debug)]
pub struct TargetParser {
    /// Builds `G` and `g`; named after the paper's "target description".
    description: TargetEmbeddingEncoder,
    history_norm: LayerNorm,
    target_norm: LayerNorm,
    heads: Vec<QueryHead>,
    mlp_norm: LayerNorm,
    mlp: Mlp,
}

/// One head of the query attention: `W^q`, `W^k` (no bias: a key bias only shifts every score
/// equally) and `W^v`.
#[derive(Clone, Debug)]
struct QueryHead {
    query: Linear,
    key: Linear,
    value: Linear,
}

impl TargetParser {
    /// The parser of `config` with its `N = target_queries` heads.
    pub fn new(config: &ViennaConfig, vb: VarBuilder) -> Result<Self> {
        let d = config.perception.hidden_size;
        let heads = (0..config.target_queries)
            .map(|head| {
                let vb = vb.pp("heads").pp(head);
                Ok(QueryHead {
                    query: linear(d, d, vb.pp("query"))?,
                    key: linear_no_bias(d, d, vb.pp("key"))?,
                    value: linear(d, d, vb.pp("value"))?,
                })
            })
            .collect::<Result<_>>()?;
        Ok(Self {
            description: TargetEmbeddingEncoder::new(&config.perception, vb.pp("description"))?,
            history_norm: LayerNorm::new(d, vb.pp("history_norm"))?,
            target_norm: LayerNorm::new(d, vb.pp("target_norm"))?,
            heads,
            mlp_norm: LayerNorm::new(d, vb.pp("mlp_norm"))?,
            mlp: Mlp::new(d, config.mlp_hidden_size, vb.pp("mlp"))?,
        })
    }

    /// The encoder of `G`.
    pub fn description(&self) -> &TargetEmbeddingEncoder {
        &self.description
    }

    /// `G` and `g` of `targets`.
    pub fn embed_targets(
        &self,
        targets: &Targets,
        encoders: &IntraModalEncoders,
    ) -> AgentResult<TargetEmbedding> {
        self.description.forward(targets, encoders)
    }

    /// The layer-normalised `G` `[rows, M, d]` the queries attend over (the keys and values
    /// both derive from it).
    pub fn normalise_targets(&self, tokens: &Tensor) -> Result<Tensor> {
        self.target_norm.forward(tokens)
    }

    /// Whole episodes: history averages `[episodes, steps, d]` over normalised `G`
    /// `[episodes, M, d]` → `Q` `[episodes, steps, N, d]`.
    pub fn forward(&self, history_mean: &Tensor, normalised_targets: &Tensor) -> Result<Tensor> {
        let (episodes, steps, d) = history_mean.dims3()?;
        let rows = episodes * steps;
        let flat = history_mean.reshape((rows, d))?;
        let queries =
            self.key_space_queries(&flat)?
                .reshape((episodes, steps * self.heads.len(), d))?;
        let scores = (queries.matmul(&normalised_targets.t()?)? * (1.0 / (d as f64).sqrt()))?;
        let weights = candle_nn::ops::softmax(&scores, D::Minus1)?;
        let attended = weights
            .matmul(normalised_targets)?
            .reshape((rows, self.heads.len(), d))?;
        self.finish(&flat, &attended)?
            .reshape((episodes, steps, self.heads.len(), d))
    }

    /// Each head's query moved into target space, `(x W^q) W^kᵀ`-style: `[rows, N, d]`
    /// vectors whose dot products with normalised `G` tokens are the attention scores. Lets a
    /// slot keep only `G` (not `N` key and value copies of it) between steps.
    pub fn key_space_queries(&self, history_mean: &Tensor) -> Result<Tensor> {
        let normalised = self.history_norm.forward(history_mean)?;
        let queries = self
            .heads
            .iter()
            .map(|head| head.query.forward(&normalised)?.matmul(head.key.weight()))
            .collect::<Result<Vec<_>>>()?;
        Tensor::stack(&queries, 1)
    }

    /// From each head's attention-weighted average of normalised `G` (`[rows, N, d]`) to the
    /// queries `Q` `[rows, N, d]`: value projection, residual from the history average, MLP.
    pub fn finish(&self, history_mean: &Tensor, attended: &Tensor) -> Result<Tensor> {
        let values = self
            .heads
            .iter()
            .enumerate()
            .map(|(index, head)| {
                head.value
                    .forward(&attended.narrow(1, index, 1)?.squeeze(1)?)
            })
            .collect::<Result<Vec<_>>>()?;
        let queries = Tensor::stack(&values, 1)?.broadcast_add(&history_mean.unsqueeze(1)?)?;
        &queries + self.mlp.forward(&self.mlp_norm.forward(&queries)?)?
    }

    /// `N`, the number of queries.
    pub fn query_count(&self) -> usize {
        self.heads.len()
    }
}
