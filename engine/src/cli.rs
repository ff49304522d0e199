//! The command-line interface: `run`, `evaluate`, `train`, `bench`, `render`, `audio`,
//! `acoustics`, `agent info`, `dataset generate`, `scene stats` and `scene export`.

use std::ffi::OsString;
use std::path::PathBuf;

use clap::{Args, Parser, Subcommand};
use vxn_agents::Preset;
use vxn_agents::training::{Algorithm, TrainedModel};
use vxn_components::SceneSplit;

use crate::policy_choice::PolicyChoice;
use crate::scenario::{ScenarioFile, ScenarioOverride};

use crate::commands;
use crate::distributed::launch_training_workers;

/// vxn-engine: many parallel audio-visual navigation episodes (VXN tasks) in one process.
#[derive(Parser, Debug)]
#[command(name = "vxn-engine", version, about)]
pub struct Command {
    #[command(subcommand)]
    action: Action,
}

/// The scenario a command loads, and the keys replaced in it.
#[derive(Args, Debug)]
struct ScenarioArguments {
    /// The scenario TOML file.
    scenario: PathBuf,
    /// Replace a key of the scenario, for example `--set render.rgb_resolution=64` (repeatable,
    /// applied in order); the value is TOML, or a string where it is not.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    overrides: Vec<ScenarioOverride>,
}

impl From<ScenarioArguments> for ScenarioFile {
    fn from(arguments: ScenarioArguments) -> Self {
        Self {
            path: arguments.scenario,
            overrides: arguments.overrides,
        }
    }
}

