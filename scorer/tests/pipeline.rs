//! The whole end-of-sweep pipeline (`score_cloud`, `score_poses`) on heightfields whose answers
//! are known in closed form: a cone (h 3 m, r 6 m: volume π r² h / 3 within 2 %, feet on a circle,
//! every flank convex), the same cone cut flat (a frustum's volume), the paper's twin cones (the
//! hollow between them concave), two cones apart, and the cone on ground tilted by 4° about y.
//! Points every 0.1 m with 1 cm of noise, through the daemon's voxel cloud.

use glam::{DQuat, DVec2, DVec3};
use scorer::cloud::{CloudPoint, VoxelCloud};
use scorer::features::Class;
use scorer::frame::LocalFrame;
use scorer::params::Params;
use scorer::pipeline::{
    Detail, StageTimes, SweepResult, feet, prepare, ranking, score_cloud, score_poses,
};
use scorer::ranking::QUANTITY_NAMES;
use scorer::report::result_json;
use scorer::rng::Rng;

const H: f64 = 3.0;
const R: f64 = 6.0;

fn cone(x: f64, y: f64, cx: f64, cy: f64) -> f64 {
    (H * (1.0 - ((x - cx).powi(2) + (y - cy).powi(2)).sqrt() / R)).max(0.0)
}

