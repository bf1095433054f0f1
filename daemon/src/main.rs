//! `pileposed`: the pilepose daemon.

use pilepose_config::{Config, TiltSource};
use pilepose_tools::sim::cli;
use pilepose_tools::sim::device::DeviceModel;
use pilepose_tools::sim::scanner::VehiclePath;
use pilepose_tools::sim::scene::{Scene, Scoop};
use pilepose_tools::sim::server::{self, SimConfig};
use pileposed::{app, bench, logging};
use std::net::SocketAddr;

const HELP: &str = "\
pileposed: SICK lidar + tilt encoder into iceoryx2 scan lines, scored attack poses out

USAGE:
    pileposed run --config FILE       the real machine: the lidar and tilt unit FILE describes
    pileposed run --sim [OPTIONS]     no hardware: a simulated LMS on a tilt unit scanning a pile,
                                      started in-process on a loopback port, driven over real TCP
    pileposed check-config FILE       validate FILE; exit 0, or 2 with every problem listed
    pileposed bench [OPTIONS]         measure publish→receive latency and CPU share (see below)
    pileposed --help | --version

RUN --sim OPTIONS:
    --device lms111|lms511|tim781     simulated device (default lms111)
    --scene builtin:NAME|FILE.toml    scene (default builtin:twin-cones; also cone, flat,
                                      pile-ramp, far-pile, tilted-ground)
    --approach FROM,TO[,SPEED]        the machine drives from FROM m to TO m before the pile's foot
                                      at SPEED m/s (default 1), publishing its true pose as a
                                      localisation would
    --scoop T,X,Y,HEADING[,W,D]       at sim second T a bucket W m wide takes D m out of the pile,
                                      entering at (X, Y) heading HEADING degrees (repeatable)
    --prefix NAME                     iceoryx2 prefix (default iox2_, as the tools use)

BENCH OPTIONS:
    --device lms111|lms511            simulated device (default lms111)
    --frequency-hz F                  scan frequency (default: the device's; lms511 up to 100)
    --seconds S                       how long to measure (default 10)
    --json                            print the result as one JSON object

Logs go to journald under systemd (JOURNAL_STREAM set), to stderr otherwise; PILEPOSE_LOG=debug
shows more. SIGHUP re-reads the configuration (scorer and log settings apply; lidar, tilt and ipc
changes are reported and wait for a restart). SIGTERM stops streaming and exits 0.

EXIT STATUS:
    0 stopped on request, or the configuration is valid
    1 the daemon failed (a worker could not run; the log says why)
    2 usage error, or the configuration is invalid

EXAMPLES:
    pileposed run --sim
    pileposed run --sim --scene builtin:pile-ramp
    pileposed run --sim --approach 20,6,1           (watch the chosen pose hold its place)
    pileposed run --sim --scoop 12,8,-2.4,0         (a bucket takes the pose at 12 s)
    pileposed run --config /etc/pilepose/pileposed.toml
    pileposed check-config config/example.toml
    pileposed bench --device lms511 --frequency-hz 100 --seconds 10
    pose-watch lines --count 5        (in another terminal)
";

fn fail(code: i32, msg: impl std::fmt::Display) -> ! {
    eprintln!("pileposed: {msg}");
    std::process::exit(code)
}

fn bad<T>(e: impl std::fmt::Display) -> T {
    fail(2, e)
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
    let mut approach = None;
    let mut scoops = Vec::new();
    while let Some(arg) = p.next().unwrap_or_else(bad) {
        match arg {
            Long("config") => {
                config_path = Some(p.value().and_then(|v| v.string()).unwrap_or_else(bad))
            }
            Long("sim") => sim = true,
            Long("device") => device = p.value().and_then(|v| v.string()).unwrap_or_else(bad),
            Long("scene") => scene = p.value().and_then(|v| v.string()).unwrap_or_else(bad),
            Long("prefix") => prefix = Some(p.value().and_then(|v| v.string()).unwrap_or_else(bad)),
            Long("seconds") => seconds = p.value().and_then(|v| v.parse()).unwrap_or_else(bad),
            Long("frequency-hz") => {
                frequency = Some(p.value().and_then(|v| v.parse()).unwrap_or_else(bad))
            }
            Long("json") => json = true,
            Long("approach") => {
                let v: String = p.value().and_then(|v| v.string()).unwrap_or_else(bad);
                approach = Some(cli::parse_approach(&v).unwrap_or_else(bad));
            }
            Long("scoop") => {
                let v: String = p.value().and_then(|v| v.string()).unwrap_or_else(bad);
                scoops.push(cli::parse_scoop(&v).unwrap_or_else(bad));
            }
            Short('h') | Long("help") => {
                print!("{HELP}");
                return;
            }
            Value(v) if positional.is_none() => positional = Some(v.string().unwrap_or_else(bad)),
            other => bad(other.unexpected()),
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
                let (cfg, handle) =
                    sim_config(&device, &scene, prefix.as_deref(), approach, scoops);
                (cfg, None, Some(handle))
            } else {
                let path = config_path
                    .unwrap_or_else(|| fail(2, "run needs --config FILE or --sim (see --help)"));
                let cfg = pilepose_config::load(&path).unwrap_or_else(|e| fail(2, e));
                (cfg, Some(path), None)
            };
            logging::init(cfg.log.level.parse().unwrap_or(log::LevelFilter::Info));
            let signals = app::Signals::register()
                .unwrap_or_else(|e| fail(1, format!("cannot install signal handlers: {e}")));
            if let Err(e) = app::run(cfg, path.as_deref(), &signals) {
                fail(1, e);
            }
        }
        "bench" => {
            logging::init(log::LevelFilter::Warn);
            let model = DeviceModel::parse(&device).unwrap_or_else(|| {
                fail(
                    2,
                    format!("--device {device:?} is not lms111, lms511 or tim781"),
                )
            });
            match bench::run(model, frequency, seconds) {
                Ok(r) => println!("{}", if json { r.to_json() } else { r.to_text() }),
                Err(e) => fail(1, e),
            }
        }
        other => fail(
            2,
            format!("unknown command {other:?} (run, check-config, bench; see --help)"),
        ),
    }
}

