//! The paper's quantities (section III), each one function of an attack frame and the surface.
//!
//! In the attack frame u runs along the heading into the pile and v to the left; the bucket
//! trajectory is the box u ∈ [0, depth], v ∈ [−width/2, width/2] ahead of the attack point.
//!
//! - **A_C** (eq. 1): Σ vᵢ|wᵢ| over the columns of the column model, vᵢ the part of column i's volume
//!   inside the trajectory (each column square clipped by Sutherland–Hodgman against the trajectory's
//!   left and right halves, so the lateral moment ∫|v| is exact per piece) and wᵢ its lateral
//!   distance from the bucket's centre line. Lower is better (volume near the centre).
//! - **A'_C**: Σ hᵢ|wᵢ| over the discrete columns whose centres lie in the trajectory ([9]).
//! - **B_C, B_S** (eqs. 2, 3): the two-part bucket of Singh & Cannon, placed with its front corners on
//!   the pile's edge: slid along the heading until a front corner touches the surface, the bucket's
//!   footprint u ∈ [u_c − length, u_c] split at v = 0; B_C = V_l + V_r, B_S = |V_l − V_r|/(V_l + V_r).
//! - **C_C, C_S** (eqs. 4, 5): the trajectory cut into thirds across; C_C = V_c / max(V_l', V_r') − 1,
//!   C_S = |V_l' − V_r'|/(V_l' + V_r').
//! - **D_C, D_S** (eqs. 8, 9): a quadric fitted to the points in the trajectory, in the rotated
//!   principal frame; see [`quadric`].
//!
//! Volumes (B, C) are under the triangulated surface; signed sideloads (positive: heavier on the
//! left) are kept beside the paper's unsigned ones.

use crate::eigen::eigen_sym3;
use crate::features::Moments;
use crate::params::BucketParams;
use crate::polygon::{Region, area_and_centroid_v, clip_to_region};
use crate::surface::{AttackFrame, Columns, Tin};
use glam::DVec3;

/// Volumes below this are "nothing", m³ (ratios of nothing are 0).
pub const VOLUME_EPSILON: f64 = 1e-6;

/// The trajectory box of a bucket.
pub fn trajectory(b: &BucketParams) -> Region {
    Region {
        u0: 0.0,
        u1: b.depth_m,
        v0: -b.width_m / 2.0,
        v1: b.width_m / 2.0,
    }
}

/// Column moments: A_C (clipped, eq. 1), A'_C (discrete) and the trajectory's coverage (the fraction
/// of the columns centred in it that hold observations).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ColumnMoments {
    /// A_C, m⁴.
    pub clipped: f64,
    /// A'_C, m².
    pub discrete: f64,
    /// Observed fraction of the trajectory's columns, 0–1.
    pub coverage: f64,
    /// Σ hᵢ over the discrete columns with observations, m.
    pub discrete_heights: f64,
    /// Mean |wᵢ| of those columns' centres, m.
    pub discrete_mean_lateral: f64,
    /// The columns' own volume inside the trajectory (their heights over their clipped areas), m³:
    /// A_C's normaliser, from the same model as A_C.
    pub volume: f64,
}

/// A_C, A'_C and coverage.
pub fn column_moments(cols: &Columns, f: &AttackFrame, b: &BucketParams) -> ColumnMoments {
    let traj = trajectory(b);
    let left = Region { v0: 0.0, ..traj };
    let right = Region { v1: 0.0, ..traj };
    let (lo, hi) = f.bbox(&traj);
    let (mut clipped, mut discrete, mut volume) = (0.0, 0.0, 0.0);
    let (mut centred, mut seen) = (0u32, 0u32);
    let (mut heights, mut lateral) = (0.0, 0.0);
    cols.around(lo, hi, |i, j, h| {
        let centre = f.local(cols.centre(i, j).extend(0.0));
        if traj.contains(centre.x, centre.y) {
            centred += 1;
            if let Some(h) = h {
                seen += 1;
                discrete += h * centre.y.abs();
                heights += h;
                lateral += centre.y.abs();
            }
        }
        let Some(h) = h else { return };
        let square = cols.square(i, j, h).map(|p| f.local(p));
        for half in [&left, &right] {
            let piece = clip_to_region(&square, half);
            let (a, v) = area_and_centroid_v(&piece);
            clipped += h * a * v.abs();
            volume += h * a;
        }
    });
    ColumnMoments {
        clipped,
        discrete,
        coverage: if centred == 0 {
            0.0
        } else {
            f64::from(seen) / f64::from(centred)
        },
        discrete_heights: heights,
        discrete_mean_lateral: if seen == 0 {
            0.0
        } else {
            lateral / f64::from(seen)
        },
        volume,
    }
}

/// (left − right)/(left + right), 0 when both are nothing: a sideload with its sign.
fn left_share(left: f64, right: f64) -> f64 {
    let t = left + right;
    if t < VOLUME_EPSILON {
        0.0
    } else {
        (left - right) / t
    }
}

/// The two-part bucket (B).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TwoPart {
    /// Volume in the left half, m³.
    pub left: f64,
    /// Volume in the right half, m³.
    pub right: f64,
    /// Where the front corners ended up, u, m.
    pub front_u: f64,
}

impl TwoPart {
    /// B_C = V_l + V_r (eq. 2).
    pub fn convexity(&self) -> f64 {
        self.left + self.right
    }

    /// Signed sideload (V_l − V_r)/(V_l + V_r); 0 for an empty bucket.
    pub fn side(&self) -> f64 {
        left_share(self.left, self.right)
    }

    /// B_S = |V_l − V_r|/(V_l + V_r) (eq. 3).
    pub fn sideload(&self) -> f64 {
        self.side().abs()
    }
}

/// Heights above this count as "the pile has begun" for the bucket's corners, m.
pub const TOUCH_HEIGHT_M: f64 = 0.05;

/// The touch point is solved to this, m (bisection on the TIN after the march).
pub const TOUCH_TOLERANCE_M: f64 = 0.001;

