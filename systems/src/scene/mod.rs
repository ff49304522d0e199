//! Scenes: seeded procedural houses (floor plans of several layout families, walls with doors,
//! furniture of every object category, acoustic materials, one labelled triangle mesh), scenes
//! read from glTF files and written as binary glTF ([`write_glb`]), and the scene library that
//! loads a world's scenes through one [`SceneSource`] interface.

mod architecture;
mod floor_plan;
mod free_floor;
mod furniture_model;
mod furniture_placer;
mod gltf_export;
mod gltf_scene;
#[cfg(test)]
mod gltf_tests;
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
pub use gltf_scene::{GltfScene, UpAxis};
pub use house_config::{DOOR_HEIGHT, HouseConfig, MAX_EXTRA_ROOMS};
pub use house_generator::generate_house;
pub use layout_family::LayoutFamily;
pub use scene_library::{SceneFilesConfig, SceneLibrary, WorldConfig, house_seed};
pub use scene_source::{ProceduralHouse, SceneError, SceneSource};
