//! Beyond the paper: which measure picks the best attack? In simulation the true surface is known,
//! so at every candidate pose the material a bucket would really meet can be measured on the
//! noise-free scene: the pile volume inside its trajectory (the fill) and how it splits between the
//! bucket's halves (the sideload, |V_l − V_r|/(V_l + V_r)).
//!
//! For each scene and viewpoint the daemon's pipeline finds the candidates (every scan through the
//! daemon's code), and each ranking setting picks its best. Against the candidate with the most
//! useful fill (fill × (1 − sideload): the part of the load that sits evenly) we report what the
//! setting's choice loses: fill, useful fill, and the sideload it adds.

use super::chain::{Setup, Shot, sweep};
use crate::progress::Progress;
use crate::sim::scanner::ScannerConfig;
use crate::sim::scene::Scene;
use glam::DVec2;
use scorer::params::{MethodWeights, Params, RankingParams};
use scorer::pipeline::{Candidate, Detail, score_cloud};
use scorer::ranking::score;
use std::fmt::Write as _;

/// A ranking setting under test.
#[derive(Debug, Clone)]
pub struct Setting {
    /// Its name in the table.
    pub name: String,
    /// The ranking it applies.
    pub ranking: RankingParams,
}

/// The settings compared: each method alone, D with other sideload weights, and blends.
pub fn settings() -> Vec<Setting> {
    let w = |a: f64, ad: f64, b: f64, c: f64, d: f64| MethodWeights {
        a,
        a_discrete: ad,
        b,
        c,
        d,
        f: 0.0,
    };
    let fd = |f: f64, d: f64| MethodWeights {
        f,
        d,
        ..w(0.0, 0.0, 0.0, 0.0, 0.0)
    };
    let s = |name: &str, weights: MethodWeights, side: f64| Setting {
        name: name.to_owned(),
        ranking: RankingParams {
            weights,
            sideload_weight: side,
            ..RankingParams::default()
        },
    };
    vec![
        s("A", w(1.0, 0.0, 0.0, 0.0, 0.0), 1.0),
        s("A-discrete", w(0.0, 1.0, 0.0, 0.0, 0.0), 1.0),
        s("B", w(0.0, 0.0, 1.0, 0.0, 0.0), 1.0),
        s("C", w(0.0, 0.0, 0.0, 1.0, 0.0), 1.0),
        s("D", w(0.0, 0.0, 0.0, 0.0, 1.0), 1.0),
        s("D, no sideload", w(0.0, 0.0, 0.0, 0.0, 1.0), 0.0),
        s("D, sideload ×3", w(0.0, 0.0, 0.0, 0.0, 1.0), 3.0),
        s("C + D", w(0.0, 0.0, 0.0, 0.5, 0.5), 1.0),
        s("B + D", w(0.0, 0.0, 0.5, 0.0, 0.5), 1.0),
        s("B/4 + 3D/4", w(0.0, 0.0, 0.25, 0.0, 0.75), 1.0),
        s(
            "B + C + D",
            w(0.0, 0.0, 1.0 / 3.0, 1.0 / 3.0, 1.0 / 3.0),
            1.0,
        ),
        s("F (fill)", fd(1.0, 0.0), 1.0),
        s("F + D", fd(0.5, 0.5), 1.0),
        s("F + 4D", fd(0.2, 0.8), 1.0),
        concave("F, a concave face ×1", 1.0),
        concave("F, a concave face ×4", 4.0),
    ]
}

/// F alone, a concave face (D's convexity term below 0) costing `weight` times that term.
fn concave(name: &str, weight: f64) -> Setting {
    Setting {
        name: name.to_owned(),
        ranking: RankingParams {
            weights: MethodWeights {
                f: 1.0,
                d: 0.0,
                ..MethodWeights::default()
            },
            concave_weight: weight,
            ..RankingParams::default()
        },
    }
}

/// The range noise's seed of the published table.
pub const SEED: u64 = 7;

