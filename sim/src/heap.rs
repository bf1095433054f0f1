//! Heaps: irregular piles as heightfields over the ground, for the scenes real sites look like.
//!
//! A heap's height above the ground below (x, y) is a closed-form function, so the truth (its volume,
//! its foot) is measured on the very surface the rays hit:
//!
//! - a cone at the angle of repose, `height` high;
//! - a spread toe: an apron at a lower slope round the foot, `width` wide;
//! - fractal roughness: value noise of four octaves (wavelengths `roughness-scale`, ½, ¼, ⅛ of it,
//!   amplitudes `roughness`, ½, ¼, ⅛ of it), fading out towards the foot so the foot stays where the
//!   apron and cone put it;
//! - boulders: round bumps (Gaussian, `radius` wide, standing 0.8 `radius` proud of the surface);
//! - an old scoop: the surface cut down to a notch whose back and sides have slumped to `face-deg`.
//!
//! ```toml
//! [[heap]]
//! name = "rough"
//! center = [12.0, 0.0]
//! height = 3.0
//! repose-deg = 35.0
//! roughness = 0.15              # m, the first octave's amplitude
//! roughness-scale = 2.0         # m, the first octave's wavelength
//! seed = 7
//! toe = { width = 1.5, slope-deg = 12.0 }
//! boulders = [ { at = [9.0, 1.0], radius = 0.6 } ]
//! old-scoop = { center = [8.5, -1.0], heading-deg = 0.0, width = 2.5, depth = 1.5, face-deg = 60.0 }
//! ```
//!
//! Rays are marched with steps no longer than the height gap over a bound of the surface's slope
//! (so no crossing is stepped over), then the crossing is bisected to 0.1 mm.

use glam::{DVec2, DVec3};
use serde::{Deserialize, Serialize};

/// A spread toe: an apron round the foot at a lower slope.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case", deny_unknown_fields)]
pub struct Toe {
    /// How far the apron reaches beyond the cone's foot, m.
    pub width: f64,
    /// Its slope, degrees.
    pub slope_deg: f64,
}

/// A boulder on the heap's surface.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case", deny_unknown_fields)]
pub struct Boulder {
    /// Where (x, y).
    pub at: [f64; 2],
    /// Its radius, m (0.3–1 m on a real heap of gravel and rock).
    pub radius: f64,
}

/// A notch a bucket took out some time ago: its faces have slumped.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case", deny_unknown_fields)]
pub struct OldScoop {
    /// Where the bucket entered (x, y), on the foot.
    pub center: [f64; 2],
    /// Heading into the heap, degrees.
    pub heading_deg: f64,
    /// Width of the notch's floor, m.
    pub width: f64,
    /// Depth of the floor beyond `center`, m.
    pub depth: f64,
    /// Slope of its back and side faces, degrees.
    #[serde(default = "default_face_deg")]
    pub face_deg: f64,
}

fn default_face_deg() -> f64 {
    60.0
}

/// An irregular pile. See the [module docs](self).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case", deny_unknown_fields)]
pub struct Heap {
    /// Its name, for the truth file.
    #[serde(default)]
    pub name: String,
    /// Centre (x, y): where the cone's apex stands.
    pub center: [f64; 2],
    /// Apex height above the ground, m.
    pub height: f64,
    /// Flank slope, degrees.
    #[serde(default = "default_repose_deg")]
    pub repose_deg: f64,
    /// The first octave's amplitude, m (0: smooth).
    #[serde(default)]
    pub roughness: f64,
    /// The first octave's wavelength, m.
    #[serde(default = "default_roughness_scale")]
    pub roughness_scale: f64,
    /// Seed of the roughness.
    #[serde(default = "default_seed")]
    pub seed: u64,
    /// A spread toe.
    #[serde(default)]
    pub toe: Option<Toe>,
    /// Boulders.
    #[serde(default)]
    pub boulders: Vec<Boulder>,
    /// An old scoop.
    #[serde(default)]
    pub old_scoop: Option<OldScoop>,
}

