use std::sync::Arc;

use glam::Vec3;
use vxn_components::{Episode, TargetDescription};

use crate::geometry::resample_path;
use crate::navigation::GeodesicField;

/// An episode ready to be stepped: the episode itself plus what measuring it needs.
#[derive(Debug)]
pub struct PreparedEpisode {
    pub episode: Episode,
    /// Geodesic distances to the episode's goal over its scene's navigation grid.
    pub goal_field: Arc<GeodesicField>,
    /// The reference path sampled every step length, for path fidelity (VLN only, else empty).
    pub reference_points: Vec<Vec3>,
}

impl PreparedEpisode {
    /// Prepares `episode`; `step_length` spaces the reference points like the agent's steps.
    pub fn new(episode: Episode, goal_field: Arc<GeodesicField>, step_length: f32) -> Self {
        let reference_points = match &episode.target {
            TargetDescription::Language { reference_path, .. } => {
                resample_path(reference_path, step_length)
            }
            _ => Vec::new(),
        };
        Self {
            episode,
            goal_field,
            reference_points,
        }
    }

    /// Whether the episode is scored by path fidelity (nDTW, SDTW).
    pub fn has_reference_path(&self) -> bool {
        !self.reference_points.is_empty()
    }
}
