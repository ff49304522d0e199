use std::cmp::Ordering;
use std::collections::BinaryHeap;

use glam::Vec2;
use vxn_components::{ObjectInstance, Rect};

use super::navigation_grid::NavigationGrid;

/// Marks a cell that no vertex reaches, and a vertex that leads nowhere further.
const NO_VERTEX: u32 = u32::MAX;

/// How far off its grid point an obstacle-corner vertex lies, in cells.
const CORNER_INSET: f32 = 1e-3;

/// The eight neighbours of a cell as (column, row) offsets, edge neighbours first.
const NEIGHBOURS: [(i64, i64); 8] = [
    (1, 0),
    (-1, 0),
    (0, 1),
    (0, -1),
    (1, 1),
    (1, -1),
    (-1, 1),
    (-1, -1),
];

/// Geodesic distances to a goal (one point, the nearest of several points, or the nearest of
/// several object footprints) from every navigable point of one [`NavigationGrid`], and the
/// shortest paths they come from.
///
/// Built by an any-angle propagation (Lazy Theta*-style): a cell's path runs straight to any
/// vertex it sees (a line of sight over navigable cells), not just to a neighbour. Each cell
/// stores only the index of its *parent vertex* — the goal itself, or a corner of the navigable
/// region where paths bend around an obstacle — in a small per-field vertex table holding each
/// vertex's distance.
/// The distance at a point `p` is then `vertex.distance + |p − vertex|` for the parent vertex of
/// the cell containing `p`: exact in open space (the goal is the exact point or footprint, not a
/// cell centre), O(1), and two bytes per cell (four when a field has 65,535 vertices or more).
///
/// A field answers for the grid it was built on; pass that same grid to its queries.
#[derive(Clone, Debug)]
pub struct GeodesicField {
    cell_vertices: CellVertices,
    table: VertexTable,
}

impl GeodesicField {
    /// Distances to `goal`; `None` if `goal` is not navigable.
    pub fn to_point(grid: &NavigationGrid, goal: Vec2) -> Option<GeodesicField> {
        Self::to_points(grid, &[goal])
    }

    /// Distances to the nearest of `goals`. Goals that are not navigable are ignored; `None` if
    /// none is navigable.
    pub fn to_points(grid: &NavigationGrid, goals: &[Vec2]) -> Option<GeodesicField> {
        let mut builder = FieldBuilder::new(grid, Vec::new());
        for &goal in goals {
            builder.add_goal(goal);
        }
        builder.finish()
    }

    /// Distances to the nearest footprint of `objects` on the floor plane
    /// ([`ObjectInstance::footprint_distance`] where a footprint is in sight). The sources are
    /// the navigable cells within the body radius plus two cells of a footprint that see it,
    /// each starting at its straight-line distance to it; a point sees a footprint when the
    /// segment towards the footprint's nearest point is navigable up to the body radius plus
    /// 0.75 cell from it. Objects with no such cell are ignored; `None` if no object has one.
    pub fn to_footprints(
        grid: &NavigationGrid,
        objects: &[&ObjectInstance],
    ) -> Option<GeodesicField> {
        let footprints = objects.iter().map(|object| Footprint::of(object)).collect();
        let mut builder = FieldBuilder::new(grid, footprints);
        for footprint in 0..objects.len() {
            builder.add_footprint(footprint as u32);
        }
        builder.finish()
    }

    /// The geodesic distance from `point` to the goal, metres; `None` if `point` is not navigable
    /// or cannot reach the goal. Always finite otherwise. O(1).
    pub fn distance(&self, grid: &NavigationGrid, point: Vec2) -> Option<f32> {
        let cell = grid.layout().cell_at(point)?;
        let vertex = self.cell_vertices.get(cell)?;
        Some(self.table.distance_from(vertex, point))
    }

    /// The shortest path from `from` to the goal as the points where it bends, `from` first and
    /// the goal last (for footprints, the footprint's nearest point). Consecutive points see each
    /// other ([`NavigationGrid::segment_is_navigable`]) except, for footprints, along the last
    /// stretch into the obstacle margin around the object. Its length equals
    /// [`GeodesicField::distance`] at `from` unless `from` does not see its cell's parent vertex,
    /// in which case the path passes through the cell's centre first (a few centimetres longer).
    /// `None` where [`GeodesicField::distance`] is `None`.
    pub fn shortest_path(&self, grid: &NavigationGrid, from: Vec2) -> Option<Vec<Vec2>> {
        let cell = grid.layout().cell_at(from)?;
        let mut vertex = self.cell_vertices.get(cell)?;
        let mut path = vec![from];
        if !grid.segment_is_navigable(from, self.table.sight_target(vertex, from)) {
            path.push(grid.layout().centre(cell));
        }
        loop {
            let last = path[path.len() - 1];
            path.push(self.table.waypoint(vertex, last));
            match self.table.next(vertex) {
                Some(next) => vertex = next,
                None => return Some(path),
            }
        }
    }

