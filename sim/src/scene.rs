//! Scenes: ground plane, cones, truncated cones, planar ramps, boxes and piles of overlapping cones,
//! ray-cast exactly (quadrics and convex polyhedra, no meshes); and irregular heaps (heightfields,
//! [`crate::heap`]), marched.
//!
//! A scene file is TOML, kebab-case, unknown keys rejected; lengths in metres, angles in degrees, the
//! world frame has z up:
//!
//! ```toml
//! [ground]
//! point = [0.0, 0.0, 0.0]
//! normal = [0.0, 0.0, 1.0]     # any orientation
//!
//! [[pile]]                     # overlapping cones; their union is the pile
//! name = "main"
//! cones = [ { apex = [12.0, -1.5], height = 3.0, radius = 5.0 },
//!           { apex = [12.0, 1.5], height = 3.0, radius = 5.0 } ]
//!
//! [[cone]]                     # a lone cone; `top-height` makes it a truncated cone
//! apex = [20.0, 8.0]
//! height = 2.0
//! radius = 3.0
//! top-height = 1.2
//!
//! [[ramp]]                     # rises from its foot edge along `yaw-deg`
//! foot = [5.0, -9.0]
//! yaw-deg = 0.0
//! length = 6.0
//! width = 4.0
//! height = 1.0
//!
//! [[box]]
//! center = [10.0, 9.0]
//! size = [2.0, 3.0, 2.5]
//! yaw-deg = 30.0
//!
//! [[scoop]]                    # at 12 s a bucket takes a notch out of the piles
//! at-s = 12.0
//! center = [8.0, 2.2]          # where the bucket enters (on the pile's foot)
//! heading-deg = 0.0            # into the pile
//! width = 2.5                  # the notch: `width` wide, from `behind` in front of the centre
//! depth = 1.5                  # to `depth` into the pile, ground to sky
//! ```
//!
//! Cones, ramps and boxes stand on the ground: their base is at the ground's height below their
//! reference point.

use glam::{DVec2, DVec3};
use serde::{Deserialize, Serialize};

/// The ground plane.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case", deny_unknown_fields)]
pub struct Ground {
    /// A point on it.
    pub point: [f64; 3],
    /// Its normal (normalised on use; must point up, z > 0.1, for things to stand on it).
    pub normal: [f64; 3],
}

impl Default for Ground {
    fn default() -> Self {
        Ground {
            point: [0.0; 3],
            normal: [0.0, 0.0, 1.0],
        }
    }
}

impl Ground {
    fn n(&self) -> DVec3 {
        DVec3::from(self.normal).normalize_or(DVec3::Z)
    }

    /// Ground height at (x, y).
    pub fn height_at(&self, xy: DVec2) -> f64 {
        let n = self.n();
        let p = DVec3::from(self.point);
        if n.z.abs() < 1e-9 {
            return p.z;
        }
        p.z - (n.x * (xy.x - p.x) + n.y * (xy.y - p.y)) / n.z
    }
}

/// A cone standing on the ground with a vertical axis.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case", deny_unknown_fields)]
pub struct Cone {
    /// Apex (x, y).
    pub apex: [f64; 2],
    /// Apex height above the ground below it.
    pub height: f64,
    /// Base radius.
    pub radius: f64,
    /// Cut flat at this height above the ground (a truncated cone).
    #[serde(default)]
    pub top_height: Option<f64>,
}

/// A pile: the union of overlapping cones.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case", deny_unknown_fields)]
pub struct Pile {
    /// Its name, for the truth file.
    #[serde(default)]
    pub name: String,
    /// Its cones.
    pub cones: Vec<Cone>,
}

/// A planar ramp: a wedge rising from its foot edge.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case", deny_unknown_fields)]
pub struct Ramp {
    /// Centre of the low edge (x, y).
    pub foot: [f64; 2],
    /// Direction it rises, degrees from +x towards +y.
    #[serde(default)]
    pub yaw_deg: f64,
    /// Horizontal length.
    pub length: f64,
    /// Width.
    pub width: f64,
    /// Height at the high end.
    pub height: f64,
}

/// A box standing on the ground.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case", deny_unknown_fields)]
pub struct BoxShape {
    /// Centre of the footprint (x, y).
    pub center: [f64; 2],
    /// Length (along yaw), width, height.
    pub size: [f64; 3],
    /// Rotation about z, degrees.
    #[serde(default)]
    pub yaw_deg: f64,
}

/// A bucket's bite out of the piles: from `at-s` on, the box `width` wide from `behind` in front of
/// `center` to `depth` beyond it along `heading-deg`, ground to sky, holds no pile material.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case", deny_unknown_fields)]
pub struct Scoop {
    /// Sim second it happens at.
    pub at_s: f64,
    /// Where the bucket enters (x, y).
    pub center: [f64; 2],
    /// Heading into the pile, degrees.
    pub heading_deg: f64,
    /// Width, m.
    #[serde(default = "default_scoop_width")]
    pub width: f64,
    /// Reach into the pile beyond `center`, m.
    #[serde(default = "default_scoop_depth")]
    pub depth: f64,
    /// Start of the notch in front of `center`, m.
    #[serde(default = "default_scoop_behind")]
    pub behind: f64,
}

fn default_scoop_width() -> f64 {
    2.5
}
fn default_scoop_depth() -> f64 {
    1.5
}
fn default_scoop_behind() -> f64 {
    1.0
}

