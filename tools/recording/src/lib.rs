//! # pilepose-recording
//!
//! A field session, recorded by `pile-view` as MCAP, read back and scored again:
//!
//! - [`format`]: the raw channels: topics, encodings, schemas, a scan line's bytes;
//! - [`read`]: an MCAP file → the events the scorer took (scan lines and vehicle poses, in the
//!   order it took them), the candidate sets it published, and the configuration if recorded;
//! - [`replay`]: the events through a scorer built as the daemon builds it, sweep by sweep.
//!
//! Sans-IO: bytes in, events and candidate sets out. `pileposed replay` publishes what this scores
//! as if live; `pile-eval replay` prints it.

pub mod format;
pub mod read;
pub mod replay;
