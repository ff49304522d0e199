use bevy_ecs::resource::Resource;
use serde::{Deserialize, Serialize};

use crate::{ConfigChecks, ConfigError};

/// When an episode succeeds and how long it may last.
#[derive(Resource, Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TaskRules {
    /// Success needs STOP within this geodesic distance of the goal, metres.
    pub success_distance: f32,
    /// An episode ends after this many actions.
    pub max_steps: u32,
}

impl TaskRules {
    /// Whether an episode that is `distance_to_goal` from its goal succeeds when it stops now.
    pub fn is_success(&self, stopped: bool, distance_to_goal: f32) -> bool {
        stopped && distance_to_goal <= self.success_distance
    }

    /// Checks value ranges; on failure gives the key (relative to the table) and what was
    /// expected.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let mut checks = ConfigChecks::default();
        checks.number(
            "success_distance",
            f64::from(self.success_distance),
            0.01,
            100.0,
        );
        checks.count("max_steps", u64::from(self.max_steps), 1, 1 << 24);
        checks.finish()
    }
}

impl Default for TaskRules {
    fn default() -> Self {
        Self {
            success_distance: 1.0,
            max_steps: 500,
        }
    }
}

/// Weights of the four reward terms, the same for all tasks.
#[derive(Resource, Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RewardWeights {
    /// Reward at a successful end.
    pub success: f32,
    /// Multiplies the decrease of the geodesic distance to the goal.
    pub progress: f32,
    /// Penalty per step (subtracted).
    pub slack: f32,
    /// Multiplies η = decay^t / ν on entering a voxel not visited before.
    pub explore: f32,
    /// The base of the exploration decay, 0.995 in the paper.
    pub explore_decay: f32,
    /// Edge of the exploration voxels, metres.
    pub voxel_size: f32,
}

impl Default for RewardWeights {
    fn default() -> Self {
        Self {
            success: 2.5,
            progress: 1.0,
            slack: 1e-3,
            explore: 0.25,
            explore_decay: 0.995,
            voxel_size: 2.5,
        }
    }
}

impl RewardWeights {
    /// Checks value ranges; on failure gives the key (relative to the table) and what was
    /// expected.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let mut checks = ConfigChecks::default();
        for (key, weight) in [
            ("success", self.success),
            ("progress", self.progress),
            ("slack", self.slack),
            ("explore", self.explore),
        ] {
            checks.finite(key, f64::from(weight));
        }
        checks.number("explore_decay", f64::from(self.explore_decay), 1e-6, 1.0);
        checks.number("voxel_size", f64::from(self.voxel_size), 0.1, 100.0);
        checks.finish()
    }
}

/// The agent's body and step, Habitat's defaults.
#[derive(Resource, Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AgentBody {
    /// Radius of the body cylinder, metres.
    pub radius: f32,
    /// Height of the body cylinder, metres.
    pub height: f32,
    /// Height of the cameras above the floor, metres.
    pub camera_height: f32,
    /// Distance one move advances, metres.
    pub step_length: f32,
}

impl Default for AgentBody {
    fn default() -> Self {
        Self {
            radius: 0.1,
            height: 1.5,
            camera_height: 1.25,
            step_length: 0.25,
        }
    }
}

impl AgentBody {
    /// Checks value ranges; on failure gives the key (relative to the table) and what was
    /// expected. The cameras must be within the body's height.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let mut checks = ConfigChecks::default();
        checks.number("radius", f64::from(self.radius), 0.01, 2.0);
        checks.number("height", f64::from(self.height), 0.1, 5.0);
        checks.number(
            "camera_height",
            f64::from(self.camera_height),
            0.01,
            f64::from(self.height.max(0.01)),
        );
        checks.number("step_length", f64::from(self.step_length), 0.01, 5.0);
        checks.finish()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid() {
        assert_eq!(TaskRules::default().validate(), Ok(()));
        assert_eq!(RewardWeights::default().validate(), Ok(()));
        assert_eq!(AgentBody::default().validate(), Ok(()));
    }

    #[test]
    fn invalid_values_name_their_key_and_range() {
        let rules = TaskRules {
            max_steps: 0,
            ..TaskRules::default()
        };
        assert_eq!(
            rules.validate(),
            Err(ConfigError::new(
                "max_steps",
                "expected an integer from 1 to 16777216, found 0"
            ))
        );
        let reward = RewardWeights {
            explore_decay: 1.5,
            ..RewardWeights::default()
        };
        assert_eq!(
            reward.validate(),
            Err(ConfigError::new(
                "explore_decay",
                "expected a number from 0.000001 to 1, found 1.5"
            ))
        );
        let reward = RewardWeights {
            slack: f32::NAN,
            ..RewardWeights::default()
        };
        assert_eq!(
            reward.validate(),
            Err(ConfigError::new(
                "slack",
                "expected a finite number, found NaN"
            ))
        );
        let body = AgentBody {
            camera_height: 1.6,
            ..AgentBody::default()
        };
        assert_eq!(
            body.validate(),
            Err(ConfigError::new(
                "camera_height",
                "expected a number from 0.01 to 1.5, found 1.6"
            ))
        );
    }
}