impl Scoop {
    /// Whether (x, y) lies in the notch.
    pub fn covers(&self, xy: DVec2) -> bool {
        let (s, c) = self.heading_deg.to_radians().sin_cos();
        let d = xy - DVec2::from(self.center);
        let u = d.x * c + d.y * s;
        let v = -d.x * s + d.y * c;
        u >= -self.behind && u <= self.depth && v.abs() <= self.width / 2.0
    }

    fn polyhedron(&self) -> Polyhedron {
        let (u, v) = yaw_axes(self.heading_deg);
        let c = DVec3::new(self.center[0], self.center[1], 0.0);
        Polyhedron {
            planes: vec![
                (u, u.dot(c) + self.depth),
                (-u, -u.dot(c) + self.behind),
                (v, v.dot(c) + self.width / 2.0),
                (-v, -v.dot(c) + self.width / 2.0),
                (DVec3::Z, 1e4),
                (-DVec3::Z, 1e4),
            ],
        }
    }
}

/// A whole scene.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case", deny_unknown_fields)]
pub struct Scene {
    /// The ground.
    #[serde(default)]
    pub ground: Ground,
    /// Piles (unions of cones).
    #[serde(default, rename = "pile")]
    pub piles: Vec<Pile>,
    /// Lone cones.
    #[serde(default, rename = "cone")]
    pub cones: Vec<Cone>,
    /// Ramps.
    #[serde(default, rename = "ramp")]
    pub ramps: Vec<Ramp>,
    /// Boxes.
    #[serde(default, rename = "box")]
    pub boxes: Vec<BoxShape>,
    /// Irregular piles (heightfields); their truth index follows the cone piles'.
    #[serde(default, rename = "heap")]
    pub heaps: Vec<crate::heap::Heap>,
    /// Scoops taken out of the piles over time.
    #[serde(default, rename = "scoop")]
    pub scoops: Vec<Scoop>,
    /// The scanner, if the file sets it (command-line flags override it).
    #[serde(default)]
    pub scanner: Option<crate::tilt_unit::ScannerConfig>,
    /// What the simulated localisation adds to the machine's published pose (all off by default).
    #[serde(default, rename = "pose-errors")]
    pub pose_errors: crate::pose_error::PoseErrors,
}

/// Why a scene cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    /// The file could not be read.
    #[error("cannot read scene {path}: {source}")]
    Read {
        /// The path.
        path: String,
        /// The error.
        source: std::io::Error,
    },
    /// TOML syntax or an unknown/mistyped key.
    #[error("scene {path}: {message}")]
    Parse {
        /// The path.
        path: String,
        /// toml's message, with line and column.
        message: String,
    },
    /// A value that makes no sense.
    #[error("scene {path}: {key}: {why}")]
    Invalid {
        /// The path.
        path: String,
        /// Key path, e.g. `pile[0].cones[1].radius`.
        key: String,
        /// What is wrong.
        why: String,
    },
    /// `builtin:NAME` with an unknown name.
    #[error("no built-in scene {0:?} (known: {known})", known = BUILTIN_NAMES.join(", "))]
    UnknownBuiltin(String),
}

/// The built-in irregular heaps ([`crate::heap`]), in order of what they add: roughness of three
/// amplitudes, boulders, an old scoop, a spread toe, two heaps touching.
pub const HEAP_BUILTINS: [&str; 7] = [
    "heap-rough-low",
    "heap-rough-mid",
    "heap-rough-high",
    "heap-boulders",
    "heap-old-scoop",
    "heap-toe",
    "heaps-touching",
];

/// Names accepted by `builtin:NAME`: the shapes, then [`HEAP_BUILTINS`].
pub const BUILTIN_NAMES: &[&str] = &[
    "twin-cones",
    "cone",
    "flat",
    "pile-ramp",
    "ramps",
    "ramp-touching",
    "far-pile",
    "tilted-ground",
    HEAP_BUILTINS[0],
    HEAP_BUILTINS[1],
    HEAP_BUILTINS[2],
    HEAP_BUILTINS[3],
    HEAP_BUILTINS[4],
    HEAP_BUILTINS[5],
    HEAP_BUILTINS[6],
];

/// A ray hit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hit {
    /// Distance along the (unit) ray.
    pub t: f64,
    /// Surface normal, unit, facing the ray.
    pub normal: DVec3,
    /// What was hit.
    pub what: Surface,
}

/// Which kind of surface a hit is on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Surface {
    /// The ground plane.
    Ground,
    /// A pile's cone (pile index).
    Pile(usize),
    /// A lone cone.
    Cone,
    /// A ramp.
    Ramp,
    /// A box.
    Box,
}

/// A convex polyhedron as half-spaces `n·x ≤ d`.
#[derive(Debug, Clone)]
struct Polyhedron {
    planes: Vec<(DVec3, f64)>,
}

impl Polyhedron {
    /// Cyrus–Beck clipping: the entry point of the ray, if any.
    fn intersect(&self, o: DVec3, d: DVec3) -> Option<(f64, DVec3)> {
        let (mut t0, mut t1) = (0.0f64, f64::INFINITY);
        let mut n0 = DVec3::ZERO;
        for &(n, dist) in &self.planes {
            let denom = n.dot(d);
            let num = dist - n.dot(o);
            if denom.abs() < 1e-12 {
                if num < 0.0 {
                    return None;
                }
                continue;
            }
            let t = num / denom;
            if denom < 0.0 {
                if t > t0 {
                    t0 = t;
                    n0 = n;
                }
            } else if t < t1 {
                t1 = t;
            }
            if t0 > t1 {
                return None;
            }
        }
        (t0 > 0.0 && n0 != DVec3::ZERO).then_some((t0, n0))
    }

