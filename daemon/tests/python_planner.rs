//! The Python planner in `examples/python/` against `pileposed run --sim --follow-poses`, through
//! iceoryx2's official Python binding: it publishes the machine's poses, reads the candidates and
//! drives to the chosen one; the simulated scanner rides where it says.

mod common;

use common::*;
use serde_json::Value;
use std::path::Path;
use std::process::Command;

/// The twin cones' centres and foot radius (`Scene::builtin("twin-cones")`).
const CONES: [(f64, f64); 2] = [(14.0, -2.2), (14.0, 2.2)];
const FOOT_RADIUS: f64 = 6.0;
const STANDOFF: f64 = 4.0;

fn xy(v: &Value) -> (f64, f64) {
    (v["x"].as_f64().unwrap(), v["y"].as_f64().unwrap())
}

#[test]
fn the_python_planner_drives_to_the_chosen_pose_and_the_choice_holds() {
    let Some(python) = pilepose_tests::python_with_iceoryx2() else {
        return;
    };
    let (prefix, dir) = scratch("py");
    let daemon = spawn_sim_daemon(dir, &prefix, &["--follow-poses"]);
    let examples = Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples/python");
    // The planner has its own deadline; it exits 1 if it never reaches a goal.
    let out = Command::new(&python)
        .current_dir(&examples)
        .args([
            "planner.py",
            "--prefix",
            &prefix,
            "--json",
            "--seconds",
            "120",
        ])
        .args(["--standoff", &STANDOFF.to_string()])
        .output()
        .unwrap();
    let log = std::fs::read_to_string(daemon.dir.join("stderr.log")).unwrap_or_default();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "planner: {:?}\nstdout:\n{stdout}\nstderr:\n{}\ndaemon:\n{log}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    let events: Vec<Value> = stdout
        .lines()
        .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("{l:?}: {e}")))
        .collect();
    assert!(
        events
            .iter()
            .any(|e| e["event"] == "state" && e["state"] == "streaming"),
        "{stdout}"
    );
    let sweeps: Vec<&Value> = events
        .iter()
        .filter(|e| e["event"] == "sweep" && !e["chosen"].is_null())
        .collect();
    assert!(sweeps.len() >= 3, "a choice, a drive and a hold: {stdout}");

    // Every choice lies on a cone's foot, facing into it.
    for s in &sweeps {
        let c = &s["chosen"];
        let (x, y) = xy(c);
        let (cx, cy) = CONES
            .into_iter()
            .min_by(|a, b| {
                let da = (a.0 - x).hypot(a.1 - y);
                let db = (b.0 - x).hypot(b.1 - y);
                da.total_cmp(&db)
            })
            .unwrap();
        let off_foot = ((cx - x).hypot(cy - y) - FOOT_RADIUS).abs();
        assert!(off_foot < 0.5, "{off_foot:.2} m off the foot: {s}");
        let into = (cy - y).atan2(cx - x).to_degrees();
        let heading = c["heading_deg"].as_f64().unwrap();
        let turn = (heading - into + 540.0).rem_euclid(360.0) - 180.0;
        assert!(
            turn.abs() < 25.0,
            "heading {heading:.1}° vs {into:.1}° into the cone: {s}"
        );
        let flags = s["flags"].as_array().unwrap();
        for bad in ["NO_POSE", "BAD_POSE", "STALE_POSE", "NO_PILE"] {
            assert!(!flags.iter().any(|f| f == bad), "{bad}: {s}");
        }
        assert_eq!(s["poses_rejected"], 0, "{s}");
    }
    let accepted: Vec<u64> = sweeps
        .iter()
        .map(|s| s["poses_accepted"].as_u64().unwrap())
        .collect();
    assert!(accepted.windows(2).all(|w| w[1] > w[0]), "{accepted:?}");

    // The machine drove metres, and every sweep's choice still lay on a cone's foot (above): the
    // simulated scanner scanned from where the planner put it, or the cloud would have moved with
    // the drive. The planner ends where the last choice says.
    let end = events.last().unwrap();
    assert_eq!(end["event"], "end");
    assert_eq!(end["at_goal"], true, "{stdout}");
    let last = &sweeps.last().unwrap()["chosen"];
    let (lx, ly) = xy(last);
    let h = last["heading_deg"].as_f64().unwrap().to_radians();
    let goal = (lx - STANDOFF * h.cos(), ly - STANDOFF * h.sin());
    let (mx, my) = xy(&end["machine"]);
    assert!(
        (mx - goal.0).hypot(my - goal.1) < 0.1,
        "machine ({mx:.2}, {my:.2}) vs goal ({:.2}, {:.2})",
        goal.0,
        goal.1
    );
    assert!(
        mx.hypot(my) > 3.0,
        "the machine drove from the origin: {end}"
    );
    // The choice may change once as the pile is seen from nearer (the hysteresis allows it when a
    // place wins by its margin); not more on a drive this short.
    let changes = sweeps
        .windows(2)
        .filter(|w| {
            let (a, b) = (xy(&w[0]["chosen"]), xy(&w[1]["chosen"]));
            (a.0 - b.0).hypot(a.1 - b.1) > 0.3
        })
        .count();
    assert!(changes <= 1, "{changes} changes of choice:\n{stdout}");
    drop(daemon);
}
