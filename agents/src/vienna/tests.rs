use candle_core::{D, Device, Tensor};
use vxn_components::Task;

use super::*;
use crate::inputs::Targets;
use crate::perception::{Modalities, PerceptionConfig, TargetEmbeddingVariant};
use crate::test_support::{
    EpisodeData, check_segments_continue_steps, max_difference, step_by_step, tiny_vienna,
};
use crate::{ModelConfig, NavigationModel, Network, Preset, StepInputs};

fn build(config: ViennaConfig, seed: u64) -> NavigationModel {
    NavigationModel::new(ModelConfig::Vienna(config), seed, &Device::Cpu).unwrap()
}

fn vienna(model: &NavigationModel) -> &Vienna {
    match model.network() {
        Network::Vienna(vienna) => vienna,
        Network::Seq2Seq(_) => unreachable!("built as VIENNA"),
    }
}

const MIXED: [Task; 5] = [
    Task::Vln,
    Task::ImageGoal,
    Task::AudioGoal,
    Task::ObjectGoal,
    Task::Vln,
];

#[test]
fn every_module_gives_its_documented_shape_for_mixed_tasks() {
    let config = tiny_vienna();
    let model = build(config.clone(), 1);
    let network = vienna(&model);
    let steps = 3;
    let data = EpisodeData::random(&config.perception, &MIXED, steps, 2);
    let (episodes, rows, d) = (MIXED.len(), MIXED.len() * steps, 16);
    let n = config.target_queries;

    let features = network
        .intra_modal_encoders
        .forward(&data.observations, rows)
        .unwrap();
    for stream in features.streams() {
        assert_eq!(stream.dims(), [rows, 12, d]);
    }
    assert_eq!(features.streams().len(), 3);
    let embedding = network
        .target_parser
        .embed_targets(&data.targets, &network.intra_modal_encoders)
        .unwrap();
    let target_tokens = config.perception.target_tokens();
    assert_eq!(target_tokens, 12, "max(N_I = 4, N_A = 12, 1, N_L = 6)");
    assert_eq!(embedding.tokens.dims(), [episodes, 4 * target_tokens, d]);
    assert_eq!(embedding.mean.dims(), [episodes, d]);
    let target = embedding.mean.repeat((steps, 1)).unwrap();
    let attended = network
        .target_guided_cross_modal_encoder
        .forward(&target, &features)
        .unwrap();
    assert_eq!(attended.dims(), [rows, 3, d]);
    let observation = network.multisensory_integration.forward(&attended).unwrap();
    assert_eq!(observation.dims(), [rows, 3, d]);
    let step_numbers: Vec<usize> = (0..rows).map(|row| row % steps).collect();
    let tokens = network
        .navigation_token
        .forward(
            &observation,
            &data.previous_actions.flatten_all().unwrap(),
            &step_numbers,
        )
        .unwrap();
    assert_eq!(tokens.dims(), [rows, d]);
    let history = network
        .episodic_history_encoder
        .forward(&tokens.reshape((episodes, steps, d)).unwrap())
        .unwrap();
    assert_eq!(history.dims(), [episodes, steps, d]);
    let normalised = network
        .target_parser
        .normalise_targets(&embedding.tokens)
        .unwrap();
    let queries = network
        .target_parser
        .forward(&history, &normalised)
        .unwrap();
    assert_eq!(queries.dims(), [episodes, steps, n, d]);
    let context = network
        .multitask_planner
        .forward(&queries, &history, &MIXED)
        .unwrap();
    assert_eq!(context.dims(), [episodes, steps, n, d]);
    let context_mean = context.mean(2).unwrap().reshape((rows, d)).unwrap();
    assert_eq!(
        network
            .action_head
            .forward(&context_mean, &features)
            .unwrap()
            .dims(),
        [rows, 13]
    );
    assert_eq!(
        network.value_head.forward(&context_mean).unwrap().dims(),
        [rows]
    );

    let output = model.forward_episodes(&data.inputs()).unwrap();
    assert_eq!(output.logits.dims(), [episodes, steps, 13]);
    assert_eq!(output.values.dims(), [episodes, steps]);
}

