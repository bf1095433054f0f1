//! The live scorer: scan lines in as they arrive, one scored sweep out as each sweep ends.
//!
//! Per line (the incremental part): each beam's echo → the vehicle frame through the mount → the
//! world through the vehicle pose at the beam's own time → the voxel cloud, whose neighbourhood
//! statistics follow the scan stripe. At the end of a sweep what is left is the pipeline
//! ([`score_cloud`]): classes, ground, clusters, surfaces, candidates, scores; then the
//! hysteresis picks the pose, and the cloud forgets what its window no longer covers.
//!
//! A sweep ends when a line of the next sweep arrives, right after a line that holds the tilt
//! reversal (so the last line's sweep is scored without waiting for one more line), when it has
//! lasted `max-sweep-s` (a stopped tilt unit, a fixed mount), or when the cloud is full.
//!
//! A line is placed once a vehicle pose stamped at or after its last beam is in, or once the lines
//! have run `pose-wait-s` past it without one (a late or dead localisation; the last pose is then
//! held). A position jump, a step of the poses further than a machine moves (a GNSS fix after dead
//! reckoning), starts the cloud over where the vehicle landed: what it held was placed in a frame
//! the jump says was off. A line interpolated across the jump is dropped. So each beam is interpolated between the poses around it, never the last one held for
//! want of waiting, and the cloud does not depend on whether the scorer thread happened to take a
//! pose before or after a line: a replay of the same messages places every beam the same. Before
//! any pose has arrived, the first lines wait `pose-wait-s` once: a localisation started with the
//! daemon reaches the scorer a publish or two after the first lines do, and lines placed unposed
//! would make its first pose start the cloud over (and, through the window, change the next
//! sweep too). After that, a scorer that has had no pose places lines at once (a fixed scanner
//! has no localisation).

use crate::cloud::{CloudCounters, CloudPoint, VoxelCloud};
use crate::frame::LocalFrame;
use crate::geometry::{Mount, MountParams, PoseTrack, StampedPose};
use crate::hysteresis::{Choice, Chooser, PlaceView, Pose, heading_diff};
use crate::params::{EchoChoice, Params};
use crate::pipeline::{Candidate, Detail, SweepResult, complete, score_cloud};
use crate::registration::{Placement, Registrar, RegistrationState};
use crate::smoothing::Smoother;
use glam::{DVec2, DVec3};
use std::collections::VecDeque;
use std::sync::Arc;
use std::time::Instant;

/// What the scorer needs to know of a scan line.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LineMeta {
    /// The sweep the driver put it in.
    pub sweep_id: u64,
    /// Host CLOCK_MONOTONIC ns of beam 0.
    pub first_beam_ns: u64,
    /// Host ns between beams.
    pub beam_interval_ns: f64,
    /// Angle of beam 0 in the lidar frame, rad.
    pub start_angle_rad: f64,
    /// Angle between beams, rad.
    pub step_rad: f64,
    /// Beams.
    pub beam_count: usize,
    /// Echoes per beam (the echoes are beam-major).
    pub echo_count: usize,
    /// The tilt reversed within this line: it is its sweep's last.
    pub ends_sweep: bool,
}

/// One echo of one beam.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Echo {
    /// Range, m (0: no echo).
    pub range_m: f32,
    /// Tilt when the beam fired, rad.
    pub tilt_rad: f32,
    /// Remission.
    pub rssi: u16,
}

/// A scored sweep.
#[derive(Debug, Clone)]
pub struct SweepOutput {
    /// The driver's sweep id.
    pub sweep_id: u64,
    /// Lines in it.
    pub lines: u32,
    /// Beams that became points.
    pub points_in: u64,
    /// Host ns of its first and last beams.
    pub first_ns: u64,
    /// Host ns of its last beam.
    pub last_ns: u64,
    /// What the pipeline found (candidates best first).
    pub result: SweepResult,
    /// What the hysteresis chose.
    pub choice: Choice,
    /// The published set: indices into `result.candidates`, best first, the chosen one always in.
    pub top: Vec<usize>,
    /// Where the chosen one is in `top`.
    pub chosen: Option<usize>,
    /// Some beam's vehicle pose was older than `pose-max-age-s` (held, and flagged).
    pub stale_pose: bool,
    /// No vehicle pose was ever received: the vehicle stood at the world origin.
    pub no_pose: bool,
    /// Cut by `max-sweep-s` or the voxel cap rather than by the tilt.
    pub cut: bool,
    /// The cloud started over during the sweep (a first pose that came late, a position jump, a
    /// point from another site): it holds part of a sweep, and no choice was made from it.
    pub rebased: bool,
    /// Voxels in the scored cloud.
    pub voxels: usize,
    /// The cloud's counters after the sweep.
    pub cloud: CloudCounters,
    /// Beams left out as mixed pixels since the scorer started (the veil rule,
    /// [`mixed_pixels`]).
    pub mixed_pixels: u64,
    /// Time to finish the per-point statistics at the sweep's end, ms.
    pub flush_ms: f64,
    /// The scored cloud (canonical order), for snapshots and `pile-eval` (shared with the
    /// registration, which builds the next sweep's reference from it).
    pub points: Arc<Vec<CloudPoint>>,
    /// The cloud's local frame (its voxels and the ground frame's grids are anchored and turned
    /// there).
    pub local: LocalFrame,
    /// The sweep-to-cloud registration: the correction the sweep was placed with, and whether
    /// geometry left a direction held (`[scorer.registration]`).
    pub registration: RegistrationState,
}

/// The points of the lines placed at once since the last alignment (`placement = "at-once"`).
#[derive(Debug, Clone)]
struct AtOnceChunk {
    sweep_id: u64,
    first_ns: u64,
    points: Vec<DVec3>,
}

/// A line's world points with their times, and how many beams it left out as mixed pixels.
#[derive(Debug, Clone)]
struct Placed {
    points: Vec<(DVec3, u64)>,
    mixed: u64,
}

/// When a placed line's neighbourhood statistics are brought up to date.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Features {
    /// At the line's end, those whose neighbourhood has been still long enough.
    Now,
    /// By a later line's end, or the sweep's.
    Later,
}

#[derive(Debug, Clone)]
struct Open {
    id: u64,
    lines: u32,
    points: u64,
    first_ns: u64,
    last_ns: u64,
    stale: bool,
    no_pose: bool,
    started: Instant,
    /// The cloud's rebase count when the sweep opened.
    rebases: u64,
}

/// The live scorer. See the [module docs](self).
#[derive(Debug, Clone)]
pub struct Scorer {
    params: Params,
    mount: Mount,
    cloud: VoxelCloud,
    poses: PoseTrack,
    chooser: Chooser,
    /// The chosen candidate as last seen: published in its place while the chooser holds it
    /// unseen (`Choice::unseen`; every choice is made from a sweep that saw it).
    last_chosen: Option<Candidate>,
    smoother: Smoother,
    /// The cloud holds points placed with no vehicle pose ever received (at the world origin).
    unposed: bool,
    /// The last posed line's last beam: its time, ns, and the vehicle's position then.
    last_line_pose: Option<(u64, DVec3)>,
    /// The last line's poses stepped further than a machine moves (a position jump): lines go on
    /// being dropped, with no further start-over, until one is placed whole on one side of it.
    in_jump: bool,
    open: Option<Open>,
    end_next: bool,
    trig_key: (u64, u64, usize),
    trig: Vec<(f64, f64)>,
    sweeps: u64,
    /// Beams left out as mixed pixels (`mixed-pixel-deg`) since the scorer started.
    mixed_pixels: u64,
    /// Lines waiting for the pose after their last beam, oldest first.
    pending: VecDeque<(LineMeta, Vec<Echo>)>,
    /// Echo buffers of lines placed, for the next lines to wait in.
    spare: Vec<Vec<Echo>>,
    /// The newest line's first beam, host ns.
    newest_line_ns: u64,
    /// The first line's first beam, host ns: the wait for a first pose counts from it.
    first_line_ns: Option<u64>,
    /// Sweeps scored and not yet returned (a call that ended two returns one).
    ready: VecDeque<SweepOutput>,
    /// Lines posed and waiting to be aligned as one chunk (`[scorer.registration]`).
    chunk: Vec<(LineMeta, Vec<Echo>)>,
    /// The registration's reference and correction.
    registrar: Registrar,
    /// Point buffers for lines, reused.
    spare_points: Vec<Vec<(DVec3, u64)>>,
    /// `placement = "at-once"`: the points waiting for their chunk's alignment.
    at_once: Option<AtOnceChunk>,
    /// The lines' sweeps' spans, for `tail-s`.
    spans: SweepSpans,
}

/// How long sweeps last, from their lines as they are placed: the sweep before's span foretells
/// where this one ends (`[scorer.registration] tail-s`).
#[derive(Debug, Clone, Copy, Default)]
struct SweepSpans {
    /// The current sweep: its id and its first and newest line's first beam, ns.
    current: Option<(u64, u64, u64)>,
    /// The sweep before's span, first line to last, ns.
    before_ns: Option<u64>,
}

impl SweepSpans {
    /// Takes a line; whether it lies in the last `tail_ns` of its sweep as the sweep before
    /// foretells (and not past that sweep's span by more than `tail_ns`: a sweep that runs
    /// longer than foretold is chunked again). Sweeps shorter than `chunk_ns` have no tail: each
    /// is one chunk, and with a tail of their own most of their lines would go unaligned.
    fn in_tail(&mut self, meta: &LineMeta, tail_ns: u64, chunk_ns: u64) -> bool {
        match self.current {
            Some((id, first, _)) if id == meta.sweep_id => {
                self.current = Some((id, first, meta.first_beam_ns));
            }
            Some((_, first, last)) => {
                self.before_ns = Some(last.saturating_sub(first));
                self.current = Some((meta.sweep_id, meta.first_beam_ns, meta.first_beam_ns));
            }
            None => self.current = Some((meta.sweep_id, meta.first_beam_ns, meta.first_beam_ns)),
        }
        let (Some(span), Some((_, first, _))) = (self.before_ns, self.current) else {
            return false;
        };
        let at = meta.first_beam_ns.saturating_sub(first);
        tail_ns > 0 && span >= chunk_ns && at + tail_ns >= span && at <= span + tail_ns
    }
}

