//! Scores smoothed over the sweeps a pose has been seen in (live scoring only).
//!
//! One sweep's score at a place on the pile's foot moves by 5–10 % from sweep to sweep: the view
//! changes as the machine drives, and the quadric is fitted to resampled points. The best of 40
//! noisy scores is then mostly the luckiest, it hops between near-equal places, and a held
//! choice's own score dips below it by a quarter in single sweeps. Each candidate's score is
//! therefore an exponential average over the sweeps its place was seen in: the previous sweep's
//! candidate within the hysteresis gates (`match-distance-m`, `match-heading-deg`), the nearest in
//! position, is the same place, and the new score is α·raw + (1 − α)·previous
//! (`hysteresis.smoothing` = α; 1 turns it off). Of a foot point's heading offsets, which share
//! its position, the first of the last sweep's is taken for all: matched each to its own (by
//! position and heading together, as the chooser follows a held pose), a first choice came late
//! in one run of the daemon's scoring tests in 24, and the change was not measured further. Registered poses stay where they are in the world while the machine drives, so the
//! places match by world position. The ranking, the hysteresis and the published scores all use
//! the smoothed score; a single sweep (`pile-eval`) is unchanged.

use crate::hysteresis::heading_diff;
use glam::DVec2;

/// A place and its smoothed score, from the previous sweep.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Seen {
    position: DVec2,
    heading: f64,
    score: f64,
}

/// The smoother's memory: the previous sweep's candidates.
#[derive(Debug, Clone, Default)]
pub struct Smoother {
    last: Vec<Seen>,
}

impl Smoother {
    /// Forgets every place (a new cloud, new settings).
    pub fn reset(&mut self) {
        self.last.clear();
    }

    /// Smooths `scores` of the candidates at `poses` (world xy, heading rad) in place, with
    /// weight `alpha` on this sweep, and remembers them for the next sweep.
    pub fn apply(
        &mut self,
        poses: &[(DVec2, f64)],
        scores: &mut [f64],
        alpha: f64,
        match_distance: f64,
        match_heading: f64,
    ) {
        let alpha = alpha.clamp(0.0, 1.0);
        // Cells of the match distance index the previous sweep's places.
        let inv = 1.0 / match_distance.max(1e-6);
        let key = |p: DVec2| ((p.x * inv).floor() as i64, (p.y * inv).floor() as i64);
        let mut index: std::collections::HashMap<(i64, i64), Vec<usize>> =
            std::collections::HashMap::new();
        for (i, s) in self.last.iter().enumerate() {
            index.entry(key(s.position)).or_default().push(i);
        }
        let mut next = Vec::with_capacity(poses.len());
        for ((p, h), score) in poses.iter().zip(scores.iter_mut()) {
            let (kx, ky) = key(*p);
            let mut best: Option<(f64, f64)> = None; // (distance, previous score)
            for dx in -1..=1 {
                for dy in -1..=1 {
                    for &i in index
                        .get(&(kx + dx, ky + dy))
                        .map_or(&[][..], Vec::as_slice)
                    {
                        let s = &self.last[i];
                        let d = (s.position - *p).length();
                        if d <= match_distance
                            && heading_diff(s.heading, *h) <= match_heading
                            && best.is_none_or(|b| d < b.0)
                        {
                            best = Some((d, s.score));
                        }
                    }
                }
            }
            if let Some((_, prev)) = best
                && score.is_finite()
                && prev.is_finite()
            {
                *score = alpha * *score + (1.0 - alpha) * prev;
            }
            next.push(Seen {
                position: *p,
                heading: *h,
                score: *score,
            });
        }
        self.last = next;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_place_seen_again_averages_and_a_new_one_starts_fresh() {
        let mut s = Smoother::default();
        let at = |x: f64| (DVec2::new(x, 0.0), 0.0);
        let mut first = [1.0, 2.0];
        s.apply(&[at(0.0), at(5.0)], &mut first, 0.5, 0.5, 0.3);
        assert_eq!(first, [1.0, 2.0], "nothing to average with");
        // The first place moved 0.2 m: the same place; one 3 m away is new; the second is gone.
        let mut second = [3.0, 7.0];
        s.apply(&[at(0.2), at(3.0)], &mut second, 0.5, 0.5, 0.3);
        assert_eq!(second, [2.0, 7.0]);
        // Turned by more than the heading gate: another pose.
        let mut third = [4.0];
        s.apply(&[(DVec2::new(0.2, 0.0), 0.5)], &mut third, 0.5, 0.5, 0.3);
        assert_eq!(third, [4.0]);
        // α = 1: off.
        let mut fourth = [9.0];
        s.apply(&[(DVec2::new(0.2, 0.0), 0.5)], &mut fourth, 1.0, 0.5, 0.3);
        assert_eq!(fourth, [9.0]);
    }

    #[test]
    fn noise_shrinks_by_the_closed_form() {
        // White noise of variance σ² through the average: variance α/(2 − α) σ² in the long run.
        let mut s = Smoother::default();
        let mut rng = crate::rng::Rng::new(9);
        let alpha = 0.4;
        let mut out = Vec::new();
        for _ in 0..20_000 {
            let e = (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64 - 0.5; // σ² = 1/12
            let mut v = [1.0 + e];
            s.apply(&[(DVec2::ZERO, 0.0)], &mut v, alpha, 0.5, 0.3);
            out.push(v[0]);
        }
        let tail = &out[100..];
        let m = tail.iter().sum::<f64>() / tail.len() as f64;
        let var = tail.iter().map(|v| (v - m).powi(2)).sum::<f64>() / tail.len() as f64;
        let want = alpha / (2.0 - alpha) / 12.0;
        assert!((m - 1.0).abs() < 0.01, "{m}");
        assert!((var - want).abs() < 0.1 * want, "{var} against {want}");
    }
}