/// The standard scenes and viewpoints: each built-in pile scene straight on, and 25° to either
/// side at the same distance from the pile's centre, each shot with range noise of `seed`.
pub fn views(setup: &Setup, seed: u64) -> Vec<(String, Shot)> {
    let mut out = Vec::new();
    let shapes = [
        "twin-cones",
        "cone",
        "pile-ramp",
        "ramps",
        "ramp-touching",
        "tilted-ground",
        "far-pile",
    ];
    for name in shapes.into_iter().chain(crate::sim::scene::HEAP_BUILTINS) {
        let Ok(scene) = Scene::builtin(name) else {
            continue;
        };
        let base = scene.scanner.clone().unwrap_or_default();
        let cones: Vec<DVec2> = scene
            .piles
            .iter()
            .flat_map(|p| p.cones.iter().map(|c| DVec2::from(c.apex)))
            .chain(scene.heaps.iter().map(|h| DVec2::from(h.center)))
            .collect();
        let centre = cones.iter().copied().sum::<DVec2>() / cones.len().max(1) as f64;
        let dist = (centre - DVec2::new(base.position[0], base.position[1])).length();
        for a in [0.0f64, -25.0, 25.0] {
            let r = a.to_radians();
            let p = centre - DVec2::new(r.cos(), r.sin()) * dist;
            let scanner = ScannerConfig {
                position: [p.x, p.y, base.position[2]],
                yaw_deg: a,
                ..base.clone()
            };
            out.push((
                format!("{name} {a:+.0}°"),
                setup.shot(&scene, scanner, seed),
            ));
        }
    }
    out
}

/// What a bucket at a candidate really meets: fill (m³) and sideload, from the true surface. The
/// bucket enters along the candidate's line from where its lip really meets the pile, the true
/// height averaged across its width reaching 2 cm (so a foot estimated a little inside or
/// outside the pile neither gains nor loses): what is judged is the choice of place along the
/// edge and of heading. (Until 2026-12-24 the pass began where the centre line met the pile,
/// marched from 2 m behind; a 2.5 m lip meets a crease's flanks first, and F measures the start
/// across the lip.)
pub fn truth_at(scene: &Scene, c: &Candidate, p: &Params) -> (f64, f64) {
    let b = &p.bucket;
    let h = DVec2::from_angle(c.heading);
    let l = h.perp();
    let height = |xy: DVec2| (scene.pile_height_at(xy) - scene.ground.height_at(xy)).max(0.0);
    let start = c.position.truncate();
    let lip = |u: f64| {
        let n = 21;
        (0..n)
            .map(|k| {
                let v = b.width_m * (f64::from(k) / f64::from(n - 1) - 0.5);
                height(start + h * u + l * v)
            })
            .sum::<f64>()
            / f64::from(n)
    };
    // Marched as F marches on the TIN (`scorer::quantities::fill`): from a bucket length behind;
    // a lip on the pile there already stands on it, and the pass begins at the attack point.
    let mut u = -b.length_m;
    if lip(u) >= 0.02 {
        u = 0.0;
    }
    while u < b.depth_m && lip(u) < 0.02 {
        u += 0.01;
    }
    let at = start + h * u;
    let step = 0.05;
    let (nu, nv) = (
        (b.depth_m / step).round() as i32,
        (b.width_m / step).round() as i32,
    );
    let (mut left, mut right) = (0.0, 0.0);
    for i in 0..nu {
        for j in 0..nv {
            let (u, v) = (
                (f64::from(i) + 0.5) * step,
                -b.width_m / 2.0 + (f64::from(j) + 0.5) * step,
            );
            let z = height(at + h * u + l * v);
            if v > 0.0 {
                left += z * step * step;
            } else {
                right += z * step * step;
            }
        }
    }
    let fill = left + right;
    let side = if fill > 1e-9 {
        (left - right).abs() / fill
    } else {
        0.0
    };
    (fill, side)
}

/// One setting's outcome, averaged over the views.
#[derive(Debug, Clone)]
pub struct Row {
    /// The setting.
    pub name: String,
    /// Mean fill lost against the best useful fill's pose, m³.
    pub fill_lost_m3: f64,
    /// Mean useful fill lost, % of the best.
    pub useful_lost_pct: f64,
    /// Mean true sideload of the chosen pose.
    pub sideload: f64,
    /// Mean sideload added against the best pose.
    pub sideload_added: f64,
    /// Views where it chose the best pose (within 0.5 m and 10°).
    pub best_picks: usize,
    /// Useful fill lost per scene (the mean over its views), %, in scene order.
    pub per_scene_pct: Vec<(String, f64)>,
}

