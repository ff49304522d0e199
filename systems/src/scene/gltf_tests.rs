//! Scenes read from hand-written glTF files: each file's JSON is written here, node by node, so
//! that what the loader must find (positions after transforms, labels, materials, textures) is
//! known independently of any glTF writer.

use std::path::{Path, PathBuf};

use base64::Engine as _;
use glam::{Vec2, Vec3};
use serde_json::{Value, json};
use vxn_components::{ObjectCategory, Pattern, RoomType, SceneSplit, SemanticClass};

use super::gltf_scene::{GltfScene, UpAxis};
use super::scene_source::SceneSource;

/// One mesh of a hand-written file: positions, optional texture coordinates, triangles.
struct TestMesh {
    positions: Vec<[f32; 3]>,
    texture_coordinates: Vec<[f32; 2]>,
    triangles: Vec<[u32; 3]>,
    material: Option<usize>,
}

/// A square in the plane y = `height`, facing up, corners at `min` and `max` (x, z).
fn floor_square(min: [f32; 2], max: [f32; 2], height: f32, material: Option<usize>) -> TestMesh {
    TestMesh {
        positions: vec![
            [min[0], height, min[1]],
            [min[0], height, max[1]],
            [max[0], height, max[1]],
            [max[0], height, min[1]],
        ],
        texture_coordinates: vec![[0.0, 0.0], [0.0, 1.0], [1.0, 1.0], [1.0, 0.0]],
        triangles: vec![[0, 1, 2], [0, 2, 3]],
        material,
    }
}

/// The unit cube [−0.5, 0.5]³, its faces wound counter-clockwise seen from outside.
fn unit_cube() -> TestMesh {
    let positions = (0..8)
        .map(|corner| [0, 1, 2].map(|axis| if corner >> axis & 1 == 1 { 0.5 } else { -0.5 }))
        .collect();
    // Corner index bits: x = 1, y = 2, z = 4.
    let faces: [[u32; 4]; 6] = [
        [0, 4, 6, 2], // −x
        [1, 3, 7, 5], // +x
        [0, 1, 5, 4], // −y
        [2, 6, 7, 3], // +y
        [0, 2, 3, 1], // −z
        [4, 5, 7, 6], // +z
    ];
    TestMesh {
        positions,
        texture_coordinates: Vec::new(),
        triangles: faces
            .iter()
            .flat_map(|[a, b, c, d]| [[*a, *b, *c], [*a, *c, *d]])
            .collect(),
        material: None,
    }
}

/// A node of a hand-written file.
struct TestNode {
    name: &'static str,
    mesh: Option<usize>,
    extras: Option<Value>,
    translation: [f32; 3],
    scale: [f32; 3],
    children: Vec<usize>,
}

fn node(name: &'static str, mesh: Option<usize>) -> TestNode {
    TestNode {
        name,
        mesh,
        extras: None,
        translation: [0.0; 3],
        scale: [1.0; 3],
        children: Vec::new(),
    }
}

