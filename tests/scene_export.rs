//! `vxn-engine scene export` and the GLB files it writes, read back by an independent glTF
//! reader (the `gltf` crate); and a GLB written by another library (trimesh, the fixture in
//! `tests/data/trimesh_scene/`) read by that same reader.

use std::path::Path;
use std::sync::Arc;

use glam::{Mat4, Quat, Vec2, Vec3};
use serde_json::Value;
use vxn_components::{
    Material, ObjectCategory, Pattern, Rect, Room, RoomType, Scene, SceneSplit, SemanticClass,
    Texture, TriangleLabel, TriangleMesh,
};
use vxn_systems::scene::{SceneLibrary, write_glb};

mod support;

use support::{small_scenario, small_scenario_text, vxn_engine};

/// A triangle as the test compares it: its corners' bits in winding order, its material index
/// and the label of the node holding it (`room kitchen`, `class wall`, `object bed 14`).
type LabelledTriangle = ([[u32; 3]; 3], usize, String);

fn corner_bits(corners: [Vec3; 3]) -> [[u32; 3]; 3] {
    corners.map(|corner| corner.to_array().map(f32::to_bits))
}

/// A glTF object's extras as JSON (`null` when it has none).
fn extras_of(extras: &gltf::json::Extras) -> Value {
    extras
        .as_ref()
        .map(|raw| serde_json::from_str(raw.get()).unwrap())
        .unwrap_or(Value::Null)
}

/// The serde name of a label (`bed`, `living_room`, `wall`).
fn serde_name(value: impl serde::Serialize) -> String {
    serde_json::to_value(value)
        .unwrap()
        .as_str()
        .unwrap()
        .to_owned()
}

/// The world-space positions of a primitive's vertices and its triangles (vertex indices).
fn primitive_geometry(
    primitive: &gltf::Primitive,
    buffers: &[gltf::buffer::Data],
    transform: Mat4,
) -> (Vec<Vec3>, Vec<[usize; 3]>) {
    assert_eq!(primitive.mode(), gltf::mesh::Mode::Triangles);
    let reader = primitive.reader(|buffer| Some(&buffers[buffer.index()]));
    let positions: Vec<Vec3> = reader
        .read_positions()
        .unwrap()
        .map(|position| transform.transform_point3(Vec3::from_array(position)))
        .collect();
    let indices: Vec<usize> = reader
        .read_indices()
        .unwrap()
        .into_u32()
        .map(|index| index as usize)
        .collect();
    let triangles = indices
        .chunks_exact(3)
        .map(|triangle| [triangle[0], triangle[1], triangle[2]])
        .collect();
    (positions, triangles)
}

/// Every triangle of an exported file, labelled by its node's name and extras. Checks the
/// convention's node layout on the way: identity transforms, no children, names that match the
/// extras.
fn triangles_of_file(
    document: &gltf::Document,
    buffers: &[gltf::buffer::Data],
) -> Vec<LabelledTriangle> {
    let mut triangles = Vec::new();
    for node in document.default_scene().unwrap().nodes() {
        assert_eq!(node.transform().matrix(), Mat4::IDENTITY.to_cols_array_2d());
        assert_eq!(node.children().count(), 0);
        let name = node.name().unwrap();
        let extras = extras_of(node.extras());
        let label = if let Some(category) = extras["vxn_category"].as_str() {
            let (prefix, instance) = name.split_once('.').unwrap();
            assert_eq!(prefix, category, "object node {name}");
            format!("object {category} {instance}")
        } else if let Some(room_type) = extras["vxn_room"].as_str() {
            assert!(
                name.starts_with(&format!("{room_type}.")),
                "room node {name}"
            );
            format!("room {room_type}")
        } else {
            let class = extras["vxn_class"].as_str().unwrap();
            let expected_name = if class == "wall" { "walls" } else { class };
            assert_eq!(name, expected_name);
            format!("class {class}")
        };
        for primitive in node.mesh().unwrap().primitives() {
            let (positions, corners) = primitive_geometry(&primitive, buffers, Mat4::IDENTITY);
            let material = primitive.material().index().unwrap();
            for triangle in corners {
                let corners = triangle.map(|vertex| positions[vertex]);
                triangles.push((corner_bits(corners), material, label.clone()));
            }
        }
    }
    triangles.sort();
    triangles
}

