//! The pile's surface as the volume-based quantities see it, in the ground frame (z = height above
//! the ground plane): a semi-3D Delaunay triangulation (paper II-A; B and C) and a column model
//! (Sarata's elevation map; A), plus the attack frame every quantity is computed in.
//!
//! Heights: pile points carry their height (clamped at 0), every other point near the pile carries 0,
//! so volumes count pile material only (a ramp or a machine beside the pile is no load).

use crate::cloud::{KeyMap, pack};
use crate::polygon::{Region, area, clip_within, volume};
use glam::{DVec2, DVec3};
use spade::{DelaunayTriangulation, HasPosition, Point2, Triangulation};

/// The frame of one attack pose: origin at the attack point on the ground, u along the heading into
/// the pile, v to the left, z up (the ground frame's).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AttackFrame {
    /// Attack point, ground frame xy.
    pub origin: DVec2,
    /// Unit heading, ground frame.
    pub heading: DVec2,
}

impl AttackFrame {
    /// A frame at `origin` heading at `angle` rad (ground frame, from +x towards +y).
    pub fn new(origin: DVec2, angle: f64) -> Self {
        AttackFrame {
            origin,
            heading: DVec2::from_angle(angle),
        }
    }

    /// The left direction.
    pub fn left(&self) -> DVec2 {
        self.heading.perp()
    }

    /// Ground-frame point → (u, v, z).
    pub fn local(&self, p: DVec3) -> DVec3 {
        let d = p.truncate() - self.origin;
        DVec3::new(d.dot(self.heading), d.dot(self.left()), p.z)
    }

    /// (u, v) → ground-frame xy.
    pub fn ground(&self, u: f64, v: f64) -> DVec2 {
        self.origin + self.heading * u + self.left() * v
    }

    /// Ground-frame bounding box of a region.
    pub fn bbox(&self, r: &Region) -> (DVec2, DVec2) {
        let c = [
            self.ground(r.u0, r.v0),
            self.ground(r.u1, r.v0),
            self.ground(r.u1, r.v1),
            self.ground(r.u0, r.v1),
        ];
        let lo = c.iter().fold(DVec2::splat(f64::INFINITY), |a, b| a.min(*b));
        let hi = c
            .iter()
            .fold(DVec2::splat(f64::NEG_INFINITY), |a, b| a.max(*b));
        (lo, hi)
    }
}

#[derive(Debug, Clone, Copy)]
struct TinVertex {
    x: f64,
    y: f64,
    i: u32,
}

impl HasPosition for TinVertex {
    type Scalar = f64;
    fn position(&self) -> Point2<f64> {
        Point2::new(self.x, self.y)
    }
}

/// Triangles binned by centroid (with their bin's total volume), small enough to stay within a
/// bin of their centroid.
#[derive(Debug, Clone)]
struct Bin {
    triangles: Vec<u32>,
    volume: f64,
    /// The box of its triangles' corners.
    lo: DVec2,
    hi: DVec2,
}

impl Default for Bin {
    fn default() -> Self {
        Bin {
            triangles: Vec::new(),
            volume: 0.0,
            lo: DVec2::splat(f64::INFINITY),
            hi: DVec2::splat(f64::NEG_INFINITY),
        }
    }
}

/// A triangulated surface with a bin index over its triangles.
///
/// Small triangles (within `bin` of their centroid) are binned by centroid, and each bin keeps their
/// total volume: a bin whose triangles all lie inside a query region adds that total at once, and
/// only bins on the region's boundary look at their triangles. Larger triangles (sparse data, the
/// hull across occlusions) are listed in every bin they overlap and visited once per query.
#[derive(Debug, Clone, Default)]
pub struct Tin {
    vertices: Vec<DVec3>,
    triangles: Vec<[u32; 3]>,
    /// Each triangle's corners, beside the indices (the volume queries read them in bin order).
    corners: Vec<[DVec3; 3]>,
    tri_volume: Vec<f64>,
    bin: f64,
    small: KeyMap<Bin>,
    /// Farthest a small triangle reaches from its centroid.
    reach: f64,
    large: KeyMap<Vec<u32>>,
    /// Each large triangle's lowest bin (x, y), keyed by triangle.
    large_min: KeyMap<(i64, i64)>,
    /// The small triangles listed in every cell of edge `bin / 2` their box overlaps: a point is
    /// in one of its own cell's (or a large one), found in a handful of tests.
    locate: KeyMap<Vec<u32>>,
    total: f64,
}

