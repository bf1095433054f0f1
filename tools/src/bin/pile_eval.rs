//! `pile-eval`: the daemon's scorer, offline: on point-cloud files, and the paper's experiments.

use pilepose_tools::args::number;
use pilepose_tools::experiments::chain::Setup;
use pilepose_tools::experiments::consistency::{self, Experiment};
use pilepose_tools::experiments::{beams, profile, regret, robustness, timing};
use pilepose_tools::progress::Progress;
use pilepose_tools::sim::scene::Scene;
use pilepose_tools::{cloudfile, eval};
use scorer::features::Class;
use scorer::params::Params;
use scorer::pipeline::{Detail, SweepResult};
use scorer::ranking::QUANTITY_NAMES;
use scorer::report;

const HELP: &str = "\
pile-eval: pilepose's scorer, offline: rank attack poses in a cloud file, and run the paper's
experiments on the simulator through the daemon's own code

USAGE:
    pile-eval score CLOUD [--config FILE] [--json] [--at POSES.csv] [--export FILE.ply]
    pile-eval consistency [--experiment distance|view-angle|sweep-speed|noise|all] [--out DIR] [--json]
                          [--seeds N] [--grid-jitter] [--paper-setup] [--scene builtin:NAME|FILE]
    pile-eval profile [--out DIR]
    pile-eval regret [--out DIR] [--json] [--seed N]
    pile-eval robustness [--out DIR] [--json] [--seed N] [--scene builtin:NAME|FILE]
    pile-eval beams [--out DIR] [--json]
    pile-eval replay FILE.mcap [--config FILE] [--json]
    pile-eval bench [--repeats N] [--out DIR]
    pile-eval all --out DIR

