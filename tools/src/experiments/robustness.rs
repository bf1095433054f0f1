//! What imperfect vehicle poses cost (issue 16): the approach (20 m to 6 m before the twin cones
//! at 1 m/s, the daemon's own chain) with the localisation's error models of sick-sim
//! (`sim::pose_error`) at three levels each, against the same drive with perfect poses.
//!
//! Per run:
//! - **smear**: the RMS of the cloud's vertical distance to the true surface, over every point on
//!   the piles' footprint in every sweep, minus the same for perfect poses (what the poses add to
//!   the range noise);
//! - **volume**: the mean over sweeps of the pile volume's relative error against the perfect run;
//! - **chosen pose**: at the end of the approach (the last sweep both have a choice in), the
//!   distance between the chosen attack point and the perfect run's, and how much less useful
//!   fill a bucket gets there on the true surface (round a pile, places metres apart are
//!   near-ties, and the distance alone measures which one the noise put ahead);
//! - **jumps**: how often the chosen pose moved by more than 0.5 m in the run.
//!
//! Each run twice: with the poses placed as published, and corrected (the scorer's
//! `pose-smoothing-s` at [`CORRECTED_SMOOTHING_S`] and `[scorer.registration]` on), both against
//! the perfect run as published.
//! The perfect poses are corrected too, to show what the correction costs when nothing is wrong.

use crate::experiments::cells::{json_number, metres, percent};
use crate::experiments::chain::{Setup, drive};
use crate::experiments::regret::truth_at;
use crate::progress::Progress;
use crate::sim::pose_error::PoseErrors;
use crate::sim::scanner::VehiclePath;
use crate::sim::scene::Scene;
use glam::DVec2;
use scorer::hysteresis::place_gap;
use scorer::incremental::SweepOutput;
use scorer::params::Params;

/// Candidates scoring within this fraction of the best are near-ties.
pub const TIE: f64 = 0.05;

/// The smoothing window of the corrected runs (which also register each chunk to the cloud), s.
pub const CORRECTED_SMOOTHING_S: f64 = 0.5;

/// The scorer settings of the corrected runs.
pub fn corrected(params: &Params) -> Params {
    let mut p = Params {
        pose_smoothing_s: CORRECTED_SMOOTHING_S,
        ..params.clone()
    };
    p.registration.enabled = true;
    p
}

/// The scorer settings of the runs as published: no smoothing, no registration.
pub fn as_published(params: &Params) -> Params {
    let mut p = Params {
        pose_smoothing_s: 0.0,
        ..params.clone()
    };
    p.registration.enabled = false;
    p
}

/// One error model and its three levels.
pub struct Model {
    /// Its name.
    pub name: &'static str,
    /// Each level: its label and the errors.
    pub levels: Vec<(String, PoseErrors)>,
}

