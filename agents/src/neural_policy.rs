use candle_core::Tensor;
use vxn_components::{Action, Task};

use crate::architecture::Architecture;
use crate::inputs::{NO_PREVIOUS_ACTION, Observations, StepInputs, Target, Targets};
use crate::model::{ModelState, NavigationModel};
use crate::policy::SlotObservations;
use crate::vienna::ModuleTimings;
use crate::{AgentError, AgentResult, NonFiniteOutputs, Policy, PolicyBatch, PolicyOutput};

/// A learned policy acting greedily (argmax, as the paper tests): one multitask model for every
/// task, or one single-task model per task, each with its per-slot memory. Every step is one
/// batched forward per model over the active slots it serves.
pub struct NeuralPolicy {
    name: &'static str,
    members: Vec<Member>,
    /// The action each slot took last, [`NO_PREVIOUS_ACTION`] before its first.
    previous_actions: Vec<u32>,
    /// NaN or infinite outputs of every step so far.
    non_finite_outputs: NonFiniteOutputs,
}

struct Member {
    model: NavigationModel,
    state: ModelState,
}

impl NeuralPolicy {
    /// One model for every task it serves (MT), over `slots` slots.
    pub fn multitask(model: NavigationModel, slots: usize) -> Self {
        let name = match model.config().architecture() {
            Architecture::Vienna => "vienna_mt",
            Architecture::Seq2Seq => "seq2seq_mt",
        };
        Self::from_members(name, vec![model], slots)
    }

    /// One model per task (ST): each model must serve exactly one task, all distinct.
    pub fn single_task(models: Vec<NavigationModel>, slots: usize) -> AgentResult<Self> {
        let mut tasks: Vec<Task> = Vec::new();
        for model in &models {
            match model.tasks() {
                [task] if !tasks.contains(task) => tasks.push(*task),
                served => {
                    return Err(AgentError::Config(format!(
                        "single-task policies need one model per task; a model serves {served:?}"
                    )));
                }
            }
        }
        let architectures: Vec<Architecture> =
            models.iter().map(|m| m.config().architecture()).collect();
        let name = match architectures.first() {
            Some(&first) if architectures.iter().all(|&other| other == first) => match first {
                Architecture::Vienna => "vienna_st",
                Architecture::Seq2Seq => "seq2seq_st",
            },
            _ => {
                return Err(AgentError::Config(
                    "single-task policies need models of one architecture".into(),
                ));
            }
        };
        Ok(Self::from_members(name, models, slots))
    }

    /// `error` as this policy's failure to act.
    fn cannot_act(&self, error: AgentError) -> AgentError {
        AgentError::Act {
            policy: self.name,
            source: Box::new(error),
        }
    }

    fn from_members(name: &'static str, models: Vec<NavigationModel>, slots: usize) -> Self {
        let members = models
            .into_iter()
            .map(|model| Member {
                state: model.new_state(slots),
                model,
            })
            .collect();
        Self {
            name,
            members,
            previous_actions: vec![NO_PREVIOUS_ACTION; slots],
            non_finite_outputs: NonFiniteOutputs::default(),
        }
    }

    /// A policy from checkpoints ([`NavigationModel::save`]): one checkpoint is one model for
    /// the tasks it serves; several are single-task models, one per task.
    pub fn load(
        checkpoints: &[impl AsRef<std::path::Path>],
        slots: usize,
        device: &candle_core::Device,
    ) -> AgentResult<Self> {
        let models = checkpoints
            .iter()
            .map(|path| NavigationModel::load(path, device))
            .collect::<AgentResult<Vec<_>>>()?;
        match <[NavigationModel; 1]>::try_from(models) {
            Ok([model]) => Ok(Self::multitask(model, slots)),
            Err(models) => Self::single_task(models, slots),
        }
    }

    /// VIENNA's time per module summed over the policy's models and steps so far.
    pub fn timings(&self) -> ModuleTimings {
        let mut total = ModuleTimings::default();
        for timings in self
            .members
            .iter()
            .filter_map(|member| member.state.timings())
        {
            total.add(timings);
        }
        total
    }

