//! [`Simulator`]: one engine stepped from Python, with numpy views of its observation buffers.

use std::path::PathBuf;
use std::sync::{Arc, Mutex, PoisonError};

use bevy_ecs::query::QueryState;
use numpy::ndarray::{ArrayView, IxDyn};
use numpy::{Element, PyArray1, PyArrayDyn, PyArrayMethods, PyReadonlyArrayDyn};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{IntoPyDict, PyDict, PyString};
use vxn_agents::OraclePolicy;
use vxn_components::{
    Action, EpisodeOutcome, EpisodeSlot, OracleHint, SUB_VIEW_COUNT, Split, StepReward, Task,
    stream_seed,
};
use vxn_engine::episode_sets::{evaluation_episodes, prepare_episodes, training_source};
use vxn_engine::scenario::{Scenario, ScenarioFile};
use vxn_engine::simulation::Engine;
use vxn_engine::world_data::WorldData;
use vxn_systems::acoustics::AudioObservations;
use vxn_systems::episodes::{ActiveEpisode, EpisodeQueue, EpisodeSource, PreparedEpisode};
use vxn_systems::render::{VisualObservations, panorama_strip};

use crate::external_actions::{ExternalActions, SharedActions};
use crate::overrides::scenario_overrides;
use crate::target_buffers::{INSTRUCTION_TOKENS, TargetBuffers};

/// The shapes of one slot's observations, from the scenario's sensors.
#[derive(Clone, Copy)]
struct SensorShapes {
    /// The side of each RGB sub-view (and goal image), when RGB is on.
    rgb: Option<usize>,
    /// The side of each depth sub-view, when depth is on.
    depth: Option<usize>,
    /// Frequency bins and time frames of each direction's binaural spectrogram, with audio.
    audio: Option<(usize, usize)>,
    depth_max: f32,
}

impl SensorShapes {
    fn of(scenario: &Scenario) -> Self {
        let render = scenario.render.as_ref();
        Self {
            rgb: render
                .filter(|render| render.rgb)
                .map(|render| render.rgb_resolution as usize),
            depth: render
                .filter(|render| render.depth)
                .map(|render| render.depth_resolution as usize),
            audio: scenario.audio.as_ref().map(|audio| {
                audio
                    .listening
                    .spectrogram
                    .shape(audio.acoustics.sample_rate)
            }),
            depth_max: render.map_or(0.0, |render| render.depth_max),
        }
    }

    fn rgb_shape(&self) -> Option<Vec<usize>> {
        self.rgb.map(|side| vec![SUB_VIEW_COUNT, side, side, 3])
    }

    fn depth_shape(&self) -> Option<Vec<usize>> {
        self.depth.map(|side| vec![SUB_VIEW_COUNT, side, side])
    }

    fn audio_shape(&self) -> Option<Vec<usize>> {
        self.audio
            .map(|(bins, frames)| vec![SUB_VIEW_COUNT, bins, frames, 2])
    }

    fn goal_image_shape(&self) -> Option<Vec<usize>> {
        self.rgb.map(|side| vec![side, side, 3])
    }
}

/// What `step` returns: every slot's reward, and whether its episode was terminated or
/// truncated.
type StepArrays<'py> = (
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray1<bool>>,
    Bound<'py, PyArray1<bool>>,
);

