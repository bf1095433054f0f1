//! Drivable ramps are not piles (paper II-B, Figs. 1–2: slope *and shape* tell a drivable slope from
//! a pile). A ramp steeper than `ground-max-deg` is pile-like point by point; what gives it away is
//! that one plane fits it over its whole extent.
//!
//! **The rule.** Within a pile-like cluster, the plane with the most points within
//! `ramp-tolerance-m` (RANSAC, then a least-squares refit on its inliers) is a ramp when
//! - its inliers' largest connected patch is at least `ramp-min-width-m` wide across its long
//!   axis (a cone's flank is planar only over a strip: a tangent plane leaves a cone of base radius
//!   r and height h by h·d²/(2·r·ρ) at a distance d across, ρ from the axis, so 3 cm allows a strip
//!   1.4 m wide at the foot of a 5 m cone, 2.2 m for a 10 m one);
//! - the patch is bounded by what is *not* the cluster: at most `ramp-max-contact` of its points
//!   have a cluster point off the plane within a cluster radius (a flank's strip is bordered on
//!   both long sides by the rest of the pile; a ramp by the ground, its own side walls, and where it
//!   touches a pile, by that one edge);
//! - it is no steeper than `ramp-max-deg` (a windrow's flank is one plane too, at the angle of
//!   repose: 30–40°; a loader climbs 20° at most).
//!
//! Its points become [`Class::Ramp`](crate::features::Class::Ramp) and leave the cluster; what is
//! left is clustered again, so a pile that a ramp touched is a pile of its own.

use crate::cloud::{KeyMap, pack};
use crate::eigen::eigen_sym3;
use crate::features::Moments;
use crate::params::DetectParams;
use crate::rng::Rng;
use glam::DVec3;

/// Hypotheses per plane search (a ramp is most of its cluster or a large part of it, so few
/// draws find it: at a third of the points, 64 draws miss it with probability (1 − 1/27)⁶⁴ ≈ 9 %,
/// and the next sweep draws again).
const HYPOTHESES: usize = 96;
/// Points a hypothesis is scored on (evenly spread).
const SAMPLE: usize = 1500;
/// Planes tried per cluster (a pile with a ramp on either side).
const PLANES: usize = 3;

/// A plane n·p = d, n unit and up.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Plane {
    n: DVec3,
    d: f64,
}

impl Plane {
    fn distance(&self, p: DVec3) -> f64 {
        (self.n.dot(p) - self.d).abs()
    }
}

fn plane_through(a: DVec3, b: DVec3, c: DVec3) -> Option<Plane> {
    let n = (b - a).cross(c - a);
    let len = n.length();
    if len.is_nan() || len <= 1e-9 {
        return None;
    }
    let n = if n.z < 0.0 { -n / len } else { n / len };
    Some(Plane { n, d: n.dot(a) })
}

/// The least-squares (total) plane of `points`, `None` if degenerate.
fn fit(points: &[DVec3]) -> Option<(Plane, [f64; 3])> {
    let origin = *points.first()?;
    let mut m = Moments::default();
    for p in points {
        m.add(*p - origin);
    }
    let e = eigen_sym3(&m.covariance())?;
    let n = if e.smallest.z < 0.0 {
        -e.smallest
    } else {
        e.smallest
    };
    let centre = origin + m.sum / f64::from(m.n.max(1));
    Some((
        Plane {
            n,
            d: n.dot(centre),
        },
        e.values,
    ))
}

/// What [`find_ramp`] decided about one plane, for tests and logs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RampTest {
    /// Points of the patch.
    pub points: usize,
    /// Its width across its long axis, m.
    pub width_m: f64,
    /// Share of its points touching the rest of the cluster.
    pub contact: f64,
    /// Its slope, degrees.
    pub slope_deg: f64,
    /// Whether that makes a ramp.
    pub ramp: bool,
}

