//! A vehicle pose smoothed over the poses around it: a least-squares line through each
//! coordinate over a window centred on the beam's time, read at its centre.
//!
//! Why: a localisation publishing raw GNSS fixes at 50 Hz carries white noise of centimetres to
//! decimetres per pose. Each scan line is placed with the pose at its own time, so that noise
//! shears the cloud line against line, and no rigid correction of a sweep or a chunk of it can
//! take it out. A machine does not move like that: over half a second its path is a line to
//! millimetres (at 0.5 m/s² a centred window of ±0.25 s bends it by a/2·h²/3 ≈ 5 mm), while the
//! noise of N poses averages down by √N (σ 0.2 m at 50 Hz over 0.5 s: 0.04 m). Poses arriving
//! with their own filtering (an INS) lose nothing to it but the wait: a line is placed once the
//! poses up to half a window after it are in (`scorer::incremental`).
//!
//! Only poses the machine could have reached are used: one further from the window's median
//! position than [`REACH_M`] plus [`REACH_SPEED_M_S`] times its distance in time from the beam is
//! a jump (a GNSS fix after dead reckoning), and the line through it would bend the whole window
//! towards it. (After a jump that stands, the window's median moves over with it.) Rotations are smoothed as rotation vectors relative to the interpolated pose, so a heading
//! through ±180° is no jump.

use crate::geometry::{Rigid, StampedPose};
use glam::{DQuat, DVec3};

/// A pose this far from the window's median is a jump, m…
pub const REACH_M: f64 = 2.0;
/// …plus this speed times its distance in time from the beam, m/s.
pub const REACH_SPEED_M_S: f64 = 20.0;

/// Whether a step of `step_m` in `dt_s` is further than a machine moves: a jump.
pub fn beyond_reach(step_m: f64, dt_s: f64) -> bool {
    step_m > REACH_M + REACH_SPEED_M_S * dt_s.abs()
}

/// Sums for a least-squares line y = a + b·τ, read at τ = 0.
#[derive(Default)]
struct Line {
    n: f64,
    t: f64,
    tt: f64,
    y: DVec3,
    ty: DVec3,
}

impl Line {
    fn add(&mut self, tau: f64, y: DVec3) {
        self.n += 1.0;
        self.t += tau;
        self.tt += tau * tau;
        self.y += y;
        self.ty += y * tau;
    }

    /// The line's value at τ = 0 (the mean when the times do not spread).
    fn at_zero(&self) -> DVec3 {
        let det = self.n * self.tt - self.t * self.t;
        if det <= 1e-12 * self.n * self.n {
            return self.y / self.n;
        }
        (self.y * self.tt - self.ty * self.t) / det
    }
}

