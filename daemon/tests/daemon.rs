//! pileposed end to end: sick-sim on 127.0.0.1 over real TCP, the pileposed binary as its own process,
//! and this test process as an iceoryx2 subscriber, with a NOTIFY_SOCKET to catch READY and WATCHDOG.

mod common;

use common::*;
use iceoryx2::prelude::*;
use pilepose_sim::device::DeviceModel;
use pilepose_sim::scene::Scene;
use pilepose_sim::server::{self, Faults, SimConfig};
use shm_types::line_flags;
use std::net::SocketAddr;
use std::os::unix::net::UnixDatagram;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

#[test]
fn lines_arrive_in_order_with_per_beam_tilt_and_sweeps_at_reversals() {
    let s = sim(Faults::default());
    let mut d = start_daemon("e2e", s.addr, None);
    let msgs = wait_notify(&d, "READY=1", Duration::from_secs(20));
    assert!(msgs.iter().any(|m| m.contains("STATUS=")) || msgs.last().unwrap().contains("STATUS="));
    let lines = collect_lines(&d.prefix, 120);
    assert_eq!(lines.len(), 120);
    // In order, no gap: sick-sim injected none.
    for w in lines.windows(2) {
        assert_eq!(
            w[1].header.sequence,
            w[0].header.sequence + 1,
            "publish sequence"
        );
        assert_eq!(
            w[1].header.scan_counter,
            w[0].header.scan_counter.wrapping_add(1),
            "scan counter"
        );
        assert_eq!(w[1].header.scans_lost_before, 0);
    }
    // Every stamp is on this process's CLOCK_MONOTONIC: a line's first beam fired, its telegram
    // arrived and it was published shortly before this process took it (a clock counted from the
    // daemon's start would sit the machine's uptime behind).
    for l in &lines {
        let h = &l.header;
        for (what, ns) in [
            ("first_beam_ns", h.first_beam_ns),
            ("received_ns", h.received_ns),
            ("published_ns", h.published_ns),
        ] {
            assert!(
                ns <= l.taken_ns && l.taken_ns - ns < 5_000_000_000,
                "{what} {ns} vs taken {} (line {})",
                l.taken_ns,
                h.sequence
            );
        }
        assert!(h.first_beam_ns <= h.received_ns && h.received_ns <= h.published_ns);
    }
    // Per-beam tilt against the simulator's truth, within one encoder tick, away from reversals.
    let sc = scanner();
    let tick = 1.0 / sc.ticks_per_rad;
    let half = sc.half_period_s();
    let mut checked = 0;
    for w in lines.windows(2) {
        let h = &w[0].header;
        let (t0, t1) = (
            h.device_start_us as f64 / 1e6,
            w[1].header.device_start_us as f64 / 1e6,
        );
        // Skip lines whose encoder interval holds a reversal: linear interpolation cannot follow a corner.
        if (t0 / half).floor() != (t1 / half).floor() {
            continue;
        }
        assert_eq!(h.flags & line_flags::TILT_EXTRAPOLATED, 0);
        let beam_us = 1e6 / 36_000.0;
        for (i, b) in w[0].beams.iter().enumerate() {
            let t = (h.device_start_us as f64 + i as f64 * beam_us) / 1e6;
            let err = (f64::from(b.tilt_rad) - sc.tilt_at(t)).abs();
            assert!(
                err <= tick * 1.01,
                "line {} beam {i}: tilt error {err} rad (> 1 tick)",
                h.sequence
            );
        }
        checked += 1;
    }
    assert!(checked > 80, "{checked} lines checked");
    // Sweep ids change exactly at the tilt reversals.
    let mut changes = 0;
    for w in lines.windows(2) {
        if w[1].header.sweep_id != w[0].header.sweep_id {
            changes += 1;
            assert_eq!(w[1].header.sweep_id, w[0].header.sweep_id + 1);
            // A reversal lies between the start of the previous line and the end of this one.
            let t0 = w[0].header.device_start_us as f64 / 1e6;
            let t1 = w[1].header.device_start_us as f64 / 1e6;
            let reversal = (t0 / half).round() * half;
            assert!(
                reversal >= t0 - 0.005 && reversal <= t1 + 0.001,
                "sweep changed at {t0}..{t1}, reversal at {reversal}"
            );
        }
    }
    // 120 lines at 50 Hz is 2.4 s, 0.5 s a sweep.
    assert!((4..=5).contains(&changes), "{changes} sweep changes");
    let msgs = wait_notify(&d, "WATCHDOG=1", Duration::from_secs(5));
    assert!(!msgs.is_empty());
    let (code, _) = sigterm(&mut d);
    assert_eq!(code, Some(0), "SIGTERM exits 0 (within the helper's 10 s)");
}

