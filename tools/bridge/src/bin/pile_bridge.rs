//! `pile-bridge`: a machine's candidates, status, volume and pile map over Zenoh.

use pilepose_bridge::bridge::{self, Options};
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

const HELP: &str = "\
pile-bridge: one machine's pilepose results over Zenoh, for a planner that sees the whole site

USAGE:
    pile-bridge --machine NAME [OPTIONS]

OPTIONS:
    --machine NAME     this machine's key chunk: pilepose/NAME/... (letters, digits, - _ .)
    --prefix NAME      iceoryx2 prefix of the machine's pileposed (default iox2_)
    --connect EP       a Zenoh endpoint to connect to, e.g. tcp/10.0.0.5:7447 (repeatable)
    --listen EP        a Zenoh endpoint to listen on, e.g. tcp/10.0.0.7:7447, this machine's
                       site-network address (repeatable; none by default: it listens nowhere)
    --multicast        find peers by multicast scouting (off unless asked; a site names them)
    --seconds S        stop after S seconds (default: until SIGTERM)
    --json             print what went out (samples, bytes, bytes per second) as JSON at the end
    -h, --help         this text

KEYS (JSON, application/json; docs/bridge.md has every field):
    pilepose/NAME/candidates   each sweep's attack poses, best first, and the chosen one
    pilepose/NAME/volume       each sweep's pile volume and ground plane
    pilepose/NAME/status       the daemon's state and counters, about once a second
    pilepose/NAME/pile_map     each sweep's piles as a sparse 0.5 m height map

EXIT STATUS:
    0 stopped on request or after --seconds; 1 Zenoh or iceoryx2 failed; 2 usage error

EXAMPLES:
    pile-bridge --machine loader-7 --connect tcp/10.0.0.5:7447
    pile-bridge --machine loader-7 --listen tcp/10.0.0.7:7447
    z_sub -k 'pilepose/*/candidates'          (any Zenoh subscriber, on the planner's side)
";

fn fail(code: i32, msg: impl std::fmt::Display) -> ! {
    eprintln!("pile-bridge: {msg}");
    std::process::exit(code)
}

fn main() {
    use lexopt::prelude::*;
    let mut p = lexopt::Parser::from_env();
    let bad = |e: lexopt::Error| -> ! { fail(2, format!("{e} (see --help)")) };
    let mut o = Options {
        machine: String::new(),
        prefix: "iox2_".into(),
        connect: Vec::new(),
        listen: Vec::new(),
        multicast: false,
        seconds: None,
    };
    let mut json = false;
    while let Some(arg) = p.next().unwrap_or_else(|e| bad(e)) {
        match arg {
            Short('h') | Long("help") => {
                print!("{HELP}");
                return;
            }
            Long("machine") => {
                o.machine = p
                    .value()
                    .and_then(|v| v.string())
                    .unwrap_or_else(|e| bad(e))
            }
            Long("prefix") => {
                o.prefix = p
                    .value()
                    .and_then(|v| v.string())
                    .unwrap_or_else(|e| bad(e))
            }
            Long("connect") => o.connect.push(
                p.value()
                    .and_then(|v| v.string())
                    .unwrap_or_else(|e| bad(e)),
            ),
            Long("listen") => o.listen.push(
                p.value()
                    .and_then(|v| v.string())
                    .unwrap_or_else(|e| bad(e)),
            ),
            Long("multicast") => o.multicast = true,
            Long("seconds") => {
                o.seconds = Some(p.value().and_then(|v| v.parse()).unwrap_or_else(|e| bad(e)))
            }
            Long("json") => json = true,
            other => bad(other.unexpected()),
        }
    }
    if o.machine.is_empty() {
        fail(2, "--machine NAME is needed (see --help)");
    }
    if !pilepose_bridge::encode::valid_machine(&o.machine) {
        fail(2, bridge::BridgeError::Machine(o.machine.clone()));
    }
    let stop = Arc::new(AtomicBool::new(false));
    for sig in signal_hook::consts::TERM_SIGNALS {
        if let Err(e) = signal_hook::flag::register(*sig, Arc::clone(&stop)) {
            fail(1, format!("cannot install signal handlers: {e}"));
        }
    }
    let summary = bridge::run(&o, &stop, || {
        eprintln!(
            "pile-bridge: {} (prefix {}) on Zenoh as pilepose/{}/…",
            o.machine, o.prefix, o.machine
        )
    })
    .unwrap_or_else(|e| fail(1, e));
    if json {
        println!("{}", summary.json());
    }
}
