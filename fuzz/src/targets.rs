//! The fuzz targets: each writes an input's files into a work directory and calls the real
//! reader of those files on their paths, as the engine does.

use std::collections::BTreeMap;
use std::error::Error;
use std::io::{Read, Write};
use std::path::{Path, PathBuf};

use anyhow::Context;
use candle_core::Device;
use flate2::Compression;
use flate2::read::GzDecoder;
use flate2::write::GzEncoder;
use vxn_agents::NavigationModel;
use vxn_agents::training::{AdamW, AdamWConfig};
use vxn_components::{AgentBody, SceneSplit, Split, Task};
use vxn_engine::episode_sets::load_episode_file;
use vxn_engine::scenario::Scenario;
use vxn_engine::world_data::WorldData;
use vxn_systems::acoustics::{MeasuredHead, SoundBank};
use vxn_systems::navigation::{NavigationConfig, NavigationGrid};
use vxn_systems::scene::{GltfScene, SceneSource, UpAxis};

/// One fuzzed file of an input.
#[derive(Clone, Copy, Debug)]
pub struct InputFile {
    /// The file's name in the work directory (and in a corpus entry's directory).
    pub name: &'static str,
    /// Whether the format is text, which adds the dictionary tokens to the mutations.
    pub text: bool,
}

/// One input of a target: the bytes of each of its files, in the order of
/// [`Target::files`], and which variant of the reader call it is for.
#[derive(Clone, Debug, PartialEq)]
pub struct Input {
    pub parts: Vec<Vec<u8>>,
    /// The episode file's task and split for `episodes` (an index into
    /// [`EPISODE_FILE_KINDS`]); 0 for the other targets. Mutants keep their parent's.
    pub variant: usize,
}

/// A reader of outside data under test.
pub trait Target: Send {
    /// The name on the command line and of the corpus and findings directories.
    fn name(&self) -> &'static str;

    /// The files of one input.
    fn files(&self) -> &'static [InputFile];

    /// How many variants of the reader call the target has ([`Input::variant`] lies below it).
    fn variants(&self) -> usize {
        1
    }

    /// The seed inputs: every entry of `corpus` (the target's corpus directory), a file for a
    /// one-file target, a directory holding [`Self::files`] by name otherwise.
    fn seeds(&self, corpus: &Path) -> anyhow::Result<Vec<Input>> {
        let mut entries: Vec<PathBuf> = std::fs::read_dir(corpus)
            .with_context(|| format!("reading the corpus directory {}", corpus.display()))?
            .map(|entry| entry.map(|entry| entry.path()))
            .collect::<Result<_, _>>()
            .with_context(|| format!("listing {}", corpus.display()))?;
        entries.sort();
        entries
            .iter()
            .map(|entry| {
                let parts = if let [file] = self.files() {
                    if entry.is_dir() {
                        vec![read(&entry.join(file.name))?]
                    } else {
                        vec![read(entry)?]
                    }
                } else {
                    self.files()
                        .iter()
                        .map(|file| read(&entry.join(file.name)))
                        .collect::<anyhow::Result<_>>()?
                };
                Ok(Input { parts, variant: 0 })
            })
            .collect()
    }

    /// Whether part `part` of an input with these bytes is text.
    fn is_text(&self, part: usize, _bytes: &[u8]) -> bool {
        self.files()[part].text
    }

    /// Writes an input's files into `work`.
    fn write(&self, input: &Input, work: &Path) -> std::io::Result<()> {
        for (file, bytes) in self.files().iter().zip(&input.parts) {
            std::fs::write(work.join(file.name), bytes)?;
        }
        Ok(())
    }

    /// Calls the reader on the files in `work`: `Ok` when it accepts them, otherwise its error
    /// message with every cause.
    fn read(&self, input: &Input, work: &Path) -> Result<(), String>;
}