fn default_repose_deg() -> f64 {
    35.0
}
fn default_roughness_scale() -> f64 {
    2.0
}
fn default_seed() -> u64 {
    1
}

/// Octaves of roughness.
const OCTAVES: u32 = 4;
/// Below this height of the smooth shape the roughness fades in, m.
const FADE_M: f64 = 0.5;

impl Heap {
    fn tan_repose(&self) -> f64 {
        self.repose_deg.clamp(1.0, 80.0).to_radians().tan()
    }

    /// Radius of the cone's foot, m.
    pub fn cone_radius(&self) -> f64 {
        self.height / self.tan_repose()
    }

    /// How far from the centre anything of the heap can reach, m.
    pub fn reach(&self) -> f64 {
        let toe = self.toe.map_or(0.0, |t| t.width.max(0.0));
        let boulders = self
            .boulders
            .iter()
            .map(|b| (DVec2::from(b.at) - DVec2::from(self.center)).length() + 2.0 * b.radius)
            .fold(0.0, f64::max);
        (self.cone_radius() + toe).max(boulders) + 0.01
    }

    /// The highest the heap can stand above the ground, m.
    pub fn max_height(&self) -> f64 {
        self.height
            + 2.0 * self.roughness.abs()
            + self.boulders.iter().map(|b| b.radius).fold(0.0, f64::max)
    }

    /// A bound on the surface's slope (rise per metre in any horizontal direction), for marching.
    pub fn max_slope(&self) -> f64 {
        // The cone; each octave's value noise (smoothstep-interpolated, so its slope is at most
        // 1.5 × 2 amplitude per wavelength, in each of two axes); the fade-in of the roughness
        // (its amplitude over FADE_M times the cone's slope); a Gaussian bump (0.8 r high, r/2 wide:
        // 0.8 r / (r/2) · e^(−½) < 1); the old scoop's faces.
        let mut noise = 0.0;
        let mut a = self.roughness.abs();
        let mut l = self.roughness_scale.max(0.05);
        for _ in 0..OCTAVES {
            noise += 2.0 * 1.5 * 2.0 * a / l;
            a /= 2.0;
            l /= 2.0;
        }
        let fade = 2.0 * self.roughness.abs() / FADE_M * self.tan_repose();
        let scoop = self
            .old_scoop
            .map_or(0.0, |s| s.face_deg.clamp(1.0, 85.0).to_radians().tan());
        (self.tan_repose() + noise + fade + 1.0).max(scoop) * 1.05
    }

    /// Height above the ground below (x, y), m (0 off the heap).
    pub fn height_at(&self, xy: DVec2) -> f64 {
        let c = DVec2::from(self.center);
        let r = (xy - c).length();
        if r > self.reach() {
            return 0.0;
        }
        let cone = self.height - r * self.tan_repose();
        let apron = self.toe.map_or(f64::NEG_INFINITY, |t| {
            (self.cone_radius() + t.width - r) * t.slope_deg.to_radians().tan()
        });
        let smooth = cone.max(apron).max(0.0);
        let mut h = smooth;
        if self.roughness != 0.0 && smooth > 0.0 {
            h += self.noise(xy) * (smooth / FADE_M).min(1.0);
        }
        // A boulder stands proud of the surface it lies on, on the slope.
        for b in &self.boulders {
            let d2 = (xy - DVec2::from(b.at)).length_squared();
            let s = 0.5 * b.radius;
            h += 0.8 * b.radius * (-d2 / (2.0 * s * s)).exp();
        }
        if let Some(s) = &self.old_scoop {
            h = h.min(scoop_cut(s, xy));
        }
        h.max(0.0)
    }

