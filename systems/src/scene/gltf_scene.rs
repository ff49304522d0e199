use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use glam::{Mat4, Vec2, Vec3};
use serde::{Deserialize, Serialize};
use vxn_components::{
    ConfigError, FLOOR_NORMAL_MIN_UP, InstanceId, Material, MaterialId, ObjectCategory,
    ObjectInstance, Pattern, Rect, Room, RoomId, RoomType, Scene, SceneSplit, SemanticClass,
    Texture, TextureId, TriangleLabel, TriangleMesh, is_floor_triangle, nearest_room,
};

use super::materials::acoustics_of_material_name;
use super::scene_source::{SceneError, SceneSource};

/// An unlabelled triangle facing up counts as floor when every corner lies within this height
/// of y = 0, metres (the navigation grid's default `max_climb`).
const FLOOR_HEIGHT_TOLERANCE: f32 = 0.05;
/// Extras keys of the vxn GLB convention.
const CATEGORY_KEY: &str = "vxn_category";
const ROOM_KEY: &str = "vxn_room";
const CLASS_KEY: &str = "vxn_class";

/// Which axis of a file points up. glTF's own convention is +y; Matterport3D's GLBs, as Habitat
/// reads them, have +z up.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum UpAxis {
    #[default]
    Y,
    Z,
}

/// A scene read from a glTF 2.0 file (`.glb`, or `.gltf` with its buffers and images beside it).
///
/// The vxn GLB convention (what `scene export` writes and what this reads):
/// - Metres, +y up (or +z with [`UpAxis::Z`], turned so that file +z is world +y and file +y
///   world −z), the walkable floor at y = 0; node transforms are applied down the node tree.
/// - A node's label is the first found of: its entry in the sidecar `NAME.labels.json` beside
///   `NAME.glb` (`{"objects": {"node name": "category"}, "rooms": {"node name": "room_type"}}`);
///   its glTF `extras` `{"vxn_category": "bed"}`, `{"vxn_room": "kitchen"}` or
///   `{"vxn_class": "floor" | "wall" | "ceiling"}`; its name, when the name is a category, room
///   type or class name (`tv_monitor`, `living_room`) alone or followed by a suffix that starts
///   with `.`, `_`, `-` or a digit (`bed.001`, `chair_3`). Children without a label of their own
///   inherit their parent's.
/// - Each node labelled with a category is one object instance: its triangles (its
///   descendants' too) are that category's, and the instance's box is their axis-aligned
///   bounding box (yaw 0), in the room that contains its centre (or the nearest room).
/// - Each node labelled with a room type is one room: its rectangle is the floor-plane bounding
///   box of its triangles.
/// - Triangles of room nodes and of unlabelled nodes are classed by their shape: facing up with
///   every corner within 0.05 m of y = 0 is floor, facing down is ceiling, anything else wall.
/// - Materials keep their name and base colour; a base-colour texture becomes a
///   [`Pattern::Texture`] sampled at `TEXCOORD_n`. Material `extras` may give `vxn_pattern` (a
///   [`Pattern`] as JSON), `vxn_absorption` (six octave-band coefficients) and `vxn_scattering`;
///   otherwise the acoustics come from words in the material's name (carpet, curtain, tile,
///   glass, wood, …; see `acoustics_of_material_name`), painted plasterboard by default.
/// - The glTF scene's `extras` may give `vxn_wall_height`; otherwise it is the highest vertex.
/// - Loaded scenes have no doors.
#[derive(Clone, Debug, PartialEq)]
pub struct GltfScene {
    /// The file to read.
    pub path: PathBuf,
    /// The scene's name, as episode files' `scene_id` name it: the path relative to the scene
    /// directory, with `/` between components.
    pub name: String,
    pub split: SceneSplit,
    pub up_axis: UpAxis,
}