/// The Delaunay triangulation of `vertices` in xy, each vertex keeping its index.
fn delaunay(vertices: &[DVec3]) -> Option<DelaunayTriangulation<TinVertex>> {
    let input: Vec<TinVertex> = vertices
        .iter()
        .enumerate()
        .map(|(i, v)| TinVertex {
            x: v.x,
            y: v.y,
            i: i as u32,
        })
        .collect();
    DelaunayTriangulation::<TinVertex>::bulk_load(input).ok()
}

/// The least and greatest of three corners' coordinates.
fn corner_box(l: &[DVec3; 3]) -> (DVec3, DVec3) {
    (l[0].min(l[1]).min(l[2]), l[0].max(l[1]).max(l[2]))
}

fn bin_key(p: DVec2, inv: f64) -> Option<u64> {
    pack([(p.x * inv).floor() as i64, (p.y * inv).floor() as i64, 0])
}

impl Tin {
    /// Triangulates `vertices` (ground frame; z is the height) in xy, binning the triangles in
    /// squares of `bin` metres. Fewer than three distinct points give an empty surface.
    pub fn build(vertices: Vec<DVec3>, bin: f64) -> Tin {
        Self::build_with_holes(vertices, bin, f64::INFINITY)
    }

    /// The same, leaving out triangles with an edge longer than `max_edge` (holes where the data
    /// is missing, instead of a surface bridged across them).
    pub fn build_with_holes(vertices: Vec<DVec3>, bin: f64, max_edge: f64) -> Tin {
        let mut tin = Tin {
            bin,
            ..Tin::default()
        };
        let Some(dt) = delaunay(&vertices) else {
            tin.vertices = vertices;
            return tin;
        };
        let inv = 1.0 / bin;
        for f in dt.inner_faces() {
            let [a, b, c] = f.vertices().map(|v| v.data().i);
            let t = [
                vertices[a as usize],
                vertices[b as usize],
                vertices[c as usize],
            ];
            let edge = |p: DVec3, q: DVec3| (p - q).truncate().length();
            if edge(t[0], t[1]).max(edge(t[1], t[2])).max(edge(t[2], t[0])) > max_edge {
                continue;
            }
            let vol = volume(&t);
            let idx = tin.triangles.len() as u32;
            tin.triangles.push([a, b, c]);
            tin.corners.push(t);
            tin.tri_volume.push(vol);
            tin.total += vol;
            let centre = (t[0] + t[1] + t[2]).truncate() / 3.0;
            let radius = t
                .iter()
                .map(|p| (p.truncate() - centre).length())
                .fold(0.0, f64::max);
            let lo = t
                .iter()
                .fold(DVec2::splat(f64::INFINITY), |m, p| m.min(p.truncate()));
            let hi = t
                .iter()
                .fold(DVec2::splat(f64::NEG_INFINITY), |m, p| m.max(p.truncate()));
            if radius <= bin
                && let Some(k) = bin_key(centre, inv)
            {
                let e = tin.small.entry(k).or_default();
                e.triangles.push(idx);
                e.volume += vol;
                e.lo = e.lo.min(lo);
                e.hi = e.hi.max(hi);
                tin.reach = tin.reach.max(radius);
                let li = 2.0 * inv;
                let (x0, y0) = ((lo.x * li).floor() as i64, (lo.y * li).floor() as i64);
                let (x1, y1) = ((hi.x * li).floor() as i64, (hi.y * li).floor() as i64);
                for x in x0..=x1 {
                    for y in y0..=y1 {
                        if let Some(k) = pack([x, y, 0]) {
                            tin.locate.entry(k).or_default().push(idx);
                        }
                    }
                }
                continue;
            }
            let (x0, y0) = ((lo.x * inv).floor() as i64, (lo.y * inv).floor() as i64);
            let (x1, y1) = ((hi.x * inv).floor() as i64, (hi.y * inv).floor() as i64);
            tin.large_min.insert(u64::from(idx), (x0, y0));
            for x in x0..=x1 {
                for y in y0..=y1 {
                    if let Some(k) = pack([x, y, 0]) {
                        tin.large.entry(k).or_default().push(idx);
                    }
                }
            }
        }
        tin.vertices = vertices;
        tin
    }

