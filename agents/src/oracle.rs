use vxn_components::{Action, OracleHint, SUB_VIEW_COUNT};

use crate::{AgentError, AgentResult, Policy, PolicyBatch};

/// A shortest-path follower: takes the move that lowers the geodesic distance to the goal most and
/// calls STOP at the goal, i.e. once the goal is within `stop_distance` or no move (nor any two
/// moves) gets meaningfully closer.
pub struct OraclePolicy {
    /// STOP once the geodesic distance to the goal is at most this, metres.
    pub stop_distance: f32,
    /// A move must get at least this much closer to count as progress, metres.
    pub minimum_progress: f32,
}

impl Default for OraclePolicy {
    fn default() -> Self {
        Self {
            stop_distance: 0.1,
            minimum_progress: 0.01,
        }
    }
}

impl Policy for OraclePolicy {
    fn name(&self) -> &'static str {
        "oracle"
    }

    fn needs_oracle_hints(&self) -> bool {
        true
    }

    fn act(&mut self, batch: &PolicyBatch, actions: &mut [Action]) -> AgentResult<()> {
        let hints = batch.oracle_hints.ok_or_else(|| {
            AgentError::Input("the oracle policy acts on oracle hints, and none were given".into())
        })?;
        for (hint, action) in hints.iter().zip(actions) {
            *action = self.choose(hint);
        }
        Ok(())
    }
}

impl OraclePolicy {
    /// STOP at the goal; otherwise the move that gets closest or, where no single move gets closer
    /// (a corner the 12 headings cannot slide out of), the first move of the best two-move
    /// sequence; STOP when neither helps.
    pub fn choose(&self, hint: &OracleHint) -> Action {
        if hint.distance_now <= self.stop_distance {
            return Action::STOP;
        }
        let target = hint.distance_now - self.minimum_progress;
        let (best_move, best_distance) = closest(&hint.distance_after_move);
        if best_distance < target {
            return Action::toward(best_move);
        }
        let (best_first_move, best_two_move_distance) = closest(&hint.distance_after_two_moves);
        if best_two_move_distance < target {
            Action::toward(best_first_move)
        } else {
            Action::STOP
        }
    }
}

/// The sub-view with the smallest distance, and that distance.
fn closest(distances: &[f32; SUB_VIEW_COUNT]) -> (usize, f32) {
    (0..SUB_VIEW_COUNT)
        .map(|sub_view| (sub_view, distances[sub_view]))
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .expect("there are twelve moves")
}

#[cfg(test)]
mod tests {
    use super::*;
    use vxn_components::Task;

    fn act_on(hint: OracleHint) -> Action {
        let tasks = [Task::ImageGoal];
        let flags = [true];
        let hints = [hint];
        let batch = PolicyBatch {
            tasks: &tasks,
            episode_starts: &flags,
            active: &flags,
            oracle_hints: Some(&hints),
        };
        let mut actions = [Action::STOP];
        OraclePolicy::default().act(&batch, &mut actions).unwrap();
        actions[0]
    }

    #[test]
    fn takes_the_move_that_gets_closest() {
        let mut distance_after_move = [5.0; SUB_VIEW_COUNT];
        distance_after_move[4] = 4.76;
        distance_after_move[5] = 4.8;
        let hint = OracleHint {
            distance_now: 5.0,
            distance_after_move,
            distance_after_two_moves: [4.5; SUB_VIEW_COUNT],
        };
        assert_eq!(act_on(hint), Action::toward(4));
    }

    #[test]
    fn backs_out_of_a_corner_when_only_two_moves_get_closer() {
        let mut distance_after_two_moves = [3.0; SUB_VIEW_COUNT];
        distance_after_two_moves[7] = 2.8;
        let cornered = OracleHint {
            distance_now: 3.0,
            distance_after_move: [3.0; SUB_VIEW_COUNT],
            distance_after_two_moves,
        };
        assert_eq!(act_on(cornered), Action::toward(7));
    }

    #[test]
    fn stops_at_the_goal_or_when_nothing_helps() {
        let near = OracleHint {
            distance_now: 0.05,
            ..OracleHint::default()
        };
        assert_eq!(act_on(near), Action::STOP);
        let stuck = OracleHint {
            distance_now: 0.3,
            distance_after_move: [0.295; SUB_VIEW_COUNT],
            distance_after_two_moves: [0.295; SUB_VIEW_COUNT],
        };
        assert_eq!(act_on(stuck), Action::STOP);
    }
}