    /// Greedy actions for the active slots of `batch`.
    fn act_greedily(
        &mut self,
        batch: &PolicyBatch,
        observations: &SlotObservations,
        actions: &mut [Action],
    ) -> AgentResult<()> {
        let slots = self.previous_actions.len();
        if batch.tasks.len() != slots
            || actions.len() != slots
            || observations.targets.len() != slots
        {
            return Err(AgentError::Input(format!(
                "a batch of {} slots, {} actions and {} targets for a policy of {slots} slots",
                batch.tasks.len(),
                actions.len(),
                observations.targets.len()
            )));
        }
        for member in &mut self.members {
            let served = member.model.tasks().to_vec();
            let rows: Vec<usize> = (0..slots)
                .filter(|&slot| batch.active[slot] && served.contains(&batch.tasks[slot]))
                .collect();
            if rows.is_empty() {
                continue;
            }
            let output = step_rows(
                &member.model,
                &mut member.state,
                &rows,
                batch,
                observations,
                &self.previous_actions,
            )?;
            self.non_finite_outputs.add(output.non_finite_counts()?);
            let chosen = output.logits.argmax(1)?.to_vec1::<u32>()?;
            for (&slot, action) in rows.iter().zip(chosen) {
                actions[slot] = Action(action as u8);
                self.previous_actions[slot] = action;
            }
        }
        if let Some(slot) = (0..slots).find(|&slot| {
            batch.active[slot]
                && !self
                    .members
                    .iter()
                    .any(|member| member.model.tasks().contains(&batch.tasks[slot]))
        }) {
            return Err(AgentError::Input(format!(
                "slot {slot} runs a {} episode, which no model of this policy serves",
                batch.tasks[slot].name()
            )));
        }
        Ok(())
    }
}

/// One batched step of `model` with its per-slot `state` over `rows` (slot indices, each
/// continuing its slot's episode or starting one where the batch says so), reading the rows'
/// observations and the targets of starting rows; `previous_actions` holds every slot's last
/// action.
pub(crate) fn step_rows(
    model: &NavigationModel,
    state: &mut ModelState,
    rows: &[usize],
    batch: &PolicyBatch,
    observations: &SlotObservations,
    previous_actions: &[u32],
) -> AgentResult<PolicyOutput> {
    let layout = *model.observation_layout();
    let slots = previous_actions.len();
    let device = model.device().clone();
    let modalities = model.config().perception().modalities;
    let rgb = observations.rgb.filter(|_| modalities.rgb);
    let rgb = select_rows(rgb, layout.rgb_values(), rows, slots)?;
    let depth = observations.depth.filter(|_| modalities.depth);
    let depth = select_rows(depth, layout.depth_values(), rows, slots)?;
    let audio = observations.audio.filter(|_| modalities.audio);
    let audio = select_rows(audio, layout.audio_values(), rows, slots)?;
    let inputs = Observations::from_slices(
        &layout,
        rows.len(),
        rgb.as_deref(),
        depth.as_deref(),
        audio.as_deref(),
        &device,
    )?;
    let tasks: Vec<Task> = rows.iter().map(|&slot| batch.tasks[slot]).collect();
    let starts: Vec<bool> = rows
        .iter()
        .map(|&slot| batch.episode_starts[slot])
        .collect();
    let instruction_tokens = model.config().perception().language.instruction_tokens;
    let starting_targets: Vec<&Target> = rows
        .iter()
        .filter(|&&slot| batch.episode_starts[slot])
        .map(|&slot| &observations.targets[slot])
        .collect();
    let targets = Targets::from_targets(&starting_targets, &layout, instruction_tokens, &device)?;
    let previous: Vec<u32> = rows
        .iter()
        .map(|&slot| {
            if batch.episode_starts[slot] {
                NO_PREVIOUS_ACTION
            } else {
                previous_actions[slot]
            }
        })
        .collect();
    let previous = Tensor::new(previous.as_slice(), &device)?;
    model.step(
        state,
        &StepInputs {
            slots: rows,
            tasks: &tasks,
            episode_starts: &starts,
            observations: &inputs,
            previous_actions: &previous,
            targets: &targets,
        },
    )
}

/// The rows `rows` of a `[slots, per_row]` buffer: borrowed whole when every slot is a row,
/// copied otherwise.
fn select_rows<'a, T: Copy>(
    values: Option<&'a [T]>,
    per_row: usize,
    rows: &[usize],
    slots: usize,
) -> AgentResult<Option<std::borrow::Cow<'a, [T]>>>
where
    [T]: ToOwned<Owned = Vec<T>>,
{
    let Some(values) = values else {
        return Ok(None);
    };
    if values.len() != slots * per_row {
        return Err(AgentError::Input(format!(
            "an observation buffer of {} values for {slots} slots of {per_row}",
            values.len()
        )));
    }
    if rows.len() == slots {
        return Ok(Some(std::borrow::Cow::Borrowed(values)));
    }
    let mut selected = Vec::with_capacity(rows.len() * per_row);
    for &slot in rows {
        selected.extend_from_slice(&values[slot * per_row..(slot + 1) * per_row]);
    }
    Ok(Some(std::borrow::Cow::Owned(selected)))
}

