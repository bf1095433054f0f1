//! # assembly
//!
//! The sans-IO middle of pilepose, between the driver's stamped scans and the scorer:
//!
//! - [`tilt`]: encoder ticks to angle, the tilt track in device time, sweep boundaries;
//! - [`line`]: stamped scans → scan lines with a tilt per beam (the `SCAN_LINES` payload), each
//!   held until the tilt is known past its last beam;
//! - [`feed`]: a scan line → the scorer's input;
//! - [`wire`]: a scored sweep → the candidate message and the scored cloud's points.
//!
//! The daemon runs these between its session and iceoryx2; `pile-eval`'s experiments run the same
//! code on telegrams from the simulator, so offline results are the daemon's.

pub mod feed;
pub mod line;
pub mod tilt;
pub mod wire;