/// Writes a `.gltf` file with its buffer (and a PNG, when given) embedded as data URIs; the
/// scene's roots are the nodes no other node lists as a child.
fn write_gltf(
    path: &Path,
    meshes: &[TestMesh],
    nodes: &[TestNode],
    materials: Value,
    png: Option<&[u8]>,
) {
    let mut buffer: Vec<u8> = Vec::new();
    let mut views = Vec::new();
    let mut accessors = Vec::new();
    let mut add_view = |buffer: &mut Vec<u8>, bytes: &[u8]| {
        views.push(json!({"buffer": 0, "byteOffset": buffer.len(), "byteLength": bytes.len()}));
        buffer.extend_from_slice(bytes);
        views.len() - 1
    };
    let mut gltf_meshes = Vec::new();
    for mesh in meshes {
        let floats =
            |values: &[f32]| -> Vec<u8> { values.iter().flat_map(|v| v.to_le_bytes()).collect() };
        let flat: Vec<f32> = mesh.positions.iter().flatten().copied().collect();
        let min = [0, 1, 2].map(|axis| {
            mesh.positions
                .iter()
                .map(|p| p[axis])
                .fold(f32::INFINITY, f32::min)
        });
        let max = [0, 1, 2].map(|axis| {
            mesh.positions
                .iter()
                .map(|p| p[axis])
                .fold(f32::NEG_INFINITY, f32::max)
        });
        let view = add_view(&mut buffer, &floats(&flat));
        accessors.push(
            json!({"bufferView": view, "componentType": 5126, "count": mesh.positions.len(),
            "type": "VEC3", "min": min, "max": max}),
        );
        let mut attributes = json!({"POSITION": accessors.len() - 1});
        if !mesh.texture_coordinates.is_empty() {
            let flat: Vec<f32> = mesh.texture_coordinates.iter().flatten().copied().collect();
            let view = add_view(&mut buffer, &floats(&flat));
            accessors.push(json!({"bufferView": view, "componentType": 5126,
                "count": mesh.texture_coordinates.len(), "type": "VEC2"}));
            attributes["TEXCOORD_0"] = json!(accessors.len() - 1);
        }
        let indices: Vec<u8> = mesh
            .triangles
            .iter()
            .flatten()
            .flat_map(|i| i.to_le_bytes())
            .collect();
        let view = add_view(&mut buffer, &indices);
        accessors.push(json!({"bufferView": view, "componentType": 5125,
            "count": mesh.triangles.len() * 3, "type": "SCALAR"}));
        let mut primitive = json!({"attributes": attributes, "indices": accessors.len() - 1});
        if let Some(material) = mesh.material {
            primitive["material"] = json!(material);
        }
        gltf_meshes.push(json!({"primitives": [primitive]}));
    }
    let mut images = Vec::new();
    if let Some(png) = png {
        let view = add_view(&mut buffer, png);
        images.push(json!({"bufferView": view, "mimeType": "image/png"}));
    }
    let children: Vec<usize> = nodes
        .iter()
        .flat_map(|node| node.children.clone())
        .collect();
    let roots: Vec<usize> = (0..nodes.len())
        .filter(|index| !children.contains(index))
        .collect();
    let gltf_nodes: Vec<Value> = nodes
        .iter()
        .map(|node| {
            let mut value =
                json!({"name": node.name, "translation": node.translation, "scale": node.scale});
            if let Some(mesh) = node.mesh {
                value["mesh"] = json!(mesh);
            }
            if let Some(extras) = &node.extras {
                value["extras"] = extras.clone();
            }
            if !node.children.is_empty() {
                value["children"] = json!(node.children);
            }
            value
        })
        .collect();
    let uri = format!(
        "data:application/octet-stream;base64,{}",
        base64::engine::general_purpose::STANDARD.encode(&buffer)
    );
    let mut document = json!({
        "asset": {"version": "2.0"},
        "scene": 0,
        "scenes": [{"nodes": roots, "extras": {"vxn_wall_height": 2.5}}],
        "nodes": gltf_nodes,
        "meshes": gltf_meshes,
        "materials": materials,
        "buffers": [{"byteLength": buffer.len(), "uri": uri}],
        "bufferViews": views,
        "accessors": accessors,
    });
    if !images.is_empty() {
        document["images"] = json!(images);
        document["textures"] = json!([{"source": 0}]);
    }
    std::fs::write(path, serde_json::to_string_pretty(&document).unwrap()).unwrap();
}

/// A 2 × 2 PNG: red, green on the top row; blue, white below.
fn two_by_two_png() -> Vec<u8> {
    let image =
        image::RgbImage::from_raw(2, 2, vec![255, 0, 0, 0, 255, 0, 0, 0, 255, 255, 255, 255])
            .unwrap();
    let mut png = Vec::new();
    image
        .write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)
        .unwrap();
    png
}

fn source(path: PathBuf, up_axis: UpAxis) -> GltfScene {
    GltfScene {
        path,
        name: "flat/one.gltf".to_owned(),
        split: SceneSplit::ValUnseen,
        up_axis,
    }
}