    /// Heap memory and size of this field, bytes.
    pub fn memory_bytes(&self) -> usize {
        std::mem::size_of::<Self>() + self.cell_vertices.memory_bytes() + self.table.memory_bytes()
    }
}

/// Per cell, the index of its parent vertex, in as few bytes as the vertex count allows.
#[derive(Clone, Debug)]
enum CellVertices {
    /// Fewer than 65,535 vertices; `u16::MAX` marks unreached cells.
    Compact(Vec<u16>),
    /// Any vertex count; [`NO_VERTEX`] marks unreached cells.
    Wide(Vec<u32>),
}

impl CellVertices {
    fn new(parents: Vec<u32>, vertex_count: usize) -> Self {
        if vertex_count < u16::MAX as usize {
            let compact = parents
                .iter()
                .map(|&vertex| {
                    if vertex == NO_VERTEX {
                        u16::MAX
                    } else {
                        vertex as u16
                    }
                })
                .collect();
            CellVertices::Compact(compact)
        } else {
            CellVertices::Wide(parents)
        }
    }

    fn get(&self, cell: usize) -> Option<u32> {
        match self {
            CellVertices::Compact(vertices) => vertices
                .get(cell)
                .filter(|&&vertex| vertex != u16::MAX)
                .map(|&vertex| u32::from(vertex)),
            CellVertices::Wide(vertices) => vertices
                .get(cell)
                .copied()
                .filter(|&vertex| vertex != NO_VERTEX),
        }
    }

    fn memory_bytes(&self) -> usize {
        match self {
            CellVertices::Compact(vertices) => vertices.capacity() * std::mem::size_of::<u16>(),
            CellVertices::Wide(vertices) => vertices.capacity() * std::mem::size_of::<u32>(),
        }
    }
}

/// A point (or footprint) that paths run straight to.
#[derive(Clone, Copy, Debug)]
enum Vertex {
    /// A goal point, at distance zero.
    Goal(Vec2),
    /// The footprint of goal object `footprints[index]`, at distance zero.
    Footprint(u32),
    /// A point where paths bend (an obstacle corner, or failing that a cell centre), its
    /// distance to the goal, and the vertex its own path runs straight to.
    Corner {
        position: Vec2,
        distance: f32,
        next: u32,
    },
}

/// The vertices of one field and what they need to answer distances.
#[derive(Clone, Debug)]
struct VertexTable {
    vertices: Vec<Vertex>,
    footprints: Vec<Footprint>,
    /// How close to a footprint a line of sight towards it must stay navigable, metres.
    footprint_approach: f32,
}

impl VertexTable {
    fn push(&mut self, vertex: Vertex) -> u32 {
        self.vertices.push(vertex);
        (self.vertices.len() - 1) as u32
    }

    /// The length of the path from `point` straight to `vertex` and on to the goal.
    fn distance_from(&self, vertex: u32, point: Vec2) -> f32 {
        match self.vertices[vertex as usize] {
            Vertex::Goal(goal) => point.distance(goal),
            Vertex::Footprint(index) => {
                point.distance(self.footprints[index as usize].nearest_point(point))
            }
            Vertex::Corner {
                position, distance, ..
            } => distance + point.distance(position),
        }
    }

    /// The point that must be in sight from `point` for a path to run straight to `vertex`.
    fn sight_target(&self, vertex: u32, point: Vec2) -> Vec2 {
        match self.vertices[vertex as usize] {
            Vertex::Goal(position) | Vertex::Corner { position, .. } => position,
            Vertex::Footprint(index) => {
                let nearest = self.footprints[index as usize].nearest_point(point);
                let distance = point.distance(nearest);
                if distance <= self.footprint_approach {
                    point
                } else {
                    nearest + (point - nearest) * (self.footprint_approach / distance)
                }
            }
        }
    }

    /// Where a path from `point` straight to `vertex` ends.
    fn waypoint(&self, vertex: u32, point: Vec2) -> Vec2 {
        match self.vertices[vertex as usize] {
            Vertex::Goal(position) | Vertex::Corner { position, .. } => position,
            Vertex::Footprint(index) => self.footprints[index as usize].nearest_point(point),
        }
    }

    /// The vertex the path continues to after `vertex`, if it does not end there.
    fn next(&self, vertex: u32) -> Option<u32> {
        match self.vertices[vertex as usize] {
            Vertex::Corner { next, .. } => Some(next),
            Vertex::Goal(_) | Vertex::Footprint(_) => None,
        }
    }

    fn memory_bytes(&self) -> usize {
        self.vertices.capacity() * std::mem::size_of::<Vertex>()
            + self.footprints.capacity() * std::mem::size_of::<Footprint>()
    }
}

/// An object's footprint on the floor plane: a rectangle rotated by the object's yaw.
#[derive(Clone, Copy, Debug)]
struct Footprint {
    centre: Vec2,
    half_extents: Vec2,
    cos: f32,
    sin: f32,
}

