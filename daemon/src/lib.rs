//! # pileposed
//!
//! The daemon run by systemd: it wires the SICK driver session, the tilt-encoder reader and the scorer
//! through iceoryx2 services.
//!
//! Status: built in the daemon issue; until then the driver and `telegram-dump` are the working parts.
