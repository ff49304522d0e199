use std::ops::Range;

use glam::Vec2;
use vxn_components::Rect;

/// A grid over a room's floor marking where the centre of a body of radius `clearance` may stand:
/// away from the walls and from furniture by the clearance. Used to keep every room's free floor
/// in one piece.
#[derive(Clone, Debug)]
pub(crate) struct FreeFloorGrid {
    min: Vec2,
    cell: Vec2,
    clearance: f32,
    columns: usize,
    rows: usize,
    blocked: Vec<bool>,
}

impl FreeFloorGrid {
    /// The grid over `room` with cells of about `cell_size` (adjusted to tile the room exactly),
    /// its cells within `clearance` of the walls blocked.
    pub fn new(room: Rect, cell_size: f32, clearance: f32) -> Self {
        let size = room.size();
        let columns = ((size.x / cell_size).round() as usize).max(1);
        let rows = ((size.y / cell_size).round() as usize).max(1);
        let mut grid = Self {
            min: room.min,
            cell: size / Vec2::new(columns as f32, rows as f32),
            clearance,
            columns,
            rows,
            blocked: vec![false; columns * rows],
        };
        let inner = room.expanded(-clearance);
        for row in 0..rows {
            for column in 0..columns {
                let center = grid.center(column, row);
                grid.blocked[row * columns + column] = !inner.contains(center);
            }
        }
        grid
    }

    fn center(&self, column: usize, row: usize) -> Vec2 {
        self.min + (Vec2::new(column as f32, row as f32) + 0.5) * self.cell
    }

    fn cell_of(&self, point: Vec2) -> Option<usize> {
        let index = ((point - self.min) / self.cell).floor();
        let inside = index.x >= 0.0
            && index.y >= 0.0
            && (index.x as usize) < self.columns
            && (index.y as usize) < self.rows;
        inside.then(|| index.y as usize * self.columns + index.x as usize)
    }

    /// Blocks the cells whose centres lie within the clearance of `footprint`.
    pub fn block(&mut self, footprint: Rect) {
        let (columns, rows) = self.cells_within(footprint, self.clearance);
        for row in rows {
            for column in columns.clone() {
                if footprint.distance_to(self.center(column, row)) <= self.clearance {
                    self.blocked[row * self.columns + column] = true;
                }
            }
        }
    }

    /// Whether the centre of some free cell lies within `distance` of `footprint`.
    pub fn has_free_cell_near(&self, footprint: Rect, distance: f32) -> bool {
        let (columns, rows) = self.cells_within(footprint, distance);
        rows.into_iter().any(|row| {
            columns.clone().any(|column| {
                !self.blocked[row * self.columns + column]
                    && footprint.distance_to(self.center(column, row)) <= distance
            })
        })
    }

    /// The ranges of columns and rows of the cells that may lie within `distance` of `rect`.
    fn cells_within(&self, rect: Rect, distance: f32) -> (Range<usize>, Range<usize>) {
        let reach = rect.expanded(distance);
        let first = ((reach.min - self.min) / self.cell).floor().max(Vec2::ZERO);
        let last = ((reach.max - self.min) / self.cell).ceil().max(Vec2::ZERO);
        (
            first.x as usize..(last.x as usize).min(self.columns),
            first.y as usize..(last.y as usize).min(self.rows),
        )
    }

    /// Whether the free cells form one 4-connected region that contains every point of
    /// `required` (points outside the grid or on blocked cells fail).
    pub fn is_connected(&self, required: &[Vec2]) -> bool {
        let Some(start) = self.blocked.iter().position(|blocked| !blocked) else {
            return required.is_empty();
        };
        let mut reached = vec![false; self.blocked.len()];
        reached[start] = true;
        let mut frontier = vec![start];
        let mut reached_count = 1;
        while let Some(cell) = frontier.pop() {
            let (column, row) = (cell % self.columns, cell / self.columns);
            let neighbours = [
                (column > 0).then(|| cell - 1),
                (column + 1 < self.columns).then(|| cell + 1),
                (row > 0).then(|| cell - self.columns),
                (row + 1 < self.rows).then(|| cell + self.columns),
            ];
            for neighbour in neighbours.into_iter().flatten() {
                if !self.blocked[neighbour] && !reached[neighbour] {
                    reached[neighbour] = true;
                    reached_count += 1;
                    frontier.push(neighbour);
                }
            }
        }
        let free_count = self.blocked.iter().filter(|blocked| !**blocked).count();
        reached_count == free_count
            && required
                .iter()
                .all(|&point| self.cell_of(point).is_some_and(|cell| reached[cell]))
    }
}
