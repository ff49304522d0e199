use glam::Vec3;

/// VLN-CE's distance threshold for nDTW (its `success_distance` for the measure), metres.
pub const NDTW_THRESHOLD_METRES: f32 = 3.0;

/// Dynamic time warping distance between two point sequences with Euclidean point distance
/// (Sakoe & Chiba): the least total distance of a monotone alignment of both sequences.
pub fn dtw_distance(query: &[Vec3], reference: &[Vec3]) -> f32 {
    if query.is_empty() || reference.is_empty() {
        return if query.len() == reference.len() {
            0.0
        } else {
            f32::MAX
        };
    }
    // Two rolling rows of the cost table, indexed by reference position.
    let mut previous = vec![f32::INFINITY; reference.len()];
    let mut current = vec![f32::INFINITY; reference.len()];
    for (i, q) in query.iter().enumerate() {
        for (j, r) in reference.iter().enumerate() {
            let best_before = match (i, j) {
                (0, 0) => 0.0,
                (0, _) => current[j - 1],
                (_, 0) => previous[0],
                _ => previous[j].min(previous[j - 1]).min(current[j - 1]),
            };
            current[j] = best_before + q.distance(*r);
        }
        std::mem::swap(&mut previous, &mut current);
    }
    previous[reference.len() - 1]
}

/// nDTW = exp(−DTW(Q, R) / (|R| · threshold)), in (0, 1]; 1 when the paths coincide.
pub fn normalized_dtw(query: &[Vec3], reference: &[Vec3], threshold: f32) -> f32 {
    if reference.is_empty() {
        return 0.0;
    }
    (-dtw_distance(query, reference) / (reference.len() as f32 * threshold)).exp()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn line(points: &[(f32, f32)]) -> Vec<Vec3> {
        points.iter().map(|&(x, z)| Vec3::new(x, 0.0, z)).collect()
    }

    #[test]
    fn identical_paths_have_zero_distance_and_unit_ndtw() {
        let path = line(&[(0.0, 0.0), (1.0, 0.0), (2.0, 1.0)]);
        assert_eq!(dtw_distance(&path, &path), 0.0);
        assert_eq!(normalized_dtw(&path, &path, 3.0), 1.0);
    }

    #[test]
    fn a_parallel_offset_path_costs_its_offset_per_point() {
        let reference = line(&[(0.0, 0.0), (1.0, 0.0), (2.0, 0.0)]);
        let query = line(&[(0.0, 0.5), (1.0, 0.5), (2.0, 0.5)]);
        assert!((dtw_distance(&query, &reference) - 1.5).abs() < 1e-6);
        let expected = (-1.5f32 / (3.0 * 3.0)).exp();
        assert!((normalized_dtw(&query, &reference, 3.0) - expected).abs() < 1e-6);
    }

    #[test]
    fn repeated_points_align_for_free() {
        // Standing still at the start then walking the path costs nothing extra.
        let reference = line(&[(0.0, 0.0), (1.0, 0.0)]);
        let query = line(&[(0.0, 0.0), (0.0, 0.0), (0.0, 0.0), (1.0, 0.0)]);
        assert_eq!(dtw_distance(&query, &reference), 0.0);
    }
}