    /// Fractal value noise, amplitude `roughness` in its first octave.
    fn noise(&self, xy: DVec2) -> f64 {
        let mut sum = 0.0;
        let mut a = self.roughness;
        let mut l = self.roughness_scale.max(0.05);
        for k in 0..OCTAVES {
            sum += a * value_noise(xy / l, self.seed.wrapping_add(u64::from(k) * 0x9E37));
            a /= 2.0;
            l /= 2.0;
        }
        sum
    }

    /// The heap's volume, m³, by the midpoint rule on a `step` grid (1 cm gives it to 0.1 %).
    pub fn volume(&self, step: f64) -> f64 {
        let c = DVec2::from(self.center);
        let reach = self.reach();
        let n = (2.0 * reach / step).ceil() as i64;
        let mut v = 0.0;
        for i in 0..n {
            for j in 0..n {
                let xy =
                    c - DVec2::splat(reach) + DVec2::new(i as f64 + 0.5, j as f64 + 0.5) * step;
                v += self.height_at(xy);
            }
        }
        v * step * step
    }

    /// The foot: where, along each of `n` directions from the centre, the heap last stands above
    /// `min_m` (the outer boundary of its footprint), as world xy on the ground plane's z = 0.
    pub fn foot(&self, n: usize, min_m: f64) -> Vec<DVec2> {
        let c = DVec2::from(self.center);
        let reach = self.reach();
        (0..n)
            .filter_map(|k| {
                let a = std::f64::consts::TAU * k as f64 / n as f64;
                let u = DVec2::new(a.cos(), a.sin());
                let mut r = reach;
                while r > 0.0 {
                    if self.height_at(c + u * r) > min_m {
                        return Some(c + u * r);
                    }
                    r -= 0.01;
                }
                None
            })
            .collect()
    }

    /// The nearest crossing of the heap's surface (over `ground`) along the unit ray from `o` in `d`,
    /// within `max_t`, and the surface's upward normal there.
    pub fn cast(
        &self,
        o: DVec3,
        d: DVec3,
        max_t: f64,
        ground: &crate::scene::Ground,
    ) -> Option<(f64, DVec3)> {
        let c = DVec2::from(self.center);
        let reach = self.reach();
        // The vertical cylinder round the heap, in xy.
        let (oxy, dxy) = (o.truncate() - c, d.truncate());
        let a = dxy.length_squared();
        let (mut t0, mut t1) = if a < 1e-18 {
            if oxy.length() > reach {
                return None;
            }
            (0.0, max_t)
        } else {
            let b = oxy.dot(dxy);
            let disc = b * b - a * (oxy.length_squared() - reach * reach);
            if disc < 0.0 {
                return None;
            }
            let s = disc.sqrt();
            ((-b - s) / a, (-b + s) / a)
        };
        t0 = t0.max(0.0);
        t1 = t1.min(max_t);
        if t0 >= t1 {
            return None;
        }
        let gap = |t: f64| {
            let p = o + d * t;
            let xy = p.truncate();
            p.z - ground.height_at(xy) - self.height_at(xy)
        };
        // The ground's own slope adds to the surface's.
        let g = ground.height_at(c + DVec2::X) - ground.height_at(c);
        let gy = ground.height_at(c + DVec2::Y) - ground.height_at(c);
        let slope = self.max_slope() + g.hypot(gy);
        let rate = d.z.abs() + slope * dxy.length();
        let mut t = t0;
        let mut f = gap(t);
        if f <= 0.0 {
            return None; // starts inside: not a surface this ray sees
        }
        while t < t1 {
            let step = (f / rate).max(1e-3);
            let next = (t + step).min(t1);
            let fn_ = gap(next);
            if fn_ <= 0.0 {
                // Bisect the crossing to 0.1 mm.
                let (mut lo, mut hi) = (t, next);
                while hi - lo > 1e-4 {
                    let mid = 0.5 * (lo + hi);
                    if gap(mid) > 0.0 {
                        lo = mid;
                    } else {
                        hi = mid;
                    }
                }
                let p = o + d * hi;
                return Some((hi, self.normal_at(p.truncate(), ground)));
            }
            t = next;
            f = fn_;
        }
        None
    }

