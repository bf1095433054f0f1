//! Tilt per beam, sans-IO: encoder ticks to angle, a time-ordered track of tilt samples on the lidar's
//! device clock, interpolation at any beam's time, and sweep boundaries.
//!
//! Both tilt sources stamp with the lidar's clock: the encoder block of a scan belongs to the scan's
//! zero index, and the UDP encoder datagrams carry device µs. So beams and tilt samples are matched in
//! device time, with no host-time mapping in between.

use pilepose_config::{SweepMode, Tilt};
use std::collections::VecDeque;

/// Encoder ticks → radians.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TickScale {
    /// Ticks per radian.
    pub ticks_per_rad: f64,
    /// Reading at tilt 0.
    pub offset_ticks: i64,
    /// +1 or −1.
    pub direction: i8,
}

impl TickScale {
    /// From the `[tilt]` section.
    pub fn from_config(t: &Tilt) -> Self {
        TickScale {
            ticks_per_rad: t.ticks_per_rad,
            offset_ticks: t.offset_ticks,
            direction: t.direction,
        }
    }

    /// The angle of a (wrapping u32) reading, within ±π of the offset.
    pub fn angle(&self, ticks: u32) -> f64 {
        let rel = ticks.wrapping_sub(self.offset_ticks as u32) as i32;
        f64::from(rel) * f64::from(self.direction) / self.ticks_per_rad
    }
}

/// Tilt samples in device time.
#[derive(Debug, Clone)]
pub struct TiltTrack {
    samples: VecDeque<(u64, f64)>,
    capacity: usize,
}

/// How an angle was found.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TiltAt {
    /// Radians.
    pub angle: f64,
    /// Beyond the newest sample (or before the oldest): extrapolated.
    pub extrapolated: bool,
}

impl TiltTrack {
    /// A track keeping the last `capacity` samples.
    pub fn new(capacity: usize) -> Self {
        TiltTrack {
            samples: VecDeque::with_capacity(capacity),
            capacity: capacity.max(2),
        }
    }

    /// Adds a sample. Out-of-order samples are put in place; a device restart (time going back by
    /// more than a second) starts the track anew.
    pub fn push(&mut self, device_us: u64, angle: f64) {
        if let Some(&(last, _)) = self.samples.back() {
            if device_us + 1_000_000 < last {
                self.samples.clear();
            } else if device_us <= last {
                let at = self.samples.partition_point(|&(t, _)| t < device_us);
                if self.samples.get(at).is_some_and(|&(t, _)| t == device_us) {
                    return;
                }
                if at == 0 && self.samples.len() >= self.capacity {
                    // Older than everything kept, with no room: it would be the next evicted.
                    return;
                }
                self.samples.insert(at, (device_us, angle));
                self.evict();
                return;
            }
        }
        self.samples.push_back((device_us, angle));
        self.evict();
    }

    /// Keeps the newest `capacity` samples, whichever way they came in.
    fn evict(&mut self) {
        while self.samples.len() > self.capacity {
            self.samples.pop_front();
        }
    }

    /// How many samples are kept.
    pub fn len(&self) -> usize {
        self.samples.len()
    }

    /// Whether no sample is kept.
    pub fn is_empty(&self) -> bool {
        self.samples.is_empty()
    }

    /// Device µs of the newest sample.
    pub fn newest_us(&self) -> Option<u64> {
        self.samples.back().map(|s| s.0)
    }

    /// Forgets everything.
    pub fn clear(&mut self) {
        self.samples.clear();
    }

    /// The tilt at device µs `t`: linear between the samples around it.
    pub fn at(&self, t: u64) -> Option<TiltAt> {
        let n = self.samples.len();
        let first = *self.samples.front()?;
        if n == 1 {
            return Some(TiltAt {
                angle: first.1,
                extrapolated: t != first.0,
            });
        }
        let i = self.samples.partition_point(|&(s, _)| s <= t);
        let (a, b, extrapolated) = if i == 0 {
            (self.samples[0], self.samples[1], t < first.0)
        } else if i >= n {
            (
                self.samples[n - 2],
                self.samples[n - 1],
                t > self.samples[n - 1].0,
            )
        } else {
            (self.samples[i - 1], self.samples[i], false)
        };
        let span = b.0 as f64 - a.0 as f64;
        let f = if span > 0.0 {
            (t as f64 - a.0 as f64) / span
        } else {
            0.0
        };
        Some(TiltAt {
            angle: a.1 + (b.1 - a.1) * f,
            extrapolated,
        })
    }
}

/// Cuts the tilt into sweeps.
#[derive(Debug, Clone)]
pub struct SweepDetector {
    mode: SweepMode,
    hysteresis: f64,
    range: Option<(f64, f64)>,
    direction: i8,
    extreme: Option<f64>,
    outside: bool,
    /// The current sweep.
    pub sweep_id: u64,
}

impl SweepDetector {
    /// From the `[tilt]` section.
    pub fn new(t: &Tilt) -> Self {
        SweepDetector {
            mode: t.sweep,
            hysteresis: t.reversal_hysteresis_deg.to_radians(),
            range: t
                .sweep_range_deg
                .map(|[a, b]| (a.to_radians(), b.to_radians())),
            direction: 0,
            extreme: None,
            outside: false,
            sweep_id: 0,
        }
    }