#[test]
fn disconnect_refusal_and_stall_are_ridden_through_with_true_counters() {
    let s = sim(Faults {
        close_after: Some(60),
        power_cycle: Some((150, Duration::from_millis(800))),
        silent: Some((260, Duration::from_millis(900))),
        ..Faults::default()
    });
    let mut d = start_daemon("faults", s.addr, None);
    wait_notify(&d, "READY=1", Duration::from_secs(20));
    // Wait until the device sent past all three faults, then look at the daemon's counters.
    let until = Instant::now() + Duration::from_secs(40);
    while s.stats.scans_sent.load(std::sync::atomic::Ordering::SeqCst) < 320
        && Instant::now() < until
    {
        std::thread::sleep(Duration::from_millis(100));
    }
    assert!(d.child.try_wait().unwrap().is_none(), "the daemon is alive");
    let st = wait_status(&d.prefix, Duration::from_secs(20), |st| {
        st.reconnects >= 3 && st.state == shm_types::daemon_state::STREAMING
    });
    assert_eq!(
        st.state,
        shm_types::daemon_state::STREAMING,
        "{}",
        st.error()
    );
    assert_eq!(st.reconnects, 3, "close, power cycle, stall: {st:?}");
    assert_eq!(st.watchdog_trips, 1);
    assert!(st.scans >= 300);
    assert_eq!(
        s.stats
            .faults_fired
            .load(std::sync::atomic::Ordering::SeqCst),
        3
    );
    let (code, _) = sigterm(&mut d);
    assert_eq!(code, Some(0));
}

#[test]
fn kill_9_and_restart_20_times_starts_clean_every_time() {
    let s = sim(Faults::default());
    let prefix = format!("ppt{}kill9_", std::process::id());
    let mut files_after_first = None;
    for round in 0..20 {
        let mut d = start_daemon(&format!("kill9r{round}"), s.addr, Some(&prefix));
        wait_notify(&d, "READY=1", Duration::from_secs(20));
        assert_eq!(collect_lines(&prefix, 5).len(), 5, "round {round}");
        let st = wait_status(&prefix, Duration::from_secs(10), |st| {
            st.state == shm_types::daemon_state::STREAMING
        });
        assert_eq!(st.lines_dropped, 0, "round {round}");
        // The dead predecessors' resources were removed: nothing piles up in /dev/shm.
        let files = iceoryx2_files(&prefix);
        let first = *files_after_first.get_or_insert(files);
        assert!(
            files <= first + 2,
            "round {round}: {files} iceoryx2 files, {first} after the first start"
        );
        d.child.kill().unwrap(); // SIGKILL: nothing is cleaned up
        d.child.wait().unwrap();
        // Keep the prefix's files for the next round; only the temp folder goes.
        d.prefix = String::from("none-to-remove");
    }
    let mut last = start_daemon("kill9last", s.addr, Some(&prefix));
    wait_notify(&last, "READY=1", Duration::from_secs(20));
    assert_eq!(collect_lines(&prefix, 10).len(), 10);
    let (code, _) = sigterm(&mut last);
    assert_eq!(code, Some(0));
}