/// Where a line's vehicle poses stepped further than a machine moves.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum LineJump {
    None,
    /// Between the line before's last beam and this line's first.
    Before,
    /// Between this line's first beam and its last.
    Within,
}

/// Whether the vehicle's position stepped further than a machine moves: the reach of
/// [`crate::pose_smoothing`] (2 m, plus 20 m/s times the time between), from the line before's
/// last beam to this line's first, or from this line's first beam to its last (`(ns, position)`
/// each).
fn pose_jump(before: Option<(u64, DVec3)>, first: (u64, DVec3), last: (u64, DVec3)) -> LineJump {
    let stepped = |(ta, a): (u64, DVec3), (tb, b): (u64, DVec3)| {
        crate::pose_smoothing::beyond_reach((b - a).length(), tb.abs_diff(ta) as f64 * 1e-9)
    };
    if stepped(first, last) {
        LineJump::Within
    } else if before.is_some_and(|b| stepped(b, first)) {
        LineJump::Before
    } else {
        LineJump::None
    }
}

fn cloud_for(p: &Params) -> VoxelCloud {
    VoxelCloud::new(&p.cloud, &p.detect)
}

impl Scorer {
    /// A scorer with these settings and mount.
    pub fn new(params: Params, mount: &MountParams) -> Self {
        Scorer {
            cloud: cloud_for(&params),
            poses: {
                let mut t = PoseTrack::new(4096, params.pose_max_age_s);
                t.set_smoothing(params.pose_smoothing_s);
                t
            },
            mount: Mount::new(mount),
            params,
            chooser: Chooser::new(),
            last_chosen: None,
            smoother: Smoother::default(),
            unposed: false,
            last_line_pose: None,
            in_jump: false,
            open: None,
            end_next: false,
            trig_key: (0, 0, 0),
            trig: Vec::new(),
            sweeps: 0,
            mixed_pixels: 0,
            pending: VecDeque::new(),
            spare: Vec::new(),
            newest_line_ns: 0,
            first_line_ns: None,
            ready: VecDeque::new(),
            chunk: Vec::new(),
            registrar: Registrar::default(),
            spare_points: Vec::new(),
            at_once: None,
            spans: SweepSpans::default(),
        }
    }

    /// The settings in use.
    pub fn params(&self) -> &Params {
        &self.params
    }

    /// Takes new settings (SIGHUP). A new voxel size or PCA radius restarts the cloud; everything
    /// else applies from the next line or sweep.
    pub fn set_params(&mut self, params: Params) {
        let d = &params.detect;
        if self.cloud.needs_rebuild(&params.cloud, d) {
            self.cloud.rebuild(&params.cloud, d);
            self.smoother.reset();
            self.registrar.reset();
            self.at_once = None;
            self.open = None;
        } else {
            self.cloud.set_window(&params.cloud);
        }
        // Registration turned off: the lines from now on go where the poses put them (a
        // correction kept would go on moving them, with nothing left to update it).
        if !params.registration.enabled {
            self.registrar.reset();
            self.at_once = None;
        }
        self.poses.set_max_age(params.pose_max_age_s);
        self.poses.set_smoothing(params.pose_smoothing_s);
        self.params = params;
    }

    /// Takes a new mount (the cloud restarts: old points were placed with the old one).
    pub fn set_mount(&mut self, mount: &MountParams) {
        self.mount = Mount::new(mount);
        // Lines still waiting were measured through the old mount too.
        self.pending.clear();
        self.chunk.clear();
        self.registrar.reset();
        self.at_once = None;
        self.cloud.clear();
        self.smoother.reset();
        self.open = None;
    }

    /// A vehicle pose from the localisation. Places the lines that waited for it, and returns a
    /// scored sweep if one of them ended one.
    #[must_use = "a scored sweep is returned"]
    pub fn push_pose(&mut self, p: StampedPose) -> Option<SweepOutput> {
        self.poses.push(p);
        self.place_waiting(false);
        self.ready.pop_front()
    }

    /// Lines waiting for a vehicle pose.
    pub fn lines_waiting(&self) -> usize {
        self.pending.len()
    }

    /// Sweeps scored so far.
    pub fn sweeps_scored(&self) -> u64 {
        self.sweeps
    }

    /// Voxels in the cloud now.
    pub fn voxels(&self) -> usize {
        self.cloud.len()
    }

    /// The cloud's counters.
    pub fn cloud_counters(&self) -> CloudCounters {
        self.cloud.counters()
    }

    fn trig_for(&mut self, meta: &LineMeta) {
        let key = (
            meta.start_angle_rad.to_bits(),
            meta.step_rad.to_bits(),
            meta.beam_count,
        );
        if key != self.trig_key {
            self.trig = (0..meta.beam_count)
                .map(|i| {
                    let a = meta.start_angle_rad + i as f64 * meta.step_rad;
                    (a.cos(), a.sin())
                })
                .collect();
            self.trig_key = key;
        }
    }

    fn pick(&self, echoes: &[Echo]) -> Option<Echo> {
        let seen = echoes.iter().filter(|e| e.range_m > 0.0);
        match self.params.echo {
            EchoChoice::First => seen.min_by(|a, b| a.range_m.total_cmp(&b.range_m)).copied(),
            EchoChoice::Last => seen.max_by(|a, b| a.range_m.total_cmp(&b.range_m)).copied(),
            EchoChoice::Strongest => {
                let mut best: Option<Echo> = None;
                for e in seen {
                    // Ties (no remission at all) go to the first echo.
                    if best.is_none_or(|b| e.rssi > b.rssi) {
                        best = Some(*e);
                    }
                }
                best
            }
        }
    }

    /// Adds one scan line (`echoes` beam-major, `echo_count` per beam), placed now or once its
    /// pose is in (see the [module docs](self)). Returns a scored sweep when a line placed ended
    /// one (the previous sweep, or a line's own if the tilt reversed in it). At most one per call:
    /// when a call ends two, the next call returns the second.
    #[must_use = "a scored sweep is returned"]
    pub fn push_line(&mut self, meta: &LineMeta, echoes: &[Echo]) -> Option<SweepOutput> {
        self.newest_line_ns = self.newest_line_ns.max(meta.first_beam_ns);
        self.first_line_ns.get_or_insert(meta.first_beam_ns);
        if self.pending.is_empty() && self.may_place(meta) {
            self.place_line(meta, echoes);
        } else {
            let mut buf = self.spare.pop().unwrap_or_default();
            buf.clear();
            buf.extend_from_slice(echoes);
            self.pending.push_back((*meta, buf));
        }
        self.place_waiting(false);
        self.ready.pop_front()
    }

    /// Host ns of a line's last beam.
    fn last_beam_ns(meta: &LineMeta) -> u64 {
        let n = meta.beam_count.max(1);
        meta.first_beam_ns + (meta.beam_interval_ns * (n - 1) as f64).max(0.0) as u64
    }

    /// Whether a line may be placed: a pose at or after its last beam (plus half the smoothing
    /// window) is in, the lines have run `pose-wait-s` past that, or there is no localisation to
    /// wait for (no pose in `pose-wait-s` after the first line).
    fn may_place(&self, meta: &LineMeta) -> bool {
        let wait_ns = (self.params.pose_wait_s * 1e9) as u64;
        let Some(newest) = self.poses.newest() else {
            return wait_ns == 0
                || self
                    .first_line_ns
                    .is_some_and(|first| self.newest_line_ns > first + wait_ns);
        };
        let needed = Self::last_beam_ns(meta) + self.poses.smoothing_half_ns();
        wait_ns == 0 || newest.stamp_ns >= needed || self.newest_line_ns > needed + wait_ns
    }

    /// Places the waiting lines that may be placed (all of them if `all`), oldest first.
    fn place_waiting(&mut self, all: bool) {
        while let Some((meta, _)) = self.pending.front() {
            if !all && !self.may_place(meta) {
                break;
            }
            let (meta, echoes) = self.pending.pop_front().expect("a front");
            self.place_line(&meta, &echoes);
            self.spare.push(echoes);
        }
    }

    /// Places a line whose pose is in: at once, or (registration on, with a reference) into
    /// the chunk, which is aligned and placed when it spans `chunk-s` or a sweep ends in it.
    fn place_line(&mut self, meta: &LineMeta, echoes: &[Echo]) {
        let (enabled, chunk_s) = (
            self.params.registration.enabled,
            self.params.registration.chunk_s,
        );
        if !(enabled && self.registrar.has_reference()) && self.chunk.is_empty() {
            let out = self.place_line_inner(meta, echoes, Features::Now, None);
            self.ready.extend(out);
            return;
        }
        // A reload may switch the placement mid-sweep: what the other one holds goes first.
        if self.params.registration.placement == Placement::AtOnce {
            self.place_chunk();
            self.place_line_at_once(meta, echoes);
            return;
        }
        self.align_at_once();
        // A chunk holds one sweep's lines: the sweep before is scored when the next one starts.
        if self
            .chunk
            .last()
            .is_some_and(|(m, _)| m.sweep_id != meta.sweep_id)
        {
            self.place_chunk();
        }
        // A line of the next sweep ends the open one now, though the line itself waits for its
        // chunk: the sweep's last line is in (its tail went in line by line, or its chunk was
        // placed just above). Left to the chunk, a sweep whose reversal falls between two lines
        // (no line says it ends the sweep) was scored `chunk-s` late, and its next sweep's first
        // chunk aligned to the sweep before it.
        if self.open.as_ref().is_some_and(|o| o.id != meta.sweep_id) {
            let out = self.end_sweep(false);
            self.ready.extend(out);
        }
        let tail_ns = (self.params.registration.tail_s * 1e9) as u64;
        if self.spans.in_tail(meta, tail_ns, (chunk_s * 1e9) as u64) {
            // The sweep's tail: what waits is aligned now, and the tail's lines go in as they
            // come, so the sweep's end waits only for its last line.
            self.place_chunk();
            let out = self.place_line_inner(meta, echoes, Features::Now, None);
            self.ready.extend(out);
            return;
        }
        let mut buf = self.spare.pop().unwrap_or_default();
        buf.clear();
        buf.extend_from_slice(echoes);
        self.chunk.push((*meta, buf));
        let first = self.chunk[0].0;
        let span_s = meta.first_beam_ns.saturating_sub(first.first_beam_ns) as f64 * 1e-9;
        if meta.ends_sweep || span_s >= chunk_s {
            self.place_chunk();
        }
    }