    /// Triangles.
    pub fn len(&self) -> usize {
        self.triangles.len()
    }

    /// Whether there are no triangles.
    pub fn is_empty(&self) -> bool {
        self.triangles.is_empty()
    }

    /// Volume under the whole surface, m³.
    pub fn total_volume(&self) -> f64 {
        self.total
    }

    /// One triangle's volume inside `r`: whole if inside, clipped if across, 0 if outside.
    fn triangle_in(&self, t: u32, frame: &AttackFrame, r: &Region) -> f64 {
        self.local_triangle_in(t, &self.local_corners(t, frame), r)
    }

    /// Triangle `t`'s corners in `frame`.
    fn local_corners(&self, t: u32, frame: &AttackFrame) -> [DVec3; 3] {
        self.corners[t as usize].map(|p| frame.local(p))
    }

    /// [`Tin::triangle_in`] with the corners `l` in the region's frame already.
    fn local_triangle_in(&self, t: u32, l: &[DVec3; 3], r: &Region) -> f64 {
        self.boxed_triangle_in(t, l, corner_box(l), r)
    }

    /// [`Tin::local_triangle_in`] with the corners' box at hand: inside the region when the box
    /// is (every corner is), outside when the box is, clipped when across.
    fn boxed_triangle_in(
        &self,
        t: u32,
        l: &[DVec3; 3],
        (lo, hi): (DVec3, DVec3),
        r: &Region,
    ) -> f64 {
        if lo.x >= r.u0 && hi.x <= r.u1 && lo.y >= r.v0 && hi.y <= r.v1 {
            return self.tri_volume[t as usize];
        }
        if hi.x < r.u0 || lo.x > r.u1 || hi.y < r.v0 || lo.y > r.v1 {
            return 0.0;
        }
        volume(&clip_within(l, (lo, hi), r))
    }

    /// Volume under the surface within region `r` of `frame`, m³: bins wholly inside count their
    /// total, triangles on the boundary are clipped (Sutherland–Hodgman) and integrated exactly.
    pub fn volume_in(&self, frame: &AttackFrame, r: &Region) -> f64 {
        self.volumes_in(frame, &[*r])[0]
    }

