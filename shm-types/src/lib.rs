//! # shm-types
//!
//! The wire contract between pilepose processes: `#[repr(C)]` iceoryx2 payloads and the names of the
//! services that carry them. Any process built from this crate (the daemon, `pose-watch`, the machine's
//! planner, a logger) can publish or subscribe.
//!
//! Rules every type here keeps:
//! - `#[repr(C)]`, `Copy`, no pointers, no heap types, no `Drop` (iceoryx2 cannot run destructors of
//!   samples other processes may still read);
//! - a versioned type name (`pilepose::ScanLineHeader.v1`): change the layout, bump the version, and a
//!   mixed deployment fails loudly with `IncompatibleTypes` instead of misreading;
//! - a compile-time size check, so a layout change cannot slip in unnoticed;
//! - every field says its unit and frame.
//!
//! Times: `*_ns` fields are host **CLOCK_MONOTONIC** nanoseconds ([`monotonic_ns`]), comparable across
//! processes on one machine; `*_us` fields are the lidar's own clock (µs since its power-up, unwrapped
//! to 64 bits by the driver). Angles are radians. Lengths are metres.
//!
//! Frames: the **lidar frame** has x forward (device angle 90°), y left, z up; beam angle θ is measured
//! in its xy plane from x towards y. The **tilt frame** rotates the lidar frame about its y axis by the
//! tilt φ; φ > 0 pitches the lidar's nose down. The **vehicle frame** is the machine's, as its
//! localisation defines it; the **world frame** is the site's.

use iceoryx2::prelude::ZeroCopySend;

/// Service names, all under `pilepose/v1/`.
pub mod services {
    /// [`ScanLineHeader`](crate::ScanLineHeader) + `[Beam]`: every scan line with per-beam tilt.
    pub const SCAN_LINES: &str = "pilepose/v1/lidar/scan-lines";
    /// [`TiltSample`](crate::TiltSample): every tilt reading.
    pub const TILT: &str = "pilepose/v1/tilt/samples";
    /// [`VehiclePose`](crate::VehiclePose): input, published by the machine's localisation.
    pub const VEHICLE_POSE: &str = "pilepose/v1/vehicle/pose";
    /// [`AttackCandidates`](crate::AttackCandidates): the top attack poses, once per sweep.
    pub const CANDIDATES: &str = "pilepose/v1/scorer/candidates";
    /// [`DaemonStatus`](crate::DaemonStatus): the daemon's state and counters, at least once a second.
    pub const STATUS: &str = "pilepose/v1/daemon/status";
    /// [`ScoredCloudHeader`](crate::ScoredCloudHeader) + `[ScoredPoint]`: the cloud each sweep was
    /// scored on, every point with its class, once per sweep (what a viewer or a recorder shows).
    pub const CLOUD: &str = "pilepose/v1/scorer/cloud";
}

/// Beams a scan line may carry: 5 echoes of a 1141-beam LMS5xx scan (0.1667°).
pub const MAX_BEAMS_PER_LINE: usize = 1141 * 5;

/// Host CLOCK_MONOTONIC in nanoseconds: the clock of every `*_ns` field.
pub fn monotonic_ns() -> u64 {
    let t = rustix::time::clock_gettime(rustix::time::ClockId::Monotonic);
    t.tv_sec as u64 * 1_000_000_000 + t.tv_nsec as u64
}

/// Scan-line flags.
pub mod line_flags {
    /// Scan-counter gap before this line (see `scans_lost_before`).
    pub const GAP_BEFORE: u32 = 1 << 0;
    /// The tilt reversed during this line.
    pub const TILT_REVERSAL: u32 = 1 << 1;
    /// Some beams' tilt was extrapolated (no tilt sample after the line in time).
    pub const TILT_EXTRAPOLATED: u32 = 1 << 2;
    /// No tilt source: the fixed mount angle is used.
    pub const TILT_FIXED: u32 = 1 << 3;
    /// First line of a new sweep.
    pub const SWEEP_START: u32 = 1 << 4;
    /// First line after a (re)connect.
    pub const AFTER_RECONNECT: u32 = 1 << 5;
    /// First line after the device restarted (a power cycle, or a restart under an open
    /// connection): its counters and clock started again.
    pub const DEVICE_RESTART: u32 = 1 << 6;
    /// The last line of its sweep: the tilt, known past this line, has reversed by the next
    /// line's first beam (a reversal between two lines, which [`TILT_REVERSAL`] cannot mark). A
    /// scorer ends the sweep here instead of waiting for the next line.
    pub const SWEEP_END: u32 = 1 << 7;
}