#[test]
fn bad_config_is_a_clear_error_and_a_non_zero_exit() {
    let dir = std::env::temp_dir().join(format!("pileposed-badcfg-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let f = dir.join("bad.toml");
    std::fs::write(
        &f,
        "[lidar]\naddress = \"nowhere\"\n[tilt]\ndirection = 3\n",
    )
    .unwrap();
    for args in [
        vec!["check-config", f.to_str().unwrap()],
        vec!["run", "--config", f.to_str().unwrap()],
        vec!["run", "--sim", "--config", f.to_str().unwrap()],
    ] {
        let (code, err) = pileposed(&args);
        assert_eq!(code, Some(2), "{args:?}");
        assert!(
            err.contains("lidar.address") && err.contains("tilt.direction"),
            "{err}"
        );
    }
    std::fs::write(&f, "[lidar]\nadress = \"1.2.3.4:2112\"\n").unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_pileposed"))
        .args(["check-config", f.to_str().unwrap()])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("line 2"));
    let example = concat!(env!("CARGO_MANIFEST_DIR"), "/../config/example.toml");
    let out = Command::new(env!("CARGO_BIN_EXE_pileposed"))
        .args(["check-config", example])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(0));
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn an_option_the_command_does_not_take_is_a_usage_error() {
    // Before, `run --sim --frequency-hz 100` ran at the device's default and `run --seconds 3`
    // ran for ever: every option was parsed for every command, and the unused ones dropped.
    for (args, says) in [
        (vec!["run", "--sim", "--seconds", "3"], "--seconds"),
        (vec!["check-config", "--json", "x.toml"], "--json"),
        (vec!["replay", "x.mcap", "--device", "lms511"], "--device"),
        (
            vec!["run", "--sim", "--device", "lms511", "--frequency-hz", "33"],
            "25, 35, 50, 75, 100 Hz",
        ),
        (
            vec!["bench", "--device", "lms111", "--frequency-hz", "100"],
            "scans at 25, 50 Hz",
        ),
        (
            vec!["bench", "--config", "/nonexistent.toml"],
            "/nonexistent.toml",
        ),
        // A number that is not one names its option.
        (
            vec!["bench", "--seconds", "ten"],
            "--seconds \"ten\": invalid float",
        ),
        (vec!["soak", "--seed", "-3"], "--seed \"-3\": invalid digit"),
    ] {
        let (code, err) = pileposed(&args);
        assert_eq!(code, Some(2), "{args:?}");
        assert!(err.contains(says), "{args:?}: {err}");
    }
}

#[test]
fn the_systemd_unit_verifies() {
    let Ok(out) = Command::new("systemd-analyze").arg("--version").output() else {
        pilepose_tests::skip_note("systemd-analyze not found");
        return;
    };
    assert!(out.status.success());
    let dir = std::env::temp_dir().join(format!("pileposed-unit-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let unit = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/systemd/pileposed.service"
    ))
    .unwrap();
    for key in [
        "Type=notify",
        "WatchdogSec=",
        "Restart=on-failure",
        "RemoveIPC=no",
        "User=pilepose",
    ] {
        assert!(unit.contains(key), "the unit lacks {key}");
    }
    let path = dir.join("pileposed.service");
    std::fs::write(
        &path,
        unit.replace("/usr/bin/pileposed", env!("CARGO_BIN_EXE_pileposed")),
    )
    .unwrap();
    succeeded(Command::new("systemd-analyze").arg("verify").arg(&path));
    // Hardened: systemd's exposure score at most 2.5 (of 10; "OK" starts below 4.9).
    let out = Command::new("systemd-analyze")
        .args(["security", "--offline=true", "--no-pager"])
        .arg(&path)
        .output()
        .unwrap();
    let _ = std::fs::remove_dir_all(&dir);
    let text = String::from_utf8_lossy(&out.stdout);
    let score: f64 = text
        .lines()
        .find_map(|l| {
            l.split("Overall exposure level for pileposed.service:")
                .nth(1)
        })
        .and_then(|rest| rest.split_whitespace().next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("no exposure level in {text}"));
    assert!(score <= 2.5, "exposure {score}:\n{text}");
    for directive in [
        "SystemCallFilter=@system-service",
        "PrivateUsers=yes",
        "ProtectProc=invisible",
        "RestrictRealtime=yes",
        "UMask=0027",
        "IPAddressDeny=any",
    ] {
        assert!(unit.contains(directive), "the unit lacks {directive}");
    }
}

#[test]
fn the_iceoryx2_services_are_open_to_the_services_user_only() {
    // iceoryx2 0.10 makes every service segment 0600; only its node registry is shared (0666).
    // A feature that opened them to everyone (`dev_permissions`) must not creep into the build.
    let s = sim(Faults::default());
    let mut d = start_daemon("perm", s.addr, None);
    wait_notify(&d, "READY=1", Duration::from_secs(20));
    use std::os::unix::fs::PermissionsExt;
    let mut data_segments = 0;
    for e in std::fs::read_dir("/dev/shm").unwrap().flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        if !name.starts_with(&d.prefix) || !name.ends_with(".data") {
            continue;
        }
        let mode = e.metadata().unwrap().permissions().mode() & 0o777;
        assert_eq!(mode & 0o077, 0, "{name} is {mode:o}");
        data_segments += 1;
    }
    assert!(data_segments >= 4, "{data_segments} data segments seen");
    let (code, _) = sigterm(&mut d);
    assert_eq!(code, Some(0));
}