#[derive(Subcommand, Debug)]
enum Action {
    /// Evaluate a policy on the scenario's tasks and splits; writes report.json, episodes.mcap and
    /// maps/ into the output directory.
    Run {
        #[command(flatten)]
        scenario: ScenarioArguments,
        /// Output directory (default: the scenario's `run.output`, else runs/NAME).
        #[arg(long)]
        output: Option<PathBuf>,
        /// Seed for every random stream (default: the scenario's `seed`).
        #[arg(long)]
        seed: Option<u64>,
        /// The policy acting (default: the scenario's `run.policy`): `random`, `oracle`,
        /// `checkpoint:PATH` (comma-separated paths: one single-task model per task), or an
        /// untrained `vienna:PRESET` / `seq2seq:PRESET`.
        #[arg(long)]
        policy: Option<PolicyChoice>,
    },
    /// Evaluate several agents (the spec's `[[agents]]`: built-in policies and checkpoints) on
    /// the same episodes of the spec's scenario; writes table.md, table.csv and table.png shaped
    /// like the paper's Table 3, report.json, and each agent's run under agents/.
    Evaluate {
        /// The evaluation spec TOML file: `scenario`, optional `tasks`, `splits` and `output`,
        /// and `[[agents]]` each with a `name`, a `policy` and optionally its own `scenario`.
        spec: PathBuf,
        /// Output directory (default: the spec's `output`, else runs/ and the spec's name).
        #[arg(long)]
        output: Option<PathBuf>,
    },
    /// Train the scenario's `[train]` model (MDPPO or imitation of the oracle) on its training
    /// stream; writes checkpoints/, metrics.jsonl and curves.png into the output directory.
    Train {
        #[command(flatten)]
        scenario: ScenarioArguments,
        /// Output directory (default: runs/NAME-train).
        #[arg(long)]
        output: Option<PathBuf>,
        /// Continue from the latest complete checkpoint in the output directory.
        #[arg(long)]
        resume: bool,
        /// The network trained (default: the scenario's `train.model`), `ARCHITECTURE:PRESET`.
        #[arg(long)]
        model: Option<TrainedModel>,
        /// `mdppo` or `imitation` (default: the scenario's `train.algorithm`).
        #[arg(long)]
        algorithm: Option<Algorithm>,
        /// Start from these checkpoints (comma-separated: one single-task model per task)
        /// instead of `train.init`.
        #[arg(long)]
        init: Option<String>,
        /// Train over this many worker processes, each stepping `train.parallel_episodes`
        /// slots, launched through Open MPI's `mpirun` (as `mpirun -n K vxn-engine train ...`
        /// does; needs a binary built with `--features mpi`).
        #[arg(long, value_name = "K")]
        workers: Option<u32>,
        /// With --workers: the hosts to run the workers on, one per line as `HOST slots=N`
        /// (Open MPI's hostfile; default: this machine).
        #[arg(long, requires = "workers")]
        hostfile: Option<PathBuf>,
    },
    /// Measure throughput on streamed training episodes.
    Bench {
        #[command(flatten)]
        scenario: ScenarioArguments,
        /// Print one JSON object instead of a table.
        #[arg(long)]
        json: bool,
        /// Step on streamed episodes for this many minutes (fractions too) instead, sampling
        /// memory, open files and the audio cache every minute (every tenth of the soak when it
        /// is shorter than ten minutes) and checking every step for NaN and infinity; fails
        /// when peak RSS grows by more than 2 % after the first 10 % of the time, or any value
        /// is not finite.
        #[arg(long, value_name = "MINUTES")]
        soak: Option<f64>,
    },
    /// Write panoramas (12 RGB sub-views above 12 depth sub-views) at the start of a few val_seen
    /// episodes of every task, and the image-goal episodes' goal images, as PNG.
    Render {
        /// The scenario (its `[render]` table, or the default sensor settings).
        #[command(flatten)]
        scenario: ScenarioArguments,
        /// Directory to write into.
        #[arg(long)]
        output: PathBuf,
        /// Episodes per task.
        #[arg(long, default_value_t = 2)]
        episodes: u32,
    },
    /// Write what the agents of a few val_seen episodes of every task hear at their start: a
    /// stereo WAV and a spectrogram PNG each, a JSON summary of where each source is, and one
    /// binaural room impulse response as WAV and plot.
    Audio {
        /// The scenario (its `[audio]` table, or the default audio settings).
        #[command(flatten)]
        scenario: ScenarioArguments,
        /// Directory to write into.
        #[arg(long)]
        output: PathBuf,
        /// Episodes per task.
        #[arg(long, default_value_t = 1)]
        episodes: u32,
    },
    /// Measure the reverberation time of every room of the scenario's houses from the engine's
    /// impulse responses; prints per room type and octave band the median and range, beside
    /// the published reverberation time of furnished homes.
    Acoustics {
        /// The scenario (its `[audio.acoustics]` table, or the default acoustics settings).
        #[command(flatten)]
        scenario: ScenarioArguments,
    },
    /// The learned agents (VIENNA, Seq2Seq).
    Agent {
        #[command(subcommand)]
        action: AgentAction,
    },
    /// Episode datasets in Habitat's formats.
    Dataset {
        #[command(subcommand)]
        action: DatasetAction,
    },
    /// The scenario's houses.
    Scene {
        #[command(subcommand)]
        action: SceneAction,
    },
}

#[derive(Subcommand, Debug)]
enum SceneAction {
    /// Print per split the houses' floor area, rooms, room types, layout families, doors and
    /// objects per category, and the geodesic distance of sampled episodes and its ratio to the
    /// straight-line distance.
    Stats {
        #[command(flatten)]
        scenario: ScenarioArguments,
        /// Episodes sampled per task and evaluation split.
        #[arg(long, default_value_t = 200)]
        episodes: u32,
    },
    /// Write the houses as binary glTF (`OUTPUT/{scene name}.glb`) with their room and object
    /// labels and materials, for glTF viewers and the glTF scene loader.
    Export {
        #[command(flatten)]
        scenario: ScenarioArguments,
        /// Directory to write into.
        #[arg(long)]
        output: PathBuf,
        /// Only the houses of this split: `train` or `val_unseen` (default: both).
        #[arg(long, value_parser = scene_split)]
        split: Option<SceneSplit>,
        /// Only the first N houses of each split exported (default: all).
        #[arg(long, value_name = "N")]
        scenes: Option<usize>,
    },
}