/// The standard test file: an 8 × 6 m textured floor, a kitchen floor node, a bed placed by its
/// node's transform, a cube named oddly that the sidecar calls a sofa, a chair under a parent
/// labelled by extras, and a mirrored wall panel.
fn write_house(directory: &Path) -> PathBuf {
    let meshes = [
        floor_square([0.0, 0.0], [8.0, 6.0], 0.0, Some(0)),
        floor_square([0.0, 0.0], [3.0, 2.0], 0.01, Some(1)),
        unit_cube(),
        TestMesh {
            // A wall panel whose front faces +x in its node; mirroring x turns its front to −x.
            positions: vec![[0.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, 2.0, 0.0]],
            texture_coordinates: Vec::new(),
            triangles: vec![[0, 2, 1]],
            material: None,
        },
    ];
    let mut bed = node("bed.001", Some(2));
    bed.translation = [5.0, 0.25, 4.0];
    bed.scale = [2.0, 0.5, 1.6];
    let mut sofa = node("Mesh_17", Some(2));
    sofa.translation = [1.0, 0.5, 5.0];
    let mut seating = node("Group", None);
    seating.extras = Some(json!({"vxn_category": "chair"}));
    seating.translation = [7.0, 0.0, 1.0];
    seating.children = vec![6];
    let mut seat = node("seat_mesh", Some(2));
    seat.translation = [0.0, 0.5, 0.0];
    let mut panel = node("panel", Some(3));
    panel.translation = [4.0, 0.0, 0.0];
    panel.scale = [-1.0, 1.0, 1.0];
    let nodes = [
        // An empty node named after a category is no object.
        node("table.empty", None),
        node("ground", Some(0)),
        node("kitchen", Some(1)),
        bed,
        sofa,
        seating,
        seat,
        panel,
    ];
    let materials = json!([
        {"name": "oak_floor", "pbrMetallicRoughness": {"baseColorFactor": [0.5, 0.4, 0.3, 1.0],
            "baseColorTexture": {"index": 0}}},
        {"name": "kitchen_tile", "pbrMetallicRoughness": {"baseColorFactor": [0.9, 0.9, 0.9, 1.0]},
            "extras": {"vxn_pattern": {"kind": "checker", "period": 0.3, "contrast": 0.25},
                       "vxn_absorption": [0.1, 0.2, 0.3, 0.4, 0.5, 0.6], "vxn_scattering": 0.35}},
    ]);
    let path = directory.join("one.gltf");
    write_gltf(&path, &meshes, &nodes, materials, Some(&two_by_two_png()));
    std::fs::write(
        directory.join("one.labels.json"),
        r#"{"objects": {"Mesh_17": "sofa"}}"#,
    )
    .unwrap();
    path
}

fn close(a: Vec3, b: Vec3) -> bool {
    (a - b).abs().max_element() < 1e-5
}

