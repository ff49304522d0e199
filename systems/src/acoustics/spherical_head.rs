//! A rigid spherical head: Woodworth's interaural delays and Brown & Duda's head shadow.

use std::f32::consts::{FRAC_PI_2, PI};

use glam::Vec3;
use vxn_components::forward_of;

/// The radius of the average adult head, metres (Brown & Duda 1998).
pub const HEAD_RADIUS_METRES: f32 = 0.0875;

/// The head-shadow gain at high frequencies for sound from the far side of the head.
const MIN_SHADOW_GAIN: f32 = 0.1;
/// The angle from the ear axis at which the head shadow is deepest, radians (150°).
const DEEPEST_SHADOW_ANGLE: f32 = 150.0 * PI / 180.0;
/// Impulse-response taps of a head-shadow filter smaller than this are dropped.
const NEGLIGIBLE_TAP: f32 = 1e-6;
/// The most taps a head-shadow filter's impulse response keeps.
const MAX_TAPS: usize = 512;

/// A rigid sphere with ears at the two ends of the axis through its centre that is horizontal
/// and perpendicular to the heading. For yaw 0 (facing −z, see [`forward_of`]) the left ear
/// points to −x; positive yaw turns the head left.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SphericalHead {
    /// Radius, metres.
    pub radius: f32,
    /// Speed of sound, metres per second.
    pub speed_of_sound: f32,
}

impl SphericalHead {
    /// A head of [`HEAD_RADIUS_METRES`] in air where sound travels at `speed_of_sound`.
    pub fn new(speed_of_sound: f32) -> Self {
        Self {
            radius: HEAD_RADIUS_METRES,
            speed_of_sound,
        }
    }

    /// Unit vectors out of the left and the right ear of a listener facing `yaw`.
    pub fn ear_axes(yaw: f32) -> [Vec3; 2] {
        let left = forward_of(yaw + FRAC_PI_2);
        let left = Vec3::new(left.x, 0.0, left.y);
        [left, -left]
    }

    /// When sound arriving from `direction` (a unit vector toward the source, or zero) reaches the
    /// left and the right ear, relative to when it would reach the head's centre, seconds
    /// (negative: earlier). Woodworth's model for a distant source: straight to the ear when it
    /// is in view, around the sphere when it is not (Brown & Duda 1998, eq. 3).
    pub fn ear_delays(&self, direction: Vec3, yaw: f32) -> [f32; 2] {
        Self::ear_axes(yaw).map(|ear| {
            let angle = angle_between(direction, ear);
            let travel = self.radius / self.speed_of_sound;
            if angle < FRAC_PI_2 {
                -travel * angle.cos()
            } else {
                travel * (angle - FRAC_PI_2)
            }
        })
    }

    /// How much earlier the left ear hears sound from `direction` than the right ear, seconds:
    /// `(a / c)(θ + sin θ)` for a source at lateral angle `θ` toward the left, at most about
    /// 0.66 ms for the default head.
    pub fn interaural_time_difference(&self, direction: Vec3, yaw: f32) -> f32 {
        let [left, right] = self.ear_delays(direction, yaw);
        right - left
    }

    /// The head-shadow filter of the ear along `ear_axis` for sound from `direction`: Brown &
    /// Duda's (1998) one-pole, one-zero filter `(1 + jαω/2ω₀) / (1 + jω/2ω₀)` with `ω₀ = c / a`,
    /// 6 dB of high-frequency boost facing the ear and up to 20 dB of cut behind the head,
    /// discretised by the bilinear transform.
    pub(crate) fn head_shadow(
        &self,
        direction: Vec3,
        ear_axis: Vec3,
        sample_rate: u32,
    ) -> OnePoleFilter {
        let angle = angle_between(direction, ear_axis);
        let high_gain = (1.0 + MIN_SHADOW_GAIN / 2.0)
            + (1.0 - MIN_SHADOW_GAIN / 2.0) * (angle / DEEPEST_SHADOW_ANGLE * PI).cos();
        let corner = 2.0 * self.speed_of_sound / self.radius;
        let bilinear = 2.0 * sample_rate as f32;
        let denominator = corner + bilinear;
        OnePoleFilter {
            b0: (corner + high_gain * bilinear) / denominator,
            b1: (corner - high_gain * bilinear) / denominator,
            a1: (corner - bilinear) / denominator,
        }
    }
}

