//! From a beam to a point in the world: the mount chain lidar → tilt axis → vehicle, and the
//! vehicle's pose at the beam's time.
//!
//! Frames (the same as `shm-types` and sick-sim): the lidar frame has x ahead, y left, z up, and beam
//! angle θ turns from x towards y, so a range r is the point r·(cos θ, sin θ, 0). The lidar sits at
//! `lidar-position` with `lidar-rpy-deg` in the *tilting* frame, which turns about the tilt unit's y
//! axis by the tilt φ (φ > 0 pitches the nose down). The tilt unit sits at `tilt-axis-position` with
//! `tilt-axis-rpy-deg` in the vehicle frame; the vehicle pose takes the vehicle frame to the world:
//!
//! `p_world = T_world←vehicle(t) · T_vehicle←axis · R_y(φ) · T_tilting←lidar · r (cos θ, sin θ, 0)`.
//!
//! Roll, pitch, yaw are applied as R = R_z(yaw) · R_y(pitch) · R_x(roll) (ROS's fixed-axis XYZ).

use glam::{DMat3, DQuat, DVec3};
use serde::{Deserialize, Serialize};
use std::collections::VecDeque;

/// A rigid transform `p ↦ rotation · p + translation`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rigid {
    /// Rotation (unit quaternion).
    pub rotation: DQuat,
    /// Translation, m.
    pub translation: DVec3,
}

impl Default for Rigid {
    fn default() -> Self {
        Rigid::IDENTITY
    }
}

impl Rigid {
    /// No motion.
    pub const IDENTITY: Rigid = Rigid {
        rotation: DQuat::IDENTITY,
        translation: DVec3::ZERO,
    };

    /// Applies the transform to a point.
    pub fn apply(&self, p: DVec3) -> DVec3 {
        self.rotation * p + self.translation
    }

    /// `self ∘ inner`: first `inner`, then `self`.
    pub fn compose(&self, inner: &Rigid) -> Rigid {
        Rigid {
            rotation: (self.rotation * inner.rotation).normalize(),
            translation: self.rotation * inner.translation + self.translation,
        }
    }

    /// The inverse transform.
    pub fn inverse(&self) -> Rigid {
        let r = self.rotation.inverse();
        Rigid {
            rotation: r,
            translation: -(r * self.translation),
        }
    }

    /// The heading of the transformed x axis, rad (atan2 of its horizontal part; 0 when it
    /// points straight up or down).
    pub fn heading(&self) -> f64 {
        let x = self.rotation * DVec3::X;
        if x.x == 0.0 && x.y == 0.0 {
            0.0
        } else {
            x.y.atan2(x.x)
        }
    }

    /// Interpolates between two poses: position linearly, orientation by slerp.
    pub fn lerp(&self, other: &Rigid, f: f64) -> Rigid {
        Rigid {
            rotation: self.rotation.slerp(other.rotation, f).normalize(),
            translation: self.translation.lerp(other.translation, f),
        }
    }
}

/// Roll, pitch, yaw in degrees as a rotation (R_z(yaw)·R_y(pitch)·R_x(roll)).
pub fn rpy_deg(rpy: [f64; 3]) -> DQuat {
    DQuat::from_rotation_z(rpy[2].to_radians())
        * DQuat::from_rotation_y(rpy[1].to_radians())
        * DQuat::from_rotation_x(rpy[0].to_radians())
}

/// `[mount]`: where the tilt unit and the lidar are on the machine.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case", deny_unknown_fields, default)]
pub struct MountParams {
    /// The tilt axis's centre in the vehicle frame, m.
    pub tilt_axis_position: [f64; 3],
    /// The tilt unit's orientation in the vehicle frame (roll, pitch, yaw), degrees.
    pub tilt_axis_rpy_deg: [f64; 3],
    /// Or the same as a unit quaternion (x, y, z, w); when set, `tilt-axis-rpy-deg` must stay zero.
    pub tilt_axis_quaternion: Option<[f64; 4]>,
    /// The lidar's optical centre in the tilting frame, m.
    pub lidar_position: [f64; 3],
    /// The lidar's orientation in the tilting frame (roll, pitch, yaw), degrees.
    pub lidar_rpy_deg: [f64; 3],
}

