//! sick-sim end to end: the driver session streams from it for every device model in both dialects, the
//! encoder gives the tilt back, the rebuilt cloud lies on the scene, and every fault is ridden through.

use driver_sick::session::{Session, SessionConfig, SessionCounters, SessionEvent, StampedScan};
use driver_sick::{Dialect, ScanDataConfig, ScanOrder};
use pilepose_tools::sim::device::DeviceModel;
use pilepose_tools::sim::scanner::ScannerConfig;
use pilepose_tools::sim::scene::Scene;
use pilepose_tools::sim::server::{self, Faults, SimConfig, SimHandle};
use std::net::SocketAddr;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

fn sim(device: &str, scene: &str, tweak: impl FnOnce(&mut SimConfig)) -> SimHandle {
    let mut cfg = SimConfig::new(
        DeviceModel::parse(device).expect("model"),
        Scene::load(scene).expect("scene"),
    );
    cfg.listen = SocketAddr::from(([127, 0, 0, 1], 0));
    tweak(&mut cfg);
    server::start(cfg).expect("start sick-sim")
}

fn session_config(sim: &SimHandle) -> SessionConfig {
    let mut cfg = SessionConfig::new(sim.addr.to_string());
    cfg.request_timeout = Duration::from_secs(2);
    cfg.dialect_probe_timeout = Duration::from_millis(300);
    cfg.watchdog_min = Duration::from_millis(300);
    cfg.first_scan_timeout = Duration::from_secs(3);
    cfg.backoff_initial = Duration::from_millis(50);
    cfg.backoff_max = Duration::from_millis(300);
    cfg
}

/// Streams until `want` scans or a deadline (so a bug cannot hang CI).
fn stream(cfg: SessionConfig, want: usize) -> (Vec<StampedScan>, SessionCounters) {
    let stop = AtomicBool::new(false);
    let mut scans = Vec::new();
    let mut session = Session::new(cfg);
    let deadline = Instant::now() + Duration::from_secs(40);
    session.run(&stop, &mut |event, _| {
        if let SessionEvent::Scan(s) = event {
            scans.push((*s).clone());
        }
        if scans.len() >= want || Instant::now() > deadline {
            stop.store(true, Ordering::SeqCst);
        }
    });
    (scans, session.counters())
}

fn counter_steps(scans: &[StampedScan]) -> Vec<u16> {
    scans
        .windows(2)
        .map(|w| w[1].scan.scan_counter.wrapping_sub(w[0].scan.scan_counter))
        .collect()
}

#[test]
fn session_streams_from_every_model_in_both_dialects() {
    for (device, beams, freq) in [
        ("lms111", 541, 5000),
        ("lms511", 1141, 2500),
        ("tim781", 811, 1500),
    ] {
        for dialect in [Dialect::A, Dialect::B] {
            let s = sim(device, "builtin:twin-cones", |c| c.virtual_clock = true);
            let mut cfg = session_config(&s);
            cfg.dialect = Some(dialect);
            if device == "tim781" {
                cfg.password_hash = driver_sick::request::HASH_AUTHORIZED_CLIENT_SAFETY;
            }
            let (scans, counters) = stream(cfg, 12);
            assert_eq!(scans.len(), 12, "{device} {dialect:?}");
            assert!(scans.iter().all(|x| x.dialect == dialect));
            assert_eq!(scans[0].scan.beam_count(), beams, "{device}");
            assert_eq!(scans[0].scan.scan_frequency, freq, "{device}");
            assert!(
                counter_steps(&scans).iter().all(|&d| d == 1),
                "{device}: in order, none lost"
            );
            assert_eq!((counters.reconnects, counters.checksum_errors), (0, 0));
            let version = if device == "lms511" { 0 } else { 1 };
            assert_eq!(scans[0].scan.version, version);
            if device == "lms511" {
                assert_eq!(
                    scans[0].scan.channels_8bit[0].content.label(),
                    "RSSI1",
                    "LMS511 RSSI is 8-bit"
                );
            }
            if device == "tim781" {
                assert_eq!(
                    scans[0].scan.channels_16bit[1].content.label(),
                    "RSSI1",
                    "TiM RSSI is 16-bit"
                );
            }
        }
    }
}

#[test]
fn detection_and_real_time_streaming_at_the_device_rate() {
    let s = sim("lms111", "builtin:twin-cones", |_| {});
    let (scans, _) = stream(session_config(&s), 50);
    assert_eq!(scans.len(), 50);
    assert_eq!(scans[0].dialect, Dialect::B, "detected CoLa B");
    // 50 scans at 50 Hz is one second of device time (this is a sanity bound, not a timing test).
    let dt = scans[49].timing.device_start_us - scans[0].timing.device_start_us;
    assert_eq!(dt, 49 * 20_000);
    // Real time: no scan is made before its time on the device's clock (the sim's time since
    // power-on), which a virtual clock would outrun. Load can only make the clock run further.
    let last_start_s = scans[49].timing.device_start_us as f64 / 1e6;
    assert!(
        s.sim_time() >= last_start_s,
        "scan at {last_start_s} s made at sim time {} s",
        s.sim_time()
    );
}