#[test]
fn appending_future_steps_leaves_earlier_outputs_unchanged() {
    let config = tiny_vienna();
    let model = build(config.clone(), 3);
    let long = EpisodeData::random(&config.perception, &MIXED, 9, 4);
    let short = long.truncated(5);
    let long_output = model.forward_episodes(&long.inputs()).unwrap();
    let short_output = model.forward_episodes(&short.inputs()).unwrap();
    let early_logits = long_output.logits.narrow(1, 0, 5).unwrap();
    let early_values = long_output.values.narrow(1, 0, 5).unwrap();
    let logit_change = max_difference(&early_logits, &short_output.logits);
    let value_change = max_difference(&early_values, &short_output.values);
    assert!(logit_change <= 1e-5, "logits changed by {logit_change}");
    assert!(value_change <= 1e-5, "values changed by {value_change}");
}

#[test]
fn incremental_steps_equal_the_full_sequence_over_forty_steps() {
    let config = tiny_vienna();
    let model = build(config.clone(), 5);
    let data = EpisodeData::random(&config.perception, &Task::ALL, 40, 6);
    let full = model.forward_episodes(&data.inputs()).unwrap();
    let (logits, values) = step_by_step(&model, &data);
    let logit_error = max_difference(&full.logits, &logits);
    let value_error = max_difference(&full.values, &values);
    eprintln!("incremental vs full: logits {logit_error:e}, values {value_error:e}");
    assert!(logit_error <= 1e-4, "logits differ by {logit_error}");
    assert!(value_error <= 1e-4, "values differ by {value_error}");
}

/// A PPO update sees episodes that began in an earlier rollout as segments continuing the
/// navigation tokens the rollout stored; they must give the rollout's outputs.
#[test]
fn segments_continuing_stored_tokens_equal_the_step_path() {
    let config = tiny_vienna();
    let model = build(config.clone(), 15);
    let data = EpisodeData::random(&config.perception, &Task::ALL, 14, 16);
    check_segments_continue_steps(&model, &data, &[0, 5, 9, 3]);
}

#[test]
fn a_slot_whose_episode_resets_forgets_the_previous_one() {
    let config = tiny_vienna();
    let model = build(config.clone(), 7);
    // Slot 0 runs one 9-step episode; slot 1 runs 4 steps of one episode, then a new one of
    // another task for 5 steps.
    let long = EpisodeData::random(&config.perception, &[Task::ObjectGoal], 9, 8);
    let first = EpisodeData::random(&config.perception, &[Task::Vln], 4, 9);
    let second = EpisodeData::random(&config.perception, &[Task::AudioGoal], 5, 10);
    let mut state = model.new_state(2);
    let mut second_logits = Vec::new();
    let mut long_logits = Vec::new();
    for step in 0..9 {
        let (episode, local_step) = if step < 4 {
            (&first, step)
        } else {
            (&second, step - 4)
        };
        let observations = [
            long.step_observations(step),
            episode.step_observations(local_step),
        ];
        let joined = crate::inputs::Observations {
            rgb: Some(
                Tensor::cat(
                    &[
                        observations[0].rgb.clone().unwrap(),
                        observations[1].rgb.clone().unwrap(),
                    ],
                    0,
                )
                .unwrap(),
            ),
            depth: Some(
                Tensor::cat(
                    &[
                        observations[0].depth.clone().unwrap(),
                        observations[1].depth.clone().unwrap(),
                    ],
                    0,
                )
                .unwrap(),
            ),
            audio: Some(
                Tensor::cat(
                    &[
                        observations[0].audio.clone().unwrap(),
                        observations[1].audio.clone().unwrap(),
                    ],
                    0,
                )
                .unwrap(),
            ),
        };
        let actions = Tensor::cat(
            &[long.step_actions(step), episode.step_actions(local_step)],
            0,
        )
        .unwrap();
        let starts = [step == 0, local_step == 0];
        let mut starting_targets = Vec::new();
        if starts[0] {
            starting_targets.push(&long.host_targets[0]);
        }
        if starts[1] {
            starting_targets.push(&episode.host_targets[0]);
        }
        let targets = Targets::from_targets(
            &starting_targets,
            &config.perception.observations,
            config.perception.language.instruction_tokens,
            &Device::Cpu,
        )
        .unwrap();
        let output = model
            .step(
                &mut state,
                &StepInputs {
                    slots: &[0, 1],
                    tasks: &[Task::ObjectGoal, episode.tasks[0]],
                    episode_starts: &starts,
                    observations: &joined,
                    previous_actions: &actions,
                    targets: &targets,
                },
            )
            .unwrap();
        long_logits.push(output.logits.get(0).unwrap());
        if step >= 4 {
            second_logits.push(output.logits.get(1).unwrap());
        }
    }
    let full_second = model.forward_episodes(&second.inputs()).unwrap();
    let full_long = model.forward_episodes(&long.inputs()).unwrap();
    let second_logits = Tensor::stack(&second_logits, 0)
        .unwrap()
        .unsqueeze(0)
        .unwrap();
    let long_logits = Tensor::stack(&long_logits, 0)
        .unwrap()
        .unsqueeze(0)
        .unwrap();
    let second_error = max_difference(&full_second.logits, &second_logits);
    let long_error = max_difference(&full_long.logits, &long_logits);
    assert!(
        second_error <= 1e-4,
        "the second episode differs by {second_error}"
    );
    assert!(
        long_error <= 1e-4,
        "the long episode differs by {long_error}"
    );
}

