//! `pileposed replay FILE.mcap`: a recorded session (`pile-view record`) fed to the scorer again,
//! its candidates published as if live: at the recording's pace (or faster, or as fast as it
//! goes), on the same services, so that a planner, `pose-watch` or `pile-view` sees the session
//! again. Only with the `replay` feature (the default); a packaged daemon can leave it out.
//!
//! What is published: the recorded scan lines and vehicle poses (as the driver and the
//! localisation published them), and what the scorer makes of them now: a candidate set and a
//! scored cloud per sweep, and a status once a second. Every stamp is moved by one offset, so that
//! the session's first event happens now: subscribers that measure ages and latencies see sane
//! ones, and the scoring, which only compares stamps with each other, is unchanged.

use crate::iox;
use pilepose_config::Config;
use pilepose_recording::read::{Event, Recording};
use pilepose_recording::replay::Replayer;
use shm_types::{DaemonStatus, daemon_state, monotonic_ns, open};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// How fast.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Pace {
    /// This many times the recording's own pace (1: real time).
    Times(f64),
    /// As fast as the scorer goes.
    Max,
}

/// What was replayed.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Summary {
    /// Scan lines published and scored.
    pub lines: usize,
    /// Vehicle poses published and taken.
    pub poses: usize,
    /// Sweeps scored (candidate sets published).
    pub sweeps: usize,
    /// Wall-clock seconds it took.
    pub seconds: f64,
    /// Whether a stop request ended it before the recording did.
    pub stopped: bool,
    /// Per sweep, the milliseconds of the scorer call that completed it (the line or pose that
    /// ended it, to the candidates): what the daemon's `scoring` latency measures live.
    pub scoring_ms: Vec<f64>,
}

impl Summary {
    /// The median, 99th percentile and largest of [`Summary::scoring_ms`]; `None` with no sweep.
    pub fn scoring_percentiles(&self) -> Option<[f64; 3]> {
        let mut ms = self.scoring_ms.clone();
        if ms.is_empty() {
            return None;
        }
        ms.sort_by(f64::total_cmp);
        let at = |p: f64| ms[((ms.len() - 1) as f64 * p).round() as usize];
        Some([at(0.5), at(0.99), ms[ms.len() - 1]])
    }

    /// As JSON.
    pub fn json(&self) -> String {
        let scoring = match self.scoring_percentiles() {
            Some([median, p99, max]) => {
                format!("{{\"median\":{median:.3},\"p99\":{p99:.3},\"max\":{max:.3}}}")
            }
            None => "null".into(),
        };
        format!(
            "{{\"lines\":{},\"poses\":{},\"sweeps\":{},\"seconds\":{:.3},\"stopped\":{},\"scoring_ms\":{scoring}}}",
            self.lines, self.poses, self.sweeps, self.seconds, self.stopped
        )
    }
}

fn shift(t: u64, by: i128) -> u64 {
    (i128::from(t) + by).clamp(0, i128::from(u64::MAX)) as u64
}

/// The event with every stamp moved by `by` ns.
fn shifted(e: &Event, by: i128) -> Event {
    match e {
        Event::Pose(p) => Event::Pose(shm_types::VehiclePose {
            stamp_ns: shift(p.stamp_ns, by),
            ..*p
        }),
        Event::Line(h, beams) => Event::Line(
            shm_types::ScanLineHeader {
                first_beam_ns: shift(h.first_beam_ns, by),
                received_ns: shift(h.received_ns, by),
                published_ns: shift(h.published_ns, by),
                ..*h
            },
            beams.clone(),
        ),
    }
}

