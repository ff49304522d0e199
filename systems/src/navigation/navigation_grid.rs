use glam::Vec2;
use rand::{Rng, RngExt};
use serde::{Deserialize, Serialize};
use vxn_components::{AgentBody, ConfigChecks, ConfigError, Rect, Scene};

use super::floor_raster::{FloorRaster, floor_bounds};
use super::grid_layout::GridLayout;

/// How the navigation grid is built from a scene.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct NavigationConfig {
    /// Edge of the grid's square cells, metres.
    pub cell_size: f32,
    /// Obstacles are the geometry higher than this above the floor (up to the body's height);
    /// anything lower (rugs, door thresholds) is walked over, and floor triangles may lie this
    /// far from y = 0. Metres; 0.05 by default: the agent walks on one floor and climbs onto
    /// nothing, so only floor-level clutter is ignored.
    pub max_climb: f32,
}

impl Default for NavigationConfig {
    fn default() -> Self {
        Self {
            cell_size: 0.1,
            max_climb: 0.05,
        }
    }
}

impl NavigationConfig {
    /// Checks that the values can build a grid for `body`: obstacles are found between
    /// `max_climb` and the body's height, so `max_climb` may not exceed it. On failure gives the
    /// key (relative to the table) and what was expected.
    pub fn validate(&self, body: &AgentBody) -> Result<(), ConfigError> {
        let mut checks = ConfigChecks::default();
        checks.number("cell_size", f64::from(self.cell_size), 0.01, 1.0);
        checks.number(
            "max_climb",
            f64::from(self.max_climb),
            0.0,
            f64::from(body.height),
        );
        checks.finish()
    }
}

/// Index of a connected region of navigable cells (an island) of one [`NavigationGrid`].
pub type IslandId = u32;

/// The island label of cells that are not navigable.
const NOT_NAVIGABLE: IslandId = IslandId::MAX;

/// Where the agent's body can stand: a grid of square cells on the floor plane (x, z) covering
/// the scene's floor, each navigable or not, with navigable cells grouped into islands.
///
/// A point is navigable when the cell containing it is (see [`NavigationGrid::from_scene`]).
/// The scene has a single floor, at y = 0. Islands are 4-connected (cells sharing an edge):
/// cells that touch only at a corner are not joined through it, as movement agrees, since a
/// straight segment through a cell corner is navigable only when both cells beside the corner
/// are (see [`NavigationGrid::segment_is_navigable`]).
#[derive(Clone, Debug)]
pub struct NavigationGrid {
    layout: GridLayout,
    body_radius: f32,
    /// Per cell, its island, or [`NOT_NAVIGABLE`].
    islands: Vec<IslandId>,
    /// Per island, its cells.
    island_cells: Vec<Vec<u32>>,
    /// Per cell, the unit direction from the nearest obstacle towards the cell (zero if unknown).
    obstacle_normals: Vec<Vec2>,
}

/// Where a straight segment first leaves navigable space.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Blockage {
    /// Fraction of the segment at which it enters the first cell that is not navigable.
    pub fraction: f32,
    /// Unit normal of what blocks the segment, facing back against the motion: the direction
    /// away from the nearest obstacle when known, else the normal of the crossed cell edge.
    pub normal: Vec2,
}

/// The most cells a grid may have (an 819 m square floor at the default 10 cm cells): beyond
/// it the grid's per-cell data would take gigabytes.
const MAX_GRID_CELLS: usize = 1 << 26;

