//! Per-point neighbourhood statistics (paper II-B): the covariance of the points within ρ of a point,
//! its eigenvalues and normal, and the class they give.
//!
//! Sums are taken in f64 of the neighbours' offsets *from the query point*, so neither the distance
//! from the world origin nor a one-pass E[xx] − E[x]² formula costs precision (PCL's float one-pass
//! covariance produced normals 73° off).
//!
//! Reading of the paper: "λ1λ2 ≤ λ3" lost a "≪" in extraction; we read it as λ₁ ≪ λ₂ ≤ λ₃, a
//! distribution that is neither linear nor spherical, tested scale-free as λ₁ ≤ planarity·λ₂ and
//! λ₂ ≥ linearity·λ₃. The inclination is the angle between the normal e₁ and the vertical (equal to
//! the angle between the surface and the horizontal plane); the paper's "angle between e₁ and the
//! horizontal plane" would put walls below α₁, so the paper must mean the surface's.

use crate::eigen::{Sym3, eigen_sym3};
use crate::params::DetectParams;
use glam::DVec3;

/// Running sums of neighbour offsets from a query point.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Moments {
    /// Points.
    pub n: u32,
    /// Σ d.
    pub sum: DVec3,
    /// Σ d dᵀ (xx, xy, xz, yy, yz, zz).
    pub outer: Sym3,
}

impl Moments {
    /// Adds an offset.
    #[inline]
    pub fn add(&mut self, d: DVec3) {
        self.n += 1;
        self.sum += d;
        self.outer[0] += d.x * d.x;
        self.outer[1] += d.x * d.y;
        self.outer[2] += d.x * d.z;
        self.outer[3] += d.y * d.y;
        self.outer[4] += d.y * d.z;
        self.outer[5] += d.z * d.z;
    }

    /// The covariance (population, 1/n).
    pub fn covariance(&self) -> Sym3 {
        let n = f64::from(self.n.max(1));
        let m = self.sum / n;
        [
            self.outer[0] / n - m.x * m.x,
            self.outer[1] / n - m.x * m.y,
            self.outer[2] / n - m.x * m.z,
            self.outer[3] / n - m.y * m.y,
            self.outer[4] / n - m.y * m.z,
            self.outer[5] / n - m.z * m.z,
        ]
    }
}

/// What a point's neighbourhood looks like.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Feature {
    /// Unit normal (eigenvector of the smallest eigenvalue), oriented upwards (z ≥ 0).
    pub normal: [f32; 3],
    /// λ₁ ≤ λ₂ ≤ λ₃, m².
    pub lambda: [f32; 3],
    /// Neighbours within ρ, the point included.
    pub neighbours: u32,
}

impl Feature {
    /// From the moments of a neighbourhood; `None` below `min_neighbours`.
    pub fn from_moments(m: &Moments, min_neighbours: u32) -> Option<Feature> {
        if m.n < min_neighbours.max(3) {
            return None;
        }
        let e = eigen_sym3(&m.covariance())?;
        let n = if e.smallest.z < 0.0 {
            -e.smallest
        } else {
            e.smallest
        };
        Some(Feature {
            normal: [n.x as f32, n.y as f32, n.z as f32],
            lambda: e.values.map(|v| v.max(0.0) as f32),
            neighbours: m.n,
        })
    }

    /// The normal as f64.
    pub fn normal(&self) -> DVec3 {
        DVec3::new(
            f64::from(self.normal[0]),
            f64::from(self.normal[1]),
            f64::from(self.normal[2]),
        )
    }

    /// The same statistics with the normal turned by `turn` (a rotation about z keeps it upwards).
    pub fn turned(&self, turn: impl Fn(DVec3) -> DVec3) -> Feature {
        let n = turn(self.normal());
        Feature {
            normal: [n.x as f32, n.y as f32, n.z as f32],
            ..*self
        }
    }

    /// Angle between the normal and `up`, degrees (0: level, 90: vertical wall).
    pub fn inclination_deg(&self, up: DVec3) -> f64 {
        self.normal().dot(up).abs().min(1.0).acos().to_degrees()
    }

    /// λ₁ ≤ planarity·λ₂ and λ₂ ≥ linearity·λ₃.
    pub fn is_planar(&self, p: &DetectParams) -> bool {
        let [l1, l2, l3] = self.lambda.map(f64::from);
        l1 <= p.planarity * l2 && l2 >= p.linearity * l3
    }
}

/// What a point is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
#[repr(u8)]
pub enum Class {
    /// Too few neighbours, not planar, or linear.
    Unknown = 0,
    /// Planar and level (inclination below α₁): drivable.
    Ground = 1,
    /// Planar, inclined between α₁ and α₂, in a pile cluster big enough.
    Pile = 2,
    /// Planar and steeper than α₂ (walls, machines, box faces).
    Wall = 3,
    /// Pile-like but in a cluster too small to be a pile.
    Fragment = 4,
    /// Pile-like point by point, but on a plane that fits its cluster over a wide patch: a
    /// drivable ramp (see `scorer::ramp`).
    Ramp = 5,
}

