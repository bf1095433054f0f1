//! Helpers the daemon's end-to-end tests share: sick-sim on 127.0.0.1, the pileposed binary as its
//! own process with a NOTIFY_SOCKET, and iceoryx2 subscribers in the test process.
#![allow(dead_code)]

use iceoryx2::prelude::*;
use pilepose_sim::device::DeviceModel;
use pilepose_sim::scanner::ScannerConfig;
use pilepose_sim::scene::Scene;
use pilepose_sim::server::{self, Faults, SimConfig, SimHandle};
use shm_types::{Beam, DaemonStatus, ScanLineHeader};
use std::net::SocketAddr;
use std::os::unix::net::UnixDatagram;
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

pub fn scanner() -> ScannerConfig {
    // Fast nodding so a test sees several sweeps in a few seconds: 40° at 80°/s is 0.5 s a sweep.
    ScannerConfig {
        sweep_speed_deg_s: 80.0,
        ticks_per_rad: 10_000.0,
        encoder_offset_ticks: 5000,
        ..ScannerConfig::default()
    }
}

pub fn sim(faults: Faults) -> SimHandle {
    let mut cfg = SimConfig::new(
        DeviceModel::parse("lms111").unwrap(),
        Scene::builtin("twin-cones").unwrap(),
    );
    cfg.listen = SocketAddr::from(([127, 0, 0, 1], 0));
    cfg.scanner = scanner();
    cfg.faults = faults;
    server::start(cfg).unwrap()
}

pub struct Daemon {
    pub child: Child,
    pub dir: PathBuf,
    pub notify: UnixDatagram,
    pub prefix: String,
}

impl Drop for Daemon {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
        let _ = std::fs::remove_dir_all(&self.dir);
        // Each prefix leaves its iceoryx2 management segment (and, after a kill, more) behind.
        remove_iceoryx2_files(&self.prefix);
    }
}

/// How many iceoryx2 files (and node folders) this prefix has in /dev/shm and /tmp/iceoryx2.
pub fn iceoryx2_files(prefix: &str) -> usize {
    let mut n = 0;
    for dir in ["/dev/shm", "/tmp/iceoryx2", "/tmp/iceoryx2/nodes"] {
        let Ok(entries) = std::fs::read_dir(dir) else {
            continue;
        };
        n += entries
            .flatten()
            .filter(|e| e.file_name().to_string_lossy().starts_with(prefix))
            .count();
    }
    n
}

/// Removes this test's iceoryx2 files from /dev/shm and /tmp/iceoryx2 (node folders included).
pub fn remove_iceoryx2_files(prefix: &str) {
    for dir in ["/dev/shm", "/tmp/iceoryx2"] {
        let Ok(entries) = std::fs::read_dir(dir) else {
            continue;
        };
        for e in entries.flatten() {
            if e.file_name().to_string_lossy().starts_with(prefix) {
                let _ = std::fs::remove_file(e.path());
            }
        }
    }
    let Ok(nodes) = std::fs::read_dir("/tmp/iceoryx2/nodes") else {
        return;
    };
    for node in nodes.flatten() {
        let mine = std::fs::read_dir(node.path())
            .map(|mut files| {
                files.any(|f| f.is_ok_and(|f| f.file_name().to_string_lossy().starts_with(prefix)))
            })
            .unwrap_or(false);
        if mine {
            let _ = std::fs::remove_dir_all(node.path());
        }
    }
}

pub fn config_text(addr: SocketAddr, prefix: &str, extra: &str) -> String {
    let s = scanner();
    format!(
        "[lidar]\naddress = \"{addr}\"\nbackoff-initial-s = 0.05\nbackoff-max-s = 0.3\nwatchdog-scan-periods = 15\n\
         [tilt]\nsource = \"sick-encoder\"\nticks-per-rad = {}\noffset-ticks = {}\n[ipc]\nprefix = \"{prefix}\"\n[log]\nlevel = \"info\"\n{extra}",
        s.ticks_per_rad, s.encoder_offset_ticks
    )
}

pub fn start_daemon(name: &str, addr: SocketAddr, prefix: Option<&str>) -> Daemon {
    start_daemon_with(name, addr, prefix, "")
}

