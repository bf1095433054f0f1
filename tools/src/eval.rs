//! `pile-eval`'s engine: a cloud file through the daemon's scorer, offline.
//!
//! The points go into the same voxel grid the daemon keeps (so a cloud the daemon wrote out comes
//! back voxel for voxel), every neighbourhood statistic is computed, and the end-of-sweep pipeline
//! runs on the result with every quantity measured at every pose.

use glam::{DVec2, DVec3};
use scorer::cloud::{CloudPoint, VoxelCloud};
use scorer::params::Params;
use scorer::pipeline::{Detail, SweepResult, ranking, score_cloud, score_poses};

/// A scored cloud.
#[derive(Debug, Clone)]
pub struct Scored {
    /// The voxel points the scorer saw (canonical order).
    pub points: Vec<CloudPoint>,
    /// What it found.
    pub result: SweepResult,
    /// Indices into `result.candidates`, best first: the top K, or every `--at` pose.
    pub top: Vec<usize>,
    /// The cloud held more voxels than `scorer.cloud.max-voxels`; the rest were left out.
    pub truncated: bool,
}

/// The voxel cloud the daemon would hold for these points, every statistic computed.
pub fn voxelise(points: &[DVec3], p: &Params) -> (Vec<CloudPoint>, bool) {
    let mut c = VoxelCloud::new(&p.cloud, &p.detect);
    for q in points {
        c.insert(*q, 0);
    }
    c.end_line();
    c.flush();
    (c.points(), c.is_full())
}

/// Scores raw points: finds the candidates, or scores the given poses (world x, y, heading rad).
pub fn score(raw: &[DVec3], params: &Params, at: Option<&[(DVec2, f64)]>) -> Scored {
    let (points, truncated) = voxelise(raw, params);
    let (result, top) = match at {
        Some(poses) => {
            let r = score_poses(&points, params, poses);
            let top = ranking(&r.candidates);
            (r, top)
        }
        None => {
            let r = score_cloud(&points, params, None, Detail::All);
            let top: Vec<usize> = (0..r.candidates.len().min(params.top_k)).collect();
            (r, top)
        }
    };
    Scored {
        points,
        result,
        top,
        truncated,
    }
}