impl Row {
    /// The scene where it loses most, and how much (%).
    pub fn worst_scene(&self) -> Option<&(String, f64)> {
        self.per_scene_pct.iter().max_by(|a, b| a.1.total_cmp(&b.1))
    }
}

/// The whole report.
#[derive(Debug, Clone)]
pub struct Report {
    /// Per setting.
    pub rows: Vec<Row>,
    /// The views run.
    pub views: Vec<String>,
    /// The best achievable per view: (useful fill m³, fill m³, sideload).
    pub best: Vec<(f64, f64, f64)>,
}

/// Runs every view and setting.
pub fn run(
    setup: &Setup,
    params: &Params,
    seed: u64,
    progress: &mut Progress,
) -> Result<Report, String> {
    let settings = settings();
    let mut sums = vec![(0.0, 0.0, 0.0, 0.0, 0usize); settings.len()];
    // Per setting, per scene (the view's name up to its angle): Σ useful lost %, views.
    let mut scenes: Vec<Vec<(String, f64, usize)>> = vec![Vec::new(); settings.len()];
    let mut names = Vec::new();
    let mut best_list = Vec::new();
    let views = views(setup, seed);
    for (name, shot) in &views {
        progress.set_message(name);
        let out = sweep(shot, params).map_err(|e| format!("{name}: {e}"))?;
        let r = score_cloud(&out.points, out.local, params, None, Detail::All);
        progress.step();
        if r.candidates.is_empty() {
            continue;
        }
        let truth: Vec<(f64, f64)> = r
            .candidates
            .iter()
            .map(|c| truth_at(&shot.scene, c, params))
            .collect();
        let useful = |k: usize| truth[k].0 * (1.0 - truth[k].1);
        let best = (0..truth.len())
            .max_by(|&a, &b| useful(a).total_cmp(&useful(b)))
            .unwrap_or(0);
        names.push(name.clone());
        best_list.push((useful(best), truth[best].0, truth[best].1));
        for (s, setting) in settings.iter().enumerate() {
            let chosen = (0..r.candidates.len())
                .filter_map(|k| {
                    score(&r.candidates[k].q, &params.bucket, &setting.ranking, None)
                        .map(|v| (k, v))
                })
                .max_by(|a, b| a.1.total_cmp(&b.1))
                .map_or(0, |e| e.0);
            let (cb, cc) = (&r.candidates[best], &r.candidates[chosen]);
            let same = (cb.position - cc.position).length() < 0.5
                && (cb.heading - cc.heading).abs() < 10f64.to_radians();
            let e = &mut sums[s];
            e.0 += truth[best].0 - truth[chosen].0;
            let lost = if useful(best) > 0.0 {
                100.0 * (useful(best) - useful(chosen)) / useful(best)
            } else {
                0.0
            };
            e.1 += lost;
            let scene = name.rsplit_once(' ').map_or(name.as_str(), |x| x.0);
            match scenes[s].iter_mut().find(|x| x.0 == scene) {
                Some(x) => {
                    x.1 += lost;
                    x.2 += 1;
                }
                None => scenes[s].push((scene.to_owned(), lost, 1)),
            }
            e.2 += truth[chosen].1;
            e.3 += truth[chosen].1 - truth[best].1;
            e.4 += usize::from(same);
        }
    }
    let n = names.len().max(1) as f64;
    Ok(Report {
        rows: settings
            .iter()
            .zip(&sums)
            .zip(&scenes)
            .map(|((s, e), sc)| Row {
                name: s.name.clone(),
                fill_lost_m3: e.0 / n,
                useful_lost_pct: e.1 / n,
                sideload: e.2 / n,
                sideload_added: e.3 / n,
                best_picks: e.4,
                per_scene_pct: sc
                    .iter()
                    .map(|(k, v, c)| (k.clone(), v / (*c).max(1) as f64))
                    .collect(),
            })
            .collect(),
        views: names,
        best: best_list,
    })
}

impl Report {
    /// The setting that loses the least useful fill.
    pub fn winner(&self) -> Option<&Row> {
        self.rows
            .iter()
            .min_by(|a, b| a.useful_lost_pct.total_cmp(&b.useful_lost_pct))
    }

