use std::collections::{BTreeMap, HashMap};
use std::io::Cursor;

use glam::{Vec2, Vec3};
use serde_json::{Value, json};
use vxn_components::{
    InstanceId, Material, MaterialId, ObjectCategory, Pattern, RoomId, RoomType, Scene,
    SemanticClass, Texture,
};

/// Why a scene could not be written as binary glTF.
#[derive(Debug, thiserror::Error)]
pub enum GlbExportError {
    /// One of the scene's textures could not be encoded as PNG (its texels do not fill its size).
    #[error("texture {index} cannot be encoded as PNG")]
    Texture {
        /// Index of the texture in `Scene::textures`.
        index: usize,
        /// What the encoder said.
        #[source]
        reason: image::ImageError,
    },
    /// The file would be larger than the 32-bit lengths of the GLB format can say.
    #[error("the scene needs {bytes} bytes, more than one GLB file holds (4 GiB)")]
    TooLarge {
        /// The bytes the file would need.
        bytes: usize,
    },
}

/// Writes `scene` as binary glTF 2.0 (GLB) in the vxn convention, which the scene loader reads
/// back and any glTF viewer opens: metres, y up, identity node transforms (positions are world
/// coordinates) and the mesh's winding (counter-clockwise front faces, as glTF's).
///
/// Nodes, in this order, each with one mesh of one primitive per material (ascending material
/// id; `u32` indices, `POSITION` with its bounds, `TEXCOORD_0` when the mesh has texture
/// coordinates):
/// - one node per room, named `{room type}.{room id}` with extras `{"vxn_room": room type}`,
///   holding the floor triangles whose centroid lies in the room ([`Scene::room_at`]);
/// - `floor` (the other floor triangles: doorways), `walls` and `ceiling`, with extras
///   `{"vxn_class": "floor" | "wall" | "ceiling"}`;
/// - one node per object instance, named `{category}.{instance id}` with extras
///   `{"vxn_category": category}`, holding the triangles labelled with that instance.
///
/// Materials follow `Scene::materials`: name, `baseColorFactor` = albedo with alpha 1 (both
/// linear), metallic 0, a nearest-texel repeating base-colour texture for a `Pattern::Texture`
/// (the scene's textures as PNG images in the binary chunk), and extras `vxn_pattern` (the
/// pattern as serde JSON), `vxn_absorption` and `vxn_scattering`. The glTF scene's extras carry
/// `vxn_wall_height`. Nodes without triangles are left out.
///
/// The layout of a GLB file (a 12-byte header, a JSON chunk padded with spaces, a binary chunk
/// padded with zeros, every chunk 4-byte aligned) follows the glTF 2.0 specification's "GLB File
/// Format Specification" (<https://registry.khronos.org/glTF/specs/2.0/glTF-2.0.html>).
pub fn write_glb(scene: &Scene) -> Result<Vec<u8>, GlbExportError> {
    let mut document = Document::default();
    let mut nodes = Vec::new();
    for (node, primitives) in node_contents(scene) {
        let mesh_primitives: Vec<Value> = primitives
            .into_iter()
            .map(|(material, triangles)| document.primitive(scene, material, &triangles))
            .collect();
        let name = node.name(scene);
        document
            .meshes
            .push(json!({"name": name, "primitives": mesh_primitives}));
        nodes.push(json!({
            "name": name,
            "mesh": document.meshes.len() - 1,
            "extras": node.extras(scene),
        }));
    }
    let images = scene
        .textures
        .iter()
        .enumerate()
        .map(|(index, texture)| {
            let png =
                png_bytes(texture).map_err(|reason| GlbExportError::Texture { index, reason })?;
            let view = document.binary.push_view(&png, None);
            Ok(json!({"bufferView": view, "mimeType": "image/png"}))
        })
        .collect::<Result<Vec<Value>, GlbExportError>>()?;
    let textures: Vec<Value> = (0..images.len())
        .map(|image| json!({"source": image, "sampler": 0}))
        .collect();

    let mut root = json!({
        "asset": {"version": "2.0", "generator": "vxn-engine"},
        "scene": 0,
        "scenes": [{"name": scene.name, "extras": {"vxn_wall_height": scene.wall_height}}],
    });
    set_array(
        &mut root["scenes"][0],
        "nodes",
        (0..nodes.len()).map(Value::from).collect(),
    );
    set_array(&mut root, "nodes", nodes);
    set_array(&mut root, "meshes", document.meshes);
    set_array(
        &mut root,
        "materials",
        scene.materials.iter().map(material_json).collect(),
    );
    set_array(&mut root, "accessors", document.accessors);
    set_array(&mut root, "bufferViews", document.binary.views);
    if !document.binary.bytes.is_empty() {
        root["buffers"] = json!([{"byteLength": document.binary.bytes.len()}]);
    }
    if !images.is_empty() {
        // glTF's NEAREST (9728) filters and REPEAT (10497) wrapping: how `Pattern::Texture`
        // samples.
        root["samplers"] =
            json!([{"magFilter": 9728, "minFilter": 9728, "wrapS": 10497, "wrapT": 10497}]);
    }
    set_array(&mut root, "images", images);
    set_array(&mut root, "textures", textures);
    let json = serde_json::to_vec(&root).expect("a JSON value always serializes");
    glb_container(json, document.binary.bytes)
}