/// A metric's name in `infos["final_info"]` and its value for an outcome.
type Metric = (&'static str, fn(&EpisodeOutcome) -> f64);

/// The metrics of an ended episode in `infos["final_info"]`, in this order (nDTW and SDTW are
/// NaN outside VLN).
pub const METRICS: [Metric; 9] = [
    ("success", |outcome| flag(outcome.success)),
    ("spl", |outcome| f64::from(outcome.spl)),
    ("navigation_error", |outcome| {
        f64::from(outcome.navigation_error)
    }),
    ("oracle_success", |outcome| flag(outcome.oracle_success)),
    ("ndtw", |outcome| outcome.ndtw.map_or(f64::NAN, f64::from)),
    ("sdtw", |outcome| {
        outcome
            .ndtw
            .map_or(f64::NAN, |ndtw| flag(outcome.success) * f64::from(ndtw))
    }),
    ("path_length", |outcome| f64::from(outcome.path_length)),
    ("steps", |outcome| f64::from(outcome.steps)),
    ("collisions", |outcome| f64::from(outcome.collisions)),
];

/// What the last step did to every slot, in slot order. The buffers are kept from step to step.
struct StepResults {
    rewards: Vec<f64>,
    terminated: Vec<bool>,
    truncated: Vec<bool>,
    /// Slots whose episode ended in the step, increasing, with their outcomes.
    ended: Vec<(usize, EpisodeOutcome)>,
    /// Their tasks and targets as the ended episodes had them, one row each.
    final_targets: TargetBuffers,
}

/// One engine whose actions come from Python: the native half of `vxn.VectorEnv`.
///
/// Observation arrays are read-only numpy views of the engine's own buffers: valid for the
/// simulator's lifetime, and overwritten in place by the next `reset` or `step`.
#[pyclass(module = "vxn._native")]
pub struct Simulator {
    engine: Engine,
    actions: SharedActions,
    slots: usize,
    seed: u64,
    shapes: SensorShapes,
    /// The evaluation episodes, queued again at every reset, when the simulator runs a split's
    /// fixed episode set instead of the training stream.
    evaluation_episodes: Option<Vec<Arc<PreparedEpisode>>>,
    targets: TargetBuffers,
    results: StepResults,
    /// Each slot's reward and outcome, and its episode: made once, for a query made every step
    /// would cost a noticeable share of a fast step.
    outcome_query: QueryState<(
        &'static EpisodeSlot,
        &'static StepReward,
        &'static EpisodeOutcome,
    )>,
    episode_query: QueryState<(&'static EpisodeSlot, &'static ActiveEpisode)>,
    oracle: bool,
    resets: u64,
    closed: bool,
}

fn value_error(error: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(error.to_string())
}

fn runtime_error(error: impl std::fmt::Display) -> PyErr {
    PyRuntimeError::new_err(error.to_string())
}

/// A read-only numpy array of `shape` over `values`, kept alive by `owner`.
///
/// # Safety
/// `values` must stay allocated, at the same address, for as long as `owner` lives.
unsafe fn view<'py, T: Element>(
    owner: &Bound<'py, PyAny>,
    values: &[T],
    shape: Vec<usize>,
) -> PyResult<Bound<'py, PyArrayDyn<T>>> {
    let array = ArrayView::from_shape(IxDyn(&shape), values).map_err(runtime_error)?;
    // SAFETY: the caller guarantees that `values` outlives `owner`, the array's base object.
    let array = unsafe { PyArrayDyn::borrow_from_array(&array, owner.clone()) };
    let flags = PyDict::new(owner.py());
    flags.set_item("write", false)?;
    array.call_method("setflags", (), Some(&flags))?;
    Ok(array)
}

/// A numpy array of `shape` holding a copy of `values`.
fn copy<'py, T: Element>(
    py: Python<'py>,
    values: &[T],
    shape: Vec<usize>,
) -> PyResult<Bound<'py, PyArrayDyn<T>>> {
    PyArray1::from_slice(py, values)
        .reshape(shape)
        .map(|array| array.to_dyn().clone())
}

/// 1 for true, 0 for false: a success as the metrics average it.
fn flag(value: bool) -> f64 {
    if value { 1.0 } else { 0.0 }
}

/// `[rows, ...row_shape]`.
fn rows_of(rows: usize, row_shape: &[usize]) -> Vec<usize> {
    std::iter::once(rows)
        .chain(row_shape.iter().copied())
        .collect()
}

impl Simulator {
    fn check_open(&self) -> PyResult<()> {
        if self.closed {
            Err(PyRuntimeError::new_err(
                "the environment is closed: make a new one",
            ))
        } else {
            Ok(())
        }
    }

    /// Steps the engine with the actions set, the GIL released, then reads what the step did.
    fn advance(&mut self, py: Python<'_>) -> PyResult<()> {
        let engine = &mut self.engine;
        py.detach(|| engine.step()).map_err(runtime_error)?;
        let chosen = self.actions.lock().unwrap_or_else(PoisonError::into_inner);
        let results = &mut self.results;
        results.rewards.resize(self.slots, 0.0);
        results.terminated.resize(self.slots, false);
        results.truncated.resize(self.slots, false);
        results.ended.clear();
        let world = &self.engine.app.world;
        // Every slot has one entity, so every row is written.
        for (slot, reward, outcome) in self.outcome_query.iter(world) {
            let slot = slot.0 as usize;
            results.rewards[slot] = f64::from(reward.total);
            let stopped = chosen[slot] == Action::STOP;
            results.terminated[slot] = outcome.ended && stopped;
            results.truncated[slot] = outcome.ended && !stopped;
            if outcome.ended {
                results.ended.push((slot, outcome.clone()));
            }
        }
        drop(chosen);
        results.ended.sort_unstable_by_key(|(slot, _)| *slot);
        self.targets.copy_rows(
            results.ended.iter().map(|(slot, _)| *slot),
            &mut results.final_targets,
        );
        let visual = world.get_resource::<VisualObservations>();
        let audio = world.get_resource::<AudioObservations>();
        for (slot, active) in self.episode_query.iter(world) {
            self.targets.update(slot.0 as usize, active, visual, audio);
        }
        Ok(())
    }
}