/// The angle between `direction` and the unit `axis`; a right angle for a zero direction.
fn angle_between(direction: Vec3, axis: Vec3) -> f32 {
    direction.dot(axis).clamp(-1.0, 1.0).acos()
}

/// The filter `y[n] = b0·x[n] + b1·x[n−1] − a1·y[n−1]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct OnePoleFilter {
    pub b0: f32,
    pub b1: f32,
    pub a1: f32,
}

impl OnePoleFilter {
    /// The filter's impulse response, until its taps become negligible.
    pub fn impulse_response(&self) -> impl Iterator<Item = f32> {
        let mut tap = self.b0;
        let mut next = self.b1 - self.a1 * self.b0;
        let decay = -self.a1;
        std::iter::from_fn(move || {
            let current = tap;
            tap = next;
            next *= decay;
            Some(current)
        })
        .enumerate()
        .take_while(|&(index, tap)| index == 0 || tap.abs() >= NEGLIGIBLE_TAP)
        .take(MAX_TAPS)
        .map(|(_, tap)| tap)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn horizontal(azimuth_left_of_front: f32) -> Vec3 {
        // Yaw 0 faces −z; positive angles turn toward −x (the left).
        let (sin, cos) = azimuth_left_of_front.sin_cos();
        Vec3::new(-sin, 0.0, -cos)
    }

    #[test]
    fn ears_point_sideways_and_follow_the_yaw() {
        let [left, right] = SphericalHead::ear_axes(0.0);
        assert!((left - Vec3::NEG_X).length() < 1e-6);
        assert!((right - Vec3::X).length() < 1e-6);
        // Turned left by a right angle the listener faces −x, so the left ear points to +z.
        let [left, _] = SphericalHead::ear_axes(FRAC_PI_2);
        assert!((left - Vec3::Z).length() < 1e-6);
    }

    #[test]
    fn woodworth_itd_matches_the_closed_form() {
        let head = SphericalHead::new(343.0);
        for degrees in [0.0f32, 15.0, 30.0, 45.0, 60.0, 75.0, 90.0] {
            let lateral = degrees.to_radians();
            let expected = head.radius / head.speed_of_sound * (lateral + lateral.sin());
            let itd = head.interaural_time_difference(horizontal(lateral), 0.0);
            assert!(
                (itd - expected).abs() < 1e-7,
                "{degrees}°: {itd} vs {expected}"
            );
            let mirrored = head.interaural_time_difference(horizontal(-lateral), 0.0);
            assert!((mirrored + itd).abs() < 1e-7);
        }
        let widest = head.interaural_time_difference(horizontal(FRAC_PI_2), 0.0);
        assert!((widest - 0.000_656).abs() < 2e-6, "{widest}");
        // Turning the head by the source's azimuth brings the source straight ahead.
        let turned = head.interaural_time_difference(horizontal(1.0), 1.0);
        assert!(turned.abs() < 1e-7);
        assert_eq!(head.ear_delays(Vec3::ZERO, 0.3), [0.0, 0.0]);
    }

    #[test]
    fn head_shadow_keeps_low_frequencies_and_shapes_high_ones() {
        let head = SphericalHead::new(343.0);
        let [left, _] = SphericalHead::ear_axes(0.0);
        // The DC gain of y = b0 x + b1 x' − a1 y' is (b0 + b1) / (1 + a1); the Nyquist gain is
        // (b0 − b1) / (1 − a1).
        let gains = |filter: OnePoleFilter| {
            (
                (filter.b0 + filter.b1) / (1.0 + filter.a1),
                (filter.b0 - filter.b1) / (1.0 - filter.a1),
            )
        };
        let facing = head.head_shadow(left, left, 16_000);
        let (dc, nyquist) = gains(facing);
        assert!((dc - 1.0).abs() < 1e-5);
        assert!((nyquist - 2.0).abs() < 1e-4, "{nyquist}");
        let behind = head.head_shadow(-left, left, 16_000);
        let (dc, nyquist) = gains(behind);
        assert!((dc - 1.0).abs() < 1e-5);
        assert!(nyquist < 0.3, "{nyquist}");
        // The truncated impulse response keeps the DC gain.
        let dc_sum: f32 = behind.impulse_response().sum();
        assert!((dc_sum - 1.0).abs() < 1e-4, "{dc_sum}");
    }
}
