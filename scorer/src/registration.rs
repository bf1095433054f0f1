//! Sweep-to-cloud registration: a chunk of new points aligned to the surface the last sweep saw,
//! by point-to-plane ICP, before the points are merged.
//!
//! **The reference.** At the end of each sweep its points are binned into cells of
//! `cell-m` in the cloud's local frame (so neither UTM-sized coordinates nor the world's axes
//! move a cell boundary); a cell
//! with enough points whose covariance is flat (λ₁ ≤ `planarity`·λ₂) keeps its mean and normal.
//!
//! **A chunk.** The new points (a subsample, at most `max-points`) are moved by the correction so
//! far, each is paired with the plane of the cell it falls in, and Gauss–Newton on the distances
//! to those planes (Huber-weighted, a pair further than `max-distance-m` left out) solves for a
//! turn about the vertical through the chunk's centroid and a translation.
//!
//! **Four degrees of freedom, not six.** A loader's roll and pitch come from its IMU's gravity
//! reference and hold to a few hundredths of a degree; its position and heading are what drift
//! (GNSS shadowed by the pile, odometry). And a chunk of a tilting scan is a band of ranges: its
//! pitch is seen over a metre or two, and a pitch error of 0.3° estimated there lands 10 cm off
//! 20 m away. Measured with six: ±0.5° of pitch per chunk with perfect poses.
//!
//! **Degeneracy.** Flat ground constrains height, roll and pitch only: x, y and yaw slide freely.
//! The 4×4 normal matrix says so: each of its eigen-directions whose eigenvalue, per point, is
//! below `min-information` is held (the update has no component along it), and the chunk is
//! flagged. So a correction is never guessed along what the geometry cannot see; it keeps the
//! value it had.
//!
//! **Smooth.** The estimated change is clamped per chunk (`max-step-m`, `max-step-deg`): the
//! correction drifts as a localisation drifts, and one bad chunk cannot throw the cloud.
//!
//! The correction is a rigid map from the world as the vehicle poses place it to the world as
//! the cloud has it (the first sweep's frame): points, candidates and the cloud are in the
//! cloud's, and the correction goes out with each candidate set (`AttackCandidates`'
//! `registration_translation` and `registration_yaw_rad`): a planner driving to a candidate by the
//! published vehicle poses applies the correction to the vehicle's pose (or its inverse to the
//! candidate).

use crate::cloud::CloudPoint;
use crate::cloud::KeyMap;
use crate::eigen::eigen_sym3;
use crate::features::Moments;
use crate::frame::LocalFrame;
use crate::geometry::Rigid;
use glam::{DQuat, DVec3};
use nalgebra::{Matrix4, SymmetricEigen, Vector4};
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// When a chunk's lines go into the cloud (`placement`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Placement {
    /// Once the chunk is aligned, with its own correction; a sweep's tail (`tail-s`) line by line
    /// with the correction so far. Without the tail, a sweep's last chunk (up to `chunk-s` of
    /// lines) is placed at its end, and the candidates wait for it.
    #[default]
    Aligned,
    /// Each line as it comes, with the correction so far; a chunk's alignment corrects the lines
    /// after it (one chunk late). A sweep's end waits for nothing but its last line.
    AtOnce,
}