    /// The surface's unit upward normal at (x, y), by central differences.
    fn normal_at(&self, xy: DVec2, ground: &crate::scene::Ground) -> DVec3 {
        let e = 0.005;
        let z = |p: DVec2| ground.height_at(p) + self.height_at(p);
        let dx = (z(xy + DVec2::X * e) - z(xy - DVec2::X * e)) / (2.0 * e);
        let dy = (z(xy + DVec2::Y * e) - z(xy - DVec2::Y * e)) / (2.0 * e);
        DVec3::new(-dx, -dy, 1.0).normalize()
    }
}

/// The old scoop's cut: 0 on its floor, rising at `face-deg` beyond its back and sides; +∞ in front
/// of its mouth is not needed (the heap is low there), so the cut opens towards the foot.
fn scoop_cut(s: &OldScoop, xy: DVec2) -> f64 {
    let (sn, cs) = s.heading_deg.to_radians().sin_cos();
    let d = xy - DVec2::from(s.center);
    let u = d.x * cs + d.y * sn;
    let v = -d.x * sn + d.y * cs;
    let out = (u - s.depth).max(v.abs() - s.width / 2.0);
    out.max(0.0) * s.face_deg.clamp(1.0, 85.0).to_radians().tan()
}

/// Value noise in [−1, 1]: random values on the integer lattice, smoothstep-interpolated.
fn value_noise(p: DVec2, seed: u64) -> f64 {
    let (i, j) = (p.x.floor(), p.y.floor());
    let (fx, fy) = (p.x - i, p.y - j);
    let (i, j) = (i as i64, j as i64);
    let s = |t: f64| t * t * (3.0 - 2.0 * t);
    let (sx, sy) = (s(fx), s(fy));
    let v = |a: i64, b: i64| lattice(a, b, seed);
    let top = v(i, j) + (v(i + 1, j) - v(i, j)) * sx;
    let bottom = v(i, j + 1) + (v(i + 1, j + 1) - v(i, j + 1)) * sx;
    top + (bottom - top) * sy
}