impl Class {
    /// Every class, in code order.
    pub const ALL: [Class; 6] = [
        Class::Unknown,
        Class::Ground,
        Class::Pile,
        Class::Wall,
        Class::Fragment,
        Class::Ramp,
    ];

    /// A lowercase name.
    pub fn name(self) -> &'static str {
        match self {
            Class::Unknown => "unknown",
            Class::Ground => "ground",
            Class::Pile => "pile",
            Class::Wall => "wall",
            Class::Fragment => "fragment",
            Class::Ramp => "ramp",
        }
    }
}

/// The class a feature gives against the vertical `up` (before clustering, so "pile" means
/// pile-like).
pub fn classify(f: Option<&Feature>, up: DVec3, p: &DetectParams) -> Class {
    let Some(f) = f else {
        return Class::Unknown;
    };
    if !f.is_planar(p) {
        return Class::Unknown;
    }
    let incl = f.inclination_deg(up);
    if incl < p.ground_max_deg {
        Class::Ground
    } else if incl <= p.pile_max_deg {
        Class::Pile
    } else {
        Class::Wall
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn feature_of(points: &[DVec3], query: DVec3) -> Option<Feature> {
        let mut m = Moments::default();
        for p in points {
            m.add(*p - query);
        }
        Feature::from_moments(&m, 3)
    }

    /// A grid of points on the plane through `origin` with unit normal `n`.
    fn plane(origin: DVec3, n: DVec3, half: f64, step: f64) -> Vec<DVec3> {
        let u = n.any_orthonormal_vector();
        let v = n.cross(u);
        let k = (half / step) as i32;
        let mut out = Vec::new();
        for i in -k..=k {
            for j in -k..=k {
                out.push(origin + u * (f64::from(i) * step) + v * (f64::from(j) * step));
            }
        }
        out
    }

    #[test]
    fn inclination_and_class_of_planes_far_from_the_origin() {
        let p = DetectParams::default();
        // A 30° slope 6 km from the origin: precision must not suffer (sums are relative).
        let far = DVec3::new(6_000.0, -2_500.0, 310.0);
        for (deg, want) in [
            (0.0, Class::Ground),
            (8.0, Class::Ground),
            (30.0, Class::Pile),
            (80.0, Class::Wall),
        ] {
            let a = f64::to_radians(deg);
            let n = DVec3::new(a.sin(), 0.0, a.cos());
            let f = feature_of(&plane(far, n, 0.3, 0.05), far).unwrap();
            assert!(
                (f.inclination_deg(DVec3::Z) - deg).abs() < 1e-3,
                "{deg}: {}",
                f.inclination_deg(DVec3::Z)
            );
            assert!(f.normal[2] >= 0.0, "oriented up");
            assert_eq!(classify(Some(&f), DVec3::Z, &p), want, "{deg}°");
        }
    }

    #[test]
    fn normals_point_up_whichever_way_the_slope_faces() {
        // The eigenvector's sign is arbitrary; the feature's is not. Slopes facing every way.
        let mut flipped = 0;
        for k in 0..24 {
            let (tilt, yaw) = (f64::from(10 + 3 * k).to_radians(), f64::from(k) * 0.7);
            let n = DVec3::new(tilt.sin() * yaw.cos(), tilt.sin() * yaw.sin(), tilt.cos());
            let centre = DVec3::new(3.0, -2.0, 1.0);
            let pts = plane(centre, n, 0.3, 0.05);
            let mut m = Moments::default();
            for q in &pts {
                m.add(*q - centre);
            }
            let raw = crate::eigen::eigen_sym3(&m.covariance()).unwrap().smallest;
            flipped += usize::from(raw.z < 0.0);
            let f = Feature::from_moments(&m, 3).unwrap();
            assert!(
                f.normal().dot(n) > 0.9999,
                "slope {k}: {:?} for {n}",
                f.normal
            );
        }
        assert!(
            flipped > 0,
            "some raw eigenvector points down, or this test shows nothing"
        );
    }

    #[test]
    fn a_line_and_a_blob_are_not_planar() {
        let p = DetectParams::default();
        let line: Vec<DVec3> = (0..20)
            .map(|i| DVec3::new(f64::from(i) * 0.02, 0.0, 0.001 * f64::from(i % 2)))
            .collect();
        assert_eq!(
            classify(feature_of(&line, line[0]).as_ref(), DVec3::Z, &p),
            Class::Unknown
        );
        let mut blob = Vec::new();
        for i in 0..5 {
            for j in 0..5 {
                for k in 0..5 {
                    blob.push(DVec3::new(f64::from(i), f64::from(j), f64::from(k)) * 0.05);
                }
            }
        }
        assert_eq!(
            classify(feature_of(&blob, blob[0]).as_ref(), DVec3::Z, &p),
            Class::Unknown
        );
        assert!(Feature::from_moments(&Moments::default(), 3).is_none());
    }
}
