//! A scored sweep on the wire: the candidate message and the scored cloud's points, as the daemon
//! publishes them and a replay of a recording rebuilds them.

use pilepose_config::Scorer as ScorerParams;
use scorer::features::Class;
use scorer::incremental::SweepOutput;
use scorer::params::Method;
use scorer::pose_gate::PoseCounters;
use shm_types::{
    AttackCandidate, AttackCandidates, MAX_CANDIDATES, ScoredCloudHeader, ScoredPoint,
    candidate_flags, method, point_class,
};

/// The ranking method's code on the wire.
pub fn method_code(m: Method) -> u32 {
    match m {
        Method::A => method::A,
        Method::ADiscrete => method::A_DISCRETE,
        Method::B => method::B,
        Method::C => method::C,
        Method::D => method::D,
        Method::Fill => method::FILL,
    }
}

/// Counters the thread keeps beside the scorer's own.
#[derive(Debug, Clone, Copy, Default)]
pub struct Counters {
    /// Scan lines missed (the subscriber's queue overflowed).
    pub lines_missed: u64,
    /// What the vehicle-pose gate let through and refused.
    pub poses: PoseCounters,
    /// A pose was refused since the last candidates were published.
    pub pose_refused: bool,
}

/// The candidate message of a scored sweep.
pub fn message(
    out: &SweepOutput,
    params: &ScorerParams,
    counters: &Counters,
    last_line_ns: u64,
) -> AttackCandidates {
    let r = &out.result;
    let mut flags = 0;
    if r.piles == 0 {
        flags |= candidate_flags::NO_PILE;
    }
    if out.choice.held {
        flags |= candidate_flags::HELD;
    }
    if out.choice.new {
        flags |= candidate_flags::NEW_CHOICE;
    }
    if out.choice.unseen {
        flags |= candidate_flags::CHOSEN_UNSEEN;
    }
    if out.choice.gone {
        flags |= candidate_flags::CHOSEN_GONE;
    }
    if out.stale_pose {
        flags |= candidate_flags::STALE_POSE;
    }
    if out.no_pose {
        flags |= candidate_flags::NO_POSE;
    }
    if r.ground.is_none() {
        flags |= candidate_flags::NO_GROUND;
    }
    if out.cut {
        flags |= candidate_flags::CUT;
    }
    if out.rebased {
        flags |= candidate_flags::REBASED;
    }
    if counters.pose_refused {
        flags |= candidate_flags::BAD_POSE;
    }
    let reg = &out.registration;
    if reg.degenerate {
        flags |= candidate_flags::REGISTRATION_HELD;
    }
    let mut candidates = [AttackCandidate::default(); MAX_CANDIDATES];
    for (slot, &i) in candidates.iter_mut().zip(&out.top) {
        let c = &r.candidates[i];
        *slot = AttackCandidate {
            position: c.position.to_array(),
            heading_rad: c.heading,
            score: c.score as f32,
            volume_m3: c.q.volume as f32,
            quantities: c.q.paper().map(|v| v as f32),
            coverage: c.q.coverage as f32,
            reserved: 0,
        };
    }
    let n = r.frame.plane.normal;
    AttackCandidates {
        sweep_id: out.sweep_id,
        sweep_start_ns: out.first_ns,
        sweep_end_ns: out.last_ns,
        last_line_ns,
        published_ns: 0,
        ground_normal: n.to_array(),
        ground_offset: r.frame.plane.offset,
        cloud_evictions: out.cloud.evicted,
        sweeps_scored: 0,
        lines_missed: counters.lines_missed,
        cloud_origin: out.local.origin.to_array(),
        cloud_rebases: out.cloud.rebases,
        cloud_out_of_range: out.cloud.out_of_range,
        mixed_pixels: out.mixed_pixels,
        poses_accepted: counters.poses.accepted,
        poses_rejected_content: counters.poses.rejected_content,
        poses_rejected_stamp: counters.poses.rejected_stamp,
        registration_translation: reg.correction.translation.to_array(),
        registration_yaw_rad: reg.correction.heading(),
        registration_chunks: reg.chunks,
        registration_held_chunks: reg.degenerate_chunks,
        pile_volume_m3: r.pile_volume as f32,
        lines: out.lines,
        cloud_points: out.voxels as u32,
        pile_points: r.counts[Class::Pile as usize] as u32,
        ground_points: r.counts[Class::Ground as usize] as u32,
        piles: r.piles as u32,
        count: out.top.len().min(MAX_CANDIDATES) as u32,
        chosen: out.chosen.map_or(-1, |c| c as i32),
        chosen_track: out.choice.track,
        flags,
        method: method_code(params.ranking.weights.main()),
        reserved: 0,
        candidates,
    }
}

// The scored cloud's class codes are the scorer's own.
const _: () = assert!(
    Class::Unknown as u8 == point_class::UNKNOWN
        && Class::Ground as u8 == point_class::GROUND
        && Class::Pile as u8 == point_class::PILE
        && Class::Wall as u8 == point_class::WALL
        && Class::Fragment as u8 == point_class::FRAGMENT
        && Class::Ramp as u8 == point_class::RAMP
);

/// The scored cloud's header: the sweep, its stamps, the cloud's local origin.
pub fn cloud_header(out: &SweepOutput, last_line_ns: u64, published_ns: u64) -> ScoredCloudHeader {
    ScoredCloudHeader {
        sweep_id: out.sweep_id,
        last_line_ns,
        published_ns,
        origin: out.local.origin.to_array(),
        count: out.points.len() as u32,
        reserved: 0,
    }
}

/// Point `i` of the scored cloud: its offset from the local origin (f32 keeps millimetres there,
/// wherever the site is), its class and its pile cluster.
pub fn cloud_point(out: &SweepOutput, i: usize) -> ScoredPoint {
    let r = &out.result;
    ScoredPoint {
        offset: out.points.get(i).map_or([0.0; 3], |p| {
            (p.position - out.local.origin).as_vec3().to_array()
        }),
        cluster: r
            .clusters
            .get(i)
            .copied()
            .flatten()
            .unwrap_or(point_class::NO_CLUSTER),
        class: r.classes.get(i).map_or(point_class::UNKNOWN, |&c| c as u8),
        reserved: [0; 3],
    }
}
