//! What real beams cost on the approach (issue 14): the drive of [`robustness`] (20 m to 6 m
//! before a pile at 1 m/s, perfect poses, the daemon's own chain, hysteresis and all), with each
//! of sick-sim's beam effects at a realistic level and with all of them together, against the
//! same drive with clean beams and the same range-noise seed.
//!
//! A single sweep's best candidate is the wrong thing to compare: on a pile every pose round the
//! foot is a near-tie of the next, and which is best is the noise's to decide. What a machine acts
//! on is the *chosen* pose, held by the hysteresis; that is what each row compares, at the end of
//! the approach.
//!
//! [`robustness`]: crate::experiments::robustness

use crate::experiments::cells::{json_number, metres, percent};
use crate::experiments::chain::{Setup, drive};
use crate::experiments::robustness::{Figures, TIE, figures, rms_to_truth};
use crate::progress::Progress;
use crate::sim::pose_error::PoseErrors;
use crate::sim::scanner::VehiclePath;
use crate::sim::scanner::{BeamModel, ScannerConfig};
use crate::sim::scene::Scene;
use scorer::incremental::SweepOutput;
use scorer::params::{EchoChoice, Params};

/// The scenes driven at: the twin cones, and two irregular heaps.
pub const SCENES: [&str; 3] = ["twin-cones", "heap-rough-low", "heap-boulders"];

/// Noise seeds per scene.
pub const SEEDS: [u64; 3] = [3, 4, 5];

/// Echoes the simulated device sends per beam (dust needs a second one to see through).
pub const ECHOES: u8 = 2;

/// Each effect at a realistic level, on `base`: range noise of σ + 0.5 mm/m + 5 mm·tan(incidence),
/// 3 % dropouts, 5 % dust echoes at a third of the surface's strength, mixed pixels at 60 % of
/// silhouette beams; then all of them together.
pub fn effects(base: &ScannerConfig) -> Vec<(&'static str, ScannerConfig)> {
    let with = |b: BeamModel| ScannerConfig {
        beams: b,
        ..base.clone()
    };
    let noise = BeamModel {
        noise_per_m: 0.0005,
        noise_incidence: 0.005,
        ..base.beams
    };
    let dropout = BeamModel {
        dropout: 0.03,
        ..base.beams
    };
    let dust = BeamModel {
        dust: 0.05,
        dust_rssi: 0.33,
        ..base.beams
    };
    let all = BeamModel {
        dropout: 0.03,
        dust: 0.05,
        dust_rssi: 0.33,
        ..noise
    };
    vec![
        ("noise", with(noise)),
        ("dropouts", with(dropout)),
        ("dust", with(dust)),
        (
            "mixed pixels",
            ScannerConfig {
                mixed_pixel_probability: 0.6,
                ..base.clone()
            },
        ),
        (
            "all",
            ScannerConfig {
                mixed_pixel_probability: 0.6,
                ..with(all)
            },
        ),
    ]
}

/// The scorer settings of every run: a site with dust keeps the strongest echo of two.
pub fn site_params(params: &Params) -> Params {
    Params {
        echo: EchoChoice::Strongest,
        ..params.clone()
    }
}

/// One effect on one scene with one seed, against the clean drive.
#[derive(Debug, Clone)]
pub struct Row {
    /// The scene.
    pub scene: String,
    /// The effect.
    pub effect: String,
    /// The noise seed.
    pub seed: u64,
    /// Against the clean drive.
    pub figures: Figures,
    /// Mean signed relative volume difference over the sweeps (a bias, where `figures`'s is the
    /// mean of its size).
    pub volume_bias: f64,
}

/// Every row, and the clean drives' own figures.
pub struct Report {
    /// Sweeps per drive, per scene.
    pub sweeps: Vec<(String, usize)>,
    /// The clean drives' own figures (jumps, how far below its best its own choice scores), per
    /// scene and seed.
    pub clean: Vec<(String, u64, Figures)>,
    /// One row per scene, seed and effect.
    pub rows: Vec<Row>,
}

/// The row of clean beams with another range-noise seed than the clean drive's.
pub const RESEEDED: &str = "none, another noise seed";

/// What [`RESEEDED`] adds to the seed.
const RESEED_OFFSET: u64 = 1000;

/// Drives: per scene and seed, the clean one, one per effect and the reseeded one.
pub fn runs() -> usize {
    SCENES.len() * SEEDS.len() * (2 + effects(&ScannerConfig::default()).len())
}

fn volume_bias(outs: &[SweepOutput], clean: &[SweepOutput]) -> f64 {
    let k = outs.len().min(clean.len());
    (0..k)
        .map(|i| {
            let v0 = clean[i].result.pile_volume;
            (outs[i].result.pile_volume - v0) / v0.max(1e-9)
        })
        .sum::<f64>()
        / k.max(1) as f64
}

