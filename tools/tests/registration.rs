//! The sweep-to-cloud registration through the whole chain (sick-sim's telegrams, the driver, the
//! assembly, the live scorer): what flat ground cannot fix is held and flagged, and a GNSS fix
//! that moves the published pose mid-drive is registered back.

use glam::DVec3;
use pilepose_tools::experiments::chain::{Setup, drive};
use pilepose_tools::sim::pose_error::PoseErrors;
use pilepose_tools::sim::scanner::VehiclePath;
use pilepose_tools::sim::scene::Scene;
use scorer::params::Params;
use scorer::registration::Placement;

#[test]
fn flat_ground_holds_x_y_and_yaw_and_flags_it() {
    let scene = Scene::builtin("flat").unwrap();
    let scanner = scene.scanner.clone().unwrap_or_default();
    let path = VehiclePath {
        start: [-10.0, 0.0],
        heading_deg: 0.0,
        speed_m_s: 1.0,
        distance_m: 8.0,
        start_s: 0.0,
    };
    let shot = Setup::default().shot(&scene, scanner, 5);
    // The localisation drifts in x, y and heading: nothing on flat ground can see it.
    let errors = PoseErrors {
        walk_m: 0.05,
        walk_heading_deg: 0.2,
        ..PoseErrors::default()
    };
    let outs = drive(&shot, &path, &errors, &Params::default()).unwrap();
    assert!(outs.len() >= 4, "{} sweeps", outs.len());
    let aligned: Vec<_> = outs.iter().filter(|o| o.registration.chunks > 0).collect();
    assert!(aligned.len() >= 3, "{} sweeps aligned", aligned.len());
    for o in &aligned {
        let r = &o.registration;
        assert!(r.degenerate && r.held >= 3, "sweep {}: {r:?}", o.sweep_id);
        assert_eq!(r.degenerate_chunks, r.chunks, "sweep {}: {r:?}", o.sweep_id);
        // Held, not guessed: no slide in x or y and no turn.
        let c = r.correction;
        assert!(c.translation.truncate().length() < 1e-9, "{c:?}");
        assert!(c.heading().abs() < 1e-12, "{c:?}");
    }
}

#[test]
fn a_gnss_fix_mid_drive_is_registered_back_to_the_cloud() {
    fix_is_registered_back(Placement::Aligned);
}

#[test]
fn placed_at_once_a_gnss_fix_is_registered_back_too() {
    fix_is_registered_back(Placement::AtOnce);
}

#[test]
fn placed_at_once_perfect_poses_give_what_aligned_chunks_give() {
    // With perfect poses the correction stays the identity, so placing each line as it comes
    // (`placement = "at-once"`) or after its chunk's alignment gives the same sweeps.
    let scene = Scene::builtin("twin-cones").unwrap();
    let scanner = scene.scanner.clone().unwrap_or_default();
    let path = VehiclePath::approach(&scene, &scanner, 20.0, 14.0, 1.0).unwrap();
    let shot = Setup::default().shot(&scene, scanner, 2);
    let run = |placement| {
        let mut params = Params::default();
        params.registration.placement = placement;
        drive(&shot, &path, &PoseErrors::default(), &params).unwrap()
    };
    let (aligned, at_once) = (run(Placement::Aligned), run(Placement::AtOnce));
    assert!(aligned.len() >= 3, "{} sweeps", aligned.len());
    assert!(
        aligned.iter().any(|o| o.registration.chunks > 0),
        "registered"
    );
    assert_eq!(aligned.len(), at_once.len());
    for (a, b) in aligned.iter().zip(&at_once) {
        assert_eq!(a.points, b.points, "sweep {}", a.sweep_id);
        assert_eq!(a.result.pile_volume, b.result.pile_volume);
        let pose = |o: &scorer::incremental::SweepOutput| {
            o.result
                .candidates
                .iter()
                .map(|c| (c.position, c.heading, c.score))
                .collect::<Vec<_>>()
        };
        assert_eq!(pose(a), pose(b), "sweep {}", a.sweep_id);
        assert_eq!(a.chosen, b.chosen, "sweep {}", a.sweep_id);
    }
}

