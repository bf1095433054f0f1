//! The fixed edge points every scan of an experiment is scored at: the front foot of a pile (the
//! side facing −x), one per `step` in y, heading along the foot's normal into the pile (the paper's
//! "one set of edge points", normal direction only).

use crate::sim::scene::Scene;
use glam::DVec2;

/// One edge point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EdgePoint {
    /// Its y, m (the x-axis of the paper's Figs. 5 and 6).
    pub y: f64,
    /// Where the bucket enters, world xy.
    pub at: DVec2,
    /// Heading into the pile, rad (towards the axis of the cone whose foot it is).
    pub heading: f64,
}

/// The front foot of the first pile of `scene` (cones on level ground) from `y0` to `y1`.
pub fn front_edge(scene: &Scene, y0: f64, y1: f64, step: f64) -> Vec<EdgePoint> {
    let Some(pile) = scene.piles.first() else {
        return Vec::new();
    };
    let n = ((y1 - y0) / step).round() as i64;
    (0..=n)
        .filter_map(|i| {
            let y = y0 + i as f64 * step;
            // The front of the union: the smallest x any cone's base reaches at this y.
            pile.cones
                .iter()
                .filter_map(|c| {
                    let dy = y - c.apex[1];
                    (dy.abs() < c.radius).then(|| {
                        let x = c.apex[0] - (c.radius * c.radius - dy * dy).sqrt();
                        (x, DVec2::from(c.apex))
                    })
                })
                .min_by(|a, b| a.0.total_cmp(&b.0))
                .map(|(x, apex)| {
                    let at = DVec2::new(x, y);
                    EdgePoint {
                        y,
                        at,
                        heading: (apex - at).to_angle(),
                    }
                })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_twin_cones_front_has_its_hollow_at_y_0() {
        let scene = Scene::builtin("twin-cones").unwrap();
        let e = front_edge(&scene, -6.0, 6.0, 0.5);
        assert_eq!(e.len(), 25);
        let hollow = e.iter().find(|p| p.y == 0.0).unwrap();
        // Both cones (r 6 at y = ±2.2) meet at x = 14 − √(36 − 2.2²).
        assert!((hollow.at.x - (14.0 - (36.0f64 - 4.84).sqrt())).abs() < 1e-12);
        // In front of a cone's axis the way in is straight along +x.
        let front = e.iter().find(|p| p.y == -2.0).unwrap();
        assert!((front.at.x - (14.0 - (36.0f64 - 0.04).sqrt())).abs() < 1e-12);
        assert!(front.heading.abs() < 0.05);
    }
}
