//! `pile-eval`: the daemon's scorer, offline, on point-cloud files.

use pilepose_tools::{cloudfile, eval};
use scorer::features::Class;
use scorer::params::Params;
use scorer::pipeline::SweepResult;
use scorer::ranking::QUANTITY_NAMES;
use scorer::report;

const HELP: &str = "\
pile-eval: pilepose's scorer, offline: find the pile in a cloud file and rank attack poses

USAGE:
    pile-eval score CLOUD [OPTIONS]

    CLOUD is PLY (ascii, binary little or big endian), PCD (ascii or binary) or XYZ text (x y z per
    line, comma or space separated); extra properties (labels, intensity) are ignored. The cloud
    goes through the very code the daemon runs at the end of a sweep: the same voxel grid, the
    per-point PCA, classes, MLESAC ground, RBNN clusters, foot points, the eight quantities and
    the ranking. Frames: everything is in the cloud's own frame, z up.

OPTIONS:
    --config FILE      take the [scorer] section of a pileposed TOML file (default: the defaults)
    --json             print one JSON object: ground_plane {normal, offset}, counts per class,
                       volume_m3, candidates (position, position_ground, heading_deg, AC,
                       AC_discrete, BC, BS, CC, CS, DC, DS, score, ...) and top (best first)
    --at POSES.csv     score these attack poses instead of finding them: a CSV with a header
                       naming columns x, y, heading_deg (the cloud's frame); candidates then come
                       in the file's order and top ranks all of them
    --export FILE.ply  write the labelled cloud (double x y z, uchar class, int cluster) for any
                       point-cloud viewer (CloudCompare, MeshLab, Open3D)
    -h, --help         this help

EXIT STATUS:
    0 candidates found (or every --at pose scored); 1 no pile, so no candidates;
    2 usage error, or the cloud or poses file cannot be read (the message names the file and the
    line or byte offset)

EXAMPLES:
    pile-eval score ../shared/data/clouds/cone-14m.ply
    pile-eval score cloud.pcd --json | jq '.candidates[.top[0]]'
    pile-eval score cloud.ply --at poses.csv --json
    pile-eval score sweep-42.ply --config /etc/pilepose/pileposed.toml --export labelled.ply
";

fn fail(code: i32, msg: impl std::fmt::Display) -> ! {
    eprintln!("pile-eval: {msg}");
    std::process::exit(code)
}

struct Args {
    cloud: String,
    config: Option<String>,
    json: bool,
    at: Option<String>,
    export: Option<String>,
}

fn parse() -> Result<Args, String> {
    use lexopt::prelude::*;
    let mut p = lexopt::Parser::from_env();
    let e = |e: lexopt::Error| e.to_string();
    match p.next().map_err(e)? {
        Some(Value(v)) if v == "score" => {}
        Some(Value(v)) => {
            return Err(format!(
                "unknown command {:?} (score; see --help)",
                v.to_string_lossy()
            ));
        }
        Some(Short('h') | Long("help")) | None => {
            print!("{HELP}");
            std::process::exit(0);
        }
        Some(other) => return Err(other.unexpected().to_string()),
    }
    let mut a = Args {
        cloud: String::new(),
        config: None,
        json: false,
        at: None,
        export: None,
    };
    while let Some(arg) = p.next().map_err(e)? {
        match arg {
            Long("config") => a.config = Some(p.value().map_err(e)?.string().map_err(e)?),
            Long("json") => a.json = true,
            Long("at") => a.at = Some(p.value().map_err(e)?.string().map_err(e)?),
            Long("export") => a.export = Some(p.value().map_err(e)?.string().map_err(e)?),
            Short('h') | Long("help") => {
                print!("{HELP}");
                std::process::exit(0);
            }
            Value(v) if a.cloud.is_empty() => a.cloud = v.string().map_err(e)?,
            other => return Err(other.unexpected().to_string()),
        }
    }
    if a.cloud.is_empty() {
        return Err("score needs a CLOUD file (see --help)".into());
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
    let raw = cloudfile::read(&a.cloud).unwrap_or_else(|e| fail(2, e));
    if raw.is_empty() {
        fail(2, format!("{}: no points", a.cloud));
    }
    let poses =
        a.at.as_ref()
            .map(|f| cloudfile::read_poses(f).unwrap_or_else(|e| fail(2, e)));
    let eval::Scored {
        points,
        result,
        top,
        truncated,
    } = eval::score(&raw, &params, poses.as_deref());
    if truncated {
        eprintln!(
            "pile-eval: {}: more than scorer.cloud.max-voxels ({}) voxels; the rest are left out",
            a.cloud, params.cloud.max_voxels
        );
    }
    if let Some(out) = &a.export {
        let bytes = report::ply(
            &points,
            &result.classes,
            &result.clusters,
            &format!("pile-eval score {}", a.cloud),
        );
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
