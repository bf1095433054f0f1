//! `pileposed soak`: the daemon, as its own process, against sick-sim on an accelerated virtual
//! clock with a fault of every kind drawn every few simulated seconds, the scorer running. It
//! reports what happened and checks the accounting exactly:
//!
//! - every scan the daemon counts lost is one a fault destroyed (a corrupted telegram, or the scan
//!   held back at a close or a stall), and no other;
//! - every power cycle is one device restart, every close, stall and power cycle one reconnect;
//! - once the simulator stops, the daemon has received exactly the scans that went out whole;
//! - the process neither exits nor panics, and its memory stays flat.
//!
//! The simulator runs here; the daemon is `pileposed run --config` in a child process, watched
//! through its status service and `/proc/PID/status`.

use crate::iox;
use pilepose_config::Config;
use pilepose_sim::device::DeviceModel;
use pilepose_sim::scene::Scene;
use pilepose_sim::server::{self, FaultKind, FaultPlan, Faults, SimConfig};
use shm_types::{DaemonStatus, daemon_state, open};
use std::fmt::Write as _;
use std::net::SocketAddr;
use std::process::{Child, Command, Stdio};
use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};

/// What to run.
#[derive(Debug, Clone)]
pub struct SoakOptions {
    /// Simulated time to run, s.
    pub sim_seconds: f64,
    /// Or stop after this much wall-clock time, whichever comes first.
    pub wall_limit: Duration,
    /// Times real time.
    pub speed: f64,
    /// Mean simulated seconds between faults.
    pub fault_every_s: f64,
    /// How long stalls and power-offs last (wall clock).
    pub outage: Duration,
    /// Seed for the simulator and its faults.
    pub seed: u64,
    /// Progress lines on stderr.
    pub progress: bool,
    /// Keep the daemon's configuration and info-level log here (else a temporary directory).
    pub log_dir: Option<std::path::PathBuf>,
}

impl Default for SoakOptions {
    fn default() -> Self {
        SoakOptions {
            sim_seconds: 3600.0,
            wall_limit: Duration::from_secs(24 * 3600),
            speed: 60.0,
            fault_every_s: 10.0,
            outage: Duration::from_millis(300),
            seed: 1,
            progress: true,
            log_dir: None,
        }
    }
}

/// What a soak saw.
#[derive(Debug, Clone, Default)]
pub struct SoakReport {
    /// Simulated hours of scanning.
    pub sim_hours: f64,
    /// Wall-clock seconds.
    pub wall_s: f64,
    /// Faults fired, by kind (in [`FaultKind::ALL`] order).
    pub faults: Vec<(&'static str, u64)>,
    /// Reconnects the daemon made, and the faults that cost the connection.
    pub reconnects: u64,
    /// Close, stall and power-cycle faults.
    pub connection_faults: u64,
    /// Device restarts the daemon counted, and power cycles fired.
    pub device_restarts: u64,
    /// Power cycles fired.
    pub power_cycles: u64,
    /// Scans the daemon counted lost, and the scans the faults destroyed that it could see.
    pub scans_lost: u64,
    /// Scans destroyed, visible to the daemon.
    pub scans_destroyed: u64,
    /// Destroyed scans no client can count (the last before a power cycle).
    pub scans_destroyed_unseen: u64,
    /// Scans the daemon received, and the scans the simulator wrote whole.
    pub scans_received: u64,
    /// Scans written whole.
    pub scans_sent_whole: u64,
    /// Duplicates the daemon dropped (none are sent).
    pub duplicates: u64,
    /// Sweeps the scorer scored.
    pub sweeps_scored: u64,
    /// The daemon's resident memory after warming up and at the end, MiB.
    pub rss_start_mib: f64,
    /// At the end.
    pub rss_end_mib: f64,
    /// Set if the daemon exited before the end, or its log holds a panic.
    pub crash: Option<String>,
    /// Each check, and whether it held.
    pub checks: Vec<(String, bool)>,
}

impl SoakReport {
    /// Whether every check held.
    pub fn passed(&self) -> bool {
        self.crash.is_none() && self.checks.iter().all(|c| c.1)
    }