impl NavigationGrid {
    /// Builds the grid from the scene's triangle mesh alone (labels are not used, so loaded
    /// scenes work the same as generated ones). The grid covers the extent of the floor
    /// triangles (facing up, within `config.max_climb` of y = 0). A cell is navigable when
    /// - its centre lies over a floor triangle,
    /// - no part of any triangle between y = `config.max_climb` and y = `body.height`, projected
    ///   on the floor plane, is closer than `body.radius` to its centre, and
    /// - its centre is not inside a closed solid (a thick wall, a tall cabinet): the first surface
    ///   straight above it must not face upwards.
    ///
    /// Fails when `config` fails [`NavigationConfig::validate`] for `body`, with the key relative
    /// to the navigation table.
    pub fn from_scene(
        scene: &Scene,
        body: &AgentBody,
        config: &NavigationConfig,
    ) -> Result<NavigationGrid, ConfigError> {
        config.validate(body)?;
        let layout = match floor_bounds(&scene.mesh, config.max_climb) {
            Some(bounds) => GridLayout::covering(bounds, config.cell_size),
            None => GridLayout::empty(config.cell_size),
        };
        if layout
            .columns
            .checked_mul(layout.rows)
            .is_none_or(|cells| cells > MAX_GRID_CELLS)
        {
            return Err(ConfigError::new(
                "cell_size",
                format!(
                    "the floor of scene {:?} would take {} × {} cells of {} m, more than the \
                     {MAX_GRID_CELLS} a grid may have; use larger cells",
                    scene.name, layout.columns, layout.rows, config.cell_size
                ),
            ));
        }
        let plan = FloorRaster::from_mesh(&scene.mesh, &layout, body, config.max_climb);
        let (islands, island_cells) = label_islands(&layout, &plan.navigable);
        Ok(NavigationGrid {
            layout,
            body_radius: body.radius,
            islands,
            island_cells,
            obstacle_normals: plan.obstacle_normals,
        })
    }

    /// Edge of the cells, metres.
    pub fn cell_size(&self) -> f32 {
        self.layout.cell_size
    }

    /// The area the grid covers.
    pub fn bounds(&self) -> Rect {
        self.layout.bounds()
    }

    /// Number of cells along x and along z.
    pub fn dimensions(&self) -> (usize, usize) {
        (self.layout.columns, self.layout.rows)
    }

    /// The radius of the body the grid was built for, metres.
    pub fn body_radius(&self) -> f32 {
        self.body_radius
    }

    /// Whether the agent can stand at `point`.
    pub fn is_navigable(&self, point: Vec2) -> bool {
        self.island_of(point).is_some()
    }

    /// The island `point` belongs to, if it is navigable.
    pub fn island_of(&self, point: Vec2) -> Option<IslandId> {
        let cell = self.layout.cell_at(point)?;
        let island = self.islands[cell];
        (island != NOT_NAVIGABLE).then_some(island)
    }

    /// Number of islands; their ids are `0..island_count()`.
    pub fn island_count(&self) -> usize {
        self.island_cells.len()
    }

    /// The island with the largest area (the lowest id among equals), if any cell is navigable.
    pub fn largest_island(&self) -> Option<IslandId> {
        let mut largest: Option<(usize, IslandId)> = None;
        for (island, cells) in self.island_cells.iter().enumerate() {
            if largest.is_none_or(|(size, _)| cells.len() > size) {
                largest = Some((cells.len(), island as IslandId));
            }
        }
        largest.map(|(_, island)| island)
    }

    /// The area of `island`, square metres (zero for an id this grid does not have).
    pub fn island_area(&self, island: IslandId) -> f32 {
        let cells = self.island_cells.get(island as usize).map_or(0, Vec::len);
        cells as f32 * self.layout.cell_size * self.layout.cell_size
    }

    /// A point drawn uniformly over `island`: a cell of the island drawn uniformly, then a point
    /// drawn uniformly inside it (every point of a navigable cell is navigable).
    ///
    /// Panics if this grid has no island `island`.
    pub fn sample_point<R: Rng + ?Sized>(&self, island: IslandId, rng: &mut R) -> Vec2 {
        let cells = &self.island_cells[island as usize];
        let cell = cells[rng.random_range(0..cells.len())] as usize;
        let offset = Vec2::new(rng.random::<f32>(), rng.random::<f32>());
        let point = self.layout.cell_min(cell) + offset * self.layout.cell_size;
        // Rounding can carry an offset just below 1 onto the next cell's edge.
        if self.layout.cell_at(point) == Some(cell) {
            point
        } else {
            self.layout.centre(cell)
        }
    }