/// The user header of every scan-line sample; the payload is `[Beam]` of `beam_count × echo_count`
/// elements, beam-major (all echoes of beam 0, then beam 1…).
#[derive(Debug, Default, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("pilepose::ScanLineHeader.v1")]
#[repr(C)]
pub struct ScanLineHeader {
    /// Host time of beam 0, ns (mapped from the device clock).
    pub first_beam_ns: u64,
    /// Host time between beams, ns.
    pub beam_interval_ns: f64,
    /// Host time the telegram's last byte arrived, ns.
    pub received_ns: u64,
    /// Host time the line was published, ns.
    pub published_ns: u64,
    /// Device µs (unwrapped) of the scan's zero index.
    pub device_start_us: u64,
    /// Device µs (unwrapped) of its transmission.
    pub device_transmit_us: u64,
    /// Sweep this line belongs to (changes at tilt reversals or the configured range).
    pub sweep_id: u64,
    /// Lines published since the daemon started (gaps here mean a subscriber missed some).
    pub sequence: u64,
    /// Device serial number.
    pub serial: u32,
    /// Scan counter from the telegram.
    pub scan_counter: u16,
    /// Telegram counter from the telegram.
    pub telegram_counter: u16,
    /// Angle of beam 0 in the lidar frame, rad (0 = straight ahead, positive towards y).
    pub start_angle_rad: f32,
    /// Angle between beams, rad.
    pub step_rad: f32,
    /// Beams in the line.
    pub beam_count: u32,
    /// Echoes per beam.
    pub echo_count: u32,
    /// Tilt at the first beam, rad.
    pub tilt_first_rad: f32,
    /// Tilt at the last beam, rad.
    pub tilt_last_rad: f32,
    /// Scans the device made that never arrived, just before this one.
    pub scans_lost_before: u32,
    /// [`line_flags`].
    pub flags: u32,
    /// Scan frequency, Hz.
    pub scan_frequency_hz: f32,
    /// Reserved, zero.
    pub reserved: u32,
}

/// One echo of one beam.
#[derive(Debug, Default, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("pilepose::Beam.v1")]
#[repr(C)]
pub struct Beam {
    /// Range, m; 0 = no echo.
    pub range_m: f32,
    /// Tilt when this beam fired, rad.
    pub tilt_rad: f32,
    /// Remission as the device reports it (0 when not enabled).
    pub rssi: u16,
    /// Echo index, 0-based.
    pub echo: u8,
    /// Reserved, zero.
    pub reserved: u8,
}

/// A tilt reading.
#[derive(Debug, Default, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("pilepose::TiltSample.v1")]
#[repr(C)]
pub struct TiltSample {
    /// Host time it was received, ns.
    pub received_ns: u64,
    /// Device µs (unwrapped; the lidar's clock) it was taken at.
    pub device_us: u64,
    /// Tilt, rad (φ > 0: nose down).
    pub angle_rad: f64,
    /// Tilt rate, rad/s, where the source gives it (else 0).
    pub rate_rad_s: f64,
    /// Raw encoder ticks.
    pub ticks: u32,
    /// 0 scan encoder block, 1 UDP datagram.
    pub source: u32,
    /// Sweep the tilt is in.
    pub sweep_id: u64,
}

/// The machine's pose (input, for registration).
#[derive(Debug, Default, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("pilepose::VehiclePose.v1")]
#[repr(C)]
pub struct VehiclePose {
    /// Host time the pose is valid at, ns.
    pub stamp_ns: u64,
    /// Position of the vehicle frame in the world frame, m.
    pub position: [f64; 3],
    /// Orientation as a unit quaternion (x, y, z, w), vehicle → world.
    pub orientation: [f64; 4],
    /// 1σ position uncertainty, m (0: unknown).
    pub position_sigma_m: f32,
    /// [`pose_flags`].
    pub flags: u32,
}

/// Vehicle-pose flags.
pub mod pose_flags {
    /// The pose is valid (poses without it are ignored).
    pub const VALID: u32 = 1 << 0;
}

/// Most candidates in one [`AttackCandidates`].
pub const MAX_CANDIDATES: usize = 16;
/// Quantities per candidate: the paper's eight, in the order of [`quantity`].
pub const QUANTITIES: usize = 8;

/// Where each quantity sits in [`AttackCandidate::quantities`] (Magnusson & Almqvist 2011, §III).
pub mod quantity {
    /// A_C (eq. 1): Σ vᵢ|wᵢ| with clipped partial column volumes, m⁴. Lower: volume nearer the
    /// bucket's centre line.
    pub const AC: usize = 0;
    /// A'_C: Σ hᵢ|wᵢ| over discrete columns, m².
    pub const AC_DISCRETE: usize = 1;
    /// B_C (eq. 2): volume in the two-part bucket placed on the pile's edge, m³.
    pub const BC: usize = 2;
    /// B_S (eq. 3): |V_l − V_r|/(V_l + V_r) of the two-part bucket, 0–1.
    pub const BS: usize = 3;
    /// C_C (eq. 4): V_c / max(V_l', V_r') − 1 over the trajectory's thirds; > 0 convex.
    pub const CC: usize = 4;
    /// C_S (eq. 5): |V_l' − V_r'|/(V_l' + V_r'), 0–1.
    pub const CS: usize = 5;
    /// D_C (eq. 8): −a of the rotated principal quadric, 1/m; > 0 convex across the bucket.
    pub const DC: usize = 6;
    /// D_S (eq. 9): |d|, the face's slope across the bucket.
    pub const DS: usize = 7;
    /// Their names, in order.
    pub const NAMES: [&str; super::QUANTITIES] =
        ["AC", "AC_discrete", "BC", "BS", "CC", "CS", "DC", "DS"];
}

