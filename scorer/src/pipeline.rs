//! One sweep's cloud in, ranked attack poses out: what is left at the end of a sweep once the
//! per-point statistics are known (the daemon computes those as lines arrive; `pile-eval` all at
//! once, through the same [`VoxelCloud`](crate::cloud::VoxelCloud)).
//!
//! 1. classes against the vertical (II-B);
//! 2. MLESAC on the ground points and the ground frame (II-C);
//! 3. classes again against the ground's normal (tilted sites);
//! 4. RBNN clusters of the pile-like points, small ones dropped;
//! 5. the surfaces (TIN, columns, a point index);
//! 6. foot points of the piles and their headings (III);
//! 7. the quantities at every pose;
//! 8. the score.
//!
//! Everything runs in a canonical order (points by voxel key, feet by grid cell), so the same points
//! give the same candidates bit for bit.

use crate::cloud::{CloudPoint, KeyMap, pack, unpack};
use crate::cluster::rbnn;
use crate::features::{Class, classify};
use crate::frame::LocalFrame;
use crate::geometry::Rigid;
use crate::ground::{GroundFit, GroundFrame, fit_ground};
use crate::near::NearPiles;
use crate::params::{Method, Params};
use crate::quantities::{buckets, column_moments, fill, quadric, three_part, trajectory, two_part};
use crate::ranking::{Quantities, VehicleAt, drive_cost, score};
use crate::repose::{BRIDGE_CELLS, Envelope, corroborated, repose_deg, unseen_cells};
use crate::surface::{AttackFrame, Columns, Tin};
use glam::{DVec2, DVec3};
use std::time::Instant;

/// One attack pose and what was measured there.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Candidate {
    /// The attack point on the ground, world frame, m.
    pub position: DVec3,
    /// The same in the ground frame (z = 0 on the ground plane).
    pub position_ground: DVec3,
    /// Heading into the pile, rad, world frame (0 = +x, towards +y positive).
    pub heading: f64,
    /// Heading in the ground frame, rad.
    pub heading_ground: f64,
    /// Offset from the foot's normal, degrees.
    pub offset_deg: f64,
    /// The foot point it was made from (index into the sweep's foot list), or the `--at` row.
    pub foot: usize,
    /// The quantities.
    pub q: Quantities,
    /// Ranking score (higher is better); live, averaged over the sweeps the place was seen in
    /// (`scorer::smoothing`).
    pub score: f64,
    /// This sweep's own score (what `pile-eval` gives for the same cloud).
    pub sweep_score: f64,
    /// Every quantity is measured (else only those the weighted methods need, and A's coverage).
    pub complete: bool,
}

/// How much to measure at each pose.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Detail {
    /// Every quantity at every pose (`pile-eval`).
    All,
    /// What the ranking needs at every pose; [`complete`] fills in the rest where wanted (the
    /// daemon, for the poses it publishes).
    Ranking,
}

/// Milliseconds per stage.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StageTimes {
    /// Classes against the vertical.
    pub classify_ms: f64,
    /// MLESAC and the re-classification.
    pub ground_ms: f64,
    /// RBNN.
    pub cluster_ms: f64,
    /// TIN, columns and the point index.
    pub surface_ms: f64,
    /// Feet, quantities and scores.
    pub candidates_ms: f64,
    /// All of them.
    pub total_ms: f64,
}

/// The outcome of one sweep (or one cloud file).
#[derive(Debug, Clone)]
pub struct SweepResult {
    /// The MLESAC fit (`None`: too few ground points; the frame is then level at z = 0).
    pub ground: Option<GroundFit>,
    /// World ↔ ground frame.
    pub frame: GroundFrame,
    /// Each input point's class.
    pub classes: Vec<Class>,
    /// Each input point's pile cluster.
    pub clusters: Vec<Option<u32>>,
    /// Points per class, in [`Class::ALL`] order.
    pub counts: [usize; 6],
    /// Pile clusters kept.
    pub piles: usize,
    /// Pile volume above the ground plane, m³.
    pub pile_volume: f64,
    /// Foot points found.
    pub feet: usize,
    /// Candidates, best first (or in the asked order for [`score_poses`]).
    pub candidates: Vec<Candidate>,
    /// Stage times.
    pub times: StageTimes,
    /// The surfaces the candidates were measured on (to [`complete`] them).
    pub surfaces: Surfaces,
}

/// What the quantities are measured on: the cloud in the ground frame and its surfaces.
#[derive(Clone, Default)]
pub struct Surfaces {
    /// Ground-frame positions.
    g: Vec<DVec3>,
    tin: Tin,
    cols: Columns,
    /// Non-wall points by 2D cell, for the quadric's patches.
    index: KeyMap<Vec<u32>>,
    index_cell: f64,
    /// The piles' volume, their hidden backs filled at repose, m³.
    volume: f64,
}

impl std::fmt::Debug for Surfaces {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "Surfaces {{ {} points, {} triangles }}",
            self.g.len(),
            self.tin.len()
        )
    }
}

/// The classified, clustered cloud and its surfaces (stages 1–5).
pub struct Prepared {
    /// World ↔ ground.
    pub frame: GroundFrame,
    /// The MLESAC fit.
    pub ground: Option<GroundFit>,
    /// Each point's class.
    pub classes: Vec<Class>,
    /// Each point's pile cluster.
    pub clusters: Vec<Option<u32>>,
    /// Pile clusters kept.
    pub piles: usize,
    /// The surfaces.
    pub surfaces: Surfaces,
}

/// Milliseconds since `t`.
fn ms(t: Instant) -> f64 {
    millis(t.elapsed())
}