impl Policy for NeuralPolicy {
    fn name(&self) -> &'static str {
        self.name
    }

    fn needs_observations(&self) -> bool {
        true
    }

    fn module_timings(&self) -> Option<ModuleTimings> {
        Some(self.timings())
    }

    fn non_finite_outputs(&self) -> Option<NonFiniteOutputs> {
        Some(self.non_finite_outputs)
    }

    fn memory_bytes(&self) -> Option<usize> {
        Some(
            self.members
                .iter()
                .map(|member| member.state.memory_bytes())
                .sum(),
        )
    }

    fn act(&mut self, _batch: &PolicyBatch, _actions: &mut [Action]) -> AgentResult<()> {
        Err(self.cannot_act(AgentError::Input(
            "it reads observations: call act_observing".into(),
        )))
    }

    fn act_observing(
        &mut self,
        batch: &PolicyBatch,
        observations: &SlotObservations,
        actions: &mut [Action],
    ) -> AgentResult<()> {
        self.act_greedily(batch, observations, actions)
            .map_err(|error| self.cannot_act(error))
    }
}

#[cfg(test)]
mod tests {
    use candle_core::Device;
    use rand::{RngExt, SeedableRng};
    use rand_pcg::Pcg64Mcg;

    use super::*;
    use crate::test_support::{random_target, tiny_vienna};
    use crate::{ModelConfig, NavigationModel};

    const TASKS: [Task; 6] = [
        Task::Vln,
        Task::ImageGoal,
        Task::AudioGoal,
        Task::ObjectGoal,
        Task::Vln,
        Task::ImageGoal,
    ];

    /// Host observation buffers of `slots` slots.
    fn buffers(
        model: &NavigationModel,
        slots: usize,
        stream: &mut Pcg64Mcg,
    ) -> (Vec<u8>, Vec<f32>, Vec<f32>) {
        let layout = model.observation_layout();
        (
            (0..slots * layout.rgb_values())
                .map(|_| stream.random())
                .collect(),
            (0..slots * layout.depth_values())
                .map(|_| stream.random_range(0.0..10.0))
                .collect(),
            (0..slots * layout.audio_values())
                .map(|_| stream.random_range(0.0..3.0))
                .collect(),
        )
    }

    /// Runs `policy` for a few steps with slot 2 idle at step 1 and slot 4 restarting at step 2;
    /// returns the actions of every step.
    fn run(policy: &mut NeuralPolicy, model: &NavigationModel) -> Vec<Vec<Action>> {
        let mut stream = Pcg64Mcg::seed_from_u64(71);
        let perception = model.config().perception().clone();
        let targets: Vec<Target> = TASKS
            .iter()
            .map(|&task| random_target(task, &perception, &mut stream))
            .collect();
        let mut all = Vec::new();
        for step in 0..4 {
            let (rgb, depth, audio) = buffers(model, TASKS.len(), &mut stream);
            let starts: Vec<bool> = (0..TASKS.len())
                .map(|slot| step == 0 || (slot == 4 && step == 2))
                .collect();
            let active: Vec<bool> = (0..TASKS.len())
                .map(|slot| !(slot == 2 && step == 1))
                .collect();
            let batch = PolicyBatch {
                tasks: &TASKS,
                episode_starts: &starts,
                active: &active,
                oracle_hints: None,
            };
            let observations = SlotObservations {
                rgb: Some(&rgb),
                depth: Some(&depth),
                audio: Some(&audio),
                targets: &targets,
            };
            let mut actions = vec![Action::STOP; TASKS.len()];
            policy
                .act_observing(&batch, &observations, &mut actions)
                .unwrap();
            all.push(actions);
        }
        all
    }