    /// Where a ray from inside (or through) the polyhedron leaves it, and that face's outward normal.
    fn exit(&self, o: DVec3, d: DVec3) -> Option<(f64, DVec3)> {
        let mut best: Option<(f64, DVec3)> = None;
        for &(n, dist) in &self.planes {
            let denom = n.dot(d);
            if denom > 1e-12 {
                let t = (dist - n.dot(o)) / denom;
                if best.is_none_or(|b| t < b.0) {
                    best = Some((t, n));
                }
            }
        }
        best
    }

    fn contains(&self, p: DVec3) -> bool {
        self.planes.iter().all(|&(n, d)| n.dot(p) <= d + 1e-9)
    }
}

/// A scene prepared for ray casting.
#[derive(Debug, Clone)]
pub struct Raycaster {
    ground_n: DVec3,
    ground_d: f64,
    cones: Vec<(ConeGeom, Surface)>,
    solids: Vec<(Polyhedron, Surface)>,
    heaps: Vec<(crate::heap::Heap, Surface)>,
    /// Scoop boxes and the sim second each happens at.
    scoops: Vec<(Polyhedron, f64)>,
}

#[derive(Debug, Clone, Copy)]
struct ConeGeom {
    apex: DVec3,
    /// radius / height.
    k: f64,
    top_z: Option<f64>,
}

impl ConeGeom {
    fn new(c: &Cone, ground: &Ground) -> Self {
        let xy = DVec2::from(c.apex);
        let gz = ground.height_at(xy);
        ConeGeom {
            apex: DVec3::new(xy.x, xy.y, gz + c.height),
            k: c.radius / c.height,
            top_z: c.top_height.map(|t| gz + t),
        }
    }

    fn intersect(&self, o: DVec3, d: DVec3, ground: &Ground) -> Option<(f64, DVec3)> {
        let k2 = self.k * self.k;
        let (x, y, z) = (o.x - self.apex.x, o.y - self.apex.y, self.apex.z - o.z);
        // (x + t dx)² + (y + t dy)² − k²(z − t dz)² = 0
        let a = d.x * d.x + d.y * d.y - k2 * d.z * d.z;
        let b = 2.0 * (x * d.x + y * d.y + k2 * z * d.z);
        let c = x * x + y * y - k2 * z * z;
        let mut best: Option<(f64, DVec3)> = None;
        let mut consider = |t: f64, n: DVec3| {
            if t > 1e-9 && best.is_none_or(|(bt, _)| t < bt) {
                best = Some((t, n));
            }
        };
        let roots: [Option<f64>; 2] = if a.abs() < 1e-12 {
            [(b.abs() > 1e-12).then(|| -c / b), None]
        } else {
            let disc = b * b - 4.0 * a * c;
            if disc < 0.0 {
                [None, None]
            } else {
                let s = disc.sqrt();
                [Some((-b - s) / (2.0 * a)), Some((-b + s) / (2.0 * a))]
            }
        };
        for t in roots.into_iter().flatten() {
            let p = o + d * t;
            let below_apex = p.z <= self.apex.z + 1e-9;
            let above_ground = p.z >= ground.height_at(p.truncate()) - 1e-9;
            let below_top = self.top_z.is_none_or(|tz| p.z <= tz);
            if below_apex && above_ground && below_top {
                let q = p - self.apex;
                let n = DVec3::new(q.x, q.y, k2 * (self.apex.z - p.z)).normalize_or(DVec3::Z);
                consider(t, n);
            }
        }
        if let Some(tz) = self.top_z
            && d.z.abs() > 1e-12
        {
            let t = (tz - o.z) / d.z;
            let p = o + d * t;
            let r = self.k * (self.apex.z - tz);
            if (p.truncate() - self.apex.truncate()).length() <= r {
                consider(t, DVec3::Z);
            }
        }
        best.map(|(t, n)| (t, if n.dot(d) > 0.0 { -n } else { n }))
    }
}

fn yaw_axes(yaw_deg: f64) -> (DVec3, DVec3) {
    let (s, c) = yaw_deg.to_radians().sin_cos();
    (DVec3::new(c, s, 0.0), DVec3::new(-s, c, 0.0))
}

fn box_polyhedron(b: &BoxShape, ground: &Ground) -> Polyhedron {
    let (u, v) = yaw_axes(b.yaw_deg);
    let c = DVec2::from(b.center);
    let base = DVec3::new(c.x, c.y, ground.height_at(c));
    let [l, w, h] = b.size;
    Polyhedron {
        planes: vec![
            (u, u.dot(base) + l / 2.0),
            (-u, -u.dot(base) + l / 2.0),
            (v, v.dot(base) + w / 2.0),
            (-v, -v.dot(base) + w / 2.0),
            (DVec3::Z, base.z + h),
            // A little below the ground so the box meets a sloped ground without a gap.
            (-DVec3::Z, -(base.z - l.max(w))),
        ],
    }
}

