//! Device time to host time: unwrapping the u32 µs counters and a robust tick → host mapping.
//!
//! Every scan carries two device stamps (µs since power-up): the zero index of the scan and the moment
//! it was handed to the interface. Both are u32 and wrap every 2³² µs = 71.6 min. The host sees the
//! scan some unknown, always positive, delay after its transmission stamp. So the host receive times lie
//! *above* the line `host = offset + rate · device`, and the delay is smallest for the points on the
//! line's lower envelope. The fit takes its rate from the least-delayed point of each part of a sliding
//! window (so clock drift is followed) and puts the line under every point of the window (so the
//! offset is the minimum delay, as NTP's minimum filter does). Every scan gets a stamp from its first
//! sample on: nothing waits for a "lock", unlike a PLL that drops the first scans.

use crate::scan::ScanData;
use std::collections::VecDeque;

/// Samples kept for the fit: about 40 s at 50 Hz, long enough to see a few ppm of drift through jitter.
pub const DEFAULT_WINDOW: usize = 2048;
/// Buckets over the window whose least-delayed samples set the rate.
const RATE_BUCKETS: usize = 16;
/// A device clock is within this many ppm of the host clock, or the fit is not trusted.
const MAX_DRIFT_PPM: f64 = 2000.0;

/// Turns a wrapping u32 µs counter into a monotonic u64.
#[derive(Debug, Clone, Default)]
pub struct TickUnwrapper {
    last: Option<u32>,
    epoch: u64,
}

impl TickUnwrapper {
    /// An unwrapper that has seen nothing.
    pub fn new() -> Self {
        Self::default()
    }

    /// The unwrapped value of `tick`. A step backwards by more than half the range is a wrap;
    /// a small step backwards (out-of-order stamps) is kept as it is, below the last value.
    pub fn unwrap(&mut self, tick: u32) -> u64 {
        if let Some(last) = self.last {
            if tick < last && last - tick > u32::MAX / 2 {
                self.epoch += 1 << 32;
            } else if tick > last && tick - last > u32::MAX / 2 && self.epoch > 0 {
                // A late stamp from before the last wrap.
                self.last = Some(last);
                return self.epoch - (1 << 32) + u64::from(tick);
            }
        }
        self.last = Some(tick);
        self.epoch + u64::from(tick)
    }

    /// Forgets the history (a device restart).
    pub fn reset(&mut self) {
        *self = Self::default();
    }
}

/// The fitted line `host_ns = offset_ns + rate · (device_us − reference_us)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClockMapping {
    /// Device µs the line is anchored at.
    pub reference_us: u64,
    /// Host ns at the reference.
    pub offset_ns: f64,
    /// Host ns per device µs (1000 when the clocks agree).
    pub rate: f64,
}

impl ClockMapping {
    /// Host ns of a device µs.
    pub fn host_ns(&self, device_us: u64) -> f64 {
        self.offset_ns + self.rate * (device_us as f64 - self.reference_us as f64)
    }

    /// Drift of the device clock against the host, ppm (positive: the device runs slow).
    pub fn drift_ppm(&self) -> f64 {
        (self.rate / 1000.0 - 1.0) * 1e6
    }
}

/// The robust lower-envelope fit over a sliding window. See the [module docs](self).
#[derive(Debug, Clone)]
pub struct ClockFit {
    window: VecDeque<(u64, u64)>,
    capacity: usize,
}

impl Default for ClockFit {
    fn default() -> Self {
        Self::new(DEFAULT_WINDOW)
    }
}

impl ClockFit {
    /// A fit over the last `capacity` samples (at least 2).
    pub fn new(capacity: usize) -> Self {
        ClockFit {
            window: VecDeque::with_capacity(capacity.max(2)),
            capacity: capacity.max(2),
        }
    }

    /// Adds a sample (device µs unwrapped, host ns when it arrived) and returns the updated mapping.
    pub fn add(&mut self, device_us: u64, host_ns: u64) -> ClockMapping {
        if self.window.len() == self.capacity {
            self.window.pop_front();
        }
        self.window.push_back((device_us, host_ns));
        self.mapping()
    }

    /// Number of samples in the window.
    pub fn len(&self) -> usize {
        self.window.len()
    }

    /// Whether the window is empty.
    pub fn is_empty(&self) -> bool {
        self.window.is_empty()
    }

    /// Forgets every sample.
    pub fn reset(&mut self) {
        self.window.clear();
    }

