//! Results must not depend on where the world's origin is or which way its axes point: the same
//! cloud under random rigid motions (translations to ±10⁷ m, z to ±2 000 m, any yaw), through the
//! daemon's voxel cloud (anchored at its first point) and the whole pipeline.
//!
//! Under a translation every candidate comes back moved by it: positions within 1 mm, headings
//! within 0.01°, every quantity within 1e-6 relative. Under a yaw the voxels and the pipeline's
//! grids turn against the data, so the cloud is resampled: the volume stays within 1 % and the
//! best score within the resampling's own spread (measured below, by moving the voxel grid alone).

use glam::{DQuat, DVec3};
use proptest::prelude::*;
use scorer::cloud::VoxelCloud;
use scorer::params::Params;
use scorer::pipeline::{Detail, SweepResult, score_cloud};
use scorer::rng::Rng;

/// Two cones side by side (a hollow between them, so the best pose is not everywhere alike) on
/// flat ground, sampled on a jittered 0.12 m lattice with ±1 cm of noise.
fn base() -> Vec<DVec3> {
    let mut rng = Rng::new(5);
    let mut u = || (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
    let h = |x: f64, y: f64| {
        let c = |cx: f64, cy: f64| {
            (3.0 * (1.0 - ((x - cx).powi(2) + (y - cy).powi(2)).sqrt() / 5.0)).max(0.0)
        };
        c(0.0, -2.0).max(c(0.0, 2.0))
    };
    let mut out = Vec::new();
    for i in 0..150 {
        for j in 0..150 {
            let x = -9.0 + f64::from(i) * 0.12 + (u() - 0.5) * 0.06;
            let y = -9.0 + f64::from(j) * 0.12 + (u() - 0.5) * 0.06;
            out.push(DVec3::new(x, y, h(x, y) + (u() - 0.5) * 0.02));
        }
    }
    out
}

fn score(points: &[DVec3]) -> SweepResult {
    let p = Params::default();
    let mut c = VoxelCloud::new(&p.cloud, &p.detect);
    for q in points {
        c.insert(*q, 0);
    }
    c.end_line();
    c.flush();
    score_cloud(&c.points(), c.origin(), &p, None, Detail::All)
}

fn moved(points: &[DVec3], t: DVec3, yaw: f64) -> Vec<DVec3> {
    let q = DQuat::from_rotation_z(yaw);
    points.iter().map(|p| q * *p + t).collect()
}

fn heading_diff(a: f64, b: f64) -> f64 {
    ((a - b + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI).abs()
}

fn reference() -> &'static (Vec<DVec3>, SweepResult) {
    static R: std::sync::OnceLock<(Vec<DVec3>, SweepResult)> = std::sync::OnceLock::new();
    R.get_or_init(|| {
        let b = base();
        let r = score(&b);
        (b, r)
    })
}

/// Within `rel` relative, or 1e-7 absolute for quantities near zero: points at 10⁷ m are stored
/// to 2e-9 m, and a sideload is a difference of near-equal volumes (B_S of 0.0019 moves by 1.6e-8
/// when the cloud is moved 8 460 km).
fn close(a: f64, b: f64, rel: f64) -> bool {
    (a - b).abs() <= rel * a.abs().max(b.abs()) + 1e-7
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 6, ..ProptestConfig::default() })]

    #[test]
    fn a_translation_moves_every_candidate_with_it(
        tx in -1e7f64..1e7, ty in -1e7f64..1e7, tz in -2000f64..2000.0,
    ) {
        let (pts, r0) = reference();
        let t = DVec3::new(tx, ty, tz);
        let r = score(&moved(pts, t, 0.0));
        prop_assert_eq!(r.candidates.len(), r0.candidates.len());
        prop_assert!(r0.candidates.len() > 50);
        prop_assert!(close(r.pile_volume, r0.pile_volume, 1e-6), "{} {}", r.pile_volume, r0.pile_volume);
        for (a, b) in r.candidates.iter().zip(&r0.candidates) {
            prop_assert!((a.position - t - b.position).length() < 1e-3, "{} {}", a.position - t, b.position);
            prop_assert!(heading_diff(a.heading, b.heading) < 0.01f64.to_radians());
            for (x, y) in a.q.paper().iter().zip(b.q.paper()) {
                prop_assert!(close(*x, y, 1e-6), "{:?} against {:?}", a.q, b.q);
            }
            prop_assert!(close(a.q.fill, b.q.fill, 1e-6) && close(a.score, b.score, 1e-6));
        }
        let (g, g0) = (r.ground.unwrap().plane, r0.ground.unwrap().plane);
        prop_assert!(g.normal.angle_between(g0.normal) < 1e-6);
        prop_assert!((g.distance(t) - g0.distance(DVec3::ZERO)).abs() < 1e-3);
    }

    #[test]
    fn a_turn_keeps_the_volume_and_the_best_score(
        tx in -1e7f64..1e7, ty in -1e7f64..1e7, tz in -2000f64..2000.0, yaw in 0.0f64..std::f64::consts::TAU,
    ) {
        let (pts, r0) = reference();
        let t = DVec3::new(tx, ty, tz);
        let r = score(&moved(pts, t, yaw));
        prop_assert!(close(r.pile_volume, r0.pile_volume, 0.01), "volume {} against {}", r.pile_volume, r0.pile_volume);
        let (best, best0) = (&r.candidates[0], &r0.candidates[0]);
        prop_assert!(close(best.score, best0.score, SPREAD), "best score {} against {}", best.score, best0.score);
        // The best pose is one of the reference's near-best: within 0.3 m of one scoring within
        // 10 % of the best. (Round the twin cones' outer flanks every pose scores within 4 % of
        // the best, and resampling moves one pose's D by up to 5.5 %: which of them is best is
        // the resampling's to decide. Hysteresis is what holds a choice among equals.)
        let back = DQuat::from_rotation_z(-yaw) * (best.position - t);
        let near = r0.candidates.iter().filter(|c| c.score >= best0.score * 0.9)
            .map(|c| (c.position.truncate() - back.truncate()).length()).fold(f64::INFINITY, f64::min);
        prop_assert!(near < 0.3, "best pose {near:.2} m from every near-best one");
    }
}

/// The best score's spread under resampling alone: the voxel grid moved by a fraction of a voxel,
/// the data kept (see `the_best_scores_spread_is_the_resamplings`).
const SPREAD: f64 = 0.03;

#[test]
fn the_best_scores_spread_is_the_resamplings() {
    // Moving the voxel grid's anchor by a fraction of a voxel (the data fixed) resamples the cloud
    // as a turn does; the best score moves by as much: that is the floor a turn is held to.
    let (pts, r0) = reference();
    let p = Params::default();
    let mut worst = 0.0f64;
    for k in 1..4 {
        let mut c = VoxelCloud::new(&p.cloud, &p.detect);
        c.set_origin(DVec3::new(0.031, 0.017, 0.0) * f64::from(k));
        for q in pts {
            c.insert(*q, 0);
        }
        c.end_line();
        c.flush();
        let r = score_cloud(&c.points(), DVec3::ZERO, &p, None, Detail::All);
        let rel = (r.candidates[0].score - r0.candidates[0].score).abs() / r0.candidates[0].score;
        worst = worst.max(rel);
        assert!((r.pile_volume - r0.pile_volume).abs() < 0.01 * r0.pile_volume);
    }
    assert!(
        worst < SPREAD,
        "resampling moves the best score by {:.1} %",
        worst * 100.0
    );
    eprintln!(
        "resampling moves the best score by up to {:.2} %",
        worst * 100.0
    );
}