/// `[scorer.registration]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case", deny_unknown_fields, default)]
pub struct RegistrationParams {
    /// Register each chunk of lines to the cloud before it is merged.
    pub enabled: bool,
    /// A chunk spans this much time (and ends at a sweep's end), s.
    pub chunk_s: f64,
    /// When a chunk's lines go into the cloud.
    pub placement: Placement,
    /// `placement = "aligned"`: the last this much of a sweep (foreseen from the span of the
    /// sweep before) is placed line by line with the correction so far, and the chunk before it
    /// is aligned early. Held for its chunk, a sweep's last 0.5 s of lines went into the cloud
    /// only after its last line, and the candidates waited for it (its tail looks at the sky or
    /// at the ground before the machine, which a correction one chunk old places as well). 0
    /// turns it off, s.
    pub tail_s: f64,
    /// The reference's cell edge, m.
    pub cell_m: f64,
    /// A cell needs this many points to give a plane.
    pub min_cell_points: u32,
    /// A cell is a plane when λ₁ ≤ this × λ₂.
    pub planarity: f64,
    /// Points of a chunk used at most (an even subsample).
    pub max_points: usize,
    /// A pair further from its plane than this is left out, m.
    pub max_distance_m: f64,
    /// Gauss–Newton iterations per chunk.
    pub iterations: u32,
    /// An eigen-direction with less information than this per point is held. Flat ground's
    /// normals, tilted by a degree or two of noise, give x and y about 4e-4; a pile's flanks
    /// give 0.02–0.05. (Unitless: the
    /// normal matrix is per point, translations in m and the yaw in rad over a 10 m lever).
    pub min_information: f64,
    /// A change smaller than this (and than `min-step-deg`) is left out: ICP on a curved surface
    /// is biased by millimetres per chunk, and summed over hundreds of chunks that bias would
    /// drift a cloud whose poses are perfect; the correction then lags a real drift by at most
    /// this, m.
    pub min_step_m: f64,
    /// …degrees.
    pub min_step_deg: f64,
    /// The correction moves at most this far per chunk, m.
    pub max_step_m: f64,
    /// …and turns at most this much, degrees.
    pub max_step_deg: f64,
}

impl Default for RegistrationParams {
    fn default() -> Self {
        RegistrationParams {
            enabled: true,
            chunk_s: 0.5,
            placement: Placement::Aligned,
            tail_s: 0.1,
            cell_m: 0.3,
            min_cell_points: 6,
            planarity: 0.05,
            max_points: 3000,
            max_distance_m: 0.2,
            iterations: 5,
            min_information: 0.005,
            min_step_m: 0.01,
            min_step_deg: 0.05,
            max_step_m: 0.1,
            max_step_deg: 0.5,
        }
    }
}

/// A step along a direction must be this many standard errors from zero to be taken.
const SIGNIFICANCE: f64 = 3.0;

/// Paired points counted as one independent sample in the standard error (neighbouring beams
/// share the surface's and the sweep's errors).
const NEIGHBOURS_PER_SAMPLE: f64 = 4.0;

/// A tangent plane's neighbourhood must spread this much in its second direction against its
/// first (λ₂ ≥ this·λ₃).
const MIN_SPREAD: f64 = 0.1;

/// Tangent planes kept per cell of a [`Reference::from_tangents`].
const MAX_PLANES_PER_CELL: usize = 4;

/// One cell's plane.
#[derive(Debug, Clone, Copy)]
struct Plane {
    mean: DVec3,
    normal: DVec3,
}

/// The surface a chunk is aligned to: planes in cells of the cloud's local frame.
#[derive(Debug, Clone, Default)]
pub struct Reference {
    /// Cells are binned in this frame (the cloud's: it follows the data, so neither the world's
    /// origin nor its axes move a cell boundary).
    frame: LocalFrame,
    inv_cell: f64,
    planes: KeyMap<Vec<Plane>>,
    count: usize,
}

fn cell_key(p: DVec3, inv: f64) -> Option<u64> {
    let g = p * inv;
    crate::cloud::pack([g.x.floor() as i64, g.y.floor() as i64, g.z.floor() as i64])
}

