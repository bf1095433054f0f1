//! # pilepose-view
//!
//! `pile-view`: what `pileposed` publishes, live in Foxglove over its WebSocket protocol and
//! recorded as MCAP. A subscriber like `pose-watch`, in its own process: the Foxglove SDK (and the
//! async runtime under its server) never enters the daemon.
//!
//! - [`clock`]: monotonic stamps to the wall clock Foxglove's timeline reads.
//! - [`frames`]: world → site → vehicle → tilt_unit → lidar.
//! - [`messages`]: payloads to Foxglove messages (sans-IO).
//! - [`raw`]: the byte-for-byte recording channels a replay reads.
//! - [`viewer`]: the subscriptions, the server and the writer.

pub mod clock;
pub mod frames;
pub mod messages;
pub mod raw;
pub mod viewer;