fn ramp_polyhedron(r: &Ramp, ground: &Ground) -> Polyhedron {
    let (u, v) = yaw_axes(r.yaw_deg);
    let f = DVec2::from(r.foot);
    let foot = DVec3::new(f.x, f.y, ground.height_at(f));
    // The sloped face rises by `height` over `length` along u.
    let slope_n = (DVec3::Z - u * (r.height / r.length)).normalize();
    Polyhedron {
        planes: vec![
            (slope_n, slope_n.dot(foot)),
            (-u, -u.dot(foot)),
            (u, u.dot(foot) + r.length),
            (v, v.dot(foot) + r.width / 2.0),
            (-v, -v.dot(foot) + r.width / 2.0),
            (-DVec3::Z, -(foot.z - r.length)),
        ],
    }
}

impl Raycaster {
    /// Prepares a scene.
    pub fn new(scene: &Scene) -> Self {
        let g = &scene.ground;
        let n = g.n();
        let mut cones = Vec::new();
        for (i, p) in scene.piles.iter().enumerate() {
            for c in &p.cones {
                cones.push((ConeGeom::new(c, g), Surface::Pile(i)));
            }
        }
        for c in &scene.cones {
            cones.push((ConeGeom::new(c, g), Surface::Cone));
        }
        let mut solids = Vec::new();
        for r in &scene.ramps {
            solids.push((ramp_polyhedron(r, g), Surface::Ramp));
        }
        for b in &scene.boxes {
            solids.push((box_polyhedron(b, g), Surface::Box));
        }
        let heaps = scene
            .heaps
            .iter()
            .enumerate()
            .map(|(k, h)| (h.clone(), Surface::Pile(scene.piles.len() + k)))
            .collect();
        Raycaster {
            ground_n: n,
            ground_d: n.dot(DVec3::from(g.point)),
            cones,
            solids,
            heaps,
            scoops: scene
                .scoops
                .iter()
                .map(|s| (s.polyhedron(), s.at_s))
                .collect(),
        }
    }

    /// Adds a scoop (a bucket taking material out at sim time `s.at_s`).
    pub fn add_scoop(&mut self, s: &Scoop) {
        self.scoops.push((s.polyhedron(), s.at_s));
    }

    fn in_pile(&self, p: DVec3, ground: &Ground) -> bool {
        let g = ground.height_at(p.truncate());
        if p.z >= g - 1e-9
            && self.heaps.iter().any(|(h, _)| {
                let top = h.height_at(p.truncate());
                top > 0.0 && p.z <= g + top
            })
        {
            return true;
        }
        p.z >= g - 1e-9
            && self.cones.iter().any(|(c, what)| {
                matches!(what, Surface::Pile(_)) && {
                    let r = (p.truncate() - c.apex.truncate()).length();
                    p.z <= c.apex.z - r / c.k && c.top_z.is_none_or(|tz| p.z <= tz)
                }
            })
    }

    /// The nearest hit along a ray from `o` in unit direction `d`, within `max_t`, at sim time
    /// `now_s` (scoops after it have not happened yet).
    pub fn cast(&self, o: DVec3, d: DVec3, max_t: f64, ground: &Ground, now_s: f64) -> Option<Hit> {
        let hit = self.cast_unscooped(o, d, max_t, ground)?;
        if !matches!(hit.what, Surface::Pile(_)) {
            return Some(hit);
        }
        let p = o + d * hit.t;
        let Some((scoop, _)) = self
            .scoops
            .iter()
            .find(|(s, at)| *at <= now_s && s.contains(p))
        else {
            return Some(hit);
        };
        // The material here is gone: the ray runs on to where it leaves the notch. The ground
        // stays; pile material beyond the notch's face is its cut face.
        let (exit, n) = scoop.exit(o, d)?;
        let denom = self.ground_n.dot(d);
        if denom < -1e-12 {
            let tg = (self.ground_d - self.ground_n.dot(o)) / denom;
            if tg > hit.t && tg <= exit && tg <= max_t {
                return Some(Hit {
                    t: tg,
                    normal: self.ground_n,
                    what: Surface::Ground,
                });
            }
        }
        if exit > max_t {
            return None;
        }
        if self.in_pile(o + d * exit, ground) {
            return Some(Hit {
                t: exit,
                normal: -n,
                what: hit.what,
            });
        }
        let step = exit + 1e-6;
        self.cast(o + d * step, d, max_t - step, ground, now_s)
            .map(|h| Hit { t: h.t + step, ..h })
    }

    fn cast_unscooped(&self, o: DVec3, d: DVec3, max_t: f64, ground: &Ground) -> Option<Hit> {
        let mut best: Option<Hit> = None;
        let mut take = |t: f64, normal: DVec3, what: Surface| {
            if t > 1e-9 && t <= max_t && best.is_none_or(|b| t < b.t) {
                best = Some(Hit { t, normal, what });
            }
        };
        let denom = self.ground_n.dot(d);
        if denom.abs() > 1e-12 {
            let t = (self.ground_d - self.ground_n.dot(o)) / denom;
            let n = if denom > 0.0 {
                -self.ground_n
            } else {
                self.ground_n
            };
            take(t, n, Surface::Ground);
        }
        for (c, what) in &self.cones {
            if let Some((t, n)) = c.intersect(o, d, ground) {
                take(t, n, *what);
            }
        }
        for (p, what) in &self.solids {
            if let Some((t, n)) = p.intersect(o, d) {
                take(t, n, *what);
            }
        }
        // Heaps last: marched only as far as the nearest hit so far.
        for (h, what) in &self.heaps {
            let limit = best.map_or(max_t, |b| b.t);
            if let Some((t, n)) = h.cast(o, d, limit, ground) {
                let n = if n.dot(d) > 0.0 { -n } else { n };
                if t > 1e-9 && t <= max_t && best.is_none_or(|b| t < b.t) {
                    best = Some(Hit {
                        t,
                        normal: n,
                        what: *what,
                    });
                }
            }
        }
        best
    }
}

