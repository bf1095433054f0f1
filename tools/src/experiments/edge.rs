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

/// The front foot of the first pile of `scene` (cones on level ground) from `y0` to `y1`; with
/// no cone piles, of its heaps (the first x along each y where they stand 1 cm above the ground,
/// heading towards the centre of the nearest heap).
pub fn front_edge(scene: &Scene, y0: f64, y1: f64, step: f64) -> Vec<EdgePoint> {
    let Some(pile) = scene.piles.first() else {
        return heaps_front_edge(scene, y0, y1, step);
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

fn heaps_front_edge(scene: &Scene, y0: f64, y1: f64, step: f64) -> Vec<EdgePoint> {
    let heaps = &scene.heaps;
    let Some(x0) = heaps
        .iter()
        .map(|h| h.center[0] - h.reach())
        .min_by(f64::total_cmp)
    else {
        return Vec::new();
    };
    let x1 = heaps.iter().map(|h| h.center[0]).fold(f64::MIN, f64::max);
    let n = ((y1 - y0) / step).round() as i64;
    (0..=n)
        .filter_map(|i| {
            let y = y0 + i as f64 * step;
            let mut x = x0;
            while x <= x1 {
                let at = DVec2::new(x, y);
                if heaps.iter().any(|h| h.height_at(at) > 0.01) {
                    let c = heaps
                        .iter()
                        .map(|h| DVec2::from(h.center))
                        .min_by(|a, b| (*a - at).length().total_cmp(&(*b - at).length()))?;
                    return Some(EdgePoint {
                        y,
                        at,
                        heading: (c - at).to_angle(),
                    });
                }
                x += 0.01;
            }
            None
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

    #[test]
    fn a_heaps_front_is_where_it_rises_off_the_ground() {
        let scene = Scene::builtin("heap-rough-low").unwrap();
        let e = front_edge(&scene, -2.0, 2.0, 1.0);
        assert_eq!(e.len(), 5);
        let h = &scene.heaps[0];
        for p in &e {
            // On the foot: ground just in front, heap just behind, heading at the centre.
            assert!(h.height_at(p.at) > 0.01 && h.height_at(p.at - DVec2::X * 0.02) <= 0.01);
            let r = (p.at - DVec2::from(h.center)).length();
            assert!((r - h.cone_radius()).abs() < 0.3, "{r}");
            assert!(((DVec2::from(h.center) - p.at).to_angle() - p.heading).abs() < 1e-12);
        }
    }
}
