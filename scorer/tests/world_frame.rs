//! Results must not depend on where the world's origin is or which way its axes point: the same
//! cloud under random rigid motions (translations to ±10⁷ m, z to ±2 000 m, any yaw), through the
//! daemon's voxel cloud (anchored at its first point) and the whole pipeline.
//!
//! Under any rigid motion every candidate comes back moved by it: positions within 1 mm, headings
//! within 0.01°, every quantity within 1e-6 relative. A turn is no exception because the cloud's
//! grids turn with the data: the local frame takes the vehicle's heading (here: the heading the
//! motion gives a vehicle that faced +x). A grid that does not turn with the data resamples it;
//! `a_grid_turned_against_the_data_resamples_it` measures what that would cost.

use glam::{DQuat, DVec3};
use proptest::prelude::*;
use scorer::cloud::VoxelCloud;
use scorer::frame::LocalFrame;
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

/// Scored through the daemon's voxel cloud, its vehicle facing `heading`.
fn score(points: &[DVec3], heading: f64) -> SweepResult {
    let p = Params::default();
    let mut c = VoxelCloud::new(&p.cloud, &p.detect);
    c.set_heading(heading);
    for q in points {
        c.insert(*q, 0);
    }
    c.end_line();
    c.flush();
    score_cloud(&c.points(), c.frame(), &p, None, Detail::All)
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
        let r = score(&b, 0.0);
        (b, r)
    })
}

/// Within `rel` relative, or 1e-7 absolute for quantities near zero: points at 10⁷ m are stored
/// to 2e-9 m, and a sideload is a difference of near-equal volumes (B_S of 0.0019 moves by 1.6e-8
/// when the cloud is moved 8 460 km).
fn close(a: f64, b: f64, rel: f64) -> bool {
    (a - b).abs() <= rel * a.abs().max(b.abs()) + 1e-7
}

/// Every candidate of `r` is the one of `r0` moved by `t` after a turn by `yaw`.
fn moved_with(r: &SweepResult, r0: &SweepResult, t: DVec3, yaw: f64) -> Result<(), TestCaseError> {
    let q = DQuat::from_rotation_z(yaw);
    prop_assert_eq!(r.candidates.len(), r0.candidates.len());
    prop_assert!(r0.candidates.len() > 50);
    prop_assert!(
        close(r.pile_volume, r0.pile_volume, 1e-6),
        "{} {}",
        r.pile_volume,
        r0.pile_volume
    );
    for (a, b) in r.candidates.iter().zip(&r0.candidates) {
        let back = q.inverse() * (a.position - t);
        prop_assert!(
            (back - b.position).length() < 1e-3,
            "{} {}",
            back,
            b.position
        );
        prop_assert!(heading_diff(a.heading - yaw, b.heading) < 0.01f64.to_radians());
        for (x, y) in a.q.paper().iter().zip(b.q.paper()) {
            prop_assert!(close(*x, y, 1e-6), "{:?} against {:?}", a.q, b.q);
        }
        prop_assert!(
            close(a.q.fill, b.q.fill, 1e-6) && close(a.score, b.score, 1e-6),
            "fill {} {} score {} {} cov {} {}",
            a.q.fill,
            b.q.fill,
            a.score,
            b.score,
            a.q.coverage,
            b.q.coverage
        );
    }
    let (g, g0) = (r.ground.unwrap().plane, r0.ground.unwrap().plane);
    prop_assert!(g.normal.angle_between(q * g0.normal) < 1e-6);
    prop_assert!((g.distance(t) - g0.distance(DVec3::ZERO)).abs() < 1e-3);
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 6, ..ProptestConfig::default() })]

    #[test]
    fn a_translation_moves_every_candidate_with_it(
        tx in -1e7f64..1e7, ty in -1e7f64..1e7, tz in -2000f64..2000.0,
    ) {
        let (pts, r0) = reference();
        let t = DVec3::new(tx, ty, tz);
        moved_with(&score(&moved(pts, t, 0.0), 0.0), r0, t, 0.0)?;
    }

    #[test]
    fn a_turn_and_a_translation_move_every_candidate_with_them(
        tx in -1e7f64..1e7, ty in -1e7f64..1e7, tz in -2000f64..2000.0, yaw in 0.0f64..std::f64::consts::TAU,
    ) {
        let (pts, r0) = reference();
        let t = DVec3::new(tx, ty, tz);
        moved_with(&score(&moved(pts, t, yaw), yaw), r0, t, yaw)?;
    }
}

#[test]
fn a_grid_turned_against_the_data_resamples_it() {
    // The lattices turned by a yaw the data did not take: the cloud is resampled. The volume
    // holds to 1 %; the best score moves by a few per cent (D's per-pose noise on near-equal
    // flank poses), which is why the grids follow the data and not the world's axes.
    let (pts, r0) = reference();
    let p = Params::default();
    let mut worst = 0.0f64;
    for k in 1..4 {
        let mut c = VoxelCloud::new(&p.cloud, &p.detect);
        c.set_frame(LocalFrame::new(
            DVec3::new(0.031, 0.017, 0.0) * f64::from(k),
            0.4 * f64::from(k),
        ));
        for q in pts {
            c.insert(*q, 0);
        }
        c.end_line();
        c.flush();
        let r = score_cloud(&c.points(), c.frame(), &p, None, Detail::All);
        let rel = (r.candidates[0].score - r0.candidates[0].score).abs() / r0.candidates[0].score;
        worst = worst.max(rel);
        assert!(
            (r.pile_volume - r0.pile_volume).abs() < 0.01 * r0.pile_volume,
            "volume {} against {}",
            r.pile_volume,
            r0.pile_volume
        );
    }
    assert!(
        worst < 0.06,
        "resampling moves the best score by {:.1} %",
        worst * 100.0
    );
    eprintln!(
        "resampling moves the best score by up to {:.2} %",
        worst * 100.0
    );
}
