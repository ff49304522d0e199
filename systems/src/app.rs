//! The plugin API and the step schedule: a [`SimulationApp`] owns the ECS world and one schedule
//! whose [`StepSet`]s run in a fixed chain; domain modules and researchers add systems through
//! [`Plugin`]s.

use std::any::Any;
use std::panic::AssertUnwindSafe;
use std::sync::Mutex;
use std::time::Instant;

use bevy_ecs::error::{BevyError, ErrorContext, FallbackErrorHandler};
use bevy_ecs::prelude::*;
use bevy_ecs::schedule::{LogLevel, ScheduleBuildSettings, ScheduleLabel};
use bevy_ecs::system::ScheduleSystem;

/// The stages of one simulation step, run in this order every step.
#[derive(SystemSet, Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum StepSet {
    /// The policy chooses every agent's action.
    Act,
    /// Actions change poses (locomotion, collisions).
    Move,
    /// Distances to goals and visited space are measured at the new poses.
    Measure,
    /// Rewards are computed from the measurements.
    Reward,
    /// Episodes that stopped or ran out of steps are scored and marked ended.
    Terminate,
    /// Observations of the episodes that ended this step, at their final poses, for callers
    /// that ask for them (see [`crate::episodes::FinalObservationsWanted`]).
    ObserveEnded,
    /// Ended episodes are replaced by new ones in the same step (auto-reset).
    Reset,
    /// Observations of the current (possibly new) episodes are produced for the next Act.
    Observe,
}

impl StepSet {
    pub const ALL: [StepSet; 8] = [
        StepSet::Act,
        StepSet::Move,
        StepSet::Measure,
        StepSet::Reward,
        StepSet::Terminate,
        StepSet::ObserveEnded,
        StepSet::Reset,
        StepSet::Observe,
    ];

    pub fn name(self) -> &'static str {
        match self {
            StepSet::Act => "act",
            StepSet::Move => "move",
            StepSet::Measure => "measure",
            StepSet::Reward => "reward",
            StepSet::Terminate => "terminate",
            StepSet::ObserveEnded => "observe_ended",
            StepSet::Reset => "reset",
            StepSet::Observe => "observe",
        }
    }
}

/// The schedule run once per simulation step.
#[derive(ScheduleLabel, Debug, Clone, PartialEq, Eq, Hash)]
pub struct Step;

/// How many steps have run; the first step is step 0.
#[derive(Resource, Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct StepClock {
    pub step: u64,
}

/// Wall time spent in each [`StepSet`], summed over all steps since the last reset, seconds.
#[derive(Resource, Clone, Debug, Default)]
pub struct StepTimings {
    pub seconds: [f64; StepSet::ALL.len()],
    last_boundary: Option<Instant>,
}

impl StepTimings {
    /// Forgets the time measured so far (e.g. after a warm-up).
    pub fn clear(&mut self) {
        self.seconds = Default::default();
        self.last_boundary = None;
    }

    fn mark_boundary(&mut self, finished_set: Option<usize>) {
        let now = Instant::now();
        if let (Some(set), Some(last)) = (finished_set, self.last_boundary) {
            self.seconds[set] += (now - last).as_secs_f64();
        }
        self.last_boundary = Some(now);
    }
}

/// A piece of simulation: adds resources and systems to a [`SimulationApp`]. Every domain module
/// of the engine is one, and so is any researcher's extension.
///
/// A plugin's fields are its configuration: `build` consumes the plugin and inserts what it
/// carries as resources, so nothing has to be inserted before a plugin is added.
pub trait Plugin: 'static {
    fn build(self, app: &mut SimulationApp);
}

/// A system's failure inside a step: which system failed, in which step, and why.
#[derive(Debug, thiserror::Error)]
#[error("{system} failed in step {step}")]
pub struct StepFailure {
    /// The failing system, as its plugin names it (for example `render::render_panoramas`), or,
    /// for a system that panicked, its full Rust path.
    pub system: String,
    pub step: u64,
    #[source]
    pub cause: Box<dyn std::error::Error + Send + Sync>,
}

/// Failures reported by systems during the step now running; [`SimulationApp::step`] returns the
/// first of them once the schedule has finished. Systems only read this resource (the list sits
/// behind a lock), so systems that may fail can still run side by side.
#[derive(Resource, Debug, Default)]
pub struct StepFailures {
    reported: Mutex<Vec<StepFailure>>,
}

impl StepFailures {
    /// Records `system`'s failure in `step`.
    pub fn report(
        &self,
        system: &'static str,
        step: u64,
        cause: impl Into<Box<dyn std::error::Error + Send + Sync>>,
    ) {
        self.reported
            .lock()
            .unwrap_or_else(|poisoned| poisoned.into_inner())
            .push(StepFailure {
                system: system.to_string(),
                step,
                cause: cause.into(),
            });
    }