fn millis(d: std::time::Duration) -> f64 {
    d.as_secs_f64() * 1e3
}

fn cell2(p: DVec2, inv: f64) -> Option<u64> {
    pack([(p.x * inv).floor() as i64, (p.y * inv).floor() as i64, 0])
}

/// Classes, ground, clusters and surfaces of a cloud (stages 1–5), every grid anchored in the
/// `local` frame (the cloud's own, which follows the data), so that nothing depends on where the
/// world's origin is or which way its axes point.
pub fn prepare(
    points: &[CloudPoint],
    local: LocalFrame,
    params: &Params,
    times: &mut StageTimes,
) -> Prepared {
    let d = &params.detect;
    let t = Instant::now();
    let mut classes: Vec<Class> = points
        .iter()
        .map(|p| classify(p.feature.as_ref(), DVec3::Z, d))
        .collect();
    times.classify_ms = ms(t);

    let t = Instant::now();
    let ground_pts: Vec<DVec3> = points
        .iter()
        .zip(&classes)
        .filter(|(_, c)| **c == Class::Ground)
        .map(|(p, _)| local.to_local(p.position))
        .collect();
    // Fitted in the local frame; the fit's plane is reported in the world frame.
    let ground = fit_ground(&ground_pts, &params.ground, d.ground_max_deg);
    let frame = ground.map_or_else(
        || GroundFrame::level_at(local),
        |g| GroundFrame::at(g.plane, local),
    );
    let ground = ground.map(|g| GroundFit {
        plane: frame.plane,
        ..g
    });
    if ground.is_some() {
        // Inclinations against the ground's own normal, so a tilted site classifies as a level one.
        let up = frame.plane.normal;
        for (c, p) in classes.iter_mut().zip(points) {
            *c = classify(p.feature.as_ref(), up, d);
        }
    }
    times.ground_ms = ms(t);

    let t = Instant::now();
    let pile_idx: Vec<usize> = (0..points.len())
        .filter(|&i| classes[i] == Class::Pile)
        .collect();
    let pile_pts: Vec<DVec3> = pile_idx.iter().map(|&i| points[i].position).collect();
    let (mut labels, mut sizes) = rbnn(&pile_pts, d.cluster_radius_m, d.min_cluster_points);
    // Ramps out of the clusters (slope and shape), then what is left clustered again.
    if d.ramp_max_deg > d.ground_max_deg {
        let in_local: Vec<DVec3> = pile_pts.iter().map(|p| local.to_local(*p)).collect();
        let mut members: Vec<Vec<usize>> = vec![Vec::new(); sizes.len()];
        for (k, l) in labels.iter().enumerate() {
            if let Some(l) = l {
                members[*l as usize].push(k);
            }
        }
        let mut ramp = vec![false; pile_pts.len()];
        for m in &members {
            let pts: Vec<DVec3> = m.iter().map(|&k| in_local[k]).collect();
            for i in crate::ramp::ramps_in(&pts, frame.local_plane().normal, d) {
                ramp[m[i]] = true;
            }
        }
        if ramp.iter().any(|r| *r) {
            let keep: Vec<usize> = (0..pile_pts.len()).filter(|&k| !ramp[k]).collect();
            let kept: Vec<DVec3> = keep.iter().map(|&k| pile_pts[k]).collect();
            let (l2, s2) = rbnn(&kept, d.cluster_radius_m, d.min_cluster_points);
            labels = vec![None; pile_pts.len()];
            for (j, &k) in keep.iter().enumerate() {
                labels[k] = l2[j];
            }
            for (k, &i) in pile_idx.iter().enumerate() {
                if ramp[k] {
                    classes[i] = Class::Ramp;
                }
            }
            sizes = s2;
        }
    }
    let mut clusters = vec![None; points.len()];
    for (k, &i) in pile_idx.iter().enumerate() {
        match labels[k] {
            Some(l) => clusters[i] = Some(l),
            None if classes[i] == Class::Ramp => {}
            None => classes[i] = Class::Fragment,
        }
    }
    faces_join_piles(points, &mut classes, &mut clusters, d.cluster_radius_m);
    let g: Vec<DVec3> = crate::parallel::map(points, |p| frame.to_ground(p.position));
    // How far above the ground plane a level point is pile (a flat top, a toe), not ground noise.
    let lift = 5.0 * params.ground.sigma_m;
    if ground.is_some() {
        let heights: Vec<f64> = g.iter().map(|p| p.z).collect();
        toes_join_piles(
            points,
            &heights,
            &mut classes,
            &mut clusters,
            TOE_SIGMAS * params.ground.sigma_m,
            d.cluster_radius_m,
        );
    }
    times.cluster_ms = ms(t);

    let t = Instant::now();
    // The surface. Heights: every point among pile points at its own (pile points, and the ones
    // the PCA could not class or saw as level: a cone's apex, the crease of a hollow, a flat top,
    // unless a level one lies within 5σ of the ground); walls and everything away from the piles
    // at 0, so only pile material counts. "Among pile
    // points" is the columns holding pile points, grown by one column, and the columns they
    // enclose (a flat top is level, so it holds no pile points of its own).
    let b = &params.bucket;
    let mask_inv = 1.0 / b.column_m;
    let mask = pile_columns(&classes, &g, mask_inv);
    // Every bucket region of a pose at the piles' feet lies within this of the piles: a foot is
    // at most MAX_SLIDE_M out from the pile point it slid down from, and a region reaches a bucket's
    // length plus half its width from its foot. Measured as a distance, not as a box aligned
    // with the world's axes: the surface (and the hull it bridges occlusions with) must not
    // depend on which way those point.
    let margin = MAX_SLIDE_M + b.length_m + b.width_m / 2.0 + b.column_m;
    let near = NearPiles::new(classes.iter().map(|c| *c == Class::Pile), &g, margin);
    let mut surface = Vec::new();
    // One vertex per TIN cell (the mean of its points): fine on the piles, coarse on the flat
    // ground around them, whose height is 0 anyway.
    let (fine, coarse) = (1.0 / b.tin_cell_m, 0.25 / b.tin_cell_m);
    let mut thin_fine: KeyMap<(DVec3, u32)> = KeyMap::default();
    let mut thin_coarse: KeyMap<(DVec3, u32)> = KeyMap::default();
    let within: Vec<bool> = crate::parallel::map(&g, |p| near.contains(p.truncate()));
    {
        for (i, p) in g.iter().enumerate() {
            let xy = p.truncate();
            // A point with too few neighbours even within the widened radius is alone in the
            // air: a dust grain's or a rain drop's echo, not a surface.
            if !within[i] || points[i].feature.is_none() {
                continue;
            }
            let on_pile = cell2(xy, mask_inv).is_some_and(|k| mask.contains_key(&k));
            let h = match classes[i] {
                _ if !on_pile => 0.0,
                Class::Wall | Class::Ramp => 0.0,
                // Level points at the foot are ground: their noise is no material. Above it they
                // are a flat top or an apex.
                Class::Ground if p.z < lift => 0.0,
                _ => p.z.max(0.0),
            };
            let q = DVec3::new(p.x, p.y, h);
            surface.push(q);
            if !b.tin_ground && classes[i] != Class::Pile {
                continue; // the paper's way: the pile's own points alone
            }
            let (map, inv) = if on_pile {
                (&mut thin_fine, fine)
            } else {
                (&mut thin_coarse, coarse)
            };
            if let Some(k) = cell2(xy, inv) {
                let e = map.entry(k).or_insert((DVec3::ZERO, 0));
                e.0 += q;
                e.1 += 1;
            }
        }
    }
    let mut cells: Vec<(u64, bool, DVec3)> = thin_fine
        .iter()
        .map(|(k, (s, n))| (*k, false, *s / f64::from(*n)))
        .chain(
            thin_coarse
                .into_iter()
                .map(|(k, (s, n))| (k, true, s / f64::from(n))),
        )
        .collect();
    cells.sort_unstable_by_key(|c| (c.1, c.0));
    let (lo, hi) = cells.iter().fold(
        (DVec2::splat(f64::INFINITY), DVec2::splat(f64::NEG_INFINITY)),
        |(lo, hi), c| (lo.min(c.2.truncate()), hi.max(c.2.truncate())),
    );
    let max_edge = if b.tin_max_edge_m > 0.0 {
        b.tin_max_edge_m
    } else {
        f64::INFINITY
    };
    let vertices: Vec<DVec3> = cells.into_iter().map(|c| c.2).collect();
    // The triangulation is the longest of these; what else the surface needs does not depend
    // on it and is built beside it.
    let index_cell = 0.5;
    let (tin, (cols, unseen, index)) = crate::parallel::join(
        || Tin::build_with_holes(vertices, 2.5 * b.tin_cell_m, max_edge),
        || {
            let cols = Columns::build_at(&surface, b.column_m, DVec2::from(b.column_origin_m));
            let unseen = if b.tin_ground && b.unseen_at_repose {
                unseen_back(
                    (lo, hi),
                    points,
                    &classes,
                    &clusters,
                    &frame,
                    &g,
                    &thin_fine,
                    fine,
                    coarse,
                    &params.detect,
                )
            } else {
                Vec::new()
            };
            // The quadric's patches lie at the piles' feet: index the points near the piles only.
            let mut index: KeyMap<Vec<u32>> = KeyMap::default();
            for (i, p) in g.iter().enumerate() {
                // Not a lone echo in mid-air either (no neighbourhood): it would bend the quadric.
                if classes[i] != Class::Wall
                    && within[i]
                    && points[i].feature.is_some()
                    && let Some(k) = cell2(p.truncate(), 1.0 / index_cell)
                {
                    index.entry(k).or_default().push(i as u32);
                }
            }
            (cols, unseen, index)
        },
    );
    // The pile's volume counts its hidden back at repose: on each unseen cell the envelope
    // replaces the TIN's bridge. The quantities at a pose are measured on the TIN alone (bridged
    // across what was not seen, as the paper's is).
    let cell_area = (1.0 / coarse).powi(2);
    let bridge = BRIDGE_CELLS / coarse;
    let volume = tin.total_volume()
        + unseen
            .iter()
            .filter_map(|q| match tin.height_and_span_at(q.truncate()) {
                None => Some(q.z),
                Some((h, span)) if span > bridge => Some(q.z - h),
                Some(_) => None,
            })
            .sum::<f64>()
            * cell_area;
    times.surface_ms = ms(t);
    Prepared {
        frame,
        ground,
        classes,
        clusters,
        piles: sizes.len(),
        surfaces: Surfaces {
            g,
            tin,
            cols,
            index,
            index_cell,
            volume,
        },
    }
}