/// Sim seconds of a device µs stamp, inverting the simulator's clock (start, drift).
fn sim_seconds(us: u64, start: u32, drift_ppm: f64) -> f64 {
    (us as f64 - f64::from(start)) / 1e6 / (1.0 + drift_ppm * 1e-6)
}

#[test]
fn encoder_block_gives_the_tilt_back_to_one_tick_across_the_clock_wrap() {
    let start = u32::MAX - 300_000; // the µs counter wraps 0.3 s in
    let drift = 40.0;
    let scanner = ScannerConfig {
        ticks_per_rad: 20_000.0,
        encoder_direction: -1,
        ..ScannerConfig::default()
    };
    let sc = scanner.clone();
    let s = sim("lms111", "builtin:cone", move |c| {
        c.virtual_clock = true;
        c.clock_start_us = start;
        c.clock_drift_ppm = drift;
        c.scanner = sc;
    });
    let mut cfg = session_config(&s);
    cfg.scan_data_config = Some(ScanDataConfig {
        encoder: [1, 0],
        ..ScanDataConfig::default()
    });
    let (scans, _) = stream(cfg, 60);
    assert_eq!(scans.len(), 60);
    assert!(
        scans
            .iter()
            .any(|x| x.scan.time_since_startup_us < 1_000_000),
        "crossed the wrap"
    );
    let tick = 1.0 / scanner.ticks_per_rad;
    for x in &scans {
        let t = sim_seconds(x.timing.device_start_us, start, drift);
        let truth = scanner.tilt_at(t);
        let from_encoder = scanner.tilt_for(x.scan.encoders[0].position);
        assert!(
            (truth - from_encoder).abs() <= tick,
            "tilt {truth} vs encoder {from_encoder}"
        );
    }
}

#[test]
fn cloud_rebuilt_from_telegrams_and_encoder_lies_on_the_scene() {
    let scanner = ScannerConfig {
        noise_m: 0.01,
        ..ScannerConfig::default()
    };
    let sc = scanner.clone();
    let s = sim("lms111", "builtin:cone", move |c| {
        c.virtual_clock = true;
        c.scanner = sc;
    });
    let mut cfg = session_config(&s);
    cfg.scan_data_config = Some(ScanDataConfig {
        encoder: [1, 0],
        ..ScanDataConfig::default()
    });
    let (scans, _) = stream(cfg, 120);
    let scene = Scene::builtin("cone").unwrap();
    let mut residuals = Vec::new();
    for w in scans.windows(2) {
        let (a, b) = (&w[0], &w[1]);
        // Tilt per beam: the encoder at this scan's start and the next's, interpolated in device time.
        let (ta, tb) = (
            scanner.tilt_for(a.scan.encoders[0].position),
            scanner.tilt_for(b.scan.encoders[0].position),
        );
        let span = (b.timing.device_start_us - a.timing.device_start_us) as f64;
        let d = a.scan.dist1().unwrap();
        let beam_us = 1e6 / a.scan.shot_rate_hz();
        for (i, &mm) in d.values.iter().enumerate() {
            if mm == 0 {
                continue;
            }
            let f = i as f64 * beam_us / span;
            let tilt = ta + (tb - ta) * f;
            let theta = (d.start_angle_deg() + i as f64 * d.step_deg() - 90.0).to_radians();
            let p = scanner.point(theta, tilt, f64::from(mm) / 1000.0);
            residuals.push((p.z - scene.pile_height_at(p.truncate())).abs());
        }
    }
    residuals.sort_by(f64::total_cmp);
    let n = residuals.len();
    assert!(n > 20_000, "{n} points");
    let median = residuals[n / 2];
    let p99 = residuals[n * 99 / 100];
    eprintln!("cloud: {n} points, median |dz| {median:.4} m, p99 {p99:.4} m");
    // 1 cm range noise shows up vertically scaled by the beam's elevation; near tilt reversals the
    // interpolated tilt is off a little. Per-scan instead of per-beam tilt (0.3° over a scan at 20°/s)
    // would put p99 far above this.
    assert!(median < 0.006, "median {median}");
    assert!(p99 < 0.04, "p99 {p99}");
}

