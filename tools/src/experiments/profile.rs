//! Figs. 5 and 6: the quantities along the twin-cone pile's edge, by y.
//!
//! Fig. 5 is one scan, 10 m from the hollow: the convexity measures (D_C, C_C, B_C; A_C on its own
//! axis) and the sideload measures (D_S, C_S, B_S) at each edge point. Fig. 6 is the view-angle
//! experiment's eight scans over the pile's right half: for each convexity measure, the band from
//! its lowest to its highest value at each edge point (ideally of no width).

use super::chain::{Setup, sweep};
use super::consistency::{Experiment, Measured};
use super::edge::front_edge;
use super::plot::{Band, Line, chart, color_of};
use crate::sim::scanner::ScannerConfig;
use crate::sim::scene::Scene;
use scorer::params::Params;
use scorer::pipeline::score_poses;
use scorer::ranking::QUANTITY_NAMES;
use std::fmt::Write as _;

/// The files written.
#[derive(Debug, Clone, Default)]
pub struct Written {
    /// Paths, in the order written.
    pub files: Vec<String>,
}

fn index(name: &str) -> usize {
    QUANTITY_NAMES.iter().position(|q| *q == name).unwrap_or(0)
}

/// Fig. 5 on one scan of `scene` from 10 m: two SVGs and a CSV in `dir`.
pub fn fig5(scene: &Scene, setup: &Setup, params: &Params, dir: &str) -> Result<Written, String> {
    let edge = front_edge(scene, -6.0, 6.0, 0.25);
    let hollow = front_edge(scene, 0.0, 0.0, 1.0)
        .first()
        .map_or(8.0, |e| e.at.x);
    let shot = setup.shot(
        scene,
        ScannerConfig {
            position: [hollow - 10.0, 0.0, 3.0],
            ..ScannerConfig::default()
        },
        1,
    );
    let out = sweep(&shot, params)?;
    let poses: Vec<_> = edge.iter().map(|p| (p.at, p.heading)).collect();
    let r = score_poses(&out.points, out.local, params, &poses);
    let rows: Vec<(f64, [f64; 8])> = edge
        .iter()
        .zip(&r.candidates)
        .map(|(e, c)| {
            let mut q = c.q.paper();
            if c.q.d_points == 0 {
                q[6] = f64::NAN;
                q[7] = f64::NAN;
            }
            (e.y, q)
        })
        .collect();
    let mut w = Written::default();
    let csv = format!("{dir}/fig5.csv");
    let mut text = String::from("y_m");
    for q in QUANTITY_NAMES {
        let _ = write!(text, ",{q}");
    }
    text.push('\n');
    for (y, q) in &rows {
        let _ = write!(text, "{y}");
        for v in q {
            let _ = write!(text, ",{}", scorer::report::num(*v).replace("null", ""));
        }
        text.push('\n');
    }
    std::fs::write(&csv, text).map_err(|e| format!("{csv}: {e}"))?;
    w.files.push(csv);
    let line = |name: &str| Line {
        name: name.to_owned(),
        color: color_of(name),
        points: rows.iter().map(|(y, q)| (*y, q[index(name)])).collect(),
    };
    let conv = format!("{dir}/fig5-convexity.svg");
    chart(
        &conv,
        "Fig. 5 (top): convexity along the twin-cone pile's edge, one scan from 10 m",
        "y (m)",
        "convexity (D_C 1/m, C_C, B_C m³)",
        &[line("DC"), line("CC"), line("BC")],
        &[],
        Some(("moment A_C (m⁴)", &[line("AC")])),
    )?;
    w.files.push(conv);
    let side = format!("{dir}/fig5-sideload.svg");
    chart(
        &side,
        "Fig. 5 (bottom): sideload along the edge",
        "y (m)",
        "sideload",
        &[line("DS"), line("CS"), line("BS")],
        &[],
        None,
    )?;
    w.files.push(side);
    Ok(w)
}

/// Fig. 6 from the view-angle experiment's values: an SVG of the bands and a CSV in `dir`.
pub fn fig6(view: &Measured, dir: &str) -> Result<Written, String> {
    if view.experiment != Experiment::ViewAngle {
        return Err("Fig. 6 needs the view-angle experiment".into());
    }
    let band_of = |q: usize| -> Vec<(f64, f64, f64)> {
        view.edge
            .iter()
            .enumerate()
            .map(|(p, e)| {
                let v: Vec<f64> = view
                    .values
                    .iter()
                    .map(|s| s[p][q])
                    .filter(|v| v.is_finite())
                    .collect();
                let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
                let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
                if v.is_empty() {
                    (e.y, f64::NAN, f64::NAN)
                } else {
                    (e.y, lo, hi)
                }
            })
            .collect()
    };
    let mut w = Written::default();
    let csv = format!("{dir}/fig6.csv");
    let mut text = String::from("y_m");
    for q in ["AC", "BC", "CC", "DC"] {
        let _ = write!(text, ",{q}_min,{q}_max");
    }
    text.push('\n');
    let bands: Vec<Vec<(f64, f64, f64)>> = ["AC", "BC", "CC", "DC"]
        .iter()
        .map(|q| band_of(index(q)))
        .collect();
    for (p, e) in view.edge.iter().enumerate() {
        let _ = write!(text, "{}", e.y);
        for b in &bands {
            let _ = write!(
                text,
                ",{},{}",
                scorer::report::num(b[p].1).replace("null", ""),
                scorer::report::num(b[p].2).replace("null", "")
            );
        }
        text.push('\n');
    }
    std::fs::write(&csv, text).map_err(|e| format!("{csv}: {e}"))?;
    w.files.push(csv);
    let band = |name: &str, k: usize| Band {
        name: name.to_owned(),
        color: color_of(name),
        points: bands[k].clone(),
    };
    let svg = format!("{dir}/fig6-view-angle-bands.svg");
    // A_C has its own scale: its band is drawn as two lines on the right axis.
    let ac: Vec<Line> = vec![
        Line {
            name: "AC min".into(),
            color: color_of("AC"),
            points: bands[0].iter().map(|p| (p.0, p.1)).collect(),
        },
        Line {
            name: "AC max".into(),
            color: color_of("AC"),
            points: bands[0].iter().map(|p| (p.0, p.2)).collect(),
        },
    ];
    chart(
        &svg,
        "Fig. 6: convexity over eight view angles (0–70°), the pile's right half",
        "y (m)",
        "convexity band (min–max)",
        &[],
        &[band("DC", 3), band("CC", 2), band("BC", 1)],
        Some(("moment A_C (m⁴)", &ac)),
    )?;
    w.files.push(svg);
    Ok(w)
}
