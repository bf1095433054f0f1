//! Table I: how consistent each quantity is when the same pile is scanned from other distances,
//! view angles, sweep speeds and noise levels (paper IV-B).
//!
//! Each experiment scans the twin-cone pile eight times, every scan through the daemon's code
//! ([`chain`](super::chain)), all in the world frame (registered by construction), and scores the
//! same fixed edge points ([`edge`](super::edge)) in each. Each quantity is normalised by its total
//! mean and standard deviation over all edge points and scans; the table gives, per quantity, the
//! mean over the edge points of the per-point standard deviation across the scans (lower is more
//! consistent). A quadric with too few points to fit gives no value at that point and scan.

use super::chain::{Setup, Shot, sweep};
use super::edge::{EdgePoint, front_edge};
use crate::progress::Progress;
use crate::sim::scanner::ScannerConfig;
use crate::sim::scene::Scene;
use scorer::params::Params;
use scorer::pipeline::score_poses;
use scorer::ranking::QUANTITY_NAMES;
use std::fmt::Write as _;

/// One of Table I's simulated columns.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Experiment {
    /// 6 to 20 m from the pile's edge in 2 m steps, 3 m above the ground.
    Distance,
    /// 20 m from the hollow on an arc from 0° to 70°; the right half of the pile only.
    ViewAngle,
    /// Sweep speeds from 0.1 to 0.7 rad/s.
    SweepSpeed,
    /// Gaussian range noise from 0 to 10 cm.
    Noise,
}

impl Experiment {
    /// All four, in Table I's order.
    pub const ALL: [Experiment; 4] = [
        Experiment::Distance,
        Experiment::ViewAngle,
        Experiment::SweepSpeed,
        Experiment::Noise,
    ];

    /// The command-line name.
    pub fn name(self) -> &'static str {
        match self {
            Experiment::Distance => "distance",
            Experiment::ViewAngle => "view-angle",
            Experiment::SweepSpeed => "sweep-speed",
            Experiment::Noise => "noise",
        }
    }

    /// By command-line name.
    pub fn parse(s: &str) -> Option<Experiment> {
        Experiment::ALL.into_iter().find(|e| e.name() == s)
    }

    /// The paper's column for it in Table I.
    fn paper_column(self) -> usize {
        self as usize
    }

    /// The edge points it scores (y range).
    pub fn y_range(self) -> (f64, f64) {
        match self {
            Experiment::ViewAngle => (-5.5, 0.0),
            _ => (-6.0, 6.0),
        }
    }

    /// Its eight scans: a label, the varied value, the scan.
    pub fn shots(self, scene: &Scene, setup: &Setup) -> Vec<(String, f64, Shot)> {
        let hollow = front_edge(scene, 0.0, 0.0, 1.0)
            .first()
            .map_or(8.0, |e| e.at.x);
        let shot = |seed: u64, scanner: ScannerConfig| setup.shot(scene, scanner, seed);
        // The sweep-speed and noise scans stand 10 m from the hollow.
        let base = ScannerConfig {
            position: [hollow - 10.0, 0.0, 3.0],
            ..ScannerConfig::default()
        };
        (0..8)
            .map(|k| {
                let f = k as f64 / 7.0;
                let seed = k as u64 + 1;
                match self {
                    Experiment::Distance => {
                        let d = 6.0 + 2.0 * k as f64;
                        let s = ScannerConfig {
                            position: [hollow - d, 0.0, 3.0],
                            ..base.clone()
                        };
                        (format!("{d:.0} m"), d, shot(seed, s))
                    }
                    Experiment::ViewAngle => {
                        let a = 10.0 * k as f64;
                        let r = a.to_radians();
                        let s = ScannerConfig {
                            position: [hollow - 20.0 * r.cos(), -20.0 * r.sin(), 3.0],
                            yaw_deg: a,
                            ..base.clone()
                        };
                        (format!("{a:.0}°"), a, shot(seed, s))
                    }
                    Experiment::SweepSpeed => {
                        let w = 0.1 + 0.6 * f;
                        let s = ScannerConfig {
                            sweep_speed_deg_s: w.to_degrees(),
                            ..base.clone()
                        };
                        (format!("{w:.3} rad/s"), w, shot(seed, s))
                    }
                    Experiment::Noise => {
                        let n = 0.10 * f;
                        let s = ScannerConfig {
                            noise_m: n,
                            ..base.clone()
                        };
                        (format!("{:.1} cm", n * 100.0), n, shot(seed, s))
                    }
                }
            })
            .collect()
    }
}

