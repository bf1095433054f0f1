//! The score of an attack pose: Σ over methods of weight · (convexity − sideload), minus the driving
//! cost, with weights from config and each method's quantities turned into dimensionless terms of
//! comparable size:
//!
//! | method | convexity term | sideload term |
//! |---|---|---|
//! | A | 1 − (A_C/V)/(w/4): the mean lateral distance of the columns' volume V against a flat face's w/4 | 0 |
//! | A-discrete | 1 − (A'_C/Σh)/(mean lateral distance of the columns) | 0 |
//! | B | B_C/(w·L): the mean fill height under the bucket's footprint, m per m | B_S |
//! | C | C_C | C_S |
//! | D | D_C·w/2: how far the face falls away across half the bucket, per metre | D_S |
//! | F (beyond the paper) | useful fill × coverage / (w·d): the mean height of what sits evenly in the seen part of the pass | 0 (in the fill) |
//!
//! A flat face scores 0 convexity in every method, a convex one more. Sarata's A_C is "lower is
//! better" and also low where there is little volume (the paper's Fig. 6 failure); normalising by
//! the volume makes it a convexity measure like the others without changing which pose has the
//! lowest moment per unit of material.
//!
//! The driving cost (the paper's future work) is the distance from the vehicle to the attack point
//! over `drive-cost-scale-m` plus the turn it needs over 180°.
//!
//! A concave face (beyond the paper) can cost on its own: `concave-weight` times D's convexity
//! term where that is negative, whatever the methods' weights, so that a ranking by fill keeps out
//! of the crease between two flanks (where the bucket meets both at once) without taking on D's
//! preference among convex faces.

use crate::params::{BucketParams, Method, RankingParams};
use glam::DVec2;

/// Everything measured at one pose.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Quantities {
    /// A_C (eq. 1), m⁴.
    pub ac: f64,
    /// A'_C, m².
    pub ac_discrete: f64,
    /// B_C (eq. 2), m³.
    pub bc: f64,
    /// B_S (eq. 3).
    pub bs: f64,
    /// C_C (eq. 4).
    pub cc: f64,
    /// C_S (eq. 5).
    pub cs: f64,
    /// D_C (eq. 8), 1/m.
    pub dc: f64,
    /// D_S (eq. 9).
    pub ds: f64,
    /// B's sideload with its sign (positive: heavier on the left).
    pub b_side: f64,
    /// C's sideload with its sign.
    pub c_side: f64,
    /// D's horizontal slope term d with its sign (positive: the face rises to the left).
    pub d_side: f64,
    /// Pile volume in the trajectory, m³ (the TIN's).
    pub volume: f64,
    /// The column model's own volume in the trajectory, m³ (A_C's normaliser).
    pub column_volume: f64,
    /// Σ of the discrete columns' heights (A'_C's normaliser), m.
    pub discrete_heights: f64,
    /// Mean lateral distance of the discrete columns' centres, m.
    pub discrete_mean_lateral: f64,
    /// Observed fraction of the trajectory's columns.
    pub coverage: f64,
    /// Points the quadric was fitted to (0: no fit; D_C and D_S are then 0).
    pub d_points: u32,
    /// Method F: the useful fill of a pass, 2 min(V_l, V_r), m³.
    pub fill: f64,
    /// Method F's signed sideload (positive: heavier on the left).
    pub fill_side: f64,
}

impl Quantities {
    /// The paper's eight, in `shm_types::quantity` order: A_C, A'_C, B_C, B_S, C_C, C_S, D_C, D_S.
    pub fn paper(&self) -> [f64; 8] {
        [
            self.ac,
            self.ac_discrete,
            self.bc,
            self.bs,
            self.cc,
            self.cs,
            self.dc,
            self.ds,
        ]
    }
}

/// The names of [`Quantities::paper`], as `pile-eval` prints them.
pub const QUANTITY_NAMES: [&str; 8] = ["AC", "AC_discrete", "BC", "BS", "CC", "CS", "DC", "DS"];

/// A method's (convexity, sideload) terms, or `None` when the method could not measure the pose.
pub fn terms(q: &Quantities, method: Method, b: &BucketParams) -> Option<(f64, f64)> {
    match method {
        Method::A => {
            // Normalised by the columns' own volume: A_C and its normaliser from one model.
            if q.column_volume < crate::quantities::VOLUME_EPSILON {
                return Some((0.0, 0.0));
            }
            Some((1.0 - (q.ac / q.column_volume) / (b.width_m / 4.0), 0.0))
        }
        Method::ADiscrete => {
            if q.discrete_heights <= 1e-9 || q.discrete_mean_lateral <= 0.0 {
                return Some((0.0, 0.0));
            }
            Some((
                1.0 - (q.ac_discrete / q.discrete_heights) / q.discrete_mean_lateral,
                0.0,
            ))
        }
        Method::B => Some((q.bc / (b.width_m * b.length_m), q.bs)),
        Method::C => Some((q.cc, q.cs)),
        Method::D => (q.d_points > 0).then_some((q.dc * b.width_m / 2.0, q.ds)),
        // The fill seen: where the pass's columns hold no observation, the TIN bridges a shadow
        // from the top of what cast it, above the surface hidden there, so the fill it measures
        // is counted by the share of the pass that was seen.
        Method::Fill => Some((q.fill * q.coverage / (b.width_m * b.depth_m), 0.0)),
    }
}