impl Scene {
    /// A built-in scene by name.
    pub fn builtin(name: &str) -> Result<Self, SceneError> {
        let cone = |x: f64, y: f64, h: f64, r: f64| Cone {
            apex: [x, y],
            height: h,
            radius: r,
            top_height: None,
        };
        // A ramp rising at `slope_deg` from its low edge's centre `foot` along `yaw_deg`.
        let ramp = |foot: [f64; 2], yaw_deg: f64, length: f64, width: f64, slope_deg: f64| Ramp {
            foot,
            yaw_deg,
            length,
            width,
            height: length * f64::tan(slope_deg.to_radians()),
        };
        Ok(match name {
            // The paper's simulated pile (Fig. 4): two cones whose union leaves a hollow down the
            // centre, with a drivable slope and a box beside it.
            "twin-cones" => Scene {
                piles: vec![Pile {
                    name: "twin-cones".into(),
                    cones: vec![cone(14.0, -2.2, 3.0, 6.0), cone(14.0, 2.2, 3.0, 6.0)],
                }],
                ramps: vec![Ramp {
                    foot: [4.0, -12.0],
                    yaw_deg: 0.0,
                    length: 8.0,
                    width: 4.0,
                    height: 1.0,
                }],
                boxes: vec![BoxShape {
                    center: [10.0, 11.0],
                    size: [2.0, 2.0, 2.0],
                    yaw_deg: 20.0,
                }],
                ..Scene::default()
            },
            "cone" => Scene {
                piles: vec![Pile {
                    name: "cone".into(),
                    cones: vec![cone(12.0, 0.0, 3.0, 5.0)],
                }],
                ..Scene::default()
            },
            "flat" => Scene::default(),
            // Fig. 2: a drivable ramp (8.5°) beside the pile, its top standing higher than the
            // pile's foot; height alone would take it for pile.
            "pile-ramp" => Scene {
                piles: vec![Pile {
                    name: "pile".into(),
                    cones: vec![cone(14.0, 4.0, 3.0, 5.0)],
                }],
                ramps: vec![Ramp {
                    foot: [5.0, -4.5],
                    yaw_deg: 0.0,
                    length: 10.0,
                    width: 5.0,
                    height: 1.5,
                }],
                ..Scene::default()
            },
            // The twin cones 20 m from the scanner with 5 cm of range noise.
            "far-pile" => Scene {
                piles: vec![Pile {
                    name: "twin-cones".into(),
                    cones: vec![cone(26.0, -2.2, 3.0, 6.0), cone(26.0, 2.2, 3.0, 6.0)],
                }],
                scanner: Some(crate::tilt_unit::ScannerConfig {
                    noise_m: 0.05,
                    ..crate::tilt_unit::ScannerConfig::default()
                }),
                ..Scene::default()
            },
            // Drivable ramps steeper than ground-max-deg (12°) beside the pile, each higher than
            // its foot, at several places and headings, each rising away from the scanner (so its
            // top faces it): 10° to the right, 15° beside the pile's foot, 20° beyond it.
            "ramps" => Scene {
                piles: vec![Pile {
                    name: "pile".into(),
                    cones: vec![cone(14.0, 4.0, 3.0, 5.0)],
                }],
                ramps: vec![
                    ramp([4.0, -9.0], 0.0, 6.0, 4.0, 10.0),
                    ramp([14.0, -4.0], -90.0, 6.0, 4.0, 15.0),
                    ramp([8.0, 12.0], 60.0, 5.0, 3.5, 20.0),
                ],
                ..Scene::default()
            },
            // A 15° ramp that runs up onto the pile's near flank: its high end stands on it, so
            // its points and the pile's are one cluster.
            "ramp-touching" => Scene {
                piles: vec![Pile {
                    name: "pile".into(),
                    cones: vec![cone(14.0, 4.0, 3.0, 5.0)],
                }],
                ramps: vec![ramp([4.0, 4.0], 0.0, 8.0, 3.0, 15.0)],
                ..Scene::default()
            },
            // A site that slopes 3° up ahead and 2° down to the left, under a cone pile.
            "tilted-ground" => Scene {
                ground: Ground {
                    point: [0.0, 0.0, 0.0],
                    normal: [-(3f64.to_radians().tan()), 2f64.to_radians().tan(), 1.0],
                },
                piles: vec![Pile {
                    name: "pile".into(),
                    cones: vec![cone(13.0, 0.0, 3.0, 5.5)],
                }],
                ..Scene::default()
            },
            // Irregular heaps at (12, 0), 3 m high at a 35° angle of repose (foot radius 4.3 m):
            // fractal roughness of three amplitudes, boulders, an old scoop, a spread toe, and
            // two heaps touching.
            "heap-rough-low" => heap_scene(vec![heap(0.05, 11)]),
            "heap-rough-mid" => heap_scene(vec![heap(0.15, 12)]),
            "heap-rough-high" => heap_scene(vec![heap(0.30, 13)]),
            "heap-boulders" => {
                let mut h = heap(0.05, 14);
                // 0.3–1 m across the near and side flanks, some at the foot.
                for (deg, r, size) in [
                    (180.0, 2.0, 0.6),
                    (150.0, 3.2, 0.4),
                    (215.0, 1.2, 1.0),
                    (250.0, 3.6, 0.3),
                    (110.0, 2.6, 0.8),
                    (0.0, 3.0, 0.5),
                ] {
                    let a = f64::to_radians(deg);
                    h.boulders.push(crate::heap::Boulder {
                        at: [12.0 + r * a.cos(), r * a.sin()],
                        radius: size,
                    });
                }
                heap_scene(vec![h])
            }
            "heap-old-scoop" => {
                let mut h = heap(0.05, 15);
                h.old_scoop = Some(crate::heap::OldScoop {
                    center: [7.9, 0.8],
                    heading_deg: 0.0,
                    width: 2.5,
                    depth: 1.8,
                    face_deg: 60.0,
                });
                heap_scene(vec![h])
            }
            "heap-toe" => {
                let mut h = heap(0.05, 16);
                h.toe = Some(crate::heap::Toe {
                    width: 2.0,
                    slope_deg: 10.0,
                });
                heap_scene(vec![h])
            }
            "heaps-touching" => {
                let mut a = heap(0.1, 17);
                let mut b = heap(0.1, 18);
                (a.center, a.height, a.name) = ([12.0, -3.2], 2.5, "left".into());
                (b.center, b.height, b.name) = ([12.0, 3.2], 2.5, "right".into());
                heap_scene(vec![a, b])
            }
            other => return Err(SceneError::UnknownBuiltin(other.to_owned())),
        })
    }