impl Default for MountParams {
    fn default() -> Self {
        // A tilt unit on the cab roof, 3 m up, looking ahead; the lidar 5 cm ahead and 10 cm above
        // the axis (sick-sim's default scanner).
        MountParams {
            tilt_axis_position: [0.0, 0.0, 3.0],
            tilt_axis_rpy_deg: [0.0; 3],
            tilt_axis_quaternion: None,
            lidar_position: [0.05, 0.0, 0.1],
            lidar_rpy_deg: [0.0; 3],
        }
    }
}

impl MountParams {
    /// Every rule broken, with key paths under `mount.`.
    pub fn validate(&self) -> Vec<(String, String)> {
        let mut v = Vec::new();
        let finite = |a: &[f64]| a.iter().all(|x| x.is_finite() && x.abs() <= 1000.0);
        for (key, vals) in [
            ("tilt-axis-position", &self.tilt_axis_position[..]),
            ("tilt-axis-rpy-deg", &self.tilt_axis_rpy_deg[..]),
            ("lidar-position", &self.lidar_position[..]),
            ("lidar-rpy-deg", &self.lidar_rpy_deg[..]),
        ] {
            if !finite(vals) {
                v.push((
                    format!("mount.{key}"),
                    "every value must be finite and within ±1000".into(),
                ));
            }
        }
        if let Some(q) = self.tilt_axis_quaternion {
            let n = q.iter().map(|x| x * x).sum::<f64>().sqrt();
            if !(n.is_finite() && (n - 1.0).abs() <= 1e-3) {
                v.push((
                    "mount.tilt-axis-quaternion".into(),
                    format!("{q:?} is not a rotation: its norm is {n:.6}, not 1"),
                ));
            }
            if self.tilt_axis_rpy_deg != [0.0; 3] {
                v.push((
                    "mount.tilt-axis-quaternion".into(),
                    "give tilt-axis-quaternion or tilt-axis-rpy-deg, not both".into(),
                ));
            }
        }
        v
    }
}

/// The mount as transforms, ready for the per-beam arithmetic.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Mount {
    axis_rotation: DMat3,
    axis_position: DVec3,
    lidar_rotation: DMat3,
    lidar_position: DVec3,
}

impl Mount {
    /// From `[mount]`.
    pub fn new(p: &MountParams) -> Self {
        let axis = match p.tilt_axis_quaternion {
            Some([x, y, z, w]) => DQuat::from_xyzw(x, y, z, w).normalize(),
            None => rpy_deg(p.tilt_axis_rpy_deg),
        };
        Mount {
            axis_rotation: DMat3::from_quat(axis),
            axis_position: DVec3::from(p.tilt_axis_position),
            lidar_rotation: DMat3::from_quat(rpy_deg(p.lidar_rpy_deg)),
            lidar_position: DVec3::from(p.lidar_position),
        }
    }

    /// A beam's point in the vehicle frame: range `r`, beam angle with (cos θ, sin θ), tilt φ.
    pub fn to_vehicle(&self, r: f64, cos_theta: f64, sin_theta: f64, tilt: f64) -> DVec3 {
        let in_lidar = DVec3::new(r * cos_theta, r * sin_theta, 0.0);
        let tilting = self.lidar_rotation * in_lidar + self.lidar_position;
        let (s, c) = tilt.sin_cos();
        // R_y(φ): x → (cos φ, 0, −sin φ), so φ > 0 turns the nose down.
        let unit = DVec3::new(
            c * tilting.x + s * tilting.z,
            tilting.y,
            -s * tilting.x + c * tilting.z,
        );
        self.axis_rotation * unit + self.axis_position
    }

    /// The lidar's optical centre in the vehicle frame at tilt φ (where every beam starts).
    pub fn origin_in_vehicle(&self, tilt: f64) -> DVec3 {
        let (s, c) = tilt.sin_cos();
        let t = self.lidar_position;
        let unit = DVec3::new(c * t.x + s * t.z, t.y, -s * t.x + c * t.z);
        self.axis_rotation * unit + self.axis_position
    }
}

/// A vehicle pose at a host time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StampedPose {
    /// Host CLOCK_MONOTONIC ns it is valid at.
    pub stamp_ns: u64,
    /// Vehicle → world.
    pub pose: Rigid,
}

