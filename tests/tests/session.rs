//! The live session streams from a device over real TCP and rides through faults.

use driver_sick::session::{Session, SessionConfig, SessionCounters, SessionEvent, StampedScan};
use driver_sick::{Dialect, ScanOrder};
use pilepose_tests::{FakeDevice, Faults, lms111_template};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

const PERIOD: Duration = Duration::from_millis(5);

fn quick_config(dev: &FakeDevice) -> SessionConfig {
    let mut cfg = SessionConfig::new(dev.addr.to_string());
    cfg.request_timeout = Duration::from_secs(2);
    cfg.dialect_probe_timeout = Duration::from_millis(300);
    cfg.watchdog_min = Duration::from_millis(200);
    cfg.first_scan_timeout = Duration::from_secs(2);
    cfg.backoff_initial = Duration::from_millis(50);
    cfg.backoff_max = Duration::from_millis(400);
    cfg
}

/// Runs a session until `want` scans arrived (or a generous deadline passed, so a bug cannot hang CI).
fn collect(cfg: SessionConfig, want: usize) -> (Vec<StampedScan>, SessionCounters, Vec<String>) {
    let stop = AtomicBool::new(false);
    let mut scans = Vec::new();
    let mut sent = Vec::new();
    let mut session = Session::new(cfg);
    let deadline = Instant::now() + Duration::from_secs(30);
    session.run(&stop, &mut |event, _| {
        match event {
            SessionEvent::Scan(s) => scans.push((*s).clone()),
            SessionEvent::Sent(t) => sent.push(format!("{} {}", t.kind, t.name)),
            _ => {}
        }
        if scans.len() >= want || Instant::now() > deadline {
            stop.store(true, Ordering::SeqCst);
        }
    });
    (scans, session.counters(), sent)
}

fn assert_in_order(scans: &[StampedScan]) {
    for w in scans.windows(2) {
        assert_eq!(
            w[1].scan.scan_counter,
            w[0].scan.scan_counter.wrapping_add(1),
            "scan counters in order"
        );
        assert!(
            w[1].timing.host_start_ns > w[0].timing.host_start_ns,
            "host stamps increase"
        );
        assert!(
            w[1].timing.device_start_us > w[0].timing.device_start_us,
            "device µs unwrapped across the wrap"
        );
    }
}

#[test]
fn session_streams_in_cola_b_and_detects_it() {
    let dev = FakeDevice::start(lms111_template(), PERIOD, Faults::default());
    let (scans, counters, sent) = collect(quick_config(&dev), 40);
    assert_eq!(scans.len(), 40);
    assert_eq!(scans[0].dialect, Dialect::B);
    assert_in_order(&scans);
    assert_eq!(
        scans[5].scan.encoders[0].position,
        u32::from(scans[5].scan.scan_counter) * 37
    );
    assert_eq!(counters.connects, 1);
    assert_eq!(counters.reconnects, 0);
    assert_eq!(counters.scans_lost, 0);
    // The stop sends `sEN LMDscandata 0` after the start-up sequence.
    let expected = [
        "sRN DeviceIdent",
        "sRN FirmwareVersion",
        "sRN SerialNumber",
        "sMN SetAccessMode",
        "sMN LMCstartmeas",
        "sMN Run",
        "sEN LMDscandata",
        "sEN LMDscandata",
    ];
    assert_eq!(sent, expected);
    // 40 scans of 541 beams at 36 kHz shot rate: beam 540 is 15 ms after beam 0.
    let t = &scans[10].timing;
    assert_eq!(t.beam_ns(540) - t.beam_ns(0), 15_000_000);
    let log = dev.log.requests.lock().unwrap().clone();
    assert_eq!(log.last().map(String::as_str), Some("sEN LMDscandata"));
}

#[test]
fn session_falls_back_to_cola_a_when_forced_and_streams() {
    let dev = FakeDevice::start(lms111_template(), PERIOD, Faults::default());
    let mut cfg = quick_config(&dev);
    cfg.dialect = Some(Dialect::A);
    cfg.scan_config = Some(driver_sick::ScanConfig {
        frequency: 5000,
        sectors: vec![driver_sick::Sector {
            resolution: 5000,
            start: -450_000,
            stop: 2_250_000,
        }],
    });
    cfg.scan_data_config = Some(driver_sick::ScanDataConfig {
        encoder: [1, 0],
        ..Default::default()
    });
    let (scans, _, sent) = collect(cfg, 20);
    assert_eq!(scans.len(), 20);
    assert!(scans.iter().all(|s| s.dialect == Dialect::A));
    assert_in_order(&scans);
    assert!(sent.contains(&"sMN mLMPsetscancfg".to_string()));
    assert!(sent.contains(&"sWN LMDscandatacfg".to_string()));
}

