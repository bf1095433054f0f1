//! `pile-view`: what pileposed sees, live in Foxglove and recorded as MCAP.

use pilepose_view::viewer::{self, Options};
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

const HELP: &str = "\
pile-view: what pileposed sees, live in Foxglove (WebSocket) and recorded as MCAP

USAGE:
    pile-view [live] [OPTIONS]            serve the Foxglove WebSocket protocol on 127.0.0.1 (and
                                          write MCAP too with --mcap) until Ctrl-C
    pile-view record FILE.mcap [OPTIONS]  write what a bug report needs to FILE.mcap (scan lines,
                                          tilt, vehicle poses, candidates, status, the scored
                                          clouds), no server, for --seconds

OPTIONS:
    --prefix NAME     iceoryx2 prefix of the daemon (default iox2_)
    --host ADDR       WebSocket listen address (default 127.0.0.1)
    --port N          WebSocket port (default 8765; 0 picks a free one, printed on stderr)
    --mcap FILE       live: also write FILE.mcap
    --seconds S       stop after S seconds (record: default 60; live: never)
    --config FILE     the daemon's TOML; its [mount] places the scan lines and the lidar frame
                      (default: the built-in simulator's mount, as `pileposed run --sim` uses);
                      the file is kept in the MCAP, so that a replay scores with it
    --json            print the summary (messages per topic, sweeps) as one JSON object
    -h, --help        this text

CHANNELS:
    /pilepose/scan_lines    PointCloud: every scan line through the mount and the pose at each beam
    /pilepose/cloud         PointCloud: each sweep's scored cloud, coloured by class
    /pilepose/ground        SceneUpdate: the ground plane and the pile's volume
    /pilepose/candidates    SceneUpdate: the candidates as arrows, the chosen one red, with scores
    /tf                     FrameTransforms: world → site → vehicle → tilt_unit → lidar
    /pilepose/log           Log: state changes, errors, choices
    /pilepose/candidates_json, /pilepose/status_json   every field, with monotonic stamps
    /pilepose/stamps/<topic>  the daemon's CLOCK_MONOTONIC stamp of each message on <topic> (the
                            typed channels above), at its log time
    /pilepose/raw/*         (MCAP only) the iceoryx2 samples byte for byte, for replay
  Points and markers are in the `site` frame (the first place the data showed), so that UTM-sized
  coordinates keep millimetres in Foxglove's f32 drawing. Log times are wall-clock; the daemon's
  CLOCK_MONOTONIC stamps are in the JSON channels, the scene entities' metadata and the raw ones.
  docs/foxglove/pilepose-layout.json is a Foxglove layout that shows it all.

EXIT STATUS:
    0 stopped on request or after --seconds
    1 failed: the port is taken, the file cannot be written, iceoryx2 failed; or `record` got
      nothing from the daemon (is it running with this --prefix?)
    2 usage error

EXAMPLES:
    pileposed run --sim &
    pile-view                                   (then in Foxglove: Open connection → ws://127.0.0.1:8765)
    pile-view --mcap session.mcap               (watch and record)
    pile-view record bug.mcap --seconds 30      (what to attach to a bug report)
    pile-view record run.mcap --seconds 10 --json | jq .messages
";

fn fail(code: i32, msg: impl std::fmt::Display) -> ! {
    eprintln!("pile-view: {msg}");
    std::process::exit(code)
}

fn main() {
    use lexopt::prelude::*;
    let mut p = lexopt::Parser::from_env();
    let mut record: Option<PathBuf> = None;
    let mut mode: Option<String> = None;
    let mut prefix = "iox2_".to_owned();
    let mut host = "127.0.0.1".to_owned();
    let mut port = 8765u16;
    let mut mcap: Option<PathBuf> = None;
    let mut seconds: Option<f64> = None;
    let mut config: Option<String> = None;
    let mut json = false;
    let bad = |e: lexopt::Error| -> ! { fail(2, format!("{e} (see --help)")) };
    while let Some(arg) = p.next().unwrap_or_else(|e| bad(e)) {
        match arg {
            Short('h') | Long("help") => {
                print!("{HELP}");
                return;
            }
            Long("prefix") => {
                prefix = p
                    .value()
                    .and_then(|v| v.string())
                    .unwrap_or_else(|e| bad(e))
            }
            Long("host") => {
                host = p
                    .value()
                    .and_then(|v| v.string())
                    .unwrap_or_else(|e| bad(e))
            }
            Long("port") => port = p.value().and_then(|v| v.parse()).unwrap_or_else(|e| bad(e)),
            Long("mcap") => mcap = Some(p.value().map(PathBuf::from).unwrap_or_else(|e| bad(e))),
            Long("seconds") => {
                let s: f64 = p.value().and_then(|v| v.parse()).unwrap_or_else(|e| bad(e));
                if !(s.is_finite() && s >= 0.0) {
                    fail(2, format!("--seconds {s}: must be a number of seconds ≥ 0"));
                }
                seconds = Some(s);
            }
            Long("config") => {
                config = Some(
                    p.value()
                        .and_then(|v| v.string())
                        .unwrap_or_else(|e| bad(e)),
                )
            }
            Long("json") => json = true,
            Value(v) if mode.is_none() => mode = Some(v.string().unwrap_or_else(|e| bad(e))),
            Value(v) if mode.as_deref() == Some("record") && record.is_none() => {
                record = Some(PathBuf::from(v))
            }
            other => bad(other.unexpected()),
        }
    }
    let recording = match mode.as_deref() {
        None | Some("live") => false,
        Some("record") => true,
        Some(other) => fail(
            2,
            format!("unknown command {other:?} (live, record; see --help)"),
        ),
    };
    if recording && record.is_none() {
        fail(2, "record needs a FILE.mcap");
    }
    let (mount, config_text) = match &config {
        Some(path) => {
            let cfg = pilepose_config::load(path).unwrap_or_else(|e| fail(2, e));
            let text =
                std::fs::read_to_string(path).unwrap_or_else(|e| fail(2, format!("{path}: {e}")));
            (cfg.mount, Some(text))
        }
        None => (Default::default(), None),
    };
    let opts = Options {
        prefix,
        server: (!recording).then(|| (host.clone(), port)),
        mcap: if recording { record } else { mcap },
        mount,
        seconds: if recording {
            Some(seconds.unwrap_or(60.0))
        } else {
            seconds
        },
        config_text,
    };
    let stop = Arc::new(AtomicBool::new(false));
    for sig in signal_hook::consts::TERM_SIGNALS {
        if let Err(e) = signal_hook::flag::register(*sig, Arc::clone(&stop)) {
            fail(1, format!("cannot install signal handlers: {e}"));
        }
    }
    if let Some(path) = &opts.mcap {
        eprintln!("pile-view: writing {}", path.display());
    }
    let summary = viewer::run(&opts, &stop, |port| {
        if let Some(port) = port {
            eprintln!(
                "pile-view: Foxglove WebSocket on ws://{host}:{port} (in Foxglove: Open connection → Foxglove WebSocket)"
            );
        }
        eprintln!("pile-view: subscribed to pileposed's services (prefix {})", opts.prefix);
    })
    .unwrap_or_else(|e| fail(1, e));
    if json {
        println!("{}", summary.json());
    } else {
        let total: u64 = summary.messages.values().sum();
        eprintln!(
            "pile-view: {total} messages over {} topics, {} sweeps",
            summary.messages.len(),
            summary.sweeps
        );
    }
    if recording && summary.messages.is_empty() {
        fail(
            1,
            format!(
                "nothing came from the daemon in {} s (is pileposed running with --prefix {}?)",
                opts.seconds.unwrap_or_default(),
                opts.prefix
            ),
        );
    }
}
