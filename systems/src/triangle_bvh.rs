//! A four-wide bounding-volume hierarchy of triangles for ray casts: the renderer's rays and
//! frustums and the acoustics' rays share it.

use std::ops::Range;

use glam::{Vec3, Vec4};
use smallvec::SmallVec;
use vxn_components::TriangleMesh;

/// Children per node of the flattened hierarchy.
pub(crate) const NODE_WIDTH: usize = 4;
/// The code of a node slot that holds no child.
pub(crate) const EMPTY_CHILD: u32 = u32::MAX;
/// Child codes with this bit set are leaves: `first << LEAF_COUNT_BITS | count`.
const LEAF_FLAG: u32 = 1 << 31;
/// Bits of a leaf code that hold its triangle count.
const LEAF_COUNT_BITS: u32 = 4;
/// Candidate split planes per axis of the binned surface-area heuristic.
const BIN_COUNT: usize = 16;
/// Most triangles in one leaf (a leaf code has room for 15).
const MAX_LEAF_TRIANGLES: usize = 4;
/// Cost of visiting a node relative to testing one triangle, for the surface-area heuristic.
const NODE_COST: f32 = 1.0;
/// Surfaces nearer than this to a ray's origin, in units of the ray's direction, are not hit,
/// so that a ray does not hit the surface it starts on.
pub(crate) const MIN_HIT_DISTANCE: f32 = 1e-3;

/// An axis-aligned box.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Aabb {
    min: Vec3,
    max: Vec3,
}

impl Aabb {
    /// The empty box: growing it by anything gives that thing's box.
    const EMPTY: Aabb = Aabb {
        min: Vec3::splat(f32::INFINITY),
        max: Vec3::splat(f32::NEG_INFINITY),
    };

    fn of_triangle(corners: &[Vec3; 3]) -> Aabb {
        Aabb {
            min: corners[0].min(corners[1]).min(corners[2]),
            max: corners[0].max(corners[1]).max(corners[2]),
        }
    }

    fn union(self, other: Aabb) -> Aabb {
        Aabb {
            min: self.min.min(other.min),
            max: self.max.max(other.max),
        }
    }

    fn grown_to(self, point: Vec3) -> Aabb {
        Aabb {
            min: self.min.min(point),
            max: self.max.max(point),
        }
    }

    /// Half the surface area (the heuristic only compares areas), zero for the empty box.
    fn half_area(self) -> f32 {
        let size = (self.max - self.min).max(Vec3::ZERO);
        size.x * size.y + size.y * size.z + size.z * size.x
    }
}

/// What a child slot of a [`WideNode`] holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Child {
    Empty,
    /// An inner node: its index in [`TriangleBvh::nodes`].
    Node(u32),
    /// A leaf: `count` triangles from `first` in [`TriangleBvh::triangles`].
    Leaf {
        first: u32,
        count: u32,
    },
}

impl Child {
    pub fn decode(code: u32) -> Child {
        if code == EMPTY_CHILD {
            Child::Empty
        } else if code & LEAF_FLAG != 0 {
            Child::Leaf {
                first: (code & !LEAF_FLAG) >> LEAF_COUNT_BITS,
                count: code & ((1 << LEAF_COUNT_BITS) - 1),
            }
        } else {
            Child::Node(code)
        }
    }

    fn encode(self) -> u32 {
        match self {
            Child::Empty => EMPTY_CHILD,
            Child::Node(index) => index,
            Child::Leaf { first, count } => LEAF_FLAG | (first << LEAF_COUNT_BITS) | count,
        }
    }
}

/// A node of the flattened hierarchy: the boxes of up to four children, stored axis by axis
/// (`min[axis][child]`) so that one ray or frustum is tested against all four at once, and
/// their codes. A node fills two cache lines.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C, align(64))]
pub(crate) struct WideNode {
    pub min: [[f32; NODE_WIDTH]; 3],
    pub max: [[f32; NODE_WIDTH]; 3],
    /// Child codes, decoded by [`Child::decode`]; empty slots have zero-size boxes at the origin.
    pub children: [u32; NODE_WIDTH],
}