impl Reference {
    /// The planes of `points` (world frame), binned in `frame`.
    pub fn build(points: &[DVec3], frame: LocalFrame, params: &RegistrationParams) -> Reference {
        let inv = 1.0 / params.cell_m;
        // Sums per cell of offsets from the cell's first point (no E[xx] − E[x]² cancellation).
        let mut cells: KeyMap<(DVec3, Moments)> = KeyMap::default();
        for &p in points {
            let q = frame.to_local(p);
            let Some(k) = cell_key(q, inv) else { continue };
            let c = cells.entry(k).or_insert((q, Moments::default()));
            c.1.add(q - c.0);
        }
        let mut planes = KeyMap::default();
        for (k, (first, m)) in cells {
            if m.n < params.min_cell_points {
                continue;
            }
            let cov = m.covariance();
            let mean = m.sum / f64::from(m.n);
            let Some(e) = eigen_sym3(&cov) else { continue };
            if e.values[0] > params.planarity * e.values[1] {
                continue;
            }
            planes.insert(
                k,
                vec![Plane {
                    mean: first + mean,
                    normal: e.smallest,
                }],
            );
        }
        let count = planes.len();
        Reference {
            frame,
            inv_cell: inv,
            planes,
            count,
        }
    }

    /// The tangent planes of a cloud's points, each point with its neighbourhood's normal and
    /// eigenvalues (ascending), binned in `frame`; a point whose neighbourhood is not flat
    /// (λ₁ > `planarity`·λ₂) is left out. Finer than [`Reference::build`]'s one plane per cell:
    /// a cell's plane on a cone's flank is off the surface by its curvature (1–2 cm at 0.5 m),
    /// and from a new viewpoint that bias moves the chunk.
    pub fn from_tangents(
        points: impl Iterator<Item = (DVec3, DVec3, [f64; 3])>,
        frame: LocalFrame,
        params: &RegistrationParams,
    ) -> Reference {
        let inv = 1.0 / params.cell_m;
        let mut planes: KeyMap<Vec<Plane>> = KeyMap::default();
        let mut count = 0;
        for (p, normal, lambda) in points {
            // Flat, and spread in two directions: a far, grazing patch of ground is seen as a
            // few scan lines, whose normal turns freely about them and would pull the chunk
            // sideways.
            if lambda[0] > params.planarity * lambda[1] || lambda[1] < MIN_SPREAD * lambda[2] {
                continue;
            }
            let q = frame.to_local(p);
            let Some(k) = cell_key(q, inv) else { continue };
            let cell = planes.entry(k).or_default();
            // A few tangent planes per cell pin the surface; more only cost the search.
            if cell.len() >= MAX_PLANES_PER_CELL {
                continue;
            }
            cell.push(Plane {
                mean: q,
                normal: frame.dir_to_local(normal),
            });
            count += 1;
        }
        Reference {
            frame,
            inv_cell: inv,
            planes,
            count,
        }
    }

    /// The tangent planes of a scored cloud's points (their neighbourhood features), binned in
    /// `frame`. See [`Reference::from_tangents`].
    pub fn from_cloud(
        points: &[CloudPoint],
        frame: LocalFrame,
        params: &RegistrationParams,
    ) -> Reference {
        let tangents = points.iter().filter_map(|p| {
            let f = p.feature?;
            Some((
                p.position,
                DVec3::from(f.normal.map(f64::from)),
                f.lambda.map(f64::from),
            ))
        });
        Reference::from_tangents(tangents, frame, params)
    }

    /// Planes held.
    pub fn len(&self) -> usize {
        self.count
    }

    /// Whether it holds no plane.
    pub fn is_empty(&self) -> bool {
        self.planes.is_empty()
    }

    /// The plane of the cell `q` falls in; else, of the cells beside it across a face, the one
    /// nearest to `q` (a surface lying on a cell boundary is in one cell or the other, and a
    /// correction may move a point across).
    fn plane_at(&self, q: DVec3) -> Option<&Plane> {
        let g = q * self.inv_cell;
        let c = [g.x.floor() as i64, g.y.floor() as i64, g.z.floor() as i64];
        let nearest = |cell: [i64; 3]| -> Option<(&Plane, f64)> {
            let list = self.planes.get(&crate::cloud::pack(cell)?)?;
            list.iter()
                .map(|p| (p, (q - p.mean).length_squared()))
                .min_by(|a, b| a.1.total_cmp(&b.1))
        };
        if let Some((p, _)) = nearest(c) {
            return Some(p);
        }
        let mut best: Option<(&Plane, f64)> = None;
        for axis in 0..3 {
            for side in [-1, 1] {
                let mut k = c;
                k[axis] += side;
                if let Some((p, d)) = nearest(k)
                    && best.is_none_or(|b| d < b.1)
                {
                    best = Some((p, d));
                }
            }
        }
        best.map(|b| b.0)
    }
}

