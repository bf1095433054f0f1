//! Every tunable of the scorer, as the `[scorer]` section of the daemon's TOML file (kebab-case,
//! unknown keys rejected) and of `pile-eval --config`. The defaults are what `config/example.toml`
//! shows. [`Params::validate`] returns every violated rule with its key path under `scorer.`.

use serde::{Deserialize, Serialize};

/// Which echo of a multi-echo beam becomes the point.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum EchoChoice {
    /// The nearest echo (dust and rain in front of the pile come first).
    #[default]
    First,
    /// The farthest echo (sees through dust).
    Last,
    /// The echo with the highest remission (the first when the device sends none).
    Strongest,
}

/// One of the paper's methods (its convexity and sideload quantities).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
pub enum Method {
    /// Column moments with clipped columns (Sarata; eq. 1): convexity only.
    A,
    /// Column moments with discrete columns (A'_C): convexity only.
    #[serde(rename = "A-discrete")]
    ADiscrete,
    /// Two-part bucket (Singh & Cannon; eqs. 2, 3).
    B,
    /// Three-part bucket (eqs. 4, 5).
    C,
    /// Quadric fit (eqs. 8, 9), the paper's recommendation.
    #[default]
    D,
    /// Beyond the paper: the useful fill a bucket pass would take, as measured on the surface
    /// (see `scorer::quantities::fill`).
    #[serde(rename = "F")]
    Fill,
}

/// The whole `[scorer]` section.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case", deny_unknown_fields, default)]
pub struct Params {
    /// Candidates published per sweep (at most 16, the message's capacity).
    pub top_k: usize,
    /// Echo choice.
    pub echo: EchoChoice,
    /// Beams nearer than this are skipped (the machine itself), m.
    pub min_range_m: f64,
    /// Beams farther than this are skipped, m.
    pub max_range_m: f64,
    /// A beam lying between its two neighbours in the scan line, the segment to each seen within
    /// this angle of the beam, is a mixed pixel (a spot split over a silhouette and what is behind
    /// it) and is dropped, degrees (0: kept). See `scorer::incremental`.
    pub mixed_pixel_deg: f64,
    /// A vehicle pose older than this at a beam's time is stale (flagged, never silently used), s.
    pub pose_max_age_s: f64,
    /// A scan line waits for a vehicle pose stamped at or after its last beam at most this long,
    /// in the lines' own time, before it is placed with the last pose held, s (0: placed at once).
    /// Before any pose has come, the first lines wait this long once for a localisation that
    /// starts with the daemon. See `scorer::incremental`.
    pub pose_wait_s: f64,
    /// Vehicle poses are smoothed over a window this wide, centred on each beam (a least-squares
    /// line through the poses in it), s (0: interpolated as published). For a localisation that
    /// publishes raw, noisy fixes; a line then waits for the poses half a window after it. See
    /// `scorer::pose_smoothing`.
    pub pose_smoothing_s: f64,
    /// The rolling cloud.
    pub cloud: CloudParams,
    /// Pile detection (paper II-B).
    pub detect: DetectParams,
    /// Ground plane (paper II-C).
    pub ground: GroundParams,
    /// Candidate attack poses (paper III).
    pub candidates: CandidateParams,
    /// The bucket model.
    pub bucket: BucketParams,
    /// Ranking.
    pub ranking: RankingParams,
    /// Hysteresis on the chosen pose.
    pub hysteresis: HysteresisParams,
    /// Sweep-to-cloud registration.
    pub registration: crate::registration::RegistrationParams,
}

impl Default for Params {
    fn default() -> Self {
        Params {
            top_k: 8,
            echo: EchoChoice::First,
            min_range_m: 0.5,
            mixed_pixel_deg: 4.0,
            max_range_m: 40.0,
            pose_max_age_s: 0.5,
            pose_wait_s: 0.1,
            pose_smoothing_s: 0.0,
            cloud: CloudParams::default(),
            detect: DetectParams::default(),
            ground: GroundParams::default(),
            candidates: CandidateParams::default(),
            bucket: BucketParams::default(),
            ranking: RankingParams::default(),
            hysteresis: HysteresisParams::default(),
            registration: crate::registration::RegistrationParams::default(),
        }
    }
}

/// `[scorer.cloud]`: the voxel grid that holds the registered points.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case", deny_unknown_fields, default)]
pub struct CloudParams {
    /// Voxel edge, m. Each voxel holds one point: the mean of what it saw in its latest sweep.
    pub voxel_m: f64,
    /// Sweeps a voxel outlives its last observation by: 1 scores each sweep on its own (the paper's
    /// single scan; scooped material is gone at the next sweep); 2 fills occlusions from the sweep
    /// before, at the price of one more sweep before scooped material disappears.
    pub window_sweeps: u32,
    /// Also forget voxels older than this, s (0: sweeps only).
    pub max_age_s: f64,
    /// A hard cap on voxels: a sweep that reaches it is scored early (memory stays bounded whatever
    /// the tilt unit does).
    pub max_voxels: usize,
    /// A sweep longer than this is scored anyway (a stopped tilt unit, a fixed mount), s.
    pub max_sweep_s: f64,
    /// A voxel's neighbourhood statistics are computed this many scan lines after the last change
    /// near it, so that the scan stripe has moved on (earlier means more recomputation, later more
    /// left for the end of the sweep).
    pub defer_lines: u32,
}