/// The models and levels measured: from what RTK GNSS/INS gives to a poor wheel odometry.
pub fn models() -> Vec<Model> {
    let e = PoseErrors::default;
    let level = |label: String, errors: PoseErrors| (label, errors);
    Model::list(vec![
        (
            "white noise",
            [(0.02, 0.2), (0.1, 0.5), (0.2, 1.0)]
                .map(|(m, d)| {
                    level(
                        format!("σ {m} m, {d}°"),
                        PoseErrors {
                            noise_m: m,
                            noise_heading_deg: d,
                            ..e()
                        },
                    )
                })
                .to_vec(),
        ),
        (
            "bias",
            [(0.05, 0.2), (0.2, 0.5), (0.5, 1.0)]
                .map(|(m, d)| {
                    level(
                        format!("{m} m, {d}°"),
                        PoseErrors {
                            bias_m: [m, m / 2.0],
                            bias_heading_deg: d,
                            ..e()
                        },
                    )
                })
                .to_vec(),
        ),
        (
            "drift",
            [(0.01, 0.05), (0.03, 0.1), (0.1, 0.3)]
                .map(|(m, d)| {
                    level(
                        format!("{m} m/√s, {d}°/√s"),
                        PoseErrors {
                            walk_m: m,
                            walk_heading_deg: d,
                            ..e()
                        },
                    )
                })
                .to_vec(),
        ),
        (
            "latency",
            [0.02, 0.05, 0.1]
                .map(|s| {
                    level(
                        format!("{} ms", s * 1e3),
                        PoseErrors {
                            latency_s: s,
                            ..e()
                        },
                    )
                })
                .to_vec(),
        ),
        (
            "noise + latency",
            [(0.05, 0.2, 0.02), (0.1, 0.5, 0.05), (0.2, 1.0, 0.05)]
                .map(|(m, d, l)| {
                    level(
                        format!("σ {m} m, {d}°, {} ms", l * 1e3),
                        PoseErrors {
                            noise_m: m,
                            noise_heading_deg: d,
                            latency_s: l,
                            ..e()
                        },
                    )
                })
                .to_vec(),
        ),
        (
            "jump",
            [(0.1, 0.2), (0.3, 0.5), (1.0, 1.0)]
                .map(|(m, d)| {
                    level(
                        format!("{m} m, {d}° at 8 s"),
                        PoseErrors {
                            jump_m: [m, -m / 2.0],
                            jump_heading_deg: d,
                            jump_at_s: 8.0,
                            ..e()
                        },
                    )
                })
                .to_vec(),
        ),
        (
            "dropouts",
            [(0.5, 4.0), (1.0, 3.0), (2.0, 4.0)]
                .map(|(d, every)| {
                    level(
                        format!("{d} s of every {every} s"),
                        PoseErrors {
                            dropout_s: d,
                            dropout_every_s: every,
                            ..e()
                        },
                    )
                })
                .to_vec(),
        ),
    ])
}

