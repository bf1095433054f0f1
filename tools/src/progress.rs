//! A progress bar on stderr for long offline runs, drawn only when stderr is a terminal (so a piped
//! or logged run stays quiet).

use std::io::{IsTerminal, Write};
use std::time::Instant;

/// Steps done of a total, with what is being done now.
pub struct Progress {
    total: usize,
    done: usize,
    started: Instant,
    message: String,
    draw: bool,
}

impl Progress {
    /// A bar over `total` steps; drawn if stderr is a terminal.
    pub fn new(total: usize) -> Self {
        Progress {
            total: total.max(1),
            done: 0,
            started: Instant::now(),
            message: String::new(),
            draw: std::io::stderr().is_terminal(),
        }
    }

    /// A bar that never draws (tests, `--quiet`).
    pub fn hidden(total: usize) -> Self {
        Progress {
            draw: false,
            ..Progress::new(total)
        }
    }

    /// Says what is being done now.
    pub fn set_message(&mut self, m: &str) {
        self.message = m.to_owned();
        self.render();
    }

    /// One step done.
    pub fn step(&mut self) {
        self.done = (self.done + 1).min(self.total);
        self.render();
    }

    /// Steps done.
    pub fn done(&self) -> usize {
        self.done
    }

    fn render(&self) {
        if !self.draw {
            return;
        }
        let width = 30;
        let filled = width * self.done / self.total;
        let elapsed = self.started.elapsed().as_secs_f64();
        let eta = if self.done > 0 {
            elapsed / self.done as f64 * (self.total - self.done) as f64
        } else {
            0.0
        };
        let mut err = std::io::stderr().lock();
        let _ = write!(
            err,
            "\r[{}{}] {}/{} {:<32} {:>5.0} s, {:>4.0} s left\x1b[K",
            "#".repeat(filled),
            "-".repeat(width - filled),
            self.done,
            self.total,
            self.message,
            elapsed,
            eta
        );
        let _ = err.flush();
    }

    /// Clears the bar's line.
    pub fn finish(&self) {
        if self.draw {
            let _ = write!(std::io::stderr(), "\r\x1b[K");
        }
    }
}
