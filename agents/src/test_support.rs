//! Small configurations and random inputs for the model tests.

use candle_core::{DType, Device, Tensor};
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64Mcg;
use vxn_components::{ObjectCategory, Task};

use crate::PolicyOutput;
use crate::inputs::{
    ImageSize, NO_PREVIOUS_ACTION, ObservationLayout, Observations, SpectrogramSize, Target,
    Targets,
};
use crate::perception::{
    EncoderConfig, ImageBackboneConfig, LanguageConfig, Modalities, PerceptionConfig,
    TargetEmbeddingVariant, conv,
};
use crate::vienna::ViennaConfig;

/// A tiny perception: d = 16, 16² RGB-D, 8×8 spectrograms, a 2×2 token grid, N_L = 6.
pub fn tiny_perception() -> PerceptionConfig {
    let image = vec![conv(4, 4, 2, 1), conv(8, 3, 2, 1), conv(8, 3, 1, 1)];
    PerceptionConfig {
        hidden_size: 16,
        tasks: Task::ALL.to_vec(),
        modalities: Modalities::ALL,
        target_description: TargetEmbeddingVariant::Augmented,
        encoders: EncoderConfig {
            visual: ImageBackboneConfig::Compact {
                layers: image.clone(),
            },
            depth: ImageBackboneConfig::Compact { layers: image },
            audio: vec![conv(4, 4, 2, 1), conv(8, 3, 2, 1), conv(8, 3, 1, 1)],
            token_grid: 2,
        },
        language: LanguageConfig {
            vocabulary_size: 20,
            word_embedding_size: 8,
            instruction_tokens: 6,
        },
        observations: ObservationLayout {
            rgb: ImageSize::square(16),
            depth: ImageSize::square(16),
            audio: SpectrogramSize {
                frequency_bins: 8,
                time_frames: 8,
            },
            max_depth: 10.0,
        },
    }
}

/// A tiny VIENNA: 2 heads, N = 3, 3 planner layers of which 1 shared.
pub fn tiny_vienna() -> ViennaConfig {
    ViennaConfig {
        perception: tiny_perception(),
        attention_heads: 2,
        mlp_hidden_size: 32,
        integration_blocks: 2,
        history_blocks: 2,
        planner_layers: 3,
        shared_planner_layers: 1,
        target_queries: 3,
    }
}

/// Random observations with leading dimensions `leading`.
pub fn random_observations(
    layout: &ObservationLayout,
    leading: &[usize],
    seed: u64,
) -> Observations {
    let mut stream = Pcg64Mcg::seed_from_u64(seed);
    let rows: usize = leading.iter().product();
    let shape =
        |trailing: &[usize]| -> Vec<usize> { leading.iter().chain(trailing).copied().collect() };
    let rgb: Vec<u8> = (0..rows * layout.rgb_values())
        .map(|_| stream.random())
        .collect();
    let depth: Vec<f32> = (0..rows * layout.depth_values())
        .map(|_| stream.random_range(0.0..layout.max_depth))
        .collect();
    let audio: Vec<f32> = (0..rows * layout.audio_values())
        .map(|_| stream.random_range(0.0..3.0))
        .collect();
    let device = Device::Cpu;
    Observations {
        rgb: Some(Tensor::from_vec(rgb, shape(&layout.rgb_dims()), &device).unwrap()),
        depth: Some(Tensor::from_vec(depth, shape(&layout.depth_dims()), &device).unwrap()),
        audio: Some(Tensor::from_vec(audio, shape(&layout.audio_dims()), &device).unwrap()),
    }
}

/// A random target of `task`.
pub fn random_target(task: Task, perception: &PerceptionConfig, stream: &mut Pcg64Mcg) -> Target {
    let layout = &perception.observations;
    match task {
        Task::ImageGoal => Target::Image(
            (0..layout.rgb.height * layout.rgb.width * 3)
                .map(|_| stream.random())
                .collect(),
        ),
        Task::AudioGoal => Target::Audio(
            (0..layout.audio_values())
                .map(|_| stream.random_range(0.0..3.0))
                .collect(),
        ),
        Task::ObjectGoal => {
            Target::Object(ObjectCategory::ALL[stream.random_range(0..ObjectCategory::ALL.len())])
        }
        Task::Vln => {
            let language = perception.language;
            let length = stream.random_range(1..=language.instruction_tokens);
            Target::Language(
                (0..length)
                    .map(|_| stream.random_range(2..language.vocabulary_size as u32))
                    .collect(),
            )
        }
    }
}