impl Model {
    fn list(v: Vec<(&'static str, Vec<(String, PoseErrors)>)>) -> Vec<Model> {
        v.into_iter()
            .map(|(name, levels)| Model { name, levels })
            .collect()
    }
}

/// One run's figures against the perfect run.
#[derive(Debug, Clone, Copy)]
pub struct Figures {
    /// Cloud RMS against the true surface, above the perfect run's, m.
    pub smear_m: f64,
    /// Mean relative volume error against the perfect run.
    pub volume_err: f64,
    /// Distance of the chosen attack point from the perfect run's at the end, m (NaN: no choice).
    pub chosen_err_m: f64,
    /// Distance of the chosen attack point from the nearest of the perfect run's published
    /// candidates that score within [`TIE`] of its best, at the end, m: on the twin cones several
    /// places are near-ties, and a choice of another one is not an error of the poses.
    pub tie_err_m: f64,
    /// How much lower the perfect run scores the chosen pose than its own best, at the end: the
    /// perfect run's candidate nearest it within the hysteresis' gates (0.5 m, 15°), (best −
    /// its score) / |best| (NaN: no choice, or none there). A choice metres from the perfect
    /// run's that loses 2 % is another near-tie; one that loses 30 % is a worse place.
    pub score_loss: f64,
    /// How much less useful fill (fill × (1 − sideload), on the true surface: [`truth_at`]) a
    /// bucket gets at the chosen pose than at the perfect run's choice, at the end, a fraction of
    /// the latter's (negative: more; NaN: either has no choice). Where near-ties make the
    /// distance a tie-break, this says whether the other place is as good a place to dig.
    /// The pose is taken in the run's own world: under a bias, where the bucket would go if the
    /// planner drove by the truth.
    pub true_loss: f64,
    /// Times the chosen pose moved by more than 0.5 m.
    pub jumps: usize,
}

/// One model at one level, as published and corrected.
#[derive(Debug, Clone)]
pub struct Row {
    /// The model.
    pub model: String,
    /// The level.
    pub level: String,
    /// The poses placed as published.
    pub raw: Figures,
    /// The poses corrected by the scorer.
    pub corrected: Figures,
}

/// The perfect run and every model's.
pub struct Report {
    /// The scene driven at.
    pub scene: String,
    /// Cloud RMS with perfect poses, m.
    pub smear_perfect_m: f64,
    /// Jumps with perfect poses.
    pub jumps_perfect: usize,
    /// How far below its own best the perfect run's choice scores at the end (a held choice
    /// within the margin; see [`Figures::score_loss`]).
    pub perfect_score_loss: f64,
    /// The perfect poses, corrected, against themselves as published.
    pub perfect_corrected: Figures,
    /// Sweeps per run.
    pub sweeps: usize,
    /// One row per model and level.
    pub rows: Vec<Row>,
}

fn chosen(o: &SweepOutput) -> Option<DVec2> {
    o.choice
        .index
        .map(|i| o.result.candidates[i].position.truncate())
}

/// The hysteresis' default heading gate, rad.
const GATE_HEADING: f64 = 15.0 * std::f64::consts::PI / 180.0;

fn chosen_place(o: &SweepOutput) -> Option<(DVec2, f64)> {
    o.choice.index.map(|i| {
        let c = &o.result.candidates[i];
        (c.position.truncate(), c.heading)
    })
}

/// The RMS of the clouds' vertical distance to `scene`'s true surface, over the piles' footprint.
pub fn rms_to_truth(outs: &[SweepOutput], scene: &Scene) -> f64 {
    let (mut s, mut n) = (0.0_f64, 0.0_f64);
    for o in outs {
        for p in o.points.iter() {
            // On the piles' footprint only: the truth knows the piles' surface, not the boxes'
            // and ramps' of a scene.
            let xy = p.position.truncate();
            let surface = scene.pile_height_at(xy);
            if surface - scene.ground.height_at(xy) < 0.05 {
                continue;
            }
            let d = p.position.z - surface;
            s += d * d;
            n += 1.0;
        }
    }
    (s / n.max(1.0)).sqrt()
}

fn jumps(outs: &[SweepOutput]) -> usize {
    let mut last: Option<DVec2> = None;
    let mut n = 0;
    for c in outs.iter().filter_map(chosen) {
        if last.is_some_and(|l| (l - c).length() > 0.5) {
            n += 1;
        }
        last = Some(c);
    }
    n
}

/// `outs`'s figures against `perfect` (the same drive with nothing wrong), at `scene`; `smear0`
/// is `perfect`'s RMS to the true surface, `params` the scorer's (its bucket for the truth).
pub fn figures(
    outs: &[SweepOutput],
    perfect: &[SweepOutput],
    smear0: f64,
    scene: &Scene,
    params: &Params,
) -> Figures {
    let k = outs.len().min(perfect.len());
    let volume_err = (0..k)
        .map(|i| {
            let v0 = perfect[i].result.pile_volume;
            (outs[i].result.pile_volume - v0).abs() / v0.max(1e-9)
        })
        .sum::<f64>()
        / k.max(1) as f64;
    // At the end of the approach (the last sweep both chose in): where the bucket goes.
    let chosen_err_m = (0..k)
        .rev()
        .find_map(|i| Some((chosen(&outs[i])? - chosen(&perfect[i])?).length()))
        .unwrap_or(f64::NAN);
    let tie_err_m = (0..k)
        .rev()
        .find_map(|i| {
            let c = chosen(&outs[i])?;
            chosen(&perfect[i])?;
            let p = &perfect[i];
            let best = p
                .top
                .iter()
                .map(|&j| p.result.candidates[j].score)
                .fold(f64::MIN, f64::max);
            p.top
                .iter()
                .map(|&j| &p.result.candidates[j])
                .filter(|t| t.score >= best * (1.0 - TIE))
                .map(|t| (t.position.truncate() - c).length())
                .min_by(f64::total_cmp)
        })
        .unwrap_or(f64::NAN);
    let score_loss = (0..k)
        .rev()
        .find_map(|i| {
            let c = chosen_place(&outs[i])?;
            chosen(&perfect[i])?;
            let p = &perfect[i].result.candidates;
            let best = p.iter().map(|t| t.score).fold(f64::MIN, f64::max);
            let there = p
                .iter()
                .filter_map(|t| {
                    place_gap(c, (t.position.truncate(), t.heading), 0.5, GATE_HEADING)
                        .map(|g| (g, t.score))
                })
                .min_by(|a, b| a.0.total_cmp(&b.0))
                .map_or(f64::NAN, |(_, s)| s);
            Some((best - there) / best.abs().max(1e-12))
        })
        .unwrap_or(f64::NAN);
    let useful = |o: &SweepOutput| {
        let (fill, side) = truth_at(scene, &o.result.candidates[o.choice.index?], params);
        Some(fill * (1.0 - side))
    };
    let true_loss = (0..k)
        .rev()
        .find_map(|i| {
            let (run, best) = (useful(&outs[i])?, useful(&perfect[i])?);
            Some((best - run) / best.max(1e-9))
        })
        .unwrap_or(f64::NAN);
    Figures {
        smear_m: rms_to_truth(outs, scene) - smear0,
        true_loss,
        volume_err,
        chosen_err_m,
        tie_err_m,
        score_loss,
        jumps: jumps(outs),
    }
}

/// Runs every model at every level on `scene`, called `name` in the report (`seed` for the
/// scans and the pose errors), as published and corrected.
pub fn run(
    name: &str,
    scene: &Scene,
    params: &Params,
    seed: u64,
    progress: &mut Progress,
) -> Result<Report, String> {
    let scene = scene.clone();
    let scanner = scene.scanner.clone().unwrap_or_default();
    let path = VehiclePath::approach(&scene, &scanner, 20.0, 6.0, 1.0)
        .ok_or("no pile ahead of the scanner")?;
    let shot = Setup::default().shot(&scene, scanner, seed);
    let fixed = corrected(params);
    let params = &as_published(params);
    let perfect = drive(&shot, &path, &PoseErrors::default(), params)?;
    progress.step();
    let smear0 = rms_to_truth(&perfect, &scene);
    let perfect_fixed = drive(&shot, &path, &PoseErrors::default(), &fixed)?;
    progress.step();
    let mut rows = Vec::new();
    for m in models() {
        for (label, errors) in &m.levels {
            progress.set_message(&format!("{} {label}", m.name));
            let raw = drive(&shot, &path, errors, params)?;
            progress.step();
            let fixed_outs = drive(&shot, &path, errors, &fixed)?;
            progress.step();
            rows.push(Row {
                model: m.name.to_owned(),
                level: label.clone(),
                raw: figures(&raw, &perfect, smear0, &scene, params),
                corrected: figures(&fixed_outs, &perfect, smear0, &scene, params),
            });
        }
    }
    Ok(Report {
        scene: name.to_owned(),
        smear_perfect_m: smear0,
        jumps_perfect: jumps(&perfect),
        perfect_score_loss: figures(&perfect, &perfect, smear0, &scene, params).score_loss,
        perfect_corrected: figures(&perfect_fixed, &perfect, smear0, &scene, params),
        sweeps: perfect.len(),
        rows,
    })
}

/// Runs: the perfect one and three per model, each as published and corrected.
pub fn runs() -> usize {
    2 * (1 + models().iter().map(|m| m.levels.len()).sum::<usize>())
}

impl Report {
    /// The table as markdown.
    pub fn markdown(&self) -> String {
        let p = &self.perfect_corrected;
        let mut s = format!(
            "Approach from 20 m to 6 m before {} at 1 m/s, {} sweeps; with perfect poses the cloud's RMS to the true surface is {:.3} m and the choice jumps {} time(s). \
             Each cell: as published → corrected (`pose-smoothing-s = {CORRECTED_SMOOTHING_S}` and `[scorer.registration]` on). \
             Perfect poses corrected: smear {:+.3} m, volume {:.2} %, chosen pose {} from the uncorrected run's ({} from a near-tie of it, within {:.0} % of its best score), {} jump(s).\n\n\
             \"Scored lower\": how far below its own best the perfect run scores the place chosen (its candidate there, within 0.5 m and 15°); its own choice, held within the hysteresis' margin, scores {} lower. \
             \"True fill lost\": how much less useful fill (fill × (1 − sideload), on the true surface) a bucket gets at the chosen pose than at the perfect run's choice (negative: more); the pose as the run's own world places it.\n\n\
             | model | level | smear (RMS added) | volume error | chosen pose off at the end | off the nearest near-tie | scored lower | true fill lost | jumps |\n|---|---|---|---|---|---|---|---|---|\n",
            self.scene,
            self.sweeps,
            self.smear_perfect_m,
            self.jumps_perfect,
            p.smear_m,
            100.0 * p.volume_err,
            metres(p.chosen_err_m),
            metres(p.tie_err_m),
            100.0 * TIE,
            p.jumps,
            percent(self.perfect_score_loss)
        );
        for r in &self.rows {
            let (a, b) = (&r.raw, &r.corrected);
            s += &format!(
                "| {} | {} | {:.3} → {:.3} m | {:.1} → {:.1} % | {} → {} | {} → {} | {} → {} | {} → {} | {} → {} |\n",
                r.model,
                r.level,
                a.smear_m,
                b.smear_m,
                100.0 * a.volume_err,
                100.0 * b.volume_err,
                metres(a.chosen_err_m),
                metres(b.chosen_err_m),
                metres(a.tie_err_m),
                metres(b.tie_err_m),
                percent(a.score_loss),
                percent(b.score_loss),
                percent(a.true_loss),
                percent(b.true_loss),
                a.jumps,
                b.jumps
            );
        }
        s
    }