impl Footprint {
    fn of(object: &ObjectInstance) -> Self {
        let (sin, cos) = object.yaw.sin_cos();
        Self {
            centre: Vec2::new(object.center.x, object.center.z),
            half_extents: Vec2::new(object.half_extents.x, object.half_extents.z),
            cos,
            sin,
        }
    }

    /// The point of the footprint nearest to `point` (`point` itself inside), the same
    /// rectangle as [`ObjectInstance::footprint`].
    fn nearest_point(&self, point: Vec2) -> Vec2 {
        let offset = point - self.centre;
        let local = Vec2::new(
            self.cos * offset.x - self.sin * offset.y,
            self.sin * offset.x + self.cos * offset.y,
        );
        let clamped = local.clamp(-self.half_extents, self.half_extents);
        self.centre
            + Vec2::new(
                self.cos * clamped.x + self.sin * clamped.y,
                -self.sin * clamped.x + self.cos * clamped.y,
            )
    }

    /// The smallest axis-aligned rectangle holding the footprint.
    fn bounds(&self) -> Rect {
        let (cos, sin) = (self.cos.abs(), self.sin.abs());
        let reach = Vec2::new(
            cos * self.half_extents.x + sin * self.half_extents.y,
            sin * self.half_extents.x + cos * self.half_extents.y,
        );
        Rect::new(self.centre - reach, self.centre + reach)
    }
}

/// A cell waiting in the propagation queue with its tentative distance.
#[derive(Clone, Copy, Debug)]
struct QueueEntry {
    distance: f32,
    cell: u32,
}

impl Ord for QueueEntry {
    /// The nearest cell first (the lowest index among equals), as `BinaryHeap` pops the maximum.
    fn cmp(&self, other: &Self) -> Ordering {
        other
            .distance
            .total_cmp(&self.distance)
            .then_with(|| other.cell.cmp(&self.cell))
    }
}

impl PartialOrd for QueueEntry {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

impl PartialEq for QueueEntry {
    fn eq(&self, other: &Self) -> bool {
        self.cmp(other) == Ordering::Equal
    }
}

impl Eq for QueueEntry {}

/// The state of one field's propagation: Dijkstra over the 8-connected navigable cells where a
/// cell inherits its neighbour's parent vertex, the line of sight to it checked only when the
/// cell leaves the queue (lazily). When it is out of sight, the cell takes the best vertex in
/// sight among its settled neighbours' parent vertices and the obstacle corners at its own
/// corners, or else a settled neighbour's centre as a new corner.
struct FieldBuilder<'a> {
    grid: &'a NavigationGrid,
    table: VertexTable,
    distance: Vec<f32>,
    parent: Vec<u32>,
    /// Whether the cell's parent vertex is known to be in sight of its centre.
    verified: Vec<bool>,
    /// Whether the cell's distance is final.
    settled: Vec<bool>,
    /// Per cell, the corner vertex at its centre, if it became one.
    corner_of_cell: Vec<u32>,
    /// Per grid point (cell corner, `row · (columns + 1) + column`), the obstacle-corner vertex
    /// there, if it became one.
    corner_of_grid_point: Vec<u32>,
    queue: BinaryHeap<QueueEntry>,
}

impl<'a> FieldBuilder<'a> {
    fn new(grid: &'a NavigationGrid, footprints: Vec<Footprint>) -> Self {
        let cells = grid.layout().cell_count();
        Self {
            grid,
            table: VertexTable {
                vertices: Vec::new(),
                footprints,
                footprint_approach: grid.body_radius() + 0.75 * grid.cell_size(),
            },
            distance: vec![f32::INFINITY; cells],
            parent: vec![NO_VERTEX; cells],
            verified: vec![false; cells],
            settled: vec![false; cells],
            corner_of_cell: vec![NO_VERTEX; cells],
            corner_of_grid_point: vec![
                NO_VERTEX;
                (grid.layout().columns + 1) * (grid.layout().rows + 1)
            ],
            queue: BinaryHeap::new(),
        }
    }

    /// Adds a goal point; ignored if it is not navigable.
    fn add_goal(&mut self, goal: Vec2) {
        let Some(cell) = self.grid.layout().cell_at(goal) else {
            return;
        };
        if self.grid.cell_is_navigable(cell) {
            let vertex = self.table.push(Vertex::Goal(goal));
            // Every point of a cell sees every other: cells are convex and wholly navigable.
            self.seed(cell, vertex, goal.distance(self.centre(cell)));
        }
    }

    /// Adds the footprint `footprints[index]`, seeding the navigable cells near it that see it.
    fn add_footprint(&mut self, index: u32) {
        let footprint = self.table.footprints[index as usize];
        let reach = self.grid.body_radius() + 2.0 * self.grid.cell_size();
        let vertex = self.table.push(Vertex::Footprint(index));
        let layout = *self.grid.layout();
        let (columns, rows) = layout.cells_with_centres_in(footprint.bounds().expanded(reach));
        for row in rows {
            for column in columns.clone() {
                let cell = layout
                    .index(column, row)
                    .expect("ranges are clamped to the grid");
                if !self.grid.cell_is_navigable(cell) {
                    continue;
                }
                let distance = self.table.distance_from(vertex, layout.centre(cell));
                if distance <= reach && self.sees(vertex, cell) {
                    self.seed(cell, vertex, distance);
                }
            }
        }
    }

