//! The cloud's local frame: a point and a heading, both taken from the data.
//!
//! Every grid the scorer keeps (voxels, TIN cells, columns, foot cells, the patch index) is a
//! lattice. A lattice fixed to the world's axes samples the same pile differently when the world
//! is turned, and each candidate's score moves with the sampling (a few per cent on a cone's
//! flank, where all candidates are near-ties). So the lattices are fixed to a frame that moves
//! with the data instead: its origin is where the cloud's first point is (less half a voxel along
//! each of the frame's own axes), and its x axis points the way the vehicle faced then (the
//! daemon) or from the first point towards the cloud's centroid (a file with no poses). The same
//! scene seen from the same place then gives the same local coordinates, bit for bit up to
//! rounding, whatever the world's origin and axes.

use glam::{DVec2, DVec3};

/// A rigid frame of the horizontal plane lifted to 3D: `origin` and a turn of `yaw` about the
/// world's z axis. Local = Rz(−yaw)·(world − origin).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LocalFrame {
    /// The world point local (0, 0, 0) is at.
    pub origin: DVec3,
    /// The world heading of the local x axis, rad.
    pub yaw: f64,
    cos: f64,
    sin: f64,
}

impl Default for LocalFrame {
    fn default() -> Self {
        LocalFrame::new(DVec3::ZERO, 0.0)
    }
}

impl From<DVec3> for LocalFrame {
    /// A frame at `origin` with the world's axes.
    fn from(origin: DVec3) -> Self {
        LocalFrame::new(origin, 0.0)
    }
}

impl LocalFrame {
    /// The frame at `origin` whose x axis has world heading `yaw` (rad; a non-finite yaw is 0).
    pub fn new(origin: DVec3, yaw: f64) -> Self {
        use std::f64::consts::{PI, TAU};
        // Kept to the bit when already in [−π, π], so a frame written out and read back is the
        // very same frame.
        let yaw = if !yaw.is_finite() {
            0.0
        } else if (-PI..=PI).contains(&yaw) {
            yaw
        } else {
            (yaw + PI).rem_euclid(TAU) - PI
        };
        let (sin, cos) = yaw.sin_cos();
        LocalFrame {
            origin,
            yaw,
            cos,
            sin,
        }
    }

    /// The frame whose x axis has heading `yaw` and in which world point `p` lies at `local`.
    pub fn placing(p: DVec3, local: DVec3, yaw: f64) -> Self {
        let f = LocalFrame::new(DVec3::ZERO, yaw);
        LocalFrame::new(p - f.dir_to_world(local), yaw)
    }

    /// World point → local.
    pub fn to_local(&self, p: DVec3) -> DVec3 {
        self.dir_to_local(p - self.origin)
    }

    /// Local point → world.
    pub fn to_world(&self, l: DVec3) -> DVec3 {
        self.origin + self.dir_to_world(l)
    }

    /// World direction → local.
    pub fn dir_to_local(&self, d: DVec3) -> DVec3 {
        DVec3::new(
            self.cos * d.x + self.sin * d.y,
            -self.sin * d.x + self.cos * d.y,
            d.z,
        )
    }

    /// Local direction → world.
    pub fn dir_to_world(&self, d: DVec3) -> DVec3 {
        DVec3::new(
            self.cos * d.x - self.sin * d.y,
            self.sin * d.x + self.cos * d.y,
            d.z,
        )
    }

    /// The heading of the horizontal direction from the first finite point of `points` towards
    /// their centroid, rad, or 0 when it is shorter than `min_m` (the points stand on one
    /// vertical line). A frame for a cloud that comes with no vehicle pose: it turns with the
    /// points, so the same cloud under any yaw gets the same lattices.
    pub fn heading_of(points: &[DVec3], min_m: f64) -> f64 {
        let Some(first) = points.iter().find(|p| p.is_finite()) else {
            return 0.0;
        };
        // Accumulated relative to the first point, so UTM-sized coordinates lose nothing.
        let (mut sum, mut n) = (DVec2::ZERO, 0u64);
        for p in points.iter().filter(|p| p.is_finite()) {
            sum += (*p - *first).truncate();
            n += 1;
        }
        let d = sum / n.max(1) as f64;
        if d.length() < min_m {
            0.0
        } else {
            d.y.atan2(d.x)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn local_and_world_are_inverse_and_x_points_along_the_yaw() {
        let f = LocalFrame::new(
            DVec3::new(500_000.0, 6_500_000.0, 120.0),
            30f64.to_radians(),
        );
        let x = f.dir_to_world(DVec3::X);
        assert!((x.y.atan2(x.x).to_degrees() - 30.0).abs() < 1e-12);
        let p = DVec3::new(500_012.5, 6_499_990.25, 121.0);
        let back = f.to_world(f.to_local(p));
        assert!((back - p).length() < 1e-9, "{back} vs {p}");
        // 10 m along the frame's x is 10 m at 30° in the world.
        let w = f.to_world(DVec3::new(10.0, 0.0, 0.5));
        let e = w - f.origin;
        assert!(
            (e - DVec3::new(8.660254037844386, 5.0, 0.5)).length() < 1e-9,
            "{e}"
        );
    }

    #[test]
    fn placing_puts_the_point_where_asked() {
        let p = DVec3::new(-3.0, 7.0, 2.0);
        let f = LocalFrame::placing(p, DVec3::splat(0.05), 2.0);
        assert!((f.to_local(p) - DVec3::splat(0.05)).length() < 1e-12);
        assert!((f.yaw - 2.0).abs() < 1e-15);
    }

    #[test]
    fn a_clouds_heading_turns_with_it_and_not_with_a_move() {
        let pts: Vec<DVec3> = (0..50)
            .map(|i| DVec3::new(i as f64 * 0.3, (i % 7) as f64 * 0.2, 0.1 * i as f64))
            .collect();
        let h0 = LocalFrame::heading_of(&pts, 0.1);
        for (yaw, t) in [
            (0.7f64, DVec3::ZERO),
            (-2.5, DVec3::new(512_345.6, 6_543_210.9, 120.0)),
        ] {
            let r = LocalFrame::new(t, yaw);
            let moved: Vec<DVec3> = pts.iter().map(|p| r.to_world(*p)).collect();
            let h = LocalFrame::heading_of(&moved, 0.1);
            let turn = (h - h0 - yaw + 3.0 * std::f64::consts::PI)
                .rem_euclid(std::f64::consts::TAU)
                - std::f64::consts::PI;
            assert!(turn.abs() < 1e-9, "heading {h} vs {h0} turned by {yaw}");
        }
        // A vertical line has no heading.
        let line: Vec<DVec3> = (0..5).map(|i| DVec3::new(1.0, 2.0, i as f64)).collect();
        assert_eq!(LocalFrame::heading_of(&line, 0.1), 0.0);
        assert_eq!(LocalFrame::heading_of(&[], 0.1), 0.0);
    }
}