/// The sensor rows of some slots, one after the other: the engine's buffers of every slot, or
/// the final observations of the ended ones.
struct SensorRows<'a> {
    rgb: Option<&'a [u8]>,
    depth: Option<&'a [f32]>,
    audio: Option<&'a [f32]>,
}

/// The observations of `rows` slots (`sensors` and `targets`, which hold those rows) as arrays,
/// in the order of `Simulator.observation_layout`: views kept alive by `owner` or, without one,
/// copies.
///
/// # Safety
/// With an owner, the values must stay allocated, at the same address, for as long as it lives.
unsafe fn observation_arrays<'py>(
    py: Python<'py>,
    owner: Option<&Bound<'py, PyAny>>,
    rows: usize,
    sensors: SensorRows<'_>,
    targets: &TargetBuffers,
    shapes: SensorShapes,
) -> PyResult<Vec<(&'static str, Bound<'py, PyAny>)>> {
    let mut arrays = Vec::new();
    macro_rules! put {
        ($name:expr, $values:expr, $row_shape:expr) => {{
            let shape = rows_of(rows, &$row_shape);
            let array = match owner {
                // SAFETY: the caller guarantees that the values outlive `owner`.
                Some(owner) => unsafe { view(owner, $values, shape)? },
                None => copy(py, $values, shape)?,
            };
            arrays.push(($name, array.into_any()));
        }};
    }
    if let (Some(rgb), Some(shape)) = (sensors.rgb, shapes.rgb_shape()) {
        put!("rgb", rgb, shape);
    }
    if let (Some(depth), Some(shape)) = (sensors.depth, shapes.depth_shape()) {
        put!("depth", depth, shape);
    }
    if let (Some(audio), Some(shape)) = (sensors.audio, shapes.audio_shape()) {
        put!("audio", audio, shape);
    }
    put!("task", &targets.tasks, []);
    if let Some(shape) = shapes.goal_image_shape() {
        put!("goal_image", &targets.goal_images, shape);
    }
    if let Some(shape) = shapes.audio_shape() {
        put!("goal_sound", &targets.goal_sounds, shape);
    }
    put!("object_category", &targets.object_categories, []);
    put!("instruction", &targets.instructions, [INSTRUCTION_TOKENS]);
    put!("instruction_length", &targets.instruction_lengths, []);
    Ok(arrays)
}

