//! Convex clipping (Sutherland–Hodgman) against an axis-aligned box in the attack frame, and the
//! integrals the quantities need. Vertices carry a height z, interpolated linearly along clipped
//! edges, so a clipped triangle of a TIN keeps its plane.

use glam::DVec3;

/// An axis-aligned box in the attack frame: u along the heading, v to the left.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Region {
    /// Lowest u.
    pub u0: f64,
    /// Highest u.
    pub u1: f64,
    /// Lowest v (rightmost).
    pub v0: f64,
    /// Highest v (leftmost).
    pub v1: f64,
}

impl Region {
    /// Whether (u, v) is inside.
    pub fn contains(&self, u: f64, v: f64) -> bool {
        u >= self.u0 && u <= self.u1 && v >= self.v0 && v <= self.v1
    }

    /// Area.
    pub fn area(&self) -> f64 {
        (self.u1 - self.u0).max(0.0) * (self.v1 - self.v0).max(0.0)
    }
}

/// Most vertices a clipped polygon has: a square (4) gains at most one per half-plane of the box.
const MAX_VERTICES: usize = 8;

/// A polygon of at most [`MAX_VERTICES`] vertices, on the stack (clipping runs per TIN triangle
/// and per column square, millions of times a sweep).
#[derive(Debug, Clone, Copy)]
pub struct Clipped {
    v: [DVec3; MAX_VERTICES],
    n: usize,
}

impl std::ops::Deref for Clipped {
    type Target = [DVec3];
    fn deref(&self) -> &[DVec3] {
        &self.v[..self.n]
    }
}

/// Clips a polygon (x = u, y = v, z = height) against one half-plane `sign·(coord − at) ≥ 0` of
/// axis `axis` (0 = u, 1 = v) into `out`.
fn clip_half(poly: &Clipped, axis: usize, at: f64, sign: f64, out: &mut Clipped) {
    let n = poly.n;
    let mut sides = [0.0; MAX_VERTICES];
    for (s, p) in sides.iter_mut().zip(&poly.v[..n]) {
        *s = sign * (if axis == 0 { p.x } else { p.y } - at);
    }
    out.n = 0;
    for i in 0..n {
        let j = if i + 1 == n { 0 } else { i + 1 };
        let (a, b) = (poly.v[i], poly.v[j]);
        let (sa, sb) = (sides[i], sides[j]);
        if sa >= 0.0 && out.n < MAX_VERTICES {
            out.v[out.n] = a;
            out.n += 1;
        }
        if (sa >= 0.0) != (sb >= 0.0) && out.n < MAX_VERTICES {
            let t = sa / (sa - sb);
            out.v[out.n] = a + (b - a) * t;
            out.n += 1;
        }
    }
}

/// Clips a convex polygon of up to four vertices (a triangle, a square) against a box
/// (Sutherland–Hodgman; the box is convex, so the result is exact). More vertices than four: the
/// first four are taken.
///
/// Only the box's sides that cut the polygon's own box are clipped against: a polygon wholly on
/// the inner side of one is its own clip there (`u ≥ u0` for every vertex is exactly
/// `u − u0 ≥ 0`, the test clipping makes), so the result is the same to the bit. A TIN triangle
/// on a bucket's boundary crosses one side, seldom two, and the volume queries clip millions a
/// sweep.
pub fn clip_to_region(poly: &[DVec3], r: &Region) -> Clipped {
    let n = poly.len().min(4);
    let (mut lo, mut hi) = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
    for p in &poly[..n] {
        lo = lo.min(*p);
        hi = hi.max(*p);
    }
    clip_within(poly, (lo, hi), r)
}

/// [`clip_to_region`] of a polygon whose box (`lo`, `hi`: the least and greatest of its vertices'
/// coordinates) the caller has at hand.
pub fn clip_within(poly: &[DVec3], (lo, hi): (DVec3, DVec3), r: &Region) -> Clipped {
    let n = poly.len().min(4);
    let mut bufs = [
        Clipped {
            v: [DVec3::ZERO; MAX_VERTICES],
            n,
        },
        Clipped {
            v: [DVec3::ZERO; MAX_VERTICES],
            n: 0,
        },
    ];
    bufs[0].v[..n].copy_from_slice(&poly[..n]);
    let mut cur = 0;
    for (axis, at, sign, cuts) in [
        (0, r.u0, 1.0, lo.x < r.u0),
        (0, r.u1, -1.0, hi.x > r.u1),
        (1, r.v0, 1.0, lo.y < r.v0),
        (1, r.v1, -1.0, hi.y > r.v1),
    ] {
        if !cuts {
            continue;
        }
        let [a, b] = &mut bufs;
        let (from, to) = if cur == 0 { (&*a, b) } else { (&*b, a) };
        clip_half(from, axis, at, sign, to);
        cur ^= 1;
    }
    bufs[cur]
}

