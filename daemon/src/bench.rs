//! `pileposed bench`: the daemon's driver and scorer threads against the simulator in real time,
//! with a subscriber measuring publish→receive latency, the time from each sweep's last line to its
//! candidates, and the process's CPU share from /proc.
//!
//! The subscriber waits on the scan-line event like any event-driven client, so the latency includes
//! the wake-up. Everything runs in this process, so the CPU figure includes the simulator's ray casting;
//! the baseline (the simulator streaming to a bare driver session, no iceoryx2) is measured first and
//! subtracted. CPU comes from /proc in 10 ms ticks: at these loads read it to ±0.2 % of a core. For
//! the daemon process on its own, run `pileposed run` against `sick-sim` and read /proc/PID/stat.

use crate::{driver, iox, scoring};
use pilepose_config::Config;
use pilepose_sim::device::DeviceModel;
use pilepose_sim::scene::Scene;
use pilepose_sim::server::{self, SimConfig};
use shm_types::monotonic_ns;
use shm_types::open;
use shm_types::wait::{WaitMode, Waiter};
use std::net::SocketAddr;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::{Duration, Instant};

/// What a bench run measured.
#[derive(Debug, Clone)]
pub struct BenchResult {
    /// Device.
    pub device: String,
    /// Scan frequency, Hz.
    pub frequency_hz: f64,
    /// How the subscriber waited.
    pub wait: String,
    /// The simulated machine published vehicle poses (50 Hz, standing), so each line waited for
    /// the pose after its last beam (`scorer.pose-wait-s`) as on a machine with a localisation.
    pub localisation: bool,
    /// The subscriber's CPU while waiting, % of one core (its thread's, from /proc).
    pub cpu_subscriber_percent: f64,
    /// Lines received.
    pub lines: usize,
    /// Latency percentiles, µs.
    pub latency_us: [f64; 3],
    /// CPU of the whole process (daemon + simulator + subscriber), % of one core.
    pub cpu_total_percent: f64,
    /// CPU of the simulator alone at the same rate, % of one core.
    pub cpu_sim_percent: f64,
    /// Sweeps scored while measuring.
    pub sweeps: usize,
    /// From the scorer taking a sweep's last line to its candidates being published, ms:
    /// median, p99 (the largest of few), max.
    pub scoring_ms: [f64; 3],
    /// From a sweep's last beam (its host time) to its candidates being published, ms: the
    /// scoring plus the line's transfer and decoding, and its wait for the pose after it.
    pub beam_to_candidates_ms: [f64; 3],
}

impl BenchResult {
    /// One line of text.
    pub fn to_text(&self) -> String {
        format!(
            "{} at {} Hz{}: {} lines; publish→receive latency ({} wait, subscriber {:.1}% of a core) median {:.0} µs, p99 {:.0} µs, max {:.0} µs; {} sweeps scored, last line → candidates published median {:.1} ms, max {:.1} ms (from its last beam: median {:.1} ms, max {:.1} ms); CPU {:.1}% of one core for the process, {:.1}% for the simulator with a bare session, so the daemon's share (driver and scorer) ≈ {:.1}%",
            self.device,
            self.frequency_hz,
            if self.localisation {
                " with a 50 Hz localisation"
            } else {
                ""
            },
            self.lines,
            self.wait,
            self.cpu_subscriber_percent,
            self.latency_us[0],
            self.latency_us[1],
            self.latency_us[2],
            self.sweeps,
            self.scoring_ms[0],
            self.scoring_ms[2],
            self.beam_to_candidates_ms[0],
            self.beam_to_candidates_ms[2],
            self.cpu_total_percent,
            self.cpu_sim_percent,
            (self.cpu_total_percent - self.cpu_sim_percent).max(0.0)
        )
    }

    /// One JSON object.
    pub fn to_json(&self) -> String {
        format!(
            "{{\"device\":\"{}\",\"frequency_hz\":{},\"wait\":\"{}\",\"localisation\":{},\"subscriber_cpu_percent\":{:.2},\"lines\":{},\"latency_median_us\":{:.1},\"latency_p99_us\":{:.1},\"latency_max_us\":{:.1},\"sweeps\":{},\"scoring_median_ms\":{:.2},\"scoring_p99_ms\":{:.2},\"scoring_max_ms\":{:.2},\"beam_to_candidates_median_ms\":{:.2},\"beam_to_candidates_p99_ms\":{:.2},\"cpu_total_percent\":{:.2},\"cpu_sim_percent\":{:.2},\"cpu_daemon_percent\":{:.2}}}",
            self.device,
            self.frequency_hz,
            self.wait,
            self.localisation,
            self.cpu_subscriber_percent,
            self.lines,
            self.latency_us[0],
            self.latency_us[1],
            self.latency_us[2],
            self.sweeps,
            self.scoring_ms[0],
            self.scoring_ms[1],
            self.scoring_ms[2],
            self.beam_to_candidates_ms[0],
            self.beam_to_candidates_ms[1],
            self.cpu_total_percent,
            self.cpu_sim_percent,
            (self.cpu_total_percent - self.cpu_sim_percent).max(0.0)
        )
    }
}