    /// The table as JSON.
    pub fn json(&self) -> String {
        let num = json_number;
        let fig = |f: &Figures| {
            format!(
                "{{\"smear_m\":{},\"volume_err\":{},\"chosen_err_m\":{},\"tie_err_m\":{},\"score_loss\":{},\"true_loss\":{},\"jumps\":{}}}",
                num(f.smear_m),
                num(f.volume_err),
                num(f.chosen_err_m),
                num(f.tie_err_m),
                num(f.score_loss),
                num(f.true_loss),
                f.jumps
            )
        };
        let rows: Vec<String> = self
            .rows
            .iter()
            .map(|r| {
                format!(
                    "{{\"model\":{:?},\"level\":{:?},\"raw\":{},\"corrected\":{}}}",
                    r.model,
                    r.level,
                    fig(&r.raw),
                    fig(&r.corrected)
                )
            })
            .collect();
        format!(
            "{{\"sweeps\":{},\"smear_perfect_m\":{},\"jumps_perfect\":{},\"perfect_score_loss\":{},\"corrected_smoothing_s\":{},\"perfect_corrected\":{},\"rows\":[{}]}}",
            self.sweeps,
            num(self.smear_perfect_m),
            self.jumps_perfect,
            num(self.perfect_score_loss),
            CORRECTED_SMOOTHING_S,
            fig(&self.perfect_corrected),
            rows.join(",")
        )
    }

