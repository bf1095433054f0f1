//! The ground plane (paper II-C): MLESAC as Torr & Zisserman define it, on the points classified
//! as ground, and the transform that makes the ground the xy-plane.
//!
//! Residuals e (point-to-plane distances) are modelled as a mixture of inliers, Gaussian with an
//! absolute σ in metres, and outliers, uniform over the extent ν of the residuals:
//! p(e) = γ N(e; 0, σ) + (1 − γ)/ν. Each hypothesis (a plane through three random ground points)
//! gets its mixing weight γ by EM and is scored by −Σ log p(eᵢ); the best is kept. The number of
//! hypotheses adapts to the inlier fraction γ found so far: k = log(1 − confidence)/log(1 − γ³).
//! The winner is refitted by weighted total least squares, the weights being each point's posterior
//! inlier probability (IRLS standing in for T&Z's final non-linear minimisation).
//!
//! Unlike PCL's `MaximumLikelihoodSampleConsensus`, σ here is a distance (PCL scales its threshold
//! by the cloud's spread), and the final refit is part of the estimator.

use crate::eigen::eigen_sym3;
use crate::frame::LocalFrame;
use crate::params::GroundParams;
use crate::rng::Rng;
use glam::{DQuat, DVec2, DVec3};

/// A plane n·p = offset with unit normal n pointing up (n.z > 0).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Plane {
    /// Unit normal, up.
    pub normal: DVec3,
    /// n·p for points on the plane, m.
    pub offset: f64,
}

impl Plane {
    /// Signed distance of a point above the plane, m.
    pub fn distance(&self, p: DVec3) -> f64 {
        self.normal.dot(p) - self.offset
    }

    /// The plane through three points, `None` if they are (nearly) collinear.
    pub fn through(a: DVec3, b: DVec3, c: DVec3) -> Option<Plane> {
        let n = (b - a).cross(c - a);
        let len = n.length();
        let span = (b - a).length().max((c - a).length());
        if len.is_nan() || len <= 1e-9 * span * span || len == 0.0 {
            return None;
        }
        let n = if n.z < 0.0 { -n / len } else { n / len };
        Some(Plane {
            normal: n,
            offset: n.dot(a),
        })
    }

    /// Angle of the normal from +z, degrees.
    pub fn tilt_deg(&self) -> f64 {
        self.normal.z.clamp(-1.0, 1.0).acos().to_degrees()
    }
}

/// What MLESAC found.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GroundFit {
    /// The plane, in the points' frame.
    pub plane: Plane,
    /// Inlier fraction γ of the refitted plane.
    pub inlier_fraction: f64,
    /// Hypotheses scored.
    pub hypotheses: u32,
    /// Points of the refit sample with posterior inlier probability above ½.
    pub inliers: usize,
}

fn gaussian(e: f64, sigma: f64) -> f64 {
    (-(e * e) / (2.0 * sigma * sigma)).exp() / ((2.0 * std::f64::consts::PI).sqrt() * sigma)
}

/// EM for γ with the plane and σ fixed: returns (γ, −log-likelihood).
fn em(g: &[f64], outlier_density: f64, iterations: u32) -> (f64, f64) {
    let mut gamma = 0.5;
    for _ in 0..iterations {
        let mut sum = 0.0;
        for &gi in g {
            let pin = gamma * gi;
            sum += pin / (pin + (1.0 - gamma) * outlier_density);
        }
        gamma = (sum / g.len() as f64).clamp(1e-6, 1.0 - 1e-9);
    }
    let nll = -g
        .iter()
        .map(|&gi| (gamma * gi + (1.0 - gamma) * outlier_density).ln())
        .sum::<f64>();
    (gamma, nll)
}