/// A bounding-volume hierarchy over a mesh's triangles: built as a binary tree by the binned
/// surface-area heuristic, then collapsed into four-wide nodes in one array, root first. The
/// triangles are copied in leaf order, so every leaf is one contiguous run.
#[derive(Clone, Debug)]
pub(crate) struct TriangleBvh {
    pub nodes: Vec<WideNode>,
    /// Corners of every triangle, in leaf order.
    pub triangles: Vec<[Vec3; 3]>,
    /// The mesh index of every triangle, in leaf order.
    pub mesh_indices: Vec<u32>,
}

/// A node of the binary tree the hierarchy is built as.
#[derive(Clone, Copy, Debug)]
struct BinaryNode {
    bounds: Aabb,
    /// The two children for an inner node, `None` for a leaf.
    children: Option<[usize; 2]>,
    /// The leaf's run of triangles in build order (unused for inner nodes).
    first: usize,
    count: usize,
}

/// The best way found to split a run of triangles.
#[derive(Clone, Copy, Debug)]
struct Split {
    /// Σ half-area × triangle count over both sides.
    cost: f32,
    axis: usize,
    /// Triangles in bins `..=last_left_bin` go to the left child.
    last_left_bin: usize,
}

impl TriangleBvh {
    /// Builds the hierarchy of a mesh's triangles.
    pub fn build(mesh: &TriangleMesh) -> TriangleBvh {
        Self::from_triangles(
            (0..mesh.triangles.len())
                .map(|index| mesh.triangle(index))
                .collect(),
        )
    }

    /// Builds the hierarchy of triangles given by their corners; [`Self::mesh_indices`] are
    /// then indices into `corners`.
    pub fn from_triangles(corners: Vec<[Vec3; 3]>) -> TriangleBvh {
        let bounds: Vec<Aabb> = corners.iter().map(Aabb::of_triangle).collect();
        let centroids: Vec<Vec3> = bounds
            .iter()
            .map(|bounds| 0.5 * (bounds.min + bounds.max))
            .collect();
        let mut order: Vec<u32> = (0..corners.len() as u32).collect();
        let binary = build_binary(&bounds, &centroids, &mut order);
        let nodes = collapse(&binary);
        TriangleBvh {
            nodes,
            triangles: order.iter().map(|&index| corners[index as usize]).collect(),
            mesh_indices: order,
        }
    }

    /// Bytes of memory the hierarchy holds.
    pub fn memory_bytes(&self) -> usize {
        self.nodes.len() * size_of::<WideNode>()
            + self.triangles.len() * size_of::<[Vec3; 3]>()
            + self.mesh_indices.len() * size_of::<u32>()
    }

    /// The nearest hit of the ray `origin + t · direction` with `MIN_HIT_DISTANCE < t <
    /// max_t`: its leaf-order triangle and `t`.
    pub fn cast_ray(&self, origin: Vec3, direction: Vec3, max_t: f32) -> Option<(u32, f32)> {
        self.traverse(origin, direction, MIN_HIT_DISTANCE..max_t, false, |_| false)
    }

    /// The nearest hit with `t` in `range` (exclusive at both ends) of a triangle `skip` does
    /// not pass over (by leaf-order index): its leaf-order triangle and `t`.
    pub fn first_hit(
        &self,
        origin: Vec3,
        direction: Vec3,
        range: Range<f32>,
        skip: impl Fn(u32) -> bool,
    ) -> Option<(u32, f32)> {
        self.traverse(origin, direction, range, false, skip)
    }

    /// Whether the ray hits any triangle with `t` in `range` (exclusive at both ends); cheaper
    /// than [`Self::first_hit`], since it stops at the first hit found.
    pub fn hits_any(&self, origin: Vec3, direction: Vec3, range: Range<f32>) -> bool {
        self.traverse(origin, direction, range, true, |_| false)
            .is_some()
    }