#[pymethods]
impl Simulator {
    /// Builds the world and an engine for `scenario` (a TOML path) with `num_envs` slots
    /// (default: the scenario's `bench.parallel_episodes`) on the training stream, or on the fixed
    /// episodes of `split` ("val_seen" or "val_unseen"). `overrides` replaces scenario keys and is
    /// validated with the file; `oracle` computes the oracle's actions every step.
    #[new]
    #[pyo3(signature = (scenario, num_envs=None, seed=None, overrides=None, split=None, oracle=false))]
    fn new(
        py: Python<'_>,
        scenario: PathBuf,
        num_envs: Option<u32>,
        seed: Option<u64>,
        overrides: Option<Bound<'_, PyDict>>,
        split: Option<String>,
        oracle: bool,
    ) -> PyResult<Self> {
        let file = ScenarioFile {
            path: scenario,
            overrides: match &overrides {
                Some(overrides) => scenario_overrides(overrides)?,
                None => Vec::new(),
            },
        };
        let mut scenario = file.load().map_err(value_error)?;
        if let Some(seed) = seed {
            scenario.seed = seed;
        }
        let split = match split.as_deref() {
            None | Some("train") => None,
            Some("val_seen") => Some(Split::ValSeen),
            Some("val_unseen") => Some(Split::ValUnseen),
            Some(other) => {
                return Err(PyValueError::new_err(format!(
                    "split must be \"train\", \"val_seen\" or \"val_unseen\", not {other:?}"
                )));
            }
        };
        let slots = num_envs.unwrap_or(scenario.bench.parallel_episodes);
        if slots == 0 {
            return Err(PyValueError::new_err("num_envs must be at least 1"));
        }
        let tasks: Vec<Task> = if scenario.bench.tasks.is_empty() {
            Task::ALL.to_vec()
        } else {
            scenario.bench.tasks.clone()
        };
        let actions: SharedActions = Arc::new(Mutex::new(vec![Action::STOP; slots as usize]));
        let policy = ExternalActions {
            actions: actions.clone(),
            needs_oracle_hints: oracle,
        };
        let (mut engine, evaluation) = py
            .detach(|| -> anyhow::Result<_> {
                let world = WorldData::build(&scenario)?;
                let (source, evaluation) = match split {
                    None => (training_source(&scenario, &world, &tasks)?, None),
                    Some(split) => {
                        let mut episodes = Vec::new();
                        for &task in &tasks {
                            episodes.extend(evaluation_episodes(&scenario, &world, task, split)?);
                        }
                        let prepared = prepare_episodes(episodes, scenario.agent.step_length);
                        (
                            EpisodeSource::Queue(EpisodeQueue::new(prepared.clone())),
                            Some(prepared),
                        )
                    }
                };
                let engine = Engine::from_scenario(&scenario)
                    .world(world)
                    .slots(slots)
                    .tasks(&tasks)
                    .episodes(source)
                    .built_policy(Box::new(policy))
                    .locomotion(scenario.bench.locomotion)
                    .final_observations(true)
                    .build()?;
                Ok((engine, evaluation))
            })
            .map_err(|error| value_error(format!("{error:#}")))?;
        let outcome_query = engine.app.world.query();
        let episode_query = engine.app.world.query();
        let shapes = SensorShapes::of(&scenario);
        let image_len = shapes
            .goal_image_shape()
            .map_or(0, |shape| shape.iter().product());
        let sound_len = shapes
            .audio_shape()
            .map_or(0, |shape| shape.iter().product());
        Ok(Self {
            engine,
            actions,
            slots: slots as usize,
            seed: scenario.seed,
            shapes,
            evaluation_episodes: evaluation,
            targets: TargetBuffers::new(slots as usize, image_len, sound_len),
            results: StepResults {
                rewards: Vec::new(),
                terminated: Vec::new(),
                truncated: Vec::new(),
                ended: Vec::new(),
                final_targets: TargetBuffers::new(0, image_len, sound_len),
            },
            outcome_query,
            episode_query,
            oracle,
            resets: 0,
            closed: false,
        })
    }

    /// Slots stepped at once.
    #[getter]
    fn num_envs(&self) -> usize {
        self.slots
    }

