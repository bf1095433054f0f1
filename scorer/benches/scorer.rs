//! Scorer benchmarks: time per pose of each method, and per sweep of each stage, on the paper's
//! twin-cone pile (two cones, h 3 m, r 6 m, 4.4 m apart) standing on flat ground, sampled every
//! 0.1 m with 1 cm of noise over a square sized for 50k and 200k points.
//!
//! `cargo bench -p scorer` prints a stage table first (median of 5 runs), then divan's
//! per-pose and per-sweep timings.

use glam::DVec3;
use scorer::cloud::{CloudPoint, VoxelCloud};
use scorer::frame::LocalFrame;
use scorer::params::Params;
use scorer::pipeline::{Detail, Prepared, StageTimes, feet, measure, prepare, score_cloud};
use scorer::quantities::{column_moments, quadric, three_part, two_part};
use scorer::rng::Rng;
use scorer::surface::AttackFrame;
use std::sync::OnceLock;

fn main() {
    // SCORER_BENCH_NO_TABLE=1 skips the stage table (for profiling one divan bench).
    if std::env::var_os("SCORER_BENCH_NO_TABLE").is_none() {
        stage_table();
    }
    divan::main();
}

fn twin(x: f64, y: f64) -> f64 {
    let cone = |cx: f64, cy: f64| 3.0 * (1.0 - ((x - cx).powi(2) + (y - cy).powi(2)).sqrt() / 6.0);
    cone(0.0, 2.2).max(cone(0.0, -2.2)).max(0.0)
}