    /// The navigable point nearest to `point` no further than `max_distance` away (`point`
    /// itself when it is navigable), if there is one.
    pub fn nearest_navigable(&self, point: Vec2, max_distance: f32) -> Option<Vec2> {
        if !point.is_finite() || max_distance.is_nan() || max_distance < 0.0 {
            return None;
        }
        if self.is_navigable(point) {
            return Some(point);
        }
        let search =
            Rect::new(point, point).expanded(max_distance.min(self.bounds().size().length()));
        let (columns, rows) = self.layout.cells_overlapping(search);
        // Points are kept this far inside their cell so that they map back to it.
        let inset = Vec2::splat(self.layout.cell_size * 1e-3);
        let mut nearest: Option<(f32, Vec2)> = None;
        for row in rows {
            for column in columns.clone() {
                let cell = self
                    .layout
                    .index(column, row)
                    .expect("ranges are clamped to the grid");
                if self.islands[cell] == NOT_NAVIGABLE {
                    continue;
                }
                let cell_min = self.layout.cell_min(cell);
                let cell_max = cell_min + Vec2::splat(self.layout.cell_size);
                let candidate = point.clamp(cell_min + inset, cell_max - inset);
                let distance = candidate.distance(point);
                if distance <= max_distance && nearest.is_none_or(|(best, _)| distance < best) {
                    nearest = Some((distance, candidate));
                }
            }
        }
        nearest.map(|(_, candidate)| candidate)
    }

    /// Whether every point of the straight segment from `from` to `to` is navigable. A segment
    /// through a cell corner needs both cells beside the corner navigable.
    pub fn segment_is_navigable(&self, from: Vec2, to: Vec2) -> bool {
        self.first_blockage(from, to).is_none()
    }

    /// Heap memory and size of this grid, bytes.
    pub fn memory_bytes(&self) -> usize {
        std::mem::size_of::<Self>()
            + self.islands.capacity() * std::mem::size_of::<IslandId>()
            + self.obstacle_normals.capacity() * std::mem::size_of::<Vec2>()
            + self
                .island_cells
                .iter()
                .map(|cells| {
                    cells.capacity() * std::mem::size_of::<u32>() + std::mem::size_of::<Vec<u32>>()
                })
                .sum::<usize>()
    }

    pub(crate) fn layout(&self) -> &GridLayout {
        &self.layout
    }

    pub(crate) fn cell_is_navigable(&self, cell: usize) -> bool {
        self.islands[cell] != NOT_NAVIGABLE
    }

    /// Where the straight segment from `from` to `to` first leaves navigable space, walking the
    /// cells it crosses in order; `None` when all of it is navigable. A segment that starts
    /// outside navigable space (or at a point that is not finite) is blocked at fraction 0.
    pub(crate) fn first_blockage(&self, from: Vec2, to: Vec2) -> Option<Blockage> {
        let blocked_at_start = Some(Blockage {
            fraction: 0.0,
            normal: Vec2::ZERO,
        });
        let Some(start_cell) = self.layout.cell_at(from) else {
            return blocked_at_start;
        };
        if !self.cell_is_navigable(start_cell) || !to.is_finite() {
            return blocked_at_start;
        }
        let start = self.layout.grid_coordinates(from);
        let end = self.layout.grid_coordinates(to);
        let delta = end - start;
        let (mut column, mut row) = self.layout.column_row(start_cell);
        let end_cell = end.floor();
        let mut columns_left = (end_cell.x as i64 - column).abs();
        let mut rows_left = (end_cell.y as i64 - row).abs();
        let step_column = delta.x.signum() as i64;
        let step_row = delta.y.signum() as i64;
        // Fractions of the segment at which it crosses the next column and the next row edge.
        let mut next_column_crossing = edge_crossing(start.x, delta.x, column);
        let mut next_row_crossing = edge_crossing(start.y, delta.y, row);
        let column_spacing = 1.0 / delta.x.abs();
        let row_spacing = 1.0 / delta.y.abs();
        // Crossings closer than 1e-4 cell apart pass through the corner between them.
        let corner_tolerance = 1e-4 / delta.length().max(1e-4);

        while columns_left > 0 || rows_left > 0 {
            let through_corner = columns_left > 0
                && rows_left > 0
                && (next_column_crossing - next_row_crossing).abs() <= corner_tolerance;
            let column_first =
                columns_left > 0 && (rows_left == 0 || next_column_crossing < next_row_crossing);
            if through_corner {
                let fraction = next_column_crossing.min(next_row_crossing);
                let diagonal_normal = Vec2::new(-step_column as f32, -step_row as f32).normalize();
                for (side_column, side_row) in
                    [(column + step_column, row), (column, row + step_row)]
                {
                    if let Some(blockage) =
                        self.blockage_at(side_column, side_row, fraction, diagonal_normal, delta)
                    {
                        return Some(blockage);
                    }
                }
                column += step_column;
                row += step_row;
                columns_left -= 1;
                rows_left -= 1;
                next_column_crossing += column_spacing;
                next_row_crossing += row_spacing;
                if let Some(blockage) =
                    self.blockage_at(column, row, fraction, diagonal_normal, delta)
                {
                    return Some(blockage);
                }
            } else if column_first {
                column += step_column;
                columns_left -= 1;
                let face_normal = Vec2::new(-step_column as f32, 0.0);
                if let Some(blockage) =
                    self.blockage_at(column, row, next_column_crossing, face_normal, delta)
                {
                    return Some(blockage);
                }
                next_column_crossing += column_spacing;
            } else {
                row += step_row;
                rows_left -= 1;
                let face_normal = Vec2::new(0.0, -step_row as f32);
                if let Some(blockage) =
                    self.blockage_at(column, row, next_row_crossing, face_normal, delta)
                {
                    return Some(blockage);
                }
                next_row_crossing += row_spacing;
            }
        }
        None
    }