    /// A chart: the true useful fill the chosen pose loses against the perfect run's choice,
    /// and the smear, per model, by level (1–3). Not the chosen pose's distance: round a pile,
    /// places metres apart are near-ties, and the distance mostly says which one the noise put
    /// ahead.
    pub fn plot(&self, path: &str) -> Result<(), String> {
        use crate::experiments::plot::{Line, chart};
        use plotters::style::RGBColor;
        let colours = [
            RGBColor(31, 119, 180),
            RGBColor(214, 39, 40),
            RGBColor(44, 160, 44),
            RGBColor(148, 103, 189),
            RGBColor(255, 127, 14),
            RGBColor(140, 86, 75),
            RGBColor(23, 190, 207),
        ];
        let mut lines = Vec::new();
        let mut right = Vec::new();
        for (k, m) in models().iter().enumerate() {
            let rows: Vec<&Row> = self.rows.iter().filter(|r| r.model == m.name).collect();
            let c = colours[k % colours.len()];
            lines.push(Line {
                name: format!("{}: true fill lost (%)", m.name),
                color: c,
                points: rows
                    .iter()
                    .enumerate()
                    .map(|(i, r)| ((i + 1) as f64, 100.0 * r.raw.true_loss))
                    .collect(),
            });
            lines.push(Line {
                name: format!("{}: corrected", m.name),
                color: c,
                points: rows
                    .iter()
                    .enumerate()
                    .map(|(i, r)| ((i + 1) as f64, 100.0 * r.corrected.true_loss))
                    .collect(),
            });
            right.push(Line {
                name: format!("{}: smear (m)", m.name),
                color: c,
                points: rows
                    .iter()
                    .enumerate()
                    .map(|(i, r)| ((i + 1) as f64, r.raw.smear_m))
                    .collect(),
            });
        }
        chart(
            path,
            "What pose errors cost on the approach",
            "level (1 = RTK-grade … 3 = poor odometry)",
            "true useful fill lost at the chosen pose, %",
            &lines,
            &[],
            Some(("cloud smear (RMS added), m", &right)),
        )
    }
}