/// What one chunk's registration found.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Alignment {
    /// The change to the correction (world → cloud), applied after the correction so far.
    pub delta: Rigid,
    /// Points paired with a plane in the last iteration.
    pub paired: usize,
    /// RMS distance of the pairs to their planes after the change, m.
    pub rms_m: f64,
    /// Eigen-directions held for want of information (0: fully constrained; flat ground: 3).
    pub held: u32,
    /// The change was clamped to the per-chunk limits.
    pub clamped: bool,
    /// The change was below `min-step-m` and `min-step-deg`: the correction stands.
    pub within_tolerance: bool,
}

/// Aligns `points` (world frame, already moved by the correction so far) to `reference`.
/// `None` when too few points pair with a plane to say anything (under 30).
pub fn align(
    points: &[DVec3],
    reference: &Reference,
    params: &RegistrationParams,
) -> Option<Alignment> {
    if points.is_empty() || reference.is_empty() {
        return None;
    }
    let step = points.len().div_ceil(params.max_points.max(1)).max(1);
    let sample: Vec<DVec3> = points
        .iter()
        .step_by(step)
        .map(|&p| reference.frame.to_local(p))
        .collect();
    let centroid = sample.iter().copied().sum::<DVec3>() / sample.len() as f64;
    // The accumulated change: rotation about the centroid, then translation.
    let mut rot = DQuat::IDENTITY;
    let mut trans = DVec3::ZERO;
    let mut held = 0;
    let mut paired = 0;
    let mut rms = 0.0;
    // The yaw is weighed over a lever of the scale of the cloud the correction applies to (not
    // the chunk's own extent), so its information compares with the translations' and a turn
    // the chunk sees only over a metre is held rather than carried 10–20 m out.
    const LEVER_M: f64 = 10.0;
    let huber = 0.05;
    for _ in 0..params.iterations.max(1) {
        let mut h = Matrix4::<f64>::zeros();
        let mut g = Vector4::<f64>::zeros();
        let (mut n, mut sq) = (0usize, 0.0);
        for &p in &sample {
            let q = rot * (p - centroid) + centroid + trans;
            let Some(plane) = reference.plane_at(q) else {
                continue;
            };
            let r = plane.normal.dot(q - plane.mean);
            if r.abs() > params.max_distance_m {
                continue;
            }
            let w = if r.abs() <= huber {
                1.0
            } else {
                huber / r.abs()
            };
            // d r / d yaw: the z component of (q − pivot) × n.
            let arm = (q - centroid - trans).cross(plane.normal).z / LEVER_M;
            let j = Vector4::new(arm, plane.normal.x, plane.normal.y, plane.normal.z);
            h += w * j * j.transpose();
            g += w * r * j;
            n += 1;
            sq += r * r;
        }
        paired = n;
        rms = (sq / n.max(1) as f64).sqrt();
        if n < 30 {
            return None;
        }
        let eig = SymmetricEigen::new(h / n as f64);
        // Solve in the eigenbasis, leaving out what the geometry does not constrain, and what
        // the noise does not let it tell from zero: a step along a direction is kept only when it
        // is SIGNIFICANCE standard errors (rms / √(n_eff·λ), neighbouring points counted as one
        // in NEIGHBOURS_PER_SAMPLE) from zero. Without that a far, noisy pile random-walked the
        // correction of a standing machine by centimetres a chunk.
        let n_eff = n as f64 / NEIGHBOURS_PER_SAMPLE;
        let mut x = Vector4::<f64>::zeros();
        held = 0;
        for i in 0..4 {
            let v = eig.eigenvectors.column(i);
            let lambda = eig.eigenvalues[i];
            if lambda < params.min_information {
                held += 1;
                continue;
            }
            let step = -v.dot(&(g / n as f64)) / lambda;
            let standard_error = rms / (n_eff * lambda).sqrt();
            if step.abs() < SIGNIFICANCE * standard_error {
                continue;
            }
            x += v * step;
        }
        let d_yaw = x[0] / LEVER_M;
        let dt = DVec3::new(x[1], x[2], x[3]);
        // q' = Rz(d_yaw)·(q − c − t) + c + t + dt, composed into (rot, trans).
        rot = (DQuat::from_rotation_z(d_yaw) * rot).normalize();
        trans += dt;
        if d_yaw.abs() < 1e-7 && dt.length() < 1e-5 {
            break;
        }
    }
    // The change as a world-frame rigid map. In the frame: q ↦ rot·(q − c) + c + trans. The
    // frame only turns about z, as `rot` does, so the two commute: in the world the change turns
    // by `rot` about the centroid's world point and moves by the frame's turn of `trans`.
    let pivot = reference.frame.to_world(centroid);
    let mut clamped = false;
    let max_rad = params.max_step_deg.to_radians();
    let angle = rot.to_scaled_axis();
    if angle.length() > max_rad {
        rot = DQuat::from_scaled_axis(angle * (max_rad / angle.length()));
        clamped = true;
    }
    if trans.length() > params.max_step_m {
        trans *= params.max_step_m / trans.length();
        clamped = true;
    }
    let trans = reference.frame.dir_to_world(trans);
    // How far the change moves the chunk: at its centroid, and at the ends of a 10 m lever.
    let within_tolerance = trans.length() < params.min_step_m
        && rot.to_scaled_axis().length() < params.min_step_deg.to_radians();
    let delta = if within_tolerance {
        Rigid::IDENTITY
    } else {
        Rigid {
            rotation: rot,
            translation: pivot + trans - rot * pivot,
        }
    };
    Some(Alignment {
        delta,
        paired,
        rms_m: rms,
        held,
        clamped,
        within_tolerance,
    })
}