impl SceneSource for GltfScene {
    fn load(&self) -> Result<Scene, SceneError> {
        let labels = SidecarLabels::read(&sidecar_path(&self.path))?;
        let (document, buffers, images) = read_gltf(&self.path)?;
        let invalid = |key: String, message: String| {
            SceneError::File(ConfigError::new(key, message).in_file(&self.path, None))
        };
        let textures = images
            .iter()
            .enumerate()
            .map(|(index, image)| {
                texture_of(image).map_err(|message| invalid(format!("images[{index}]"), message))
            })
            .collect::<Result<Vec<Texture>, SceneError>>()?;
        let mut materials = document
            .materials()
            .map(|material| material_of(&material, &textures))
            .collect::<Result<Vec<Material>, (String, String)>>()
            .map_err(|(key, message)| invalid(key, message))?;
        // Primitives without a material get glTF's default, appended after the file's own
        // when some primitive uses it.
        let default_material = MaterialId::try_from(materials.len())
            .map_err(|_| invalid("materials".into(), "more than 65 535 materials".into()))?;

        let mut builder = SceneBuilder {
            up: match self.up_axis {
                UpAxis::Y => Mat4::IDENTITY,
                UpAxis::Z => Mat4::from_rotation_x(-std::f32::consts::FRAC_PI_2),
            },
            buffers: &buffers,
            labels: &labels,
            default_material,
            mesh: TriangleMesh::default(),
            rooms: Vec::new(),
            objects: Vec::new(),
            added_nodes: vec![false; document.nodes().len()],
        };
        let scene = document
            .default_scene()
            .or_else(|| document.scenes().next())
            .ok_or_else(|| invalid("scenes".into(), "expected at least one scene".into()))?;
        for node in scene.nodes() {
            builder
                .add_node(&node, builder.up, None, 0)
                .map_err(|(key, message)| invalid(key, message))?;
        }
        let wall_height = match extras_object(scene.extras()).remove("vxn_wall_height") {
            Some(value) => value
                .as_f64()
                .filter(|height| height.is_finite() && *height > 0.0)
                .ok_or_else(|| {
                    invalid(
                        "scenes.extras.vxn_wall_height".into(),
                        format!("expected a positive number of metres, found {value}"),
                    )
                })? as f32,
            None => builder
                .mesh
                .positions
                .iter()
                .map(|position| position.y)
                .fold(0.0, f32::max),
        };
        if builder
            .mesh
            .labels
            .iter()
            .any(|label| label.material == default_material)
        {
            materials.push(default_material_of());
        }
        builder.finish(self, wall_height, materials, textures)
    }
}

/// The widest scene the loader takes, metres along x or z: a building, not a city. Wider ones
/// are mostly files in other units, and their navigation grids would not fit in memory.
const MAX_SCENE_SPAN: f32 = 1000.0;

/// The bytes that start every binary glTF file, and the size of its header (magic, version,
/// length).
const GLB_MAGIC: &[u8; 4] = b"glTF";
const GLB_HEADER_BYTES: usize = 12;

/// Reads a glTF file with its buffers and images (those beside a `.gltf` are read relative to
/// it). Guards the gltf crate from what it does not check itself: a binary header is checked
/// against the file's size before anything is allocated by it, and a panic inside the crate on
/// a malformed document becomes an error.
fn read_gltf(
    path: &Path,
) -> Result<
    (
        gltf::Document,
        Vec<gltf::buffer::Data>,
        Vec<gltf::image::Data>,
    ),
    ConfigError,
> {
    let in_file = |message: String| ConfigError::whole(message).in_file(path, None);
    let bytes = std::fs::read(path).map_err(|error| in_file(format!("cannot be read: {error}")))?;
    if bytes.starts_with(GLB_MAGIC) {
        check_glb_header(&bytes).map_err(in_file)?;
    }
    let read = || -> Result<_, gltf::Error> {
        let gltf = gltf::Gltf::from_slice(&bytes)?;
        let buffers = gltf::import_buffers(&gltf.document, path.parent(), gltf.blob)?;
        let images = gltf::import_images(&gltf.document, path.parent(), &buffers)?;
        Ok((gltf.document, buffers, images))
    };
    match std::panic::catch_unwind(std::panic::AssertUnwindSafe(read)) {
        Ok(Ok(imported)) => Ok(imported),
        Ok(Err(error)) => Err(in_file(format!("is not a readable glTF 2.0 file: {error}"))),
        Err(panic) => {
            let reason = panic
                .downcast_ref::<String>()
                .map(String::as_str)
                .or_else(|| panic.downcast_ref::<&str>().copied())
                .unwrap_or("no reason given");
            Err(in_file(format!(
                "is not a readable glTF 2.0 file: the glTF reader failed on it ({reason})"
            )))
        }
    }
}