/// At 8 s the published pose jumps; by the drive's end the correction undoes it.
fn fix_is_registered_back(placement: Placement) {
    let mut params = Params::default();
    params.registration.placement = placement;
    let scene = Scene::builtin("twin-cones").unwrap();
    let scanner = scene.scanner.clone().unwrap_or_default();
    let path = VehiclePath::approach(&scene, &scanner, 20.0, 6.0, 1.0).unwrap();
    let shot = Setup::default().shot(&scene, scanner, 1);
    // At 8 s the published pose moves by (0.1, −0.05) m and turns 0.2°, and stays so.
    let errors = PoseErrors {
        jump_m: [0.1, -0.05],
        jump_heading_deg: 0.2,
        jump_at_s: 8.0,
        ..PoseErrors::default()
    };
    let outs = drive(&shot, &path, &errors, &params).unwrap();
    let last = outs.last().unwrap();
    let c = last.registration.correction;
    assert!(
        last.registration.chunks > last.registration.degenerate_chunks,
        "{:?}",
        last.registration
    );
    // The correction undoes the jump where the piles are: a point high on a pile (the cloud is
    // in the frame of the sweeps before the jump, which is the scene's), seen through the jumped
    // pose from where the machine ended, maps back to itself.
    let (end, _) = path.at(path.end_s());
    let turn = glam::DQuat::from_rotation_z(0.2f64.to_radians());
    let jump = |x: DVec3| turn * (x - end) + end + DVec3::new(0.1, -0.05, 0.0);
    let fullest = outs
        .iter()
        .rev()
        .take(3)
        .max_by_key(|o| o.points.len())
        .unwrap();
    let high: Vec<DVec3> = fullest
        .points
        .iter()
        .map(|p| p.position)
        .filter(|p| p.z > 1.5)
        .collect();
    assert!(high.len() > 100, "{} points high on the piles", high.len());
    for &x in high.iter().step_by(high.len() / 10) {
        let back = c.apply(jump(x));
        assert!((back - x).length() < 0.03, "{x}: {back} ({c:?})");
    }
    // The correction turned back by the jump's 0.2°, to 0.1°.
    assert!((c.heading().to_degrees() + 0.2).abs() < 0.1, "{c:?}");
}

#[test]
fn a_bucket_bite_between_sweeps_does_not_move_the_cloud() {
    // The machine stands 12 m before the twin cones; at 7 s a bite 2.5 m wide and 1.5 m deep is
    // taken out of the left cone's front. The surface the chunks are aligned to changed there:
    // the rest of it must hold the correction where it was.
    let mut scene = Scene::builtin("twin-cones").unwrap();
    scene.scoops.push(pilepose_tools::sim::scene::Scoop {
        at_s: 7.0,
        center: [8.5, 2.2],
        heading_deg: 0.0,
        width: 2.5,
        depth: 1.5,
        behind: 1.0,
    });
    let scanner = scene.scanner.clone().unwrap_or_default();
    let mut path = VehiclePath::approach(&scene, &scanner, 12.0, 11.5, 1.0).unwrap();
    path.start_s = 14.0; // it stands still until then
    let shot = Setup::default().shot(&scene, scanner, 2);
    let outs = drive(&shot, &path, &PoseErrors::default(), &Params::default()).unwrap();
    assert!(outs.len() >= 6, "{} sweeps", outs.len());
    let before = outs[1].result.pile_volume;
    let last = outs.last().unwrap();
    assert!(
        last.result.pile_volume < before - 1.0,
        "the bite is seen: {before:.1} → {:.1} m³",
        last.result.pile_volume
    );
    for o in &outs {
        let c = o.registration.correction;
        assert!(
            c.translation.length() < 0.02 && c.heading().to_degrees().abs() < 0.05,
            "sweep {}: {c:?}",
            o.sweep_id
        );
    }
}
