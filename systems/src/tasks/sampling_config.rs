//! The knobs of episode sampling.

use serde::{Deserialize, Serialize};
use vxn_components::{ConfigChecks, ConfigError, Task};

use super::InstructionConfig;

/// An interval of geodesic start-to-goal distances, metres.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DistanceRange {
    /// The shortest distance allowed, metres.
    pub min: f32,
    /// The longest distance allowed, metres.
    pub max: f32,
}

impl DistanceRange {
    /// The range from `min` to `max`, both included.
    pub fn new(min: f32, max: f32) -> Self {
        Self { min, max }
    }

    /// Whether `distance` lies in the range, ends included.
    pub fn contains(&self, distance: f32) -> bool {
        self.min <= distance && distance <= self.max
    }

    /// How far `distance` lies outside the range, zero inside.
    pub fn violation(&self, distance: f32) -> f32 {
        (self.min - distance).max(distance - self.max).max(0.0)
    }
}

/// How episodes are sampled: distance constraints in the manner of Habitat's PointNav generator,
/// goal pool sizes for the streamed training episodes, and goal placement.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EpisodeSamplingConfig {
    /// Geodesic distance range of image-goal episodes, metres.
    pub image_goal_distance: DistanceRange,
    /// Geodesic distance range of audio-goal episodes, metres.
    pub audio_goal_distance: DistanceRange,
    /// Geodesic distance range of object-goal episodes (to the nearest instance), metres.
    pub object_goal_distance: DistanceRange,
    /// Geodesic distance range of VLN episodes, the length of their reference path, metres.
    pub vln_distance: DistanceRange,
    /// Episodes whose geodesic to Euclidean distance ratio is below this are "easy" (Habitat's
    /// `geodesic_to_euclid_min_ratio`, 1.1).
    pub min_geodesic_to_euclidean_ratio: f32,
    /// The probability that an easy episode is kept (Habitat's `ratio_sample_rate`, 0.2).
    pub ratio_sample_rate: f32,
    /// Goals drawn per episode before giving up on the constraints.
    pub goal_attempts: u32,
    /// Starts drawn per goal; after `goal_attempts × start_attempts` draws the reachable start
    /// closest to the distance range is used.
    pub start_attempts: u32,
    /// Image goals in each scene's training pool.
    pub pooled_image_goals: usize,
    /// Object-anchored goals (audio goals and VLN goals) in each scene's training pool.
    pub pooled_object_anchors: usize,
    /// Audio goals and VLN goals lie on navigable floor within this distance of their object's
    /// footprint, in its room, metres.
    pub anchor_distance: f32,
    /// The object an image goal faces is at most this far from the goal, metres.
    pub image_view_distance: f32,
    /// And at least this far, so that the goal image shows more than a close-up, metres.
    pub image_min_view_distance: f32,
    /// A VLN reference path traverses at least this many distinct rooms.
    pub vln_min_rooms: usize,
    /// Object-goal view points lie within this distance of the instance's footprint: the success
    /// distance, metres.
    pub view_point_distance: f32,
    /// Spacing of the lattice of candidate view points, metres.
    pub view_point_spacing: f32,
    /// Horizontal field of view of one camera, degrees, for the view points' `iou`.
    pub camera_field_of_view_degrees: f32,
    /// How VLN route instructions are written.
    pub instruction: InstructionConfig,
}

impl Default for EpisodeSamplingConfig {
    fn default() -> Self {
        Self {
            image_goal_distance: DistanceRange::new(1.0, 30.0),
            audio_goal_distance: DistanceRange::new(1.0, 30.0),
            object_goal_distance: DistanceRange::new(1.0, 30.0),
            vln_distance: DistanceRange::new(5.0, 15.0),
            min_geodesic_to_euclidean_ratio: 1.1,
            ratio_sample_rate: 0.2,
            goal_attempts: 4,
            start_attempts: 32,
            pooled_image_goals: 16,
            pooled_object_anchors: 16,
            anchor_distance: 1.0,
            image_view_distance: 3.0,
            image_min_view_distance: 0.5,
            vln_min_rooms: 2,
            view_point_distance: 1.0,
            view_point_spacing: 0.25,
            camera_field_of_view_degrees: 90.0,
            instruction: InstructionConfig::default(),
        }
    }
}

