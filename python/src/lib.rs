//! `vxn._native`: the engine behind the Python package `vxn`. [`Simulator`] owns one engine
//! whose actions come from Python; the package's `VectorEnv` (in `vxn/__init__.py`) turns it into
//! a gymnasium vector environment.

mod external_actions;
mod overrides;
mod simulator;
mod target_buffers;

use pyo3::prelude::*;

pub use simulator::Simulator;

/// The allocator of the `vxn-engine` binary, for the same reason (flat memory in long runs) and
/// so that stepping from Python runs the same code as the engine's own bench.
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

/// The native module: the simulator class and the constants the spaces are built from.
#[pymodule]
#[pyo3(name = "_native")]
fn native(module: &Bound<'_, PyModule>) -> PyResult<()> {
    module.add_class::<Simulator>()?;
    module.add(
        "ACTION_COUNT",
        usize::from(vxn_components::Action::STOP.0) + 1,
    )?;
    module.add("SUB_VIEWS", vxn_components::SUB_VIEW_COUNT)?;
    module.add("METRICS", simulator::METRICS.map(|(name, _)| name))?;
    module.add(
        "TASKS",
        vxn_components::Task::ALL
            .iter()
            .map(|task| task.name())
            .collect::<Vec<_>>(),
    )?;
    module.add(
        "OBJECT_CATEGORIES",
        vxn_components::ObjectCategory::ALL.len(),
    )?;
    module.add("INSTRUCTION_TOKENS", target_buffers::INSTRUCTION_TOKENS)?;
    module.add(
        "VOCABULARY_SIZE",
        vxn_systems::tasks::Vocabulary::route_instructions().len(),
    )?;
    Ok(())
}