    /// The blockage of a segment entering cell (`column`, `row`) at `fraction` through an edge
    /// of normal `face_normal`, if that cell is not navigable. `delta` is the segment's motion.
    fn blockage_at(
        &self,
        column: i64,
        row: i64,
        fraction: f32,
        face_normal: Vec2,
        delta: Vec2,
    ) -> Option<Blockage> {
        let cell = self.layout.index(column, row);
        if cell.is_some_and(|cell| self.cell_is_navigable(cell)) {
            return None;
        }
        let obstacle_normal = cell.map_or(Vec2::ZERO, |cell| self.obstacle_normals[cell]);
        let normal = if obstacle_normal.dot(delta) < 0.0 {
            obstacle_normal
        } else {
            face_normal
        };
        Some(Blockage {
            fraction: fraction.clamp(0.0, 1.0),
            normal,
        })
    }
}

/// The fraction of a segment starting at grid coordinate `start` and moving `delta` at which it
/// leaves cell `cell` along this axis (infinite when it does not move along it).
fn edge_crossing(start: f32, delta: f32, cell: i64) -> f32 {
    if delta > 0.0 {
        (cell as f32 + 1.0 - start) / delta
    } else if delta < 0.0 {
        (start - cell as f32) / -delta
    } else {
        f32::INFINITY
    }
}

/// Labels the 4-connected components of navigable cells in row-major order of their first cell.
fn label_islands(layout: &GridLayout, navigable: &[bool]) -> (Vec<IslandId>, Vec<Vec<u32>>) {
    let mut islands = vec![NOT_NAVIGABLE; navigable.len()];
    let mut island_cells: Vec<Vec<u32>> = Vec::new();
    let mut stack = Vec::new();
    for seed in 0..navigable.len() {
        if !navigable[seed] || islands[seed] != NOT_NAVIGABLE {
            continue;
        }
        let island = island_cells.len() as IslandId;
        let mut cells = Vec::new();
        islands[seed] = island;
        stack.push(seed);
        while let Some(cell) = stack.pop() {
            cells.push(cell as u32);
            let (column, row) = layout.column_row(cell);
            for (next_column, next_row) in [
                (column - 1, row),
                (column + 1, row),
                (column, row - 1),
                (column, row + 1),
            ] {
                if let Some(next) = layout.index(next_column, next_row)
                    && navigable[next]
                    && islands[next] == NOT_NAVIGABLE
                {
                    islands[next] = island;
                    stack.push(next);
                }
            }
        }
        cells.sort_unstable();
        island_cells.push(cells);
    }
    (islands, island_cells)
}

#[cfg(test)]
mod tests {
    use glam::{Vec2, Vec3};
    use rand::SeedableRng;
    use rand_pcg::Pcg64Mcg;
    use vxn_components::{AgentBody, Rect, SemanticClass};