impl Default for CloudParams {
    fn default() -> Self {
        CloudParams {
            voxel_m: 0.1,
            window_sweeps: 1,
            max_age_s: 0.0,
            max_voxels: 1_000_000,
            max_sweep_s: 10.0,
            defer_lines: 6,
        }
    }
}

/// `[scorer.detect]`: per-point PCA, classes and clusters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case", deny_unknown_fields, default)]
pub struct DetectParams {
    /// Neighbourhood radius ρ for the PCA, m.
    pub normal_radius_m: f64,
    /// Fewer neighbours (the point included) than this: no feature, the point stays unclassified.
    pub min_neighbours: u32,
    /// A point with too few neighbours within ρ takes them within 2ρ instead (distant surfaces,
    /// where the scan is sparse).
    pub widen_sparse: bool,
    /// Planar when λ1 ≤ planarity · λ2 (λ1 ≤ λ2 ≤ λ3; the paper's "λ1 ≪ λ2").
    pub planarity: f64,
    /// Not linear when λ2 ≥ linearity · λ3 (a scan line on its own is linear).
    pub linearity: f64,
    /// Below this inclination of the normal from the vertical: ground (α1), degrees.
    pub ground_max_deg: f64,
    /// From `ground-max-deg` up to this: pile (α2); steeper is a wall, degrees.
    pub pile_max_deg: f64,
    /// Radially bounded nearest-neighbour clustering radius, m.
    pub cluster_radius_m: f64,
    /// Pile clusters with fewer points are dropped.
    pub min_cluster_points: usize,
    /// A ramp is a plane that fits a pile-like cluster's points this closely (m)…
    pub ramp_tolerance_m: f64,
    /// …over a patch at least this wide across its long axis (m)…
    pub ramp_min_width_m: f64,
    /// …with at most this share of its points touching the rest of the cluster off the plane…
    pub ramp_max_contact: f64,
    /// …and no steeper than this (degrees; a windrow's planar flank, at the angle of repose, is a
    /// pile). See `scorer::ramp`.
    pub ramp_max_deg: f64,
}

impl Default for DetectParams {
    fn default() -> Self {
        DetectParams {
            normal_radius_m: 0.4,
            min_neighbours: 8,
            widen_sparse: true,
            planarity: 0.1,
            linearity: 0.1,
            ground_max_deg: 12.0,
            pile_max_deg: 50.0,
            cluster_radius_m: 0.4,
            min_cluster_points: 150,
            ramp_tolerance_m: 0.03,
            ramp_min_width_m: 2.0,
            ramp_max_contact: 0.15,
            ramp_max_deg: 25.0,
        }
    }
}

/// `[scorer.ground]`: MLESAC (Torr & Zisserman 2000).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case", deny_unknown_fields, default)]
pub struct GroundParams {
    /// σ of the inlier Gaussian, m (an absolute distance, not PCL's relative scale).
    pub sigma_m: f64,
    /// Probability that some hypothesis was drawn from inliers only (adaptive iteration count).
    pub confidence: f64,
    /// Most hypotheses.
    pub max_iterations: u32,
    /// EM iterations for the mixing weight γ per hypothesis.
    pub em_iterations: u32,
    /// Ground points the hypotheses are scored on (a fixed, evenly spread subset).
    pub sample_points: usize,
    /// Weighted total-least-squares refits of the best plane.
    pub refit_iterations: u32,
    /// Seed of the hypothesis sampler (the same points give the same plane).
    pub seed: u64,
}

impl Default for GroundParams {
    fn default() -> Self {
        GroundParams {
            sigma_m: 0.02,
            confidence: 0.999,
            max_iterations: 500,
            em_iterations: 5,
            sample_points: 4000,
            refit_iterations: 3,
            seed: 0x5eed,
        }
    }
}

/// `[scorer.candidates]`: where along the pile's foot poses are tried.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case", deny_unknown_fields, default)]
pub struct CandidateParams {
    /// Pile points at most this high above the ground are the pile's foot, m.
    pub border_height_m: f64,
    /// One candidate per cell of this size on a fixed grid in the ground plane (so candidates of
    /// successive sweeps sit at the same places), m.
    pub spacing_m: f64,
    /// Heading offsets tried at each foot point, degrees (0 is the foot's normal into the pile).
    pub heading_offsets_deg: Vec<f64>,
    /// Poses whose bucket trajectory has observed points in less than this fraction of its
    /// columns are dropped (half-seen flanks at the edge of the view).
    pub min_coverage: f64,
    /// Most foot points per sweep (beyond it, every k-th in grid-cell order is kept, so those
    /// kept spread evenly along the feet).
    pub max_foot_points: usize,
}