/// One attack pose.
#[derive(Debug, Default, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("pilepose::AttackCandidate.v2")]
#[repr(C)]
pub struct AttackCandidate {
    /// Where the bucket enters: the pile's foot on the ground plane, world frame, m (f64: site
    /// coordinates can be large).
    pub position: [f64; 3],
    /// Heading of the attack into the pile, rad, world frame (0 = +x, positive towards +y).
    pub heading_rad: f64,
    /// Ranking score (higher is better).
    pub score: f32,
    /// Pile volume inside the bucket's trajectory, m³.
    pub volume_m3: f32,
    /// The paper's quantities, indexed by [`quantity`].
    pub quantities: [f32; QUANTITIES],
    /// Observed fraction of the trajectory (0–1).
    pub coverage: f32,
    /// Reserved, zero.
    pub reserved: u32,
}

/// Candidate-set flags.
pub mod candidate_flags {
    /// The scorer is not running: the set is empty on purpose.
    pub const NO_SCORER: u32 = 1 << 0;
    /// No pile found in this sweep.
    pub const NO_PILE: u32 = 1 << 1;
    /// The chosen candidate is held by hysteresis (a better-scoring one is not yet better enough).
    pub const HELD: u32 = 1 << 2;
    /// The chosen candidate is a new choice this sweep.
    pub const NEW_CHOICE: u32 = 1 << 3;
    /// Some beam of the sweep had no vehicle pose within `pose-max-age-s`: the last pose was
    /// held, so the cloud may be smeared.
    pub const STALE_POSE: u32 = 1 << 4;
    /// No vehicle pose was ever received: the vehicle is taken to stand at the world origin.
    pub const NO_POSE: u32 = 1 << 5;
    /// No ground plane was found (the ground fields are the level default).
    pub const NO_GROUND: u32 = 1 << 6;
    /// The sweep was cut by time or by the voxel cap, not by the tilt.
    pub const CUT: u32 = 1 << 7;
    /// The previous choice is gone (scooped out, or out of view).
    pub const CHOSEN_GONE: u32 = 1 << 8;
    /// The cloud started over during this sweep, which is part of one: a first pose that came
    /// late, a position jump (a step further than a machine moves: 2 m plus 20 m/s times the
    /// time between poses), or a point from farther than a site is wide. No choice is made from
    /// it; a previous one is gone (`CHOSEN_GONE`).
    pub const REBASED: u32 = 1 << 9;
    /// A vehicle pose was refused during the sweep (see the `poses_rejected_*` counters).
    pub const BAD_POSE: u32 = 1 << 10;
    /// The registration's last chunk held a direction the geometry did not constrain (flat
    /// ground: x, y and yaw); the correction kept its value there.
    pub const REGISTRATION_HELD: u32 = 1 << 11;
    /// The chosen candidate was not among this sweep's (out of view, or its trajectory seen too
    /// little): it is held from its last sighting, with the quantities measured then, for at
    /// most `hysteresis.unseen-sweeps` sweeps.
    pub const CHOSEN_UNSEEN: u32 = 1 << 12;

    /// Every flag with its name, in bit order.
    pub const ALL: [(u32, &str); 13] = [
        (NO_SCORER, "NO_SCORER"),
        (NO_PILE, "NO_PILE"),
        (HELD, "HELD"),
        (NEW_CHOICE, "NEW_CHOICE"),
        (STALE_POSE, "STALE_POSE"),
        (NO_POSE, "NO_POSE"),
        (NO_GROUND, "NO_GROUND"),
        (CUT, "CUT"),
        (CHOSEN_GONE, "CHOSEN_GONE"),
        (REBASED, "REBASED"),
        (BAD_POSE, "BAD_POSE"),
        (REGISTRATION_HELD, "REGISTRATION_HELD"),
        (CHOSEN_UNSEEN, "CHOSEN_UNSEEN"),
    ];

    /// The names of the flags set in `flags`, in bit order.
    pub fn names(flags: u32) -> Vec<&'static str> {
        ALL.iter()
            .filter(|(bit, _)| flags & bit != 0)
            .map(|(_, n)| *n)
            .collect()
    }
}

/// Ranking method codes in [`AttackCandidates::method`].
pub mod method {
    /// Column moments, clipped.
    pub const A: u32 = 0;
    /// Column moments, discrete.
    pub const A_DISCRETE: u32 = 1;
    /// Two-part bucket.
    pub const B: u32 = 2;
    /// Three-part bucket.
    pub const C: u32 = 3;
    /// Quadric fit.
    pub const D: u32 = 4;
    /// Useful fill (beyond the paper).
    pub const FILL: u32 = 5;

    /// The method's name as the configuration spells it.
    pub fn name(m: u32) -> &'static str {
        match m {
            A => "A",
            A_DISCRETE => "A-discrete",
            B => "B",
            C => "C",
            D => "D",
            FILL => "F",
            _ => "unknown",
        }
    }
}