    /// The report as text.
    pub fn to_text(&self) -> String {
        let mut s = String::new();
        let _ = writeln!(
            s,
            "soak: {:.2} simulated hours in {:.0} s ({:.0}× real time)",
            self.sim_hours,
            self.wall_s,
            self.sim_hours * 3600.0 / self.wall_s.max(1e-9)
        );
        let faults: Vec<String> = self
            .faults
            .iter()
            .map(|(k, n)| format!("{k} {n}"))
            .collect();
        let total: u64 = self.faults.iter().map(|f| f.1).sum();
        let _ = writeln!(s, "faults: {total} ({})", faults.join(", "));
        let _ = writeln!(
            s,
            "recoveries: {} reconnects for {} faults that cost the connection; {} device restarts for {} power cycles",
            self.reconnects, self.connection_faults, self.device_restarts, self.power_cycles
        );
        let _ = writeln!(
            s,
            "scans: {} received of {} sent whole; {} lost against {} destroyed where a client can see it ({} more destroyed unseen, before power cycles); {} duplicates",
            self.scans_received,
            self.scans_sent_whole,
            self.scans_lost,
            self.scans_destroyed,
            self.scans_destroyed_unseen,
            self.duplicates
        );
        let _ = writeln!(
            s,
            "scorer: {} sweeps scored; daemon RSS {:.1} MiB after warm-up, {:.1} MiB at the end",
            self.sweeps_scored, self.rss_start_mib, self.rss_end_mib
        );
        match &self.crash {
            Some(c) => {
                let _ = writeln!(s, "CRASH: {c}");
            }
            None => {
                let _ = writeln!(s, "no exit, no panic");
            }
        }
        for (what, ok) in &self.checks {
            let _ = writeln!(s, "{} {what}", if *ok { "ok  " } else { "FAIL" });
        }
        let _ = write!(s, "{}", if self.passed() { "PASSED" } else { "FAILED" });
        s
    }

    /// The report as one JSON object.
    pub fn to_json(&self) -> String {
        let faults: Vec<String> = self
            .faults
            .iter()
            .map(|(k, n)| format!("\"{k}\":{n}"))
            .collect();
        let checks: Vec<String> = self
            .checks
            .iter()
            .map(|(w, ok)| format!("{{\"check\":{w:?},\"ok\":{ok}}}"))
            .collect();
        format!(
            "{{\"sim_hours\":{:.4},\"wall_s\":{:.1},\"faults\":{{{}}},\"reconnects\":{},\"connection_faults\":{},\"device_restarts\":{},\"power_cycles\":{},\"scans_lost\":{},\"scans_destroyed\":{},\"scans_destroyed_unseen\":{},\"scans_received\":{},\"scans_sent_whole\":{},\"duplicates\":{},\"sweeps_scored\":{},\"rss_start_mib\":{:.2},\"rss_end_mib\":{:.2},\"crash\":{},\"checks\":[{}],\"passed\":{}}}",
            self.sim_hours,
            self.wall_s,
            faults.join(","),
            self.reconnects,
            self.connection_faults,
            self.device_restarts,
            self.power_cycles,
            self.scans_lost,
            self.scans_destroyed,
            self.scans_destroyed_unseen,
            self.scans_received,
            self.scans_sent_whole,
            self.duplicates,
            self.sweeps_scored,
            self.rss_start_mib,
            self.rss_end_mib,
            self.crash
                .as_ref()
                .map_or("null".to_owned(), |c| format!("{c:?}")),
            checks.join(","),
            self.passed()
        )
    }
}

/// The child's resident set, MiB, from /proc/PID/status.
fn rss_mib(pid: u32) -> Option<f64> {
    let text = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    let kb: f64 = text
        .lines()
        .find(|l| l.starts_with("VmRSS:"))?
        .split_whitespace()
        .nth(1)?
        .parse()
        .ok()?;
    Some(kb / 1024.0)
}

struct Child_ {
    child: Child,
    /// Removed at the end unless the user asked to keep it.
    dir: Option<std::path::PathBuf>,
    prefix: String,
}

impl Drop for Child_ {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
        if let Ok(cfg) = iox::config(&self.prefix) {
            iox::remove_stale(&cfg);
        }
        if let Some(dir) = &self.dir {
            let _ = std::fs::remove_dir_all(dir);
        }
    }
}

