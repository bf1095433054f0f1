//! The scorer thread: scan lines (zero-copy, woken by the scan-line event) and vehicle poses in,
//! one candidate set per sweep out. The scoring itself is the `scorer` crate, sans-IO; this is the
//! shell that feeds it, publishes what it finds, applies SIGHUP's new settings and writes the
//! snapshots SIGUSR1 asks for.

use crate::iox;
use pilepose_config::{Config, Debug, Mount, Scorer as ScorerParams};
use scorer::features::Class;
use scorer::incremental::{Echo, Scorer, SweepOutput};
use scorer::params::Method;
use scorer::pose_gate::{PoseCounters, PoseGate};
use shm_types::open;
use shm_types::{
    AttackCandidate, AttackCandidates, MAX_CANDIDATES, ScoredCloudHeader, ScoredPoint, VehiclePose,
    candidate_flags, method, monotonic_ns, point_class,
};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

/// New settings from SIGHUP, waiting for the scorer thread.
#[derive(Debug, Default)]
pub struct Reload {
    pending: Mutex<Option<(ScorerParams, Mount, Debug)>>,
}

impl Reload {
    /// Hands new settings over.
    pub fn offer(&self, scorer: ScorerParams, mount: Mount, debug: Debug) {
        let mut p = self.pending.lock().unwrap_or_else(|e| e.into_inner());
        *p = Some((scorer, mount, debug));
    }

    fn take(&self) -> Option<(ScorerParams, Mount, Debug)> {
        self.pending
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .take()
    }
}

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

/// The weighted methods, as a log line shows them (`D` or `0.5·C + 1·D`).
pub fn weights_text(w: &scorer::params::MethodWeights) -> String {
    let on: Vec<(Method, f64)> = w.all().into_iter().filter(|e| e.1 > 0.0).collect();
    if on.len() == 1 {
        return format!("method {}", method::name(method_code(on[0].0)));
    }
    let parts: Vec<String> = on
        .iter()
        .map(|(m, x)| format!("{x}·{}", method::name(method_code(*m))))
        .collect();
    format!("methods {}", parts.join(" + "))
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

/// A published pose as the gate reads it.
/// Passes a published pose through the gate into the scorer; a refused one is counted and logged
/// (the first of them, then at every power of two, so a publisher gone wrong cannot flood the log).
fn take_pose(p: &VehiclePose, gate: &mut PoseGate, scorer: &mut Scorer, counters: &mut Counters) {
    match gate.check(&assembly::feed::pose_input(p), monotonic_ns()) {
        Ok(pose) => scorer.push_pose(pose),
        Err(why) => {
            counters.pose_refused = true;
            let c = gate.counters();
            let n = c.rejected_content + c.rejected_stamp;
            if n.is_power_of_two() {
                log::warn!(
                    "scorer: a vehicle pose refused, {why} (stamp {} ns, position {:?}, orientation {:?}); {n} refused in all",
                    p.stamp_ns,
                    p.position,
                    p.orientation
                );
            }
        }
    }
    counters.poses = gate.counters();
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

type CloudPublisher = iceoryx2::port::publisher::Publisher<
    iceoryx2::service::ipc::Service,
    [ScoredPoint],
    ScoredCloudHeader,
>;

/// Publishes the cloud a sweep was scored on, each point with its class, as offsets from the
/// cloud's local origin (f32 keeps millimetres there, wherever the site is).
fn publish_cloud(publisher: &CloudPublisher, out: &SweepOutput, last_line_ns: u64) {
    let origin = out.local.origin;
    let r = &out.result;
    let mut sample = match publisher.loan_slice_uninit(out.points.len()) {
        Ok(s) => s,
        Err(e) => {
            log::debug!("scored cloud not sent: {e:?}");
            return;
        }
    };
    *sample.user_header_mut() = ScoredCloudHeader {
        sweep_id: out.sweep_id,
        last_line_ns,
        published_ns: monotonic_ns(),
        origin: origin.to_array(),
        count: out.points.len() as u32,
        reserved: 0,
    };
    let sample = sample.write_from_fn(|i| ScoredPoint {
        offset: (out.points[i].position - origin).as_vec3().to_array(),
        cluster: r
            .clusters
            .get(i)
            .copied()
            .flatten()
            .unwrap_or(point_class::NO_CLUSTER),
        class: r.classes.get(i).map_or(point_class::UNKNOWN, |&c| c as u8),
        reserved: [0; 3],
    });
    if let Err(e) = sample.send() {
        log::debug!("scored cloud not sent: {e:?}");
    }
}

fn log_choice(out: &SweepOutput) {
    let Some(i) = out.choice.index else {
        if out.choice.gone {
            log::info!(
                "sweep {}: no attack pose (the pile is out of view)",
                out.sweep_id
            );
        }
        return;
    };
    if !out.choice.new {
        return;
    }
    let c = &out.result.candidates[i];
    log::info!(
        "sweep {}: attack at ({:.2}, {:.2}) heading {:.1}°, score {:.3} (D_C {:.3}/m, D_S {:.3}, {:.2} m³ in reach){}",
        out.sweep_id,
        c.position.x,
        c.position.y,
        c.heading.to_degrees(),
        c.score,
        c.q.dc,
        c.q.ds,
        c.q.volume,
        if out.choice.gone {
            "; the previous one is gone"
        } else {
            ""
        }
    );
}

fn snapshot(dir: &str, out: &SweepOutput) -> Result<(String, String), String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("{dir}: {e}"))?;
    let base = format!("{dir}/sweep-{}", out.sweep_id);
    let ply = scorer::report::ply(
        &out.points,
        out.local,
        &out.result.classes,
        &out.result.clusters,
        &format!("pileposed sweep {}", out.sweep_id),
    );
    std::fs::write(format!("{base}.ply"), ply).map_err(|e| format!("{base}.ply: {e}"))?;
    let published: Vec<_> = out.top.iter().map(|&i| out.result.candidates[i]).collect();
    let top: Vec<usize> = (0..published.len()).collect();
    let json = scorer::report::result_json(&out.result, &published, &top);
    std::fs::write(format!("{base}.json"), json).map_err(|e| format!("{base}.json: {e}"))?;
    Ok((format!("{base}.ply"), format!("{base}.json")))
}

