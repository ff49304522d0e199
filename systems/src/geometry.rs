//! Plain geometry helpers shared by several domains, below all of them: exploration voxels and
//! polylines resampled at a fixed spacing.

use glam::Vec3;

/// The exploration voxel containing `position`.
pub fn voxel_of(position: Vec3, voxel_size: f32) -> [i32; 3] {
    (position / voxel_size).floor().as_ivec3().to_array()
}

/// Points along a polyline every `spacing` metres, both ends included, so that a reference path
/// given by its corners is compared point by point with a trajectory sampled once per step.
pub fn resample_path(corners: &[Vec3], spacing: f32) -> Vec<Vec3> {
    let Some(&first) = corners.first() else {
        return Vec::new();
    };
    let mut points = vec![first];
    let mut carried = 0.0;
    for pair in corners.windows(2) {
        let (start, end) = (pair[0], pair[1]);
        let length = start.distance(end);
        let mut along = spacing - carried;
        while along < length {
            points.push(start.lerp(end, along / length));
            along += spacing;
        }
        carried = length - (along - spacing);
    }
    let last = *corners.last().expect("not empty");
    if points
        .last()
        .is_none_or(|point| point.distance(last) > 1e-4)
    {
        points.push(last);
    }
    points
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn voxels_are_floor_divisions() {
        assert_eq!(voxel_of(Vec3::new(2.4, 0.0, -0.1), 2.5), [0, 0, -1]);
        assert_eq!(voxel_of(Vec3::new(5.0, 1.25, 7.6), 2.5), [2, 0, 3]);
    }

    #[test]
    fn resampling_keeps_the_ends_and_the_spacing() {
        let corners: Vec<Vec3> = [(0.0, 0.0), (1.0, 0.0), (1.0, 0.6)]
            .iter()
            .map(|&(x, z)| Vec3::new(x, 0.0, z))
            .collect();
        let points = resample_path(&corners, 0.25);
        assert_eq!(points.first(), corners.first());
        assert_eq!(points.last(), corners.last());
        for pair in points.windows(2) {
            assert!(pair[0].distance(pair[1]) <= 0.25 + 1e-5);
        }
        // 1.6 m of path at 0.25 m spacing: points at 0, 0.25, …, 1.5 and the end.
        assert_eq!(points.len(), 8);
    }
}