#[test]
fn changing_another_tasks_private_layers_leaves_this_tasks_logits_unchanged() {
    let config = tiny_vienna();
    let model = build(config.clone(), 11);
    let data = EpisodeData::random(&config.perception, &MIXED, 4, 12);
    let before = model.forward_episodes(&data.inputs()).unwrap().logits;
    let (_, stepped_before) = (0, step_by_step(&model, &data).0);
    let mut perturbed = 0;
    for (name, var) in model.variables() {
        if name.starts_with("multitask_planner.private.object_goal.") {
            let noise = (var.as_tensor().randn_like(0.0, 0.5).unwrap() + var.as_tensor()).unwrap();
            var.set(&noise).unwrap();
            perturbed += 1;
        }
    }
    assert!(perturbed > 0);
    let after = model.forward_episodes(&data.inputs()).unwrap().logits;
    let stepped_after = step_by_step(&model, &data).0;
    for (row, task) in MIXED.iter().enumerate() {
        let change = max_difference(&before.get(row).unwrap(), &after.get(row).unwrap());
        let stepped_change = max_difference(
            &stepped_before.get(row).unwrap(),
            &stepped_after.get(row).unwrap(),
        );
        if *task == Task::ObjectGoal {
            assert!(
                change > 1e-3 && stepped_change > 1e-3,
                "{task:?} must change"
            );
        } else {
            assert_eq!(change, 0.0, "{task:?} changed by {change}");
            assert_eq!(stepped_change, 0.0, "{task:?} changed by {stepped_change}");
        }
    }
}

#[test]
fn absent_targets_are_zero_in_the_augmented_target_embedding() {
    let config = tiny_vienna();
    let model = build(config.clone(), 13);
    let network = vienna(&model);
    let data = EpisodeData::random(&config.perception, &MIXED, 1, 14);
    let encoder = network.target_parser.description();
    let padded = encoder
        .padded_targets(&data.targets, &network.intra_modal_encoders)
        .unwrap();
    let embedding = encoder
        .forward(&data.targets, &network.intra_modal_encoders)
        .unwrap();
    let target_tokens = config.perception.target_tokens();
    for (task_index, task) in Task::ALL.iter().enumerate() {
        let section = embedding
            .tokens
            .narrow(1, task_index * target_tokens, target_tokens)
            .unwrap();
        let task_embedding = encoder.task_embeddings().get(task_index).unwrap();
        for (row, row_task) in MIXED.iter().enumerate() {
            let own = padded[task_index].get(row).unwrap();
            let without_embedding = section
                .get(row)
                .unwrap()
                .broadcast_sub(&task_embedding)
                .unwrap();
            let magnitude = own
                .abs()
                .unwrap()
                .max_all()
                .unwrap()
                .to_scalar::<f32>()
                .unwrap();
            let zero = own.zeros_like().unwrap();
            if row_task == task {
                assert!(magnitude > 0.0, "row {row}'s own {task:?} target is empty");
            } else {
                assert_eq!(magnitude, 0.0, "row {row} has a {task:?} target");
                assert_eq!(max_difference(&without_embedding, &zero), 0.0);
            }
        }
    }
    // g = avg(G).
    let mean = embedding.tokens.mean(1).unwrap();
    assert!(max_difference(&mean, &embedding.mean) <= 1e-6);
}

