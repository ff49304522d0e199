use glam::{Vec2, Vec3};
use vxn_components::{Door, Rect, RoomId, SemanticClass, TriangleLabel};

use super::floor_plan::FloorPlan;
use super::house_config::{DOOR_HEIGHT, HouseConfig};
use super::materials::Surface;
use super::mesh_builder::{BoundingBox, Face, MeshBuilder, Placement};

/// Coordinates closer than this are the same wall line or breakpoint, metres.
const SAME_POINT: f32 = 1e-4;
/// The bare floor between a rug and each wall: this share of the room's shorter side, within
/// [`RUG_MARGIN_RANGE`], so that a runner lies down a hallway and a wide rug under a dining table.
const RUG_MARGIN_SHARE: f32 = 0.25;
/// The least and most bare floor between a rug and each wall, metres.
const RUG_MARGIN_RANGE: (f32, f32) = (0.3, 0.7);
/// Rugs narrower than this are not laid, metres.
const RUG_MIN_WIDTH: f32 = 0.4;
/// Curtains hang this far in front of an outside wall's face, metres.
const CURTAIN_OFFSET: f32 = 0.005;
/// The height of a curtain's hem above the floor, metres; its rail is at the doors' head.
const CURTAIN_HEM: f32 = 0.05;
/// The bare wall left at each end of an outside wall beside its curtain, metres.
const CURTAIN_END_MARGIN: f32 = 0.4;
/// The widest curtain, metres: a window's pair of drapes, half drawn.
const CURTAIN_MAX_WIDTH: f32 = 1.2;
/// Outside walls with room for less than this are left without a curtain, metres.
const CURTAIN_MIN_WIDTH: f32 = 0.6;

/// One side of a room's cell: a piece of wall centre line with the room on one side.
struct CellEdge {
    /// Whether the edge runs along x (at a fixed z) rather than along z (at a fixed x).
    along_x: bool,
    /// The fixed coordinate: z for edges along x, x for edges along z.
    line: f32,
    start: f32,
    end: f32,
    room: RoomId,
    /// Whether the room lies on the side of growing fixed coordinate.
    room_on_positive_side: bool,
}

/// A stretch of wall centre line with the same room (or the outside) on each side all along.
struct WallSpan {
    along_x: bool,
    line: f32,
    start: f32,
    end: f32,
    positive_side: Option<RoomId>,
    negative_side: Option<RoomId>,
    /// Whether no wall continues the line past `start` / past `end`.
    open_start: bool,
    open_end: bool,
}

impl WallSpan {
    /// For a span on the house's outline (a room on one side only), whether that room is on the
    /// positive side; `None` for a wall between two rooms.
    fn outline_room_side(&self) -> Option<bool> {
        match (self.positive_side, self.negative_side) {
            (Some(_), None) => Some(true),
            (None, Some(_)) => Some(false),
            _ => None,
        }
    }
}

/// Adds the floors, ceilings and walls of a house to `mesh`, with the soft furnishings that make
/// its rooms sound like homes. Walls are closed boxes centred on the cells' edges, painted on
/// each side with the paint of the room there (`wall_paints`, by room) or rendered outside; door
/// openings are cut out of them with a lintel above. Hard floors have a rug in their middle
/// ([`Surface::rug_of`]), cut into the floor so the floor stays flat, and every room's outside
/// walls have a curtain, as at a window (labelled wall: none of the object categories is a
/// curtain).
pub(crate) fn build_architecture(
    plan: &FloorPlan,
    wall_paints: &[Surface],
    config: &HouseConfig,
    mesh: &mut MeshBuilder,
) {
    let label = |class, surface: Surface| TriangleLabel {
        class,
        material: surface.id(),
        instance: None,
    };
    for room in &plan.rooms {
        let floor = label(SemanticClass::Floor, Surface::floor_of(room.room_type));
        let rug = Surface::rug_of(room.room_type).zip(rug_rect(room.bounds));
        match rug {
            Some((rug, rect)) => {
                for bare in frame_around(room.bounds, rect) {
                    mesh.quad(horizontal_quad(bare, 0.0, true), floor);
                }
                let rug = label(SemanticClass::Floor, rug);
                mesh.quad(horizontal_quad(rect, 0.0, true), rug);
            }
            None => mesh.quad(horizontal_quad(room.bounds, 0.0, true), floor),
        }
        let ceiling = label(SemanticClass::Ceiling, Surface::ceiling_of(room.room_type));
        mesh.quad(
            horizontal_quad(room.bounds, config.wall_height, false),
            ceiling,
        );
    }
    for door in &plan.doors {
        let room_type = plan.rooms[door.rooms[0] as usize].room_type;
        let floor = label(SemanticClass::Floor, Surface::floor_of(room_type));
        let opening = door_opening(door, config.wall_thickness);
        mesh.quad(horizontal_quad(opening, 0.0, true), floor);
    }

    let paint = |room: Option<RoomId>| {
        room.map_or(Surface::ExteriorRender, |room| wall_paints[room as usize])
    };
    for span in wall_spans(plan) {
        let wall_label = |surface| label(SemanticClass::Wall, surface);
        let (positive, negative) = (paint(span.positive_side), paint(span.negative_side));
        let other = paint(span.positive_side.or(span.negative_side));
        let labels = Face::ALL.map(|face| match (face, span.along_x) {
            (Face::PositiveZ, true) | (Face::PositiveX, false) => wall_label(positive),
            (Face::NegativeZ, true) | (Face::NegativeX, false) => wall_label(negative),
            _ => wall_label(other),
        });
        for (start, end, bottom) in wall_pieces(&span, plan, config) {
            let half = 0.5 * config.wall_thickness;
            let (min, max) = if span.along_x {
                (
                    Vec3::new(start, bottom, span.line - half),
                    Vec3::new(end, config.wall_height, span.line + half),
                )
            } else {
                (
                    Vec3::new(span.line - half, bottom, start),
                    Vec3::new(span.line + half, config.wall_height, end),
                )
            };
            mesh.cuboid(&Placement::IDENTITY, BoundingBox::new(min, max), labels);
        }
        if let Some(corners) = curtain(&span, config) {
            mesh.quad(corners, label(SemanticClass::Wall, Surface::Curtain));
        }
    }
}