impl Default for CandidateParams {
    fn default() -> Self {
        CandidateParams {
            border_height_m: 0.5,
            spacing_m: 0.25,
            heading_offsets_deg: vec![0.0, -10.0, 10.0],
            min_coverage: 0.6,
            max_foot_points: 400,
        }
    }
}

/// `[scorer.bucket]`: the bucket and the trajectory it follows into the pile.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case", deny_unknown_fields, default)]
pub struct BucketParams {
    /// Bucket width, m.
    pub width_m: f64,
    /// How far the bucket trajectory reaches into the pile from the attack point, m (A, C, D).
    pub depth_m: f64,
    /// The bucket's own length, floor front to back, m (the two-part model B places the bucket
    /// with its front corners on the pile's edge).
    pub length_m: f64,
    /// Column size of the column model (A_C, A'_C), m.
    pub column_m: f64,
    /// Where the column grid's corners are: at this offset from whole multiples of `column-m` in
    /// the ground frame, m.
    pub column_origin_m: [f64; 2],
    /// Cell size the triangulated surface (B, C, volume) is thinned to, m.
    pub tin_cell_m: f64,
    /// Triangulate the ground around the piles too, at height 0, so the surface meets the ground
    /// at the pile's foot; false triangulates the pile points alone (the paper's semi-3D Delaunay
    /// of the pile), whose hull then decides where the pile ends.
    pub tin_ground: bool,
    /// Leave holes instead of triangles with an edge longer than this, m (0: bridge every gap,
    /// so occluded parts are interpolated).
    pub tin_max_edge_m: f64,
    /// Fill the ground no beam reached near a pile (its hidden back) with the least material a
    /// pile at rest must have there: the seen points' cones at the angle of repose (the median
    /// slope of the seen faces; `scorer::repose`). False bridges the gap with the TIN alone, so
    /// the volume then depends on how far out the surface reaches. Needs `tin-ground`.
    pub unseen_at_repose: bool,
}

impl Default for BucketParams {
    fn default() -> Self {
        BucketParams {
            width_m: 2.5,
            depth_m: 1.5,
            length_m: 1.0,
            column_m: 0.5,
            column_origin_m: [0.0, 0.0],
            tin_cell_m: 0.15,
            tin_ground: true,
            tin_max_edge_m: 0.0,
            unseen_at_repose: true,
        }
    }
}

/// `[scorer.ranking.weights]`: how much each method counts in the score (0: not measured).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MethodWeights {
    /// Column moments, clipped.
    #[serde(rename = "A")]
    pub a: f64,
    /// Column moments, discrete.
    #[serde(rename = "A-discrete")]
    pub a_discrete: f64,
    /// Two-part bucket.
    #[serde(rename = "B")]
    pub b: f64,
    /// Three-part bucket.
    #[serde(rename = "C")]
    pub c: f64,
    /// Quadric fit.
    #[serde(rename = "D")]
    pub d: f64,
    /// Useful fill (beyond the paper).
    #[serde(rename = "F")]
    pub f: f64,
}

impl Default for MethodWeights {
    fn default() -> Self {
        MethodWeights {
            a: 0.0,
            a_discrete: 0.0,
            b: 0.0,
            c: 0.0,
            d: 1.0,
            f: 0.0,
        }
    }
}

impl MethodWeights {
    /// Every method with its weight.
    pub fn all(&self) -> [(Method, f64); 6] {
        [
            (Method::A, self.a),
            (Method::ADiscrete, self.a_discrete),
            (Method::B, self.b),
            (Method::C, self.c),
            (Method::D, self.d),
            (Method::Fill, self.f),
        ]
    }

    /// The weight of one method.
    pub fn of(&self, m: Method) -> f64 {
        self.all()
            .iter()
            .find(|(k, _)| *k == m)
            .map_or(0.0, |e| e.1)
    }

    /// The method that counts most (the first of equals).
    pub fn main(&self) -> Method {
        self.all()
            .iter()
            .fold((Method::D, f64::NEG_INFINITY), |best, &(m, w)| {
                if w > best.1 { (m, w) } else { best }
            })
            .0
    }
}

/// `[scorer.ranking]`: score = Σ over methods of weight · (convexity-weight · convexity −
/// sideload-weight · sideload) − drive-cost-weight · drive cost, each method's terms made
/// dimensionless (see `ranking`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case", deny_unknown_fields, default)]
pub struct RankingParams {
    /// Each method's weight (the paper's recommendation, D, alone by default).
    pub weights: MethodWeights,
    /// Weight of convexity.
    pub convexity_weight: f64,
    /// Weight of sideload.
    pub sideload_weight: f64,
    /// Weight of the cost of driving there from the vehicle's current pose (0: off).
    pub drive_cost_weight: f64,
    /// Driving this far costs 1 (plus turning by 180°), m.
    pub drive_cost_scale_m: f64,
    /// Weight of a concave face, whatever the methods' weights: D's convexity term where it is
    /// below 0 (a crease between two flanks, the inside of a notch) is added this many times, so
    /// that a ranking by fill (F) does not aim into a crease (0: off; D is then measured too).
    pub concave_weight: f64,
}