/// Random targets for `tasks`, as tensors.
pub fn random_targets(
    tasks: &[Task],
    perception: &PerceptionConfig,
    seed: u64,
) -> (Vec<Target>, Targets) {
    let mut stream = Pcg64Mcg::seed_from_u64(seed);
    let targets: Vec<Target> = tasks
        .iter()
        .map(|&task| random_target(task, perception, &mut stream))
        .collect();
    let references: Vec<&Target> = targets.iter().collect();
    let tensors = Targets::from_targets(
        &references,
        &perception.observations,
        perception.language.instruction_tokens,
        &Device::Cpu,
    )
    .unwrap();
    (targets, tensors)
}

/// Random previous actions `[episodes, steps]`, [`NO_PREVIOUS_ACTION`] at step 0.
pub fn random_previous_actions(episodes: usize, steps: usize, seed: u64) -> Tensor {
    let mut stream = Pcg64Mcg::seed_from_u64(seed);
    let actions: Vec<u32> = (0..episodes * steps)
        .map(|index| {
            if index % steps == 0 {
                NO_PREVIOUS_ACTION
            } else {
                stream.random_range(0..13)
            }
        })
        .collect();
    Tensor::from_vec(actions, (episodes, steps), &Device::Cpu).unwrap()
}

/// The largest absolute difference between two tensors of the same shape.
pub fn max_difference(a: &Tensor, b: &Tensor) -> f32 {
    assert_eq!(a.dims(), b.dims());
    (a - b)
        .unwrap()
        .abs()
        .unwrap()
        .flatten_all()
        .unwrap()
        .max(0)
        .unwrap()
        .to_dtype(DType::F32)
        .unwrap()
        .to_scalar::<f32>()
        .unwrap()
}

/// Whole episodes of random inputs: observations `[episodes, steps, …]`, previous actions,
/// targets.
pub struct EpisodeData {
    pub tasks: Vec<Task>,
    pub observations: Observations,
    pub previous_actions: Tensor,
    pub host_targets: Vec<Target>,
    pub targets: Targets,
}

impl EpisodeData {
    /// Random episodes of `tasks`, `steps` long.
    pub fn random(perception: &PerceptionConfig, tasks: &[Task], steps: usize, seed: u64) -> Self {
        let (host_targets, targets) = random_targets(tasks, perception, seed);
        Self {
            tasks: tasks.to_vec(),
            observations: random_observations(
                &perception.observations,
                &[tasks.len(), steps],
                seed + 1,
            ),
            previous_actions: random_previous_actions(tasks.len(), steps, seed + 2),
            host_targets,
            targets,
        }
    }

    /// The first `steps` steps.
    pub fn truncated(&self, steps: usize) -> Self {
        let narrow =
            |tensor: &Option<Tensor>| tensor.as_ref().map(|t| t.narrow(1, 0, steps).unwrap());
        Self {
            tasks: self.tasks.clone(),
            observations: Observations {
                rgb: narrow(&self.observations.rgb),
                depth: narrow(&self.observations.depth),
                audio: narrow(&self.observations.audio),
            },
            previous_actions: self.previous_actions.narrow(1, 0, steps).unwrap(),
            host_targets: self.host_targets.clone(),
            targets: self.targets.clone(),
        }
    }

    /// Observations `[episodes, …]` of one step.
    pub fn step_observations(&self, step: usize) -> Observations {
        let pick = |tensor: &Option<Tensor>| {
            tensor.as_ref().map(|t| {
                t.narrow(1, step, 1)
                    .unwrap()
                    .squeeze(1)
                    .unwrap()
                    .contiguous()
                    .unwrap()
            })
        };
        Observations {
            rgb: pick(&self.observations.rgb),
            depth: pick(&self.observations.depth),
            audio: pick(&self.observations.audio),
        }
    }

    /// Previous actions `[episodes]` of one step.
    pub fn step_actions(&self, step: usize) -> Tensor {
        self.previous_actions
            .narrow(1, step, 1)
            .unwrap()
            .squeeze(1)
            .unwrap()
            .contiguous()
            .unwrap()
    }

    /// The episode inputs of the whole data.
    pub fn inputs(&self) -> crate::EpisodeInputs<'_> {
        crate::EpisodeInputs {
            tasks: &self.tasks,
            observations: &self.observations,
            previous_actions: &self.previous_actions,
            targets: &self.targets,
        }
    }
}

