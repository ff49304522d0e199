//! ImageNet-pretrained weights: torchvision ResNet50 state dicts (`conv1.weight`,
//! `bn1.running_mean`, `layer1.0.conv1.weight`, …) saved as safetensors, loaded into the
//! ResNet50 encoders. Models train from scratch unless this is called.

use std::path::Path;

use candle_core::{DType, Device};

use crate::checkpoint::read_safetensors;
use crate::model::NavigationModel;
use crate::{AgentError, AgentResult};

/// Which ResNet50 encoder to load weights into.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PretrainedEncoder {
    /// `f_Img` (RGB).
    Visual,
    /// `f_Dep` (one-channel depth).
    Depth,
}

impl PretrainedEncoder {
    /// Where the encoder's ResNet50 sits in the model.
    fn prefix(self) -> &'static str {
        match self {
            PretrainedEncoder::Visual => "intra_modal_encoders.visual.backbone.",
            PretrainedEncoder::Depth => "intra_modal_encoders.depth.backbone.",
        }
    }
}

impl NavigationModel {
    /// Loads a torchvision ResNet50 state dict from the safetensors file `path` into the
    /// `encoder`'s backbone; the classifier (`fc.*`) and `num_batches_tracked` are ignored. A
    /// three-channel `conv1` is summed over its colour channels for the one-channel depth
    /// encoder (a grey image then gives the RGB network's response). Returns the number of
    /// tensors loaded.
    pub fn load_torchvision_resnet(
        &self,
        encoder: PretrainedEncoder,
        path: impl AsRef<Path>,
    ) -> AgentResult<usize> {
        let path = path.as_ref();
        let prefix = encoder.prefix();
        let targets: Vec<_> = self
            .variables()
            .into_iter()
            .filter_map(|(name, var)| Some((name.strip_prefix(prefix)?.to_string(), var)))
            .collect();
        if targets.is_empty() {
            return Err(AgentError::Config(format!(
                "the model has no ResNet50 {encoder:?} encoder to load {} into",
                path.display()
            )));
        }
        let tensors = read_safetensors(path, &Device::Cpu)?;
        for (name, var) in &targets {
            let tensor = tensors
                .get(name)
                .ok_or_else(|| AgentError::file(path, format!("tensor {name} is missing")))?
                .to_dtype(DType::F32)?;
            let tensor =
                if name == "conv1.weight" && var.dims()[1] == 1 && tensor.dims().get(1) == Some(&3)
                {
                    tensor.sum_keepdim(1)?
                } else {
                    tensor
                };
            if tensor.dims() != var.dims() {
                return Err(AgentError::file(
                    path,
                    format!(
                        "tensor {name} has shape {:?}, the encoder needs {:?}",
                        tensor.dims(),
                        var.dims()
                    ),
                ));
            }
            var.set(&tensor.to_device(self.device())?)?;
        }
        Ok(targets.len())
    }
}

#[cfg(test)]
mod tests {
    use std::collections::HashMap;

    use candle_core::Tensor;

    use super::*;
    use crate::ModelConfig;
    use crate::perception::ImageBackboneConfig;
    use crate::test_support::tiny_vienna;

    /// A tiny model whose visual and depth encoders are ResNet50s of base width 2.
    fn resnet_model() -> NavigationModel {
        let mut config = tiny_vienna();
        config.perception.encoders.visual = ImageBackboneConfig::ResNet50 { base_width: 2 };
        config.perception.encoders.depth = ImageBackboneConfig::ResNet50 { base_width: 2 };
        config.perception.observations.rgb = crate::inputs::ImageSize::square(32);
        config.perception.observations.depth = crate::inputs::ImageSize::square(32);
        NavigationModel::new(ModelConfig::Vienna(config), 51, &Device::Cpu).unwrap()
    }