    /// [`Tin::volume_in`] of several regions of one frame (a bucket's halves or thirds): the bins
    /// are looked up, and a boundary bin's triangles turned into the frame, once for all of them.
    /// Each region's sum is taken in the same order as alone, so the volumes are the same to the
    /// bit.
    pub fn volumes_in<const N: usize>(
        &self,
        frame: &AttackFrame,
        regions: &[Region; N],
    ) -> [f64; N] {
        let inv = 1.0 / self.bin;
        let mut v = [0.0; N];
        // Each region's range of bins: small triangles' centroids lie within `reach` of it.
        let boxes = regions.map(|r| frame.bbox(&r));
        let ranges = boxes.map(|(lo, hi)| {
            (
                ((lo.x - self.reach) * inv).floor() as i64,
                ((hi.x + self.reach) * inv).floor() as i64,
                ((lo.y - self.reach) * inv).floor() as i64,
                ((hi.y + self.reach) * inv).floor() as i64,
            )
        });
        let x0 = ranges.iter().map(|r| r.0).min().unwrap_or(0);
        let x1 = ranges.iter().map(|r| r.1).max().unwrap_or(-1);
        let y0 = ranges.iter().map(|r| r.2).min().unwrap_or(0);
        let y1 = ranges.iter().map(|r| r.3).max().unwrap_or(-1);
        for x in x0..=x1 {
            for y in y0..=y1 {
                let Some(bin) = pack([x, y, 0]).and_then(|k| self.small.get(&k)) else {
                    continue;
                };
                // The box of the bin's triangles, in the attack frame.
                let (lo, hi) = (bin.lo, bin.hi);
                let corners = [
                    frame.local(DVec3::new(lo.x, lo.y, 0.0)),
                    frame.local(DVec3::new(hi.x, lo.y, 0.0)),
                    frame.local(DVec3::new(hi.x, hi.y, 0.0)),
                    frame.local(DVec3::new(lo.x, hi.y, 0.0)),
                ];
                let umin = corners.iter().map(|c| c.x).fold(f64::INFINITY, f64::min);
                let umax = corners
                    .iter()
                    .map(|c| c.x)
                    .fold(f64::NEG_INFINITY, f64::max);
                let vmin = corners.iter().map(|c| c.y).fold(f64::INFINITY, f64::min);
                let vmax = corners
                    .iter()
                    .map(|c| c.y)
                    .fold(f64::NEG_INFINITY, f64::max);
                let mut across = [false; N];
                for (k, r) in regions.iter().enumerate() {
                    let (rx0, rx1, ry0, ry1) = ranges[k];
                    if x < rx0 || x > rx1 || y < ry0 || y > ry1 {
                        continue;
                    }
                    if corners.iter().all(|c| r.contains(c.x, c.y)) {
                        v[k] += bin.volume;
                    } else {
                        across[k] = !(umax < r.u0 || umin > r.u1 || vmax < r.v0 || vmin > r.v1);
                    }
                }
                if !across.contains(&true) {
                    continue;
                }
                for &t in &bin.triangles {
                    let l = self.local_corners(t, frame);
                    let boxed = corner_box(&l);
                    for (k, r) in regions.iter().enumerate() {
                        if across[k] {
                            v[k] += self.boxed_triangle_in(t, &l, boxed, r);
                        }
                    }
                }
            }
        }
        // Large triangles: each in every bin it overlaps; take it in the first of those the query
        // visits, so it counts once.
        if !self.large.is_empty() {
            for (k, r) in regions.iter().enumerate() {
                let (lo, hi) = boxes[k];
                let (x0, x1) = ((lo.x * inv).floor() as i64, (hi.x * inv).floor() as i64);
                let (y0, y1) = ((lo.y * inv).floor() as i64, (hi.y * inv).floor() as i64);
                for x in x0..=x1 {
                    for y in y0..=y1 {
                        let Some(ts) = pack([x, y, 0]).and_then(|k| self.large.get(&k)) else {
                            continue;
                        };
                        for &t in ts {
                            let (mx, my) = self.large_min[&u64::from(t)];
                            if (mx.max(x0), my.max(y0)) == (x, y) {
                                v[k] += self.triangle_in(t, frame, r);
                            }
                        }
                    }
                }
            }
        }
        v
    }

    fn height_in(&self, t: u32, p: DVec2) -> Option<f64> {
        let [a, b, c] = self.triangles[t as usize].map(|i| self.vertices[i as usize]);
        let d = (b.y - c.y) * (a.x - c.x) + (c.x - b.x) * (a.y - c.y);
        if d.abs() < 1e-15 {
            return None;
        }
        let w0 = ((b.y - c.y) * (p.x - c.x) + (c.x - b.x) * (p.y - c.y)) / d;
        let w1 = ((c.y - a.y) * (p.x - c.x) + (a.x - c.x) * (p.y - c.y)) / d;
        let w2 = 1.0 - w0 - w1;
        (w0 >= -1e-12 && w1 >= -1e-12 && w2 >= -1e-12).then_some(w0 * a.z + w1 * b.z + w2 * c.z)
    }

    /// The surface height at a ground-frame point and the longest edge (xy) of the triangle it
    /// lies in, `None` outside the triangulation: a long edge is a bridge across what was not
    /// seen.
    pub fn height_and_span_at(&self, p: DVec2) -> Option<(f64, f64)> {
        let t = self.triangle_at(p)?;
        let h = self.height_in(t, p)?;
        let v = self.triangles[t as usize].map(|i| self.vertices[i as usize].truncate());
        let span = (v[0] - v[1])
            .length()
            .max((v[1] - v[2]).length())
            .max((v[2] - v[0]).length());
        Some((h, span))
    }

    /// The triangle a ground-frame point lies in.
    fn triangle_at(&self, p: DVec2) -> Option<u32> {
        let li = 2.0 / self.bin;
        let found = pack([(p.x * li).floor() as i64, (p.y * li).floor() as i64, 0])
            .and_then(|k| self.locate.get(&k))
            .and_then(|ts| ts.iter().copied().find(|&t| self.height_in(t, p).is_some()));
        if found.is_some() {
            return found;
        }
        let inv = 1.0 / self.bin;
        let (x, y) = ((p.x * inv).floor() as i64, (p.y * inv).floor() as i64);
        pack([x, y, 0])
            .and_then(|k| self.large.get(&k))
            .and_then(|ts| ts.iter().copied().find(|&t| self.height_in(t, p).is_some()))
    }