#[test]
fn a_gltf_scene_keeps_its_transforms_labels_materials_and_texture() {
    let directory = tempfile::tempdir().unwrap();
    let scene = source(write_house(directory.path()), UpAxis::Y)
        .load()
        .unwrap();

    assert_eq!(scene.name, "flat/one.gltf");
    assert_eq!(scene.split, SceneSplit::ValUnseen);
    assert_eq!(scene.wall_height, 2.5);
    assert_eq!(scene.rooms.len(), 1);
    assert_eq!(scene.rooms[0].room_type, RoomType::Kitchen);
    assert_eq!(scene.rooms[0].bounds.min, Vec2::ZERO);
    assert_eq!(scene.rooms[0].bounds.max, Vec2::new(3.0, 2.0));
    assert_eq!(scene.bounds.min, Vec2::ZERO);
    assert_eq!(scene.bounds.max, Vec2::new(8.0, 6.0));

    // The bed is the unit cube scaled by (2, 0.5, 1.6) and moved to (5, 0.25, 4).
    let categories: Vec<ObjectCategory> =
        scene.objects.iter().map(|object| object.category).collect();
    assert_eq!(
        categories,
        [
            ObjectCategory::Bed,
            ObjectCategory::Sofa,
            ObjectCategory::Chair
        ]
    );
    let bed = &scene.objects[0];
    assert!(close(bed.center, Vec3::new(5.0, 0.25, 4.0)), "{bed:?}");
    assert!(
        close(bed.half_extents, Vec3::new(1.0, 0.25, 0.8)),
        "{bed:?}"
    );
    assert_eq!(bed.yaw, 0.0);
    // The chair's cube sits 0.5 m above its labelled parent's origin (7, 0, 1).
    assert!(close(scene.objects[2].center, Vec3::new(7.0, 0.5, 1.0)));
    // Objects lie in the nearest room when no room contains them.
    assert!(scene.objects.iter().all(|object| object.room == 0));

    let mesh = &scene.mesh;
    assert_eq!(mesh.triangles.len(), 2 + 2 + 3 * 12 + 1);
    let classes = |class: SemanticClass| {
        mesh.labels
            .iter()
            .filter(|label| label.class == class)
            .count()
    };
    assert_eq!(classes(SemanticClass::Floor), 4);
    assert_eq!(classes(SemanticClass::Object(ObjectCategory::Bed)), 12);
    assert_eq!(classes(SemanticClass::Object(ObjectCategory::Sofa)), 12);
    assert_eq!(classes(SemanticClass::Object(ObjectCategory::Chair)), 12);
    assert_eq!(classes(SemanticClass::Wall), 1);
    for (index, label) in mesh.labels.iter().enumerate() {
        let is_object = matches!(label.class, SemanticClass::Object(_));
        assert_eq!(label.instance.is_some(), is_object, "triangle {index}");
    }
    // Every cube face still faces outward: its normal points away from the cube's centre.
    for (index, label) in mesh.labels.iter().enumerate() {
        if let Some(instance) = label.instance {
            let [a, b, c] = mesh.triangle(index);
            let normal = (b - a).cross(c - a);
            let centre = scene.objects[instance as usize].center;
            assert!(
                normal.dot((a + b + c) / 3.0 - centre) > 0.0,
                "triangle {index}: {a} {b} {c} around {centre}"
            );
        }
    }
    // The mirrored panel's front faces −x, the mirror image of its node's +x: mirroring the
    // corners alone would have kept the winding and faced +x.
    let [a, b, c] = mesh.triangle(mesh.triangles.len() - 1);
    assert!((b - a).cross(c - a).x < 0.0);

    // Materials: the file's two, then the default; names pick the acoustics.
    assert_eq!(scene.materials.len(), 3);
    let oak = &scene.materials[0];
    assert_eq!(oak.name, "oak_floor");
    assert_eq!(oak.albedo, [0.5, 0.4, 0.3]);
    assert_eq!(oak.pattern, Pattern::Texture { texture: 0 });
    assert_eq!(oak.absorption, [0.15, 0.11, 0.10, 0.07, 0.06, 0.07]);
    let tile = &scene.materials[1];
    assert_eq!(
        tile.pattern,
        Pattern::Checker {
            period: 0.3,
            contrast: 0.25
        }
    );
    assert_eq!(tile.absorption, [0.1, 0.2, 0.3, 0.4, 0.5, 0.6]);
    assert_eq!(tile.scattering, 0.35);
    assert_eq!(scene.materials[2].albedo, [1.0; 3]);
    assert_eq!(mesh.labels[0].material, 0);
    assert_eq!(mesh.labels[4].material, 2);

    // The texture and the floor's texture coordinates come through as written.
    assert_eq!(scene.textures.len(), 1);
    assert_eq!((scene.textures[0].width, scene.textures[0].height), (2, 2));
    assert_eq!(
        scene.textures[0].texels,
        [[255, 0, 0], [0, 255, 0], [0, 0, 255], [255, 255, 255]]
    );
    assert_eq!(mesh.texture_coordinates.len(), mesh.positions.len());
    assert_eq!(mesh.texture_coordinates[1], Vec2::new(0.0, 1.0));
}

#[test]
fn a_z_up_file_is_turned_so_that_its_z_axis_points_up() {
    let directory = tempfile::tempdir().unwrap();
    // A floor in the file's plane z = 0, facing +z, spanning x 0..2 and y 0..3.
    let floor = TestMesh {
        positions: vec![
            [0.0, 0.0, 0.0],
            [2.0, 0.0, 0.0],
            [2.0, 3.0, 0.0],
            [0.0, 3.0, 0.0],
        ],
        texture_coordinates: Vec::new(),
        triangles: vec![[0, 1, 2], [0, 2, 3]],
        material: None,
    };
    let mut bed = node("bed", Some(1));
    bed.translation = [1.0, 2.0, 0.25];
    let path = directory.path().join("one.gltf");
    write_gltf(
        &path,
        &[floor, unit_cube()],
        &[node("floor", Some(0)), bed],
        json!([]),
        None,
    );
    let scene = source(path, UpAxis::Z).load().unwrap();
    // File (x, y, z) is world (x, z, −y).
    assert!(
        scene.mesh.labels[..2]
            .iter()
            .all(|label| label.class == SemanticClass::Floor)
    );
    assert_eq!(scene.bounds.min, Vec2::new(0.0, -3.0));
    assert!(close(scene.objects[0].center, Vec3::new(1.0, 0.25, -2.0)));
}

/// The error of loading `path`, as text.
fn load_error(path: PathBuf) -> String {
    source(path, UpAxis::Y)
        .load()
        .expect_err("the file is bad")
        .to_string()
}

