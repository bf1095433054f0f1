//! The fuzz corpora (`fuzz/corpus/<target>/`) replayed through the fuzz targets' entry points, so
//! `cargo test` on stable checks every input the fuzzers kept, and the tool that writes the seeds.
//!
//! Seeds are made from our own encoders and sick-sim (never copied from the shared recordings):
//! `cargo test -p pilepose-tools --test fuzz_corpus -- --ignored write_seeds` rewrites them.

use driver_sick::{
    Answer, CompactLayer, CompactModule, CompactTelegram, Dialect, EncoderDatagram, Request,
    ScanConfig, ScanDataConfig, Sector, Telegram,
};
use pilepose_sim::device::DeviceModel;
use pilepose_sim::scanner::{ScanGenerator, ScanSettings, ScanStamp, ScannerConfig};
use pilepose_sim::scene::Scene;
use std::path::PathBuf;

fn corpus(target: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../fuzz/corpus")
        .join(target)
}

/// Every file of a target's corpus through `f`; returns how many there were.
fn replay(target: &str, f: fn(&[u8])) -> usize {
    let mut n = 0;
    for entry in std::fs::read_dir(corpus(target)).expect("corpus folder") {
        let path = entry.expect("entry").path();
        let data = std::fs::read(&path).expect("read seed");
        let name = path.display().to_string();
        let result = std::panic::catch_unwind(|| f(&data));
        assert!(result.is_ok(), "{name} breaks the invariant");
        n += 1;
    }
    n
}

#[test]
fn every_corpus_passes_its_targets_invariants() {
    use driver_sick::fuzzing as d;
    for (target, f, at_least) in [
        ("stream", d::exercise_stream as fn(&[u8]), 6),
        ("cola_a", d::exercise_cola_a, 8),
        ("cola_b", d::exercise_cola_b, 8),
        ("compact", d::exercise_compact, 3),
        ("encoder_datagram", d::exercise_encoder_datagram, 3),
        ("config", pilepose_config::fuzzing::exercise_config, 5),
        ("cloud", pilepose_tools::fuzzing::exercise_cloud, 5),
    ] {
        let n = replay(target, f);
        assert!(
            n >= at_least,
            "{target}: {n} inputs, expected at least {at_least}"
        );
    }
}

#[test]
fn the_seeds_reach_past_the_checksums_into_the_decoders() {
    use driver_sick::frame::{decode_all, encode_cola_a, encode_cola_b};
    // The seeds write_seeds made (the fuzzers' finds and regressions are only replayed above).
    let seeds = |target: &str| -> Vec<Vec<u8>> {
        std::fs::read_dir(corpus(target))
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| {
                let name = p.file_name().unwrap().to_string_lossy();
                name.len() < 40 && !name.starts_with("regression")
            })
            .map(|p| std::fs::read(p).unwrap())
            .collect()
    };
    for (target, framing) in [
        ("cola_b", encode_cola_b as fn(&[u8]) -> Vec<u8>),
        ("cola_a", encode_cola_a),
    ] {
        for seed in seeds(target) {
            let frames = decode_all(&framing(&seed));
            let t = Telegram::decode(frames[0].as_ref().expect("a frame")).expect("a telegram");
            assert_eq!(
                t.encode_payload(),
                seed,
                "{target}: a seed is its own encoding"
            );
        }
    }
    for seed in seeds("compact") {
        let again = match driver_sick::CompactMessage::decode(&seed).unwrap() {
            driver_sick::CompactMessage::Scan(t) => t.encode().unwrap(),
            driver_sick::CompactMessage::Imu(i) => i.encode(),
        };
        assert_eq!(again, seed);
    }
    for seed in seeds("encoder_datagram") {
        assert!(EncoderDatagram::decode(&seed).is_ok());
    }
    let configs = seeds("config");
    let loaded = configs
        .iter()
        .filter(|c| pilepose_config::load_str(std::str::from_utf8(c).unwrap(), "seed").is_ok())
        .count();
    assert_eq!(
        loaded,
        configs.len() - 1,
        "all but the one invalid seed load"
    );
    for seed in seeds("cloud") {
        let name = ["s.ply", "s.pcd", "s.xyz"][usize::from(seed[0] % 3)];
        let points = pilepose_tools::cloudfile::parse(&seed[1..], name).expect("a cloud");
        assert_eq!(points.len(), 40, "{name}");
    }
}