/// CPU seconds this process used (user + system), from /proc/self/stat.
fn cpu_seconds() -> f64 {
    cpu_seconds_of("/proc/self/stat")
}

/// CPU seconds the calling thread used.
fn thread_cpu_seconds() -> f64 {
    cpu_seconds_of("/proc/thread-self/stat")
}

fn cpu_seconds_of(path: &str) -> f64 {
    let Ok(stat) = std::fs::read_to_string(path) else {
        return 0.0;
    };
    let after = stat.rsplit_once(')').map(|(_, r)| r).unwrap_or("");
    let f: Vec<&str> = after.split_whitespace().collect();
    let ticks = |i: usize| f.get(i).and_then(|v| v.parse::<f64>().ok()).unwrap_or(0.0);
    // Fields 14 and 15 (utime, stime) are at 11 and 12 after the command name; 100 ticks/s on Linux.
    (ticks(11) + ticks(12)) / 100.0
}

/// The simulator on a loopback port; with `poses_to`, its standing machine publishes vehicle
/// poses under that iceoryx2 prefix.
fn start_sim(model: &DeviceModel, poses_to: Option<&str>) -> Result<server::SimHandle, String> {
    let mut sc = SimConfig::new(
        model.clone(),
        Scene::builtin("twin-cones").map_err(|e| e.to_string())?,
    );
    sc.listen = SocketAddr::from(([127, 0, 0, 1], 0));
    sc.pose_prefix = poses_to.map(str::to_owned);
    server::start(sc).map_err(|e| e.to_string())
}

/// What to measure.
#[derive(Debug, Clone)]
pub struct Options {
    /// lms111, lms511 or tim781.
    pub device: String,
    /// Scan frequency, Hz (`None`: the device's default).
    pub frequency: Option<f64>,
    /// How long to measure, s.
    pub seconds: f64,
    /// How the measuring subscriber waits (`shm_types::wait`).
    pub wait: String,
    /// The simulated machine publishes vehicle poses at 50 Hz.
    pub localisation: bool,
    /// The scorer's settings (`None`: the defaults), as a site's `[scorer]` section gives them.
    pub scorer: Option<scorer::params::Params>,
}

/// Runs the benchmark.
pub fn run(o: &Options) -> Result<BenchResult, (i32, String)> {
    let (device, frequency, wait) = (o.device.as_str(), o.frequency, o.wait.as_str());
    let mode = WaitMode::parse(wait).ok_or_else(|| {
        (
            2,
            format!("--wait {wait:?} is not event, spin, predict or predict:MICROS"),
        )
    })?;
    let model = DeviceModel::parse(device).ok_or_else(|| {
        (
            2,
            format!("--device {device:?} is not lms111, lms511 or tim781"),
        )
    })?;
    if let Some(f) = frequency {
        crate::simulated::scan_config(&model, f).map_err(|e| (2, e))?;
    }
    measure(model, o, mode).map_err(|e| (1, e))
}