/// Checks a binary glTF header: version 2, and a declared length that covers the header and
/// a chunk header and does not exceed the file (glTF 2.0, chapter "GLB File Format
/// Specification").
fn check_glb_header(bytes: &[u8]) -> Result<(), String> {
    let word = |offset: usize| {
        bytes
            .get(offset..offset + 4)
            .map(|word| u32::from_le_bytes([word[0], word[1], word[2], word[3]]))
    };
    let (Some(version), Some(length)) = (word(4), word(8)) else {
        return Err(format!(
            "is not a readable glTF 2.0 file: its binary header is cut short ({} bytes)",
            bytes.len()
        ));
    };
    if version != 2 {
        return Err(format!(
            "is not a readable glTF 2.0 file: its binary header says version {version}, expected 2"
        ));
    }
    let declared = length as usize;
    if declared < GLB_HEADER_BYTES + 8 || declared > bytes.len() {
        return Err(format!(
            "is not a readable glTF 2.0 file: its binary header declares {declared} bytes, and \
             the file has {}",
            bytes.len()
        ));
    }
    Ok(())
}

/// Where the sidecar of labels of `path` lives: `NAME.labels.json` beside `NAME.glb`.
fn sidecar_path(path: &Path) -> PathBuf {
    path.with_extension("labels.json")
}

/// What a node is labelled as.
#[derive(Clone, Copy, Debug, PartialEq)]
enum NodeLabel {
    Object(ObjectCategory),
    Room(RoomType),
    Class(SemanticClass),
}

/// The sidecar's labels by node name.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct SidecarFile {
    #[serde(default)]
    objects: BTreeMap<String, String>,
    #[serde(default)]
    rooms: BTreeMap<String, String>,
}

/// The labels of a scene's sidecar file, checked: every category and room type is a known one.
#[derive(Debug, Default)]
struct SidecarLabels {
    by_node_name: BTreeMap<String, NodeLabel>,
}

impl SidecarLabels {
    /// Reads the sidecar at `path`; no file means no labels.
    fn read(path: &Path) -> Result<SidecarLabels, ConfigError> {
        let text = match std::fs::read_to_string(path) {
            Ok(text) => text,
            Err(error) if error.kind() == std::io::ErrorKind::NotFound => {
                return Ok(SidecarLabels::default());
            }
            Err(error) => {
                return Err(
                    ConfigError::whole(format!("cannot be read: {error}")).in_file(path, None)
                );
            }
        };
        let file: SidecarFile = serde_json::from_str(&text).map_err(|error| {
            ConfigError::whole(format!(
                "expected {{\"objects\": {{node name: category}}, \"rooms\": {{node name: room type}}}}: {error}"
            ))
            .in_file(path, Some((error.line(), error.column())))
        })?;
        let mut by_node_name = BTreeMap::new();
        for (node, name) in &file.objects {
            let category = ObjectCategory::from_name(name).ok_or_else(|| {
                ConfigError::new(format!("objects.{node}"), unknown_category(name))
                    .in_file(path, None)
            })?;
            by_node_name.insert(node.clone(), NodeLabel::Object(category));
        }
        for (node, name) in &file.rooms {
            let room_type = RoomType::from_name(name).ok_or_else(|| {
                ConfigError::new(format!("rooms.{node}"), unknown_room_type(name))
                    .in_file(path, None)
            })?;
            by_node_name.insert(node.clone(), NodeLabel::Room(room_type));
        }
        Ok(SidecarLabels { by_node_name })
    }
}

fn unknown_category(name: &str) -> String {
    let known: Vec<&str> = ObjectCategory::ALL
        .iter()
        .map(|category| category.name())
        .collect();
    format!(
        "expected one of the object categories {}, found `{name}`",
        known.join(", ")
    )
}

fn unknown_room_type(name: &str) -> String {
    let known: Vec<&str> = RoomType::ALL.iter().map(|room| room.name()).collect();
    format!(
        "expected one of the room types {}, found `{name}`",
        known.join(", ")
    )
}

fn class_named(name: &str) -> Option<SemanticClass> {
    match name {
        "floor" => Some(SemanticClass::Floor),
        "wall" => Some(SemanticClass::Wall),
        "ceiling" => Some(SemanticClass::Ceiling),
        _ => None,
    }
}

/// The label a node's name gives it: a category, room type or class name alone or followed by
/// a suffix starting with `.`, `_`, `-` or a digit. The longest matching name wins, so that
/// `tv_monitor` is not `tv` and `living_room_2` is a living room.
fn label_of_name(name: &str) -> Option<NodeLabel> {
    let lower = name.to_ascii_lowercase();
    let matches = |known: &str| {
        lower.strip_prefix(known).is_some_and(|rest| {
            rest.chars()
                .next()
                .is_none_or(|next| matches!(next, '.' | '_' | '-') || next.is_ascii_digit())
        })
    };
    let objects = ObjectCategory::ALL
        .into_iter()
        .map(|category| (category.name(), NodeLabel::Object(category)));
    let rooms = RoomType::ALL
        .into_iter()
        .map(|room| (room.name(), NodeLabel::Room(room)));
    let classes = ["floor", "wall", "ceiling"]
        .into_iter()
        .filter_map(|class| Some((class, NodeLabel::Class(class_named(class)?))));
    objects
        .chain(rooms)
        .chain(classes)
        .filter(|(known, _)| matches(known))
        .max_by_key(|(known, _)| known.len())
        .map(|(_, label)| label)
}