/// Where the vehicle is, for the driving cost (ground frame).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VehicleAt {
    /// Position, ground frame xy.
    pub position: DVec2,
    /// Heading, rad, ground frame.
    pub heading: f64,
}

/// The driving cost of reaching `at` with heading `heading` (ground frame) from the vehicle.
pub fn drive_cost(v: &VehicleAt, at: DVec2, heading: f64, r: &RankingParams) -> f64 {
    let turn = (heading - v.heading + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU)
        - std::f64::consts::PI;
    (at - v.position).length() / r.drive_cost_scale_m + turn.abs() / std::f64::consts::PI
}

/// The score (higher is better), `None` when a weighted method could not measure the pose.
pub fn score(
    q: &Quantities,
    b: &BucketParams,
    r: &RankingParams,
    drive: Option<f64>,
) -> Option<f64> {
    let mut s = -r.drive_cost_weight * drive.unwrap_or(0.0);
    for (m, w) in r.weights.all() {
        if w > 0.0 {
            let (conv, side) = terms(q, m, b)?;
            s += w * (r.convexity_weight * conv - r.sideload_weight * side);
        }
    }
    if r.concave_weight > 0.0
        && let Some((conv, _)) = terms(q, Method::D, b)
    {
        // Only a concave face costs; where the quadric could not be fitted nothing is known.
        s += r.concave_weight * conv.min(0.0);
    }
    Some(s)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::MethodWeights;

    #[test]
    fn a_flat_face_scores_zero_in_every_method_and_convex_more() {
        let b = BucketParams::default();
        let w = b.width_m;
        // A flat face: volume spread evenly across (mean lateral distance w/4), thirds equal.
        let flat = Quantities {
            ac: 2.0 * w / 4.0,
            volume: 2.0,
            column_volume: 2.0,
            ac_discrete: 3.0 * 0.75,
            discrete_heights: 3.0,
            discrete_mean_lateral: 0.75,
            d_points: 100,
            ..Quantities::default()
        };
        for m in [
            Method::A,
            Method::ADiscrete,
            Method::B,
            Method::C,
            Method::D,
        ] {
            assert!(terms(&flat, m, &b).unwrap().0.abs() < 1e-12, "{m:?}");
        }
        let convex = Quantities {
            ac: 2.0 * w / 6.0,
            ac_discrete: 3.0 * 0.5,
            bc: 0.2,
            cc: 0.4,
            dc: 0.05,
            ..flat
        };
        for m in [
            Method::A,
            Method::ADiscrete,
            Method::B,
            Method::C,
            Method::D,
        ] {
            assert!(terms(&convex, m, &b).unwrap().0 > 0.05, "{m:?}");
        }
        // D needs a fit.
        assert!(terms(&Quantities::default(), Method::D, &b).is_none());
    }

    #[test]
    fn each_methods_terms_have_their_closed_form() {
        let b = BucketParams {
            width_m: 2.5,
            length_m: 1.5,
            ..BucketParams::default()
        };
        let q = Quantities {
            ac: 0.5,
            volume: 2.0,
            column_volume: 2.0,
            ac_discrete: 0.6,
            discrete_heights: 1.2,
            discrete_mean_lateral: 0.8,
            bc: 0.75,
            bs: 0.1,
            cc: 0.3,
            cs: 0.2,
            dc: 0.4,
            ds: 0.05,
            d_points: 10,
            ..Quantities::default()
        };
        let want = [
            (Method::A, (1.0 - (0.5 / 2.0) / (2.5 / 4.0), 0.0)),
            (Method::ADiscrete, (1.0 - (0.6 / 1.2) / 0.8, 0.0)),
            (Method::B, (0.75 / (2.5 * 1.5), 0.1)),
            (Method::C, (0.3, 0.2)),
            (Method::D, (0.4 * 2.5 / 2.0, 0.05)),
        ];
        for (m, (conv, side)) in want {
            let (c, s) = terms(&q, m, &b).unwrap();
            assert!(
                (c - conv).abs() < 1e-12 && (s - side).abs() < 1e-12,
                "{m:?}: {c} {s}"
            );
        }
    }

    #[test]
    fn the_driving_cost_is_distance_and_turn_from_where_the_vehicle_is() {
        let r = RankingParams {
            drive_cost_scale_m: 4.0,
            ..RankingParams::default()
        };
        let v = VehicleAt {
            position: DVec2::new(3.0, -1.0),
            heading: 3.0,
        };
        // 5 m away (a 3-4-5 triangle), turning from 3 rad to −3 rad: 2π − 6 rad the short way.
        let cost = drive_cost(&v, DVec2::new(6.0, 3.0), -3.0, &r);
        let want = 5.0 / 4.0 + (std::f64::consts::TAU - 6.0) / std::f64::consts::PI;
        assert!((cost - want).abs() < 1e-12, "{cost} against {want}");
        assert!(drive_cost(&v, v.position, v.heading, &r).abs() < 1e-12);
    }

    #[test]
    fn weights_blend_the_methods() {
        let b = BucketParams::default();
        let q = Quantities {
            cc: 0.4,
            cs: 0.1,
            dc: 0.1,
            ds: 0.02,
            d_points: 9,
            ..Quantities::default()
        };
        let only = |c: f64, d: f64| RankingParams {
            weights: MethodWeights {
                c,
                d,
                ..MethodWeights::default()
            },
            ..RankingParams::default()
        };
        let (sc, sd) = (
            score(&q, &b, &only(1.0, 0.0), None).unwrap(),
            score(&q, &b, &only(0.0, 1.0), None).unwrap(),
        );
        assert!((sc - 0.3).abs() < 1e-12 && (sd - (0.1 * 1.25 - 0.02)).abs() < 1e-12);
        let both = score(&q, &b, &only(0.5, 2.0), None).unwrap();
        assert!((both - (0.5 * sc + 2.0 * sd)).abs() < 1e-12);
    }

    #[test]
    fn a_concave_face_costs_concave_weight_times_d_s_term_and_a_convex_one_nothing() {
        let b = BucketParams::default(); // 2.5 m wide: D's term is D_C · 1.25
        let by_fill = |concave_weight: f64| RankingParams {
            weights: MethodWeights {
                d: 0.0,
                f: 1.0,
                ..MethodWeights::default()
            },
            concave_weight,
            ..RankingParams::default()
        };
        let fill = b.width_m * b.depth_m * 0.8; // F's term 0.8
        let crease = Quantities {
            fill,
            coverage: 1.0,
            dc: -0.1,
            ds: 0.3, // D's sideload does not count here
            d_points: 40,
            ..Quantities::default()
        };
        let plain = score(&crease, &b, &by_fill(0.0), None).unwrap();
        assert!((plain - 0.8).abs() < 1e-12, "{plain}");
        let penalised = score(&crease, &b, &by_fill(4.0), None).unwrap();
        assert!(
            (penalised - (0.8 - 4.0 * 0.125)).abs() < 1e-12,
            "{penalised}"
        );
        // A convex face, or one the quadric could not be fitted to, keeps F's score.
        let convex = Quantities { dc: 0.1, ..crease };
        assert!((score(&convex, &b, &by_fill(4.0), None).unwrap() - 0.8).abs() < 1e-12);
        let unfitted = Quantities {
            d_points: 0,
            ..crease
        };
        assert!((score(&unfitted, &b, &by_fill(4.0), None).unwrap() - 0.8).abs() < 1e-12);
        // A pass seen over 70 % of its columns counts 70 % of what the TIN holds there.
        let shadowed = Quantities {
            coverage: 0.7,
            ..convex
        };
        let seen = score(&shadowed, &b, &by_fill(0.0), None).unwrap();
        assert!((seen - 0.56).abs() < 1e-12, "{seen}");
    }

    #[test]
    fn sideload_and_driving_cost_lower_the_score() {
        let b = BucketParams::default();
        let r = RankingParams {
            drive_cost_weight: 1.0,
            ..RankingParams::default()
        };
        let q = Quantities {
            dc: 0.1,
            ds: 0.0,
            d_points: 50,
            ..Quantities::default()
        };
        let side = Quantities { ds: 0.2, ..q };
        assert!(score(&q, &b, &r, None) > score(&side, &b, &r, None));
        let v = VehicleAt {
            position: DVec2::ZERO,
            heading: 0.0,
        };
        let near = drive_cost(&v, DVec2::new(5.0, 0.0), 0.0, &r);
        let far_turned = drive_cost(&v, DVec2::new(10.0, 0.0), std::f64::consts::FRAC_PI_2, &r);
        assert!((near - 0.5).abs() < 1e-12 && (far_turned - 1.5).abs() < 1e-12);
        assert!(score(&q, &b, &r, Some(near)) > score(&q, &b, &r, Some(far_turned)));
    }
}