    /// Visits the nodes a ray enters nearest first (each node's children are tested four at
    /// once and pushed farthest first), skipping those it enters beyond the nearest hit found so
    /// far; with `any_hit`, stops at the first hit.
    fn traverse(
        &self,
        origin: Vec3,
        direction: Vec3,
        range: Range<f32>,
        any_hit: bool,
        skip: impl Fn(u32) -> bool,
    ) -> Option<(u32, f32)> {
        let inverse = direction.recip();
        let origin_axes = origin.to_array().map(Vec4::splat);
        let inverse_axes = inverse.to_array().map(Vec4::splat);
        let mut nearest: Option<(u32, f32)> = None;
        let mut best_t = range.end;
        let mut stack: SmallVec<[(u32, f32); 64]> = SmallVec::new();
        stack.push((0, 0.0));
        while let Some((code, entry)) = stack.pop() {
            if entry >= best_t {
                continue;
            }
            match Child::decode(code) {
                Child::Empty => {}
                Child::Node(index) => {
                    let node = &self.nodes[index as usize];
                    let mut near = Vec4::ZERO;
                    let mut far = Vec4::splat(best_t);
                    for axis in 0..3 {
                        let low = (Vec4::from_array(node.min[axis]) - origin_axes[axis])
                            * inverse_axes[axis];
                        let high = (Vec4::from_array(node.max[axis]) - origin_axes[axis])
                            * inverse_axes[axis];
                        near = near.max(low.min(high));
                        far = far.min(low.max(high));
                    }
                    let entered = near.cmple(far).bitmask();
                    // Pushed farthest first (by insertion), so that the nearest child is visited
                    // next.
                    let first_pushed = stack.len();
                    for child in 0..NODE_WIDTH {
                        if entered & (1 << child) != 0 && node.children[child] != EMPTY_CHILD {
                            stack.push((node.children[child], near[child]));
                            let mut slot = stack.len() - 1;
                            while slot > first_pushed && stack[slot - 1].1 < stack[slot].1 {
                                stack.swap(slot - 1, slot);
                                slot -= 1;
                            }
                        }
                    }
                }
                Child::Leaf { first, count } => {
                    for triangle in first..first + count {
                        if skip(triangle) {
                            continue;
                        }
                        let Some(cone) =
                            OriginTriangle::new(&self.triangles[triangle as usize], origin)
                        else {
                            continue;
                        };
                        if let Some(t) = cone.hit(direction)
                            && t > range.start
                            && t < best_t
                        {
                            best_t = t;
                            nearest = Some((triangle, t));
                            if any_hit {
                                return nearest;
                            }
                        }
                    }
                }
            }
        }
        nearest
    }
}

/// A triangle as seen from a point: the normals of the three planes through the point and one
/// edge each, oriented so that a ray from the point passes through the triangle exactly when its
/// direction has a non-negative dot product with all three, and the triple product that turns
/// those dot products into the hit distance. Adjacent triangles compute their shared edge's plane
/// with exactly negated values, so rays through a shared edge hit at least one of them.
#[derive(Clone, Copy, Debug)]
pub(crate) struct OriginTriangle {
    pub edges: [Vec3; 3],
    /// `a · (b × c)` for the corners relative to the point, made non-negative.
    pub volume: f32,
}

impl OriginTriangle {
    /// The triangle `corners` seen from `origin`; `None` when the origin lies in its plane.
    #[inline]
    pub fn new(corners: &[Vec3; 3], origin: Vec3) -> Option<Self> {
        let (a, b, c) = (
            corners[0] - origin,
            corners[1] - origin,
            corners[2] - origin,
        );
        let edges = [b.cross(c), c.cross(a), a.cross(b)];
        let volume = a.dot(edges[0]);
        // A negative volume puts the origin on the side the counter-clockwise normal points to.
        let sign = if volume < 0.0 { -1.0 } else { 1.0 };
        let seen = Self {
            edges: [sign * edges[0], sign * edges[1], sign * edges[2]],
            volume: sign * volume,
        };
        (seen.volume > 0.0).then_some(seen)
    }