    #[test]
    fn a_multitask_policy_acts_for_active_slots_and_repeats_itself() {
        let model =
            || NavigationModel::new(ModelConfig::Vienna(tiny_vienna()), 72, &Device::Cpu).unwrap();
        let reference = model();
        let mut policy = NeuralPolicy::multitask(model(), TASKS.len());
        assert!(policy.needs_observations());
        assert_eq!(policy.name(), "vienna_mt");
        let first = run(&mut policy, &reference);
        let mut again = NeuralPolicy::multitask(model(), TASKS.len());
        assert_eq!(run(&mut again, &reference), first);
        // An idle slot keeps the action it had.
        assert_eq!(first[1][2], Action::STOP);
    }

    #[test]
    fn a_policy_on_finite_observations_counts_no_non_finite_outputs() {
        let model =
            || NavigationModel::new(ModelConfig::Vienna(tiny_vienna()), 73, &Device::Cpu).unwrap();
        let reference = model();
        let mut policy = NeuralPolicy::multitask(model(), TASKS.len());
        assert_eq!(
            policy.non_finite_outputs(),
            Some(NonFiniteOutputs::default())
        );
        run(&mut policy, &reference);
        assert_eq!(
            policy.non_finite_outputs(),
            Some(NonFiniteOutputs::default())
        );
    }

    #[test]
    fn a_failing_step_is_an_error_naming_the_policy() {
        let model = NavigationModel::new(ModelConfig::Vienna(tiny_vienna()), 75, &Device::Cpu);
        let mut policy = NeuralPolicy::multitask(model.unwrap(), 1);
        let tasks = [Task::ObjectGoal];
        let flags = [true];
        let batch = PolicyBatch {
            tasks: &tasks,
            episode_starts: &flags,
            active: &flags,
            oracle_hints: None,
        };
        let targets = [Target::Object(vxn_components::ObjectCategory::ALL[0])];
        let no_sensors = SlotObservations {
            rgb: None,
            depth: None,
            audio: None,
            targets: &targets,
        };
        let mut actions = [Action::STOP];
        let error = policy
            .act_observing(&batch, &no_sensors, &mut actions)
            .unwrap_err()
            .to_string();
        assert!(
            error.contains("vienna_mt policy cannot act") && error.contains("rgb"),
            "{error}"
        );
        let error = policy.act(&batch, &mut actions).unwrap_err().to_string();
        assert!(error.contains("act_observing"), "{error}");
    }

    #[test]
    fn single_task_policies_route_each_slot_to_its_tasks_model() {
        let models: Vec<NavigationModel> = Task::ALL
            .iter()
            .map(|&task| {
                NavigationModel::new(
                    ModelConfig::Vienna(tiny_vienna().single_task(task)),
                    73,
                    &Device::Cpu,
                )
                .unwrap()
            })
            .collect();
        let reference =
            NavigationModel::new(ModelConfig::Vienna(tiny_vienna()), 73, &Device::Cpu).unwrap();
        let mut policy = NeuralPolicy::single_task(models, TASKS.len()).unwrap();
        assert_eq!(policy.name(), "vienna_st");
        let actions = run(&mut policy, &reference);
        assert_eq!(actions.len(), 4);
        let duplicate = vec![
            NavigationModel::new(
                ModelConfig::Vienna(tiny_vienna().single_task(Task::Vln)),
                1,
                &Device::Cpu,
            )
            .unwrap(),
            NavigationModel::new(
                ModelConfig::Vienna(tiny_vienna().single_task(Task::Vln)),
                2,
                &Device::Cpu,
            )
            .unwrap(),
        ];
        assert!(NeuralPolicy::single_task(duplicate, 2).is_err());
    }

    #[test]
    fn a_policy_loads_from_one_or_several_checkpoints() {
        let directory = tempfile::tempdir().unwrap();
        let save = |config: crate::vienna::ViennaConfig, name: &str| {
            let path = directory.path().join(name);
            NavigationModel::new(ModelConfig::Vienna(config), 74, &Device::Cpu)
                .unwrap()
                .save(&path)
                .unwrap();
            path
        };
        let multitask = save(tiny_vienna(), "mt.safetensors");
        let policy = NeuralPolicy::load(&[&multitask], 3, &Device::Cpu).unwrap();
        assert_eq!(policy.name(), "vienna_mt");
        let single: Vec<_> = [Task::Vln, Task::ImageGoal]
            .iter()
            .map(|&task| {
                save(
                    tiny_vienna().single_task(task),
                    &format!("{}.safetensors", task.name()),
                )
            })
            .collect();
        let policy = NeuralPolicy::load(&single, 3, &Device::Cpu).unwrap();
        assert_eq!(policy.name(), "vienna_st");
        assert_eq!(policy.timings().steps, 0);
    }
}