/// Vertices for the ground near the piles that no point reached (`scorer::repose`), on the coarse
/// TIN grid (`inv` cells per m): the seen pile surface's repose envelope, at the median slope of
/// the pile points.
#[allow(clippy::too_many_arguments)]
fn unseen_back(
    within: (DVec2, DVec2),
    points: &[CloudPoint],
    classes: &[Class],
    clusters: &[Option<u32>],
    frame: &GroundFrame,
    g: &[DVec3],
    fine: &KeyMap<(DVec3, u32)>,
    fine_inv: f64,
    inv: f64,
    detect: &crate::params::DetectParams,
) -> Vec<DVec3> {
    let slopes: Vec<f64> = (0..points.len())
        .filter(|&i| classes[i] == Class::Pile && clusters[i].is_some())
        .filter_map(|i| points[i].feature)
        .map(|f| {
            let n = frame.dir_to_ground(DVec3::from(f.normal.map(f64::from)));
            n.z.abs().min(1.0).acos().to_degrees()
        })
        .collect();
    let Some(beta) = repose_deg(slopes, detect.ground_max_deg, detect.pile_max_deg) else {
        return Vec::new();
    };
    let means: KeyMap<DVec3> = fine
        .iter()
        .map(|(k, (s, n))| (*k, *s / f64::from(*n)))
        .collect();
    let envelope = Envelope::new(corroborated(&means, beta, 1.0 / fine_inv), beta);
    let mut seen: KeyMap<()> = KeyMap::default();
    for (p, q) in points.iter().zip(g) {
        if p.feature.is_some()
            && let Some(k) = cell2(q.truncate(), inv)
        {
            seen.insert(k, ());
        }
    }
    unseen_cells(&envelope, &seen, 1.0 / inv, within)
}