/// The rug of a room's floor: the floor inset from every wall by a margin that grows with the
/// room, or none if that leaves too narrow a strip.
fn rug_rect(room: Rect) -> Option<Rect> {
    let (least, most) = RUG_MARGIN_RANGE;
    let margin = (RUG_MARGIN_SHARE * room.size().min_element()).clamp(least, most);
    let rug = room.expanded(-margin);
    (rug.size().min_element() >= RUG_MIN_WIDTH).then_some(rug)
}

/// The four strips of `outer` around `inner`, which lies inside it: the full-depth strips at
/// either end along x, and the strips before and beyond `inner` along z between them.
fn frame_around(outer: Rect, inner: Rect) -> [Rect; 4] {
    [
        Rect::new(outer.min, Vec2::new(inner.min.x, outer.max.y)),
        Rect::new(Vec2::new(inner.max.x, outer.min.y), outer.max),
        Rect::new(
            Vec2::new(inner.min.x, outer.min.y),
            Vec2::new(inner.max.x, inner.min.y),
        ),
        Rect::new(
            Vec2::new(inner.min.x, inner.max.y),
            Vec2::new(inner.max.x, outer.max.y),
        ),
    ]
}

/// The corners of the curtain on an outside wall span (a room on one side only), facing the
/// room and centred on the span, or none for inside walls and walls too short for one. Outside
/// walls have no doors, so the curtain covers no opening.
fn curtain(span: &WallSpan, config: &HouseConfig) -> Option<[Vec3; 4]> {
    let room_on_positive_side = span.outline_room_side()?;
    let width = (span.end - span.start - 2.0 * CURTAIN_END_MARGIN).min(CURTAIN_MAX_WIDTH);
    if width < CURTAIN_MIN_WIDTH {
        return None;
    }
    let middle = 0.5 * (span.start + span.end);
    let (start, end) = (middle - 0.5 * width, middle + 0.5 * width);
    let to_face = 0.5 * config.wall_thickness + CURTAIN_OFFSET;
    let line = if room_on_positive_side {
        span.line + to_face
    } else {
        span.line - to_face
    };
    let point = |along: f32, y: f32| {
        if span.along_x {
            Vec3::new(along, y, line)
        } else {
            Vec3::new(line, y, along)
        }
    };
    let (hem, rail) = (CURTAIN_HEM, DOOR_HEIGHT);
    let corners = [
        point(start, hem),
        point(end, hem),
        point(end, rail),
        point(start, rail),
    ];
    // These corners wind counter-clockwise seen from +z for a span along x, and from -x for
    // one along z; the curtain faces the room.
    let winds_toward_room = span.along_x == room_on_positive_side;
    Some(if winds_toward_room {
        corners
    } else {
        [corners[0], corners[3], corners[2], corners[1]]
    })
}

/// The four corners of a horizontal rectangle at height `y`, wound to face up or down.
fn horizontal_quad(rect: Rect, y: f32, facing_up: bool) -> [Vec3; 4] {
    let corners = [
        Vec3::new(rect.min.x, y, rect.min.y),
        Vec3::new(rect.min.x, y, rect.max.y),
        Vec3::new(rect.max.x, y, rect.max.y),
        Vec3::new(rect.max.x, y, rect.min.y),
    ];
    if facing_up {
        corners
    } else {
        [corners[0], corners[3], corners[2], corners[1]]
    }
}

