//! The heads VIENNA and the Seq2Seq baseline both end in: action logits over the sub-views
//! and a state value, returned together as a [`PolicyOutput`].

use candle_core::{DType, Result, Tensor};
use candle_nn::{Linear, Module, VarBuilder, linear, linear_no_bias};

use crate::perception::SensorFeatures;

/// A policy's outputs: action logits (STOP last), state values, and the history entries the
/// network's memory of the episode is built from.
#[derive(Clone, Debug)]
pub struct PolicyOutput {
    /// `[rows, 13]` for a step, `[episodes, steps, 13]` for episodes.
    pub logits: Tensor,
    /// `[rows]` or `[episodes, steps]`.
    pub values: Tensor,
    /// `[rows, width]` or `[episodes, steps, width]`: what each step adds to the episode's
    /// history (VIENNA's navigation tokens, Seq2Seq's LSTM inputs). Given back as a segment's
    /// earlier entries ([`crate::inputs::SegmentInputs`]), they let a forward pass continue an
    /// episode without its earlier observations.
    pub history_entries: Tensor,
}

impl PolicyOutput {
    /// How many of the logits and of the values are NaN or infinite.
    pub fn non_finite_counts(&self) -> Result<NonFiniteOutputs> {
        let count = |tensor: &Tensor| -> Result<u64> {
            let values = tensor
                .flatten_all()?
                .to_dtype(DType::F32)?
                .to_vec1::<f32>()?;
            Ok(values.iter().filter(|value| !value.is_finite()).count() as u64)
        };
        Ok(NonFiniteOutputs {
            logits: count(&self.logits)?,
            values: count(&self.values)?,
        })
    }
}

/// Counts of NaN or infinite policy outputs, by output.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct NonFiniteOutputs {
    pub logits: u64,
    pub values: u64,
}

impl NonFiniteOutputs {
    /// Adds `other`'s counts to these.
    pub fn add(&mut self, other: NonFiniteOutputs) {
        self.logits += other.logits;
        self.values += other.values;
    }
}

/// The action head (Eq. 10): `p_i = softmax_i(avg(C_t) W^p b_i)` over the 12 sub-view
/// embeddings `b_i = [v_i, d_i, h_i]` and the STOP embedding `b_13 = 0`. Returns logits; the
/// STOP logit is therefore exactly 0 and the moves are scored relative to it. The scores are
/// divided by `√width(b_i)`, as attention scores are, so that an untrained policy starts near
/// uniform (a temperature `W^p` can learn away).
#[derive(Clone, Debug)]
pub struct ActionHead {
    projection: Linear,
}

impl ActionHead {
    /// `W^p` from `d` to the `modalities × d` width of `b_i`.
    pub fn new(d: usize, modalities: usize, vb: VarBuilder) -> Result<Self> {
        Ok(Self {
            projection: linear_no_bias(d, modalities * d, vb.pp("projection"))?,
        })
    }

    /// `context` `[rows, d]` (`avg(C_t)`) and the step's features → logits `[rows, 13]`.
    pub fn forward(&self, context: &Tensor, features: &SensorFeatures) -> Result<Tensor> {
        let sub_views = Tensor::cat(&features.streams(), 2)?;
        let (rows, _, width) = sub_views.dims3()?;
        let stop = Tensor::zeros((rows, 1, width), DType::F32, sub_views.device())?;
        let embeddings = Tensor::cat(&[sub_views, stop], 1)?;
        let projected = (self.projection.forward(context)? / (width as f64).sqrt())?;
        embeddings.matmul(&projected.unsqueeze(2)?)?.squeeze(2)
    }
}

/// The critic PPO needs: a linear value estimate from `avg(C_t)`.
#[derive(Clone, Debug)]
pub struct ValueHead {
    projection: Linear,
}

impl ValueHead {
    /// A value from a `d`-wide context.
    pub fn new(d: usize, vb: VarBuilder) -> Result<Self> {
        Ok(Self {
            projection: linear(d, 1, vb.pp("projection"))?,
        })
    }

    /// `[rows, d]` → `[rows]`.
    pub fn forward(&self, context: &Tensor) -> Result<Tensor> {
        self.projection.forward(context)?.squeeze(1)
    }
}

#[cfg(test)]
mod tests {
    use candle_core::Device;

    use super::*;

    #[test]
    fn nan_and_infinite_outputs_are_counted_by_output() {
        let logits = Tensor::new(
            &[
                [0.5_f32, f32::NAN, 1.0],
                [f32::NEG_INFINITY, 2.0, f32::INFINITY],
            ],
            &Device::Cpu,
        )
        .unwrap();
        let values = Tensor::new(&[f32::NAN, -3.0], &Device::Cpu).unwrap();
        let output = PolicyOutput {
            logits,
            values,
            history_entries: Tensor::zeros((2, 4), DType::F32, &Device::Cpu).unwrap(),
        };
        let counts = output.non_finite_counts().unwrap();
        assert_eq!(
            counts,
            NonFiniteOutputs {
                logits: 3,
                values: 1
            }
        );
        let mut total = NonFiniteOutputs::default();
        total.add(counts);
        total.add(counts);
        assert_eq!(
            total,
            NonFiniteOutputs {
                logits: 6,
                values: 2
            }
        );
    }
}