/// What the registration has done, for the candidate set and the status.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RegistrationState {
    /// World (as the vehicle poses place it) → cloud.
    pub correction: Rigid,
    /// Chunks aligned since the cloud started.
    pub chunks: u64,
    /// Of those, chunks with a direction held for want of geometry (flat ground).
    pub degenerate_chunks: u64,
    /// The last chunk had a direction held.
    pub degenerate: bool,
    /// Directions the last chunk held.
    pub held: u32,
    /// The last chunk's RMS distance to the reference, m (NaN before one).
    pub rms_m: f64,
}

impl Default for RegistrationState {
    fn default() -> Self {
        RegistrationState {
            correction: Rigid::IDENTITY,
            chunks: 0,
            degenerate_chunks: 0,
            degenerate: false,
            held: 0,
            rms_m: f64::NAN,
        }
    }
}

/// The registration's state across chunks: the reference the last sweep left and the
/// correction so far.
#[derive(Debug, Clone, Default)]
pub struct Registrar {
    reference: Option<Reference>,
    /// A scored sweep's cloud the next reference is to be built from, when the next chunk needs
    /// it: off the path from a sweep's last line to its candidates.
    source: Option<(Arc<Vec<CloudPoint>>, LocalFrame)>,
    state: RegistrationState,
}

impl Registrar {
    /// Forgets the reference and the correction (the cloud started over).
    pub fn reset(&mut self) {
        *self = Registrar::default();
    }