/// The top candidates of one sweep, the ground plane and the cloud's state.
#[derive(Debug, Default, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("pilepose::AttackCandidates.v5")]
#[repr(C)]
pub struct AttackCandidates {
    /// The sweep they come from.
    pub sweep_id: u64,
    /// Host time of the sweep's first beam, ns.
    pub sweep_start_ns: u64,
    /// Host time of the sweep's last beam, ns.
    pub sweep_end_ns: u64,
    /// Host time the scorer took the sweep's last line, ns (published − this = scoring latency).
    pub last_line_ns: u64,
    /// Host time they were published, ns.
    pub published_ns: u64,
    /// Ground plane n·p = offset: unit normal, world frame, pointing up.
    pub ground_normal: [f64; 3],
    /// Ground plane offset, m.
    pub ground_offset: f64,
    /// Voxels evicted from the rolling cloud since the daemon started.
    pub cloud_evictions: u64,
    /// Sweeps scored since the daemon started.
    pub sweeps_scored: u64,
    /// Scan lines the scorer missed (its queue overflowed) since the daemon started.
    pub lines_missed: u64,
    /// The rolling cloud's local origin, world frame, m (its voxels are relative to it).
    pub cloud_origin: [f64; 3],
    /// Times the cloud started over at a new origin since the daemon started.
    pub cloud_rebases: u64,
    /// Points the cloud could not hold (beyond its grid's reach) since the daemon started.
    pub cloud_out_of_range: u64,
    /// Beams left out as mixed pixels (a range between a silhouette and what is behind it) since
    /// the daemon started.
    pub mixed_pixels: u64,
    /// Vehicle poses accepted since the daemon started.
    pub poses_accepted: u64,
    /// Vehicle poses refused for their content since the daemon started: not flagged valid, a
    /// field not finite, or a quaternion off unit length by more than 1e-3.
    pub poses_rejected_content: u64,
    /// Vehicle poses refused for their stamp since the daemon started: a repeat, older than the
    /// newest pose, or more than 0.5 s ahead of the host clock.
    pub poses_rejected_stamp: u64,
    /// The sweep-to-cloud registration's correction (`[scorer.registration]`), from the world as
    /// the vehicle poses place it to the cloud's world: p_cloud = Rz(yaw)·p + translation, m.
    /// Candidates and the cloud are in the cloud's world; the vehicle there is the correction
    /// applied to its published pose. Zero with registration off.
    pub registration_translation: [f64; 3],
    /// The correction's turn about z, rad.
    pub registration_yaw_rad: f64,
    /// Chunks of lines the registration aligned since the cloud started.
    pub registration_chunks: u64,
    /// Of those, chunks that held a direction (see [`candidate_flags::REGISTRATION_HELD`]).
    pub registration_held_chunks: u64,
    /// Pile volume above the ground plane, m³ (its hidden back filled at the angle of repose).
    pub pile_volume_m3: f32,
    /// Lines in the sweep.
    pub lines: u32,
    /// Points (voxels) in the scored cloud.
    pub cloud_points: u32,
    /// Of which classified pile (in a kept cluster).
    pub pile_points: u32,
    /// Of which ground.
    pub ground_points: u32,
    /// Pile clusters.
    pub piles: u32,
    /// Valid entries in `candidates`.
    pub count: u32,
    /// Index of the chosen one in `candidates`, −1 for none.
    pub chosen: i32,
    /// Identifies the choice; it changes exactly when the choice does.
    pub chosen_track: u32,
    /// [`candidate_flags`].
    pub flags: u32,
    /// The ranking method that weighs most ([`method`]).
    pub method: u32,
    /// Reserved, zero.
    pub reserved: u32,
    /// Best first.
    pub candidates: [AttackCandidate; MAX_CANDIDATES],
}

/// Daemon states.
pub mod daemon_state {
    /// Starting up.
    pub const STARTING: u32 = 0;
    /// Connecting to the lidar.
    pub const CONNECTING: u32 = 1;
    /// Configuring the lidar.
    pub const CONFIGURING: u32 = 2;
    /// Streaming.
    pub const STREAMING: u32 = 3;
    /// Waiting to reconnect.
    pub const BACKOFF: u32 = 4;
    /// Stopping.
    pub const STOPPING: u32 = 5;

    /// A name for a state.
    pub fn name(state: u32) -> &'static str {
        match state {
            STARTING => "starting",
            CONNECTING => "connecting",
            CONFIGURING => "configuring",
            STREAMING => "streaming",
            BACKOFF => "backoff",
            STOPPING => "stopping",
            _ => "unknown",
        }
    }
}

/// Bytes of the last error message kept in [`DaemonStatus`].
pub const ERROR_TEXT_LEN: usize = 160;