/// A glTF object's extras as a JSON object, parsed once; empty when it has none or they are
/// not an object.
fn extras_object(extras: &gltf::json::Extras) -> serde_json::Map<String, serde_json::Value> {
    extras
        .as_ref()
        .and_then(|raw| serde_json::from_str(raw.get()).ok())
        .unwrap_or_default()
}

/// The label a node's extras give it, or an error message for an unknown name.
fn label_of_extras(extras: &gltf::json::Extras) -> Result<Option<NodeLabel>, (String, String)> {
    let mut extras = extras_object(extras);
    let mut text = |key: &str| match extras.remove(key) {
        None => Ok(None),
        Some(serde_json::Value::String(text)) => Ok(Some(text)),
        Some(other) => Err((
            format!("extras.{key}"),
            format!("expected a string, found {other}"),
        )),
    };
    if let Some(name) = text(CATEGORY_KEY)? {
        let category = ObjectCategory::from_name(&name)
            .ok_or_else(|| (format!("extras.{CATEGORY_KEY}"), unknown_category(&name)))?;
        return Ok(Some(NodeLabel::Object(category)));
    }
    if let Some(name) = text(ROOM_KEY)? {
        let room = RoomType::from_name(&name)
            .ok_or_else(|| (format!("extras.{ROOM_KEY}"), unknown_room_type(&name)))?;
        return Ok(Some(NodeLabel::Room(room)));
    }
    if let Some(name) = text(CLASS_KEY)? {
        let class = class_named(&name).ok_or_else(|| {
            (
                format!("extras.{CLASS_KEY}"),
                format!("expected floor, wall or ceiling, found `{name}`"),
            )
        })?;
        return Ok(Some(NodeLabel::Class(class)));
    }
    Ok(None)
}

/// The texels of a decoded glTF image as 8-bit sRGB colours (16-bit channels keep their high
/// byte, grey images repeat their one channel, alpha is dropped).
fn texture_of(image: &gltf::image::Data) -> Result<Texture, String> {
    use gltf::image::Format;
    let (channels, bytes_per_channel) = match image.format {
        Format::R8 => (1, 1),
        Format::R8G8 => (2, 1),
        Format::R8G8B8 => (3, 1),
        Format::R8G8B8A8 => (4, 1),
        Format::R16 => (1, 2),
        Format::R16G16 => (2, 2),
        Format::R16G16B16 => (3, 2),
        Format::R16G16B16A16 => (4, 2),
        other => {
            return Err(format!(
                "expected an 8- or 16-bit image, found {other:?} texels"
            ));
        }
    };
    let stride = channels * bytes_per_channel;
    let texel_count = image.width as usize * image.height as usize;
    if image.pixels.len() != texel_count * stride {
        return Err(format!(
            "expected {texel_count} texels of {stride} bytes, found {} bytes",
            image.pixels.len()
        ));
    }
    // 16-bit channels are stored little-endian: the high byte comes second.
    let high_byte = bytes_per_channel - 1;
    let texels = image
        .pixels
        .chunks_exact(stride)
        .map(|texel| {
            let channel = |index: usize| texel[index * bytes_per_channel + high_byte];
            match channels {
                1 | 2 => [channel(0); 3],
                _ => [channel(0), channel(1), channel(2)],
            }
        })
        .collect();
    Ok(Texture {
        width: image.width,
        height: image.height,
        texels,
    })
}