/// What [`PoseTrack::at`] found.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PoseAt {
    /// Vehicle → world at the asked time.
    pub pose: Rigid,
    /// The nearest pose is further than the allowed age from the asked time (held, not trusted).
    pub stale: bool,
    /// No pose was ever published: the vehicle stands at the world origin.
    pub none: bool,
    /// Interpolated between two poses that jumped (stepped further than a machine moves,
    /// [`crate::pose_smoothing::beyond_reach`]): somewhere between two places, neither of them.
    pub across_jump: bool,
}

/// Vehicle poses in time order, interpolated at any beam's time.
#[derive(Debug, Clone)]
pub struct PoseTrack {
    poses: VecDeque<StampedPose>,
    capacity: usize,
    max_age_ns: u64,
    /// Half the smoothing window, ns (0: poses are interpolated as they are).
    smooth_half_ns: u64,
}

impl PoseTrack {
    /// A track holding at most `capacity` poses; poses further than `max_age_s` from a beam are stale.
    pub fn new(capacity: usize, max_age_s: f64) -> Self {
        PoseTrack {
            poses: VecDeque::with_capacity(capacity.min(4096)),
            capacity: capacity.max(2),
            max_age_ns: (max_age_s * 1e9) as u64,
            smooth_half_ns: 0,
        }
    }

    /// Smooths poses over a window this wide, centred on each beam, s (0: off). See
    /// [`crate::pose_smoothing`].
    pub fn set_smoothing(&mut self, window_s: f64) {
        self.smooth_half_ns = (window_s * 0.5e9) as u64;
    }

    /// Half the smoothing window, ns: how far past a beam the poses must reach before it is placed.
    pub fn smoothing_half_ns(&self) -> u64 {
        self.smooth_half_ns
    }

    /// Changes the staleness limit.
    pub fn set_max_age(&mut self, max_age_s: f64) {
        self.max_age_ns = (max_age_s * 1e9) as u64;
    }

    /// Adds a pose. One older than the newest is put in place; the oldest go when full (the track
    /// never grows past its capacity, whatever order poses come in).
    pub fn push(&mut self, p: StampedPose) {
        let at = self.poses.partition_point(|q| q.stamp_ns <= p.stamp_ns);
        if at > 0 && self.poses[at - 1].stamp_ns == p.stamp_ns {
            self.poses[at - 1] = p;
            return;
        }
        if self.poses.len() >= self.capacity {
            if at == 0 {
                return; // older than everything kept
            }
            self.poses.pop_front();
            self.poses.insert(at - 1, p);
        } else {
            self.poses.insert(at, p);
        }
    }

    /// Poses held.
    pub fn len(&self) -> usize {
        self.poses.len()
    }

    /// Whether no pose has been received.
    pub fn is_empty(&self) -> bool {
        self.poses.is_empty()
    }

    /// The newest pose.
    pub fn newest(&self) -> Option<StampedPose> {
        self.poses.back().copied()
    }

    /// The pose at host time `t_ns`: interpolated between the poses around it, else the nearest
    /// one held (never extrapolated), stale when that is further than the allowed age.
    pub fn at(&self, t_ns: u64) -> PoseAt {
        let (Some(first), Some(last)) = (self.poses.front(), self.poses.back()) else {
            return PoseAt {
                pose: Rigid::IDENTITY,
                stale: false,
                none: true,
                across_jump: false,
            };
        };
        if t_ns <= first.stamp_ns {
            return PoseAt {
                pose: first.pose,
                stale: first.stamp_ns - t_ns > self.max_age_ns,
                none: false,
                across_jump: false,
            };
        }
        if t_ns >= last.stamp_ns {
            return PoseAt {
                pose: last.pose,
                stale: t_ns - last.stamp_ns > self.max_age_ns,
                none: false,
                across_jump: false,
            };
        }
        let i = self.poses.partition_point(|q| q.stamp_ns <= t_ns);
        let (a, b) = (&self.poses[i - 1], &self.poses[i]);
        // A gap wider than twice the age limit between the two poses: the middle is a guess.
        let gap = b.stamp_ns - a.stamp_ns;
        let mut pose = self.interpolated(t_ns);
        let mut across_jump = t_ns > a.stamp_ns
            && crate::pose_smoothing::beyond_reach(
                (b.pose.translation - a.pose.translation).length(),
                gap as f64 * 1e-9,
            );
        if self.smooth_half_ns > 0 {
            let from = self
                .poses
                .partition_point(|q| q.stamp_ns + self.smooth_half_ns < t_ns);
            let window = self.poses.range(from..).copied();
            if let Some(s) =
                crate::pose_smoothing::smoothed(window, t_ns, self.smooth_half_ns, |t| {
                    self.interpolated(t)
                })
            {
                pose = s;
                across_jump = false;
            }
        }
        PoseAt {
            pose,
            stale: gap > 2 * self.max_age_ns,
            none: false,
            across_jump,
        }
    }

