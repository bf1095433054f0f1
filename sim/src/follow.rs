//! A machine someone else drives: the poses another process publishes on `VEHICLE_POSE` (a
//! planner, a teleoperation console, a vehicle simulator), kept as a track the scanner rides on.
//! Each beam fires from where the track says the machine was at its time, so a planner that drives
//! towards the chosen attack pose sees the pile from where it went, and the daemon registers those
//! scans with the very poses the planner published.

use glam::DVec3;
use std::collections::VecDeque;
use std::sync::{Arc, Mutex};

/// Poses older than this behind the newest are dropped: a sweep takes about 2 s, and no beam is
/// generated for a time further back than one scan.
const KEEP_NS: u64 = 5_000_000_000;

/// One pose of the track, in the scene frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackPose {
    /// CLOCK_MONOTONIC ns the pose holds for.
    pub stamp_ns: u64,
    /// The vehicle frame's origin, scene frame, m.
    pub position: DVec3,
    /// Heading about the scene's z, rad.
    pub yaw: f64,
}

/// The shared track: the pose reader pushes, the scan generator reads.
#[derive(Debug, Clone, Default)]
pub struct PoseTrack {
    poses: Arc<Mutex<VecDeque<TrackPose>>>,
}

impl PoseTrack {
    /// An empty track: until the first pose, the machine stands at the scene's origin.
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds a pose. One older than the newest (a publisher restarted, or two of them) is dropped:
    /// the track only goes forward in time.
    pub fn push(&self, pose: TrackPose) -> bool {
        let mut poses = self.poses.lock().unwrap_or_else(|e| e.into_inner());
        if poses
            .back()
            .is_some_and(|last| pose.stamp_ns <= last.stamp_ns)
        {
            return false;
        }
        while poses
            .front()
            .is_some_and(|first| pose.stamp_ns - first.stamp_ns > KEEP_NS)
        {
            poses.pop_front();
        }
        poses.push_back(pose);
        true
    }

    /// Poses held.
    pub fn len(&self) -> usize {
        self.poses.lock().unwrap_or_else(|e| e.into_inner()).len()
    }

    /// Whether no pose came yet.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Where the machine was at `stamp_ns`: interpolated between the poses around it (the heading
    /// along the shorter way round), held at the first before it and at the last after it (a
    /// planner that stops publishing leaves its machine standing). `None` before any pose.
    pub fn at(&self, stamp_ns: u64) -> Option<(DVec3, f64)> {
        let poses = self.poses.lock().unwrap_or_else(|e| e.into_inner());
        let after = poses.partition_point(|p| p.stamp_ns <= stamp_ns);
        let (a, b) = match (after.checked_sub(1).map(|i| poses[i]), poses.get(after)) {
            (None, None) => return None,
            (Some(a), None) => return Some((a.position, a.yaw)),
            (None, Some(b)) => return Some((b.position, b.yaw)),
            (Some(a), Some(b)) => (a, b),
        };
        let f = (stamp_ns - a.stamp_ns) as f64 / (b.stamp_ns - a.stamp_ns) as f64;
        let turn = (b.yaw - a.yaw + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU)
            - std::f64::consts::PI;
        Some((a.position.lerp(b.position, f), a.yaw + turn * f))
    }
}

/// The heading about z of a unit quaternion `[x, y, z, w]` (the machine's yaw; roll and pitch
/// are the ground's, which the scene already has).
pub fn yaw_of(q: [f64; 4]) -> f64 {
    let [x, y, z, w] = q;
    (2.0 * (w * z + x * y)).atan2(1.0 - 2.0 * (y * y + z * z))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pose(stamp_ns: u64, x: f64, yaw: f64) -> TrackPose {
        TrackPose {
            stamp_ns,
            position: DVec3::new(x, 0.0, 0.0),
            yaw,
        }
    }

    #[test]
    fn the_track_interpolates_between_poses_and_holds_at_its_ends() {
        let track = PoseTrack::new();
        assert_eq!(track.at(5), None);
        assert!(track.push(pose(1_000, 0.0, 0.0)));
        assert!(track.push(pose(2_000, 1.0, 0.2)));
        assert!(!track.push(pose(1_500, 9.0, 0.0)), "a pose back in time");
        let (p, yaw) = track.at(1_250).unwrap();
        assert!((p.x - 0.25).abs() < 1e-12 && (yaw - 0.05).abs() < 1e-12);
        assert_eq!(track.at(500).unwrap().0.x, 0.0);
        assert_eq!(track.at(9_000).unwrap().0.x, 1.0);
        assert_eq!(track.len(), 2);
    }

    #[test]
    fn the_heading_turns_the_short_way_across_pi() {
        let track = PoseTrack::new();
        track.push(pose(0, 0.0, 3.0));
        track.push(pose(100, 0.0, -3.0));
        let (_, yaw) = track.at(50).unwrap();
        // Half-way from 3.0 to −3.0 through π, not through 0.
        assert!((yaw - std::f64::consts::PI).abs() < 1e-9, "{yaw}");
    }

    #[test]
    fn old_poses_are_dropped() {
        let track = PoseTrack::new();
        for i in 0..400u64 {
            track.push(pose(i * 20_000_000, i as f64, 0.0));
        }
        assert_eq!(track.len(), 251);
    }

    #[test]
    fn the_scanner_rides_on_the_followed_track() {
        use crate::device::DeviceModel;
        use crate::scanner::{ScanGenerator, ScannerConfig};
        use crate::scene::Scene;
        let scene = Scene::builtin("cone").unwrap();
        let mut g = ScanGenerator::new(
            DeviceModel::parse("lms111").unwrap(),
            &scene,
            ScannerConfig::default(),
            1,
        );
        let (o0, d0) = g.beam_at(0.3, 0.1, 1.0);
        let track = PoseTrack::new();
        let origin_ns = 7_000_000_000;
        g.follow = Some((track.clone(), origin_ns));
        // No pose yet: the machine stands at the scene's origin.
        assert_eq!(g.beam_at(0.3, 0.1, 1.0), (o0, d0));
        // At sim second 1 the planner has it 2 m along y, turned 90°.
        track.push(TrackPose {
            stamp_ns: origin_ns + 1_000_000_000,
            position: DVec3::new(0.0, 2.0, 0.0),
            yaw: std::f64::consts::FRAC_PI_2,
        });
        let (o, d) = g.beam_at(0.3, 0.1, 1.0);
        let turned = glam::DMat3::from_rotation_z(std::f64::consts::FRAC_PI_2);
        assert!(
            (o - (DVec3::new(0.0, 2.0, 0.0) + turned * o0)).length() < 1e-9,
            "{o}"
        );
        assert!((d - turned * d0).length() < 1e-12);
    }

    #[test]
    fn the_yaw_of_a_quaternion_about_z() {
        for yaw in [-3.0, -1.0, 0.0, 0.5, 2.9] {
            let q = glam::DQuat::from_rotation_z(yaw);
            assert!((yaw_of([q.x, q.y, q.z, q.w]) - yaw).abs() < 1e-12);
        }
    }
}