    /// The current mapping (rate 1000 ns/µs until two samples are apart in time).
    pub fn mapping(&self) -> ClockMapping {
        let Some(&(ref_us, _)) = self.window.back() else {
            return ClockMapping {
                reference_us: 0,
                offset_ns: 0.0,
                rate: 1000.0,
            };
        };
        let rel = |d: u64, h: u64| (d as f64 - ref_us as f64, h as f64);
        let rate = self.rate(ref_us).unwrap_or(1000.0);
        // Put the line under every sample: the least-delayed one defines the offset.
        let offset_ns = self
            .window
            .iter()
            .map(|&(d, h)| {
                let (x, y) = rel(d, h);
                y - rate * x
            })
            .fold(f64::INFINITY, f64::min);
        ClockMapping {
            reference_us: ref_us,
            offset_ns,
            rate,
        }
    }

    fn rate(&self, ref_us: u64) -> Option<f64> {
        let n = self.window.len();
        if n < 2 {
            return None;
        }
        let buckets = RATE_BUCKETS.min(n);
        let mut pts = Vec::with_capacity(buckets);
        for b in 0..buckets {
            let lo = b * n / buckets;
            let hi = ((b + 1) * n / buckets).max(lo + 1);
            // Least delayed under the nominal rate: smallest host − 1000·device.
            let best = self
                .window
                .range(lo..hi)
                .map(|&(d, h)| (d as f64 - ref_us as f64, h as f64))
                .min_by(|a, b| (a.1 - 1000.0 * a.0).total_cmp(&(b.1 - 1000.0 * b.0)))?;
            pts.push(best);
        }
        let mx = pts.iter().map(|p| p.0).sum::<f64>() / pts.len() as f64;
        let my = pts.iter().map(|p| p.1).sum::<f64>() / pts.len() as f64;
        let sxx: f64 = pts.iter().map(|p| (p.0 - mx) * (p.0 - mx)).sum();
        let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
        // Below a second of spread, jitter dominates the slope: keep the nominal rate.
        if sxx <= 0.0 || (pts[pts.len() - 1].0 - pts[0].0).abs() < 1e6 {
            return None;
        }
        let rate = sxy / sxx;
        let limit = 1000.0 * MAX_DRIFT_PPM * 1e-6;
        Some(rate.clamp(1000.0 - limit, 1000.0 + limit))
    }
}

/// Host-time stamps of one scan.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScanTiming {
    /// Device µs (unwrapped) of the scan's zero index.
    pub device_start_us: u64,
    /// Device µs (unwrapped) of its transmission.
    pub device_transmit_us: u64,
    /// Host ns when its last byte arrived.
    pub host_receive_ns: u64,
    /// Host ns of its first beam.
    pub host_start_ns: u64,
    /// Host ns between beams.
    pub beam_interval_ns: f64,
    /// Device clock drift estimate, ppm.
    pub drift_ppm: f64,
}

impl ScanTiming {
    /// Host ns of beam `i`: the scan's start + i / shot rate.
    pub fn beam_ns(&self, i: usize) -> u64 {
        self.host_start_ns + (self.beam_interval_ns * i as f64).round() as u64
    }
}

/// Unwrapping and fitting together: feed every scan, get its stamps.
#[derive(Debug, Clone, Default)]
pub struct ScanClock {
    transmit: TickUnwrapper,
    fit: ClockFit,
}

impl ScanClock {
    /// A clock that has seen no scan.
    pub fn new() -> Self {
        Self::default()
    }

    /// Forgets the fit (after a reconnect: the device may have restarted, and the network path may
    /// differ). The unwrapping goes on, so device µs stay comparable with other readers of the same
    /// clock (a tilt encoder stamping with it) across reconnects.
    pub fn reset(&mut self) {
        self.fit.reset();
    }

