//! The ground no beam reached near a pile, filled with the least material a pile at rest must
//! have there.
//!
//! Seen from one side, a pile hides its back: a scanner below the apex never sees the ground
//! behind it. A TIN bridges that shadow with whatever lies at the edge of the points it was given,
//! so the pile's volume would depend on how far out the cloud was cropped (a cone of 83.8 m³ came
//! out at 67 m³ with one crop and 78 m³ with another). Granular material cannot stand steeper than
//! its angle of repose, so every seen point at height z stands on a cone of material spreading at
//! that angle: at a horizontal distance d the pile is at least z − d·tan β high. Where nothing was
//! seen, the surface is the upper envelope of those cones. It depends only on the seen points, not
//! on a crop, and on a pile whose unseen back is at repose (a dumped heap) it is that back.
//!
//! The pile's volume takes the envelope where nothing was seen instead of the triangulation's
//! bridge: for each empty cell that a triangle longer than [`BRIDGE_CELLS`] cells spans (or that
//! lies outside the triangulation), (envelope − bridge) × the cell's area is added to the TIN's
//! volume. The TIN itself, on which the quantities at a pose are measured, keeps its bridges.
//!
//! β is the median slope of the seen pile faces, so a pile steeper or shallower than the
//! configured bounds gets its own.
//!
//! Not modelled: a wall behind a pile (a bin) stops the material, but the envelope runs through it.

use crate::cloud::{KeyMap, pack, unpack};
use glam::{DVec2, DVec3};

/// A triangle with an edge longer than this many cells bridges a gap no beam reached (a seen
/// surface's triangles join neighbouring cells, and gaps between scan lines span a cell or two).
pub const BRIDGE_CELLS: f64 = 2.5;

/// The sources' bin edge, m: coarse enough that a query visits few bins, fine enough that a bin's
/// bound prunes most of them.
const BIN_M: f64 = 1.0;

/// Granular material stands at 25–45°; pile points shallower than this are an apron, a toe or a
/// rounded top, not a face at repose, and are left out of the angle's estimate.
pub const MIN_FACE_DEG: f64 = 20.0;

/// The angle of repose of the seen faces: the median slope (degrees from the ground's normal) of
/// the pile points steeper than [`MIN_FACE_DEG`] (of all of them if none is), clamped to
/// `[lo, hi]`; `None` without slopes. A heap with a spread toe is mostly apron at 10°: its faces
/// still stand at 34°, and its hidden back is filled at that, not at the apron's slope, which would
/// spread the top's material over ten times the area.
pub fn repose_deg(mut slopes_deg: Vec<f64>, lo: f64, hi: f64) -> Option<f64> {
    slopes_deg.retain(|s| s.is_finite());
    if slopes_deg.iter().any(|s| *s >= MIN_FACE_DEG) {
        slopes_deg.retain(|s| *s >= MIN_FACE_DEG);
    }
    if slopes_deg.is_empty() {
        return None;
    }
    let mid = slopes_deg.len() / 2;
    let (_, m, _) = slopes_deg.select_nth_unstable_by(mid, f64::total_cmp);
    Some(m.clamp(lo, hi))
}

/// How far a source may stand above the repose cones of the cells around it, m: a few times the
/// range noise, so a rough face keeps its points and a dust echo above the pile does not.
pub const SPIKE_SLACK_M: f64 = 0.05;

/// The surface's cells (keyed by [`pack`] on a `cell`-sized grid, each a mean vertex) that can
/// raise the envelope, each no higher than its eight neighbours allow: at most
/// [`SPIKE_SLACK_M`] above any neighbour's repose cone. One stray echo above a pile (a dust
/// grain, a bird) would otherwise stand a whole cone of material on the hidden back; a cell with
/// no neighbour is such an echo and is left out.
pub fn corroborated(cells: &KeyMap<DVec3>, repose_deg: f64, cell: f64) -> Vec<DVec3> {
    let tan = repose_deg.to_radians().tan();
    let mut out = Vec::with_capacity(cells.len());
    for (&k, s) in cells {
        let [i, j, _] = unpack(k);
        let mut bound = f64::INFINITY;
        for di in -1..=1 {
            for dj in -1..=1 {
                if (di, dj) == (0, 0) {
                    continue;
                }
                if let Some(n) = pack([i + di, j + dj, 0]).and_then(|k| cells.get(&k)) {
                    let d = (s.truncate() - n.truncate()).length().max(0.5 * cell);
                    bound = bound.min(n.z + d * tan + SPIKE_SLACK_M);
                }
            }
        }
        if bound.is_finite() {
            out.push(s.truncate().extend(s.z.min(bound)));
        }
    }
    out
}

