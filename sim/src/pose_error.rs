//! What a real localisation adds to the machine's pose: GNSS/INS or wheel odometry is noisy,
//! biased, drifts while the pile shadows the sky, is late, and drops out. The published pose
//! carries the error; the truth stays with the scene.
//!
//! Each effect is off at 0 (`[pose-errors]` in a scene file):
//! - `noise-m`, `noise-heading-deg`: white noise per pose (σ, each of x and y; heading);
//! - `bias-m`, `bias-heading-deg`: a constant offset (x, y; heading);
//! - `walk-m`, `walk-heading-deg`: a random walk, σ after one second (it grows with √t);
//! - `latency-s`: each pose is stamped this much after the time it holds for;
//! - `dropout-s` every `dropout-every-s`: no pose for that long, then poses again;
//! - `jump-m`, `jump-heading-deg` from `jump-at-s` on: an offset that appears at once and stays
//!   (an RTK fix after float, a GNSS fix after dead reckoning).

use crate::rng::Rng;
use glam::{DVec2, DVec3};
use serde::{Deserialize, Serialize};

/// The error model. See the [module docs](self).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case", deny_unknown_fields, default)]
pub struct PoseErrors {
    /// White position noise, σ per axis (x, y), m.
    pub noise_m: f64,
    /// White heading noise, σ, degrees.
    pub noise_heading_deg: f64,
    /// Constant position offset (x, y), m.
    pub bias_m: [f64; 2],
    /// Constant heading offset, degrees.
    pub bias_heading_deg: f64,
    /// Random-walk position drift, σ per axis after 1 s, m.
    pub walk_m: f64,
    /// Random-walk heading drift, σ after 1 s, degrees.
    pub walk_heading_deg: f64,
    /// Each pose is stamped this long after the time it holds for, s.
    pub latency_s: f64,
    /// No poses for this long…
    pub dropout_s: f64,
    /// …once in every this many seconds (0: never), s.
    pub dropout_every_s: f64,
    /// An offset (x, y) that appears at `jump-at-s` and stays, m.
    pub jump_m: [f64; 2],
    /// Its heading offset, degrees.
    pub jump_heading_deg: f64,
    /// When it appears (0: never), s.
    pub jump_at_s: f64,
}

impl PoseErrors {
    /// Every effect off.
    pub fn is_off(&self) -> bool {
        *self == PoseErrors::default()
    }

    /// What is wrong with the settings, by key.
    pub fn validate(&self) -> Result<(), String> {
        let finite_non_negative = [
            ("noise-m", self.noise_m),
            ("noise-heading-deg", self.noise_heading_deg),
            ("walk-m", self.walk_m),
            ("walk-heading-deg", self.walk_heading_deg),
            ("latency-s", self.latency_s),
            ("dropout-s", self.dropout_s),
            ("dropout-every-s", self.dropout_every_s),
            ("jump-at-s", self.jump_at_s),
        ];
        for (key, v) in finite_non_negative {
            if !(v.is_finite() && v >= 0.0) {
                return Err(format!("pose-errors.{key}: {v} must be finite and ≥ 0"));
            }
        }
        if !(self.bias_m.iter().all(|v| v.is_finite()) && self.bias_heading_deg.is_finite()) {
            return Err("pose-errors.bias-m / bias-heading-deg must be finite".into());
        }
        if !(self.jump_m.iter().all(|v| v.is_finite()) && self.jump_heading_deg.is_finite()) {
            return Err("pose-errors.jump-m / jump-heading-deg must be finite".into());
        }
        if self.dropout_every_s > 0.0 && self.dropout_s >= self.dropout_every_s {
            return Err(format!(
                "pose-errors.dropout-s ({}) must be shorter than dropout-every-s ({})",
                self.dropout_s, self.dropout_every_s
            ));
        }
        Ok(())
    }
}

/// One published pose: the time it is stamped at (sim seconds), position and heading (rad).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PublishedPose {
    /// The stamp, sim seconds.
    pub stamp_s: f64,
    /// Position, m.
    pub position: DVec3,
    /// Heading, rad.
    pub heading: f64,
}

/// Applies a [`PoseErrors`] to a stream of true poses in time order, from its own seeded stream.
#[derive(Debug, Clone)]
pub struct PoseCorruptor {
    errors: PoseErrors,
    rng: Rng,
    /// The walk so far: x, y (m), heading (rad), and the time it was last stepped.
    walk: (DVec2, f64, Option<f64>),
}

impl PoseCorruptor {
    /// A corruptor drawing from `seed`.
    pub fn new(errors: PoseErrors, seed: u64) -> Self {
        PoseCorruptor {
            errors,
            rng: Rng::new(seed ^ 0x0f0f_1234_5678_9abc),
            walk: (DVec2::ZERO, 0.0, None),
        }
    }

    fn gauss(&mut self) -> f64 {
        self.rng.gaussian()
    }