#[test]
fn the_episodic_variants_keep_one_task_section() {
    for variant in [
        TargetEmbeddingVariant::EpisodicTarget,
        TargetEmbeddingVariant::EpisodicTargetWithTaskEmbedding,
    ] {
        let mut config = tiny_vienna();
        config.perception.target_description = variant;
        let model = build(config.clone(), 15);
        let network = vienna(&model);
        let data = EpisodeData::random(&config.perception, &MIXED, 2, 16);
        let encoder = network.target_parser.description();
        let embedding = encoder
            .forward(&data.targets, &network.intra_modal_encoders)
            .unwrap();
        let padded = encoder
            .padded_targets(&data.targets, &network.intra_modal_encoders)
            .unwrap();
        assert_eq!(
            embedding.tokens.dims()[1],
            config.perception.target_tokens()
        );
        for (row, task) in MIXED.iter().enumerate() {
            let own = padded[task.index()].get(row).unwrap();
            let expected = match variant {
                TargetEmbeddingVariant::EpisodicTarget => own,
                _ => own
                    .broadcast_add(&encoder.task_embeddings().get(task.index()).unwrap())
                    .unwrap(),
            };
            assert_eq!(
                max_difference(&embedding.tokens.get(row).unwrap(), &expected),
                0.0
            );
        }
        assert_eq!(
            model
                .forward_episodes(&data.inputs())
                .unwrap()
                .logits
                .dims(),
            [5, 2, 13]
        );
    }
}

#[test]
fn stop_scores_the_zero_embedding_and_moves_score_their_sub_views() {
    let config = tiny_vienna();
    let model = build(config.clone(), 17);
    let network = vienna(&model);
    let data = EpisodeData::random(&config.perception, &MIXED, 3, 18);
    let logits = model.forward_episodes(&data.inputs()).unwrap().logits;
    let stop = logits.narrow(D::Minus1, 12, 1).unwrap();
    assert_eq!(max_difference(&stop, &stop.zeros_like().unwrap()), 0.0);
    // A move's logit is avg(C) W^p b_i with b_i = [v_i, d_i, h_i].
    let features = network
        .intra_modal_encoders
        .forward(&data.observations, 15)
        .unwrap();
    let context = Tensor::randn(0f32, 1.0, (15, 16), &Device::Cpu).unwrap();
    let scores = network.action_head.forward(&context, &features).unwrap();
    let weight = model
        .variables()
        .into_iter()
        .find(|(name, _)| name == "action_head.projection.weight")
        .unwrap()
        .1;
    let projected =
        (context.matmul(&weight.as_tensor().t().unwrap()).unwrap() / 48f64.sqrt()).unwrap();
    let sub_views = Tensor::cat(&features.streams(), 2).unwrap();
    let expected = sub_views
        .matmul(&projected.unsqueeze(2).unwrap())
        .unwrap()
        .squeeze(2)
        .unwrap();
    assert!(max_difference(&scores.narrow(1, 0, 12).unwrap(), &expected) <= 1e-4);
}

