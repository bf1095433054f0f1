//! The scorer thread: scan lines (zero-copy, woken by the scan-line event) and vehicle poses in,
//! one candidate set per sweep out. The scoring itself is the `scorer` crate, sans-IO; this is the
//! shell that feeds it, publishes what it finds, applies SIGHUP's new settings and writes the
//! snapshots SIGUSR1 asks for.

use crate::iox;
use assembly::wire;
pub use assembly::wire::{Counters, message, method_code};
use pilepose_config::{Config, Debug, Mount, Scorer as ScorerParams};
use scorer::incremental::{Echo, Scorer, SweepOutput};
use scorer::params::Method;
use scorer::pose_gate::PoseGate;
use shm_types::open;
use shm_types::{ScoredCloudHeader, ScoredPoint, VehiclePose, method, monotonic_ns};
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

/// Passes a published pose through the gate into the scorer; a refused one is counted and logged
/// (the first of them, then at every power of two, so a publisher gone wrong cannot flood the log).
/// Returns a sweep that the lines waiting for this pose ended.
fn take_pose(
    p: &VehiclePose,
    gate: &mut PoseGate,
    scorer: &mut Scorer,
    counters: &mut Counters,
) -> Option<SweepOutput> {
    let mut out = None;
    match gate.check(&assembly::feed::pose_input(p), monotonic_ns()) {
        Ok(pose) => out = scorer.push_pose(pose),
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
    out
}

type CloudPublisher = iceoryx2::port::publisher::Publisher<
    iceoryx2::service::ipc::Service,
    [ScoredPoint],
    ScoredCloudHeader,
>;

/// Publishes the cloud a sweep was scored on, each point with its class.
fn publish_cloud(publisher: &CloudPublisher, out: &SweepOutput, last_line_ns: u64) {
    let mut sample = match publisher.loan_slice_uninit(out.points.len()) {
        Ok(s) => s,
        Err(e) => {
            log::debug!("scored cloud not sent: {e:?}");
            return;
        }
    };
    *sample.user_header_mut() = wire::cloud_header(out, last_line_ns, monotonic_ns());
    let sample = sample.write_from_fn(|i| wire::cloud_point(out, i));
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
        if out.choice.shifted {
            // Not a change of place, so not worth the info line; a person asking why the goal
            // moved by a few centimetres or degrees finds it here.
            let c = &out.result.candidates[i];
            log::debug!(
                "sweep {}: the choice moved within its place, to ({:.2}, {:.2}) heading {:.1}°, score {:.3}: its own pose fell behind by more than max-deficit",
                out.sweep_id,
                c.position.x,
                c.position.y,
                c.heading.to_degrees(),
                c.score
            );
        }
        return;
    }
    let c = &out.result.candidates[i];
    log::info!(
        "sweep {}: attack at ({:.2}, {:.2}) heading {:.1}°, score {:.3} (D_C {:.3}/m, D_S {:.3}, {:.2} m³ in reach): {}",
        out.sweep_id,
        c.position.x,
        c.position.y,
        c.heading.to_degrees(),
        c.score,
        c.q.dc,
        c.q.ds,
        c.q.volume,
        out.choice
            .change
            .map_or("a new choice", scorer::hysteresis::Change::describe)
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
    // Poses before lines: every line this scorer hears was published after it could hear the
    // localisation, so a pose (the service's history, or the next one) is queued before the
    // first lines' wait for one runs out (`scorer.pose-wait-s`).
    let pose_svc = iox::retry("the vehicle-pose service", ipc_cfg, || {
        open::vehicle_pose(&node, limits)
    })?;
    let poses = iox::retry("the vehicle-pose subscriber", ipc_cfg, || {
        pose_svc.subscriber_builder().create()
    })?;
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
    let cand_notifier = iox::notifier("the candidate", ipc_cfg, || open::candidates_event(&node))?;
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
    let wake = iox::listener("the scan-line", ipc_cfg, || open::scan_line_event(&node))?;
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
        // Everything a scored sweep goes out as: the candidates, the cloud, the log, a snapshot.
        let publish = |out: &SweepOutput,
                       took: u64,
                       sweeps: u64,
                       params: &ScorerParams,
                       counters: &mut Counters,
                       debug: &Debug| {
            let mut msg = message(out, params, counters, took);
            msg.sweeps_scored = sweeps;
            msg.published_ns = monotonic_ns();
            if let Err(e) = candidates.send_copy(msg) {
                log::debug!("candidates not sent: {e:?}");
            } else if let Err(e) = cand_notifier.notify() {
                log::debug!("candidates' listeners not woken: {e:?}");
            }
            counters.pose_refused = false;
            publish_cloud(&cloud, out, took);
            log_choice(out);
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
                    Some(dir) => match snapshot(dir, out) {
                        Ok((ply, json)) => log::info!("snapshot: {ply}, {json}"),
                        Err(e) => log::error!("snapshot failed: {e}"),
                    },
                    None => log::warn!("SIGUSR1: no [debug] snapshot-dir configured"),
                }
            }
        };
        loop {
            // Poses first, so that every line finds the poses up to its own time (a line that
            // still waits for its pose is placed when the pose comes).
            while let Ok(Some(sample)) = poses.receive() {
                let took = monotonic_ns();
                if let Some(out) =
                    take_pose(sample.payload(), &mut gate, &mut scorer, &mut counters)
                {
                    let sweeps = scorer.sweeps_scored();
                    publish(&out, took, sweeps, &params, &mut counters, &debug);
                }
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
            if let Some(out) = scorer.push_line(&meta, &echoes) {
                let sweeps = scorer.sweeps_scored();
                publish(&out, took, sweeps, &params, &mut counters, &debug);
            }
        }
        if !got {
            // Sleep until the driver says a line is there (or 100 ms pass, to see the stop flag).
            let _ = wake.timed_wait(|_| {}, Duration::from_millis(100));
        }
    }
    Ok(())
}