#[test]
fn udp_encoder_datagrams_give_the_tilt_per_beam() {
    // An ephemeral port for the daemon's tilt socket (chosen by the OS, then handed over).
    let port = std::net::UdpSocket::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let target: SocketAddr = format!("127.0.0.1:{port}").parse().unwrap();
    let mut cfg = SimConfig::new(
        DeviceModel::parse("lms111").unwrap(),
        Scene::builtin("twin-cones").unwrap(),
    );
    cfg.listen = SocketAddr::from(([127, 0, 0, 1], 0));
    cfg.scanner = scanner();
    cfg.encoder_udp = Some(target);
    cfg.encoder_rate_hz = 500.0;
    let s = server::start(cfg).unwrap();
    let tilt = format!("source = \"udp\"\nudp-listen = \"{target}\"\nudp-source = \"127.0.0.1\"");
    let mut d = start_daemon_with("udp", s.addr, None, &tilt);
    wait_notify(&d, "READY=1", Duration::from_secs(20));
    let lines = collect_lines(&d.prefix, 60);
    assert_eq!(lines.len(), 60);
    let sc = scanner();
    let half = sc.half_period_s();
    let mut checked = 0;
    for l in &lines {
        let h = &l.header;
        // The datagrams around a beam are up to 2 ms apart: skip lines within 3 ms of a reversal.
        let t0 = h.device_start_us as f64 / 1e6 - 0.003;
        let t1 = t0 + 0.003 + 0.016;
        if (t0 / half).floor() != (t1 / half).floor()
            || h.flags & line_flags::TILT_EXTRAPOLATED != 0
        {
            continue;
        }
        for (i, b) in l.beams.iter().enumerate().step_by(10) {
            let t = (h.device_start_us as f64 + i as f64 * 1e6 / 36_000.0) / 1e6;
            let err = (f64::from(b.tilt_rad) - sc.tilt_at(t)).abs();
            assert!(
                err <= 1.01 / sc.ticks_per_rad,
                "line {} beam {i}: {err}: got {} truth {} at t {t} flags {}",
                h.sequence,
                b.tilt_rad,
                sc.tilt_at(t),
                h.flags
            );
        }
        checked += 1;
    }
    assert!(checked > 40, "{checked}");
    let (code, _) = sigterm(&mut d);
    assert_eq!(code, Some(0));
}

#[test]
fn a_device_restart_is_flagged_on_the_next_line_and_counted_in_status() {
    // The device's counter is past 32768 when it power-cycles: a restart, not 15 000 lost scans.
    let mut cfg = SimConfig::new(
        DeviceModel::parse("lms111").unwrap(),
        Scene::builtin("twin-cones").unwrap(),
    );
    cfg.listen = SocketAddr::from(([127, 0, 0, 1], 0));
    cfg.scanner = scanner();
    cfg.scan_counter_start = 50_000;
    cfg.faults = Faults {
        power_cycle: Some((150, Duration::from_millis(300))),
        ..Faults::default()
    };
    let s = server::start(cfg).unwrap();
    let mut d = start_daemon("restartflag", s.addr, None);
    wait_notify(&d, "READY=1", Duration::from_secs(20));
    // Subscribed before the fault (150 scans is 3 s in): the flagged line is among these.
    let lines = collect_lines(&d.prefix, 220);
    let flagged: Vec<&Line> = lines
        .iter()
        .filter(|l| l.header.flags & line_flags::DEVICE_RESTART != 0)
        .collect();
    assert_eq!(flagged.len(), 1, "one line after one restart");
    let f = flagged[0];
    assert_ne!(f.header.flags & line_flags::AFTER_RECONNECT, 0);
    assert_eq!(f.header.scans_lost_before, 0);
    assert!(
        f.header.scan_counter < 10,
        "counter {}",
        f.header.scan_counter
    );
    // The status counts it, and counts no loss for it.
    let st = wait_status(&d.prefix, Duration::from_secs(10), |st| {
        st.device_restarts >= 1
    });
    assert_eq!(st.device_restarts, 1, "{st:?}");
    assert_eq!(st.scans_lost, 0, "a restart is not a loss: {st:?}");
    assert_eq!((st.reconnects, st.disconnects), (1, 1), "{st:?}");
    assert!(st.connect_failures >= 1, "refused while off: {st:?}");
    let (code, _) = sigterm(&mut d);
    assert_eq!(code, Some(0));
}