/// Fits the ground plane to `points` (the ground-classified ones, in any frame with z roughly up).
/// Hypotheses steeper than `max_tilt_deg` are not drawn (a wall is no ground). `None` with fewer
/// than three usable points.
pub fn fit_ground(points: &[DVec3], p: &GroundParams, max_tilt_deg: f64) -> Option<GroundFit> {
    if points.len() < 3 {
        return None;
    }
    // Work relative to the centroid: residual arithmetic on metres, not kilometres.
    let centre = points.iter().copied().sum::<DVec3>() / points.len() as f64;
    let step = points.len().div_ceil(p.sample_points.max(3));
    let sample: Vec<DVec3> = points.iter().step_by(step).map(|q| *q - centre).collect();
    let (lo, hi) = sample.iter().fold(
        (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)),
        |(lo, hi), q| (lo.min(*q), hi.max(*q)),
    );
    // ν: the extent residuals can take. For a roughly level ground that is the points' vertical
    // extent (a ramp, a curb, a pile's lowest points), not PCL's bounding-box diagonal, which would
    // make outliers so improbable that everything within 4σ counts as ground.
    let nu = (hi.z - lo.z).max(10.0 * p.sigma_m);
    let outlier_density = 1.0 / nu;
    let cos_max = max_tilt_deg.to_radians().cos();
    let mut rng = Rng::new(p.seed);
    let mut best: Option<(f64, f64, Plane)> = None; // (nll, γ, plane)
    let mut g = vec![0.0; sample.len()];
    let mut needed = f64::from(p.max_iterations);
    let mut drawn = 0u32;
    let mut tries = 0u32;
    while f64::from(drawn) < needed && drawn < p.max_iterations && tries < 20 * p.max_iterations {
        tries += 1;
        let (i, j, k) = (
            rng.below(sample.len()),
            rng.below(sample.len()),
            rng.below(sample.len()),
        );
        if i == j || j == k || i == k {
            continue;
        }
        let Some(h) = Plane::through(sample[i], sample[j], sample[k]) else {
            continue;
        };
        if h.normal.z < cos_max {
            continue;
        }
        drawn += 1;
        for (gi, q) in g.iter_mut().zip(&sample) {
            *gi = gaussian(h.distance(*q), p.sigma_m);
        }
        let (gamma, nll) = em(&g, outlier_density, p.em_iterations);
        if best.is_none_or(|b| nll < b.0) {
            best = Some((nll, gamma, h));
            // Adaptive count: enough draws that one was all inliers with the asked confidence.
            let w3 = gamma.powi(3).min(1.0 - 1e-12);
            needed = ((1.0 - p.confidence).ln() / (1.0 - w3).ln()).max(8.0);
        }
    }
    let (_, mut gamma, mut plane) = best?;
    // Weighted TLS refits, the weights the posterior inlier probabilities, on up to four times the
    // hypotheses' sample (evenly spread; more adds nothing to a plane's accuracy but time).
    let refit_step = points.len().div_ceil(4 * p.sample_points.max(3));
    let rel: Vec<DVec3> = points
        .iter()
        .step_by(refit_step)
        .map(|q| *q - centre)
        .collect();
    let mut weights = vec![0.0; rel.len()];
    let posterior = |plane: &Plane, gamma: f64, w: &mut [f64]| {
        for (wi, q) in w.iter_mut().zip(&rel) {
            let pin = gamma * gaussian(plane.distance(*q), p.sigma_m);
            *wi = pin / (pin + (1.0 - gamma) * outlier_density);
        }
    };
    for _ in 0..p.refit_iterations {
        posterior(&plane, gamma, &mut weights);
        let Some(refit) = weighted_plane(&rel, &weights) else {
            break;
        };
        plane = refit;
        for (gi, q) in g.iter_mut().zip(&sample) {
            *gi = gaussian(plane.distance(*q), p.sigma_m);
        }
        gamma = em(&g, outlier_density, p.em_iterations).0;
    }
    posterior(&plane, gamma, &mut weights);
    let inliers = weights.iter().filter(|&&w| w > 0.5).count();
    Some(GroundFit {
        plane: Plane {
            normal: plane.normal,
            offset: plane.offset + plane.normal.dot(centre),
        },
        inlier_fraction: gamma,
        hypotheses: drawn,
        inliers,
    })
}

/// The weighted total-least-squares plane.
fn weighted_plane(points: &[DVec3], w: &[f64]) -> Option<Plane> {
    let total: f64 = w.iter().sum();
    if total <= 1e-9 {
        return None;
    }
    let mean = points.iter().zip(w).map(|(q, wi)| *q * *wi).sum::<DVec3>() / total;
    let mut c = [0.0; 6];
    for (q, wi) in points.iter().zip(w) {
        let d = *q - mean;
        c[0] += wi * d.x * d.x;
        c[1] += wi * d.x * d.y;
        c[2] += wi * d.x * d.z;
        c[3] += wi * d.y * d.y;
        c[4] += wi * d.y * d.z;
        c[5] += wi * d.z * d.z;
    }
    let e = eigen_sym3(&c)?;
    let n = if e.smallest.z < 0.0 {
        -e.smallest
    } else {
        e.smallest
    };
    Some(Plane {
        normal: n,
        offset: n.dot(mean),
    })
}