/// Runs a soak. Errors are for a soak that could not start at all.
pub fn run(opts: &SoakOptions) -> Result<SoakReport, String> {
    let model = DeviceModel::parse("lms111").ok_or("no LMS111 model")?;
    let period_s = 100.0 / f64::from(model.default_mode.0);
    let mut sc = SimConfig::new(
        model,
        Scene::builtin("twin-cones").map_err(|e| e.to_string())?,
    );
    sc.listen = SocketAddr::from(([127, 0, 0, 1], 0));
    sc.virtual_clock = true;
    sc.speed = Some(opts.speed);
    sc.seed = opts.seed;
    sc.faults = Faults {
        plan: Some(FaultPlan {
            every_scans: (opts.fault_every_s / period_s).round().max(1.0) as u64,
            kinds: FaultKind::ALL.to_vec(),
            outage: opts.outage,
            limit: None,
        }),
        ..Faults::default()
    };
    let scanner = sc.scanner.clone();
    let sim = server::start(sc).map_err(|e| format!("cannot start the simulator: {e}"))?;

    // The daemon's configuration: the simulated device, default reconnect settings.
    let prefix = format!("ppsoak{}_", std::process::id());
    let keep = opts.log_dir.is_some();
    let dir = opts.log_dir.clone().unwrap_or_else(|| {
        std::env::temp_dir().join(format!("pileposed-soak-{}", std::process::id()))
    });
    std::fs::create_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let mut cfg = Config::default();
    cfg.lidar.address = sim.addr.to_string();
    cfg.ipc.prefix = prefix.clone();
    cfg.tilt.ticks_per_rad = scanner.ticks_per_rad;
    cfg.tilt.offset_ticks = scanner.encoder_offset_ticks;
    cfg.tilt.direction = scanner.encoder_direction;
    cfg.mount.tilt_axis_position = scanner.position;
    cfg.mount.lidar_position = scanner.mount_offset;
    cfg.log.level = if keep { "info" } else { "warn" }.into();
    let cfg_path = dir.join("pileposed.toml");
    let text = toml::to_string(&cfg).map_err(|e| e.to_string())?;
    std::fs::write(&cfg_path, text).map_err(|e| format!("{}: {e}", cfg_path.display()))?;
    let log_path = dir.join("daemon.log");
    let log = std::fs::File::create(&log_path).map_err(|e| e.to_string())?;
    let exe = std::env::current_exe().map_err(|e| e.to_string())?;
    let child = Command::new(exe)
        .args(["run", "--config"])
        .arg(&cfg_path)
        .env_remove("NOTIFY_SOCKET")
        .env_remove("WATCHDOG_USEC")
        .stdout(Stdio::null())
        .stderr(log)
        .spawn()
        .map_err(|e| format!("cannot start the daemon: {e}"))?;
    let pid = child.id();
    let mut daemon = Child_ {
        child,
        dir: (!keep).then_some(dir),
        prefix: prefix.clone(),
    };

    // Watch its status.
    let ipc_cfg = iox::config(&prefix)?;
    let node = iox::node(&ipc_cfg, "pileposed-soak")?;
    let svc = iox::retry("the status service", &ipc_cfg, || {
        open::status(&node, shm_types::open::Limits::default())
    })?;
    let sub = iox::retry("the status subscriber", &ipc_cfg, || {
        svc.subscriber_builder().create()
    })?;
    let mut latest: Option<DaemonStatus> = None;
    let take = |latest: &mut Option<DaemonStatus>| {
        while let Ok(Some(s)) = sub.receive() {
            *latest = Some(*s.payload());
        }
    };
    let started = Instant::now();
    let sim_hours = || sim.stats.sim_us.load(Ordering::Relaxed) as f64 / 3.6e9;
    let mut report = SoakReport::default();
    let mut last_progress = Instant::now();
    let mut crash: Option<String> = None;
    // Warm-up: a simulated minute, then the first RSS reading.
    while started.elapsed() < opts.wall_limit && sim_hours() * 3600.0 < opts.sim_seconds {
        std::thread::sleep(Duration::from_millis(200));
        take(&mut latest);
        if let Ok(Some(status)) = daemon.child.try_wait() {
            crash = Some(format!("the daemon exited with {status}"));
            break;
        }
        if report.rss_start_mib == 0.0 && sim_hours() * 3600.0 >= 60.0 {
            report.rss_start_mib = rss_mib(pid).unwrap_or(0.0);
        }
        if opts.progress && last_progress.elapsed() >= Duration::from_secs(10) {
            last_progress = Instant::now();
            let st = latest.unwrap_or_default();
            eprintln!(
                "soak: {:.2} of {:.2} simulated hours, {:.0} s; {} scans, {} reconnects, {} lost, {} sweeps scored, RSS {:.1} MiB",
                sim_hours(),
                opts.sim_seconds / 3600.0,
                started.elapsed().as_secs_f64(),
                st.scans,
                st.reconnects,
                st.scans_lost,
                st.sweeps_scored,
                rss_mib(pid).unwrap_or(0.0)
            );
        }
    }
    // Settle: no more faults; wait until the daemon streams again and has taken a hundred more
    // scans, so every destroyed scan has been followed by one it saw, and until its status
    // counts a reconnect for every fault that cost the connection (a fault just before the stop
    // is recovered from after it: a CI run once read 76 reconnects for 77 such faults).
    sim.stop_faults();
    let connection_faults = || -> u64 {
        FaultKind::ALL
            .iter()
            .filter(|k| k.costs_the_connection())
            .map(|&k| sim.stats.fired(k))
            .sum()
    };
    let settle_until = Instant::now() + Duration::from_secs(60);
    let base = latest.map_or(0, |s| s.scans);
    while crash.is_none() && Instant::now() < settle_until {
        std::thread::sleep(Duration::from_millis(200));
        take(&mut latest);
        if let Ok(Some(status)) = daemon.child.try_wait() {
            crash = Some(format!("the daemon exited with {status}"));
        }
        if latest.is_some_and(|s| {
            s.state == daemon_state::STREAMING
                && s.scans >= base + 100
                && s.reconnects >= connection_faults()
        }) {
            break;
        }
    }
    report.rss_end_mib = rss_mib(pid).unwrap_or(0.0);
    // Stop the device; the daemon's counters then stand still, and its last status says so.
    let stats = std::sync::Arc::clone(&sim.stats);
    sim.stop();
    let sent = stats.scans_sent.load(Ordering::SeqCst);
    let corrupted = stats.corrupted.load(Ordering::SeqCst);
    let until = Instant::now() + Duration::from_secs(20);
    while Instant::now() < until {
        std::thread::sleep(Duration::from_millis(200));
        take(&mut latest);
        if latest.is_some_and(|s| s.state != daemon_state::STREAMING && s.scans >= sent - corrupted)
        {
            break;
        }
    }
    let st = latest.unwrap_or_default();
    report.wall_s = started.elapsed().as_secs_f64();
    report.sim_hours = stats.sim_us.load(Ordering::SeqCst) as f64 / 3.6e9;
    report.faults = FaultKind::ALL
        .iter()
        .map(|&k| (k.name(), stats.fired(k)))
        .collect();
    report.connection_faults = FaultKind::ALL
        .iter()
        .filter(|k| k.costs_the_connection())
        .map(|&k| stats.fired(k))
        .sum();
    report.power_cycles = stats.fired(FaultKind::PowerCycle);
    report.reconnects = st.reconnects;
    report.device_restarts = st.device_restarts;
    report.scans_lost = st.scans_lost;
    report.scans_destroyed = stats.destroyed.load(Ordering::SeqCst);
    report.scans_destroyed_unseen =
        stats.destroyed_unseen.load(Ordering::SeqCst) + stats.destroyed_pending();
    report.scans_received = st.scans;
    report.scans_sent_whole = sent - corrupted;
    report.duplicates = st.duplicates;
    report.sweeps_scored = st.sweeps_scored;
    // A panic leaves its message in the log even when a thread's failure only stops the daemon.
    let log = std::fs::read_to_string(&log_path).unwrap_or_default();
    if crash.is_none() {
        if let Ok(Some(status)) = daemon.child.try_wait() {
            crash = Some(format!("the daemon exited with {status}"));
        } else if let Some(line) = log.lines().find(|l| l.contains("panicked")) {
            crash = Some(line.to_owned());
        }
    }
    report.crash = crash;
    let r = &report;
    let rss_flat = r.rss_start_mib > 0.0 && r.rss_end_mib <= r.rss_start_mib * 1.10 + 2.0;
    // Each accounting check: two counts that must agree, said with both.
    let equal = |what: &str, a: u64, b: u64| (format!("{what} ({a} = {b})"), a == b);
    report.checks = vec![
        equal(
            "scans lost = scans destroyed",
            r.scans_lost,
            r.scans_destroyed,
        ),
        equal(
            "scans received = scans sent whole",
            r.scans_received,
            r.scans_sent_whole,
        ),
        equal(
            "one reconnect per connection fault",
            r.reconnects,
            r.connection_faults,
        ),
        equal(
            "one device restart per power cycle",
            r.device_restarts,
            r.power_cycles,
        ),
        (
            format!("no duplicates ({})", r.duplicates),
            r.duplicates == 0,
        ),
        (
            format!("the scorer kept scoring ({} sweeps)", r.sweeps_scored),
            r.sweeps_scored > 0,
        ),
        (
            format!(
                "memory flat ({:.1} → {:.1} MiB, at most +10 % + 2 MiB)",
                r.rss_start_mib, r.rss_end_mib
            ),
            rss_flat,
        ),
    ];
    // SIGTERM: a clean stop is part of the run.
    let _ = Command::new("kill")
        .args(["-TERM", &pid.to_string()])
        .status();
    let until = Instant::now() + Duration::from_secs(10);
    while Instant::now() < until {
        if let Ok(Some(status)) = daemon.child.try_wait() {
            report
                .checks
                .push((format!("SIGTERM exits 0 ({status})"), status.success()));
            break;
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    Ok(report)
}