#[test]
fn bad_files_are_errors_that_name_the_file_and_the_place() {
    let directory = tempfile::tempdir().unwrap();
    let path = write_house(directory.path());

    // An unknown category in the sidecar names the sidecar and the node.
    let sidecar = directory.path().join("one.labels.json");
    std::fs::write(&sidecar, r#"{"objects": {"Mesh_17": "hammock"}}"#).unwrap();
    let message = load_error(path.clone());
    assert!(
        message.contains(&sidecar.display().to_string()),
        "{message}"
    );
    assert!(
        message.contains("objects.Mesh_17") && message.contains("hammock"),
        "{message}"
    );
    assert!(
        message.contains("tv_monitor"),
        "lists the categories: {message}"
    );
    std::fs::write(&sidecar, r#"{"object": {}}"#).unwrap();
    let message = load_error(path.clone());
    assert!(
        message.contains("line 1") && message.contains("unknown field"),
        "{message}"
    );
    std::fs::remove_file(&sidecar).unwrap();

    // An unknown category in a node's extras names the node.
    let text = std::fs::read_to_string(&path).unwrap();
    std::fs::write(
        &path,
        text.replace(
            "\"vxn_category\": \"chair\"",
            "\"vxn_category\": \"throne\"",
        ),
    )
    .unwrap();
    let message = load_error(path.clone());
    assert!(
        message.contains("nodes[5].extras.vxn_category") && message.contains("throne"),
        "{message}"
    );

    // A file that is not glTF, an empty one and a missing one name themselves.
    for bytes in [&b"glTF\x02\0\0\0garbage"[..], b""] {
        std::fs::write(&path, bytes).unwrap();
        let message = load_error(path.clone());
        assert!(
            message.contains(&path.display().to_string()) && message.contains("glTF"),
            "{message}"
        );
    }
    let missing = directory.path().join("missing.glb");
    assert!(load_error(missing.clone()).contains(&missing.display().to_string()));

    // A scene with nothing facing up at y = 0 has no floor.
    let raised = directory.path().join("raised.gltf");
    write_gltf(
        &raised,
        &[floor_square([0.0, 0.0], [2.0, 2.0], 1.0, None)],
        &[node("slab", Some(0))],
        json!([]),
        None,
    );
    let message = load_error(raised.clone());
    assert!(
        message.contains(&raised.display().to_string()) && message.contains("has no floor"),
        "{message}"
    );
}

/// What fuzzing the loader found (`vxn-fuzz run glb`), each rebuilt by hand: inputs on which
/// the gltf crate panicked or allocated what a header claimed are errors naming the file.
#[test]
fn malformed_headers_and_documents_that_upset_the_gltf_crate_are_errors() {
    let directory = tempfile::tempdir().unwrap();
    let glb = |declared_length: u32| {
        let mut bytes = b"glTF".to_vec();
        bytes.extend(2u32.to_le_bytes());
        bytes.extend(declared_length.to_le_bytes());
        bytes.extend([0u8; 88]);
        bytes
    };
    // A declared length shorter than the header made the crate subtract past zero; one of
    // 2 GiB made it allocate 2 GiB before reading.
    for (declared, expected) in [
        (4, "declares 4 bytes"),
        (1 << 31, "declares 2147483648 bytes"),
    ] {
        let path = directory.path().join("header.glb");
        std::fs::write(&path, glb(declared)).unwrap();
        let message = load_error(path.clone());
        assert!(message.contains(&path.display().to_string()), "{message}");
        assert!(
            message.contains(expected) && message.contains("has 100"),
            "{message}"
        );
    }
    let cut_short = directory.path().join("short.glb");
    std::fs::write(&cut_short, b"glTF\x02\0").unwrap();
    assert!(load_error(cut_short).contains("cut short"));

    // A POSITION accessor index past the accessors, and an image in a buffer view without a
    // MIME type, made the crate index out of bounds and unwrap nothing.
    let path = write_house(directory.path());
    let house: Value = serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    let mut bad_accessor = house.clone();
    bad_accessor["meshes"][0]["primitives"][0]["attributes"]["POSITION"] = json!(99);
    let mut no_mime_type = house;
    no_mime_type["images"][0]
        .as_object_mut()
        .unwrap()
        .remove("mimeType");
    for document in [bad_accessor, no_mime_type] {
        std::fs::write(&path, document.to_string()).unwrap();
        let message = load_error(path.clone());
        assert!(
            message.contains(&path.display().to_string())
                && message.contains("not a readable glTF 2.0 file"),
            "{message}"
        );
    }
}

#[test]
fn accessors_the_gltf_crate_would_misread_are_errors_naming_the_primitive() {
    let directory = tempfile::tempdir().unwrap();
    let path = write_house(directory.path());
    let house: Value = serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    let primitive = &house["meshes"][0]["primitives"][0];
    let index = |value: &Value| value.as_u64().unwrap() as usize;
    let indices = index(&primitive["indices"]);
    let positions = index(&primitive["attributes"]["POSITION"]);
    let texture_coordinates = index(&primitive["attributes"]["TEXCOORD_0"]);
    let position_view = index(&house["accessors"][positions]["bufferView"]);
    let edited = |edit: &dyn Fn(&mut Value)| {
        let mut document = house.clone();
        edit(&mut document);
        document
    };
    // Float indices hit an `unreachable!` in the crate's reader (found by the coverage-guided
    // fuzzer); the others made it panic on a debug assertion or an index, or read past the
    // elements, depending on the build.
    for (document, field, expected) in [
        (
            edited(&|document| document["accessors"][indices]["componentType"] = json!(5126)),
            "indices",
            "Scalar elements of [U8, U16, U32], found Scalar of F32",
        ),
        (
            edited(&|document| document["accessors"][texture_coordinates]["type"] = json!("VEC3")),
            "attributes.TEXCOORD_0",
            "Vec2 elements",
        ),
        (
            edited(&|document| document["bufferViews"][position_view]["byteStride"] = json!(4)),
            "attributes.POSITION",
            "a stride of at least 12 bytes, found 4 elements and a stride of 4",
        ),
        (
            edited(&|document| document["accessors"][indices]["count"] = json!(0)),
            "indices",
            "at least one element",
        ),
        (
            edited(&|document| document["accessors"][positions]["count"] = json!(1_000_000)),
            "attributes.POSITION",
            "1000000 elements do not fit in bufferView",
        ),
        (
            edited(&|document| {
                document["bufferViews"][position_view]["byteOffset"] = json!(1_000_000)
            }),
            "attributes.POSITION",
            "ends past its buffer",
        ),
    ] {
        std::fs::write(&path, document.to_string()).unwrap();
        let message = load_error(path.clone());
        assert!(
            message.contains(&path.display().to_string())
                && message.contains(&format!("mesh.primitives[0].{field}"))
                && message.contains(expected),
            "{message}"
        );
    }
}

#[test]
fn a_scene_wider_than_a_building_is_an_error_that_suggests_its_units() {
    // A floor 2 km long, as a 20 m house written in centimetres would be were it 100 times
    // smaller; the navigation grid's cell count overflowed on such a file (found by fuzzing).
    let directory = tempfile::tempdir().unwrap();
    let path = directory.path().join("vast.gltf");
    write_gltf(
        &path,
        &[floor_square([0.0, 0.0], [2000.0, 10.0], 0.0, None)],
        &[node("ground", Some(0))],
        json!([]),
        None,
    );
    let message = load_error(path.clone());
    assert!(
        message.contains(&path.display().to_string())
            && message.contains("spans 2000 × 10 m")
            && message.contains("centimetres"),
        "{message}"
    );
}

#[test]
fn node_trees_with_cycles_shared_children_or_great_depth_are_errors() {
    // A node among its own descendants sent the walk round for ever until the stack overflowed
    // (found by coverage-guided fuzzing).
    let directory = tempfile::tempdir().unwrap();
    let path = write_house(directory.path());
    let house: Value = serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    let node_count = house["nodes"].as_array().unwrap().len();
    // write_house's node 5 ("Group") has the child 6 ("seat_mesh").
    let mut cycle = house.clone();
    cycle["nodes"][6]["children"] = json!([5]);
    let mut shared_child = house.clone();
    shared_child["nodes"][3]["children"] = json!([6]);
    let mut chain = house;
    let first_link = node_count;
    let links = 300;
    for link in 0..links {
        let mut value = json!({"name": format!("link_{link}")});
        if link + 1 < links {
            value["children"] = json!([first_link + link + 1]);
        }
        chain["nodes"].as_array_mut().unwrap().push(value);
    }
    chain["scenes"][0]["nodes"]
        .as_array_mut()
        .unwrap()
        .push(json!(first_link));
    for (document, expected) in [
        (cycle, "`nodes[5]`: is reached twice"),
        (shared_child, "`nodes[6]`: is reached twice"),
        (chain, "levels deep in the node tree"),
    ] {
        std::fs::write(&path, document.to_string()).unwrap();
        let message = load_error(path.clone());
        assert!(
            message.contains(&path.display().to_string()) && message.contains(expected),
            "{message}"
        );
    }
}
