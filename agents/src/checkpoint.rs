//! Checkpoints: the weights in safetensors and the [`ModelConfig`] as JSON beside them
//! (`model.safetensors` + `model.json`).

use std::collections::{BTreeSet, HashMap};
use std::path::{Path, PathBuf};

use candle_core::{DType, Device, Tensor};

use crate::model::{ModelConfig, NavigationModel};
use crate::{AgentError, AgentResult};

/// The JSON config path beside a checkpoint: the same path with extension `json`.
pub fn config_path(checkpoint: &Path) -> PathBuf {
    checkpoint.with_extension("json")
}

impl NavigationModel {
    /// Writes the weights to `path` (safetensors) and the config to [`config_path`]`(path)`,
    /// each through a temporary file renamed into place.
    pub fn save(&self, path: impl AsRef<Path>) -> AgentResult<()> {
        let path = path.as_ref();
        let tensors: HashMap<String, Tensor> = self
            .variables()
            .into_iter()
            .map(|(name, var)| (name, var.as_tensor().clone()))
            .collect();
        write_safetensors(&tensors, path)?;
        let config = serde_json::to_string_pretty(self.config()).expect("configs serialise");
        let config_file = config_path(path);
        let temporary = config_file.with_extension("json.partial");
        std::fs::write(&temporary, config + "\n")
            .and_then(|()| std::fs::rename(&temporary, &config_file))
            .map_err(|error| AgentError::file(&config_file, format!("cannot write: {error}")))
    }

    /// Reads a checkpoint written by [`Self::save`]. Every variable of the configured network
    /// must be in the file with its exact shape, and nothing else may be.
    pub fn load(path: impl AsRef<Path>, device: &Device) -> AgentResult<Self> {
        let path = path.as_ref();
        let config_file = config_path(path);
        let text = std::fs::read_to_string(&config_file)
            .map_err(|error| AgentError::file(&config_file, format!("cannot read: {error}")))?;
        let config: ModelConfig = serde_json::from_str(&text).map_err(|error| {
            AgentError::file(&config_file, format!("not a model config: {error}"))
        })?;
        let model = NavigationModel::new(config, 0, device)
            .map_err(|error| AgentError::file(&config_file, error.to_string()))?;
        let tensors = read_safetensors(path, device)?;
        let mut unused: BTreeSet<&String> = tensors.keys().collect();
        for (name, var) in model.variables() {
            let tensor = tensors
                .get(&name)
                .ok_or_else(|| AgentError::file(path, format!("tensor {name} is missing")))?;
            unused.remove(&name);
            if tensor.dims() != var.dims() {
                return Err(AgentError::file(
                    path,
                    format!(
                        "tensor {name} has shape {:?}, the model needs {:?}",
                        tensor.dims(),
                        var.dims()
                    ),
                ));
            }
            var.set(&tensor.to_dtype(DType::F32)?)?;
        }
        if let Some(name) = unused.first() {
            return Err(AgentError::file(
                path,
                format!(
                    "tensor {name} (and {} more) is not part of the configured {} network",
                    unused.len() - 1,
                    model.config().architecture()
                ),
            ));
        }
        Ok(model)
    }
}

/// Writes `tensors` to `path` in safetensors through a temporary file beside it renamed into
/// place, so that an interrupted write never leaves a partial file under `path`.
pub(crate) fn write_safetensors(tensors: &HashMap<String, Tensor>, path: &Path) -> AgentResult<()> {
    let temporary = path.with_extension("safetensors.partial");
    candle_core::safetensors::save(tensors, &temporary)
        .map_err(|error| AgentError::file(&temporary, format!("cannot write: {error}")))?;
    std::fs::rename(&temporary, path)
        .map_err(|error| AgentError::file(path, format!("cannot write: {error}")))
}