    /// Stamps a scan that arrived at `host_receive_ns`.
    pub fn stamp(&mut self, scan: &ScanData, host_receive_ns: u64) -> ScanTiming {
        let tx = self.transmit.unwrap(scan.time_of_transmission_us);
        // The start precedes the transmission by a few ms; take the difference mod 2³² so a wrap in
        // between is harmless.
        let lead = u64::from(
            scan.time_of_transmission_us
                .wrapping_sub(scan.time_since_startup_us),
        );
        let start = if lead < 1 << 31 {
            tx.saturating_sub(lead)
        } else {
            tx
        };
        let mapping = self.fit.add(tx, host_receive_ns);
        let shot_rate = scan.shot_rate_hz();
        let beam_us = if shot_rate > 0.0 {
            1e6 / shot_rate
        } else {
            let step = scan.channels_16bit.first().map(|c| c.step).unwrap_or(0);
            let f = scan.scan_frequency_hz();
            if f > 0.0 {
                f64::from(step) / 10_000.0 / 360.0 / f * 1e6
            } else {
                0.0
            }
        };
        ScanTiming {
            device_start_us: start,
            device_transmit_us: tx,
            host_receive_ns,
            host_start_ns: mapping.host_ns(start).max(0.0).round() as u64,
            beam_interval_ns: beam_us * mapping.rate,
            drift_ppm: mapping.drift_ppm(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unwrap_crosses_the_71_minute_wrap() {
        let mut sut = TickUnwrapper::new();
        assert_eq!(sut.unwrap(u32::MAX - 10), u64::from(u32::MAX - 10));
        assert_eq!(sut.unwrap(5), (1u64 << 32) + 5);
        assert_eq!(
            sut.unwrap(u32::MAX - 2),
            u64::from(u32::MAX - 2),
            "late stamp from before the wrap"
        );
        assert_eq!(sut.unwrap(20_000), (1u64 << 32) + 20_000);
    }

    /// A deterministic jitter source (xorshift) so the test needs no RNG crate.
    fn jitter(state: &mut u64) -> f64 {
        *state ^= *state << 13;
        *state ^= *state >> 7;
        *state ^= *state << 17;
        (*state % 1_000_000) as f64 / 1_000_000.0
    }

    #[test]
    fn fit_follows_drift_under_one_sided_jitter() {
        let drift_ppm = 80.0;
        let mut fit = ClockFit::default();
        let mut rng = 0x1234_5678u64;
        let host_at = |dev_us: u64| 5e9 + dev_us as f64 * 1000.0 * (1.0 + drift_ppm * 1e-6);
        let mut mapping = fit.mapping();
        for i in 0..3000u64 {
            let dev = 4_290_000_000 + i * 20_000;
            // 0.2 ms base latency plus up to 3 ms of one-sided jitter, with a rare 50 ms stall.
            let mut delay = 200_000.0 + 3_000_000.0 * jitter(&mut rng).powi(3);
            if i % 500 == 499 {
                delay += 50e6;
            }
            mapping = fit.add(dev, (host_at(dev) + delay) as u64);
        }
        assert!(
            (mapping.drift_ppm() - drift_ppm).abs() < 5.0,
            "{}",
            mapping.drift_ppm()
        );
        let probe = 4_290_000_000 + 2999 * 20_000;
        let err_ns = mapping.host_ns(probe) - (host_at(probe) + 200_000.0);
        assert!(err_ns.abs() < 100_000.0, "error {err_ns} ns");
    }

    #[test]
    fn first_scan_is_stamped_at_once() {
        let mut sut = ScanClock::new();
        let scan = ScanData {
            time_since_startup_us: u32::MAX - 1000,
            time_of_transmission_us: 2100,
            measurement_frequency: 360,
            ..ScanData::default()
        };
        let t = sut.stamp(&scan, 1_000_000_000);
        assert_eq!(t.device_transmit_us, 2100);
        assert_eq!(
            t.device_start_us, 0,
            "start before a wrap saturates at the first epoch"
        );
        let scan2 = ScanData {
            time_since_startup_us: 3000,
            time_of_transmission_us: 6100,
            measurement_frequency: 360,
            ..ScanData::default()
        };
        let t2 = sut.stamp(&scan2, 1_004_000_000);
        assert_eq!(t2.device_start_us, 3000);
        assert_eq!(t2.host_start_ns, 1_000_000_000 + 900_000);
        assert!((t2.beam_interval_ns - 1e9 / 36_000.0).abs() < 1e-6);
        assert_eq!(t2.beam_ns(36), t2.host_start_ns + 1_000_000);
        // A start "after" the transmission (the lead mod 2³² at half the range or more) is not a
        // lead: the transmission time stands in for the start. Just below half: a lead.
        let t0 = 4_000_000_000u32;
        for (lead, start) in [
            (1u32 << 31, u64::from(t0)),
            ((1 << 31) - 1, u64::from(t0) - ((1 << 31) - 1)),
        ] {
            let mut sut = ScanClock::new();
            let scan = ScanData {
                time_since_startup_us: t0.wrapping_sub(lead),
                time_of_transmission_us: t0,
                ..ScanData::default()
            };
            assert_eq!(sut.stamp(&scan, 1).device_start_us, start, "lead {lead}");
        }
    }
    #[test]
    fn a_wrap_is_a_step_back_of_more_than_half_the_range() {
        let half = u32::MAX / 2;
        // Exactly half back: out of order, not a wrap.
        let mut sut = TickUnwrapper::new();
        sut.unwrap(half + 10);
        assert_eq!(sut.unwrap(10), 10);
        // One more: a wrap.
        let mut sut = TickUnwrapper::new();
        sut.unwrap(half + 11);
        assert_eq!(sut.unwrap(10), (1 << 32) + 10);
        // A step forward of more than half the range before any wrap is just forward.
        let mut sut = TickUnwrapper::new();
        sut.unwrap(10);
        assert_eq!(sut.unwrap(half + 20), u64::from(half + 20));
        // After a wrap, a late stamp exactly half the range ahead is still in this epoch; one more
        // is from the last.
        let mut sut = TickUnwrapper::new();
        sut.unwrap(u32::MAX);
        sut.unwrap(5);
        assert_eq!(sut.unwrap(5 + half), (1 << 32) + u64::from(5 + half));
        let mut sut = TickUnwrapper::new();
        sut.unwrap(u32::MAX);
        sut.unwrap(5);
        assert_eq!(sut.unwrap(6 + half), u64::from(6 + half));
        // A late stamp leaves the last value where it was: the next one is judged against 5.
        assert_eq!(sut.unwrap(7), (1 << 32) + 7);
        // Equal stamps are equal.
        assert_eq!(sut.unwrap(7), (1 << 32) + 7);
    }

    #[test]
    fn reset_forgets_the_epoch() {
        let mut sut = TickUnwrapper::new();
        sut.unwrap(u32::MAX);
        assert_eq!(sut.unwrap(3), (1 << 32) + 3);
        sut.reset();
        assert_eq!(sut.unwrap(2), 2);
        assert_eq!(sut.unwrap(u32::MAX - 1), u64::from(u32::MAX - 1));
    }

    #[test]
    fn the_window_counts_slides_and_resets() {
        let mut fit = ClockFit::new(3);
        assert!(fit.is_empty());
        assert_eq!(fit.len(), 0);
        for i in 0..5u64 {
            fit.add(i * 1_000_000, 7_000 + i * 1_000_000_000);
            assert!(!fit.is_empty());
        }
        assert_eq!(fit.len(), 3, "capacity 3");
        // The oldest went: the offset comes from the three left (all with the same delay).
        let m = fit.mapping();
        assert_eq!(m.reference_us, 4_000_000);
        assert!(
            (m.host_ns(4_000_000) - 4_000_007_000.0).abs() < 1e-3,
            "{m:?}"
        );
        fit.reset();
        assert!(fit.is_empty());
        assert_eq!(fit.mapping().rate, 1000.0);
        assert_eq!(ClockFit::new(0).capacity, 2, "at least 2");
    }

    #[test]
    fn the_rate_needs_a_second_of_spread_and_stays_within_2000_ppm() {
        // Under a second apart: the nominal rate, whatever the samples say.
        let mut fit = ClockFit::new(64);
        fit.add(0, 0);
        let m = fit.add(999_999, 2_000_000_000);
        assert_eq!(m.rate, 1000.0);
        // A second apart, 1 % fast: clamped to 2000 ppm.
        let mut fit = ClockFit::new(64);
        fit.add(0, 0);
        let m = fit.add(1_000_000, 1_010_000_000);
        assert!((m.rate - 1002.0).abs() < 1e-9, "{}", m.rate);
        assert!((m.drift_ppm() - 2000.0).abs() < 1e-6);
        let mut fit = ClockFit::new(64);
        fit.add(0, 1_000_000_000);
        let m = fit.add(1_000_000, 1_990_000_000);
        assert!((m.rate - 998.0).abs() < 1e-9, "{}", m.rate);
        // 100 ppm over a few seconds, no jitter: exact, and the line goes through the samples.
        let mut fit = ClockFit::new(64);
        let mut m = fit.mapping();
        for i in 0..40u64 {
            m = fit.add(i * 100_000, 3_000_000 + i * 100_010_000);
        }
        assert!((m.drift_ppm() - 100.0).abs() < 1e-6, "{}", m.drift_ppm());
        assert!((m.host_ns(0) - 3_000_000.0).abs() < 1.0, "{m:?}");
        assert!((m.host_ns(3_900_000) - (3_000_000.0 + 39.0 * 100_010_000.0)).abs() < 1.0);
    }

    #[test]
    fn the_line_runs_under_the_least_delayed_sample() {
        let mut fit = ClockFit::new(16);
        // 1 ms of delay on all but one, which took 0.1 ms.
        for i in 0..10u64 {
            let delay = if i == 6 { 100_000 } else { 1_000_000 };
            fit.add(i * 20_000, 50_000_000 + i * 20_000_000 + delay);
        }
        let m = fit.mapping();
        assert_eq!(m.rate, 1000.0, "0.2 s of spread keeps the nominal rate");
        assert!((m.host_ns(0) - 50_100_000.0).abs() < 1e-3, "{m:?}");
    }

    #[test]
    fn beams_without_a_shot_rate_are_spaced_by_the_angle_step() {
        let mut sut = ScanClock::new();
        let mut scan = ScanData {
            time_since_startup_us: 1000,
            time_of_transmission_us: 5000,
            measurement_frequency: 0,
            scan_frequency: 5000,
            ..ScanData::default()
        };
        scan.channels_16bit.push(crate::scan::Channel {
            content: crate::scan::ChannelContent::Dist(1),
            scale: 1.0,
            offset: 0.0,
            start_angle: -450_000,
            step: 5000,
            values: vec![0; 541],
        });
        let t = sut.stamp(&scan, 1_000_000_000);
        // 0.5° of 360° at 50 Hz: 27.78 µs a beam.
        assert!(
            (t.beam_interval_ns - 0.5 / 360.0 / 50.0 * 1e9).abs() < 1e-6,
            "{}",
            t.beam_interval_ns
        );
        assert_eq!(t.device_start_us, 1000);
        assert_eq!(t.host_start_ns, 1_000_000_000 - 4_000_000);
        // No shot rate and no frequency: no spacing to be had.
        scan.scan_frequency = 0;
        assert_eq!(sut.stamp(&scan, 1_000_020_000).beam_interval_ns, 0.0);
        // A start stamp "after" the transmission (more than 2³¹ µs ahead, mod 2³²) is not believed.
        let odd = ScanData {
            time_since_startup_us: 9000,
            time_of_transmission_us: 8000,
            measurement_frequency: 360,
            ..ScanData::default()
        };
        let t = sut.stamp(&odd, 1_000_040_000);
        assert_eq!(t.device_start_us, t.device_transmit_us);
    }

    #[test]
    fn a_scan_clock_reset_keeps_the_unwrapping_and_forgets_the_fit() {
        let mut sut = ScanClock::new();
        let scan = |tx: u32| ScanData {
            time_since_startup_us: tx.wrapping_sub(100),
            time_of_transmission_us: tx,
            measurement_frequency: 360,
            ..ScanData::default()
        };
        sut.stamp(&scan(u32::MAX - 50), 1_000_000_000);
        sut.stamp(&scan(1000), 1_000_001_051);
        sut.reset();
        // Still in the second epoch, and stamped from the new sample alone (delay 0 there).
        let t = sut.stamp(&scan(2000), 9_000_000_000);
        assert_eq!(t.device_transmit_us, (1 << 32) + 2000);
        assert_eq!(t.host_start_ns, 9_000_000_000 - 100_000);
    }
    #[test]
    fn the_rate_comes_from_unevenly_spaced_samples_exactly() {
        // Samples bunched towards the end (device µs i² · 10 ms), so their spread is not
        // symmetric about its mean: a slope with a sign wrong anywhere in its sums shows.
        let mut fit = ClockFit::new(64);
        let mut m = fit.mapping();
        for i in 0..40u64 {
            let dev = 7_000_000 + i * i * 10_000;
            let host = 2_000_000_000.0 + (dev - 7_000_000) as f64 * 1000.15;
            m = fit.add(dev, host.round() as u64);
        }
        assert!((m.drift_ppm() - 150.0).abs() < 0.01, "{}", m.drift_ppm());
        assert!(
            (m.host_ns(7_000_000) - 2_000_000_000.0).abs() < 2.0,
            "{m:?}"
        );
        let last = 7_000_000 + 39 * 39 * 10_000;
        assert!((m.host_ns(last) - (2e9 + (last - 7_000_000) as f64 * 1000.15)).abs() < 2.0);
    }
}
