//! The daemon's main loop: start the threads, tell systemd how it goes, reload on SIGHUP, stop on
//! SIGTERM.
//!
//! The main thread watches the daemon through the same status service every other process can
//! subscribe to. It sends `READY=1` when the services exist and the lidar streams, `STATUS=` with a
//! readable state, and `WATCHDOG=1` only while the driver thread keeps publishing status (so a wedged
//! driver is restarted by systemd, not kept alive by a timer).

use crate::notify::{Notifier, watchdog_interval};
use crate::{driver, iox, logging, scoring, tilt_reader};
use pilepose_config::{Config, TiltSource};
use shm_types::open;
use shm_types::{DaemonStatus, daemon_state};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// Signals, as flags the signal handlers raise.
#[derive(Clone, Default)]
pub struct Signals {
    /// SIGTERM / SIGINT.
    pub stop: Arc<AtomicBool>,
    /// SIGHUP.
    pub reload: Arc<AtomicBool>,
    /// SIGUSR1: snapshot the next scored sweep.
    pub snapshot: Arc<AtomicBool>,
}

impl Signals {
    /// Registers SIGTERM, SIGINT, SIGQUIT (a second one exits at once), SIGHUP and SIGUSR1.
    pub fn register() -> std::io::Result<Self> {
        let s = Signals::default();
        for sig in signal_hook::consts::TERM_SIGNALS {
            signal_hook::flag::register_conditional_shutdown(*sig, 1, Arc::clone(&s.stop))?;
            signal_hook::flag::register(*sig, Arc::clone(&s.stop))?;
        }
        signal_hook::flag::register(signal_hook::consts::SIGHUP, Arc::clone(&s.reload))?;
        signal_hook::flag::register(signal_hook::consts::SIGUSR1, Arc::clone(&s.snapshot))?;
        Ok(s)
    }
}

fn level(cfg: &Config) -> log::LevelFilter {
    cfg.log.level.parse().unwrap_or(log::LevelFilter::Info)
}

fn spawn(
    name: &str,
    f: impl FnOnce() -> Result<(), String> + Send + 'static,
    stop: Arc<AtomicBool>,
) -> std::io::Result<JoinHandle<()>> {
    let thread = name.to_owned();
    std::thread::Builder::new()
        .name(thread.clone())
        .spawn(move || {
            if let Err(e) = f() {
                log::error!("{thread}: {e}");
                // A thread that cannot do its job takes the daemon down, so systemd restarts it.
                stop.store(true, Ordering::SeqCst);
            }
        })
}