/// The daemon's state and counters.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("pilepose::DaemonStatus.v5")]
#[repr(C)]
pub struct DaemonStatus {
    /// Host time, ns.
    pub stamp_ns: u64,
    /// Successful connects.
    pub connects: u64,
    /// Reconnects.
    pub reconnects: u64,
    /// Frames received.
    pub frames: u64,
    /// Checksum errors.
    pub checksum_errors: u64,
    /// Decoder resyncs.
    pub resyncs: u64,
    /// Scans received.
    pub scans: u64,
    /// Scans lost (scan-counter gaps).
    pub scans_lost: u64,
    /// Duplicate scans dropped.
    pub duplicates: u64,
    /// Watchdog trips.
    pub watchdog_trips: u64,
    /// Scan lines published.
    pub lines_published: u64,
    /// Lines that could not be loaned or sent (publisher full).
    pub lines_dropped: u64,
    /// Current sweep.
    pub sweep_id: u64,
    /// Sweeps scored.
    pub sweeps_scored: u64,
    /// Voxels evicted from the rolling cloud.
    pub cloud_evictions: u64,
    /// Voxels in the last scored cloud.
    pub cloud_points: u64,
    /// Times the rolling cloud started over at a new origin.
    pub cloud_rebases: u64,
    /// Points the rolling cloud could not hold (beyond its grid's reach).
    pub cloud_out_of_range: u64,
    /// Beams the scorer left out as mixed pixels.
    pub mixed_pixels: u64,
    /// Vehicle poses the scorer accepted.
    pub poses_accepted: u64,
    /// Vehicle poses refused for their content (see `AttackCandidates`).
    pub poses_rejected_content: u64,
    /// Vehicle poses refused for their stamp (see `AttackCandidates`).
    pub poses_rejected_stamp: u64,
    /// Device restarts seen (the scan counter or the device clock went back; the line after one
    /// carries [`line_flags::DEVICE_RESTART`]).
    pub device_restarts: u64,
    /// Connections that failed or closed while streaming.
    pub disconnects: u64,
    /// Connect attempts that failed (refused, unreachable, timed out).
    pub connect_failures: u64,
    /// `sFA` error answers from the device.
    pub device_errors: u64,
    /// Encoder datagrams accepted (`tilt.source = "udp"`).
    pub tilt_datagrams: u64,
    /// Encoder datagrams dropped because they came from another source than `tilt.udp-source`.
    pub tilt_foreign: u64,
    /// Encoder datagrams from the source that did not decode.
    pub tilt_bad: u64,
    /// Scan rate over the last second, Hz.
    pub scan_rate_hz: f32,
    /// [`daemon_state`].
    pub state: u32,
    /// Bytes used in `last_error`.
    pub last_error_len: u32,
    /// Reserved, zero.
    pub reserved: u32,
    /// The last error, UTF-8, not NUL-terminated.
    pub last_error: [u8; ERROR_TEXT_LEN],
}

impl Default for DaemonStatus {
    fn default() -> Self {
        DaemonStatus {
            stamp_ns: 0,
            connects: 0,
            reconnects: 0,
            frames: 0,
            checksum_errors: 0,
            resyncs: 0,
            scans: 0,
            scans_lost: 0,
            duplicates: 0,
            watchdog_trips: 0,
            lines_published: 0,
            lines_dropped: 0,
            sweep_id: 0,
            sweeps_scored: 0,
            cloud_evictions: 0,
            cloud_points: 0,
            cloud_rebases: 0,
            cloud_out_of_range: 0,
            mixed_pixels: 0,
            poses_accepted: 0,
            poses_rejected_content: 0,
            poses_rejected_stamp: 0,
            device_restarts: 0,
            disconnects: 0,
            connect_failures: 0,
            device_errors: 0,
            tilt_datagrams: 0,
            tilt_foreign: 0,
            tilt_bad: 0,
            scan_rate_hz: 0.0,
            state: daemon_state::STARTING,
            last_error_len: 0,
            reserved: 0,
            last_error: [0; ERROR_TEXT_LEN],
        }
    }
}

impl DaemonStatus {
    /// Sets the last error, cut at a character boundary to fit.
    pub fn set_error(&mut self, text: &str) {
        let mut n = text.len().min(ERROR_TEXT_LEN);
        while !text.is_char_boundary(n) {
            n -= 1;
        }
        self.last_error = [0; ERROR_TEXT_LEN];
        self.last_error[..n].copy_from_slice(&text.as_bytes()[..n]);
        self.last_error_len = n as u32;
    }

    /// The last error.
    pub fn error(&self) -> &str {
        let n = (self.last_error_len as usize).min(ERROR_TEXT_LEN);
        std::str::from_utf8(&self.last_error[..n]).unwrap_or("")
    }
}

/// The user header of a scored-cloud sample; the payload is `[ScoredPoint]` of `count` elements.
#[derive(Debug, Default, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("pilepose::ScoredCloudHeader.v1")]
#[repr(C)]
pub struct ScoredCloudHeader {
    /// The sweep, as in [`AttackCandidates::sweep_id`].
    pub sweep_id: u64,
    /// Host time of the sweep's last scan line, ns.
    pub last_line_ns: u64,
    /// Host time published, ns.
    pub published_ns: u64,
    /// The world point every [`ScoredPoint::offset`] is from, m (the cloud's local origin, so
    /// that f32 offsets keep millimetres at UTM-sized coordinates).
    pub origin: [f64; 3],
    /// Points in the payload.
    pub count: u32,
    /// Reserved, zero.
    pub reserved: u32,
}