/// The ground frame: the world in the cloud's local frame (an origin and a heading that follow the
/// data: [`LocalFrame`]), turned so the ground normal is +z (by the smallest rotation, so its x
/// and y stay close to the local frame's), and shifted so the ground is z = 0.
///
/// Turning about a local origin, not the world's, matters at site coordinates: a rotation about
/// the world origin moves a point 6 500 km north by the tilt's square times 6 500 km in xy, so
/// sweep-to-sweep tilt noise of MLESAC would slide every ground-frame grid by metres. About a
/// local origin the same noise moves points by the tilt times their distance from it. Taking the
/// local frame's heading, not the world's x, keeps every ground-frame grid turned with the data.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GroundFrame {
    /// The plane it was made from (world frame).
    pub plane: Plane,
    /// The local frame that ground-frame xy (0, 0) lies above or below, and whose x axis
    /// ground-frame x follows.
    pub local: LocalFrame,
    /// The plane's offset in the local frame: n·l for local points l on it.
    local_offset: f64,
    /// The plane's normal in the local frame.
    local_normal: DVec3,
    rotation: DQuat,
}

impl GroundFrame {
    /// The frame of a world plane, turned about the world origin.
    pub fn new(plane: Plane) -> Self {
        Self::at(plane, LocalFrame::default())
    }

    /// The frame of a plane given in the local frame `local` (n·l = offset on it).
    pub fn at(plane: Plane, local: LocalFrame) -> Self {
        let normal = local.dir_to_world(plane.normal);
        GroundFrame {
            plane: Plane {
                normal,
                offset: plane.offset + normal.dot(local.origin),
            },
            local,
            local_offset: plane.offset,
            local_normal: plane.normal,
            rotation: DQuat::from_rotation_arc(plane.normal, DVec3::Z),
        }
    }

    /// A level frame at world z = 0 (no ground found).
    pub fn level() -> Self {
        Self::level_at(LocalFrame::default())
    }

    /// A level frame at world z = 0 with its xy origin below `local`'s and its axes.
    pub fn level_at(local: LocalFrame) -> Self {
        Self::at(
            Plane {
                normal: DVec3::Z,
                offset: -local.origin.z,
            },
            local,
        )
    }

    /// The plane in the local frame.
    pub fn local_plane(&self) -> Plane {
        Plane {
            normal: self.local_normal,
            offset: self.local_offset,
        }
    }

    /// World → ground frame.
    pub fn to_ground(&self, p: DVec3) -> DVec3 {
        let q = self.rotation * self.local.to_local(p);
        DVec3::new(q.x, q.y, q.z - self.local_offset)
    }

    /// Ground frame → world.
    pub fn to_world(&self, g: DVec3) -> DVec3 {
        self.local
            .to_world(self.rotation.inverse() * DVec3::new(g.x, g.y, g.z + self.local_offset))
    }

    /// A world direction in the ground frame.
    pub fn dir_to_ground(&self, d: DVec3) -> DVec3 {
        self.rotation * self.local.dir_to_local(d)
    }

    /// A ground-frame direction in the world.
    pub fn dir_to_world(&self, d: DVec3) -> DVec3 {
        self.local.dir_to_world(self.rotation.inverse() * d)
    }