#[test]
fn every_ablation_builds_and_runs() {
    let data_tasks = [Task::Vln, Task::AudioGoal];
    let mut configs = Vec::new();
    for shared in [0, 3] {
        let mut config = tiny_vienna();
        config.shared_planner_layers = shared;
        configs.push(config);
    }
    for modalities in [
        Modalities {
            rgb: true,
            depth: true,
            audio: false,
        },
        Modalities {
            rgb: false,
            depth: false,
            audio: true,
        },
    ] {
        let mut config = tiny_vienna();
        config.perception.modalities = modalities;
        configs.push(config);
    }
    let mut single_query = tiny_vienna();
    single_query.target_queries = 1;
    configs.push(single_query);
    for config in configs {
        let model = build(config.clone(), 19);
        let data = EpisodeData::random(&config.perception, &data_tasks, 3, 20);
        let full = model.forward_episodes(&data.inputs()).unwrap();
        let (logits, _) = step_by_step(&model, &data);
        let error = max_difference(&full.logits, &logits);
        assert!(error <= 1e-4, "{error} for {config:?}");
    }
}

#[test]
fn a_single_task_model_refuses_other_tasks() {
    let config = tiny_vienna().single_task(Task::Vln);
    let model = build(config.clone(), 21);
    let data = EpisodeData::random(&config.perception, &[Task::ImageGoal], 2, 22);
    let error = model
        .forward_episodes(&data.inputs())
        .unwrap_err()
        .to_string();
    assert!(error.contains("image_goal"), "{error}");
    let vln = EpisodeData::random(&config.perception, &[Task::Vln], 2, 23);
    assert!(model.forward_episodes(&vln.inputs()).is_ok());
}

#[test]
fn the_same_seed_gives_the_same_weights() {
    let first = build(tiny_vienna(), 25);
    let second = build(tiny_vienna(), 25);
    let third = build(tiny_vienna(), 26);
    let weights = |model: &NavigationModel| -> Vec<Vec<f32>> {
        model
            .variables()
            .iter()
            .map(|(_, var)| var.as_tensor().flatten_all().unwrap().to_vec1().unwrap())
            .collect()
    };
    assert_eq!(weights(&first), weights(&second));
    assert_ne!(weights(&first), weights(&third));
}

#[test]
fn configs_round_trip_through_json_and_bad_ones_are_refused() {
    for config in Preset::ALL
        .map(ViennaConfig::preset)
        .into_iter()
        .chain([tiny_vienna()])
    {
        let wrapped = ModelConfig::Vienna(config);
        let text = serde_json::to_string(&wrapped).unwrap();
        assert_eq!(serde_json::from_str::<ModelConfig>(&text).unwrap(), wrapped);
        wrapped.validate().unwrap();
    }
    let mut odd_heads = tiny_vienna();
    odd_heads.attention_heads = 3;
    let mut too_shared = tiny_vienna();
    too_shared.shared_planner_layers = 4;
    let mut nothing_on = tiny_vienna();
    nothing_on.perception.modalities = Modalities {
        rgb: false,
        depth: false,
        audio: false,
    };
    let mut tiny_image = tiny_vienna();
    tiny_image.perception.observations.rgb = crate::inputs::ImageSize::square(1);
    for (config, expected) in [
        (odd_heads, "heads"),
        (too_shared, "shared"),
        (nothing_on, "modality"),
        (tiny_image, "visual encoder"),
    ] {
        let error = config.validate().unwrap_err().to_string();
        assert!(error.contains(expected), "{error}");
    }
}

