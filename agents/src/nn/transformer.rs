use candle_core::{Result, Tensor};
use candle_nn::{Linear, Module, VarBuilder, linear};

use super::{KeyValueCache, LayerNorm, MultiHeadAttention};

/// The Transformer's two-layer perceptron with a GELU between (`f_Mlp`).
#[derive(Clone, Debug)]
pub struct Mlp {
    input: Linear,
    output: Linear,
}

impl Mlp {
    /// `width → hidden → width`.
    pub fn new(width: usize, hidden: usize, vb: VarBuilder) -> Result<Self> {
        Ok(Self {
            input: linear(width, hidden, vb.pp("input"))?,
            output: linear(hidden, width, vb.pp("output"))?,
        })
    }

    /// Applies the perceptron to the last dimension.
    pub fn forward(&self, x: &Tensor) -> Result<Tensor> {
        self.output.forward(&self.input.forward(x)?.gelu_erf()?)
    }
}

/// A pre-norm self-attention Transformer block (the paper's Eq. 2 with its omitted layer norms):
/// `x' = x + f_Mha(LN(x))`, `z = x' + f_Mlp(LN(x'))`.
#[derive(Clone, Debug)]
pub struct SelfAttentionBlock {
    attention_norm: LayerNorm,
    attention: MultiHeadAttention,
    mlp_norm: LayerNorm,
    mlp: Mlp,
}

impl SelfAttentionBlock {
    /// A block over `width`-value tokens with `heads` heads and an MLP of `mlp_hidden` units.
    pub fn new(width: usize, heads: usize, mlp_hidden: usize, vb: VarBuilder) -> Result<Self> {
        Ok(Self {
            attention_norm: LayerNorm::new(width, vb.pp("attention_norm"))?,
            attention: MultiHeadAttention::new(width, heads, vb.pp("attention"))?,
            mlp_norm: LayerNorm::new(width, vb.pp("mlp_norm"))?,
            mlp: Mlp::new(width, mlp_hidden, vb.pp("mlp"))?,
        })
    }

    /// Tokens `[batch, n, width]`, optionally masked (`[n, n]`, additive).
    pub fn forward(&self, x: &Tensor, mask: Option<&Tensor>) -> Result<Tensor> {
        let normalised = self.attention_norm.forward(x)?;
        let x = (x + self.attention.forward(&normalised, &normalised, mask)?)?;
        &x + self.mlp.forward(&self.mlp_norm.forward(&x)?)?
    }

    /// [`Self::forward`] without a mask, for inference: fused layer norms and per-row attention.
    pub fn forward_inference(&self, x: &Tensor) -> Result<Tensor> {
        let normalised = self.attention_norm.forward_inference(x)?;
        let x = (x + self.attention.forward_within_rows(&normalised)?)?;
        &x + self.mlp.forward(&self.mlp_norm.forward_inference(&x)?)?
    }

    /// One new token per row (`[rows, width]`) attending causally over its row's earlier tokens
    /// and itself; its key and value are appended to the row's cache.
    pub fn forward_cached(&self, x: &Tensor, caches: &mut [&mut KeyValueCache]) -> Result<Tensor> {
        let normalised = self.attention_norm.forward_inference(x)?;
        self.attention.extend_caches(&normalised, caches)?;
        let attended = self
            .attention
            .forward_cached(&normalised.unsqueeze(1)?, caches)?
            .squeeze(1)?;
        let x = (x + attended)?;
        &x + self.mlp.forward(&self.mlp_norm.forward_inference(&x)?)?
    }
}

/// A pre-norm Transformer decoder layer: self-attention among the queries, cross-attention from
/// the queries to a memory sequence, and an MLP, each with a residual connection.
#[derive(Clone, Debug)]
pub struct DecoderLayer {
    self_attention_norm: LayerNorm,
    self_attention: MultiHeadAttention,
    cross_attention_norm: LayerNorm,
    cross_attention: MultiHeadAttention,
    mlp_norm: LayerNorm,
    mlp: Mlp,
}

impl DecoderLayer {
    /// A layer over `width`-value tokens with `heads` heads and an MLP of `mlp_hidden` units.
    pub fn new(width: usize, heads: usize, mlp_hidden: usize, vb: VarBuilder) -> Result<Self> {
        Ok(Self {
            self_attention_norm: LayerNorm::new(width, vb.pp("self_attention_norm"))?,
            self_attention: MultiHeadAttention::new(width, heads, vb.pp("self_attention"))?,
            cross_attention_norm: LayerNorm::new(width, vb.pp("cross_attention_norm"))?,
            cross_attention: MultiHeadAttention::new(width, heads, vb.pp("cross_attention"))?,
            mlp_norm: LayerNorm::new(width, vb.pp("mlp_norm"))?,
            mlp: Mlp::new(width, mlp_hidden, vb.pp("mlp"))?,
        })
    }

    /// Queries `[batch, steps, n, width]` over memory `[batch, steps, width]`: the queries of
    /// step `t` see each other and memory steps `0..=t` (`causal` is
    /// [`super::causal_mask`]`(steps, n)`).
    pub fn forward(&self, queries: &Tensor, memory: &Tensor, causal: &Tensor) -> Result<Tensor> {
        let (batch, steps, count, width) = queries.dims4()?;
        let per_step = queries.reshape((batch * steps, count, width))?;
        let normalised = self.self_attention_norm.forward(&per_step)?;
        let per_step = (&per_step
            + self
                .self_attention
                .forward(&normalised, &normalised, None)?)?;
        let flat = per_step.reshape((batch, steps * count, width))?;
        let normalised = self.cross_attention_norm.forward(&flat)?;
        let flat = (&flat
            + self
                .cross_attention
                .forward(&normalised, memory, Some(causal))?)?;
        let flat = (&flat + self.mlp.forward(&self.mlp_norm.forward(&flat)?)?)?;
        flat.reshape((batch, steps, count, width))
    }

    /// One step: queries `[rows, n, width]`; `memory` `[rows, width]` is each row's newest
    /// memory token, appended to the row's cache before the queries attend over it.
    /// Appends one memory token per row (`[rows, width]`) to the rows' caches, as
    /// [`Self::forward_cached`] does before attending.
    pub fn extend_memory(&self, memory: &Tensor, caches: &mut [&mut KeyValueCache]) -> Result<()> {
        self.cross_attention.extend_caches(memory, caches)
    }

    pub fn forward_cached(
        &self,
        queries: &Tensor,
        memory: &Tensor,
        caches: &mut [&mut KeyValueCache],
    ) -> Result<Tensor> {
        let normalised = self.self_attention_norm.forward_inference(queries)?;
        let queries = (queries + self.self_attention.forward_within_rows(&normalised)?)?;
        self.extend_memory(memory, caches)?;
        let normalised = self.cross_attention_norm.forward_inference(&queries)?;
        let queries = (&queries + self.cross_attention.forward_cached(&normalised, caches)?)?;
        &queries
            + self
                .mlp
                .forward(&self.mlp_norm.forward_inference(&queries)?)?
    }
}
