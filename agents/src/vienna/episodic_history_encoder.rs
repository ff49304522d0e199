use candle_core::{Result, Tensor};
use candle_nn::VarBuilder;

use super::vienna_config::ViennaConfig;
use crate::nn::{KeyValueCache, LayerNorm, SelfAttentionBlock, causal_mask};

/// The episodic history encoder `f_Ehe` (Eq. 6): causal self-attention blocks over the
/// navigation tokens `e_{1:t} + μ_{1:t}`, giving the history `ẽ_{1:t}`; a final layer norm
/// closes the pre-norm stack.
#[derive(Clone, Debug)]
pub struct EpisodicHistoryEncoder {
    blocks: Vec<SelfAttentionBlock>,
    output_norm: LayerNorm,
}

impl EpisodicHistoryEncoder {
    /// `history_blocks` blocks (4 in the paper).
    pub fn new(config: &ViennaConfig, vb: VarBuilder) -> Result<Self> {
        let d = config.perception.hidden_size;
        let blocks = (0..config.history_blocks)
            .map(|block| {
                SelfAttentionBlock::new(
                    d,
                    config.attention_heads,
                    config.mlp_hidden_size,
                    vb.pp("blocks").pp(block),
                )
            })
            .collect::<Result<_>>()?;
        Ok(Self {
            blocks,
            output_norm: LayerNorm::new(d, vb.pp("output_norm"))?,
        })
    }

    /// Blocks, i.e. key/value caches per slot.
    pub fn depth(&self) -> usize {
        self.blocks.len()
    }

    /// Whole episodes: tokens `[episodes, steps, d]` → `[episodes, steps, d]`, step `t` seeing
    /// steps `0..=t`.
    pub fn forward(&self, tokens: &Tensor) -> Result<Tensor> {
        let steps = tokens.dim(1)?;
        let mask = causal_mask(steps, 1, tokens.device())?;
        let encoded = self
            .blocks
            .iter()
            .try_fold(tokens.clone(), |x, block| block.forward(&x, Some(&mask)))?;
        self.output_norm.forward(&encoded)
    }

    /// One step: each row's newest token `[rows, d]` → `[rows, d]`; `caches[row]` holds one
    /// cache per block for that row's episode and grows by one token.
    pub fn forward_cached(
        &self,
        tokens: &Tensor,
        caches: &mut [&mut [KeyValueCache]],
    ) -> Result<Tensor> {
        let mut x = tokens.clone();
        for (index, block) in self.blocks.iter().enumerate() {
            let mut layer: Vec<&mut KeyValueCache> =
                caches.iter_mut().map(|row| &mut row[index]).collect();
            x = block.forward_cached(&x, &mut layer)?;
        }
        self.output_norm.forward_inference(&x)
    }
}
