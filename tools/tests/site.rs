//! The scorer on a real site, each sweep through sick-sim's telegrams, the driver, the assembly and
//! the live scorer (`experiments::chain`): drivable ramps steeper than `ground-max-deg` beside the
//! pile and running onto its foot are no pile, carry no candidate and add no volume.

use glam::{DVec2, DVec3};
use pilepose_tools::experiments::chain::{Setup, sweep};
use pilepose_tools::sim::scene::{Ramp, Scene};
use scorer::features::Class;
use scorer::incremental::SweepOutput;
use scorer::params::Params;

fn scan(scene: &Scene) -> SweepOutput {
    let setup = Setup::default();
    let shot = setup.shot(scene, scene.scanner.clone().unwrap_or_default(), 1);
    sweep(&shot, &Params::default()).unwrap()
}

/// (u along the ramp's rise, v across it) of a point, from the ramp's foot.
fn ramp_uv(r: &Ramp, xy: DVec2) -> DVec2 {
    let dir = DVec2::from_angle(r.yaw_deg.to_radians());
    let d = xy - DVec2::from(r.foot);
    DVec2::new(d.dot(dir), d.perp_dot(dir).abs())
}

/// On the ramp's sloped top, away from its edges by `inset`.
fn on_ramp_top(r: &Ramp, p: DVec3, inset: f64) -> bool {
    let uv = ramp_uv(r, p.truncate());
    uv.x > inset
        && uv.x < r.length - inset
        && uv.y < r.width / 2.0 - inset
        && (p.z - r.height * uv.x / r.length).abs() < 0.1
}

/// Within `margin` of the ramp's footprint.
fn near_ramp(r: &Ramp, xy: DVec2, margin: f64) -> bool {
    let uv = ramp_uv(r, xy);
    uv.x > -margin && uv.x < r.length + margin && uv.y < r.width / 2.0 + margin
}

/// The sweep's candidates (position, heading) best first.
fn poses(o: &SweepOutput) -> Vec<(DVec2, f64)> {
    o.result
        .candidates
        .iter()
        .map(|c| (c.position.truncate(), c.heading))
        .collect()
}

