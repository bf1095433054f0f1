//! The scorer through the whole chain: sick-sim on 127.0.0.1 → TCP → the driver → iceoryx2 scan
//! lines → the scorer thread of a pileposed process → iceoryx2 candidates, read here and held
//! against the simulator's truth; SIGUSR1 snapshots held against `pile-eval`'s engine on the same
//! points.

mod common;

use common::*;
use glam::{DVec2, DVec3};
use iceoryx2::prelude::*;
use pilepose_sim::device::DeviceModel;
use pilepose_sim::scanner::{ScannerConfig, SiteFrame, VehiclePath};
use pilepose_sim::scene::{Scene, Scoop};
use pilepose_sim::server::{self, SimConfig, SimHandle};
use shm_types::{AttackCandidates, candidate_flags, quantity};
use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

/// sick-sim's default scanner (20°/s nodding: a sweep every 2 s) on `scene`, optionally driving.
fn scene_sim(
    scene: &str,
    approach: Option<(f64, f64, f64)>,
    pose_prefix: Option<&str>,
) -> (SimHandle, Scene, ScannerConfig) {
    let scene = Scene::builtin(scene).unwrap();
    let mut cfg = SimConfig::new(DeviceModel::parse("lms111").unwrap(), scene.clone());
    cfg.listen = SocketAddr::from(([127, 0, 0, 1], 0));
    if let Some((from, to, speed)) = approach {
        cfg.path = Some(VehiclePath::approach(&scene, &cfg.scanner, from, to, speed).unwrap());
    }
    cfg.pose_prefix = pose_prefix.map(str::to_owned);
    let scanner = cfg.scanner.clone();
    (server::start(cfg).unwrap(), scene, scanner)
}

/// A daemon configured for the simulator's scanner, with snapshots into its own folder.
fn scoring_daemon(name: &str, sim: &SimHandle, s: &ScannerConfig, extra: &str) -> Daemon {
    let prefix = format!("ppt{}{name}_", std::process::id());
    let text = scoring_config(sim.addr, &prefix, s, "") + extra;
    start_daemon_text(name, &prefix, &text)
}

fn scoring_config(addr: SocketAddr, prefix: &str, s: &ScannerConfig, scorer: &str) -> String {
    format!(
        "[lidar]\naddress = \"{addr}\"\nbackoff-initial-s = 0.05\nbackoff-max-s = 0.3\n\
         [tilt]\nsource = \"sick-encoder\"\nticks-per-rad = {}\noffset-ticks = {}\n\
         [mount]\ntilt-axis-position = [{}, {}, {}]\ntilt-axis-rpy-deg = [0.0, 0.0, {}]\nlidar-position = [{}, {}, {}]\n\
         [ipc]\nprefix = \"{prefix}\"\n[log]\nlevel = \"info\"\n{scorer}",
        s.ticks_per_rad,
        s.encoder_offset_ticks,
        s.position[0],
        s.position[1],
        s.position[2],
        s.yaw_deg,
        s.mount_offset[0],
        s.mount_offset[1],
        s.mount_offset[2],
    )
}