/// Reads every tensor of a safetensors file, first checking that the file holds all the bytes
/// its header promises, so that a truncated file names the first tensor it cuts.
pub(crate) fn read_safetensors(
    path: &Path,
    device: &Device,
) -> AgentResult<HashMap<String, Tensor>> {
    let bytes = std::fs::read(path)
        .map_err(|error| AgentError::file(path, format!("cannot read: {error}")))?;
    let header_length = bytes
        .get(..8)
        .map(|prefix| u64::from_le_bytes(prefix.try_into().expect("eight bytes")) as usize)
        .ok_or_else(|| AgentError::file(path, "not a safetensors file: shorter than its header"))?;
    let header = bytes
        .get(8..8usize.saturating_add(header_length))
        .ok_or_else(|| AgentError::file(path, "truncated: the safetensors header is cut off"))?;
    let header: serde_json::Map<String, serde_json::Value> = serde_json::from_slice(header)
        .map_err(|error| AgentError::file(path, format!("not a safetensors header: {error}")))?;
    let available = bytes.len() - 8 - header_length;
    for (name, entry) in &header {
        let end = entry
            .get("data_offsets")
            .and_then(|offsets| offsets.get(1))
            .and_then(serde_json::Value::as_u64);
        if let Some(end) = end
            && end as usize > available
        {
            return Err(AgentError::file(
                path,
                format!(
                    "truncated: tensor {name} needs bytes up to {end} but the data holds \
                     {available}"
                ),
            ));
        }
    }
    candle_core::safetensors::load_buffer(&bytes, device).map_err(|error| {
        AgentError::file(path, format!("not a readable safetensors file: {error}"))
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::seq2seq::Seq2SeqConfig;
    use crate::test_support::{EpisodeData, max_difference, tiny_perception, tiny_vienna};
    use vxn_components::Task;

    const TASKS: [Task; 4] = [
        Task::AudioGoal,
        Task::Vln,
        Task::ImageGoal,
        Task::ObjectGoal,
    ];

    fn configs() -> [ModelConfig; 2] {
        [
            ModelConfig::Vienna(tiny_vienna()),
            ModelConfig::Seq2Seq(Seq2SeqConfig {
                perception: tiny_perception(),
            }),
        ]
    }

    #[test]
    fn a_saved_model_loads_with_identical_logits() {
        let directory = tempfile::tempdir().unwrap();
        for config in configs() {
            let path = directory
                .path()
                .join(format!("{}.safetensors", config.architecture()));
            let model = NavigationModel::new(config.clone(), 31, &Device::Cpu).unwrap();
            model.save(&path).unwrap();
            assert!(config_path(&path).exists());
            let loaded = NavigationModel::load(&path, &Device::Cpu).unwrap();
            assert_eq!(loaded.config(), &config);
            let data = EpisodeData::random(&config.perception().clone(), &TASKS, 3, 32);
            let before = model.forward_episodes(&data.inputs()).unwrap();
            let after = loaded.forward_episodes(&data.inputs()).unwrap();
            assert_eq!(max_difference(&before.logits, &after.logits), 0.0);
            assert_eq!(max_difference(&before.values, &after.values), 0.0);
        }
    }

    /// Rewrites a checkpoint with `edit` applied to its tensors.
    fn rewrite(path: &Path, edit: impl FnOnce(&mut HashMap<String, Tensor>)) {
        let mut tensors = candle_core::safetensors::load(path, &Device::Cpu).unwrap();
        edit(&mut tensors);
        candle_core::safetensors::save(&tensors, path).unwrap();
    }

    fn saved(directory: &Path) -> PathBuf {
        let path = directory.join("model.safetensors");
        NavigationModel::new(ModelConfig::Vienna(tiny_vienna()), 33, &Device::Cpu)
            .unwrap()
            .save(&path)
            .unwrap();
        path
    }

    fn load_error(path: &Path) -> String {
        match NavigationModel::load(path, &Device::Cpu) {
            Ok(_) => panic!("{} loaded", path.display()),
            Err(error) => error.to_string(),
        }
    }

    const TENSOR: &str = "action_head.projection.weight";

    #[test]
    fn a_wrong_shaped_tensor_is_named() {
        let directory = tempfile::tempdir().unwrap();
        let path = saved(directory.path());
        rewrite(&path, |tensors| {
            tensors.insert(
                TENSOR.into(),
                Tensor::zeros((3, 5), DType::F32, &Device::Cpu).unwrap(),
            );
        });
        let error = load_error(&path);
        assert!(
            error.contains("model.safetensors") && error.contains(TENSOR),
            "{error}"
        );
        assert!(
            error.contains("[3, 5]") && error.contains("[48, 16]"),
            "{error}"
        );
    }

    #[test]
    fn a_missing_or_foreign_tensor_is_named() {
        let directory = tempfile::tempdir().unwrap();
        let path = saved(directory.path());
        rewrite(&path, |tensors| {
            tensors.remove(TENSOR);
        });
        let error = load_error(&path);
        assert!(
            error.contains(TENSOR) && error.contains("missing"),
            "{error}"
        );
        let path = saved(directory.path());
        rewrite(&path, |tensors| {
            tensors.insert(
                "extra.weight".into(),
                Tensor::zeros(2, DType::F32, &Device::Cpu).unwrap(),
            );
        });
        let error = load_error(&path);
        assert!(error.contains("extra.weight"), "{error}");
    }

    #[test]
    fn a_truncated_checkpoint_names_the_file_and_the_cut_tensor() {
        let directory = tempfile::tempdir().unwrap();
        let path = saved(directory.path());
        let bytes = std::fs::read(&path).unwrap();
        std::fs::write(&path, &bytes[..bytes.len() - 100]).unwrap();
        let error = load_error(&path);
        assert!(
            error.contains("model.safetensors") && error.contains("truncated"),
            "{error}"
        );
        assert!(error.contains("tensor "), "{error}");
        std::fs::write(&path, &bytes[..20]).unwrap();
        let error = load_error(&path);
        assert!(error.contains("header"), "{error}");
    }

    #[test]
    fn a_missing_or_broken_config_is_named() {
        let directory = tempfile::tempdir().unwrap();
        let path = saved(directory.path());
        std::fs::write(config_path(&path), "{\"architecture\": \"vienna\"}").unwrap();
        let error = load_error(&path);
        assert!(
            error.contains("model.json") && error.contains("not a model config"),
            "{error}"
        );
        std::fs::remove_file(config_path(&path)).unwrap();
        let error = load_error(&path);
        assert!(
            error.contains("model.json") && error.contains("cannot read"),
            "{error}"
        );
    }
}
