//! # pilepose-tools
//!
//! The command-line tools around pilepose: `telegram-dump`, which prints every SICK telegram in a
//! capture file or from a live device, and `sick-sim`, a simulated SICK device scanning a pile scene
//! (its engine is [`sim`], so the daemon can run it in-process). `pose-watch` and `pile-eval` join them
//! as their issues land.
//!
//! The library part holds what the binaries share: reading capture files ([`capture`]), rendering
//! telegrams ([`render`]), the dump engine ([`dump`]) and a small stderr logger ([`logging`]).

pub mod capture;
pub mod cloudfile;
pub mod dump;
pub mod eval;
pub mod experiments;
pub mod logging;
pub mod progress;
pub mod render;
pub mod sim;
