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
    /// must be in the file with its exact shape and finite values, and nothing else may be.
    /// Everything is checked against the shapes the config asks for before the network is
    /// built, so that a config describing a huge network allocates nothing: a network that is
    /// built is exactly as large as the tensors the file holds.
    pub fn load(path: impl AsRef<Path>, device: &Device) -> AgentResult<Self> {
        let path = path.as_ref();
        let config_file = config_path(path);
        let text = std::fs::read_to_string(&config_file)
            .map_err(|error| AgentError::file(&config_file, format!("cannot read: {error}")))?;
        let config: ModelConfig = serde_json::from_str(&text).map_err(|error| {
            AgentError::file(&config_file, format!("not a model config: {error}"))
        })?;
        let shapes = config
            .variable_shapes()
            .map_err(|error| AgentError::file(&config_file, error.to_string()))?;
        let tensors = read_safetensors(path, device)?;
        let mut unused: BTreeSet<&String> = tensors.keys().collect();
        let mut values = HashMap::with_capacity(shapes.len());
        for (name, dims) in &shapes {
            let tensor = tensors
                .get(name)
                .ok_or_else(|| AgentError::file(path, format!("tensor {name} is missing")))?;
            unused.remove(name);
            if tensor.dims() != dims.as_slice() {
                return Err(AgentError::file(
                    path,
                    format!(
                        "tensor {name} has shape {:?}, the model needs {dims:?}",
                        tensor.dims()
                    ),
                ));
            }
            values.insert(name.as_str(), finite_f32(tensor, path, name)?);
        }
        if let Some(name) = unused.first() {
            return Err(AgentError::file(
                path,
                format!(
                    "tensor {name} (and {} more) is not part of the configured {} network",
                    unused.len() - 1,
                    config.architecture()
                ),
            ));
        }
        let model = NavigationModel::new(config, 0, device)
            .map_err(|error| AgentError::file(&config_file, error.to_string()))?;
        for (name, var) in model.variables() {
            let tensor = values
                .get(name.as_str())
                .ok_or_else(|| AgentError::file(path, format!("tensor {name} is missing")))?;
            var.set(tensor)
                .map_err(|error| AgentError::file(path, format!("tensor {name}: {error}")))?;
        }
        Ok(model)
    }
}

