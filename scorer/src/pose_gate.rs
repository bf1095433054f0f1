//! Vehicle poses are input from another process, and are checked like any input: a pose that
//! could poison the cloud is refused and counted, never placed.
//!
//! Refused:
//! - not flagged valid by its publisher, or with a field that is not finite;
//! - an orientation quaternion further than [`UNIT_TOLERANCE`] from unit length (a pose made by
//!   adding quaternions, or a garbled one; within it, it is normalised);
//! - a stamp at or before the newest pose accepted (a repeat, or time going backwards: the track
//!   interpolates between poses in time order, and a late one would bend the path behind it);
//! - a stamp more than [`FUTURE_SLACK_NS`] ahead of the host clock (a wrong clock would make every
//!   beam interpolate towards a place the machine has not reached).
//!
//! A position jump (a GNSS fix after dead reckoning: a step further than a machine moves) is a
//! valid pose: the cloud starts over where it lands (`scorer::incremental`, counted as a rebase),
//! and a publisher that goes silent leaves the last pose held and flagged stale
//! (`scorer::geometry::PoseTrack`).

use crate::geometry::{Rigid, StampedPose};
use glam::{DQuat, DVec3};

/// How far from 1 a quaternion's length may be, and still be normalised and used.
pub const UNIT_TOLERANCE: f64 = 1e-3;

/// How far ahead of the host clock a pose may be stamped, ns: publishers on the same host share
/// CLOCK_MONOTONIC, so more than this is a wrong clock.
pub const FUTURE_SLACK_NS: u64 = 500_000_000;

/// Why a pose was refused.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PoseRejected {
    /// Its publisher did not flag it valid.
    NotValid,
    /// A position or orientation field is NaN or infinite.
    NotFinite,
    /// The quaternion's length is off 1 by more than [`UNIT_TOLERANCE`].
    NotUnit,
    /// Stamped at the newest accepted pose's time.
    Repeated,
    /// Stamped before the newest accepted pose.
    Backwards,
    /// Stamped more than [`FUTURE_SLACK_NS`] ahead of the host clock.
    Future,
}

impl PoseRejected {
    /// A refusal of the pose's content (else of its stamp).
    pub fn is_content(self) -> bool {
        matches!(self, Self::NotValid | Self::NotFinite | Self::NotUnit)
    }
}

impl std::fmt::Display for PoseRejected {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Self::NotValid => "not flagged valid",
            Self::NotFinite => "a field is not finite",
            Self::NotUnit => "its quaternion is not of unit length",
            Self::Repeated => "its stamp repeats the newest pose's",
            Self::Backwards => "its stamp is older than the newest pose's",
            Self::Future => "its stamp lies ahead of the host clock",
        })
    }
}

/// One pose as published.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PoseInput {
    /// Host CLOCK_MONOTONIC, ns.
    pub stamp_ns: u64,
    /// Vehicle origin, world frame, m.
    pub position: [f64; 3],
    /// Vehicle → world rotation, x y z w.
    pub orientation: [f64; 4],
    /// The publisher flagged it valid.
    pub valid: bool,
}

/// Counts of what the gate let through and refused.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct PoseCounters {
    /// Poses accepted.
    pub accepted: u64,
    /// Refused for their content (not valid, not finite, not unit).
    pub rejected_content: u64,
    /// Refused for their stamp (repeated, backwards, in the future).
    pub rejected_stamp: u64,
}

/// The gate: the newest accepted stamp, and the counts.
#[derive(Debug, Clone, Default)]
pub struct PoseGate {
    newest_ns: Option<u64>,
    counters: PoseCounters,
}

impl PoseGate {
    /// A gate that has seen nothing.
    pub fn new() -> Self {
        Self::default()
    }

    /// The counts so far.
    pub fn counters(&self) -> PoseCounters {
        self.counters
    }

    /// Checks one pose arriving at host time `now_ns`: the pose to use, or why not.
    pub fn check(&mut self, p: &PoseInput, now_ns: u64) -> Result<StampedPose, PoseRejected> {
        let r = self.judge(p, now_ns);
        match &r {
            Ok(s) => {
                self.newest_ns = Some(s.stamp_ns);
                self.counters.accepted += 1;
            }
            Err(e) if e.is_content() => self.counters.rejected_content += 1,
            Err(_) => self.counters.rejected_stamp += 1,
        }
        r
    }