/// The faces a bucket leaves are pile: a group of wall points (steeper than `pile-max-deg`,
/// connected within `radius`) that touches a pile cluster and no ramp becomes part of that cluster
/// (the one it touches most), so a scooped face counts in the surface, the volume and D's patch.
/// Walls that touch no pile (a box, a machine) or a ramp (its side walls) stay walls.
fn faces_join_piles(
    points: &[CloudPoint],
    classes: &mut [Class],
    clusters: &mut [Option<u32>],
    radius: f64,
) {
    let walls: Vec<usize> = (0..points.len())
        .filter(|&i| classes[i] == Class::Wall)
        .collect();
    join_piles(points, &walls, classes, clusters, radius);
}

/// A spread toe is pile: level points (classed ground by their normal) standing more than `lift`
/// above the ground plane, in a group (connected within `radius`) that touches a pile cluster and
/// no ramp, join that cluster. A toe's apron at 10° is as level as a drivable floor, but it is
/// material on the ground, and the pile's foot is where it ends. (A drivable ramp beside a pile
/// touches no pile cluster, or is a ramp; raised ground noise is under `lift`.)
fn toes_join_piles(
    points: &[CloudPoint],
    heights: &[f64],
    classes: &mut [Class],
    clusters: &mut [Option<u32>],
    lift: f64,
    radius: f64,
) {
    let raised: Vec<usize> = (0..points.len())
        .filter(|&i| classes[i] == Class::Ground && heights[i] > lift)
        .collect();
    join_piles(points, &raised, classes, clusters, radius);
}

/// The points `members` (walls, or raised level points) join the pile cluster their group
/// (connected within `radius`) touches most, unless the group touches a ramp.
fn join_piles(
    points: &[CloudPoint],
    walls: &[usize],
    classes: &mut [Class],
    clusters: &mut [Option<u32>],
    radius: f64,
) {
    if walls.is_empty() || clusters.iter().all(Option::is_none) {
        return;
    }
    let wall_pts: Vec<DVec3> = walls.iter().map(|&i| points[i].position).collect();
    let (labels, sizes) = rbnn(&wall_pts, radius, 1);
    // What each wall point touches: pile points (by cluster) and ramp points, within `radius`.
    let origin = wall_pts[0];
    let inv = 1.0 / radius;
    let cell = |p: DVec3| {
        let q = (p - origin) * inv;
        [q.x.floor() as i64, q.y.floor() as i64, q.z.floor() as i64]
    };
    let mut near: KeyMap<Vec<u32>> = KeyMap::default();
    for (i, c) in classes.iter().enumerate() {
        if ((*c == Class::Pile && clusters[i].is_some()) || *c == Class::Ramp)
            && let Some(k) = pack(cell(points[i].position))
        {
            near.entry(k).or_default().push(i as u32);
        }
    }
    // Per wall group: touches per pile cluster, and whether it touches a ramp.
    let mut touches: Vec<KeyMap<u32>> = vec![KeyMap::default(); sizes.len()];
    let mut ramp = vec![false; sizes.len()];
    let r2 = radius * radius;
    for (w, p) in wall_pts.iter().enumerate() {
        let Some(g) = labels[w] else { continue };
        let [x, y, z] = cell(*p);
        for dx in -1..=1 {
            for dy in -1..=1 {
                for dz in -1..=1 {
                    let Some(list) = pack([x + dx, y + dy, z + dz]).and_then(|k| near.get(&k))
                    else {
                        continue;
                    };
                    for &j in list {
                        let j = j as usize;
                        if (points[j].position - *p).length_squared() > r2 {
                            continue;
                        }
                        match clusters[j] {
                            Some(c) if classes[j] == Class::Pile => {
                                *touches[g as usize].entry(u64::from(c)).or_insert(0) += 1;
                            }
                            _ => ramp[g as usize] = true,
                        }
                    }
                }
            }
        }
    }
    let joins: Vec<Option<u32>> = touches
        .iter()
        .zip(&ramp)
        .map(|(t, r)| {
            if *r {
                return None;
            }
            t.iter()
                .max_by_key(|(c, n)| (**n, std::cmp::Reverse(**c)))
                .map(|(c, _)| *c as u32)
        })
        .collect();
    for (w, &i) in walls.iter().enumerate() {
        if let Some(c) = labels[w].and_then(|g| joins[g as usize]) {
            classes[i] = Class::Pile;
            clusters[i] = Some(c);
        }
    }
}