impl EpisodeSamplingConfig {
    /// The geodesic distance range of `task`'s episodes.
    pub fn distance_range(&self, task: Task) -> DistanceRange {
        match task {
            Task::ImageGoal => self.image_goal_distance,
            Task::AudioGoal => self.audio_goal_distance,
            Task::ObjectGoal => self.object_goal_distance,
            Task::Vln => self.vln_distance,
        }
    }

    /// Checks value ranges; on failure gives the key (relative to the table) and what was
    /// expected.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let mut checks = ConfigChecks::default();
        for task in Task::ALL {
            let range = self.distance_range(task);
            if !(range.min.is_finite() && range.max.is_finite() && 0.0 <= range.min)
                || range.min > range.max
            {
                let key = match task {
                    Task::Vln => "vln_distance".to_string(),
                    other => format!("{}_distance", other.name()),
                };
                checks.fail(
                    key,
                    format!(
                        "expected finite distances with 0 <= min <= max, found min {} max {}",
                        range.min, range.max
                    ),
                );
            }
        }
        let positive = [
            (
                "min_geodesic_to_euclidean_ratio",
                self.min_geodesic_to_euclidean_ratio,
            ),
            ("anchor_distance", self.anchor_distance),
            ("image_view_distance", self.image_view_distance),
            ("view_point_distance", self.view_point_distance),
            ("view_point_spacing", self.view_point_spacing),
            (
                "camera_field_of_view_degrees",
                self.camera_field_of_view_degrees,
            ),
        ];
        for (key, value) in positive {
            checks.positive(key, f64::from(value));
        }
        if !(0.0..=1.0).contains(&self.ratio_sample_rate) {
            checks.fail(
                "ratio_sample_rate",
                format!(
                    "expected a probability from 0 to 1, found {}",
                    self.ratio_sample_rate
                ),
            );
        }
        if !(0.0 <= self.image_min_view_distance
            && self.image_min_view_distance < self.image_view_distance)
        {
            checks.fail(
                "image_min_view_distance",
                format!(
                    "expected a number from 0 to below image_view_distance ({}), found {}",
                    self.image_view_distance, self.image_min_view_distance
                ),
            );
        }
        let counts = [
            ("goal_attempts", self.goal_attempts as usize),
            ("start_attempts", self.start_attempts as usize),
            ("pooled_image_goals", self.pooled_image_goals),
            ("pooled_object_anchors", self.pooled_object_anchors),
        ];
        for (key, value) in counts {
            checks.require(key, value != 0, "at least 1");
        }
        if self.camera_field_of_view_degrees > 180.0 {
            checks.fail(
                "camera_field_of_view_degrees",
                format!(
                    "expected at most 180, found {}",
                    self.camera_field_of_view_degrees
                ),
            );
        }
        checks.nested("instruction", self.instruction.validate());
        checks.finish()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid() {
        assert_eq!(EpisodeSamplingConfig::default().validate(), Ok(()));
    }

    #[test]
    fn validation_names_the_bad_key() {
        let config = EpisodeSamplingConfig {
            vln_distance: DistanceRange::new(15.0, 5.0),
            ..Default::default()
        };
        assert_eq!(
            config.validate().unwrap_err().key.as_deref(),
            Some("vln_distance")
        );
        let config = EpisodeSamplingConfig {
            ratio_sample_rate: 1.5,
            ..Default::default()
        };
        assert_eq!(
            config.validate().unwrap_err().key.as_deref(),
            Some("ratio_sample_rate")
        );
        let mut config = EpisodeSamplingConfig::default();
        config.instruction.landmark_distance = -1.0;
        assert_eq!(
            config.validate().unwrap_err().key.as_deref(),
            Some("instruction.landmark_distance")
        );
    }
}