/// One point of a scored cloud.
#[derive(Debug, Default, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("pilepose::ScoredPoint.v1")]
#[repr(C)]
pub struct ScoredPoint {
    /// World position minus [`ScoredCloudHeader::origin`], world axes, m.
    pub offset: [f32; 3],
    /// The pile cluster it belongs to ([`point_class::NO_CLUSTER`]: none).
    pub cluster: u32,
    /// Its class ([`point_class`]).
    pub class: u8,
    /// Reserved, zero.
    pub reserved: [u8; 3],
}

/// [`ScoredPoint::class`] values (the scorer's classes).
pub mod point_class {
    /// Too few neighbours, not planar, or linear.
    pub const UNKNOWN: u8 = 0;
    /// Level and planar: drivable ground.
    pub const GROUND: u8 = 1;
    /// Inclined, in a pile cluster.
    pub const PILE: u8 = 2;
    /// Steeper than a pile: walls, machines, box faces.
    pub const WALL: u8 = 3;
    /// Pile-like, in a cluster too small to be a pile.
    pub const FRAGMENT: u8 = 4;
    /// Pile-like point by point, on a plane over a wide patch: a drivable ramp.
    pub const RAMP: u8 = 5;
    /// [`ScoredPoint::cluster`] of a point in no pile cluster.
    pub const NO_CLUSTER: u32 = u32::MAX;

    /// A lowercase name.
    pub fn name(class: u8) -> &'static str {
        match class {
            UNKNOWN => "unknown",
            GROUND => "ground",
            PILE => "pile",
            WALL => "wall",
            FRAGMENT => "fragment",
            RAMP => "ramp",
            _ => "invalid",
        }
    }
}

// Layout guards: a change here is a wire change, so bump the type name's version with it.
const _: () = assert!(core::mem::size_of::<ScanLineHeader>() == 112);
const _: () = assert!(core::mem::size_of::<Beam>() == 12);
const _: () = assert!(core::mem::size_of::<TiltSample>() == 48);
const _: () = assert!(core::mem::size_of::<VehiclePose>() == 72);
const _: () = assert!(core::mem::size_of::<AttackCandidate>() == 80);
const _: () = assert!(core::mem::size_of::<AttackCandidates>() == 264 + 80 * MAX_CANDIDATES);
const _: () = assert!(core::mem::size_of::<DaemonStatus>() == 128 + 13 * 8 + 16 + ERROR_TEXT_LEN);
const _: () = assert!(core::mem::size_of::<ScoredCloudHeader>() == 56);
const _: () = assert!(core::mem::size_of::<ScoredPoint>() == 20);

#[cfg(test)]
mod tests {
    use super::*;
    use iceoryx2::prelude::*;

    #[test]
    fn scan_lines_travel_with_their_header_over_a_local_service() {
        let node = NodeBuilder::new().create::<local::Service>().unwrap();
        let svc = node
            .service_builder(&services::SCAN_LINES.try_into().unwrap())
            .publish_subscribe::<[Beam]>()
            .user_header::<ScanLineHeader>()
            .open_or_create()
            .unwrap();
        let publisher = svc
            .publisher_builder()
            .initial_max_slice_len(MAX_BEAMS_PER_LINE)
            .create()
            .unwrap();
        let subscriber = svc.subscriber_builder().create().unwrap();
        let mut sample = publisher.loan_slice_uninit(3).unwrap();
        *sample.user_header_mut() = ScanLineHeader {
            scan_counter: 7,
            beam_count: 3,
            echo_count: 1,
            ..Default::default()
        };
        let sample = sample.write_from_fn(|i| Beam {
            range_m: i as f32,
            tilt_rad: 0.1,
            ..Default::default()
        });
        sample.send().unwrap();
        let got = subscriber.receive().unwrap().unwrap();
        assert_eq!(got.user_header().scan_counter, 7);
        assert_eq!(got.payload()[2].range_m, 2.0);
    }

    #[test]
    fn error_text_is_cut_at_a_character_boundary() {
        let mut s = DaemonStatus::default();
        s.set_error(&"é".repeat(100));
        assert_eq!(s.error().chars().count(), 80);
        assert!(monotonic_ns() > 0);
    }
}

pub mod bytes;
pub mod layout;
pub mod python;
pub mod wait;

/// Opening the services with the QoS every pilepose process uses, so that whoever comes first
/// creates them as the others expect (`open_or_create` treats an existing service's settings as
/// minimum requirements).
pub mod open {
    use super::*;
    use iceoryx2::node::Node;
    use iceoryx2::prelude::ServiceName;
    use iceoryx2::service::builder::event::EventOpenOrCreateError;
    use iceoryx2::service::builder::publish_subscribe::PublishSubscribeOpenOrCreateError;
    use iceoryx2::service::ipc;
    use iceoryx2::service::port_factory::{event, publish_subscribe};

    /// Service limits a deployment sets once (the daemon's `[ipc]` section).
    #[derive(Debug, Clone, Copy, PartialEq, Eq)]
    pub struct Limits {
        /// Subscribers each service allows.
        pub max_subscribers: usize,
        /// Scan lines a subscriber may queue before the oldest is overwritten.
        pub line_buffer: usize,
    }

