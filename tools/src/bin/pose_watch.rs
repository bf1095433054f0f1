//! `pose-watch`: subscribe to pileposed's iceoryx2 services and print what arrives.

use iceoryx2::prelude::*;
use pilepose_tools::args::number;
use shm_types::{daemon_state, line_flags, monotonic_ns};
use std::time::{Duration, Instant};

const HELP: &str = "\
pose-watch: print what pileposed publishes (scan lines, attack candidates, status)

USAGE:
    pose-watch lines|candidates|status [OPTIONS]

    lines        one line per scan line: sequence, scan counter, beams, echoes, tilt at the first and
                 last beam, sweep id, gaps and flags, publish→receive latency
    candidates   per sweep: the cloud, pile volume, ground plane, flags, and each candidate (the
                 chosen one starred) with its position, heading, score and all eight quantities
    status       the daemon's state and counters whenever they are published

OPTIONS:
    --json           one JSON object per message per line
    --count N        stop after N messages (exit 0)
    --timeout S      stop after S seconds; exit 3 if fewer than --count messages arrived
    --prefix NAME    iceoryx2 prefix of the daemon (default iox2_)
    -h, --help       this help

EXIT STATUS:
    0 done; 2 usage error or the services cannot be opened; 3 timed out before --count messages

EXAMPLES:
    pose-watch lines --count 10
    pose-watch status --json --count 1
    pose-watch candidates --timeout 30
    pose-watch lines --json --prefix test_ | jq .tilt_first_deg
";

struct Args {
    what: String,
    json: bool,
    count: Option<u64>,
    timeout: Option<f64>,
    prefix: String,
}

fn parse() -> Result<Args, String> {
    use lexopt::prelude::*;
    let mut a = Args {
        what: String::new(),
        json: false,
        count: None,
        timeout: None,
        prefix: "iox2_".into(),
    };
    let mut p = lexopt::Parser::from_env();
    while let Some(arg) = p.next().map_err(|e| e.to_string())? {
        match arg {
            Long("json") => a.json = true,
            Long("count") => a.count = Some(number(&mut p, "count")?),
            Long("timeout") => a.timeout = Some(number(&mut p, "timeout")?),
            Long("prefix") => {
                a.prefix = p
                    .value()
                    .map_err(|e| e.to_string())?
                    .string()
                    .map_err(|e| e.to_string())?
            }
            Short('h') | Long("help") => {
                print!("{HELP}");
                std::process::exit(0);
            }
            Value(v) if a.what.is_empty() => a.what = v.string().map_err(|e| e.to_string())?,
            other => return Err(other.unexpected().to_string()),
        }
    }
    if !["lines", "candidates", "status"].contains(&a.what.as_str()) {
        return Err("say what to watch: lines, candidates or status (see --help)".into());
    }
    Ok(a)
}

fn fail(code: i32, msg: impl std::fmt::Display) -> ! {
    eprintln!("pose-watch: {msg}");
    std::process::exit(code)
}

fn open_fail<T>(prefix: &str, e: &dyn std::fmt::Debug) -> T {
    fail(
        2,
        format!("cannot open the service (is pileposed running with prefix {prefix:?}?): {e:?}"),
    )
}

fn flag_names(flags: u32) -> String {
    let names = [
        (line_flags::GAP_BEFORE, "gap"),
        (line_flags::TILT_REVERSAL, "reversal"),
        (line_flags::TILT_EXTRAPOLATED, "extrapolated"),
        (line_flags::TILT_FIXED, "fixed-tilt"),
        (line_flags::SWEEP_START, "sweep-start"),
        (line_flags::AFTER_RECONNECT, "after-reconnect"),
        (line_flags::DEVICE_RESTART, "device-restart"),
        (line_flags::SWEEP_END, "sweep-end"),
    ];
    names
        .iter()
        .filter(|(b, _)| flags & b != 0)
        .map(|(_, n)| *n)
        .collect::<Vec<_>>()
        .join(",")
}