/// An imitation set like recorded oracle actions: in each step every sub-view shows a wall at
/// some depth; the label is the deepest sub-view, or STOP where every wall is near.
fn imitation_set(
    perception: &PerceptionConfig,
    episodes: usize,
    steps: usize,
    seed: u64,
) -> (EpisodeData, Vec<u32>) {
    use rand::{RngExt, SeedableRng};
    let mut stream = rand_pcg::Pcg64Mcg::seed_from_u64(seed);
    let tasks: Vec<Task> = (0..episodes)
        .map(|episode| Task::ALL[episode % 4])
        .collect();
    let mut data = EpisodeData::random(perception, &tasks, steps, seed);
    let layout = perception.observations;
    let pixels = layout.depth.height * layout.depth.width;
    let mut depth = Vec::with_capacity(episodes * steps * 12 * pixels);
    let mut labels = Vec::with_capacity(episodes * steps);
    for _ in 0..episodes * steps {
        let near = stream.random_range(0.0..1.0) < 0.2;
        let walls: Vec<f32> = (0..12)
            .map(|_| {
                if near {
                    stream.random_range(0.3..1.5)
                } else {
                    stream.random_range(0.3..9.5)
                }
            })
            .collect();
        let deepest = (0..12)
            .max_by(|&a, &b| walls[a].total_cmp(&walls[b]))
            .unwrap();
        labels.push(if walls[deepest] < 2.0 {
            12
        } else {
            deepest as u32
        });
        for wall in walls {
            depth.extend((0..pixels).map(|_| wall + stream.random_range(-0.1..0.1)));
        }
    }
    data.observations.depth = Some(
        Tensor::from_vec(
            depth,
            (episodes, steps, 12, layout.depth.height, layout.depth.width),
            &Device::Cpu,
        )
        .unwrap(),
    );
    let previous: Vec<u32> = (0..episodes * steps)
        .map(|index| {
            if index % steps == 0 {
                crate::inputs::NO_PREVIOUS_ACTION
            } else {
                labels[index - 1]
            }
        })
        .collect();
    data.previous_actions = Tensor::from_vec(previous, (episodes, steps), &Device::Cpu).unwrap();
    (data, labels)
}

#[test]
fn cpu_small_fits_a_small_imitation_set_with_gradients_in_every_parameter() {
    use candle_nn::Optimizer;
    let config = ViennaConfig::cpu_small();
    let model = build(config.clone(), 61);
    let (episodes, steps) = (16, 8);
    let (data, labels) = imitation_set(&config.perception, episodes, steps, 62);
    let labels_tensor = Tensor::new(labels.as_slice(), &Device::Cpu).unwrap();
    let value_targets = labels_tensor
        .eq(12u32)
        .unwrap()
        .to_dtype(candle_core::DType::F32)
        .unwrap();
    let variables = model.trainable_variables();
    let mut optimiser = candle_nn::AdamW::new(
        variables.iter().map(|(_, var)| var.clone()).collect(),
        candle_nn::ParamsAdamW {
            lr: 1e-3,
            ..Default::default()
        },
    )
    .unwrap();
    let mut accuracy = 0.0;
    let started = std::time::Instant::now();
    for update in 0..200 {
        let output = model.forward_episodes(&data.inputs()).unwrap();
        let logits = output.logits.reshape((episodes * steps, 13)).unwrap();
        let predicted = logits.argmax(1).unwrap().to_vec1::<u32>().unwrap();
        accuracy = predicted
            .iter()
            .zip(&labels)
            .filter(|(p, l)| p == l)
            .count() as f32
            / labels.len() as f32;
        if accuracy >= 0.9 {
            eprintln!(
                "{accuracy} after {update} updates in {:?}",
                started.elapsed()
            );
            break;
        }
        let values = output.values.flatten_all().unwrap();
        let loss = (candle_nn::loss::cross_entropy(&logits, &labels_tensor).unwrap()
            + (candle_nn::loss::mse(&values, &value_targets).unwrap() * 0.1).unwrap())
        .unwrap();
        let gradients = loss.backward().unwrap();
        if update == 0 {
            for (name, var) in &variables {
                let largest = gradients
                    .get(var)
                    .unwrap_or_else(|| panic!("no gradient reaches {name}"))
                    .abs()
                    .unwrap()
                    .max_all()
                    .unwrap()
                    .to_scalar::<f32>()
                    .unwrap();
                assert!(largest > 0.0, "the gradient of {name} is zero");
            }
        }
        optimiser.step(&gradients).unwrap();
        if update % 10 == 0 {
            eprintln!(
                "update {update}: loss {} accuracy {accuracy} {:?}",
                loss.to_scalar::<f32>().unwrap(),
                started.elapsed()
            );
        }
    }
    assert!(accuracy >= 0.9, "training accuracy {accuracy}");
}
