use glam::{Vec2, Vec3};
use vxn_components::{AgentBody, Rect, TriangleMesh, is_floor_triangle};

use super::grid_layout::GridLayout;

/// Surfaces closer together in height than this are at the same height, metres.
const SAME_HEIGHT: f32 = 1e-3;

/// What the scene mesh says about each cell of a grid: where the agent's body fits, and for the
/// cells it does not, which way the obstacle that blocks them faces.
pub(crate) struct FloorRaster {
    pub navigable: Vec<bool>,
    /// Per cell, the unit direction from the nearest obstacle towards the cell centre (zero where
    /// no obstacle is within the body radius, or where the centre lies on the obstacle).
    pub obstacle_normals: Vec<Vec2>,
}

impl FloorRaster {
    /// Rasterises `mesh` onto `layout`. A cell is navigable when
    /// - a floor triangle (facing up, every corner within `max_climb` of y = 0) lies under its
    ///   centre,
    /// - no part of any triangle between y = `max_climb` and y = `body.height` comes within
    ///   `body.radius` of its centre on the floor plane, and
    /// - its centre is not inside a closed solid: the first surface straight above the centre
    ///   (higher than `max_climb`) must not face upwards, as the top of a thick wall or of a tall
    ///   closed cabinet seen from inside does (this needs the mesh's consistent winding).
    pub fn from_mesh(
        mesh: &TriangleMesh,
        layout: &GridLayout,
        body: &AgentBody,
        max_climb: f32,
    ) -> Self {
        let cells = layout.cell_count();
        let mut has_floor = vec![false; cells];
        let mut nearest_obstacle = vec![f32::INFINITY; cells];
        let mut obstacle_normals = vec![Vec2::ZERO; cells];
        // Height of the first surface above each cell centre and whether it faces up.
        let mut first_surface_above = vec![(f32::INFINITY, false); cells];

        for index in 0..mesh.triangles.len() {
            let triangle = mesh.triangle(index);
            if is_floor_triangle(&triangle, max_climb) {
                mark_floor(layout, &triangle, &mut has_floor);
                continue;
            }
            let band = clip_to_height_band(&triangle, max_climb, body.height);
            if !band.is_empty() {
                let outline: Vec<Vec2> = band.iter().map(|corner| floor_point(*corner)).collect();
                mark_obstacle(
                    layout,
                    &outline,
                    body.radius,
                    &mut nearest_obstacle,
                    &mut obstacle_normals,
                );
            }
            record_surface_above(layout, &triangle, max_climb, &mut first_surface_above);
        }

        let navigable = (0..cells)
            .map(|cell| {
                has_floor[cell]
                    && nearest_obstacle[cell] >= body.radius
                    && !first_surface_above[cell].1
            })
            .collect();
        for (normal, distance) in obstacle_normals.iter_mut().zip(&nearest_obstacle) {
            if *distance >= body.radius {
                *normal = Vec2::ZERO;
            }
        }
        Self {
            navigable,
            obstacle_normals,
        }
    }
}

/// The floor-plane extent of the floor triangles of `mesh`, if it has any.
pub(crate) fn floor_bounds(mesh: &TriangleMesh, max_climb: f32) -> Option<Rect> {
    let mut bounds: Option<Rect> = None;
    for index in 0..mesh.triangles.len() {
        let triangle = mesh.triangle(index);
        if !is_floor_triangle(&triangle, max_climb) {
            continue;
        }
        for corner in triangle {
            let point = floor_point(corner);
            bounds = Some(match bounds {
                Some(rect) => Rect::new(rect.min.min(point), rect.max.max(point)),
                None => Rect::new(point, point),
            });
        }
    }
    bounds
}

/// The floor-plane point under `point` (x, z).
fn floor_point(point: Vec3) -> Vec2 {
    Vec2::new(point.x, point.z)
}

/// Marks the cells whose centres lie in the floor-plane projection of `triangle`.
fn mark_floor(layout: &GridLayout, triangle: &[Vec3; 3], has_floor: &mut [bool]) {
    let corners = triangle.map(floor_point);
    let (columns, rows) = layout.cells_with_centres_in(bounding_rect(&corners));
    for row in rows {
        for column in columns.clone() {
            let cell = layout
                .index(column, row)
                .expect("ranges are clamped to the grid");
            if nearest_point_on_polygon(&corners, layout.centre(cell)) == layout.centre(cell) {
                has_floor[cell] = true;
            }
        }
    }
}