fn candidate_flag_names(flags: u32) -> String {
    use shm_types::candidate_flags as f;
    let names = [
        (f::NO_SCORER, "no-scorer"),
        (f::NO_PILE, "no-pile"),
        (f::HELD, "held"),
        (f::NEW_CHOICE, "new-choice"),
        (f::STALE_POSE, "stale-pose"),
        (f::NO_POSE, "no-pose"),
        (f::NO_GROUND, "no-ground"),
        (f::CUT, "cut"),
        (f::CHOSEN_GONE, "chosen-gone"),
        (f::REBASED, "rebased"),
        (f::BAD_POSE, "bad-pose"),
        (f::REGISTRATION_HELD, "registration-held"),
        (f::CHOSEN_UNSEEN, "chosen-unseen"),
    ];
    names
        .iter()
        .filter(|(b, _)| flags & b != 0)
        .map(|(_, n)| *n)
        .collect::<Vec<_>>()
        .join(",")
}

fn ground_tilt_deg(c: &shm_types::AttackCandidates) -> f64 {
    c.ground_normal[2].clamp(-1.0, 1.0).acos().to_degrees()
}

fn candidates_text(c: &shm_types::AttackCandidates) -> String {
    use std::fmt::Write as _;
    let mut s = String::new();
    let latency_ms = c.published_ns.saturating_sub(c.last_line_ns) as f64 / 1e6;
    let _ = writeln!(
        s,
        "sweep {}: {} lines, {} points ({} pile, {} ground), {} pile(s) {:.1} m³, ground tilt {:.2}° offset {:.3} m, method {}, {} candidates, chosen {} (track {}), {:.1} ms after its last line{}",
        c.sweep_id,
        c.lines,
        c.cloud_points,
        c.pile_points,
        c.ground_points,
        c.piles,
        c.pile_volume_m3,
        ground_tilt_deg(c),
        c.ground_offset,
        shm_types::method::name(c.method),
        c.count,
        c.chosen,
        c.chosen_track,
        latency_ms,
        match candidate_flag_names(c.flags) {
            f if f.is_empty() => String::new(),
            f => format!("  [{f}]"),
        }
    );
    if c.registration_chunks > 0 {
        let t = c.registration_translation;
        let _ = writeln!(
            s,
            "  registration: ({:+.3}, {:+.3}, {:+.3}) m, {:+.3}° over {} chunks ({} held)",
            t[0],
            t[1],
            t[2],
            c.registration_yaw_rad.to_degrees(),
            c.registration_chunks,
            c.registration_held_chunks
        );
    }
    let names = shm_types::quantity::NAMES;
    for (i, k) in c.candidates[..(c.count as usize).min(c.candidates.len())]
        .iter()
        .enumerate()
    {
        let q: Vec<String> = names
            .iter()
            .zip(k.quantities)
            .map(|(n, v)| format!("{n} {v:.3}"))
            .collect();
        let _ = writeln!(
            s,
            "  {} ({:8.2}, {:8.2}, {:6.2}) heading {:7.1}°  score {:7.3}  {:5.2} m³  cover {:3.0}%  {}",
            if i as i32 == c.chosen { "*" } else { " " },
            k.position[0],
            k.position[1],
            k.position[2],
            k.heading_rad.to_degrees(),
            k.score,
            k.volume_m3,
            k.coverage * 100.0,
            q.join(" ")
        );
    }
    s
}