#[test]
fn close_after_is_ridden_through_and_only_the_scans_made_meanwhile_are_missing() {
    let s = sim("lms111", "builtin:twin-cones", |c| {
        c.faults = Faults {
            close_after: Some(30),
            ..Faults::default()
        }
    });
    let (scans, counters) = stream(session_config(&s), 80);
    assert_eq!(scans.len(), 80);
    assert_eq!(counters.reconnects, 1);
    let steps = counter_steps(&scans);
    let lost: u64 = steps.iter().map(|&d| u64::from(d - 1)).sum();
    assert_eq!(
        counters.scans_lost, lost,
        "the driver's count of lost scans is the counter gaps"
    );
    assert_eq!(
        steps.iter().filter(|&&d| d != 1).count(),
        1,
        "one gap, at the reconnect"
    );
    assert_eq!(s.stats.faults_fired.load(Ordering::SeqCst), 1);
}

#[test]
fn silence_trips_the_watchdog_and_streaming_resumes() {
    let s = sim("lms111", "builtin:twin-cones", |c| {
        c.faults = Faults {
            silent: Some((20, Duration::from_millis(900))),
            ..Faults::default()
        }
    });
    let (scans, counters) = stream(session_config(&s), 60);
    assert_eq!(scans.len(), 60);
    assert_eq!(counters.watchdog_trips, 1, "{counters:?}");
    assert_eq!(counters.reconnects, 1);
}

#[test]
fn power_cycle_refuses_connections_and_the_device_restarts() {
    let s = sim("lms511", "builtin:twin-cones", |c| {
        c.faults = Faults {
            power_cycle: Some((15, Duration::from_millis(800))),
            ..Faults::default()
        }
    });
    let (scans, counters) = stream(session_config(&s), 40);
    assert_eq!(scans.len(), 40);
    assert!(
        counters.connect_failures >= 1,
        "connections were refused: {counters:?}"
    );
    assert_eq!(
        counters.counter_restarts, 1,
        "the device came back with fresh counters"
    );
    assert!(scans.iter().any(|x| x.order == ScanOrder::Restart));
}

#[test]
fn a_restart_with_the_counter_above_32768_is_a_restart_not_a_loss() {
    // Regression: the u16 counter alone made this restart (40 000 → 0) read as 25 536 lost scans.
    let s = sim("lms511", "builtin:twin-cones", |c| {
        c.scan_counter_start = 40_000;
        c.clock_start_us = 900_000_000; // up for 15 minutes
        c.faults = Faults {
            power_cycle: Some((15, Duration::from_millis(800))),
            ..Faults::default()
        }
    });
    let (scans, counters) = stream(session_config(&s), 40);
    assert_eq!(scans.len(), 40);
    assert_eq!(scans[0].scan.scan_counter, 40_000);
    assert_eq!(counters.counter_restarts, 1, "{counters:?}");
    assert_eq!(
        counters.scans_lost, 0,
        "a restart loses nothing: {counters:?}"
    );
    let restart = scans
        .iter()
        .position(|x| x.order == ScanOrder::Restart)
        .expect("one scan marks the restart");
    assert!(
        scans[restart].scan.scan_counter < 100,
        "{}",
        scans[restart].scan.scan_counter
    );
}

#[test]
fn fragmented_and_trickled_writes_lose_nothing() {
    for faults in [
        Faults {
            fragment: true,
            ..Faults::default()
        },
        Faults {
            trickle: Some(7),
            ..Faults::default()
        },
    ] {
        for dialect in [Dialect::A, Dialect::B] {
            let f = faults.clone();
            let s = sim("tim781", "builtin:twin-cones", move |c| {
                c.virtual_clock = true;
                c.faults = f;
            });
            let mut cfg = session_config(&s);
            cfg.dialect = Some(dialect);
            cfg.password_hash = driver_sick::request::HASH_AUTHORIZED_CLIENT_SAFETY;
            let (scans, counters) = stream(cfg, 15);
            assert_eq!(scans.len(), 15, "{faults:?} {dialect:?}");
            assert!(counter_steps(&scans).iter().all(|&d| d == 1), "{faults:?}");
            assert_eq!(
                (counters.resyncs, counters.reconnects),
                (0, 0),
                "{faults:?}"
            );
        }
    }
}

#[test]
fn corrupted_telegrams_cost_only_themselves() {
    let s = sim("lms111", "builtin:twin-cones", |c| {
        c.virtual_clock = true;
        c.faults = Faults {
            bad_checksum_every: Some(5),
            garbage_every: Some(3),
            ..Faults::default()
        };
    });
    let (scans, counters) = stream(session_config(&s), 40);
    assert_eq!(scans.len(), 40);
    let steps = counter_steps(&scans);
    // Every 5th scan is lost to its checksum, nothing else: gaps are exactly of one scan.
    assert!(steps.iter().all(|&d| d == 1 || d == 2), "{steps:?}");
    let lost = steps.iter().filter(|&&d| d == 2).count() as u64;
    assert!(lost >= 7, "{lost}");
    assert_eq!(counters.scans_lost, lost);
    assert_eq!(counters.reconnects, 0);
    // CoLa A has no checksum; its corrupted telegrams fail to decode and are skipped the same way.
    let s = sim("lms111", "builtin:twin-cones", |c| {
        c.virtual_clock = true;
        c.faults = Faults {
            bad_checksum_every: Some(4),
            ..Faults::default()
        };
    });
    let mut cfg = session_config(&s);
    cfg.dialect = Some(Dialect::A);
    let (scans, _) = stream(cfg, 20);
    assert_eq!(scans.len(), 20);
    assert!(counter_steps(&scans).iter().all(|&d| d == 1 || d == 2));
}