/// What SIGHUP re-reads.
#[derive(Debug, Clone, Copy)]
pub enum Reread<'a> {
    /// Nothing: there is no file.
    Nothing,
    /// The whole file (`run --config FILE`).
    File(&'a str),
    /// Only `[scorer]`, `[debug]` and `[log]` of the file: `run --sim --config FILE`, where the
    /// simulator decides the lidar, the tilt unit and the mount.
    ScorerOf(&'a str),
}

/// Runs the daemon until a stop signal. `config_path` is re-read on SIGHUP.
pub fn run(cfg: Config, config_path: Option<&str>, signals: &Signals) -> Result<(), String> {
    let reread = config_path.map_or(Reread::Nothing, Reread::File);
    run_rereading(cfg, reread, signals)
}

/// Runs the daemon until a stop signal, re-reading on SIGHUP what `reread` says.
pub fn run_rereading(cfg: Config, reread: Reread, signals: &Signals) -> Result<(), String> {
    let notifier = Notifier::from_env();
    let watchdog = watchdog_interval();
    let ipc_cfg = iox::config(&cfg.ipc.prefix)?;
    let cleaned = iox::remove_stale(&ipc_cfg);
    if cleaned > 0 {
        log::info!(
            "removed the resources of {cleaned} dead iceoryx2 node(s) (a previous instance crashed)"
        );
    }
    let node = iox::node(&ipc_cfg, "pileposed")?;
    let status_svc = iox::retry("the status service", &ipc_cfg, || {
        open::status(&node, iox::limits(&cfg))
    })?;
    let status_sub = iox::retry("the status subscriber", &ipc_cfg, || {
        status_svc.subscriber_builder().create()
    })?;

    let workers = Arc::new(AtomicBool::new(false));
    // READY=1 promises that every service has its publisher, so a subscriber that starts on READY
    // finds them all; each worker thread counts itself here once its endpoints exist.
    let endpoints_up = Arc::new(AtomicUsize::new(0));
    let tilt_counters = Arc::new(tilt_reader::TiltCounters::default());
    let reloads = Arc::new(scoring::Reload::default());
    let mut threads = Vec::new();
    {
        let (c, i, s) = (cfg.clone(), ipc_cfg.clone(), Arc::clone(&workers));
        let (r, snap) = (Arc::clone(&reloads), Arc::clone(&signals.snapshot));
        let up = Arc::clone(&endpoints_up);
        threads.push(
            spawn(
                "scorer",
                move || scoring::run(&c, &i, &s, &up, &r, &snap),
                Arc::clone(&signals.stop),
            )
            .map_err(|e| e.to_string())?,
        );
    }
    if cfg.tilt.source == TiltSource::Udp {
        let (c, i, s) = (cfg.clone(), ipc_cfg.clone(), Arc::clone(&workers));
        let (t, up) = (Arc::clone(&tilt_counters), Arc::clone(&endpoints_up));
        threads.push(
            spawn(
                "tilt",
                move || tilt_reader::run(&c, &i, &s, &up, &t),
                Arc::clone(&signals.stop),
            )
            .map_err(|e| e.to_string())?,
        );
    }
    {
        let (c, i, s) = (cfg.clone(), ipc_cfg.clone(), Arc::clone(&workers));
        let (t, up) = (Arc::clone(&tilt_counters), Arc::clone(&endpoints_up));
        threads.push(
            spawn(
                "driver",
                move || driver::run(&c, &i, &s, &up, &t),
                Arc::clone(&signals.stop),
            )
            .map_err(|e| e.to_string())?,
        );
    }

    let mut cfg = cfg;
    let mut ready = false;
    let mut last_status_seen = Instant::now();
    let mut last_watchdog = Instant::now();
    let mut last_line = String::new();
    while !signals.stop.load(Ordering::SeqCst) {
        std::thread::sleep(Duration::from_millis(50));
        while let Ok(Some(sample)) = status_sub.receive() {
            let s: &DaemonStatus = sample.payload();
            last_status_seen = Instant::now();
            let text = format!(
                "{}; {} scans ({:.0} Hz), {} lost, {} reconnects, sweep {}",
                daemon_state::name(s.state),
                s.scans,
                s.scan_rate_hz,
                s.scans_lost,
                s.reconnects,
                s.sweep_id
            );
            let text = if s.state != daemon_state::STREAMING && !s.error().is_empty() {
                format!("{text}; last error: {}", s.error())
            } else {
                text
            };
            if !ready
                && s.state == daemon_state::STREAMING
                && endpoints_up.load(Ordering::SeqCst) == threads.len()
            {
                ready = true;
                log::info!("ready: services up, lidar streaming");
                notifier.notify(&format!("READY=1\nSTATUS={text}"));
            } else if text != last_line {
                notifier.notify(&format!("STATUS={text}"));
            }
            last_line = text;
        }
        if let Some(every) = watchdog
            && last_watchdog.elapsed() >= every
            && last_status_seen.elapsed() < every * 2
        {
            notifier.notify("WATCHDOG=1");
            last_watchdog = Instant::now();
        }
        if signals.reload.swap(false, Ordering::SeqCst) {
            reload(&mut cfg, reread, &notifier, &reloads);
        }
        if threads.iter().any(|t| t.is_finished()) && !signals.stop.load(Ordering::SeqCst) {
            log::error!(
                "a worker thread ended; stopping so the service manager can restart the daemon"
            );
            signals.stop.store(true, Ordering::SeqCst);
        }
    }
    log::info!("stopping");
    notifier.notify("STOPPING=1\nSTATUS=stopping");
    workers.store(true, Ordering::SeqCst);
    for t in threads {
        let _ = t.join();
    }
    drop(status_sub);
    drop(status_svc);
    drop(node);
    log::info!("stopped");
    Ok(())
}

fn reload(cfg: &mut Config, reread: Reread, notifier: &Notifier, to_scorer: &scoring::Reload) {
    let (path, scorer_only) = match reread {
        Reread::Nothing => {
            log::info!("SIGHUP: no configuration file to re-read");
            return;
        }
        Reread::File(path) => (path, false),
        Reread::ScorerOf(path) => (path, true),
    };
    notifier.notify("RELOADING=1");
    match pilepose_config::load(path) {
        Ok(mut new) => {
            if scorer_only {
                // The simulator's lidar, tilt unit and mount stay; the file names other ones.
                new.lidar = cfg.lidar.clone();
                new.tilt = cfg.tilt.clone();
                new.mount = cfg.mount.clone();
                new.ipc = cfg.ipc.clone();
            }
            let restart = cfg.restart_needed_for(&new);
            if !restart.is_empty() {
                log::warn!(
                    "SIGHUP: changes to [{}] need a restart; they are not applied",
                    restart.join("], [")
                );
            }
            if new.scorer != cfg.scorer || new.mount != cfg.mount || new.debug != cfg.debug {
                let changed: Vec<&str> = [
                    ("scorer", new.scorer != cfg.scorer),
                    ("mount", new.mount != cfg.mount),
                    ("debug", new.debug != cfg.debug),
                ]
                .into_iter()
                .filter_map(|(k, c)| c.then_some(k))
                .collect();
                log::info!(
                    "SIGHUP: [{}] applied (scorer settings now top-k {}, ranking by {}, hysteresis margin {} over {} sweeps)",
                    changed.join("], ["),
                    new.scorer.top_k,
                    scoring::weights_text(&new.scorer.ranking.weights),
                    new.scorer.hysteresis.margin,
                    new.scorer.hysteresis.sweeps
                );
                cfg.scorer = new.scorer;
                cfg.mount = new.mount;
                cfg.debug = new.debug;
                to_scorer.offer(cfg.scorer.clone(), cfg.mount.clone(), cfg.debug.clone());
            }
            if new.log != cfg.log {
                cfg.log = new.log;
                logging::set_level(level(cfg));
                log::info!("SIGHUP: log level now {}", cfg.log.level);
            }
            log::info!("SIGHUP: {path} re-read");
        }
        Err(e) => log::error!("SIGHUP: keeping the running configuration: {e}"),
    }
    notifier.notify("READY=1");
}