fn scan(device: &str, content: ScanDataConfig) -> driver_sick::ScanData {
    let model = DeviceModel::parse(device).unwrap();
    let mut settings = ScanSettings::defaults(&model);
    settings.content = content;
    // Fewer beams keep the seeds small; the telegram layout is the device's.
    settings.start = 0;
    settings.stop = 100_000;
    let mut g = ScanGenerator::new(
        model,
        &Scene::builtin("cone").unwrap(),
        ScannerConfig::default(),
        7,
    );
    g.scan(0.3, &settings, ScanStamp::default()).0
}

fn telegrams() -> Vec<(&'static str, Telegram)> {
    let b = Dialect::B;
    let with_rssi = ScanDataConfig {
        remission: true,
        encoder: [1, 0],
        ..ScanDataConfig::default()
    };
    let mut out = vec![
        (
            "scan_lms111",
            Telegram::scan_event(b, scan("lms111", ScanDataConfig::default())),
        ),
        (
            "scan_lms511_rssi_encoder",
            Telegram::scan_event(b, scan("lms511", with_rssi)),
        ),
        (
            "scan_tim781",
            Telegram::scan_event(b, scan("tim781", ScanDataConfig::default())),
        ),
        (
            "login",
            Telegram::request(
                b,
                Request::SetAccessMode {
                    level: 3,
                    password_hash: 0xF472_4744,
                },
            ),
        ),
        (
            "set_scan_config",
            Telegram::request(
                b,
                Request::SetScanConfig(ScanConfig {
                    frequency: 5000,
                    sectors: vec![Sector {
                        resolution: 5000,
                        start: -450_000,
                        stop: 2_250_000,
                    }],
                }),
            ),
        ),
        (
            "scan_data_config",
            Telegram::request(b, Request::WriteScanDataConfig(ScanDataConfig::default())),
        ),
        (
            "subscribe",
            Telegram::request(
                b,
                Request::Subscribe {
                    event: "LMDscandata".into(),
                    on: true,
                },
            ),
        ),
        (
            "read",
            Telegram::request(b, Request::Read("SCdevicestate".into())),
        ),
        (
            "device_ident",
            Telegram::answer(
                b,
                Answer::DeviceIdent {
                    name: b"LMS1xx".to_vec(),
                    version: b"V1.80".to_vec(),
                },
            ),
        ),
        ("sfa", Telegram::answer(b, Answer::Error { code: 3 })),
        (
            "write_ack",
            Telegram::answer(b, Answer::WriteAck("LMPoutputRange".into())),
        ),
    ];
    let a: Vec<(&'static str, Telegram)> = out
        .iter()
        .map(|(n, t)| {
            let mut t = t.clone();
            t.dialect = Dialect::A;
            (*n, t)
        })
        .collect();
    out.extend(a);
    out
}

fn compact_seed(modules: usize, beams: usize) -> Vec<u8> {
    let layer = |l: usize| CompactLayer {
        timestamp_start_us: 1000 + l as u64,
        timestamp_stop_us: 2000 + l as u64,
        phi: 0.1 * l as f32,
        theta_start: -1.0,
        theta_stop: 1.0,
        distances: vec![(0..beams).map(|b| (1000 + b) as f32).collect()],
        rssi: vec![(0..beams).map(|b| b as u16).collect()],
        theta: (0..beams)
            .map(|b| ((16384 + 10 * b) as f32 - 16384.0) / 5215.0)
            .collect(),
        properties: (0..beams).map(|b| b as u8).collect(),
    };
    CompactTelegram {
        command_id: 1,
        telegram_counter: 42,
        timestamp_transmit_us: 1_700_000_000_000_000,
        version: 4,
        modules: (0..modules)
            .map(|m| CompactModule {
                segment_counter: m as u64,
                frame_number: 9,
                sender_id: 7,
                beam_count: beams as u32,
                echo_count: 1,
                distance_scale: 1.0,
                availability: 1,
                echo_content: 3,
                beam_content: 3,
                reserved: 0,
                layers: (0..2).map(layer).collect(),
            })
            .collect(),
    }
    .encode()
    .unwrap()
}

fn cloud_seeds() -> Vec<(&'static str, Vec<u8>)> {
    let pts: Vec<[f64; 3]> = (0..40)
        .map(|i| {
            let a = i as f64 * 0.3;
            [10.0 + a.cos(), a.sin(), 0.1 * i as f64]
        })
        .collect();
    let mut ascii = format!(
        "ply\nformat ascii 1.0\nelement vertex {}\nproperty float x\nproperty float y\nproperty float z\nend_header\n",
        pts.len()
    );
    let mut le = format!(
        "ply\nformat binary_little_endian 1.0\ncomment pilepose\nelement vertex {}\nproperty double x\nproperty double y\nproperty double z\nproperty uchar label\nend_header\n",
        pts.len()
    )
    .into_bytes();
    let mut be = format!(
        "ply\nformat binary_big_endian 1.0\nelement vertex {}\nproperty float x\nproperty float y\nproperty float z\nend_header\n",
        pts.len()
    )
    .into_bytes();
    let mut pcd_a = format!(
        "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH {n}\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS {n}\nDATA ascii\n",
        n = pts.len()
    );
    let mut pcd_b = format!(
        "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH {n}\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS {n}\nDATA binary\n",
        n = pts.len()
    )
    .into_bytes();
    let mut xyz = String::new();
    for p in &pts {
        ascii.push_str(&format!("{} {} {}\n", p[0], p[1], p[2]));
        pcd_a.push_str(&format!("{} {} {}\n", p[0], p[1], p[2]));
        xyz.push_str(&format!("{},{},{}\n", p[0], p[1], p[2]));
        for v in p {
            le.extend_from_slice(&v.to_le_bytes());
            be.extend_from_slice(&(*v as f32).to_be_bytes());
            pcd_b.extend_from_slice(&(*v as f32).to_le_bytes());
        }
        le.push(2);
    }
    // The first byte picks the reader: 0 PLY, 1 PCD, 2 XYZ.
    let tag = |t: u8, b: Vec<u8>| [vec![t], b].concat();
    vec![
        ("ply_ascii", tag(0, ascii.into_bytes())),
        ("ply_binary_le", tag(0, le)),
        ("ply_binary_be", tag(0, be)),
        ("pcd_ascii", tag(1, pcd_a.into_bytes())),
        ("pcd_binary", tag(1, pcd_b)),
        ("xyz", tag(2, xyz.into_bytes())),
    ]
}

#[test]
#[ignore = "writes the seed corpora into fuzz/corpus; run by hand"]
fn write_seeds() {
    let write = |target: &str, name: &str, bytes: &[u8]| {
        let dir = corpus(target);
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join(name), bytes).unwrap();
    };
    for (name, t) in telegrams() {
        let payload = t.encode_payload();
        match t.dialect {
            Dialect::B => write("cola_b", name, &payload),
            Dialect::A => write("cola_a", name, &payload),
        }
    }
    write("compact", "one_module", &compact_seed(1, 5));
    write("compact", "three_modules", &compact_seed(3, 2));
    write("compact", "empty_module", &compact_seed(1, 0));
    write(
        "compact",
        "imu",
        &driver_sick::CompactImu {
            version: 1,
            acceleration: [0.1, -0.2, 9.81],
            angular_rate: [0.001, -0.002, 0.5],
            orientation_wxyz: [0.9998, 0.01, -0.01, 0.0150],
            timestamp_transmit_us: 1_714_564_800_123_456,
        }
        .encode(),
    );
    for (i, d) in [
        (0u16, 0u32, 0u32, 0i32),
        (65535, u32::MAX, 4_294_967_295, -1200),
        (7, 1_000_000, 0x12340, 1000),
    ]
    .iter()
    .enumerate()
    {
        let bytes = EncoderDatagram {
            flags: (i % 2) as u8,
            sequence: d.0,
            device_time_us: d.1,
            position: d.2,
            speed: d.3,
        }
        .encode();
        write("encoder_datagram", &format!("datagram_{i}"), &bytes);
    }
    write(
        "config",
        "example",
        include_bytes!("../../config/example.toml"),
    );
    write(
        "config",
        "minimal",
        b"[lidar]\naddress = \"192.168.0.1:2112\"\n",
    );
    write(
        "config",
        "udp_tilt",
        b"[tilt]\nsource = \"udp\"\nudp-listen = \"127.0.0.1:5600\"\nudp-source = \"192.168.0.2\"\n",
    );
    write(
        "config",
        "scorer",
        b"[scorer]\ntop-k = 3\n[scorer.ranking.weights]\nB = 0.5\nD = 1.0\n[mount]\ntilt-axis-quaternion = [0.0, 0.0, 0.0, 1.0]\n",
    );
    write(
        "config",
        "invalid",
        b"[lidar]\naddress = \"nope\"\n[tilt]\nticks-per-rad = -1.0\n[scorer]\ntop-k = 40\n",
    );
    for (name, bytes) in cloud_seeds() {
        write("cloud", name, &bytes);
    }
}
