//! A recording's events through a scorer built as the daemon builds it: the same pose gate, the
//! same scorer, the same candidate message. The replay's clock is the recording's: the gate
//! judges a pose's stamp against the time the scorer took it live, not against today.

use crate::read::Event;
use assembly::wire::{self, Counters};
use pilepose_config::Config;
use scorer::incremental::{Echo, Scorer, SweepOutput};
use scorer::pose_gate::PoseGate;
use shm_types::AttackCandidates;

/// One scored sweep.
#[derive(Debug, Clone)]
pub struct Sweep {
    /// The candidate message, as the daemon would publish it (`published_ns` left 0: the
    /// publisher stamps it).
    pub message: AttackCandidates,
    /// What the scorer found.
    pub output: SweepOutput,
}

/// The scorer and what feeds it.
#[derive(Debug, Clone)]
pub struct Replayer {
    scorer: Scorer,
    gate: PoseGate,
    counters: Counters,
    params: pilepose_config::Scorer,
    echoes: Vec<Echo>,
    last_sequence: Option<u64>,
}

impl Replayer {
    /// A scorer with the daemon's `[scorer]` and `[mount]`.
    pub fn new(cfg: &Config) -> Self {
        Replayer {
            scorer: Scorer::new(cfg.scorer.clone(), &cfg.mount),
            gate: PoseGate::new(),
            counters: Counters::default(),
            params: cfg.scorer.clone(),
            echoes: Vec::new(),
            last_sequence: None,
        }
    }

    /// Takes one event; a line that ends a sweep (or the pose a waiting line was placed with)
    /// gives the sweep.
    pub fn push(&mut self, e: &Event) -> Option<Sweep> {
        let output = match e {
            Event::Pose(p) => {
                let out = match self.gate.check(&assembly::feed::pose_input(p), e.at_ns()) {
                    Ok(pose) => self.scorer.push_pose(pose),
                    Err(_) => {
                        self.counters.pose_refused = true;
                        None
                    }
                };
                self.counters.poses = self.gate.counters();
                out
            }
            Event::Line(h, beams) => {
                if let Some(prev) = self.last_sequence
                    && h.sequence > prev + 1
                {
                    // Lines the recorder (or the daemon's queue) missed, as the daemon counts them.
                    self.counters.lines_missed += h.sequence - prev - 1;
                }
                self.last_sequence = Some(h.sequence);
                let meta = assembly::feed::line_meta(h);
                assembly::feed::echoes(beams, &mut self.echoes);
                self.scorer.push_line(&meta, &self.echoes)
            }
        }?;
        Some(self.sweep(output, e.at_ns()))
    }

    /// Scores what is still open (the recording ended); call it until it returns `None`.
    pub fn finish(&mut self, at_ns: u64) -> Option<Sweep> {
        let output = self.scorer.finish()?;
        Some(self.sweep(output, at_ns))
    }

    fn sweep(&mut self, output: SweepOutput, took_ns: u64) -> Sweep {
        let mut message = wire::message(&output, &self.params, &self.counters, took_ns);
        message.sweeps_scored = self.scorer.sweeps_scored();
        self.counters.pose_refused = false;
        Sweep { message, output }
    }
}

/// How a replayed sweep compares with the one the daemon published live.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Comparison {
    /// The same candidates in the same order, and the same chosen one.
    pub same_choice: bool,
    /// Candidates in each.
    pub counts: (u32, u32),
    /// Largest distance between a replayed candidate and the live one at the same rank, m.
    pub max_position_m: f64,
    /// Largest score difference at the same rank, relative to the live score.
    pub max_score_rel: f64,
    /// Pile volume difference relative to the live one.
    pub volume_rel: f64,
}

/// Compares a replayed sweep with its live twin.
pub fn compare(replayed: &AttackCandidates, live: &AttackCandidates) -> Comparison {
    let n = replayed.count.min(live.count) as usize;
    let mut max_position_m = 0.0f64;
    let mut max_score_rel = 0.0f64;
    for (a, b) in replayed.candidates[..n].iter().zip(&live.candidates[..n]) {
        let d = (0..3)
            .map(|i| (a.position[i] - b.position[i]).powi(2))
            .sum::<f64>()
            .sqrt();
        max_position_m = max_position_m.max(d);
        let rel =
            (f64::from(a.score) - f64::from(b.score)).abs() / f64::from(b.score).abs().max(1e-9);
        max_score_rel = max_score_rel.max(rel);
    }
    let volume_rel = (f64::from(replayed.pile_volume_m3) - f64::from(live.pile_volume_m3)).abs()
        / f64::from(live.pile_volume_m3).abs().max(1e-9);
    Comparison {
        same_choice: replayed.count == live.count
            && replayed.chosen == live.chosen
            && replayed.chosen_track == live.chosen_track,
        counts: (replayed.count, live.count),
        max_position_m,
        max_score_rel,
        volume_rel,
    }
}