    /// A markdown table.
    pub fn markdown(&self) -> String {
        let mut s = format!(
            "Over {} views ({}):\n\n| ranking | useful fill lost | worst scene | fill lost | sideload of the choice | sideload added | picked the best |\n|---|---|---|---|---|---|---|\n",
            self.views.len(),
            self.views.join(", ")
        );
        for r in &self.rows {
            let worst = r
                .worst_scene()
                .map_or(String::new(), |(k, v)| format!("{v:.1} % ({k})"));
            let _ = writeln!(
                s,
                "| {} | {:.1} % | {worst} | {:.3} m³ | {:.3} | {:+.3} | {} of {} |",
                r.name,
                r.useful_lost_pct,
                r.fill_lost_m3,
                r.sideload,
                r.sideload_added,
                r.best_picks,
                self.views.len()
            );
        }
        s
    }

    /// One JSON object.
    pub fn json(&self) -> String {
        let num = scorer::report::num;
        let rows: Vec<String> = self
            .rows
            .iter()
            .map(|r| {
                let scenes: Vec<String> = r
                    .per_scene_pct
                    .iter()
                    .map(|(k, v)| format!("\"{k}\": {}", num(*v)))
                    .collect();
                format!(
                    "{{\"ranking\": \"{}\", \"useful_fill_lost_pct\": {}, \"fill_lost_m3\": {}, \"sideload\": {}, \"sideload_added\": {}, \"best_picks\": {}, \"useful_fill_lost_pct_by_scene\": {{{}}}}}",
                    r.name,
                    num(r.useful_lost_pct),
                    num(r.fill_lost_m3),
                    num(r.sideload),
                    num(r.sideload_added),
                    r.best_picks,
                    scenes.join(", ")
                )
            })
            .collect();
        let views: Vec<String> = self
            .views
            .iter()
            .zip(&self.best)
            .map(|(v, b)| {
                format!(
                    "{{\"view\": \"{v}\", \"best_useful_fill_m3\": {}, \"best_fill_m3\": {}, \"best_sideload\": {}}}",
                    num(b.0),
                    num(b.1),
                    num(b.2)
                )
            })
            .collect();
        format!(
            "{{\"rankings\": [{}], \"views\": [{}], \"winner\": \"{}\"}}",
            rows.join(", "),
            views.join(", "),
            self.winner().map_or("", |w| w.name.as_str())
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::DVec3;

    #[test]
    fn true_fill_of_a_cones_foot_is_its_wedge() {
        // A cone (r 5, h 3) at (12, 0); a bucket at its front foot heading in. The pass (1.5 m
        // deep, 2.5 m wide) begins where the lip's mean height reaches 2 cm: after the foot on
        // the centre line (u = 0), and before the lip's ends are 2 cm up (their foot is at
        // u = 5 − √(25 − 1.25²) = 0.157, then 0.033 m more). The cone lies under its tangent
        // plane, a wedge rising 0.6 m per m from u = 0, and above 80 % of it over the pass.
        let scene = Scene::builtin("cone").unwrap();
        let c = Candidate {
            position: DVec3::new(7.0, 0.0, 0.0),
            position_ground: DVec3::new(7.0, 0.0, 0.0),
            heading: 0.0,
            heading_ground: 0.0,
            offset_deg: 0.0,
            foot: 0,
            q: Default::default(),
            score: 0.0,
            sweep_score: 0.0,
            complete: true,
        };
        let (fill, side) = truth_at(&scene, &c, &Params::default());
        let wedge = |s: f64| 2.5 * 0.6 * ((s + 1.5f64).powi(2) - s * s) / 2.0;
        assert!(
            fill > 0.8 * wedge(0.0) && fill < wedge(0.157 + 0.033),
            "{fill} vs {} and {}",
            wedge(0.0),
            wedge(0.19)
        );
        assert!(side < 1e-9, "symmetric: {side}");
        // A foot estimated half a metre inside the pile is judged from the real edge: the same.
        let inside = Candidate {
            position: DVec3::new(7.5, 0.0, 0.0),
            ..c
        };
        assert!((truth_at(&scene, &inside, &Params::default()).0 - fill).abs() < 0.02);
        // Turned 30°, more lies on one side.
        let turned = Candidate {
            heading: 30f64.to_radians(),
            ..c
        };
        assert!(truth_at(&scene, &turned, &Params::default()).1 > 0.1);
    }
}
