use glam::Vec3;

use super::camera::ViewCamera;
use crate::triangle_bvh::{
    Child, EMPTY_CHILD, MIN_HIT_DISTANCE, NODE_WIDTH, OriginTriangle, TriangleBvh, WideNode,
};

/// The largest view traced in tiles of 4 × 4 pixels; larger views use tiles of 8 × 8. A tile's
/// frustum spans the angle its pixels span, so at 32² an 8 × 8 tile is as wide as a 16 × 16 one
/// at 64² and reaches many triangles that few of its rays hit. Measured with `vxn-engine bench`
/// (rays/s): at 32², 4 × 4 tiles trace about 1.4 times as fast as 8 × 8 tiles; at 64², 8 × 8
/// tiles are faster, 16 × 16 tiles slower.
const LARGEST_VIEW_OF_SMALL_TILES: usize = 32;
/// Pixels per side of the blocks a tile's rays are tested in: a triangle is tested against the
/// rays of the blocks that may see it.
const BLOCK_SIDE: usize = 4;
/// Rays per block; a block's lanes are consecutive.
const BLOCK_RAYS: usize = BLOCK_SIDE * BLOCK_SIDE;
/// Blocks in the largest tile.
const MAX_BLOCKS: usize = 4;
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
/// The rays of a sub-view share their origin, so they are traced in square tiles of 4 × 4 or
/// 8 × 8 pixels (see [`LARGEST_VIEW_OF_SMALL_TILES`]): a tile's rays fill a pyramid bounded by
/// four planes through the origin, and the hierarchy is traversed once per tile, front to back,
/// culling boxes that lie outside the pyramid or beyond the farthest hit of the tile so far. At a
/// leaf, each triangle is first seen from the origin as three edge planes; their dot products
/// with a ray of image-plane point `(x, y)` are affine in `(x, y)`, which rejects triangles
/// missing the whole tile, then each of its 4 × 4 blocks, with a few operations and tests the
/// rays of the blocks left in branch-free loops the compiler vectorises. Because every ray
/// direction has unit component along the optical axis, the hit parameter is the pixel's depth.
#[derive(Debug, Default)]
pub(crate) struct ViewCaster {
    stack: Vec<(u32, f32)>,
    /// The hit of every pixel of the last cast view, row-major.
    pub hits: Vec<PixelHit>,
}

