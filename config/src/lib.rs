//! # pilepose-config
//!
//! The one TOML file that configures `pileposed`: kebab-case keys, unknown keys rejected, parsed then
//! validated with every violation reported by key path.
//!
//! Status: built in the daemon issue; this crate is the place it will live.
