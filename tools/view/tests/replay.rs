//! Record `run --sim --approach` with `pile-view record`, then replay it three ways (the recording
//! crate's replayer, `pileposed replay` publishing as if live, `pile-eval replay`'s report): the
//! same candidates as the daemon published live, sweep by sweep.

mod common;

use iceoryx2::prelude::*;
use pilepose_recording::read::{self, Event};
use pilepose_recording::replay::{self, Replayer};
use shm_types::{AttackCandidates, candidate_flags};
use std::io::{BufRead, BufReader};
use std::process::{Command, Stdio};
use std::sync::atomic::AtomicBool;

#[test]
fn a_recorded_approach_replays_to_the_same_candidates_sweep_by_sweep() {
    let dir = std::env::temp_dir().join(format!("pile-view-replay-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("approach.mcap");
    let prefix = format!("ppt{}rec_", std::process::id());

    // The recorder first, so that it holds the daemon's whole life: the replay starts from the
    // same empty cloud and the same hysteresis as the live scorer did.
    let mut recorder = Command::new(env!("CARGO_BIN_EXE_pile-view"))
        .args(["record", file.to_str().unwrap(), "--seconds", "16"])
        .args(["--prefix", &prefix])
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut stderr = BufReader::new(recorder.stderr.take().unwrap());
    let mut line = String::new();
    while !line.contains("subscribed") {
        line.clear();
        assert!(stderr.read_line(&mut line).unwrap() > 0, "pile-view ended");
    }
    let daemon = {
        // The daemon under the recorder's prefix: `Daemon` makes its own, so start it by hand.
        let (cfg, sim) = pileposed::simulated::start(
            "lms111",
            "builtin:twin-cones",
            pileposed::simulated::Options {
                prefix: Some(prefix.clone()),
                approach: Some((20.0, 6.0, 1.0)),
                ..Default::default()
            },
        )
        .unwrap();
        let signals = pileposed::app::Signals::default();
        let stop = signals.stop.clone();
        let thread = std::thread::spawn(move || pileposed::app::run(cfg, None, &signals));
        (stop, thread, sim)
    };
    let status = recorder.wait().unwrap();
    daemon.0.store(true, std::sync::atomic::Ordering::SeqCst);
    daemon.1.join().unwrap().unwrap();
    drop(daemon.2);
    assert!(status.success());
    let bytes = std::fs::read(&file).unwrap();
    let _ = std::fs::remove_dir_all(&dir);

    let rec = read::read(&bytes).unwrap();
    assert!(rec.skipped.is_empty(), "{:?}", rec.skipped);
    assert!(rec.lines() > 600, "{} lines in 16 s", rec.lines());
    assert!(rec.poses() > 600, "{} poses in 16 s", rec.poses());
    assert!(rec.live.len() >= 5, "{} live sweeps", rec.live.len());
    // The events come in the scorer's order.
    assert!(rec.events.windows(2).all(|w| w[0].at_ns() <= w[1].at_ns()));
    assert!(matches!(rec.events[0], Event::Pose(_) | Event::Line(..)));

    // 1. The replayer, offline.
    let cfg = pilepose_config::Config::default();
    let mut r = Replayer::new(&cfg);
    let replayed: Vec<AttackCandidates> = rec
        .events
        .iter()
        .filter_map(|e| r.push(e))
        .map(|s| s.message)
        .collect();
    assert!(
        replayed.len() + 1 >= rec.live.len(),
        "{} replayed, {} live",
        replayed.len(),
        rec.live.len()
    );
    let mut compared = 0;
    let mut chosen = 0;
    let first_sweep = rec.live.iter().map(|c| c.sweep_id).min();
    let mut first_seen = 0;
    for live in &rec.live {
        let Some(again) = replayed.iter().find(|c| c.sweep_id == live.sweep_id) else {
            continue;
        };
        // The recorder subscribes before the daemon starts, the daemon's scorer when it does. The
        // scorer holds its first lines `pose-wait-s` for a first pose (its pose subscriber hears
        // the localisation a publish after its line subscriber hears the driver); if it still
        // placed lines unposed (its thread started more than that late, under load), it started
        // over at the first pose, flagging its first sweep, which the replay (every pose from the
        // start) does not do. Short of that, the poses the simulator published before the
        // scorer's pose subscriber existed are in the recording and were never the scorer's:
        // its first lines took a later first pose than the replay gives them (seen once in a
        // loaded CI run: the same choice and 0.04 % of volume, near-ties reordered 7 m apart).
        // Only the first sweep may be so; every later one must agree.
        let c = replay::compare(again, live);
        if live.flags & (candidate_flags::NO_POSE | candidate_flags::REBASED) != 0 {
            assert_eq!(Some(live.sweep_id), first_sweep, "{:#x}", live.flags);
            first_seen += 1;
            continue;
        }
        if Some(live.sweep_id) == first_sweep {
            assert!(c.volume_rel < 1e-2, "first sweep {}: {c:?}", live.sweep_id);
            first_seen += 1;
            continue;
        }
        assert!(c.same_choice, "sweep {}: {c:?}", live.sweep_id);
        assert!(c.max_position_m < 1e-3, "sweep {}: {c:?}", live.sweep_id);
        assert!(c.max_score_rel < 1e-4, "sweep {}: {c:?}", live.sweep_id);
        assert!(c.volume_rel < 1e-5, "sweep {}: {c:?}", live.sweep_id);
        compared += 1;
        chosen += usize::from(live.chosen >= 0);
    }
    assert!(
        compared + first_seen + 1 >= rec.live.len(),
        "{compared} of {}",
        rec.live.len()
    );
    assert!(
        chosen >= 3,
        "a choice held through the approach in {chosen} sweeps"
    );

    // 2. `pileposed replay --max`, published: a subscriber gets the replayer's sets.
    let mut replay_cfg = cfg.clone();
    replay_cfg.ipc.prefix = format!("ppt{}rpl_", std::process::id());
    let mut ipc = iceoryx2::config::Config::default();
    ipc.global.prefix = FileName::new(replay_cfg.ipc.prefix.as_bytes()).unwrap();
    let node = NodeBuilder::new()
        .config(&ipc)
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<ipc::Service>()
        .unwrap();
    let svc = shm_types::open::candidates(&node, Default::default()).unwrap();
    let sub = svc.subscriber_builder().buffer_size(8).create().unwrap();
    let mut published = Vec::new();
    let summary = pileposed::replay::run(
        &rec,
        &replay_cfg,
        pileposed::replay::Pace::Max,
        &AtomicBool::new(false),
        |_| {
            // Take each set as it goes out, before the next can overflow the queue.
            while let Ok(Some(s)) = sub.receive() {
                published.push(*s.payload());
            }
        },
    )
    .unwrap();
    while let Ok(Some(s)) = sub.receive() {
        published.push(*s.payload());
    }
    assert_eq!(summary.sweeps, replayed.len());
    assert_eq!((summary.lines, summary.poses), (rec.lines(), rec.poses()));
    // One scoring time per sweep, and the JSON summary carries their spread.
    assert_eq!(summary.scoring_ms.len(), summary.sweeps);
    assert!(summary.scoring_ms.iter().all(|&ms| ms > 0.0));
    let [median, p99, max] = summary.scoring_percentiles().unwrap();
    assert!(median <= p99 && p99 <= max, "{median} {p99} {max}");
    let j: serde_json::Value = serde_json::from_str(&summary.json()).unwrap();
    assert_eq!(j["sweeps"], summary.sweeps);
    assert!(
        (j["scoring_ms"]["max"].as_f64().unwrap() - max).abs() < 1e-3,
        "{j}"
    );
    assert_eq!(published.len(), replayed.len());
    for (p, r) in published.iter().zip(&replayed) {
        assert_eq!(p.sweep_id, r.sweep_id);
        let c = replay::compare(p, r);
        assert!(
            c.same_choice && c.max_position_m == 0.0 && c.max_score_rel == 0.0,
            "{c:?}"
        );
        // Stamps moved to now, by one offset.
        assert_eq!(
            p.sweep_end_ns - p.sweep_start_ns,
            r.sweep_end_ns - r.sweep_start_ns
        );
    }
    drop(node);
    pileposed::iox::remove_files(&replay_cfg.ipc.prefix);

    // 3. `pile-eval replay`'s report.
    let report = pilepose_tools::replay::run(
        &rec,
        &cfg,
        "the defaults",
        &mut pilepose_tools::progress::Progress::hidden(rec.events.len()),
    );
    let s = report.summary_json();
    assert_eq!(s["sweeps"], replayed.len());
    assert_eq!(s["compared"], compared + first_seen);
    for sweep in &report.sweeps {
        let Some(l) = &sweep.live else { continue };
        if Some(sweep.message.sweep_id) == first_sweep {
            continue; // the live scorer's start, above
        }
        assert!(l.same_choice, "sweep {}: {l:?}", sweep.message.sweep_id);
        assert!(
            l.max_position_m < 1e-3,
            "sweep {}: {l:?}",
            sweep.message.sweep_id
        );
    }
    // The first sweep aside (above), every compared sweep made the live choice.
    assert!(s["same_choice"].as_u64().unwrap() >= compared as u64, "{s}");
    assert!(report.text().contains(" same"));
    // Each sweep's scoring time (the call that took its last line), and their spread, in order.
    assert!(report.sweeps.iter().all(|s| s.scoring_ms > 0.0));
    let times = &s["scoring_ms"];
    let (median, p99, max) = (
        times["median"].as_f64().unwrap(),
        times["p99"].as_f64().unwrap(),
        times["max"].as_f64().unwrap(),
    );
    let slowest = report
        .sweeps
        .iter()
        .map(|s| s.scoring_ms)
        .fold(0.0, f64::max);
    assert!(
        0.0 < median && median <= p99 && p99 <= max && max == slowest,
        "{s}"
    );
    assert!(report.text().contains("scoring, from a sweep's last line"));
}