#[test]
fn a_wrong_length_on_a_live_stream_costs_one_scan_and_no_reconnect() {
    // Regression: a CoLa B length 40 000 too large held the stream until the watchdog reconnected.
    // Real time (not the virtual clock), so the decoder sees the bytes as a device sends them.
    for dialect in [Dialect::B, Dialect::A] {
        let s = sim("lms111", "builtin:twin-cones", |c| {
            c.faults = Faults {
                bad_length_every: Some(10),
                ..Faults::default()
            };
        });
        let mut cfg = session_config(&s);
        cfg.dialect = Some(dialect);
        let (scans, counters) = stream(cfg, 45);
        assert_eq!(scans.len(), 45);
        let steps = counter_steps(&scans);
        assert!(
            steps.iter().all(|&d| d == 1 || d == 2),
            "{dialect:?} {steps:?}"
        );
        let lost = steps.iter().filter(|&&d| d == 2).count() as u64;
        assert!(lost >= 4, "{dialect:?}: {lost} lost");
        assert_eq!(counters.scans_lost, lost);
        assert_eq!(
            (counters.reconnects, counters.watchdog_trips),
            (0, 0),
            "{dialect:?}: {counters:?}"
        );
    }
}

#[test]
fn encoder_datagrams_carry_device_time_and_tilt() {
    let rx = std::net::UdpSocket::bind("127.0.0.1:0").unwrap();
    rx.set_read_timeout(Some(Duration::from_secs(5))).unwrap();
    let target = rx.local_addr().unwrap();
    let scanner = ScannerConfig::default();
    let s = sim("lms111", "builtin:cone", move |c| {
        c.encoder_udp = Some(target);
        c.encoder_rate_hz = 500.0;
        c.clock_start_us = 1_000_000;
    });
    let mut buf = [0u8; 64];
    let mut last: Option<driver_sick::EncoderDatagram> = None;
    for _ in 0..50 {
        let n = rx.recv(&mut buf).expect("a datagram");
        let d = driver_sick::EncoderDatagram::decode(&buf[..n]).expect("valid");
        let t = (f64::from(d.device_time_us) - 1e6) / 1e6;
        assert!(
            (scanner.tilt_for(d.position) - scanner.tilt_at(t)).abs()
                <= 1.0 / scanner.ticks_per_rad
        );
        if let Some(l) = last {
            assert_eq!(d.sequence, l.sequence.wrapping_add(1));
            assert!(d.device_time_us > l.device_time_us);
        }
        last = Some(d);
    }
    drop(s);
}

#[test]
fn a_second_client_is_served_while_one_streams() {
    let s = sim("lms111", "builtin:twin-cones", |_| {});
    let (cfg1, cfg2) = (session_config(&s), session_config(&s));
    let a = std::thread::spawn(move || stream(cfg1, 30));
    // The first client streams before the second connects.
    let until = Instant::now() + Duration::from_secs(20);
    while s.stats.scans_sent.load(Ordering::SeqCst) == 0 && Instant::now() < until {
        std::thread::sleep(Duration::from_millis(5));
    }
    let (b_scans, _) = stream(cfg2, 10);
    let (a_scans, _) = a.join().unwrap();
    assert_eq!((a_scans.len(), b_scans.len()), (30, 10));
    // They share one device: the second client's scans are scans the first also got.
    let a_counters: Vec<u16> = a_scans.iter().map(|x| x.scan.scan_counter).collect();
    assert!(
        b_scans
            .iter()
            .filter(|x| a_counters.contains(&x.scan.scan_counter))
            .count()
            >= 5
    );
}

#[test]
fn replay_streams_recorded_scans() {
    let Some(rec) = pilepose_tests::recording("sick_scan_xd__20210302_lms511.pcapng.json") else {
        return;
    };
    let recorded = pilepose_tools::sim::replay::load(rec.to_str().unwrap()).unwrap();
    assert_eq!(recorded.len(), 174);
    let s = sim("lms511", "builtin:flat", move |c| {
        c.replay = Some(recorded);
        c.virtual_clock = true;
    });
    let (scans, _) = stream(session_config(&s), 20);
    assert_eq!(scans.len(), 20);
    assert_eq!(scans[0].scan.serial, 18_110_550);
    assert_eq!(scans[0].scan.channels_16bit[0].values.len(), 1141);
}

