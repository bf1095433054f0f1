//! The recording channels: their format is `pilepose_recording::format`, shared with the reader
//! and the replay.

pub use pilepose_recording::format::*;