fn read(path: &Path) -> anyhow::Result<Vec<u8>> {
    std::fs::read(path).with_context(|| format!("reading the seed {}", path.display()))
}

/// An error's message followed by its causes, as a user would read them.
pub fn message_with_causes(error: &dyn Error) -> String {
    let mut message = error.to_string();
    let mut source = error.source();
    while let Some(cause) = source {
        message.push_str(": ");
        message.push_str(&cause.to_string());
        source = cause.source();
    }
    message
}

/// Every target, in the order `all` runs them.
pub const TARGET_NAMES: [&str; 7] = [
    "scenario",
    "episodes",
    "wav",
    "sofa",
    "glb",
    "checkpoint",
    "optimizer-state",
];

/// The target called `name`, built (some build a world or a model once here).
pub fn target(name: &str) -> anyhow::Result<Box<dyn Target>> {
    Ok(match name {
        "scenario" => Box::new(ScenarioTarget),
        "episodes" => Box::new(EpisodesTarget::new()?),
        "wav" => Box::new(WavTarget::new()?),
        "sofa" => Box::new(SofaTarget),
        "glb" => Box::new(GlbTarget),
        "checkpoint" => Box::new(CheckpointTarget),
        "optimizer-state" => Box::new(OptimizerStateTarget::new()?),
        _ => anyhow::bail!(
            "there is no target {name:?}; the targets are {}",
            TARGET_NAMES.join(", ")
        ),
    })
}

/// Scenario TOML through `Scenario::load` (parsing and every table's validation).
struct ScenarioTarget;

impl Target for ScenarioTarget {
    fn name(&self) -> &'static str {
        "scenario"
    }

    fn files(&self) -> &'static [InputFile] {
        &[InputFile {
            name: "scenario.toml",
            text: true,
        }]
    }

    fn read(&self, _input: &Input, work: &Path) -> Result<(), String> {
        Scenario::load(&work.join("scenario.toml"))
            .map(drop)
            .map_err(|error| message_with_causes(&error))
    }
}

/// The scenario whose world the episode seeds were sampled in, and in which the `episodes`
/// target checks that loaded episodes are solvable.
pub const EPISODE_WORLD_SCENARIO: &str = "name = \"fuzz-episodes\"\nseed = 5\n\n[world]\n\
     train_scenes = 1\nval_unseen_scenes = 1\n";

/// The (task, split) of each episode seed, in `Input::variant` order; a seed file is named
/// `{task}-{split}.json.gz`.
pub const EPISODE_FILE_KINDS: [(Task, Split); 8] = [
    (Task::ImageGoal, Split::ValSeen),
    (Task::AudioGoal, Split::ValSeen),
    (Task::ObjectGoal, Split::ValSeen),
    (Task::Vln, Split::ValSeen),
    (Task::ImageGoal, Split::ValUnseen),
    (Task::AudioGoal, Split::ValUnseen),
    (Task::ObjectGoal, Split::ValUnseen),
    (Task::Vln, Split::ValUnseen),
];

/// The gzip signature.
const GZIP_MAGIC: [u8; 2] = [0x1f, 0x8b];

/// Habitat episode files through `load_episode_file`: gzip, JSON, the schema, the scene names
/// and whether every episode can be solved in [`EPISODE_WORLD_SCENARIO`]'s world. An input
/// that starts with the gzip signature is written as it is (fuzzing the gzip layer); any other
/// is the JSON text, compressed before it is written (fuzzing the JSON inside). Every seed file
/// gives both: its compressed bytes and its JSON.
struct EpisodesTarget {
    scenario: Scenario,
    world: WorldData,
}

impl EpisodesTarget {
    fn new() -> anyhow::Result<Self> {
        let scenario = Scenario::parse(EPISODE_WORLD_SCENARIO, Path::new("episode world"))?;
        let world = WorldData::build(&scenario)?;
        Ok(Self { scenario, world })
    }
}