/// The outputs of every step of `data` run step by step through `model` (slot `b` = episode
/// `b`).
pub fn step_outputs(model: &crate::NavigationModel, data: &EpisodeData) -> Vec<PolicyOutput> {
    let (episodes, steps) = data.previous_actions.dims2().unwrap();
    let mut state = model.new_state(episodes);
    let slots: Vec<usize> = (0..episodes).collect();
    let no_targets = Targets::default();
    (0..steps)
        .map(|step| {
            let starts = vec![step == 0; episodes];
            let observations = data.step_observations(step);
            let actions = data.step_actions(step);
            model
                .step(
                    &mut state,
                    &crate::StepInputs {
                        slots: &slots,
                        tasks: &data.tasks,
                        episode_starts: &starts,
                        observations: &observations,
                        previous_actions: &actions,
                        targets: if step == 0 {
                            &data.targets
                        } else {
                            &no_targets
                        },
                    },
                )
                .unwrap()
        })
        .collect()
}

/// Checks that segments of `data`'s episodes — episode `b` from step `starts[b]` on, for the
/// steps left after the latest start — continuing the step path's history entries give the
/// step path's logits and values (to 1e-4), as a PPO update over a later rollout needs.
pub fn check_segments_continue_steps(
    model: &crate::NavigationModel,
    data: &EpisodeData,
    starts: &[usize],
) {
    let (episodes, steps) = data.previous_actions.dims2().unwrap();
    let outputs = step_outputs(model, data);
    let length = steps - starts.iter().max().unwrap();
    let stack_steps = |pick: &dyn Fn(&PolicyOutput) -> &Tensor, episode: usize, first: usize| {
        let rows: Vec<Tensor> = (first..first + length)
            .map(|step| pick(&outputs[step]).get(episode).unwrap())
            .collect();
        Tensor::stack(&rows, 0).unwrap()
    };
    let own = |tensor: &Tensor| -> Tensor {
        let rows: Vec<Tensor> = (0..episodes)
            .map(|episode| {
                tensor
                    .get(episode)
                    .unwrap()
                    .narrow(0, starts[episode], length)
                    .unwrap()
            })
            .collect();
        Tensor::stack(&rows, 0).unwrap()
    };
    let observations = Observations {
        rgb: data.observations.rgb.as_ref().map(own),
        depth: data.observations.depth.as_ref().map(own),
        audio: data.observations.audio.as_ref().map(own),
    };
    let previous_actions = own(&data.previous_actions);
    let earlier: Vec<Option<Tensor>> = (0..episodes)
        .map(|episode| {
            (starts[episode] > 0).then(|| {
                let rows: Vec<Tensor> = (0..starts[episode])
                    .map(|step| outputs[step].history_entries.get(episode).unwrap())
                    .collect();
                Tensor::stack(&rows, 0).unwrap()
            })
        })
        .collect();
    let segments = model
        .forward_segments(&crate::SegmentInputs {
            steps: crate::EpisodeInputs {
                tasks: &data.tasks,
                observations: &observations,
                previous_actions: &previous_actions,
                targets: &data.targets,
            },
            earlier: &earlier,
        })
        .unwrap();
    for (episode, &first) in starts.iter().enumerate() {
        let logits = stack_steps(&|output| &output.logits, episode, first);
        let values = stack_steps(&|output| &output.values, episode, first);
        let entries = stack_steps(&|output| &output.history_entries, episode, first);
        let segment = |tensor: &Tensor| tensor.get(episode).unwrap();
        assert!(max_difference(&segment(&segments.logits), &logits) <= 1e-4);
        assert!(max_difference(&segment(&segments.values), &values) <= 1e-4);
        assert!(max_difference(&segment(&segments.history_entries), &entries) <= 1e-4);
    }
}

/// Runs `data` step by step through `model` (slot `b` = episode `b`), stacking the outputs to
/// `[episodes, steps, …]`.
pub fn step_by_step(model: &crate::NavigationModel, data: &EpisodeData) -> (Tensor, Tensor) {
    let outputs = step_outputs(model, data);
    let logits: Vec<Tensor> = outputs.iter().map(|output| output.logits.clone()).collect();
    let values: Vec<Tensor> = outputs.iter().map(|output| output.values.clone()).collect();
    (
        Tensor::stack(&logits, 1).unwrap(),
        Tensor::stack(&values, 1).unwrap(),
    )
}
