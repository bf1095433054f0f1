//! # pilepose-tools
//!
//! The command-line tools around pilepose. Today: `telegram-dump`, which prints every SICK telegram
//! in a capture file or from a live device. `sick-sim`, `pose-watch` and `pile-eval` join it as their
//! issues land.
//!
//! The library part holds what the binaries share: reading capture files ([`capture`]), rendering
//! telegrams ([`render`]), the dump engine ([`dump`]) and a small stderr logger ([`logging`]).

pub mod capture;
pub mod dump;
pub mod logging;
pub mod render;