    /// A torchvision-layout state dict for the model's visual ResNet50, values counting up,
    /// with the classifier and batch counters torchvision saves.
    fn torchvision_state_dict(model: &NavigationModel) -> HashMap<String, Tensor> {
        let mut tensors: HashMap<String, Tensor> = model
            .variables()
            .into_iter()
            .filter_map(|(name, var)| {
                let name = name
                    .strip_prefix(PretrainedEncoder::Visual.prefix())?
                    .to_string();
                let count = var.elem_count();
                // Small values of both signs; positive variances.
                let values: Vec<f32> = (0..count)
                    .map(|i| ((i % 97) as f32 / 97.0 - 0.5) * 0.2)
                    .map(|value| {
                        if name.ends_with("running_var") {
                            value.abs() + 0.5
                        } else {
                            value
                        }
                    })
                    .collect();
                Some((
                    name,
                    Tensor::from_vec(values, var.shape(), &Device::Cpu).unwrap(),
                ))
            })
            .collect();
        tensors.insert(
            "fc.weight".into(),
            Tensor::zeros((10, 64), DType::F32, &Device::Cpu).unwrap(),
        );
        tensors.insert(
            "bn1.num_batches_tracked".into(),
            Tensor::zeros((), DType::I64, &Device::Cpu).unwrap(),
        );
        tensors
    }

    #[test]
    fn torchvision_weights_load_by_name_into_both_encoders() {
        let directory = tempfile::tempdir().unwrap();
        let path = directory.path().join("resnet50.safetensors");
        let model = resnet_model();
        let tensors = torchvision_state_dict(&model);
        candle_core::safetensors::save(&tensors, &path).unwrap();
        let loaded = model
            .load_torchvision_resnet(PretrainedEncoder::Visual, &path)
            .unwrap();
        assert_eq!(loaded, tensors.len() - 2);
        assert!(tensors.contains_key("layer1.0.downsample.0.weight"));
        assert!(tensors.contains_key("layer4.2.bn3.running_var"));
        let variables: HashMap<String, candle_core::Var> = model.variables().into_iter().collect();
        for (name, tensor) in &tensors {
            if let Some(var) =
                variables.get(&format!("{}{name}", PretrainedEncoder::Visual.prefix()))
            {
                assert_eq!(var.as_tensor().to_vec_all(), tensor.to_vec_all(), "{name}");
            }
        }
        // The one-channel depth conv1 is the RGB kernel summed over colours.
        model
            .load_torchvision_resnet(PretrainedEncoder::Depth, &path)
            .unwrap();
        let depth_conv = &variables["intra_modal_encoders.depth.backbone.conv1.weight"];
        let expected = tensors["conv1.weight"].sum_keepdim(1).unwrap();
        assert_eq!(depth_conv.as_tensor().to_vec_all(), expected.to_vec_all());
        // The loaded encoders run.
        let config = model.config().perception().clone();
        let data = crate::test_support::EpisodeData::random(
            &config,
            &[vxn_components::Task::ImageGoal],
            2,
            52,
        );
        let output = model.forward_episodes(&data.inputs()).unwrap();
        assert_eq!(output.logits.dims(), [1, 2, 13]);
        assert!(
            output
                .logits
                .to_vec_all()
                .iter()
                .all(|logit| logit.is_finite())
        );
    }

    #[test]
    fn a_mismatching_file_is_refused_naming_the_tensor() {
        let directory = tempfile::tempdir().unwrap();
        let path = directory.path().join("resnet50.safetensors");
        let model = resnet_model();
        let mut tensors = torchvision_state_dict(&model);
        tensors.insert(
            "layer2.1.conv2.weight".into(),
            Tensor::zeros((3, 3, 3, 3), DType::F32, &Device::Cpu).unwrap(),
        );
        candle_core::safetensors::save(&tensors, &path).unwrap();
        let error = model
            .load_torchvision_resnet(PretrainedEncoder::Visual, &path)
            .unwrap_err()
            .to_string();
        assert!(
            error.contains("layer2.1.conv2.weight") && error.contains("resnet50"),
            "{error}"
        );
        tensors.remove("layer2.1.conv2.weight");
        candle_core::safetensors::save(&tensors, &path).unwrap();
        let error = model
            .load_torchvision_resnet(PretrainedEncoder::Visual, &path)
            .unwrap_err()
            .to_string();
        assert!(
            error.contains("layer2.1.conv2.weight") && error.contains("missing"),
            "{error}"
        );
        let compact =
            NavigationModel::new(ModelConfig::Vienna(tiny_vienna()), 1, &Device::Cpu).unwrap();
        assert!(
            compact
                .load_torchvision_resnet(PretrainedEncoder::Visual, &path)
                .is_err()
        );
    }

    trait AllValues {
        fn to_vec_all(&self) -> Vec<f32>;
    }

    impl AllValues for Tensor {
        fn to_vec_all(&self) -> Vec<f32> {
            self.flatten_all().unwrap().to_vec1().unwrap()
        }
    }
}
