//! `pile-eval replay`: a recording scored again, sweep by sweep, beside what the daemon published
//! live (when the recording holds it).

use crate::progress::Progress;
use pilepose_config::Config;
use pilepose_recording::read::Recording;
use pilepose_recording::replay::{self, Comparison, Replayer};
use shm_types::AttackCandidates;

/// One replayed sweep.
#[derive(Debug, Clone)]
pub struct SweepReport {
    /// The replayed candidate message.
    pub message: AttackCandidates,
    /// Against the live one with the same sweep id, if recorded.
    pub live: Option<Comparison>,
    /// How long the call that took the sweep's last line and gave its candidates ran, ms: the
    /// daemon's latency from that line to its candidates on this machine, without the IPC.
    pub scoring_ms: f64,
}

/// A whole replay.
#[derive(Debug, Clone, Default)]
pub struct Report {
    /// Each sweep, in order.
    pub sweeps: Vec<SweepReport>,
    /// Lines and poses replayed.
    pub lines: usize,
    /// Poses replayed.
    pub poses: usize,
    /// Messages the file held that did not decode, as text.
    pub skipped: Vec<String>,
    /// Where the file stopped being readable, if it did before its end.
    pub damaged: Option<String>,
    /// Where the configuration came from.
    pub config_from: String,
}

/// Scores a recording with `cfg`.
pub fn run(rec: &Recording, cfg: &Config, config_from: &str, progress: &mut Progress) -> Report {
    let mut r = Replayer::new(cfg);
    let mut report = Report {
        lines: rec.lines(),
        poses: rec.poses(),
        skipped: rec.skipped.iter().map(ToString::to_string).collect(),
        damaged: rec.damaged.clone(),
        config_from: config_from.to_owned(),
        ..Report::default()
    };
    for e in &rec.events {
        progress.step();
        let t = std::time::Instant::now();
        let scored = r.push(e);
        let scoring_ms = t.elapsed().as_secs_f64() * 1e3;
        if let Some(s) = scored {
            let live = rec
                .live
                .iter()
                .find(|c| c.sweep_id == s.message.sweep_id)
                .map(|c| replay::compare(&s.message, c));
            report.sweeps.push(SweepReport {
                message: s.message,
                live,
                scoring_ms,
            });
        }
    }
    report
}

fn candidates_json(c: &AttackCandidates) -> Vec<serde_json::Value> {
    c.candidates[..(c.count as usize).min(c.candidates.len())]
        .iter()
        .map(|k| {
            serde_json::json!({
                "x": k.position[0], "y": k.position[1], "z": k.position[2],
                "heading_deg": k.heading_rad.to_degrees(), "score": k.score,
                "volume_m3": k.volume_m3,
            })
        })
        .collect()
}

impl SweepReport {
    /// As one JSON object.
    pub fn json(&self) -> serde_json::Value {
        let c = &self.message;
        serde_json::json!({
            "sweep_id": c.sweep_id,
            "chosen": (c.chosen >= 0).then_some(c.chosen),
            "chosen_track": c.chosen_track,
            "pile_volume_m3": c.pile_volume_m3,
            "cloud_points": c.cloud_points,
            "flags": c.flags,
            "scoring_ms": self.scoring_ms,
            "candidates": candidates_json(c),
            "live": self.live.map(|l| serde_json::json!({
                "same_choice": l.same_choice,
                "counts": [l.counts.0, l.counts.1],
                "max_position_m": l.max_position_m,
                "max_score_rel": l.max_score_rel,
                "volume_rel": l.volume_rel,
            })),
        })
    }
}

impl Report {
    /// The sweeps compared with live ones.
    pub fn compared(&self) -> impl Iterator<Item = &Comparison> {
        self.sweeps.iter().filter_map(|s| s.live.as_ref())
    }

    /// The sweeps' scoring times, ms: median, p99 (nearest rank) and max; `None` without sweeps.
    pub fn scoring_ms(&self) -> Option<[f64; 3]> {
        let mut ms: Vec<f64> = self.sweeps.iter().map(|s| s.scoring_ms).collect();
        ms.sort_by(f64::total_cmp);
        let at = |q: f64| ms[((ms.len() - 1) as f64 * q).round() as usize];
        (!ms.is_empty()).then(|| [at(0.5), at(0.99), at(1.0)])
    }

    /// The closing summary as JSON.
    pub fn summary_json(&self) -> serde_json::Value {
        let compared: Vec<&Comparison> = self.compared().collect();
        let scoring = self.scoring_ms().map(
            |[median, p99, max]| serde_json::json!({"median": median, "p99": p99, "max": max}),
        );
        let max = |f: fn(&Comparison) -> f64| compared.iter().map(|c| f(c)).fold(0.0f64, f64::max);
        serde_json::json!({
            "summary": true,
            "lines": self.lines,
            "poses": self.poses,
            "sweeps": self.sweeps.len(),
            "config": self.config_from,
            "skipped": self.skipped,
            "damaged": self.damaged,
            "compared": compared.len(),
            "same_choice": compared.iter().filter(|c| c.same_choice).count(),
            "max_position_m": max(|c| c.max_position_m),
            "max_score_rel": max(|c| c.max_score_rel),
            "max_volume_rel": max(|c| c.volume_rel),
            "scoring_ms": scoring,
        })
    }

    /// A table for a terminal.
    pub fn text(&self) -> String {
        use std::fmt::Write as _;
        let mut s = String::new();
        let _ = writeln!(
            s,
            "replayed {} lines and {} poses ({}): {} sweeps",
            self.lines,
            self.poses,
            self.config_from,
            self.sweeps.len()
        );
        let _ = writeln!(
            s,
            "{:>6} {:>6} {:>22} {:>8} {:>9}  live",
            "sweep", "count", "chosen (x, y, heading)", "score", "volume"
        );
        for sw in &self.sweeps {
            let c = &sw.message;
            let chosen = (c.chosen >= 0 && c.chosen < c.count as i32)
                .then(|| c.candidates[c.chosen as usize]);
            let live = match &sw.live {
                None => "not recorded".to_owned(),
                Some(l) if l.same_choice && l.max_position_m < 1e-3 => "same".to_owned(),
                Some(l) => format!(
                    "{} choice, {:.3} m, score {:.1e}",
                    if l.same_choice { "same" } else { "other" },
                    l.max_position_m,
                    l.max_score_rel
                ),
            };
            let _ = writeln!(
                s,
                "{:>6} {:>6} {:>22} {:>8} {:>7.1}m³  {}",
                c.sweep_id,
                c.count,
                chosen.map_or("-".to_owned(), |k| format!(
                    "({:.2}, {:.2}, {:.1}°)",
                    k.position[0],
                    k.position[1],
                    k.heading_rad.to_degrees()
                )),
                chosen.map_or("-".to_owned(), |k| format!("{:.3}", k.score)),
                c.pile_volume_m3,
                live
            );
        }
        if let Some([median, p99, max]) = self.scoring_ms() {
            let _ = writeln!(
                s,
                "scoring, from a sweep's last line to its candidates (this machine, no IPC): median {median:.1} ms, p99 {p99:.1} ms, max {max:.1} ms"
            );
        }
        for k in &self.skipped {
            let _ = writeln!(s, "skipped: {k}");
        }
        if let Some(d) = &self.damaged {
            let _ = writeln!(
                s,
                "the file is damaged or cut short {d}; what came before is replayed"
            );
        }
        s
    }
}