    /// `builtin:NAME` or a TOML file.
    pub fn load(spec: &str) -> Result<Self, SceneError> {
        if let Some(name) = spec.strip_prefix("builtin:") {
            return Self::builtin(name);
        }
        let text = std::fs::read_to_string(spec).map_err(|source| SceneError::Read {
            path: spec.to_owned(),
            source,
        })?;
        Self::parse(&text, spec)
    }

    /// Parses and validates TOML text (`path` names it in errors).
    pub fn parse(text: &str, path: &str) -> Result<Self, SceneError> {
        let scene: Scene = toml::from_str(text).map_err(|e| SceneError::Parse {
            path: path.to_owned(),
            message: e.to_string().trim_end().to_owned(),
        })?;
        scene.validate(path)?;
        Ok(scene)
    }

    fn validate(&self, path: &str) -> Result<(), SceneError> {
        let bad = |key: String, why: &str| {
            Err(SceneError::Invalid {
                path: path.to_owned(),
                key,
                why: why.to_owned(),
            })
        };
        let n = DVec3::from(self.ground.normal);
        if n.length() < 1e-9 {
            return bad("ground.normal".into(), "must not be zero");
        }
        let needs_up = !(self.piles.is_empty()
            && self.cones.is_empty()
            && self.ramps.is_empty()
            && self.boxes.is_empty());
        if needs_up && n.normalize().z < 0.1 {
            return bad(
                "ground.normal".into(),
                "must point up (z > 0.1) for cones, ramps and boxes to stand on it",
            );
        }
        let check_cone = |key: String, c: &Cone| {
            if !(c.height > 0.0 && c.radius > 0.0) {
                return bad(format!("{key}.height/radius"), "must be positive");
            }
            if let Some(t) = c.top_height
                && !(t > 0.0 && t < c.height)
            {
                return bad(format!("{key}.top-height"), "must be between 0 and height");
            }
            Ok(())
        };
        for (i, p) in self.piles.iter().enumerate() {
            if p.cones.is_empty() {
                return bad(format!("pile[{i}].cones"), "a pile needs at least one cone");
            }
            for (j, c) in p.cones.iter().enumerate() {
                check_cone(format!("pile[{i}].cones[{j}]"), c)?;
            }
        }
        for (i, c) in self.cones.iter().enumerate() {
            check_cone(format!("cone[{i}]"), c)?;
        }
        for (i, r) in self.ramps.iter().enumerate() {
            if !(r.length > 0.0 && r.width > 0.0 && r.height > 0.0) {
                return bad(
                    format!("ramp[{i}]"),
                    "length, width and height must be positive",
                );
            }
        }
        for (i, b) in self.boxes.iter().enumerate() {
            if b.size.iter().any(|&s| s <= 0.0) {
                return bad(format!("box[{i}].size"), "all three sizes must be positive");
            }
        }
        for (i, k) in self.scoops.iter().enumerate() {
            if !(k.width > 0.0 && k.depth > 0.0 && k.behind >= 0.0 && k.at_s.is_finite()) {
                return bad(
                    format!("scoop[{i}]"),
                    "width and depth must be positive, behind not negative, at-s finite",
                );
            }
        }
        self.pose_errors
            .validate()
            .map_err(|why| SceneError::Invalid {
                path: path.to_owned(),
                key: "pose-errors".to_owned(),
                why,
            })?;
        if let Some(s) = &self.scanner {
            s.validate().map_err(|(key, why)| SceneError::Invalid {
                path: path.to_owned(),
                key: format!("scanner.{key}"),
                why,
            })?;
        }
        Ok(())
    }

    /// Height of the scene's surface at (x, y): the ground plus the highest cone there (piles and lone
    /// cones; ramps and boxes are not counted), before any scoop.
    pub fn pile_height_at(&self, xy: DVec2) -> f64 {
        self.pile_height_at_time(xy, f64::NEG_INFINITY)
    }