impl Default for RankingParams {
    fn default() -> Self {
        RankingParams {
            weights: MethodWeights::default(),
            convexity_weight: 1.0,
            sideload_weight: 1.0,
            drive_cost_weight: 0.0,
            drive_cost_scale_m: 10.0,
            concave_weight: 0.0,
        }
    }
}

/// `[scorer.hysteresis]`: how the chosen pose is held.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case", deny_unknown_fields, default)]
pub struct HysteresisParams {
    /// A challenger must beat the chosen pose's score by this fraction of the score's scale (the
    /// sweep's best score, in magnitude: scores of 0.04 and of 40 behave alike)…
    pub margin: f64,
    /// …for this many consecutive sweeps. A held choice behind the best by more than this fraction
    /// of the best score is replaced at once.
    pub sweeps: u32,
    /// See `sweeps`: the most a held choice may fall behind the best (a fraction of its score).
    pub max_deficit: f64,
    /// A candidate is the chosen one's successor if within this distance, m…
    pub match_distance_m: f64,
    /// …and this heading difference, degrees.
    pub match_heading_deg: f64,
    /// A chosen pose with no successor (no candidate within the gates) is held from its last
    /// sighting, flagged `CHOSEN_UNSEEN`: while the sweeps do not see its place (its trajectory in
    /// less than `candidates.min-coverage` of its columns: out of view, or to the side of a
    /// nodding scanner), and for this many sweeps that see it with no candidate there; then it
    /// is gone. A place beyond everything the sweep saw is gone at once, and a best clearly better
    /// than its last score (`max-deficit`) takes over at once. 0 turns the hold off: a pose with
    /// no successor is gone at once. The default, 2, took a planner driving to its choice from 36
    /// changes of place to 9 in 12 runs (docs/results.md, "A choice out of sight").
    pub unseen_sweeps: u32,
    /// The chosen pose is gone (scooped out) when its successor's trajectory holds less than this
    /// fraction of the volume it held when it was chosen.
    pub gone_volume_fraction: f64,
    /// Live scores are averaged over the sweeps a place is seen in: the weight of this sweep's
    /// score (1: no smoothing). See `scorer::smoothing`.
    pub smoothing: f64,
    /// A first choice (at the start, after a reset or a rebase) is made once one place has scored
    /// within `first-margin` of each sweep's best for this many consecutive sweeps (1: at once).
    pub confirm_sweeps: u32,
    /// The near-ties a first choice is made among, a fraction of the best score (as `margin`).
    /// Apart from `margin`: a wider set of near-ties lets the place waited on change from sweep
    /// to sweep, and with 0.15 a drive with noisy poses never chose.
    pub first_margin: f64,
    /// A first choice waits on a place seen squarely: of the candidates within `first-margin` of the
    /// sweep's best, the best whose heading is within this angle of the line of sight from the
    /// vehicle, degrees (the best of all if none is). A face seen at a grazing angle from afar
    /// scores unreliably (the paper's Fig. 6): on the approach a flank 50–70° off the line of
    /// sight came out within the margin from 20 m and fell behind by 10 m. 180 turns it off.
    pub first_max_view_deg: f64,
}

impl Default for HysteresisParams {
    fn default() -> Self {
        HysteresisParams {
            margin: 0.15,
            sweeps: 3,
            max_deficit: 0.2,
            match_distance_m: 0.5,
            match_heading_deg: 15.0,
            unseen_sweeps: 2,
            gone_volume_fraction: 0.5,
            smoothing: 0.4,
            confirm_sweeps: 2,
            first_margin: 0.1,
            first_max_view_deg: 45.0,
        }
    }
}

/// One violated rule: key path (under `scorer.`) and what is wrong.
pub type Violation = (String, String);

fn check(v: &mut Vec<Violation>, ok: bool, key: &str, msg: impl Into<String>) {
    if !ok {
        v.push((format!("scorer.{key}"), msg.into()));
    }
}

/// A value that must lie in `lo..=hi` (`unit` follows the interval in the message).
fn range(v: &mut Vec<Violation>, key: &str, x: f64, (lo, hi): (f64, f64), unit: &str) {
    check(
        v,
        in_range(x, lo, hi),
        key,
        format!("{x} is outside [{lo}, {hi}]{unit}"),
    );
}

fn in_range(x: f64, lo: f64, hi: f64) -> bool {
    x.is_finite() && x >= lo && x <= hi
}