    /// The surface height at a ground-frame point, `None` outside the triangulation.
    pub fn height_at(&self, p: DVec2) -> Option<f64> {
        self.triangle_at(p).and_then(|t| self.height_in(t, p))
    }

    /// Area of the triangulation, m².
    pub fn area(&self) -> f64 {
        self.triangles
            .iter()
            .map(|t| area(&t.map(|i| self.vertices[i as usize])).abs())
            .sum()
    }
}

/// Sarata's column model: the mean height of the points in each cell of a grid in the ground plane.
#[derive(Debug, Clone, Default)]
pub struct Columns {
    size: f64,
    /// A corner of column (0, 0), ground frame.
    origin: DVec2,
    cells: KeyMap<(f64, u32)>,
}

impl Columns {
    /// Columns of edge `size` over `points` (ground frame, z = height), the grid's corners at
    /// whole multiples of `size` from the ground frame's origin.
    pub fn build(points: &[DVec3], size: f64) -> Self {
        Self::build_at(points, size, DVec2::ZERO)
    }

    /// The same with the grid's corners at `origin` + multiples of `size`.
    pub fn build_at(points: &[DVec3], size: f64, origin: DVec2) -> Self {
        let mut cells: KeyMap<(f64, u32)> = KeyMap::default();
        let inv = 1.0 / size;
        for p in points {
            if let Some(k) = bin_key(p.truncate() - origin, inv) {
                let e = cells.entry(k).or_insert((0.0, 0));
                e.0 += p.z;
                e.1 += 1;
            }
        }
        Columns {
            size,
            origin,
            cells,
        }
    }

    /// Column edge, m.
    pub fn size(&self) -> f64 {
        self.size
    }

    /// Mean height of the column with index (i, j), `None` if nothing was seen there.
    pub fn height(&self, i: i64, j: i64) -> Option<f64> {
        pack([i, j, 0])
            .and_then(|k| self.cells.get(&k))
            .map(|&(s, n)| s / f64::from(n))
    }

    /// Every column whose square meets the ground-frame box [lo, hi]: (i, j, height or None).
    pub fn around(&self, lo: DVec2, hi: DVec2, mut f: impl FnMut(i64, i64, Option<f64>)) {
        let inv = 1.0 / self.size;
        let (lo, hi) = (lo - self.origin, hi - self.origin);
        for i in (lo.x * inv).floor() as i64..=(hi.x * inv).floor() as i64 {
            for j in (lo.y * inv).floor() as i64..=(hi.y * inv).floor() as i64 {
                f(i, j, self.height(i, j));
            }
        }
    }

    /// The centre of column (i, j), ground frame.
    pub fn centre(&self, i: i64, j: i64) -> DVec2 {
        self.origin + DVec2::new((i as f64 + 0.5) * self.size, (j as f64 + 0.5) * self.size)
    }