#[test]
fn dialect_detection_falls_back_to_cola_a() {
    let faults = Faults {
        cola_a_only: true,
        ..Faults::default()
    };
    let dev = FakeDevice::start(lms111_template(), PERIOD, faults);
    let (scans, counters, sent) = collect(quick_config(&dev), 10);
    assert_eq!(scans.len(), 10);
    assert!(scans.iter().all(|s| s.dialect == Dialect::A));
    assert_eq!(counters.connects, 1);
    assert_eq!(
        &sent[..2],
        ["sRN DeviceIdent", "sRN DeviceIdent"],
        "probed B, then A"
    );
}

#[test]
fn rejected_scan_config_is_reported_and_retried() {
    let dev = FakeDevice::start(lms111_template(), PERIOD, Faults::default());
    let mut cfg = quick_config(&dev);
    cfg.scan_config = Some(driver_sick::ScanConfig {
        frequency: 7000,
        sectors: vec![],
    });
    let stop = AtomicBool::new(false);
    let mut problems = Vec::new();
    let mut session = Session::new(cfg);
    session.run(&stop, &mut |event, c| {
        if let SessionEvent::Problem(e) = event {
            problems.push(e.to_string());
        }
        if c.startup_failures >= 2 || problems.len() >= 5 {
            stop.store(true, Ordering::SeqCst);
        }
    });
    assert!(
        problems[0].contains("status 1 (frequency error)"),
        "{problems:?}"
    );
    assert!(session.counters().connects >= 2, "it keeps trying");
}

#[test]
fn session_rides_through_a_dropped_connection() {
    let faults = Faults {
        drop_after_scans: Some(25),
        ..Faults::default()
    };
    let dev = FakeDevice::start(lms111_template(), PERIOD, faults);
    let (scans, counters, _) = collect(quick_config(&dev), 60);
    assert_eq!(scans.len(), 60);
    assert_eq!(counters.connects, 2);
    assert_eq!(counters.reconnects, 1);
    assert_eq!(counters.disconnects, 1);
    // The device kept counting while the host was away: whatever it did not send is not lost by us.
    assert_in_order(&scans);
    assert_eq!(counters.scans_lost, 0);
    assert_eq!(dev.log.connections.load(Ordering::SeqCst), 2);
}

#[test]
fn session_rides_through_a_power_cycle_refusing_connections() {
    let faults = Faults {
        drop_after_scans: Some(10),
        refuse_for: Some(Duration::from_millis(700)),
        ..Faults::default()
    };
    let dev = FakeDevice::start(lms111_template(), PERIOD, faults);
    let (scans, counters, _) = collect(quick_config(&dev), 30);
    assert_eq!(scans.len(), 30);
    assert!(counters.connect_failures >= 1, "{counters:?}");
    assert_eq!(counters.reconnects, 1);
    assert_in_order(&scans);
}

#[test]
fn watchdog_reconnects_after_a_stall() {
    let faults = Faults {
        stall: Some((15, Duration::from_millis(600))),
        ..Faults::default()
    };
    let dev = FakeDevice::start(lms111_template(), PERIOD, faults);
    let (scans, counters, _) = collect(quick_config(&dev), 40);
    assert_eq!(scans.len(), 40);
    assert_eq!(counters.watchdog_trips, 1, "{counters:?}");
    assert_eq!(counters.reconnects, 1);
    // Scans the device sent into the dead connection during the stall are not counted as lost.
    assert!(scans.iter().all(|s| s.order != ScanOrder::Restart));
}

#[test]
fn refused_login_is_an_error_that_names_the_hash() {
    let faults = Faults {
        refuse_login: true,
        ..Faults::default()
    };
    let dev = FakeDevice::start(lms111_template(), PERIOD, faults);
    let stop = AtomicBool::new(false);
    let mut problem = None;
    let mut session = Session::new(quick_config(&dev));
    session.run(&stop, &mut |event, _| {
        if let SessionEvent::Problem(e) = event {
            problem = Some(e.to_string());
            stop.store(true, Ordering::SeqCst);
        }
    });
    let p = problem.expect("a problem");
    assert!(p.contains("login refused") && p.contains("F4724744"), "{p}");
}