/// The columns (edge 1/`inv`, ground frame) holding pile points, grown by one column each way,
/// with the columns they enclose.
fn pile_columns(classes: &[Class], g: &[DVec3], inv: f64) -> KeyMap<()> {
    let mut mask: KeyMap<()> = KeyMap::default();
    for (c, p) in classes.iter().zip(g) {
        if *c == Class::Pile {
            let xy = p.truncate();
            let (x, y) = ((xy.x * inv).floor() as i64, (xy.y * inv).floor() as i64);
            for dx in -1..=1 {
                for dy in -1..=1 {
                    if let Some(k) = pack([x + dx, y + dy, 0]) {
                        mask.insert(k, ());
                    }
                }
            }
        }
    }
    fill_enclosed(&mut mask);
    mask
}

/// Adds to `mask` the columns it encloses: those no path of 4-connected free columns joins to the
/// outside of the bounding box of their 8-connected group of mask columns. Each group is filled
/// within its own box, so piles kilometres apart cost no more than each on its own.
fn fill_enclosed(mask: &mut KeyMap<()>) {
    let mut keys: Vec<u64> = mask.keys().copied().collect();
    keys.sort_unstable();
    let mut seen: KeyMap<()> = KeyMap::default();
    let mut added = Vec::new();
    for &start in &keys {
        if seen.insert(start, ()).is_some() {
            continue;
        }
        // One 8-connected group of mask columns.
        let mut group = vec![unpack(start)];
        let mut stack = vec![unpack(start)];
        while let Some([x, y, _]) = stack.pop() {
            for dx in -1..=1 {
                for dy in -1..=1 {
                    if let Some(k) = pack([x + dx, y + dy, 0])
                        && mask.contains_key(&k)
                        && seen.insert(k, ()).is_none()
                    {
                        group.push(unpack(k));
                        stack.push(unpack(k));
                    }
                }
            }
        }
        fill_group(&group, &mut added);
    }
    for c in added {
        if let Some(k) = pack(c) {
            mask.insert(k, ());
        }
    }
}

/// The columns a group of mask columns encloses (appended to `out`).
fn fill_group(cols: &[[i64; 3]], out: &mut Vec<[i64; 3]>) {
    let Some(first) = cols.first() else { return };
    let (mut lo, mut hi) = ((first[0], first[1]), (first[0], first[1]));
    for c in cols {
        lo = (lo.0.min(c[0]), lo.1.min(c[1]));
        hi = (hi.0.max(c[0]), hi.1.max(c[1]));
    }
    // A free border one column wide round the box: the outside, where the flood starts.
    let (x0, y0) = (lo.0 - 1, lo.1 - 1);
    let (w, h) = ((hi.0 - lo.0 + 3) as usize, (hi.1 - lo.1 + 3) as usize);
    let mut blocked = vec![false; w * h];
    for c in cols {
        blocked[(c[1] - y0) as usize * w + (c[0] - x0) as usize] = true;
    }
    let mut outside = vec![false; w * h];
    let mut stack = vec![0usize];
    outside[0] = true;
    while let Some(i) = stack.pop() {
        let (x, y) = (i % w, i / w);
        let next = [
            (x > 0).then(|| i - 1),
            (x + 1 < w).then(|| i + 1),
            (y > 0).then(|| i - w),
            (y + 1 < h).then(|| i + w),
        ];
        for n in next.into_iter().flatten() {
            if !blocked[n] && !outside[n] {
                outside[n] = true;
                stack.push(n);
            }
        }
    }
    for (i, (&b, &o)) in blocked.iter().zip(&outside).enumerate() {
        if !b && !o {
            out.push([x0 + (i % w) as i64, y0 + (i / w) as i64, 0]);
        }
    }
}

/// A level point this many ground σ above the ground plane, in a group that touches a pile, is
/// the pile's toe: low enough to follow a 10° apron to within a quarter metre of its edge, and
/// a group of raised ground noise this high (1 point in 40) does not connect to a pile.
const TOE_SIGMAS: f64 = 2.0;

/// How far a foot point may lie from the pile point it slid down from, m.
pub const MAX_SLIDE_M: f64 = 2.0;

/// Whether the surface from `at` (height `z`) along `out` falls as a straight slope to 0 at
/// `slide`: at every quarter metre on the way the TIN is within `tol` (or a quarter of the
/// height the line has there) of that line.
fn keeps_slope(tin: &Tin, at: DVec2, out: DVec2, z: f64, slide: f64, tol: f64) -> bool {
    let steps = (slide / 0.25).ceil() as usize;
    (1..steps).all(|k| {
        let s = k as f64 * slide / steps as f64;
        let line = z * (1.0 - s / slide);
        tin.height_at(at + out * s)
            .is_none_or(|h| (h - line).abs() <= tol.max(0.25 * line))
    })
}

/// A foot point: where a pile meets the ground, and which way is into the pile.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Foot {
    /// Ground-frame xy.
    pub at: DVec2,
    /// Heading into the pile, rad, ground frame.
    pub heading: f64,
}