    /// `placement = "at-once"`: the line's points join the chunk's, the chunk is aligned when
    /// it is whole (at this line, before it is placed), and the line is placed now.
    fn place_line_at_once(&mut self, meta: &LineMeta, echoes: &[Echo]) {
        let mut points = self.spare_points.pop().unwrap_or_default();
        let mixed = self.line_points(meta, echoes, &mut points);
        // A chunk holds one sweep's points: the sweep before is aligned when the next one starts.
        if self
            .at_once
            .as_ref()
            .is_some_and(|c| c.sweep_id != meta.sweep_id)
        {
            self.align_at_once();
        }
        let chunk = self.at_once.get_or_insert_with(|| AtOnceChunk {
            sweep_id: meta.sweep_id,
            first_ns: meta.first_beam_ns,
            points: Vec::new(),
        });
        chunk.points.extend(points.iter().map(|&(p, _)| p));
        let span_s = meta.first_beam_ns.saturating_sub(chunk.first_ns) as f64 * 1e-9;
        if meta.ends_sweep || span_s >= self.params.registration.chunk_s {
            self.align_at_once();
        }
        let out =
            self.place_line_inner(meta, echoes, Features::Now, Some(Placed { points, mixed }));
        self.ready.extend(out);
    }

    /// Aligns the at-once chunk's points, if any; the correction applies to the lines after.
    fn align_at_once(&mut self) {
        if let Some(chunk) = self.at_once.take() {
            let params = self.params.registration.clone();
            self.registrar.register(&chunk.points, &params);
        }
    }

    /// Aligns the chunk's points to the last sweep's surface, then places its lines with the
    /// correction.
    fn place_chunk(&mut self) {
        let chunk = std::mem::take(&mut self.chunk);
        if chunk.is_empty() {
            return;
        }
        // Each line's points once: aligned together, then placed with the correction.
        let mut placed: Vec<Placed> = Vec::with_capacity(chunk.len());
        for (meta, echoes) in &chunk {
            let mut points = self.spare_points.pop().unwrap_or_default();
            let mixed = self.line_points(meta, echoes, &mut points);
            placed.push(Placed { points, mixed });
        }
        if self.params.registration.enabled {
            let all: Vec<DVec3> = placed
                .iter()
                .flat_map(|l| l.points.iter().map(|&(p, _)| p))
                .collect();
            let params = self.params.registration.clone();
            self.registrar.register(&all, &params);
        }
        // Lines placed together have their neighbourhoods computed once, after the last of
        // them; when the chunk ends its sweep, by the sweep's end (on two threads), as its last
        // line waits for them. The features are the same either way (`cloud`'s module docs).
        let last = chunk.len() - 1;
        let ends_sweep = chunk[last].0.ends_sweep;
        for (k, ((meta, echoes), line)) in chunk.into_iter().zip(placed).enumerate() {
            let features = if k == last && !ends_sweep {
                Features::Now
            } else {
                Features::Later
            };
            let out = self.place_line_inner(&meta, &echoes, features, Some(line));
            self.ready.extend(out);
            self.spare.push(echoes);
        }
    }

    fn place_line_inner(
        &mut self,
        meta: &LineMeta,
        echoes: &[Echo],
        features: Features,
        placed: Option<Placed>,
    ) -> Option<SweepOutput> {
        let mut out = None;
        if let Some(o) = &self.open {
            let long = o.started.elapsed().as_secs_f64() > self.params.cloud.max_sweep_s
                || meta.first_beam_ns.saturating_sub(o.first_ns) as f64 / 1e9
                    > self.params.cloud.max_sweep_s;
            if o.id != meta.sweep_id || self.end_next || long || self.cloud.is_full() {
                let cut = o.id == meta.sweep_id && !self.end_next;
                out = self.end_sweep(cut);
            }
        }
        self.end_next = false;
        let open = self.open.get_or_insert_with(|| Open {
            id: meta.sweep_id,
            lines: 0,
            points: 0,
            first_ns: meta.first_beam_ns,
            last_ns: meta.first_beam_ns,
            stale: false,
            no_pose: false,
            started: Instant::now(),
            rebases: self.cloud.counters().rebases,
        });
        open.lines += 1;
        let n = meta.beam_count;
        let e = meta.echo_count.max(1);
        if echoes.len() < n * e || n == 0 {
            self.spare_points.extend(placed.map(|p| p.points));
            return out; // a malformed line adds nothing
        }
        self.trig_for(meta);
        let t0 = meta.first_beam_ns;
        let t1 = t0 + (meta.beam_interval_ns * (n - 1) as f64).max(0.0) as u64;
        let (p0, p1) = (self.poses.at(t0), self.poses.at(t1));
        let open = self.open.as_mut().expect("opened above");
        open.last_ns = t1;
        open.stale |= p0.stale || p1.stale;
        let mut start_over = false;
        if p0.none {
            self.unposed = true;
        } else if std::mem::take(&mut self.unposed) && !self.cloud.is_empty() {
            // The first pose. What the cloud holds was placed as if the vehicle stood at the world
            // origin: if it does not (by more than a voxel, or 0.06°), start over (a rebase), and
            // drop a choice and the smoothed scores made from it, so nothing placed by the guess
            // is published as placed. A fixed scanner whose pose is the identity keeps its cloud.
            let p = &p0.pose;
            if p.translation.length() > self.params.cloud.voxel_m
                || p.rotation.angle_between(glam::DQuat::IDENTITY) > 1e-3
            {
                open.no_pose = false;
                start_over = true;
            }
        }
        // A position jump (a GNSS fix after dead reckoning, a localisation that re-initialised):
        // what the cloud holds was placed in a frame the jump says was off, so it starts over
        // where the vehicle landed. A line whose own beams span the jump was interpolated across
        // it, neither here nor there: it is dropped.
        let jump = if p0.none {
            LineJump::None
        } else {
            // A pose held past the newest one is of that one's time: after a dropout the machine
            // has had the whole gap to move.
            let newest = self.poses.newest().map_or(u64::MAX, |p| p.stamp_ns);
            let (first, last) = (
                (t0.min(newest), p0.pose.translation),
                (t1.min(newest), p1.pose.translation),
            );
            let jump = if p0.across_jump || p1.across_jump {
                LineJump::Within
            } else {
                pose_jump(self.last_line_pose, first, last)
            };
            self.last_line_pose = Some(last);
            jump
        };
        start_over |= jump != LineJump::None && !self.in_jump;
        self.in_jump = jump == LineJump::Within;
        if start_over {
            self.start_over();
        }
        let open = self.open.as_mut().expect("opened above");
        open.no_pose |= p0.none;
        if jump == LineJump::Within {
            self.spare_points.extend(placed.map(|p| p.points));
            return out;
        }
        // A cloud that starts in this line takes the vehicle's heading for its grids' axes.
        self.cloud.set_heading(p0.pose.heading());
        let line = match placed {
            Some(line) => line,
            None => {
                let mut points = self.spare_points.pop().unwrap_or_default();
                let mixed = self.line_points(meta, echoes, &mut points);
                Placed { points, mixed }
            }
        };
        self.mixed_pixels += line.mixed;
        let correction = self.registrar.correction();
        for &(p, t) in &line.points {
            self.cloud.insert(correction.apply(p), t);
        }
        let added = line.points.len() as u64;
        self.spare_points.push(line.points);
        match features {
            Features::Now => self.cloud.end_line(),
            Features::Later => self.cloud.end_line_later(),
        }
        if let Some(o) = self.open.as_mut() {
            o.points += added;
        }
        if meta.ends_sweep {
            if out.is_none() {
                out = self.end_sweep(false);
            } else {
                self.end_next = true;
            }
        }
        out
    }

    /// Starts the cloud over (counted as a rebase), with the registration and the smoothed scores
    /// made relative to it; the sweep's end drops the choice, and says so (`SweepOutput::rebased`,
    /// `Choice::gone`).
    fn start_over(&mut self) {
        self.cloud.start_over();
        self.registrar.reset();
        self.at_once = None;
        self.smoother.reset();
    }

    /// The world points of a line's beams, as the vehicle poses place them, with their times
    /// (into `out`). Returns the mixed pixels left out.
    fn line_points(
        &mut self,
        meta: &LineMeta,
        echoes: &[Echo],
        out: &mut Vec<(DVec3, u64)>,
    ) -> u64 {
        out.clear();
        let n = meta.beam_count;
        let e = meta.echo_count.max(1);
        if echoes.len() < n * e || n == 0 {
            return 0;
        }
        self.trig_for(meta);
        let t0 = meta.first_beam_ns;
        let (p0, p1) = (self.poses.at(t0), self.poses.at(Self::last_beam_ns(meta)));
        let moving = p0.pose != p1.pose;
        let (lo, hi) = (self.params.min_range_m, self.params.max_range_m);
        let picked: Vec<Option<Echo>> = (0..n)
            .map(|i| self.pick(&echoes[i * e..(i + 1) * e]))
            .collect();
        let mixed = mixed_pixels(
            &picked
                .iter()
                .map(|p| p.map(|e| f64::from(e.range_m)))
                .collect::<Vec<_>>(),
            meta.step_rad,
            self.params.mixed_pixel_deg,
        );
        let mut left_out = 0;
        for i in 0..n {
            let Some(echo) = picked[i] else {
                continue;
            };
            if mixed[i] {
                left_out += 1;
                continue;
            }
            let r = f64::from(echo.range_m);
            if r < lo || r > hi {
                continue;
            }
            let (c, s) = self.trig[i];
            let pv = self.mount.to_vehicle(r, c, s, f64::from(echo.tilt_rad));
            let f = if n > 1 {
                i as f64 / (n - 1) as f64
            } else {
                0.0
            };
            let pose = if moving {
                p0.pose.lerp(&p1.pose, f)
            } else {
                p0.pose
            };
            let t = t0 + (meta.beam_interval_ns * i as f64) as u64;
            out.push((pose.apply(pv), t));
        }
        left_out
    }

