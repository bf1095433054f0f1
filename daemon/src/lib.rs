//! # pileposed
//!
//! The daemon run by systemd. One process, one thread each for the SICK driver session, the tilt
//! reader (UDP encoders) and the scorer, joined only through iceoryx2 services, so any other process
//! (pose-watch, the machine's planner, a logger) can subscribe to the same data:
//!
//! - [`driver`]: session → `assembly` (a tilt per beam, sweeps) → scan lines (zero-copy) and the
//!   daemon status;
//! - [`tilt_reader`]: UDP encoder datagrams → tilt samples;
//! - [`scoring`]: scan lines and vehicle poses → the `scorer` crate → one candidate set per sweep;
//! - [`app`]: the main loop with systemd notification, SIGHUP reload and SIGTERM shutdown;
//! - [`bench`]: publish→receive latency and CPU share against the simulator;
//! - [`simulated`]: `run --sim`'s in-process simulator;
//! - [`soak`]: hours of faults against the daemon process, with exact accounting.
//!
//! `bench` and `simulated` (and the simulator crate) are in the build with the `sim` feature, the
//! default; `cargo build -p pileposed --no-default-features` makes a daemon without them.

pub mod app;
#[cfg(feature = "sim")]
pub mod bench;
pub mod driver;
pub mod iox;
pub mod logging;
pub mod notify;
#[cfg(feature = "replay")]
pub mod replay;
pub mod scoring;
#[cfg(feature = "sim")]
pub mod simulated;
#[cfg(feature = "sim")]
pub mod soak;
pub mod tilt_reader;
