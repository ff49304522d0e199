use vxn_components::{RewardWeights, StepReward};

/// What one step's reward depends on.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RewardInputs {
    /// Geodesic distance to the goal before and after the step's move, metres.
    pub previous_distance: f32,
    pub current_distance: f32,
    /// True when this step ended the episode successfully (STOP within the success distance).
    pub succeeded: bool,
    /// The step's index t in the episode, counting from 1 for the first action.
    pub step: u32,
    /// True when the move entered an exploration voxel not visited before in this episode.
    pub entered_new_voxel: bool,
    /// Voxels visited so far in this episode, the one just entered included (ν).
    pub visited_voxels: usize,
}

/// r = r_success + r_progress + r_slack + r_explore with r_success = w_s on success,
/// r_progress = −w_p · Δd, r_slack = −w_slack, and r_explore = w_e · η on entering a new voxel,
/// η = decay^t / ν.
pub fn step_reward(weights: &RewardWeights, inputs: &RewardInputs) -> StepReward {
    let success = if inputs.succeeded {
        weights.success
    } else {
        0.0
    };
    let progress = weights.progress * (inputs.previous_distance - inputs.current_distance);
    let slack = -weights.slack;
    let explore = if inputs.entered_new_voxel {
        let novelty =
            weights.explore_decay.powi(inputs.step as i32) / inputs.visited_voxels.max(1) as f32;
        weights.explore * novelty
    } else {
        0.0
    };
    StepReward {
        total: success + progress + slack + explore,
        success,
        progress,
        slack,
        explore,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A scripted path: three steps straight toward the goal, the second entering a new voxel,
    /// then a successful STOP.
    #[test]
    fn terms_follow_a_scripted_path() {
        let weights = RewardWeights::default();
        let distances = [3.0f32, 2.75, 2.5, 2.25];
        let mut total = 0.0;
        let mut visited = 1;
        for step in 1..=3u32 {
            let entered_new_voxel = step == 2;
            visited += usize::from(entered_new_voxel);
            let reward = step_reward(
                &weights,
                &RewardInputs {
                    previous_distance: distances[step as usize - 1],
                    current_distance: distances[step as usize],
                    succeeded: false,
                    step,
                    entered_new_voxel,
                    visited_voxels: visited,
                },
            );
            assert!((reward.progress - 0.25).abs() < 1e-6);
            assert_eq!(reward.slack, -1e-3);
            let expected_explore = if entered_new_voxel {
                0.25 * 0.995f32.powi(2) / 2.0
            } else {
                0.0
            };
            assert!((reward.explore - expected_explore).abs() < 1e-7);
            total += reward.total;
        }
        let stop = step_reward(
            &weights,
            &RewardInputs {
                previous_distance: 2.25,
                current_distance: 2.25,
                succeeded: false,
                step: 4,
                entered_new_voxel: false,
                visited_voxels: visited,
            },
        );
        assert_eq!(stop.progress, 0.0);
        total += stop.total;
        let expected = 0.75 - 4.0 * 1e-3 + 0.25 * 0.995f32.powi(2) / 2.0;
        assert!((total - expected).abs() < 1e-6, "{total} vs {expected}");
    }

    #[test]
    fn success_pays_its_weight_and_moving_away_costs() {
        let weights = RewardWeights {
            success: 10.0,
            ..RewardWeights::default()
        };
        let inputs = RewardInputs {
            previous_distance: 1.0,
            current_distance: 1.25,
            succeeded: true,
            step: 9,
            entered_new_voxel: false,
            visited_voxels: 3,
        };
        let reward = step_reward(&weights, &inputs);
        assert_eq!(reward.success, 10.0);
        assert!((reward.progress + 0.25).abs() < 1e-6);
        assert!((reward.total - (10.0 - 0.25 - 1e-3)).abs() < 1e-5);
    }
}