fn candidates_json(c: &shm_types::AttackCandidates) -> String {
    let names = shm_types::quantity::NAMES;
    let list: Vec<String> = c.candidates[..(c.count as usize).min(c.candidates.len())]
        .iter()
        .map(|k| {
            let q: Vec<String> = names
                .iter()
                .zip(k.quantities)
                .map(|(n, v)| format!("\"{n}\":{v}"))
                .collect();
            format!(
                "{{\"position\":[{},{},{}],\"heading_deg\":{:.3},\"score\":{},\"volume_m3\":{},\"coverage\":{},{}}}",
                k.position[0],
                k.position[1],
                k.position[2],
                k.heading_rad.to_degrees(),
                k.score,
                k.volume_m3,
                k.coverage,
                q.join(",")
            )
        })
        .collect();
    format!(
        "{{\"sweep_id\":{},\"lines\":{},\"cloud_points\":{},\"pile_points\":{},\"ground_points\":{},\"piles\":{},\"pile_volume_m3\":{},\"ground_plane\":{{\"normal\":[{},{},{}],\"offset\":{}}},\"method\":\"{}\",\"count\":{},\"chosen\":{},\"chosen_track\":{},\"flags\":{},\"flag_names\":\"{}\",\"sweep_start_ns\":{},\"sweep_end_ns\":{},\"last_line_ns\":{},\"published_ns\":{},\"sweeps_scored\":{},\"cloud_evictions\":{},\"lines_missed\":{},\"cloud_origin\":[{},{},{}],\"cloud_rebases\":{},\"cloud_out_of_range\":{},\"mixed_pixels\":{},\"poses_accepted\":{},\"poses_rejected_content\":{},\"poses_rejected_stamp\":{},\"registration\":{{\"translation\":[{},{},{}],\"yaw_deg\":{},\"chunks\":{},\"held_chunks\":{}}},\"candidates\":[{}]}}",
        c.sweep_id,
        c.lines,
        c.cloud_points,
        c.pile_points,
        c.ground_points,
        c.piles,
        c.pile_volume_m3,
        c.ground_normal[0],
        c.ground_normal[1],
        c.ground_normal[2],
        c.ground_offset,
        shm_types::method::name(c.method),
        c.count,
        c.chosen,
        c.chosen_track,
        c.flags,
        candidate_flag_names(c.flags),
        c.sweep_start_ns,
        c.sweep_end_ns,
        c.last_line_ns,
        c.published_ns,
        c.sweeps_scored,
        c.cloud_evictions,
        c.lines_missed,
        c.cloud_origin[0],
        c.cloud_origin[1],
        c.cloud_origin[2],
        c.cloud_rebases,
        c.cloud_out_of_range,
        c.mixed_pixels,
        c.poses_accepted,
        c.poses_rejected_content,
        c.poses_rejected_stamp,
        c.registration_translation[0],
        c.registration_translation[1],
        c.registration_translation[2],
        c.registration_yaw_rad.to_degrees(),
        c.registration_chunks,
        c.registration_held_chunks,
        list.join(",")
    )
}