/// Indices (into `points`) of a ramp in one cluster's points (ground frame or any frame with z up;
/// `up` is the ground's normal in it), and what was measured; `None` when no plane holds enough.
pub fn find_ramp(
    points: &[DVec3],
    up: DVec3,
    d: &DetectParams,
    seed: u64,
) -> Option<(Vec<usize>, RampTest)> {
    let n = points.len();
    if n < d.min_cluster_points.max(3) {
        return None;
    }
    let tol = d.ramp_tolerance_m;
    let step = n.div_ceil(SAMPLE);
    let sample: Vec<DVec3> = points.iter().step_by(step).copied().collect();
    let mut rng = Rng::new(seed);
    let mut best: Option<(usize, Plane)> = None;
    for _ in 0..HYPOTHESES {
        let (i, j, k) = (rng.below(n), rng.below(n), rng.below(n));
        let Some(h) = plane_through(points[i], points[j], points[k]) else {
            continue;
        };
        let count = sample.iter().filter(|p| h.distance(**p) <= tol).count();
        if best.is_none_or(|b| count > b.0) {
            best = Some((count, h));
        }
    }
    let (_, mut plane) = best?;
    // Refit on the inliers (twice: the refit's inliers are the ones the shape is judged on).
    for _ in 0..2 {
        let inliers: Vec<usize> = (0..n)
            .filter(|&i| plane.distance(points[i]) <= tol)
            .collect();
        let pts: Vec<DVec3> = inliers.iter().map(|&i| points[i]).collect();
        if pts.len() < 3 {
            return None;
        }
        plane = fit(&pts)?.0;
    }
    let inliers: Vec<usize> = (0..n)
        .filter(|&i| plane.distance(points[i]) <= tol)
        .collect();
    let patch = largest_patch(points, &inliers, d.cluster_radius_m);
    if patch.len() < d.min_cluster_points {
        return None;
    }
    let pts: Vec<DVec3> = patch.iter().map(|&i| points[i]).collect();
    let (_, values) = fit(&pts)?;
    // A uniform strip of width w has variance w²/12 across it.
    let width_m = (12.0 * values[1].max(0.0)).sqrt();
    let in_patch: KeyMap<()> = patch.iter().map(|&i| (i as u64, ())).collect();
    let off: Vec<usize> = (0..n)
        .filter(|i| !in_patch.contains_key(&(*i as u64)) && plane.distance(points[*i]) > tol)
        .collect();
    let contact = touching(points, &patch, &off, d.cluster_radius_m) as f64 / patch.len() as f64;
    let slope_deg = plane.n.dot(up).clamp(-1.0, 1.0).acos().to_degrees();
    let ramp = width_m >= d.ramp_min_width_m
        && contact <= d.ramp_max_contact
        && slope_deg <= d.ramp_max_deg;
    let test = RampTest {
        points: patch.len(),
        width_m,
        contact,
        slope_deg,
        ramp,
    };
    Some((patch, test))
}

/// The members of `idx` in their largest group connected within `radius`.
fn largest_patch(points: &[DVec3], idx: &[usize], radius: f64) -> Vec<usize> {
    let sub: Vec<DVec3> = idx.iter().map(|&i| points[i]).collect();
    let (labels, sizes) = crate::cluster::rbnn(&sub, radius, 1);
    let Some(big) = (0..sizes.len()).max_by_key(|&l| (sizes[l], std::cmp::Reverse(l))) else {
        return Vec::new();
    };
    idx.iter()
        .zip(&labels)
        .filter(|(_, l)| **l == Some(big as u32))
        .map(|(&i, _)| i)
        .collect()
}

/// How many of `patch` have a point of `others` within `radius`.
fn touching(points: &[DVec3], patch: &[usize], others: &[usize], radius: f64) -> usize {
    let inv = 1.0 / radius;
    let cell = |p: DVec3| {
        [
            (p.x * inv).floor() as i64,
            (p.y * inv).floor() as i64,
            (p.z * inv).floor() as i64,
        ]
    };
    let mut grid: KeyMap<Vec<u32>> = KeyMap::default();
    for &i in others {
        if let Some(k) = pack(cell(points[i])) {
            grid.entry(k).or_default().push(i as u32);
        }
    }
    let r2 = radius * radius;
    patch
        .iter()
        .filter(|&&i| {
            let p = points[i];
            let [x, y, z] = cell(p);
            (-1..=1).any(|dx| {
                (-1..=1).any(|dy| {
                    (-1..=1).any(|dz| {
                        pack([x + dx, y + dy, z + dz])
                            .and_then(|k| grid.get(&k))
                            .is_some_and(|v| {
                                v.iter()
                                    .any(|&j| (points[j as usize] - p).length_squared() <= r2)
                            })
                    })
                })
            })
        })
        .count()
}