    use super::*;
    use crate::navigation::test_scenes::{
        ceiling, floor, furniture, scene, solid_box, wall, walled_room,
    };

    /// Distance from `point` to the rectangle `rect` (zero inside).
    fn distance_to_rect(point: Vec2, rect: Rect) -> f32 {
        point.distance(point.clamp(rect.min, rect.max))
    }

    fn grid_of(parts: &[vxn_components::TriangleMesh]) -> NavigationGrid {
        NavigationGrid::from_scene(
            &scene(parts),
            &AgentBody::default(),
            &NavigationConfig::default(),
        )
        .unwrap()
    }

    /// Two 5 × 4 m rooms side by side, split by a solid 0.2 m wall at x ∈ [4.9, 5.1].
    fn two_rooms() -> NavigationGrid {
        let mut parts = walled_room(Vec2::ZERO, Vec2::new(10.0, 4.0), 0.2);
        parts.push(wall(Vec2::new(4.9, 0.0), Vec2::new(5.1, 4.0)));
        grid_of(&parts)
    }

    #[test]
    fn navigable_cells_are_those_clear_of_every_obstacle_by_the_body_radius() {
        let radius = AgentBody::default().radius;
        // A room with a thick (0.6 m) wall, a table, a rug too low to matter, and a tall closed
        // cabinet whose inside is further than the radius from its sides.
        let mut parts = walled_room(Vec2::ZERO, Vec2::new(6.0, 4.0), 0.2);
        let thick_wall = Rect::new(Vec2::new(3.0, 0.0), Vec2::new(3.6, 2.53));
        parts.push(wall(thick_wall.min, thick_wall.max));
        let table = Rect::new(Vec2::new(1.03, 1.17), Vec2::new(2.01, 1.88));
        parts.push(solid_box(
            Vec3::new(table.min.x, 0.0, table.min.y),
            Vec3::new(table.max.x, 0.75, table.max.y),
            SemanticClass::Wall,
        ));
        parts.push(solid_box(
            Vec3::new(0.5, 0.0, 2.5),
            Vec3::new(2.5, 0.02, 3.5),
            SemanticClass::Floor,
        ));
        let cabinet = Rect::new(Vec2::new(4.13, 2.2), Vec2::new(5.34, 3.27));
        parts.push(solid_box(
            Vec3::new(cabinet.min.x, 0.0, cabinet.min.y),
            Vec3::new(cabinet.max.x, 2.0, cabinet.max.y),
            SemanticClass::Wall,
        ));
        let obstacles = [
            Rect::new(Vec2::ZERO, Vec2::new(6.0, 0.2)),
            Rect::new(Vec2::new(0.0, 3.8), Vec2::new(6.0, 4.0)),
            Rect::new(Vec2::ZERO, Vec2::new(0.2, 4.0)),
            Rect::new(Vec2::new(5.8, 0.0), Vec2::new(6.0, 4.0)),
            thick_wall,
            table,
            cabinet,
        ];
        let grid = grid_of(&parts);
        assert_eq!(grid.dimensions(), (60, 40));
        assert_eq!(grid.bounds(), Rect::new(Vec2::ZERO, Vec2::new(6.0, 4.0)));
        let mut navigable_cells = 0;
        for row in 0..40 {
            for column in 0..60 {
                let centre = Vec2::new(column as f32 + 0.5, row as f32 + 0.5) * 0.1;
                let expected = obstacles
                    .iter()
                    .all(|&rect| distance_to_rect(centre, rect) >= radius);
                assert_eq!(grid.is_navigable(centre), expected, "cell centre {centre}");
                navigable_cells += usize::from(expected);
            }
        }
        assert!(navigable_cells > 1000);
        assert!(
            !grid.is_navigable(Vec2::new(3.3, 1.0)),
            "inside the thick wall"
        );
        assert!(
            !grid.is_navigable(Vec2::new(4.7, 2.7)),
            "inside the cabinet"
        );
        assert!(grid.is_navigable(Vec2::new(1.5, 3.0)), "over the rug");
    }