score:
    CLOUD is PLY (ascii, binary little or big endian), PCD (ascii or binary) or XYZ text (x y z per
    line, comma or space separated); extra properties (labels, intensity) are ignored. The cloud
    goes through the very code the daemon runs at the end of a sweep: the same voxel grid, the
    per-point PCA, classes, MLESAC ground, RBNN clusters, foot points, the eight quantities and
    the ranking. Frames: everything is in the cloud's own frame, z up. The text prints the top K
    (scorer.top-k) and, as the daemon does, measures what the ranking does not weigh only at
    them; --json measures every quantity at every candidate (a 50k-point sweep on one core:
    34 ms against 19).
    --json             one JSON object: ground_plane {normal, offset}, counts per class,
                       volume_m3, candidates (position, position_ground, heading_deg, AC,
                       AC_discrete, BC, BS, CC, CS, DC, DS, score, ...) and top (best first)
    --at POSES.csv     score these attack poses instead of finding them: a CSV with a header
                       naming columns x, y, heading_deg (the cloud's frame); candidates then come
                       in the file's order and top ranks all of them
    --export FILE.ply  write the labelled cloud (double x y z, uchar class, int cluster) for any
                       point-cloud viewer (CloudCompare, MeshLab, Open3D); FILE.pcd writes PCD
                       (F 8), FILE.xyz text; each names the cloud's origin, and reads back
                       into the very same voxels at any coordinates

consistency (Table I):
    Eight scans of the twin-cone pile per experiment, each through sick-sim's telegrams, the
    driver's decoders, the assembly and the scorer: distance (6 to 20 m), view angle (0 to 70° on a
    20 m arc, the right half only), sweep speed (0.1 to 0.7 rad/s), noise (0 to 10 cm). Prints the
    normalised mean per-point standard deviation of AC, A'C, BC, BS, CC, CS, DC, DS beside the
    paper's; --out writes consistency.md and consistency.json (every value at every edge point).
    --seeds N          repeat with N noise seeds and report mean ± sd (default 3)
    --grid-jitter      shift the column grid differently in every scan (a column model anchored
                       to each scan's own data, as an elevation map often is)
    --paper-setup      the setup closest to the paper's: 1° beams (an LMS5xx at 25 Hz), wider
                       neighbourhoods to suit them, a triangulation with holes where points are
                       more than 0.8 m apart, and --grid-jitter (overrides --device and friends)
    --scene S          another pile than the twin cones (default builtin:twin-cones): a built-in
                       (builtin:heap-rough-mid, builtin:heaps-touching, ...) or a scene file; the
                       edge points are its first pile's front foot, y from -6 to 6 m where the
                       pile reaches
                       e.g. pile-eval consistency --scene builtin:heap-boulders --seeds 1
    After the table, each of the paper's four findings from Table I, held or not, per column.

profile (Figs. 5 and 6):
    The quantities along the pile's edge from one scan 10 m away, and the view-angle bands, as
    SVG and CSV in --out (default .).

regret:
    In simulation the true surface is known: the fill and sideload a bucket would really get at
    every candidate, on fourteen scenes from three viewpoints each. Reports, for each ranking,
    the useful fill (fill × (1 − sideload)) its choice loses against the best candidate.
    --seed N           the seed of the range noise (default 7, the published table's)

robustness:
    What imperfect vehicle poses cost: the approach (20 m to 6 m before a pile at 1 m/s)
    with sick-sim's localisation errors (white noise, bias, drift, latency, dropouts) at three
    levels each, against perfect poses: the cloud's smear against the true surface, the volume
    error, how far the chosen pose moves, how much less true useful fill a bucket gets there
    (true_loss), and its jumps. --out writes robustness.md, .json, .svg.
    --seed N           the seed of the range noise and the pose errors (default 1): the chosen
                       pose's figures move with it, so read one seed's table with a few others'
    --scene S          drive at another pile (default the twin cones, whose near-ties all round
                       make the chosen pose's distance a tie-break): builtin:heap-boulders, a file

beams:
    What real beams cost: the same approach with perfect poses, on the twin cones and two
    irregular heaps (heap-rough-low, heap-boulders), three noise seeds each, with each of
    sick-sim's beam effects at a realistic level (range noise growing with range and incidence,
    3 % dropouts, 5 % dust echoes, mixed pixels at 60 % of silhouettes) and all of them together,
    against clean beams: how far the chosen pose ends from the clean drive's, how much less true
    useful fill (fill × (1 − sideload) on the true surface) a bucket gets there than at the clean
    choice (true_loss), the volume error and its bias, the smear, and the jumps. --out writes
    beams.md and beams.json.

replay:
    A recording of `pile-view record` (or `pile-view --mcap`) scored again: its scan lines and
    vehicle poses, in the order the daemon's scorer took them, through the daemon's scorer, sweep
    by sweep. Each sweep beside the candidates the daemon published live, when the file holds them
    (same choice, largest position and score differences). The configuration: --config FILE, else
    the one the recording kept, else the defaults (as `pileposed run --sim` runs). Each sweep's
    scoring time too (the call that took its last line, on this machine, without the IPC): the
    same recording replayed by two builds compares their latency on the same data.
    --json             one JSON object per sweep, then a summary object (with \"summary\": true)

bench:
    Time per pose of each method and per sweep of each stage on the standard scenes, beside the
    paper's (A_C 1.8 ms, B 1.5 ms, C 5.5 ms, D 1.6 ms per pose).

all:
    Every experiment, its tables and figures into DIR (results.md, *.json, *.svg, *.csv); the
    consistency tables both with the daemon's setup and with --paper-setup.

OPTIONS:
    --config FILE      take the [scorer] section of a pileposed TOML file (default: the
                       defaults); every command
    --device lms111|lms511, --resolution-deg R, --frequency-hz F
                       the simulated scanner of consistency, profile, regret, bench and all
                       (default an LMS111 at 50 Hz, 0.5°; the paper's had 1°: --device lms511
                       --resolution-deg 1); robustness and beams drive their own approach
    -h, --help         this help
    An option the command does not take is a usage error.
    A progress bar shows on a terminal; piped, the commands are quiet.

EXIT STATUS:
    0 done (score: candidates found); 1 score found no pile; 2 usage error, or an input cannot be
    read (the message names the file and the line or byte offset); 3 an experiment failed

EXAMPLES:
    pile-eval score ../shared/data/clouds/cone-14m.ply
    pile-eval score cloud.pcd --json | jq '.candidates[.top[0]]'
    pile-eval score cloud.ply --at poses.csv --json
    pile-eval score sweep-42.ply --config /etc/pilepose/pileposed.toml --export labelled.ply
    pile-eval consistency --experiment distance
    pile-eval consistency --experiment all --out results/
    pile-eval consistency --paper-setup --seeds 1
    pile-eval profile --out docs/
    pile-eval robustness --out docs/results
    pile-eval robustness --seed 2 --json | jq '.rows[] | select(.model == \"noise + latency\")'
    pile-eval beams --json | jq '.rows[] | select(.chosen_err_m > 0.2) | {scene, effect, true_loss}'
    pile-eval replay field.mcap --json | jq 'select(.summary)'
    pile-eval all --out docs/results
";

fn fail(code: i32, msg: impl std::fmt::Display) -> ! {
    eprintln!("pile-eval: {msg}");
    std::process::exit(code)
}

#[derive(Default)]
struct Args {
    command: String,
    cloud: String,
    config: Option<String>,
    json: bool,
    at: Option<String>,
    export: Option<String>,
    experiment: Option<String>,
    out: Option<String>,
    repeats: usize,
    device: String,
    resolution: Option<f64>,
    frequency: Option<f64>,
    seeds: usize,
    seed: Option<u64>,
    grid_jitter: bool,
    paper_setup: bool,
    scene: Option<String>,
}

/// The long options each command takes besides `--help`.
fn options_of(command: &str) -> &'static [&'static str] {
    match command {
        "score" => &["config", "json", "at", "export"],
        "replay" => &["config", "json"],
        "robustness" => &["config", "json", "out", "seed", "scene"],
        "beams" => &["config", "json", "out"],
        "consistency" => &[
            "config",
            "json",
            "experiment",
            "out",
            "seeds",
            "grid-jitter",
            "paper-setup",
            "scene",
            "device",
            "resolution-deg",
            "frequency-hz",
        ],
        "profile" => &[
            "config",
            "out",
            "seeds",
            "grid-jitter",
            "device",
            "resolution-deg",
            "frequency-hz",
        ],
        "regret" => &[
            "config",
            "json",
            "out",
            "seed",
            "device",
            "resolution-deg",
            "frequency-hz",
        ],
        "bench" => &[
            "config",
            "out",
            "repeats",
            "device",
            "resolution-deg",
            "frequency-hz",
        ],
        // all
        _ => &[
            "config",
            "out",
            "seeds",
            "grid-jitter",
            "repeats",
            "device",
            "resolution-deg",
            "frequency-hz",
        ],
    }
}

fn parse() -> Result<Args, String> {
    use lexopt::prelude::*;
    let mut p = lexopt::Parser::from_env();
    let e = |e: lexopt::Error| e.to_string();
    let command = match p.next().map_err(e)? {
        Some(Value(v)) => v.string().map_err(e)?,
        Some(Short('h') | Long("help")) | None => {
            print!("{HELP}");
            std::process::exit(0);
        }
        Some(other) => return Err(other.unexpected().to_string()),
    };
    if ![
        "score",
        "consistency",
        "profile",
        "regret",
        "robustness",
        "beams",
        "replay",
        "bench",
        "all",
    ]
    .contains(&command.as_str())
    {
        return Err(format!(
            "unknown command {command:?} (score, consistency, profile, regret, robustness, beams, replay, bench, all; see --help)"
        ));
    }
    let mut a = Args {
        command,
        repeats: 5,
        device: "lms111".into(),
        seeds: 3,
        seed: None,
        ..Args::default()
    };
    let mut given: Vec<String> = Vec::new();
    while let Some(arg) = p.next().map_err(e)? {
        if let Long(name) = &arg {
            given.push((*name).to_owned());
        }
        match arg {
            Long("config") => a.config = Some(p.value().map_err(e)?.string().map_err(e)?),
            Long("json") => a.json = true,
            Long("at") => a.at = Some(p.value().map_err(e)?.string().map_err(e)?),
            Long("export") => a.export = Some(p.value().map_err(e)?.string().map_err(e)?),
            Long("experiment") => a.experiment = Some(p.value().map_err(e)?.string().map_err(e)?),
            Long("out") => a.out = Some(p.value().map_err(e)?.string().map_err(e)?),
            Long("repeats") => a.repeats = number(&mut p, "repeats")?,
            Long("device") => a.device = p.value().map_err(e)?.string().map_err(e)?,
            Long("seeds") => a.seeds = number(&mut p, "seeds")?,
            Long("seed") => a.seed = Some(number(&mut p, "seed")?),
            Long("grid-jitter") => a.grid_jitter = true,
            Long("paper-setup") => a.paper_setup = true,
            Long("scene") => a.scene = Some(p.value().map_err(e)?.string().map_err(e)?),
            Long("resolution-deg") => a.resolution = Some(number(&mut p, "resolution-deg")?),
            Long("frequency-hz") => a.frequency = Some(number(&mut p, "frequency-hz")?),
            Short('h') | Long("help") => {
                print!("{HELP}");
                std::process::exit(0);
            }
            Value(v) if (a.command == "score" || a.command == "replay") && a.cloud.is_empty() => {
                a.cloud = v.string().map_err(e)?
            }
            other => return Err(other.unexpected().to_string()),
        }
    }
    let takes = options_of(&a.command);
    if let Some(name) = given
        .iter()
        .find(|n| *n != "help" && !takes.contains(&n.as_str()))
    {
        return Err(format!(
            "--{name} is not an option of `pile-eval {}` (see --help)",
            a.command
        ));
    }
    if a.command == "score" && a.cloud.is_empty() {
        return Err("score needs a CLOUD file (see --help)".into());
    }
    if a.command == "replay" && a.cloud.is_empty() {
        return Err("replay needs a FILE.mcap (see --help)".into());
    }
    if a.command == "all" && a.out.is_none() {
        return Err("all needs --out DIR".into());
    }
    Ok(a)
}

fn text(r: &SweepResult, top: &[usize], at: bool) -> String {
    use std::fmt::Write as _;
    let mut s = String::new();
    let n = r.frame.plane.normal;
    match &r.ground {
        Some(g) => {
            let _ = writeln!(
                s,
                "ground plane: normal ({:.5}, {:.5}, {:.5}) offset {:.4} m ({:.2}° from level; {:.0} % of the ground points inliers, {} hypotheses)",
                n.x,
                n.y,
                n.z,
                r.frame.plane.offset,
                r.frame.plane.tilt_deg(),
                g.inlier_fraction * 100.0,
                g.hypotheses
            );
        }
        None => {
            let _ = writeln!(s, "ground plane: none found (taken as z = 0)");
        }
    }
    let counts: Vec<String> = Class::ALL
        .iter()
        .map(|c| format!("{} {}", r.counts[*c as usize], c.name()))
        .collect();
    let _ = writeln!(s, "points: {}", counts.join(", "));
    let _ = writeln!(
        s,
        "piles: {}, volume {:.2} m³, {} foot points, {} candidates",
        r.piles,
        r.pile_volume,
        r.feet,
        r.candidates.len()
    );
    let _ = writeln!(
        s,
        "{:>4}  {:>9} {:>9} {:>7} {:>8} {:>8}  {}",
        "rank",
        "x",
        "y",
        "z",
        "heading",
        "score",
        QUANTITY_NAMES
            .iter()
            .map(|q| format!("{q:>8}"))
            .collect::<Vec<_>>()
            .join(" ")
    );
    for (rank, &i) in top.iter().enumerate() {
        let c = &r.candidates[i];
        let q: Vec<String> = c.q.paper().iter().map(|v| format!("{v:>8.4}")).collect();
        let _ = writeln!(
            s,
            "{:>4}  {:>9.3} {:>9.3} {:>7.3} {:>7.1}° {:>8.4}  {}{}",
            rank + 1,
            c.position.x,
            c.position.y,
            c.position.z,
            c.heading.to_degrees(),
            c.score,
            q.join(" "),
            if at {
                format!("  (pose {})", i + 1)
            } else {
                String::new()
            }
        );
    }
    let t = &r.times;
    let _ = writeln!(
        s,
        "time: classify {:.1} ms, ground {:.1} ms, clusters {:.1} ms, surfaces {:.1} ms, candidates {:.1} ms",
        t.classify_ms, t.ground_ms, t.cluster_ms, t.surface_ms, t.candidates_ms
    );
    s
}

fn score(a: &Args, params: &Params) {
    let bytes = std::fs::read(&a.cloud).unwrap_or_else(|e| fail(2, format!("{}: {e}", a.cloud)));
    let raw = cloudfile::parse(&bytes, &a.cloud).unwrap_or_else(|e| fail(2, e));
    if raw.is_empty() {
        fail(2, format!("{}: no points", a.cloud));
    }
    let poses =
        a.at.as_ref()
            .map(|f| cloudfile::read_poses(f).unwrap_or_else(|e| fail(2, e)));
    let eval::Scored {
        points,
        local,
        result,
        top,
        truncated,
    } = eval::score(
        &raw,
        params,
        poses.as_deref(),
        cloudfile::frame_comment(&bytes),
        // The text shows the top K, so only they are measured in full (as the daemon does);
        // JSON holds every quantity of every candidate.
        if a.json { Detail::All } else { Detail::Ranking },
    )
    .unwrap_or_else(|e| fail(2, format!("{}: {e}", a.cloud)));
    if truncated {
        eprintln!(
            "pile-eval: {}: more than scorer.cloud.max-voxels ({}) voxels; the rest are left out",
            a.cloud, params.cloud.max_voxels
        );
    }
    if let Some(out) = &a.export {
        let (cl, cu) = (&result.classes, &result.clusters);
        let lower = out.to_ascii_lowercase();
        let bytes = if lower.ends_with(".pcd") {
            report::pcd(&points, local, cl, cu)
        } else if lower.ends_with(".xyz") || lower.ends_with(".txt") {
            report::xyz(&points, local, cl, cu)
        } else {
            report::ply(
                &points,
                local,
                cl,
                cu,
                &format!("pile-eval score {}", a.cloud),
            )
        };
        std::fs::write(out, bytes).unwrap_or_else(|e| fail(2, format!("{out}: {e}")));
    }
    if a.json {
        println!("{}", report::result_json(&result, &result.candidates, &top));
    } else {
        print!("{}", text(&result, &top, a.at.is_some()));
    }
    if result.candidates.is_empty() {
        std::process::exit(1);
    }
}

fn replay(a: &Args) {
    let bytes = std::fs::read(&a.cloud).unwrap_or_else(|e| fail(2, format!("{}: {e}", a.cloud)));
    let rec = pilepose_recording::read::read(&bytes)
        .unwrap_or_else(|e| fail(2, format!("{}: {e}", a.cloud)));
    let (cfg, from) = match (&a.config, &rec.config) {
        (Some(f), _) => (
            pilepose_config::load(f).unwrap_or_else(|e| fail(2, e)),
            f.clone(),
        ),
        (None, Some(text)) => (
            pilepose_config::load_str(text, &format!("{} (its recorded configuration)", a.cloud))
                .unwrap_or_else(|e| fail(2, e)),
            "the recorded configuration".to_owned(),
        ),
        (None, None) => (
            pilepose_config::Config::default(),
            "the defaults".to_owned(),
        ),
    };
    let mut progress = Progress::new(rec.events.len());
    let report = pilepose_tools::replay::run(&rec, &cfg, &from, &mut progress);
    progress.finish();
    if a.json {
        for s in &report.sweeps {
            println!("{}", s.json());
        }
        println!("{}", report.summary_json());
    } else {
        print!("{}", report.text());
    }
}

fn out_dir(a: &Args) -> String {
    let dir = a.out.clone().unwrap_or_else(|| ".".into());
    std::fs::create_dir_all(&dir).unwrap_or_else(|e| fail(2, format!("{dir}: {e}")));
    dir
}

fn write(path: &str, text: &str) {
    std::fs::write(path, text).unwrap_or_else(|e| fail(3, format!("{path}: {e}")));
}

/// An experiment's report: `STEM.md` and `STEM.json` into `--out` (made if missing), then the
/// JSON (`--json`) or the markdown on standard output. Returns `--out`, for any other files.
fn publish<'a>(a: &'a Args, stem: &str, markdown: &str, json: &str) -> Option<&'a str> {
    let dir = a.out.as_deref();
    if let Some(dir) = dir {
        std::fs::create_dir_all(dir).unwrap_or_else(|e| fail(2, format!("{dir}: {e}")));
        write(&format!("{dir}/{stem}.md"), markdown);
        write(&format!("{dir}/{stem}.json"), json);
    }
    if a.json {
        println!("{json}");
    } else {
        print!("{markdown}");
    }
    dir
}