fn main() {
    let a = parse().unwrap_or_else(|e| fail(2, e));
    let mut cfg = iceoryx2::config::Config::default();
    cfg.global.prefix =
        FileName::new(a.prefix.as_bytes()).unwrap_or_else(|e| fail(2, format!("--prefix: {e:?}")));
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        let _ = signal_hook::flag::register(sig, std::sync::Arc::clone(&stop));
    }
    let node = NodeBuilder::new()
        .config(&cfg)
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<ipc::Service>()
        .unwrap_or_else(|e| fail(2, format!("cannot create an iceoryx2 node: {e:?}")));
    let started = Instant::now();
    let mut seen = 0u64;
    let done = |seen: u64| a.count.is_some_and(|c| seen >= c);
    let timed_out = || {
        a.timeout
            .is_some_and(|t| started.elapsed().as_secs_f64() >= t)
    };
    match a.what.as_str() {
        "lines" => {
            let svc = shm_types::open::scan_lines(&node, Default::default())
                .unwrap_or_else(|e| open_fail(&a.prefix, &e));
            let sub = svc
                .subscriber_builder()
                .create()
                .unwrap_or_else(|e| open_fail(&a.prefix, &e));
            // The daemon notifies this event after every line: wait on it instead of polling.
            let wake = shm_types::open::scan_line_event(&node)
                .ok()
                .and_then(|ev| ev.listener_builder().create().ok());
            let mut last_seq: Option<u64> = None;
            while !done(seen) && !timed_out() && !stop.load(std::sync::atomic::Ordering::Relaxed) {
                let Ok(Some(s)) = sub.receive() else {
                    match &wake {
                        Some(l) => {
                            let _ = l.timed_wait(|_| {}, Duration::from_millis(100));
                        }
                        None => std::thread::sleep(Duration::from_millis(2)),
                    }
                    continue;
                };
                let h = *s.user_header();
                let latency_us = monotonic_ns().saturating_sub(h.published_ns) as f64 / 1000.0;
                let missed = last_seq.map_or(0, |l| h.sequence.saturating_sub(l + 1));
                last_seq = Some(h.sequence);
                let hits = s.payload().iter().filter(|b| b.range_m > 0.0).count();
                if a.json {
                    println!(
                        "{{\"sequence\":{},\"scan_counter\":{},\"telegram_counter\":{},\"beams\":{},\"echoes\":{},\"hits\":{},\"tilt_first_deg\":{:.5},\"tilt_last_deg\":{:.5},\"sweep_id\":{},\"scans_lost_before\":{},\"missed_lines\":{},\"flags\":{},\"device_start_us\":{},\"first_beam_ns\":{},\"latency_us\":{:.1}}}",
                        h.sequence,
                        h.scan_counter,
                        h.telegram_counter,
                        h.beam_count,
                        h.echo_count,
                        hits,
                        f64::from(h.tilt_first_rad).to_degrees(),
                        f64::from(h.tilt_last_rad).to_degrees(),
                        h.sweep_id,
                        h.scans_lost_before,
                        missed,
                        h.flags,
                        h.device_start_us,
                        h.first_beam_ns,
                        latency_us
                    );
                } else {
                    println!(
                        "line {:>7} scan {:>5} {:>4} beams × {} echo  tilt {:>7.3}° → {:>7.3}°  sweep {:>4}  lost {} missed {}  {:.0} µs  {}",
                        h.sequence,
                        h.scan_counter,
                        h.beam_count,
                        h.echo_count,
                        f64::from(h.tilt_first_rad).to_degrees(),
                        f64::from(h.tilt_last_rad).to_degrees(),
                        h.sweep_id,
                        h.scans_lost_before,
                        missed,
                        latency_us,
                        flag_names(h.flags)
                    );
                }
                seen += 1;
            }
        }
        "candidates" => {
            let svc = shm_types::open::candidates(&node, Default::default())
                .unwrap_or_else(|e| open_fail(&a.prefix, &e));
            let sub = svc
                .subscriber_builder()
                .create()
                .unwrap_or_else(|e| open_fail(&a.prefix, &e));
            // The daemon notifies after every set: sleep on that, waking now and then to see the
            // deadline and Ctrl-C.
            let wake = shm_types::open::candidates_event(&node)
                .unwrap_or_else(|e| open_fail(&a.prefix, &e))
                .listener_builder()
                .create()
                .unwrap_or_else(|e| open_fail(&a.prefix, &e));
            while !done(seen) && !timed_out() && !stop.load(std::sync::atomic::Ordering::Relaxed) {
                let Ok(Some(s)) = sub.receive() else {
                    let _ = wake.timed_wait(|_| {}, Duration::from_millis(100));
                    continue;
                };
                let c = *s.payload();
                if a.json {
                    println!("{}", candidates_json(&c));
                } else {
                    print!("{}", candidates_text(&c));
                }
                seen += 1;
            }
        }
        _ => {
            let svc = shm_types::open::status(&node, Default::default())
                .unwrap_or_else(|e| open_fail(&a.prefix, &e));
            let sub = svc
                .subscriber_builder()
                .create()
                .unwrap_or_else(|e| open_fail(&a.prefix, &e));
            while !done(seen) && !timed_out() && !stop.load(std::sync::atomic::Ordering::Relaxed) {
                let Ok(Some(s)) = sub.receive() else {
                    std::thread::sleep(Duration::from_millis(20));
                    continue;
                };
                let st = *s.payload();
                if a.json {
                    println!(
                        "{{\"state\":\"{}\",\"connects\":{},\"reconnects\":{},\"frames\":{},\"checksum_errors\":{},\"resyncs\":{},\"scans\":{},\"scans_lost\":{},\"duplicates\":{},\"watchdog_trips\":{},\"lines_published\":{},\"lines_dropped\":{},\"sweep_id\":{},\"sweeps_scored\":{},\"cloud_points\":{},\"cloud_evictions\":{},\"cloud_rebases\":{},\"cloud_out_of_range\":{},\"mixed_pixels\":{},\"poses_accepted\":{},\"poses_rejected_content\":{},\"poses_rejected_stamp\":{},\"device_restarts\":{},\"disconnects\":{},\"connect_failures\":{},\"device_errors\":{},\"tilt_datagrams\":{},\"tilt_foreign\":{},\"tilt_bad\":{},\"scan_rate_hz\":{},\"last_error\":{:?}}}",
                        daemon_state::name(st.state),
                        st.connects,
                        st.reconnects,
                        st.frames,
                        st.checksum_errors,
                        st.resyncs,
                        st.scans,
                        st.scans_lost,
                        st.duplicates,
                        st.watchdog_trips,
                        st.lines_published,
                        st.lines_dropped,
                        st.sweep_id,
                        st.sweeps_scored,
                        st.cloud_points,
                        st.cloud_evictions,
                        st.cloud_rebases,
                        st.cloud_out_of_range,
                        st.mixed_pixels,
                        st.poses_accepted,
                        st.poses_rejected_content,
                        st.poses_rejected_stamp,
                        st.device_restarts,
                        st.disconnects,
                        st.connect_failures,
                        st.device_errors,
                        st.tilt_datagrams,
                        st.tilt_foreign,
                        st.tilt_bad,
                        st.scan_rate_hz,
                        st.error()
                    );
                } else {
                    println!(
                        "{:<11} scans {} ({:.0} Hz) lost {} dup {} | connects {} reconnects {} watchdog {} restarts {} | checksum {} resyncs {} | lines {} dropped {} | sweep {} scored {} cloud {} evicted {}{}{}{}{}{}",
                        daemon_state::name(st.state),
                        st.scans,
                        st.scan_rate_hz,
                        st.scans_lost,
                        st.duplicates,
                        st.connects,
                        st.reconnects,
                        st.watchdog_trips,
                        st.device_restarts,
                        st.checksum_errors,
                        st.resyncs,
                        st.lines_published,
                        st.lines_dropped,
                        st.sweep_id,
                        st.sweeps_scored,
                        st.cloud_points,
                        st.cloud_evictions,
                        if st.cloud_rebases + st.cloud_out_of_range > 0 {
                            format!(
                                " rebased {} out-of-range {}",
                                st.cloud_rebases, st.cloud_out_of_range
                            )
                        } else {
                            String::new()
                        },
                        if st.mixed_pixels > 0 {
                            format!(" mixed-pixels {}", st.mixed_pixels)
                        } else {
                            String::new()
                        },
                        if st.poses_rejected_content + st.poses_rejected_stamp > 0 {
                            format!(
                                " | poses {} refused {} (content) {} (stamp)",
                                st.poses_accepted,
                                st.poses_rejected_content,
                                st.poses_rejected_stamp
                            )
                        } else {
                            String::new()
                        },
                        if st.tilt_datagrams + st.tilt_foreign + st.tilt_bad > 0 {
                            format!(
                                " | tilt {} foreign {} bad {}",
                                st.tilt_datagrams, st.tilt_foreign, st.tilt_bad
                            )
                        } else {
                            String::new()
                        },
                        if st.error().is_empty() {
                            String::new()
                        } else {
                            format!(" | last error: {}", st.error())
                        }
                    );
                }
                seen += 1;
            }
        }
    }
    if a.count.is_some_and(|c| seen < c) {
        fail(3, format!("timed out after {seen} message(s)"));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_candidate_flag_has_a_name_of_its_own() {
        let mut seen = std::collections::HashSet::new();
        for (bit, rust_name) in shm_types::candidate_flags::ALL {
            let name = candidate_flag_names(bit);
            assert_eq!(name, rust_name.to_lowercase().replace('_', "-"));
            assert!(seen.insert(name));
        }
    }
}