    /// Makes `cell` a source at `distance` through `vertex`, which it is known to see.
    fn seed(&mut self, cell: usize, vertex: u32, distance: f32) {
        if distance < self.distance[cell] {
            self.distance[cell] = distance;
            self.parent[cell] = vertex;
            self.verified[cell] = true;
            self.queue.push(QueueEntry {
                distance,
                cell: cell as u32,
            });
        }
    }

    /// Runs the propagation; `None` if nothing was seeded.
    fn finish(mut self) -> Option<GeodesicField> {
        if self.queue.is_empty() {
            return None;
        }
        while let Some(QueueEntry { distance, cell }) = self.queue.pop() {
            let cell = cell as usize;
            if self.settled[cell] || distance != self.distance[cell] {
                continue;
            }
            if !self.verified[cell] {
                self.verified[cell] = true;
                if !self.sees(self.parent[cell], cell) {
                    self.reparent(cell);
                    continue;
                }
            }
            self.settled[cell] = true;
            self.relax_neighbours(cell);
        }
        let parents = self
            .parent
            .iter()
            .zip(&self.settled)
            .map(|(&parent, &settled)| if settled { parent } else { NO_VERTEX })
            .collect();
        let mut table = self.table;
        table.vertices.shrink_to_fit();
        Some(GeodesicField {
            cell_vertices: CellVertices::new(parents, table.vertices.len()),
            table,
        })
    }

    /// Offers the settled `cell`'s parent vertex to its unsettled neighbours.
    fn relax_neighbours(&mut self, cell: usize) {
        let vertex = self.parent[cell];
        for offset in NEIGHBOURS {
            let Some(next) = self.step(cell, offset) else {
                continue;
            };
            if self.settled[next] {
                continue;
            }
            let distance = self.table.distance_from(vertex, self.centre(next));
            if distance < self.distance[next] {
                self.distance[next] = distance;
                self.parent[next] = vertex;
                self.verified[next] = false;
                self.queue.push(QueueEntry {
                    distance,
                    cell: next as u32,
                });
            }
        }
    }

    /// Gives `cell`, whose tentative parent vertex is out of sight, the best parent in sight
    /// among its settled neighbours' parent vertices, the obstacle corners at its own corners
    /// (where shortest paths bend), and its settled neighbours' centres, and queues it again at
    /// the new distance.
    fn reparent(&mut self, cell: usize) {
        let out_of_sight = self.parent[cell];
        let centre = self.centre(cell);
        let mut best_distance = f32::INFINITY;
        let mut best_vertex = NO_VERTEX;
        let mut best_corner = None;
        let (column, row) = self.grid.layout().column_row(cell);
        for (corner_column, corner_row) in [
            (column, row),
            (column + 1, row),
            (column, row + 1),
            (column + 1, row + 1),
        ] {
            if let Some(vertex) = self.obstacle_corner_vertex(corner_column, corner_row) {
                let distance = self.table.distance_from(vertex, centre);
                if distance < best_distance && self.sees(vertex, cell) {
                    best_distance = distance;
                    best_vertex = vertex;
                }
            }
        }
        for offset in NEIGHBOURS {
            let Some(neighbour) = self.step(cell, offset) else {
                continue;
            };
            if !self.settled[neighbour] {
                continue;
            }
            let vertex = self.parent[neighbour];
            if vertex != out_of_sight {
                let distance = self.table.distance_from(vertex, centre);
                if distance < best_distance && self.sees(vertex, cell) {
                    best_distance = distance;
                    best_vertex = vertex;
                    best_corner = None;
                }
            }
            // A settled neighbour is always in sight: the step to it is navigable.
            let distance = self.distance[neighbour] + centre.distance(self.centre(neighbour));
            if distance < best_distance {
                best_distance = distance;
                best_corner = Some(neighbour);
            }
        }
        if let Some(neighbour) = best_corner {
            best_vertex = self.corner_at(neighbour);
        }
        assert_ne!(
            best_vertex, NO_VERTEX,
            "a queued cell always has a settled neighbour"
        );
        self.distance[cell] = best_distance;
        self.parent[cell] = best_vertex;
        self.queue.push(QueueEntry {
            distance: best_distance,
            cell: cell as u32,
        });
    }

