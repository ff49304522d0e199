use candle_core::{Result, Tensor};
use candle_nn::VarBuilder;

use crate::nn::SingleHeadAttention;
use crate::perception::{Modalities, SensorFeatures};

/// The target-guided cross-modal encoder (Eq. 3): the target vector `g = avg(G)` attends over
/// each modality's sub-view features, `ṽ = f_Att(g, V)`, `d̃ = f_Att(g, D)`, `h̃ = f_Att(g, H)`.
#[derive(Clone, Debug)]
pub struct TargetGuidedCrossModalEncoder {
    visual: Option<SingleHeadAttention>,
    depth: Option<SingleHeadAttention>,
    audio: Option<SingleHeadAttention>,
}

impl TargetGuidedCrossModalEncoder {
    /// One attention per modality that is on, over `d`-wide features.
    pub fn new(d: usize, modalities: Modalities, vb: VarBuilder) -> Result<Self> {
        let attention = |on: bool, name: &str| {
            on.then(|| SingleHeadAttention::new(d, vb.pp(name)))
                .transpose()
        };
        Ok(Self {
            visual: attention(modalities.rgb, "visual")?,
            depth: attention(modalities.depth, "depth")?,
            audio: attention(modalities.audio, "audio")?,
        })
    }

    /// `target` `[rows, d]` over `features` `[rows, 12, d]` → `[rows, m, d]`, one token per
    /// modality that is on (visual, depth, audio).
    pub fn forward(&self, target: &Tensor, features: &SensorFeatures) -> Result<Tensor> {
        let query = target.unsqueeze(1)?;
        let attended = [
            (&self.visual, &features.visual),
            (&self.depth, &features.depth),
            (&self.audio, &features.audio),
        ]
        .into_iter()
        .filter_map(|(attention, features)| Some((attention.as_ref()?, features.as_ref()?)))
        .map(|(attention, features)| attention.forward(&query, features))
        .collect::<Result<Vec<_>>>()?;
        Tensor::cat(&attended, 1)
    }
}