/// Runs until `stop`. Adds one to `endpoints_up` once its iceoryx2 endpoints exist.
pub fn run(
    cfg: &Config,
    ipc_cfg: &iceoryx2::config::Config,
    stop: &AtomicBool,
    endpoints_up: &AtomicUsize,
    reload: &Reload,
    snapshot_wanted: &Arc<AtomicBool>,
) -> Result<(), String> {
    let node = iox::node(ipc_cfg, "pileposed-scorer")?;
    let limits = iox::limits(cfg);
    let lines_svc = iox::retry("the scan-line service", ipc_cfg, || {
        open::scan_lines(&node, limits)
    })?;
    let lines = iox::retry("the scan-line subscriber", ipc_cfg, || {
        lines_svc
            .subscriber_builder()
            .buffer_size(cfg.ipc.subscriber_buffer)
            .create()
    })?;
    let cand_svc = iox::retry("the candidate service", ipc_cfg, || {
        open::candidates(&node, limits)
    })?;
    let candidates = iox::retry("the candidate publisher", ipc_cfg, || {
        cand_svc.publisher_builder().create()
    })?;
    let cloud_svc = iox::retry("the scored-cloud service", ipc_cfg, || {
        open::cloud(&node, limits)
    })?;
    let cloud = iox::retry("the scored-cloud publisher", ipc_cfg, || {
        cloud_svc
            .publisher_builder()
            .initial_max_slice_len(open::CLOUD_INITIAL_POINTS)
            .allocation_strategy(iceoryx2::prelude::AllocationStrategy::PowerOfTwo)
            .create()
    })?;
    let lines_event = iox::retry("the scan-line event", ipc_cfg, || {
        open::scan_line_event(&node)
    })?;
    let wake = iox::retry("the scan-line listener", ipc_cfg, || {
        lines_event.listener_builder().create()
    })?;
    let pose_svc = iox::retry("the vehicle-pose service", ipc_cfg, || {
        open::vehicle_pose(&node, limits)
    })?;
    let poses = iox::retry("the vehicle-pose subscriber", ipc_cfg, || {
        pose_svc.subscriber_builder().create()
    })?;
    endpoints_up.fetch_add(1, Ordering::SeqCst);
    let mut params = cfg.scorer.clone();
    let mut mount_now = cfg.mount.clone();
    let mut debug = cfg.debug.clone();
    let mut scorer = Scorer::new(params.clone(), &cfg.mount);
    let mut counters = Counters::default();
    let mut gate = PoseGate::new();
    let mut last_sequence: Option<u64> = None;
    let mut echoes: Vec<Echo> = Vec::new();
    log::info!(
        "scorer: ranking by {}, top {}, voxels of {} m over {} sweep(s)",
        weights_text(&params.ranking.weights),
        params.top_k,
        params.cloud.voxel_m,
        params.cloud.window_sweeps
    );
    while !stop.load(Ordering::Relaxed) {
        if let Some((p, mount, d)) = reload.take() {
            if p != params {
                scorer.set_params(p.clone());
                params = p;
                log::info!("scorer: new [scorer] settings applied");
            }
            if mount != mount_now {
                scorer.set_mount(&mount);
                log::info!("scorer: new [mount] applied; the cloud starts over");
                mount_now = mount;
            }
            debug = d;
        }
        let mut got = false;
        loop {
            // Poses first, so that every line finds the poses up to its own time.
            while let Ok(Some(sample)) = poses.receive() {
                take_pose(sample.payload(), &mut gate, &mut scorer, &mut counters);
            }
            let Ok(Some(sample)) = lines.receive() else {
                break;
            };
            got = true;
            let h = *sample.user_header();
            if let Some(prev) = last_sequence
                && h.sequence > prev + 1
            {
                let missed = h.sequence - prev - 1;
                counters.lines_missed += missed;
                log::warn!(
                    "scorer: missed {missed} scan line(s) (its queue was full); {} in all",
                    counters.lines_missed
                );
            }
            last_sequence = Some(h.sequence);
            let meta = assembly::feed::line_meta(&h);
            assembly::feed::echoes(sample.payload(), &mut echoes);
            drop(sample);
            let took = monotonic_ns();
            let Some(out) = scorer.push_line(&meta, &echoes) else {
                continue;
            };
            let mut msg = message(&out, &params, &counters, took);
            msg.sweeps_scored = scorer.sweeps_scored();
            msg.published_ns = monotonic_ns();
            if let Err(e) = candidates.send_copy(msg) {
                log::debug!("candidates not sent: {e:?}");
            }
            counters.pose_refused = false;
            publish_cloud(&cloud, &out, took);
            log_choice(&out);
            let t = &out.result.times;
            log::debug!(
                "sweep {}: {} lines, {} voxels, {} piles, {} candidates, {:.1} ms to publish (statistics {:.1}, classes {:.1}, ground {:.1}, clusters {:.1}, surfaces {:.1}, candidates {:.1})",
                out.sweep_id,
                out.lines,
                out.voxels,
                out.result.piles,
                out.result.candidates.len(),
                (msg.published_ns - took) as f64 / 1e6,
                out.flush_ms,
                t.classify_ms,
                t.ground_ms,
                t.cluster_ms,
                t.surface_ms,
                t.candidates_ms
            );
            if snapshot_wanted.swap(false, Ordering::SeqCst) {
                match &debug.snapshot_dir {
                    Some(dir) => match snapshot(dir, &out) {
                        Ok((ply, json)) => log::info!("snapshot: {ply}, {json}"),
                        Err(e) => log::error!("snapshot failed: {e}"),
                    },
                    None => log::warn!("SIGUSR1: no [debug] snapshot-dir configured"),
                }
            }
        }
        if !got {
            // Sleep until the driver says a line is there (or 100 ms pass, to see the stop flag).
            let _ = wake.timed_wait(|_| {}, Duration::from_millis(100));
        }
    }
    Ok(())
}
