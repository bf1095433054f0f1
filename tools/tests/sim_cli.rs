//! The sick-sim binary as a user runs it, with telegram-dump as the client.

use std::io::{BufRead, BufReader};
use std::process::{Child, Command, Stdio};

struct Sim {
    child: Child,
    addr: String,
}

impl Drop for Sim {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn start(args: &[&str]) -> Sim {
    let mut child = Command::new(env!("CARGO_BIN_EXE_sick-sim"))
        .args(["--listen", "127.0.0.1:0", "--duration", "60"])
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .expect("spawn sick-sim");
    let mut line = String::new();
    BufReader::new(child.stdout.take().expect("stdout"))
        .read_line(&mut line)
        .expect("listening line");
    let addr = line
        .trim()
        .strip_prefix("listening ")
        .expect("`listening ADDR`")
        .to_owned();
    Sim { child, addr }
}

fn dump(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_telegram-dump"))
        .args(args)
        .output()
        .expect("telegram-dump")
}

#[test]
fn telegram_dump_streams_from_sick_sim_in_both_dialects() {
    for (device, dialect) in [
        ("lms111", "A"),
        ("lms111", "B"),
        ("lms511", "A"),
        ("lms511", "B"),
        ("tim781", "A"),
        ("tim781", "B"),
    ] {
        let sim = start(&["--device", device, "--virtual-clock"]);
        let url = format!("tcp://{}", sim.addr);
        let mut args = vec![
            "--json",
            "--count",
            "5",
            "--timeout",
            "20",
            "--dialect",
            dialect,
            &url,
        ];
        if device == "tim781" {
            args.extend(["--password", "6FD62C05"]);
        }
        let out = dump(&args);
        assert_eq!(
            out.status.code(),
            Some(0),
            "{device}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let scans: Vec<serde_json::Value> = String::from_utf8_lossy(&out.stdout)
            .lines()
            .filter_map(|l| serde_json::from_str(l).ok())
            .filter(|o: &serde_json::Value| o["type"] == "sSN" && o["command"] == "LMDscandata")
            .collect();
        assert_eq!(scans.len(), 5, "{device}");
        assert!(scans.iter().all(|s| s["dialect"] == dialect));
    }
}

#[test]
fn help_documents_every_flag_with_an_example() {
    let out = Command::new(env!("CARGO_BIN_EXE_sick-sim"))
        .arg("--help")
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(0));
    let help = String::from_utf8_lossy(&out.stdout);
    let flags = [
        "--device",
        "--scene",
        "--listen",
        "--seed",
        "--replay",
        "--truth-out",
        "--duration",
        "--position",
        "--yaw-deg",
        "--mount-offset",
        "--tilt-min-deg",
        "--tilt-max-deg",
        "--sweep-speed-deg-s",
        "--profile",
        "--noise-m",
        "--max-range-m",
        "--grazing-limit-deg",
        "--mixed-pixels",
        "--ticks-per-rad",
        "--encoder-offset-ticks",
        "--encoder-direction",
        "--virtual-clock",
        "--clock-start-us",
        "--clock-drift-ppm",
        "--encoder-udp",
        "--encoder-rate",
        "--close-after",
        "--silent-after",
        "--silent-for",
        "--power-cycle-after",
        "--power-cycle-for",
        "--fragment",
        "--bad-checksum-every",
        "--garbage-every",
        "--trickle",
    ];
    for f in flags {
        assert!(
            help.contains(&format!("{f} ")),
            "--help does not document {f}"
        );
        // Flags that take a value show it in an example (`e.g. --flag value`) or in EXAMPLES.
        let takes_value = !["--virtual-clock", "--fragment"].contains(&f);
        if takes_value {
            assert!(
                help.contains(&format!("e.g. {f} "))
                    || help.contains(&format!("--silent-after 50 {f}"))
                    || help.contains(&format!("--power-cycle-after 50 {f}")),
                "no example for {f}"
            );
        }
    }
    assert!(help.contains("EXAMPLES:"));
}

#[test]
fn bad_scene_and_flags_exit_2_with_the_key() {
    let dir = std::env::temp_dir().join(format!("pilepose-simcli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let scene = dir.join("bad.toml");
    std::fs::write(
        &scene,
        "[[pile]]\nname = \"p\"\ncones = [ { apex = [1.0, 2.0], height = 2.0, radius = 0.0 } ]\n",
    )
    .unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_sick-sim"))
        .args(["--scene", scene.to_str().unwrap()])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("pile[0].cones[0].height/radius: must be positive"),
        "{err}"
    );
    let out = Command::new(env!("CARGO_BIN_EXE_sick-sim"))
        .args(["--tilt-min-deg", "40"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("tilt-max-deg"));
    let out = Command::new(env!("CARGO_BIN_EXE_sick-sim"))
        .args(["--device", "lms999"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn truth_out_describes_the_scene() {
    let dir = std::env::temp_dir().join(format!("pilepose-truth-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("truth.json");
    let out = Command::new(env!("CARGO_BIN_EXE_sick-sim"))
        .args([
            "--listen",
            "127.0.0.1:0",
            "--duration",
            "0",
            "--truth-out",
            path.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let t: serde_json::Value = serde_json::from_slice(&std::fs::read(&path).unwrap()).unwrap();
    assert_eq!(t["piles"][0]["name"], "twin-cones");
    assert_eq!(t["cones"].as_array().map(Vec::len), Some(2));
    assert_eq!(t["ground"]["normal"], serde_json::json!([0.0, 0.0, 1.0]));
    let concave = t["piles"][0]["foot_points"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|f| f["horizontal"] == "concave")
        .count();
    assert_eq!(concave, 2);
    let _ = std::fs::remove_dir_all(dir);
}