impl Params {
    /// Every rule the values break (empty: usable).
    pub fn validate(&self) -> Vec<Violation> {
        let mut v = Vec::new();
        let r = |x: f64, lo: f64, hi: f64| in_range(x, lo, hi);
        check(
            &mut v,
            (1..=16).contains(&self.top_k),
            "top-k",
            format!(
                "{} is outside 1–16 (the candidate message holds 16)",
                self.top_k
            ),
        );
        range(&mut v, "min-range-m", self.min_range_m, (0.0, 100.0), " m");
        range(
            &mut v,
            "mixed-pixel-deg",
            self.mixed_pixel_deg,
            (0.0, 45.0),
            "° (0: keep mixed pixels)",
        );
        check(
            &mut v,
            r(self.max_range_m, 0.1, 1000.0) && self.max_range_m > self.min_range_m,
            "max-range-m",
            format!("{} must be in (min-range-m, 1000] m", self.max_range_m),
        );
        range(
            &mut v,
            "pose-max-age-s",
            self.pose_max_age_s,
            (0.001, 60.0),
            " s",
        );
        range(
            &mut v,
            "pose-wait-s",
            self.pose_wait_s,
            (0.0, 2.0),
            " s (0: place each line at once)",
        );
        range(
            &mut v,
            "pose-smoothing-s",
            self.pose_smoothing_s,
            (0.0, 5.0),
            " s (0: off)",
        );
        let g = &self.registration;
        range(
            &mut v,
            "registration.chunk-s",
            g.chunk_s,
            (0.05, 10.0),
            " s",
        );
        range(
            &mut v,
            "registration.tail-s",
            g.tail_s,
            (0.0, 10.0),
            " s (0: off)",
        );
        range(&mut v, "registration.cell-m", g.cell_m, (0.1, 5.0), " m");
        range(
            &mut v,
            "registration.min-cell-points",
            f64::from(g.min_cell_points),
            (3.0, 1e6),
            "",
        );
        range(
            &mut v,
            "registration.planarity",
            g.planarity,
            (0.0, 1.0),
            "",
        );
        range(
            &mut v,
            "registration.max-points",
            g.max_points as f64,
            (50.0, 1e7),
            "",
        );
        range(
            &mut v,
            "registration.max-distance-m",
            g.max_distance_m,
            (0.01, 5.0),
            " m",
        );
        range(
            &mut v,
            "registration.iterations",
            f64::from(g.iterations),
            (1.0, 100.0),
            "",
        );
        range(
            &mut v,
            "registration.min-information",
            g.min_information,
            (0.0, 1.0),
            "",
        );
        range(
            &mut v,
            "registration.min-step-m",
            g.min_step_m,
            (0.0, 1.0),
            " m",
        );
        range(
            &mut v,
            "registration.min-step-deg",
            g.min_step_deg,
            (0.0, 5.0),
            "°",
        );
        range(
            &mut v,
            "registration.max-step-m",
            g.max_step_m,
            (0.0, 5.0),
            " m",
        );
        range(
            &mut v,
            "registration.max-step-deg",
            g.max_step_deg,
            (0.0, 10.0),
            "°",
        );
        let c = &self.cloud;
        range(&mut v, "cloud.voxel-m", c.voxel_m, (0.01, 1.0), " m");
        check(
            &mut v,
            (1..=8).contains(&c.window_sweeps),
            "cloud.window-sweeps",
            format!("{} is outside 1–8", c.window_sweeps),
        );
        range(&mut v, "cloud.max-age-s", c.max_age_s, (0.0, 3600.0), " s");
        check(
            &mut v,
            (1000..=20_000_000).contains(&c.max_voxels),
            "cloud.max-voxels",
            format!("{} is outside 1000–20000000", c.max_voxels),
        );
        range(
            &mut v,
            "cloud.max-sweep-s",
            c.max_sweep_s,
            (0.1, 600.0),
            " s",
        );
        check(
            &mut v,
            c.defer_lines <= 1000,
            "cloud.defer-lines",
            format!("{} is above 1000", c.defer_lines),
        );
        let d = &self.detect;
        check(
            &mut v,
            r(d.normal_radius_m, 0.02, 5.0) && d.normal_radius_m >= c.voxel_m,
            "detect.normal-radius-m",
            format!(
                "{} must be in [0.02, 5] m and not below cloud.voxel-m",
                d.normal_radius_m
            ),
        );
        check(
            &mut v,
            (3..=10_000).contains(&d.min_neighbours),
            "detect.min-neighbours",
            format!("{} is outside 3–10000", d.min_neighbours),
        );
        range(&mut v, "detect.planarity", d.planarity, (0.0, 1.0), "");
        range(&mut v, "detect.linearity", d.linearity, (0.0, 1.0), "");
        range(
            &mut v,
            "detect.ground-max-deg",
            d.ground_max_deg,
            (0.0, 89.0),
            "°",
        );
        check(
            &mut v,
            r(d.pile_max_deg, 0.0, 90.0) && d.pile_max_deg > d.ground_max_deg,
            "detect.pile-max-deg",
            format!(
                "{} must be above ground-max-deg and at most 90°",
                d.pile_max_deg
            ),
        );
        range(
            &mut v,
            "detect.cluster-radius-m",
            d.cluster_radius_m,
            (0.01, 5.0),
            " m",
        );
        check(
            &mut v,
            d.min_cluster_points >= 1,
            "detect.min-cluster-points",
            "must be at least 1",
        );
        range(
            &mut v,
            "detect.ramp-tolerance-m",
            d.ramp_tolerance_m,
            (0.001, 1.0),
            " m",
        );
        range(
            &mut v,
            "detect.ramp-min-width-m",
            d.ramp_min_width_m,
            (0.0, 100.0),
            " m",
        );
        range(
            &mut v,
            "detect.ramp-max-contact",
            d.ramp_max_contact,
            (0.0, 1.0),
            "",
        );
        range(
            &mut v,
            "detect.ramp-max-deg",
            d.ramp_max_deg,
            (0.0, 90.0),
            "° (0: no ramps)",
        );
        let g = &self.ground;
        range(&mut v, "ground.sigma-m", g.sigma_m, (0.001, 1.0), " m");
        check(
            &mut v,
            g.confidence.is_finite() && g.confidence > 0.0 && g.confidence < 1.0,
            "ground.confidence",
            format!("{} is outside (0, 1)", g.confidence),
        );
        check(
            &mut v,
            (1..=100_000).contains(&g.max_iterations),
            "ground.max-iterations",
            format!("{} is outside 1–100000", g.max_iterations),
        );
        check(
            &mut v,
            (1..=100).contains(&g.em_iterations),
            "ground.em-iterations",
            format!("{} is outside 1–100", g.em_iterations),
        );
        check(
            &mut v,
            (10..=1_000_000).contains(&g.sample_points),
            "ground.sample-points",
            format!("{} is outside 10–1000000", g.sample_points),
        );
        check(
            &mut v,
            g.refit_iterations <= 100,
            "ground.refit-iterations",
            format!("{} is above 100", g.refit_iterations),
        );
        let k = &self.candidates;
        range(
            &mut v,
            "candidates.border-height-m",
            k.border_height_m,
            (0.01, 5.0),
            " m",
        );
        range(
            &mut v,
            "candidates.spacing-m",
            k.spacing_m,
            (0.02, 10.0),
            " m",
        );
        check(
            &mut v,
            !k.heading_offsets_deg.is_empty()
                && k.heading_offsets_deg.len() <= 16
                && k.heading_offsets_deg.iter().all(|a| r(*a, -89.0, 89.0)),
            "candidates.heading-offsets-deg",
            "must hold 1–16 angles within ±89°",
        );
        range(
            &mut v,
            "candidates.min-coverage",
            k.min_coverage,
            (0.0, 1.0),
            "",
        );
        check(
            &mut v,
            (1..=100_000).contains(&k.max_foot_points),
            "candidates.max-foot-points",
            format!("{} is outside 1–100000", k.max_foot_points),
        );
        let b = &self.bucket;
        for (key, x, lo, hi) in [
            ("bucket.width-m", b.width_m, 0.2, 10.0),
            ("bucket.depth-m", b.depth_m, 0.1, 10.0),
            ("bucket.length-m", b.length_m, 0.1, 10.0),
            ("bucket.column-m", b.column_m, 0.05, 5.0),
            ("bucket.tin-cell-m", b.tin_cell_m, 0.01, 2.0),
        ] {
            check(
                &mut v,
                r(x, lo, hi),
                key,
                format!("{x} is outside [{lo}, {hi}] m"),
            );
        }
        range(
            &mut v,
            "bucket.tin-max-edge-m",
            b.tin_max_edge_m,
            (0.0, 100.0),
            " m",
        );
        check(
            &mut v,
            b.column_origin_m.iter().all(|x| r(*x, -1e4, 1e4)),
            "bucket.column-origin-m",
            "must be finite, within ±10 km",
        );
        let q = &self.ranking;
        for (key, x) in [
            ("ranking.convexity-weight", q.convexity_weight),
            ("ranking.sideload-weight", q.sideload_weight),
            ("ranking.drive-cost-weight", q.drive_cost_weight),
            ("ranking.concave-weight", q.concave_weight),
        ] {
            check(
                &mut v,
                r(x, 0.0, 1000.0),
                key,
                format!("{x} is outside [0, 1000]"),
            );
        }
        for (m, w) in q.weights.all() {
            check(
                &mut v,
                r(w, 0.0, 1000.0),
                "ranking.weights",
                format!("{m:?}: {w} is outside [0, 1000]"),
            );
        }
        check(
            &mut v,
            q.weights.all().iter().any(|e| e.1 > 0.0),
            "ranking.weights",
            "some method must count: give one a weight above 0",
        );
        check(
            &mut v,
            r(q.drive_cost_scale_m, 0.1, 10_000.0),
            "ranking.drive-cost-scale-m",
            format!("{} is outside [0.1, 10000] m", q.drive_cost_scale_m),
        );
        let h = &self.hysteresis;
        check(
            &mut v,
            r(h.margin, 0.0, 10.0),
            "hysteresis.margin",
            format!(
                "{} is outside [0, 10] (a fraction of the best score)",
                h.margin
            ),
        );
        check(
            &mut v,
            r(h.first_margin, 0.0, 10.0),
            "hysteresis.first-margin",
            format!(
                "{} is outside [0, 10] (a fraction of the best score)",
                h.first_margin
            ),
        );
        check(
            &mut v,
            (1..=1000).contains(&h.sweeps),
            "hysteresis.sweeps",
            format!("{} is outside 1–1000", h.sweeps),
        );
        range(
            &mut v,
            "hysteresis.match-distance-m",
            h.match_distance_m,
            (0.01, 10.0),
            " m",
        );
        range(
            &mut v,
            "hysteresis.match-heading-deg",
            h.match_heading_deg,
            (0.0, 180.0),
            "°",
        );
        check(
            &mut v,
            h.unseen_sweeps <= 1000,
            "hysteresis.unseen-sweeps",
            format!("{} is outside 0–1000", h.unseen_sweeps),
        );
        range(
            &mut v,
            "hysteresis.gone-volume-fraction",
            h.gone_volume_fraction,
            (0.0, 1.0),
            "",
        );
        check(
            &mut v,
            r(h.max_deficit, 0.0, 10.0) && h.max_deficit >= h.margin,
            "hysteresis.max-deficit",
            format!(
                "{} must be in [margin, 10] (a fraction of the best score)",
                h.max_deficit
            ),
        );
        range(
            &mut v,
            "hysteresis.smoothing",
            h.smoothing,
            (0.01, 1.0),
            " (1: no smoothing)",
        );
        check(
            &mut v,
            (1..=100).contains(&h.confirm_sweeps),
            "hysteresis.confirm-sweeps",
            format!("{} is outside 1–100 (1: choose at once)", h.confirm_sweeps),
        );
        range(
            &mut v,
            "hysteresis.first-max-view-deg",
            h.first_max_view_deg,
            (0.0, 180.0),
            " degrees (180: off)",
        );
        v
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid_and_round_trip_through_toml() {
        let p = Params::default();
        assert!(p.validate().is_empty(), "{:?}", p.validate());
        let text = toml::to_string(&p).unwrap();
        let back: Params = toml::from_str(&text).unwrap();
        assert_eq!(back, p);
    }

    #[test]
    fn violations_name_their_keys() {
        let mut p = Params {
            top_k: 0,
            ..Params::default()
        };
        p.detect.pile_max_deg = 5.0;
        p.bucket.width_m = -1.0;
        p.candidates.heading_offsets_deg.clear();
        let keys: Vec<String> = p.validate().into_iter().map(|(k, _)| k).collect();
        assert_eq!(
            keys,
            [
                "scorer.top-k",
                "scorer.detect.pile-max-deg",
                "scorer.candidates.heading-offsets-deg",
                "scorer.bucket.width-m"
            ]
        );
    }

    /// The keys `validate` names after `change` is applied to the defaults.
    fn violated(change: impl Fn(&mut Params)) -> Vec<String> {
        let mut p = Params::default();
        change(&mut p);
        p.validate().into_iter().map(|(k, _)| k).collect()
    }

    #[test]
    fn every_bound_is_inclusive_or_exclusive_as_documented() {
        type Case = (&'static str, fn(&mut Params), bool);
        // One row per case: (key, change to the defaults, whether the result is valid).
        #[rustfmt::skip]
        let cases: &[Case] = &[
            ("top-k", |p| p.top_k = 16, true),
            ("top-k", |p| p.top_k = 17, false),
            ("min-range-m", |p| p.min_range_m = 0.0, true),
            ("mixed-pixel-deg", |p| p.mixed_pixel_deg = 0.0, true),
            ("mixed-pixel-deg", |p| p.mixed_pixel_deg = 46.0, false),
            ("min-range-m", |p| p.min_range_m = -0.01, false),
            ("min-range-m", |p| p.min_range_m = f64::NAN, false),
            ("max-range-m", |p| p.max_range_m = 1000.0, true),
            ("max-range-m", |p| p.max_range_m = 1000.5, false),
            ("max-range-m", |p| p.max_range_m = p.min_range_m, false),
            ("cloud.defer-lines", |p| p.cloud.defer_lines = 1000, true),
            ("cloud.defer-lines", |p| p.cloud.defer_lines = 1001, false),
            ("detect.normal-radius-m", |p| p.detect.normal_radius_m = p.cloud.voxel_m, true),
            ("detect.normal-radius-m", |p| p.detect.normal_radius_m = p.cloud.voxel_m * 0.9, false),
            ("detect.pile-max-deg", |p| p.detect.pile_max_deg = p.detect.ground_max_deg, false),
            ("detect.pile-max-deg", |p| p.detect.pile_max_deg = 90.0, true),
            ("detect.min-cluster-points", |p| p.detect.min_cluster_points = 1, true),
            ("detect.min-cluster-points", |p| p.detect.min_cluster_points = 0, false),
            ("detect.ramp-tolerance-m", |p| p.detect.ramp_tolerance_m = 0.0, false),
            ("detect.ramp-tolerance-m", |p| p.detect.ramp_tolerance_m = 0.001, true),
            ("detect.ramp-min-width-m", |p| p.detect.ramp_min_width_m = -1.0, false),
            ("detect.ramp-max-contact", |p| p.detect.ramp_max_contact = 1.5, false),
            ("detect.ramp-max-deg", |p| p.detect.ramp_max_deg = 0.0, true),
            ("detect.ramp-max-deg", |p| p.detect.ramp_max_deg = 91.0, false),
            ("ground.confidence", |p| p.ground.confidence = 0.5, true),
            ("ground.confidence", |p| p.ground.confidence = 0.0, false),
            ("ground.confidence", |p| p.ground.confidence = 1.0, false),
            ("ground.confidence", |p| p.ground.confidence = 1.5, false),
            ("ground.confidence", |p| p.ground.confidence = -0.5, false),
            ("ground.confidence", |p| p.ground.confidence = f64::NAN, false),
            ("ground.refit-iterations", |p| p.ground.refit_iterations = 100, true),
            ("ground.refit-iterations", |p| p.ground.refit_iterations = 101, false),
            ("candidates.heading-offsets-deg", |p| p.candidates.heading_offsets_deg = vec![89.0; 16], true),
            ("candidates.heading-offsets-deg", |p| p.candidates.heading_offsets_deg = vec![0.0; 17], false),
            ("candidates.heading-offsets-deg", |p| p.candidates.heading_offsets_deg = vec![0.0, -89.5], false),
            ("bucket.column-origin-m", |p| p.bucket.column_origin_m[1] = -1e4, true),
            ("bucket.column-origin-m", |p| p.bucket.column_origin_m[1] = f64::INFINITY, false),
            ("ranking.weights", |p| { p.ranking.weights = MethodWeights { d: 0.0, c: 1e-3, ..MethodWeights::default() } }, true),
            ("ranking.weights", |p| p.ranking.weights.b = -1.0, false),
            ("ranking.drive-cost-weight", |p| p.ranking.drive_cost_weight = 1000.0, true),
            ("ranking.drive-cost-weight", |p| p.ranking.drive_cost_weight = 1001.0, false),
            ("ranking.concave-weight", |p| p.ranking.concave_weight = 4.0, true),
            ("ranking.concave-weight", |p| p.ranking.concave_weight = -0.5, false),
            ("hysteresis.unseen-sweeps", |p| p.hysteresis.unseen_sweeps = 0, true),
            ("hysteresis.unseen-sweeps", |p| p.hysteresis.unseen_sweeps = 1001, false),
            ("hysteresis.gone-volume-fraction", |p| p.hysteresis.gone_volume_fraction = 1.0, true),
            ("hysteresis.gone-volume-fraction", |p| p.hysteresis.gone_volume_fraction = 1.01, false),
            ("hysteresis.smoothing", |p| p.hysteresis.smoothing = 1.0, true),
            ("hysteresis.max-deficit", |p| p.hysteresis.max_deficit = 0.05, false),
            ("hysteresis.smoothing", |p| p.hysteresis.smoothing = 0.0, false),
            ("hysteresis.confirm-sweeps", |p| p.hysteresis.confirm_sweeps = 1, true),
            ("hysteresis.confirm-sweeps", |p| p.hysteresis.confirm_sweeps = 0, false),
            ("hysteresis.first-max-view-deg", |p| p.hysteresis.first_max_view_deg = 180.0, true),
            ("hysteresis.first-max-view-deg", |p| p.hysteresis.first_max_view_deg = f64::NAN, false),
        ];
        for (i, (key, change, ok)) in cases.iter().enumerate() {
            let keys = violated(change);
            if *ok {
                assert!(keys.is_empty(), "case {i} ({key}): {keys:?}");
            } else {
                assert!(
                    keys.contains(&format!("scorer.{key}")),
                    "case {i} ({key}): {keys:?}"
                );
            }
        }
    }

    #[test]
    fn method_weights_use_the_papers_names() {
        let p: Params = toml::from_str("[ranking.weights]\nA-discrete = 2.0\nD = 0.5\n").unwrap();
        assert_eq!(p.ranking.weights.of(Method::ADiscrete), 2.0);
        assert_eq!(p.ranking.weights.of(Method::D), 0.5);
        assert_eq!(p.ranking.weights.main(), Method::ADiscrete);
        // Equal weights: the first in the paper's order counts most.
        let tie: Params = toml::from_str("[ranking.weights]\nB = 1.0\nC = 1.0\nD = 1.0\n").unwrap();
        assert_eq!(tie.ranking.weights.main(), Method::B);
        assert!(toml::from_str::<Params>("[ranking.weights]\nE = 1.0\n").is_err());
        let none: Params = toml::from_str("[ranking.weights]\nD = 0.0\n").unwrap();
        assert!(
            none.validate()
                .iter()
                .any(|(k, _)| k == "scorer.ranking.weights")
        );
    }
}