/// A heightfield sampled every 0.1 m over `half` m around the origin, rotated by `tilt`.
fn cloud(height: impl Fn(f64, f64) -> f64, half: f64, tilt: DQuat) -> Vec<CloudPoint> {
    let params = Params::default();
    let mut c = VoxelCloud::new(&params.cloud, &params.detect);
    let mut rng = Rng::new(11);
    let k = (2.0 * half / 0.1) as i32;
    for i in 0..k {
        for j in 0..k {
            let (x, y) = (
                -half + 0.013 + f64::from(i) * 0.1,
                -half + 0.017 + f64::from(j) * 0.1,
            );
            let noise = ((rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 0.02;
            c.insert(tilt * DVec3::new(x, y, height(x, y) + noise), 0);
        }
        c.end_line();
    }
    c.flush();
    c.points()
}

fn score(points: &[CloudPoint]) -> SweepResult {
    score_cloud(
        points,
        LocalFrame::default(),
        &Params::default(),
        None,
        Detail::All,
    )
}

fn count(r: &SweepResult, c: Class) -> usize {
    r.counts[c as usize]
}

#[test]
fn a_cone_on_flat_ground() {
    let pts = cloud(|x, y| cone(x, y, 0.0, 0.0), 12.0, DQuat::IDENTITY);
    let r = score(&pts);
    let g = r.ground.expect("a ground plane").plane;
    assert!(g.normal.angle_between(DVec3::Z).to_degrees() < 0.3, "{g:?}");
    assert!(g.offset.abs() < 0.01, "{g:?}");
    assert_eq!(r.piles, 1);
    let truth = std::f64::consts::PI * R * R * H / 3.0;
    assert!(
        (r.pile_volume - truth).abs() < 0.02 * truth,
        "volume {} against {truth}",
        r.pile_volume
    );
    // 24 m × 24 m at 0.1 m: 57 600 points, 11 300 of them over the cone's footprint.
    let footprint = std::f64::consts::PI * R * R / 0.01;
    let pile = count(&r, Class::Pile) as f64;
    assert!(
        pile > 0.7 * footprint && pile < 1.05 * footprint,
        "{pile} pile points against {footprint}"
    );
    assert!(count(&r, Class::Ground) as f64 > 0.9 * (57_600.0 - footprint));
    assert_eq!(count(&r, Class::Wall), 0);
    // Feet on the circle, heading into the pile; every flank is convex and balanced.
    assert!(r.feet > 50, "{} feet", r.feet);
    assert!(!r.candidates.is_empty());
    for c in &r.candidates {
        let xy = c.position.truncate();
        assert!((xy.length() - R).abs() < 0.7, "foot at {xy}");
        let inward = (-xy).to_angle();
        let off = (c.heading - c.offset_deg.to_radians() - inward + std::f64::consts::PI)
            .rem_euclid(std::f64::consts::TAU)
            - std::f64::consts::PI;
        assert!(off.to_degrees().abs() < 12.0, "heading off by {off}");
        assert!(c.q.dc > 0.0, "D_C {} at {xy}", c.q.dc);
        // Straight in, C's centre third holds more than either side (convex) and the sides hold
        // alike (no sideload): C_C > 0, C_S ≈ 0.
        if c.offset_deg == 0.0 {
            assert!(c.q.cc > 0.02, "C_C {} at {xy}", c.q.cc);
            assert!(c.q.cs < 0.05, "C_S {} at {xy}", c.q.cs);
        }
        // Column moments of a flank: material either side of the centre line.
        assert!(c.q.ac > 0.0 && c.q.ac_discrete > 0.0, "{:?}", c.q);
        assert!(c.q.volume > 0.0);
        assert!(c.score.is_finite());
        assert!(c.position.z.abs() < 0.4, "{}", c.position);
    }
    // Best first, and `ranking` agrees.
    assert!(
        r.candidates.windows(2).all(|w| w[0].score >= w[1].score),
        "not sorted"
    );
    assert_eq!(
        ranking(&r.candidates),
        (0..r.candidates.len()).collect::<Vec<_>>()
    );
    result_json_says_the_same(&r);
}

/// `result_json` (what `pile-eval score --json` and the daemon's snapshots print) parses, and says
/// what the result holds: the counts, the volume, every candidate's quantities in the paper's order.
fn result_json_says_the_same(r: &SweepResult) {
    let top = [2, 0, 1];
    let text = result_json(r, &r.candidates, &top);
    let j: serde_json::Value =
        serde_json::from_str(&text).unwrap_or_else(|e| panic!("{e}: {text}"));
    assert_eq!(j["piles"], r.piles);
    assert_eq!(j["counts"]["pile"], count(r, Class::Pile));
    assert!((j["volume_m3"].as_f64().unwrap() - r.pile_volume).abs() < 1e-9);
    assert_eq!(j["top"], serde_json::json!(top));
    let cands = j["candidates"].as_array().unwrap();
    assert_eq!(cands.len(), r.candidates.len());
    for (c, jc) in r.candidates.iter().zip(cands) {
        for (name, v) in QUANTITY_NAMES.iter().zip(c.q.paper()) {
            assert!((jc[*name].as_f64().unwrap() - v).abs() < 1e-9, "{name}");
        }
        assert!((jc["score"].as_f64().unwrap() - c.score).abs() < 1e-9);
    }
    let first = &r.candidates[0].q;
    assert_eq!(
        first.paper(),
        [
            first.ac,
            first.ac_discrete,
            first.bc,
            first.bs,
            first.cc,
            first.cs,
            first.dc,
            first.ds
        ]
    );
}

#[test]
fn twin_cones_the_best_is_on_a_flank_never_in_the_hollow() {
    let twin = |x: f64, y: f64| cone(x, y, 0.0, 2.2).max(cone(x, y, 0.0, -2.2));
    let pts = cloud(twin, 13.0, DQuat::IDENTITY);
    let r = score(&pts);
    assert_eq!(r.piles, 1, "the cones overlap into one pile");
    // The hollow's feet: where the two circles meet, at x = ±√(6² − 2.2²).
    let saddle = (R * R - 2.2 * 2.2).sqrt();
    let in_hollow = |c: &scorer::pipeline::Candidate| {
        let p = c.position.truncate();
        p.y.abs() < 0.6 && (p.x.abs() - saddle).abs() < 1.0
    };
    let hollow: Vec<_> = r
        .candidates
        .iter()
        .filter(|c| in_hollow(c) && c.offset_deg == 0.0)
        .collect();
    assert!(!hollow.is_empty(), "a candidate at the hollow");
    for c in &hollow {
        assert!(
            c.q.dc < 0.0,
            "D_C {} in the hollow at {}",
            c.q.dc,
            c.position
        );
    }
    let top = &r.candidates[0];
    assert!(!in_hollow(top), "top at {}", top.position);
    assert!(top.position.y.abs() > 1.0, "top at {}", top.position);
    assert!(top.q.dc > 0.0);
    // Two cones side by side hold less than two whole ones.
    let one = std::f64::consts::PI * R * R * H / 3.0;
    assert!(
        r.pile_volume > one && r.pile_volume < 2.0 * one,
        "{}",
        r.pile_volume
    );
}

#[test]
fn a_cone_on_ground_tilted_by_four_degrees() {
    let tilt = DQuat::from_rotation_y(4f64.to_radians());
    let pts = cloud(|x, y| cone(x, y, 0.0, 0.0), 12.0, tilt);
    let r = score(&pts);
    let g = r.ground.expect("a ground plane").plane;
    let up = tilt * DVec3::Z;
    assert!(
        g.normal.angle_between(up).to_degrees() < 0.3,
        "{:?} against {up}",
        g.normal
    );
    // Tilted about y: the normal leans to +x (a sign error shows as −x).
    assert!(g.normal.x > 0.06, "{:?}", g.normal);
    let truth = std::f64::consts::PI * R * R * H / 3.0;
    assert!(
        (r.pile_volume - truth).abs() < 0.02 * truth,
        "{}",
        r.pile_volume
    );
    // Positions come back in the cloud's frame, on the tilted ground.
    for c in &r.candidates {
        let height = c.position.dot(up);
        assert!(height.abs() < 0.4, "{} above the ground", height);
        assert!(c.position_ground.z.abs() < 0.4);
    }
}

#[test]
fn given_poses_come_back_in_their_order_and_facing_away_gets_nothing() {
    let pts = cloud(|x, y| cone(x, y, 0.0, 0.0), 12.0, DQuat::IDENTITY);
    let into = (DVec2::new(-R, 0.0), 0.0);
    let away = (DVec2::new(-R, 0.0), std::f64::consts::PI);
    let beside = (DVec2::new(0.0, -R), std::f64::consts::FRAC_PI_2);
    let r = score_poses(
        &pts,
        LocalFrame::default(),
        &Params::default(),
        &[away, into, beside],
    );
    assert_eq!(r.candidates.len(), 3);
    let (a, i, b) = (&r.candidates[0], &r.candidates[1], &r.candidates[2]);
    // Headings as given (±π is the same heading).
    assert!((a.heading.cos() + 1.0).abs() < 1e-9, "{}", a.heading);
    assert!(i.heading.abs() < 1e-6);
    assert!((b.heading - std::f64::consts::FRAC_PI_2).abs() < 1e-6);
    assert!((a.position.x + R).abs() < 1e-6 && a.position.z.abs() < 0.05);
    assert!(
        i.q.volume > 5.0 * a.q.volume.max(1e-3),
        "{} vs {}",
        i.q.volume,
        a.q.volume
    );
    // Into the flank from two sides of a cone: the same shape, the same numbers.
    assert!(
        (i.q.dc - b.q.dc).abs() < 0.2 * i.q.dc.abs(),
        "{} vs {}",
        i.q.dc,
        b.q.dc
    );
    assert!((i.q.volume - b.q.volume).abs() < 0.1 * i.q.volume);
    let order = ranking(&r.candidates);
    assert_eq!(order.last(), Some(&0), "facing away ranks last: {order:?}");
}

#[test]
fn two_piles_apart_are_two_and_a_speck_is_a_fragment() {
    // Cones at x = ±8 (7 m of ground between their feet) and a 0.5 m hump far from both.
    let hump = |x: f64, y: f64| {
        (0.4 * (1.0 - ((x - 0.0).powi(2) + (y - 9.0).powi(2)).sqrt() / 0.5)).max(0.0)
    };
    let scene = |x: f64, y: f64| {
        cone(x, y, -8.0, 0.0)
            .max(cone(x, y, 8.0, 0.0))
            .max(hump(x, y))
    };
    let pts = cloud(scene, 15.0, DQuat::IDENTITY);
    let r = score(&pts);
    assert_eq!(r.piles, 2);
    // Every pile point is in one of the two clusters, by side; ground is in none.
    for (i, p) in pts.iter().enumerate() {
        match r.classes[i] {
            Class::Pile => {
                let want = if p.position.x < 0.0 { 0 } else { 1 };
                assert_eq!(r.clusters[i], Some(want), "at {}", p.position);
            }
            _ => assert_eq!(r.clusters[i], None, "at {}", p.position),
        }
    }
    // The hump's planar points are too few for a pile: fragments, and no candidate faces it.
    let near_hump = |p: DVec3| (p.truncate() - DVec2::new(0.0, 9.0)).length() < 0.6;
    assert!(
        pts.iter()
            .zip(&r.classes)
            .all(|(p, c)| !near_hump(p.position) || *c != Class::Pile)
    );
    assert!(count(&r, Class::Fragment) > 0);
    assert!(r.candidates.iter().all(|c| !near_hump(c.position)));
}

#[test]
fn the_surfaces_reach_as_far_as_a_bucket_can_and_no_further() {
    let pts = cloud(|x, y| cone(x, y, 0.0, 0.0), 12.0, DQuat::IDENTITY);
    let params = Params::default();
    let r = score(&pts);
    let b = &params.bucket;
    // The pile's extent along −x, and the reach of a bucket at a foot: a foot is up to
    // MAX_SLIDE_M out from its pile point, and a bucket region reaches length + width/2 + a
    // column from it.
    let west = pts
        .iter()
        .zip(&r.classes)
        .filter(|(_, c)| **c == Class::Pile)
        .map(|(p, _)| p.position.x)
        .fold(f64::INFINITY, f64::min);
    let reach = scorer::pipeline::MAX_SLIDE_M + b.length_m + b.width_m / 2.0 + b.column_m;
    let cols = r.surfaces.columns();
    // Surfaces are in the ground frame: (x, 0.1) of the cloud's, there.
    let ground = |x: f64| r.frame.to_ground(DVec3::new(x, 0.1, 0.0)).truncate();
    let column = |x: f64| {
        let g = ground(x);
        cols.height(
            ((g.x - b.column_origin_m[0]) / b.column_m).floor() as i64,
            ((g.y - b.column_origin_m[1]) / b.column_m).floor() as i64,
        )
    };
    assert!(
        column(0.1).is_some_and(|h| h > 2.0),
        "the apex column: {:?}",
        column(0.1)
    );
    let inside = west - reach + 0.3;
    assert!(column(inside).is_some_and(|h| h.abs() < 0.05), "{inside}");
    assert!(column(west - reach - 0.8).is_none(), "beyond the reach");
    // The TIN covers the ground within the reach too (tin-ground), at height 0…
    let tin = r.surfaces.tin();
    let ground_h = tin.height_at(ground(inside));
    assert!(ground_h.is_some_and(|h| h.abs() < 0.05), "{ground_h:?}");
    // Half-way up the flank, half the height; at the apex (whose PCA normal is level: classed
    // ground, yet enclosed by the pile) the full height, less the voxels' rounding.
    let flank = tin.height_at(ground(-3.0)).unwrap();
    let apex = tin.height_at(ground(0.0)).unwrap();
    assert!((apex - H).abs() < 0.15, "apex {apex}");
    // It spans the disc of the pile's extent grown by the reach (a distance, whatever the axes).
    let disc = std::f64::consts::PI * (-west + reach).powi(2);
    assert!(
        tin.area() > 0.95 * disc && tin.area() < 1.01 * disc,
        "{} m² against {disc} m²",
        tin.area()
    );
    assert!((flank - H / 2.0).abs() < 0.1, "{flank}");
    // …and only the pile's own points the paper's way.
    let mut paper = Params::default();
    paper.bucket.tin_ground = false;
    let rp = score_cloud(&pts, LocalFrame::default(), &paper, None, Detail::All);
    assert!(
        rp.surfaces
            .tin()
            .height_at(DVec2::new(inside, 0.1))
            .is_none()
    );
    assert!(rp.surfaces.tin().len() < tin.len());
}

#[test]
fn feet_lie_on_the_circle_facing_in_and_their_cap_spreads_them() {
    let pts = cloud(|x, y| cone(x, y, 0.0, 0.0), 12.0, DQuat::IDENTITY);
    let mut params = Params::default();
    let prep = prepare(
        &pts,
        LocalFrame::default(),
        &params,
        &mut StageTimes::default(),
    );
    let all = feet(&prep, &pts, &params);
    // One per 0.25 m cell the circle crosses: at least its length over the spacing.
    let perimeter = std::f64::consts::TAU * R;
    assert!(all.len() as f64 > perimeter / 0.25, "{} feet", all.len());
    let mut radial = 0.0;
    for f in &all {
        let r = f.at.length();
        assert!((r - R).abs() < 0.35, "a foot at {} m", r);
        radial += r - R;
        let inward = (-f.at).to_angle();
        let off = ((f.heading - inward + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU)
            - std::f64::consts::PI)
            .abs();
        assert!(
            off.to_degrees() < 8.0,
            "heading off by {}°",
            off.to_degrees()
        );
    }
    // Sliding down the flank from up to 0.5 m puts the feet where the cone meets the ground.
    let mean = radial / all.len() as f64;
    assert!(mean.abs() < 0.08, "feet {mean} m off the circle on average");
    // Capped at 12: twelve, spread round the whole circle (each 30° sector holds one or two).
    params.candidates.max_foot_points = 12;
    let few = feet(&prep, &pts, &params);
    assert_eq!(few.len(), 12);
    let mut sectors = [0; 12];
    for f in &few {
        let a = f.at.y.atan2(f.at.x).rem_euclid(std::f64::consts::TAU);
        sectors[((a / std::f64::consts::TAU * 12.0) as usize).min(11)] += 1;
    }
    assert!(
        sectors.iter().filter(|&&n| n > 0).count() >= 10,
        "{sectors:?}"
    );
}

#[test]
fn a_given_pose_on_tilted_ground_stays_where_it_was_given() {
    let tilt = DQuat::from_rotation_y(4f64.to_radians());
    let pts = cloud(|x, y| cone(x, y, 0.0, 0.0), 12.0, tilt);
    let at = DVec2::new(-6.5, 0.5);
    let r = score_poses(
        &pts,
        LocalFrame::default(),
        &Params::default(),
        &[(at, 0.0)],
    );
    let c = &r.candidates[0];
    assert!(
        (c.position.truncate() - at).length() < 1e-6,
        "{}",
        c.position
    );
    // On the ground plane below it: x = −6.5 on a plane tilted 4° about y lies 6.5·tan 4° up.
    let plane = r.ground.unwrap().plane;
    assert!(plane.distance(c.position).abs() < 1e-6);
    assert!(
        (c.position.z - 6.5 * 4f64.to_radians().tan()).abs() < 0.03,
        "{}",
        c.position.z
    );
}

#[test]
fn ranking_detail_measures_what_the_weights_need_and_complete_fills_the_rest() {
    let pts = cloud(|x, y| cone(x, y, 0.0, 0.0), 12.0, DQuat::IDENTITY);
    let params = Params::default(); // D alone is weighted
    let all = score_cloud(&pts, LocalFrame::default(), &params, None, Detail::All);
    let fast = score_cloud(&pts, LocalFrame::default(), &params, None, Detail::Ranking);
    assert_eq!(fast.candidates.len(), all.candidates.len());
    let (mut c, full) = (fast.candidates[0], &all.candidates[0]);
    assert_eq!(
        (c.position, c.heading, c.score),
        (full.position, full.heading, full.score)
    );
    // B and C weigh nothing: not measured (0) until `complete` fills them in.
    assert!(!c.complete && full.complete);
    assert_eq!((c.q.bc, c.q.cc), (0.0, 0.0));
    assert!(full.q.bc != 0.0 && full.q.cc != 0.0, "{:?}", full.q);
    scorer::pipeline::complete(&fast.surfaces, &mut c, &params);
    assert!(c.complete);
    assert_eq!(c.q, full.q);
}

#[test]
fn a_concave_weight_has_the_quadric_fitted_for_a_ranking_that_does_not_weigh_d() {
    let pts = cloud(|x, y| cone(x, y, 0.0, 0.0), 12.0, DQuat::IDENTITY);
    let mut params = Params::default();
    params.ranking.weights = scorer::params::MethodWeights {
        d: 0.0,
        f: 1.0,
        ..Default::default()
    };
    let by_fill = score_cloud(&pts, LocalFrame::default(), &params, None, Detail::Ranking);
    assert!(by_fill.candidates.iter().all(|c| c.q.d_points == 0));
    params.ranking.concave_weight = 4.0;
    let r = score_cloud(&pts, LocalFrame::default(), &params, None, Detail::Ranking);
    assert!(r.candidates.iter().all(|c| c.q.d_points > 0));
    // A cone's flank is convex everywhere: the penalty takes nothing off.
    for (a, b) in r.candidates.iter().zip(&by_fill.candidates) {
        assert!(a.q.dc > 0.0, "{}", a.q.dc);
        assert_eq!(a.score, b.score);
    }
}

#[test]
fn a_flat_topped_pile_holds_its_frustums_volume() {
    // The cone cut level at 2 m and at 1.5 m: the flat top is level, so none of it is classed pile,
    // yet it is pile material (enclosed by the flanks). V = π/3 (R²H − r²h) with the cut-off cone
    // of height h = H − top and radius r = R·h/H.
    for top in [2.0, 1.5] {
        let pts = cloud(|x, y| cone(x, y, 0.0, 0.0).min(top), 12.0, DQuat::IDENTITY);
        let r = score(&pts);
        let h = H - top;
        let truth = std::f64::consts::PI / 3.0 * (R * R * H - (R * h / H).powi(2) * h);
        assert!(
            (r.pile_volume - truth).abs() < 0.03 * truth,
            "top {top}: {} against {truth}",
            r.pile_volume
        );
        assert_eq!(r.piles, 1);
    }
}

/// A cone seen from its front only, as a scanner below its apex sees it: nothing behind the apex
/// within the shadow (x > 0.3, |y| < 6.5), the ground beside the shadow seen all the way back.
fn front_half_of_a_cone() -> Vec<CloudPoint> {
    cloud(|x, y| cone(x, y, 0.0, 0.0), 12.0, DQuat::IDENTITY)
        .into_iter()
        .filter(|p| p.position.x <= 0.3 || p.position.y.abs() >= 6.5)
        .collect()
}

fn volume_with(points: &[CloudPoint], edit: impl Fn(&mut Params)) -> f64 {
    let mut p = Params::default();
    edit(&mut p);
    score_cloud(points, LocalFrame::default(), &p, None, Detail::All).pile_volume
}

#[test]
fn a_hidden_back_at_repose_holds_the_whole_cone_whatever_the_crop() {
    let pts = front_half_of_a_cone();
    let truth = std::f64::consts::PI * R * R * H / 3.0;
    // A longer bucket reaches further, so the surface is cropped 2 m further out.
    let short = volume_with(&pts, |_| {});
    let long = volume_with(&pts, |p| p.bucket.length_m = 3.0);
    for v in [short, long] {
        assert!((v - truth).abs() < 0.03 * truth, "{v} against {truth}");
    }
    // (The envelope replaces the bridge cell by cell, on 0.6 m cells, where a triangle longer
    // than 2.5 cells spans an empty one; which triangles those are near the crop's edge moves a
    // little with it: 113.78 against 114.12 m³ when this was written.)
    assert!(
        (short - long).abs() < 0.005 * truth,
        "{short} against {long}"
    );
    // Bridged by the TIN alone, the hidden back is whatever the crop leaves: it loses material
    // and moves with the crop.
    let bridged = volume_with(&pts, |p| p.bucket.unseen_at_repose = false);
    let bridged_long = volume_with(&pts, |p| {
        p.bucket.unseen_at_repose = false;
        p.bucket.length_m = 3.0;
    });
    println!(
        "repose {short:.2} / {long:.2}, bridged {bridged:.2} / {bridged_long:.2}, truth {truth:.2}"
    );
    assert!((bridged - bridged_long).abs() > 0.02 * truth);
}

#[test]
fn the_envelope_leaves_a_cone_seen_all_round_alone() {
    let pts = cloud(|x, y| cone(x, y, 0.0, 0.0), 12.0, DQuat::IDENTITY);
    let on = volume_with(&pts, |_| {});
    let off = volume_with(&pts, |p| p.bucket.unseen_at_repose = false);
    assert!((on - off).abs() < 1e-9 * off, "{on} against {off}");
}