    /// The surface the next chunks are aligned to (a sweep's points, world frame, corrected).
    pub fn set_reference(&mut self, reference: Reference) {
        self.source = None;
        self.reference = Some(reference);
    }

    /// The next chunks are aligned to the tangent planes of this scored cloud (see
    /// [`Reference::from_cloud`]); they are taken when the first of those chunks is aligned, so a
    /// sweep's candidates are not held back by it.
    pub fn set_reference_cloud(&mut self, points: Arc<Vec<CloudPoint>>, frame: LocalFrame) {
        self.reference = None;
        self.source = Some((points, frame));
    }

    /// Whether there is a reference to align to (or a cloud to build it from).
    pub fn has_reference(&self) -> bool {
        self.source.as_ref().is_some_and(|(p, _)| !p.is_empty())
            || self.reference.as_ref().is_some_and(|r| !r.is_empty())
    }

    /// Aligns a chunk (world frame as the poses place it) and updates the correction; the chunk
    /// is then placed with [`Registrar::correction`].
    pub fn register(&mut self, points: &[DVec3], params: &RegistrationParams) {
        if let Some((cloud, frame)) = self.source.take() {
            self.reference = Some(Reference::from_cloud(&cloud, frame, params));
        }
        let Some(reference) = &self.reference else {
            return;
        };
        let c = self.state.correction;
        let moved: Vec<DVec3> = points.iter().map(|&p| c.apply(p)).collect();
        let Some(a) = align(&moved, reference, params) else {
            return;
        };
        let s = &mut self.state;
        s.correction = a.delta.compose(&c);
        s.chunks += 1;
        s.held = a.held;
        s.degenerate = a.held > 0;
        s.degenerate_chunks += u64::from(a.held > 0);
        s.rms_m = a.rms_m;
    }

    /// World (as the poses place it) → cloud.
    pub fn correction(&self) -> Rigid {
        self.state.correction
    }