    /// The square of column (i, j) as a ground-frame polygon at height z.
    pub fn square(&self, i: i64, j: i64, z: f64) -> [DVec3; 4] {
        let s = self.size;
        let (x, y) = (self.origin.x + i as f64 * s, self.origin.y + j as f64 * s);
        [
            DVec3::new(x, y, z),
            DVec3::new(x + s, y, z),
            DVec3::new(x + s, y + s, z),
            DVec3::new(x, y + s, z),
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Vertices of z = f(x, y) on a grid.
    fn grid(f: impl Fn(f64, f64) -> f64, lo: f64, hi: f64, step: f64) -> Vec<DVec3> {
        let n = ((hi - lo) / step).round() as i32;
        let mut v = Vec::new();
        for i in 0..=n {
            for j in 0..=n {
                let (x, y) = (lo + f64::from(i) * step, lo + f64::from(j) * step);
                v.push(DVec3::new(x, y, f(x, y)));
            }
        }
        v
    }

    #[test]
    fn volume_under_a_plane_in_a_rotated_region_is_exact() {
        // z = 1 + 0.2 x − 0.1 y is reproduced exactly by any triangulation of its points.
        let plane = |x: f64, y: f64| 1.0 + 0.2 * x - 0.1 * y;
        let tin = Tin::build(grid(plane, -5.0, 5.0, 0.25), 0.5);
        let frame = AttackFrame::new(DVec2::new(0.3, -0.7), 0.6);
        let r = Region {
            u0: 0.0,
            u1: 1.5,
            v0: -1.25,
            v1: 1.25,
        };
        // ∫∫ plane over the rotated rectangle = area × plane(centroid).
        let c = frame.ground(0.75, 0.0);
        let want = r.area() * plane(c.x, c.y);
        let got = tin.volume_in(&frame, &r);
        assert!((got - want).abs() < 1e-9, "{got} vs {want}");
        assert!((tin.height_at(DVec2::new(1.1, 2.3)).unwrap() - plane(1.1, 2.3)).abs() < 1e-12);
        assert!(tin.height_at(DVec2::new(9.0, 0.0)).is_none());
        assert!(
            (tin.total_volume() - 100.0).abs() < 1e-9,
            "mean height 1 over 100 m²"
        );
    }

    #[test]
    fn a_cone_tin_holds_the_cones_volume() {
        let (h, r) = (3.0, 5.0);
        let cone = |x: f64, y: f64| (h * (1.0 - (x * x + y * y).sqrt() / r)).max(0.0);
        let tin = Tin::build(grid(cone, -6.0, 6.0, 0.1), 0.5);
        let want = std::f64::consts::PI * r * r * h / 3.0;
        assert!(
            (tin.total_volume() - want).abs() / want < 0.005,
            "{} vs {want}",
            tin.total_volume()
        );
    }

    #[test]
    fn a_grid_triangulates_into_two_triangles_per_cell_and_holes_drop_the_long_ones() {
        let tin = Tin::build(grid(|_, _| 1.0, 0.0, 2.0, 0.5), 0.5);
        assert_eq!(tin.len(), 2 * 4 * 4);
        assert!(!tin.is_empty());
        assert!((tin.area() - 4.0).abs() < 1e-12);
        // The same grid with a vertex far away: the long triangles to it are holes.
        let mut v = grid(|_, _| 1.0, 0.0, 2.0, 0.5);
        v.push(DVec3::new(9.0, 1.0, 1.0));
        let holes = Tin::build_with_holes(v.clone(), 0.5, 1.0);
        assert_eq!(holes.len(), 32);
        assert!((holes.total_volume() - 4.0).abs() < 1e-12);
        // Bridged instead: inside the grid a triangle spans a cell's diagonal; out towards the far
        // vertex, the bridge's longest edge is the gap; beyond it, nothing.
        let bridged = Tin::build(v, 0.5);
        let (h, span) = bridged.height_and_span_at(DVec2::new(0.3, 0.3)).unwrap();
        assert!((h - 1.0).abs() < 1e-12 && (span - 0.5 * 2f64.sqrt()).abs() < 1e-12);
        let (h, span) = bridged.height_and_span_at(DVec2::new(5.0, 1.0)).unwrap();
        assert!((h - 1.0).abs() < 1e-12 && span > 7.0, "{span}");
        assert!(bridged.height_and_span_at(DVec2::new(5.0, 3.0)).is_none());
    }

    proptest::proptest! {
        /// The binned index finds what a scan over every triangle finds: volume in any turned
        /// region, height at any point (vertices and edges included), columns meeting any box.
        #[test]
        fn the_index_agrees_with_a_scan_over_every_triangle(
            dense in proptest::collection::vec((-3.0f64..3.0, -3.0f64..3.0, 0.0f64..2.0), 20..120),
            sparse in proptest::collection::vec((-12.0f64..12.0, -12.0f64..12.0, 0.0f64..2.0), 3..15),
            bin in 0.2f64..1.5,
            max_edge in 1.0f64..30.0,
            (ox, oy, angle) in (-8.0f64..8.0, -8.0f64..8.0, -3.2f64..3.2),
            (u1, v) in (0.2f64..4.0, 0.2f64..3.0),
            queries in proptest::collection::vec((-13.0f64..13.0, -13.0f64..13.0), 20),
        ) {
            let vertices: Vec<DVec3> = dense
                .iter()
                .chain(&sparse)
                .map(|&(x, y, z)| DVec3::new(x, y, z))
                .collect();
            let tin = Tin::build_with_holes(vertices.clone(), bin, max_edge);
            let frame = AttackFrame::new(DVec2::new(ox, oy), angle);
            let r = Region { u0: 0.0, u1, v0: -v, v1: v };
            let scan: f64 = (0..tin.len() as u32)
                .map(|t| tin.triangle_in(t, &frame, &r))
                .sum();
            let got = tin.volume_in(&frame, &r);
            proptest::prop_assert!((got - scan).abs() < 1e-9 * (1.0 + scan), "{} vs {}", got, scan);
            // Several regions at once: each the same to the bit as alone.
            let left = Region { v0: 0.0, ..r };
            let far = Region { u0: u1 * 0.5, u1: u1 * 1.5, ..r };
            let together = tin.volumes_in(&frame, &[r, left, far]);
            let alone = [r, left, far].map(|q| tin.volume_in(&frame, &q));
            proptest::prop_assert_eq!(together, alone);
            let scan_left: f64 = (0..tin.len() as u32).map(|t| tin.triangle_in(t, &frame, &left)).sum();
            proptest::prop_assert!((together[1] - scan_left).abs() < 1e-9 * (1.0 + scan_left));
            let at = |p: DVec2| (0..tin.len() as u32).find_map(|t| tin.height_in(t, p));
            let points = queries
                .iter()
                .map(|&(x, y)| DVec2::new(x, y))
                .chain(vertices.iter().map(|v| v.truncate()));
            for p in points {
                match (tin.height_at(p), at(p)) {
                    (Some(a), Some(b)) => proptest::prop_assert!((a - b).abs() < 1e-9, "at {}", p),
                    (a, b) => proptest::prop_assert_eq!(a.is_some(), b.is_some(), "at {}", p),
                }
            }
            // Every vertex of a kept triangle is on the surface at its own height.
            for t in &tin.triangles {
                for &i in t {
                    let v = tin.vertices[i as usize];
                    let h = tin.height_at(v.truncate());
                    proptest::prop_assert!(h.is_some_and(|h| (h - v.z).abs() < 1e-9), "vertex {}", v);
                }
            }
            // Columns meeting the box [lo, hi], on a grid whose corner is off the origin.
            let cols = Columns::build_at(&vertices, bin, DVec2::new(ox * 0.1, oy * 0.1));
            let (lo, hi) = frame.bbox(&r);
            let mut seen = Vec::new();
            cols.around(lo, hi, |i, j, h| seen.push((i, j, h)));
            for &(i, j, h) in &seen {
                let sq = cols.square(i, j, 0.0);
                proptest::prop_assert!(sq[0].x <= hi.x && sq[2].x >= lo.x && sq[0].y <= hi.y && sq[2].y >= lo.y);
                proptest::prop_assert_eq!(h, cols.height(i, j));
            }
            for v in &vertices {
                let p = v.truncate();
                if p.x >= lo.x && p.x <= hi.x && p.y >= lo.y && p.y <= hi.y {
                    let i = ((p.x - cols.origin.x) / bin).floor() as i64;
                    let j = ((p.y - cols.origin.y) / bin).floor() as i64;
                    proptest::prop_assert!(seen.iter().any(|s| (s.0, s.1) == (i, j)), "column of {}", p);
                }
            }
        }
    }

    #[test]
    fn columns_average_their_points() {
        let pts = [
            DVec3::new(0.1, 0.1, 1.0),
            DVec3::new(0.4, 0.2, 3.0),
            DVec3::new(-0.1, 0.1, 5.0),
        ];
        let c = Columns::build(&pts, 0.5);
        assert_eq!(c.size(), 0.5);
        assert_eq!(c.height(0, 0), Some(2.0));
        assert_eq!(c.height(-1, 0), Some(5.0));
        assert_eq!(c.height(3, 3), None);
        // Shifted by 0.2 m, the grid splits the first two points.
        let c = Columns::build_at(&pts, 0.5, DVec2::new(0.2, 0.0));
        assert_eq!((c.height(-1, 0), c.height(0, 0)), (Some(3.0), Some(3.0)));
        assert_eq!(c.centre(0, 0), DVec2::new(0.45, 0.25));
        assert_eq!(c.square(0, 0, 1.0)[0], DVec3::new(0.2, 0.0, 1.0));
    }
}