    /// The observations the scenario makes, `{name: (shape of one env's value, dtype)}`, and
    /// the depth sensor's range: what the Python package builds its spaces from.
    fn observation_layout<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let layout = PyDict::new(py);
        let shapes = self.shapes;
        let entries: [(&str, Option<Vec<usize>>, &str); 9] = [
            ("rgb", shapes.rgb_shape(), "uint8"),
            ("depth", shapes.depth_shape(), "float32"),
            ("audio", shapes.audio_shape(), "float32"),
            ("task", Some(vec![]), "int64"),
            ("goal_image", shapes.goal_image_shape(), "uint8"),
            ("goal_sound", shapes.audio_shape(), "float32"),
            ("object_category", Some(vec![]), "int64"),
            ("instruction", Some(vec![INSTRUCTION_TOKENS]), "int64"),
            ("instruction_length", Some(vec![]), "int64"),
        ];
        for (name, shape, dtype) in entries {
            if let Some(shape) = shape {
                layout.set_item(name, (shape, dtype))?;
            }
        }
        Ok(layout)
    }

    /// The depth sensor's clamp in metres (0 without depth).
    #[getter]
    fn depth_max(&self) -> f32 {
        self.shapes.depth_max
    }

    /// Starts a new episode in every slot. With `seed`, the slots' episode streams restart from
    /// it; without, the first reset uses the scenario's seed and later ones continue from it.
    #[pyo3(signature = (seed=None))]
    fn reset(&mut self, py: Python<'_>, seed: Option<u64>) -> PyResult<()> {
        self.check_open()?;
        let seed = match seed {
            Some(seed) => seed,
            None if self.resets == 0 => self.seed,
            None => stream_seed(self.seed, "python-reset", self.resets),
        };
        self.resets += 1;
        if let Some(prepared) = &self.evaluation_episodes {
            self.engine
                .app
                .world
                .insert_resource(EpisodeSource::Queue(EpisodeQueue::new(prepared.clone())));
        }
        self.engine.restart_episodes(seed);
        self.targets.invalidate();
        self.actions
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .fill(Action::STOP);
        // Every slot is idle now: this step starts and observes the new episodes, and no
        // action is taken.
        self.advance(py)
    }

    /// Takes one action per slot (`actions`: `[num_envs]` integers in `0..13`, STOP last);
    /// returns the rewards, and whether each slot's episode ended by STOP (terminated) or by
    /// running out of steps (truncated). Ended episodes are replaced in the same step.
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        actions: PyReadonlyArrayDyn<'py, i64>,
    ) -> PyResult<StepArrays<'py>> {
        self.check_open()?;
        if self.resets == 0 {
            return Err(PyRuntimeError::new_err("call reset() before step()"));
        }
        let view = actions.as_array();
        if view.shape() != [self.slots] {
            return Err(PyValueError::new_err(format!(
                "actions must have shape ({},), found {:?}",
                self.slots,
                view.shape()
            )));
        }
        let count = i64::from(Action::STOP.0) + 1;
        {
            let mut chosen = self.actions.lock().unwrap_or_else(PoisonError::into_inner);
            for (slot, (&action, chosen)) in view.iter().zip(chosen.iter_mut()).enumerate() {
                if !(0..count).contains(&action) {
                    return Err(PyValueError::new_err(format!(
                        "actions[{slot}] is {action}; actions are 0..{} (12 headings, then STOP)",
                        count - 1
                    )));
                }
                *chosen = Action(action as u8);
            }
        }
        self.advance(py)?;
        let results = &self.results;
        Ok((
            PyArray1::from_slice(py, &results.rewards),
            PyArray1::from_slice(py, &results.terminated),
            PyArray1::from_slice(py, &results.truncated),
        ))
    }

    /// Every slot's current observations (see the class docstring for how long views stay
    /// valid); `copy=True` gives arrays of their own instead.
    #[pyo3(signature = (copy=false))]
    fn observations<'py>(this: &Bound<'py, Self>, copy: bool) -> PyResult<Bound<'py, PyDict>> {
        let simulator = this.borrow();
        simulator.check_open()?;
        let buffers = simulator.engine.observation_buffers();
        let sensors = SensorRows {
            rgb: buffers.rgb,
            depth: buffers.depth,
            audio: buffers.audio,
        };
        let owner = (!copy).then(|| this.as_any());
        // SAFETY: the engine's buffers and the target rows are allocated once, for the
        // simulator's slots, and never resized or freed while it lives (`close` keeps them);
        // `owner` is the simulator.
        let arrays = unsafe {
            observation_arrays(
                this.py(),
                owner,
                simulator.slots,
                sensors,
                &simulator.targets,
                simulator.shapes,
            )?
        };
        arrays.into_py_dict(this.py())
    }

    /// The infos of the last `reset` or `step`, laid out as gymnasium's vector environments
    /// lay them out in same-step autoreset: `active` (whether each slot runs an episode), and
    /// where episodes ended, `final_obs` (an object array holding each ended slot's last
    /// observation as a dict, at the pose its episode ended at with its task and target, `None`
    /// elsewhere) and `final_info` (each of `METRICS` per slot, 0 elsewhere), each with its
    /// `_name` mask. The final observations are arrays of their own.
    fn infos<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        self.check_open()?;
        let infos = PyDict::new(py);
        let ended = &self.results.ended;
        if !ended.is_empty() {
            let mut mask = vec![false; self.slots];
            for &(slot, _) in ended {
                mask[slot] = true;
            }
            let mask = PyArray1::from_vec(py, mask);
            let mut final_observations: Vec<Py<PyAny>> =
                (0..self.slots).map(|_| py.None()).collect();
            let finals = self.engine.final_observations();
            let sensors = SensorRows {
                rgb: finals.rgb,
                depth: finals.depth,
                audio: finals.audio,
            };
            // SAFETY: without an owner the arrays are copies.
            let columns = unsafe {
                observation_arrays(
                    py,
                    None,
                    ended.len(),
                    sensors,
                    &self.results.final_targets,
                    self.shapes,
                )?
            };
            // Each column is split into its rows by numpy's own iteration, which costs a fraction
            // of indexing it row by row: about 300 episodes end in a step of bench-core.
            let columns = columns
                .into_iter()
                .map(|(name, column)| {
                    let rows = column.try_iter()?.collect::<PyResult<Vec<_>>>()?;
                    Ok((PyString::intern(py, name), rows))
                })
                .collect::<PyResult<Vec<_>>>()?;
            for (row, &(slot, _)) in ended.iter().enumerate() {
                let observation = PyDict::new(py);
                for (name, rows) in &columns {
                    observation.set_item(name, &rows[row])?;
                }
                final_observations[slot] = observation.into_any().unbind();
            }
            infos.set_item("final_obs", PyArray1::from_vec(py, final_observations))?;
            infos.set_item("_final_obs", &mask)?;
            let final_info = PyDict::new(py);
            for (name, metric) in METRICS {
                let mut values = vec![0.0; self.slots];
                for (slot, outcome) in ended {
                    values[*slot] = metric(outcome);
                }
                final_info.set_item(name, PyArray1::from_vec(py, values))?;
                final_info.set_item(format!("_{name}"), &mask)?;
            }
            infos.set_item("final_info", final_info)?;
            infos.set_item("_final_info", mask)?;
        }
        infos.set_item("active", self.active(py)?)?;
        Ok(infos)
    }

    /// Seconds the engine spent in each of its step sets (`{"reset": …, "observe": …}`), summed
    /// over every step since the simulator was made: where a step's time goes, beside the time
    /// Python spends around it.
    fn stage_seconds<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        self.engine.set_timings().into_py_dict(py)
    }

    /// Whether each slot runs an episode: always true on the training stream; slots of a
    /// split's fixed set go idle once it is used up.
    fn active<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<bool>>> {
        self.check_open()?;
        let world = &self.engine.app.world;
        let mut active = vec![false; self.slots];
        for (slot, episode) in self.episode_query.iter(world) {
            active[slot.0 as usize] = episode.current.is_some();
        }
        Ok(PyArray1::from_vec(py, active))
    }

    /// The oracle's next action for every slot (the shortest-path follower's move, STOP at the
    /// goal), for imitation; needs `oracle=True` at construction.
    fn oracle_actions<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<i64>>> {
        self.check_open()?;
        if !self.oracle {
            return Err(PyRuntimeError::new_err(
                "oracle actions need the environment made with oracle=True",
            ));
        }
        let oracle = OraclePolicy::default();
        let world = &mut self.engine.app.world;
        let mut actions = vec![i64::from(Action::STOP.0); self.slots];
        for (slot, hint) in world.query::<(&EpisodeSlot, &OracleHint)>().iter(world) {
            actions[slot.0 as usize] = i64::from(oracle.choose(hint).0);
        }
        Ok(PyArray1::from_vec(py, actions))
    }

    /// Slot `env`'s panorama as an RGB picture `[height, width, 3]`: its 12 RGB sub-views above
    /// its 12 depth sub-views, or `None` when the scenario renders nothing.
    #[pyo3(signature = (env=0))]
    fn render<'py>(
        &self,
        py: Python<'py>,
        env: usize,
    ) -> PyResult<Option<Bound<'py, PyArrayDyn<u8>>>> {
        self.check_open()?;
        if env >= self.slots {
            return Err(PyValueError::new_err(format!(
                "env {env} is not below num_envs = {}",
                self.slots
            )));
        }
        let Some(visual) = self.engine.app.world.get_resource::<VisualObservations>() else {
            return Ok(None);
        };
        let picture = panorama_strip(&visual.panoramas, env, self.shapes.depth_max);
        let shape = vec![picture.height() as usize, picture.width() as usize, 3];
        copy(py, picture.as_raw(), shape).map(Some)
    }

    /// Ends the environment: later calls raise. The engine's memory is freed with the
    /// simulator, once no observation view refers to it.
    fn close(&mut self) {
        self.closed = true;
    }

    /// Whether `close` was called.
    #[getter]
    fn closed(&self) -> bool {
        self.closed
    }
}
