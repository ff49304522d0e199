//! How a listener's two ears hear a sound from a direction: the spherical head, or a measured
//! head-related transfer function from a SOFA file.

use std::path::{Path, PathBuf};

use glam::Vec3;
use sofar::reader::{Filter, OpenOptions, Sofar};
use thiserror::Error;
use vxn_components::forward_of;

use super::SphericalHead;

/// The fields of a SOFA file whose values are checked to be finite, as the engine reads them
/// (at single precision).
const CHECKED_FIELDS: [&str; 3] = ["Data.IR", "Data.Delay", "SourcePosition"];

/// Fails, naming the field and the value's index, where a checked field of the SOFA file
/// `bytes` holds a value that is not finite at single precision; a file that is not HDF5 passes
/// here (sofar's reader then rejects it).
fn first_non_finite_value(bytes: &[u8]) -> Result<(), String> {
    let Ok(parsed) = sofar::hdf::parse_with_children(bytes) else {
        return Ok(());
    };
    for name in CHECKED_FIELDS {
        let Some(Ok(object)) = parsed.get_child(name) else {
            continue;
        };
        let is_float = object.dt.class_and_version & 0x0F == 1;
        let values: Box<dyn Iterator<Item = f32>> = match (is_float, object.dt.size) {
            (true, 8) => Box::new(
                object
                    .data
                    .chunks_exact(8)
                    .map(|bytes| f64::from_le_bytes(bytes.try_into().expect("8 bytes")) as f32),
            ),
            (true, 4) => Box::new(
                object
                    .data
                    .chunks_exact(4)
                    .map(|bytes| f32::from_le_bytes(bytes.try_into().expect("4 bytes"))),
            ),
            _ => continue,
        };
        if let Some((index, value)) = values.enumerate().find(|(_, value)| !value.is_finite()) {
            return Err(format!(
                "{name} holds {value} at index {index}; its values must be finite"
            ));
        }
    }
    Ok(())
}

/// A SOFA file that cannot be used.
#[derive(Debug, Error)]
#[error("{}: {message}", path.display())]
pub struct HrtfError {
    pub path: PathBuf,
    pub message: String,
}

/// What one ear receives of a sound arriving from a direction: a delay relative to when the
/// sound would reach the head's centre, then a filter.
#[derive(Clone, Debug, PartialEq)]
pub struct EarResponse {
    /// Seconds (negative: earlier than at the head's centre).
    pub delay_seconds: f32,
    /// The ear's impulse response, at the response's sample rate.
    pub taps: Vec<f32>,
}

/// How the two ears of a listener hear each arrival.
pub enum HeadModel {
    /// Woodworth's delays and Brown & Duda's head shadow ([`SphericalHead`]).
    Spherical(SphericalHead),
    /// Head-related impulse responses measured on a real head (or a dummy such as MIT's KEMAR),
    /// read from a SOFA file and interpolated between its measured directions.
    Measured(Box<MeasuredHead>),
}

impl HeadModel {
    /// The left and the right ear's response to sound arriving from `direction` (a unit vector
    /// from the listener toward where the sound comes from, or zero) for a listener facing
    /// `yaw`, at `sample_rate`.
    pub fn ear_responses(&self, direction: Vec3, yaw: f32, sample_rate: u32) -> [EarResponse; 2] {
        match self {
            Self::Spherical(head) => {
                let delays = head.ear_delays(direction, yaw);
                let axes = SphericalHead::ear_axes(yaw);
                [0, 1].map(|ear| EarResponse {
                    delay_seconds: delays[ear],
                    taps: head
                        .head_shadow(direction, axes[ear], sample_rate)
                        .impulse_response()
                        .collect(),
                })
            }
            Self::Measured(head) => head.ear_responses(direction, yaw),
        }
    }
}

/// Head-related impulse responses from a SOFA file, resampled to the responses' sample rate.
pub struct MeasuredHead {
    sofa: Sofar,
}

impl MeasuredHead {
    /// Reads the SOFA file at `path`, resampling its impulse responses to `sample_rate`.
    pub fn open(path: &Path, sample_rate: u32) -> Result<Self, HrtfError> {
        let error = |message: String| HrtfError {
            path: path.to_path_buf(),
            message,
        };
        let bytes =
            std::fs::read(path).map_err(|source| error(format!("cannot read: {source}")))?;
        // sofar reports some malformed files (a truncated one, for instance) through winnow's
        // parser assertions, which panic where debug assertions are on (the dev profile) and
        // return errors otherwise; a panic there is a malformed file too.
        let parsed = std::panic::catch_unwind(|| {
            // The file's own values are checked before sofar resamples them: resampling can
            // hide a NaN (it did, in a test) instead of passing it on.
            first_non_finite_value(&bytes)?;
            OpenOptions::new()
                .sample_rate(sample_rate as f32)
                .open_data(&bytes)
                .map_err(|source| format!("not a usable SOFA HRTF file: {source}"))
        })
        .map_err(|_| error("not a usable SOFA HRTF file: the SOFA parser gave up on it".into()))?;
        let sofa = parsed.map_err(error)?;
        if sofa.filter_len() == 0 {
            return Err(error("the file holds no impulse responses".into()));
        }
        Ok(Self { sofa })
    }

    /// The two ears' responses for sound from `direction` (world coordinates) and a listener
    /// facing `yaw`. SOFA's listener frame has x forward, y to the left and z up.
    fn ear_responses(&self, direction: Vec3, yaw: f32) -> [EarResponse; 2] {
        let forward = forward_of(yaw);
        let left = forward_of(yaw + std::f32::consts::FRAC_PI_2);
        let (forward, left) = (
            Vec3::new(forward.x, 0.0, forward.y),
            Vec3::new(left.x, 0.0, left.y),
        );
        let direction = direction.try_normalize().unwrap_or(forward);
        let mut filter = Filter::new(self.sofa.filter_len());
        self.sofa.filter(
            direction.dot(forward),
            direction.dot(left),
            direction.y,
            &mut filter,
        );
        [
            EarResponse {
                delay_seconds: filter.ldelay,
                taps: filter.left.to_vec(),
            },
            EarResponse {
                delay_seconds: filter.rdelay,
                taps: filter.right.to_vec(),
            },
        ]
    }
}