/// The seen surface's high points, binned, to evaluate the envelope of their repose cones.
pub struct Envelope {
    /// Per bin: the highest source in it, and the sources.
    bins: Vec<(DVec2, DVec2, f64, Vec<DVec3>)>,
    tan: f64,
    top: f64,
    lo: DVec2,
    hi: DVec2,
}

impl Envelope {
    /// From the surface's vertices on the piles (ground frame, z the pile height) and the angle
    /// of repose, degrees.
    pub fn new(sources: impl IntoIterator<Item = DVec3>, repose_deg: f64) -> Self {
        let tan = repose_deg.to_radians().tan().max(1e-3);
        let mut map: KeyMap<Vec<DVec3>> = KeyMap::default();
        let inv = 1.0 / BIN_M;
        for s in sources {
            if !(s.z > 0.0 && s.is_finite()) {
                continue;
            }
            if let Some(k) = pack([(s.x * inv).floor() as i64, (s.y * inv).floor() as i64, 0]) {
                map.entry(k).or_default().push(s);
            }
        }
        let mut bins: Vec<_> = map
            .into_iter()
            .map(|(k, v)| {
                let [i, j, _] = unpack(k);
                let lo = DVec2::new(i as f64, j as f64) * BIN_M;
                let top = v.iter().map(|s| s.z).fold(0.0, f64::max);
                (lo, lo + DVec2::splat(BIN_M), top, v)
            })
            .collect();
        // Highest bins first: the envelope is found early and bounds the rest.
        bins.sort_by(|a, b| b.2.total_cmp(&a.2).then(a.0.x.total_cmp(&b.0.x)));
        let top = bins.first().map_or(0.0, |b| b.2);
        let (mut lo, mut hi) = (DVec2::splat(f64::INFINITY), DVec2::splat(f64::NEG_INFINITY));
        for b in &bins {
            lo = lo.min(b.0);
            hi = hi.max(b.1);
        }
        Envelope {
            bins,
            tan,
            top,
            lo,
            hi,
        }
    }

    /// Where the envelope can be above 0: the sources' box grown by the highest one's reach.
    pub fn support(&self) -> Option<(DVec2, DVec2)> {
        if self.bins.is_empty() {
            return None;
        }
        let reach = DVec2::splat(self.top / self.tan);
        Some((self.lo - reach, self.hi + reach))
    }

    /// The envelope's height at `q`: max over sources of z − |q − s|·tan β, at least 0.
    pub fn height(&self, q: DVec2) -> f64 {
        let mut best = 0.0_f64;
        for (lo, hi, top, sources) in &self.bins {
            if *top <= best {
                break; // sorted by top: no later bin can beat it
            }
            let gap = (*lo - q).max(q - *hi).max(DVec2::ZERO).length();
            if top - gap * self.tan <= best {
                continue;
            }
            for s in sources {
                best = best.max(s.z - (s.truncate() - q).length() * self.tan);
            }
        }
        best
    }
}