/// Sets `object[key]` to `values`, unless there are none: glTF arrays, where present, are not
/// empty.
fn set_array(object: &mut Value, key: &str, values: Vec<Value>) {
    if !values.is_empty() {
        object[key] = Value::Array(values);
    }
}

/// The node of the exported file a triangle belongs to; nodes are written in this order.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
enum NodeKind {
    Room(RoomId),
    /// Floor outside every room: the doorways.
    Doorways,
    Walls,
    Ceiling,
    Object {
        instance: Option<InstanceId>,
        category: ObjectCategory,
    },
}

impl NodeKind {
    /// The node of `scene`'s triangle `index`.
    fn of_triangle(scene: &Scene, index: usize) -> NodeKind {
        let label = scene.mesh.labels[index];
        match label.class {
            SemanticClass::Floor => {
                let centroid = scene.mesh.triangle(index).into_iter().sum::<Vec3>() / 3.0;
                match scene.room_at(Vec2::new(centroid.x, centroid.z)) {
                    Some(room) => NodeKind::Room(room),
                    None => NodeKind::Doorways,
                }
            }
            SemanticClass::Wall => NodeKind::Walls,
            SemanticClass::Ceiling => NodeKind::Ceiling,
            SemanticClass::Object(category) => NodeKind::Object {
                instance: label.instance,
                category,
            },
        }
    }

    /// The node's name: `kitchen.2`, `floor`, `walls`, `ceiling`, `bed.14` (`bed` for object
    /// triangles of no instance).
    fn name(self, scene: &Scene) -> String {
        match self {
            NodeKind::Room(id) => format!("{}.{id}", room_type(scene, id).name()),
            NodeKind::Doorways => "floor".to_owned(),
            NodeKind::Walls => "walls".to_owned(),
            NodeKind::Ceiling => "ceiling".to_owned(),
            NodeKind::Object {
                instance: Some(instance),
                category,
            } => format!("{}.{instance}", category.name()),
            NodeKind::Object {
                instance: None,
                category,
            } => category.name().to_owned(),
        }
    }

    /// The node's label in the convention's extras.
    fn extras(self, scene: &Scene) -> Value {
        match self {
            NodeKind::Room(id) => json!({"vxn_room": room_type(scene, id)}),
            NodeKind::Doorways => json!({"vxn_class": SemanticClass::Floor}),
            NodeKind::Walls => json!({"vxn_class": SemanticClass::Wall}),
            NodeKind::Ceiling => json!({"vxn_class": SemanticClass::Ceiling}),
            NodeKind::Object { category, .. } => json!({"vxn_category": category}),
        }
    }
}

/// The type of `scene`'s room `id`, one that [`Scene::room_at`] returned.
fn room_type(scene: &Scene, id: RoomId) -> RoomType {
    scene
        .rooms
        .iter()
        .find(|room| room.id == id)
        .map(|room| room.room_type)
        .expect("`Scene::room_at` returns the id of one of the scene's rooms")
}

/// Every node's triangles (indices into the scene's mesh) grouped by material, nodes and
/// materials in ascending order.
fn node_contents(scene: &Scene) -> BTreeMap<NodeKind, BTreeMap<MaterialId, Vec<usize>>> {
    let mut nodes: BTreeMap<NodeKind, BTreeMap<MaterialId, Vec<usize>>> = BTreeMap::new();
    for (index, label) in scene.mesh.labels.iter().enumerate() {
        nodes
            .entry(NodeKind::of_triangle(scene, index))
            .or_default()
            .entry(label.material)
            .or_default()
            .push(index);
    }
    nodes
}