/// Every triangle of a scene, labelled as the convention says its node is.
fn triangles_of_scene(scene: &Scene) -> Vec<LabelledTriangle> {
    let mut triangles: Vec<LabelledTriangle> = (0..scene.mesh.triangles.len())
        .map(|index| {
            let corners = scene.mesh.triangle(index);
            let label = scene.mesh.labels[index];
            let node = match (label.class, label.instance) {
                (SemanticClass::Object(category), Some(instance)) => {
                    format!("object {} {instance}", serde_name(category))
                }
                (SemanticClass::Floor, _) => {
                    let centroid = (corners[0] + corners[1] + corners[2]) / 3.0;
                    match scene.room_at(Vec2::new(centroid.x, centroid.z)) {
                        Some(id) => {
                            let room = scene.rooms.iter().find(|room| room.id == id).unwrap();
                            format!("room {}", serde_name(room.room_type))
                        }
                        None => "class floor".to_owned(),
                    }
                }
                (class, _) => format!("class {}", serde_name(class)),
            };
            (corner_bits(corners), label.material as usize, node)
        })
        .collect();
    triangles.sort();
    triangles
}

/// The materials of a file equal the scene's: names, base colours (albedo, alpha 1), metallic 0,
/// and the vxn extras.
fn assert_materials_equal(document: &gltf::Document, materials: &[Material]) {
    assert_eq!(document.materials().count(), materials.len());
    for (read, material) in document.materials().zip(materials) {
        assert_eq!(read.name(), Some(material.name.as_str()));
        let [red, green, blue] = material.albedo;
        let pbr = read.pbr_metallic_roughness();
        assert_eq!(pbr.base_color_factor(), [red, green, blue, 1.0]);
        assert_eq!(pbr.metallic_factor(), 0.0);
        let extras = extras_of(read.extras());
        let pattern: Pattern = serde_json::from_value(extras["vxn_pattern"].clone()).unwrap();
        assert_eq!(pattern, material.pattern);
        let absorption: [f32; 6] =
            serde_json::from_value(extras["vxn_absorption"].clone()).unwrap();
        assert_eq!(absorption, material.absorption);
        assert_eq!(
            extras["vxn_scattering"].as_f64().unwrap() as f32,
            material.scattering
        );
    }
}

#[test]
fn exported_houses_read_back_with_every_triangle_label_and_material() {
    let scenario = small_scenario(1);
    let library = SceneLibrary::generate(&scenario.world, scenario.seed);
    for scene in &library.scenes {
        let glb = write_glb(scene).unwrap();
        gltf::Gltf::from_slice(&glb).unwrap();
        let (document, buffers, images) = gltf::import_slice(&glb).unwrap();
        assert!(images.is_empty());

        let read = triangles_of_file(&document, &buffers);
        assert_eq!(read.len(), scene.mesh.triangles.len(), "{}", scene.name);
        assert!(read == triangles_of_scene(scene), "{}", scene.name);
        let room_nodes = document
            .nodes()
            .filter(|node| !extras_of(node.extras())["vxn_room"].is_null())
            .count();
        assert_eq!(room_nodes, scene.rooms.len(), "{}", scene.name);
        let object_nodes = document
            .nodes()
            .filter(|node| !extras_of(node.extras())["vxn_category"].is_null())
            .count();
        assert_eq!(object_nodes, scene.objects.len(), "{}", scene.name);

        assert_materials_equal(&document, &scene.materials);
        let scene_extras = extras_of(document.default_scene().unwrap().extras());
        assert_eq!(
            scene_extras["vxn_wall_height"].as_f64().unwrap() as f32,
            scene.wall_height
        );
    }
}