/// A configuration that drives a simulator started here, on a loopback port.
fn sim_config(
    device: &str,
    scene: &str,
    prefix: Option<&str>,
    approach: Option<(f64, f64, f64)>,
    scoops: Vec<Scoop>,
) -> (Config, server::SimHandle) {
    let model = DeviceModel::parse(device).unwrap_or_else(|| {
        fail(
            2,
            format!("--device {device:?} is not lms111, lms511 or tim781"),
        )
    });
    let mut scene = Scene::load(scene).unwrap_or_else(|e| fail(2, e));
    scene.scoops.extend(scoops);
    let mut sc = SimConfig::new(model, scene);
    sc.listen = SocketAddr::from(([127, 0, 0, 1], 0));
    if let Some((from, to, speed)) = approach {
        sc.path = Some(
            VehiclePath::approach(&sc.scene, &sc.scanner, from, to, speed)
                .unwrap_or_else(|| fail(2, "--approach: no pile ahead of the scanner")),
        );
    }
    // The simulated machine's localisation publishes where the daemon listens.
    sc.pose_prefix = Some(prefix.unwrap_or("iox2_").to_owned());
    let fixed_mount = device.starts_with("tim");
    if fixed_mount {
        // A TiM has no encoder inputs: simulate a fixed mount, pitched 15° down, and tell the daemon.
        sc.scanner.sweep_speed_deg_s = 0.0;
        sc.scanner.tilt_min_deg = 15.0;
        sc.scanner.tilt_max_deg = 16.0;
    }
    let scanner = sc.scanner.clone();
    let handle =
        server::start(sc).unwrap_or_else(|e| fail(1, format!("cannot start the simulator: {e}")));
    let mut cfg = Config::default();
    cfg.lidar.address = handle.addr.to_string();
    if fixed_mount {
        cfg.lidar.password_hash = "6FD62C05".into();
        cfg.tilt.source = TiltSource::None;
        cfg.tilt.fixed_deg = scanner.tilt_min_deg;
    }
    // The simulated tilt unit is mounted where the scanner config puts it.
    cfg.mount.tilt_axis_position = scanner.position;
    cfg.mount.tilt_axis_rpy_deg = [0.0, 0.0, scanner.yaw_deg];
    cfg.mount.lidar_position = scanner.mount_offset;
    cfg.tilt.ticks_per_rad = scanner.ticks_per_rad;
    cfg.tilt.offset_ticks = scanner.encoder_offset_ticks;
    cfg.tilt.direction = scanner.encoder_direction;
    if let Some(p) = prefix {
        cfg.ipc.prefix = p.to_owned();
    }
    eprintln!(
        "pileposed: simulated {device} on {} (pose-watch lines / status / candidates to watch)",
        handle.addr
    );
    (cfg, handle)
}