/// `tensor` (named `name` in the file at `path`) as f32, which must be finite everywhere.
pub(crate) fn finite_f32(tensor: &Tensor, path: &Path, name: &str) -> AgentResult<Tensor> {
    let cannot_use = |error: candle_core::Error| {
        AgentError::file(
            path,
            format!("tensor {name} cannot be used as f32: {error}"),
        )
    };
    let values = tensor.to_dtype(DType::F32).map_err(cannot_use)?;
    let flat = values
        .flatten_all()
        .and_then(|flat| flat.to_vec1::<f32>())
        .map_err(cannot_use)?;
    if let Some(index) = flat.iter().position(|value| !value.is_finite()) {
        return Err(AgentError::file(
            path,
            format!(
                "tensor {name} holds {} at flat index {index}, but its values must be finite",
                flat[index]
            ),
        ));
    }
    Ok(values)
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
    /// A safetensors file: the header's length, the header, then `data`.
    fn raw_safetensors(header: &str, data: &[u8]) -> Vec<u8> {
        let mut bytes = (header.len() as u64).to_le_bytes().to_vec();
        bytes.extend_from_slice(header.as_bytes());
        bytes.extend_from_slice(data);
        bytes
    }

    #[test]
    fn huge_declared_sizes_are_refused_without_allocating_them() {
        let directory = tempfile::tempdir().unwrap();
        let path = saved(directory.path());
        let valid = std::fs::read(&path).unwrap();
        // A header that claims 2^60 bytes.
        let mut huge_header = valid.clone();
        huge_header[..8].copy_from_slice(&(1u64 << 60).to_le_bytes());
        std::fs::write(&path, &huge_header).unwrap();
        let error = load_error(&path);
        assert!(
            error.contains("model.safetensors") && error.contains("header is cut off"),
            "{error}"
        );
        // A tensor whose data would end 2^60 bytes into the file.
        let header = format!(
            "{{\"{TENSOR}\":{{\"dtype\":\"F32\",\"shape\":[268435456,1073741824],\
             \"data_offsets\":[0,{}]}}}}",
            1u64 << 60
        );
        std::fs::write(&path, raw_safetensors(&header, &[0; 16])).unwrap();
        let error = load_error(&path);
        assert!(
            error.contains("model.safetensors")
                && error.contains("truncated")
                && error.contains(TENSOR),
            "{error}"
        );
        // A shape of 2^62 elements over 16 bytes of data.
        let header = format!(
            "{{\"{TENSOR}\":{{\"dtype\":\"F32\",\"shape\":[4611686018427387904],\
             \"data_offsets\":[0,16]}}}}"
        );
        std::fs::write(&path, raw_safetensors(&header, &[0; 16])).unwrap();
        let error = load_error(&path);
        assert!(
            error.contains("model.safetensors") && error.contains("not a readable safetensors"),
            "{error}"
        );
    }

    #[test]
    fn a_config_describing_a_huge_network_is_refused_before_it_is_built() {
        let directory = tempfile::tempdir().unwrap();
        let path = saved(directory.path());
        let mut huge = tiny_vienna();
        // Within every size bound, but about 10^11 parameters: building it would allocate
        // hundreds of gigabytes. The checkpoint's tensors do not have its shapes.
        huge.perception.hidden_size = 1 << 14;
        huge.mlp_hidden_size = 1 << 14;
        huge.integration_blocks = 1 << 10;
        let config = serde_json::to_string(&ModelConfig::Vienna(huge)).unwrap();
        std::fs::write(config_path(&path), config).unwrap();
        let error = load_error(&path);
        assert!(
            error.contains("model.safetensors") && error.contains("has shape"),
            "{error}"
        );
        // A token grid within the size bound whose pooling matrix alone would take 4 GiB.
        let mut pooling = tiny_vienna();
        pooling.perception.encoders.token_grid = 1 << 14;
        let config = serde_json::to_string(&ModelConfig::Vienna(pooling)).unwrap();
        std::fs::write(config_path(&path), config).unwrap();
        let error = load_error(&path);
        assert!(
            error.contains("model.json") && error.contains("token grid takes more than"),
            "{error}"
        );
    }

    /// The fuzzer's findings (`vxn-fuzz run checkpoint`): one size of the config set to 2^32 or
    /// 2^63 − 1 made building the network allocate terabytes (an abort), overflow a capacity
    /// (a panic), index past a wrapped-around pooling matrix (a panic), or initialise billions
    /// of weights for minutes (a hang). Each is now refused, naming the config and the size.
    #[test]
    fn configs_with_huge_sizes_found_by_the_fuzzer_are_refused() {
        let directory = tempfile::tempdir().unwrap();
        let path = saved(directory.path());
        let seed: serde_json::Value =
            serde_json::to_value(ModelConfig::Vienna(tiny_vienna())).unwrap();
        let findings = [
            (
                "/config/perception/encoders/visual/layers/0/channels",
                1u64 << 32,
            ),
            (
                "/config/perception/encoders/depth/layers/0/channels",
                i64::MAX as u64,
            ),
            ("/config/perception/encoders/audio/0/padding", 1 << 32),
            ("/config/perception/encoders/token_grid", 1 << 32),
            ("/config/perception/encoders/token_grid", i64::MAX as u64),
            (
                "/config/perception/language/vocabulary_size",
                i64::MAX as u64,
            ),
            ("/config/perception/language/word_embedding_size", 1 << 32),
            ("/config/perception/observations/rgb/height", 1 << 32),
            (
                "/config/perception/observations/depth/width",
                i64::MAX as u64,
            ),
            ("/config/perception/observations/audio/time_frames", 1 << 32),
            ("/config/planner_layers", 1 << 32),
            ("/config/planner_layers", i64::MAX as u64),
        ];
        for (pointer, value) in findings {
            let mut config = seed.clone();
            *config.pointer_mut(pointer).unwrap() = value.into();
            std::fs::write(config_path(&path), config.to_string()).unwrap();
            let error = load_error(&path);
            assert!(
                error.contains("model.json")
                    && error.contains("larger than the largest model size"),
                "{pointer} = {value}: {error}"
            );
        }
    }

    #[test]
    fn non_finite_weights_are_named() {
        let directory = tempfile::tempdir().unwrap();
        for value in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
            let path = saved(directory.path());
            rewrite(&path, |tensors| {
                let shape = tensors[TENSOR].dims().to_vec();
                let mut values = vec![0.5f32; shape.iter().product()];
                values[7] = value;
                tensors.insert(
                    TENSOR.into(),
                    Tensor::from_vec(values, shape, &Device::Cpu).unwrap(),
                );
            });
            let error = load_error(&path);
            assert!(
                error.contains("model.safetensors") && error.contains(TENSOR),
                "{error}"
            );
            assert!(
                error.contains("finite") && error.contains("index 7"),
                "{error}"
            );
        }
    }

    #[test]
    fn empty_garbage_and_non_utf8_files_are_named() {
        let directory = tempfile::tempdir().unwrap();
        let path = saved(directory.path());
        std::fs::write(&path, b"").unwrap();
        let error = load_error(&path);
        assert!(
            error.contains("model.safetensors") && error.contains("shorter than its header"),
            "{error}"
        );
        // Wrong magic: a PNG signature where the header length goes.
        std::fs::write(&path, b"\x89PNG\r\n\x1a\n and then some").unwrap();
        let error = load_error(&path);
        assert!(
            error.contains("model.safetensors") && error.contains("header"),
            "{error}"
        );
        // A header that is not JSON.
        std::fs::write(&path, raw_safetensors("{\"a\": nan}", &[])).unwrap();
        let error = load_error(&path);
        assert!(error.contains("not a safetensors header"), "{error}");

        let path = saved(directory.path());
        std::fs::write(config_path(&path), b"{\"architecture\": \"vi\xffnna\"}").unwrap();
        let error = load_error(&path);
        assert!(
            error.contains("model.json") && error.contains("UTF-8"),
            "{error}"
        );
        std::fs::write(config_path(&path), b"").unwrap();
        let error = load_error(&path);
        assert!(
            error.contains("model.json") && error.contains("not a model config"),
            "{error}"
        );
    }

    #[cfg(unix)]
    #[test]
    fn a_checkpoint_under_a_non_utf8_path_is_named() {
        use std::os::unix::ffi::OsStrExt;
        let directory = tempfile::tempdir().unwrap();
        let path = directory
            .path()
            .join(std::ffi::OsStr::from_bytes(b"mod\xffel.safetensors"));
        NavigationModel::new(ModelConfig::Vienna(tiny_vienna()), 33, &Device::Cpu)
            .unwrap()
            .save(&path)
            .unwrap();
        assert!(NavigationModel::load(&path, &Device::Cpu).is_ok());
        let bytes = std::fs::read(&path).unwrap();
        std::fs::write(&path, &bytes[..bytes.len() / 2]).unwrap();
        let error = load_error(&path);
        assert!(
            error.contains("mod\u{fffd}el.safetensors") && error.contains("truncated"),
            "{error}"
        );
    }
}