/// The piles' foot points, one per cell of the candidate grid, in cell order (stage 6).
pub fn feet(prep: &Prepared, points: &[CloudPoint], params: &Params) -> Vec<Foot> {
    let k = &params.candidates;
    let lift = 5.0 * params.ground.sigma_m;
    let inv = 1.0 / k.spacing_m;
    // Per cell of a fixed grid: Σ foot positions, Σ horizontal normals, count.
    let mut cells: KeyMap<(DVec2, DVec2, u32)> = KeyMap::default();
    // Each cluster's xy centroid: a near-vertical face's normal has no "up" to tell its outside by,
    // so it is turned away from its pile's centre.
    let mut centres = vec![(DVec2::ZERO, 0u32); prep.piles];
    for (c, g) in prep.clusters.iter().zip(&prep.surfaces.g) {
        if let Some(e) = c.and_then(|c| centres.get_mut(c as usize)) {
            e.0 += g.truncate();
            e.1 += 1;
        }
    }
    for (i, p) in points.iter().enumerate() {
        if prep.classes[i] != Class::Pile || prep.surfaces.g[i].z >= k.border_height_m {
            continue;
        }
        let Some(f) = p.feature else { continue };
        let n = prep.frame.dir_to_ground(f.normal());
        let mut h = n.truncate();
        let mut nz = n.z;
        if nz.abs() < 0.5
            && let Some((sum, count)) = prep.clusters[i].and_then(|c| centres.get(c as usize))
        {
            let away = prep.surfaces.g[i].truncate() - *sum / f64::from((*count).max(1));
            if h.dot(away) < 0.0 {
                h = -h;
            }
            nz = nz.abs().max(1e-6);
        }
        if h.length() < 0.05 || nz <= 0.0 {
            continue; // level: no flank to face
        }
        let n = h.extend(nz);
        // Slide down the local slope to where it meets the ground: at most a metre, or up to
        // MAX_SLIDE_M where the surface on the way keeps to that slope (a spread toe's apron at
        // 10° reaches 2 m from where it is 0.35 m high; a gentle patch on a rough flank does
        // not carry its slope down to the ground, and its point slides a metre at most).
        let tan_beta = h.length() / n.z;
        let out = h.normalize();
        let (at, z) = (prep.surfaces.g[i].truncate(), prep.surfaces.g[i].z.max(0.0));
        let mut slide = (z / tan_beta).min(MAX_SLIDE_M);
        if slide > 1.0 && !keeps_slope(&prep.surfaces.tin, at, out, z, slide, lift) {
            slide = 1.0;
        }
        let foot = at + out * slide;
        // Where it lands must be ground, not more of the pile (a flank's point above a spread
        // toe slides onto the toe, and the foot is where the toe ends). Not asked of a steep
        // face: it stands on its foot, and the TIN cell there straddles face and floor.
        if nz >= 0.5
            && prep
                .surfaces
                .tin
                .height_at(foot)
                .is_some_and(|h| h > TOE_SIGMAS * params.ground.sigma_m)
        {
            continue;
        }
        if let Some(c) = cell2(foot, inv) {
            let e = cells.entry(c).or_insert((DVec2::ZERO, DVec2::ZERO, 0));
            e.0 += foot;
            e.1 += h;
            e.2 += 1;
        }
    }
    let mut keys: Vec<u64> = cells.keys().copied().collect();
    keys.sort_unstable();
    if keys.len() > k.max_foot_points {
        let step = keys.len() as f64 / k.max_foot_points as f64;
        keys = (0..k.max_foot_points)
            .map(|i| keys[(i as f64 * step) as usize])
            .collect();
    }
    keys.iter()
        .filter_map(|&c| {
            let (sum, _, n) = cells[&c];
            let [x, y, _] = unpack(c);
            // The border's normal from the cell and its eight neighbours.
            let mut out = DVec2::ZERO;
            for dx in -1..=1 {
                for dy in -1..=1 {
                    if let Some(e) = pack([x + dx, y + dy, 0]).and_then(|k| cells.get(&k)) {
                        out += e.1;
                    }
                }
            }
            let into = -out.try_normalize()?;
            Some(Foot {
                at: sum / f64::from(n),
                heading: into.y.atan2(into.x),
            })
        })
        .collect()
}

impl Surfaces {
    /// The triangulated surface (B, C, volume).
    pub fn tin(&self) -> &Tin {
        &self.tin
    }

    /// The column model (A).
    pub fn columns(&self) -> &Columns {
        &self.cols
    }

    /// The points (ground frame, walls left out) inside the bucket trajectory of `f` (D's patch).
    pub fn patch(&self, f: &AttackFrame, b: &crate::params::BucketParams, out: &mut Vec<DVec3>) {
        out.clear();
        let traj = trajectory(b);
        let (lo, hi) = f.bbox(&traj);
        let inv = 1.0 / self.index_cell;
        for x in (lo.x * inv).floor() as i64..=(hi.x * inv).floor() as i64 {
            for y in (lo.y * inv).floor() as i64..=(hi.y * inv).floor() as i64 {
                let Some(members) = pack([x, y, 0]).and_then(|k| self.index.get(&k)) else {
                    continue;
                };
                for &i in members {
                    let p = self.g[i as usize];
                    let l = f.local(p);
                    if traj.contains(l.x, l.y) {
                        out.push(p);
                    }
                }
            }
        }
    }
}

/// Every quantity at one pose (stage 7).
pub fn measure(s: &Surfaces, f: &AttackFrame, params: &Params) -> Quantities {
    measure_some(s, f, params, None)
}

