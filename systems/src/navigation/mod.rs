//! Where the agent can stand and how far it is from its goal: a navigation grid on the floor plane
//! built from the scene mesh, and exact-in-open-space geodesic distance fields over it.

mod floor_raster;
mod geodesic_field;
mod grid_layout;
mod navigation_grid;
mod plugin;
#[cfg(test)]
pub(crate) mod test_scenes;

pub use geodesic_field::GeodesicField;
pub use navigation_grid::{IslandId, NavigationConfig, NavigationGrid};
pub use plugin::{
    NavigationLibrary, NavigationPlugin, NavigationSystems, measure_goal_distance,
    reset_goal_distance,
};
