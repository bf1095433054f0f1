//! `pile-eval`'s engine: a cloud file through the daemon's scorer, offline.
//!
//! The points go into the same voxel grid the daemon keeps (so a cloud the daemon wrote out comes
//! back voxel for voxel), every neighbourhood statistic is computed, and the end-of-sweep pipeline
//! runs on the result: with every quantity measured at every pose, or (as the daemon does) what
//! the ranking needs at every pose and the rest at the top K only.

use glam::{DVec2, DVec3};
use scorer::cloud::{CloudPoint, VoxelCloud};
use scorer::frame::LocalFrame;
use scorer::params::Params;
use scorer::pipeline::{Detail, SweepResult, complete, ranking, score_cloud, score_poses};

/// A scored cloud.
#[derive(Debug, Clone)]
pub struct Scored {
    /// The voxel points the scorer saw (canonical order).
    pub points: Vec<CloudPoint>,
    /// The local frame of the voxels and the ground frame.
    pub local: LocalFrame,
    /// What it found.
    pub result: SweepResult,
    /// Indices into `result.candidates`, best first: the top K, or every `--at` pose.
    pub top: Vec<usize>,
    /// The cloud held more voxels than `scorer.cloud.max-voxels`; the rest were left out.
    pub truncated: bool,
}

/// A cloud the scorer cannot hold as one site.
#[derive(Debug, Clone, PartialEq)]
pub struct TooWide {
    /// The point's index in the input.
    pub index: usize,
    /// The point.
    pub point: DVec3,
    /// The origin it is measured from.
    pub origin: DVec3,
}

impl std::fmt::Display for TooWide {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let d = (self.point - self.origin).abs();
        let axis = ["x", "y", "z"][if d.x >= d.y && d.x >= d.z {
            0
        } else if d.y >= d.z {
            1
        } else {
            2
        }];
        write!(
            f,
            "point {} at ({}, {}, {}) lies {:.1} km in {axis} from the cloud's origin ({}, {}, {}); \
             the scorer holds one site, at most {} km across each way",
            self.index,
            self.point.x,
            self.point.y,
            self.point.z,
            d.max_element() / 1e3,
            self.origin.x,
            self.origin.y,
            self.origin.z,
            scorer::cloud::REBASE_M / 1e3
        )
    }
}

/// The voxel cloud the daemon would hold for these points, every statistic computed, keyed in
/// `frame` (a snapshot's own) or else as the daemon's cloud keys itself: at the first point, with
/// its x axis from there towards the points' centroid (a file has no vehicle heading; this one
/// turns with the points, so the same cloud under any yaw gives the same voxels). Also returns
/// the frame.
pub fn voxelise(
    points: &[DVec3],
    p: &Params,
    frame: Option<LocalFrame>,
) -> Result<(Vec<CloudPoint>, bool, LocalFrame), TooWide> {
    let mut c = VoxelCloud::new(&p.cloud, &p.detect);
    let frame = frame
        .or_else(|| {
            let first = points.iter().copied().find(|q| q.is_finite())?;
            let heading = LocalFrame::heading_of(points, p.cloud.voxel_m);
            Some(LocalFrame::placing(
                first,
                DVec3::splat(0.5 * p.cloud.voxel_m),
                heading,
            ))
        })
        .unwrap_or_default();
    c.set_frame(frame);
    // The cloud would start over at a point too far away; a file is one site, so say which.
    let reach = scorer::cloud::REBASE_M.min(f64::from(1u32 << 19) * p.cloud.voxel_m);
    if let Some((index, q)) = points
        .iter()
        .enumerate()
        .find(|(_, q)| q.is_finite() && (**q - frame.origin).abs().max_element() > reach)
    {
        return Err(TooWide {
            index,
            point: *q,
            origin: frame.origin,
        });
    }
    for q in points {
        c.insert(*q, 0);
    }
    c.end_line();
    c.flush();
    Ok((c.points(), c.is_full(), frame))
}

/// Scores raw points: finds the candidates, or scores the given poses (world x, y, heading rad).
/// `frame`: the cloud's own (a daemon snapshot's), else as [`voxelise`] makes one. `detail`:
/// [`Detail::All`] measures every quantity at every candidate; [`Detail::Ranking`] measures what
/// the ranking weighs at every candidate and completes only the top K, which rank and measure the
/// same either way (given poses are always measured in full).
pub fn score(
    raw: &[DVec3],
    params: &Params,
    at: Option<&[(DVec2, f64)]>,
    frame: Option<LocalFrame>,
    detail: Detail,
) -> Result<Scored, TooWide> {
    let (points, truncated, local) = voxelise(raw, params, frame)?;
    let (result, top) = match at {
        Some(poses) => {
            let r = score_poses(&points, local, params, poses);
            let top = ranking(&r.candidates);
            (r, top)
        }
        None => {
            let mut r = score_cloud(&points, local, params, None, detail);
            let top: Vec<usize> = (0..r.candidates.len().min(params.top_k)).collect();
            let surfaces = &r.surfaces;
            let completed = scorer::parallel::map_costly(
                &r.candidates[..top.len()],
                |c: &scorer::pipeline::Candidate| {
                    let mut c = *c;
                    complete(surfaces, &mut c, params);
                    c
                },
            );
            r.candidates[..top.len()].copy_from_slice(&completed);
            (r, top)
        }
    };
    Ok(Scored {
        points,
        local,
        result,
        top,
        truncated,
    })
}