/// The quantities of the methods `only` weighs (all when `None`), and A's, which give the coverage.
fn measure_some(
    s: &Surfaces,
    f: &AttackFrame,
    params: &Params,
    only: Option<&crate::params::MethodWeights>,
) -> Quantities {
    let b = &params.bucket;
    let wants = |m: Method| {
        only.is_none_or(|w| w.of(m) > 0.0)
            || (m == Method::D && params.ranking.concave_weight > 0.0)
    };
    let cm = column_moments(&s.cols, f, b);
    let mut q = Quantities {
        ac: cm.clipped,
        ac_discrete: cm.discrete,
        discrete_heights: cm.discrete_heights,
        discrete_mean_lateral: cm.discrete_mean_lateral,
        coverage: cm.coverage,
        column_volume: cm.volume,
        ..Quantities::default()
    };
    // All three at once share one query of the TIN; a ranking that weighs some measures those.
    let (two, pass, three) = if wants(Method::B) && wants(Method::Fill) && wants(Method::C) {
        let (two, pass, three) = buckets(&s.tin, f, b, b.tin_cell_m);
        (Some(two), Some(pass), Some(three))
    } else {
        (
            wants(Method::B).then(|| two_part(&s.tin, f, b, b.tin_cell_m)),
            wants(Method::Fill).then(|| fill(&s.tin, f, b, b.tin_cell_m)),
            wants(Method::C).then(|| three_part(&s.tin, f, b)),
        )
    };
    if let Some(three) = three {
        q.cc = three.convexity();
        q.cs = three.sideload();
        q.c_side = three.side();
        q.volume = three.total();
    }
    if let Some(two) = two {
        q.bc = two.convexity();
        q.bs = two.sideload();
        q.b_side = two.side();
    }
    if let Some(pass) = pass {
        q.fill = pass.useful();
        q.fill_side = pass.side();
    }
    if wants(Method::D) {
        let mut patch = Vec::new();
        s.patch(f, b, &mut patch);
        if let Some(d) = quadric(&patch, f, b.depth_m.max(b.width_m)) {
            q.dc = d.convexity();
            q.ds = d.sideload();
            q.d_side = d.d;
            q.d_points = d.points;
        }
    }
    q
}

/// Measures every quantity of a candidate measured with [`Detail::Ranking`] (its score stays).
pub fn complete(s: &Surfaces, c: &mut Candidate, params: &Params) {
    if c.complete {
        return;
    }
    let f = AttackFrame::new(c.position_ground.truncate(), c.heading_ground);
    c.q = measure(s, &f, params);
    c.complete = true;
}

fn vehicle_in_ground(frame: &GroundFrame, v: &Rigid) -> VehicleAt {
    let p = frame.to_ground(v.translation);
    let dir = frame.dir_to_ground(v.rotation * DVec3::X);
    VehicleAt {
        position: p.truncate(),
        heading: dir.y.atan2(dir.x),
    }
}

#[allow(clippy::too_many_arguments)]
fn candidate(
    prep: &Prepared,
    at: DVec2,
    heading_ground: f64,
    offset_deg: f64,
    foot: usize,
    q: Quantities,
    s: f64,
    complete: bool,
) -> Candidate {
    let position_ground = DVec3::new(at.x, at.y, 0.0);
    let dir = prep
        .frame
        .dir_to_world(DVec3::new(heading_ground.cos(), heading_ground.sin(), 0.0));
    Candidate {
        position: prep.frame.to_world(position_ground),
        position_ground,
        heading: dir.y.atan2(dir.x),
        heading_ground,
        offset_deg,
        foot,
        q,
        score: s,
        sweep_score: s,
        complete,
    }
}

fn result(
    prep: Prepared,
    feet: usize,
    candidates: Vec<Candidate>,
    times: StageTimes,
) -> SweepResult {
    let mut counts = [0usize; 6];
    for c in &prep.classes {
        counts[*c as usize] += 1;
    }
    SweepResult {
        ground: prep.ground,
        frame: prep.frame,
        pile_volume: prep.surfaces.volume,
        classes: prep.classes,
        clusters: prep.clusters,
        counts,
        piles: prep.piles,
        feet,
        candidates,
        times,
        surfaces: prep.surfaces,
    }
}

/// Finds the piles in a cloud (points with their features) and ranks attack poses along their feet.
/// `local` anchors the ground frame and its grids (the cloud's own frame: see
/// [`VoxelCloud::frame`](crate::cloud::VoxelCloud::frame)); `vehicle` (vehicle → world) feeds
/// the driving cost.
pub fn score_cloud(
    points: &[CloudPoint],
    local: LocalFrame,
    params: &Params,
    vehicle: Option<&Rigid>,
    detail: Detail,
) -> SweepResult {
    crate::parallel::on_workers(|| score_cloud_here(points, local, params, vehicle, detail))
}

fn score_cloud_here(
    points: &[CloudPoint],
    local: LocalFrame,
    params: &Params,
    vehicle: Option<&Rigid>,
    detail: Detail,
) -> SweepResult {
    let start = Instant::now();
    let mut times = StageTimes::default();
    let prep = prepare(points, local, params, &mut times);
    let t = Instant::now();
    let feet = feet(&prep, points, params);
    let v = vehicle.map(|v| vehicle_in_ground(&prep.frame, v));
    let poses: Vec<(usize, DVec2, f64, f64)> = feet
        .iter()
        .enumerate()
        .flat_map(|(fi, foot)| {
            params
                .candidates
                .heading_offsets_deg
                .iter()
                .map(move |&off| (fi, foot.at, foot.heading + off.to_radians(), off))
        })
        .collect();
    let only = (detail == Detail::Ranking).then_some(&params.ranking.weights);
    let measured = |&(fi, at, heading, off): &(usize, DVec2, f64, f64)| {
        let f = AttackFrame::new(at, heading);
        let q = measure_some(&prep.surfaces, &f, params, only);
        if q.coverage < params.candidates.min_coverage {
            return None;
        }
        let drive = v.map(|v| drive_cost(&v, at, heading, &params.ranking));
        let s = score(&q, &params.bucket, &params.ranking, drive)?;
        Some(candidate(&prep, at, heading, off, fi, q, s, only.is_none()))
    };
    let mut out = crate::parallel::filter_map(&poses, measured);
    out.sort_by(best_first);
    times.candidates_ms = ms(t);
    times.total_ms = ms(start);
    result(prep, feet.len(), out, times)
}