    /// The pose interpolated between the two around `t_ns` (held beyond the ends); the track is
    /// not empty.
    fn interpolated(&self, t_ns: u64) -> Rigid {
        let (first, last) = (self.poses[0], self.poses[self.poses.len() - 1]);
        if t_ns <= first.stamp_ns {
            return first.pose;
        }
        if t_ns >= last.stamp_ns {
            return last.pose;
        }
        let i = self.poses.partition_point(|q| q.stamp_ns <= t_ns);
        let (a, b) = (&self.poses[i - 1], &self.poses[i]);
        let f = (t_ns - a.stamp_ns) as f64 / (b.stamp_ns - a.stamp_ns) as f64;
        a.pose.lerp(&b.pose, f)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: DVec3, b: DVec3, tol: f64) -> bool {
        (a - b).length() <= tol
    }

    #[test]
    fn the_chain_matches_sick_sims_scanner_formula() {
        // sick-sim: origin = position + Rz(yaw)·Ry(φ)·mount_offset; dir = Rz(yaw)·Ry(φ)·(cos θ, sin θ, 0).
        let p = MountParams {
            tilt_axis_position: [1.0, 2.0, 3.0],
            tilt_axis_rpy_deg: [0.0, 0.0, 30.0],
            tilt_axis_quaternion: None,
            lidar_position: [0.05, 0.0, 0.1],
            lidar_rpy_deg: [0.0; 3],
        };
        let m = Mount::new(&p);
        for (theta, tilt, r) in [(0.3f64, 0.2f64, 10.0), (-1.2, -0.1, 3.5), (2.0, 0.5, 0.7)] {
            let rot = DMat3::from_rotation_z(30f64.to_radians()) * DMat3::from_rotation_y(tilt);
            let o = DVec3::new(1.0, 2.0, 3.0) + rot * DVec3::new(0.05, 0.0, 0.1);
            let want = o + rot * DVec3::new(theta.cos(), theta.sin(), 0.0) * r;
            let got = m.to_vehicle(r, theta.cos(), theta.sin(), tilt);
            assert!(close(got, want, 1e-12), "{got} vs {want}");
            assert!(close(m.origin_in_vehicle(tilt), o, 1e-12));
        }
        // Nose down: a beam straight ahead at φ = 10° descends.
        let ahead = m.to_vehicle(10.0, 1.0, 0.0, 10f64.to_radians()) - m.origin_in_vehicle(0.1745);
        assert!(ahead.z < -1.7 && ahead.z > -1.8, "{ahead}");
    }

    #[test]
    fn rpy_is_yaw_after_pitch_after_roll() {
        let q = rpy_deg([90.0, 0.0, 90.0]);
        // Roll 90° takes y to z; yaw 90° then leaves z alone and takes x to y.
        assert!(close(q * DVec3::Y, DVec3::Z, 1e-12));
        assert!(close(q * DVec3::X, DVec3::Y, 1e-12));
    }

    #[test]
    fn a_quaternion_that_is_no_rotation_is_rejected() {
        let p = MountParams {
            tilt_axis_quaternion: Some([0.0, 0.0, 0.0, 2.0]),
            ..MountParams::default()
        };
        let v = p.validate();
        assert_eq!(v.len(), 1);
        assert!(v[0].1.contains("not a rotation"), "{v:?}");
        let ok = MountParams {
            tilt_axis_quaternion: Some([0.0, 0.0, 0.6, 0.8]),
            ..MountParams::default()
        };
        assert!(ok.validate().is_empty());
    }