/// The pose at `t_ns` smoothed over `poses` (time-ordered) within `half_ns` of it; `raw` is the
/// pose interpolated at each time (`raw(t)`). `None` when the window does not hold poses on both
/// sides of `t_ns` and three in all: the caller then keeps the interpolated pose.
pub fn smoothed(
    poses: impl Iterator<Item = StampedPose>,
    t_ns: u64,
    half_ns: u64,
    raw: impl Fn(u64) -> Rigid,
) -> Option<Rigid> {
    let centre = raw(t_ns);
    let inv = centre.rotation.inverse();
    // Relative to the centre: a site 6 000 km from the world's origin keeps its millimetres.
    let window: Vec<(f64, DVec3, DVec3)> = poses
        .skip_while(|p| p.stamp_ns + half_ns < t_ns)
        .take_while(|p| p.stamp_ns <= t_ns + half_ns)
        .map(|p| {
            (
                (p.stamp_ns as f64 - t_ns as f64) * 1e-9,
                p.pose.translation - centre.translation,
                (inv * p.pose.rotation).to_scaled_axis(),
            )
        })
        .collect();
    if window.len() < 3 {
        return None;
    }
    // The window's median position: a jump (or the centre itself, interpolated towards one)
    // cannot move it while most poses are where the machine is.
    let median = {
        let axis = |f: fn(&DVec3) -> f64| {
            let mut v: Vec<f64> = window.iter().map(|w| f(&w.1)).collect();
            v.sort_by(f64::total_cmp);
            v[v.len() / 2]
        };
        DVec3::new(axis(|d| d.x), axis(|d| d.y), axis(|d| d.z))
    };
    let (mut before, mut after) = (false, false);
    let mut position = Line::default();
    let mut rotation = Line::default();
    for &(tau, d, r) in &window {
        if beyond_reach((d - median).length(), tau) {
            continue;
        }
        before |= tau <= 0.0;
        after |= tau >= 0.0;
        position.add(tau, d);
        rotation.add(tau, r);
    }
    if !(before && after) || position.n < 3.0 {
        return None;
    }
    Some(Rigid {
        rotation: (centre.rotation * DQuat::from_scaled_axis(rotation.at_zero())).normalize(),
        translation: centre.translation + position.at_zero(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn interp(track: &[StampedPose], t: u64) -> Rigid {
        let i = track
            .partition_point(|q| q.stamp_ns <= t)
            .clamp(1, track.len() - 1);
        let (a, b) = (&track[i - 1], &track[i]);
        let f = ((t as f64 - a.stamp_ns as f64) / (b.stamp_ns - a.stamp_ns) as f64).clamp(0.0, 1.0);
        a.pose.lerp(&b.pose, f)
    }

    fn pose(x: DVec3, yaw: f64) -> Rigid {
        Rigid {
            rotation: DQuat::from_rotation_z(yaw),
            translation: x,
        }
    }

    #[test]
    fn a_straight_drive_comes_back_exactly_at_utm_coordinates() {
        let start = DVec3::new(512_345.678, 6_543_210.987, 120.0);
        let v = DVec3::new(0.6, -0.8, 0.0);
        let track: Vec<StampedPose> = (0..100u64)
            .map(|k| StampedPose {
                stamp_ns: k * 20_000_000,
                pose: pose(start + v * (k as f64 * 0.02), 2.9 + 0.1 * k as f64 * 0.02),
            })
            .collect();
        let t = 1_010_000_000; // between two poses
        let got = smoothed(track.iter().copied(), t, 250_000_000, |s| interp(&track, s)).unwrap();
        let want = start + v * 1.01;
        assert!(
            (got.translation - want).length() < 1e-6,
            "{}",
            got.translation - want
        );
        let yaw = got.rotation.to_euler(glam::EulerRot::ZYX).0;
        assert!((yaw - (2.9 + 0.101)).abs() < 1e-9, "{yaw}");
    }

    /// A standard normal draw (Box–Muller).
    fn gaussian(rng: &mut crate::rng::Rng) -> f64 {
        let u = |r: &mut crate::rng::Rng| ((r.next_u64() >> 11) as f64 + 0.5) / (1u64 << 53) as f64;
        let (a, b) = (u(rng), u(rng));
        (-2.0 * a.ln()).sqrt() * (std::f64::consts::TAU * b).cos()
    }

    #[test]
    fn white_noise_averages_down_and_a_jump_is_left_out() {
        let mut rng = crate::rng::Rng::new(7);
        let sigma = 0.2;
        let track: Vec<StampedPose> = (0..200u64)
            .map(|k| {
                let truth = DVec3::new(k as f64 * 0.02, 0.0, 0.0);
                let noise = DVec3::new(gaussian(&mut rng), gaussian(&mut rng), 0.0) * sigma;
                // A kilometre-long GNSS jump at one pose.
                let jump = if k == 101 {
                    DVec3::new(1000.0, 0.0, 0.0)
                } else {
                    DVec3::ZERO
                };
                StampedPose {
                    stamp_ns: k * 20_000_000,
                    pose: pose(truth + noise + jump, gaussian(&mut rng).to_radians()),
                }
            })
            .collect();
        let mut sq = 0.0;
        let mut sq_yaw = 0.0;
        let n = 60;
        for j in 0..n {
            let t = 1_000_000_000 + j * 20_000_000;
            let got =
                smoothed(track.iter().copied(), t, 250_000_000, |s| interp(&track, s)).unwrap();
            let truth = DVec3::new(t as f64 * 1e-9, 0.0, 0.0);
            sq += (got.translation - truth).length_squared();
            sq_yaw += got.rotation.to_euler(glam::EulerRot::ZYX).0.powi(2);
        }
        let rms = (sq / n as f64).sqrt();
        let rms_yaw = (sq_yaw / n as f64).sqrt().to_degrees();
        // 26 poses in ±0.25 s: σ·√2 (x and y) / √26 ≈ 0.055 m, 0.2° (a line's slope costs a little).
        assert!(rms < 0.08, "{rms}");
        assert!(rms_yaw < 0.35, "{rms_yaw}");
    }

    #[test]
    fn a_window_without_poses_on_both_sides_is_not_smoothed() {
        let track: Vec<StampedPose> = (0..10u64)
            .map(|k| StampedPose {
                stamp_ns: k * 20_000_000,
                pose: pose(DVec3::X * k as f64, 0.0),
            })
            .collect();
        let raw = |s| interp(&track, s);
        assert!(smoothed(track.iter().copied(), 190_000_000, 100_000_000, raw).is_none());
        assert!(smoothed(track.iter().copied(), 100_000_000, 100_000_000, raw).is_some());
    }
}