    #[test]
    fn a_rotated_box_blocks_the_cells_within_the_radius_of_its_footprint() {
        let radius = AgentBody::default().radius;
        let (object, mesh) = furniture(Vec2::new(2.0, 2.0), Vec2::new(0.7, 0.3), 0.8, 0.6);
        let mut parts = walled_room(Vec2::ZERO, Vec2::new(4.0, 4.0), 0.2);
        parts.push(mesh);
        let grid = grid_of(&parts);
        for row in 5..35 {
            for column in 5..35 {
                let centre = Vec2::new(column as f32 + 0.5, row as f32 + 0.5) * 0.1;
                let clearance = object.footprint_distance(centre);
                if (clearance - radius).abs() > 1e-4 {
                    assert_eq!(
                        grid.is_navigable(centre),
                        clearance >= radius,
                        "cell centre {centre}"
                    );
                }
            }
        }
    }

    #[test]
    fn a_solid_wall_splits_the_floor_into_islands_of_the_free_area() {
        let grid = two_rooms();
        assert_eq!(grid.island_count(), 2);
        let left = grid.island_of(Vec2::new(2.0, 2.0)).unwrap();
        let right = grid.island_of(Vec2::new(8.0, 2.0)).unwrap();
        assert_ne!(left, right);
        // Each room's free area: inside the walls, less the body radius on every side:
        // [0.3, 4.8] × [0.3, 3.7] and [5.2, 9.7] × [0.3, 3.7].
        let free_area = 4.5 * 3.4;
        assert!((grid.island_area(left) - free_area).abs() < 1e-3);
        assert!((grid.island_area(right) - free_area).abs() < 1e-3);
        assert_eq!(grid.island_area(7), 0.0);
        assert_eq!(grid.island_of(Vec2::new(5.0, 2.0)), None);
        assert_eq!(grid.island_of(Vec2::NAN), None);
        assert_eq!(grid.island_of(Vec2::new(-1.0, 2.0)), None);
    }

    #[test]
    fn the_largest_island_is_the_bigger_room() {
        let mut parts = walled_room(Vec2::ZERO, Vec2::new(10.0, 4.0), 0.2);
        parts.push(wall(Vec2::new(2.9, 0.0), Vec2::new(3.1, 4.0)));
        let grid = grid_of(&parts);
        assert_eq!(grid.largest_island(), grid.island_of(Vec2::new(6.0, 2.0)));
        let empty = grid_of(&[wall(Vec2::ZERO, Vec2::ONE)]);
        assert_eq!(empty.dimensions(), (0, 0));
        assert_eq!(empty.largest_island(), None);
        assert!(!empty.is_navigable(Vec2::splat(0.5)));
    }

    #[test]
    fn sampled_points_cover_their_island_uniformly() {
        let grid = two_rooms();
        let island = grid.island_of(Vec2::new(8.0, 2.0)).unwrap();
        let mut rng = Pcg64Mcg::seed_from_u64(7);
        let samples = 20_000;
        let mut sum = Vec2::ZERO;
        for _ in 0..samples {
            let point = grid.sample_point(island, &mut rng);
            assert_eq!(grid.island_of(point), Some(island), "{point}");
            sum += point;
        }
        // The island is the rectangle [5.2, 9.7] × [0.3, 3.7]; its centroid is its centre.
        let mean = sum / samples as f32;
        assert!(mean.distance(Vec2::new(7.45, 2.0)) < 0.03, "mean {mean}");
        let mut again = Pcg64Mcg::seed_from_u64(7);
        let mut rng = Pcg64Mcg::seed_from_u64(7);
        assert_eq!(
            grid.sample_point(island, &mut rng),
            grid.sample_point(island, &mut again)
        );
    }

    #[test]
    fn the_nearest_navigable_point_is_on_the_edge_of_free_space() {
        let grid = two_rooms();
        // Inside the dividing wall, 0.02 m left of its middle: free space starts at x = 4.8.
        let point = Vec2::new(4.98, 1.5);
        let nearest = grid.nearest_navigable(point, 1.0).unwrap();
        assert!(grid.is_navigable(nearest));
        assert!((nearest - Vec2::new(4.8, 1.5)).length() < 1e-3, "{nearest}");
        assert_eq!(grid.nearest_navigable(point, 0.1), None);
        let free = Vec2::new(2.0, 2.0);
        assert_eq!(grid.nearest_navigable(free, 0.0), Some(free));
        assert_eq!(grid.nearest_navigable(Vec2::NAN, 1.0), None);
        assert_eq!(grid.nearest_navigable(free, f32::NAN), None);
        let outside = grid.nearest_navigable(Vec2::new(-3.0, 2.0), 10.0).unwrap();
        assert!((outside - Vec2::new(0.3, 2.0)).length() < 1e-3, "{outside}");
    }

