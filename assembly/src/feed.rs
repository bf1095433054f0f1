//! A scan line (the `SCAN_LINES` payload) and a vehicle pose (`VEHICLE_POSE`) as the scorer takes
//! them.

use scorer::incremental::{Echo, LineMeta};
use shm_types::{Beam, ScanLineHeader, line_flags};

/// The scorer's view of a line's header.
pub fn line_meta(h: &ScanLineHeader) -> LineMeta {
    LineMeta {
        sweep_id: h.sweep_id,
        first_beam_ns: h.first_beam_ns,
        beam_interval_ns: h.beam_interval_ns,
        start_angle_rad: f64::from(h.start_angle_rad),
        step_rad: f64::from(h.step_rad),
        beam_count: h.beam_count as usize,
        echo_count: h.echo_count.max(1) as usize,
        ends_sweep: h.flags & (line_flags::TILT_REVERSAL | line_flags::SWEEP_END) != 0,
    }
}

/// The line's echoes, into `out` (cleared first).
pub fn echoes(beams: &[Beam], out: &mut Vec<Echo>) {
    out.clear();
    out.extend(beams.iter().map(|b| Echo {
        range_m: b.range_m,
        tilt_rad: b.tilt_rad,
        rssi: b.rssi,
    }));
}

/// A published vehicle pose as the scorer's pose gate takes it.
pub fn pose_input(p: &shm_types::VehiclePose) -> scorer::pose_gate::PoseInput {
    scorer::pose_gate::PoseInput {
        stamp_ns: p.stamp_ns,
        position: p.position,
        orientation: p.orientation,
        valid: p.flags & shm_types::pose_flags::VALID != 0,
    }
}