    /// The failure of the alphabetically first failing system, if any, so that which failure
    /// is returned does not depend on thread scheduling; the list is emptied.
    fn take_first(&mut self) -> Option<StepFailure> {
        let reported = self
            .reported
            .get_mut()
            .unwrap_or_else(|poisoned| poisoned.into_inner());
        reported.sort_by(|a, b| a.system.cmp(&b.system));
        let first = (!reported.is_empty()).then(|| reported.remove(0));
        reported.clear();
        first
    }
}

/// The adapter that lets a system which returns a `Result` report its error instead of panicking:
/// `app.add_systems(set, my_system.pipe(report_failure("domain::my_system")))`. The step then
/// returns the error, with the system's name, as a [`StepFailure`].
pub fn report_failure<E>(
    system: &'static str,
) -> impl FnMut(In<Result<(), E>>, Res<StepFailures>, Res<StepClock>)
where
    E: Into<Box<dyn std::error::Error + Send + Sync>>,
{
    move |In(result), failures, clock| {
        if let Err(error) = result {
            failures.report(system, clock.step, error);
        }
    }
}

/// Why the step schedule cannot be built (for example two systems touching the same data
/// unordered).
#[derive(Debug, thiserror::Error)]
#[error("the step schedule cannot be built: {0}")]
pub struct ScheduleError(String);

/// The ECS world plus the step schedule.
///
/// **Invariant:** the step schedule is built with ambiguity detection set to error, so two systems
/// that touch the same data in the same step must be ordered; otherwise building fails. Together
/// with per-agent random streams this keeps a run bit-identical whatever the thread count.
pub struct SimulationApp {
    pub world: World,
}

impl Default for SimulationApp {
    fn default() -> Self {
        Self::new()
    }
}

impl SimulationApp {
    /// An empty app whose step schedule already chains the [`StepSet`]s and times them.
    pub fn new() -> Self {
        // One thread count for both pools: rayon's (RAYON_NUM_THREADS, else one per core).
        bevy_tasks::ComputeTaskPool::get_or_init(|| {
            bevy_tasks::TaskPoolBuilder::new()
                .num_threads(rayon::current_num_threads())
                .build()
        });
        let mut world = World::new();
        world.init_resource::<StepClock>();
        world.init_resource::<StepTimings>();
        world.init_resource::<StepFailures>();
        world.insert_resource(FallbackErrorHandler(unwind_naming_the_system));
        let mut schedule = Schedule::new(Step);
        schedule.set_build_settings(ScheduleBuildSettings {
            ambiguity_detection: LogLevel::Error,
            ..Default::default()
        });
        schedule.configure_sets(
            (
                StepSet::Act,
                StepSet::Move,
                StepSet::Measure,
                StepSet::Reward,
                StepSet::Terminate,
                StepSet::ObserveEnded,
                StepSet::Reset,
                StepSet::Observe,
            )
                .chain(),
        );
        // Stopwatch systems sit between the sets: each closes the set before it and opens the next.
        schedule.add_systems(open_first_set.before(StepSet::Act));
        for pair in StepSet::ALL.windows(2) {
            let index = pair[0] as usize;
            schedule.add_systems(
                (move |mut timings: ResMut<StepTimings>| timings.mark_boundary(Some(index)))
                    .after(pair[0])
                    .before(pair[1]),
            );
        }
        schedule.add_systems(close_last_set.after(StepSet::Observe));
        world.add_schedule(schedule);
        Self { world }
    }

    /// Runs a plugin's `build`.
    pub fn add_plugin(&mut self, plugin: impl Plugin) -> &mut Self {
        plugin.build(self);
        self
    }

    /// Adds systems to one stage of the step.
    pub fn add_systems<M>(
        &mut self,
        set: StepSet,
        systems: impl IntoScheduleConfigs<ScheduleSystem, M>,
    ) -> &mut Self {
        self.world.schedule_scope(Step, |_, schedule| {
            schedule.add_systems(systems.in_set(set));
        });
        self
    }

    /// Orders system sets inside the stages (e.g. a domain's own `*Systems` sets).
    pub fn configure_sets<M>(
        &mut self,
        sets: impl IntoScheduleConfigs<bevy_ecs::schedule::InternedSystemSet, M>,
    ) -> &mut Self {
        self.world.schedule_scope(Step, |_, schedule| {
            schedule.configure_sets(sets);
        });
        self
    }

    pub fn insert_resource<R: Resource>(&mut self, resource: R) -> &mut Self {
        self.world.insert_resource(resource);
        self
    }

    /// Builds the schedule now, so that ordering mistakes surface before the first step.
    pub fn initialize(&mut self) -> Result<(), ScheduleError> {
        self.world
            .schedule_scope(Step, |world, schedule| schedule.initialize(world))
            .map(|_| ())
            .map_err(|error| ScheduleError(format!("{error}")))
    }