/// A random value in [−1, 1] for a lattice point (splitmix64 of its coordinates and the seed).
fn lattice(i: i64, j: i64, seed: u64) -> f64 {
    let mut x = seed
        ^ (i as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)
        ^ (j as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F);
    x = (x ^ (x >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    x = (x ^ (x >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    x ^= x >> 31;
    (x >> 11) as f64 / (1u64 << 52) as f64 - 1.0
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::Ground;

    fn smooth() -> Heap {
        Heap {
            name: "h".into(),
            center: [10.0, 0.0],
            height: 3.0,
            repose_deg: 35.0,
            roughness: 0.0,
            roughness_scale: 2.0,
            seed: 1,
            toe: None,
            boulders: Vec::new(),
            old_scoop: None,
        }
    }

    #[test]
    fn a_smooth_heap_is_a_cone_in_volume_foot_and_rays() {
        let h = smooth();
        let r = h.cone_radius();
        assert!((r - 3.0 / 35f64.to_radians().tan()).abs() < 1e-12);
        let want = std::f64::consts::PI * r * r * 3.0 / 3.0;
        let v = h.volume(0.01);
        assert!((v - want).abs() < 1e-3 * want, "{v} against {want}");
        for f in h.foot(36, 0.0) {
            assert!(
                ((f - DVec2::new(10.0, 0.0)).length() - r).abs() < 0.011,
                "{f}"
            );
        }
        // A horizontal ray at 1 m enters the flank where its radius is (3 − 1)/tan 35°.
        let g = Ground::default();
        let (t, n) = h
            .cast(DVec3::new(0.0, 0.0, 1.0), DVec3::X, 50.0, &g)
            .unwrap();
        let want_t = 10.0 - 2.0 / 35f64.to_radians().tan();
        assert!((t - want_t).abs() < 1e-3, "{t} against {want_t}");
        assert!(
            (n.z - 35f64.to_radians().cos()).abs() < 1e-3 && n.x < 0.0,
            "{n}"
        );
        // Straight down onto the apex's neighbourhood, and a ray that misses.
        let (t, _) = h
            .cast(DVec3::new(10.5, 0.0, 5.0), -DVec3::Z, 50.0, &g)
            .unwrap();
        assert!(
            (t - (2.0 + 0.5 * 35f64.to_radians().tan())).abs() < 1e-3,
            "{t}"
        );
        assert!(
            h.cast(DVec3::new(0.0, 20.0, 1.0), DVec3::X, 50.0, &g)
                .is_none()
        );
    }

    #[test]
    fn a_toe_adds_its_apron_and_a_scoop_takes_its_notch() {
        let mut h = smooth();
        h.toe = Some(Toe {
            width: 1.5,
            slope_deg: 10.0,
        });
        let r = h.cone_radius();
        // Half way out the apron: its slope times the distance to its edge.
        let at = DVec2::new(10.0 + r + 0.75, 0.0);
        assert!((h.height_at(at) - 0.75 * 10f64.to_radians().tan()).abs() < 1e-9);
        assert!(h.volume(0.01) > smooth().volume(0.01));
        let mut s = smooth();
        s.old_scoop = Some(OldScoop {
            center: [10.0 - r, 0.0],
            heading_deg: 0.0,
            width: 2.0,
            depth: 2.0,
            face_deg: 60.0,
        });
        // On the floor: nothing; 0.5 m behind the back face: its slope, under the cone.
        assert_eq!(s.height_at(DVec2::new(10.0 - r + 1.5, 0.0)), 0.0);
        let behind = DVec2::new(10.0 - r + 2.5, 0.0);
        let want = (0.5 * 60f64.to_radians().tan()).min(smooth().height_at(behind));
        assert!((s.height_at(behind) - want).abs() < 1e-9);
        assert!(s.volume(0.01) < smooth().volume(0.01));
    }

    #[test]
    fn roughness_and_boulders_stay_within_the_marching_bound() {
        let mut h = smooth();
        h.roughness = 0.3;
        h.boulders = vec![Boulder {
            at: [8.0, 1.0],
            radius: 1.0,
        }];
        let bound = h.max_slope();
        // The steepest rise between neighbouring samples never exceeds the bound.
        let mut worst = 0.0f64;
        for i in 0..400 {
            for j in 0..400 {
                let p = DVec2::new(4.0 + i as f64 * 0.03, -6.0 + j as f64 * 0.03);
                let e = 0.002;
                let dx = (h.height_at(p + DVec2::X * e) - h.height_at(p)) / e;
                let dy = (h.height_at(p + DVec2::Y * e) - h.height_at(p)) / e;
                worst = worst.max(dx.hypot(dy));
            }
        }
        assert!(worst < bound, "slope {worst} over the bound {bound}");
        // Rays hit what the heightfield says is there.
        let g = Ground::default();
        for k in 0..200 {
            let y = -5.0 + k as f64 * 0.05;
            let d = DVec3::new(10.0, y, -2.0).normalize();
            let o = DVec3::new(0.0, 0.0, 3.0);
            if let Some((t, _)) = h.cast(o, d, 50.0, &g) {
                let p = o + d * t;
                assert!((p.z - h.height_at(p.truncate())).abs() < 1e-3, "{p}");
            }
        }
        // Roughness changes the surface but hardly the volume (it averages out), boulders add.
        let v0 = smooth().volume(0.02);
        let mut rough = smooth();
        rough.roughness = 0.15;
        assert!((rough.volume(0.02) - v0).abs() < 0.05 * v0);
    }
}