    /// The ground-frame xy of the plane's point straight below (or above) world `xy`.
    pub fn below(&self, xy: DVec2) -> DVec2 {
        // The vertical stays vertical in the local frame (it turns about z only).
        let l = self
            .local
            .to_local(DVec3::new(xy.x, xy.y, self.local.origin.z));
        let n = self.local_normal;
        let z = if n.z.abs() > 1e-9 {
            (self.local_offset - n.x * l.x - n.y * l.y) / n.z
        } else {
            0.0
        };
        let q = self.rotation * DVec3::new(l.x, l.y, z);
        q.truncate()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Ground points on a plane of normal `n` through `p0`, with Gaussian-ish noise, and `outliers`
    /// points scattered up to 3 m above it (pile, boxes).
    fn scene(n: DVec3, p0: DVec3, noise: f64, outliers: usize) -> Vec<DVec3> {
        let mut r = Rng::new(11);
        let mut u = || (r.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
        let n = n.normalize();
        let a = n.any_orthonormal_vector();
        let b = n.cross(a);
        let mut pts = Vec::new();
        for _ in 0..6000 {
            let (s, t) = (u() * 40.0 - 20.0, u() * 40.0 - 20.0);
            // Sum of three uniforms ≈ Gaussian with the asked σ.
            let e = (u() + u() + u() - 1.5) * 2.0 * noise;
            pts.push(p0 + a * s + b * t + n * e);
        }
        for _ in 0..outliers {
            let (s, t) = (u() * 10.0, u() * 10.0);
            pts.push(p0 + a * s + b * t + n * (0.3 + u() * 3.0));
        }
        pts
    }

    #[test]
    fn a_tilted_ground_with_outliers_comes_out_right() {
        // 4° tilt about a skew axis, 1.2 km from the origin, 30 % outliers above it.
        let n = DVec3::new(4f64.to_radians().sin(), 0.0, 4f64.to_radians().cos());
        let n = DQuat::from_rotation_z(0.6) * n;
        let p0 = DVec3::new(1200.0, -300.0, 55.0);
        let pts = scene(n, p0, 0.02, 2500);
        let fit = fit_ground(&pts, &GroundParams::default(), 20.0).unwrap();
        let angle = fit.plane.normal.angle_between(n).to_degrees();
        assert!(angle < 0.1, "normal off by {angle}°");
        assert!(
            fit.plane.distance(p0).abs() < 0.01,
            "offset off by {}",
            fit.plane.distance(p0)
        );
        assert!(
            (fit.inlier_fraction - 6000.0 / 8500.0).abs() < 0.05,
            "γ {}",
            fit.inlier_fraction
        );
        assert!(
            fit.hypotheses >= 8 && fit.hypotheses < 200,
            "{}",
            fit.hypotheses
        );
        // The same points give the same plane (fixed seed).
        assert_eq!(
            fit_ground(&pts, &GroundParams::default(), 20.0).unwrap(),
            fit
        );
    }

    #[test]
    fn the_ground_frame_levels_the_plane() {
        let plane = Plane {
            normal: DVec3::new(0.05, -0.03, 1.0).normalize(),
            offset: 2.0,
        };
        let f = GroundFrame::new(plane);
        let on = plane.normal * 2.0 + plane.normal.any_orthonormal_vector() * 7.0;
        assert!(f.to_ground(on).z.abs() < 1e-12);
        let above = on + plane.normal * 1.5;
        assert!((f.to_ground(above).z - 1.5).abs() < 1e-12);
        assert!((f.to_world(f.to_ground(above)) - above).length() < 1e-12);
        // About a far origin: the same plane, the same heights, xy measured from below it.
        let o = DVec3::new(512_345.6, 6_543_210.9, 120.0);
        let far = GroundFrame::at(
            Plane {
                normal: plane.normal,
                offset: plane.offset - plane.normal.dot(o),
            },
            o.into(),
        );
        assert!((far.plane.offset - plane.offset).abs() < 1e-6);
        let p = o + DVec3::new(3.0, -4.0, 1.0);
        let g = far.to_ground(p);
        assert!((g.z - plane.distance(p)).abs() < 1e-9, "{g}");
        // Rigid: distances kept, and the origin lies at xy (0, 0).
        let g0 = far.to_ground(o);
        assert!(g0.truncate().length() < 1e-9, "{g0}");
        assert!(((g - g0).length() - 26f64.sqrt()).abs() < 1e-9, "{g}");
        assert!((far.to_world(g) - p).length() < 1e-9);
        assert!((far.local_plane().distance(p - o) - plane.distance(p)).abs() < 1e-9);
        // x and y turn only a little: a level-ish frame keeps world headings.
        let x = f.dir_to_ground(DVec3::X);
        assert!(x.y.abs() < 1e-3 && x.x > 0.99, "{x}");
        // A local frame turned by 0.6 rad: the same world plane and heights, ground x along the
        // local frame's heading, and the plane's point below a world xy right below it.
        let local = LocalFrame::new(o, 0.6);
        let turned = GroundFrame::at(
            Plane {
                normal: local.dir_to_local(plane.normal),
                offset: plane.offset - plane.normal.dot(o),
            },
            local,
        );
        assert!((turned.plane.normal - plane.normal).length() < 1e-12);
        assert!((turned.plane.offset - plane.offset).abs() < 1e-6);
        let g = turned.to_ground(p);
        assert!((g.z - plane.distance(p)).abs() < 1e-9, "{g}");
        assert!((turned.to_world(g) - p).length() < 1e-9);
        let gx = turned.dir_to_world(DVec3::X);
        assert!((gx.y.atan2(gx.x) - 0.6).abs() < 0.01, "{gx}");
        let q = DVec2::new(o.x - 5.0, o.y + 2.0);
        let b = turned.to_world(turned.below(q).extend(0.0));
        assert!(
            (b.truncate() - q).length() < 1e-9 && plane.distance(b).abs() < 1e-9,
            "{b}"
        );
    }

    #[test]
    fn em_reaches_its_closed_form_fixed_point() {
        // Inliers g = a, outliers g = 0, outlier density d, inlier share f: the fixed point of
        // γ = f·γa / (γa + (1 − γ)d) is γ = (f·a − d) / (a − d).
        let (a, d, f) = (2.0, 1.0, 0.8);
        let g: Vec<f64> = (0..100).map(|i| if i < 80 { a } else { 0.0 }).collect();
        let (gamma, nll) = em(&g, d, 200);
        let want = (f * a - d) / (a - d);
        assert!((gamma - want).abs() < 1e-6, "γ {gamma}, want {want}");
        let want_nll =
            -(80.0 * (want * a + (1.0 - want) * d).ln() + 20.0 * ((1.0 - want) * d).ln());
        assert!((nll - want_nll).abs() < 1e-4, "nll {nll}, want {want_nll}");
    }

    #[test]
    fn a_plane_through_three_points_points_up_whatever_their_order() {
        let (a, b, c) = (
            DVec3::new(1.0, 2.0, 3.0),
            DVec3::new(2.0, 2.0, 3.0),
            DVec3::new(1.0, 3.0, 4.0),
        );
        // The plane y − z = −1, tilted 45° about x; its upward normal is (0, −1, 1)/√2.
        let want = DVec3::new(0.0, -1.0, 1.0) / 2f64.sqrt();
        for p in [Plane::through(a, b, c), Plane::through(a, c, b)] {
            let p = p.unwrap();
            assert!((p.normal - want).length() < 1e-12, "{:?}", p.normal);
            assert!((p.offset - want.dot(a)).abs() < 1e-12);
            assert!((p.tilt_deg() - 45.0).abs() < 1e-9, "{}", p.tilt_deg());
            assert!(p.distance(DVec3::new(5.0, 0.0, 1.0)).abs() < 1e-12);
        }
        // Nearly on one line (the cross product is tiny, not zero): no plane.
        assert!(Plane::through(a, b, a + (b - a) * 2.0 + DVec3::new(0.0, 0.0, 1e-12)).is_none());
        assert!(Plane::through(a, b, a + (b - a) * 3.0).is_none());
    }

    #[test]
    fn the_inlier_count_is_by_posterior_and_outliers_cost_hypotheses() {
        // 800 points on z = 0, 100 at ±3.2σ and 100 far above it. At 3.2σ a point's inlier density
        // γ·N(e) is about 0.1, below ½, yet ten times the outlier density (1 − γ)/ν, so its
        // posterior is about 0.9: it counts as an inlier.
        let mut pts = Vec::new();
        for i in 0..1000 {
            let (x, y) = (f64::from(i % 40) * 0.5, f64::from(i / 40) * 0.8);
            // The ±3.2σ points alternate along x and from row to row, so they tilt nothing.
            let z = match i % 10 {
                0 | 5 if (i / 5 + i / 40) % 2 == 0 => 0.064,
                0 | 5 => -0.064,
                3 => 2.0 + f64::from(i % 17) * 0.5,
                _ => 0.0,
            };
            pts.push(DVec3::new(x, y, z));
        }
        let fit = fit_ground(&pts, &GroundParams::default(), 20.0).unwrap();
        assert!(fit.plane.normal.angle_between(DVec3::Z).to_degrees() < 0.05);
        assert!(fit.plane.offset.abs() < 0.002, "{}", fit.plane.offset);
        assert_eq!(fit.inliers, 900);
        assert!(
            (fit.inlier_fraction - 0.89).abs() < 0.02,
            "γ {}",
            fit.inlier_fraction
        );
        // Clean points need the minimum of 8 hypotheses; with half of them outliers (γ ≈ ½) the
        // adaptive count is about log(0.001)/log(1 − ⅛) ≈ 52.
        let clean: Vec<DVec3> = pts.iter().filter(|p| p.z == 0.0).copied().collect();
        let fit = fit_ground(&clean, &GroundParams::default(), 20.0).unwrap();
        assert_eq!(fit.hypotheses, 8);
        let mut half = clean.clone();
        half.extend(
            clean
                .iter()
                .map(|p| *p + DVec3::new(0.1, 0.1, 1.0 + p.x * 0.1)),
        );
        let fit = fit_ground(&half, &GroundParams::default(), 20.0).unwrap();
        assert!((30..=120).contains(&fit.hypotheses), "{}", fit.hypotheses);
    }

    #[test]
    fn too_few_or_degenerate_points_give_none() {
        assert!(fit_ground(&[DVec3::ZERO, DVec3::X], &GroundParams::default(), 20.0).is_none());
        let line: Vec<DVec3> = (0..50)
            .map(|i| DVec3::new(f64::from(i), 0.0, 0.0))
            .collect();
        assert!(fit_ground(&line, &GroundParams::default(), 20.0).is_none());
    }
}
