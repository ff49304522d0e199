use candle_core::{Result, Tensor};
use candle_nn::VarBuilder;

use super::vienna_config::ViennaConfig;
use crate::nn::SelfAttentionBlock;

/// Multisensory integration `f_Msi` (Eq. 4): self-attention blocks over `[ṽ, d̃, h̃]`, giving
/// the observation embedding `o_t ∈ R^{3×d}`.
#[derive(Clone, Debug)]
pub struct MultisensoryIntegration {
    blocks: Vec<SelfAttentionBlock>,
}

impl MultisensoryIntegration {
    /// `integration_blocks` blocks (2 in the paper).
    pub fn new(config: &ViennaConfig, vb: VarBuilder) -> Result<Self> {
        let blocks = (0..config.integration_blocks)
            .map(|block| {
                SelfAttentionBlock::new(
                    config.perception.hidden_size,
                    config.attention_heads,
                    config.mlp_hidden_size,
                    vb.pp("blocks").pp(block),
                )
            })
            .collect::<Result<_>>()?;
        Ok(Self { blocks })
    }

    /// [`Self::forward`] for inference (no gradients), as the step path runs it.
    pub fn forward_inference(&self, attended: &Tensor) -> Result<Tensor> {
        self.blocks
            .iter()
            .try_fold(attended.clone(), |x, block| block.forward_inference(&x))
    }

    /// `[rows, m, d]` → `[rows, m, d]`.
    pub fn forward(&self, attended: &Tensor) -> Result<Tensor> {
        self.blocks
            .iter()
            .try_fold(attended.clone(), |x, block| block.forward(&x, None))
    }
}