/// The approach at `scene` (20 m to 6 m at 1 m/s, perfect poses) with `scanner`'s beams and
/// range-noise `seed`, [`ECHOES`] echoes per beam, scored with `params` as given (the runs of
/// [`run`] take [`site_params`] of them).
pub fn approach(
    scene: &Scene,
    scanner: ScannerConfig,
    seed: u64,
    params: &Params,
) -> Result<Vec<SweepOutput>, String> {
    let base = scene.scanner.clone().unwrap_or_default();
    let path = VehiclePath::approach(scene, &base, 20.0, 6.0, 1.0)
        .ok_or("no pile ahead of the scanner")?;
    let mut shot = Setup::default().shot(scene, scanner, seed);
    shot.echoes = ECHOES;
    drive(&shot, &path, &PoseErrors::default(), params)
}

/// Drives every scene, seed and effect.
pub fn run(params: &Params, progress: &mut Progress) -> Result<Report, String> {
    let params = site_params(params);
    let mut report = Report {
        sweeps: Vec::new(),
        clean: Vec::new(),
        rows: Vec::new(),
    };
    for name in SCENES {
        let scene = Scene::builtin(name).map_err(|e| e.to_string())?;
        let base = scene.scanner.clone().unwrap_or_default();
        let drive = |scanner: ScannerConfig, seed: u64| {
            approach(&scene, scanner, seed, &params).map_err(|e| format!("{name}: {e}"))
        };
        for seed in SEEDS {
            progress.set_message(&format!("{name}, seed {seed}, clean"));
            let clean = drive(base.clone(), seed)?;
            progress.step();
            if seed == SEEDS[0] {
                report.sweeps.push((name.to_owned(), clean.len()));
            }
            let clean_figures = figures(&clean, &clean, 0.0, &scene, &params);
            report.clean.push((name.to_owned(), seed, clean_figures));
            let smear0 = rms_to_truth(&clean, &scene);
            // The yardstick: clean beams with another range-noise seed. On a pile with near-ties
            // all round, 1 cm of noise decides which of them a drive chooses as much as any effect.
            let mut runs = effects(&base);
            runs.push((RESEEDED, base.clone()));
            for (effect, scanner) in runs {
                progress.set_message(&format!("{name}, seed {seed}, {effect}"));
                let noise_seed = if effect == RESEEDED {
                    seed + RESEED_OFFSET
                } else {
                    seed
                };
                let outs = drive(scanner, noise_seed)?;
                progress.step();
                report.rows.push(Row {
                    scene: name.to_owned(),
                    effect: effect.to_owned(),
                    seed,
                    figures: figures(&outs, &clean, smear0, &scene, &params),
                    volume_bias: volume_bias(&outs, &clean),
                });
            }
        }
    }
    Ok(report)
}

/// The summary of one scene and effect over the seeds.
#[derive(Debug, Clone)]
pub struct Summary {
    /// The scene.
    pub scene: String,
    /// The effect.
    pub effect: String,
    /// Seeds whose chosen pose at the end is within [`CHOSEN_GOAL_M`] of the clean drive's.
    pub within: usize,
    /// Seeds.
    pub seeds: usize,
    /// The largest distance of the chosen pose from the clean drive's, at the end, m.
    pub worst_chosen_m: f64,
    /// The largest distance from the clean drive's nearest near-tie, m.
    pub worst_tie_m: f64,
    /// The most the clean drive scores a chosen place below its best (see
    /// [`Figures::score_loss`]).
    pub worst_score_loss: f64,
    /// The most true useful fill the choice loses against the clean drive's (see
    /// [`Figures::true_loss`]; negative: it gains).
    pub worst_true_loss: f64,
    /// The largest mean volume error over a drive.
    pub worst_volume: f64,
    /// The mean signed volume difference over the seeds.
    pub mean_bias: f64,
    /// Jumps over all seeds.
    pub jumps: usize,
}

/// The bound on the chosen pose, m.
pub const CHOSEN_GOAL_M: f64 = 0.2;

/// The bound on the volume.
pub const VOLUME_GOAL: f64 = 0.03;

impl Report {
    /// Per scene and effect, over the seeds.
    pub fn summaries(&self) -> Vec<Summary> {
        let mut out: Vec<Summary> = Vec::new();
        for r in &self.rows {
            let f = &r.figures;
            let s = match out
                .iter_mut()
                .find(|s| s.scene == r.scene && s.effect == r.effect)
            {
                Some(s) => s,
                None => {
                    out.push(Summary {
                        scene: r.scene.clone(),
                        effect: r.effect.clone(),
                        within: 0,
                        seeds: 0,
                        worst_chosen_m: 0.0,
                        worst_tie_m: 0.0,
                        worst_score_loss: 0.0,
                        worst_true_loss: f64::NEG_INFINITY,
                        worst_volume: 0.0,
                        mean_bias: 0.0,
                        jumps: 0,
                    });
                    out.last_mut().unwrap_or_else(|| unreachable!())
                }
            };
            s.seeds += 1;
            // No choice at the end (NaN) counts as off, not as within.
            s.within += usize::from(f.chosen_err_m <= CHOSEN_GOAL_M);
            s.worst_chosen_m = worst(s.worst_chosen_m, f.chosen_err_m);
            s.worst_tie_m = worst(s.worst_tie_m, f.tie_err_m);
            s.worst_score_loss = worst(s.worst_score_loss, f.score_loss);
            s.worst_true_loss = worst(s.worst_true_loss, f.true_loss);
            s.worst_volume = s.worst_volume.max(f.volume_err);
            s.mean_bias += r.volume_bias;
            s.jumps += f.jumps;
        }
        for s in &mut out {
            s.mean_bias /= s.seeds.max(1) as f64;
        }
        out
    }