/// Every ramp in one cluster: indices into `points`, up to [`PLANES`] planes.
pub fn ramps_in(points: &[DVec3], up: DVec3, d: &DetectParams) -> Vec<usize> {
    let mut left: Vec<usize> = (0..points.len()).collect();
    let mut out = Vec::new();
    for k in 0..PLANES {
        let pts: Vec<DVec3> = left.iter().map(|&i| points[i]).collect();
        let Some((patch, test)) = find_ramp(&pts, up, d, 0x7a3b ^ k as u64) else {
            break;
        };
        if !test.ramp {
            break;
        }
        let taken: KeyMap<()> = patch.iter().map(|&i| (i as u64, ())).collect();
        out.extend(patch.iter().map(|&i| left[i]));
        left = left
            .iter()
            .enumerate()
            .filter(|(j, _)| !taken.contains_key(&(*j as u64)))
            .map(|(_, &i)| i)
            .collect();
    }
    out.sort_unstable();
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A plane at `slope_deg` rising along x, `w` wide (y) and `l` long (horizontal x), every
    /// 0.1 m, with ±1 cm of noise.
    fn ramp(slope_deg: f64, l: f64, w: f64, x0: f64) -> Vec<DVec3> {
        let mut r = Rng::new(3);
        let t = slope_deg.to_radians().tan();
        let mut out = Vec::new();
        let (nx, ny) = ((l / 0.1) as i32, (w / 0.1) as i32);
        for i in 0..nx {
            for j in 0..ny {
                let e = ((r.next_u64() >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 0.02;
                let x = f64::from(i) * 0.1;
                out.push(DVec3::new(x0 + x, f64::from(j) * 0.1 - w / 2.0, x * t + e));
            }
        }
        out
    }

    /// A cone's flank (base radius r, height h) between azimuths ±`half_deg`, above 0.1 m.
    fn flank(r: f64, h: f64, half_deg: f64) -> Vec<DVec3> {
        let mut out = Vec::new();
        let mut x = -r;
        while x < r {
            let mut y = -r;
            while y < r {
                let rho = (x * x + y * y).sqrt();
                let z = h * (1.0 - rho / r);
                if z > 0.1 && y.atan2(-x).to_degrees().abs() <= half_deg {
                    out.push(DVec3::new(x, y, z));
                }
                y += 0.1;
            }
            x += 0.1;
        }
        out
    }

    #[test]
    fn a_lone_ramp_is_a_ramp_at_every_drivable_slope() {
        let d = DetectParams::default();
        for slope in [10.0, 15.0, 20.0, 24.0] {
            let pts = ramp(slope, 6.0, 3.5, 5.0);
            let (patch, t) = find_ramp(&pts, DVec3::Z, &d, 1).unwrap();
            assert!(t.ramp, "{slope}°: {t:?}");
            assert!(patch.len() as f64 > 0.98 * pts.len() as f64, "{t:?}");
            assert!((t.slope_deg - slope).abs() < 0.3, "{t:?}");
            assert!((t.width_m - 3.5).abs() < 0.2, "{t:?}");
            assert_eq!(ramps_in(&pts, DVec3::Z, &d).len(), patch.len());
        }
    }

    #[test]
    fn the_boundaries_of_the_rule() {
        let d = DetectParams::default();
        // Steeper than ramp-max-deg (a windrow's flank): not a ramp, however planar.
        let t = find_ramp(&ramp(30.0, 5.0, 4.0, 5.0), DVec3::Z, &d, 1)
            .unwrap()
            .1;
        assert!(!t.ramp && t.contact < 0.01 && t.width_m > 3.5, "{t:?}");
        // Narrower than ramp-min-width-m: not a ramp; a little wider: a ramp.
        let narrow = find_ramp(&ramp(15.0, 6.0, 1.8, 5.0), DVec3::Z, &d, 1)
            .unwrap()
            .1;
        assert!(!narrow.ramp, "{narrow:?}");
        let wide = find_ramp(&ramp(15.0, 6.0, 2.3, 5.0), DVec3::Z, &d, 1)
            .unwrap()
            .1;
        assert!(wide.ramp, "{wide:?}");
        // Turned to any heading and moved: the same.
        let q = glam::DQuat::from_rotation_z(2.2);
        let moved: Vec<DVec3> = ramp(15.0, 6.0, 2.3, 5.0)
            .iter()
            .map(|p| q * *p + DVec3::new(300.0, -40.0, 7.0))
            .collect();
        let t = find_ramp(&moved, DVec3::Z, &d, 1).unwrap().1;
        assert!(t.ramp && (t.width_m - wide.width_m).abs() < 0.05, "{t:?}");
    }

    #[test]
    fn a_cones_flank_is_no_ramp() {
        let d = DetectParams::default();
        for (r, h) in [(5.0, 3.2), (6.0, 3.0), (10.0, 5.0), (14.0, 6.0)] {
            let pts = flank(r, h, 60.0);
            let t = find_ramp(&pts, DVec3::Z, &d, 1).unwrap().1;
            // The flank's planar strip is bordered by the rest of the cone: that is what tells it
            // (a 14 m cone's strip is 2.8 m wide at 23°, as wide and flat as a ramp).
            assert!(!t.ramp && t.contact > 0.25, "cone r {r} h {h}: {t:?}");
            assert!(ramps_in(&pts, DVec3::Z, &d).is_empty());
        }
    }

    #[test]
    fn a_ramp_touching_a_pile_is_taken_out_of_it() {
        // A 15° ramp whose high end (1.34 m) runs onto a cone's flank (1 m high there): the cone's
        // surface under the ramp is hidden, and both are one cluster.
        let d = DetectParams::default();
        let foot = ramp(15.0, 5.0, 3.0, -9.0);
        let under = |p: &DVec3| p.x >= -9.0 && p.x <= -4.0 && p.y.abs() <= 1.5;
        let mut pts: Vec<DVec3> = flank(6.0, 3.0, 180.0)
            .into_iter()
            .filter(|p| !under(p))
            .collect();
        let n_cone = pts.len();
        pts.extend(foot);
        let (labels, sizes) = crate::cluster::rbnn(&pts, d.cluster_radius_m, 1);
        assert_eq!(sizes.len(), 1, "one cluster");
        assert!(labels.iter().all(|l| *l == Some(0)));
        let found = ramps_in(&pts, DVec3::Z, &d);
        let of_ramp = found.iter().filter(|&&i| i >= n_cone).count();
        let of_cone = found.len() - of_ramp;
        assert!(
            of_ramp as f64 > 0.9 * (pts.len() - n_cone) as f64,
            "{of_ramp} of {} ramp points",
            pts.len() - n_cone
        );
        assert!(of_cone < 30, "{of_cone} cone points taken");
    }
}