/// The paper's Table I: rows AC, A'C, BC, BS, CC, CS, DC, DS; columns distance, view angle,
/// sweep speed, sensor noise (simulated) and the real pile.
pub const PAPER: [[f64; 5]; 8] = [
    [0.789, 0.956, 0.724, 0.960, 0.35],
    [0.954, 0.981, 0.861, 0.982, 0.43],
    [0.150, 0.272, 0.100, 0.281, 0.29],
    [1.250, 1.217, 1.025, 1.154, 1.24],
    [0.137, 0.707, 0.156, 0.946, 0.52],
    [0.163, 0.879, 0.280, 0.950, 0.64],
    [0.088, 0.290, 0.094, 0.341, 0.21],
    [0.176, 0.550, 0.173, 0.616, 0.26],
];

/// The paper's row names.
pub const ROWS: [&str; 8] = ["AC", "A'C", "BC", "BS", "CC", "CS", "DC", "DS"];

/// How an experiment is run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Options {
    /// Independent repetitions (other noise seeds); the table gives their mean.
    pub seeds: usize,
    /// Shift the column model's grid by a different random offset in each scan, as a column model
    /// anchored to each scan's own data would be (ours is anchored to the ground frame).
    pub grid_jitter: bool,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            seeds: 3,
            grid_jitter: false,
        }
    }
}

/// What one experiment measured.
#[derive(Debug, Clone)]
pub struct Measured {
    /// Which.
    pub experiment: Experiment,
    /// The edge points.
    pub edge: Vec<EdgePoint>,
    /// Each scan's label and varied value.
    pub scans: Vec<(String, f64)>,
    /// `values[scan][point][quantity]` (NaN: not measurable there).
    pub values: Vec<Vec<[f64; 8]>>,
    /// Per quantity: the mean normalised per-point standard deviation (Table I's number), the
    /// mean over the seeds.
    pub consistency: [f64; 8],
    /// Its standard deviation over the seeds (0 with one seed).
    pub spread: [f64; 8],
    /// The same statistic for method F's useful fill (beyond the paper): mean over the seeds and
    /// their standard deviation.
    pub fill: (f64, f64),
    /// How far the table can be trusted (the eight quantities, then F's fill): the statistic over
    /// three pose sets and the absolute per-pose spread, mean over the seeds.
    pub trust: super::trust::Trust<9>,
}

