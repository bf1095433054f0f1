//! pile-eval's experiments as a user runs them: each command's files and JSON, the paper's findings
//! in the paper-like setup, the regret ranking, quiet output when piped, and usage errors.

use serde_json::Value;
use std::path::PathBuf;
use std::process::{Command, Output};

fn eval(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_pile-eval"))
        .args(args)
        .output()
        .expect("run pile-eval")
}

fn ok(out: &Output) -> &Output {
    assert!(
        out.status.success(),
        "exit {:?}, stderr {}",
        out.status.code(),
        String::from_utf8_lossy(&out.stderr)
    );
    // Piped: no progress bar, nothing on stderr.
    assert!(
        out.stderr.is_empty(),
        "stderr: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

fn json(out: &Output) -> Value {
    serde_json::from_slice(&ok(out).stdout).unwrap_or_else(|e| {
        panic!(
            "{e}: stdout {:?}",
            String::from_utf8_lossy(&out.stdout)
                .chars()
                .take(400)
                .collect::<String>()
        )
    })
}

fn f(v: &Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("{v} is not a number"))
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("pile-eval-exp-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

const ROWS: [&str; 8] = ["AC", "AC_discrete", "BC", "BS", "CC", "CS", "DC", "DS"];

#[test]
fn the_distance_column_scores_the_fixed_edge_in_eight_registered_scans() {
    let out = json(&eval(&[
        "consistency",
        "--experiment",
        "distance",
        "--seeds",
        "1",
        "--json",
    ]));
    let e = &out["experiments"][0];
    assert_eq!(e["name"], "distance");
    let scans = e["scans"].as_array().unwrap();
    assert_eq!(scans.len(), 8);
    // 6 to 20 m in 2 m steps.
    for (i, s) in scans.iter().enumerate() {
        assert!(
            (f(&s["value"]) - (6.0 + 2.0 * i as f64)).abs() < 1e-9,
            "{s}"
        );
    }
    // 49 edge points from −6 to 6 m; a value for each (or null where no quadric fits) per scan.
    let ys = e["edge_y"].as_array().unwrap();
    assert_eq!(ys.len(), 49);
    assert_eq!((f(&ys[0]), f(&ys[48])), (-6.0, 6.0));
    let values = e["values"].as_array().unwrap();
    assert_eq!(values.len(), 8);
    let mut measured = 0;
    for scan in values {
        let scan = scan.as_array().unwrap();
        assert_eq!(scan.len(), 49);
        for p in scan {
            let p = p.as_array().unwrap();
            assert_eq!(p.len(), 8);
            // A_C is measurable everywhere on the edge.
            assert!(f(&p[0]).is_finite() && f(&p[0]) > 0.0, "{p:?}");
            measured += p.iter().filter(|v| v.is_number()).count();
        }
    }
    assert!(measured > 8 * 49 * 7, "{measured} values measured");
    // The statistic is a normalised standard deviation: between 0 and a little over 1, never 0
    // (the scans do differ), and D_C far more consistent than A_C over distance (0.05 against
    // 0.16 when this was written; the paper 0.09 against 0.79).
    let c = &e["consistency"];
    for q in ROWS {
        let v = f(&c[q]);
        assert!(v > 0.0 && v < 1.5, "{q} {v}");
        assert!(f(&e["paper"][q]) > 0.0);
    }
    assert!(f(&c["DC"]) < 0.5 * f(&c["AC"]), "{c}");
    assert!((f(&e["paper"]["DC"]) - 0.088).abs() < 1e-12);
    // Findings come with it; this one is about the sideload rows, and holds here.
    let findings = out["findings"].as_array().unwrap();
    assert_eq!(findings.len(), 4);
    assert_eq!(
        findings[2]["claim"],
        "B_S is the least consistent sideload measure"
    );
    assert_eq!(findings[2]["holds"], true);
}

#[test]
fn table_i_says_how_far_it_can_be_trusted_and_runs_on_a_heap() {
    let out = json(&eval(&[
        "consistency",
        "--experiment",
        "distance",
        "--seeds",
        "1",
        "--json",
    ]));
    let e = &out["experiments"][0];
    let sets = e["pose_sets"].as_object().unwrap();
    assert_eq!(sets.len(), 3);
    let all = &sets["all edge points"];
    let no_crease = &sets["without the crease (|y| ≥ 1 m)"];
    // The statistic over all edge points is the table's own.
    assert!((f(&all["DC"]) - f(&e["consistency"]["DC"])).abs() < 1e-12);
    // The crease carries the normaliser: without it D_C's figure is several times larger
    // (0.05 → 0.8 when this was written), while its absolute per-pose spread stays a few per cent.
    assert!(f(&no_crease["DC"]) > 4.0 * f(&all["DC"]), "{sets:?}");
    let rel = &e["relative_spread"];
    assert!(f(&rel["DC"]) > 0.0 && f(&rel["DC"]) < 0.1, "{rel}");
    assert!(f(&rel["F"]) > 0.0 && f(&rel["F"]) < 0.1, "{rel}");
    assert!(f(&rel["BS"]) > f(&rel["DC"]), "{rel}");
    // And on an irregular heap, through --scene: its front foot, the same table.
    let out = json(&eval(&[
        "consistency",
        "--experiment",
        "distance",
        "--seeds",
        "1",
        "--scene",
        "builtin:heap-rough-low",
        "--json",
    ]));
    let e = &out["experiments"][0];
    // The heap's foot is 4.3 m round: the edge points within y ±6 m that it reaches, −4.25 to 4.25.
    let ys = e["edge_y"].as_array().unwrap();
    assert_eq!(ys.len(), 35);
    assert_eq!((f(&ys[0]), f(&ys[34])), (-4.25, 4.25));
    for q in ROWS {
        let v = f(&e["consistency"][q]);
        assert!(v > 0.0 && v < 1.5, "{q} {v}");
    }
}

#[test]
fn the_paper_like_setup_reproduces_all_four_findings() {
    let out = ok(&eval(&["consistency", "--paper-setup", "--seeds", "1"])).clone();
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.starts_with("| quantity | distance (ours) | distance (paper) |"));
    let verdicts: Vec<&str> = text.lines().filter(|l| l.starts_with("- ")).collect();
    assert_eq!(verdicts.len(), 4, "{text}");
    for v in verdicts {
        assert!(v.starts_with("- ✔"), "{v}\n{text}");
    }
}

#[test]
fn profile_writes_the_figures_and_their_data() {
    let dir = scratch("profile");
    let out = ok(&eval(&[
        "profile",
        "--seeds",
        "1",
        "--out",
        dir.to_str().unwrap(),
    ]))
    .clone();
    let listed = String::from_utf8(out.stdout).unwrap();
    for name in [
        "fig5.csv",
        "fig5-convexity.svg",
        "fig5-sideload.svg",
        "fig6.csv",
        "fig6-view-angle-bands.svg",
    ] {
        let p = dir.join(name);
        assert!(listed.contains(name), "{name} not listed in {listed}");
        let text = std::fs::read_to_string(&p).unwrap();
        if name.ends_with(".svg") {
            assert!(text.contains("<svg") && text.trim_end().ends_with("</svg>"));
            // Plotted lines, not an empty frame.
            assert!(text.matches("<polyline").count() >= 3, "{name}");
        }
    }
    // Fig. 5: y from −6 to 6 m, every quantity; the hollow (y = 0) is where D_C is lowest, i.e.
    // least convex, and A_C highest.
    let csv = std::fs::read_to_string(dir.join("fig5.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(
        lines.next().unwrap(),
        "y_m,AC,AC_discrete,BC,BS,CC,CS,DC,DS"
    );
    let rows: Vec<Vec<f64>> = lines
        .map(|l| {
            l.split(',')
                .map(|v| v.parse().unwrap_or(f64::NAN))
                .collect()
        })
        .collect();
    assert_eq!(rows.len(), 49);
    let lowest = |col: usize| {
        rows.iter()
            .filter(|r| r[col].is_finite())
            .min_by(|a, b| a[col].total_cmp(&b[col]))
            .unwrap()[0]
    };
    let highest = |col: usize| {
        rows.iter()
            .filter(|r| r[col].is_finite())
            .max_by(|a, b| a[col].total_cmp(&b[col]))
            .unwrap()[0]
    };
    assert_eq!(lowest(7), 0.0, "D_C");
    assert_eq!(lowest(5), 0.0, "C_C");
    assert_eq!(highest(1), 0.0, "A_C");
    // Fig. 6: the right half (0 to −5.5 m), a band (min ≤ max) per convexity measure.
    let bands = std::fs::read_to_string(dir.join("fig6.csv")).unwrap();
    let mut lines = bands.lines();
    assert_eq!(
        lines.next().unwrap(),
        "y_m,AC_min,AC_max,BC_min,BC_max,CC_min,CC_max,DC_min,DC_max"
    );
    let mut n = 0;
    for l in lines {
        let v: Vec<f64> = l.split(',').map(|v| v.parse().unwrap()).collect();
        assert!(v[0] <= 0.0 && v[0] >= -5.5, "{l}");
        for k in 0..4 {
            assert!(v[1 + 2 * k] <= v[2 + 2 * k], "{l}");
        }
        n += 1;
    }
    assert_eq!(n, 23);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn regret_ranks_a_below_d_and_names_a_winner() {
    let dir = scratch("regret");
    let out = json(&eval(&["regret", "--json", "--out", dir.to_str().unwrap()]));
    let views = out["views"].as_array().unwrap();
    assert_eq!(views.len(), 42, "fourteen scenes, three views each");
    for v in views {
        // The best achievable useful fill is at most the fill, and a real load.
        let (u, fill) = (f(&v["best_useful_fill_m3"]), f(&v["best_fill_m3"]));
        assert!(u > 0.1 && u <= fill + 1e-12, "{v}");
    }
    let rankings = out["rankings"].as_array().unwrap();
    let lost = |name: &str| {
        let r = rankings
            .iter()
            .find(|r| r["ranking"] == name)
            .unwrap_or_else(|| panic!("no ranking {name}"));
        f(&r["useful_fill_lost_pct"])
    };
    for r in rankings {
        let l = f(&r["useful_fill_lost_pct"]);
        assert!((0.0..=100.0).contains(&l), "{r}");
        assert!(r["best_picks"].as_u64().unwrap() <= 42);
        // Per scene, the mean over its three views.
        let by_scene = r["useful_fill_lost_pct_by_scene"].as_object().unwrap();
        assert_eq!(by_scene.len(), 14, "{r}");
        let mean = by_scene.values().map(f).sum::<f64>() / 14.0;
        assert!((mean - l).abs() < 1e-9, "{r}");
    }
    // A balances lateral moment without regard to sideload; D with its sideload term does
    // markedly better (18 % against 10 % lost when this was written).
    assert!(
        lost("A") > lost("D") + 3.0,
        "A {} D {}",
        lost("A"),
        lost("D")
    );
    // The fill method (beyond the paper) aims at the fill itself: it loses the least (0.8 % against
    // D's 11 % when this was written; D loses 87 % on the old scoop's heap), and at most 5 % on
    // every scene (issue 13's goal; 2.1 % at worst, heap-boulders, when this was written).
    assert!(lost("F (fill)") < 3.0 && lost("F (fill)") < lost("D") - 3.0);
    let scene = |name: &str, s: &str| {
        let r = rankings.iter().find(|r| r["ranking"] == name).unwrap();
        f(&r["useful_fill_lost_pct_by_scene"][s])
    };
    let by_scene = rankings
        .iter()
        .find(|r| r["ranking"] == "F (fill)")
        .unwrap()["useful_fill_lost_pct_by_scene"]
        .as_object()
        .unwrap();
    for (s, l) in by_scene {
        assert!(f(l) <= 5.0, "F loses {l} % on {s}");
    }
    // A concave face costing (D's term below 0): on the single cone, convex everywhere, it
    // chooses as F does.
    assert_eq!(
        scene("F, a concave face ×1", "cone"),
        scene("F (fill)", "cone")
    );
    let winner = out["winner"].as_str().unwrap();
    assert_eq!(winner, "F (fill)");
    let best = rankings
        .iter()
        .map(|r| f(&r["useful_fill_lost_pct"]))
        .fold(f64::INFINITY, f64::min);
    assert_eq!(lost(winner), best);
    // --out writes the same table as markdown and the JSON.
    let md = std::fs::read_to_string(dir.join("regret.md")).unwrap();
    assert!(md.contains("| ranking | useful fill lost |") && md.contains("| D |"));
    let file: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("regret.json")).unwrap()).unwrap();
    assert_eq!(file["winner"], out["winner"]);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bench_times_every_method_on_every_scene() {
    let out = ok(&eval(&["bench", "--repeats", "1"])).clone();
    let text = String::from_utf8(out.stdout).unwrap();
    for scene in [
        "twin-cones",
        "cone",
        "pile-ramp",
        "tilted-ground",
        "far-pile",
    ] {
        let row = text
            .lines()
            .find(|l| l.starts_with(&format!("| {scene} |")))
            .unwrap_or_else(|| panic!("no row for {scene} in {text}"));
        let cells: Vec<&str> = row.split('|').map(str::trim).collect();
        // | scene | poses | A | B | C | D |: poses counted, every time positive.
        assert!(cells[2].parse::<u32>().unwrap() > 10, "{row}");
        for c in &cells[3..7] {
            assert!(c.parse::<f64>().unwrap() > 0.0, "{row}");
        }
    }
    assert!(text.contains("| paper | | 1800 | 1500 | 5500 | 1600 |"));
}

#[test]
fn usage_errors_exit_2_and_say_what_is_wrong() {
    let out = eval(&["consistency", "--experiment", "sideways"]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("--experiment \"sideways\""), "{err}");
    let out = eval(&["all"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("all needs --out DIR"));
    let out = eval(&["consistency", "--device", "lms999"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("lms999"));
    let out = eval(&[
        "consistency",
        "--device",
        "lms111",
        "--resolution-deg",
        "0.3",
    ]);
    assert_eq!(out.status.code(), Some(2));
    let out = eval(&["regret", "--seeds", "many"]);
    assert_eq!(out.status.code(), Some(2));
    let out = eval(&["robustness", "--scene", "builtin:no-such-pile"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("no-such-pile"));
    let out = eval(&["robustness", "--seed", "-1"]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("--seed \"-1\": invalid digit"), "{err}");
    // beams drives its own scenes and seeds.
    let out = eval(&["beams", "--seed", "2"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--seed is not an option"));
    // An option the command does not take (it used to be parsed and dropped without a word).
    for (args, name) in [
        (vec!["regret", "--seeds", "3"], "--seeds"),
        (vec!["robustness", "--device", "lms511"], "--device"),
        (
            vec!["score", "x.ply", "--experiment", "all"],
            "--experiment",
        ),
    ] {
        let out = eval(&args);
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            err.contains(&format!(
                "{name} is not an option of `pile-eval {}`",
                args[0]
            )),
            "{args:?}: {err}"
        );
    }
}

#[test]
fn robustness_measures_what_each_pose_error_costs() {
    let dir = scratch("robustness");
    let out = json(&eval(&[
        "robustness",
        "--json",
        "--out",
        dir.to_str().unwrap(),
    ]));
    let rows = out["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 21, "seven models, three levels each");
    // Perfect poses: the cloud lies on the true surface to the range noise.
    assert!(f(&out["smear_perfect_m"]) < 0.02, "{out}");
    assert!(out["sweeps"].as_u64().unwrap() >= 8);
    let of = |model: &str| -> Vec<&Value> { rows.iter().filter(|r| r["model"] == model).collect() };
    let raw = |r: &Value, key: &str| f(&r["raw"][key]);
    let fixed = |r: &Value, key: &str| f(&r["corrected"][key]);
    // Noise, drift and latency smear the cloud more at each level.
    for model in ["white noise", "drift", "latency"] {
        let s: Vec<f64> = of(model).iter().map(|r| raw(r, "smear_m")).collect();
        assert!(s[0] < s[1] && s[1] < s[2], "{model}: {s:?}");
    }
    // Latency at 1 m/s: 100 ms puts every beam 10 cm behind, which the cone's 33° flanks show
    // as a few centimetres vertically.
    let lat = raw(of("latency")[2], "smear_m");
    assert!(lat > 0.01 && lat < 0.1, "{lat}");
    // A bias moves the whole cloud rigidly: it misplaces the pile, not its shape, so its volume
    // holds (measured ≤ 0.3 %), while white noise of 0.2 m and 1° tears it (21 %).
    for r in of("bias") {
        assert!(raw(r, "volume_err") < 0.02, "{r}");
    }
    let worst = of("white noise")[2];
    assert!(raw(worst, "volume_err") > 0.1, "{worst}");
    // Smoothed and registered, the same noise leaves the volume within 3 % (measured 0.8 %)
    // and the smear under half (0.083 → 0.024 m); with 50 ms of latency on top, no jump (4 as
    // published).
    assert!(fixed(worst, "volume_err") < 0.03, "{worst}");
    assert!(
        fixed(worst, "smear_m") < raw(worst, "smear_m") / 2.0,
        "{worst}"
    );
    let goal = of("noise + latency")[2];
    assert!(fixed(goal, "volume_err") < 0.03, "{goal}");
    assert_eq!(goal["corrected"]["jumps"], 0, "{goal}");
    // Registration takes out most of a drift's smear (0.092 → 0.063 m) and of a 1 s dropout's
    // (0.053 → 0.006 m), where smoothing alone cannot.
    let drift = of("drift")[2];
    assert!(
        fixed(drift, "smear_m") < raw(drift, "smear_m") * 0.8,
        "{drift}"
    );
    // A GNSS fix that moves the pose by 0.1 m and 0.2° mid-drive: registered back to the cloud
    // (0.035 → 0.002 m).
    let fix = of("jump")[0];
    assert!(
        raw(fix, "smear_m") > 0.02 && fixed(fix, "smear_m") < 0.01,
        "{fix}"
    );
    let gap = of("dropouts")[1];
    assert!(fixed(gap, "smear_m") < raw(gap, "smear_m") * 0.5, "{gap}");
    // Perfect poses: the corrections leave the cloud where it was (measured +0.002 m, 0.14 %).
    let p = &out["perfect_corrected"];
    assert!(
        f(&p["smear_m"]).abs() < 0.005 && f(&p["volume_err"]) < 0.01,
        "{p}"
    );
    for name in ["robustness.md", "robustness.json", "robustness.svg"] {
        assert!(dir.join(name).is_file(), "{name}");
    }
    // Perfect poses hold one choice through the approach (the first choice waits on a place
    // seen squarely: it had been a flank 50° off the line of sight, which fell behind at 10 m),
    // and the corrections leave it where it was (measured 0.005 m; 0.25 m before).
    assert_eq!(out["jumps_perfect"], 0, "{out}");
    assert!(f(&out["perfect_score_loss"]) < 0.1, "{out}");
    // The issue-16 case, corrected, ends on a place the perfect run scores within 10 % of its
    // best (3.4 %, as its own choice).
    assert!(f(&goal["corrected"]["score_loss"]) < 0.1, "{goal}");
    // On the true surface, a bucket at that choice gets as much useful fill as at the perfect
    // run's (measured 0.6 % more; seeds 1-5 on three piles: at most 5.7 % less), where the poses
    // as published cost 24.5 %.
    assert!(f(&goal["corrected"]["true_loss"]) < 0.03, "{goal}");
    assert!(f(&goal["raw"]["true_loss"]) > 0.1, "{goal}");
    assert_eq!(p["jumps"], 0, "{p}");
    assert!(f(&p["chosen_err_m"]) < 0.05, "{p}");
    let md = std::fs::read_to_string(dir.join("robustness.md")).unwrap();
    assert!(md.contains("| white noise | σ 0.2 m, 1° | 0.0"), "{md}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn beams_measures_what_each_beam_effect_costs_on_the_approach() {
    let dir = scratch("beams");
    let out = json(&eval(&["beams", "--json", "--out", dir.to_str().unwrap()]));
    let rows = out["rows"].as_array().unwrap();
    assert_eq!(
        rows.len(),
        54,
        "three scenes, three seeds, five effects and clean beams reseeded"
    );
    let mut jumps = 0;
    for r in rows {
        // The volume holds within the 3 % under every effect (worst 2.96 %: all of them
        // on heap-boulders).
        assert!(f(&r["volume_err"]) < 0.03, "{r}");
        jumps += r["jumps"].as_u64().unwrap();
        // Where the choice moves, it moves to a place the clean drive scores within 20 % of its
        // best (measured: 17.2 % at worst; the clean drive's own choice on heap-rough-low is
        // 16.1 % below its best, held within the 15 % margin).
        assert!(f(&r["score_loss"]) < 0.2, "{r}");
        // And, judged on the true surface, a bucket there gets as much useful fill as at the
        // clean drive's choice, within 5 % (measured 4.7 % at worst, 0.5 % when the choice is
        // 7.25 m away on the twin cones): places metres apart round a pile are near-ties, and the
        // distance measures which one the noise put ahead, not what the beams cost.
        assert!(f(&r["true_loss"]) < 0.05, "{r}");
        // Mixed pixels are left out by the veil rule: the choice is the clean drive's.
        if r["effect"] == "mixed pixels" {
            assert!(f(&r["chosen_err_m"]) < 0.2, "{r}");
        }
        // Dust echoes, with the strongest of two kept, leave the volume alone (≤ 0.5 %).
        if r["effect"] == "dust" {
            assert!(f(&r["volume_err"]) < 0.01, "{r}");
        }
    }
    // Measured 0 in the 54 drives with a margin of 15 % of the best score (6 with 10 %; 11
    // before a dipping choice moved to a better pose at its place and a first choice waited on a
    // place seen squarely).
    assert!(jumps <= 2, "{jumps} jumps");
    // On the boulders' heap another seed of the clean beams' 1 cm range noise leaves the choice
    // where it was (within 0.04 m); on the twin cones, with near-ties all round, it does not, and
    // on heap-rough-low it moved 1.44 m in one seed of three.
    for r in rows
        .iter()
        .filter(|r| r["effect"] == "none, another noise seed")
    {
        if r["scene"] == "heap-boulders" {
            assert!(f(&r["chosen_err_m"]) < 0.2, "{r}");
        }
    }
    for name in ["beams.md", "beams.json"] {
        assert!(dir.join(name).is_file(), "{name}");
    }
    let md = std::fs::read_to_string(dir.join("beams.md")).unwrap();
    assert!(md.contains("| heap-boulders | all | 3 of 3 |"), "{md}");
    let _ = std::fs::remove_dir_all(&dir);
}