/// Signed area in the uv plane (counter-clockwise positive).
pub fn area(poly: &[DVec3]) -> f64 {
    let n = poly.len();
    let mut s = 0.0;
    for i in 0..n {
        let (a, b) = (poly[i], poly[(i + 1) % n]);
        s += a.x * b.y - b.x * a.y;
    }
    s / 2.0
}

/// ∫ z dA over a planar polygon whose z is linear (a clipped TIN triangle): the fan's triangles,
/// each its area times the mean of its corners' z.
pub fn volume(poly: &[DVec3]) -> f64 {
    let mut v = 0.0;
    for i in 1..poly.len().saturating_sub(1) {
        let (a, b, c) = (poly[0], poly[i], poly[i + 1]);
        let tri = ((b.x - a.x) * (c.y - a.y) - (c.x - a.x) * (b.y - a.y)) / 2.0;
        v += tri.abs() * (a.z + b.z + c.z) / 3.0;
    }
    v
}

/// Area and the v-coordinate of the centroid.
pub fn area_and_centroid_v(poly: &[DVec3]) -> (f64, f64) {
    let n = poly.len();
    let (mut a2, mut cv) = (0.0, 0.0);
    for i in 0..n {
        let (p, q) = (poly[i], poly[(i + 1) % n]);
        let cross = p.x * q.y - q.x * p.y;
        a2 += cross;
        cv += (p.y + q.y) * cross;
    }
    if a2.abs() < 1e-18 {
        return (0.0, 0.0);
    }
    (a2.abs() / 2.0, cv / (3.0 * a2))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square(c: (f64, f64), half: f64, z: f64) -> Vec<DVec3> {
        vec![
            DVec3::new(c.0 - half, c.1 - half, z),
            DVec3::new(c.0 + half, c.1 - half, z),
            DVec3::new(c.0 + half, c.1 + half, z),
            DVec3::new(c.0 - half, c.1 + half, z),
        ]
    }

    #[test]
    fn a_square_half_in_keeps_half_its_area_and_its_centroid_moves() {
        let r = Region {
            u0: 0.0,
            u1: 10.0,
            v0: 0.0,
            v1: 10.0,
        };
        let c = clip_to_region(&square((0.0, 1.0), 0.5, 2.0), &r);
        let (a, cv) = area_and_centroid_v(&c);
        assert!((a - 0.5).abs() < 1e-12 && (cv - 1.0).abs() < 1e-12);
        assert!((volume(&c) - 1.0).abs() < 1e-12, "height 2 over 0.5 m²");
        // A rotated square (a diamond) on the corner: a quarter of it remains.
        let d: Vec<DVec3> = [(1.0, 0.0), (0.0, 1.0), (-1.0, 0.0), (0.0, -1.0)]
            .iter()
            .map(|&(x, y)| DVec3::new(x, y, 1.0))
            .collect();
        let c = clip_to_region(&d, &r);
        assert!((area(&c) - 0.5).abs() < 1e-12, "{c:?}");
        // Fully outside: nothing.
        assert!(clip_to_region(&square((20.0, 20.0), 1.0, 1.0), &r).is_empty());
    }

    #[test]
    fn a_clipped_sloped_triangle_integrates_its_plane() {
        // z = u over the triangle (0,0) (2,0) (0,2), clipped to u ≤ 1: ∫∫ u over the trapezoid.
        let t = [
            DVec3::new(0.0, 0.0, 0.0),
            DVec3::new(2.0, 0.0, 2.0),
            DVec3::new(0.0, 2.0, 0.0),
        ];
        let r = Region {
            u0: 0.0,
            u1: 1.0,
            v0: -5.0,
            v1: 5.0,
        };
        let c = clip_to_region(&t, &r);
        // ∫_0^1 u (2 − u) du = 1 − 1/3.
        assert!((volume(&c) - 2.0 / 3.0).abs() < 1e-12, "{}", volume(&c));
    }
}