    /// Places every waiting line and scores the open sweep now (the stream stopped, or the daemon
    /// is stopping). Returns one sweep per call: call it until it returns `None`.
    #[must_use = "a scored sweep is returned"]
    pub fn finish(&mut self) -> Option<SweepOutput> {
        self.place_waiting(true);
        self.place_chunk();
        if let Some(out) = self.end_sweep(false) {
            self.ready.push_back(out);
        }
        self.ready.pop_front()
    }

    fn end_sweep(&mut self, cut: bool) -> Option<SweepOutput> {
        // On the scorer's threads from the flush on, so that its splits hop no further.
        crate::parallel::on_workers(|| self.end_sweep_here(cut))
    }

    fn end_sweep_here(&mut self, cut: bool) -> Option<SweepOutput> {
        let open = self.open.take()?;
        let t = Instant::now();
        self.cloud.flush();
        let flush_ms = t.elapsed().as_secs_f64() * 1e3;
        let points = Arc::new(self.cloud.points());
        // The vehicle where the cloud has it (the registration's correction applied).
        let correction = self.registrar.correction();
        let vehicle = self.poses.newest().map(|p| correction.compose(&p.pose));
        let local = self.cloud.frame();
        let mut result = score_cloud(
            &points,
            local,
            &self.params,
            vehicle.as_ref(),
            Detail::Ranking,
        );
        // Scores averaged over the sweeps each place was seen in, then best first again.
        let h = &self.params.hysteresis;
        let poses: Vec<(DVec2, f64)> = result
            .candidates
            .iter()
            .map(|c| (c.position.truncate(), c.heading))
            .collect();
        let mut scores: Vec<f64> = result.candidates.iter().map(|c| c.score).collect();
        self.smoother.apply(
            &poses,
            &mut scores,
            h.smoothing,
            h.match_distance_m,
            h.match_heading_deg.to_radians(),
        );
        for (c, s) in result.candidates.iter_mut().zip(scores) {
            c.score = s;
        }
        result.candidates.sort_by(crate::pipeline::best_first);
        // Every quantity for what will be published and what the hysteresis looks at: the top K,
        // the chosen pose's possible successors, and the first candidate away from it.
        let k = self.params.top_k.min(result.candidates.len());
        let positions: Vec<DVec2> = result
            .candidates
            .iter()
            .map(|c| c.position.truncate())
            .collect();
        let wanted = worth_completing(
            &positions,
            self.chooser.chosen().map(|p| p.position),
            k,
            self.params.hysteresis.match_distance_m,
        );
        let wanted: Vec<usize> = (0..wanted.len()).filter(|&i| wanted[i]).collect();
        let completed = crate::parallel::map_costly(&wanted, |&i| {
            let mut c = result.candidates[i];
            complete(&result.surfaces, &mut c, &self.params);
            c
        });
        for (i, c) in wanted.into_iter().zip(completed) {
            result.candidates[i] = c;
        }
        let ranked: Vec<Pose> = result
            .candidates
            .iter()
            .map(|c| {
                let position = c.position.truncate();
                Pose {
                    position,
                    heading: c.heading,
                    score: c.score,
                    volume: c.q.volume,
                    view: vehicle.as_ref().map_or(0.0, |v| {
                        let sight = position - v.translation.truncate();
                        heading_diff(c.heading, sight.y.atan2(sight.x))
                    }),
                }
            })
            .collect();
        let rebased = self.cloud.counters().rebases > open.rebases;
        let mut choice = if rebased {
            // The cloud started over during this sweep, so it holds only part of one: its
            // candidates are published, but a choice to hold waits for a whole sweep (one made
            // from a sliver of the pile would be replaced by the next).
            let gone = self.chooser.chosen().is_some();
            self.chooser.reset();
            Choice {
                gone,
                ..Choice::default()
            }
        } else {
            let view = |c: &Pose| place_view(&points, c, &self.params);
            self.chooser
                .update_observing(&ranked, view, &self.params.hysteresis)
        };
        if let Some(i) = choice.index {
            complete(&result.surfaces, &mut result.candidates[i], &self.params);
            self.last_chosen = Some(result.candidates[i]);
        } else if choice.unseen
            && let Some(c) = self.last_chosen
        {
            // Held from its last sighting: published with what was measured then, after this
            // sweep's own candidates.
            result.candidates.push(c);
            choice.index = Some(result.candidates.len() - 1);
        }
        let (top, chosen) = published(k, choice.index);
        let voxels = points.len();
        self.cloud.next_sweep(open.last_ns);
        self.sweeps += 1;
        let registration = self.registrar.state();
        if self.params.registration.enabled {
            // This sweep's surface is what the next sweep's chunks are aligned to. A cloud that
            // started over dropped what the correction was relative to.
            if rebased {
                self.registrar.reset();
                self.at_once = None;
            }
            self.registrar
                .set_reference_cloud(Arc::clone(&points), local);
        }
        Some(SweepOutput {
            sweep_id: open.id,
            lines: open.lines,
            points_in: open.points,
            first_ns: open.first_ns,
            last_ns: open.last_ns,
            result,
            choice,
            top,
            chosen,
            stale_pose: open.stale,
            no_pose: open.no_pose,
            cut,
            rebased,
            voxels,
            cloud: self.cloud.counters(),
            mixed_pixels: self.mixed_pixels,
            flush_ms,
            points,
            local,
            registration,
        })
    }
}

/// Which candidates (best first, at `positions`) get every quantity: the top `k`, those within
/// `match_distance` of the chosen pose (its possible successors), and the first one away from it
/// (the challenger the hysteresis compares it with).
fn worth_completing(
    positions: &[DVec2],
    chosen: Option<DVec2>,
    k: usize,
    match_distance: f64,
) -> Vec<bool> {
    let mut first_away = chosen.is_none();
    positions
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let near = chosen.is_some_and(|c| (*p - c).length() <= match_distance);
            let away = !near && !first_away;
            first_away |= away;
            i < k || near || away
        })
        .collect()
}

/// What the sweep's points saw of a pose's place: its trajectory in `min-coverage` of its columns
/// (seen), or not but within the points' extent in the ground plane (hidden), or beyond it (away).
fn place_view(points: &[crate::cloud::CloudPoint], pose: &Pose, params: &Params) -> PlaceView {
    if trajectory_coverage(points, pose, params) >= params.candidates.min_coverage {
        return PlaceView::Seen;
    }
    // Relative to the pose, so UTM-sized coordinates lose nothing.
    let (mut lo, mut hi) = (DVec2::splat(f64::INFINITY), DVec2::splat(f64::NEG_INFINITY));
    for p in points {
        let d = p.position.truncate() - pose.position;
        lo = lo.min(d);
        hi = hi.max(d);
    }
    if lo.cmple(DVec2::ZERO).all() && hi.cmpge(DVec2::ZERO).all() {
        PlaceView::Hidden
    } else {
        PlaceView::Away
    }
}

/// The fraction of the bucket trajectory's columns (`bucket.column-m` squares ahead of the pose)
/// that hold a point of the sweep: whether the sweep saw the pose's place at all. World
/// coordinates are differenced with the pose's own first, so UTM-sized ones lose nothing.
fn trajectory_coverage(points: &[crate::cloud::CloudPoint], pose: &Pose, params: &Params) -> f64 {
    let b = &params.bucket;
    let cell = b.column_m.max(1e-3);
    let (nu, nv) = (
        (b.depth_m / cell).ceil().max(1.0),
        (b.width_m / cell).ceil().max(1.0),
    );
    let along = DVec2::from_angle(pose.heading);
    let mut seen = std::collections::HashSet::new();
    for p in points {
        let d = p.position.truncate() - pose.position;
        let (u, v) = (d.dot(along), along.perp_dot(d) + b.width_m / 2.0);
        if (0.0..b.depth_m).contains(&u) && (0.0..b.width_m).contains(&v) {
            seen.insert(((u / cell) as u32, (v / cell) as u32));
        }
    }
    seen.len() as f64 / (nu * nv)
}

/// The candidates published (indices, best first) and where the chosen one is among them: the
/// top `k`; a choice held below them takes the last place, so it is always published.
fn published(k: usize, chosen: Option<usize>) -> (Vec<usize>, Option<usize>) {
    let mut top: Vec<usize> = (0..k).collect();
    let at = chosen.and_then(|ci| match top.iter().position(|&i| i == ci) {
        Some(at) => Some(at),
        None => {
            let last = top.last_mut()?;
            *last = ci;
            Some(k - 1)
        }
    });
    (top, at)
}