    /// The vertex at the grid point (`column`, `row`) if it is an obstacle corner — exactly one
    /// of the four cells around it is not navigable — that sees the parent vertex of a settled
    /// cell around it; made on first use. It lies a hair off the grid point, inside the cell
    /// diagonally opposite the blocked one, so that it is navigable.
    fn obstacle_corner_vertex(&mut self, column: i64, row: i64) -> Option<u32> {
        let layout = *self.grid.layout();
        let grid_point = row as usize * (layout.columns + 1) + column as usize;
        if self.corner_of_grid_point[grid_point] != NO_VERTEX {
            return Some(self.corner_of_grid_point[grid_point]);
        }
        let around = [
            (column - 1, row - 1),
            (column, row - 1),
            (column - 1, row),
            (column, row),
        ]
        .map(|(column, row)| {
            layout
                .index(column, row)
                .filter(|&cell| self.grid.cell_is_navigable(cell))
        });
        let mut blocked = around.iter().enumerate().filter(|(_, cell)| cell.is_none());
        let (blocked_index, _) = blocked.next()?;
        if blocked.next().is_some() {
            return None;
        }
        // Away from the blocked cell: +x when it lies at a smaller column, +z at a smaller row.
        let away = Vec2::new(
            if blocked_index % 2 == 0 { 1.0 } else { -1.0 },
            if blocked_index < 2 { 1.0 } else { -1.0 },
        );
        let position = layout.origin
            + Vec2::new(column as f32, row as f32) * layout.cell_size
            + away * (CORNER_INSET * layout.cell_size);
        let mut best: Option<(f32, u32)> = None;
        for cell in around.into_iter().flatten() {
            if !self.settled[cell] {
                continue;
            }
            let vertex = self.parent[cell];
            let distance = self.table.distance_from(vertex, position);
            if best.is_none_or(|(best_distance, _)| distance < best_distance)
                && self
                    .grid
                    .segment_is_navigable(position, self.table.sight_target(vertex, position))
            {
                best = Some((distance, vertex));
            }
        }
        let (distance, next) = best?;
        let vertex = self.table.push(Vertex::Corner {
            position,
            distance,
            next,
        });
        self.corner_of_grid_point[grid_point] = vertex;
        Some(vertex)
    }

    /// The corner vertex at the centre of the settled `cell`, made on first use.
    fn corner_at(&mut self, cell: usize) -> u32 {
        if self.corner_of_cell[cell] == NO_VERTEX {
            self.corner_of_cell[cell] = self.table.push(Vertex::Corner {
                position: self.centre(cell),
                distance: self.distance[cell],
                next: self.parent[cell],
            });
        }
        self.corner_of_cell[cell]
    }

    /// Whether the centre of `cell` sees `vertex`.
    fn sees(&self, vertex: u32, cell: usize) -> bool {
        let centre = self.centre(cell);
        self.grid
            .segment_is_navigable(centre, self.table.sight_target(vertex, centre))
    }

    /// The navigable neighbour of `cell` at `offset` (column, row), if the straight step to it
    /// is navigable: a diagonal step needs both cells beside it navigable.
    fn step(&self, cell: usize, (column_offset, row_offset): (i64, i64)) -> Option<usize> {
        let layout = self.grid.layout();
        let (column, row) = layout.column_row(cell);
        let navigable = |column, row| {
            layout
                .index(column, row)
                .filter(|&cell| self.grid.cell_is_navigable(cell))
        };
        let next = navigable(column + column_offset, row + row_offset)?;
        if column_offset != 0 && row_offset != 0 {
            navigable(column + column_offset, row)?;
            navigable(column, row + row_offset)?;
        }
        Some(next)
    }

    fn centre(&self, cell: usize) -> Vec2 {
        self.grid.layout().centre(cell)
    }
}

#[cfg(test)]
mod tests {
    use glam::Vec2;
    use rand::{RngExt, SeedableRng};
    use rand_pcg::Pcg64Mcg;
    use vxn_components::{AgentBody, TriangleMesh};

    use super::*;
    use crate::navigation::NavigationConfig;
    use crate::navigation::test_scenes::{furniture, house, scene, wall, walled_room};

    const RADIUS: f32 = 0.1;

    fn grid_of(parts: &[TriangleMesh]) -> NavigationGrid {
        NavigationGrid::from_scene(
            &scene(parts),
            &AgentBody::default(),
            &NavigationConfig::default(),
        )
        .unwrap()
    }

    /// Whether `measured` is within 2 % + 5 cm of `truth`, the accuracy the fields promise.
    fn within_tolerance(measured: f32, truth: f32) -> bool {
        (measured - truth).abs() <= 0.02 * truth + 0.05
    }