/// Where a line first rises above [`TOUCH_HEIGHT_M`]: `above(u)` is marched from `from` in steps
/// of `step` up to `to`, and the first crossing is bisected to [`TOUCH_TOLERANCE_M`]. `Err(())`
/// when the line is above already at `from`; `Ok(to)` when it never rises.
fn first_rise(above: impl Fn(f64) -> bool, from: f64, to: f64, step: f64) -> Result<f64, ()> {
    if above(from) {
        return Err(());
    }
    let step = step.max(TOUCH_TOLERANCE_M);
    let mut u = from;
    while u < to {
        let next = (u + step).min(to);
        if above(next) {
            // The crossing lies in (u, next]: halve it down to the tolerance.
            let (mut lo, mut hi) = (u, next);
            while hi - lo > TOUCH_TOLERANCE_M {
                let mid = 0.5 * (lo + hi);
                if above(mid) {
                    hi = mid;
                } else {
                    lo = mid;
                }
            }
            return Ok(hi);
        }
        u = next;
    }
    Ok(to)
}

/// `u0..u1` of an attack frame, left (0..half) and right (−half..0) of its centre line.
fn halves(u0: f64, u1: f64, half: f64) -> [Region; 2] {
    let left = Region {
        u0,
        u1,
        v0: 0.0,
        v1: half,
    };
    let right = Region {
        v0: -half,
        v1: 0.0,
        ..left
    };
    [left, right]
}

/// The two-part bucket slid along the heading until a front corner touches the pile: each corner's
/// line is marched in steps of `step` from a bucket length behind the attack point to the
/// trajectory's end, and the first crossing of [`TOUCH_HEIGHT_M`] is then bisected on the TIN to
/// [`TOUCH_TOLERANCE_M`]. (Stopping at the march's lattice put the bucket up to a step past the
/// touch point: at the 0.15 m TIN cell, up to 0.03 m³ against convexity signals of 0.005 m³.)
pub fn two_part(tin: &Tin, f: &AttackFrame, b: &BucketParams, step: f64) -> TwoPart {
    let front_u = two_part_front(tin, f, b, step);
    let [left, right] = tin.volumes_in(f, &two_part_regions(front_u, b));
    TwoPart {
        left,
        right,
        front_u,
    }
}

/// Where B's front corners touch (see [`two_part`]).
fn two_part_front(tin: &Tin, f: &AttackFrame, b: &BucketParams, step: f64) -> f64 {
    let half = b.width_m / 2.0;
    let touch = |v: f64| {
        let above = |u: f64| {
            tin.height_at(f.ground(u, v))
                .is_some_and(|h| h > TOUCH_HEIGHT_M)
        };
        // A corner already on the pile a bucket length behind touches there.
        first_rise(above, -b.length_m, b.depth_m, step).unwrap_or(-b.length_m)
    };
    touch(half).min(touch(-half))
}

/// B's halves with its front at `front_u`.
fn two_part_regions(front_u: f64, b: &BucketParams) -> [Region; 2] {
    halves(front_u - b.length_m, front_u, b.width_m / 2.0)
}

/// What a bucket pass would take (method F, beyond the paper): the TIN's volume over the
/// trajectory's footprint (`depth-m` deep, `width-m` wide) from where the lip meets the pile,
/// split at the centre line.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fill {
    /// Volume in the left half, m³.
    pub left: f64,
    /// Volume in the right half, m³.
    pub right: f64,
    /// Where the lip meets the pile ([`lip_height`] rises above [`TOUCH_HEIGHT_M`]), u, m.
    pub start_u: f64,
}

impl Fill {
    /// The useful fill: the load times one minus its sideload, (V_l + V_r)(1 − |V_l − V_r|/(V_l +
    /// V_r)) = 2 min(V_l, V_r), m³. What sits unevenly is what a bucket spills or drags sideways.
    pub fn useful(&self) -> f64 {
        2.0 * self.left.min(self.right)
    }

    /// Signed sideload (V_l − V_r)/(V_l + V_r).
    pub fn side(&self) -> f64 {
        left_share(self.left, self.right)
    }
}

/// Method F at one pose. The start is where the mean height across the lip first rises above
/// [`TOUCH_HEIGHT_M`] ([`lip_height`]; marched from a bucket length behind the attack point in
/// steps of `step`, then bisected to [`TOUCH_TOLERANCE_M`]; the attack point itself if the lip
/// is on the pile from its first step), so a foot estimated a little off the pile's edge neither
/// gains nor loses: what the fill judges is the place along the edge and the heading.
pub fn fill(tin: &Tin, f: &AttackFrame, b: &BucketParams, step: f64) -> Fill {
    let start = fill_start(tin, f, b, step);
    let [left, right] = tin.volumes_in(f, &fill_regions(start, b));
    Fill {
        left,
        right,
        start_u: start,
    }
}

/// Where F's pass begins (see [`fill`]).
fn fill_start(tin: &Tin, f: &AttackFrame, b: &BucketParams, step: f64) -> f64 {
    let lip = |u: f64| lip_height(tin, f, b, u).unwrap_or(0.0);
    // Already on the pile a bucket length behind: the attack point stands on it (or faces away
    // from it), and the pass begins where it stands.
    first_crossing(lip, TOUCH_HEIGHT_M, -b.length_m, b.depth_m, 2.0 * step).unwrap_or(0.0)
}

/// Where `value` first rises above `threshold`: marched from `from` in steps of `step` up to
/// `to`, the crossing then solved by false position with the Illinois step (an end kept twice
/// has its value halved). The TIN's heights are piecewise linear along a line, so once the
/// bracket is within one piece the root is exact: it is solved to a nanometre of height, not to
/// a bracket's width, so that the same surface moved anywhere gives the same start (a start
/// 1 mm off moves a pass's fill by 2e-3 m³). `Err(())` when above already at `from`; `Ok(to)`
/// when it never rises.
fn first_crossing(
    value: impl Fn(f64) -> f64,
    threshold: f64,
    from: f64,
    to: f64,
    step: f64,
) -> Result<f64, ()> {
    let g = |u: f64| value(u) - threshold;
    let mut g_u = g(from);
    if g_u > 0.0 {
        return Err(());
    }
    let step = step.max(TOUCH_TOLERANCE_M);
    let mut u = from;
    while u < to {
        let next = (u + step).min(to);
        let g_next = g(next);
        if g_next > 0.0 {
            return Ok(illinois(g, (u, g_u), (next, g_next)));
        }
        u = next;
        g_u = g_next;
    }
    Ok(to)
}