fn heading_diff(a: f64, b: f64) -> f64 {
    ((a - b + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI).abs()
}

/// Whether a ramp stands between the scanner at `from` and `p` (the sightline crosses its
/// footprint grown by half a metre): what it hides was never the scorer's to keep.
fn hidden(ramps: &[Ramp], from: DVec2, p: DVec2) -> bool {
    (1..100).any(|k| {
        let q = from + (p - from) * (f64::from(k) / 100.0);
        ramps.iter().any(|r| near_ramp(r, q, 0.5))
    })
}

/// Every pose of `a` away from the ramps and in sight past them has one in `b` within 0.1 m and
/// 5° (a foot's heading comes from the normals of its cell and the eight around it).
fn matched(
    a: &[(DVec2, f64)],
    b: &[(DVec2, f64)],
    ramps: &[Ramp],
    margin: f64,
    scanner: DVec2,
) -> (usize, usize, f64) {
    let away: Vec<&(DVec2, f64)> = a
        .iter()
        .filter(|(p, _)| {
            ramps.iter().all(|r| !near_ramp(r, *p, margin)) && !hidden(ramps, scanner, *p)
        })
        .collect();
    let mut worst = 0.0f64;
    let found = away
        .iter()
        .filter(|(p, h)| {
            let near = b
                .iter()
                .filter(|(_, k)| heading_diff(*h, *k) <= 5f64.to_radians())
                .map(|(q, _)| (*p - *q).length())
                .fold(f64::INFINITY, f64::min);
            worst = worst.max(near);
            near <= 0.1
        })
        .count();
    (found, away.len(), worst)
}

/// `share` of the candidates away from the ramps within 0.1 m of where they were without them, and
/// none farther than 0.25 m.
fn check_ramps_are_not_piles(name: &str, margin: f64, share: f64, touching: bool) {
    let scene = Scene::builtin(name).unwrap();
    let bare = Scene {
        ramps: Vec::new(),
        ..scene.clone()
    };
    let with = scan(&scene);
    let without = scan(&bare);
    let r = &with.result;
    assert_eq!(r.piles, 1, "{name}: one pile, not {}", r.piles);
    // Every point on a ramp's top is ground or ramp, none in a pile cluster.
    for ramp in &scene.ramps {
        let top: Vec<usize> = (0..with.points.len())
            .filter(|&i| on_ramp_top(ramp, with.points[i].position, 0.4))
            .collect();
        assert!(top.len() > 100, "{name}: {} points on {ramp:?}", top.len());
        let in_pile = top.iter().filter(|&&i| r.clusters[i].is_some()).count();
        assert_eq!(in_pile, 0, "{name}: {ramp:?} points in a pile cluster");
        let ramp_or_ground = top
            .iter()
            .filter(|&&i| matches!(r.classes[i], Class::Ramp | Class::Ground))
            .count();
        assert!(
            ramp_or_ground as f64 > 0.9 * top.len() as f64,
            "{name}: {ramp_or_ground} of {} top points are ramp or ground",
            top.len()
        );
    }
    // No candidate on or at a ramp; the pile's own ones where they were without the ramps.
    let (pw, po) = (poses(&with), poses(&without));
    assert!(
        po.len() > 20,
        "{name}: {} candidates without the ramps",
        po.len()
    );
    for (p, _) in &pw {
        for ramp in &scene.ramps {
            assert!(
                !near_ramp(ramp, *p, 0.25) || ramps_share_foot(ramp, &scene, *p),
                "{name}: a candidate at {p} on {ramp:?}"
            );
        }
    }
    let scanner = DVec2::from([
        scene.scanner.clone().unwrap_or_default().position[0],
        scene.scanner.clone().unwrap_or_default().position[1],
    ]);
    let (found, of, worst) = matched(&po, &pw, &scene.ramps, margin, scanner);
    assert!(
        found as f64 >= share * of as f64 && of > 10 && worst <= 0.25,
        "{name}: {found} of {of} candidates away from the ramps kept within 0.1 m, worst {worst:.3} m"
    );
    let (found, of, worst) = matched(&pw, &po, &scene.ramps, margin, scanner);
    assert!(
        found as f64 >= share * of as f64 && worst <= 0.25,
        "{name}: {found} of {of} candidates with the ramps were there without them, worst {worst:.3} m"
    );
    // No ramp adds volume; beside the pile, the volume is as without them. (A ramp that runs
    // onto the pile buries and hides its front: less of it is seen.)
    let v = (r.pile_volume, without.result.pile_volume);
    assert!(v.0 < 1.02 * v.1, "{name}: volume {v:?}");
    if !touching {
        assert!((v.0 - v.1).abs() < 0.02 * v.1, "{name}: volume {v:?}");
    }
}

/// A candidate within the footprint of a ramp that runs onto the pile may stand on the pile's own
/// foot where the two meet (the pile's surface continues under the ramp's end).
fn ramps_share_foot(ramp: &Ramp, scene: &Scene, p: DVec2) -> bool {
    scene.pile_height_at(p) > 0.0 && ramp_uv(ramp, p).x > ramp.length - 1.0
}

#[test]
fn ramps_of_10_15_and_20_degrees_beside_a_pile_are_not_piles() {
    check_ramps_are_not_piles("ramps", 1.0, 0.95, false);
}

#[test]
fn a_ramp_running_onto_the_piles_foot_is_not_pile() {
    // Two feet beside the ramp's side wall move by up to 0.16 m (the wall hides some of the
    // pile's points next to it): 69 of 75 candidates stay within 0.1 m.
    check_ramps_are_not_piles("ramp-touching", 2.0, 0.9, true);
}

#[test]
fn without_the_ramp_rule_the_ramps_become_piles() {
    // The rule is what does it: ramp-max-deg below ground-max-deg turns it off.
    let scene = Scene::builtin("ramps").unwrap();
    let setup = Setup::default();
    let shot = setup.shot(&scene, scene.scanner.clone().unwrap_or_default(), 1);
    let mut p = Params::default();
    p.detect.ramp_max_deg = 0.0;
    let off = sweep(&shot, &p).unwrap();
    assert!(off.result.piles > 1, "{} piles", off.result.piles);
}

/// The scene's pile volume (its heights integrated on a 5 cm grid), m³.
fn true_volume(scene: &Scene) -> f64 {
    let step = 0.05;
    let mut v = 0.0;
    for i in 0..800 {
        for j in 0..800 {
            let xy = DVec2::new(-8.0 + f64::from(i) * step, -20.0 + f64::from(j) * step)
                + DVec2::splat(step / 2.0);
            v += scene.pile_height_at_time(xy, 1e9) * step * step;
        }
    }
    v
}

/// One sweep from each of four scanners round the pile at (12, 0), 12 m out, merged: the pile
/// seen all round, scored by pile-eval's engine.
fn all_round(scene: &Scene) -> pilepose_tools::eval::Scored {
    let setup = Setup::default();
    let mut raw = Vec::new();
    for (x, y, yaw) in [
        (0.0, 0.0, 0.0),
        (24.0, 0.0, 180.0),
        (12.0, 12.0, -90.0),
        (12.0, -12.0, 90.0),
    ] {
        let scanner = pilepose_tools::sim::scanner::ScannerConfig {
            position: [x, y, 3.0],
            yaw_deg: yaw,
            ..Default::default()
        };
        let shot = setup.shot(scene, scanner, 1);
        let out = sweep(&shot, &Params::default()).unwrap();
        raw.extend(out.points.iter().map(|p| p.position));
    }
    pilepose_tools::eval::score(
        &raw,
        &Params::default(),
        None,
        None,
        scorer::pipeline::Detail::All,
    )
    .unwrap()
}

#[test]
fn scooped_faces_count_in_the_volume_the_surface_ds_patch_and_the_next_choice() {
    use pilepose_tools::sim::scene::Scoop;
    use scorer::surface::AttackFrame;
    let cone = Scene::builtin("cone").unwrap();
    let whole = all_round(&cone);
    let truth = true_volume(&cone);
    let v = whole.result.pile_volume;
    assert!(
        (v - truth).abs() < 0.03 * truth,
        "unscooped: {v} m³ of {truth}"
    );
    // Bites into the near flank (the foot at x = 7) 1.5, 2.5 and 3.5 m deep: back faces 1.2, 1.5
    // and 1.8 m high, vertical, as a bucket leaves them.
    for depth in [1.5, 2.5, 3.5] {
        let mut scene = cone.clone();
        scene.scoops.push(Scoop {
            at_s: 0.0,
            center: [7.0, 0.0],
            heading_deg: 0.0,
            width: 2.5,
            depth,
            behind: 1.0,
        });
        let s = all_round(&scene);
        let r = &s.result;
        let truth = true_volume(&scene);
        let v = r.pile_volume;
        assert!(
            (v - truth).abs() < 0.03 * truth,
            "{depth} m deep: {v:.2} m³ of {truth:.2}"
        );
        // The face is in the TIN: just behind it the pile's height, just in front of it the floor.
        let face_x = 7.0 + depth;
        let face_h = cone.pile_height_at(DVec2::new(face_x, 0.0));
        let at = |x: f64| r.frame.to_ground(DVec3::new(x, 0.0, 0.0)).truncate();
        // (The TIN's vertices are 0.15 m cells' means, the cells turned with the cloud's frame,
        // not with the face: a cell across the face reaches 0.21 m (its diagonal) out of it, and a
        // triangle from such a vertex one cell further. So the face is an edge at most ~0.35 m
        // wide.)
        let behind = r.surfaces.tin().height_at(at(face_x + 0.2)).unwrap();
        let want = scene.pile_height_at_time(DVec2::new(face_x + 0.2, 0.0), 1e9);
        let floor = r.surfaces.tin().height_at(at(face_x - 0.35)).unwrap();
        assert!(
            (behind - want).abs() < 0.1,
            "{depth}: {behind} behind the face, want {want}"
        );
        // (Deeper bites' faces are taller: the cell at the face's foot holds more of it.)
        assert!(
            floor.abs() < 0.2 * face_h,
            "{depth}: the bite's floor at {floor}"
        );
        // …and in D's patch from the bite's mouth: points on the face itself.
        let f = AttackFrame::new(
            at(7.0),
            r.frame.dir_to_ground(DVec3::X).truncate().to_angle(),
        );
        let mut patch = Vec::new();
        r.surfaces.patch(&f, &Params::default().bucket, &mut patch);
        let on_face = patch
            .iter()
            .filter(|p| {
                let w = r.frame.to_world(**p);
                (w.x - face_x).abs() < 0.15 && p.z > 0.3 && p.z < face_h - 0.2
            })
            .count();
        if depth <= Params::default().bucket.depth_m + 0.5 {
            assert!(on_face > 10, "{depth}: {on_face} face points in D's patch");
        }
        // The face can be attacked: candidates at its base, heading into it.
        let at_face = r
            .candidates
            .iter()
            .filter(|c| {
                (c.position.x - face_x).abs() < 0.6
                    && c.position.y.abs() < 1.0
                    && heading_diff(c.heading, 0.0) < 30f64.to_radians()
            })
            .count();
        assert!(at_face > 0, "{depth}: no candidate at the face");
        // The next choice is at the bite, as the ranking says (the cone, seen all round, is
        // otherwise alike on every side). D, the default, takes the mouth's corners, convex
        // edges a bucket can cut: beside the bite, within 1.5 m of its sides. F, by fill, takes
        // the face itself (its fill is the bite's depth of material: 4.4–8.6 m³ against the
        // flanks' 1.5).
        let (d_best, mouth) = (&r.candidates[0], DVec2::new(7.0, 0.0));
        let d_at = d_best.position.truncate();
        assert!(
            (6.5..face_x + 0.6).contains(&d_at.x) && d_at.y.abs() < 1.25 + 1.5,
            "{depth}: D's choice at {d_at}, the bite's mouth at {mouth}"
        );
        let by_fill = scorer::params::RankingParams {
            weights: scorer::params::MethodWeights {
                d: 0.0,
                f: 1.0,
                ..Default::default()
            },
            ..Default::default()
        };
        let fill_score = |c: &&scorer::pipeline::Candidate| {
            scorer::ranking::score(&c.q, &Params::default().bucket, &by_fill, None).unwrap_or(0.0)
        };
        let f_best = r
            .candidates
            .iter()
            .max_by(|a, b| fill_score(a).total_cmp(&fill_score(b)))
            .unwrap();
        let f_at = f_best.position.truncate();
        assert!(
            (f_at.x - face_x).abs() < 0.3
                && f_at.y.abs() < 1.25
                && heading_diff(f_best.heading, 0.0) < 15f64.to_radians(),
            "{depth}: F's choice at {f_at}, heading {:.0}°; the face at x = {face_x}",
            f_best.heading.to_degrees()
        );
    }
}

/// The true foot of a scene's piles: 5 cm cells standing more than 1 cm above the ground with a
/// neighbour that does not, over the box `all_round` scans.
fn true_foot(scene: &Scene) -> Vec<DVec2> {
    let step = 0.05;
    let (x0, y0, n) = (2.0, -10.0, 440);
    let above = |i: i32, j: i32| {
        let xy = DVec2::new(x0 + f64::from(i) * step, y0 + f64::from(j) * step);
        scene.pile_height_at_time(xy, 1e9) - scene.ground.height_at(xy) > 0.01
    };
    let mut out = Vec::new();
    for i in 0..n {
        for j in 0..n {
            if above(i, j)
                && [(1, 0), (-1, 0), (0, 1), (0, -1)]
                    .iter()
                    .any(|(di, dj)| !above(i + di, j + dj))
            {
                out.push(DVec2::new(
                    x0 + f64::from(i) * step,
                    y0 + f64::from(j) * step,
                ));
            }
        }
    }
    out
}

#[test]
fn irregular_heaps_seen_all_round_keep_their_volume_and_their_candidates_on_the_foot() {
    for name in pilepose_tools::sim::scene::HEAP_BUILTINS {
        let scene = Scene::builtin(name).unwrap();
        let truth = true_volume(&scene);
        let heaps: f64 = scene.heaps.iter().map(|h| h.volume(0.02)).sum();
        assert!(
            (truth - heaps).abs() < 0.01 * heaps,
            "{name}: the grid's {truth} against the heaps' own {heaps}"
        );
        let s = all_round(&scene);
        let r = &s.result;
        let v = r.pile_volume;
        let foot = true_foot(&scene);
        let worst = r
            .candidates
            .iter()
            .map(|c| {
                foot.iter()
                    .map(|f| (*f - c.position.truncate()).length())
                    .fold(f64::INFINITY, f64::min)
            })
            .fold(0.0, f64::max);
        eprintln!(
            "{name}: volume {v:.2} m³ of {truth:.2} ({:+.1} %), {} candidates, the farthest {worst:.2} m from the foot",
            100.0 * (v - truth) / truth,
            r.candidates.len()
        );
        assert!(!r.candidates.is_empty(), "{name}: no candidates");
        assert!(
            (v - truth).abs() < 0.03 * truth,
            "{name}: {v:.2} m³ of {truth:.2}"
        );
        assert!(
            worst < 0.5,
            "{name}: a candidate {worst:.2} m from the foot"
        );
    }
}

/// One sweep from a scanner 12 m in front of the pile: its back is never seen, and is filled at
/// the seen faces' angle of repose (`scorer::repose`). Measured when this was written: cone
/// −1.0 %, twin cones −2.3 %, the heaps −8.5 to +4.6 % (what the back hides, boulders and a toe,
/// is not there to be seen); bridged by the TIN alone, −29.6 to +13.5 %, and moving with the
/// surface's crop.
#[test]
fn a_pile_seen_from_one_side_keeps_its_volume() {
    let bridged = Params {
        bucket: scorer::params::BucketParams {
            unseen_at_repose: false,
            ..Default::default()
        },
        ..Params::default()
    };
    let (mut sum, mut sum_bridged, mut n) = (0.0, 0.0, 0.0);
    for name in ["cone", "twin-cones"]
        .into_iter()
        .chain(pilepose_tools::sim::scene::HEAP_BUILTINS)
    {
        let scene = Scene::builtin(name).unwrap();
        let truth = true_volume(&scene);
        let scanner = pilepose_tools::sim::scanner::ScannerConfig {
            position: [0.0, 0.0, 3.0],
            ..Default::default()
        };
        let shot = Setup::default().shot(&scene, scanner, 1);
        let out = sweep(&shot, &Params::default()).unwrap();
        // The same points, their back bridged instead.
        let b = scorer::pipeline::score_cloud(
            &out.points,
            out.local,
            &bridged,
            None,
            scorer::pipeline::Detail::All,
        );
        let (v, vb) = (out.result.pile_volume, b.pile_volume);
        let (err, err_b) = ((v - truth) / truth, (vb - truth) / truth);
        eprintln!(
            "{name}: one view holds {v:.2} m³ of {truth:.2} ({:+.1} %), bridged {vb:.2} ({:+.1} %)",
            100.0 * err,
            100.0 * err_b
        );
        let tolerance = if name.starts_with("heap") { 0.10 } else { 0.03 };
        assert!(err.abs() < tolerance, "{name}: {v:.2} m³ of {truth:.2}");
        sum += err.abs();
        sum_bridged += err_b.abs();
        n += 1.0;
    }
    eprintln!(
        "mean error {:.1} %, bridged {:.1} %",
        100.0 * sum / n,
        100.0 * sum_bridged / n
    );
    assert!(sum < 0.6 * sum_bridged, "{sum} against {sum_bridged}");
}