/// Replays the requests SICK's own driver sent to a real device (the recorded start-up dialogs) and
/// checks that sick-sim answers each one as that device did, byte for byte, where the device's state
/// allows (SCdevicestate is "busy" in the recordings, taken during a power-up; sick-sim is measuring).
#[test]
fn answers_the_recorded_sick_driver_start_up_like_the_real_device() {
    use driver_sick::{Direction, FrameDecoder, Telegram};
    use std::io::{Read, Write};
    for (file, device) in [
        ("sick_scan_xd__20210302_lms111.pcapng.json", "lms111"),
        ("sick_scan_xd__20210302_lms511.pcapng.json", "lms511"),
        (
            "sick_scan_xd__20210125-tim781s-scandata.pcapng.json",
            "tim781",
        ),
    ] {
        let Some(path) = pilepose_tests::recording(file) else {
            return;
        };
        let (_, cap) = pilepose_tools::capture::read(&std::fs::read(path).unwrap());
        let bytes: Vec<u8> = cap.segments.iter().flat_map(|s| s.bytes.clone()).collect();
        let telegrams: Vec<(Vec<u8>, Telegram)> = driver_sick::frame::decode_all(&bytes)
            .into_iter()
            .filter_map(Result::ok)
            .filter_map(|f| Telegram::decode(&f).ok().map(|t| (f.payload.clone(), t)))
            .collect();
        let s = sim(device, "builtin:twin-cones", |_| {});
        let mut conn = std::net::TcpStream::connect(s.addr).unwrap();
        conn.set_read_timeout(Some(Duration::from_millis(20)))
            .unwrap();
        let mut decoder = FrameDecoder::new();
        let mut compared = 0;
        for (i, (_, req)) in telegrams.iter().enumerate() {
            if req.direction() != Direction::Request || req.name == "LMDscandata" {
                continue;
            }
            // The recorded answer: the next answer with the same name (or an sFA).
            let Some((want_payload, want)) = telegrams[i + 1..].iter().find(|(_, t)| {
                t.direction() == Direction::Answer
                    && (t.name == req.name || t.kind == driver_sick::CommandType::Sfa)
            }) else {
                continue;
            };
            conn.write_all(&req.encode()).unwrap();
            let give_up = Instant::now() + Duration::from_secs(3);
            let got = loop {
                if let Some(Ok(f)) = decoder.next_frame() {
                    let t = Telegram::decode(&f).unwrap();
                    if t.direction() == Direction::Answer {
                        break (f.payload, t);
                    }
                    continue;
                }
                let mut buf = [0u8; 4096];
                match conn.read(&mut buf) {
                    Ok(n) => {
                        assert!(n > 0, "closed");
                        decoder.push(&buf[..n]);
                    }
                    // Idle line: let the decoder decide a frame it holds for lookahead.
                    Err(e)
                        if e.kind() == std::io::ErrorKind::WouldBlock
                            && Instant::now() < give_up =>
                    {
                        decoder.settle()
                    }
                    Err(e) => panic!("{file}: no answer to {} {}: {e}", req.kind, req.name),
                }
            };
            assert_eq!(
                (got.1.kind, &got.1.name),
                (want.kind, &want.name),
                "{file}: answer to {} {}",
                req.kind,
                req.name
            );
            if req.name != "SCdevicestate" {
                assert_eq!(
                    &got.0, want_payload,
                    "{file}: {} {} answered differently",
                    req.kind, req.name
                );
            }
            compared += 1;
        }
        assert!(compared >= 40, "{file}: {compared} requests compared");
    }
}

/// Sends `wire` on `conn` and returns the next telegram the device answers, within 5 s.
fn ask_raw(
    conn: &mut std::net::TcpStream,
    decoder: &mut driver_sick::FrameDecoder,
    wire: &[u8],
) -> driver_sick::Telegram {
    use std::io::{Read, Write};
    conn.write_all(wire).unwrap();
    conn.set_read_timeout(Some(Duration::from_millis(100)))
        .unwrap();
    let until = Instant::now() + Duration::from_secs(5);
    let mut buf = [0u8; 4096];
    while Instant::now() < until {
        if let Some(Ok(f)) = decoder.next_frame() {
            return driver_sick::Telegram::decode(&f).expect("the device's answer decodes");
        }
        match conn.read(&mut buf) {
            Ok(0) => panic!("the device closed the connection"),
            Ok(n) => decoder.push(&buf[..n]),
            Err(_) => decoder.settle(),
        }
    }
    panic!(
        "no answer within 5 s to {:?}",
        String::from_utf8_lossy(wire)
    );
}