/// The floor-plane rectangle of a door's opening through the wall's thickness.
fn door_opening(door: &Door, wall_thickness: f32) -> Rect {
    let across = Vec2::new(door.along.y, door.along.x);
    let half = door.along * (0.5 * door.width) + across * (0.5 * wall_thickness);
    let (a, b) = (door.center - half, door.center + half);
    Rect::new(a.min(b), a.max(b))
}

/// The wall spans of a plan: every cell edge, grouped by line and split wherever a room on
/// either side begins or ends.
fn wall_spans(plan: &FloorPlan) -> Vec<WallSpan> {
    let mut edges: Vec<CellEdge> = Vec::new();
    for (room, cell) in plan.cells.iter().enumerate() {
        let room = room as RoomId;
        let edge = |along_x, line, start, end, room_on_positive_side| CellEdge {
            along_x,
            line,
            start,
            end,
            room,
            room_on_positive_side,
        };
        edges.push(edge(true, cell.min.y, cell.min.x, cell.max.x, true));
        edges.push(edge(true, cell.max.y, cell.min.x, cell.max.x, false));
        edges.push(edge(false, cell.min.x, cell.min.y, cell.max.y, true));
        edges.push(edge(false, cell.max.x, cell.min.y, cell.max.y, false));
    }
    edges.sort_by(|a, b| a.along_x.cmp(&b.along_x).then(a.line.total_cmp(&b.line)));

    let mut spans = Vec::new();
    let mut first = 0;
    while first < edges.len() {
        let mut last = first + 1;
        while last < edges.len()
            && edges[last].along_x == edges[first].along_x
            && edges[last].line - edges[first].line < SAME_POINT
        {
            last += 1;
        }
        split_line(&edges[first..last], &mut spans);
        first = last;
    }
    spans
}

/// Splits the edges of one line into spans with one room (or none) on each side.
fn split_line(edges: &[CellEdge], spans: &mut Vec<WallSpan>) {
    let mut breakpoints: Vec<f32> = edges
        .iter()
        .flat_map(|edge| [edge.start, edge.end])
        .collect();
    breakpoints.sort_by(f32::total_cmp);
    breakpoints.dedup_by(|later, earlier| *later - *earlier < SAME_POINT);
    let line_spans_start = spans.len();
    for pair in breakpoints.windows(2) {
        let (start, end) = (pair[0], pair[1]);
        let room_on = |positive: bool| {
            edges
                .iter()
                .find(|edge| {
                    edge.room_on_positive_side == positive
                        && edge.start <= start + SAME_POINT
                        && edge.end >= end - SAME_POINT
                })
                .map(|edge| edge.room)
        };
        let (positive_side, negative_side) = (room_on(true), room_on(false));
        if positive_side.is_none() && negative_side.is_none() {
            continue;
        }
        let previous = spans[line_spans_start..].last_mut();
        let continues = match previous {
            Some(previous) if (previous.end - start).abs() < SAME_POINT => {
                previous.open_end = false;
                true
            }
            _ => false,
        };
        spans.push(WallSpan {
            along_x: edges[0].along_x,
            line: edges[0].line,
            start,
            end,
            positive_side,
            negative_side,
            open_start: !continues,
            open_end: true,
        });
    }
}

/// The pieces of wall a span is built of, as (start, end, bottom): full-height pieces between
/// door openings, and a lintel above each opening. Where the line ends, walls along x on the
/// house's outline (outside on one side) run on to the outline's corner and every other wall
/// stops at the face of the wall it meets, so that walls close every corner, convex or concave
/// (L-shaped and courtyard outlines), without poking out of a face.
fn wall_pieces(span: &WallSpan, plan: &FloorPlan, config: &HouseConfig) -> Vec<(f32, f32, f32)> {
    let half = 0.5 * config.wall_thickness;
    let on_outline = span.along_x && span.outline_room_side().is_some();
    let end_offset = if on_outline { half } else { -half };
    let start = if span.open_start {
        span.start - end_offset
    } else {
        span.start
    };
    let end = if span.open_end {
        span.end + end_offset
    } else {
        span.end
    };
    let mut openings: Vec<(f32, f32)> = plan
        .doors
        .iter()
        .filter(|door| (door.along.x == 1.0) == span.along_x)
        .filter_map(|door| {
            let (position, line) = if span.along_x {
                (door.center.x, door.center.y)
            } else {
                (door.center.y, door.center.x)
            };
            let opening = (position - 0.5 * door.width, position + 0.5 * door.width);
            let inside = (line - span.line).abs() < SAME_POINT
                && opening.0 > span.start
                && opening.1 < span.end;
            inside.then_some(opening)
        })
        .collect();
    openings.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut pieces = Vec::new();
    let mut cursor = start;
    for (opening_start, opening_end) in openings {
        pieces.push((cursor, opening_start, 0.0));
        pieces.push((opening_start, opening_end, DOOR_HEIGHT));
        cursor = opening_end;
    }
    pieces.push((cursor, end, 0.0));
    pieces
}