/// Points on a `side` × `side` m square around the pile, 0.1 m apart, 1 cm noise.
fn points(n: usize) -> Vec<DVec3> {
    let side = (n as f64).sqrt() * 0.1;
    let k = (side / 0.1) as i32;
    let mut r = Rng::new(3);
    let mut noise = || ((r.next_u64() >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 0.035;
    let mut out = Vec::with_capacity(n);
    for i in 0..k {
        for j in 0..k {
            let (x, y) = (
                -side / 2.0 + f64::from(i) * 0.1,
                -side / 2.0 + f64::from(j) * 0.1,
            );
            out.push(DVec3::new(x + 0.013, y + 0.017, twin(x, y) + noise()));
        }
    }
    out
}

/// The voxel cloud of those points with every feature computed.
fn cloud(pts: &[DVec3], p: &Params) -> Vec<CloudPoint> {
    let mut c = VoxelCloud::new(&p.cloud, &p.detect);
    for q in pts {
        c.insert(*q, 0);
    }
    c.end_line();
    c.flush();
    c.points()
}

struct Fixture {
    params: Params,
    points: Vec<CloudPoint>,
    prep: Prepared,
    frames: Vec<AttackFrame>,
}

fn fixture() -> &'static Fixture {
    static F: OnceLock<Fixture> = OnceLock::new();
    F.get_or_init(|| {
        let params = Params::default();
        let points = cloud(&points(50_000), &params);
        let prep = prepare(
            &points,
            LocalFrame::default(),
            &params,
            &mut StageTimes::default(),
        );
        let frames: Vec<AttackFrame> = feet(&prep, &points, &params)
            .iter()
            .map(|f| AttackFrame::new(f.at, f.heading))
            .collect();
        assert!(frames.len() > 50, "{} feet", frames.len());
        Fixture {
            params,
            points,
            prep,
            frames,
        }
    })
}

fn stage_table() {
    let params = Params::default();
    println!(
        "per-sweep stages, median of 5 (ms; the flush, surfaces and candidates on two threads where the process may use two cores):"
    );
    println!(
        "| points | voxels | PCA (whole sweep) | classify | ground | cluster | surfaces | candidates | poses | end of sweep |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|");
    for n in [50_000usize, 200_000] {
        let pts = points(n);
        let mut pca = Vec::new();
        let mut runs = Vec::new();
        let mut cloud_pts = Vec::new();
        for _ in 0..5 {
            let t = std::time::Instant::now();
            cloud_pts = cloud(&pts, &params);
            pca.push(t.elapsed().as_secs_f64() * 1e3);
            runs.push(score_cloud(
                &cloud_pts,
                LocalFrame::default(),
                &params,
                None,
                Detail::Ranking,
            ));
        }
        let med = |mut v: Vec<f64>| {
            v.sort_by(f64::total_cmp);
            v[v.len() / 2]
        };
        let t = |f: fn(&StageTimes) -> f64| med(runs.iter().map(|r| f(&r.times)).collect());
        println!(
            "| {n} | {} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} | {} | {:.1} |",
            cloud_pts.len(),
            med(pca),
            t(|s| s.classify_ms),
            t(|s| s.ground_ms),
            t(|s| s.cluster_ms),
            t(|s| s.surface_ms),
            t(|s| s.candidates_ms),
            runs[0].candidates.len(),
            t(|s| s.total_ms),
        );
    }
    println!();
}

/// A: column moments, clipped and discrete.
#[divan::bench]
fn pose_a(b: divan::Bencher) {
    let f = fixture();
    let mut i = 0;
    b.bench_local(|| {
        i = (i + 1) % f.frames.len();
        column_moments(f.prep.surfaces.columns(), &f.frames[i], &f.params.bucket)
    });
}

/// B: the two-part bucket slid onto the edge.
#[divan::bench]
fn pose_b(b: divan::Bencher) {
    let f = fixture();
    let mut i = 0;
    let step = f.params.bucket.tin_cell_m;
    b.bench_local(|| {
        i = (i + 1) % f.frames.len();
        two_part(f.prep.surfaces.tin(), &f.frames[i], &f.params.bucket, step)
    });
}

/// C: the three-part bucket over the trajectory.
#[divan::bench]
fn pose_c(b: divan::Bencher) {
    let f = fixture();
    let mut i = 0;
    b.bench_local(|| {
        i = (i + 1) % f.frames.len();
        three_part(f.prep.surfaces.tin(), &f.frames[i], &f.params.bucket)
    });
}

/// D: gather the trajectory's points and fit the quadric.
#[divan::bench]
fn pose_d(b: divan::Bencher) {
    let f = fixture();
    let mut i = 0;
    let mut patch = Vec::new();
    let bucket = &f.params.bucket;
    b.bench_local(|| {
        i = (i + 1) % f.frames.len();
        f.prep.surfaces.patch(&f.frames[i], bucket, &mut patch);
        quadric(&patch, &f.frames[i], bucket.depth_m.max(bucket.width_m))
    });
}

/// Everything at one pose.
#[divan::bench]
fn pose_all(b: divan::Bencher) {
    let f = fixture();
    let mut i = 0;
    b.bench_local(|| {
        i = (i + 1) % f.frames.len();
        measure(&f.prep.surfaces, &f.frames[i], &f.params)
    });
}

/// The end-of-sweep pipeline on the 50k cloud.
#[divan::bench(sample_count = 10)]
fn sweep_50k(b: divan::Bencher) {
    let f = fixture();
    b.bench_local(|| {
        score_cloud(
            &f.points,
            LocalFrame::default(),
            &f.params,
            None,
            Detail::Ranking,
        )
        .candidates
        .len()
    });
}

/// Per-point PCA of 50k points (the work the daemon spreads over a sweep's lines).
#[divan::bench(sample_count = 5)]
fn pca_50k(b: divan::Bencher) {
    let pts = points(50_000);
    let params = Params::default();
    b.bench_local(|| cloud(&pts, &params).len());
}

/// The registration's reference from the 50k cloud (built once per sweep, at its end).
#[divan::bench(sample_count = 10)]
fn registration_reference_50k(b: divan::Bencher) {
    let f = fixture();
    let params = scorer::registration::RegistrationParams::default();
    b.bench_local(|| reference(&f.points, &params).len());
}

fn reference(
    points: &[CloudPoint],
    params: &scorer::registration::RegistrationParams,
) -> scorer::registration::Reference {
    scorer::registration::Reference::from_cloud(points, LocalFrame::default(), params)
}

/// A sweep's registration on the 50k cloud: 50k new points (the same surface, 3 cm and 0.1°
/// off) aligned as four chunks, as the scorer does at `chunk-s` 0.5 over a 2 s sweep.
#[divan::bench(sample_count = 10)]
fn registration_sweep_50k(b: divan::Bencher) {
    let f = fixture();
    let params = scorer::registration::RegistrationParams::default();
    let r = reference(&f.points, &params);
    let turn = glam::DQuat::from_rotation_z(0.1f64.to_radians());
    let seen: Vec<DVec3> = points(50_000)
        .into_iter()
        .map(|p| turn * p + DVec3::new(0.03, -0.02, 0.01))
        .collect();
    b.bench_local(|| {
        seen.chunks(seen.len().div_ceil(4))
            .filter_map(|c| scorer::registration::align(c, &r, &params))
            .map(|a| a.paired)
            .sum::<usize>()
    });
}