#[test]
fn every_malformed_request_gets_an_sfa_with_the_devices_code_in_both_dialects() {
    use driver_sick::frame::{encode_cola_a, encode_cola_b};
    use driver_sick::{Answer, Body};
    let s = sim("lms111", "builtin:cone", |_| {});
    let mut conn = std::net::TcpStream::connect(s.addr).unwrap();
    let mut decoder = driver_sick::FrameDecoder::new();
    let cases: Vec<(&str, Vec<u8>, u16)> = vec![
        // CoLa B: the login without its password hash, and with a byte too many.
        ("B, too short", encode_cola_b(b"sMN SetAccessMode \x03"), 0x08),
        (
            "B, too long",
            encode_cola_b(b"sMN SetAccessMode \x03\xF4\x72\x47\x44\x00"),
            0x07,
        ),
        // A command type glued to its name: no command header a device can split.
        ("B, no command header", encode_cola_b(b"sRNSCdevicestate"), 0x0C),
        // CoLa A: a token that is not hex, a number too large for a u8, an extra token.
        ("A, not a number", encode_cola_a(b"sMN SetAccessMode 3 XYZ"), 0x11),
        (
            "A, too large",
            encode_cola_a(b"sMN SetAccessMode 1FF F4724744"),
            0x10,
        ),
        (
            "A, too long",
            encode_cola_a(b"sMN SetAccessMode 3 F4724744 9"),
            0x07,
        ),
        ("A, too short", encode_cola_a(b"sMN SetAccessMode 3"), 0x08),
        // What SICK's own driver sends in CoLa A: mLMPsetscancfg with binary arguments.
        (
            "A, binary arguments",
            encode_cola_a(
                b"sMN mLMPsetscancfg \x00\x00\x13\x88\x00\x01\x00\x00\x13\x88\xff\xf9\x22\x30\x00\x22\x55\x10",
            ),
            0x11,
        ),
    ];
    for (what, wire, code) in cases {
        let t = ask_raw(&mut conn, &mut decoder, &wire);
        assert_eq!(t.body, Body::Answer(Answer::Error { code }), "{what}");
        let want = if what.starts_with('A') {
            Dialect::A
        } else {
            Dialect::B
        };
        assert_eq!(t.dialect, want, "{what}: answered in the request's dialect");
        // The connection stays usable: a good request right after gets its answer.
        let ok = ask_raw(
            &mut conn,
            &mut decoder,
            &encode_cola_b(b"sRN SCdevicestate"),
        );
        assert_eq!(ok.name, "SCdevicestate", "{what}");
    }
}

/// Writes a note straight to stderr, past the test harness's capture, so it shows in `cargo test`.
fn note(text: &str) {
    use std::io::Write;
    let _ = writeln!(std::io::stderr().lock(), "{text}");
}