    /// The length of the taut path from `start` to `end` around discs of `radius` centred on
    /// `corners`, keeping each on its left (turning counter-clockwise in (x, z) around each):
    /// the two outer tangents, the straight runs between discs, and the arcs, whose angles add
    /// up to the path's total change of heading.
    fn left_wrap_length(start: Vec2, corners: &[Vec2], end: Vec2, radius: f32) -> f32 {
        let (first, last) = (corners[0], corners[corners.len() - 1]);
        let to_first = first - start;
        let from_last = end - last;
        let initial_heading =
            Vec2::from_angle(-(radius / to_first.length()).asin()).rotate(to_first.normalize());
        let final_heading =
            Vec2::from_angle((radius / from_last.length()).asin()).rotate(from_last.normalize());
        let turn = initial_heading.angle_to(final_heading);
        assert!(turn > 0.0, "the path turns left");
        let runs: f32 = corners
            .windows(2)
            .map(|pair| pair[0].distance(pair[1]))
            .sum();
        (to_first.length_squared() - radius * radius).sqrt()
            + runs
            + (from_last.length_squared() - radius * radius).sqrt()
            + radius * turn
    }

    fn path_length(path: &[Vec2]) -> f32 {
        path.windows(2).map(|pair| pair[0].distance(pair[1])).sum()
    }

    /// Checks `field`'s shortest path from `from`: it starts at `from`, ends at `goal`, each
    /// stretch is navigable, and its length is the field's distance.
    fn check_path(grid: &NavigationGrid, field: &GeodesicField, from: Vec2, goal: Vec2) {
        let path = field.shortest_path(grid, from).unwrap();
        assert_eq!(path[0], from);
        assert_eq!(path[path.len() - 1], goal);
        for pair in path.windows(2) {
            assert!(
                grid.segment_is_navigable(pair[0], pair[1]),
                "{pair:?} of {path:?}"
            );
        }
        let distance = field.distance(grid, from).unwrap();
        assert!(
            (path_length(&path) - distance).abs() < 0.15,
            "{path:?} vs {distance}"
        );
    }

    /// An L-shaped corridor: the floor [0, 6]² less the solid block [0, 4] × [2, 6], whose
    /// corner (4, 2) paths from the lower leg to the right leg wrap around.
    fn l_corridor() -> NavigationGrid {
        let mut parts = walled_room(Vec2::ZERO, Vec2::splat(6.0), 0.2);
        parts.push(wall(Vec2::new(0.0, 2.0), Vec2::new(4.0, 6.0)));
        grid_of(&parts)
    }

    /// Two rooms, [0, 10] × [0, 8] split at x ∈ [4.9, 5.1] by a wall with a door at z ∈ [2, 3].
    fn rooms_with_door() -> NavigationGrid {
        let mut parts = walled_room(Vec2::ZERO, Vec2::new(10.0, 8.0), 0.2);
        parts.push(wall(Vec2::new(4.9, 0.0), Vec2::new(5.1, 2.0)));
        parts.push(wall(Vec2::new(4.9, 3.0), Vec2::new(5.1, 8.0)));
        grid_of(&parts)
    }

    #[test]
    fn distances_in_open_space_are_straight_line_distances() {
        let grid = grid_of(&walled_room(Vec2::ZERO, Vec2::new(10.0, 8.0), 0.2));
        let island = grid.largest_island().unwrap();
        let mut rng = Pcg64Mcg::seed_from_u64(1);
        for _ in 0..5 {
            let goal = grid.sample_point(island, &mut rng);
            let field = GeodesicField::to_point(&grid, goal).unwrap();
            for _ in 0..200 {
                let point = grid.sample_point(island, &mut rng);
                let distance = field.distance(&grid, point).unwrap();
                assert!(
                    (distance - point.distance(goal)).abs() < 1e-4,
                    "{point} → {goal}: {distance}"
                );
            }
            assert_eq!(field.distance(&grid, goal), Some(0.0));
            let path = field
                .shortest_path(&grid, grid.sample_point(island, &mut rng))
                .unwrap();
            assert_eq!(path.len(), 2);
        }
    }

    #[test]
    fn distances_around_a_corner_wrap_it_at_the_body_radius() {
        let grid = l_corridor();
        let corner = Vec2::new(4.0, 2.0);
        // Every start–goal segment crosses the block, so every shortest path wraps its corner.
        for goal in [
            Vec2::new(5.0, 5.0),
            Vec2::new(4.4, 5.6),
            Vec2::new(5.6, 4.0),
        ] {
            let field = GeodesicField::to_point(&grid, goal).unwrap();
            for start in [
                Vec2::new(1.0, 1.0),
                Vec2::new(0.4, 1.8),
                Vec2::new(2.5, 0.4),
                Vec2::new(3.0, 1.5),
            ] {
                assert!(!grid.segment_is_navigable(start, goal));
                let truth = left_wrap_length(start, &[corner], goal, RADIUS);
                let distance = field.distance(&grid, start).unwrap();
                assert!(
                    within_tolerance(distance, truth),
                    "{start} → {goal}: {distance} vs {truth}"
                );
                check_path(&grid, &field, start, goal);
            }
        }
    }