fn measure(model: DeviceModel, o: &Options, mode: WaitMode) -> Result<BenchResult, String> {
    let (frequency, seconds, wait_name, localisation) =
        (o.frequency, o.seconds, o.wait.as_str(), o.localisation);
    let period = Duration::from_secs_f64(seconds.max(1.0));
    // 1. The simulator alone, streaming to a plain client, for its share of the CPU.
    let cpu_sim_percent = {
        let sim = start_sim(&model, None)?;
        let stop = AtomicBool::new(false);
        let mut cfg = driver_sick::session::SessionConfig::new(sim.addr.to_string());
        cfg.password_hash = model.level3_hashes[0];
        cfg.scan_config = frequency
            .map(|f| crate::simulated::scan_config(&model, f))
            .transpose()?;
        let mut session = driver_sick::session::Session::new(cfg);
        let mut t0: Option<(Instant, f64)> = None;
        let mut share = 0.0;
        session.run(&stop, &mut |event, _| {
            if let driver_sick::session::SessionEvent::Scan(_) = event {
                match t0 {
                    None => t0 = Some((Instant::now(), cpu_seconds())),
                    Some((t, c)) if t.elapsed() >= period / 2 => {
                        share = (cpu_seconds() - c) / t.elapsed().as_secs_f64() * 100.0;
                        stop.store(true, Ordering::SeqCst);
                    }
                    _ => {}
                }
            }
        });
        share
    };
    // 2. The daemon's driver thread with an event-driven subscriber.
    let prefix = format!("ppbench{}_", std::process::id());
    let sim = start_sim(&model, localisation.then_some(prefix.as_str()))?;
    let mut cfg = Config::default();
    if let Some(p) = &o.scorer {
        cfg.scorer = p.clone();
    }
    cfg.lidar.address = sim.addr.to_string();
    cfg.lidar.password_hash = format!("{:08X}", model.level3_hashes[0]);
    if let Some(f) = frequency {
        crate::simulated::set_frequency(&mut cfg, &model, f)?;
    }
    cfg.ipc.prefix = prefix.clone();
    // The simulated encoder and mount.
    let scanner = pilepose_sim::scanner::ScannerConfig::default();
    cfg.tilt.ticks_per_rad = scanner.ticks_per_rad;
    cfg.tilt.offset_ticks = scanner.encoder_offset_ticks;
    cfg.tilt.direction = scanner.encoder_direction;
    let ipc_cfg = iox::config(&prefix)?;
    let stop = Arc::new(AtomicBool::new(false));
    let driver = {
        let (c, i, s) = (cfg.clone(), ipc_cfg.clone(), Arc::clone(&stop));
        std::thread::spawn(move || {
            let up = AtomicUsize::new(0);
            driver::run(
                &c,
                &i,
                &s,
                &up,
                &crate::tilt_reader::TiltCounters::default(),
            )
        })
    };
    let scorer = {
        let (c, i, s) = (cfg.clone(), ipc_cfg.clone(), Arc::clone(&stop));
        std::thread::spawn(move || {
            let reload = scoring::Reload::default();
            let up = AtomicUsize::new(0);
            scoring::run(&c, &i, &s, &up, &reload, &Arc::new(AtomicBool::new(false)))
        })
    };
    let node = iox::node(&ipc_cfg, "pileposed-bench")?;
    let svc = iox::retry("scan lines", &ipc_cfg, || {
        open::scan_lines(&node, iox::limits(&cfg))
    })?;
    let sub = iox::retry("subscriber", &ipc_cfg, || svc.subscriber_builder().create())?;
    let listener = iox::listener("the scan-line", &ipc_cfg, || open::scan_line_event(&node))?;
    let cand_svc = iox::retry("candidates", &ipc_cfg, || {
        open::candidates(&node, iox::limits(&cfg))
    })?;
    let cands = iox::retry("candidate subscriber", &ipc_cfg, || {
        cand_svc.subscriber_builder().create()
    })?;
    let mut scoring_ms = Vec::new();
    let mut beam_ms = Vec::new();
    let mut latencies = Vec::new();
    let mut measuring: Option<(Instant, f64, f64)> = None;
    let deadline = Instant::now() + period + Duration::from_secs(30);
    let (mut total, mut subscriber) = (0.0, 0.0);
    let mut waiter = Waiter::new(mode);
    while Instant::now() < deadline {
        waiter.wait(
            &listener,
            || {
                let mut got = false;
                while let Ok(Some(s)) = sub.receive() {
                    let now = monotonic_ns();
                    let published = s.user_header().published_ns;
                    match measuring {
                        None => {
                            measuring = Some((Instant::now(), cpu_seconds(), thread_cpu_seconds()))
                        }
                        Some(_) => latencies.push(now.saturating_sub(published) as f64 / 1000.0),
                    }
                    got = true;
                }
                got
            },
            Duration::from_millis(100),
        );
        while let Ok(Some(c)) = cands.receive() {
            let c = c.payload();
            if measuring.is_some() {
                scoring_ms.push(c.published_ns.saturating_sub(c.last_line_ns) as f64 / 1e6);
                beam_ms.push(c.published_ns.saturating_sub(c.sweep_end_ns) as f64 / 1e6);
            }
        }
        if let Some((t, c, own)) = measuring
            && t.elapsed() >= period
        {
            let dt = t.elapsed().as_secs_f64();
            total = (cpu_seconds() - c) / dt * 100.0;
            subscriber = (thread_cpu_seconds() - own) / dt * 100.0;
            break;
        }
    }
    stop.store(true, Ordering::SeqCst);
    let _ = driver.join();
    let _ = scorer.join();
    drop(sim);
    if latencies.is_empty() {
        return Err("no scan line arrived".into());
    }
    latencies.sort_by(f64::total_cmp);
    let pct = |p: f64| latencies[((latencies.len() - 1) as f64 * p).round() as usize];
    scoring_ms.sort_by(f64::total_cmp);
    let spct = |p: f64| {
        scoring_ms
            .get(((scoring_ms.len().max(1) - 1) as f64 * p).round() as usize)
            .copied()
            .unwrap_or(f64::NAN)
    };
    beam_ms.sort_by(f64::total_cmp);
    let bpct = |p: f64| {
        beam_ms
            .get(((beam_ms.len().max(1) - 1) as f64 * p).round() as usize)
            .copied()
            .unwrap_or(0.0)
    };
    Ok(BenchResult {
        device: format!("{:?}", model.kind),
        frequency_hz: frequency.unwrap_or(f64::from(model.default_mode.0) / 100.0),
        wait: wait_name.to_owned(),
        localisation,
        cpu_subscriber_percent: subscriber,
        lines: latencies.len(),
        latency_us: [pct(0.5), pct(0.99), pct(1.0)],
        cpu_total_percent: total,
        cpu_sim_percent,
        sweeps: scoring_ms.len(),
        scoring_ms: [spct(0.5), spct(0.99), spct(1.0)],
        beam_to_candidates_ms: [bpct(0.5), bpct(0.99), bpct(1.0)],
    })
}