    /// The pose published for the truth (`position`, `heading`) at sim time `t`, or `None` in a
    /// dropout.
    pub fn publish(&mut self, t: f64, position: DVec3, heading: f64) -> Option<PublishedPose> {
        let e = self.errors;
        // The walk steps by σ·√dt since the last pose (dropouts included: the drift goes on).
        let dt = self.walk.2.map_or(0.0, |last| (t - last).max(0.0));
        self.walk.2 = Some(t);
        if dt > 0.0 {
            let s = dt.sqrt();
            let step = DVec2::new(self.gauss(), self.gauss()) * e.walk_m * s;
            self.walk.0 += step;
            self.walk.1 += self.gauss() * e.walk_heading_deg.to_radians() * s;
        }
        let noise = DVec2::new(self.gauss(), self.gauss()) * e.noise_m;
        let heading_noise = self.gauss() * e.noise_heading_deg.to_radians();
        if e.dropout_every_s > 0.0
            && t.rem_euclid(e.dropout_every_s) >= e.dropout_every_s - e.dropout_s
        {
            return None;
        }
        let jumped = e.jump_at_s > 0.0 && t >= e.jump_at_s;
        let (jump, jump_heading) = if jumped {
            (DVec2::from(e.jump_m), e.jump_heading_deg.to_radians())
        } else {
            (DVec2::ZERO, 0.0)
        };
        let offset = DVec2::from(e.bias_m) + self.walk.0 + noise + jump;
        Some(PublishedPose {
            stamp_s: t + e.latency_s,
            position: position + offset.extend(0.0),
            heading: heading
                + e.bias_heading_deg.to_radians()
                + self.walk.1
                + heading_noise
                + jump_heading,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn off_publishes_the_truth() {
        let mut c = PoseCorruptor::new(PoseErrors::default(), 1);
        for k in 0..100 {
            let t = f64::from(k) * 0.02;
            let p = c.publish(t, DVec3::new(t, 2.0, 0.0), 0.3).unwrap();
            assert_eq!(
                (p.stamp_s, p.position, p.heading),
                (t, DVec3::new(t, 2.0, 0.0), 0.3)
            );
        }
    }

    #[test]
    fn each_effect_has_the_size_it_is_given() {
        let run = |e: PoseErrors| {
            let mut c = PoseCorruptor::new(e, 7);
            (0..5000)
                .filter_map(|k| {
                    let t = f64::from(k) * 0.02;
                    c.publish(t, DVec3::ZERO, 0.0).map(|p| (t, p))
                })
                .collect::<Vec<_>>()
        };
        // White noise: σ per axis.
        let v = run(PoseErrors {
            noise_m: 0.2,
            noise_heading_deg: 1.0,
            ..Default::default()
        });
        let n = v.len() as f64;
        let sx = (v.iter().map(|(_, p)| p.position.x.powi(2)).sum::<f64>() / n).sqrt();
        let sh = (v.iter().map(|(_, p)| p.heading.powi(2)).sum::<f64>() / n).sqrt();
        assert!((sx - 0.2).abs() < 0.01, "{sx}");
        assert!((sh.to_degrees() - 1.0).abs() < 0.05, "{}", sh.to_degrees());
        // Bias: exactly the offset.
        let v = run(PoseErrors {
            bias_m: [0.3, -0.1],
            bias_heading_deg: 2.0,
            ..Default::default()
        });
        assert!(v.iter().all(
            |(_, p)| (p.position - DVec3::new(0.3, -0.1, 0.0)).length() < 1e-12
                && (p.heading - 2f64.to_radians()).abs() < 1e-12
        ));
        // Latency: stamped late by exactly that.
        let v = run(PoseErrors {
            latency_s: 0.05,
            ..Default::default()
        });
        assert!(v.iter().all(|(t, p)| (p.stamp_s - t - 0.05).abs() < 1e-12));
        // Dropouts: 1 s of every 5 missing.
        let v = run(PoseErrors {
            dropout_s: 1.0,
            dropout_every_s: 5.0,
            ..Default::default()
        });
        assert_eq!(v.len(), 4000);
        assert!(v.iter().all(|(t, _)| t.rem_euclid(5.0) < 4.0));
        // A jump: nothing before 30 s, the whole offset from then on.
        let v = run(PoseErrors {
            jump_m: [0.3, -0.2],
            jump_heading_deg: 1.0,
            jump_at_s: 30.0,
            ..Default::default()
        });
        for (t, p) in &v {
            let want = if *t >= 30.0 {
                (0.3, 1f64.to_radians())
            } else {
                (0.0, 0.0)
            };
            assert!((p.position.x - want.0).abs() < 1e-12, "{t}: {p:?}");
            assert!((p.heading - want.1).abs() < 1e-12, "{t}: {p:?}");
        }
        // The walk: its spread after 100 s is σ·√100, over many seeds.
        let ends: Vec<f64> = (0..200u64)
            .map(|seed| {
                let mut c = PoseCorruptor::new(
                    PoseErrors {
                        walk_m: 0.01,
                        ..Default::default()
                    },
                    seed,
                );
                let mut last = 0.0;
                for k in 0..=1000 {
                    last = c
                        .publish(f64::from(k) * 0.1, DVec3::ZERO, 0.0)
                        .unwrap()
                        .position
                        .x;
                }
                last
            })
            .collect();
        let s = (ends.iter().map(|x| x * x).sum::<f64>() / ends.len() as f64).sqrt();
        assert!((s - 0.1).abs() < 0.02, "{s}");
    }

    #[test]
    fn bad_settings_name_their_key() {
        let e = PoseErrors {
            latency_s: -1.0,
            ..Default::default()
        };
        assert!(e.validate().unwrap_err().contains("latency-s"));
        let e = PoseErrors {
            dropout_s: 5.0,
            dropout_every_s: 5.0,
            ..Default::default()
        };
        assert!(e.validate().unwrap_err().contains("dropout-s"));
        assert!(PoseErrors::default().validate().is_ok());
    }
}