    #[test]
    fn distances_through_a_door_wrap_its_jambs() {
        let grid = rooms_with_door();
        let jambs = [Vec2::new(4.9, 3.0), Vec2::new(5.1, 3.0)];
        for goal in [
            Vec2::new(8.0, 5.5),
            Vec2::new(6.0, 7.5),
            Vec2::new(9.5, 3.5),
        ] {
            let field = GeodesicField::to_point(&grid, goal).unwrap();
            for start in [
                Vec2::new(2.0, 5.0),
                Vec2::new(0.5, 7.5),
                Vec2::new(4.5, 6.0),
                Vec2::new(3.0, 3.3),
            ] {
                let truth = left_wrap_length(start, &jambs, goal, RADIUS);
                let distance = field.distance(&grid, start).unwrap();
                assert!(
                    within_tolerance(distance, truth),
                    "{start} → {goal}: {distance} vs {truth}"
                );
                check_path(&grid, &field, start, goal);
            }
        }
    }

    #[test]
    fn distances_are_symmetric_and_paths_consistent_in_a_house() {
        let grid = NavigationGrid::from_scene(
            &house(),
            &AgentBody::default(),
            &NavigationConfig::default(),
        )
        .unwrap();
        let island = grid.largest_island().unwrap();
        let mut rng = Pcg64Mcg::seed_from_u64(3);
        let points: Vec<Vec2> = (0..12)
            .map(|_| grid.sample_point(island, &mut rng))
            .collect();
        let fields: Vec<GeodesicField> = points
            .iter()
            .map(|&point| GeodesicField::to_point(&grid, point).unwrap())
            .collect();
        for (a, field_a) in points.iter().zip(&fields) {
            for (b, field_b) in points.iter().zip(&fields) {
                let there = field_a.distance(&grid, *b).unwrap();
                let back = field_b.distance(&grid, *a).unwrap();
                assert!(there >= a.distance(*b) - 1e-4);
                assert!(
                    within_tolerance(there, back),
                    "{a} ⇄ {b}: {there} vs {back}"
                );
            }
            for b in &points {
                check_path(&grid, field_a, *b, *a);
            }
        }
    }

    #[test]
    fn rooms_without_a_door_do_not_reach_each_other() {
        let mut parts = walled_room(Vec2::ZERO, Vec2::new(10.0, 4.0), 0.2);
        parts.push(wall(Vec2::new(4.9, 0.0), Vec2::new(5.1, 4.0)));
        let grid = grid_of(&parts);
        let field = GeodesicField::to_point(&grid, Vec2::new(2.0, 2.0)).unwrap();
        assert_eq!(field.distance(&grid, Vec2::new(8.0, 2.0)), None);
        assert_eq!(field.shortest_path(&grid, Vec2::new(8.0, 2.0)), None);
        assert!(field.distance(&grid, Vec2::new(3.0, 2.0)).is_some());
    }

    #[test]
    fn goals_that_are_not_navigable_give_no_field() {
        let grid = rooms_with_door();
        assert!(
            GeodesicField::to_point(&grid, Vec2::new(5.0, 5.0)).is_none(),
            "inside a wall"
        );
        assert!(
            GeodesicField::to_point(&grid, Vec2::new(4.85, 5.0)).is_none(),
            "too close to a wall"
        );
        assert!(
            GeodesicField::to_point(&grid, Vec2::new(-1.0, 5.0)).is_none(),
            "outside"
        );
        assert!(GeodesicField::to_point(&grid, Vec2::NAN).is_none());
        assert!(GeodesicField::to_points(&grid, &[]).is_none());
        let field = GeodesicField::to_points(&grid, &[Vec2::NAN, Vec2::new(2.0, 2.0)]).unwrap();
        assert_eq!(field.distance(&grid, Vec2::new(2.0, 3.0)), Some(1.0));
    }

    #[test]
    fn several_goals_give_the_distance_to_the_nearest() {
        let grid = rooms_with_door();
        let goals = [Vec2::new(2.0, 2.0), Vec2::new(8.0, 6.0)];
        let field = GeodesicField::to_points(&grid, &goals).unwrap();
        let singles: Vec<GeodesicField> = goals
            .iter()
            .map(|&goal| GeodesicField::to_point(&grid, goal).unwrap())
            .collect();
        let mut rng = Pcg64Mcg::seed_from_u64(5);
        let island = grid.largest_island().unwrap();
        for _ in 0..300 {
            let point = grid.sample_point(island, &mut rng);
            let nearest = singles
                .iter()
                .map(|single| single.distance(&grid, point).unwrap())
                .fold(f32::INFINITY, f32::min);
            let distance = field.distance(&grid, point).unwrap();
            assert!(
                (distance - nearest).abs() < 0.02,
                "{point}: {distance} vs {nearest}"
            );
        }
    }

