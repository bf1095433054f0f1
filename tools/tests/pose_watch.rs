//! pose-watch reads what a publisher puts on the daemon's services, over real iceoryx2 ipc.

use iceoryx2::prelude::*;
use shm_types::{Beam, DaemonStatus, ScanLineHeader, daemon_state};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn cleanup(prefix: &str) {
    if let Ok(entries) = std::fs::read_dir("/dev/shm") {
        for e in entries.flatten() {
            if e.file_name().to_string_lossy().starts_with(prefix) {
                let _ = std::fs::remove_file(e.path());
            }
        }
    }
}

#[test]
fn pose_watch_prints_status_and_lines_as_json() {
    let prefix = format!("pw{}_", std::process::id());
    let mut cfg = iceoryx2::config::Config::default();
    cfg.global.prefix = FileName::new(prefix.as_bytes()).unwrap();
    let node = NodeBuilder::new()
        .config(&cfg)
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<ipc::Service>()
        .unwrap();
    let status = shm_types::open::status(&node, Default::default()).unwrap();
    let status_pub = status.publisher_builder().create().unwrap();
    let lines = shm_types::open::scan_lines(&node, Default::default()).unwrap();
    let lines_pub = lines
        .publisher_builder()
        .initial_max_slice_len(600)
        .create()
        .unwrap();

    let watch = |what: &str| {
        Command::new(env!("CARGO_BIN_EXE_pose-watch"))
            .args([
                what,
                "--json",
                "--count",
                "2",
                "--timeout",
                "20",
                "--prefix",
                &prefix,
            ])
            .stdout(Stdio::piped())
            .spawn()
            .unwrap()
    };
    let status_watch = watch("status");
    let lines_watch = watch("lines");
    let until = Instant::now() + Duration::from_secs(20);
    let mut seq = 0u64;
    while Instant::now() < until {
        let mut s = DaemonStatus {
            state: daemon_state::STREAMING,
            scans: 42,
            reconnects: 1,
            ..DaemonStatus::default()
        };
        s.set_error("connection lost");
        status_pub.send_copy(s).unwrap();
        let mut sample = lines_pub.loan_slice_uninit(541).unwrap();
        *sample.user_header_mut() = ScanLineHeader {
            sequence: seq,
            scan_counter: 7,
            beam_count: 541,
            echo_count: 1,
            sweep_id: 3,
            tilt_first_rad: 0.1,
            ..Default::default()
        };
        sample
            .write_from_fn(|i| Beam {
                range_m: if i % 2 == 0 { 5.0 } else { 0.0 },
                ..Default::default()
            })
            .send()
            .unwrap();
        seq += 1;
        std::thread::sleep(Duration::from_millis(50));
        if seq > 60 {
            break;
        }
    }
    let out = status_watch.wait_with_output().unwrap();
    assert_eq!(out.status.code(), Some(0));
    let first: serde_json::Value =
        serde_json::from_str(String::from_utf8_lossy(&out.stdout).lines().next().unwrap()).unwrap();
    assert_eq!(first["state"], "streaming");
    assert_eq!(first["scans"], 42);
    assert_eq!(first["last_error"], "connection lost");
    let out = lines_watch.wait_with_output().unwrap();
    assert_eq!(out.status.code(), Some(0));
    let l: Vec<serde_json::Value> = String::from_utf8_lossy(&out.stdout)
        .lines()
        .map(|x| serde_json::from_str(x).unwrap())
        .collect();
    assert_eq!(l.len(), 2);
    assert_eq!(l[0]["beams"], 541);
    assert_eq!(l[0]["hits"], 271);
    assert_eq!(l[0]["sweep_id"], 3);
    assert!((l[0]["tilt_first_deg"].as_f64().unwrap() - 5.72958).abs() < 1e-3);
    assert_eq!(
        l[1]["sequence"].as_u64().unwrap(),
        l[0]["sequence"].as_u64().unwrap() + 1
    );
    drop((lines_pub, status_pub, lines, status, node));
    cleanup(&prefix);
}

#[test]
fn pose_watch_times_out_with_exit_3() {
    let prefix = format!("pwnone{}_", std::process::id());
    let out = Command::new(env!("CARGO_BIN_EXE_pose-watch"))
        .args([
            "candidates",
            "--count",
            "1",
            "--timeout",
            "0.5",
            "--prefix",
            &prefix,
        ])
        .output()
        .unwrap();
    cleanup(&prefix);
    assert_eq!(out.status.code(), Some(3));
    let out = Command::new(env!("CARGO_BIN_EXE_pose-watch"))
        .arg("nonsense")
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
}
