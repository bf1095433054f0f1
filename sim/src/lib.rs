//! # pilepose-sim
//!
//! `sick-sim`'s engine: a simulated SICK device on the wire, with a tilt unit, looking at a scene.
//! Its own crate so that `sick-sim`, the tests and `pileposed run --sim` share it while a packaged
//! daemon can leave it out (`pileposed`'s `sim` feature).
//!
//! - [`scene`]: the world (ground, cones, piles, ramps, boxes) and exact ray casting;
//! - [`heap`]: irregular piles (rough heaps, boulders, old scoops, spread toes) as heightfields;
//! - [`scanner`]: the tilting lidar, the encoder, noise, dropouts, and the scan telegram;
//! - [`device`]: the device models (LMS111, LMS511, TiM781) and their limits;
//! - [`protocol`]: the SOPAS behaviour, sans-IO;
//! - [`server`]: TCP, the device clock, streaming, encoder datagrams and fault injection;
//! - [`truth`]: the scene's ground truth as JSON;
//! - [`capture`]: reading recordings (pcapng, sick_scan_xd's JSON, raw streams), which replay uses.
//!
//! It shares the codec with the driver: one encoder and one decoder for the whole project.

pub mod capture;
pub mod cli;
pub mod device;
pub mod follow;
pub mod heap;
pub mod pose_error;
pub mod protocol;
pub mod recorded;
pub mod replay;
pub mod rng;
pub mod scanner;
pub mod scene;
pub mod server;
pub mod sweep;
pub mod tilt_unit;
pub mod truth;