/// A glTF material as a scene material; an error gives the key and what was expected.
fn material_of(
    material: &gltf::Material,
    textures: &[Texture],
) -> Result<Material, (String, String)> {
    let index = material.index().unwrap_or_default();
    let key = |field: &str| format!("materials[{index}].{field}");
    let name = material
        .name()
        .map_or_else(|| format!("material_{index}"), str::to_owned);
    let pbr = material.pbr_metallic_roughness();
    let [red, green, blue, _] = pbr.base_color_factor();
    let albedo = [red, green, blue];
    if !albedo.iter().all(|value| value.is_finite()) {
        return Err((
            key("pbrMetallicRoughness.baseColorFactor"),
            format!("expected finite colours, found {albedo:?}"),
        ));
    }
    let mut extras = extras_object(material.extras());
    let pattern = match extras.remove("vxn_pattern") {
        Some(value) => serde_json::from_value::<Pattern>(value).map_err(|error| {
            (
                key("extras.vxn_pattern"),
                format!("expected a vxn pattern: {error}"),
            )
        })?,
        None => match pbr.base_color_texture() {
            Some(info) => {
                let image = info.texture().source().index();
                if image >= textures.len() {
                    return Err((
                        key("pbrMetallicRoughness.baseColorTexture"),
                        format!("names image {image}, which the file does not have"),
                    ));
                }
                let texture = TextureId::try_from(image).map_err(|_| {
                    (
                        key("pbrMetallicRoughness.baseColorTexture"),
                        "more than 65 535 images".to_owned(),
                    )
                })?;
                Pattern::Texture { texture }
            }
            None => Pattern::Solid,
        },
    };
    let (mut absorption, mut scattering) = acoustics_of_material_name(&name);
    if let Some(value) = extras.remove("vxn_absorption") {
        absorption = serde_json::from_value::<[f32; 6]>(value.clone())
            .ok()
            .filter(|bands| bands.iter().all(|band| (0.0..=1.0).contains(band)))
            .ok_or_else(|| {
                (
                    key("extras.vxn_absorption"),
                    format!("expected six coefficients in [0, 1], found {value}"),
                )
            })?;
    }
    if let Some(value) = extras.remove("vxn_scattering") {
        scattering = value
            .as_f64()
            .filter(|fraction| (0.0..=1.0).contains(fraction))
            .ok_or_else(|| {
                (
                    key("extras.vxn_scattering"),
                    format!("expected a fraction in [0, 1], found {value}"),
                )
            })? as f32;
    }
    Ok(Material {
        name,
        albedo,
        pattern,
        absorption,
        scattering,
    })
}

/// The material of primitives that name none: glTF's default (white), painted plasterboard.
fn default_material_of() -> Material {
    let name = "default".to_owned();
    let (absorption, scattering) = acoustics_of_material_name(&name);
    Material {
        name,
        albedo: [1.0, 1.0, 1.0],
        pattern: Pattern::Solid,
        absorption,
        scattering,
    }
}

/// Gathers a glTF scene's triangles, rooms and objects while walking its nodes.
struct SceneBuilder<'a> {
    /// The turn from the file's axes to the world's.
    up: Mat4,
    buffers: &'a [gltf::buffer::Data],
    labels: &'a SidecarLabels,
    default_material: MaterialId,
    mesh: TriangleMesh,
    rooms: Vec<(RoomType, Rect)>,
    /// Per object instance: its category and the bounds of its triangles so far.
    objects: Vec<(ObjectCategory, Vec3, Vec3)>,
    /// Per node of the document: whether it has been added.
    added_nodes: Vec<bool>,
}

/// The deepest node the loader follows: real scenes nest a few levels, and a deeper chain
/// would exhaust the stack of the recursive walk.
const MAX_NODE_DEPTH: usize = 256;

/// What a node's triangles belong to.
#[derive(Clone, Copy, Debug)]
enum Owner {
    Object(InstanceId),
    Room(usize),
    Class(SemanticClass),
}