#[test]
fn a_hundred_disconnects_refusals_and_stalls_give_a_hundred_recoveries_within_2_s() {
    use pilepose_sim::server::{FaultKind, FaultPlan};
    let s = sim("lms111", "builtin:twin-cones", |c| {
        c.virtual_clock = true;
        c.faults = Faults {
            plan: Some(FaultPlan {
                every_scans: 20,
                kinds: vec![FaultKind::Close, FaultKind::Stall, FaultKind::PowerCycle],
                outage: Duration::from_millis(300),
                limit: Some(100),
            }),
            ..Faults::default()
        };
    });
    // The daemon's own reconnect settings (backoff 0.2 s doubling to 1 s, connect timeout 1 s,
    // watchdog at least 0.5 s): the distribution below is what a machine would see.
    let cfg = SessionConfig::new(s.addr.to_string());
    let stop = AtomicBool::new(false);
    let mut received: Vec<u64> = Vec::new();
    let mut session = Session::new(cfg);
    let deadline = Instant::now() + Duration::from_secs(240);
    let stats = std::sync::Arc::clone(&s.stats);
    // Scans received when the 100th reconnect had been made.
    let mut at_last_reconnect: Option<usize> = None;
    // When the first scan of each new connection came in (the resume), and how many reconnects
    // had been made when the last scan came.
    let mut first_of_connection: Vec<u64> = Vec::new();
    let mut reconnects_seen = 0;
    session.run(&stop, &mut |event, counters| {
        if let SessionEvent::Scan(_) = event {
            let now = shm_types::monotonic_ns();
            received.push(now);
            if counters.reconnects > reconnects_seen {
                reconnects_seen = counters.reconnects;
                first_of_connection.push(now);
            }
        }
        let recoveries = stats.recoveries.lock().unwrap();
        // Done once all 100 faults are behind, the client has reconnected after the last one, and
        // 20 scans have come since. (Counting scans by arrival time after the last fault is not
        // enough: scans the device wrote before it are still being read from the socket.)
        if recoveries.len() >= 100 && counters.reconnects >= 100 && at_last_reconnect.is_none() {
            at_last_reconnect = Some(received.len());
        }
        let done = at_last_reconnect.is_some_and(|n| received.len() >= n + 20);
        if done || Instant::now() > deadline {
            stop.store(true, Ordering::SeqCst);
        }
    });
    let c = session.counters();
    let recoveries = s.stats.recoveries.lock().unwrap().clone();
    assert_eq!(recoveries.len(), 100, "{c:?}");
    let fired: u64 = [FaultKind::Close, FaultKind::Stall, FaultKind::PowerCycle]
        .iter()
        .map(|&k| s.stats.fired(k))
        .sum();
    assert_eq!(fired, 100);
    // A hundred faults, a hundred recoveries: one reconnect each, nothing else.
    assert_eq!(c.reconnects, 100, "{c:?}");
    assert_eq!(
        c.counter_restarts,
        s.stats.fired(FaultKind::PowerCycle),
        "{c:?}"
    );
    // Exact accounting: every scan the client counts lost is one a fault destroyed.
    assert_eq!(
        c.scans_lost,
        s.stats.destroyed.load(Ordering::SeqCst),
        "{c:?}"
    );
    assert_eq!(c.duplicates, 0);
    // Time to resume: from the device being available again to the first scan of the connection
    // after it. (Not the next scan to arrive: scans the device wrote before a close are still
    // read from the socket after it, and would make a close look free.)
    assert_eq!(
        first_of_connection.len(),
        100,
        "a scan on every new connection"
    );
    let mut by_kind: std::collections::BTreeMap<&str, Vec<f64>> = Default::default();
    for r in &recoveries {
        let next = first_of_connection
            .iter()
            .find(|&&t| t > r.back_ns)
            .expect("a new connection after every recovery");
        by_kind
            .entry(r.kind.name())
            .or_default()
            .push((next - r.back_ns) as f64 / 1e6);
    }
    let mut all: Vec<f64> = by_kind.values().flatten().copied().collect();
    all.sort_by(f64::total_cmp);
    let pct = |v: &[f64], p: f64| v[((v.len() - 1) as f64 * p).round() as usize];
    for (kind, v) in &mut by_kind {
        v.sort_by(f64::total_cmp);
        note(&format!(
            "campaign: {kind:<12} {:>3} recoveries, time to resume ms: median {:.0}, p90 {:.0}, max {:.0}",
            v.len(),
            pct(v, 0.5),
            pct(v, 0.9),
            v[v.len() - 1]
        ));
    }
    note(&format!(
        "campaign: all          {:>3} recoveries, time to resume ms: median {:.0}, p90 {:.0}, max {:.0}; {} scans lost = {} destroyed",
        all.len(),
        pct(&all, 0.5),
        pct(&all, 0.9),
        all[all.len() - 1],
        c.scans_lost,
        s.stats.destroyed.load(Ordering::SeqCst)
    ));
    assert!(
        all[all.len() - 1] <= 2000.0,
        "every recovery within 2 s of the device being back: {all:?}"
    );
}

/// An independent client's start-up, step by step: log in, turn the encoder block on, start
/// measuring, `Run`, subscribe. The first scan it gets must carry the encoder block. (sick-sim makes
/// each scan a few ms ahead of sending it; one made between `LMCstartmeas` and `Run` had the old
/// `LMDscandatacfg`, in about one start-up of three.)
#[test]
fn the_first_scan_after_run_has_the_content_run_applied() {
    use driver_sick::request::{HASH_AUTHORIZED_CLIENT, Request};
    use driver_sick::{Body, FrameDecoder, Telegram};
    use std::io::{Read, Write};
    let s = sim("lms111", "builtin:twin-cones", |_| {});
    for round in 0..12 {
        let mut conn = std::net::TcpStream::connect(s.addr).unwrap();
        conn.set_read_timeout(Some(Duration::from_millis(20)))
            .unwrap();
        let mut decoder = FrameDecoder::new();
        let send = |conn: &mut std::net::TcpStream, r: Request| {
            conn.write_all(&Telegram::request(Dialect::A, r).encode())
                .unwrap();
        };
        // Wait for one telegram named `name` (an answer, or a scan when `name` is LMDscandata).
        let mut next = |conn: &mut std::net::TcpStream, want_scan: bool| -> Telegram {
            let give_up = Instant::now() + Duration::from_secs(3);
            loop {
                while let Some(f) = decoder.next_frame() {
                    let Ok(t) = Telegram::decode(&f.unwrap()) else {
                        continue;
                    };
                    if want_scan == matches!(t.body, Body::Scan(_)) {
                        return t;
                    }
                }
                let mut buf = [0u8; 8192];
                match conn.read(&mut buf) {
                    Ok(n) if n > 0 => decoder.push(&buf[..n]),
                    Ok(_) => panic!("round {round}: closed"),
                    Err(_) if Instant::now() < give_up => decoder.settle(),
                    Err(e) => panic!("round {round}: nothing: {e}"),
                }
            }
        };
        send(
            &mut conn,
            Request::SetAccessMode {
                level: 3,
                password_hash: HASH_AUTHORIZED_CLIENT,
            },
        );
        next(&mut conn, false);
        send(
            &mut conn,
            Request::WriteScanDataConfig(ScanDataConfig {
                encoder: [1, 0],
                ..ScanDataConfig::default()
            }),
        );
        next(&mut conn, false);
        send(&mut conn, Request::StartMeasurement);
        next(&mut conn, false);
        // The device may make the next scan now, before Run applies the new content.
        std::thread::yield_now();
        send(&mut conn, Request::Run);
        next(&mut conn, false);
        send(
            &mut conn,
            Request::Subscribe {
                event: "LMDscandata".into(),
                on: true,
            },
        );
        let scan = next(&mut conn, true);
        let Body::Scan(scan) = scan.body else {
            unreachable!()
        };
        assert_eq!(
            scan.encoders.len(),
            1,
            "round {round}: the first scan after Run has no encoder block"
        );
        // Back to the device's defaults for the next round, each step answered before the next
        // (so none of them lands after the next round's).
        for r in [
            Request::Subscribe {
                event: "LMDscandata".into(),
                on: false,
            },
            Request::SetAccessMode {
                level: 3,
                password_hash: HASH_AUTHORIZED_CLIENT,
            },
            Request::WriteScanDataConfig(ScanDataConfig::default()),
            Request::Run,
            Request::StopMeasurement,
        ] {
            send(&mut conn, r);
            next(&mut conn, false);
        }
    }
}