    /// Runs one step of every slot; fails with the first [`StepFailure`] a system reported, or
    /// with the system that panicked, its name and panic message in the failure. After a panic
    /// the world may be half-updated: the caller must stop, as after any failure it cannot
    /// recover from.
    pub fn step(&mut self) -> Result<(), StepFailure> {
        let step = self.world.resource::<StepClock>().step;
        // The panic is caught inside the scope, so the schedule is put back either way.
        let outcome = self.world.schedule_scope(Step, |world, schedule| {
            std::panic::catch_unwind(AssertUnwindSafe(|| schedule.run(world)))
        });
        self.world.resource_mut::<StepClock>().step += 1;
        let reported = self.world.resource_mut::<StepFailures>().take_first();
        if let Err(payload) = outcome {
            return Err(StepFailure::from_panic(payload, step));
        }
        match reported {
            Some(failure) => Err(failure),
            None => Ok(()),
        }
    }
}

/// The payload a panicking system unwinds the schedule with, once
/// [`unwind_naming_the_system`] has named it.
struct SystemPanic {
    system: String,
    message: String,
}

/// A system's panic, as the cause of its [`StepFailure`].
#[derive(Debug, thiserror::Error)]
#[error("panicked: {0}")]
struct Panicked(String);

impl StepFailure {
    /// The failure of the step a panic unwound: the system and message [`SystemPanic`] carries,
    /// or, for a panic outside any system, the panic message alone.
    fn from_panic(payload: Box<dyn Any + Send>, step: u64) -> Self {
        let (system, message) = match payload.downcast::<SystemPanic>() {
            Ok(named) => (named.system, named.message),
            Err(payload) => ("the step schedule".to_string(), panic_message(&*payload)),
        };
        Self {
            system,
            step,
            cause: Box::new(Panicked(message)),
        }
    }
}

/// The text of a panic payload: what `panic!` formatted, when it is text.
fn panic_message(payload: &(dyn Any + Send)) -> String {
    payload
        .downcast_ref::<String>()
        .cloned()
        .or_else(|| payload.downcast_ref::<&str>().map(|text| text.to_string()))
        .unwrap_or_else(|| "a panic without a message".to_string())
}

/// The step schedule's error handler. bevy hands it every system's panic (and any error a system
/// returns to bevy rather than through [`report_failure`]); it goes on unwinding with a
/// [`SystemPanic`] that names the system, which [`SimulationApp::step`] catches.
fn unwind_naming_the_system(mut error: BevyError, context: ErrorContext) {
    let message = match error.take_payload() {
        Some(payload) => panic_message(&*payload),
        None => error.to_string().trim_end().to_string(),
    };
    std::panic::resume_unwind(Box::new(SystemPanic {
        system: context.name().to_string(),
        message,
    }));
}

fn open_first_set(mut timings: ResMut<StepTimings>) {
    timings.mark_boundary(None);
}

fn close_last_set(mut timings: ResMut<StepTimings>) {
    timings.mark_boundary(Some(StepSet::Observe as usize));
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Fails in the steps it is told to, with a message naming the step.
    fn failing_in(steps: &'static [u64]) -> impl FnMut(Res<StepClock>) -> Result<(), String> {
        move |clock| match steps.contains(&clock.step) {
            true => Err(format!("broken in step {}", clock.step)),
            false => Ok(()),
        }
    }

    #[test]
    fn a_failing_system_fails_its_step_by_name_and_later_steps_run_on() {
        let mut app = SimulationApp::new();
        // Two systems that may run side by side both fail in step 1; the step names the
        // alphabetically first, whichever thread reported first.
        app.add_systems(
            StepSet::Observe,
            failing_in(&[1]).pipe(report_failure("render::b")),
        )
        .add_systems(
            StepSet::Observe,
            failing_in(&[1, 2]).pipe(report_failure("acoustics::a")),
        );
        app.initialize().unwrap();
        assert!(app.step().is_ok());
        let failure = app.step().unwrap_err();
        assert_eq!((failure.system.as_str(), failure.step), ("acoustics::a", 1));
        assert_eq!(failure.cause.to_string(), "broken in step 1");
        assert_eq!(failure.to_string(), "acoustics::a failed in step 1");
        // The other failure of step 1 is not carried into step 2.
        let failure = app.step().unwrap_err();
        assert_eq!((failure.system.as_str(), failure.step), ("acoustics::a", 2));
        assert!(app.step().is_ok());
    }

    fn panicking_in_step_two(clock: Res<StepClock>) {
        if clock.step == 2 {
            panic!("the plugin's invariant broke");
        }
    }

    #[test]
    fn a_panicking_system_fails_its_step_with_its_name_and_message() {
        let mut app = SimulationApp::new();
        app.add_systems(StepSet::Reward, panicking_in_step_two);
        app.initialize().unwrap();
        assert!(app.step().is_ok());
        assert!(app.step().is_ok());
        let failure = app.step().unwrap_err();
        assert_eq!(failure.step, 2);
        assert!(
            failure.system.ends_with("panicking_in_step_two"),
            "{}",
            failure.system
        );
        assert_eq!(
            failure.cause.to_string(),
            "panicked: the plugin's invariant broke"
        );
    }
}