/// The root of `g` between `lo` (g ≤ 0) and `hi` (g > 0), by false position with the Illinois
/// step, to 1e-9 of `g` or 1e-9 m of bracket.
fn illinois(g: impl Fn(f64) -> f64, lo: (f64, f64), hi: (f64, f64)) -> f64 {
    let ((mut lo, mut g_lo), (mut hi, mut g_hi)) = (lo, hi);
    let mut kept = 0i8; // −1: lo was kept last, +1: hi was
    for _ in 0..60 {
        let mut m = (lo * g_hi - hi * g_lo) / (g_hi - g_lo);
        if !(m > lo && m < hi) {
            m = 0.5 * (lo + hi);
        }
        let g_m = g(m);
        if g_m.abs() <= 1e-9 {
            return m;
        }
        if g_m > 0.0 {
            (hi, g_hi) = (m, g_m);
            if kept == -1 {
                g_lo *= 0.5;
            }
            kept = -1;
        } else {
            (lo, g_lo) = (m, g_m);
            if kept == 1 {
                g_hi *= 0.5;
            }
            kept = 1;
        }
        if hi - lo <= 1e-9 {
            break;
        }
    }
    (lo * g_hi - hi * g_lo) / (g_hi - g_lo)
}

/// Samples across the lip for [`lip_height`].
const LIP_SAMPLES: u32 = 11;

/// The TIN's mean height across the bucket's lip at `u` ([`LIP_SAMPLES`] heights evenly across
/// its width; over those the TIN covers, `None` if it covers none): the material the lip meets.
/// Why the lip and not the centre line alone: a 2.5 m lip meets a crease's flanks before its
/// middle meets the crease, and a cone's front in the middle first; and at 20 m, 5 cm of range
/// noise is a few cm of height at the toe, so one height's crossing of 5 cm moved F's start by
/// 6–12 cm (σ, far-pile), about 10 % of a pass's fill, and a ranking by F took the candidate
/// whose noise had started it latest. Across the lip the noise averages down.
pub fn lip_height(tin: &Tin, f: &AttackFrame, b: &BucketParams, u: f64) -> Option<f64> {
    let (mut n, mut sum) = (0u32, 0.0);
    for k in 0..LIP_SAMPLES {
        let v = b.width_m * (f64::from(k) / f64::from(LIP_SAMPLES - 1) - 0.5);
        if let Some(h) = tin.height_at(f.ground(u, v)) {
            n += 1;
            sum += h;
        }
    }
    (n > 0).then(|| sum / f64::from(n))
}

/// F's halves for a pass from `start`.
fn fill_regions(start: f64, b: &BucketParams) -> [Region; 2] {
    halves(start, start + b.depth_m, b.width_m / 2.0)
}

/// The three-part bucket (C) over the trajectory.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ThreePart {
    /// Volume in the left third, m³.
    pub left: f64,
    /// Volume in the centre third, m³.
    pub centre: f64,
    /// Volume in the right third, m³.
    pub right: f64,
}

/// C_C is capped here (a centre with nothing on either side would be infinitely convex).
pub const CONVEXITY_CAP: f64 = 10.0;

impl ThreePart {
    /// C_C = V_c / max(V_l, V_r) − 1 (eq. 4).
    pub fn convexity(&self) -> f64 {
        let side = self.left.max(self.right);
        if self.centre < VOLUME_EPSILON && side < VOLUME_EPSILON {
            return 0.0;
        }
        (self.centre / side.max(VOLUME_EPSILON) - 1.0).min(CONVEXITY_CAP)
    }

    /// Signed sideload (V_l − V_r)/(V_l + V_r).
    pub fn side(&self) -> f64 {
        left_share(self.left, self.right)
    }

    /// C_S = |V_l − V_r|/(V_l + V_r) (eq. 5).
    pub fn sideload(&self) -> f64 {
        self.side().abs()
    }

    /// Volume in the whole trajectory, m³.
    pub fn total(&self) -> f64 {
        self.left + self.centre + self.right
    }
}

/// The three thirds of the trajectory.
pub fn three_part(tin: &Tin, f: &AttackFrame, b: &BucketParams) -> ThreePart {
    let [left, centre, right] = tin.volumes_in(f, &three_part_regions(b));
    ThreePart {
        left,
        centre,
        right,
    }
}

/// C's thirds: left, centre, right.
fn three_part_regions(b: &BucketParams) -> [Region; 3] {
    let t = trajectory(b);
    let third = b.width_m / 3.0;
    let half = b.width_m / 2.0;
    [
        Region {
            v0: half - third,
            v1: half,
            ..t
        },
        Region {
            v0: -third / 2.0,
            v1: third / 2.0,
            ..t
        },
        Region {
            v0: -half,
            v1: -half + third,
            ..t
        },
    ]
}

/// B, F and C at one pose in one query of the TIN (their seven regions share the bins and the
/// boundary triangles' turn into the attack frame): each the same to the bit as alone.
pub fn buckets(
    tin: &Tin,
    f: &AttackFrame,
    b: &BucketParams,
    step: f64,
) -> (TwoPart, Fill, ThreePart) {
    let front_u = two_part_front(tin, f, b, step);
    let start = fill_start(tin, f, b, step);
    let [bl, br] = two_part_regions(front_u, b);
    let [fl, fr] = fill_regions(start, b);
    let [cl, cc, cr] = three_part_regions(b);
    let [vbl, vbr, vfl, vfr, vcl, vcc, vcr] = tin.volumes_in(f, &[bl, br, fl, fr, cl, cc, cr]);
    (
        TwoPart {
            left: vbl,
            right: vbr,
            front_u,
        },
        Fill {
            left: vfl,
            right: vfr,
            start_u: start,
        },
        ThreePart {
            left: vcl,
            centre: vcc,
            right: vcr,
        },
    )
}

/// The rotated principal quadric z = a x² + b xy + c y² + d x + e y + f of a patch (Algorithm 1).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Quadric {
    /// x² (horizontal curvature term): D_C = −a.
    pub a: f64,
    /// xy.
    pub b: f64,
    /// y² (along the slope).
    pub c: f64,
    /// x (horizontal slope): D_S = |d|; d > 0 rises to the left.
    pub d: f64,
    /// y.
    pub e: f64,
    /// Constant.
    pub f: f64,
    /// The TLS plane normal (ground frame, up).
    pub normal: DVec3,
    /// Points fitted.
    pub points: u32,
}

