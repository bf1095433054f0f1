//! `sick-sim`: a simulated SICK device with a tilt unit, scanning a scene, on TCP (CoLa A and B).

use pilepose_tools::args::number;
use pilepose_tools::logging;
use pilepose_tools::sim::cli;
use pilepose_tools::sim::device::DeviceModel;
use pilepose_tools::sim::scanner::{TiltProfile, VehiclePath};
use pilepose_tools::sim::scene::Scene;
use pilepose_tools::sim::server::{self, Faults, SimConfig};
use pilepose_tools::sim::{replay, truth};
use std::io::Write;
use std::net::SocketAddr;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::time::{Duration, Instant};

const HELP: &str = "\
sick-sim: a simulated SICK lidar on a tilt unit, scanning a scene, speaking CoLa A and CoLa B on TCP

USAGE:
    sick-sim [OPTIONS]

DEVICE AND SCENE:
    --device lms111|lms511|tim781   device model (default lms111): its frequencies, resolutions,
                                    field of view, echoes, RSSI, telegram version and answers
                                    e.g. --device lms511
    --scene builtin:NAME|FILE.toml  the world (default builtin:twin-cones; built-ins: twin-cones,
                                    cone, flat, pile-ramp, far-pile, ramps, ramp-touching,
                                    tilted-ground, heap-rough-low|mid|high, heap-boulders,
                                    heap-old-scoop, heap-toe, heaps-touching); see
                                    sim/src/scene.rs and heap.rs for the TOML keys
                                    e.g. --scene my-site.toml
    --listen ADDR:PORT              where to listen (default 127.0.0.1:2112; port 0 picks one, and
                                    the line `listening ADDR:PORT` on stdout says which)
                                    e.g. --listen 127.0.0.1:0
    --seed N                        noise and faults are the same for the same seed (default 1)
                                    e.g. --seed 7
    --replay FILE                   stream the scans of a capture (anything telegram-dump reads)
                                    with their original timing instead of the scene's
                                    e.g. --replay ../shared/data/sick/sick_scan_xd__20210302_lms111.pcapng.json
    --truth-out FILE                write the scene's ground truth as JSON and go on
                                    e.g. --truth-out truth.json
    --duration S                    stop after S seconds (default: run until Ctrl-C / SIGTERM)
                                    e.g. --duration 30

A MOVING MACHINE AND A BUCKET (built-ins also: pile-ramp, ramps, ramp-touching, far-pile, tilted-ground):
    --approach FROM,TO[,SPEED]      the machine drives along the scanner's heading from FROM m to
                                    TO m before the nearest pile's foot at SPEED m/s (default 1);
                                    the scanner's --position/--yaw-deg are then its mount on it
                                                                          e.g. --approach 20,6,1
    --scoop T,X,Y,HEADING[,W,D]     at sim second T a bucket W m wide (2.5) takes D m (1.5) out
                                    of the piles, entering at (X, Y) heading HEADING degrees
                                    (repeatable)                          e.g. --scoop 12,8,2.2,0
    --pose-prefix NAME              publish the machine's true pose on pilepose/v1/vehicle/pose
                                    under iceoryx2 prefix NAME, 50 Hz, as a localisation would
                                                                          e.g. --pose-prefix iox2_
    --site X,Y,Z[,YAW]              the scene's origin in the world the poses are published in,
                                    turned YAW degrees (GNSS in UTM or a site grid; the scans
                                    are unchanged)          e.g. --site 512345.6,6543210.9,120,30
    --poses-after S                 publish no pose before sim second S (a localisation that
                                    starts late)                          e.g. --poses-after 5
    --follow-poses                  with --pose-prefix: read the poses another process publishes
                                    there and scan from where they put the machine, instead of
                                    publishing any (a planner drives it)