    /// What it has done.
    pub fn state(&self) -> RegistrationState {
        self.state
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two cones (radius 6 m, height 4 m at (−4, 0); radius 4 m, height 2.5 m at (6, 4)) on flat
    /// ground at `centre`, sampled on a jittered lattice of `step` (seeded by `phase`), out to
    /// 14 m. One cone alone would not do: turned about its axis it is the same cone.
    fn pile_and_ground(centre: DVec3, step: f64, phase: f64) -> Vec<DVec3> {
        let mut v = Vec::new();
        let n = (28.0 / step) as i64;
        for i in 0..n {
            for j in 0..n {
                let x = -14.0 + (i as f64 + 0.5 + 0.3 * (phase + j as f64 * 0.7).sin()) * step;
                let y =
                    -14.0 + (j as f64 + 0.5 + 0.3 * (phase * 1.3 + i as f64 * 0.9).cos()) * step;
                let ra = ((x + 4.0).powi(2) + y * y).sqrt();
                let rb = ((x - 6.0).powi(2) + (y - 4.0).powi(2)).sqrt();
                let z = (4.0 * (1.0 - ra / 6.0))
                    .max(2.5 * (1.0 - rb / 4.0))
                    .max(0.0);
                v.push(centre + DVec3::new(x, y, z));
            }
        }
        v
    }

    fn flat(centre: DVec3, step: f64, phase: f64) -> Vec<DVec3> {
        pile_and_ground(centre, step, phase)
            .into_iter()
            .map(|p| DVec3::new(p.x, p.y, centre.z))
            .collect()
    }

    fn unclamped() -> RegistrationParams {
        RegistrationParams {
            enabled: true,
            min_step_m: 0.0,
            min_step_deg: 0.0,
            max_step_m: 10.0,
            max_step_deg: 10.0,
            iterations: 20,
            ..RegistrationParams::default()
        }
    }

    fn yaw_deg(q: DQuat) -> f64 {
        q.to_euler(glam::EulerRot::ZYX).0.to_degrees()
    }

    #[test]
    fn a_known_offset_on_a_pile_and_ground_is_recovered_at_utm_coordinates() {
        for centre in [DVec3::ZERO, DVec3::new(512_345.6, 6_543_210.9, 812.0)] {
            let params = unclamped();
            let reference = Reference::build(
                &pile_and_ground(centre, 0.1, 0.0),
                LocalFrame::new(centre, 0.7),
                &params,
            );
            // The new sweep, seen through a pose that is off: 0.15 m, −0.1 m, 0.05 m and 0.5°.
            let off = Rigid {
                rotation: DQuat::from_rotation_z(0.5f64.to_radians()),
                translation: DVec3::ZERO,
            };
            let shift = DVec3::new(0.15, -0.1, 0.05);
            let seen: Vec<DVec3> = pile_and_ground(centre, 0.12, 1.7)
                .into_iter()
                .map(|p| off.rotation * (p - centre) + centre + shift)
                .collect();
            let a = align(&seen, &reference, &params).expect("aligned");
            assert_eq!(a.held, 0, "two piles constrain all four: {a:?}");
            // Mapping each seen point back: the residual to its true place.
            let truth = pile_and_ground(centre, 0.12, 1.7);
            let worst = seen
                .iter()
                .zip(&truth)
                .map(|(&s, &t)| (a.delta.apply(s) - t).length())
                .fold(0.0, f64::max);
            assert!(worst < 0.02, "{worst} m at {centre}");
            let turn = yaw_deg(a.delta.rotation);
            assert!((turn + 0.5).abs() < 0.1, "{turn}° at {centre}");
        }
    }

    #[test]
    fn flat_ground_holds_x_y_and_yaw() {
        let params = unclamped();
        let reference =
            Reference::build(&flat(DVec3::ZERO, 0.1, 0.0), LocalFrame::default(), &params);
        let seen: Vec<DVec3> = flat(DVec3::ZERO, 0.12, 1.7)
            .into_iter()
            .map(|p| DQuat::from_rotation_z(0.01) * p + DVec3::new(0.3, 0.2, 0.04))
            .collect();
        let a = align(&seen, &reference, &params).expect("aligned");
        assert_eq!(a.held, 3, "{a:?}");
        // Height is seen and corrected; x, y and yaw are held where they were (not guessed).
        let moved = a.delta.apply(DVec3::new(1.0, 2.0, 0.04));
        assert!((moved.z - 0.0).abs() < 0.005, "{moved}");
        assert!(
            (moved.truncate() - glam::DVec2::new(1.0, 2.0)).length() < 1e-6,
            "{moved}"
        );
        assert!(yaw_deg(a.delta.rotation).abs() < 1e-6);
    }

    #[test]
    fn a_step_is_clamped_and_nothing_to_pair_with_says_none() {
        let params = RegistrationParams {
            iterations: 20,
            ..RegistrationParams::default()
        };
        let reference = Reference::build(
            &pile_and_ground(DVec3::ZERO, 0.1, 0.0),
            LocalFrame::default(),
            &params,
        );
        let seen: Vec<DVec3> = pile_and_ground(DVec3::ZERO, 0.12, 1.7)
            .into_iter()
            .map(|p| p + DVec3::new(0.3, 0.0, 0.0))
            .collect();
        let a = align(&seen, &reference, &params).expect("aligned");
        assert!(a.clamped);
        let moved = a.delta.apply(a.delta.inverse().apply(DVec3::ZERO) * 0.0);
        assert!((moved.length() - params.max_step_m).abs() < 2e-3, "{moved}");
        assert!(moved.x < 0.0, "towards the reference: {moved}");
        let far: Vec<DVec3> = seen
            .iter()
            .map(|p| *p + DVec3::new(100.0, 0.0, 0.0))
            .collect();
        assert!(align(&far, &reference, &params).is_none());
        assert!(align(&[], &reference, &params).is_none());
    }
}
