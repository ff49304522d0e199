//! Scenes: seeded procedural houses (floor plans of several layout families, walls with doors,
//! furniture of every object category, acoustic materials, one labelled triangle mesh) and the
//! scene library that loads a world's scenes through one [`SceneSource`] interface, and the
//! export of scenes as binary glTF ([`write_glb`]).

mod architecture;
mod floor_plan;
mod free_floor;
mod furniture_model;
mod furniture_placer;
mod gltf_export;
mod house_config;
mod house_generator;
mod layout_family;
mod materials;
mod mesh_builder;
mod room_program;
mod scene_library;
mod scene_source;
#[cfg(test)]
mod tests;
mod zoned_layout;

pub use gltf_export::{GlbExportError, write_glb};
pub use house_config::{DOOR_HEIGHT, HouseConfig, MAX_EXTRA_ROOMS};
pub use house_generator::generate_house;
pub use layout_family::LayoutFamily;
pub use scene_library::{SceneLibrary, WorldConfig, house_seed};
pub use scene_source::{ProceduralHouse, SceneError, SceneSource};