/// The seed file name of an episode file's task and split.
pub fn episode_seed_name(task: Task, split: Split) -> String {
    format!("{}-{}.json.gz", task.name(), split.name())
}

impl Target for EpisodesTarget {
    fn name(&self) -> &'static str {
        "episodes"
    }

    fn files(&self) -> &'static [InputFile] {
        &[InputFile {
            name: "episodes.json.gz",
            text: true,
        }]
    }

    fn seeds(&self, corpus: &Path) -> anyhow::Result<Vec<Input>> {
        let mut seeds = Vec::new();
        for (variant, (task, split)) in EPISODE_FILE_KINDS.into_iter().enumerate() {
            let path = corpus.join(episode_seed_name(task, split));
            let compressed = read(&path)?;
            let mut json = Vec::new();
            GzDecoder::new(compressed.as_slice())
                .read_to_end(&mut json)
                .with_context(|| format!("decompressing the seed {}", path.display()))?;
            seeds.push(Input {
                parts: vec![compressed],
                variant,
            });
            seeds.push(Input {
                parts: vec![json],
                variant,
            });
        }
        Ok(seeds)
    }

    fn variants(&self) -> usize {
        EPISODE_FILE_KINDS.len()
    }

    fn is_text(&self, _part: usize, bytes: &[u8]) -> bool {
        !bytes.starts_with(&GZIP_MAGIC)
    }

    fn write(&self, input: &Input, work: &Path) -> std::io::Result<()> {
        let bytes = &input.parts[0];
        let path = work.join(self.files()[0].name);
        if bytes.starts_with(&GZIP_MAGIC) {
            return std::fs::write(path, bytes);
        }
        let mut encoder = GzEncoder::new(Vec::new(), Compression::fast());
        encoder.write_all(bytes)?;
        std::fs::write(path, encoder.finish()?)
    }

    fn read(&self, input: &Input, work: &Path) -> Result<(), String> {
        let (task, split) = EPISODE_FILE_KINDS[input.variant];
        let path = work.join(self.files()[0].name);
        load_episode_file(&path, &self.scenario, &self.world, task, split)
            .map(drop)
            .map_err(|error| message_with_causes(&error))
    }
}

/// The sample rate of the sound bank the `wav` target overrides a sound of; its seeds are
/// sampled at this rate.
pub const WAV_SAMPLE_RATE: u32 = 16_000;

/// WAV sound overrides through `SoundBank::with_overrides` (hound, then the bank's checks).
struct WavTarget {
    bank: SoundBank,
}

impl WavTarget {
    fn new() -> anyhow::Result<Self> {
        Ok(Self {
            bank: SoundBank::synthesized(WAV_SAMPLE_RATE)?,
        })
    }
}

impl Target for WavTarget {
    fn name(&self) -> &'static str {
        "wav"
    }

    fn files(&self) -> &'static [InputFile] {
        &[InputFile {
            name: "sound.wav",
            text: false,
        }]
    }

    fn read(&self, _input: &Input, work: &Path) -> Result<(), String> {
        let overrides = BTreeMap::from([("chair".to_owned(), work.join("sound.wav"))]);
        self.bank
            .clone()
            .with_overrides(&overrides)
            .map(drop)
            .map_err(|error| message_with_causes(&error))
    }
}

/// The sample rate of the KEMAR subset in the corpus (written by
/// `systems/src/acoustics/test_data/make_sofa_fixtures.py`): opening at this rate skips
/// resampling, which keeps executions fast; every fourth execution resamples to 16 kHz as
/// scenarios usually do.
const SOFA_NATIVE_RATE: u32 = 44_100;

/// SOFA HRTF files through `MeasuredHead::open` (sofar's HDF5 reader and resampler).
struct SofaTarget;