/// Reads CoLa A telegrams (`STX … ETX`) off a stream until `f` takes one, or a deadline passes.
fn next_cola_a(
    s: &mut std::net::TcpStream,
    buf: &mut Vec<u8>,
    mut f: impl FnMut(&str) -> bool,
) -> Option<String> {
    use std::io::Read;
    let deadline = Instant::now() + Duration::from_secs(5);
    while Instant::now() < deadline {
        while let Some(end) = buf.iter().position(|&b| b == 0x03) {
            let start = buf[..end].iter().rposition(|&b| b == 0x02).unwrap_or(0);
            let t = String::from_utf8_lossy(&buf[start + 1..end]).into_owned();
            buf.drain(..=end);
            if f(&t) {
                return Some(t);
            }
        }
        let mut chunk = [0u8; 65536];
        match s.read(&mut chunk) {
            Ok(0) => return None,
            Ok(n) => buf.extend_from_slice(&chunk[..n]),
            Err(e)
                if e.kind() == std::io::ErrorKind::WouldBlock
                    || e.kind() == std::io::ErrorKind::TimedOut => {}
            Err(_) => return None,
        }
    }
    None
}

#[test]
fn the_first_scan_after_run_carries_the_encoder_block_the_client_asked_for() {
    // An independent client (not our session): log in, switch the encoder block on with
    // LMDscandatacfg, start measuring, Run, subscribe. Its very first scan must carry the block,
    // as every later one does. A race here once lost it in about one connection of three, so 20
    // fresh devices, each answered request by request, would show it with odds of 3 in 10 000 of
    // missing it.
    for run in 0..20 {
        let sim = sim("lms111", "builtin:cone", |_| {});
        let mut s = std::net::TcpStream::connect(sim.addr).unwrap();
        s.set_read_timeout(Some(Duration::from_millis(200)))
            .unwrap();
        let mut buf = Vec::new();
        for req in [
            "sMN SetAccessMode 03 F4724744",
            "sWN LMDscandatacfg 01 00 1 1 0 01 00 0 0 0 1 +1",
            "sMN LMCstartmeas",
            "sMN Run",
            "sEN LMDscandata 1",
        ] {
            use std::io::Write;
            s.write_all(&[&[0x02], req.as_bytes(), &[0x03]].concat())
                .unwrap();
            let name = req.split(' ').nth(1).unwrap();
            let answer = next_cola_a(&mut s, &mut buf, |t| {
                !t.starts_with("sSN") && t.contains(name)
            });
            assert!(answer.is_some(), "run {run}: no answer to {req}");
        }
        for i in 0..3 {
            let scan = next_cola_a(&mut s, &mut buf, |t| t.starts_with("sSN LMDscandata"))
                .unwrap_or_else(|| panic!("run {run}: no scan {i}"));
            // Token 18 is the number of encoders (0 when the block is off).
            let encoders = scan.split(' ').nth(18).unwrap();
            assert_eq!(
                encoders,
                "1",
                "run {run}, scan {i}: {}",
                &scan[..scan.len().min(160)]
            );
        }
    }
}