fn experiments(a: &Args) -> Vec<Experiment> {
    match a.experiment.as_deref().unwrap_or("all") {
        "all" => Experiment::ALL.to_vec(),
        name => vec![Experiment::parse(name).unwrap_or_else(|| {
            fail(
                2,
                format!(
                    "--experiment {name:?} is not distance, view-angle, sweep-speed, noise or all"
                ),
            )
        })],
    }
}

/// The irregular heaps `all` runs Table I's experiments on besides the twin cones.
const HEAP_SCENES: [&str; 2] = ["heap-rough-mid", "heaps-touching"];

fn twin_cones() -> Scene {
    Scene::builtin("twin-cones").unwrap_or_else(|e| fail(3, e))
}

fn run_consistency(
    list: &[Experiment],
    scene: &Scene,
    setup: &Setup,
    params: &Params,
    options: consistency::Options,
    progress: &mut Progress,
) -> Vec<consistency::Measured> {
    list.iter()
        .map(|e| {
            consistency::run(*e, scene, setup, params, options, progress)
                .unwrap_or_else(|m| fail(3, m))
        })
        .collect()
}

fn main() {
    let a = parse().unwrap_or_else(|e| fail(2, e));
    let params = match &a.config {
        Some(f) => {
            pilepose_config::load(f)
                .unwrap_or_else(|e| fail(2, e))
                .scorer
        }
        None => Params::default(),
    };
    let setup = Setup::parse(&a.device, a.resolution, a.frequency).unwrap_or_else(|e| fail(2, e));
    let options = consistency::Options {
        seeds: a.seeds.max(1),
        grid_jitter: a.grid_jitter,
    };
    match a.command.as_str() {
        "score" => score(&a, &params),
        "replay" => replay(&a),
        "consistency" => {
            let list = experiments(&a);
            let (setup, params, options) = if a.paper_setup {
                let (s, p, o) = consistency::paper_like(&params).unwrap_or_else(|e| fail(2, e));
                (
                    s,
                    p,
                    consistency::Options {
                        seeds: options.seeds,
                        ..o
                    },
                )
            } else {
                (setup, params, options)
            };
            let scene = match &a.scene {
                Some(spec) => Scene::load(spec).unwrap_or_else(|e| fail(2, e)),
                None => twin_cones(),
            };
            let mut progress = Progress::new(list.len() * 8 * options.seeds);
            let results = run_consistency(&list, &scene, &setup, &params, options, &mut progress);
            progress.finish();
            let table = format!(
                "{}\n{}",
                consistency::markdown(&results),
                consistency::findings_markdown(&consistency::findings(&results))
            );
            publish(&a, "consistency", &table, &consistency::json(&results));
        }
        "profile" => {
            let dir = out_dir(&a);
            let mut progress = Progress::new(1 + 8 * options.seeds);
            progress.set_message("Fig. 5");
            let mut files = profile::fig5(&twin_cones(), &setup, &params, &dir)
                .unwrap_or_else(|e| fail(3, e))
                .files;
            progress.step();
            let view = run_consistency(
                &[Experiment::ViewAngle],
                &twin_cones(),
                &setup,
                &params,
                options,
                &mut progress,
            );
            files.extend(
                profile::fig6(&view[0], &dir)
                    .unwrap_or_else(|e| fail(3, e))
                    .files,
            );
            progress.finish();
            for f in files {
                println!("{f}");
            }
        }
        "regret" => {
            let seed = a.seed.unwrap_or(regret::SEED);
            let mut progress = Progress::new(regret::views(&setup, seed).len());
            let r =
                regret::run(&setup, &params, seed, &mut progress).unwrap_or_else(|e| fail(3, e));
            progress.finish();
            publish(&a, "regret", &r.markdown(), &r.json());
            if !a.json
                && let Some(w) = r.winner()
            {
                println!("\nleast useful fill lost: {}", w.name);
            }
        }
        "robustness" => {
            let mut progress = Progress::new(robustness::runs());
            let (name, scene) = match &a.scene {
                Some(spec) => (
                    spec.clone(),
                    Scene::load(spec).unwrap_or_else(|e| fail(2, e)),
                ),
                None => ("the twin cones".to_owned(), twin_cones()),
            };
            let r = robustness::run(&name, &scene, &params, a.seed.unwrap_or(1), &mut progress)
                .unwrap_or_else(|e| fail(3, e));
            progress.finish();
            if let Some(dir) = publish(&a, "robustness", &r.markdown(), &r.json()) {
                r.plot(&format!("{dir}/robustness.svg"))
                    .unwrap_or_else(|e| fail(3, e));
            }
        }
        "beams" => {
            let mut progress = Progress::new(beams::runs());
            let r = beams::run(&params, &mut progress).unwrap_or_else(|e| fail(3, e));
            progress.finish();
            publish(&a, "beams", &r.markdown(), &r.json());
        }
        "bench" => {
            let mut progress = Progress::new(5);
            let t = timing::run(&setup, &params, a.repeats, &mut progress)
                .unwrap_or_else(|e| fail(3, e));
            progress.finish();
            let md = timing::markdown(&t);
            if let Some(dir) = &a.out {
                std::fs::create_dir_all(dir).unwrap_or_else(|e| fail(2, format!("{dir}: {e}")));
                write(&format!("{dir}/bench.md"), &md);
            }
            print!("{md}");
        }
        _ => {
            // all
            let dir = out_dir(&a);
            let started = std::time::Instant::now();
            let mut progress = Progress::new(
                (2 + HEAP_SCENES.len()) * 4 * 8 * options.seeds
                    + 1
                    + regret::views(&setup, regret::SEED).len()
                    + 5,
            );
            let results = run_consistency(
                &Experiment::ALL,
                &twin_cones(),
                &setup,
                &params,
                options,
                &mut progress,
            );
            let found = consistency::findings_markdown(&consistency::findings(&results));
            write(
                &format!("{dir}/consistency.md"),
                &format!("{}\n{found}", consistency::markdown(&results)),
            );
            write(
                &format!("{dir}/consistency.json"),
                &consistency::json(&results),
            );
            let (paper_setup, paper_params, paper_options) =
                consistency::paper_like(&params).unwrap_or_else(|e| fail(2, e));
            let paper_options = consistency::Options {
                seeds: options.seeds,
                ..paper_options
            };
            let paper = run_consistency(
                &Experiment::ALL,
                &twin_cones(),
                &paper_setup,
                &paper_params,
                paper_options,
                &mut progress,
            );
            let paper_found = consistency::findings_markdown(&consistency::findings(&paper));
            write(
                &format!("{dir}/consistency-paper-setup.md"),
                &format!("{}\n{paper_found}", consistency::markdown(&paper)),
            );
            write(
                &format!("{dir}/consistency-paper-setup.json"),
                &consistency::json(&paper),
            );
            // Table I on irregular heaps too (beyond the paper).
            for name in HEAP_SCENES {
                let scene = Scene::builtin(name).unwrap_or_else(|e| fail(3, e));
                let r = run_consistency(
                    &Experiment::ALL,
                    &scene,
                    &setup,
                    &params,
                    options,
                    &mut progress,
                );
                write(
                    &format!("{dir}/consistency-{name}.md"),
                    &consistency::markdown(&r),
                );
                write(
                    &format!("{dir}/consistency-{name}.json"),
                    &consistency::json(&r),
                );
            }
            progress.set_message("Fig. 5");
            let mut files = profile::fig5(&twin_cones(), &setup, &params, &dir)
                .unwrap_or_else(|e| fail(3, e))
                .files;
            progress.step();
            let view = results
                .iter()
                .find(|r| r.experiment == Experiment::ViewAngle)
                .unwrap_or_else(|| fail(3, "no view-angle results"));
            files.extend(
                profile::fig6(view, &dir)
                    .unwrap_or_else(|e| fail(3, e))
                    .files,
            );
            let r = regret::run(&setup, &params, regret::SEED, &mut progress)
                .unwrap_or_else(|e| fail(3, e));
            write(&format!("{dir}/regret.md"), &r.markdown());
            write(&format!("{dir}/regret.json"), &r.json());
            let t = timing::run(&setup, &params, a.repeats, &mut progress)
                .unwrap_or_else(|e| fail(3, e));
            write(&format!("{dir}/bench.md"), &timing::markdown(&t));
            progress.finish();
            let summary = format!(
                "# pile-eval all\n\nScanner: {}.\n\n## Consistency (Table I)\n\n{}\n{}\n## Consistency, the paper's setup\n\n{}, a triangulation with holes where points are more than 0.8 m apart, a column grid anchored to each scan.\n\n{}\n{}\n## Regret\n\n{}\nleast useful fill lost: {}\n\n## Timing\n\n{}\nFigures: {}\n\nAll of it in {:.0} s.\n",
                setup.describe(),
                consistency::markdown(&results),
                found,
                paper_setup.describe(),
                consistency::markdown(&paper),
                paper_found,
                r.markdown(),
                r.winner().map_or("-", |w| w.name.as_str()),
                timing::markdown(&t),
                files.join(", "),
                started.elapsed().as_secs_f64()
            );
            write(&format!("{dir}/results.md"), &summary);
            print!("{summary}");
        }
    }
}
