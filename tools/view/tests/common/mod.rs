//! The daemon on its simulated scanner, in the test's process.

#![allow(dead_code)]

use std::sync::atomic::Ordering;

/// `pileposed run --sim` in this process: the simulator and the daemon's threads.
pub struct Daemon {
    stop: std::sync::Arc<std::sync::atomic::AtomicBool>,
    thread: Option<std::thread::JoinHandle<Result<(), String>>>,
    _sim: pileposed::simulated::Handle,
    pub prefix: String,
}

impl Daemon {
    /// `run --sim` on the twin cones, the machine standing still.
    pub fn start(name: &str) -> Daemon {
        Daemon::start_with(name, None)
    }

    /// `run --sim` on the twin cones, with `--approach FROM,TO,SPEED` if given.
    pub fn start_with(name: &str, approach: Option<(f64, f64, f64)>) -> Daemon {
        let prefix = format!("ppt{}{name}_", std::process::id());
        let (cfg, sim) = pileposed::simulated::start(
            "lms111",
            "builtin:twin-cones",
            pileposed::simulated::Options {
                prefix: Some(prefix.clone()),
                approach,
                ..Default::default()
            },
        )
        .unwrap();
        let signals = pileposed::app::Signals::default();
        let stop = signals.stop.clone();
        let thread = std::thread::spawn(move || pileposed::app::run(cfg, None, &signals));
        Daemon {
            stop,
            thread: Some(thread),
            _sim: sim,
            prefix,
        }
    }
}

impl Drop for Daemon {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::SeqCst);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
        remove_iceoryx2_files(&self.prefix);
    }
}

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
}
