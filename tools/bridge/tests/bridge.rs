//! Two machines, each a daemon on its simulated scanner (in this process) with its own
//! `pile-bridge`, and a planner's Zenoh session on loopback in peer mode that hears both.

use std::collections::BTreeMap;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};
use zenoh::Wait;

/// One machine: the daemon on its simulated scanner, in this process; its iceoryx2 files go with it.
struct Machine {
    daemon: pileposed::simulated::InProcess,
    prefix: String,
}

impl Machine {
    /// `pileposed run --sim`, its scene placed at `site` in the world its poses are given in.
    fn start(name: &str, site: &str) -> Machine {
        let prefix = format!("ppt{}{name}_", std::process::id());
        let options = pileposed::simulated::Options {
            prefix: Some(prefix.clone()),
            site: pileposed::simulated::parse_site(site).unwrap(),
            ..Default::default()
        };
        let daemon =
            pileposed::simulated::InProcess::start("lms111", "builtin:twin-cones", options)
                .unwrap();
        Machine { daemon, prefix }
    }
}

impl Drop for Machine {
    fn drop(&mut self) {
        let _ = self.daemon.stop();
        pileposed::iox::remove_files(&self.prefix);
    }
}

struct Bridge(Child);

impl Drop for Bridge {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// A port on 127.0.0.1 that was free a moment ago (the system's pick for port 0).
fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

#[test]
fn a_planner_hears_two_machines_over_zenoh() {
    // The planner: a peer listening on loopback; no multicast, no other address.
    let port = free_port();
    let endpoint = format!("tcp/127.0.0.1:{port}");
    let mut cfg = zenoh::Config::default();
    cfg.insert_json5("mode", "\"peer\"").unwrap();
    cfg.insert_json5("listen/endpoints", &format!("[\"{endpoint}\"]"))
        .unwrap();
    cfg.insert_json5("scouting/multicast/enabled", "false")
        .unwrap();
    let planner = zenoh::open(cfg).wait().unwrap();
    let sub = planner.declare_subscriber("pilepose/**").wait().unwrap();

    // And, where PyPI's eclipse-zenoh is installed, the Python site planner beside it.
    let python = pilepose_tests::python_with("zenoh");
    let py_endpoint = format!("tcp/127.0.0.1:{}", free_port());
    let site_planner = python.as_ref().map(|py| {
        let examples =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/python");
        Command::new(py)
            .current_dir(examples)
            .args([
                "site_planner.py",
                "--listen",
                &py_endpoint,
                "--machines",
                "2",
            ])
            .args(["--seconds", "90", "--json"])
            .stdout(Stdio::piped())
            .spawn()
            .unwrap()
    });

    // Machine 1 at the origin, machine 2 at a UTM-sized site: both their piles on one map.
    let machines = [
        ("loader-1", Machine::start("br1", "0,0,0")),
        ("loader-2", Machine::start("br2", "512300,6543200,120,90")),
    ];
    let _bridges: Vec<Bridge> = machines
        .iter()
        .map(|(name, m)| {
            Bridge(
                Command::new(env!("CARGO_BIN_EXE_pile-bridge"))
                    .args(["--machine", name, "--prefix", &m.prefix])
                    .args(["--connect", &endpoint, "--connect", &py_endpoint])
                    .stderr(Stdio::null())
                    .spawn()
                    .unwrap(),
            )
        })
        .collect();

    let mut got: BTreeMap<String, Vec<serde_json::Value>> = BTreeMap::new();
    let deadline = Instant::now() + Duration::from_secs(90);
    let done = |got: &BTreeMap<String, Vec<serde_json::Value>>| {
        ["loader-1", "loader-2"].iter().all(|m| {
            ["candidates", "volume", "status", "pile_map"]
                .iter()
                .all(|t| got.contains_key(&format!("pilepose/{m}/{t}")))
                && got
                    .get(&format!("pilepose/{m}/candidates"))
                    .is_some_and(|v| v.iter().any(|c| !c["chosen"].is_null()))
                // Three sweeps heard: the first after a start can be partial (the tilt was
                // mid-sweep; 71 m³ of the twin cones' 170 in a CI run where it was also the last
                // one heard).
                && got
                    .get(&format!("pilepose/{m}/volume"))
                    .is_some_and(|v| v.len() >= 3)
        })
    };
    while Instant::now() < deadline && !done(&got) {
        let Ok(Some(sample)) = sub.recv_timeout(Duration::from_millis(500)) else {
            continue;
        };
        assert_eq!(sample.encoding(), &zenoh::bytes::Encoding::APPLICATION_JSON);
        let v: serde_json::Value = serde_json::from_slice(&sample.payload().to_bytes()).unwrap();
        got.entry(sample.key_expr().as_str().to_owned())
            .or_default()
            .push(v);
    }
    assert!(
        done(&got),
        "heard only {:?}",
        got.keys().collect::<Vec<_>>()
    );

    // Each machine's chosen pose on its own twin cones' foot, in the world frame.
    for (machine, origin, yaw) in [
        ("loader-1", (0.0, 0.0), 0.0f64),
        ("loader-2", (512_300.0, 6_543_200.0), 90f64.to_radians()),
    ] {
        let sets = &got[&format!("pilepose/{machine}/candidates")];
        let c = sets.iter().rev().find(|c| !c["chosen"].is_null()).unwrap();
        assert_eq!(c["machine"], machine);
        let k = &c["candidates"][c["chosen"].as_u64().unwrap() as usize];
        let (x, y) = (k["x"].as_f64().unwrap(), k["y"].as_f64().unwrap());
        // Back into the scene's frame: the cones at (14, ±2.2), 6 m in radius.
        let (dx, dy) = (x - origin.0, y - origin.1);
        let (sx, sy) = (
            dx * yaw.cos() + dy * yaw.sin(),
            -dx * yaw.sin() + dy * yaw.cos(),
        );
        let off = ((14.0 - sx).hypot(2.2 - sy.abs()) - 6.0).abs();
        assert!(
            off < 0.5,
            "{machine}: chosen ({x:.2}, {y:.2}) is {off:.2} m off the foot"
        );
        let vol = got[&format!("pilepose/{machine}/volume")].last().unwrap();
        let v = vol["pile_volume_m3"].as_f64().unwrap();
        let all: Vec<f64> = got[&format!("pilepose/{machine}/volume")]
            .iter()
            .map(|v| v["pile_volume_m3"].as_f64().unwrap_or(f64::NAN))
            .collect();
        assert!(v > 100.0 && v < 250.0, "{machine}: {v} m³ (all: {all:?})");
        let status = &got[&format!("pilepose/{machine}/status")]
            .last()
            .unwrap()
            .clone();
        assert_eq!(status["machine"], machine);
        let map = got[&format!("pilepose/{machine}/pile_map")].last().unwrap();
        assert_eq!(map["cell_m"], 0.5);
        assert!(
            map["cells"].as_array().unwrap().len() > 50,
            "{machine}: {map}"
        );
        assert!(c["unix_ns"].as_u64().unwrap() > 1_577_836_800_000_000_000);
    }
    if let Some(child) = site_planner {
        let out = child.wait_with_output().unwrap();
        let stdout = String::from_utf8_lossy(&out.stdout);
        assert!(
            out.status.success(),
            "site_planner.py: {:?}\n{stdout}",
            out.status
        );
        let heard: std::collections::BTreeSet<String> = stdout
            .lines()
            .map(|l| serde_json::from_str::<serde_json::Value>(l).unwrap())
            .map(|v| v["machine"].as_str().unwrap().to_owned())
            .collect();
        assert_eq!(heard.len(), 2, "{stdout}");
    }
    drop(machines);
}