/// Runs one experiment: `options.seeds` times eight scans. `values` are the first seed's.
pub fn run(
    e: Experiment,
    scene: &Scene,
    setup: &Setup,
    params: &Params,
    options: Options,
    progress: &mut Progress,
) -> Result<Measured, String> {
    let (y0, y1) = e.y_range();
    let edge = front_edge(scene, y0, y1, 0.25);
    let poses: Vec<(glam::DVec2, f64)> = edge.iter().map(|p| (p.at, p.heading)).collect();
    let mut scans = Vec::new();
    let mut first_values = Vec::new();
    let mut per_seed = Vec::new();
    let mut fill_per_seed = Vec::new();
    let mut trust_per_seed = Vec::new();
    for seed in 0..options.seeds.max(1) {
        let mut values = Vec::new();
        let mut fills = Vec::new();
        for (k, (label, value, mut shot)) in e.shots(scene, setup).into_iter().enumerate() {
            progress.set_message(&format!("{} {label}", e.name()));
            shot.seed += 100 * seed as u64;
            let mut p = params.clone();
            if options.grid_jitter {
                let mut rng = scorer::rng::Rng::new(shot.seed * 31 + k as u64);
                let c = p.bucket.column_m;
                let u =
                    |r: &mut scorer::rng::Rng| (r.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
                p.bucket.column_origin_m = [u(&mut rng) * c, u(&mut rng) * c];
            }
            let out = sweep(&shot, &p).map_err(|m| format!("{} {label}: {m}", e.name()))?;
            let r = score_poses(&out.points, out.local, &p, &poses);
            values.push(
                r.candidates
                    .iter()
                    .map(|c| {
                        let mut q = c.q.paper();
                        if c.q.d_points == 0 {
                            q[6] = f64::NAN;
                            q[7] = f64::NAN;
                        }
                        q
                    })
                    .collect::<Vec<_>>(),
            );
            fills.push(r.candidates.iter().map(|c| [c.q.fill]).collect::<Vec<_>>());
            if seed == 0 {
                scans.push((label, value));
            }
            progress.step();
        }
        per_seed.push(normalised_deviation(&values));
        fill_per_seed.push(normalised_deviation(&fills)[0]);
        let nine: Vec<Vec<[f64; 9]>> = values
            .iter()
            .zip(&fills)
            .map(|(v, f)| {
                v.iter()
                    .zip(f)
                    .map(|(q, f)| {
                        let mut o = [0.0; 9];
                        o[..8].copy_from_slice(q);
                        o[8] = f[0];
                        o
                    })
                    .collect()
            })
            .collect();
        trust_per_seed.push(super::trust::measure(&nine, &edge));
        if seed == 0 {
            first_values = values;
        }
    }
    let mut consistency = [0.0; 8];
    let mut spread = [0.0; 8];
    let n = per_seed.len() as f64;
    for q in 0..8 {
        let m = per_seed.iter().map(|c| c[q]).sum::<f64>() / n;
        consistency[q] = m;
        spread[q] = if per_seed.len() > 1 {
            (per_seed.iter().map(|c| (c[q] - m).powi(2)).sum::<f64>() / (n - 1.0)).sqrt()
        } else {
            0.0
        };
    }
    let fm = fill_per_seed.iter().sum::<f64>() / n;
    let fs = if fill_per_seed.len() > 1 {
        (fill_per_seed.iter().map(|v| (v - fm).powi(2)).sum::<f64>() / (n - 1.0)).sqrt()
    } else {
        0.0
    };
    Ok(Measured {
        experiment: e,
        edge,
        scans,
        values: first_values,
        consistency,
        spread,
        fill: (fm, fs),
        trust: super::trust::mean(&trust_per_seed),
    })
}

/// Quantity `q`'s finite values over every scan and point of `values[scan][point][quantity]`.
pub fn finite_of<const N: usize>(values: &[Vec<[f64; N]>], q: usize) -> Vec<f64> {
    values
        .iter()
        .flat_map(|s| s.iter().map(move |p| p[q]))
        .filter(|v| v.is_finite())
        .collect()
}

/// The sample standard deviation (n − 1), `None` below two values.
pub fn sample_sd(v: &[f64]) -> Option<f64> {
    if v.len() < 2 {
        return None;
    }
    let m = v.iter().sum::<f64>() / v.len() as f64;
    Some((v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (v.len() - 1) as f64).sqrt())
}

/// Table I's statistic for each quantity of `values[scan][point][quantity]`.
pub fn normalised_deviation<const N: usize>(values: &[Vec<[f64; N]>]) -> [f64; N] {
    let mut out = [f64::NAN; N];
    let points = values.first().map_or(0, Vec::len);
    for (q, slot) in out.iter_mut().enumerate() {
        let all = finite_of(values, q);
        // Sample deviations (n − 1) here and per point below, as the paper's statistic reads.
        let Some(sd) = sample_sd(&all) else {
            continue;
        };
        let mean = all.iter().sum::<f64>() / all.len() as f64;
        if sd <= 0.0 {
            *slot = 0.0;
            continue;
        }
        let mut per_point = Vec::new();
        for p in 0..points {
            let v: Vec<f64> = values
                .iter()
                .map(|s| (s[p][q] - mean) / sd)
                .filter(|v| v.is_finite())
                .collect();
            per_point.extend(sample_sd(&v));
        }
        if !per_point.is_empty() {
            *slot = per_point.iter().sum::<f64>() / per_point.len() as f64;
        }
    }
    out
}

/// Table I as markdown: ours beside the paper's, per column.
pub fn markdown(results: &[Measured]) -> String {
    let mut s = String::from("| quantity |");
    for r in results {
        let _ = write!(
            s,
            " {} (ours) | {} (paper) |",
            r.experiment.name(),
            r.experiment.name()
        );
    }
    s.push_str("\n|---|");
    for _ in results {
        s.push_str("---|---|");
    }
    s.push('\n');
    for (q, row) in ROWS.iter().enumerate() {
        let _ = write!(s, "| {row} |");
        for r in results {
            let _ = write!(
                s,
                " {:.3} ± {:.3} | {:.3} |",
                r.consistency[q],
                r.spread[q],
                PAPER[q][r.experiment.paper_column()]
            );
        }
        s.push('\n');
    }
    s.push_str("| F (fill, beyond the paper) |");
    for r in results {
        let _ = write!(s, " {:.3} ± {:.3} | — |", r.fill.0, r.fill.1);
    }
    s.push('\n');
    s.push_str(&trust_markdown(results));
    s
}

/// How far the table can be trusted, per experiment: Table I's statistic over each pose set, and
/// the per-pose standard deviation over the quantity's typical magnitude.
pub fn trust_markdown(results: &[Measured]) -> String {
    use super::trust::POSE_SETS;
    let mut s = String::from(
        "\nHow far it can be trusted: Table I's statistic over three pose sets, and an absolute \
         figure, the per-pose standard deviation over the scans divided by the quantity's typical \
         magnitude (mean |value|).\n",
    );
    for r in results {
        let _ = write!(s, "\n{}:\n\n| quantity |", r.experiment.name());
        for (name, _) in POSE_SETS {
            let _ = write!(s, " {name} |");
        }
        s.push_str(" per-pose SD / magnitude |\n|---|---|---|---|---|\n");
        let names = ROWS.iter().copied().chain(std::iter::once("F (fill)"));
        for (q, row) in names.enumerate() {
            let _ = write!(s, "| {row} |");
            for k in 0..POSE_SETS.len() {
                let _ = write!(s, " {:.3} |", r.trust.sets[k][q]);
            }
            let _ = writeln!(s, " {:.3} |", r.trust.relative[q]);
        }
    }
    s
}

/// Everything as one JSON object: per experiment the scans, the table's numbers beside the paper's,
/// and every value at every edge point; then the paper's findings checked on them.
pub fn json(results: &[Measured]) -> String {
    let num = scorer::report::num;
    let mut s = String::from("{\"quantities\": [");
    for (i, q) in QUANTITY_NAMES.iter().enumerate() {
        let _ = write!(s, "{}\"{q}\"", if i > 0 { ", " } else { "" });
    }
    s.push_str("], \"experiments\": [");
    for (i, r) in results.iter().enumerate() {
        if i > 0 {
            s.push_str(", ");
        }
        let _ = write!(s, "{{\"name\": \"{}\", \"scans\": [", r.experiment.name());
        for (j, (label, v)) in r.scans.iter().enumerate() {
            let _ = write!(
                s,
                "{}{{\"label\": \"{label}\", \"value\": {}}}",
                if j > 0 { ", " } else { "" },
                num(*v)
            );
        }
        s.push_str("], \"consistency\": {");
        for (q, row) in QUANTITY_NAMES.iter().enumerate() {
            let _ = write!(
                s,
                "{}\"{row}\": {}",
                if q > 0 { ", " } else { "" },
                num(r.consistency[q])
            );
        }
        s.push_str("}, \"spread\": {");
        for (q, row) in QUANTITY_NAMES.iter().enumerate() {
            let _ = write!(
                s,
                "{}\"{row}\": {}",
                if q > 0 { ", " } else { "" },
                num(r.spread[q])
            );
        }
        let _ = write!(
            s,
            "}}, \"fill\": {{\"consistency\": {}, \"spread\": {}}}",
            num(r.fill.0),
            num(r.fill.1)
        );
        // How far it can be trusted: per pose set, and the absolute per-pose spread.
        let names: Vec<&str> = QUANTITY_NAMES.iter().copied().chain(["F"]).collect();
        let obj = |v: &[f64; 9]| {
            let body: Vec<String> = names
                .iter()
                .zip(v)
                .map(|(n, x)| format!("\"{n}\": {}", num(*x)))
                .collect();
            format!("{{{}}}", body.join(", "))
        };
        let sets: Vec<String> = super::trust::POSE_SETS
            .iter()
            .zip(&r.trust.sets)
            .map(|((name, _), v)| format!("\"{name}\": {}", obj(v)))
            .collect();
        let _ = write!(
            s,
            ", \"pose_sets\": {{{}}}, \"relative_spread\": {}",
            sets.join(", "),
            obj(&r.trust.relative)
        );
        s.push_str(", \"paper\": {");
        for (q, row) in QUANTITY_NAMES.iter().enumerate() {
            let _ = write!(
                s,
                "{}\"{row}\": {}",
                if q > 0 { ", " } else { "" },
                num(PAPER[q][r.experiment.paper_column()])
            );
        }
        s.push_str("}, \"edge_y\": [");
        for (j, p) in r.edge.iter().enumerate() {
            let _ = write!(s, "{}{}", if j > 0 { ", " } else { "" }, num(p.y));
        }
        s.push_str("], \"values\": [");
        for (k, scan) in r.values.iter().enumerate() {
            s.push_str(if k > 0 { ", [" } else { "[" });
            for (j, p) in scan.iter().enumerate() {
                let row: Vec<String> = p.iter().map(|v| num(*v)).collect();
                let _ = write!(s, "{}[{}]", if j > 0 { ", " } else { "" }, row.join(", "));
            }
            s.push(']');
        }
        s.push_str("]}");
    }
    s.push_str("], \"findings\": [");
    for (i, f) in findings(results).iter().enumerate() {
        // Claims and details are fixed ASCII text without quotes or backslashes.
        let _ = write!(
            s,
            "{}{{\"claim\": \"{}\", \"holds\": {}, \"detail\": \"{}\"}}",
            if i > 0 { ", " } else { "" },
            f.claim,
            f.holds,
            f.detail
        );
    }
    s.push_str("]}");
    s
}

/// The setup closest to the paper's section IV-B: its 1° beams (an LMS5xx at 25 Hz), neighbourhoods
/// widened to hold about as many of those sparser points as the defaults hold at 0.5°, a
/// triangulation that leaves holes where neighbouring points are more than 0.8 m apart (at
/// occlusions and on the sparse far side) rather than bridging them as the daemon's default does,
/// and a column grid anchored to each scan's own data. `params` gives everything else.
pub fn paper_like(params: &Params) -> Result<(Setup, Params, Options), String> {
    let setup = Setup::parse("lms511", Some(1.0), Some(25.0))?;
    let mut p = params.clone();
    p.detect.normal_radius_m = 0.6;
    p.detect.cluster_radius_m = 0.8;
    p.bucket.tin_max_edge_m = 0.8;
    if let Some((key, why)) = p.validate().into_iter().next() {
        return Err(format!("the paper-like setup breaks {key}: {why}"));
    }
    Ok((
        setup,
        p,
        Options {
            seeds: Options::default().seeds,
            grid_jitter: true,
        },
    ))
}

/// One of the paper's findings (IV-B), checked on a set of results.
#[derive(Debug, Clone, PartialEq)]
pub struct Finding {
    /// The claim, in the paper's terms.
    pub claim: &'static str,
    /// Whether these results bear it out, in every column it is about that was run.
    pub holds: bool,
    /// The numbers behind the verdict, per column.
    pub detail: String,
}

/// The convexity rows (AC, A'C, BC, CC, DC) and the sideload rows (BS, CS, DS) of [`ROWS`].
const CONVEXITY: [usize; 5] = [0, 1, 2, 4, 6];
const SIDELOAD: [usize; 3] = [3, 5, 7];
const AC: usize = 0;
const AC_DISCRETE: usize = 1;
const BS: usize = 3;
const DC: usize = 6;
const DS: usize = 7;

/// The four findings the paper draws from Table I's simulated columns: D_C is the most consistent
/// convexity measure over distance and sweep speed; D_S is among the two most consistent sideload
/// measures; B_S is the least consistent sideload measure; A'_C is less consistent than A_C.
pub fn findings(results: &[Measured]) -> Vec<Finding> {
    let rank_of = |r: &Measured, q: usize, group: &[usize]| {
        group
            .iter()
            .filter(|&&o| r.consistency[o] < r.consistency[q])
            .count()
    };
    let check = |claim, about: &dyn Fn(Experiment) -> bool, ok: &dyn Fn(&Measured) -> bool| {
        let mut holds = true;
        let mut detail = Vec::new();
        for r in results.iter().filter(|r| about(r.experiment)) {
            let good = ok(r);
            holds &= good;
            detail.push(format!(
                "{} {}",
                r.experiment.name(),
                if good { "yes" } else { "no" }
            ));
        }
        Finding {
            claim,
            holds: holds && !detail.is_empty(),
            detail: detail.join(", "),
        }
    };
    let near_and_speed = |e| matches!(e, Experiment::Distance | Experiment::SweepSpeed);
    vec![
        check(
            "D_C is the most consistent convexity measure (distance, sweep speed)",
            &near_and_speed,
            &|r| rank_of(r, DC, &CONVEXITY) == 0,
        ),
        check(
            "D_S is among the two most consistent sideload measures",
            &|_| true,
            &|r| rank_of(r, DS, &SIDELOAD) <= 1,
        ),
        check(
            "B_S is the least consistent sideload measure",
            &|_| true,
            &|r| rank_of(r, BS, &SIDELOAD) == SIDELOAD.len() - 1,
        ),
        check("A'_C is less consistent than A_C", &|_| true, &|r| {
            r.consistency[AC_DISCRETE] > r.consistency[AC]
        }),
    ]
}

/// The findings as a markdown list.
pub fn findings_markdown(findings: &[Finding]) -> String {
    let mut s = String::new();
    for f in findings {
        let _ = writeln!(
            s,
            "- {} {}: {}",
            if f.holds { "✔" } else { "✘" },
            f.claim,
            f.detail
        );
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_statistic_is_zero_when_scans_agree_and_grows_with_disagreement() {
        // Two points, three scans, one quantity varying by point only: perfectly consistent.
        let same: Vec<Vec<[f64; 8]>> = (0..3).map(|_| vec![[1.0; 8], [3.0; 8]]).collect();
        assert_eq!(normalised_deviation(&same)[0], 0.0);
        // Scans that swap the points' values: normalised by the sample sd of all four values
        // (mean 2, sd √(4/3)), each point ±√(3/4), whose sample sd is √(3/2).
        let swap = vec![vec![[1.0; 8], [3.0; 8]], vec![[3.0; 8], [1.0; 8]]];
        let d = normalised_deviation(&swap)[0];
        assert!((d - 1.5f64.sqrt()).abs() < 1e-12, "{d}");
        // Missing values are left out, not counted as zeros.
        let mut holes = swap.clone();
        holes[0][0][6] = f64::NAN;
        assert!(normalised_deviation(&holes)[6].is_finite());
    }

    #[test]
    fn shots_follow_the_paper() {
        let scene = Scene::builtin("twin-cones").unwrap();
        let setup = Setup::default();
        let d = Experiment::Distance.shots(&scene, &setup);
        let hollow = 14.0 - (36.0f64 - 4.84).sqrt();
        assert_eq!(d.len(), 8);
        assert!((d[0].2.scanner.position[0] - (hollow - 6.0)).abs() < 1e-9);
        assert!((d[7].2.scanner.position[0] - (hollow - 20.0)).abs() < 1e-9);
        assert_eq!(d[3].2.scanner.position[2], 3.0);
        let v = Experiment::ViewAngle.shots(&scene, &setup);
        let p = v[7].2.scanner.position;
        assert!(
            ((p[0] - hollow).hypot(p[1]) - 20.0).abs() < 1e-9 && v[7].2.scanner.yaw_deg == 70.0
        );
        let w = Experiment::SweepSpeed.shots(&scene, &setup);
        assert!((w[0].2.scanner.sweep_speed_deg_s - 0.1f64.to_degrees()).abs() < 1e-9);
        assert!((w[7].2.scanner.sweep_speed_deg_s - 0.7f64.to_degrees()).abs() < 1e-9);
        let n = Experiment::Noise.shots(&scene, &setup);
        assert_eq!((n[0].2.scanner.noise_m, n[7].2.scanner.noise_m), (0.0, 0.1));
    }

    fn measured(e: Experiment, consistency: [f64; 8]) -> Measured {
        Measured {
            experiment: e,
            edge: Vec::new(),
            scans: Vec::new(),
            values: Vec::new(),
            consistency,
            spread: [0.0; 8],
            fill: (0.0, 0.0),
            trust: crate::experiments::trust::Trust {
                sets: [[0.0; 9]; 3],
                relative: [0.0; 9],
            },
        }
    }

    #[test]
    fn the_papers_own_table_bears_out_its_findings_and_a_swapped_one_does_not() {
        // Table I's simulated columns, rows AC, A'C, BC, BS, CC, CS, DC, DS.
        let paper: Vec<Measured> = Experiment::ALL
            .iter()
            .map(|&e| measured(e, std::array::from_fn(|q| PAPER[q][e.paper_column()])))
            .collect();
        let f = findings(&paper);
        assert_eq!(f.len(), 4);
        assert!(f.iter().all(|f| f.holds), "{f:?}");
        assert_eq!(f[0].detail, "distance yes, sweep-speed yes");
        // Swap D and C (rows 4, 5 against 6, 7) in the distance column only: D_C is no longer
        // the best there, D_S is still second of three, and nothing else changes.
        let mut swapped = paper.clone();
        swapped[0].consistency.swap(4, 6);
        swapped[0].consistency.swap(5, 7);
        let f = findings(&swapped);
        assert!(!f[0].holds && f[0].detail == "distance no, sweep-speed yes");
        assert!(f[1].holds && f[2].holds && f[3].holds);
        // A'C better than AC in one column breaks the last finding.
        let mut better = paper;
        better[2].consistency[1] = 0.1;
        assert!(!findings(&better)[3].holds);
        // Nothing run: no finding holds by default.
        assert!(findings(&[]).iter().all(|f| !f.holds));
    }
}
