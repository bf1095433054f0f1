//! A small stderr logger for the `log` facade: `LEVEL target: message`, level from `PILEPOSE_LOG`.

use log::{Level, LevelFilter, Log, Metadata, Record};

struct StderrLogger {
    level: LevelFilter,
}

impl Log for StderrLogger {
    fn enabled(&self, metadata: &Metadata<'_>) -> bool {
        metadata.level() <= self.level
    }

    fn log(&self, record: &Record<'_>) {
        if self.enabled(record.metadata()) {
            let level = match record.level() {
                Level::Error => "error",
                Level::Warn => "warn",
                Level::Info => "info",
                Level::Debug => "debug",
                Level::Trace => "trace",
            };
            eprintln!("{level} {}: {}", record.target(), record.args());
        }
    }

    fn flush(&self) {}
}

/// Installs the logger. `PILEPOSE_LOG` (error, warn, info, debug, trace) overrides `default`.
pub fn init(default: LevelFilter) {
    let level = std::env::var("PILEPOSE_LOG")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default);
    let logger = Box::leak(Box::new(StderrLogger { level }));
    if log::set_logger(logger).is_ok() {
        log::set_max_level(level);
    }
}