    #[test]
    fn segments_are_navigable_only_through_free_space() {
        let grid = two_rooms();
        assert!(grid.segment_is_navigable(Vec2::new(0.5, 0.5), Vec2::new(4.5, 3.5)));
        assert!(grid.segment_is_navigable(Vec2::new(4.5, 3.5), Vec2::new(0.5, 0.5)));
        assert!(grid.segment_is_navigable(Vec2::new(1.0, 1.0), Vec2::new(1.0, 1.0)));
        assert!(!grid.segment_is_navigable(Vec2::new(4.0, 2.0), Vec2::new(6.0, 2.0)));
        assert!(!grid.segment_is_navigable(Vec2::new(4.0, 2.0), Vec2::new(4.0, 5.0)));
        assert!(!grid.segment_is_navigable(Vec2::new(4.0, 2.0), Vec2::new(f32::NAN, 2.0)));
        // Free space ends at x = 4.8 exactly: the cell edge.
        assert!(grid.segment_is_navigable(Vec2::new(4.0, 2.0), Vec2::new(4.799, 2.0)));
        assert!(!grid.segment_is_navigable(Vec2::new(4.0, 2.0), Vec2::new(4.801, 2.0)));
    }

    #[test]
    fn a_segment_through_a_corner_needs_both_cells_beside_it() {
        // Two free squares touching only at the corner (2, 2): floor only there.
        let grid = grid_of(&[
            floor(Vec2::new(1.0, 1.0), Vec2::new(2.0, 2.0)),
            floor(Vec2::new(2.0, 2.0), Vec2::new(3.0, 3.0)),
            ceiling(Vec2::ZERO, Vec2::splat(4.0)),
        ]);
        assert!(
            grid.is_navigable(Vec2::new(1.95, 1.95)) && grid.is_navigable(Vec2::new(2.05, 2.05))
        );
        assert!(!grid.segment_is_navigable(Vec2::new(1.5, 1.5), Vec2::new(2.5, 2.5)));
        assert_ne!(
            grid.island_of(Vec2::new(1.5, 1.5)),
            grid.island_of(Vec2::new(2.5, 2.5))
        );
    }

    #[test]
    fn invalid_configurations_are_reported_not_built() {
        let config = |cell_size, max_climb| NavigationConfig {
            cell_size,
            max_climb,
        };
        let body = AgentBody::default();
        assert_eq!(config(0.1, 0.05).validate(&body), Ok(()));
        assert_eq!(
            config(0.0, 0.05).validate(&body),
            Err(ConfigError::new(
                "cell_size",
                "expected a number from 0.01 to 1, found 0"
            ))
        );
        assert!(config(f32::NAN, 0.05).validate(&body).is_err());
        assert_eq!(
            config(0.1, -1.0).validate(&body),
            Err(ConfigError::new(
                "max_climb",
                "expected a number from 0 to 1.5, found -1"
            ))
        );
        let above_the_body = NavigationGrid::from_scene(
            &scene(&walled_room(Vec2::ZERO, Vec2::new(4.0, 4.0), 0.2)),
            &body,
            &config(0.1, 2.0),
        );
        assert_eq!(
            above_the_body.unwrap_err().key.as_deref(),
            Some("max_climb")
        );
        // A floor 900 m across at 1 cm cells would be 8.1 billion cells (found by fuzzing: the
        // cell count overflowed its multiplication); it is refused before anything is allocated.
        let vast = NavigationGrid::from_scene(
            &scene(&[floor(Vec2::ZERO, Vec2::new(900.0, 900.0))]),
            &body,
            &config(0.01, 0.05),
        )
        .unwrap_err();
        assert_eq!(vast.key.as_deref(), Some("cell_size"));
        assert!(
            vast.message.contains("90000 × 90000 cells of 0.01 m"),
            "{}",
            vast.message
        );
    }
}