#[test]
fn a_textured_scene_keeps_its_image_sampling_and_texture_coordinates() {
    let texels = vec![[255, 0, 0], [0, 255, 0], [0, 0, 255], [250, 240, 230]];
    let positions = vec![
        Vec3::new(0.0, 0.0, 0.0),
        Vec3::new(0.0, 0.0, 2.0),
        Vec3::new(2.0, 0.0, 2.0),
        Vec3::new(2.0, 0.0, 0.0),
    ];
    let texture_coordinates = vec![
        Vec2::new(0.0, 0.0),
        Vec2::new(0.0, 1.5),
        Vec2::new(1.5, 1.5),
        Vec2::new(1.5, 0.0),
    ];
    let label = TriangleLabel {
        class: SemanticClass::Floor,
        material: 0,
        instance: None,
    };
    let bounds = Rect::new(Vec2::ZERO, Vec2::splat(2.0));
    let scene = Scene {
        name: "textured".to_owned(),
        split: SceneSplit::Train,
        seed: 0,
        bounds,
        wall_height: 2.5,
        rooms: vec![Room {
            id: 0,
            room_type: RoomType::Kitchen,
            bounds,
        }],
        doors: Vec::new(),
        objects: Vec::new(),
        materials: vec![Material {
            name: "tiles".to_owned(),
            albedo: [0.5, 0.25, 1.0],
            pattern: Pattern::Texture { texture: 0 },
            absorption: [0.01, 0.02, 0.03, 0.04, 0.05, 0.06],
            scattering: 0.1,
        }],
        textures: Arc::from([Texture {
            width: 2,
            height: 2,
            texels: texels.clone(),
        }]),
        mesh: TriangleMesh {
            positions: positions.clone(),
            texture_coordinates: texture_coordinates.clone(),
            triangles: vec![[0, 1, 2], [0, 2, 3]],
            labels: vec![label; 2],
        },
    };
    let glb = write_glb(&scene).unwrap();
    let (document, buffers, images) = gltf::import_slice(&glb).unwrap();

    assert_eq!(images.len(), 1);
    assert_eq!(images[0].format, gltf::image::Format::R8G8B8);
    assert_eq!((images[0].width, images[0].height), (2, 2));
    assert_eq!(images[0].pixels, texels.concat());
    assert_materials_equal(&document, &scene.materials);
    let material = document.materials().next().unwrap();
    let info = material
        .pbr_metallic_roughness()
        .base_color_texture()
        .unwrap();
    assert_eq!(info.tex_coord(), 0);
    assert_eq!(info.texture().source().index(), 0);
    let sampler = info.texture().sampler();
    assert_eq!(
        sampler.mag_filter(),
        Some(gltf::texture::MagFilter::Nearest)
    );
    assert_eq!(
        sampler.min_filter(),
        Some(gltf::texture::MinFilter::Nearest)
    );
    assert_eq!(sampler.wrap_s(), gltf::texture::WrappingMode::Repeat);
    assert_eq!(sampler.wrap_t(), gltf::texture::WrappingMode::Repeat);

    let primitive = document
        .meshes()
        .next()
        .unwrap()
        .primitives()
        .next()
        .unwrap();
    let reader = primitive.reader(|buffer| Some(&buffers[buffer.index()]));
    let read_positions: Vec<Vec3> = reader.read_positions().unwrap().map(Vec3::from).collect();
    let read_coordinates: Vec<Vec2> = reader
        .read_tex_coords(0)
        .unwrap()
        .into_f32()
        .map(Vec2::from)
        .collect();
    assert_eq!(read_positions.len(), 4);
    for (position, coordinates) in read_positions.iter().zip(&read_coordinates) {
        let original = positions.iter().position(|p| p == position).unwrap();
        assert_eq!(*coordinates, texture_coordinates[original]);
    }
}

#[test]
fn scene_export_writes_one_file_per_house_and_names_an_unwritable_directory() {
    let directory = tempfile::tempdir().unwrap();
    let scenario_path = directory.path().join("small.toml");
    std::fs::write(&scenario_path, small_scenario_text(1)).unwrap();
    let output = directory.path().join("houses");
    let arguments = |output: &Path| {
        vec![
            "scene".to_owned(),
            "export".to_owned(),
            scenario_path.display().to_string(),
            "--output".to_owned(),
            output.display().to_string(),
            "--split".to_owned(),
            "val_unseen".to_owned(),
            "--scenes".to_owned(),
            "1".to_owned(),
        ]
    };
    let result = vxn_engine(&arguments(&output), "2");
    assert!(
        result.status.success(),
        "{}",
        String::from_utf8_lossy(&result.stderr)
    );

    let scenario = small_scenario(1);
    let library = SceneLibrary::generate(&scenario.world, scenario.seed);
    let scene = &library.scenes[library.find("house_val_unseen_000").unwrap() as usize];
    let path = output.join("house_val_unseen_000.glb");
    let written = std::fs::read(&path).unwrap();
    assert_eq!(written, write_glb(scene).unwrap());
    let stdout = String::from_utf8(result.stdout).unwrap();
    assert_eq!(
        stdout,
        format!(
            "{}  {} triangles  {} bytes\n",
            path.display(),
            scene.mesh.triangles.len(),
            written.len()
        )
    );
    assert_eq!(std::fs::read_dir(&output).unwrap().count(), 1);

    // A directory below a plain file cannot be created.
    let blocked = path.join("houses");
    let result = vxn_engine(&arguments(&blocked), "2");
    assert_eq!(result.status.code(), Some(1));
    let stderr = String::from_utf8(result.stderr).unwrap();
    assert!(
        stderr.contains(
            &blocked
                .join("house_val_unseen_000.glb")
                .display()
                .to_string()
        ),
        "{stderr}"
    );
}