    /// Whether a world point lies on a pile's surface at sim time `now_s` (within `tol` of it,
    /// vertically, and more than 5 cm above the ground): the pile mask of the truth.
    pub fn on_pile(&self, p: DVec3, tol: f64, now_s: f64) -> bool {
        let g = self.ground.height_at(p.truncate());
        let h = self.pile_height_at_time(p.truncate(), now_s);
        h - g > 0.05 && (p.z - h).abs() <= tol
    }

    /// [`pile_height_at`](Self::pile_height_at) after the scoops done by sim time `now_s`.
    pub fn pile_height_at_time(&self, xy: DVec2, now_s: f64) -> f64 {
        if self.scoops.iter().any(|s| s.at_s <= now_s && s.covers(xy)) {
            return self.ground.height_at(xy);
        }
        let mut z = self.ground.height_at(xy);
        for c in self.piles.iter().flat_map(|p| &p.cones).chain(&self.cones) {
            // A cone's apex stands `height` above the ground below it, and its surface falls by
            // height/radius per metre from there, whatever the ground does (as the ray caster has it).
            let base = self.ground.height_at(DVec2::from(c.apex));
            let d = (xy - DVec2::from(c.apex)).length();
            let mut cz = c.height * (1.0 - d / c.radius);
            if let Some(t) = c.top_height {
                cz = cz.min(t);
            }
            z = z.max(base + cz);
        }
        let g = self.ground.height_at(xy);
        for h in &self.heaps {
            z = z.max(g + h.height_at(xy));
        }
        z
    }
}

/// A heap at (12, 0), 3 m high at 35°, with roughness of first-octave amplitude `roughness`.
fn heap(roughness: f64, seed: u64) -> crate::heap::Heap {
    crate::heap::Heap {
        name: "heap".into(),
        center: [12.0, 0.0],
        height: 3.0,
        repose_deg: 35.0,
        roughness,
        roughness_scale: 2.0,
        seed,
        toe: None,
        boulders: Vec::new(),
        old_scoop: None,
    }
}

fn heap_scene(heaps: Vec<crate::heap::Heap>) -> Scene {
    Scene {
        heaps,
        ..Scene::default()
    }
}

impl Cone {
    /// Where the cone meets the ground along unit direction `u` from its axis: on level ground its
    /// radius; on sloping ground nearer uphill and further downhill.
    pub fn foot_radius(&self, ground: &Ground, u: DVec2) -> f64 {
        let a = DVec2::from(self.apex);
        let slope = DVec2::new(
            ground.height_at(a + DVec2::X) - ground.height_at(a),
            ground.height_at(a + DVec2::Y) - ground.height_at(a),
        );
        self.radius / (1.0 + self.radius / self.height * slope.dot(u))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_drifting_tilt_example_is_the_twin_cones_with_reversals_off_the_line_grid() {
        let path = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../examples/scenes/drifting-tilt.toml"
        );
        let s = Scene::load(path).unwrap();
        assert_eq!(s.piles, Scene::builtin("twin-cones").unwrap().piles);
        // An LMS111 line every 20 ms: the built-in tilt turns every 100 lines, this one every
        // 98.5, so its reversals walk across the lines and their gaps.
        let lines = |scanner: &crate::tilt_unit::ScannerConfig| scanner.half_period_s() / 0.02;
        assert!((lines(&crate::tilt_unit::ScannerConfig::default()) - 100.0).abs() < 1e-9);
        let drifting = lines(s.scanner.as_ref().unwrap());
        assert!((drifting - 98.522).abs() < 1e-3, "{drifting}");
    }