/// The glTF material of a vxn material.
fn material_json(material: &Material) -> Value {
    let [red, green, blue] = material.albedo;
    let mut pbr = json!({
        "baseColorFactor": [red, green, blue, 1.0],
        "metallicFactor": 0.0,
        "roughnessFactor": 1.0,
    });
    if let Pattern::Texture { texture } = material.pattern {
        pbr["baseColorTexture"] = json!({"index": texture});
    }
    json!({
        "name": material.name,
        "pbrMetallicRoughness": pbr,
        "extras": {
            "vxn_pattern": material.pattern,
            "vxn_absorption": material.absorption,
            "vxn_scattering": material.scattering,
        },
    })
}

/// The texture as a PNG file.
fn png_bytes(texture: &Texture) -> Result<Vec<u8>, image::ImageError> {
    let texels: Vec<u8> = texture.texels.iter().flatten().copied().collect();
    let mut png = Vec::new();
    image::ImageEncoder::write_image(
        image::codecs::png::PngEncoder::new(Cursor::new(&mut png)),
        &texels,
        texture.width,
        texture.height,
        image::ExtendedColorType::Rgb8,
    )?;
    Ok(png)
}

/// The parts of the glTF document built triangle group by triangle group.
#[derive(Default)]
struct Document {
    accessors: Vec<Value>,
    meshes: Vec<Value>,
    binary: BinaryChunk,
}

/// glTF's `componentType` of 32-bit floats and of unsigned 32-bit integers.
const FLOAT: u32 = 5126;
const UNSIGNED_INT: u32 = 5125;
/// glTF's buffer view targets of vertex attributes and of indices.
const ARRAY_BUFFER: u32 = 34962;
const ELEMENT_ARRAY_BUFFER: u32 = 34963;