    #[test]
    fn poses_interpolate_hold_and_go_stale() {
        let mut t = PoseTrack::new(4, 0.2);
        assert!(t.at(5).none);
        let pose = |x: f64, yaw_deg: f64| Rigid {
            rotation: DQuat::from_rotation_z(yaw_deg.to_radians()),
            translation: DVec3::new(x, 0.0, 0.0),
        };
        t.push(StampedPose {
            stamp_ns: 1_000_000_000,
            pose: pose(0.0, 0.0),
        });
        t.push(StampedPose {
            stamp_ns: 1_100_000_000,
            pose: pose(1.0, 20.0),
        });
        let mid = t.at(1_050_000_000);
        assert!(!mid.stale && !mid.none);
        assert!(close(
            mid.pose.translation,
            DVec3::new(0.5, 0.0, 0.0),
            1e-12
        ));
        assert!(
            (mid.pose
                .rotation
                .to_euler(glam::EulerRot::ZYX)
                .0
                .to_degrees()
                - 10.0)
                .abs()
                < 1e-9
        );
        // Held past the newest, stale beyond the age limit.
        assert!(!t.at(1_250_000_000).stale);
        let late = t.at(1_400_000_000);
        assert!(late.stale && late.pose == pose(1.0, 20.0));
        // Out of order and over capacity: the track stays bounded and sorted.
        for (i, ns) in [
            1_050_000_000u64,
            900_000_000,
            1_200_000_000,
            800_000_000,
            1_300_000_000,
        ]
        .into_iter()
        .enumerate()
        {
            t.push(StampedPose {
                stamp_ns: ns,
                pose: pose(i as f64, 0.0),
            });
            assert!(t.len() <= 4);
        }
        let stamps: Vec<u64> = t.poses.iter().map(|p| p.stamp_ns).collect();
        assert!(stamps.windows(2).all(|w| w[0] < w[1]), "{stamps:?}");
        assert_eq!(stamps.last(), Some(&1_300_000_000));
    }

    #[test]
    fn a_repeated_stamp_replaces_and_the_edges_go_stale_by_distance() {
        let mut t = PoseTrack::new(8, 0.2);
        assert!(t.is_empty());
        let at_x = |x: f64| Rigid {
            rotation: DQuat::IDENTITY,
            translation: DVec3::new(x, 0.0, 0.0),
        };
        for (ns, x) in [
            (2_000_000_000, 1.0),
            (3_000_000_000, 2.0),
            (2_000_000_000, 5.0),
        ] {
            t.push(StampedPose {
                stamp_ns: ns,
                pose: at_x(x),
            });
        }
        // The second pose at 2 s replaced the first: two poses, and 2 s gives the newer one.
        assert!(!t.is_empty());
        assert_eq!(t.len(), 2);
        assert_eq!(t.at(2_000_000_000).pose, at_x(5.0));
        // Before the oldest: held, stale only beyond the age limit (measured back from it).
        let early = t.at(1_900_000_000);
        assert!(!early.stale && !early.none && early.pose == at_x(5.0));
        assert!(t.at(1_700_000_000).stale);
        // Between two poses a whole second apart (> 2 × 0.2 s): interpolated, but a guess.
        let mid = t.at(2_500_000_000);
        assert!(mid.stale && close(mid.pose.translation, DVec3::new(3.5, 0.0, 0.0), 1e-12));
        assert_eq!(t.newest().map(|p| p.stamp_ns), Some(3_000_000_000));
    }

    #[test]
    fn compose_and_inverse_undo_each_other() {
        let a = Rigid {
            rotation: rpy_deg([10.0, -20.0, 130.0]),
            translation: DVec3::new(3.0, -1.0, 2.0),
        };
        let b = Rigid {
            rotation: rpy_deg([0.0, 5.0, -40.0]),
            translation: DVec3::new(-0.5, 0.25, 1.0),
        };
        let p = DVec3::new(0.3, 0.7, -1.1);
        assert!(close(a.compose(&b).apply(p), a.apply(b.apply(p)), 1e-12));
        assert!(close(a.inverse().apply(a.apply(p)), p, 1e-12));
    }
}
