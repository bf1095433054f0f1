//! # shm-types
//!
//! The `#[repr(C)]` iceoryx2 payloads and service names that pilepose processes exchange: scan lines,
//! tilt samples, vehicle poses, attack candidates and daemon status. It is the wire contract between
//! processes and holds nothing else.
//!
//! Status: the payloads land with the daemon issue (`pileposed`); this crate is the place they will live.
