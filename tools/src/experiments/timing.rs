//! Time per pose of each method and per sweep of each stage, on the standard scenes, beside the
//! paper's (IV-D: A_C 1.8 ms, B 1.5 ms, C 5.5 ms, D 1.6 ms per pose, excluding triangulation,
//! column model and pile detection).
//!
//! Times are medians over many poses and repeated loops on this machine; read them as ratios to
//! each other and to the paper's, with the machine's noise (±30 % on a shared 2-core box) in mind.

use super::chain::{Setup, sweep};
use crate::progress::Progress;
use crate::sim::scene::Scene;
use scorer::params::Params;
use scorer::pipeline::{StageTimes, feet, prepare};
use scorer::quantities::{column_moments, fill, quadric, three_part, two_part};
use scorer::surface::AttackFrame;
use std::fmt::Write as _;
use std::time::Instant;

/// The paper's per-pose times, ms: A, B, C, D.
pub const PAPER_MS: [f64; 4] = [1.8, 1.5, 5.5, 1.6];

/// One scene's timings.
#[derive(Debug, Clone)]
pub struct SceneTimes {
    /// Scene.
    pub scene: String,
    /// Voxels in the sweep's cloud.
    pub voxels: usize,
    /// Poses timed.
    pub poses: usize,
    /// Per pose, µs: A (both column moments), B, C, D (gathering its patch included), F.
    pub per_pose_us: [f64; 5],
    /// The end-of-sweep stages, ms (median of the repeats).
    pub stages: StageTimes,
    /// Finishing the per-point statistics at the sweep's end, ms.
    pub flush_ms: f64,
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v.get(v.len() / 2).copied().unwrap_or(f64::NAN)
}

/// Times every standard scene (straight on).
pub fn run(
    setup: &Setup,
    params: &Params,
    repeats: usize,
    progress: &mut Progress,
) -> Result<Vec<SceneTimes>, String> {
    let mut out = Vec::new();
    for name in [
        "twin-cones",
        "cone",
        "pile-ramp",
        "tilted-ground",
        "far-pile",
    ] {
        progress.set_message(name);
        let scene = Scene::builtin(name).map_err(|e| e.to_string())?;
        let shot = setup.shot(&scene, scene.scanner.clone().unwrap_or_default(), 3);
        let sweep_out = sweep(&shot, params)?;
        let points = &sweep_out.points;
        let mut stage_runs = Vec::new();
        let mut prep = None;
        for _ in 0..repeats.max(1) {
            let mut t = StageTimes::default();
            let start = Instant::now();
            let p = prepare(points, sweep_out.local, params, &mut t);
            t.total_ms = start.elapsed().as_secs_f64() * 1e3;
            stage_runs.push(t);
            prep = Some(p);
        }
        let Some(prep) = prep else { continue };
        let frames: Vec<AttackFrame> = feet(&prep, points, params)
            .iter()
            .map(|f| AttackFrame::new(f.at, f.heading))
            .collect();
        let b = &params.bucket;
        let s = &prep.surfaces;
        let time = |f: &mut dyn FnMut(&AttackFrame)| -> f64 {
            let mut runs = Vec::new();
            for _ in 0..repeats.max(1) {
                let t = Instant::now();
                for fr in &frames {
                    f(fr);
                }
                runs.push(t.elapsed().as_secs_f64() * 1e6 / frames.len().max(1) as f64);
            }
            median(runs)
        };
        let mut sink = 0.0;
        let a = time(&mut |f| sink += column_moments(s.columns(), f, b).clipped);
        let bb = time(&mut |f| sink += two_part(s.tin(), f, b, b.tin_cell_m).convexity());
        let c = time(&mut |f| sink += three_part(s.tin(), f, b).total());
        let mut patch = Vec::new();
        let d = time(&mut |f| {
            s.patch(f, b, &mut patch);
            sink += quadric(&patch, f, b.depth_m.max(b.width_m)).map_or(0.0, |q| q.a);
        });
        let fl = time(&mut |f| sink += fill(s.tin(), f, b, b.tin_cell_m).useful());
        std::hint::black_box(sink);
        let m = |f: fn(&StageTimes) -> f64| median(stage_runs.iter().map(f).collect());
        out.push(SceneTimes {
            scene: name.to_owned(),
            voxels: points.len(),
            poses: frames.len(),
            per_pose_us: [a, bb, c, d, fl],
            stages: StageTimes {
                classify_ms: m(|t| t.classify_ms),
                ground_ms: m(|t| t.ground_ms),
                cluster_ms: m(|t| t.cluster_ms),
                surface_ms: m(|t| t.surface_ms),
                candidates_ms: sweep_out.result.times.candidates_ms,
                total_ms: m(|t| t.total_ms),
            },
            flush_ms: sweep_out.flush_ms,
        });
        progress.step();
    }
    Ok(out)
}

/// The tables as markdown.
pub fn markdown(times: &[SceneTimes]) -> String {
    let mut s = String::from(
        "Per pose (µs; the paper's in ms on its 2011 machine):\n\n| scene | poses | A_C and A'_C | B | C | D | F |\n|---|---|---|---|---|---|---|\n",
    );
    for t in times {
        let _ = writeln!(
            s,
            "| {} | {} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} |",
            t.scene,
            t.poses,
            t.per_pose_us[0],
            t.per_pose_us[1],
            t.per_pose_us[2],
            t.per_pose_us[3],
            t.per_pose_us[4]
        );
    }
    let _ = writeln!(
        s,
        "| paper | | {:.0} | {:.0} | {:.0} | {:.0} | — |\n\nPer sweep (ms, one core):\n\n| scene | voxels | statistics left at the end | classes | ground | clusters | surfaces | candidates |\n|---|---|---|---|---|---|---|---|",
        PAPER_MS[0] * 1e3,
        PAPER_MS[1] * 1e3,
        PAPER_MS[2] * 1e3,
        PAPER_MS[3] * 1e3
    );
    for t in times {
        let g = &t.stages;
        let _ = writeln!(
            s,
            "| {} | {} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} |",
            t.scene,
            t.voxels,
            t.flush_ms,
            g.classify_ms,
            g.ground_ms,
            g.cluster_ms,
            g.surface_ms,
            g.candidates_ms
        );
    }
    s
}