#[test]
fn encoder_datagrams_from_another_sender_are_dropped_and_counted() {
    let s = sim(Faults::default());
    let source = std::net::UdpSocket::bind("127.0.0.1:0").unwrap();
    let stranger = std::net::UdpSocket::bind("127.0.0.1:0").unwrap();
    let port = std::net::UdpSocket::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let listen: SocketAddr = format!("127.0.0.1:{port}").parse().unwrap();
    let tilt = format!(
        "source = \"udp\"\nudp-listen = \"{listen}\"\nudp-source = \"{}\"",
        source.local_addr().unwrap()
    );
    let mut d = start_daemon_with("foreign", s.addr, None, &tilt);
    wait_notify(&d, "READY=1", Duration::from_secs(20));
    let datagram = |i: u16| {
        driver_sick::EncoderDatagram {
            flags: 0,
            sequence: i,
            device_time_us: 1000 * u32::from(i),
            position: 5000,
            speed: 0,
        }
        .encode()
    };
    for i in 0..3 {
        source.send_to(&datagram(i), listen).unwrap();
    }
    for _ in 0..2 {
        source.send_to(b"not an encoder datagram", listen).unwrap();
    }
    for i in 0..4 {
        stranger.send_to(&datagram(i), listen).unwrap();
    }
    let st = wait_status(&d.prefix, Duration::from_secs(20), |st| {
        st.tilt_datagrams + st.tilt_bad + st.tilt_foreign >= 9
    });
    assert_eq!(
        (st.tilt_datagrams, st.tilt_bad, st.tilt_foreign),
        (3, 2, 4),
        "{st:?}"
    );
    let (code, _) = sigterm(&mut d);
    assert_eq!(code, Some(0));
}

#[test]
fn sighup_applies_scorer_settings_reports_restart_keys_and_logs_to_journald() {
    let s = sim(Faults::default());
    let (prefix, dir) = scratch("hup");
    let cfg = dir.join("pileposed.toml");
    std::fs::write(&cfg, config_text(s.addr, &prefix, "")).unwrap();
    let log_path = dir.join("stderr.log");
    let mut child = Command::new(env!("CARGO_BIN_EXE_pileposed"))
        .args(["run", "--config", cfg.to_str().unwrap()])
        .env("JOURNAL_STREAM", "8:12345")
        .stderr(std::fs::File::create(&log_path).unwrap())
        .spawn()
        .unwrap();
    let until = Instant::now() + Duration::from_secs(20);
    while !std::fs::read_to_string(&log_path)
        .unwrap_or_default()
        .contains("ready")
        && Instant::now() < until
    {
        std::thread::sleep(Duration::from_millis(50));
    }
    // Change a reloadable key and one that needs a restart, then SIGHUP.
    let text = config_text(s.addr, &prefix, "[scorer]\ntop-k = 3\n")
        .replace("watchdog-scan-periods = 15", "watchdog-scan-periods = 20");
    std::fs::write(&cfg, text).unwrap();
    Command::new("kill")
        .args(["-HUP", &child.id().to_string()])
        .status()
        .unwrap();
    let until = Instant::now() + Duration::from_secs(5);
    while !std::fs::read_to_string(&log_path)
        .unwrap_or_default()
        .contains("re-read")
        && Instant::now() < until
    {
        std::thread::sleep(Duration::from_millis(50));
    }
    // A broken file keeps the running configuration.
    std::fs::write(&cfg, "[lidar\n").unwrap();
    Command::new("kill")
        .args(["-HUP", &child.id().to_string()])
        .status()
        .unwrap();
    let until = Instant::now() + Duration::from_secs(10);
    while !std::fs::read_to_string(&log_path)
        .unwrap_or_default()
        .contains("keeping the running configuration")
        && Instant::now() < until
    {
        std::thread::sleep(Duration::from_millis(50));
    }
    Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .unwrap();
    let status = child.wait().unwrap();
    let log = std::fs::read_to_string(&log_path).unwrap();
    let _ = std::fs::remove_dir_all(&dir);
    remove_iceoryx2_files(&prefix);
    assert_eq!(status.code(), Some(0), "{log}");
    assert!(log.contains("scorer settings now top-k 3"), "{log}");
    assert!(log.contains("changes to [lidar] need a restart"), "{log}");
    assert!(log.contains("keeping the running configuration"), "{log}");
    // Journald priorities: info lines are <6>, warnings <4>, errors <3>.
    assert!(log.lines().all(|l| l.starts_with('<')), "{log}");
    assert!(
        log.lines()
            .any(|l| l.starts_with("<4>") && l.contains("need a restart")),
        "{log}"
    );
    assert!(
        log.lines()
            .any(|l| l.starts_with("<3>") && l.contains("keeping")),
        "{log}"
    );
    assert!(
        !log.contains("connection lost"),
        "SIGHUP must not reconnect: {log}"
    );
}

