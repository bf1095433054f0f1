//! `pileposed`: the pilepose daemon.

use pileposed::{app, logging};

const HELP: &str = "\
pileposed: SICK lidar + tilt encoder into iceoryx2 scan lines, scored attack poses out

USAGE:
    pileposed run --config FILE       the real machine: the lidar and tilt unit FILE describes
    pileposed run --sim [OPTIONS]     no hardware: a simulated LMS on a tilt unit scanning a pile,
                                      started in-process on a loopback port, driven over real TCP
    pileposed check-config FILE       validate FILE; exit 0, or 2 with every problem listed
    pileposed bench [OPTIONS]         measure publish→receive latency and CPU share (see below)
    pileposed soak [OPTIONS]          hours of faults of every kind against the daemon process,
                                      on sick-sim's accelerated clock, with exact accounting
    pileposed replay FILE.mcap        a recorded session (pile-view record) scored again and
                                      published as if live (see below)
    pileposed --help | --version

RUN --sim OPTIONS:
    --device lms111|lms511|tim781     simulated device (default lms111)
    --scene builtin:NAME|FILE.toml    scene (default builtin:twin-cones; also cone, flat,
                                      pile-ramp, ramps, ramp-touching, far-pile, tilted-ground)
    --approach FROM,TO[,SPEED]        the machine drives from FROM m to TO m before the pile's foot
                                      at SPEED m/s (default 1), publishing its true pose as a
                                      localisation would
    --scoop T,X,Y,HEADING[,W,D]       at sim second T a bucket W m wide takes D m out of the pile,
                                      entering at (X, Y) heading HEADING degrees (repeatable)
    --site X,Y,Z[,YAW]                the scene lies at X,Y,Z in the world the machine's poses are
                                      published in, turned YAW degrees (a site in UTM, say)
    --poses-after S                   the localisation publishes nothing before sim second S
    --follow-poses                    another process drives the machine: the simulator publishes
                                      no pose and scans from where pilepose/v1/vehicle/pose says
                                      the machine is (examples/python/planner.py drives it)
    --frequency-hz F                  scan frequency (default: the device's; lms511 up to 100),
                                      at the finest resolution the device allows there
    --prefix NAME                     iceoryx2 prefix (default iox2_, as the tools use)
    --config FILE                     score with FILE's [scorer], [debug] and [log], re-read on
                                      SIGHUP (the lidar, the tilt unit and the mount stay the
                                      simulator's)

REPLAY OPTIONS:
    --speed X                         X times the recording's pace (default 1: real time)
    --max                             as fast as the scorer goes (subscribers may lose lines)
    --config FILE                     the [scorer] and [mount] to score with (default: the
                                      configuration the recording kept, else the defaults)
    --prefix NAME                     iceoryx2 prefix to publish under (default iox2_)
    --json                            the summary as one JSON object
  Publishes the recorded scan lines and vehicle poses, and each sweep's candidates and scored
  cloud as the scorer makes them now, every stamp moved so that the session starts now.

SOAK OPTIONS:
    --sim-minutes M                   simulated time to run (default 60)
    --minutes M                       stop after M minutes of wall-clock time even if short
    --speed X                         times real time (default 60: an hour of scanning in a minute)
    --fault-every S                   mean simulated seconds between faults (default 10)
    --outage-ms MS                    how long stalls and power-offs last (default 300; a stall
                                      longer than the watchdog, 10 scan periods and at least
                                      0.5 s, is seen by the watchdog, a shorter one as a reset)
    --seed N                          the faults' random draws (default 1)
    --log-dir DIR                     keep the daemon's configuration and its info-level log in
                                      DIR (the simulator's faults are logged on stderr)
    --json                            the report as one JSON object
  Exit 0 when every check holds (scans lost = scans destroyed, one reconnect per connection fault,
  one restart per power cycle, memory flat, no exit, no panic), 1 otherwise.

BENCH OPTIONS:
    --device lms111|lms511            simulated device (default lms111)
    --frequency-hz F                  scan frequency (default: the device's; lms511 up to 100)
    --seconds S                       how long to measure (default 10)
    --wait event|spin|predict[:US]    how the measuring subscriber waits for lines: on the event
                                      (default), polling, or asleep until US µs (default 1000)
                                      before the next line is due, then polling (shm_types::wait)
    --localisation                    the simulated machine (standing) publishes vehicle poses at
                                      50 Hz, so each line waits for the pose after it as on a
                                      machine with a localisation (default: no poses, a fixed
                                      scanner's case)
    --config FILE                     score with FILE's [scorer] section (default: the
                                      defaults), e.g. [scorer.registration] placement
    --json                            print the result as one JSON object

Logs go to journald under systemd (JOURNAL_STREAM set), to stderr otherwise; PILEPOSE_LOG=debug
shows more. SIGHUP re-reads the configuration (scorer and log settings apply; lidar, tilt and ipc
changes are reported and wait for a restart). SIGTERM stops streaming and exits 0.

EXIT STATUS:
    0 stopped on request, or the configuration is valid
    1 the daemon failed (a worker could not run; the log says why)
    2 usage error (an option the command does not take, too), or the configuration is invalid

EXAMPLES:
    pileposed run --sim
    pileposed run --sim --scene builtin:pile-ramp
    pileposed run --sim --approach 20,6,1           (watch the chosen pose hold its place)
    pileposed run --sim --scoop 12,8,-2.4,0         (a bucket takes the pose at 12 s)
    pileposed run --sim --site 512345.6,6543210.9,120,30   (poses in UTM, turned 30°)
    pileposed run --sim --follow-poses             (with examples/python/planner.py driving)
    pileposed run --sim --device lms511 --frequency-hz 100
    pileposed run --config /etc/pilepose/pileposed.toml
    pileposed check-config config/example.toml
    pileposed bench --device lms511 --frequency-hz 100 --seconds 10
    pileposed bench --wait predict:500
    pileposed bench --device lms111 --localisation --json
    pileposed soak --sim-minutes 60                (an hour of faults, about 3 minutes)
    pileposed soak --sim-minutes 480 --json > soak.json
    pileposed replay bug.mcap --speed 4             (a recorded session again, 4× as fast)
    pose-watch lines --count 5        (in another terminal)
";

/// The long options each command takes (`None`: an unknown command, reported as such).
fn options_of(cmd: &str) -> Option<&'static [&'static str]> {
    Some(match cmd {
        "run" => &[
            "config",
            "sim",
            "device",
            "scene",
            "frequency-hz",
            "approach",
            "scoop",
            "site",
            "poses-after",
            "follow-poses",
            "prefix",
        ],
        "check-config" => &["config"],
        "bench" => &[
            "config",
            "device",
            "frequency-hz",
            "seconds",
            "wait",
            "localisation",
            "json",
        ],
        "soak" => &[
            "sim-minutes",
            "minutes",
            "speed",
            "fault-every",
            "outage-ms",
            "seed",
            "log-dir",
            "json",
        ],
        "replay" => &["speed", "max", "config", "prefix", "json"],
        _ => return None,
    })
}

fn fail(code: i32, msg: impl std::fmt::Display) -> ! {
    eprintln!("pileposed: {msg}");
    std::process::exit(code)
}

fn bad<T>(e: impl std::fmt::Display) -> T {
    fail(2, e)
}

/// The value of the option just read (the last of `given`) as a number; a usage error that names
/// the option when it is not one (lexopt's own says only `cannot parse argument "x"`).
fn number<T>(p: &mut lexopt::Parser, given: &[String]) -> T
where
    T: std::str::FromStr,
    T::Err: std::fmt::Display,
{
    use lexopt::ValueExt;
    let v = p.value().and_then(|v| v.string()).unwrap_or_else(bad);
    let name = given.last().map_or("", String::as_str);
    v.parse()
        .unwrap_or_else(|e| fail(2, format!("--{name} {v:?}: {e}")))
}

fn main() {
    use lexopt::prelude::*;
    let mut p = lexopt::Parser::from_env();
    let cmd = match p.next().unwrap_or_else(bad) {
        Some(Value(v)) => v.string().unwrap_or_else(bad),
        Some(Short('h') | Long("help")) | None => {
            print!("{HELP}");
            return;
        }
        Some(Short('V') | Long("version")) => {
            println!("pileposed {}", env!("CARGO_PKG_VERSION"));
            return;
        }
        Some(other) => bad(other.unexpected()),
    };
    let mut config_path: Option<String> = None;
    let mut positional: Option<String> = None;
    let mut sim = false;
    let mut device = "lms111".to_owned();
    let mut scene = "builtin:twin-cones".to_owned();
    let mut prefix: Option<String> = None;
    let mut seconds = 10.0f64;
    let mut frequency: Option<f64> = None;
    let mut json = false;
    let mut wait = "event".to_owned();
    let mut localisation = false;
    let mut soak_opts = SoakArgs::default();
    let mut approach = None;
    let mut scoops = Vec::new();
    let mut site: Option<String> = None;
    let mut poses_after = 0.0f64;
    let mut follow_poses = false;
    let mut speed = 1.0f64;
    let mut max_speed = false;
    let mut given: Vec<String> = Vec::new();
    while let Some(arg) = p.next().unwrap_or_else(bad) {
        if let Long(name) = &arg {
            given.push((*name).to_owned());
        }
        match arg {
            Long("config") => {
                config_path = Some(p.value().and_then(|v| v.string()).unwrap_or_else(bad))
            }
            Long("sim") => sim = true,
            Long("device") => device = p.value().and_then(|v| v.string()).unwrap_or_else(bad),
            Long("scene") => scene = p.value().and_then(|v| v.string()).unwrap_or_else(bad),
            Long("prefix") => prefix = Some(p.value().and_then(|v| v.string()).unwrap_or_else(bad)),
            Long("seconds") => seconds = number(&mut p, &given),
            Long("frequency-hz") => frequency = Some(number(&mut p, &given)),
            Long("json") => json = true,
            Long("wait") => wait = p.value().and_then(|v| v.string()).unwrap_or_else(bad),
            Long("localisation") => localisation = true,
            Long("sim-minutes") => soak_opts.sim_minutes = number(&mut p, &given),
            Long("minutes") => soak_opts.minutes = Some(number(&mut p, &given)),
            Long("speed") => {
                let x = number(&mut p, &given);
                if cmd == "replay" {
                    speed = x;
                } else {
                    soak_opts.speed = x;
                }
            }
            Long("fault-every") => soak_opts.fault_every = number(&mut p, &given),
            Long("seed") => soak_opts.seed = number(&mut p, &given),
            Long("log-dir") => {
                soak_opts.log_dir =
                    Some(p.value().map(std::path::PathBuf::from).unwrap_or_else(bad))
            }
            Long("outage-ms") => soak_opts.outage_ms = number(&mut p, &given),
            Long("approach") => {
                approach = Some(p.value().and_then(|v| v.string()).unwrap_or_else(bad))
            }
            Long("scoop") => scoops.push(p.value().and_then(|v| v.string()).unwrap_or_else(bad)),
            Long("site") => site = Some(p.value().and_then(|v| v.string()).unwrap_or_else(bad)),
            Long("poses-after") => poses_after = number(&mut p, &given),
            Long("follow-poses") => follow_poses = true,
            Long("max") => max_speed = true,
            Short('h') | Long("help") => {
                print!("{HELP}");
                return;
            }
            Value(v) if positional.is_none() => positional = Some(v.string().unwrap_or_else(bad)),
            other => bad(other.unexpected()),
        }
    }
    if let Some(takes) = options_of(&cmd) {
        for name in &given {
            if name != "help" && !takes.contains(&name.as_str()) {
                fail(
                    2,
                    format!("--{name} is not an option of `pileposed {cmd}` (see --help)"),
                );
            }
        }
    }
    match cmd.as_str() {
        "check-config" => {
            let path = positional
                .or(config_path)
                .unwrap_or_else(|| fail(2, "check-config needs a FILE"));
            match pilepose_config::load(&path) {
                Ok(_) => println!("{path}: ok"),
                Err(e) => fail(2, e),
            }
        }
        "run" => {
            let (cfg, path, _sim) = if sim {
                let opts = SimArgs {
                    prefix,
                    frequency,
                    approach,
                    scoops,
                    site,
                    poses_after,
                    follow_poses,
                };
                // Read before the simulator starts, so that a bad file stops nothing.
                let file = config_path
                    .as_deref()
                    .map(|path| pilepose_config::load(path).unwrap_or_else(|e| fail(2, e)));
                let (mut cfg, handle) = simulated(&device, &scene, opts);
                // The simulator decides the lidar, the tilt unit and the mount; FILE the rest.
                if let (Some(file), Some(path)) = (file, &config_path) {
                    cfg.scorer = file.scorer;
                    cfg.debug = file.debug;
                    cfg.log = file.log;
                    eprintln!(
                        "pileposed: [scorer], [debug] and [log] from {path} (SIGHUP re-reads them)"
                    );
                }
                (cfg, config_path.clone(), Some(handle))
            } else {
                let path = config_path
                    .unwrap_or_else(|| fail(2, "run needs --config FILE or --sim (see --help)"));
                let cfg = pilepose_config::load(&path).unwrap_or_else(|e| fail(2, e));
                (cfg, Some(path), None)
            };
            logging::init(cfg.log.level.parse().unwrap_or(log::LevelFilter::Info));
            let signals = app::Signals::register()
                .unwrap_or_else(|e| fail(1, format!("cannot install signal handlers: {e}")));
            let reread = match path.as_deref() {
                None => app::Reread::Nothing,
                Some(path) if sim => app::Reread::ScorerOf(path),
                Some(path) => app::Reread::File(path),
            };
            if let Err(e) = app::run_rereading(cfg, reread, &signals) {
                fail(1, e);
            }
        }
        "bench" => {
            let scorer = config_path.map(|path| {
                pilepose_config::load(&path)
                    .unwrap_or_else(|e| fail(2, e))
                    .scorer
            });
            bench(
                &device,
                frequency,
                seconds,
                json,
                &wait,
                localisation,
                scorer,
            )
        }
        "soak" => soak(&soak_opts, json),
        "replay" => {
            let file = positional.unwrap_or_else(|| fail(2, "replay needs a FILE.mcap"));
            if !(speed.is_finite() && speed > 0.0) {
                fail(2, format!("--speed {speed}: must be a positive number"));
            }
            let pace = if max_speed {
                Pace::Max
            } else {
                Pace::Times(speed)
            };
            replay(&file, config_path.as_deref(), prefix, pace, json)
        }
        other => fail(
            2,
            format!(
                "unknown command {other:?} (run, check-config, bench, soak, replay; see --help)"
            ),
        ),
    }
}

/// `run --sim`'s options as given.
#[derive(Debug, Default)]
#[cfg_attr(not(feature = "sim"), allow(dead_code))]
struct SimArgs {
    prefix: Option<String>,
    frequency: Option<f64>,
    approach: Option<String>,
    scoops: Vec<String>,
    site: Option<String>,
    poses_after: f64,
    follow_poses: bool,
}

#[cfg(feature = "replay")]
use pileposed::replay::Pace;

#[cfg(not(feature = "replay"))]
#[allow(dead_code)]
enum Pace {
    Times(f64),
    Max,
}

#[cfg(feature = "replay")]
fn replay(file: &str, config: Option<&str>, prefix: Option<String>, pace: Pace, json: bool) {
    let bytes = std::fs::read(file).unwrap_or_else(|e| fail(2, format!("{file}: {e}")));
    let rec =
        pilepose_recording::read::read(&bytes).unwrap_or_else(|e| fail(2, format!("{file}: {e}")));
    for s in &rec.skipped {
        eprintln!("pileposed: {file}: skipped {s}");
    }
    if let Some(d) = &rec.damaged {
        eprintln!("pileposed: {file}: damaged or cut short {d}; replaying what came before");
    }
    let (mut cfg, from) = match (config, &rec.config) {
        (Some(path), _) => (
            pilepose_config::load(path).unwrap_or_else(|e| fail(2, e)),
            path.to_owned(),
        ),
        (None, Some(text)) => (
            pilepose_config::load_str(text, &format!("{file} (its recorded configuration)"))
                .unwrap_or_else(|e| fail(2, e)),
            "the recorded configuration".to_owned(),
        ),
        (None, None) => (
            pilepose_config::Config::default(),
            "the defaults".to_owned(),
        ),
    };
    if let Some(p) = prefix {
        cfg.ipc.prefix = p;
    }
    logging::init(cfg.log.level.parse().unwrap_or(log::LevelFilter::Info));
    let signals = app::Signals::register()
        .unwrap_or_else(|e| fail(1, format!("cannot install signal handlers: {e}")));
    log::info!(
        "replay: {file}: {} scan lines, {} vehicle poses, {} live sweeps; scoring with {from}",
        rec.lines(),
        rec.poses(),
        rec.live.len()
    );
    let summary = pileposed::replay::run(&rec, &cfg, pace, &signals.stop, |c| {
        log::debug!("replay: sweep {} published", c.sweep_id)
    })
    .unwrap_or_else(|e| fail(1, e));
    if json {
        println!("{}", summary.json());
    } else {
        let scoring = match summary.scoring_percentiles() {
            Some([median, p99, max]) => {
                format!(
                    "; scoring a sweep: median {median:.1} ms, p99 {p99:.1} ms, max {max:.1} ms"
                )
            }
            None => String::new(),
        };
        eprintln!(
            "pileposed: replayed {} lines, {} poses, {} sweeps in {:.1} s{}{scoring}",
            summary.lines,
            summary.poses,
            summary.sweeps,
            summary.seconds,
            if summary.stopped { " (stopped)" } else { "" }
        );
    }
}

#[cfg(not(feature = "replay"))]
fn replay(_: &str, _: Option<&str>, _: Option<String>, _: Pace, _: bool) {
    fail(
        2,
        "replay: this pileposed was built without the replay feature",
    )
}

#[cfg(feature = "sim")]
fn simulated(
    device: &str,
    scene: &str,
    a: SimArgs,
) -> (pilepose_config::Config, pileposed::simulated::Handle) {
    use pileposed::simulated;
    let opts = simulated::Options {
        prefix: a.prefix,
        approach: a
            .approach
            .map(|a| simulated::parse_approach(&a).unwrap_or_else(bad)),
        scoops: a
            .scoops
            .iter()
            .map(|s| simulated::parse_scoop(s).unwrap_or_else(bad))
            .collect(),
        site: a
            .site
            .map(|s| simulated::parse_site(&s).unwrap_or_else(bad))
            .unwrap_or_default(),
        poses_after_s: a.poses_after,
        follow_poses: a.follow_poses,
        frequency_hz: a.frequency,
    };
    let (cfg, handle) =
        simulated::start(device, scene, opts).unwrap_or_else(|(code, e)| fail(code, e));
    eprintln!(
        "pileposed: simulated {device} on {} (pose-watch lines / status / candidates to watch)",
        handle.addr
    );
    (cfg, handle)
}

#[cfg(not(feature = "sim"))]
fn simulated(_: &str, _: &str, _: SimArgs) -> (pilepose_config::Config, ()) {
    no_sim("run --sim")
}

#[cfg(feature = "sim")]
fn bench(
    device: &str,
    frequency: Option<f64>,
    seconds: f64,
    json: bool,
    wait: &str,
    localisation: bool,
    scorer: Option<scorer::params::Params>,
) {
    logging::init(log::LevelFilter::Warn);
    let options = pileposed::bench::Options {
        device: device.to_owned(),
        frequency,
        seconds,
        wait: wait.to_owned(),
        localisation,
        scorer,
    };
    match pileposed::bench::run(&options) {
        Ok(r) => println!("{}", if json { r.to_json() } else { r.to_text() }),
        Err((code, e)) => fail(code, e),
    }
}

#[cfg(not(feature = "sim"))]
fn bench(
    _: &str,
    _: Option<f64>,
    _: f64,
    _: bool,
    _: &str,
    _: bool,
    _: Option<scorer::params::Params>,
) {
    no_sim("bench")
}

#[cfg(not(feature = "sim"))]
fn no_sim(what: &str) -> ! {
    fail(
        2,
        format!(
            "{what} needs the simulator, and this pileposed was built without it (cargo feature `sim`)"
        ),
    )
}

/// `soak`'s options as parsed.
struct SoakArgs {
    sim_minutes: f64,
    minutes: Option<f64>,
    speed: f64,
    fault_every: f64,
    seed: u64,
    outage_ms: u64,
    log_dir: Option<std::path::PathBuf>,
}

impl Default for SoakArgs {
    fn default() -> Self {
        SoakArgs {
            sim_minutes: 60.0,
            minutes: None,
            speed: 60.0,
            fault_every: 10.0,
            seed: 1,
            outage_ms: 300,
            log_dir: None,
        }
    }
}

#[cfg(feature = "sim")]
fn soak(a: &SoakArgs, json: bool) {
    use std::io::IsTerminal;
    // With a log directory, the simulator's faults are logged too (on stderr), for matching
    // against the daemon's log there.
    logging::init(if a.log_dir.is_some() {
        log::LevelFilter::Info
    } else {
        log::LevelFilter::Warn
    });
    if !(a.speed > 0.0 && a.sim_minutes > 0.0 && a.fault_every > 0.0) {
        fail(
            2,
            "--speed, --sim-minutes and --fault-every must be positive",
        );
    }
    let opts = pileposed::soak::SoakOptions {
        sim_seconds: a.sim_minutes * 60.0,
        wall_limit: std::time::Duration::from_secs_f64(a.minutes.unwrap_or(1e6) * 60.0),
        speed: a.speed,
        fault_every_s: a.fault_every,
        outage: std::time::Duration::from_millis(a.outage_ms),
        seed: a.seed,
        progress: std::io::stderr().is_terminal() || !json,
        log_dir: a.log_dir.clone(),
    };
    match pileposed::soak::run(&opts) {
        Ok(r) => {
            println!("{}", if json { r.to_json() } else { r.to_text() });
            std::process::exit(if r.passed() { 0 } else { 1 });
        }
        Err(e) => fail(1, e),
    }
}

#[cfg(not(feature = "sim"))]
fn soak(_: &SoakArgs, _: bool) {
    no_sim("soak")
}
