//! telegram-dump as a user runs it: real recordings, JSON contract, summary, damage, exit codes.

use pilepose_tests::recording;
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn dump(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_telegram-dump"))
        .args(args)
        .output()
        .expect("run telegram-dump")
}

fn json_lines(out: &Output) -> Vec<Value> {
    String::from_utf8_lossy(&out.stdout)
        .lines()
        .map(|l| serde_json::from_str(l).expect("one JSON object per line"))
        .collect()
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("pilepose-cli-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    dir
}

fn path(p: &Path) -> &str {
    p.to_str().expect("utf-8 path")
}

#[test]
fn json_contract_for_an_lms111_scan() {
    let Some(f) = recording("sick_scan_xd__20210302_lms111.pcapng.json") else {
        return;
    };
    let out = dump(&["--json", path(&f)]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let lines = json_lines(&out);
    let scans: Vec<&Value> = lines
        .iter()
        .filter(|o| o["command"] == "LMDscandata" && o["type"] == "sSN")
        .collect();
    assert_eq!(
        scans.len(),
        172,
        "175 scans less 3 retransmitted duplicates"
    );
    let s = scans[0];
    assert_eq!(s["dialect"], "B");
    assert_eq!(s["type"], "sSN");
    assert_eq!(s["direction"], "event");
    assert_eq!(s["serial"], 18_090_362);
    assert_eq!(s["device_status"], serde_json::json!([1, 0]));
    assert_eq!(s["scan_frequency_hz"], 50.0);
    assert_eq!(s["measurement_frequency_hz"], 36000.0);
    assert_eq!(s["channels_16bit"][0]["content"], "DIST1");
    assert_eq!(s["channels_16bit"][0]["start_angle_deg"], -45.0);
    assert_eq!(s["channels_16bit"][0]["step_deg"], 0.5);
    assert_eq!(
        s["channels_16bit"][0]["values"].as_array().map(Vec::len),
        Some(541)
    );
    assert_eq!(s["timestamp"]["year"], 1970);
    let login = &lines[0];
    assert_eq!(
        (login["type"].as_str(), login["command"].as_str()),
        (Some("sMN"), Some("SetAccessMode"))
    );
    assert_eq!(login["direction"], "request");
    assert_eq!(login["password_hash"], "F4724744");
}

#[test]
fn sfa_errors_carry_code_and_name() {
    let Some(f) = recording("sick_scan_xd__20210722_mrs1104.pcapng.json") else {
        return;
    };
    let out = dump(&["--json", path(&f)]);
    let errors: Vec<(u64, String)> = json_lines(&out)
        .iter()
        .filter(|o| o["type"] == "sFA")
        .map(|o| {
            (
                o["error_code"].as_u64().unwrap_or(99),
                o["error_name"].as_str().unwrap_or("").to_owned(),
            )
        })
        .collect();
    assert_eq!(
        errors,
        [
            (4, "Sopas_Error_LOCALCONDITIONFAILED".to_owned()),
            (15, "Sopas_Error_EVENTREG_UNKNOWNINDEX".to_owned())
        ]
    );
}

#[test]
fn summary_counts_commands_and_duplicates() {
    let Some(f) = recording("sick_scan_xd__20210302_lms111.pcapng.json") else {
        return;
    };
    let out = dump(&["--json", "--summary", path(&f)]);
    let lines = json_lines(&out);
    assert_eq!(lines.len(), 1, "only the summary");
    let s = &lines[0];
    assert_eq!(s["per_command"]["sSN LMDscandata"], 172);
    assert_eq!(s["duplicates"], 3);
    assert_eq!(s["checksum_errors"], 0);
    assert_eq!(s["scan_counter_gaps"], 0);
}

#[test]
fn compact_udp_json_decodes_with_counters() {
    let Some(f) = recording("sick_scan_xd__picoscan_compact_udp.json") else {
        return;
    };
    let out = dump(&["--json", path(&f)]);
    assert_eq!(out.status.code(), Some(0));
    let lines = json_lines(&out);
    assert_eq!(lines.len(), 96);
    let counters: Vec<u64> = lines
        .iter()
        .map(|o| o["telegram_counter"].as_u64().unwrap_or(0))
        .collect();
    assert!(
        counters.windows(2).all(|w| w[1] == w[0] + 1),
        "consecutive telegram counters"
    );
    let m = &lines[0]["modules"][0];
    assert_eq!(m["beam_count"], 240);
    assert_eq!(m["echo_count"], 3);
}

/// A multiScan/picoScan IMU telegram (command id 2) written byte by byte from SICK's layout:
/// magic, id, version 1, acceleration, angular rate, orientation w x y z, transmit time, and the
/// CRC-32 over the 60 bytes before it. Not made by our encoder.
fn imu_telegram(k: u32) -> Vec<u8> {
    let mut b = vec![2, 2, 2, 2, 2, 0, 0, 0, 1, 0, 0, 0];
    let f = |v: f32| v.to_le_bytes();
    for v in [
        0.01 * k as f32,
        -0.02,
        9.81,
        0.0,
        0.001,
        0.25,
        1.0,
        0.0,
        0.0,
        0.0,
    ] {
        b.extend_from_slice(&f(v));
    }
    b.extend_from_slice(&(1_694_442_673_399_117u64 + u64::from(k) * 10_000).to_le_bytes());
    let crc = crc32fast::hash(&b);
    b.extend_from_slice(&crc.to_le_bytes());
    b
}

#[test]
fn a_multiscan_stream_of_scans_and_imu_telegrams_decodes_with_no_errors() {
    let Some(f) = recording("sick_scan_xd__picoscan_compact_udp.json") else {
        return;
    };
    // The real picoScan datagrams (three IP fragments a scan), an IMU datagram after each scan.
    let text = std::fs::read_to_string(&f).expect("read");
    let entries: Vec<Value> = serde_json::from_str(&text).expect("a JSON list");
    let mut mixed = Vec::new();
    for (i, e) in entries.iter().enumerate() {
        mixed.push(e.clone());
        if i % 3 == 2 {
            let ts = e[0].as_f64().unwrap() + 0.001;
            let hex: String = imu_telegram(i as u32 / 3)
                .iter()
                .map(|b| format!("{b:02x}"))
                .collect();
            mixed.push(serde_json::json!([ts, hex]));
        }
    }
    let dir = scratch("multiscan");
    let file = dir.join("scans_and_imu.json");
    std::fs::write(&file, serde_json::to_string(&mixed).unwrap()).unwrap();
    let out = dump(&["--json", path(&file)]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let lines = json_lines(&out);
    let imu: Vec<&Value> = lines.iter().filter(|o| o["command"] == "imu").collect();
    let scans = lines.iter().filter(|o| o["command"] == "scan").count();
    assert_eq!((scans, imu.len()), (96, 96));
    assert_eq!(imu[3]["version"], 1);
    let floats = |k: &str| -> Vec<f64> {
        imu[3][k]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect()
    };
    for (k, want) in [
        ("acceleration_mps2", vec![0.03, -0.02, 9.81]),
        ("angular_rate_radps", vec![0.0, 0.001, 0.25]),
        ("orientation_wxyz", vec![1.0, 0.0, 0.0, 0.0]),
    ] {
        let got = floats(k);
        assert_eq!(got.len(), want.len(), "{k}");
        assert!(
            got.iter().zip(&want).all(|(a, b)| (a - b).abs() < 1e-6),
            "{k}: {got:?} against {want:?}"
        );
    }
    assert_eq!(imu[3]["timestamp_transmit_us"], 1_694_442_673_429_117u64);
    let out = dump(&["--json", "--summary", path(&file)]);
    let s = &json_lines(&out)[0];
    assert_eq!(s["per_command"]["compact"], 96);
    assert_eq!(s["per_command"]["compact IMU"], 96);
    for k in [
        "checksum_errors",
        "length_errors",
        "resyncs",
        "decode_errors",
        "truncated",
    ] {
        assert_eq!(s[k], 0, "{k}: {s}");
    }
    // As one byte stream (a recording of the UDP payloads back to back), the same.
    let mut stream = Vec::new();
    for e in &mixed {
        let hex = e[1].as_str().unwrap();
        stream.extend(
            (0..hex.len())
                .step_by(2)
                .map(|i| u8::from_str_radix(&hex[i..i + 2], 16).unwrap()),
        );
    }
    let raw = dir.join("scans_and_imu.raw");
    std::fs::write(&raw, stream).unwrap();
    let out = dump(&["--json", "--summary", path(&raw)]);
    assert_eq!(out.status.code(), Some(0));
    let s = &json_lines(&out)[0];
    assert_eq!(s["per_command"]["compact IMU"], 96, "{s}");
    assert_eq!(
        (s["checksum_errors"].as_u64(), s["resyncs"].as_u64()),
        (Some(0), Some(0)),
        "{s}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn damage_costs_only_the_damaged_frames_and_names_the_offset() {
    let Some(f) = recording("SYNTHETIC_lms111_encoder_colab.stream") else {
        return;
    };
    let good = std::fs::read(f).expect("read");
    // Frames are laid back to back; damage the checksum of the second frame and put garbage after the third.
    let frames = driver_sick::frame::decode_all(&good);
    let lens: Vec<usize> = frames
        .iter()
        .map(|f| f.as_ref().expect("clean input").wire_len)
        .collect();
    let mut bad = good.clone();
    let second_end = lens[0] + lens[1];
    bad[second_end - 1] ^= 0x55;
    let third_end = second_end + lens[2];
    bad.splice(third_end..third_end, b"garbage!".iter().copied());
    bad.extend_from_slice(&good[..100]); // a truncated frame at the end
    let dir = scratch("damage");
    let file = dir.join("damaged.colab");
    std::fs::write(&file, &bad).expect("write");
    let out = dump(&["--json", path(&file)]);
    assert_eq!(out.status.code(), Some(1));
    let positions: Vec<u64> = json_lines(&out)
        .iter()
        .map(|o| o["encoders"][0]["position"].as_u64().unwrap_or(0))
        .collect();
    assert_eq!(
        positions,
        [0x12340, 0x12340 + 74, 0x12340 + 111, 0x12340 + 148]
    );
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains(&format!("CoLa B frame at byte offset {}", lens[0])),
        "{err}"
    );
    assert!(
        err.contains(&format!(
            "8 bytes outside any frame at byte offset {third_end}"
        )),
        "{err}"
    );
    assert!(err.contains("truncated after 100 bytes"), "{err}");
    assert!(err.contains(path(&file)), "names the file: {err}");
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn missing_file_and_bad_usage_exit_2() {
    let out = dump(&["/nonexistent/capture.pcapng"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("/nonexistent/capture.pcapng: cannot read")
    );
    assert_eq!(dump(&[]).status.code(), Some(2));
    assert_eq!(dump(&["--dialect", "C", "x"]).status.code(), Some(2));
    // Live-only options on files alone: a usage error, not options dropped without a word.
    for (args, says) in [
        (
            vec!["--count", "3", "x.pcapng"],
            "--count applies to live inputs",
        ),
        (
            vec!["--password", "F4724744", "x.pcapng"],
            "--password applies to a tcp://",
        ),
        (
            vec!["--level", "3", "x.pcapng", "udp://127.0.0.1:0"],
            "--level applies to a tcp://",
        ),
    ] {
        let out = dump(&args);
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(says), "{args:?}: {err}");
    }
}

#[test]
fn help_has_examples() {
    let out = dump(&["--help"]);
    assert_eq!(out.status.code(), Some(0));
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("EXAMPLES:") && text.contains("tcp://") && text.contains("EXIT STATUS"));
}

#[test]
fn text_output_has_a_line_per_telegram_and_a_block_per_scan() {
    let Some(f) = recording("martinteuchler_LMS1xx__mrs1000_colaa_3echo.txt") else {
        return;
    };
    let out = dump(&[path(&f)]);
    let text = String::from_utf8_lossy(&out.stdout);
    let first = text.lines().next().unwrap_or("");
    assert!(
        first.contains("A sSN LMDscandata") && first.contains("1101 beams 3 echo(es)"),
        "{first}"
    );
    assert!(text.contains("DIST2") && text.contains("RSSI3"), "{text}");
}

#[test]
fn live_tcp_streams_from_a_device_until_count() {
    let dev = pilepose_tests::FakeDevice::start(
        pilepose_tests::lms111_template(),
        std::time::Duration::from_millis(5),
        pilepose_tests::Faults::default(),
    );
    let url = format!("tcp://{}", dev.addr);
    let out = dump(&["--json", "--count", "12", "--timeout", "20", &url]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let lines = json_lines(&out);
    let scans: Vec<&Value> = lines
        .iter()
        .filter(|o| o["command"] == "LMDscandata" && o["type"] == "sSN")
        .collect();
    assert_eq!(scans.len(), 12);
    assert!(
        lines
            .iter()
            .any(|o| o["command"] == "SetAccessMode" && o["granted"] == true)
    );
}