/// A scene split's name as the command line gives it.
fn scene_split(name: &str) -> Result<SceneSplit, String> {
    match name {
        "train" => Ok(SceneSplit::Train),
        "val_unseen" => Ok(SceneSplit::ValUnseen),
        _ => Err(format!("expected `train` or `val_unseen`, not `{name}`")),
    }
}

#[derive(Subcommand, Debug)]
enum AgentAction {
    /// Print parameter counts per module, multitask against four single-task models.
    Info {
        /// `cpu-small` or `paper`.
        #[arg(long, default_value = "cpu-small")]
        preset: Preset,
    },
}

#[derive(Subcommand, Debug)]
enum DatasetAction {
    /// Write fixed val_seen and val_unseen episode sets, one gzip JSON file per task and split.
    Generate {
        #[command(flatten)]
        scenario: ScenarioArguments,
        /// Directory to write into.
        #[arg(long)]
        output: PathBuf,
        /// Episodes per task and split.
        #[arg(long, default_value_t = 500)]
        episodes: u32,
    },
}

/// This process's arguments after `train`, without `--workers` and `--hostfile` and their
/// values: what each launched worker runs.
fn arguments_after_train() -> Vec<OsString> {
    let mut arguments = std::env::args_os().skip_while(|argument| argument != "train");
    arguments.next();
    let mut kept = Vec::new();
    while let Some(argument) = arguments.next() {
        let text = argument.to_string_lossy();
        if text == "--workers" || text == "--hostfile" {
            arguments.next();
        } else if !(text.starts_with("--workers=") || text.starts_with("--hostfile=")) {
            kept.push(argument);
        }
    }
    kept
}

impl Command {
    /// Runs the command.
    pub fn execute(self) -> anyhow::Result<()> {
        match self.action {
            Action::Run {
                scenario,
                output,
                seed,
                policy,
            } => commands::run(
                &scenario.into(),
                commands::RunOverrides {
                    output,
                    seed,
                    policy,
                },
            ),
            Action::Evaluate { spec, output } => commands::evaluate_agents(&spec, output).map(drop),
            Action::Train {
                workers: Some(workers),
                hostfile,
                ..
            } => launch_training_workers(workers, hostfile.as_deref(), arguments_after_train()),
            Action::Train {
                scenario,
                output,
                resume,
                model,
                algorithm,
                init,
                workers: None,
                hostfile: _,
            } => commands::train(
                &scenario.into(),
                commands::TrainOverrides {
                    output,
                    resume,
                    model,
                    algorithm,
                    init,
                },
            ),
            Action::Bench {
                scenario,
                json,
                soak: None,
            } => commands::bench(&scenario.into(), json),
            Action::Bench {
                scenario,
                json,
                soak: Some(minutes),
            } => commands::soak(&scenario.into(), minutes, json),
            Action::Agent {
                action: AgentAction::Info { preset },
            } => commands::agent_info(preset),
            Action::Render {
                scenario,
                output,
                episodes,
            } => commands::render(&scenario.into(), &output, episodes),
            Action::Audio {
                scenario,
                output,
                episodes,
            } => commands::audio(&scenario.into(), &output, episodes),
            Action::Acoustics { scenario } => commands::acoustics(&scenario.into()),
            Action::Dataset {
                action:
                    DatasetAction::Generate {
                        scenario,
                        output,
                        episodes,
                    },
            } => commands::generate_dataset(&scenario.into(), &output, episodes),
            Action::Scene {
                action: SceneAction::Stats { scenario, episodes },
            } => commands::scene_stats(&scenario.into(), episodes),
            Action::Scene {
                action:
                    SceneAction::Export {
                        scenario,
                        output,
                        split,
                        scenes,
                    },
            } => commands::scene_export(&scenario.into(), &output, split, scenes),
        }
    }
}