    #[test]
    fn pose_errors_come_from_the_scene_file_and_bad_ones_name_their_key() {
        let s = Scene::parse(
            "[pose-errors]\nnoise-m = 0.2\nnoise-heading-deg = 1.0\nlatency-s = 0.05\n",
            "site.toml",
        )
        .unwrap();
        assert_eq!(
            (
                s.pose_errors.noise_m,
                s.pose_errors.noise_heading_deg,
                s.pose_errors.latency_s
            ),
            (0.2, 1.0, 0.05)
        );
        assert!(Scene::parse("", "empty.toml").unwrap().pose_errors.is_off());
        let e = Scene::parse("[pose-errors]\nlatency-s = -1\n", "bad.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("bad.toml") && e.contains("latency-s"), "{e}");
        let e = Scene::parse("[pose-errors]\nlag = 1\n", "bad.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("lag"), "{e}");
    }

    #[test]
    fn rays_hit_ground_cone_top_ramp_and_box() {
        let scene = Scene::parse(
            r#"
            [[cone]]
            apex = [10.0, 0.0]
            height = 2.0
            radius = 2.0
            top-height = 1.0
            [[ramp]]
            foot = [0.0, 10.0]
            length = 4.0
            width = 2.0
            height = 2.0
            [[box]]
            center = [0.0, -10.0]
            size = [2.0, 2.0, 2.0]
            "#,
            "test.toml",
        )
        .unwrap();
        let rc = Raycaster::new(&scene);
        let g = &scene.ground;
        // Straight down onto the ground.
        let h = rc
            .cast(DVec3::new(0.0, 0.0, 3.0), -DVec3::Z, 50.0, g, 0.0)
            .unwrap();
        assert!((h.t - 3.0).abs() < 1e-9 && h.what == Surface::Ground);
        // Down onto the truncated top at z = 1.
        let h = rc
            .cast(DVec3::new(10.0, 0.3, 3.0), -DVec3::Z, 50.0, g, 0.0)
            .unwrap();
        assert!((h.t - 2.0).abs() < 1e-9 && h.what == Surface::Cone && h.normal == DVec3::Z);
        // Horizontally at z = 0.5 into the cone side: radius there is 1.5.
        let h = rc
            .cast(DVec3::new(0.0, 0.0, 0.5), DVec3::X, 50.0, g, 0.0)
            .unwrap();
        assert!((h.t - 8.5).abs() < 1e-9, "{h:?}");
        // Down onto the ramp halfway: height 1.
        let h = rc
            .cast(DVec3::new(2.0, 10.0, 5.0), -DVec3::Z, 50.0, g, 0.0)
            .unwrap();
        assert!((h.t - 4.0).abs() < 1e-9 && h.what == Surface::Ramp, "{h:?}");
        // Sideways into the box face at x = -1.
        let h = rc
            .cast(DVec3::new(-5.0, -10.0, 1.0), DVec3::X, 50.0, g, 0.0)
            .unwrap();
        assert!(
            (h.t - 4.0).abs() < 1e-9 && h.what == Surface::Box && h.normal == -DVec3::X,
            "{h:?}"
        );
        // Up into the sky: nothing.
        assert!(
            rc.cast(DVec3::new(0.0, 0.0, 3.0), DVec3::Z, 50.0, g, 0.0)
                .is_none()
        );
    }

    #[test]
    fn tilted_ground_carries_the_cone() {
        let scene = Scene::parse(
            "[ground]\npoint = [0.0, 0.0, 0.0]\nnormal = [-0.1, 0.0, 1.0]\n[[cone]]\napex = [10.0, 0.0]\nheight = 2.0\nradius = 2.0\n",
            "t.toml",
        )
        .unwrap();
        let rc = Raycaster::new(&scene);
        // Ground height at x = 10 is 1.0; apex at 3.0.
        let h = rc
            .cast(
                DVec3::new(10.0, 0.0, 5.0),
                -DVec3::Z,
                50.0,
                &scene.ground,
                0.0,
            )
            .unwrap();
        assert!((h.t - 2.0).abs() < 1e-9, "{h:?}");
    }

    #[test]
    fn a_scoop_takes_the_material_out_from_its_time_on() {
        let mut scene = Scene::parse(
            "[[pile]]\ncones = [{ apex = [10.0, 0.0], height = 2.0, radius = 2.0 }]\n\
             [[scoop]]\nat-s = 5.0\ncenter = [8.0, 0.0]\nheading-deg = 0.0\nwidth = 1.0\ndepth = 1.0\n",
            "s.toml",
        )
        .unwrap();
        let rc = Raycaster::new(&scene);
        let g = scene.ground;
        // Straight down at x = 8.5: the cone (height 0.5) before, the ground after.
        let down = |t| {
            rc.cast(DVec3::new(8.5, 0.0, 3.0), -DVec3::Z, 50.0, &g, t)
                .unwrap()
        };
        assert!((down(4.0).t - 2.5).abs() < 1e-9 && matches!(down(4.0).what, Surface::Pile(0)));
        assert!((down(6.0).t - 3.0).abs() < 1e-9 && down(6.0).what == Surface::Ground);
        // Level at z = 0.5: the flank at x = 8.5 before, the notch's cut face at x = 9 after.
        let level = |t| {
            rc.cast(DVec3::new(0.0, 0.0, 0.5), DVec3::X, 50.0, &g, t)
                .unwrap()
        };
        assert!((level(4.0).t - 8.5).abs() < 1e-9);
        let cut = level(6.0);
        assert!(
            (cut.t - 9.0).abs() < 1e-6 && cut.normal == -DVec3::X,
            "{cut:?}"
        );
        // Beside the notch nothing changed.
        let side = rc
            .cast(DVec3::new(8.5, 0.8, 3.0), -DVec3::Z, 50.0, &g, 6.0)
            .unwrap();
        assert!(matches!(side.what, Surface::Pile(0)));
        // The truth agrees.
        assert!(scene.on_pile(DVec3::new(8.5, 0.0, 0.5), 0.01, 4.0));
        assert!(!scene.on_pile(DVec3::new(8.5, 0.0, 0.5), 0.01, 6.0));
        scene.scoops.clear();
        assert!(scene.on_pile(DVec3::new(8.5, 0.0, 0.5), 0.01, 6.0));
    }

    #[test]
    fn every_builtin_loads_and_validates() {
        for name in BUILTIN_NAMES {
            let s = Scene::builtin(name).unwrap();
            s.validate(name).unwrap();
        }
        // The ramp stands higher than the pile's foot and is drivable (under 10°).
        let s = Scene::builtin("pile-ramp").unwrap();
        let r = s.ramps[0];
        assert!(r.height > 1.0 && (r.height / r.length).atan().to_degrees() < 10.0);
    }

    #[test]
    fn errors_name_the_key() {
        let e = Scene::parse(
            "[[cone]]\napex = [1.0, 2.0]\nheight = -1.0\nradius = 2.0\n",
            "s.toml",
        )
        .unwrap_err();
        assert_eq!(
            e.to_string(),
            "scene s.toml: cone[0].height/radius: must be positive"
        );
        let e = Scene::parse("[ground]\npont = [0.0, 0.0, 0.0]\n", "s.toml").unwrap_err();
        assert!(
            e.to_string().contains("unknown field `pont`") && e.to_string().contains("line 2"),
            "{e}"
        );
        assert!(matches!(
            Scene::load("builtin:nope"),
            Err(SceneError::UnknownBuiltin(_))
        ));
    }
}