    /// The ray parameter `t` at which `origin + t · direction` crosses the triangle, if it does.
    pub fn hit(&self, direction: Vec3) -> Option<f32> {
        let [e0, e1, e2] = self.edges.map(|edge| edge.dot(direction));
        (e0 >= 0.0 && e1 >= 0.0 && e2 >= 0.0).then(|| self.volume / (e0 + e1 + e2))
    }
}

/// Builds the binary tree over all triangles, reordering `order` so that every leaf is a run.
/// Works from an explicit stack, so that no mesh can overflow the thread's stack.
fn build_binary(bounds: &[Aabb], centroids: &[Vec3], order: &mut [u32]) -> Vec<BinaryNode> {
    let mut nodes = vec![BinaryNode {
        bounds: Aabb::EMPTY,
        children: None,
        first: 0,
        count: order.len(),
    }];
    let mut pending = vec![0usize];
    while let Some(index) = pending.pop() {
        let BinaryNode { first, count, .. } = nodes[index];
        let run = &mut order[first..first + count];
        let node_bounds = run.iter().fold(Aabb::EMPTY, |sum, &triangle| {
            sum.union(bounds[triangle as usize])
        });
        nodes[index].bounds = node_bounds;
        let left_count = match split_run(run, bounds, centroids, node_bounds) {
            Some(left_count) => left_count,
            None => continue,
        };
        let left = nodes.len();
        for (child_first, child_count) in [
            (first, left_count),
            (first + left_count, count - left_count),
        ] {
            nodes.push(BinaryNode {
                bounds: Aabb::EMPTY,
                children: None,
                first: child_first,
                count: child_count,
            });
        }
        nodes[index].children = Some([left, left + 1]);
        pending.extend([left + 1, left]);
    }
    nodes
}

/// Decides whether a run of triangles becomes a leaf (`None`) or is split; when split,
/// partitions the run in place and returns how many triangles go left.
fn split_run(
    run: &mut [u32],
    bounds: &[Aabb],
    centroids: &[Vec3],
    node_bounds: Aabb,
) -> Option<usize> {
    let count = run.len();
    if count <= 1 {
        return None;
    }
    let centroid_bounds = run.iter().fold(Aabb::EMPTY, |sum, &triangle| {
        sum.grown_to(centroids[triangle as usize])
    });
    let Some(split) = best_split(run, bounds, centroids, centroid_bounds) else {
        // Every centroid is the same point: only the triangle count can be split.
        return (count > MAX_LEAF_TRIANGLES).then_some(count / 2);
    };
    let leaf_cost = count as f32 * node_bounds.half_area();
    let split_cost = NODE_COST * node_bounds.half_area() + split.cost;
    if count <= MAX_LEAF_TRIANGLES && leaf_cost <= split_cost {
        return None;
    }
    let bin_of = bin_function(centroid_bounds, split.axis);
    let mut left_count = 0;
    for position in 0..count {
        if bin_of(centroids[run[position] as usize]) <= split.last_left_bin {
            run.swap(position, left_count);
            left_count += 1;
        }
    }
    Some(left_count)
}

/// The bin (0..BIN_COUNT) of a centroid along `axis`.
fn bin_function(centroid_bounds: Aabb, axis: usize) -> impl Fn(Vec3) -> usize {
    let low = centroid_bounds.min[axis];
    let scale = BIN_COUNT as f32 / (centroid_bounds.max[axis] - low);
    move |centroid: Vec3| (((centroid[axis] - low) * scale) as usize).min(BIN_COUNT - 1)
}

