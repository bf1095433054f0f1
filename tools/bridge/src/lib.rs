//! # pilepose-bridge
//!
//! `pile-bridge`: one machine's candidates, status, volume and pile map, from its daemon's
//! iceoryx2 services onto Zenoh under `pilepose/<machine>/…`, so that a site planner sees every
//! loader. Its own crate and binary: Zenoh (and the async runtime under it) never enters the
//! daemon.
//!
//! - [`encode`]: the samples' JSON (sans-IO);
//! - [`bridge`]: the subscriptions and the Zenoh session.

pub mod bridge;
pub mod encode;
