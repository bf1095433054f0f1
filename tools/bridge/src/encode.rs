//! What goes over Zenoh, as JSON (UTF-8, one object per sample, `application/json`), under
//! `pilepose/<machine>/…`. Sans-IO: payloads in, bytes out. `docs/bridge.md` documents each key.
//!
//! JSON because a site's planner is rarely in Rust, every language reads it, and at a few samples
//! per second per machine its size does not matter (see the bytes per second in `docs/bridge.md`).
//! Positions are the world frame the machine's poses are given in (a site grid or UTM, metres, f64
//! in JSON), so the planner can put every machine's piles on one map. Times are Unix ns (the
//! bridge maps the daemon's CLOCK_MONOTONIC stamps with one offset read at start), so machines
//! compare; the monotonic stamps travel too, for debugging one machine.

use shm_types::{
    AttackCandidates, DaemonStatus, ScoredCloudHeader, ScoredPoint, candidate_flags, daemon_state,
    point_class,
};

/// The key of one of a machine's topics.
pub fn key(machine: &str, topic: &str) -> String {
    format!("pilepose/{machine}/{topic}")
}

/// Whether a machine name is a single key chunk (no `/`, no wildcards, not empty).
pub fn valid_machine(name: &str) -> bool {
    !name.is_empty()
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_' || c == '.')
}

/// `pilepose/<machine>/candidates`: the sweep's attack poses, best first, and the chosen one.
pub fn candidates(machine: &str, c: &AttackCandidates, unix_ns: u64) -> Vec<u8> {
    let n = (c.count as usize).min(c.candidates.len());
    let list: Vec<serde_json::Value> = c.candidates[..n]
        .iter()
        .map(|k| {
            serde_json::json!({
                "x": k.position[0], "y": k.position[1], "z": k.position[2],
                "heading_deg": k.heading_rad.to_degrees(),
                "score": k.score, "volume_m3": k.volume_m3,
            })
        })
        .collect();
    serde_json::json!({
        "machine": machine,
        "sweep_id": c.sweep_id,
        "unix_ns": unix_ns,
        "monotonic_ns": c.last_line_ns,
        "chosen": (c.chosen >= 0 && (c.chosen as usize) < n).then_some(c.chosen),
        "flags": candidate_flags::names(c.flags),
        "registration": {
            "translation": c.registration_translation,
            "yaw_deg": c.registration_yaw_rad.to_degrees(),
        },
        "candidates": list,
    })
    .to_string()
    .into_bytes()
}

/// `pilepose/<machine>/volume`: the pile's volume and the ground plane.
pub fn volume(machine: &str, c: &AttackCandidates, unix_ns: u64) -> Vec<u8> {
    serde_json::json!({
        "machine": machine,
        "sweep_id": c.sweep_id,
        "unix_ns": unix_ns,
        "pile_volume_m3": c.pile_volume_m3,
        "piles": c.piles,
        "ground_normal": c.ground_normal,
        "ground_offset": c.ground_offset,
    })
    .to_string()
    .into_bytes()
}

/// `pilepose/<machine>/status`: the daemon's state and the counters a site operator watches.
pub fn status(machine: &str, s: &DaemonStatus, unix_ns: u64) -> Vec<u8> {
    serde_json::json!({
        "machine": machine,
        "unix_ns": unix_ns,
        "monotonic_ns": s.stamp_ns,
        "state": daemon_state::name(s.state),
        "scan_rate_hz": s.scan_rate_hz,
        "scans": s.scans,
        "scans_lost": s.scans_lost,
        "reconnects": s.reconnects,
        "sweeps_scored": s.sweeps_scored,
        "poses_rejected": s.poses_rejected_content + s.poses_rejected_stamp,
        "last_error": s.error(),
    })
    .to_string()
    .into_bytes()
}

/// Cell of the pile map, m.
pub const MAP_CELL_M: f64 = 0.5;

