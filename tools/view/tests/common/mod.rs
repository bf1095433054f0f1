//! The daemon on its simulated scanner, in the test's process.

#![allow(dead_code)]

use pileposed::simulated::{InProcess, Options};

/// `pileposed run --sim` in this process, on the twin cones; its iceoryx2 files go with it.
pub struct Daemon {
    daemon: InProcess,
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
        let options = Options {
            prefix: Some(prefix.clone()),
            approach,
            ..Default::default()
        };
        let daemon = InProcess::start("lms111", "builtin:twin-cones", options).unwrap();
        Daemon { daemon, prefix }
    }
}

impl Drop for Daemon {
    fn drop(&mut self) {
        let _ = self.daemon.stop();
        pileposed::iox::remove_files(&self.prefix);
    }
}