    /// Feeds the next tilt; returns true when it starts a new sweep.
    pub fn feed(&mut self, angle: f64) -> bool {
        match self.mode {
            SweepMode::Reversal => {
                let Some(ext) = self.extreme else {
                    self.extreme = Some(angle);
                    return false;
                };
                match self.direction {
                    0 => {
                        if (angle - ext).abs() > self.hysteresis {
                            self.direction = if angle > ext { 1 } else { -1 };
                            self.extreme = Some(angle);
                        }
                        false
                    }
                    d => {
                        let moved_on = f64::from(d) * (angle - ext);
                        if moved_on > 0.0 {
                            self.extreme = Some(angle);
                            false
                        } else if -moved_on > self.hysteresis {
                            self.direction = -d;
                            self.extreme = Some(angle);
                            self.sweep_id += 1;
                            true
                        } else {
                            false
                        }
                    }
                }
            }
            SweepMode::Range => {
                let Some((lo, hi)) = self.range else {
                    return false;
                };
                let out = angle <= lo || angle >= hi;
                let started = out && !self.outside;
                self.outside = out;
                if started {
                    self.sweep_id += 1;
                }
                started
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_to_angle_wraps_and_counts_down() {
        let s = TickScale {
            ticks_per_rad: 1000.0,
            offset_ticks: 10,
            direction: -1,
        };
        assert_eq!(s.angle(10), 0.0);
        assert_eq!(s.angle(5), 0.005);
        assert_eq!(s.angle(4_294_967_295), 0.011, "u32 wrap below the offset");
    }

    #[test]
    fn interpolates_between_samples_and_flags_extrapolation() {
        let mut t = TiltTrack::new(100);
        t.push(1000, 0.0);
        t.push(3000, 0.2);
        t.push(2000, 0.1); // out of order
        assert_eq!(
            t.at(2500),
            Some(TiltAt {
                angle: 0.15000000000000002,
                extrapolated: false
            })
        );
        let ex = t.at(4000).unwrap();
        assert!(ex.extrapolated && (ex.angle - 0.3).abs() < 1e-12);
        t.push(5_000_000, 0.3);
        t.push(10, 5.0); // more than a second back in time: a device restart
        assert_eq!(t.newest_us(), Some(10));
    }

    #[test]
    fn late_samples_never_grow_the_track_past_its_capacity() {
        // Regression: one out-of-order sample used to be inserted without eviction, and eviction
        // tested len == capacity, so the track then grew by one sample per push, forever.
        let mut t = TiltTrack::new(8);
        for i in 0..8 {
            t.push(1000 * (i + 1), i as f64);
        }
        t.push(4500, 3.5); // late, inside the kept span
        t.push(10, -1.0); // late, older than everything kept, with the track full
        assert_eq!(t.len(), 8);
        for i in 8..10_000 {
            t.push(1000 * (i + 1), i as f64);
            if i % 7 == 0 {
                t.push(1000 * (i + 1) - 500, i as f64 - 0.5);
            }
            assert!(t.len() <= 8, "{} samples after push {i}", t.len());
        }
        // The newest samples are the ones kept, in order.
        assert_eq!(t.newest_us(), Some(10_000_000));
        assert_eq!(
            t.at(9_999_500),
            Some(TiltAt {
                angle: 9998.5,
                extrapolated: false
            })
        );
    }

    #[test]
    fn range_mode_starts_a_sweep_each_time_the_tilt_leaves_the_range() {
        let mut d = SweepDetector::new(&Tilt {
            sweep: SweepMode::Range,
            sweep_range_deg: Some([0.0, 20.0]),
            ..Tilt::default()
        });
        let path = [
            5.0, 10.0, 19.0, 21.0, 22.0, 15.0, 5.0, -1.0, -2.0, 3.0, 25.0,
        ];
        let starts: Vec<bool> = path
            .iter()
            .map(|deg: &f64| d.feed(deg.to_radians()))
            .collect();
        assert_eq!(
            starts,
            [
                false, false, false, true, false, false, false, true, false, false, true
            ]
        );
        assert_eq!(d.sweep_id, 3);
    }

    #[test]
    fn sweeps_change_at_reversals_only() {
        let mut d = SweepDetector::new(&Tilt {
            reversal_hysteresis_deg: 1.0,
            ..Tilt::default()
        });
        let mut starts = Vec::new();
        // Up from 0° to 30°, down to -10°, up again, with a little jitter below the hysteresis.
        let path: Vec<f64> = (0..=30)
            .chain((-10..30).rev())
            .chain(-10..=5)
            .map(f64::from)
            .collect();
        for (i, deg) in path.iter().enumerate() {
            let jitter = if i % 2 == 0 { 0.3 } else { -0.3 };
            if d.feed((deg + jitter).to_radians()) {
                starts.push(*deg);
            }
        }
        assert_eq!(d.sweep_id, 2);
        assert_eq!(starts.len(), 2);
        assert!(
            (starts[0] - 28.0).abs() <= 1.0 && (starts[1] - (-8.0)).abs() <= 1.0,
            "{starts:?}"
        );
    }
}