/// `pilepose/<machine>/pile_map`: the piles as a height map, the highest pile point per 0.5 m
/// cell, cells listed sparse (`[i, j, z]` from `origin`, world axes): a planner's overview, a few
/// kB per sweep where the cloud is a megabyte.
pub fn pile_map(
    machine: &str,
    h: &ScoredCloudHeader,
    points: &[ScoredPoint],
    unix_ns: u64,
) -> Vec<u8> {
    let mut cells: std::collections::BTreeMap<(i64, i64), f64> = Default::default();
    for p in points.iter().filter(|p| p.class == point_class::PILE) {
        let x = h.origin[0] + f64::from(p.offset[0]);
        let y = h.origin[1] + f64::from(p.offset[1]);
        let z = h.origin[2] + f64::from(p.offset[2]);
        // Cells counted from the cloud's origin, so that f64 UTM coordinates need not be floored.
        let key = (
            ((x - h.origin[0]) / MAP_CELL_M).floor() as i64,
            ((y - h.origin[1]) / MAP_CELL_M).floor() as i64,
        );
        let top = cells.entry(key).or_insert(f64::NEG_INFINITY);
        *top = top.max(z);
    }
    let list: Vec<serde_json::Value> = cells
        .iter()
        .map(|((i, j), z)| serde_json::json!([i, j, (z * 1000.0).round() / 1000.0]))
        .collect();
    serde_json::json!({
        "machine": machine,
        "sweep_id": h.sweep_id,
        "unix_ns": unix_ns,
        "origin": [h.origin[0], h.origin[1]],
        "cell_m": MAP_CELL_M,
        "cells": list,
    })
    .to_string()
    .into_bytes()
}

#[cfg(test)]
mod tests {
    use super::*;
    use shm_types::AttackCandidate;

    #[test]
    fn keys_and_machine_names() {
        assert_eq!(
            key("loader-7", "candidates"),
            "pilepose/loader-7/candidates"
        );
        assert!(valid_machine("loader_7.site-a"));
        for bad in ["", "a/b", "a*", "$x", "a b"] {
            assert!(!valid_machine(bad), "{bad}");
        }
    }

    #[test]
    fn candidates_keep_utm_coordinates_to_the_millimetre() {
        let mut c = AttackCandidates {
            sweep_id: 4,
            count: 1,
            chosen: 0,
            flags: candidate_flags::HELD,
            ..Default::default()
        };
        c.candidates[0] = AttackCandidate {
            position: [512_345.678, 6_543_210.987, 120.5],
            heading_rad: std::f64::consts::FRAC_PI_2,
            score: 0.05,
            ..Default::default()
        };
        let v: serde_json::Value = serde_json::from_slice(&candidates("m1", &c, 7)).unwrap();
        assert_eq!(v["machine"], "m1");
        assert_eq!(v["chosen"], 0);
        assert_eq!(v["flags"][0], "HELD");
        assert_eq!(v["candidates"][0]["x"], 512_345.678);
        assert_eq!(v["candidates"][0]["heading_deg"], 90.0);
        let none = AttackCandidates { chosen: -1, ..c };
        let v: serde_json::Value = serde_json::from_slice(&candidates("m1", &none, 7)).unwrap();
        assert!(v["chosen"].is_null());
    }

    #[test]
    fn the_pile_map_keeps_the_highest_pile_point_per_cell() {
        let h = ScoredCloudHeader {
            origin: [500_000.0, 6_000_000.0, 100.0],
            ..Default::default()
        };
        let p = |x: f32, y: f32, z: f32, class| ScoredPoint {
            offset: [x, y, z],
            class,
            ..Default::default()
        };
        let points = [
            p(0.1, 0.1, 1.0, point_class::PILE),
            p(0.4, 0.2, 2.5, point_class::PILE),
            p(0.6, 0.1, 0.5, point_class::PILE),
            p(0.2, 0.2, 9.0, point_class::GROUND),
        ];
        let v: serde_json::Value = serde_json::from_slice(&pile_map("m", &h, &points, 0)).unwrap();
        assert_eq!(
            v["cells"],
            serde_json::json!([[0, 0, 102.5], [1, 0, 100.5]])
        );
        assert_eq!(v["origin"][0], 500_000.0);
    }
}