    fn judge(&self, p: &PoseInput, now_ns: u64) -> Result<StampedPose, PoseRejected> {
        if !p.valid {
            return Err(PoseRejected::NotValid);
        }
        let [x, y, z, w] = p.orientation;
        let q = DQuat::from_xyzw(x, y, z, w);
        let t = DVec3::from(p.position);
        if !(q.is_finite() && t.is_finite()) {
            return Err(PoseRejected::NotFinite);
        }
        if (q.length() - 1.0).abs() > UNIT_TOLERANCE {
            return Err(PoseRejected::NotUnit);
        }
        match self.newest_ns {
            Some(n) if p.stamp_ns == n => return Err(PoseRejected::Repeated),
            Some(n) if p.stamp_ns < n => return Err(PoseRejected::Backwards),
            _ => {}
        }
        if p.stamp_ns > now_ns.saturating_add(FUTURE_SLACK_NS) {
            return Err(PoseRejected::Future);
        }
        Ok(StampedPose {
            stamp_ns: p.stamp_ns,
            pose: Rigid {
                rotation: q.normalize(),
                translation: t,
            },
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const NOW: u64 = 1_000_000_000_000;

    fn good(stamp_ns: u64) -> PoseInput {
        let q = DQuat::from_rotation_z(0.3);
        PoseInput {
            stamp_ns,
            position: [512_345.6, 6_543_210.9, 120.0],
            orientation: [q.x, q.y, q.z, q.w],
            valid: true,
        }
    }

    #[test]
    fn each_bad_pose_is_refused_for_its_reason_and_counted() {
        let mut g = PoseGate::new();
        let ok = g.check(&good(NOW - 10), NOW).expect("a good pose");
        assert_eq!(ok.stamp_ns, NOW - 10);
        assert!((ok.pose.translation - DVec3::new(512_345.6, 6_543_210.9, 120.0)).length() == 0.0);
        let cases: [(PoseInput, PoseRejected); 8] = [
            (
                PoseInput {
                    valid: false,
                    ..good(NOW)
                },
                PoseRejected::NotValid,
            ),
            (
                PoseInput {
                    position: [f64::NAN, 0.0, 0.0],
                    ..good(NOW)
                },
                PoseRejected::NotFinite,
            ),
            (
                PoseInput {
                    position: [0.0, f64::INFINITY, 0.0],
                    ..good(NOW)
                },
                PoseRejected::NotFinite,
            ),
            (
                PoseInput {
                    orientation: [0.0, 0.0, f64::NAN, 1.0],
                    ..good(NOW)
                },
                PoseRejected::NotFinite,
            ),
            (
                PoseInput {
                    orientation: [0.0, 0.0, 0.1, 1.0],
                    ..good(NOW)
                },
                PoseRejected::NotUnit,
            ),
            (good(NOW - 10), PoseRejected::Repeated),
            (good(NOW - 11), PoseRejected::Backwards),
            (good(NOW + 3_000_000_000), PoseRejected::Future),
        ];
        for (p, why) in cases {
            assert_eq!(g.check(&p, NOW), Err(why), "{p:?}");
        }
        assert_eq!(
            g.counters(),
            PoseCounters {
                accepted: 1,
                rejected_content: 5,
                rejected_stamp: 3
            }
        );
        // Nothing refused moved the newest stamp: the next good pose is taken.
        assert!(g.check(&good(NOW - 5), NOW).is_ok());
        // A little ahead of the clock (two processes reading it microseconds apart): taken.
        assert!(g.check(&good(NOW + FUTURE_SLACK_NS / 2), NOW).is_ok());
    }

    #[test]
    fn a_nearly_unit_quaternion_is_normalised() {
        let mut g = PoseGate::new();
        let p = PoseInput {
            orientation: [0.0, 0.0, 0.0, 1.0 + 0.5 * UNIT_TOLERANCE],
            ..good(NOW)
        };
        let s = g.check(&p, NOW).expect("within the tolerance");
        assert!((s.pose.rotation.length() - 1.0).abs() < 1e-15);
    }
}
