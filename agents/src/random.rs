use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64Mcg;
use vxn_components::{ACTION_COUNT, Action};

use crate::{AgentResult, Policy, PolicyBatch};

/// Uniform over the 13 actions, with one random stream per slot so that a slot's actions do not
/// depend on how many slots there are or how they are scheduled.
pub struct RandomPolicy {
    streams: Vec<Pcg64Mcg>,
}

impl RandomPolicy {
    /// A policy for `slots` parallel slots, seeded from `seed`.
    pub fn new(slots: usize, seed: u64) -> Self {
        let streams = (0..slots as u64)
            .map(|slot| Pcg64Mcg::seed_from_u64(seed ^ slot.wrapping_mul(0x9E37_79B9_7F4A_7C15)))
            .collect();
        Self { streams }
    }
}

impl Policy for RandomPolicy {
    fn name(&self) -> &'static str {
        "random"
    }

    fn act(&mut self, batch: &PolicyBatch, actions: &mut [Action]) -> AgentResult<()> {
        for ((stream, action), &active) in self.streams.iter_mut().zip(actions).zip(batch.active) {
            if active {
                *action = Action(stream.random_range(0..ACTION_COUNT as u8));
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use vxn_components::Task;

    fn batch_of(slots: usize) -> (Vec<Task>, Vec<bool>) {
        (vec![Task::Vln; slots], vec![true; slots])
    }

    #[test]
    fn every_action_is_drawn_about_equally_often() {
        let (tasks, flags) = batch_of(64);
        let batch = PolicyBatch {
            tasks: &tasks,
            episode_starts: &flags,
            active: &flags,
            oracle_hints: None,
        };
        let mut policy = RandomPolicy::new(64, 7);
        let mut actions = vec![Action::STOP; 64];
        let mut counts = [0usize; ACTION_COUNT];
        for _ in 0..1000 {
            policy.act(&batch, &mut actions).unwrap();
            for action in &actions {
                counts[action.0 as usize] += 1;
            }
        }
        let expected = 64_000.0 / ACTION_COUNT as f64;
        for count in counts {
            assert!(
                (count as f64 - expected).abs() < 0.06 * expected,
                "{counts:?}"
            );
        }
    }

    #[test]
    fn a_slot_draws_the_same_actions_whatever_the_number_of_slots() {
        let (tasks, flags) = batch_of(8);
        let small = PolicyBatch {
            tasks: &tasks[..2],
            episode_starts: &flags[..2],
            active: &flags[..2],
            oracle_hints: None,
        };
        let large = PolicyBatch {
            tasks: &tasks,
            episode_starts: &flags,
            active: &flags,
            oracle_hints: None,
        };
        let mut two = RandomPolicy::new(2, 3);
        let mut eight = RandomPolicy::new(8, 3);
        let (mut few, mut many) = (vec![Action::STOP; 2], vec![Action::STOP; 8]);
        for _ in 0..50 {
            two.act(&small, &mut few).unwrap();
            eight.act(&large, &mut many).unwrap();
            assert_eq!(few[..], many[..2]);
        }
    }
}