    #[test]
    fn footprint_distances_in_open_space_are_the_straight_line_gap() {
        let room = walled_room(Vec2::ZERO, Vec2::new(10.0, 8.0), 0.2);
        let mut rng = Pcg64Mcg::seed_from_u64(9);
        // A table square to the axes and a sofa turned by 0.7 rad, each alone in the room.
        for (centre, half_extents, yaw) in [
            (Vec2::new(3.0, 2.5), Vec2::new(0.6, 0.4), 0.0),
            (Vec2::new(7.0, 5.0), Vec2::new(0.9, 0.45), 0.7),
        ] {
            let (object, mesh) = furniture(centre, half_extents, 0.8, yaw);
            let grid = grid_of(&[room.clone(), vec![mesh]].concat());
            let island = grid.largest_island().unwrap();
            let field = GeodesicField::to_footprints(&grid, &[&object]).unwrap();
            for _ in 0..500 {
                let point = grid.sample_point(island, &mut rng);
                let gap = object.footprint_distance(point);
                let distance = field.distance(&grid, point).unwrap();
                assert!(
                    (distance - gap).abs() < 1e-4,
                    "{point}: {distance} vs {gap}"
                );
                let path = field.shortest_path(&grid, point).unwrap();
                assert_eq!(path.len(), 2);
                assert!((path_length(&path) - distance).abs() < 1e-4);
            }
        }
    }

    #[test]
    fn footprint_distances_wrap_around_walls_and_take_the_nearest_object() {
        let (table, table_mesh) = furniture(Vec2::new(3.0, 2.5), Vec2::new(0.6, 0.4), 0.75, 0.0);
        let (sofa, sofa_mesh) = furniture(Vec2::new(7.0, 5.0), Vec2::new(0.9, 0.45), 0.8, 0.7);
        let mut parts = walled_room(Vec2::ZERO, Vec2::new(10.0, 8.0), 0.2);
        parts.extend([
            table_mesh,
            sofa_mesh,
            wall(Vec2::new(1.5, 3.5), Vec2::new(4.5, 3.7)),
        ]);
        let grid = grid_of(&parts);
        // Behind the wall, the path to the table turns right around the wall's end to the
        // table's corner; mirrored (z → −z) it turns left.
        let table_field = GeodesicField::to_footprints(&grid, &[&table]).unwrap();
        let behind = Vec2::new(3.0, 4.2);
        let mirror = |point: Vec2| Vec2::new(point.x, -point.y);
        let wall_end = [mirror(Vec2::new(4.5, 3.7)), mirror(Vec2::new(4.5, 3.5))];
        let truth = left_wrap_length(
            mirror(behind),
            &wall_end,
            mirror(Vec2::new(3.6, 2.9)),
            RADIUS,
        );
        let distance = table_field.distance(&grid, behind).unwrap();
        assert!(within_tolerance(distance, truth), "{distance} vs {truth}");
        // With both objects, the distance is that to the nearer one.
        let sofa_field = GeodesicField::to_footprints(&grid, &[&sofa]).unwrap();
        let both = GeodesicField::to_footprints(&grid, &[&table, &sofa]).unwrap();
        let island = grid.largest_island().unwrap();
        let mut rng = Pcg64Mcg::seed_from_u64(13);
        for _ in 0..300 {
            let point = grid.sample_point(island, &mut rng);
            let nearer = table_field
                .distance(&grid, point)
                .unwrap()
                .min(sofa_field.distance(&grid, point).unwrap());
            let distance = both.distance(&grid, point).unwrap();
            assert!(
                (distance - nearer).abs() < 0.02,
                "{point}: {distance} vs {nearer}"
            );
        }
    }

    #[test]
    fn distances_are_finite_or_none_everywhere() {
        let grid = NavigationGrid::from_scene(
            &house(),
            &AgentBody::default(),
            &NavigationConfig::default(),
        )
        .unwrap();
        let field = GeodesicField::to_point(&grid, Vec2::new(1.0, 1.0)).unwrap();
        let mut rng = Pcg64Mcg::seed_from_u64(11);
        let mut reached = 0;
        for _ in 0..20_000 {
            let point = Vec2::new(rng.random_range(-1.0..17.0), rng.random_range(-1.0..13.0));
            match field.distance(&grid, point) {
                Some(distance) => {
                    assert!(distance.is_finite() && distance >= 0.0);
                    reached += 1;
                }
                None => assert!(
                    !grid.is_navigable(point)
                        || grid.island_of(point) != grid.island_of(Vec2::new(1.0, 1.0))
                ),
            }
        }
        assert!(reached > 10_000);
        for point in [Vec2::NAN, Vec2::INFINITY, Vec2::new(f32::NEG_INFINITY, 1.0)] {
            assert_eq!(field.distance(&grid, point), None);
        }
    }

    #[test]
    fn a_field_over_a_house_takes_two_bytes_per_cell() {
        let grid = NavigationGrid::from_scene(
            &house(),
            &AgentBody::default(),
            &NavigationConfig::default(),
        )
        .unwrap();
        assert_eq!(grid.dimensions(), (160, 120));
        let field = GeodesicField::to_point(&grid, Vec2::new(1.0, 1.0)).unwrap();
        let cells = 160 * 120;
        assert!(
            field.memory_bytes() < 2 * cells + 16 * 1024,
            "{} bytes",
            field.memory_bytes()
        );
    }
}