/// Records, for the cells whose centres lie under `triangle`, how high it is there and whether
/// it faces up, when it is the lowest surface above `max_climb` seen so far.
fn record_surface_above(
    layout: &GridLayout,
    triangle: &[Vec3; 3],
    max_climb: f32,
    first_surface_above: &mut [(f32, bool)],
) {
    let normal = (triangle[1] - triangle[0]).cross(triangle[2] - triangle[0]);
    // Vertical triangles have no inside or outside straight above a point.
    if normal.y.abs() <= 1e-6 * normal.length() {
        return;
    }
    let corners = triangle.map(floor_point);
    let (columns, rows) = layout.cells_with_centres_in(bounding_rect(&corners));
    for row in rows {
        for column in columns.clone() {
            let cell = layout
                .index(column, row)
                .expect("ranges are clamped to the grid");
            let centre = layout.centre(cell);
            if nearest_point_on_polygon(&corners, centre) != centre {
                continue;
            }
            // The plane through the triangle: normal · (p − corner) = 0, solved for p.y.
            let offset = Vec2::new(centre.x - triangle[0].x, centre.y - triangle[0].z);
            let height = triangle[0].y - (normal.x * offset.x + normal.z * offset.y) / normal.y;
            let (lowest, facing_up) = first_surface_above[cell];
            if height <= max_climb || height > lowest + SAME_HEIGHT {
                continue;
            }
            // Surfaces at the same height (a wall's top flush with the ceiling) count as inside
            // if any of them faces up: the solid below is there either way.
            first_surface_above[cell] = if height < lowest - SAME_HEIGHT {
                (height, normal.y > 0.0)
            } else {
                (lowest.min(height), facing_up || normal.y > 0.0)
            };
        }
    }
}

/// Keeps, for the cells whose centres lie within `radius` of the convex polygon `outline`, the
/// distance to it and the direction away from it when it is the nearest obstacle so far.
fn mark_obstacle(
    layout: &GridLayout,
    outline: &[Vec2],
    radius: f32,
    nearest_obstacle: &mut [f32],
    obstacle_normals: &mut [Vec2],
) {
    let (columns, rows) = layout.cells_with_centres_in(bounding_rect(outline).expanded(radius));
    for row in rows {
        for column in columns.clone() {
            let cell = layout
                .index(column, row)
                .expect("ranges are clamped to the grid");
            let centre = layout.centre(cell);
            let away = centre - nearest_point_on_polygon(outline, centre);
            let distance = away.length();
            if distance < nearest_obstacle[cell] {
                nearest_obstacle[cell] = distance;
                obstacle_normals[cell] = away.normalize_or_zero();
            }
        }
    }
}

/// The part of `triangle` with `low ≤ y ≤ high`, a convex polygon of up to five corners (empty
/// when the triangle misses the band).
fn clip_to_height_band(triangle: &[Vec3; 3], low: f32, high: f32) -> Vec<Vec3> {
    let above_low = clip_polygon(triangle, |point| point.y - low);
    clip_polygon(&above_low, |point| high - point.y)
}

/// The part of the convex polygon `polygon` where `signed_distance` is not negative
/// (Sutherland–Hodgman against one plane).
fn clip_polygon(polygon: &[Vec3], signed_distance: impl Fn(Vec3) -> f32) -> Vec<Vec3> {
    let mut clipped = Vec::with_capacity(polygon.len() + 1);
    for (index, &start) in polygon.iter().enumerate() {
        let end = polygon[(index + 1) % polygon.len()];
        let (start_distance, end_distance) = (signed_distance(start), signed_distance(end));
        if start_distance >= 0.0 {
            clipped.push(start);
        }
        if (start_distance >= 0.0) != (end_distance >= 0.0) {
            let fraction = start_distance / (start_distance - end_distance);
            clipped.push(start + (end - start) * fraction);
        }
    }
    clipped
}

/// The smallest rectangle holding `points`.
fn bounding_rect(points: &[Vec2]) -> Rect {
    let start = Rect::new(points[0], points[0]);
    points[1..].iter().fold(start, |rect, point| {
        Rect::new(rect.min.min(*point), rect.max.max(*point))
    })
}

/// The point of the convex polygon `polygon` (either winding; it may be degenerate, a segment
/// or a point) nearest to `point`: `point` itself when it lies inside.
pub(crate) fn nearest_point_on_polygon(polygon: &[Vec2], point: Vec2) -> Vec2 {
    let count = polygon.len();
    let twice_area: f32 = (0..count)
        .map(|index| polygon[index].perp_dot(polygon[(index + 1) % count]))
        .sum();
    let scale = bounding_rect(polygon).size().max_element();
    if twice_area.abs() > 1e-6 * scale * scale {
        let inside = (0..count).all(|index| {
            let start = polygon[index];
            let edge = polygon[(index + 1) % count] - start;
            edge.perp_dot(point - start) * twice_area.signum() >= 0.0
        });
        if inside {
            return point;
        }
    }
    (0..count)
        .map(|index| nearest_point_on_segment(polygon[index], polygon[(index + 1) % count], point))
        .min_by(|a, b| {
            a.distance_squared(point)
                .total_cmp(&b.distance_squared(point))
        })
        .unwrap_or(point)
}

/// The point of the segment from `start` to `end` nearest to `point`.
fn nearest_point_on_segment(start: Vec2, end: Vec2, point: Vec2) -> Vec2 {
    let edge = end - start;
    let length_squared = edge.length_squared();
    if length_squared == 0.0 {
        return start;
    }
    let fraction = ((point - start).dot(edge) / length_squared).clamp(0.0, 1.0);
    start + edge * fraction
}
