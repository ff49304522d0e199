use glam::Vec3;

use super::camera::ViewCamera;
use crate::triangle_bvh::{
    Child, EMPTY_CHILD, MIN_HIT_DISTANCE, NODE_WIDTH, OriginTriangle, TriangleBvh, WideNode,
};

/// Pixels per side of the square tiles whose rays are traced together.
const TILE_SIZE: usize = 8;
/// Rays per tile.
const TILE_RAYS: usize = TILE_SIZE * TILE_SIZE;
/// The triangle of a pixel whose ray hit nothing.
pub(crate) const NO_TRIANGLE: u32 = u32::MAX;

/// What one pixel's ray hit: the depth along the optical axis and the leaf-order triangle
/// ([`NO_TRIANGLE`] and the depth limit when it hit nothing).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct PixelHit {
    pub depth: f32,
    pub triangle: u32,
}

/// Casts every pixel ray of a sub-view through a [`TriangleBvh`].
///
/// The rays of a sub-view share their origin, so they are traced in tiles of 8 × 8: a tile's
/// rays fill a pyramid bounded by four planes through the origin, and the hierarchy is traversed
/// once per tile, front to back, culling boxes that lie outside the pyramid or beyond the
/// farthest hit of the tile so far. At a leaf, each triangle is first seen from the origin as
/// three edge planes; their dot products with a ray of image-plane point `(x, y)` are affine in
/// `(x, y)`, which rejects triangles missing the whole tile with a few operations and tests the
/// 64 rays in one branch-free loop the compiler vectorises. Because every ray direction has unit
/// component along the optical axis, the hit parameter is the pixel's depth.
#[derive(Debug, Default)]
pub(crate) struct ViewCaster {
    stack: Vec<(u32, f32)>,
    /// The hit of every pixel of the last cast view, row-major.
    pub hits: Vec<PixelHit>,
}

/// The rays of one tile and their nearest hits so far, lane `row * TILE_SIZE + column`.
struct Tile {
    x: [f32; TILE_RAYS],
    y: [f32; TILE_RAYS],
    depth: [f32; TILE_RAYS],
    triangle: [u32; TILE_RAYS],
    /// Image-plane extent of the tile's pixel centres.
    x_range: [f32; 2],
    y_range: [f32; 2],
    /// The largest depth of any of the tile's rays: nothing beyond can change the tile.
    farthest: f32,
}

/// A tile's pyramid of rays in world space, relative to the shared origin.
struct Frustum {
    origin: Vec3,
    forward: Vec3,
    right: Vec3,
    up: Vec3,
    /// Inward normals of the four side planes, all through the origin.
    planes: [Vec3; 4],
}

impl ViewCaster {
    /// Casts the rays of every pixel of a `resolution`² view from `camera`, keeping hits with
    /// depth below `max_depth`, into [`ViewCaster::hits`].
    #[inline(always)]
    pub fn cast(
        &mut self,
        bvh: &TriangleBvh,
        camera: &ViewCamera,
        resolution: usize,
        max_depth: f32,
    ) {
        self.hits.clear();
        self.hits.resize(
            resolution * resolution,
            PixelHit {
                depth: max_depth,
                triangle: NO_TRIANGLE,
            },
        );
        for first_row in (0..resolution).step_by(TILE_SIZE) {
            for first_column in (0..resolution).step_by(TILE_SIZE) {
                let rows = TILE_SIZE.min(resolution - first_row);
                let columns = TILE_SIZE.min(resolution - first_column);
                let mut tile = Tile::new(
                    camera,
                    resolution,
                    [first_row, first_column],
                    [rows, columns],
                    max_depth,
                );
                self.trace(bvh, camera, &mut tile);
                for row in 0..rows {
                    for column in 0..columns {
                        let lane = row * TILE_SIZE + column;
                        self.hits[(first_row + row) * resolution + first_column + column] =
                            PixelHit {
                                depth: tile.depth[lane],
                                triangle: tile.triangle[lane],
                            };
                    }
                }
            }
        }
    }

    /// Traverses the hierarchy with one tile's rays.
    #[inline(always)]
    fn trace(&mut self, bvh: &TriangleBvh, camera: &ViewCamera, tile: &mut Tile) {
        let frustum = Frustum::new(camera, tile);
        self.stack.clear();
        self.stack.push((0, 0.0));
        while let Some((code, near)) = self.stack.pop() {
            if near >= tile.farthest {
                continue;
            }
            match Child::decode(code) {
                Child::Empty => {}
                Child::Node(index) => {
                    let node = &bvh.nodes[index as usize];
                    let (visible, nearest) = frustum.test_children(node, tile.farthest);
                    let mut order: [(u32, f32); NODE_WIDTH] = [(0, 0.0); NODE_WIDTH];
                    let mut count = 0;
                    for child in 0..NODE_WIDTH {
                        if visible[child] {
                            order[count] = (node.children[child], nearest[child]);
                            count += 1;
                        }
                    }
                    // Push the farthest first so that the nearest is traversed first.
                    let order = &mut order[..count];
                    order.sort_unstable_by(|a, b| b.1.total_cmp(&a.1));
                    self.stack.extend_from_slice(order);
                }
                Child::Leaf { first, count } => {
                    for triangle in first..first + count {
                        tile.intersect(&frustum, &bvh.triangles[triangle as usize], triangle);
                    }
                }
            }
        }
    }
}