/// The rays of one tile of `SIDE` × `SIDE` pixels (`RAYS` = `SIDE`² lanes) and their nearest
/// hits so far, block by block (see [`Tile::lane`]).
struct Tile<const SIDE: usize, const RAYS: usize> {
    x: [f32; RAYS],
    y: [f32; RAYS],
    depth: [f32; RAYS],
    triangle: [u32; RAYS],
    /// Image-plane extent of the tile's pixel centres.
    x_range: [f32; 2],
    y_range: [f32; 2],
    /// Image-plane extent of each block's lanes.
    block_x_ranges: [[f32; 2]; MAX_BLOCKS],
    block_y_ranges: [[f32; 2]; MAX_BLOCKS],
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
        if resolution <= LARGEST_VIEW_OF_SMALL_TILES {
            self.cast_in_tiles::<4, 16>(bvh, camera, resolution, max_depth);
        } else {
            self.cast_in_tiles::<8, 64>(bvh, camera, resolution, max_depth);
        }
    }

    /// [`ViewCaster::cast`] in tiles of `SIDE` × `SIDE` pixels (`RAYS` = `SIDE`²).
    #[inline(always)]
    fn cast_in_tiles<const SIDE: usize, const RAYS: usize>(
        &mut self,
        bvh: &TriangleBvh,
        camera: &ViewCamera,
        resolution: usize,
        max_depth: f32,
    ) {
        const {
            assert!(RAYS == SIDE * SIDE && SIDE.is_multiple_of(BLOCK_SIDE));
            assert!((SIDE / BLOCK_SIDE) * (SIDE / BLOCK_SIDE) <= MAX_BLOCKS);
        };
        self.hits.clear();
        self.hits.resize(
            resolution * resolution,
            PixelHit {
                depth: max_depth,
                triangle: NO_TRIANGLE,
            },
        );
        for first_row in (0..resolution).step_by(SIDE) {
            for first_column in (0..resolution).step_by(SIDE) {
                let rows = SIDE.min(resolution - first_row);
                let columns = SIDE.min(resolution - first_column);
                let mut tile = Tile::<SIDE, RAYS>::new(
                    camera,
                    resolution,
                    [first_row, first_column],
                    [rows, columns],
                    max_depth,
                );
                self.trace(bvh, camera, &mut tile);
                for row in 0..rows {
                    for column in 0..columns {
                        let lane = Tile::<SIDE, RAYS>::lane(row, column);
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
    fn trace<const SIDE: usize, const RAYS: usize>(
        &mut self,
        bvh: &TriangleBvh,
        camera: &ViewCamera,
        tile: &mut Tile<SIDE, RAYS>,
    ) {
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

impl<const SIDE: usize, const RAYS: usize> Tile<SIDE, RAYS> {
    /// Blocks per side of the tile.
    const BLOCKS_PER_SIDE: usize = SIDE / BLOCK_SIDE;
    const BLOCKS: usize = Self::BLOCKS_PER_SIDE * Self::BLOCKS_PER_SIDE;

    /// The lane of the tile's pixel at (`row`, `column`): block by block, row-major within a
    /// block, so that each block's rays are one slice.
    #[inline(always)]
    fn lane(row: usize, column: usize) -> usize {
        let block = (row / BLOCK_SIDE) * Self::BLOCKS_PER_SIDE + column / BLOCK_SIDE;
        block * BLOCK_RAYS + (row % BLOCK_SIDE) * BLOCK_SIDE + column % BLOCK_SIDE
    }

    #[inline(always)]
    fn new(
        camera: &ViewCamera,
        resolution: usize,
        [first_row, first_column]: [usize; 2],
        [rows, columns]: [usize; 2],
        max_depth: f32,
    ) -> Self {
        let mut tile = Tile {
            x: [0.0; RAYS],
            y: [0.0; RAYS],
            depth: [0.0; RAYS],
            triangle: [NO_TRIANGLE; RAYS],
            x_range: [
                camera.column_x(first_column, resolution),
                camera.column_x(first_column + columns - 1, resolution),
            ],
            y_range: [
                camera.row_y(first_row + rows - 1, resolution),
                camera.row_y(first_row, resolution),
            ],
            block_x_ranges: [[f32::INFINITY, f32::NEG_INFINITY]; MAX_BLOCKS],
            block_y_ranges: [[f32::INFINITY, f32::NEG_INFINITY]; MAX_BLOCKS],
            farthest: max_depth,
        };
        for row in 0..SIDE {
            for column in 0..SIDE {
                let lane = Self::lane(row, column);
                // Lanes past the image's edge repeat the last pixel and never hit (depth 0).
                let x = camera.column_x(first_column + column.min(columns - 1), resolution);
                let y = camera.row_y(first_row + row.min(rows - 1), resolution);
                tile.x[lane] = x;
                tile.y[lane] = y;
                if row < rows && column < columns {
                    tile.depth[lane] = max_depth;
                }
                let block = lane / BLOCK_RAYS;
                let [x_min, x_max] = &mut tile.block_x_ranges[block];
                (*x_min, *x_max) = (x_min.min(x), x_max.max(x));
                let [y_min, y_max] = &mut tile.block_y_ranges[block];
                (*y_min, *y_max) = (y_min.min(y), y_max.max(y));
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
        let coefficients = seen.edges.map(|edge| {
            [
                edge.dot(frustum.forward),
                edge.dot(frustum.right),
                edge.dot(frustum.up),
            ]
        });
        // Whether any ray of a rectangle of image-plane points can be inside all three edges.
        // The bound is the value at one corner, summed in the order the ray loop sums, so a
        // rejected rectangle holds no ray the loop would find inside.
        let may_see = |x_range: [f32; 2], y_range: [f32; 2]| {
            coefficients.iter().all(|&[constant, along_x, along_y]| {
                constant
                    + (along_x * x_range[0]).max(along_x * x_range[1])
                    + (along_y * y_range[0]).max(along_y * y_range[1])
                    >= 0.0
            })
        };
        if !may_see(self.x_range, self.y_range) {
            return;
        }
        let [[a0, b0, c0], [a1, b1, c1], [a2, b2, c2]] = coefficients;
        let volume = seen.volume;
        let mut hits = 0u32;
        for block in 0..Self::BLOCKS {
            // A tile of one block was tested whole just above.
            if Self::BLOCKS > 1 && !may_see(self.block_x_ranges[block], self.block_y_ranges[block])
            {
                continue;
            }
            let block_lanes = block * BLOCK_RAYS..(block + 1) * BLOCK_RAYS;
            // Written over iterators with a minimum rather than three comparisons, which the
            // compiler turns into vector instructions for all lanes.
            let lanes = self.x[block_lanes.clone()]
                .iter()
                .zip(&self.y[block_lanes.clone()]);
            let nearest = self.depth[block_lanes.clone()]
                .iter_mut()
                .zip(&mut self.triangle[block_lanes]);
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
        }
        if hits != 0 {
            self.farthest = self.depth.iter().copied().fold(0.0, f32::max);
        }
    }
}

impl Frustum {
    #[inline(always)]
    fn new<const SIDE: usize, const RAYS: usize>(
        camera: &ViewCamera,
        tile: &Tile<SIDE, RAYS>,
    ) -> Self {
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