/// Scores given attack poses (world x, y and heading in rad) instead of finding them: the
/// candidates come back in the given order, every one (an unmeasurable pose scores −∞).
pub fn score_poses(
    points: &[CloudPoint],
    local: LocalFrame,
    params: &Params,
    poses: &[(DVec2, f64)],
) -> SweepResult {
    let start = Instant::now();
    let mut times = StageTimes::default();
    let prep = prepare(points, local, params, &mut times);
    let t = Instant::now();
    let mut out = Vec::new();
    for (i, &(xy, heading)) in poses.iter().enumerate() {
        // The point of the ground plane below (x, y), and the heading in the ground frame.
        let g = prep.frame.below(xy);
        let d = prep
            .frame
            .dir_to_ground(DVec3::new(heading.cos(), heading.sin(), 0.0));
        let hg = d.y.atan2(d.x);
        let q = measure(&prep.surfaces, &AttackFrame::new(g, hg), params);
        let s = score(&q, &params.bucket, &params.ranking, None).unwrap_or(f64::NEG_INFINITY);
        out.push(candidate(&prep, g, hg, 0.0, i, q, s, true));
    }
    times.candidates_ms = ms(t);
    times.total_ms = ms(start);
    result(prep, 0, out, times)
}

/// Scores are ranked to this (absolute; scores are of order 0.01–1): closer ones are ties, broken
/// by foot and offset, whose order is the grid's (anchored at the cloud's origin), so the same
/// cloud anywhere in the world ranks the same even where rounding moves a score by 1e-15.
pub const SCORE_RESOLUTION: f64 = 1e-9;

fn rank_key(score: f64) -> f64 {
    (score / SCORE_RESOLUTION).round()
}

/// Best first: by score to [`SCORE_RESOLUTION`], ties in foot and offset order.
pub fn best_first(a: &Candidate, b: &Candidate) -> std::cmp::Ordering {
    rank_key(b.score)
        .total_cmp(&rank_key(a.score))
        .then(a.foot.cmp(&b.foot))
        .then(a.offset_deg.total_cmp(&b.offset_deg))
}

/// Indices of `candidates` best first.
pub fn ranking(candidates: &[Candidate]) -> Vec<usize> {
    let mut idx: Vec<usize> = (0..candidates.len()).collect();
    idx.sort_by(|&a, &b| {
        rank_key(candidates[b].score)
            .total_cmp(&rank_key(candidates[a].score))
            .then(a.cmp(&b))
    });
    idx
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stage_times_are_in_milliseconds() {
        assert_eq!(millis(std::time::Duration::from_micros(2500)), 2.5);
        assert_eq!(millis(std::time::Duration::from_secs(3)), 3000.0);
    }

    #[test]
    fn pile_columns_are_grown_by_one_column_each_way() {
        let g = [
            DVec3::new(1.2, -0.3, 0.4),
            DVec3::new(1.3, 0.6, 0.5),
            DVec3::new(-7.0, 4.0, 0.0),
        ];
        let classes = [Class::Pile, Class::Pile, Class::Ground];
        let mask = pile_columns(&classes, &g, 2.0);
        // Columns of 0.5 m: the points are in (2, −1) and (2, 1); grown, x 1..=3 and y −2..=2.
        let mut got: Vec<[i64; 3]> = mask.keys().map(|k| crate::cloud::unpack(*k)).collect();
        got.sort_unstable();
        let want: Vec<[i64; 3]> = (1..=3)
            .flat_map(|x| (-2..=2).map(move |y| [x, y, 0]))
            .collect();
        assert_eq!(got, want);
        let none = pile_columns(&[Class::Ground], &g[2..], 2.0);
        assert!(none.is_empty());
        // A ring of pile points (a flat-topped pile's flanks) encloses its top: all of it is in.
        let ring: Vec<DVec3> = (0..72)
            .map(|k| {
                let a = f64::from(k) * 5f64.to_radians();
                DVec3::new(10.0 + 4.0 * a.cos(), -3.0 + 4.0 * a.sin(), 1.0)
            })
            .collect();
        let mask = pile_columns(&vec![Class::Pile; ring.len()], &ring, 2.0);
        let has = |x: f64, y: f64| mask.contains_key(&cell2(DVec2::new(x, y), 2.0).unwrap());
        assert!(
            has(10.0, -3.0) && has(11.5, -2.0) && has(8.2, -4.1),
            "the top"
        );
        assert!(has(14.2, -3.0), "the ring grown");
        assert!(!has(15.2, -3.0) && !has(10.0, 2.2), "beyond it");
    }
    #[test]
    fn far_apart_groups_are_filled_each_in_its_own_box() {
        // Two rings of columns 4 km apart (8000 columns of 0.5 m): each hole is filled, and
        // nothing between them (a box round both would be 8000 × 3 columns, and at site scale
        // too large to allocate).
        let ring = |x0: i64| {
            let mut v = Vec::new();
            for dx in -1..=1 {
                for dy in -1..=1 {
                    if (dx, dy) != (0, 0) {
                        v.push([x0 + dx, dy, 0]);
                    }
                }
            }
            v
        };
        let mut mask: KeyMap<()> = KeyMap::default();
        for c in ring(0).into_iter().chain(ring(8000)) {
            mask.insert(pack(c).unwrap(), ());
        }
        fill_enclosed(&mut mask);
        assert_eq!(mask.len(), 18);
        assert!(mask.contains_key(&pack([0, 0, 0]).unwrap()));
        assert!(mask.contains_key(&pack([8000, 0, 0]).unwrap()));
        assert!(!mask.contains_key(&pack([4000, 0, 0]).unwrap()));
    }
}
