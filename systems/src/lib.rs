//! Simulation logic of vxn-engine: one module per domain, each owning its plugin, its system set
//! and its tests. The [`app`] module holds the plugin API and the step schedule they plug into.

pub mod acoustics;
pub mod app;
pub mod episodes;
pub mod geometry;
pub mod locomotion;
pub mod metrics;
pub mod navigation;
pub mod oracle;
pub mod render;
pub mod reward;
pub mod scene;
pub mod system_packages;
pub mod tasks;
mod triangle_bvh;

pub use app::{
    Plugin, ScheduleError, SimulationApp, StepClock, StepFailure, StepFailures, StepSet,
    StepTimings, report_failure,
};