/// The cells of a `cell`-sized grid (ground frame) within the envelope's support and `within`
/// (the seen surface's box: where a triangulation would bridge) that hold no point (no entry in
/// `seen`, keys of the same grid), at their centre and the envelope's height there (0 where no
/// cone reaches). Which of them were bridged is for the caller to say.
pub fn unseen_cells(
    envelope: &Envelope,
    seen: &KeyMap<()>,
    cell: f64,
    within: (DVec2, DVec2),
) -> Vec<DVec3> {
    let Some((lo, hi)) = envelope.support() else {
        return Vec::new();
    };
    let (lo, hi) = (lo.min(within.0), hi.max(within.1));
    let inv = 1.0 / cell;
    let (i0, j0) = ((lo.x * inv).floor() as i64, (lo.y * inv).floor() as i64);
    let (i1, j1) = ((hi.x * inv).floor() as i64, (hi.y * inv).floor() as i64);
    let mut out = Vec::new();
    for i in i0..=i1 {
        for j in j0..=j1 {
            if pack([i, j, 0]).is_some_and(|k| seen.contains_key(&k)) {
                continue;
            }
            let q = DVec2::new(i as f64 + 0.5, j as f64 + 0.5) * cell;
            out.push(q.extend(envelope.height(q)));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The envelope of one apex at repose is the cone under it.
    #[test]
    fn one_apex_spreads_as_a_cone_at_repose() {
        let e = Envelope::new([DVec3::new(3.0, -2.0, 4.0)], 45.0);
        for (q, want) in [
            (DVec2::new(3.0, -2.0), 4.0),
            (DVec2::new(4.0, -2.0), 3.0),
            (DVec2::new(3.0, 0.0), 2.0),
            (DVec2::new(6.0, 2.0), 0.0), // 5 m out: below the ground
        ] {
            assert!((e.height(q) - want).abs() < 1e-12, "{q}: {}", e.height(q));
        }
        let (lo, hi) = e.support().expect("support");
        assert!(
            (lo - DVec2::new(-1.0, -6.0)).abs().max_element() < 1e-12,
            "{lo}"
        );
        assert!(
            (hi - DVec2::new(8.0, 3.0)).abs().max_element() < 1e-12,
            "{hi}"
        );
    }

    /// The bins' bound prunes, never changes the answer: against a scan over every source.
    #[test]
    fn pruned_envelope_matches_every_source() {
        let mut rng = crate::rng::Rng::new(7);
        let mut uniform = || rng.below(1 << 20) as f64 / f64::from(1u32 << 20);
        let sources: Vec<DVec3> = (0..400)
            .map(|_| DVec3::new(uniform() * 12.0 - 6.0, uniform() * 8.0, uniform() * 3.0))
            .collect();
        let e = Envelope::new(sources.iter().copied(), 33.0);
        let tan = 33f64.to_radians().tan();
        for _ in 0..300 {
            let q = DVec2::new(uniform() * 30.0 - 15.0, uniform() * 24.0 - 8.0);
            let want = sources
                .iter()
                .map(|s| s.z - (s.truncate() - q).length() * tan)
                .fold(0.0, f64::max);
            assert!((e.height(q) - want).abs() < 1e-12);
        }
    }

    /// A stray echo above a face is clipped to what its neighbours allow; a lone one is dropped;
    /// a face at repose keeps its heights.
    #[test]
    fn a_spike_above_its_neighbours_cannot_raise_the_envelope() {
        let tan = 30f64.to_radians().tan();
        let cell = 0.15;
        let mut cells = KeyMap::default();
        for i in -3..=3i64 {
            for j in -3..=3i64 {
                let p = DVec2::new(i as f64 + 0.5, j as f64 + 0.5) * cell;
                // A face at repose, falling along +x.
                let z = 2.0 - p.x * tan;
                cells.insert(pack([i, j, 0]).expect("key"), p.extend(z));
            }
        }
        let face = corroborated(&cells, 30.0, cell);
        assert_eq!(face.len(), 49);
        for p in &face {
            assert!((p.z - (2.0 - p.x * tan)).abs() < 1e-12, "{p}");
        }
        let spike = DVec2::new(0.5, 0.5) * cell;
        cells.insert(pack([0, 0, 0]).expect("key"), spike.extend(2.5));
        cells.insert(pack([40, 40, 0]).expect("key"), DVec3::new(6.0, 6.0, 4.0));
        let got = corroborated(&cells, 30.0, cell);
        assert_eq!(got.len(), 49, "the lone echo is left out");
        let s = got
            .iter()
            .find(|p| (p.truncate() - spike).length() < 1e-9)
            .expect("spike");
        // Its lowest neighbour's cone: the one a cell down the face (+x), at 2 − 1.5·cell·tan.
        let want = 2.0 - 1.5 * cell * tan + cell * tan + SPIKE_SLACK_M;
        assert!((s.z - want).abs() < 1e-9, "{} against {want}", s.z);
    }

    #[test]
    fn repose_is_the_median_slope_clamped() {
        assert_eq!(repose_deg(vec![30.0, 40.0, 35.0], 12.0, 50.0), Some(35.0));
        assert_eq!(repose_deg(vec![60.0, 70.0, 55.0], 12.0, 50.0), Some(50.0));
        assert_eq!(repose_deg(vec![f64::NAN], 12.0, 50.0), None);
        // An apron at 10° round a face at 34°: the face's angle, however wide the apron.
        let mut toe = vec![10.0; 600];
        toe.extend([33.0, 34.0, 35.0]);
        assert_eq!(repose_deg(toe, 12.0, 50.0), Some(34.0));
        // Nothing steeper than an apron: its median, clamped.
        assert_eq!(repose_deg(vec![8.0, 9.0, 10.0], 12.0, 50.0), Some(12.0));
    }

    /// Every cell of the support and of the box asked for that holds no point, at the envelope's
    /// height (0 where no cone reaches).
    #[test]
    fn every_empty_cell_gets_the_envelope() {
        let e = Envelope::new([DVec3::new(0.0, 0.0, 1.0)], 45.0);
        let mut seen = KeyMap::default();
        seen.insert(pack([0, 0, 0]).expect("key"), ());
        let far = (DVec2::new(-4.0, -4.0), DVec2::new(4.0, 4.0));
        let v = unseen_cells(&e, &seen, 0.5, far);
        // The box 8 m a side: 17 × 17 cells with the edges, less the seen one.
        assert_eq!(v.len(), 17 * 17 - 1);
        for p in &v {
            assert!(
                p.x < 0.0 || p.y < 0.0 || p.x > 0.5 || p.y > 0.5,
                "{p} is the seen cell"
            );
            let want = (1.0 - p.truncate().length()).max(0.0);
            assert!((p.z - want).abs() < 1e-12);
        }
    }
}