    impl Default for Limits {
        fn default() -> Self {
            Limits {
                max_subscribers: 8,
                line_buffer: 64,
            }
        }
    }

    /// Why a service could not be opened.
    #[derive(Debug)]
    pub enum OpenError {
        /// The prefix is not a valid iceoryx2 file name, or the node could not be made.
        Node(String),
        /// The name is not a valid service name.
        Name(String),
        /// Publish-subscribe open or create failed.
        PubSub(PublishSubscribeOpenOrCreateError),
        /// Event open or create failed.
        Event(EventOpenOrCreateError),
    }

    impl core::fmt::Display for OpenError {
        fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
            match self {
                OpenError::Node(e) => write!(f, "{e}"),
                OpenError::Name(n) => write!(f, "invalid service name {n:?}"),
                OpenError::PubSub(e) => write!(f, "{e:?}"),
                OpenError::Event(e) => write!(f, "{e:?}"),
            }
        }
    }

    impl std::error::Error for OpenError {}

    /// A node under the iceoryx2 `prefix` (the daemon's `[ipc] prefix`), without iceoryx2's own
    /// signal handlers: every pilepose process handles its signals itself.
    pub fn node(prefix: &str) -> Result<Node<ipc::Service>, OpenError> {
        use iceoryx2::prelude::*;
        let mut cfg = iceoryx2::config::Config::default();
        cfg.global.prefix = FileName::new(prefix.as_bytes())
            .map_err(|e| OpenError::Node(format!("prefix {prefix:?}: {e:?}")))?;
        NodeBuilder::new()
            .config(&cfg)
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<ipc::Service>()
            .map_err(|e| OpenError::Node(format!("node under prefix {prefix:?}: {e:?}")))
    }

    fn name(s: &str) -> Result<ServiceName, OpenError> {
        s.try_into().map_err(|_| OpenError::Name(s.to_owned()))
    }

    /// What each service is opened with beyond the deployment's [`Limits`]: publishers, the
    /// samples a late subscriber gets (history), and the samples a subscriber may queue. Every
    /// service is opened with safe overflow (a slow subscriber loses its oldest samples, never
    /// blocks the publisher). Also written into the generated Python module (`layout`), so a
    /// Python process creates a service as the daemon would.
    #[derive(Debug, Clone, Copy, PartialEq, Eq)]
    pub struct Qos {
        /// Publishers the service allows.
        pub max_publishers: usize,
        /// Samples kept for late subscribers.
        pub history_size: usize,
        /// Samples a subscriber may queue (`None`: the deployment's `line_buffer`).
        pub subscriber_max_buffer_size: Option<usize>,
    }

    impl Qos {
        /// The samples a subscriber may queue in a deployment.
        pub fn buffer(&self, l: Limits) -> usize {
            self.subscriber_max_buffer_size.unwrap_or(l.line_buffer)
        }
    }

    /// Scan lines: no history; the queue is the deployment's `line_buffer`.
    pub const SCAN_LINES_QOS: Qos = Qos {
        max_publishers: 2,
        history_size: 0,
        subscriber_max_buffer_size: None,
    };
    /// Tilt samples: a deep queue (encoders run at hundreds of Hz), no history.
    pub const TILT_QOS: Qos = Qos {
        max_publishers: 2,
        history_size: 0,
        subscriber_max_buffer_size: Some(1024),
    };
    /// Status: the latest one is kept for late subscribers.
    pub const STATUS_QOS: Qos = Qos {
        max_publishers: 2,
        history_size: 1,
        subscriber_max_buffer_size: Some(4),
    };
    /// Vehicle poses: the latest is kept for late subscribers, and a subscriber may queue a
    /// second of them at 100 Hz.
    pub const VEHICLE_POSE_QOS: Qos = Qos {
        max_publishers: 2,
        history_size: 1,
        subscriber_max_buffer_size: Some(128),
    };
    /// Candidates: the latest set is kept for late subscribers.
    pub const CANDIDATES_QOS: Qos = Qos {
        max_publishers: 2,
        history_size: 1,
        subscriber_max_buffer_size: Some(8),
    };
    /// The scored cloud: the latest is kept for late subscribers; a subscriber queues two.
    pub const CLOUD_QOS: Qos = Qos {
        max_publishers: 2,
        history_size: 1,
        subscriber_max_buffer_size: Some(2),
    };
    /// Points a scored-cloud publisher's first samples hold; bigger clouds grow the samples
    /// (`AllocationStrategy::PowerOfTwo`).
    pub const CLOUD_INITIAL_POINTS: usize = 1 << 16;

    /// Scan lines: safe overflow (a slow subscriber loses its oldest lines, never blocks the
    /// publisher), no history.
    pub fn scan_lines(
        node: &Node<ipc::Service>,
        l: Limits,
    ) -> Result<publish_subscribe::PortFactory<ipc::Service, [Beam], ScanLineHeader>, OpenError>
    {
        node.service_builder(&name(services::SCAN_LINES)?)
            .publish_subscribe::<[Beam]>()
            .user_header::<ScanLineHeader>()
            .max_publishers(SCAN_LINES_QOS.max_publishers)
            .max_subscribers(l.max_subscribers)
            .history_size(SCAN_LINES_QOS.history_size)
            .subscriber_max_buffer_size(SCAN_LINES_QOS.buffer(l))
            .enable_safe_overflow(true)
            .open_or_create()
            .map_err(OpenError::PubSub)
    }

    /// The event beside the scan lines: notified after every published batch.
    pub fn scan_line_event(
        node: &Node<ipc::Service>,
    ) -> Result<event::PortFactory<ipc::Service>, OpenError> {
        event_beside(node, services::SCAN_LINES)
    }

    /// The event service named as the pub-sub service `service` it goes with.
    fn event_beside(
        node: &Node<ipc::Service>,
        service: &str,
    ) -> Result<event::PortFactory<ipc::Service>, OpenError> {
        node.service_builder(&name(service)?)
            .event()
            .open_or_create()
            .map_err(OpenError::Event)
    }

    /// Tilt samples: deep queue (encoders run at hundreds of Hz), no history.
    pub fn tilt(
        node: &Node<ipc::Service>,
        l: Limits,
    ) -> Result<publish_subscribe::PortFactory<ipc::Service, TiltSample, ()>, OpenError> {
        node.service_builder(&name(services::TILT)?)
            .publish_subscribe::<TiltSample>()
            .max_publishers(TILT_QOS.max_publishers)
            .max_subscribers(l.max_subscribers)
            .history_size(TILT_QOS.history_size)
            .subscriber_max_buffer_size(TILT_QOS.buffer(l))
            .enable_safe_overflow(true)
            .open_or_create()
            .map_err(OpenError::PubSub)
    }

    /// Status: the latest one is kept for late subscribers.
    pub fn status(
        node: &Node<ipc::Service>,
        l: Limits,
    ) -> Result<publish_subscribe::PortFactory<ipc::Service, DaemonStatus, ()>, OpenError> {
        node.service_builder(&name(services::STATUS)?)
            .publish_subscribe::<DaemonStatus>()
            .max_publishers(STATUS_QOS.max_publishers)
            .max_subscribers(l.max_subscribers)
            .history_size(STATUS_QOS.history_size)
            .subscriber_max_buffer_size(STATUS_QOS.buffer(l))
            .enable_safe_overflow(true)
            .open_or_create()
            .map_err(OpenError::PubSub)
    }

    /// Vehicle poses (the localisation publishes, the daemon subscribes): the latest is kept for
    /// late subscribers, and a subscriber may queue a second of them at 100 Hz.
    pub fn vehicle_pose(
        node: &Node<ipc::Service>,
        l: Limits,
    ) -> Result<publish_subscribe::PortFactory<ipc::Service, VehiclePose, ()>, OpenError> {
        node.service_builder(&name(services::VEHICLE_POSE)?)
            .publish_subscribe::<VehiclePose>()
            .max_publishers(VEHICLE_POSE_QOS.max_publishers)
            .max_subscribers(l.max_subscribers)
            .history_size(VEHICLE_POSE_QOS.history_size)
            .subscriber_max_buffer_size(VEHICLE_POSE_QOS.buffer(l))
            .enable_safe_overflow(true)
            .open_or_create()
            .map_err(OpenError::PubSub)
    }

    /// Candidates: the latest set is kept for late subscribers.
    pub fn candidates(
        node: &Node<ipc::Service>,
        l: Limits,
    ) -> Result<publish_subscribe::PortFactory<ipc::Service, AttackCandidates, ()>, OpenError> {
        node.service_builder(&name(services::CANDIDATES)?)
            .publish_subscribe::<AttackCandidates>()
            .max_publishers(CANDIDATES_QOS.max_publishers)
            .max_subscribers(l.max_subscribers)
            .history_size(CANDIDATES_QOS.history_size)
            .subscriber_max_buffer_size(CANDIDATES_QOS.buffer(l))
            .enable_safe_overflow(true)
            .open_or_create()
            .map_err(OpenError::PubSub)
    }

    /// The event beside the candidates: notified after every published set, so that a planner
    /// sleeps until the next one (`Listener::timed_wait`) instead of polling the subscriber.
    pub fn candidates_event(
        node: &Node<ipc::Service>,
    ) -> Result<event::PortFactory<ipc::Service>, OpenError> {
        event_beside(node, services::CANDIDATES)
    }

    /// The scored cloud of each sweep.
    pub fn cloud(
        node: &Node<ipc::Service>,
        l: Limits,
    ) -> Result<
        publish_subscribe::PortFactory<ipc::Service, [ScoredPoint], ScoredCloudHeader>,
        OpenError,
    > {
        node.service_builder(&name(services::CLOUD)?)
            .publish_subscribe::<[ScoredPoint]>()
            .user_header::<ScoredCloudHeader>()
            .max_publishers(CLOUD_QOS.max_publishers)
            .max_subscribers(l.max_subscribers)
            .history_size(CLOUD_QOS.history_size)
            .subscriber_max_buffer_size(CLOUD_QOS.buffer(l))
            .enable_safe_overflow(true)
            .open_or_create()
            .map_err(OpenError::PubSub)
    }
}