    /// The table as markdown: one line per scene and effect, then every run.
    pub fn markdown(&self) -> String {
        let sweeps: Vec<String> = self
            .sweeps
            .iter()
            .map(|(s, n)| format!("{s} {n}"))
            .collect();
        let clean_jumps: usize = self.clean.iter().map(|c| c.2.jumps).sum();
        let own: Vec<String> = SCENES
            .iter()
            .map(|&name| {
                let w = self
                    .clean
                    .iter()
                    .filter(|c| c.0 == name)
                    .fold(0.0, |m: f64, c| worst(m, c.2.score_loss));
                format!("{name} {}", percent(w))
            })
            .collect();
        let mut s = format!(
            "The approach from 20 m to 6 m at 1 m/s with perfect poses (sweeps: {}), {} echoes, the strongest kept; each effect against the same drive with clean beams and the same range-noise seed ({} seeds). \
             The clean drives jumped {clean_jumps} time(s) in all. \"Chosen pose\" is the hysteresis' choice at the end of the approach; \"near-tie\" the distance to the nearest of the clean drive's candidates within {:.0} % of its best score. The effect \"{RESEEDED}\" is clean beams whose range noise (σ 1 cm) has another seed: what the noise alone does to the choice.\n\n\
             \"Scored lower\": how far below its own best the clean drive scores the place chosen (its candidate there, within 0.5 m and 15°); its own choice, held within the hysteresis' margin, scores up to this much lower: {}. \
             \"True fill lost\": how much less useful fill (fill × (1 − sideload), on the true surface) a bucket gets at the chosen pose than at the clean drive's choice (negative: more).\n\n\
             | scene | effect | chosen pose within {CHOSEN_GOAL_M} m | worst chosen pose off | worst off a near-tie | worst scored lower | worst true fill lost | worst volume error (mean over a drive) | mean volume bias | jumps |\n|---|---|---|---|---|---|---|---|---|---|\n",
            sweeps.join(", "),
            ECHOES,
            SEEDS.len(),
            100.0 * TIE,
            own.join(", ")
        );
        for m in self.summaries() {
            s += &format!(
                "| {} | {} | {} of {} | {} | {} | {} | {} | {:.1} % | {:+.1} % | {} |\n",
                m.scene,
                m.effect,
                m.within,
                m.seeds,
                metres(m.worst_chosen_m),
                metres(m.worst_tie_m),
                percent(m.worst_score_loss),
                percent(m.worst_true_loss),
                100.0 * m.worst_volume,
                100.0 * m.mean_bias,
                m.jumps
            );
        }
        s += "\nEvery run:\n\n| scene | effect | seed | chosen pose off | off a near-tie | scored lower | true fill lost | volume error | volume bias | smear added | jumps |\n|---|---|---|---|---|---|---|---|---|---|---|\n";
        for r in &self.rows {
            let f = &r.figures;
            s += &format!(
                "| {} | {} | {} | {} | {} | {} | {} | {:.1} % | {:+.1} % | {:+.3} m | {} |\n",
                r.scene,
                r.effect,
                r.seed,
                metres(f.chosen_err_m),
                metres(f.tie_err_m),
                percent(f.score_loss),
                percent(f.true_loss),
                100.0 * f.volume_err,
                100.0 * r.volume_bias,
                f.smear_m,
                f.jumps
            );
        }
        s
    }

    /// Every run as JSON.
    pub fn json(&self) -> String {
        let num = json_number;
        let rows: Vec<String> = self
            .rows
            .iter()
            .map(|r| {
                let f = &r.figures;
                format!(
                    "{{\"scene\":{:?},\"effect\":{:?},\"seed\":{},\"chosen_err_m\":{},\"tie_err_m\":{},\"score_loss\":{},\"true_loss\":{},\"volume_err\":{},\"volume_bias\":{},\"smear_m\":{},\"jumps\":{}}}",
                    r.scene,
                    r.effect,
                    r.seed,
                    num(f.chosen_err_m),
                    num(f.tie_err_m),
                    num(f.score_loss),
                    num(f.true_loss),
                    num(f.volume_err),
                    num(r.volume_bias),
                    num(f.smear_m),
                    f.jumps
                )
            })
            .collect();
        format!(
            "{{\"echoes\":{ECHOES},\"chosen_goal_m\":{CHOSEN_GOAL_M},\"volume_goal\":{VOLUME_GOAL},\"rows\":[{}]}}",
            rows.join(",")
        )
    }
}

/// The larger of two distances, a missing choice (NaN) the largest of all.
fn worst(a: f64, b: f64) -> f64 {
    if a.is_nan() || b.is_nan() {
        f64::NAN
    } else {
        a.max(b)
    }
}