#[test]
fn a_subscriber_that_does_not_read_never_blocks_the_driver() {
    let s = sim(Faults::default());
    let mut d = start_daemon("slow", s.addr, None);
    wait_notify(&d, "READY=1", Duration::from_secs(20));
    let cfg = ipc_config(&d.prefix);
    let node = NodeBuilder::new()
        .config(&cfg)
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<ipc::Service>()
        .unwrap();
    let svc = shm_types::open::scan_lines(&node, Default::default()).unwrap();
    let stalled = svc.subscriber_builder().buffer_size(4).create().unwrap();
    let before = wait_status(&d.prefix, Duration::from_secs(10), |_| true);
    // The subscriber reads nothing while the daemon publishes 60 more lines and scores on.
    let after = wait_status(&d.prefix, Duration::from_secs(20), |st| {
        st.lines_published >= before.lines_published + 60 && st.sweeps_scored > before.sweeps_scored
    });
    assert_eq!(after.lines_dropped, 0);
    assert_eq!(after.scans_lost, 0, "the driver kept up with the device");
    // The stalled subscriber holds only the newest 4 lines, with a gap it can see in the sequence.
    let mut seqs = Vec::new();
    while let Ok(Some(x)) = stalled.receive() {
        seqs.push(x.user_header().sequence);
    }
    assert_eq!(seqs.len(), 4);
    assert!(
        seqs[0] > before.lines_published + 10,
        "old lines were overwritten: {seqs:?}"
    );
    let (code, _) = sigterm(&mut d);
    assert_eq!(code, Some(0));
}

/// Run only as a child of `a_crashed_subscriber_changes_nothing_for_the_driver_or_the_scorer`:
/// subscribes to every service, holds what it receives, says so on stdout, and waits to be killed.
#[test]
#[ignore = "a helper process, started by another test"]
fn subscriber_child_process() {
    let Ok(prefix) = std::env::var("PILEPOSE_TEST_CHILD_PREFIX") else {
        return;
    };
    let cfg = ipc_config(&prefix);
    let node = NodeBuilder::new()
        .config(&cfg)
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<ipc::Service>()
        .unwrap();
    let lines = shm_types::open::scan_lines(&node, Default::default()).unwrap();
    let lines = lines.subscriber_builder().buffer_size(8).create().unwrap();
    let cands = shm_types::open::candidates(&node, Default::default()).unwrap();
    let cands = cands.subscriber_builder().create().unwrap();
    let mut held = Vec::new();
    let until = Instant::now() + Duration::from_secs(60);
    while held.len() < 2 && Instant::now() < until {
        if let Ok(Some(x)) = lines.receive() {
            held.push(x); // keep the samples borrowed, as a crashing reader would
        } else {
            std::thread::sleep(Duration::from_millis(5));
        }
    }
    let _c = cands.receive();
    println!("HOLDING {}", held.len());
    std::thread::sleep(Duration::from_secs(120));
}

