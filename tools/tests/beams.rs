//! Real beams in sick-sim (range noise growing with range and incidence, dropouts, dust echoes,
//! mixed pixels at silhouettes), each on its own and all together, through the telegrams, the
//! driver, the assembly and the live scorer: the chosen pose and the volume hold.

use glam::DVec2;
use pilepose_tools::experiments::chain::{Setup, sweep};
use pilepose_tools::sim::scanner::{BeamModel, ScannerConfig};
use pilepose_tools::sim::scene::Scene;
use scorer::incremental::SweepOutput;
use scorer::params::{EchoChoice, Params};

fn run(scene: &Scene, scanner: ScannerConfig, echoes: u8, params: &Params) -> SweepOutput {
    let mut shot = Setup::default().shot(scene, scanner, 3);
    shot.echoes = echoes;
    sweep(&shot, params).unwrap()
}

/// Two echoes asked for, with noise seed `seed`.
fn run_seed(scene: &Scene, scanner: ScannerConfig, seed: u64, params: &Params) -> SweepOutput {
    let mut shot = Setup::default().shot(scene, scanner, seed);
    shot.echoes = 2;
    sweep(&shot, params).unwrap()
}

fn best(out: &SweepOutput) -> DVec2 {
    out.result.candidates[0].position.truncate()
}

/// Realistic levels: σ 1 cm + 0.5 mm/m + 5 mm·tan(incidence), 3 % dropouts, 5 % dust echoes at
/// a third of the surface's strength, mixed pixels at 60 % of silhouette beams.
fn effects() -> Vec<(&'static str, ScannerConfig)> {
    let base = ScannerConfig::default;
    let with = |b: BeamModel| ScannerConfig { beams: b, ..base() };
    let noise = BeamModel {
        noise_per_m: 0.0005,
        noise_incidence: 0.005,
        ..BeamModel::default()
    };
    let dropout = BeamModel {
        dropout: 0.03,
        ..BeamModel::default()
    };
    let dust = BeamModel {
        dust: 0.05,
        dust_rssi: 0.33,
        ..BeamModel::default()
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
                ..base()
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

#[test]
fn each_real_beam_effect_and_all_together_keep_the_choice_and_the_volume() {
    // One view of a cone, three noise seeds. An effect's cost is measured on the mean over the
    // seeds, with the same range noise in the clean and the effected run of each seed (sick-sim
    // draws the effects apart): on one seed, the far flank's grazing beams move the apex, and
    // the hidden back with it, by up to 3.6 % with every effect on.
    let scene = Scene::builtin("cone").unwrap();
    // A site with dust keeps the strongest echo of two.
    let params = Params {
        echo: EchoChoice::Strongest,
        ..Params::default()
    };
    let seeds = [3u64, 4, 5];
    let clean: Vec<SweepOutput> = seeds
        .iter()
        .map(|&s| run_seed(&scene, ScannerConfig::default(), s, &params))
        .collect();
    // Seen from one side, the cone's hidden back is filled at the seen faces' angle of repose
    // (`scorer::repose`): each clean view holds the cone's own volume, π r² h / 3.
    let truth = std::f64::consts::PI * 5.0 * 5.0 * 3.0 / 3.0;
    for (c, s) in clean.iter().zip(seeds) {
        let v = c.result.pile_volume;
        assert!(
            (v - truth).abs() < 0.015 * truth,
            "seed {s}: one view holds {v:.2} m³ of the cone's {truth:.2}"
        );
    }
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    let v0 = mean(
        &clean
            .iter()
            .map(|o| o.result.pile_volume)
            .collect::<Vec<_>>(),
    );
    for (effect, scanner) in effects() {
        let mut volumes = Vec::new();
        for (k, &seed) in seeds.iter().enumerate() {
            let out = run_seed(&scene, scanner.clone(), seed, &params);
            volumes.push(out.result.pile_volume);
            // On a cone every pose round the seen foot is about as good as the next (they score
            // within a few per cent), so which is best is the noise's to decide. What must hold is
            // that the choice is still a good one as the clean sweep measures it: the clean
            // candidate where it stands (within 0.3 m) scores within 10 % of the clean best.
            let (c, b) = (&clean[k], best(&out));
            let s0 = c.result.candidates[0].score;
            let (near, there) = c
                .result
                .candidates
                .iter()
                .map(|x| ((x.position.truncate() - b).length(), x.score))
                .min_by(|p, q| p.0.total_cmp(&q.0))
                .unwrap();
            eprintln!(
                "{effect}, seed {seed}: volume {:.2} m³ against {:.2}; best pose moved {:.2} m, to one the clean sweep scores {:.1} % below its best ({near:.2} m away)",
                out.result.pile_volume,
                c.result.pile_volume,
                (b - best(c)).length(),
                100.0 * (s0 - there) / s0.abs()
            );
            assert!(
                near < 0.3 && there >= s0 - 0.1 * s0.abs(),
                "{effect}, seed {seed}: best pose {b}: the clean sweep scores it {there} against {s0} ({near:.2} m away)"
            );
        }
        let v = mean(&volumes);
        eprintln!(
            "{effect}: mean volume {v:.2} m³ against {v0:.2} ({:+.1} %)",
            100.0 * (v - v0) / v0
        );
        assert!(
            (v - v0).abs() < 0.03 * v0,
            "{effect}: volume {v} against {v0}"
        );
    }
}

#[test]
fn on_dust_the_last_or_strongest_echo_finds_the_surface_and_the_first_does_not() {
    // 5 % of beams meet a dust grain first (a third of the surface's strength), the surface on
    // the second echo. Two echoes asked for, as a dusty site configures its device.
    let scene = Scene::builtin("cone").unwrap();
    let dusty = ScannerConfig {
        beams: BeamModel {
            dust: 0.05,
            dust_rssi: 0.33,
            ..BeamModel::default()
        },
        ..ScannerConfig::default()
    };
    let mut got = Vec::new();
    for choice in [EchoChoice::First, EchoChoice::Last, EchoChoice::Strongest] {
        let params = Params {
            echo: choice,
            ..Params::default()
        };
        let clean = run(&scene, ScannerConfig::default(), 2, &params);
        let out = run(&scene, dusty.clone(), 2, &params);
        let (v0, v) = (clean.result.pile_volume, out.result.pile_volume);
        let pile = |o: &SweepOutput| o.result.counts[scorer::features::Class::Pile as usize];
        eprintln!(
            "{choice:?}: volume {v:.2} m³ against {v0:.2} clean ({:+.1} %), pile points {} against {}",
            100.0 * (v - v0) / v0,
            pile(&out),
            pile(&clean)
        );
        got.push(((v - v0).abs() / v0, pile(&clean).abs_diff(pile(&out))));
    }
    let (first, last, strongest) = (got[0], got[1], got[2]);
    assert!(last.0 < 0.01 && strongest.0 < 0.01, "{got:?}");
    assert!(
        last.1 == 0 && strongest.1 == 0,
        "the surface's pile points all kept: {got:?}"
    );
    assert!(
        first.0 > 2.0 * strongest.0 && first.1 > 50,
        "the first echo is the dust: {got:?}"
    );
}