impl SceneBuilder<'_> {
    /// Adds `node`, `depth` levels below the scene's roots, and its descendants, `parent` being
    /// the world transform of its parent and `inherited` what its parent's triangles belong
    /// to. A node reached twice (glTF 2.0 nodes form disjoint trees; the gltf crate does not
    /// check it, and a cycle would recurse forever) or too deep is an error.
    fn add_node(
        &mut self,
        node: &gltf::Node,
        parent: Mat4,
        inherited: Option<Owner>,
        depth: usize,
    ) -> Result<(), (String, String)> {
        let within_node =
            |(key, message): (String, String)| (format!("nodes[{}].{key}", node.index()), message);
        let fail = |message: String| Err((format!("nodes[{}]", node.index()), message));
        if std::mem::replace(&mut self.added_nodes[node.index()], true) {
            return fail(
                "is reached twice in the scene's node tree (a cycle, or a node with two \
                 parents); glTF 2.0 nodes form disjoint trees"
                    .into(),
            );
        }
        if depth > MAX_NODE_DEPTH {
            return fail(format!(
                "lies more than {MAX_NODE_DEPTH} levels deep in the node tree"
            ));
        }
        let transform = parent * Mat4::from_cols_array_2d(&node.transform().matrix());
        let own_label = match node
            .name()
            .and_then(|name| self.labels.by_node_name.get(name))
        {
            Some(label) => Some(*label),
            None => match label_of_extras(node.extras()).map_err(within_node)? {
                Some(label) => Some(label),
                None => node.name().and_then(label_of_name),
            },
        };
        let owner = match own_label {
            Some(NodeLabel::Object(category)) => {
                let instance = InstanceId::try_from(self.objects.len()).map_err(|_| {
                    within_node(("name".into(), "more object nodes than instance ids".into()))
                })?;
                self.objects.push((
                    category,
                    Vec3::splat(f32::INFINITY),
                    Vec3::splat(f32::NEG_INFINITY),
                ));
                Some(Owner::Object(instance))
            }
            Some(NodeLabel::Room(room_type)) => {
                self.rooms.push((
                    room_type,
                    Rect::new(Vec2::splat(f32::INFINITY), Vec2::splat(f32::NEG_INFINITY)),
                ));
                Some(Owner::Room(self.rooms.len() - 1))
            }
            Some(NodeLabel::Class(class)) => Some(Owner::Class(class)),
            None => inherited,
        };
        if let Some(mesh) = node.mesh() {
            for primitive in mesh.primitives() {
                self.add_primitive(&primitive, transform, owner)
                    .map_err(|(key, message)| {
                        within_node((
                            format!("mesh.primitives[{}]{key}", primitive.index()),
                            message,
                        ))
                    })?;
            }
        }
        for child in node.children() {
            self.add_node(&child, transform, owner, depth + 1)?;
        }
        Ok(())
    }

    /// Checks what the gltf crate's reader assumes of an accessor and does not check itself (it
    /// panics, or reads past an element, otherwise): a component type and element shape glTF 2.0
    /// allows for the accessor's use (`field`), at least one element, no sparse storage, and
    /// every element inside its buffer view and the view inside its buffer (glTF 2.0, 3.6.2).
    fn check_accessor(
        &self,
        accessor: &gltf::Accessor,
        field: &str,
        data_types: &[gltf::accessor::DataType],
        dimensions: gltf::accessor::Dimensions,
    ) -> Result<(), (String, String)> {
        let fail = |message: String| Err((field.to_owned(), message));
        let index = accessor.index();
        if !data_types.contains(&accessor.data_type()) || accessor.dimensions() != dimensions {
            return fail(format!(
                "expected accessor {index} to hold {dimensions:?} elements of {data_types:?}, \
                 found {:?} of {:?}",
                accessor.dimensions(),
                accessor.data_type()
            ));
        }
        if accessor.sparse().is_some() {
            return fail(format!(
                "accessor {index} is sparse, which is not supported"
            ));
        }
        let count = accessor.count();
        let Some(view) = accessor.view() else {
            return fail(format!("expected accessor {index} to have a bufferView"));
        };
        let element = accessor.size();
        let stride = view.stride().unwrap_or(element);
        if count == 0 || stride < element {
            return fail(format!(
                "expected accessor {index} to hold at least one element with a stride of at \
                 least {element} bytes, found {count} elements and a stride of {stride}"
            ));
        }
        let end = stride
            .checked_mul(count - 1)
            .and_then(|span| span.checked_add(accessor.offset()))
            .and_then(|start| start.checked_add(element));
        if end.is_none_or(|end| end > view.length()) {
            return fail(format!(
                "accessor {index}'s {count} elements do not fit in bufferView {} of {} bytes",
                view.index(),
                view.length()
            ));
        }
        let buffer = self
            .buffers
            .get(view.buffer().index())
            .map_or(0, |data| data.0.len());
        if view
            .offset()
            .checked_add(view.length())
            .is_none_or(|end| end > buffer)
        {
            return fail(format!(
                "bufferView {} ends past its buffer of {buffer} bytes",
                view.index()
            ));
        }
        Ok(())
    }

    /// Adds one primitive's triangles (points and lines are skipped).
    fn add_primitive(
        &mut self,
        primitive: &gltf::Primitive,
        transform: Mat4,
        owner: Option<Owner>,
    ) -> Result<(), (String, String)> {
        use gltf::accessor::{DataType, Dimensions};
        use gltf::mesh::{Mode, Semantic};
        if let Some(positions) = primitive.get(&Semantic::Positions) {
            self.check_accessor(
                &positions,
                ".attributes.POSITION",
                &[DataType::F32],
                Dimensions::Vec3,
            )?;
        }
        if let Some(indices) = primitive.indices() {
            self.check_accessor(
                &indices,
                ".indices",
                &[DataType::U8, DataType::U16, DataType::U32],
                Dimensions::Scalar,
            )?;
        }
        let reader =
            primitive.reader(|buffer| self.buffers.get(buffer.index()).map(|data| &data.0[..]));
        let Some(positions) = reader.read_positions() else {
            return Err((".attributes".into(), "expected a POSITION attribute".into()));
        };
        let local: Vec<Vec3> = positions.map(Vec3::from_array).collect();
        let vertex_count = local.len();
        let indices: Vec<u32> = match reader.read_indices() {
            Some(indices) => indices.into_u32().collect(),
            None => (0..vertex_count as u32).collect(),
        };
        if let Some(bad) = indices
            .iter()
            .find(|&&index| index as usize >= vertex_count)
        {
            return Err((
                ".indices".into(),
                format!("expected vertex indices below {vertex_count}, found {bad}"),
            ));
        }
        // A transform that mirrors turns counter-clockwise fronts clockwise (glTF 2.0, 3.7.4).
        let mirrored = transform.determinant() < 0.0;
        let corners = |a: u32, b: u32, c: u32| if mirrored { [a, c, b] } else { [a, b, c] };
        let triangles: Vec<[u32; 3]> = match primitive.mode() {
            Mode::Triangles => indices
                .chunks_exact(3)
                .map(|triangle| corners(triangle[0], triangle[1], triangle[2]))
                .collect(),
            Mode::TriangleStrip => indices
                .windows(3)
                .enumerate()
                .map(|(index, window)| {
                    if index % 2 == 0 {
                        corners(window[0], window[1], window[2])
                    } else {
                        corners(window[1], window[0], window[2])
                    }
                })
                .collect(),
            Mode::TriangleFan => indices
                .windows(2)
                .skip(1)
                .map(|pair| corners(indices[0], pair[0], pair[1]))
                .collect(),
            Mode::Points | Mode::Lines | Mode::LineLoop | Mode::LineStrip => return Ok(()),
        };
        let world: Vec<Vec3> = local
            .iter()
            .map(|position| transform.transform_point3(*position))
            .collect();
        if let Some(bad) = world.iter().position(|position| !position.is_finite()) {
            return Err((
                ".attributes.POSITION".into(),
                format!(
                    "expected finite positions, found {} at vertex {bad}",
                    local[bad]
                ),
            ));
        }
        let material = match primitive.material().index() {
            Some(index) => MaterialId::try_from(index)
                .map_err(|_| (".material".into(), "more than 65 535 materials".into()))?,
            None => self.default_material,
        };
        let texture_set = primitive
            .material()
            .pbr_metallic_roughness()
            .base_color_texture()
            .map(|info| info.tex_coord());
        if let Some(set) = texture_set
            && let Some(coordinates) = primitive.get(&Semantic::TexCoords(set))
        {
            self.check_accessor(
                &coordinates,
                &format!(".attributes.TEXCOORD_{set}"),
                &[DataType::F32, DataType::U8, DataType::U16],
                Dimensions::Vec2,
            )?;
        }
        let texture_coordinates: Vec<Vec2> =
            match texture_set.and_then(|set| reader.read_tex_coords(set)) {
                Some(coordinates) => coordinates.into_f32().map(Vec2::from_array).collect(),
                None => Vec::new(),
            };
        if !texture_coordinates.is_empty() && texture_coordinates.len() != vertex_count {
            return Err((
                ".attributes.TEXCOORD".into(),
                format!(
                    "expected {vertex_count} texture coordinates, found {}",
                    texture_coordinates.len()
                ),
            ));
        }

        let labels: Vec<TriangleLabel> = triangles
            .iter()
            .map(|triangle| {
                let corners = triangle.map(|vertex| world[vertex as usize]);
                let (class, instance) = match owner {
                    Some(Owner::Object(instance)) => {
                        let category = self.objects[instance as usize].0;
                        (SemanticClass::Object(category), Some(instance))
                    }
                    Some(Owner::Class(class)) => (class, None),
                    Some(Owner::Room(_)) | None => (class_of_shape(&corners), None),
                };
                TriangleLabel {
                    class,
                    material,
                    instance,
                }
            })
            .collect();
        self.grow_owner_bounds(owner, &triangles, &world);
        let part = TriangleMesh {
            positions: world,
            texture_coordinates,
            triangles,
            labels,
        };
        self.mesh.append(&part);
        Ok(())
    }

    /// Grows the bounds of the object or room the triangles belong to.
    fn grow_owner_bounds(&mut self, owner: Option<Owner>, triangles: &[[u32; 3]], world: &[Vec3]) {
        let used = triangles
            .iter()
            .flatten()
            .map(|&vertex| world[vertex as usize]);
        match owner {
            Some(Owner::Object(instance)) => {
                let (_, min, max) = &mut self.objects[instance as usize];
                for point in used {
                    *min = min.min(point);
                    *max = max.max(point);
                }
            }
            Some(Owner::Room(room)) => {
                let bounds = &mut self.rooms[room].1;
                for point in used {
                    let floor_point = Vec2::new(point.x, point.z);
                    bounds.min = bounds.min.min(floor_point);
                    bounds.max = bounds.max.max(floor_point);
                }
            }
            Some(Owner::Class(_)) | None => {}
        }
    }

    /// The scene, once every node is added. Fails when no triangle is floor.
    fn finish(
        self,
        source: &GltfScene,
        wall_height: f32,
        materials: Vec<Material>,
        textures: Vec<Texture>,
    ) -> Result<Scene, SceneError> {
        let fail = |message: String| {
            SceneError::File(ConfigError::whole(message).in_file(&source.path, None))
        };
        if !self
            .mesh
            .labels
            .iter()
            .any(|label| label.class == SemanticClass::Floor)
        {
            return Err(fail(format!(
                "has no floor: no triangle faces up with every corner within {FLOOR_HEIGHT_TOLERANCE} m of \
                 y = 0 (the engine walks on the floor at y = 0, with +{} up; move the scene so \
                 that its floor lies there, or set world.scene_files.up_axis)",
                match source.up_axis {
                    UpAxis::Y => "y",
                    UpAxis::Z => "z",
                }
            )));
        }
        let rooms: Vec<Room> = self
            .rooms
            .iter()
            .enumerate()
            .filter(|(_, (_, bounds))| bounds.min.cmple(bounds.max).all())
            .enumerate()
            .map(|(id, (_, (room_type, bounds)))| Room {
                id: id as RoomId,
                room_type: *room_type,
                bounds: *bounds,
            })
            .collect();
        let room_near =
            |point: Vec2| nearest_room(&rooms, point).map_or(0, |index| rooms[index].id);
        // Object nodes without triangles (an empty node named `chair`) are no objects: the
        // others keep their order, numbered anew, and their triangles are relabelled.
        let mut new_ids: Vec<Option<InstanceId>> = vec![None; self.objects.len()];
        let mut objects: Vec<ObjectInstance> = Vec::new();
        for (old_id, (category, min, max)) in self.objects.iter().enumerate() {
            if !min.cmple(*max).all() {
                continue;
            }
            let id = objects.len() as InstanceId;
            new_ids[old_id] = Some(id);
            let center = (*min + *max) * 0.5;
            objects.push(ObjectInstance {
                id,
                category: *category,
                room: room_near(Vec2::new(center.x, center.z)),
                center,
                half_extents: (*max - *min) * 0.5,
                yaw: 0.0,
            });
        }
        let mut mesh = self.mesh;
        for label in &mut mesh.labels {
            label.instance = label.instance.and_then(|old_id| new_ids[old_id as usize]);
        }
        let (min, max) = mesh.positions.iter().fold(
            (Vec2::splat(f32::INFINITY), Vec2::splat(f32::NEG_INFINITY)),
            |(min, max), position| {
                let floor_point = Vec2::new(position.x, position.z);
                (min.min(floor_point), max.max(floor_point))
            },
        );
        let span = max - min;
        if span.max_element() > MAX_SCENE_SPAN {
            return Err(fail(format!(
                "spans {} × {} m on the floor; scenes wider than {MAX_SCENE_SPAN} m are not \
                 supported (glTF positions are metres: is the file in centimetres or \
                 millimetres?)",
                span.x, span.y
            )));
        }
        Ok(Scene {
            name: source.name.clone(),
            split: source.split,
            seed: 0,
            bounds: Rect::new(min, max),
            wall_height,
            rooms,
            doors: Vec::new(),
            objects,
            materials,
            textures: textures.into(),
            mesh,
        })
    }
}

/// The class of an unlabelled triangle from its shape: floor when it faces up at y = 0, ceiling
/// when it faces down, wall otherwise.
fn class_of_shape(corners: &[Vec3; 3]) -> SemanticClass {
    let normal = (corners[1] - corners[0])
        .cross(corners[2] - corners[0])
        .normalize_or_zero();
    if is_floor_triangle(corners, FLOOR_HEIGHT_TOLERANCE) {
        SemanticClass::Floor
    } else if normal.y <= -FLOOR_NORMAL_MIN_UP {
        SemanticClass::Ceiling
    } else {
        SemanticClass::Wall
    }
}
