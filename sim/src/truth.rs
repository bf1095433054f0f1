//! `--truth-out`: the scene's ground truth as JSON, for tests and evaluation.
//!
//! ```json
//! { "ground": {"point": [x,y,z], "normal": [nx,ny,nz]},
//!   "cones": [{"pile": "twin-cones", "apex": [x,y,z], "radius": r, "height": h, "top_height": null}],
//!   "piles": [{"name": "...", "footprint": [[x,y,z], ...],
//!              "foot_points": [{"position": [x,y,z], "outward_deg": a, "horizontal": "convex"|"concave"}]}],
//!   "ramps": [...], "boxes": [...], "scoops": [...], "pile_mask": "...",
//!   "scanner": {...}, "device": "LMS111", "path": null | {...} }
//! ```
//!
//! A pile's footprint is where its cones meet the ground: the outer boundary of the union of their
//! bases (circles on level ground; nearer uphill and further downhill on a slope), sampled every 2°
//! round each cone. A foot point on a circle's arc is convex in the horizontal
//! direction; where two circles meet the boundary has a reflex corner, and that foot point is concave
//! (the foot of a hollow between cones, such as the one down the centre of `twin-cones`).

use crate::scanner::ScannerConfig;
use crate::scene::{Cone, Ground, Scene};
use glam::DVec2;
use serde_json::{Value, json};

fn inside_other(p: DVec2, cones: &[Cone], me: usize, ground: &Ground) -> bool {
    cones.iter().enumerate().any(|(j, c)| {
        let d = p - DVec2::from(c.apex);
        j != me && d.length() < c.foot_radius(ground, d.normalize_or(DVec2::X)) - 1e-9
    })
}

/// Intersection points of two circles.
fn circle_meets(a: &Cone, b: &Cone) -> Vec<DVec2> {
    let (pa, pb) = (DVec2::from(a.apex), DVec2::from(b.apex));
    let d = (pb - pa).length();
    if d < 1e-12 || d > a.radius + b.radius || d < (a.radius - b.radius).abs() {
        return Vec::new();
    }
    let x = (d * d + a.radius * a.radius - b.radius * b.radius) / (2.0 * d);
    let h = (a.radius * a.radius - x * x).max(0.0).sqrt();
    let u = (pb - pa) / d;
    let m = pa + u * x;
    let perp = DVec2::new(-u.y, u.x);
    vec![m + perp * h, m - perp * h]
}

/// The truth JSON for a scene.
pub fn truth(scene: &Scene, scanner: &ScannerConfig, device: &str) -> Value {
    let g = &scene.ground;
    let mut cones = Vec::new();
    let mut piles = Vec::new();
    for p in &scene.piles {
        for c in &p.cones {
            let xy = DVec2::from(c.apex);
            cones.push(
                json!({"pile": p.name, "apex": [xy.x, xy.y, g.height_at(xy) + c.height],
                              "radius": c.radius, "height": c.height, "top_height": c.top_height}),
            );
        }
        let center =
            p.cones.iter().map(|c| DVec2::from(c.apex)).sum::<DVec2>() / p.cones.len() as f64;
        let mut foot: Vec<(f64, DVec2, &str)> = Vec::new();
        for (i, c) in p.cones.iter().enumerate() {
            for k in 0..180 {
                let a = (k as f64 * 2.0).to_radians();
                let u = DVec2::new(a.cos(), a.sin());
                let q = DVec2::from(c.apex) + u * c.foot_radius(g, u);
                if !inside_other(q, &p.cones, i, g) {
                    foot.push(((q - center).to_angle(), q, "convex"));
                }
            }
            for (j, other) in p.cones.iter().enumerate().skip(i + 1) {
                for q in circle_meets(c, other) {
                    let outer = !p.cones.iter().enumerate().any(|(k, cc)| {
                        k != i && k != j && (q - DVec2::from(cc.apex)).length() < cc.radius
                    });
                    if outer {
                        foot.push(((q - center).to_angle(), q, "concave"));
                    }
                }
            }
        }
        foot.sort_by(|a, b| a.0.total_cmp(&b.0));
        let footprint: Vec<Value> = foot
            .iter()
            .map(|(_, q, _)| json!([q.x, q.y, g.height_at(*q)]))
            .collect();
        let foot_points: Vec<Value> = foot
            .iter()
            .map(|(_, q, kind)| {
                let out = (*q - center).normalize_or(DVec2::X);
                json!({"position": [q.x, q.y, g.height_at(*q)], "outward_deg": out.to_angle().to_degrees(), "horizontal": kind})
            })
            .collect();
        piles.push(json!({"name": p.name, "footprint": footprint, "foot_points": foot_points}));
    }
    for c in &scene.cones {
        let xy = DVec2::from(c.apex);
        cones.push(
            json!({"pile": null, "apex": [xy.x, xy.y, g.height_at(xy) + c.height],
                          "radius": c.radius, "height": c.height, "top_height": c.top_height}),
        );
    }
    json!({
        "ground": {"point": g.point, "normal": g.normal},
        "cones": cones,
        "piles": piles,
        "ramps": scene.ramps.iter().map(|r| json!({"foot": r.foot, "yaw_deg": r.yaw_deg, "length": r.length, "width": r.width, "height": r.height})).collect::<Vec<_>>(),
        "boxes": scene.boxes.iter().map(|b| json!({"center": b.center, "size": b.size, "yaw_deg": b.yaw_deg})).collect::<Vec<_>>(),
        "scoops": serde_json::to_value(&scene.scoops).unwrap_or(Value::Null),
        "pile_mask": "a point is pile when it lies on the surface of a pile's cones (the highest cone over its (x, y)), more than 5 cm above the ground and outside the scoops taken by then",
        "scanner": serde_json::to_value(scanner).unwrap_or(Value::Null),
        "device": device,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn twin_cones_have_two_concave_feet_at_the_hollow() {
        let scene = Scene::builtin("twin-cones").unwrap();
        let t = truth(&scene, &ScannerConfig::default(), "LMS111");
        let feet = t["piles"][0]["foot_points"].as_array().unwrap();
        let concave: Vec<&Value> = feet
            .iter()
            .filter(|f| f["horizontal"] == "concave")
            .collect();
        assert_eq!(concave.len(), 2);
        for f in concave {
            // The hollow runs along x = 14 between the cones at y = ±2.2.
            assert!((f["position"][1].as_f64().unwrap()).abs() < 1e-9);
        }
        assert!(feet.len() > 200, "{}", feet.len());
        assert_eq!(t["cones"][1]["apex"], json!([14.0, 2.2, 3.0]));
    }
}