impl Tile {
    #[inline(always)]
    fn new(
        camera: &ViewCamera,
        resolution: usize,
        [first_row, first_column]: [usize; 2],
        [rows, columns]: [usize; 2],
        max_depth: f32,
    ) -> Self {
        let mut tile = Tile {
            x: [0.0; TILE_RAYS],
            y: [0.0; TILE_RAYS],
            depth: [0.0; TILE_RAYS],
            triangle: [NO_TRIANGLE; TILE_RAYS],
            x_range: [
                camera.column_x(first_column, resolution),
                camera.column_x(first_column + columns - 1, resolution),
            ],
            y_range: [
                camera.row_y(first_row + rows - 1, resolution),
                camera.row_y(first_row, resolution),
            ],
            farthest: max_depth,
        };
        for row in 0..TILE_SIZE {
            for column in 0..TILE_SIZE {
                let lane = row * TILE_SIZE + column;
                // Lanes past the image's edge repeat the last pixel and never hit (depth 0).
                tile.x[lane] = camera.column_x(first_column + column.min(columns - 1), resolution);
                tile.y[lane] = camera.row_y(first_row + row.min(rows - 1), resolution);
                if row < rows && column < columns {
                    tile.depth[lane] = max_depth;
                }
            }
        }
        tile
    }

    /// Tests all rays of the tile against one triangle, keeping nearer hits.
    #[inline(always)]
    fn intersect(&mut self, frustum: &Frustum, corners: &[Vec3; 3], triangle: u32) {
        let nearest_corner = corners
            .iter()
            .map(|corner| (*corner - frustum.origin).dot(frustum.forward))
            .fold(f32::INFINITY, f32::min);
        if nearest_corner >= self.farthest {
            return;
        }
        let Some(seen) = OriginTriangle::new(corners, frustum.origin) else {
            return;
        };
        // Each edge's dot product with the ray of (x, y) is constant + x · along_x + y · along_y.
        let mut coefficients = [[0.0f32; 3]; 3];
        for (edge, coefficient) in seen.edges.iter().zip(&mut coefficients) {
            *coefficient = [
                edge.dot(frustum.forward),
                edge.dot(frustum.right),
                edge.dot(frustum.up),
            ];
            let [constant, along_x, along_y] = *coefficient;
            let largest = constant
                + (along_x * self.x_range[0]).max(along_x * self.x_range[1])
                + (along_y * self.y_range[0]).max(along_y * self.y_range[1]);
            if largest < 0.0 {
                return;
            }
        }
        let [[a0, b0, c0], [a1, b1, c1], [a2, b2, c2]] = coefficients;
        let volume = seen.volume;
        // Written over iterators with a minimum rather than three comparisons, which the
        // compiler turns into vector instructions for all lanes.
        let mut hits = 0u32;
        let lanes = self.x.iter().zip(&self.y);
        let nearest = self.depth.iter_mut().zip(&mut self.triangle);
        for ((x, y), (nearest_depth, nearest_triangle)) in lanes.zip(nearest) {
            let e0 = a0 + b0 * x + c0 * y;
            let e1 = a1 + b1 * x + c1 * y;
            let e2 = a2 + b2 * x + c2 * y;
            let depth = volume / (e0 + e1 + e2);
            let inside = e0.min(e1).min(e2) >= 0.0;
            let hit = inside & (depth > MIN_HIT_DISTANCE) & (depth < *nearest_depth);
            *nearest_depth = if hit { depth } else { *nearest_depth };
            // A bit mask rather than a conditional keeps the integer lanes in vector registers.
            let mask = u32::from(hit).wrapping_neg();
            *nearest_triangle = (*nearest_triangle & !mask) | (triangle & mask);
            hits |= u32::from(hit);
        }
        if hits != 0 {
            self.farthest = self.depth.iter().copied().fold(0.0, f32::max);
        }
    }
}

impl Frustum {
    #[inline(always)]
    fn new(camera: &ViewCamera, tile: &Tile) -> Self {
        let (forward, right, up) = (camera.forward, camera.right, camera.up);
        let [x_min, x_max] = tile.x_range;
        let [y_min, y_max] = tile.y_range;
        Frustum {
            origin: camera.origin,
            forward,
            right,
            up,
            planes: [
                right - x_min * forward,
                x_max * forward - right,
                up - y_min * forward,
                y_max * forward - up,
            ],
        }
    }

    /// Which children of a node may hold a hit of the tile (inside the pyramid, nearer than
    /// `farthest` and present), and each child's nearest depth along the optical axis.
    #[inline(always)]
    fn test_children(
        &self,
        node: &WideNode,
        farthest: f32,
    ) -> ([bool; NODE_WIDTH], [f32; NODE_WIDTH]) {
        let mut low = [[0.0f32; NODE_WIDTH]; 3];
        let mut high = [[0.0f32; NODE_WIDTH]; 3];
        for axis in 0..3 {
            for child in 0..NODE_WIDTH {
                low[axis][child] = node.min[axis][child] - self.origin[axis];
                high[axis][child] = node.max[axis][child] - self.origin[axis];
            }
        }
        let mut nearest = [0.0f32; NODE_WIDTH];
        for axis in 0..3 {
            let weight = self.forward[axis];
            for child in 0..NODE_WIDTH {
                nearest[child] += (weight * low[axis][child]).min(weight * high[axis][child]);
            }
        }
        let mut visible = [true; NODE_WIDTH];
        for child in 0..NODE_WIDTH {
            visible[child] = node.children[child] != EMPTY_CHILD && nearest[child] < farthest;
        }
        for plane in &self.planes {
            let mut reach = [0.0f32; NODE_WIDTH];
            for axis in 0..3 {
                let weight = plane[axis];
                for child in 0..NODE_WIDTH {
                    reach[child] += (weight * low[axis][child]).max(weight * high[axis][child]);
                }
            }
            for child in 0..NODE_WIDTH {
                visible[child] &= reach[child] >= 0.0;
            }
        }
        (visible, nearest)
    }
}