SCANNER (override the scene file's [scanner] table):
    --position X,Y,Z           tilt axis in the world, m (default 0,0,3)   e.g. --position 0,0,2.5
    --yaw-deg D                heading of the unit (default 0)             e.g. --yaw-deg 15
    --mount-offset X,Y,Z       optical centre from the tilt axis, m        e.g. --mount-offset 0.05,0,0.1
    --tilt-min-deg D           lowest tilt, nose up negative (default -10) e.g. --tilt-min-deg -5
    --tilt-max-deg D           highest tilt (default 30)                   e.g. --tilt-max-deg 40
    --sweep-speed-deg-s D      tilt speed (default 20)                     e.g. --sweep-speed-deg-s 30
    --profile triangular|sinusoidal   nodding profile (default triangular) e.g. --profile sinusoidal
    --noise-m M                range noise, 1 sigma (default 0.01)         e.g. --noise-m 0.02
    --max-range-m M            no echo beyond (default 40)                 e.g. --max-range-m 60
    --grazing-limit-deg D      no echo beyond this incidence (default 86)  e.g. --grazing-limit-deg 80
    --mixed-pixels P           mixed-pixel probability at edges (default 0) e.g. --mixed-pixels 0.3
    --ticks-per-rad T          encoder resolution (default 65536/2pi)      e.g. --ticks-per-rad 20000
    --encoder-offset-ticks N   encoder reading at tilt 0 (default 74560)   e.g. --encoder-offset-ticks 0
    --encoder-direction 1|-1   counting direction (default 1)              e.g. --encoder-direction -1
    The encoder block goes into every scan once a client writes LMDscandatacfg with the encoder
    flag (LMS111, LMS511).

CLOCK AND ENCODER DATAGRAMS:
    --virtual-clock            stream as fast as the client reads, timestamps still consistent
    --clock-start-us N         device µs counter at power-on (default 0; 4294000000 crosses the
                               71.6-min wrap in 16 s)                       e.g. --clock-start-us 4294000000
    --clock-drift-ppm X        device clock drift against the host         e.g. --clock-drift-ppm 50
    --encoder-udp ADDR:PORT    send tilt-encoder datagrams there (format: driver-sick
                               encoder_datagram.rs)                         e.g. --encoder-udp 127.0.0.1:5600
    --encoder-rate HZ          encoder datagrams per second (default 200)  e.g. --encoder-rate 500

FAULTS (each fires once, after the given number of scans sent in total, unless it says every):
    --close-after N                 close the connection                 e.g. --close-after 100
    --silent-after N --silent-for S go silent, connection kept open      e.g. --silent-after 50 --silent-for 3
    --power-cycle-after N --power-cycle-for S
                                    drop all connections, refuse connects for S seconds, come back
                                    with a fresh clock, counters and configuration
                                                                          e.g. --power-cycle-after 50 --power-cycle-for 5
    --fragment                      write telegrams in random fragments
    --bad-checksum-every N          every N-th scan telegram has a bad checksum (CoLa A: a bad
                                    character)                            e.g. --bad-checksum-every 10
    --garbage-every N               garbage bytes after every N-th scan   e.g. --garbage-every 7
    --bad-length-every N            a wrong length on every N-th scan     e.g. --bad-length-every 50
    --trickle BYTES                 write at most BYTES per write, pausing between writes
                                                                          e.g. --trickle 16

    -h, --help                      this help
    -V, --version                   the version

SEVERAL CLIENTS:
    Every connection has its own login and subscriptions; they share one device (configuration,
    scan counter). A second client while one streams is served as well, as on a real LMS.

EXIT STATUS:
    0 stopped by Ctrl-C, SIGTERM or --duration; 1 cannot listen or write the truth file;
    2 usage error or invalid scene.

EXAMPLES:
    sick-sim
    sick-sim --device lms511 --scene builtin:twin-cones --listen 127.0.0.1:2112
    sick-sim --device tim781 --virtual-clock --listen 127.0.0.1:0
    sick-sim --close-after 200 --garbage-every 13 --fragment
    sick-sim --scene builtin:twin-cones --approach 20,6,1 --pose-prefix iox2_
    sick-sim --scoop 10,8,2.2,0 --truth-out truth.json
    sick-sim --replay ../shared/data/sick/sick_scan_xd__20210302_lms511.pcapng.json --device lms511
    telegram-dump tcp://127.0.0.1:2112          (in another terminal)
";

fn vec3(s: &str) -> Result<[f64; 3], String> {
    let v: Vec<f64> = s
        .split(',')
        .map(|p| p.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|e| format!("{s:?}: {e}"))?;
    v.try_into().map_err(|_| format!("{s:?}: expected X,Y,Z"))
}

fn run() -> Result<(), (i32, String)> {
    use lexopt::prelude::*;
    let usage = |e: String| (2, e);
    let mut device = "lms111".to_owned();
    let mut scene_spec = "builtin:twin-cones".to_owned();
    let mut listen: SocketAddr = SocketAddr::from(([127, 0, 0, 1], 2112));
    let mut truth_out: Option<String> = None;
    let mut replay_file: Option<String> = None;
    let mut duration: Option<f64> = None;
    let mut edits: Vec<(String, String)> = Vec::new();
    let mut faults = Faults::default();
    let mut silent_after = None;
    let mut silent_for = None;
    let mut power_after = None;
    let mut power_for = None;
    let mut seed = 1u64;
    let mut virtual_clock = false;
    let mut clock_start = 0u32;
    let mut drift = 0.0f64;
    let mut encoder_udp = None;
    let mut encoder_rate = 200.0;
    let mut approach = None;
    let mut scoops = Vec::new();
    let mut pose_prefix = None;
    let mut site = None;
    let mut poses_after = 0.0f64;
    let mut follow_poses = false;
    let mut p = lexopt::Parser::from_env();
    let err = |e: lexopt::Error| (2, e.to_string());
    while let Some(arg) = p.next().map_err(err)? {
        match arg {
            Long("device") => device = p.value().map_err(err)?.string().map_err(err)?,
            Long("scene") => scene_spec = p.value().map_err(err)?.string().map_err(err)?,
            Long("listen") => listen = number(&mut p, "listen").map_err(|e| (2, e))?,
            Long("seed") => seed = number(&mut p, "seed").map_err(|e| (2, e))?,
            Long("replay") => replay_file = Some(p.value().map_err(err)?.string().map_err(err)?),
            Long("truth-out") => truth_out = Some(p.value().map_err(err)?.string().map_err(err)?),
            Long("duration") => duration = Some(number(&mut p, "duration").map_err(|e| (2, e))?),
            Long("virtual-clock") => virtual_clock = true,
            Long("clock-start-us") => {
                clock_start = number(&mut p, "clock-start-us").map_err(|e| (2, e))?
            }
            Long("clock-drift-ppm") => {
                drift = number(&mut p, "clock-drift-ppm").map_err(|e| (2, e))?
            }
            Long("encoder-udp") => {
                encoder_udp = Some(p.value().map_err(err)?.parse::<SocketAddr>().map_err(err)?)
            }
            Long("encoder-rate") => {
                encoder_rate = number(&mut p, "encoder-rate").map_err(|e| (2, e))?
            }
            Long("approach") => {
                let v = p.value().map_err(err)?.string().map_err(err)?;
                approach = Some(cli::parse_approach(&v).map_err(usage)?);
            }
            Long("scoop") => {
                let v = p.value().map_err(err)?.string().map_err(err)?;
                scoops.push(cli::parse_scoop(&v).map_err(usage)?);
            }
            Long("pose-prefix") => {
                pose_prefix = Some(p.value().map_err(err)?.string().map_err(err)?)
            }
            Long("site") => {
                let v = p.value().map_err(err)?.string().map_err(err)?;
                site = Some(cli::parse_site(&v).map_err(usage)?);
            }
            Long("poses-after") => {
                poses_after = number(&mut p, "poses-after").map_err(|e| (2, e))?
            }
            Long("follow-poses") => follow_poses = true,
            Long("close-after") => {
                faults.close_after = Some(number(&mut p, "close-after").map_err(|e| (2, e))?)
            }
            Long("silent-after") => {
                silent_after = Some(p.value().map_err(err)?.parse::<u64>().map_err(err)?)
            }
            Long("silent-for") => {
                silent_for = Some(p.value().map_err(err)?.parse::<f64>().map_err(err)?)
            }
            Long("power-cycle-after") => {
                power_after = Some(p.value().map_err(err)?.parse::<u64>().map_err(err)?)
            }
            Long("power-cycle-for") => {
                power_for = Some(p.value().map_err(err)?.parse::<f64>().map_err(err)?)
            }
            Long("fragment") => faults.fragment = true,
            Long("bad-checksum-every") => {
                faults.bad_checksum_every =
                    Some(number(&mut p, "bad-checksum-every").map_err(|e| (2, e))?)
            }
            Long("garbage-every") => {
                faults.garbage_every = Some(number(&mut p, "garbage-every").map_err(|e| (2, e))?)
            }
            Long("bad-length-every") => {
                faults.bad_length_every =
                    Some(number(&mut p, "bad-length-every").map_err(|e| (2, e))?)
            }
            Long("trickle") => {
                faults.trickle = Some(number(&mut p, "trickle").map_err(|e| (2, e))?)
            }
            Long(
                k @ ("position"
                | "yaw-deg"
                | "mount-offset"
                | "tilt-min-deg"
                | "tilt-max-deg"
                | "sweep-speed-deg-s"
                | "profile"
                | "noise-m"
                | "max-range-m"
                | "grazing-limit-deg"
                | "mixed-pixels"
                | "ticks-per-rad"
                | "encoder-offset-ticks"
                | "encoder-direction"),
            ) => {
                let k = k.to_owned();
                edits.push((k, p.value().map_err(err)?.string().map_err(err)?));
            }
            Short('h') | Long("help") => {
                print!("{HELP}");
                return Ok(());
            }
            Short('V') | Long("version") => {
                println!("sick-sim {}", env!("CARGO_PKG_VERSION"));
                return Ok(());
            }
            _ => return Err(err(arg.unexpected())),
        }
    }
    let model = DeviceModel::parse(&device).ok_or_else(|| {
        usage(format!(
            "--device must be lms111, lms511 or tim781, not {device:?}"
        ))
    })?;
    let mut scene = Scene::load(&scene_spec).map_err(|e| usage(e.to_string()))?;
    scene.scoops.extend(scoops);
    let mut cfg = SimConfig::new(model, scene);
    let s = &mut cfg.scanner;
    for (k, v) in &edits {
        let num = || {
            v.parse::<f64>()
                .map_err(|e| usage(format!("--{k} {v:?}: {e}")))
        };
        match k.as_str() {
            "position" => s.position = vec3(v).map_err(|e| usage(format!("--position {e}")))?,
            "mount-offset" => {
                s.mount_offset = vec3(v).map_err(|e| usage(format!("--mount-offset {e}")))?
            }
            "yaw-deg" => s.yaw_deg = num()?,
            "tilt-min-deg" => s.tilt_min_deg = num()?,
            "tilt-max-deg" => s.tilt_max_deg = num()?,
            "sweep-speed-deg-s" => s.sweep_speed_deg_s = num()?,
            "noise-m" => s.noise_m = num()?,
            "max-range-m" => s.max_range_m = num()?,
            "grazing-limit-deg" => s.grazing_limit_deg = num()?,
            "mixed-pixels" => s.mixed_pixel_probability = num()?,
            "ticks-per-rad" => s.ticks_per_rad = num()?,
            "encoder-offset-ticks" => {
                s.encoder_offset_ticks =
                    v.parse().map_err(|e| usage(format!("--{k} {v:?}: {e}")))?
            }
            "encoder-direction" => {
                s.encoder_direction = v.parse().map_err(|e| usage(format!("--{k} {v:?}: {e}")))?
            }
            "profile" => {
                s.profile = match v.as_str() {
                    "triangular" => TiltProfile::Triangular,
                    "sinusoidal" => TiltProfile::Sinusoidal,
                    _ => {
                        return Err(usage(format!(
                            "--profile must be triangular or sinusoidal, not {v:?}"
                        )));
                    }
                }
            }
            _ => {}
        }
    }
    s.validate()
        .map_err(|(k, why)| usage(format!("--{k}: {why}")))?;
    match (silent_after, silent_for) {
        (Some(n), Some(s)) => faults.silent = Some((n, Duration::from_secs_f64(s.max(0.0)))),
        (None, None) => {}
        _ => return Err(usage("--silent-after and --silent-for go together".into())),
    }
    match (power_after, power_for) {
        (Some(n), Some(s)) => faults.power_cycle = Some((n, Duration::from_secs_f64(s.max(0.0)))),
        (None, None) => {}
        _ => {
            return Err(usage(
                "--power-cycle-after and --power-cycle-for go together".into(),
            ));
        }
    }
    cfg.listen = listen;
    cfg.seed = seed;
    cfg.virtual_clock = virtual_clock;
    cfg.clock_start_us = clock_start;
    cfg.clock_drift_ppm = drift;
    cfg.encoder_udp = encoder_udp;
    cfg.encoder_rate_hz = encoder_rate;
    cfg.faults = faults;
    if let Some((from, to, speed)) = approach {
        cfg.path = Some(
            VehiclePath::approach(&cfg.scene, &cfg.scanner, from, to, speed)
                .ok_or_else(|| usage("--approach: no pile ahead of the scanner".into()))?,
        );
    }
    if follow_poses && (pose_prefix.is_none() || cfg.path.is_some()) {
        return Err(usage(
            "--follow-poses needs --pose-prefix, and no --approach (one of them drives)".into(),
        ));
    }
    cfg.follow_poses = follow_poses;
    cfg.pose_prefix = pose_prefix;
    cfg.site = site.unwrap_or_default();
    cfg.poses_after_s = poses_after;
    if let Some(f) = &replay_file {
        cfg.replay = Some(replay::load(f).map_err(usage)?);
    }
    if let Some(path) = &truth_out {
        let mut t = truth::truth(&cfg.scene, &cfg.scanner, &device);
        t["path"] = serde_json::to_value(cfg.path).unwrap_or_default();
        let text = serde_json::to_string_pretty(&t).unwrap_or_default();
        std::fs::write(path, text).map_err(|e| (1, format!("cannot write {path}: {e}")))?;
    }
    let stop = Arc::new(AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        let _ = signal_hook::flag::register(sig, Arc::clone(&stop));
    }
    let what = replay_file
        .as_deref()
        .map(|f| format!("replaying {f}"))
        .unwrap_or_else(|| format!("scanning {scene_spec}"));
    let handle = server::start(cfg).map_err(|e| (1, format!("cannot listen on {listen}: {e}")))?;
    println!("listening {}", handle.addr);
    let _ = std::io::stdout().flush();
    eprintln!("sick-sim: {device} {what}, CoLa A and B on {}", handle.addr);
    let started = Instant::now();
    loop {
        if stop.load(std::sync::atomic::Ordering::SeqCst)
            || duration.is_some_and(|d| started.elapsed().as_secs_f64() >= d)
        {
            break;
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    let st = &handle.stats;
    use std::sync::atomic::Ordering::Relaxed;
    eprintln!(
        "sick-sim: {} connections, {} scans made, {} sent, {} dropped for slow clients, {} corrupted, {} garbage runs, {} faults fired",
        st.connections.load(Relaxed),
        st.scans_made.load(Relaxed),
        st.scans_sent.load(Relaxed),
        st.scans_dropped.load(Relaxed),
        st.corrupted.load(Relaxed),
        st.garbage_runs.load(Relaxed),
        st.faults_fired.load(Relaxed)
    );
    handle.stop();
    Ok(())
}

fn main() {
    logging::init(log::LevelFilter::Info);
    if let Err((code, msg)) = run() {
        eprintln!("sick-sim: {msg}");
        std::process::exit(code);
    }
}