#[test]
fn a_crashed_subscriber_changes_nothing_for_the_driver_or_the_scorer() {
    use std::io::BufRead;
    let s = sim(Faults::default());
    let mut d = start_daemon("crashsub", s.addr, None);
    wait_notify(&d, "READY=1", Duration::from_secs(20));
    let mut child = Command::new(std::env::current_exe().unwrap())
        .args([
            "--exact",
            "subscriber_child_process",
            "--ignored",
            "--nocapture",
        ])
        .env("PILEPOSE_TEST_CHILD_PREFIX", &d.prefix)
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let mut out = std::io::BufReader::new(child.stdout.take().unwrap());
    let mut line = String::new();
    while !line.starts_with("HOLDING") {
        line.clear();
        assert!(
            out.read_line(&mut line).unwrap() > 0,
            "the child ended early"
        );
    }
    assert_eq!(line.trim(), "HOLDING 2");
    child.kill().unwrap(); // SIGKILL while it holds borrowed samples
    child.wait().unwrap();
    let before = wait_status(&d.prefix, Duration::from_secs(10), |_| true);
    let after = wait_status(&d.prefix, Duration::from_secs(30), |st| {
        st.lines_published >= before.lines_published + 150
            && st.sweeps_scored >= before.sweeps_scored + 3
    });
    assert_eq!(after.lines_dropped, 0, "{after:?}");
    assert_eq!(after.scans_lost, 0, "{after:?}");
    assert_eq!(after.state, shm_types::daemon_state::STREAMING);
    // A new subscriber gets lines as before.
    assert_eq!(collect_lines(&d.prefix, 20).len(), 20);
    let (code, _) = sigterm(&mut d);
    assert_eq!(code, Some(0));
}

#[test]
fn run_sim_needs_no_hardware_and_no_config_file() {
    // The README's main command, with a TiM781 (no encoder inputs: tilt source "none").
    let (prefix, dir) = scratch("sim");
    let sock_path = dir.join("notify.sock");
    let notify = UnixDatagram::bind(&sock_path).unwrap();
    notify
        .set_read_timeout(Some(Duration::from_millis(100)))
        .unwrap();
    let child = Command::new(env!("CARGO_BIN_EXE_pileposed"))
        .args(["run", "--sim", "--device", "tim781", "--prefix", &prefix])
        .env("NOTIFY_SOCKET", &sock_path)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let mut d = Daemon {
        child,
        dir,
        notify,
        prefix,
    };
    wait_notify(&d, "READY=1", Duration::from_secs(20));
    let lines = collect_lines(&d.prefix, 10);
    assert_eq!(lines.len(), 10);
    for l in &lines {
        assert_eq!(l.header.beam_count, 811, "TiM781: 811 beams");
        assert_ne!(l.header.flags & line_flags::TILT_FIXED, 0);
        // --sim mounts the TiM fixed, 15° nose down, and tells the daemon so.
        assert!(
            l.beams
                .iter()
                .all(|b| (f64::from(b.tilt_rad) - 15f64.to_radians()).abs() < 1e-6)
        );
        assert!(
            l.beams.iter().filter(|b| b.range_m > 0.0).count() > 300,
            "the ground and the pile in view"
        );
    }
    let (code, _) = sigterm(&mut d);
    assert_eq!(code, Some(0));
}

#[test]
fn bench_with_a_localisation_reports_the_wait_from_the_last_beam() {
    // Five seconds: two or three sweeps of the twin cones, scored with poses coming at 50 Hz.
    let out = succeeded(Command::new(env!("CARGO_BIN_EXE_pileposed")).args([
        "bench",
        "--seconds",
        "5",
        "--localisation",
        "--json",
    ]));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["localisation"], true, "{v}");
    assert!(v["lines"].as_u64().unwrap() > 100, "{v}");
    let sweeps = v["sweeps"].as_u64().unwrap();
    assert!(sweeps >= 1, "{v}");
    // A sweep's last beam comes before the scorer takes the line holding it, so the latency
    // from the beam is never the shorter.
    let (beam, scoring) = (
        v["beam_to_candidates_median_ms"].as_f64().unwrap(),
        v["scoring_median_ms"].as_f64().unwrap(),
    );
    assert!(beam >= scoring && scoring > 0.0, "{v}");
}