impl Target for SofaTarget {
    fn name(&self) -> &'static str {
        "sofa"
    }

    fn files(&self) -> &'static [InputFile] {
        &[InputFile {
            name: "head.sofa",
            text: false,
        }]
    }

    fn read(&self, input: &Input, work: &Path) -> Result<(), String> {
        // The sample rate is a pure function of the input, so that a finding reproduces.
        let resample = input.parts[0].len().is_multiple_of(4);
        let rate = if resample { 16_000 } else { SOFA_NATIVE_RATE };
        MeasuredHead::open(&work.join("head.sofa"), rate)
            .map(drop)
            .map_err(|error| message_with_causes(&error))
    }
}

/// glTF scenes through `GltfScene::load` (the gltf crate's GLB and JSON parsers, image decoding
/// and the vxn labels, with the sidecar of labels beside the file), then the navigation grid of
/// what loads, so that geometry far away or degenerate cannot make the grid allocate without
/// bound.
struct GlbTarget;

impl Target for GlbTarget {
    fn name(&self) -> &'static str {
        "glb"
    }

    fn files(&self) -> &'static [InputFile] {
        &[
            InputFile {
                name: "scene.glb",
                text: false,
            },
            InputFile {
                name: "scene.labels.json",
                text: true,
            },
        ]
    }

    fn read(&self, _input: &Input, work: &Path) -> Result<(), String> {
        let source = GltfScene {
            path: work.join("scene.glb"),
            name: "scene.glb".to_owned(),
            split: SceneSplit::Train,
            up_axis: UpAxis::Y,
        };
        let scene = source.load().map_err(|error| message_with_causes(&error))?;
        NavigationGrid::from_scene(&scene, &AgentBody::default(), &NavigationConfig::default())
            .map(drop)
            .map_err(|error| message_with_causes(&error))
    }
}

/// Checkpoints through `NavigationModel::load`: the JSON `ModelConfig` (whose network is built
/// from it) and the safetensors weights beside it; a mutation changes one of the two.
struct CheckpointTarget;

impl Target for CheckpointTarget {
    fn name(&self) -> &'static str {
        "checkpoint"
    }

    fn files(&self) -> &'static [InputFile] {
        &[
            InputFile {
                name: "model.safetensors",
                text: false,
            },
            InputFile {
                name: "model.json",
                text: true,
            },
        ]
    }

    fn read(&self, _input: &Input, work: &Path) -> Result<(), String> {
        NavigationModel::load(work.join("model.safetensors"), &Device::Cpu)
            .map(drop)
            .map_err(|error| message_with_causes(&error))
    }
}

/// The tiny VIENNA model whose optimizer state the `optimizer-state` seeds hold: the config of
/// the first `checkpoint` seed.
pub const OPTIMIZER_MODEL_SEED: u64 = 7;

/// AdamW states through `AdamW::load_state`, for an optimizer over the tiny model of the
/// `checkpoint` corpus.
struct OptimizerStateTarget {
    optimizer: AdamW,
}

impl OptimizerStateTarget {
    fn new() -> anyhow::Result<Self> {
        let model = NavigationModel::new(
            crate::seeds::tiny_model_config(),
            OPTIMIZER_MODEL_SEED,
            &Device::Cpu,
        )?;
        Ok(Self {
            optimizer: AdamW::new(model.trainable_variables(), AdamWConfig::default())?,
        })
    }
}

impl Target for OptimizerStateTarget {
    fn name(&self) -> &'static str {
        "optimizer-state"
    }

    fn files(&self) -> &'static [InputFile] {
        &[InputFile {
            name: "optimizer.safetensors",
            text: false,
        }]
    }

    fn read(&self, _input: &Input, work: &Path) -> Result<(), String> {
        // Loading changes the optimizer only on success, and a successful load's state is
        // overwritten by the next, so one optimizer serves every execution.
        let mut optimizer = self.optimizer.clone();
        optimizer
            .load_state(work.join("optimizer.safetensors"))
            .map_err(|error| message_with_causes(&error))
    }
}
