//! # pilepose-tools
//!
//! The command-line tools around pilepose: `telegram-dump`, which prints every SICK telegram in a
//! capture file or from a live device, and `sick-sim`, a simulated SICK device scanning a pile scene
//! (its engine is the `pilepose-sim` crate, re-exported as [`sim`]). `pose-watch` and `pile-eval` join them
//! as their issues land.
//!
//! The library part holds what the binaries share: reading capture files ([`capture`]), rendering
//! telegrams ([`render`]), the dump engine ([`dump`]) and a small stderr logger ([`logging`]).

pub mod args;
pub mod cloudfile;
pub mod dump;
pub mod eval;
pub mod experiments;
pub mod fuzzing;
pub mod logging;
pub mod progress;
pub mod render;
pub mod replay;
/// The simulator, from its own crate (the daemon uses it without the rest of the tools).
pub use pilepose_sim as sim;
/// Reading capture files, from the simulator's crate (its replay reads them too).
pub use pilepose_sim::capture;
