//! A developer's probe: the approach of `pile-eval beams` (20 m to 6 m at 1 m/s, perfect
//! poses, clean beams), printing per sweep the best candidate and the hysteresis' choice (place,
//! heading, score, and what happened to it): to see why two drives end on different places.
//!
//! `cargo run --release -p pilepose-tools --example choice_trace -- heap-rough-low 3 1003`
//! (a built-in scene, then range-noise seeds).
use pilepose_tools::experiments::beams::{approach, site_params};
use pilepose_tools::sim::scene::Scene;
use scorer::params::Params;

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let name = a.get(1).cloned().unwrap_or("heap-rough-low".into());
    let seeds: Vec<u64> = a[2..].iter().map(|s| s.parse().unwrap()).collect();
    let params = site_params(&Params::default());
    let scene = Scene::builtin(&name).unwrap();
    let base = scene.scanner.clone().unwrap_or_default();
    for seed in seeds {
        let outs = approach(&scene, base.clone(), seed, &params).unwrap();
        println!("seed {seed}");
        for (k, o) in outs.iter().enumerate() {
            let best = o.result.candidates.first();
            let ch = o.choice.index.map(|i| &o.result.candidates[i]);
            println!(
                "  {k:2} n={:3} best=({:6.2},{:6.2} {:5.1}° {:.4}) chosen={} {:?} new={} held={} shifted={}",
                o.result.candidates.len(),
                best.map_or(0.0, |c| c.position.x),
                best.map_or(0.0, |c| c.position.y),
                best.map_or(0.0, |c| c.heading.to_degrees()),
                best.map_or(0.0, |c| c.score),
                ch.map_or("-".to_string(), |c| format!(
                    "({:6.2},{:6.2} {:5.1}° {:.4})",
                    c.position.x,
                    c.position.y,
                    c.heading.to_degrees(),
                    c.score
                )),
                o.choice.change,
                o.choice.new,
                o.choice.held,
                o.choice.shifted
            );
        }
    }
}