/// Starts pileposed on a config text; snapshots go to `DIR/snapshots`.
fn start_daemon_text(name: &str, prefix: &str, text: &str) -> Daemon {
    let dir = std::env::temp_dir().join(format!("pileposed-scoring-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let snaps = dir.join("snapshots");
    let cfg = dir.join("pileposed.toml");
    std::fs::write(
        &cfg,
        format!("{text}\n[debug]\nsnapshot-dir = \"{}\"\n", snaps.display()),
    )
    .unwrap();
    spawn_daemon(dir, cfg, prefix)
}

/// The daemon's candidate sets, and the event it notifies after each.
struct CandidateSub {
    sets: iceoryx2::port::subscriber::Subscriber<ipc::Service, AttackCandidates, ()>,
    wake: iceoryx2::port::listener::Listener<ipc::Service>,
}

fn candidate_sub(prefix: &str) -> (Node<ipc::Service>, CandidateSub) {
    let node = NodeBuilder::new()
        .config(&ipc_config(prefix))
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<ipc::Service>()
        .unwrap();
    let svc = shm_types::open::candidates(&node, Default::default()).unwrap();
    let sets = svc.subscriber_builder().buffer_size(8).create().unwrap();
    let wake = shm_types::open::candidates_event(&node)
        .unwrap()
        .listener_builder()
        .create()
        .unwrap();
    (node, CandidateSub { sets, wake })
}

/// The next candidate sets, until `until` says stop or the deadline passes: asleep on the
/// candidates' event between sets.
fn sets_until(
    sub: &CandidateSub,
    deadline: Duration,
    mut until: impl FnMut(&[AttackCandidates]) -> bool,
) -> Vec<AttackCandidates> {
    let end = Instant::now() + deadline;
    let mut out = Vec::new();
    while let Some(left) = end.checked_duration_since(Instant::now()) {
        match sub.sets.receive().unwrap() {
            Some(s) => {
                out.push(*s.payload());
                if until(&out) {
                    return out;
                }
            }
            None => {
                sub.wake.timed_wait(|_| {}, left).unwrap();
            }
        }
    }
    panic!("not there within {deadline:?}; got {} sets", out.len());
}

fn chosen(c: &AttackCandidates) -> Option<&shm_types::AttackCandidate> {
    (c.chosen >= 0).then(|| &c.candidates[c.chosen as usize])
}

/// Distance from `xy` to the boundary of the union of the piles' cone bases, and the cone whose
/// base it is nearest.
fn foot_distance(scene: &Scene, xy: DVec2) -> (f64, DVec2) {
    scene
        .piles
        .iter()
        .flat_map(|p| &p.cones)
        .map(|c| {
            let a = DVec2::from(c.apex);
            let d = xy - a;
            (
                d.length() - c.foot_radius(&scene.ground, d.normalize_or(DVec2::X)),
                a,
            )
        })
        .min_by(|a, b| a.0.abs().total_cmp(&b.0.abs()))
        .map(|(d, a)| (d.abs(), a))
        .unwrap()
}

/// Where two cone bases meet on the footprint's outline: the feet of hollows.
fn concave_feet(scene: &Scene, scanner: &ScannerConfig) -> Vec<DVec2> {
    let t = pilepose_sim::truth::truth(scene, scanner, "LMS111");
    t["piles"]
        .as_array()
        .unwrap()
        .iter()
        .flat_map(|p| p["foot_points"].as_array().unwrap().clone())
        .filter(|f| f["horizontal"] == "concave")
        .map(|f| {
            DVec2::new(
                f["position"][0].as_f64().unwrap(),
                f["position"][1].as_f64().unwrap(),
            )
        })
        .collect()
}

fn angle_diff(a: f64, b: f64) -> f64 {
    ((a - b + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI).abs()
}

/// Every published candidate sits on the pile's foot and heads into the pile; the chosen one is on
/// a convex flank, never in a hollow.
fn check_candidates(set: &AttackCandidates, scene: &Scene, scanner: &ScannerConfig) {
    assert_eq!(set.flags & candidate_flags::NO_PILE, 0, "a pile is seen");
    assert!(set.count >= 3, "{} candidates", set.count);
    let hollows = concave_feet(scene, scanner);
    for k in &set.candidates[..set.count as usize] {
        let xy = DVec2::new(k.position[0], k.position[1]);
        let (d, apex) = foot_distance(scene, xy);
        assert!(d < 0.75, "candidate {xy} is {d:.2} m off the pile's foot");
        // Away from a hollow the way in is towards the cone's axis (offsets of ±10° tried).
        if hollows.iter().all(|h| (*h - xy).length() > 1.5) {
            let into = (apex - xy).to_angle();
            let off = angle_diff(k.heading_rad, into).to_degrees();
            assert!(
                off < 25.0,
                "candidate {xy} heads {off:.0}° off the pile's axis"
            );
        }
        assert!(k.quantities.iter().all(|q| q.is_finite()));
        assert!(k.coverage >= 0.6 && k.volume_m3 > 0.0, "{k:?}");
    }
    // A first choice waits for a place that holds (`confirm-sweeps`): `choices_settle` checks
    // that one comes; when there is one, it is out of the hollow on a convex face.
    let Some(c) = chosen(set) else {
        return;
    };
    let xy = DVec2::new(c.position[0], c.position[1]);
    // Out of the hollow: the bucket's middle 2 m (of 2.5) clear of the crease. (The front faces
    // beside the crease are near-ties under D; on the approach one 1.13 m from it, heading into
    // its own cone with D_C +0.04, came out best in about one run in ten. Its bucket's outer
    // 0.12 m reaches the crease line, which its sideload term weighs.)
    for h in &hollows {
        assert!(
            (*h - xy).length() > 1.0,
            "the chosen pose {xy} is in the hollow at {h}"
        );
    }
    assert!(
        c.quantities[quantity::DC] > 0.0,
        "the chosen face is convex: {c:?}"
    );
}

/// Sets until a first choice has come and held for one more set, at least `min` of them, and at
/// most `min + 3` (a choice that never comes fails [`choices_settle`], not the wait).
fn settled(min: usize) -> impl FnMut(&[AttackCandidates]) -> bool {
    move |s| {
        let first = s.iter().position(|c| c.chosen >= 0);
        s.len() >= min && (first.is_some_and(|f| s.len() >= f + 2) || s.len() >= min + 3)
    }
}

/// A first choice comes by the fifth set and stays: every set from the first choice on has one.
/// The first set may be a partial sweep; then a place must hold for `confirm-sweeps`, 2, and the
/// first place waited on may fall behind and hand the wait to another. Idle, the choice came in the
/// second or third set; under the load of the whole suite on two cores, in the fourth in about one
/// run in four and once in the fifth (the far pile, its best place hopping between near-equal
/// flanks).
fn choices_settle(sets: &[AttackCandidates]) {
    let chosen: Vec<bool> = sets.iter().map(|s| s.chosen >= 0).collect();
    let first = chosen.iter().position(|c| *c);
    let seen: Vec<String> = sets
        .iter()
        .map(|s| {
            let b = &s.candidates[0];
            format!(
                "{} lines, best {:.4} at ({:.2}, {:.2})",
                s.lines, b.score, b.position[0], b.position[1]
            )
        })
        .collect();
    assert!(
        first.is_some_and(|f| f <= 4 && f + 2 <= sets.len() && chosen[f..].iter().all(|c| *c)),
        "sweeps with a choice: {chosen:?}; the sweeps: {seen:#?}"
    );
}

/// The ground plane within 0.5° and 3 cm of the truth.
fn check_ground(set: &AttackCandidates, scene: &Scene) {
    let truth_n = DVec3::from(scene.ground.normal).normalize();
    let n = DVec3::from(set.ground_normal);
    let angle = n.angle_between(truth_n).to_degrees();
    assert!(angle < 0.5, "ground normal {angle:.2}° off");
    let p0 = DVec3::from(scene.ground.point);
    let off = n.dot(p0) - set.ground_offset;
    assert!(off.abs() < 0.03, "ground offset {off:.3} m off");
}

fn sigusr1(d: &Daemon) {
    Command::new("kill")
        .args(["-USR1", &d.child.id().to_string()])
        .status()
        .unwrap();
}

/// SIGUSR1, then the snapshot files of the next scored sweep.
fn snapshot(d: &Daemon) -> (PathBuf, serde_json::Value) {
    let dir = d.dir.join("snapshots");
    sigusr1(d);
    let end = Instant::now() + Duration::from_secs(30);
    loop {
        let found = std::fs::read_dir(&dir).ok().and_then(|r| {
            r.flatten()
                .map(|e| e.path())
                .find(|p| p.extension().is_some_and(|x| x == "json"))
        });
        if let Some(json) = found {
            // The JSON is written after the PLY; wait until it parses (it may be mid-write).
            if let Ok(v) = serde_json::from_str(&std::fs::read_to_string(&json).unwrap_or_default())
            {
                return (json.with_extension("ply"), v);
            }
        }
        assert!(Instant::now() < end, "no snapshot in {}", dir.display());
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// Reads the snapshot PLY: points and classes.
fn read_snapshot(ply: &Path) -> Vec<(DVec3, u8)> {
    let b = std::fs::read(ply).unwrap();
    let h = b.windows(11).position(|w| w == b"end_header\n").unwrap() + 11;
    b[h..]
        .chunks_exact(29)
        .map(|r| {
            let f = |i: usize| f64::from_le_bytes(r[i * 8..i * 8 + 8].try_into().unwrap());
            (DVec3::new(f(0), f(1), f(2)), r[24])
        })
        .collect()
}

/// The pile mask against the truth: what is called pile lies on a pile, and most of each pile's
/// flank (above its foot) is called pile. Returns (precision, recall).
fn pile_mask(points: &[(DVec3, u8)], scene: &Scene) -> (f64, f64) {
    let pile = 2u8;
    let called: Vec<&(DVec3, u8)> = points.iter().filter(|p| p.1 == pile).collect();
    // On the pile, or on the ground within the PCA radius (0.4 m) of its foot, where a point's
    // neighbourhood reaches up the flank.
    let right = called
        .iter()
        .filter(|p| {
            let xy = p.0.truncate();
            let outside = scene
                .piles
                .iter()
                .flat_map(|k| &k.cones)
                .map(|c| {
                    let d = xy - DVec2::from(c.apex);
                    d.length() - c.foot_radius(&scene.ground, d.normalize_or(DVec2::X))
                })
                .fold(f64::INFINITY, f64::min);
            scene.on_pile(p.0, 0.15, 0.0)
                || (outside <= 0.4 && (p.0.z - scene.ground.height_at(xy)).abs() < 0.15)
        })
        .count();
    let flank: Vec<&(DVec3, u8)> = points
        .iter()
        .filter(|p| {
            scene.on_pile(p.0, 0.05, 0.0)
                && p.0.z - scene.ground.height_at(p.0.truncate()) > 0.5
                && scene.pile_height_at(p.0.truncate()) - p.0.z < 0.05
        })
        .collect();
    let found = flank.iter().filter(|p| p.1 == pile).count();
    (
        right as f64 / called.len().max(1) as f64,
        found as f64 / flank.len().max(1) as f64,
    )
}

/// pile-eval's engine on the snapshot's points finds the candidates the daemon published.
fn check_same_as_pile_eval(ply: &Path, daemon: &serde_json::Value) {
    let raw: Vec<DVec3> = read_snapshot(ply).into_iter().map(|p| p.0).collect();
    let params = scorer::params::Params::default();
    let bytes = std::fs::read(ply).unwrap();
    let frame = pilepose_tools::cloudfile::frame_comment(&bytes);
    assert!(frame.is_some(), "a snapshot names its cloud's frame");
    let offline =
        pilepose_tools::eval::score(&raw, &params, None, frame, scorer::pipeline::Detail::All)
            .unwrap();
    assert_eq!(offline.points.len(), raw.len(), "the same voxels");
    let published = daemon["candidates"].as_array().unwrap();
    assert!(!published.is_empty());
    for c in published {
        let p = DVec3::new(
            c["position"][0].as_f64().unwrap(),
            c["position"][1].as_f64().unwrap(),
            c["position"][2].as_f64().unwrap(),
        );
        let same = offline
            .result
            .candidates
            .iter()
            .find(|o| {
                (o.position - p).length() < 1e-9
                    && (o.heading.to_degrees() - c["heading_deg"].as_f64().unwrap()).abs() < 1e-9
            })
            .unwrap_or_else(|| {
                panic!(
                    "pile-eval has no candidate at {p} heading {}",
                    c["heading_deg"]
                )
            });
        for (name, v) in scorer::ranking::QUANTITY_NAMES.iter().zip(same.q.paper()) {
            let d = c[*name].as_f64().unwrap();
            assert!(
                (d - v).abs() <= 1e-9 * (1.0 + v.abs()),
                "{name}: daemon {d} pile-eval {v}"
            );
        }
        // The sweep's own score is pile-eval's; the published one is averaged over sweeps.
        assert!((c["sweep_score"].as_f64().unwrap() - same.score).abs() < 1e-12);
        assert!(c["score"].as_f64().unwrap().is_finite());
    }
}

fn run_scene(name: &str, scene: &str) {
    let prefix = format!("ppt{}{name}_", std::process::id());
    let (sim, truth, scanner) = scene_sim(scene, None, Some(&prefix));
    let d = scoring_daemon(name, &sim, &scanner, "");
    assert_eq!(d.prefix, prefix);
    wait_notify(&d, "READY=1", Duration::from_secs(30));
    let (_node, sub) = candidate_sub(&d.prefix);
    // The first sweep may have begun before the daemon connected: judge the ones after it.
    let sets = sets_until(&sub, Duration::from_secs(60), settled(5));
    choices_settle(&sets);
    for set in &sets[1..] {
        check_ground(set, &truth);
        check_candidates(set, &truth, &scanner);
        assert_eq!(
            set.flags & (candidate_flags::NO_POSE | candidate_flags::STALE_POSE),
            0,
            "the sim's localisation runs"
        );
        assert!(
            set.pile_volume_m3 > 20.0 && set.cloud_points > 5000,
            "{set:?}"
        );
        assert!(set.published_ns > set.last_line_ns && set.last_line_ns >= set.sweep_end_ns);
    }
    let (ply, json) = snapshot(&d);
    let points = read_snapshot(&ply);
    let (precision, recall) = pile_mask(&points, &truth);
    assert!(
        precision > 0.97,
        "{name}: {:.1} % of pile points lie on the pile",
        precision * 100.0
    );
    assert!(
        recall > 0.6,
        "{name}: {:.1} % of the pile's flank is called pile",
        recall * 100.0
    );
    check_same_as_pile_eval(&ply, &json);
    let status = wait_status(&d.prefix, Duration::from_secs(20), |st| {
        st.sweeps_scored >= 3 && st.cloud_points > 5000 && st.cloud_evictions > 0
    });
    assert!(status.cloud_points < 200_000, "{status:?}");
}

#[test]
fn twin_cones_give_candidates_on_the_convex_flanks() {
    run_scene("twin", "twin-cones");
}

#[test]
fn a_drivable_ramp_higher_than_the_pile_is_not_pile() {
    let prefix = format!("ppt{}ramp_", std::process::id());
    let (sim, truth, scanner) = scene_sim("pile-ramp", None, Some(&prefix));
    let d = scoring_daemon("ramp", &sim, &scanner, "");
    wait_notify(&d, "READY=1", Duration::from_secs(30));
    let (_node, sub) = candidate_sub(&d.prefix);
    let sets = sets_until(&sub, Duration::from_secs(60), settled(5));
    choices_settle(&sets);
    let r = truth.ramps[0];
    let on_ramp = |xy: DVec2| {
        let f = DVec2::from(r.foot);
        xy.x >= f.x - 1.0
            && xy.x <= f.x + r.length + 1.0
            && (xy.y - f.y).abs() <= r.width / 2.0 + 1.0
    };
    for set in &sets[1..] {
        check_ground(set, &truth);
        check_candidates(set, &truth, &scanner);
        assert_eq!(set.piles, 1, "one pile, not two");
        for k in &set.candidates[..set.count as usize] {
            assert!(
                !on_ramp(DVec2::new(k.position[0], k.position[1])),
                "a candidate on the ramp: {k:?}"
            );
        }
    }
    let (ply, _) = snapshot(&d);
    let points = read_snapshot(&ply);
    // The ramp's sloped face (1.5 m high at its end) is ground, never pile.
    let ramp_top: Vec<&(DVec3, u8)> = points
        .iter()
        .filter(|p| {
            let f = DVec2::from(r.foot);
            let u = p.0.x - f.x;
            u > 1.0
                && u < r.length - 0.5
                && (p.0.y - f.y).abs() < r.width / 2.0 - 0.5
                && (p.0.z - r.height * u / r.length).abs() < 0.1
        })
        .collect();
    assert!(
        ramp_top.len() > 100,
        "{} points on the ramp",
        ramp_top.len()
    );
    let as_pile = ramp_top.iter().filter(|p| p.1 == 2).count();
    let as_ground = ramp_top.iter().filter(|p| p.1 == 1).count();
    assert_eq!(as_pile, 0, "ramp points called pile");
    assert!(
        as_ground as f64 > 0.8 * ramp_top.len() as f64,
        "{as_ground} of {} ramp points are ground",
        ramp_top.len()
    );
    let (precision, recall) = pile_mask(&points, &truth);
    assert!(precision > 0.97 && recall > 0.6, "{precision} {recall}");
}

#[test]
fn a_far_noisy_pile_is_found() {
    run_scene("far", "far-pile");
}

#[test]
fn tilted_ground_comes_out_tilted() {
    run_scene("tilt", "tilted-ground");
}

#[test]
fn on_an_approach_the_chosen_pose_never_jumps() {
    let prefix = format!("ppt{}appr_", std::process::id());
    let (sim, truth, scanner) = scene_sim("twin-cones", Some((20.0, 6.0, 1.0)), Some(&prefix));
    let d = scoring_daemon("appr", &sim, &scanner, "");
    wait_notify(&d, "READY=1", Duration::from_secs(30));
    let (_node, sub) = candidate_sub(&d.prefix);
    // Every sweep until the machine has stopped (14 s at 1 m/s) and one more.
    let path_end = VehiclePath::approach(&truth, &scanner, 20.0, 6.0, 1.0)
        .unwrap()
        .end_s();
    let sets = sets_until(&sub, Duration::from_secs(90), |_| {
        sim.sim_time() > path_end + 2.5
    });
    let with_choice: Vec<&AttackCandidates> = sets.iter().filter(|s| s.chosen >= 0).collect();
    assert!(
        with_choice.len() >= 5,
        "{} sweeps with a choice",
        with_choice.len()
    );
    for set in &with_choice {
        let c = chosen(set).unwrap();
        eprintln!(
            "approach: sweep {} flags {:#x} lines {} best {:.4} at ({:.2}, {:.2}) coverage {:.2} chosen {:.4} at ({:.2}, {:.2}) coverage {:.2} DC {:.4} DS {:.4}",
            set.sweep_id,
            set.flags,
            set.lines,
            set.candidates[0].score,
            set.candidates[0].position[0],
            set.candidates[0].position[1],
            set.candidates[0].coverage,
            c.score,
            c.position[0],
            c.position[1],
            c.coverage,
            c.quantities[quantity::DC],
            c.quantities[quantity::DS]
        );
    }
    // The choice moves only when it changes (a won challenge, or a choice fallen clearly behind
    // the best), and never back. A sweep the first pose arrives in starts the cloud over and
    // holds no choice, so no choice is made from points placed without a pose. The first choice
    // waits until one place has held within the margin of the best for two sweeps
    // (`confirm-sweeps`): chosen at once, the first sweep's best was a far flank seen from 20 m,
    // which fell behind as the machine closed in, and the choice changed once in most runs. With
    // it, the choice never changed in 15 of 17 runs; in the other two a far flank held within the
    // margin for two (and, with three sweeps of confirmation, three) sweeps and fell behind later.
    // Once at most is allowed here.
    let mut places: Vec<DVec2> = Vec::new();
    for w in with_choice.windows(2) {
        let (a, b) = (chosen(w[0]).unwrap(), chosen(w[1]).unwrap());
        let (pa, pb) = (
            DVec2::new(a.position[0], a.position[1]),
            DVec2::new(b.position[0], b.position[1]),
        );
        if places.is_empty() {
            places.push(pa);
        }
        let jump = (pa - pb).length();
        if jump > 0.5 {
            assert!(
                w[1].flags & candidate_flags::NEW_CHOICE != 0,
                "sweep {} → {}: the chosen pose moved {jump:.2} m without a new choice",
                w[0].sweep_id,
                w[1].sweep_id
            );
            assert!(
                places.iter().all(|p| (*p - pb).length() > 0.5),
                "sweep {}: back to an earlier choice",
                w[1].sweep_id
            );
            places.push(pb);
        }
    }
    assert!(
        places.len() <= 2,
        "the choice changed {} times: {places:?}",
        places.len() - 1
    );
    // A choice that is held is still a good one: within 20 % of the sweep's best score.
    for set in &with_choice {
        let (c, best) = (chosen(set).unwrap(), set.candidates[0].score);
        assert!(
            c.score >= best - 0.2 * best.abs(),
            "sweep {}: the held choice scores {} against the best {best}",
            set.sweep_id,
            c.score
        );
    }
    // (The first sweep may have begun before the first pose reached the daemon.)
    for set in &sets[1..] {
        assert_eq!(
            set.flags & (candidate_flags::NO_POSE | candidate_flags::STALE_POSE),
            0,
            "poses arrive: sweep {} flags {:#x}",
            set.sweep_id,
            set.flags
        );
    }
    // Registered through the moving poses: the candidates still sit on the world's pile foot.
    for set in &with_choice[1..] {
        check_candidates(set, &truth, &scanner);
    }
}

#[test]
fn a_scooped_choice_is_replaced_within_two_sweeps() {
    let prefix = format!("ppt{}scoop_", std::process::id());
    let (sim, _truth, scanner) = scene_sim("twin-cones", None, Some(&prefix));
    let d = scoring_daemon("scoop", &sim, &scanner, "");
    wait_notify(&d, "READY=1", Duration::from_secs(30));
    let (_node, sub) = candidate_sub(&d.prefix);
    let sets = sets_until(&sub, Duration::from_secs(60), |s| {
        s.len() >= 2 && s.last().unwrap().chosen >= 0
    });
    let before = *sets.last().unwrap();
    let c = chosen(&before).unwrap();
    let spot = DVec2::new(c.position[0], c.position[1]);
    let scoop = sim.scoop(Scoop {
        at_s: 0.0,
        center: spot.to_array(),
        heading_deg: c.heading_rad.to_degrees(),
        width: 2.5,
        depth: 1.5,
        behind: 1.0,
    });
    let scooped_ns = shm_types::monotonic_ns();
    assert!(scoop.at_s > 0.0);
    // The sets of the sweep the scoop fell in and the next: one of them has a new choice elsewhere.
    let after = sets_until(&sub, Duration::from_secs(30), |s| {
        s.iter().filter(|x| x.sweep_end_ns > scooped_ns).count() >= 2
    });
    let within: Vec<&AttackCandidates> = after
        .iter()
        .filter(|x| x.sweep_end_ns > scooped_ns)
        .take(2)
        .collect();
    let replaced = within
        .iter()
        .find(|x| x.flags & candidate_flags::NEW_CHOICE != 0)
        .unwrap_or_else(|| {
            panic!(
                "no new choice within 2 sweeps of the scoop: {:?}",
                within
                    .iter()
                    .map(|x| (x.sweep_id, x.flags, x.chosen_track))
                    .collect::<Vec<_>>()
            )
        });
    let now = chosen(replaced).unwrap();
    let moved = (DVec2::new(now.position[0], now.position[1]) - spot).length();
    assert!(
        moved > 1.0,
        "the new choice is {moved:.2} m from the scooped spot"
    );
    assert_ne!(replaced.chosen_track, before.chosen_track);
    assert_ne!(replaced.flags & candidate_flags::CHOSEN_GONE, 0);
}

#[test]
fn sighup_applies_every_scorer_key_and_poses_are_flagged() {
    // No localisation: the vehicle stands at the origin, and the sets say so.
    let prefix = format!("ppt{}shup_", std::process::id());
    let (sim, truth, scanner) = scene_sim("twin-cones", None, None);
    let d = scoring_daemon("shup", &sim, &scanner, "");
    wait_notify(&d, "READY=1", Duration::from_secs(30));
    let (node, sub) = candidate_sub(&d.prefix);
    let sets = sets_until(&sub, Duration::from_secs(60), |s| s.len() >= 2);
    assert_eq!(sets[1].method, shm_types::method::D);
    assert_eq!(sets[1].count, 8);
    assert_ne!(
        sets[1].flags & candidate_flags::NO_POSE,
        0,
        "{:#x}",
        sets[1].flags
    );
    check_candidates(&sets[1], &truth, &scanner);
    // One pose, then silence: it is held and flagged stale from half a second on.
    let poses = shm_types::open::vehicle_pose(&node, Default::default()).unwrap();
    let publisher = poses.publisher_builder().create().unwrap();
    publisher
        .send_copy(shm_types::VehiclePose {
            stamp_ns: shm_types::monotonic_ns(),
            position: [0.0; 3],
            orientation: [0.0, 0.0, 0.0, 1.0],
            position_sigma_m: 0.0,
            flags: shm_types::pose_flags::VALID,
        })
        .unwrap();
    let stale = sets_until(&sub, Duration::from_secs(30), |s| {
        s.iter().any(|x| {
            x.flags & candidate_flags::STALE_POSE != 0 && x.flags & candidate_flags::NO_POSE == 0
        })
    });
    check_candidates(stale.last().unwrap(), &truth, &scanner);
    let text = scoring_config(
        sim.addr,
        &prefix,
        &scanner,
        "[scorer]\ntop-k = 3\n[scorer.cloud]\nvoxel-m = 0.15\n[scorer.ranking.weights]\nC = 1.0\nD = 0.0\n",
    );
    let cfg = d.dir.join("pileposed.toml");
    let snaps = d.dir.join("snapshots");
    std::fs::write(
        &cfg,
        format!("{text}\n[debug]\nsnapshot-dir = \"{}\"\n", snaps.display()),
    )
    .unwrap();
    Command::new("kill")
        .args(["-HUP", &d.child.id().to_string()])
        .status()
        .unwrap();
    let after = sets_until(&sub, Duration::from_secs(30), |s| {
        s.iter()
            .filter(|x| x.method == shm_types::method::C)
            .count()
            >= 2
    });
    let last = after.last().unwrap();
    assert_eq!(last.count, 3);
    // 15 cm voxels: fewer points than 10 cm ones gave.
    assert!(
        last.cloud_points < sets[1].cloud_points * 9 / 10,
        "{} vs {}",
        last.cloud_points,
        sets[1].cloud_points
    );
    assert!(d.child.id() > 0);
}

#[test]
fn run_sim_publishes_candidates_from_its_first_sweep() {
    // The README's main command, as a new user runs it.
    let prefix = format!("ppt{}rsim_", std::process::id());
    let dir = std::env::temp_dir().join(format!("pileposed-scoring-{}-rsim", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let d = spawn_sim_daemon(dir, &prefix, &["--scene", "builtin:twin-cones"]);
    wait_notify(&d, "READY=1", Duration::from_secs(30));
    let (node, sub) = candidate_sub(&d.prefix);
    let cloud_svc = shm_types::open::cloud(&node, Default::default()).unwrap();
    let clouds = cloud_svc.subscriber_builder().create().unwrap();
    let sets = sets_until(&sub, Duration::from_secs(60), settled(5));
    for set in &sets {
        assert_eq!(set.flags & candidate_flags::NO_SCORER, 0);
        assert!(set.count > 0, "{set:?}");
    }
    // Candidates from the first sweep; a choice once a place has held for two.
    choices_settle(&sets);

    // The cloud each sweep was scored on comes beside its candidates, each point with its class.
    let mut checked = 0;
    while let Some(sample) = clouds.receive().unwrap() {
        let h = *sample.user_header();
        let Some(set) = sets.iter().find(|s| s.sweep_id == h.sweep_id) else {
            continue;
        };
        let points = sample.payload();
        assert_eq!(points.len(), h.count as usize);
        assert_eq!(h.count, set.cloud_points);
        let of = |class| points.iter().filter(|p| p.class == class).count() as u32;
        assert_eq!(of(shm_types::point_class::PILE), set.pile_points);
        assert_eq!(of(shm_types::point_class::GROUND), set.ground_points);
        let origin = DVec3::from(h.origin);
        // The twin cones stand at x = 14, y = ±2.2, 6 m in radius, 3 m high.
        for p in points
            .iter()
            .filter(|p| p.class == shm_types::point_class::PILE)
        {
            let w = origin + DVec3::from(p.offset.map(f64::from));
            assert!(
                w.x > 7.0 && w.x < 21.0 && w.y.abs() < 9.0 && w.z > -0.05 && w.z < 3.1,
                "{w}"
            );
            assert_ne!(p.cluster, shm_types::point_class::NO_CLUSTER);
        }
        // Most ground is level; the rest is the ramp beside the cones and the box's flat top.
        let level = points
            .iter()
            .filter(|p| p.class == shm_types::point_class::GROUND)
            .filter(|p| (h.origin[2] + f64::from(p.offset[2])).abs() < 0.05)
            .count() as f64;
        assert!(
            level > 0.9 * f64::from(set.ground_points),
            "{level} level of {}",
            set.ground_points
        );
        checked += 1;
    }
    assert!(checked >= 1, "no scored cloud of the {} sweeps", sets.len());
}

/// A candidate set published in the world `site` puts the scene at, mapped back into the scene's
/// frame (positions, headings, the ground plane), so the scene's truth can judge it.
fn to_scene(set: &AttackCandidates, site: &SiteFrame) -> AttackCandidates {
    let mut out = *set;
    let yaw = site.yaw_deg.to_radians();
    let turn = glam::DQuat::from_rotation_z(-yaw);
    for k in &mut out.candidates[..set.count as usize] {
        k.position = site.to_scene(DVec3::from(k.position)).to_array();
        k.heading_rad -= yaw;
    }
    let n = DVec3::from(set.ground_normal);
    out.ground_normal = (turn * n).to_array();
    out.ground_offset = set.ground_offset - n.dot(DVec3::from(site.offset));
    out
}

/// The scene of `scene_sim`, its poses published in the world `site` puts it in, from sim second
/// `poses_after` on.
fn site_sim(scene: &str, site: SiteFrame, poses_after: f64, prefix: &str) -> (SimHandle, Scene) {
    let scene = Scene::builtin(scene).unwrap();
    let mut cfg = SimConfig::new(DeviceModel::parse("lms111").unwrap(), scene.clone());
    cfg.listen = SocketAddr::from(([127, 0, 0, 1], 0));
    cfg.pose_prefix = Some(prefix.to_owned());
    cfg.site = site;
    cfg.poses_after_s = poses_after;
    (server::start(cfg).unwrap(), scene)
}

#[test]
fn a_site_in_utm_coordinates_turned_30_degrees_gives_the_origins_candidates_moved() {
    // The same scene twice at once: poses at the origin, and at UTM-sized coordinates turned
    // 30° (GNSS in UTM, the machine heading north-north-east). Mapped back, the second run's
    // candidates sit on the pile's foot as the first run's do, and hold as much.
    let utm = SiteFrame {
        offset: [512_345.6, 6_543_210.9, 120.0],
        yaw_deg: 30.0,
    };
    let runs: Vec<(SiteFrame, &str)> = vec![(SiteFrame::default(), "orig"), (utm, "utm")];
    let mut out = Vec::new();
    let mut keep = Vec::new();
    for (site, name) in &runs {
        let prefix = format!("ppt{}{name}_", std::process::id());
        let (sim, truth) = site_sim("twin-cones", *site, 0.0, &prefix);
        let scanner = truth.scanner.clone().unwrap_or_default();
        let d = scoring_daemon(name, &sim, &scanner, "");
        keep.push((sim, d, truth, scanner, *site));
    }
    for (_, d, _, _, _) in &keep {
        wait_notify(d, "READY=1", Duration::from_secs(30));
    }
    for (_, d, truth, scanner, site) in &keep {
        let (_node, sub) = candidate_sub(&d.prefix);
        // The first sweep may have begun before the first pose: judge the ones after it.
        let sets = sets_until(&sub, Duration::from_secs(60), settled(5));
        choices_settle(&sets);
        let mut volumes = Vec::new();
        for set in &sets[1..] {
            assert_eq!(
                set.flags & (candidate_flags::NO_POSE | candidate_flags::NO_PILE),
                0,
                "{site:?}: flags {:#x}",
                set.flags
            );
            let back = to_scene(set, site);
            check_ground(&back, truth);
            check_candidates(&back, truth, scanner);
            // The cloud's origin follows the data: near the machine, wherever the world puts it.
            let o = site.to_scene(DVec3::from(set.cloud_origin));
            assert!(o.truncate().length() < 50.0, "{site:?}: cloud origin {o}");
            assert_eq!(set.cloud_out_of_range, 0);
            volumes.push(f64::from(set.pile_volume_m3));
        }
        out.push(volumes);
    }
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    let (o, u) = (mean(&out[0]), mean(&out[1]));
    assert!(
        (u - o).abs() < 0.05 * o,
        "pile volume {u:.1} m³ at UTM against {o:.1} m³ at the origin"
    );
}

#[test]
fn a_localisation_that_starts_late_costs_only_the_sweeps_before_it() {
    // No pose for the first 5 s, then poses at UTM coordinates: the first sweeps' points were
    // placed at the origin (flagged NO_POSE); the cloud starts over where the poses put the
    // machine (counted, flagged REBASED), and from the next sweep on the candidates are right.
    let site = SiteFrame {
        offset: [512_345.6, 6_543_210.9, 120.0],
        yaw_deg: 0.0,
    };
    let prefix = format!("ppt{}late_", std::process::id());
    let (sim, truth, scanner) = {
        let (sim, truth) = site_sim("twin-cones", site, 5.0, &prefix);
        let s = truth.scanner.clone().unwrap_or_default();
        (sim, truth, s)
    };
    let d = scoring_daemon("late", &sim, &scanner, "");
    wait_notify(&d, "READY=1", Duration::from_secs(30));
    let (_node, sub) = candidate_sub(&d.prefix);
    // Until three sweeps have been scored wholly after the first pose, and a choice has come
    // after the start-over and held (see `settled`).
    let sets = sets_until(&sub, Duration::from_secs(90), |s| {
        let good = s
            .iter()
            .rposition(|c| c.flags & candidate_flags::REBASED != 0)
            .map_or(&[][..], |r| &s[r + 1..]);
        settled(3)(good)
    });
    let rebased: Vec<usize> = (0..sets.len())
        .filter(|&i| sets[i].flags & candidate_flags::REBASED != 0)
        .collect();
    assert_eq!(rebased.len(), 1, "one start-over: {rebased:?}");
    let first_good = rebased[0] + 1;
    assert!(
        first_good + 2 <= sets.len(),
        "good sweeps follow the start-over"
    );
    // The start-over reset the choice: a new one comes as after a start.
    choices_settle(&sets[first_good..]);
    for set in &sets[first_good..] {
        assert_eq!(set.flags & candidate_flags::NO_POSE, 0);
        check_candidates(&to_scene(set, &site), &truth, &scanner);
        assert_eq!((set.cloud_rebases, set.cloud_out_of_range), (1, 0));
    }
    let st = wait_status(&d.prefix, Duration::from_secs(20), |st| {
        st.cloud_rebases >= 1
    });
    assert_eq!((st.cloud_rebases, st.cloud_out_of_range), (1, 0), "{st:?}");
}

#[test]
fn a_position_jump_of_kilometres_costs_only_the_sweeps_it_spans() {
    // At sim second 7 the localisation's fix jumps 3 km east (dead reckoning corrected): what the
    // cloud held was placed in a frame the jump says was off, so it starts over where the
    // vehicle landed, in the sweep that spans the jump (flagged REBASED; the old choice gone, no
    // new one made from part of a sweep). From the next sweep on, the candidates are on the
    // pile's foot again, 3 km east of where they were, and a new choice comes there.
    let jump = DVec3::new(3000.0, 0.0, 0.0);
    let prefix = format!("ppt{}jump_", std::process::id());
    let scene = Scene::builtin("twin-cones").unwrap();
    let mut cfg = SimConfig::new(DeviceModel::parse("lms111").unwrap(), scene.clone());
    cfg.listen = SocketAddr::from(([127, 0, 0, 1], 0));
    cfg.pose_prefix = Some(prefix.clone());
    cfg.pose_jump = Some((7.0, jump.to_array()));
    let scanner = cfg.scanner.clone();
    let sim = server::start(cfg).unwrap();
    let d = scoring_daemon("jump", &sim, &scanner, "");
    wait_notify(&d, "READY=1", Duration::from_secs(30));
    let (_node, sub) = candidate_sub(&d.prefix);
    let rebased = |s: &AttackCandidates| s.flags & candidate_flags::REBASED != 0;
    // Until a choice has held for two sweeps after the sweep that spans the jump.
    let sets = sets_until(&sub, Duration::from_secs(90), |s| {
        s.iter()
            .position(rebased)
            .is_some_and(|k| s.len() >= k + 4 && s[s.len() - 2..].iter().all(|c| c.chosen >= 0))
    });
    for s in &sets {
        eprintln!(
            "jump: sweep {} piles {} best x {:.1} flags {:#x} rebases {} chosen {}",
            s.sweep_id, s.piles, s.candidates[0].position[0], s.flags, s.cloud_rebases, s.chosen
        );
    }
    let spanning: Vec<usize> = (0..sets.len()).filter(|&k| rebased(&sets[k])).collect();
    assert_eq!(spanning.len(), 1, "one sweep spans the jump");
    let k = spanning[0];
    assert!(k >= 1, "a sweep before the jump");
    for set in &sets[..k] {
        assert_eq!(set.cloud_rebases, 0);
        assert!(set.count > 0 && set.candidates[0].position[0] < 100.0);
    }
    // The sweep that spans it: the choice from before is gone, and none is made from a part.
    let span = &sets[k];
    assert_eq!(span.cloud_rebases, 1);
    assert_eq!(span.chosen, -1, "no choice from part of a sweep");
    if sets[..k].iter().any(|s| s.chosen >= 0) {
        assert_ne!(
            span.flags & candidate_flags::CHOSEN_GONE,
            0,
            "the old choice is gone"
        );
    }
    let moved = SiteFrame {
        offset: jump.to_array(),
        yaw_deg: 0.0,
    };
    for set in &sets[k + 1..] {
        assert_eq!(
            set.piles, 1,
            "sweep {}: only the pile where the vehicle is",
            set.sweep_id
        );
        check_candidates(&to_scene(set, &moved), &scene, &scanner);
        assert_eq!((set.cloud_rebases, set.cloud_out_of_range), (1, 0));
    }
    // A new choice there, from whole sweeps.
    let first = sets[k + 1..].iter().find(|s| s.chosen >= 0).unwrap();
    assert_ne!(first.flags & candidate_flags::NEW_CHOICE, 0);
}

#[test]
fn bad_vehicle_poses_are_refused_counted_and_flagged() {
    // The vehicle-pose service is written by another process: each kind of bad pose is refused,
    // counted in the candidates and the status, and flags the sweep; none moves the cloud.
    let (sim, truth, scanner) = scene_sim("twin-cones", None, None);
    let d = scoring_daemon("badp", &sim, &scanner, "");
    wait_notify(&d, "READY=1", Duration::from_secs(30));
    let (node, sub) = candidate_sub(&d.prefix);
    let poses = shm_types::open::vehicle_pose(&node, Default::default()).unwrap();
    let publisher = poses.publisher_builder().create().unwrap();
    let unit = [0.0, 0.0, 0.0, 1.0];
    let pose = |stamp_ns: u64, position: [f64; 3], orientation: [f64; 4], flags: u32| {
        shm_types::VehiclePose {
            stamp_ns,
            position,
            orientation,
            position_sigma_m: 0.05,
            flags,
        }
    };
    let valid = shm_types::pose_flags::VALID;
    let now = shm_types::monotonic_ns();
    let sent = [
        // Good: the machine at the origin (where the sim's scanner stands).
        pose(now, [0.0; 3], unit, valid),
        // Refused for their content.
        pose(now + 1, [f64::NAN, 0.0, 0.0], unit, valid),
        pose(now + 2, [0.0, f64::INFINITY, 0.0], unit, valid),
        pose(now + 3, [0.0; 3], [0.0, 0.0, f64::NAN, 1.0], valid),
        pose(now + 4, [0.0; 3], [0.0, 0.0, 0.3, 1.0], valid),
        pose(now + 5, [40.0, 0.0, 0.0], unit, 0),
        // Refused for their stamp: a repeat, time going backwards, five seconds ahead.
        pose(now, [3.0, 0.0, 0.0], unit, valid),
        pose(now - 1_000_000_000, [3.0, 0.0, 0.0], unit, valid),
        pose(now + 5_000_000_000, [3.0, 0.0, 0.0], unit, valid),
        // Good again.
        pose(now + 6, [0.0; 3], unit, valid),
    ];
    for p in sent {
        publisher.send_copy(p).unwrap();
    }
    let sets = sets_until(&sub, Duration::from_secs(60), |s| {
        s.iter()
            .filter(|c| c.poses_rejected_content + c.poses_rejected_stamp == 8)
            .count()
            >= 3
    });
    let last = sets.last().unwrap();
    assert_eq!(
        (
            last.poses_accepted,
            last.poses_rejected_content,
            last.poses_rejected_stamp
        ),
        (2, 5, 3),
        "{last:?}"
    );
    // The sweep that saw them is flagged; the ones after are not.
    let first = sets
        .iter()
        .position(|c| c.poses_rejected_content + c.poses_rejected_stamp > 0)
        .unwrap();
    assert_ne!(sets[first].flags & candidate_flags::BAD_POSE, 0);
    let after: Vec<&AttackCandidates> = sets
        .iter()
        .filter(|c| c.poses_rejected_content + c.poses_rejected_stamp == 8)
        .skip(1)
        .collect();
    for set in &after {
        assert_eq!(set.flags & candidate_flags::BAD_POSE, 0, "{:#x}", set.flags);
    }
    // None of them moved the cloud: no start-over, and the candidates on the pile's foot.
    for set in &sets[first..] {
        assert_eq!(set.cloud_rebases, 0, "{set:?}");
        check_candidates(set, &truth, &scanner);
    }
    let st = wait_status(&d.prefix, Duration::from_secs(20), |st| {
        st.poses_rejected_content + st.poses_rejected_stamp == 8
    });
    assert_eq!(
        (
            st.poses_accepted,
            st.poses_rejected_content,
            st.poses_rejected_stamp
        ),
        (2, 5, 3),
        "{st:?}"
    );
}

#[test]
fn run_sim_scores_with_the_config_file_s_scorer() {
    // `run --sim --config FILE`: the simulator's lidar, tilt unit and mount, FILE's [scorer].
    let (prefix, dir) = scratch("simcfg");
    let file = dir.join("scorer.toml");
    std::fs::write(&file, "[scorer]\ntop-k = 3\n").unwrap();
    let (_node, sub) = candidate_sub(&prefix);
    let mut d = spawn_sim_daemon(dir, &prefix, &["--config", file.to_str().unwrap()]);
    wait_notify(&d, "READY=1", Duration::from_secs(20));
    let sets = sets_until(&sub, Duration::from_secs(60), |s| {
        s.iter().filter(|c| c.count > 0).count() >= 2 && s.iter().any(|c| chosen(c).is_some())
    });
    let counts: Vec<u32> = sets.iter().map(|c| c.count).collect();
    // The twin cones give the default top-k, 8, from the first sweep on.
    assert!(counts.iter().all(|&n| n <= 3), "{counts:?}");
    assert!(
        counts.iter().filter(|&&n| n == 3).count() >= 2,
        "{counts:?}"
    );
    // SIGHUP re-reads the scorer from FILE; the file's [lidar] (the defaults: 192.168.0.1) is
    // not the simulator's and stays out.
    std::fs::write(&file, "[scorer]\ntop-k = 5\n").unwrap();
    Command::new("kill")
        .args(["-HUP", &d.child.id().to_string()])
        .status()
        .unwrap();
    let sets = sets_until(&sub, Duration::from_secs(60), |s| {
        s.iter().filter(|c| c.count == 5).count() >= 2
    });
    let counts: Vec<u32> = sets.iter().map(|c| c.count).collect();
    assert!(counts.iter().all(|&n| n == 3 || n == 5), "{counts:?}");
    let (code, _) = sigterm(&mut d);
    assert_eq!(code, Some(0));
    let log = std::fs::read_to_string(d.dir.join("stderr.log")).unwrap();
    assert!(log.contains("[scorer], [debug] and [log] from"), "{log}");
    // The log says why the choice changed: here, that it is the first.
    assert!(log.contains("m³ in reach): a first choice"), "{log}");
    assert!(log.contains("SIGHUP: [scorer] applied"), "{log}");
    assert!(!log.contains("need a restart"), "{log}");
}