impl Document {
    /// The primitive of `triangles` (indices into the scene's mesh) of one material: its
    /// vertices are those the triangles use, in order of first use, re-indexed from 0.
    fn primitive(&mut self, scene: &Scene, material: MaterialId, triangles: &[usize]) -> Value {
        let mesh = &scene.mesh;
        let mut local_index: HashMap<u32, u32> = HashMap::new();
        let mut vertices: Vec<u32> = Vec::new();
        let mut indices: Vec<u32> = Vec::with_capacity(triangles.len() * 3);
        for &triangle in triangles {
            for vertex in mesh.triangles[triangle] {
                let local = *local_index.entry(vertex).or_insert_with(|| {
                    vertices.push(vertex);
                    vertices.len() as u32 - 1
                });
                indices.push(local);
            }
        }
        let positions: Vec<Vec3> = vertices
            .iter()
            .map(|&vertex| mesh.positions[vertex as usize])
            .collect();
        let (min, max) = positions.iter().fold(
            (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
            |(min, max), &position| (min.min(position), max.max(position)),
        );
        let position_values: Vec<f32> = positions.iter().flat_map(|p| p.to_array()).collect();
        let mut attributes = json!({
            "POSITION": self.accessor(
                little_endian(&position_values),
                json!({"componentType": FLOAT, "count": positions.len(), "type": "VEC3",
                       "min": min.to_array(), "max": max.to_array()}),
                ARRAY_BUFFER,
            ),
        });
        if !mesh.texture_coordinates.is_empty() {
            let coordinates: Vec<f32> = vertices
                .iter()
                .flat_map(|&vertex| mesh.texture_coordinates[vertex as usize].to_array())
                .collect();
            attributes["TEXCOORD_0"] = self.accessor(
                little_endian(&coordinates),
                json!({"componentType": FLOAT, "count": vertices.len(), "type": "VEC2"}),
                ARRAY_BUFFER,
            );
        }
        let index_bytes: Vec<u8> = indices
            .iter()
            .flat_map(|index| index.to_le_bytes())
            .collect();
        let indices_accessor = self.accessor(
            index_bytes,
            json!({"componentType": UNSIGNED_INT, "count": indices.len(), "type": "SCALAR"}),
            ELEMENT_ARRAY_BUFFER,
        );
        json!({"attributes": attributes, "indices": indices_accessor, "material": material})
    }

    /// Puts `bytes` in a buffer view of its own and returns the index of a new accessor of it,
    /// described by `description` (component type, count, type, bounds).
    fn accessor(&mut self, bytes: Vec<u8>, mut description: Value, target: u32) -> Value {
        description["bufferView"] = json!(self.binary.push_view(&bytes, Some(target)));
        self.accessors.push(description);
        json!(self.accessors.len() - 1)
    }
}

/// The little-endian bytes of 32-bit floats, as glTF stores them.
fn little_endian(values: &[f32]) -> Vec<u8> {
    values
        .iter()
        .flat_map(|value| value.to_le_bytes())
        .collect()
}

/// The binary chunk: the one buffer every buffer view points into.
#[derive(Default)]
struct BinaryChunk {
    bytes: Vec<u8>,
    views: Vec<Value>,
}

impl BinaryChunk {
    /// Appends `data` at the next 4-byte boundary (glTF's alignment of 32-bit components) as a
    /// new buffer view and returns the view's index.
    fn push_view(&mut self, data: &[u8], target: Option<u32>) -> usize {
        self.bytes.resize(self.bytes.len().next_multiple_of(4), 0);
        let mut view =
            json!({"buffer": 0, "byteOffset": self.bytes.len(), "byteLength": data.len()});
        if let Some(target) = target {
            view["target"] = json!(target);
        }
        self.bytes.extend_from_slice(data);
        self.views.push(view);
        self.views.len() - 1
    }
}

/// The GLB container: header (magic `glTF`, version 2, total length), the JSON chunk padded
/// with spaces and, when there is binary data, the BIN chunk padded with zeros.
fn glb_container(mut json: Vec<u8>, mut binary: Vec<u8>) -> Result<Vec<u8>, GlbExportError> {
    const JSON_CHUNK: u32 = 0x4E4F_534A;
    const BINARY_CHUNK: u32 = 0x004E_4942;
    json.resize(json.len().next_multiple_of(4), b' ');
    binary.resize(binary.len().next_multiple_of(4), 0);
    let mut chunks = vec![(JSON_CHUNK, json)];
    if !binary.is_empty() {
        chunks.push((BINARY_CHUNK, binary));
    }
    let total = 12 + chunks.iter().map(|(_, data)| 8 + data.len()).sum::<usize>();
    let length =
        |bytes: usize| u32::try_from(bytes).map_err(|_| GlbExportError::TooLarge { bytes });
    let mut glb = Vec::with_capacity(total);
    glb.extend_from_slice(b"glTF");
    glb.extend_from_slice(&2u32.to_le_bytes());
    glb.extend_from_slice(&length(total)?.to_le_bytes());
    for (kind, data) in chunks {
        glb.extend_from_slice(&length(data.len())?.to_le_bytes());
        glb.extend_from_slice(&kind.to_le_bytes());
        glb.extend_from_slice(&data);
    }
    Ok(glb)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The little-endian `u32` at `offset`.
    fn word(bytes: &[u8], offset: usize) -> u32 {
        u32::from_le_bytes(bytes[offset..offset + 4].try_into().unwrap())
    }

    #[test]
    fn the_container_has_the_specified_header_and_aligned_chunks() {
        let glb = glb_container(b"{\"a\":1}".to_vec(), vec![1, 2, 3, 4, 5]).unwrap();
        assert_eq!(&glb[0..4], b"glTF");
        assert_eq!(word(&glb, 4), 2);
        assert_eq!(word(&glb, 8) as usize, glb.len());
        // The 7 bytes of JSON padded with one space; the 5 binary bytes padded with 3 zeros.
        assert_eq!(word(&glb, 12), 8);
        assert_eq!(&glb[16..20], b"JSON");
        assert_eq!(&glb[20..28], b"{\"a\":1} ");
        assert_eq!(word(&glb, 28), 8);
        assert_eq!(&glb[32..36], b"BIN\0");
        assert_eq!(&glb[36..44], &[1, 2, 3, 4, 5, 0, 0, 0]);
        assert_eq!(glb.len(), 44);
    }

    #[test]
    fn a_container_without_binary_data_has_no_binary_chunk() {
        let glb = glb_container(b"{}".to_vec(), Vec::new()).unwrap();
        assert_eq!(glb.len(), 12 + 8 + 4);
        assert_eq!(word(&glb, 8), 24);
    }

    #[test]
    fn buffer_views_start_at_four_byte_boundaries() {
        let mut chunk = BinaryChunk::default();
        chunk.push_view(&[7; 5], None);
        let second = chunk.push_view(&[9; 4], Some(ARRAY_BUFFER));
        assert_eq!(chunk.views[second]["byteOffset"], 8);
        assert_eq!(chunk.views[second]["target"], ARRAY_BUFFER);
        assert_eq!(&chunk.bytes[5..8], &[0, 0, 0]);
        assert_eq!(chunk.bytes.len(), 12);
    }
}