impl Quadric {
    /// D_C = −a (eq. 8): positive where the face bulges out across the bucket.
    pub fn convexity(&self) -> f64 {
        -self.a
    }

    /// D_S = |d| (eq. 9).
    pub fn sideload(&self) -> f64 {
        self.d.abs()
    }
}

/// Fewer points than this fit no quadric: twice its six unknowns.
pub const QUADRIC_MIN_POINTS: usize = 12;

/// Fits the rotated principal quadric to `points` (ground frame) of the patch under attack frame
/// `f`, whose trajectory spans `extent` metres (for conditioning).
///
/// Our reading of the paper: eq. 7's frame r₃ = n, r₂ = (z × n)/|z × n|, r₁ = r₃ × r₂ puts r₁ up
/// the slope and r₂ across it, so the printed quadric's `a` would be the curvature *along* the slope
/// and `d` the up-slope term, which contradicts the text ("the horizontal curvature corresponds to
/// a", "the sideload can be estimated by the horizontal slope term d"). We implement the intent:
/// x is the horizontal axis across the bucket (the attack frame's left, v), y runs up the slope
/// and z along the normal. The normal is the TLS normal of the patch with its component along the
/// bucket's lateral axis removed (n' = n − (n·l)l), so that x is exactly the level bucket's edge: a
/// face that rises to one side is then seen as a slope term d instead of being absorbed by a tilted
/// plane, which is what a sideways load is. The origin is the patch centroid and a constant f is
/// fitted, so neither biases a or d. The fit is linear least squares on the z residuals in closed
/// form (normal equations, Cholesky); the paper's BFGS minimises the same sum of squares.
pub fn quadric(points: &[DVec3], f: &AttackFrame, extent: f64) -> Option<Quadric> {
    if points.len() < QUADRIC_MIN_POINTS {
        return None;
    }
    let origin = points[0];
    let mut m = Moments::default();
    for p in points {
        m.add(*p - origin);
    }
    let centroid = origin + m.sum / f64::from(m.n);
    let e = eigen_sym3(&m.covariance())?;
    let n = if e.smallest.z < 0.0 {
        -e.smallest
    } else {
        e.smallest
    };
    let l = f.left().extend(0.0);
    let n_level = n - l * n.dot(l);
    if n_level.length() < 1e-6 {
        return None; // a face whose normal lies along the bucket's edge: nothing to attack
    }
    let zr = n_level.normalize();
    let xr = l;
    let yr = l.cross(zr);
    let s = (extent / 2.0).max(1e-3);
    let mut ata = nalgebra::Matrix6::<f64>::zeros();
    let mut atb = nalgebra::Vector6::<f64>::zeros();
    for p in points {
        let d = *p - centroid;
        let (x, y, z) = (d.dot(xr) / s, d.dot(yr) / s, d.dot(zr));
        let phi = nalgebra::Vector6::new(x * x, x * y, y * y, x, y, 1.0);
        ata.syger(1.0, &phi, &phi, 1.0);
        atb.axpy(z, &phi, 1.0);
    }
    // Points on a line or a narrow strip leave the six terms undetermined: the normal equations'
    // Cholesky factor then has a pivot many orders below the largest (the coordinates are scaled
    // to the patch, so a well-spread patch's pivots are within a few orders of each other).
    let chol = ata.cholesky()?;
    let diag = chol.l_dirty().diagonal();
    let (lo, hi) = diag.iter().fold((f64::INFINITY, 0.0f64), |(lo, hi), d| {
        (lo.min(*d), hi.max(*d))
    });
    if lo.is_nan() || lo <= 1e-6 * hi {
        return None;
    }
    let beta = chol.solve(&atb);
    if beta.iter().any(|v| !v.is_finite()) {
        return None;
    }
    Some(Quadric {
        a: beta[0] / (s * s),
        b: beta[1] / (s * s),
        c: beta[2] / (s * s),
        d: beta[3] / s,
        e: beta[4] / s,
        f: beta[5],
        normal: n,
        points: points.len() as u32,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::DVec2;

    fn bucket() -> BucketParams {
        BucketParams::default()
    }

    /// An analytic surface sampled on a grid: its TIN (heights clamped at 0), columns and points.
    struct Shape {
        tin: Tin,
        cols: Columns,
        points: Vec<DVec3>,
    }

    fn shape(h: impl Fn(f64, f64) -> f64, lo: DVec2, hi: DVec2, step: f64) -> Shape {
        let mut pts = Vec::new();
        // Samples at cell centres, so that each column's mean is its centre's height.
        let (nx, ny) = (((hi.x - lo.x) / step) as i32, ((hi.y - lo.y) / step) as i32);
        for i in 0..nx {
            for j in 0..ny {
                let (x, y) = (
                    lo.x + (f64::from(i) + 0.5) * step,
                    lo.y + (f64::from(j) + 0.5) * step,
                );
                pts.push(DVec3::new(x, y, h(x, y)));
            }
        }
        let clamped: Vec<DVec3> = pts
            .iter()
            .map(|p| DVec3::new(p.x, p.y, p.z.max(0.0)))
            .collect();
        Shape {
            tin: Tin::build(clamped.clone(), 0.5),
            cols: Columns::build(&clamped, 0.5),
            points: pts,
        }
    }

    fn in_trajectory(s: &Shape, f: &AttackFrame, b: &BucketParams) -> Vec<DVec3> {
        let t = trajectory(b);
        s.points
            .iter()
            .copied()
            .filter(|p| {
                let l = f.local(*p);
                t.contains(l.x, l.y)
            })
            .collect()
    }

    /// The paper's simulated pile: two cones (h 3, r 6) at y = ±2.2 with a hollow along y = 0.
    fn twin(x: f64, y: f64) -> f64 {
        let cone = |cy: f64| 3.0 * (1.0 - ((x * x + (y - cy) * (y - cy)).sqrt() / 6.0));
        cone(2.2).max(cone(-2.2)).max(0.0)
    }

    /// The foot of cone (0, 2.2) on its −x side, away from the hollow, heading into it; and the
    /// foot of the hollow, heading along it.
    fn flank_and_hollow() -> (AttackFrame, AttackFrame) {
        let a = 30f64.to_radians(); // 30° round the cone from −x, away from the hollow
        let foot = DVec2::new(-6.0 * a.cos(), 2.2 + 6.0 * a.sin());
        let flank = AttackFrame::new(foot, -a);
        let hollow = AttackFrame::new(DVec2::new(-(36.0f64 - 2.2 * 2.2).sqrt(), 0.0), 0.0);
        (flank, hollow)
    }

    #[test]
    fn a_on_a_plane_is_the_closed_form_and_a_discrete_the_column_sum() {
        let s = 0.5;
        let sh = shape(
            |x, _| s * x.max(0.0),
            DVec2::new(-3.0, -3.0),
            DVec2::new(5.0, 3.0),
            0.05,
        );
        let b = bucket();
        let f = AttackFrame::new(DVec2::ZERO, 0.0);
        let m = column_moments(&sh.cols, &f, &b);
        // ∫₀^d ∫ s u |v| dv du = s d² w² / 8 (columns aligned with the trajectory; midpoint heights).
        let want = s * b.depth_m.powi(2) * b.width_m.powi(2) / 8.0;
        assert!(
            (m.clipped - want).abs() / want < 0.02,
            "{} vs {want}",
            m.clipped
        );
        // Discrete: centres u ∈ {0.25, 0.75, 1.25}, |v| ∈ {0.25, 0.75, 1.25} on both sides (centres
        // on the trajectory's edge count): s · 2.25 · 4.5.
        assert!((m.discrete - s * 2.25 * 4.5).abs() < 1e-9, "{}", m.discrete);
        assert_eq!(m.coverage, 1.0);
        // 18 columns: heights s·u at u ∈ {0.25, 0.75, 1.25}, once per v of six; mean |v| 0.75.
        assert!(
            (m.discrete_heights - 6.0 * s * 2.25).abs() < 1e-9,
            "{}",
            m.discrete_heights
        );
        assert!(
            (m.discrete_mean_lateral - 0.75).abs() < 1e-12,
            "{}",
            m.discrete_mean_lateral
        );
        // Off the data altogether: nothing seen, and no NaN from the empty means.
        let away = column_moments(&sh.cols, &AttackFrame::new(DVec2::new(40.0, 0.0), 0.0), &b);
        assert_eq!(
            (away.coverage, away.discrete_mean_lateral, away.clipped),
            (0.0, 0.0, 0.0)
        );
        assert_eq!(left_share(0.0, 0.0), 0.0);
        assert_eq!(left_share(VOLUME_EPSILON / 2.0, 0.0), 0.0);
        assert_eq!(
            left_share(VOLUME_EPSILON, 0.0),
            1.0,
            "ε itself is something"
        );
        // C's convexity: nothing in the centre third between full sides is −1 (a gap), not 0.
        let gap = ThreePart {
            left: 1.0,
            centre: 0.0,
            right: 2.0,
        };
        assert_eq!(gap.convexity(), -1.0);
        let nothing = ThreePart {
            left: 0.0,
            centre: 0.0,
            right: 0.0,
        };
        assert_eq!(nothing.convexity(), 0.0);
        let peak = ThreePart {
            left: 0.0,
            centre: 1.0,
            right: 0.0,
        };
        assert_eq!(peak.convexity(), CONVEXITY_CAP);
        assert!((left_share(3.0, 1.0) - 0.5).abs() < 1e-12);
        // Swapped axes (heading along y) would find the plane's side: a different, wrong value.
        let sideways = column_moments(
            &sh.cols,
            &AttackFrame::new(DVec2::ZERO, 90f64.to_radians()),
            &b,
        );
        assert!(
            (sideways.clipped - want).abs() / want > 0.3,
            "{}",
            sideways.clipped
        );
    }

    #[test]
    fn a_puts_less_volume_far_from_the_centre_on_a_flank_than_in_the_hollow() {
        let sh = shape(twin, DVec2::new(-9.0, -9.0), DVec2::new(9.0, 9.0), 0.05);
        let b = bucket();
        let (flank, hollow) = flank_and_hollow();
        let mean_lateral = |f: &AttackFrame| {
            let m = column_moments(&sh.cols, f, &b);
            m.clipped / three_part(&sh.tin, f, &b).total()
        };
        // Flat: w/4 = 0.625 m. A convex face holds its volume nearer the centre line.
        let (fl, ho) = (mean_lateral(&flank), mean_lateral(&hollow));
        assert!(
            fl < b.width_m / 4.0 && ho > b.width_m / 4.0,
            "flank {fl} hollow {ho}"
        );
    }

    #[test]
    fn b_on_a_plane_a_flank_a_hollow_and_a_skewed_edge() {
        let b = bucket();
        // A straight edge: the corners touch at u = 0 and the bucket holds nothing.
        let plane = shape(
            |x, _| 0.5 * x.max(0.0),
            DVec2::new(-3.0, -3.0),
            DVec2::new(5.0, 3.0),
            0.05,
        );
        let f0 = AttackFrame::new(DVec2::ZERO, 0.0);
        let straight = two_part(&plane.tin, &f0, &b, 0.025);
        // (Only the wedge below the touch height: w · (h_t/s) · h_t / 2 ≈ 0.006 m³.)
        assert!(
            straight.convexity() < 0.008 && straight.front_u.abs() < 0.15,
            "{straight:?}"
        );
        // A cone's flank bulges between the corners into the bucket.
        let sh = shape(twin, DVec2::new(-9.0, -9.0), DVec2::new(9.0, 9.0), 0.05);
        let (flank, hollow) = flank_and_hollow();
        let p = two_part(&sh.tin, &flank, &b, 0.025);
        // The bulge between a chord of half-width 1.25 and a circle of radius 6 (sagitta 0.13 m, the
        // same slope as the plane): about 0.005 m³ more than the straight edge.
        assert!(
            p.convexity() > straight.convexity() + 0.003 && p.front_u > 0.1,
            "{p:?}"
        );
        assert!(p.sideload() < 0.2, "{p:?}");
        // The hollow: the corners land on the flanks, the middle is lower: nothing inside.
        let p = two_part(&sh.tin, &hollow, &b, 0.025);
        assert!(p.convexity() < straight.convexity() + 0.001, "{p:?}");
        // An edge skewed so that it is nearer on the right: the right corner touches first and the
        // right half takes the load (signed side < 0); mirrored, the left.
        let skew = shape(
            |x, y| 0.5 * (x - 0.2 * y).max(0.0),
            DVec2::new(-4.0, -4.0),
            DVec2::new(5.0, 4.0),
            0.05,
        );
        let p = two_part(&skew.tin, &f0, &b, 0.025);
        assert!(p.side() < -0.9 && p.right > 0.0, "{p:?}");
        let mirrored = shape(
            |x, y| 0.5 * (x + 0.2 * y).max(0.0),
            DVec2::new(-4.0, -4.0),
            DVec2::new(5.0, 4.0),
            0.05,
        );
        let p = two_part(&mirrored.tin, &f0, &b, 0.025);
        assert!(p.side() > 0.9 && p.left > 0.0, "{p:?}");
    }

    #[test]
    fn b_touches_to_a_centimetre_at_the_production_lattice() {
        // A face rising at slope s from u = e (an edge off the march's 0.15 m lattice): the corner
        // touches where s (u − e) = TOUCH_HEIGHT_M, and each half holds the wedge behind it:
        // V_half = (w/2) s ∫ (u − e)₊ du over [front − L, front] = (w/2) s (front − e)²/2 when
        // the bucket's back is behind the edge. (Stopping at the lattice put the front at the
        // next multiple of 0.15 m from −L: 0.118 m past for the edge at 0.149.)
        let b = bucket();
        let s = 0.6;
        for e in [0.0, 0.037, 0.081, 0.113, 0.149] {
            let sh = shape(
                move |x, _| s * (x - e).max(0.0),
                DVec2::new(-3.0, -3.0),
                DVec2::new(4.0, 3.0),
                0.05,
            );
            let f = AttackFrame::new(DVec2::ZERO, 0.0);
            let p = two_part(&sh.tin, &f, &b, b.tin_cell_m);
            let want = e + TOUCH_HEIGHT_M / s;
            assert!(
                (p.front_u - want).abs() < 0.01,
                "edge at {e}: front {} want {want}",
                p.front_u
            );
            let half = b.width_m / 2.0 * s * (p.front_u - e).powi(2) / 2.0;
            assert!(
                (p.left - half).abs() < 1e-3 && (p.right - half).abs() < 1e-3,
                "{p:?}"
            );
        }
    }

    #[test]
    fn the_fill_is_the_closed_form_on_a_face_and_counts_only_what_sits_evenly() {
        // z = s (u − e)₊ + t v: from the edge the footprint holds, per half,
        // ∫₀ᵈ∫ (s u' + t v) dv du' = (w/2) s d²/2 ± t d (w/2)²/2; useful = 2 × the lower half.
        // (|t| w/2 below 5 cm: the face is above the ground across the lip where it meets it, so
        // the lip's mean height is the centre line's.)
        let b = bucket();
        let (s, e) = (0.6, 0.113);
        let (d, half) = (b.depth_m, b.width_m / 2.0);
        for t in [0.0, 0.03, -0.035] {
            let sh = shape(
                move |x, y| (s * (x - e)).max(0.0) + if x > e { t * y } else { 0.0 },
                DVec2::new(-3.0, -3.0),
                DVec2::new(4.0, 3.0),
                0.05,
            );
            let f = fill(
                &sh.tin,
                &AttackFrame::new(DVec2::ZERO, 0.0),
                &b,
                b.tin_cell_m,
            );
            let start = e + TOUCH_HEIGHT_M / s;
            assert!((f.start_u - start).abs() < 0.01, "{f:?}");
            // From the touch point, not the edge: the wedge's first 8 cm are left out.
            let w = |u0: f64| half * s * ((d + u0 - e).powi(2) - (u0 - e).powi(2)) / 2.0;
            let tilt = t * d * half * half / 2.0;
            let (l, r) = (w(f.start_u) + tilt, w(f.start_u) - tilt);
            assert!(
                (f.left - l).abs() < 2e-3 && (f.right - r).abs() < 2e-3,
                "{t}: {f:?} {l} {r}"
            );
            assert!((f.useful() - 2.0 * l.min(r)).abs() < 4e-3, "{f:?}");
            assert_eq!(f.side() > 0.0, t > 0.0);
        }
        // Heading away from the pile: nothing.
        let sh = shape(
            |x, _| (0.6 * x).max(0.0),
            DVec2::new(-4.0, -3.0),
            DVec2::new(4.0, 3.0),
            0.05,
        );
        let away = fill(
            &sh.tin,
            &AttackFrame::new(DVec2::new(-0.5, 0.0), std::f64::consts::PI),
            &b,
            0.15,
        );
        assert!(away.useful() < 1e-9, "{away:?}");
    }

    #[test]
    fn fs_start_is_where_the_lip_meets_the_pile_so_a_noisy_toe_moves_it_little() {
        let b = bucket();
        let (s, e) = (0.6, 1.0);
        // A crease: the foot runs back from x = 1 on the centre line, x = 1 − 0.1|y|. The lip's
        // mean height s(u − e + 0.1·mean|v|) reaches 5 cm before the centre line's does; over
        // the 11 samples mean|v| = 7.5/11 m.
        let crease = shape(
            move |x, y| (s * (x - e + 0.1 * y.abs())).max(0.0),
            DVec2::new(-3.0, -4.0),
            DVec2::new(4.0, 4.0),
            0.05,
        );
        let start = fill(
            &crease.tin,
            &AttackFrame::new(DVec2::ZERO, 0.0),
            &b,
            b.tin_cell_m,
        )
        .start_u;
        let want = e + TOUCH_HEIGHT_M / s - 0.1 * 7.5 / 11.0;
        assert!((start - want).abs() < 3e-3, "{start} against {want}");
        // The face z = 0.6 (x − 1)₊ sampled every 0.1 m with ±5 cm of uniform noise (σ 2.9 cm,
        // as far-pile's 5 cm of range noise gives at the toe): along 40 lines, F's start against
        // the noise-free touch point, and against where one height first crosses 5 cm.
        let noise = |x: f64, y: f64| {
            let r = ((x * 12.9898 + y * 78.233).sin() * 43_758.545_3)
                .fract()
                .abs();
            0.1 * (r - 0.5)
        };
        let sh = shape(
            move |x, y| (s * (x - e)).max(0.0) + noise(x, y),
            DVec2::new(-3.0, -4.0),
            DVec2::new(4.0, 4.0),
            0.1,
        );
        let truth = e + TOUCH_HEIGHT_M / s;
        let (mut lip, mut single) = (0.0, 0.0);
        for k in 0..40 {
            let f = AttackFrame::new(DVec2::new(0.0, -2.0 + 0.1 * f64::from(k)), 0.0);
            lip += (fill(&sh.tin, &f, &b, b.tin_cell_m).start_u - truth).powi(2);
            let above = |u: f64| {
                sh.tin
                    .height_at(f.ground(u, 0.0))
                    .is_some_and(|h| h > TOUCH_HEIGHT_M)
            };
            let one = first_rise(above, -b.length_m, b.depth_m, b.tin_cell_m).unwrap_or(0.0);
            single += (one - truth).powi(2);
        }
        let (lip, single) = ((lip / 40.0).sqrt(), (single / 40.0).sqrt());
        assert!(
            lip < 0.5 * single && lip < 0.02,
            "RMS: lip {lip:.3} m, one height {single:.3} m"
        );
    }

    #[test]
    fn the_illinois_crossing_agrees_with_bisection() {
        // On a smooth rise, a kink and a step, both solve the first crossing to the tolerance.
        let rises: [fn(f64) -> f64; 3] = [
            |u| 0.3 * (u + 0.2).max(0.0).powi(2),
            |u| (0.8 * (u - 0.37)).max(0.0),
            |u| if u > 0.512 { 0.4 } else { 0.0 },
        ];
        for (k, h) in rises.iter().enumerate() {
            let bisected = first_rise(|u| h(u) > TOUCH_HEIGHT_M, -1.0, 1.5, 0.3).unwrap();
            let solved = first_crossing(h, TOUCH_HEIGHT_M, -1.0, 1.5, 0.3).unwrap();
            assert!(
                (bisected - solved).abs() <= TOUCH_TOLERANCE_M,
                "rise {k}: {bisected} against {solved}"
            );
        }
        assert_eq!(
            first_crossing(|_| 1.0, TOUCH_HEIGHT_M, -1.0, 1.5, 0.3),
            Err(())
        );
        assert_eq!(
            first_crossing(|_| 0.0, TOUCH_HEIGHT_M, -1.0, 1.5, 0.3),
            Ok(1.5)
        );
    }

    #[test]
    fn c_is_the_closed_form_on_planes_and_has_the_right_signs_on_the_pile() {
        let b = bucket();
        let (s, t) = (0.5, 0.2);
        // z = s u + t v over the trajectory: V(third [a, b]) = (b − a) s d²/2 + d t (b² − a²)/2.
        let sh = shape(
            move |x, y| 1.0 + s * x + t * y,
            DVec2::new(-3.0, -3.0),
            DVec2::new(4.0, 3.0),
            0.1,
        );
        let c = three_part(&sh.tin, &AttackFrame::new(DVec2::ZERO, 0.0), &b);
        let d = b.depth_m;
        let v = |lo: f64, hi: f64| {
            (hi - lo) * (d + s * d * d / 2.0) + d * t * (hi * hi - lo * lo) / 2.0
        };
        let w3 = b.width_m / 3.0;
        let half = b.width_m / 2.0;
        assert!((c.left - v(half - w3, half)).abs() < 1e-9, "{c:?}");
        assert!((c.centre - v(-w3 / 2.0, w3 / 2.0)).abs() < 1e-9);
        assert!((c.right - v(-half, -half + w3)).abs() < 1e-9);
        assert!(
            c.side() > 0.0,
            "the left is higher: positive signed sideload"
        );
        // A level plane: flat, no sideload.
        let flat = shape(
            |_, _| 1.0,
            DVec2::new(-3.0, -3.0),
            DVec2::new(4.0, 3.0),
            0.25,
        );
        let c = three_part(&flat.tin, &AttackFrame::new(DVec2::ZERO, 0.3), &b);
        assert!(c.convexity().abs() < 1e-9 && c.sideload() < 1e-9, "{c:?}");
        // The flank is convex, the hollow concave.
        let pile = shape(twin, DVec2::new(-9.0, -9.0), DVec2::new(9.0, 9.0), 0.05);
        let (flank, hollow) = flank_and_hollow();
        let cf = three_part(&pile.tin, &flank, &b);
        let ch = three_part(&pile.tin, &hollow, &b);
        assert!(
            cf.convexity() > 0.05 && ch.convexity() < -0.05,
            "{cf:?} {ch:?}"
        );
        assert!(cf.sideload() < 0.1 && ch.sideload() < 0.05, "{cf:?} {ch:?}");
    }

    #[test]
    fn b_f_and_c_in_one_query_are_each_alone_to_the_bit() {
        let b = bucket();
        let pile = shape(twin, DVec2::new(-9.0, -9.0), DVec2::new(9.0, 9.0), 0.1);
        let (flank, hollow) = flank_and_hollow();
        for f in [flank, hollow, AttackFrame::new(DVec2::new(-7.0, 1.0), 0.4)] {
            let (two, pass, three) = buckets(&pile.tin, &f, &b, 0.15);
            assert_eq!(two, two_part(&pile.tin, &f, &b, 0.15));
            assert_eq!(pass, fill(&pile.tin, &f, &b, 0.15));
            assert_eq!(three, three_part(&pile.tin, &f, &b));
            assert!(
                two.convexity() > 0.0 && three.total() > 0.0,
                "{two:?} {three:?}"
            );
        }
    }

    #[test]
    fn d_on_planes_ridges_troughs_and_skewed_slopes() {
        let b = bucket();
        let extent = b.depth_m.max(b.width_m);
        let f = AttackFrame::new(DVec2::ZERO, 0.0);
        let fit = |h: &dyn Fn(f64, f64) -> f64| {
            let sh = shape(h, DVec2::new(-1.0, -2.0), DVec2::new(3.0, 2.0), 0.05);
            quadric(&in_trajectory(&sh, &f, &b), &f, extent).unwrap()
        };
        let (s, k, t) = (0.5f64, 0.3f64, 0.2f64);
        let root = (1.0 + s * s).sqrt();
        // A plane rising along the heading: no curvature, no sideload.
        let q = fit(&|x, _| s * x);
        assert!(q.a.abs() < 1e-9 && q.d.abs() < 1e-9, "{q:?}");
        // Skewed sideways, higher on the left: d = t/√(1+s²) exactly, positive.
        let q = fit(&|x, y| s * x + t * y);
        assert!((q.d - t / root).abs() < 1e-9 && q.a.abs() < 1e-9, "{q:?}");
        assert!((q.sideload() - t / root).abs() < 1e-9);
        // A ridge (convex across the bucket): a ≈ −k/√(1+s²) (the TLS plane of a curved patch leans
        // a little off the mean slope, hence 2 %); along the slope nothing (c = 0).
        let q = fit(&|x, y| s * x - k * y * y);
        assert!((q.convexity() - k / root).abs() < 0.02 * k / root, "{q:?}");
        assert!(q.c.abs() < 1e-9 && q.d.abs() < 1e-9, "{q:?}");
        // A trough (concave): the opposite sign.
        let q = fit(&|x, y| s * x + k * y * y);
        assert!((q.convexity() + k / root).abs() < 0.02 * k / root, "{q:?}");
        // A paraboloid bulge seen head-on: convex across; its up-slope curvature lands in c.
        let q = fit(&|x, y| s * x - k * y * y - 0.1 * x * x);
        assert!(q.convexity() > 0.0 && q.c < 0.0, "{q:?}");
    }

    /// The extent only conditions the normal equations: every coefficient comes out the same.
    fn same_for_any_extent(patch: &[DVec3], f: &AttackFrame, q: &Quadric) {
        for extent in [0.7, 3.0, 6.5] {
            let o = quadric(patch, f, extent).unwrap();
            let pairs = [
                (q.a, o.a),
                (q.b, o.b),
                (q.c, o.c),
                (q.d, o.d),
                (q.e, o.e),
                (q.f, o.f),
            ];
            for (x, y) in pairs {
                assert!((x - y).abs() < 1e-9, "extent {extent}: {q:?} against {o:?}");
            }
        }
    }

    #[test]
    fn d_is_the_same_from_every_heading_and_for_any_extent() {
        // A ridge on a slope, built in each attack frame's own coordinates, facing every way and
        // from gentle to steep: always a ≈ −k/√(1+s²). The PCA normal's arbitrary sign (it comes
        // out downwards for some of these) must not leak into the frame.
        let b = bucket();
        let k = 0.3f64;
        let mut raw_down = 0;
        for step in 0..16 {
            let s = 0.2 + 0.15 * f64::from(step);
            let f = AttackFrame::new(DVec2::new(1.0, -2.0), f64::from(step) * 0.4 - 3.0);
            let h = |x: f64, y: f64| {
                let l = f.local(DVec3::new(x, y, 0.0));
                s * l.x - k * l.y * l.y
            };
            let sh = shape(h, DVec2::new(-3.0, -6.0), DVec2::new(5.0, 2.0), 0.05);
            let patch = in_trajectory(&sh, &f, &b);
            let mut m = Moments::default();
            for p in &patch {
                m.add(*p - patch[0]);
            }
            raw_down += usize::from(eigen_sym3(&m.covariance()).unwrap().smallest.z < 0.0);
            let q = quadric(&patch, &f, b.depth_m.max(b.width_m)).unwrap();
            let want = k / (1.0 + s * s).sqrt();
            assert!(q.normal.z > 0.0, "slope {step}: {:?}", q.normal);
            assert!(
                (q.convexity() - want).abs() < 0.05 * want,
                "slope {step}: {q:?}, want {want}"
            );
            // The world grid is not aligned with a turned frame: a little lateral tilt, no more.
            assert!(q.d.abs() < 0.01, "slope {step}: {q:?}");
            same_for_any_extent(&patch, &f, &q);
        }
        assert!(
            raw_down > 0,
            "no downward raw normal: the sign is not tested"
        );
        // A bulge curved both ways (c ≠ 0 too): still the same coefficients for any extent.
        let f = AttackFrame::new(DVec2::ZERO, 0.3);
        let h = |x: f64, y: f64| {
            let l = f.local(DVec3::new(x, y, 0.0));
            0.5 * l.x - 0.3 * l.y * l.y - 0.2 * l.x * l.x + 0.05 * l.x * l.y
        };
        let sh = shape(h, DVec2::new(-3.0, -4.0), DVec2::new(4.0, 4.0), 0.05);
        let patch = in_trajectory(&sh, &f, &b);
        let q = quadric(&patch, &f, 2.0).unwrap();
        assert!(q.c.abs() > 0.05 && q.b.abs() > 0.01, "{q:?}");
        same_for_any_extent(&patch, &f, &q);
    }

    #[test]
    fn d_on_the_twin_cones_flank_and_hollow() {
        let b = bucket();
        let sh = shape(twin, DVec2::new(-9.0, -9.0), DVec2::new(9.0, 9.0), 0.05);
        let (flank, hollow) = flank_and_hollow();
        let extent = b.depth_m.max(b.width_m);
        let qf = quadric(&in_trajectory(&sh, &flank, &b), &flank, extent).unwrap();
        let qh = quadric(&in_trajectory(&sh, &hollow, &b), &hollow, extent).unwrap();
        // A cone's normal curvature across its flank is sin β / r (β = 26.6°, r ≈ 5.2 m mid-patch),
        // so a ≈ −sin β/(2r) ≈ −0.043.
        let beta = (3.0f64 / 6.0).atan();
        let want = beta.sin() / (2.0 * 5.25);
        assert!(
            (qf.convexity() - want).abs() < 0.35 * want,
            "{} vs {want}",
            qf.convexity()
        );
        assert!(qh.convexity() < -0.05, "{qh:?}");
        assert!(
            qf.sideload() < 0.05 && qh.sideload() < 0.02,
            "{qf:?} {qh:?}"
        );
    }
}