/// Which beams of a scan line are mixed pixels: a beam whose range lies strictly between its two
/// neighbours' while the segment from it to each neighbour is within `max_deg` of the beam's own
/// direction. A spot split over a silhouette and what lies behind it returns such a range, in
/// mid-air; a surface hit as steeply (a wall seen along its face) is as unreliable. Beams `step`
/// rad apart; `None`: no echo. `max_deg` 0 marks none.
pub fn mixed_pixels(ranges: &[Option<f64>], step: f64, max_deg: f64) -> Vec<bool> {
    let mut out = vec![false; ranges.len()];
    if max_deg <= 0.0 || ranges.len() < 3 {
        return out;
    }
    let tan_max = max_deg.min(89.0).to_radians().tan();
    let (sin, cos) = step.abs().sin_cos();
    // The segment from a beam at range r to its neighbour at range q, seen from the beam: across
    // it q·sin(step), along it q·cos(step) − r.
    let steep = |r: f64, q: f64| q * sin < tan_max * (q * cos - r).abs();
    for i in 1..ranges.len() - 1 {
        let (Some(a), Some(r), Some(b)) = (ranges[i - 1], ranges[i], ranges[i + 1]) else {
            continue;
        };
        let between = (a < r && r < b) || (b < r && r < a);
        out[i] = between && steep(r, a) && steep(r, b);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Rigid;
    use glam::{DQuat, DVec3};

    #[test]
    fn a_trajectory_s_coverage_counts_the_columns_its_points_fill() {
        // Points every 5 cm over the first metre of the bucket's trajectory from its right edge,
        // at UTM-sized coordinates and a heading of 120°: two of its five 0.5 m columns across,
        // all three along, hold one; 6 of 15.
        let params = Params::default();
        let b = &params.bucket;
        let origin = DVec2::new(500_000.0, 6_500_000.0);
        let heading = 120f64.to_radians();
        let along = DVec2::from_angle(heading);
        let pose = Pose {
            position: origin,
            heading,
            score: 1.0,
            volume: 1.0,
            view: 0.0,
        };
        let mut points = Vec::new();
        for i in 0..(b.depth_m / 0.05) as i32 {
            for j in 0..20 {
                let (u, v) = (
                    0.025 + 0.05 * f64::from(i),
                    0.025 + 0.05 * f64::from(j) - b.width_m / 2.0,
                );
                let xy = origin + along * u + along.perp() * v;
                points.push(crate::cloud::CloudPoint {
                    position: xy.extend(30.0),
                    feature: None,
                });
            }
        }
        // And four points 50 m around, which span the view without touching the trajectory.
        for d in [(50.0, 0.0), (-50.0, 0.0), (0.0, 50.0), (0.0, -50.0)] {
            points.push(crate::cloud::CloudPoint {
                position: (origin + DVec2::from(d)).extend(30.0),
                feature: None,
            });
        }
        let c = trajectory_coverage(&points, &pose, &params);
        assert_eq!((b.column_m, b.width_m, b.depth_m), (0.5, 2.5, 1.5));
        assert!((c - 0.4).abs() < 1e-12, "{c}");
        // Turned away by 180°: the same points lie behind the attack point.
        let behind = Pose {
            heading: heading + std::f64::consts::PI,
            ..pose
        };
        assert_eq!(trajectory_coverage(&points, &behind, &params), 0.0);
        // A place among the points whose trajectory they do not cover is hidden; one beyond
        // them, away; one they cover, seen.
        assert_eq!(place_view(&points, &pose, &params), PlaceView::Hidden);
        let lax = Params {
            candidates: crate::params::CandidateParams {
                min_coverage: 0.4,
                ..params.candidates.clone()
            },
            ..params.clone()
        };
        assert_eq!(place_view(&points, &pose, &lax), PlaceView::Seen);
        assert_eq!(place_view(&points, &behind, &params), PlaceView::Hidden);
        let far = Pose {
            position: origin + DVec2::new(3000.0, 0.0),
            ..pose
        };
        assert_eq!(place_view(&points, &far, &params), PlaceView::Away);
    }

    fn mount() -> MountParams {
        MountParams {
            tilt_axis_position: [0.0, 0.0, 3.0],
            tilt_axis_rpy_deg: [0.0; 3],
            tilt_axis_quaternion: None,
            lidar_position: [0.0; 3],
            lidar_rpy_deg: [0.0; 3],
        }
    }

    /// One beam straight ahead, tilted 30° down, with the given echoes.
    fn one_beam(
        scorer: &mut Scorer,
        sweep: u64,
        t_ns: u64,
        echoes: &[Echo],
        ends: bool,
    ) -> Option<SweepOutput> {
        let meta = LineMeta {
            sweep_id: sweep,
            first_beam_ns: t_ns,
            beam_interval_ns: 1000.0,
            start_angle_rad: 0.0,
            step_rad: 0.01,
            beam_count: 1,
            echo_count: echoes.len(),
            ends_sweep: ends,
        };
        scorer.push_line(&meta, echoes)
    }

    fn echo(r: f32, rssi: u16) -> Echo {
        Echo {
            range_m: r,
            tilt_rad: 30f32.to_radians(),
            rssi,
        }
    }

    #[test]
    fn echo_choice_and_range_limits_pick_the_point() {
        for (choice, want) in [
            (EchoChoice::First, 4.0),
            (EchoChoice::Last, 8.0),
            (EchoChoice::Strongest, 6.0),
        ] {
            let mut s = Scorer::new(
                Params {
                    echo: choice,
                    ..Params::default()
                },
                &mount(),
            );
            one_beam(
                &mut s,
                0,
                1,
                &[echo(4.0, 10), echo(6.0, 90), echo(8.0, 20), echo(0.0, 0)],
                false,
            );
            let out = s.finish().unwrap();
            assert_eq!(out.points.len(), 1, "{choice:?}");
            // Ahead and down by 30° from 3 m up.
            let p = out.points[0].position;
            let expect = DVec3::new(
                want * 30f64.to_radians().cos(),
                0.0,
                3.0 - want * 30f64.to_radians().sin(),
            );
            assert!((p - expect).length() < 0.1, "{choice:?}: {p} vs {expect}");
        }
        // Too near, too far, no echo at all: nothing.
        let mut s = Scorer::new(Params::default(), &mount());
        for r in [0.2, 45.0, 0.0] {
            one_beam(&mut s, 0, 1, &[echo(r, 0)], false);
        }
        assert_eq!(s.finish().unwrap().points_in, 0);
        // A line whose echo slice is short is skipped, not read past.
        let meta = LineMeta {
            beam_count: 10,
            echo_count: 2,
            ..LineMeta::default()
        };
        assert!(s.push_line(&meta, &[echo(5.0, 0); 3]).is_none());
    }

    #[test]
    fn sweeps_end_at_a_new_id_a_reversal_or_too_long() {
        // Without the registration, whose chunks hold lines (and whose tail, foretold from these
        // one-nanosecond sweeps, places them at once): what is tested is where a sweep ends.
        let mut params = fixed_scanner();
        params.registration.enabled = false;
        let mut s = Scorer::new(params, &mount());
        assert!(one_beam(&mut s, 7, 1, &[echo(5.0, 0)], false).is_none());
        assert!(one_beam(&mut s, 7, 2, &[echo(5.0, 0)], false).is_none());
        // A new sweep id ends sweep 7 (two lines).
        let out = one_beam(&mut s, 8, 3, &[echo(5.0, 0)], false).unwrap();
        assert_eq!((out.sweep_id, out.lines, out.cut), (7, 2, false));
        // A line with the reversal in it ends its own sweep at once.
        let out = one_beam(&mut s, 8, 4, &[echo(5.0, 0)], true).unwrap();
        assert_eq!((out.sweep_id, out.lines), (8, 2));
        // Longer than max-sweep-s (device time): cut.
        one_beam(&mut s, 9, 5, &[echo(5.0, 0)], false);
        let out = one_beam(&mut s, 9, 11_000_000_000, &[echo(5.0, 0)], false).unwrap();
        assert!(out.cut && out.sweep_id == 9);
        assert_eq!(s.sweeps_scored(), 3);
    }

    #[test]
    fn the_top_the_successors_and_the_first_challenger_are_completed() {
        let at = |x: f64| DVec2::new(x, 0.0);
        let chosen = Some(at(0.0));
        // Best first: a successor, two poses away from it, another successor.
        let p = [at(0.1), at(5.0), at(9.0), at(-0.2)];
        assert_eq!(
            worth_completing(&p, chosen, 1, 0.5),
            [true, true, false, true]
        );
        // The first away is within the top: no other is taken for it.
        let p = [at(5.0), at(0.1), at(9.0)];
        assert_eq!(worth_completing(&p, chosen, 1, 0.5), [true, true, false]);
        // Nothing chosen: the top alone.
        assert_eq!(worth_completing(&p, None, 2, 0.5), [true, true, false]);
    }

    #[test]
    fn a_choice_held_below_the_top_is_published_last() {
        assert_eq!(published(3, Some(1)), (vec![0, 1, 2], Some(1)));
        assert_eq!(published(3, Some(7)), (vec![0, 1, 7], Some(2)));
        assert_eq!(published(3, None), (vec![0, 1, 2], None));
        assert_eq!(published(0, Some(4)), (vec![], None));
    }

    #[test]
    fn a_line_spreads_its_beams_by_angle_and_time() {
        // Five beams from −0.2 rad in steps of 0.1 rad, 0.25 s apart from t = 1 s, while the
        // vehicle drives 10 m along x and turns 20° left between t = 1 s and 3 s: each beam at its
        // own angle, placed with the pose at its own time.
        let mut s = Scorer::new(Params::default(), &mount());
        let pose = |f: f64| Rigid {
            rotation: DQuat::from_rotation_z(f * 20f64.to_radians()),
            translation: DVec3::new(10.0 * f, 0.0, 0.0),
        };
        for (t, f) in [(1_000_000_000u64, 0.0), (3_000_000_000, 1.0)] {
            let _ = s.push_pose(StampedPose {
                stamp_ns: t,
                pose: pose(f),
            });
        }
        let meta = LineMeta {
            sweep_id: 0,
            first_beam_ns: 1_000_000_000,
            beam_interval_ns: 250_000_000.0,
            start_angle_rad: -0.2,
            step_rad: 0.1,
            beam_count: 5,
            echo_count: 1,
            ends_sweep: false,
        };
        let _ = s.push_line(&meta, &[echo(3.0, 0); 5]);
        let out = s.finish().unwrap();
        assert_eq!(out.points.len(), 5);
        let m = Mount::new(&mount());
        for i in 0..5 {
            let a = -0.2 + 0.1 * i as f64;
            let f = 0.25 * i as f64 / 2.0;
            let want = pose(f).apply(m.to_vehicle(3.0, a.cos(), a.sin(), 30f64.to_radians()));
            let got = out
                .points
                .iter()
                .map(|p| p.position)
                .min_by(|x, y| (*x - want).length().total_cmp(&(*y - want).length()))
                .unwrap();
            assert!(
                (got - want).length() < 1e-4,
                "beam {i}: {got} against {want}"
            );
        }
    }

    #[test]
    fn each_beam_is_placed_with_the_pose_at_its_time() {
        let mut s = Scorer::new(Params::default(), &mount());
        // The vehicle turns 90° left and moves 10 m along x between t = 0 and t = 1 s.
        for (t, x, yaw) in [(0u64, 0.0, 0.0), (1_000_000_000, 10.0, 90f64.to_radians())] {
            let _ = s.push_pose(StampedPose {
                stamp_ns: t,
                pose: Rigid {
                    rotation: DQuat::from_rotation_z(yaw),
                    translation: DVec3::new(x, 0.0, 0.0),
                },
            });
        }
        one_beam(&mut s, 0, 500_000_000, &[echo(2.0, 0)], false);
        let out = s.finish().unwrap();
        // Half way: at x = 5, turned 45°: the beam lands 2·cos 30° ahead along 45°.
        let ahead = 2.0 * 30f64.to_radians().cos();
        let want = DVec3::new(
            5.0 + ahead * 45f64.to_radians().cos(),
            ahead * 45f64.to_radians().sin(),
            3.0 - 1.0,
        );
        assert!(
            (out.points[0].position - want).length() < 0.1,
            "{} vs {want}",
            out.points[0].position
        );
        assert!(!out.stale_pose && !out.no_pose);
        // Two seconds later the newest pose is stale: held, and said so.
        one_beam(&mut s, 1, 3_000_000_000, &[echo(2.0, 0)], false);
        assert!(s.finish().unwrap().stale_pose);
    }

    /// The vehicle drives along x at 2 m/s, a pose every 20 ms from t = 0.
    /// A scanner with no localisation, configured so (`pose-wait-s = 0`): lines go in at once.
    fn fixed_scanner() -> Params {
        Params {
            pose_wait_s: 0.0,
            ..Params::default()
        }
    }

    fn driving_pose(k: u64) -> StampedPose {
        StampedPose {
            stamp_ns: k * 20_000_000,
            pose: Rigid {
                rotation: DQuat::IDENTITY,
                translation: DVec3::new(0.04 * k as f64, 0.0, 0.0),
            },
        }
    }

    #[test]
    fn a_line_waits_for_the_pose_after_it_so_arrival_order_does_not_matter() {
        // A line every 20 ms, its beam 5 ms after a pose. Live, the scorer may take the pose
        // after the line or before it: both must place the beam the same, between the poses.
        let line_t = |k: u64| k * 20_000_000 + 5_000_000;
        let mut late = Scorer::new(Params::default(), &mount());
        let mut early = Scorer::new(Params::default(), &mount());
        let _ = late.push_pose(driving_pose(0));
        let _ = early.push_pose(driving_pose(0));
        for k in 0..20u64 {
            let _ = early.push_pose(driving_pose(k + 1));
            assert!(one_beam(&mut early, 0, line_t(k), &[echo(2.0, 0)], false).is_none());
            assert!(one_beam(&mut late, 0, line_t(k), &[echo(2.0, 0)], false).is_none());
            assert_eq!(
                late.lines_waiting(),
                1,
                "line {k} waits for the pose after it"
            );
            let _ = late.push_pose(driving_pose(k + 1));
            assert_eq!(late.lines_waiting(), 0, "line {k} is placed by its pose");
        }
        let (a, b) = (late.finish().unwrap(), early.finish().unwrap());
        assert_eq!(a.points.len(), b.points.len());
        for (p, q) in a.points.iter().zip(b.points.iter()) {
            assert_eq!(p.position, q.position);
        }
        // Placed at once, the late arrangement holds each line's last pose: 1 cm behind.
        let mut hasty = Scorer::new(
            Params {
                pose_wait_s: 0.0,
                ..Params::default()
            },
            &mount(),
        );
        let _ = hasty.push_pose(driving_pose(0));
        for k in 0..20u64 {
            let _ = one_beam(&mut hasty, 0, line_t(k), &[echo(2.0, 0)], false);
            let _ = hasty.push_pose(driving_pose(k + 1));
        }
        let c = hasty.finish().unwrap();
        let sum = |o: &SweepOutput| o.points.iter().map(|p| p.position.x).sum::<f64>();
        let n = a.points.len() as f64;
        assert!(
            (sum(&a) - sum(&c)) / n > 0.005,
            "waiting places the beams ahead of a held pose: {} vs {}",
            sum(&a) / n,
            sum(&c) / n
        );
    }

    /// `n` one-beam lines of sweep 0, 20 ms apart from 5 ms on.
    fn lines_every_20_ms(s: &mut Scorer, n: u64) {
        for k in 0..n {
            let _ = one_beam(s, 0, 5_000_000 + k * 20_000_000, &[echo(2.0, 0)], false);
        }
    }

    #[test]
    fn a_pose_that_never_comes_holds_a_line_back_only_pose_wait_s() {
        let mut s = Scorer::new(Params::default(), &mount()); // pose-wait-s 0.1
        let _ = s.push_pose(driving_pose(0));
        // Lines every 20 ms, and no pose after the first: each waits until the lines have run
        // 0.1 s past it, then goes in with the last pose held.
        lines_every_20_ms(&mut s, 10);
        // The line at 185 ms has let those before 85 ms go (5, 25, 45 and 65 ms).
        assert_eq!(s.lines_waiting(), 6);
        let out = s.finish().unwrap();
        assert_eq!(out.points_in, 10, "finish places what still waits");
        // With pose-wait-s = 0 a line never waits.
        let mut now = Scorer::new(
            Params {
                pose_wait_s: 0.0,
                ..Params::default()
            },
            &mount(),
        );
        let _ = now.push_pose(driving_pose(0));
        let _ = one_beam(&mut now, 0, 5_000_000, &[echo(2.0, 0)], false);
        assert_eq!(now.lines_waiting(), 0);
    }

    #[test]
    fn a_scorer_that_has_had_no_pose_waits_once_for_a_first_one() {
        // It waits pose-wait-s from its first line, for a localisation that starts with it
        // (whose first pose reaches the scorer a publish after the first lines); then, a fixed
        // scanner, it places lines at once.
        let mut fixed = Scorer::new(Params::default(), &mount());
        lines_every_20_ms(&mut fixed, 5);
        assert_eq!(
            fixed.lines_waiting(),
            5,
            "85 ms of lines wait for a first pose"
        );
        // A line at 125 ms, more than 0.1 s past the first: everything goes in.
        let _ = one_beam(&mut fixed, 0, 125_000_000, &[echo(2.0, 0)], false);
        assert_eq!(fixed.lines_waiting(), 0);
        let _ = one_beam(&mut fixed, 0, 200_000_000, &[echo(2.0, 0)], false);
        assert_eq!(fixed.lines_waiting(), 0, "after the first wait, no more");
        // A localisation that speaks within the wait places the first lines with its pose: no
        // unposed line, no start-over. The machine stands 5 m from the world origin, so lines
        // placed unposed would be 5 m off and the cloud would start over.
        let mut late = Scorer::new(Params::default(), &mount());
        lines_every_20_ms(&mut late, 3);
        assert_eq!(late.lines_waiting(), 3);
        for k in 1..=3u64 {
            let mut p = driving_pose(k);
            p.pose.translation = DVec3::new(5.0, 0.0, 0.0);
            let _ = late.push_pose(p);
        }
        assert_eq!(late.lines_waiting(), 0);
        let out = late.finish().unwrap();
        assert!(
            !out.no_pose && !out.rebased,
            "{:?}",
            (out.no_pose, out.rebased)
        );
    }

    #[test]
    fn a_sweep_ended_by_a_waiting_line_is_returned_by_the_pose_that_places_it() {
        let mut s = Scorer::new(Params::default(), &mount());
        let _ = s.push_pose(driving_pose(0));
        assert!(one_beam(&mut s, 0, 5_000_000, &[echo(2.0, 0)], true).is_none());
        let out = s
            .push_pose(driving_pose(1))
            .expect("the sweep its last line ended");
        assert_eq!((out.sweep_id, out.points_in), (0, 1));
        assert!(s.finish().is_none());
    }

    /// Gives the scorer's registration a reference of flat ground (4 m square, 0.1 m apart) and
    /// returns its points.
    fn flat_reference(s: &mut Scorer) -> Vec<DVec3> {
        let ground: Vec<DVec3> = (0..40)
            .flat_map(|i| {
                (0..40).map(move |j| DVec3::new(f64::from(i) * 0.1, f64::from(j) * 0.1, 0.0))
            })
            .collect();
        let params = s.params.registration.clone();
        s.registrar
            .set_reference(crate::registration::Reference::build(
                &ground,
                LocalFrame::default(),
                &params,
            ));
        ground
    }

    #[test]
    fn registration_turned_off_drops_its_correction() {
        let mut s = Scorer::new(Params::default(), &mount());
        // A correction of −5 cm in z: ground seen 5 cm above where the last sweep had it.
        let ground = flat_reference(&mut s);
        let params = s.params.registration.clone();
        let raised: Vec<DVec3> = ground
            .iter()
            .map(|p| *p + DVec3::new(0.0, 0.0, 0.05))
            .collect();
        s.registrar.register(&raised, &params);
        let z = s.registrar.correction().translation.z;
        assert!((z + 0.05).abs() < 1e-3, "{z}");
        let mut off = Params::default();
        off.registration.enabled = false;
        s.set_params(off);
        assert_eq!(s.registrar.correction(), crate::geometry::Rigid::IDENTITY);
        assert!(!s.registrar.has_reference());
    }

    #[test]
    fn a_reload_that_switches_the_placement_loses_no_line() {
        let mut s = Scorer::new(fixed_scanner(), &mount());
        flat_reference(&mut s);
        let mut t = 0;
        let mut lines = |s: &mut Scorer, n: usize| {
            for _ in 0..n {
                t += 10_000_000; // 10 ms apart: a chunk (0.5 s) is never whole here
                let _ = one_beam(s, 1, t, &[echo(5.0, 100)], false);
            }
        };
        lines(&mut s, 3);
        assert_eq!((s.chunk.len(), s.cloud.counters().points), (3, 0), "held");
        let mut at_once = fixed_scanner();
        at_once.registration.placement = Placement::AtOnce;
        s.set_params(at_once);
        lines(&mut s, 2);
        assert!(s.chunk.is_empty(), "the held lines went in first");
        assert_eq!(s.cloud.counters().points, 5);
        assert_eq!(s.at_once.as_ref().map(|c| c.points.len()), Some(2));
        s.set_params(fixed_scanner());
        lines(&mut s, 1);
        assert!(s.at_once.is_none(), "the at-once chunk was aligned");
        assert_eq!((s.chunk.len(), s.cloud.counters().points), (1, 5));
    }

    #[test]
    fn a_sweeps_tail_goes_in_line_by_line() {
        // Sweep 1: 100 lines 10 ms apart, a span of 0.99 s. In sweep 2 the lines wait for their
        // chunk (0.5 s) until the last `tail-s` (0.1 s) of the span sweep 1 foretells: from the
        // line at 0.89 s on, what waits is aligned and each line goes in as it comes.
        let mut s = Scorer::new(fixed_scanner(), &mount());
        flat_reference(&mut s);
        let tail = s.params.registration.tail_s;
        assert_eq!(tail, 0.1);
        let line = |s: &mut Scorer, sweep: u64, t: u64, ends: bool| {
            let before = s.cloud.counters().points;
            let _ = one_beam(s, sweep, t, &[echo(5.0, 100)], ends);
            (s.chunk.len(), s.cloud.counters().points - before)
        };
        for k in 1..=100u64 {
            line(&mut s, 1, k * 10_000_000, k == 100);
        }
        // Sweep 1's few points give no reference to align to; the flat one again.
        flat_reference(&mut s);
        let mut seen = Vec::new();
        for k in 0..100u64 {
            seen.push(line(&mut s, 2, 1_010_000_000 + k * 10_000_000, false));
        }
        // The first chunk (lines 0–49) is placed by line 50, which starts the next.
        assert_eq!(seen[49], (50, 0));
        assert_eq!(seen[50], (0, 51));
        assert_eq!(seen[88], (38, 0), "held for its chunk");
        assert_eq!(
            seen[89],
            (0, 39),
            "the chunk aligned early, and the tail's first line in"
        );
        for (k, &(held, placed)) in seen.iter().enumerate().skip(90) {
            assert_eq!((held, placed), (0, 1), "line {k}: in as it came");
        }
        // Past the foretold span by more than the tail, a longer sweep is chunked again.
        let (held, placed) = line(&mut s, 2, 1_010_000_000 + 110 * 10_000_000, false);
        assert_eq!((held, placed), (1, 0));
    }

    #[test]
    fn a_sweep_whose_reversal_falls_between_lines_ends_at_the_next_sweeps_first_line() {
        // No line of sweep 1 says it ends the sweep: the reversal fell between two lines, and
        // the first line of sweep 2 is the first to tell. It waits for its chunk, but sweep 1
        // is scored as it comes, with or without a tail, its lines all in.
        for tail_s in [0.1, 0.0] {
            let mut params = fixed_scanner();
            params.registration.tail_s = tail_s;
            let mut s = Scorer::new(params, &mount());
            flat_reference(&mut s);
            for k in 1..=100u64 {
                let _ = one_beam(&mut s, 1, k * 10_000_000, &[echo(5.0, 100)], k == 100);
            }
            // Sweep 1's few points give no reference to align to; the flat one again.
            flat_reference(&mut s);
            for k in 0..100u64 {
                let out = one_beam(
                    &mut s,
                    2,
                    1_010_000_000 + k * 10_000_000,
                    &[echo(5.0, 100)],
                    false,
                );
                assert!(out.is_none(), "tail {tail_s}: sweep 2 open at line {k}");
            }
            let out = one_beam(&mut s, 3, 2_010_000_000, &[echo(5.0, 100)], false);
            let out = out.unwrap_or_else(|| panic!("tail {tail_s}: sweep 2 scored at once"));
            assert_eq!(
                (out.sweep_id, out.lines, out.points_in),
                (2, 100, 100),
                "tail {tail_s}"
            );
            assert_eq!(
                s.chunk.len(),
                1,
                "tail {tail_s}: the new line waits for its chunk"
            );
            assert!(s.open.is_none(), "tail {tail_s}");
        }
    }

    #[test]
    fn a_tail_is_foretold_only_from_a_whole_sweep_before() {
        let meta = |sweep: u64, ms: u64| LineMeta {
            sweep_id: sweep,
            first_beam_ns: ms * 1_000_000,
            beam_interval_ns: 1000.0,
            start_angle_rad: 0.0,
            step_rad: 0.01,
            beam_count: 1,
            echo_count: 1,
            ends_sweep: false,
        };
        let (tail, chunk) = (100_000_000, 500_000_000);
        let mut spans = SweepSpans::default();
        // The first sweep has nothing to foretell its end: never a tail.
        assert!(
            (0..=2000)
                .step_by(10)
                .all(|ms| !spans.in_tail(&meta(1, ms), tail, chunk))
        );
        // Sweep 2 (foretold 2 s): its tail from 1.9 s to 2.1 s after its first line.
        let tails: Vec<u64> = (0..=2500)
            .step_by(50)
            .filter(|&ms| spans.in_tail(&meta(2, 3000 + ms), tail, chunk))
            .collect();
        assert_eq!(tails, [1900, 1950, 2000, 2050, 2100]);
        // Off (0 s): never.
        let mut spans = SweepSpans::default();
        for (sweep, ms) in [(1, 0), (1, 2000), (2, 3000), (2, 4990)] {
            assert!(!spans.in_tail(&meta(sweep, ms), 0, chunk));
        }
        // Sweeps of 0.3 s, shorter than a chunk: no tail (it would leave them unaligned).
        let mut spans = SweepSpans::default();
        for sweep in 1..5u64 {
            for ms in (0..=300).step_by(10) {
                assert!(!spans.in_tail(&meta(sweep, sweep * 1000 + ms), tail, chunk));
            }
        }
    }

    #[test]
    fn the_clouds_grids_take_the_vehicles_heading_when_it_starts() {
        // The vehicle faces 40° when the first line arrives: the cloud's frame takes that heading
        // (its grids turn with the machine, not with the world's axes), and keeps it while the
        // vehicle turns on, so one sweep's voxels stay put.
        let mut s = Scorer::new(Params::default(), &mount());
        for (t, yaw) in [(0u64, 40f64), (10_000_000_000, 130.0)] {
            let _ = s.push_pose(StampedPose {
                stamp_ns: t,
                pose: Rigid {
                    rotation: DQuat::from_rotation_z(yaw.to_radians()),
                    translation: DVec3::new(512_345.6, 6_543_210.9, 120.0),
                },
            });
        }
        one_beam(&mut s, 0, 0, &[echo(2.0, 0)], false);
        one_beam(&mut s, 0, 5_000_000_000, &[echo(2.0, 0)], false);
        let out = s.finish().unwrap();
        assert!(
            (out.local.yaw.to_degrees() - 40.0).abs() < 1e-9,
            "{}",
            out.local.yaw
        );
        // The first point sits half a voxel into the frame along each of its axes.
        assert!(
            out.points
                .iter()
                .any(|p| { (out.local.to_local(p.position) - DVec3::splat(0.05)).length() < 1e-6 })
        );
    }

    #[test]
    fn the_first_pose_starts_the_cloud_over() {
        // Beams before any pose are placed, once the first lines have waited pose-wait-s (0.1 s)
        // for one, as if the vehicle stood at the world origin; when the first pose comes later
        // (the machine is 20 m out), those points are of nowhere: the cloud starts over, and the
        // sweep holds only what was placed with a pose.
        let mut s = Scorer::new(Params::default(), &mount());
        one_beam(&mut s, 0, 1_000_000, &[echo(2.0, 0)], false);
        one_beam(&mut s, 0, 2_000_000, &[echo(3.0, 0)], false);
        one_beam(&mut s, 0, 200_000_000, &[echo(3.5, 0)], false);
        assert_eq!(
            s.lines_waiting(),
            0,
            "no localisation after 0.1 s: placed unposed"
        );
        let _ = s.push_pose(StampedPose {
            stamp_ns: 250_000_000,
            pose: Rigid {
                rotation: DQuat::IDENTITY,
                translation: DVec3::new(-20.0, 0.0, 0.0),
            },
        });
        one_beam(&mut s, 0, 300_000_000, &[echo(4.0, 0)], false);
        let out = s.finish().unwrap();
        assert_eq!(out.points.len(), 1, "only the posed beam");
        let x = -20.0 + 4.0 * 30f64.to_radians().cos();
        assert!(
            (out.points[0].position.x - x).abs() < 1e-6,
            "{}",
            out.points[0].position
        );
        assert!(!out.no_pose && out.rebased);
        assert_eq!(out.cloud.rebases, 1);
        assert_eq!(out.chosen, None, "no choice held from part of a sweep");
        // With poses from then on, nothing more starts over.
        one_beam(&mut s, 1, 400_000_000, &[echo(4.0, 0)], false);
        let out = s.finish().unwrap();
        assert!(!out.rebased && out.cloud.rebases == 1);
    }

    /// Drives along x at 10 m/s with a pose every `every_ms` from t = 0, the position `at(t_s)`
    /// added; a one-beam line every 20 ms from 5 ms to 785 ms in one sweep. Returns the sweep.
    fn drive_with(params: Params, every_ms: u64, at: impl Fn(f64) -> DVec3) -> SweepOutput {
        let mut s = Scorer::new(params, &mount());
        let mut k = 0u64;
        while k * every_ms <= 800 {
            let t = k * every_ms * 1_000_000;
            let t_s = t as f64 * 1e-9;
            let _ = s.push_pose(StampedPose {
                stamp_ns: t,
                pose: Rigid {
                    rotation: DQuat::IDENTITY,
                    translation: DVec3::new(10.0 * t_s, 0.0, 0.0) + at(t_s),
                },
            });
            k += 1;
        }
        for line in 0..40u64 {
            assert!(
                one_beam(
                    &mut s,
                    0,
                    line * 20_000_000 + 5_000_000,
                    &[echo(2.0, 0)],
                    false
                )
                .is_none()
            );
        }
        s.finish().unwrap()
    }

    /// The points' x, sorted.
    fn xs(out: &SweepOutput) -> Vec<f64> {
        let mut x: Vec<f64> = out.points.iter().map(|p| p.position.x).collect();
        x.sort_by(f64::total_cmp);
        x
    }

    #[test]
    fn a_position_jump_starts_the_cloud_over_where_the_vehicle_landed() {
        // At t = 0.39 s the fix jumps 3 km east (a GNSS fix after dead reckoning): what was placed
        // before is in a frame the jump says was off. The cloud starts over, once, and holds only
        // what was placed after; the line between the poses either side of the jump (at 385 ms,
        // interpolated 750 m along it) is dropped.
        let jump = |t: f64| DVec3::new(if t > 0.39 { 3000.0 } else { 0.0 }, 0.0, 0.0);
        let out = drive_with(Params::default(), 20, jump);
        assert!(out.rebased);
        assert_eq!(out.cloud.rebases, 1);
        assert_eq!(out.chosen, None, "no choice held from part of a sweep");
        let x = xs(&out);
        // Lines at 405..785 ms: 20 of them, the beam 2·cos 30° ahead of x = 3000 + 10·t.
        assert_eq!(x.len(), 20, "{x:?}");
        let ahead = 2.0 * 30f64.to_radians().cos();
        assert!((x[0] - (3004.05 + ahead)).abs() < 0.06, "{}", x[0]);
        // Poses at 10 Hz: the four lines between the poses at 0.3 and 0.4 s are interpolated
        // across the jump, and dropped; still one start-over.
        let jump = |t: f64| DVec3::new(if t > 0.35 { 3000.0 } else { 0.0 }, 0.0, 0.0);
        let out = drive_with(Params::default(), 100, jump);
        assert_eq!(out.cloud.rebases, 1);
        let x = xs(&out);
        assert_eq!(x.len(), 20, "lines from 405 ms on: {x:?}");
        assert!(x[0] > 3004.0, "{}", x[0]);
        // Smoothed poses (0.5 s): the window leaves the jump out until it stands, then the
        // placement steps once.
        let smoothed = Params {
            pose_smoothing_s: 0.2,
            ..Params::default()
        };
        let out = drive_with(smoothed, 20, |t| jump(t + 0.04));
        assert_eq!(out.cloud.rebases, 1);
        let x = xs(&out);
        assert!(x.iter().all(|&x| x > 3000.0), "{x:?}");
        assert!(x.len() >= 15, "{x:?}");
    }

    #[test]
    fn a_step_a_machine_can_make_or_a_lone_outlier_smoothed_out_keeps_the_cloud() {
        // A correction of 1.5 m between two poses 20 ms apart (an RTK fix regained): within
        // reach (2 m and 20 m/s), so the cloud keeps what it holds.
        let step = |t: f64| DVec3::new(if t > 0.39 { 1.5 } else { 0.0 }, 0.0, 0.0);
        let out = drive_with(Params::default(), 20, step);
        assert!(!out.rebased && out.cloud.rebases == 0);
        assert_eq!(xs(&out).len(), 40);
        // Poses stop for 1 s, while the machine drives 10 m: the lines meanwhile are placed
        // with the last pose held (stale), and the step after is within the gap's reach.
        let mut s = Scorer::new(Params::default(), &mount());
        let at = |t_ms: u64| StampedPose {
            stamp_ns: t_ms * 1_000_000,
            pose: Rigid {
                rotation: DQuat::IDENTITY,
                translation: DVec3::new(10.0 * t_ms as f64 * 1e-3, 0.0, 0.0),
            },
        };
        for t_ms in (0..=1780).step_by(20) {
            if !(300..1300).contains(&t_ms) {
                let _ = s.push_pose(at(t_ms));
            }
            let _ = one_beam(
                &mut s,
                0,
                t_ms * 1_000_000 + 5_000_000,
                &[echo(2.0, 0)],
                false,
            );
        }
        let out = s.finish().unwrap();
        assert!(out.stale_pose);
        assert!(!out.rebased && out.cloud.rebases == 0);
        let ahead = 2.0 * 30f64.to_radians().cos();
        assert!(
            (xs(&out)[0] - (0.05 + ahead)).abs() < 0.06,
            "the first line kept"
        );
        // One fix 1 km off, smoothed: left out, nothing starts over, every line is placed.
        let smoothed = Params {
            pose_smoothing_s: 0.2,
            ..Params::default()
        };
        let lone = |t: f64| DVec3::new(0.0, if (t - 0.4).abs() < 1e-9 { 1000.0 } else { 0.0 }, 0.0);
        let out = drive_with(smoothed, 20, lone);
        assert!(!out.rebased && out.cloud.rebases == 0);
        let x = xs(&out);
        assert_eq!(x.len(), 40);
        assert!(out.points.iter().all(|p| p.position.y.abs() < 0.01));
    }

    #[test]
    fn a_first_pose_at_the_origin_keeps_the_cloud() {
        // A fixed scanner that starts publishing its (identity) pose: nothing was misplaced.
        let mut s = Scorer::new(Params::default(), &mount());
        one_beam(&mut s, 0, 1_000_000, &[echo(2.0, 0)], false);
        let _ = s.push_pose(StampedPose {
            stamp_ns: 1_500_000,
            pose: Rigid::IDENTITY,
        });
        one_beam(&mut s, 0, 2_000_000, &[echo(3.0, 0)], false);
        let out = s.finish().unwrap();
        assert_eq!(out.points.len(), 2);
        assert!(!out.rebased && out.cloud.rebases == 0);
    }

    #[test]
    fn a_range_in_mid_air_between_a_silhouette_and_its_background_is_a_mixed_pixel() {
        let step = 0.25f64.to_radians();
        // A pile's edge at 10 m, the ground behind it at 18 m, one beam between at 14 m.
        let line = [10.0, 10.0, 10.0, 14.0, 18.0, 18.0];
        let r: Vec<Option<f64>> = line.iter().map(|v| Some(*v)).collect();
        assert_eq!(
            mixed_pixels(&r, step, 4.0),
            vec![false, false, false, true, false, false]
        );
        // A surface seen across the beams (a flank 10 m out, 1 cm more each beam) is no mixed
        // pixel: the segment to each neighbour is far from the beam's direction.
        let flank: Vec<Option<f64>> = (0..6).map(|i| Some(10.0 + 0.01 * f64::from(i))).collect();
        assert!(mixed_pixels(&flank, step, 4.0).iter().all(|m| !m));
        // The boundary: from 14 m, the neighbour at 10 m lies 0.62° off the beam and the one at
        // 18 m 1.12° off (18 m · sin 0.25° over 4 m).
        assert!(mixed_pixels(&r, step, 1.2)[3] && !mixed_pixels(&r, step, 1.0)[3]);
        // No echo beside it, or the rule off: kept.
        let gap = [Some(10.0), Some(14.0), None];
        assert_eq!(mixed_pixels(&gap, step, 4.0), vec![false; 3]);
        assert!(mixed_pixels(&r, step, 0.0).iter().all(|m| !m));
    }

    /// The scorer leaves mixed pixels out of the cloud and counts them, sweep after sweep.
    #[test]
    fn mixed_pixels_are_left_out_and_counted() {
        let step = 0.25f64.to_radians();
        let line = [10.0f32, 10.0, 10.0, 14.0, 18.0, 18.0];
        let echoes: Vec<Echo> = line.iter().map(|r| echo(*r, 50)).collect();
        let meta = |sweep: u64| LineMeta {
            sweep_id: sweep,
            first_beam_ns: 1 + sweep * 1_000_000,
            beam_interval_ns: 1000.0,
            start_angle_rad: -0.01,
            step_rad: step,
            beam_count: line.len(),
            echo_count: 1,
            ends_sweep: false,
        };
        let mut s = Scorer::new(fixed_scanner(), &mount());
        let _ = s.push_line(&meta(0), &echoes);
        let out = s
            .push_line(&meta(1), &echoes)
            .expect("a new sweep id ends the first");
        assert_eq!((out.points_in, out.mixed_pixels), (5, 1));
        let out = s.finish().expect("the second sweep");
        assert_eq!((out.points_in, out.mixed_pixels), (5, 2));
        // The rule off: every beam a point, none counted.
        let mut s = Scorer::new(
            Params {
                mixed_pixel_deg: 0.0,
                ..Params::default()
            },
            &mount(),
        );
        let _ = s.push_line(&meta(0), &echoes);
        let out = s.finish().expect("one sweep");
        assert_eq!((out.points_in, out.mixed_pixels), (6, 0));
    }
}