/// The fixture written by trimesh (see its script for how it is built).
const TRIMESH_SCENE: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../tests/data/trimesh_scene/two_rooms.glb"
);

#[test]
fn a_glb_written_by_trimesh_reads_with_its_nodes_transforms_and_texture() {
    let (document, buffers, images) = gltf::import(TRIMESH_SCENE).unwrap();
    let node = |name: &str| {
        document
            .nodes()
            .find(|node| node.name() == Some(name))
            .unwrap_or_else(|| panic!("no node {name}"))
    };
    let mut names: Vec<&str> = document.nodes().filter_map(|node| node.name()).collect();
    names.sort_unstable();
    assert_eq!(
        names,
        [
            "Mesh_17",
            "bed",
            "bedroom.001",
            "ceiling",
            "chair_1",
            "kitchen",
            "wallpaper",
            "walls"
        ]
    );
    // The room and object names are the vxn labels the script means them to be.
    for room in ["kitchen", "bedroom"] {
        serde_json::from_value::<RoomType>(Value::from(room)).unwrap();
    }
    serde_json::from_value::<ObjectCategory>(Value::from("chair")).unwrap();

    // The bed: a quarter turn about +y, then a translation, in its node.
    let (translation, rotation, scale) = node("bed").transform().decomposed();
    assert!((Vec3::from(translation) - Vec3::new(4.5, 0.25, 2.0)).length() < 1e-6);
    // A quarter turn counter-clockwise seen from above takes +x to −z and keeps +y.
    let rotation = Quat::from_array(rotation);
    assert!(
        (rotation * Vec3::X - Vec3::NEG_Z).length() < 1e-6,
        "{rotation}"
    );
    assert!((rotation * Vec3::Y - Vec3::Y).length() < 1e-6, "{rotation}");
    assert!((Vec3::from(scale) - Vec3::ONE).length() < 1e-6);
    let bed_transform = Mat4::from_cols_array_2d(&node("bed").transform().matrix());
    let bed = node("bed").mesh().unwrap().primitives().next().unwrap();
    let (positions, _) = primitive_geometry(&bed, &buffers, bed_transform);
    let min = positions.iter().fold(Vec3::INFINITY, |min, p| min.min(*p));
    let max = positions
        .iter()
        .fold(Vec3::NEG_INFINITY, |max, p| max.max(*p));
    // The 2 × 0.5 × 1.6 m box turned a quarter: 1.6 m along x, 2 m along z, on the floor.
    assert!((min - Vec3::new(3.7, 0.0, 1.0)).length() < 1e-5, "{min}");
    assert!((max - Vec3::new(5.3, 0.5, 3.0)).length() < 1e-5, "{max}");

    // The doorway: the partition at x = 3 leaves z from 1.5 to 2.5 open below 2.1 m.
    let walls = node("walls").mesh().unwrap().primitives().next().unwrap();
    let (positions, triangles) = primitive_geometry(&walls, &buffers, Mat4::IDENTITY);
    for triangle in triangles {
        let corners = triangle.map(|vertex| positions[vertex]);
        if corners.iter().all(|corner| (corner.x - 3.0).abs() < 1e-6) {
            let centroid = (corners[0] + corners[1] + corners[2]) / 3.0;
            let in_doorway = (1.5..2.5).contains(&centroid.z) && centroid.y < 2.1;
            assert!(
                !in_doorway,
                "a partition triangle in the doorway: {corners:?}"
            );
        }
    }

    // The textured wall: a child of `walls`, with texture coordinates and an 8 × 8 image.
    assert!(
        node("walls")
            .children()
            .any(|child| child.name() == Some("wallpaper"))
    );
    let wallpaper = node("wallpaper")
        .mesh()
        .unwrap()
        .primitives()
        .next()
        .unwrap();
    let reader = wallpaper.reader(|buffer| Some(&buffers[buffer.index()]));
    assert_eq!(reader.read_tex_coords(0).unwrap().into_f32().count(), 4);
    let texture = wallpaper
        .material()
        .pbr_metallic_roughness()
        .base_color_texture()
        .unwrap()
        .texture();
    let image = &images[texture.source().index()];
    assert_eq!((image.width, image.height), (8, 8));

    // The sidecar labels the node whose name says nothing.
    let sidecar: Value = serde_json::from_str(
        &std::fs::read_to_string(Path::new(TRIMESH_SCENE).with_extension("labels.json")).unwrap(),
    )
    .unwrap();
    let category: ObjectCategory =
        serde_json::from_value(sidecar["objects"]["Mesh_17"].clone()).unwrap();
    assert_eq!(category, ObjectCategory::Sofa);
    node("Mesh_17");
}