/// Replays `rec` with `cfg`'s scorer and mount, publishing under `cfg.ipc.prefix`, until it ends
/// or `stop` is raised. `on_sweep` hears every candidate set as published.
pub fn run(
    rec: &Recording,
    cfg: &Config,
    pace: Pace,
    stop: &AtomicBool,
    mut on_sweep: impl FnMut(&shm_types::AttackCandidates),
) -> Result<Summary, String> {
    let ipc_cfg = iox::config(&cfg.ipc.prefix)?;
    let node = iox::node(&ipc_cfg, "pileposed-replay")?;
    let limits = iox::limits(cfg);
    let lines_svc = iox::retry("the scan-line service", &ipc_cfg, || {
        open::scan_lines(&node, limits)
    })?;
    let lines = iox::retry("the scan-line publisher", &ipc_cfg, || {
        lines_svc
            .publisher_builder()
            .initial_max_slice_len(shm_types::MAX_BEAMS_PER_LINE)
            .create()
    })?;
    let pose_svc = iox::retry("the vehicle-pose service", &ipc_cfg, || {
        open::vehicle_pose(&node, limits)
    })?;
    let poses = iox::retry("the vehicle-pose publisher", &ipc_cfg, || {
        pose_svc.publisher_builder().create()
    })?;
    let cand_svc = iox::retry("the candidate service", &ipc_cfg, || {
        open::candidates(&node, limits)
    })?;
    let candidates = iox::retry("the candidate publisher", &ipc_cfg, || {
        cand_svc.publisher_builder().create()
    })?;
    let cand_notifier = iox::notifier("the candidate", &ipc_cfg, || open::candidates_event(&node))?;
    let cloud_svc = iox::retry("the scored-cloud service", &ipc_cfg, || {
        open::cloud(&node, limits)
    })?;
    let cloud = iox::retry("the scored-cloud publisher", &ipc_cfg, || {
        cloud_svc
            .publisher_builder()
            .initial_max_slice_len(open::CLOUD_INITIAL_POINTS)
            .allocation_strategy(iceoryx2::prelude::AllocationStrategy::PowerOfTwo)
            .create()
    })?;
    let status_svc = iox::retry("the status service", &ipc_cfg, || {
        open::status(&node, limits)
    })?;
    let status = iox::retry("the status publisher", &ipc_cfg, || {
        status_svc.publisher_builder().create()
    })?;

    let mut replayer = Replayer::new(cfg);
    let mut summary = Summary::default();
    let started = Instant::now();
    let Some(first) = rec.events.first().map(Event::at_ns) else {
        return Ok(summary);
    };
    let by = i128::from(monotonic_ns()) - i128::from(first);
    let mut st = DaemonStatus {
        state: daemon_state::STREAMING,
        ..DaemonStatus::default()
    };
    let mut next_status = Instant::now();
    for e in &rec.events {
        if stop.load(Ordering::Relaxed) {
            summary.stopped = true;
            break;
        }
        if let Pace::Times(x) = pace {
            // Wait until the event's time in the recording, scaled, has passed since the start.
            let due = Duration::from_secs_f64((e.at_ns() - first) as f64 / 1e9 / x.max(1e-6));
            if let Some(wait) = due.checked_sub(started.elapsed()) {
                std::thread::sleep(wait);
            }
        }
        let e = shifted(e, by);
        match &e {
            Event::Pose(p) => {
                let _ = poses.send_copy(*p);
                summary.poses += 1;
            }
            Event::Line(h, beams) => {
                if let Ok(sample) = lines.loan_slice_uninit(beams.len()) {
                    let mut sample = sample;
                    *sample.user_header_mut() = *h;
                    let _ = sample.write_from_fn(|i| beams[i]).send();
                }
                summary.lines += 1;
                st.lines_published += 1;
                st.sweep_id = h.sweep_id;
            }
        }
        let took = Instant::now();
        if let Some(s) = replayer.push(&e) {
            summary.scoring_ms.push(took.elapsed().as_secs_f64() * 1e3);
            let mut msg = s.message;
            msg.published_ns = monotonic_ns();
            if candidates.send_copy(msg).is_ok() {
                let _ = cand_notifier.notify();
            }
            if let Ok(mut sample) = cloud.loan_slice_uninit(s.output.points.len()) {
                *sample.user_header_mut() =
                    assembly::wire::cloud_header(&s.output, msg.last_line_ns, monotonic_ns());
                let _ = sample
                    .write_from_fn(|i| assembly::wire::cloud_point(&s.output, i))
                    .send();
            }
            on_sweep(&msg);
            summary.sweeps += 1;
            st.sweeps_scored = msg.sweeps_scored;
            st.cloud_points = u64::from(msg.cloud_points);
            st.poses_accepted = msg.poses_accepted;
            st.poses_rejected_content = msg.poses_rejected_content;
            st.poses_rejected_stamp = msg.poses_rejected_stamp;
        }
        if Instant::now() >= next_status {
            st.stamp_ns = monotonic_ns();
            let _ = status.send_copy(st);
            next_status += Duration::from_secs(1);
        }
    }
    st.state = daemon_state::STOPPING;
    st.stamp_ns = monotonic_ns();
    let _ = status.send_copy(st);
    summary.seconds = started.elapsed().as_secs_f64();
    Ok(summary)
}
