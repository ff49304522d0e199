use std::sync::Arc;

use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64Mcg;
use vxn_components::{InstanceId, ObjectInstance, RoomType, Scene, SceneSplit};

use super::architecture::build_architecture;
use super::floor_plan::generate_floor_plan;
use super::furniture_placer::furnish_room;
use super::house_config::HouseConfig;
use super::layout_family::LayoutFamily;
use super::materials::Surface;
use super::mesh_builder::MeshBuilder;

/// Generates a furnished house from `seed`: a multi-room floor plan of the seed's
/// [`LayoutFamily`], walls with door openings, floors and ceilings, and furniture (every object
/// category that its room types hold), all as one labelled triangle mesh. Pure and
/// deterministic: the same arguments give the same scene.
pub fn generate_house(config: &HouseConfig, name: String, split: SceneSplit, seed: u64) -> Scene {
    let config = config.clamped();
    let mut rng = Pcg64Mcg::seed_from_u64(seed);
    let plan = generate_floor_plan(&config, LayoutFamily::of_seed(seed), &mut rng);
    let wall_paints: Vec<Surface> = plan
        .rooms
        .iter()
        .map(|_| Surface::WALL_PAINTS[rng.random_range(0..Surface::WALL_PAINTS.len())])
        .collect();
    let mut mesh = MeshBuilder::default();
    build_architecture(&plan, &wall_paints, &config, &mut mesh);

    let mut objects = Vec::new();
    let mut furnished_types: Vec<RoomType> = Vec::new();
    for room in &plan.rooms {
        let primary = !furnished_types.contains(&room.room_type);
        furnished_types.push(room.room_type);
        for piece in furnish_room(room, &plan.doors, primary, &config, &mut rng) {
            let id = objects.len() as InstanceId;
            piece
                .model
                .build(piece.size, &piece.placement, id, &mut mesh);
            let bounds = piece.bounds();
            objects.push(ObjectInstance {
                id,
                category: piece.model.category(),
                room: room.id,
                center: bounds.center(),
                half_extents: 0.5 * piece.size,
                yaw: piece.placement.yaw(),
            });
        }
    }

    Scene {
        name,
        split,
        seed,
        bounds: plan.outline.expanded(0.5 * config.wall_thickness),
        wall_height: config.wall_height,
        rooms: plan.rooms,
        doors: plan.doors,
        objects,
        materials: Surface::palette(),
        textures: Arc::default(),
        mesh: mesh.finish(),
    }
}