pub fn start_daemon_with(
    name: &str,
    addr: SocketAddr,
    prefix: Option<&str>,
    tilt_override: &str,
) -> Daemon {
    let prefix = prefix
        .map(str::to_owned)
        .unwrap_or_else(|| format!("ppt{}{name}_", std::process::id()));
    let dir = std::env::temp_dir().join(format!("pileposed-test-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let cfg = dir.join("pileposed.toml");
    let mut text = config_text(addr, &prefix, "");
    if !tilt_override.is_empty() {
        text = text.replace("source = \"sick-encoder\"", tilt_override);
    }
    std::fs::write(&cfg, text).unwrap();
    spawn_daemon(dir, cfg, &prefix)
}

/// `pileposed run --config CFG` with its notify socket and log in `dir`.
pub fn spawn_daemon(dir: PathBuf, cfg: PathBuf, prefix: &str) -> Daemon {
    spawn(dir, prefix, &["run", "--config", cfg.to_str().unwrap()])
}

/// `pileposed run --sim --prefix PREFIX EXTRA…` with its notify socket and log in `dir`.
/// A test's own iceoryx2 prefix and scratch directory (created), both named by `tag` and this
/// process, so that tests running side by side never share services or files.
pub fn scratch(tag: &str) -> (String, PathBuf) {
    let pid = std::process::id();
    let dir = std::env::temp_dir().join(format!("pileposed-test-{pid}-{tag}"));
    std::fs::create_dir_all(&dir).unwrap();
    (format!("ppt{pid}{tag}_"), dir)
}

pub fn spawn_sim_daemon(dir: PathBuf, prefix: &str, extra: &[&str]) -> Daemon {
    let mut args = vec!["run", "--sim", "--prefix", prefix];
    args.extend_from_slice(extra);
    spawn(dir, prefix, &args)
}

fn spawn(dir: PathBuf, prefix: &str, args: &[&str]) -> Daemon {
    let sock_path = dir.join("notify.sock");
    let _ = std::fs::remove_file(&sock_path);
    let notify = UnixDatagram::bind(&sock_path).unwrap();
    notify
        .set_read_timeout(Some(Duration::from_millis(100)))
        .unwrap();
    let log = std::fs::File::create(dir.join("stderr.log")).unwrap();
    let child = Command::new(env!("CARGO_BIN_EXE_pileposed"))
        .args(args)
        .env("NOTIFY_SOCKET", &sock_path)
        .env("WATCHDOG_USEC", "400000")
        .env_remove("WATCHDOG_PID")
        .stdout(Stdio::null())
        .stderr(log)
        .spawn()
        .unwrap();
    Daemon {
        child,
        dir,
        notify,
        prefix: prefix.to_owned(),
    }
}

pub fn ipc_config(prefix: &str) -> iceoryx2::config::Config {
    let mut cfg = iceoryx2::config::Config::default();
    cfg.global.prefix = FileName::new(prefix.as_bytes()).unwrap();
    cfg
}

/// Waits for a notify message containing `what`; returns every message seen.
pub fn wait_notify(d: &Daemon, what: &str, timeout: Duration) -> Vec<String> {
    let until = Instant::now() + timeout;
    let mut seen = Vec::new();
    let mut buf = [0u8; 1024];
    while Instant::now() < until {
        if let Ok(n) = d.notify.recv(&mut buf) {
            let m = String::from_utf8_lossy(&buf[..n]).into_owned();
            let hit = m.contains(what);
            seen.push(m);
            if hit {
                return seen;
            }
        }
    }
    panic!("no {what} within {timeout:?}; got {seen:?}");
}

pub struct Line {
    pub header: ScanLineHeader,
    pub beams: Vec<Beam>,
    /// CLOCK_MONOTONIC in this process when the line was taken.
    pub taken_ns: u64,
}

pub fn collect_lines(prefix: &str, n: usize) -> Vec<Line> {
    let cfg = ipc_config(prefix);
    let node = NodeBuilder::new()
        .config(&cfg)
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<ipc::Service>()
        .unwrap();
    let svc = shm_types::open::scan_lines(&node, Default::default()).unwrap();
    let sub = svc.subscriber_builder().buffer_size(64).create().unwrap();
    let mut out = Vec::new();
    let until = Instant::now() + Duration::from_secs(30);
    while out.len() < n && Instant::now() < until {
        match sub.receive().unwrap() {
            Some(s) => out.push(Line {
                header: *s.user_header(),
                beams: s.payload().to_vec(),
                taken_ns: shm_types::monotonic_ns(),
            }),
            None => std::thread::sleep(Duration::from_millis(2)),
        }
    }
    out
}

/// Waits for a status that satisfies `want`, taking each as it is published (every 0.5 s), and
/// returns it; fails after `timeout` with the last one seen.
pub fn wait_status(
    prefix: &str,
    timeout: Duration,
    want: impl Fn(&DaemonStatus) -> bool,
) -> DaemonStatus {
    let cfg = ipc_config(prefix);
    let node = NodeBuilder::new()
        .config(&cfg)
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<ipc::Service>()
        .unwrap();
    let svc = shm_types::open::status(&node, Default::default()).unwrap();
    let sub = svc.subscriber_builder().create().unwrap();
    let until = Instant::now() + timeout;
    let mut last = None;
    while Instant::now() < until {
        match sub.receive() {
            Ok(Some(s)) => {
                let st = *s.payload();
                if want(&st) {
                    return st;
                }
                last = Some(st);
            }
            _ => std::thread::sleep(Duration::from_millis(10)),
        }
    }
    panic!("no status as wanted within {timeout:?}; the last: {last:?}");
}

pub fn sigterm(d: &mut Daemon) -> (Option<i32>, Duration) {
    let t = Instant::now();
    Command::new("kill")
        .args(["-TERM", &d.child.id().to_string()])
        .status()
        .unwrap();
    loop {
        if let Some(st) = d.child.try_wait().unwrap() {
            return (st.code(), t.elapsed());
        }
        if t.elapsed() > Duration::from_secs(10) {
            let log = std::fs::read_to_string(d.dir.join("stderr.log")).unwrap_or_default();
            eprintln!("pileposed did not stop; its log:\n{log}");
            return (None, t.elapsed());
        }
        std::thread::sleep(Duration::from_millis(10));
    }
}

/// Runs `cmd` to its end and returns what it printed; fails the test with its stderr unless it
/// exited 0.
pub fn succeeded(cmd: &mut Command) -> std::process::Output {
    let out = cmd.output().unwrap();
    assert!(
        out.status.success(),
        "{:?}: {}",
        cmd,
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// `pileposed ARGS…` run to its end: its exit status (`None`: killed by a signal) and stderr.
pub fn pileposed(args: &[&str]) -> (Option<i32>, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_pileposed"))
        .args(args)
        .output()
        .unwrap();
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}