/// The cheapest split plane of the binned surface-area heuristic over the three axes, `None`
/// when all centroids coincide.
fn best_split(
    run: &[u32],
    bounds: &[Aabb],
    centroids: &[Vec3],
    centroid_bounds: Aabb,
) -> Option<Split> {
    let mut best: Option<Split> = None;
    for axis in 0..3 {
        if centroid_bounds.max[axis] - centroid_bounds.min[axis] <= 0.0 {
            continue;
        }
        let bin_of = bin_function(centroid_bounds, axis);
        let mut bin_bounds = [Aabb::EMPTY; BIN_COUNT];
        let mut bin_counts = [0usize; BIN_COUNT];
        for &triangle in run {
            let bin = bin_of(centroids[triangle as usize]);
            bin_bounds[bin] = bin_bounds[bin].union(bounds[triangle as usize]);
            bin_counts[bin] += 1;
        }
        // right_cost[i]: the cost of bins i+1.. as the right child.
        let mut right_cost = [0.0f32; BIN_COUNT];
        let (mut right_bounds, mut right_count) = (Aabb::EMPTY, 0);
        for bin in (1..BIN_COUNT).rev() {
            right_bounds = right_bounds.union(bin_bounds[bin]);
            right_count += bin_counts[bin];
            right_cost[bin - 1] = right_bounds.half_area() * right_count as f32;
        }
        let (mut left_bounds, mut left_count) = (Aabb::EMPTY, 0);
        for bin in 0..BIN_COUNT - 1 {
            left_bounds = left_bounds.union(bin_bounds[bin]);
            left_count += bin_counts[bin];
            if left_count == 0 || left_count == run.len() {
                continue;
            }
            let cost = left_bounds.half_area() * left_count as f32 + right_cost[bin];
            if best.is_none_or(|best| cost < best.cost) {
                best = Some(Split {
                    cost,
                    axis,
                    last_left_bin: bin,
                });
            }
        }
    }
    best
}

/// Flattens the binary tree into four-wide nodes: each wide node takes a binary node's children
/// and keeps opening its largest inner child until it has four.
fn collapse(binary: &[BinaryNode]) -> Vec<WideNode> {
    let empty_node = WideNode {
        min: [[0.0; NODE_WIDTH]; 3],
        max: [[0.0; NODE_WIDTH]; 3],
        children: [EMPTY_CHILD; NODE_WIDTH],
    };
    let mut nodes = vec![empty_node];
    if binary[0].count == 0 {
        return nodes;
    }
    let mut pending = vec![(0usize, 0usize)];
    while let Some((binary_index, wide_index)) = pending.pop() {
        let mut members: Vec<usize> = match binary[binary_index].children {
            Some(children) => children.to_vec(),
            None => vec![binary_index],
        };
        while members.len() < NODE_WIDTH {
            let largest = members
                .iter()
                .enumerate()
                .filter(|(_, member)| binary[**member].children.is_some())
                .max_by(|(_, a), (_, b)| {
                    binary[**a]
                        .bounds
                        .half_area()
                        .total_cmp(&binary[**b].bounds.half_area())
                })
                .map(|(position, _)| position);
            let Some(position) = largest else { break };
            let opened = members.remove(position);
            let children = binary[opened]
                .children
                .expect("only inner nodes are opened");
            members.extend(children);
        }
        let mut node = empty_node;
        for (slot, &member) in members.iter().enumerate() {
            let member_node = &binary[member];
            for axis in 0..3 {
                node.min[axis][slot] = member_node.bounds.min[axis];
                node.max[axis][slot] = member_node.bounds.max[axis];
            }
            let child = match member_node.children {
                Some(_) => {
                    let index = nodes.len();
                    nodes.push(empty_node);
                    pending.push((member, index));
                    Child::Node(index as u32)
                }
                None => Child::Leaf {
                    first: member_node.first as u32,
                    count: member_node.count as u32,
                },
            };
            node.children[slot] = child.encode();
        }
        nodes[wide_index] = node;
    }
    nodes
}
