//! Logs to journald when stderr is connected to the journal (`JOURNAL_STREAM`), else to stderr.
//!
//! Under systemd each line is prefixed with its syslog priority (`<3>` error … `<7>` debug), which
//! journald turns into the entry's PRIORITY (sd-daemon(3)); no journald library is needed. On a
//! terminal the lines read `LEVEL target: message`.

use log::{Level, LevelFilter, Log, Metadata, Record};
use std::io::Write;

struct DaemonLogger {
    journal: bool,
}

fn priority(level: Level) -> u8 {
    match level {
        Level::Error => 3,
        Level::Warn => 4,
        Level::Info => 6,
        Level::Debug | Level::Trace => 7,
    }
}

impl Log for DaemonLogger {
    fn enabled(&self, metadata: &Metadata<'_>) -> bool {
        metadata.level() <= log::max_level()
    }

    fn log(&self, record: &Record<'_>) {
        if !self.enabled(record.metadata()) {
            return;
        }
        // iceoryx2 logs a lot at debug level; keep its messages unless they are debug/trace.
        if record.target().starts_with("iceoryx2") && record.level() > Level::Warn {
            return;
        }
        let mut err = std::io::stderr().lock();
        let _ = if self.journal {
            // journald reads stderr line by line: every line of a multi-line message (a TOML error
            // with its excerpt) carries the priority.
            let p = priority(record.level());
            let text = record.args().to_string();
            text.lines()
                .try_for_each(|line| writeln!(err, "<{p}>{line}"))
        } else {
            writeln!(
                err,
                "{:<5} {}: {}",
                record.level(),
                record.target(),
                record.args()
            )
        };
    }

    fn flush(&self) {}
}

/// Installs the logger at `level`; `PILEPOSE_LOG` overrides it.
pub fn init(level: LevelFilter) {
    let level = std::env::var("PILEPOSE_LOG")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(level);
    let journal = std::env::var_os("JOURNAL_STREAM").is_some();
    if log::set_boxed_logger(Box::new(DaemonLogger { journal })).is_ok() {
        log::set_max_level(level);
    }
}

/// Changes the level (SIGHUP reload).
pub fn set_level(level: LevelFilter) {
    log::set_max_level(level);
}
