//! Stamped scans into scan lines with a tilt per beam.
//!
//! A scan is held until the tilt is known past its last beam (the encoder block of the next scan,
//! or a UDP encoder datagram stamped later), so each beam's tilt is interpolated, not extrapolated;
//! after three scan periods it goes anyway, flagged. Sweep ids change at tilt reversals (or at the
//! edges of a configured range), and a line whose beams hold a reversal says so; so does the line
//! before a reversal that the next line's first beam counts (the tilt is known there already).

use crate::tilt::{SweepDetector, TickScale, TiltTrack};
use driver_sick::session::StampedScan;
use driver_sick::{ChannelContent, ScanOrder};
use pilepose_config::{Tilt, TiltSource};
use shm_types::{Beam, ScanLineHeader, line_flags};
use std::collections::VecDeque;
use std::time::{Duration, Instant};

struct Pending {
    scan: StampedScan,
    arrived: Instant,
    after_reconnect: bool,
}

/// Scans in, lines out. See the [module docs](self).
pub struct Assembler {
    tilt: Tilt,
    scale: TickScale,
    track: TiltTrack,
    sweep: SweepDetector,
    pending: VecDeque<Pending>,
    /// The sweep of the last line built.
    last_sweep: Option<u64>,
    lost_before: u32,
    reconnected: bool,
    tilts: Vec<f64>,
}

impl Assembler {
    /// An assembler for the `[tilt]` settings.
    pub fn new(tilt: &Tilt) -> Self {
        Assembler {
            tilt: tilt.clone(),
            scale: TickScale::from_config(tilt),
            track: TiltTrack::new(4096),
            sweep: SweepDetector::new(tilt),
            pending: VecDeque::new(),
            last_sweep: None,
            lost_before: 0,
            reconnected: false,
            tilts: Vec::new(),
        }
    }

    /// Encoder ticks → radians, as configured.
    pub fn scale(&self) -> TickScale {
        self.scale
    }

    /// The sweep the tilt is in now.
    pub fn sweep_id(&self) -> u64 {
        self.sweep.sweep_id
    }

    /// Scans waiting for their tilt.
    pub fn pending(&self) -> usize {
        self.pending.len()
    }

    /// A tilt sample (device µs, radians) from a UDP encoder.
    pub fn push_tilt(&mut self, device_us: u64, angle: f64) {
        self.track.push(device_us, angle);
    }

    /// The next scan comes after a reconnect.
    pub fn reconnected(&mut self) {
        self.reconnected = true;
    }

    /// A scan from the session, arrived at `now`. With the scan's own encoder as the tilt source,
    /// its reading joins the track; that angle is returned.
    pub fn push_scan(&mut self, scan: StampedScan, now: Instant) -> Option<f64> {
        if let ScanOrder::Gap { lost } = scan.order {
            self.lost_before += u32::from(lost);
        }
        let angle = match (self.tilt.source, scan.scan.encoders.first()) {
            (TiltSource::SickEncoder, Some(enc)) => {
                let a = self.scale.angle(enc.position);
                self.track.push(scan.timing.device_start_us, a);
                Some(a)
            }
            _ => None,
        };
        let after_reconnect = std::mem::take(&mut self.reconnected);
        self.pending.push_back(Pending {
            scan,
            arrived: now,
            after_reconnect,
        });
        angle
    }

    /// Whether a pending scan can go: the tilt is known past its last beam, or it waited too long.
    fn ready(&self, p: &Pending, now: Instant) -> bool {
        if self.tilt.source == TiltSource::None {
            return true;
        }
        let s = &p.scan;
        let n = s.scan.beam_count() as f64;
        let last_us = s.timing.device_start_us + (n * 1e6 / s.scan.shot_rate_hz().max(1.0)) as u64;
        let period = 1.0 / s.scan.scan_frequency_hz().max(1.0);
        let waited = now.saturating_duration_since(p.arrived);
        self.track.newest_us().is_some_and(|t| t >= last_us)
            || waited > Duration::from_secs_f64(3.0 * period + 0.05)
    }

    /// The next line that is ready (every pending one with `force`), its beams in `beams`
    /// (beam-major, all echoes of beam 0 first). `sequence` and `published_ns` are the
    /// publisher's to fill in.
    pub fn next_line(
        &mut self,
        now: Instant,
        force: bool,
        beams: &mut Vec<Beam>,
    ) -> Option<ScanLineHeader> {
        loop {
            let p = self.pending.front()?;
            if !force && !self.ready(p, now) {
                return None;
            }
            let p = self.pending.pop_front()?;
            if let Some(h) = self.build(&p, beams) {
                return Some(h);
            }
            // A scan without distances makes no line; try the next.
        }
    }

    /// Whether the next line's first beam starts a new sweep, as far as the tilt is known there
    /// (never by extrapolation). A reversal that falls between two lines is found at the next
    /// line's first beam, and the tilt already reaches it (a line waits for a sample past its
    /// last beam): this line then ends its sweep, and a scorer need not wait a line more to know.
    /// The next line starts where the next scan waiting does, else one period on.
    fn sweep_ends_before(&self, one_period_on_us: u64) -> bool {
        let next_us = self
            .pending
            .front()
            .map_or(one_period_on_us, |p| p.scan.timing.device_start_us);
        if self.track.newest_us().is_none_or(|t| t < next_us) {
            return false;
        }
        self.track
            .at(next_us)
            .is_some_and(|a| !a.extrapolated && self.sweep.clone().feed(a.angle))
    }

    fn build(&mut self, p: &Pending, beams: &mut Vec<Beam>) -> Option<ScanLineHeader> {
        let s = &p.scan.scan;
        let t = &p.scan.timing;
        let dists: Vec<_> = s
            .channels_16bit
            .iter()
            .filter(|c| matches!(c.content, ChannelContent::Dist(_)))
            .collect();
        let first = dists.first()?;
        let n = first.values.len();
        let echoes = dists.len();
        let beam_us = 1e6 / s.shot_rate_hz().max(1.0);
        let fixed = self.tilt.fixed_deg.to_radians();
        let mut flags = 0u32;
        self.tilts.clear();
        let mut line_sweep = None;
        for i in 0..n {
            let us = t.device_start_us + (i as f64 * beam_us) as u64;
            let angle = match self.tilt.source {
                TiltSource::None => {
                    flags |= line_flags::TILT_FIXED;
                    fixed
                }
                _ => match self.track.at(us) {
                    Some(a) => {
                        if a.extrapolated {
                            flags |= line_flags::TILT_EXTRAPOLATED;
                        }
                        a.angle
                    }
                    None => {
                        flags |= line_flags::TILT_EXTRAPOLATED;
                        fixed
                    }
                },
            };
            if self.sweep.feed(angle) && i > 0 {
                flags |= line_flags::TILT_REVERSAL;
            }
            if i == 0 {
                line_sweep = Some(self.sweep.sweep_id);
            }
            self.tilts.push(angle);
        }
        let sweep_id = line_sweep.unwrap_or(self.sweep.sweep_id);
        // Against the line before, not the tilt before this line: after a reversal inside a
        // line, the next line is the first of the new sweep though its beams turned nothing.
        if self.last_sweep != Some(sweep_id) {
            flags |= line_flags::SWEEP_START;
        }
        self.last_sweep = Some(sweep_id);
        let period_us = (1e6 / s.scan_frequency_hz().max(1.0)) as u64;
        if flags & line_flags::TILT_REVERSAL == 0
            && self.tilt.source != TiltSource::None
            && self.sweep_ends_before(t.device_start_us + period_us)
        {
            flags |= line_flags::SWEEP_END;
        }
        if self.lost_before > 0 {
            flags |= line_flags::GAP_BEFORE;
        }
        if p.after_reconnect {
            flags |= line_flags::AFTER_RECONNECT;
        }
        if p.scan.order == ScanOrder::Restart {
            flags |= line_flags::DEVICE_RESTART;
        }
        let rssi = |echo: u8| {
            s.channels_16bit
                .iter()
                .find(|c| c.content == ChannelContent::Rssi(echo))
                .map(|c| c.values.clone())
                .or_else(|| {
                    s.channels_8bit
                        .iter()
                        .find(|c| c.content == ChannelContent::Rssi(echo))
                        .map(|c| c.values.iter().map(|&v| u16::from(v)).collect())
                })
        };
        let rssis: Vec<Option<Vec<u16>>> = dists
            .iter()
            .map(|d| match d.content {
                ChannelContent::Dist(e) => rssi(e),
                _ => None,
            })
            .collect();
        beams.clear();
        beams.reserve(n * echoes);
        for i in 0..n {
            for (e, d) in dists.iter().enumerate() {
                let raw = d.values.get(i).copied().unwrap_or(0);
                let range_m = if raw == 0 {
                    0.0
                } else {
                    (f32::from(raw) * d.scale + d.offset) / 1000.0
                };
                beams.push(Beam {
                    range_m,
                    tilt_rad: self.tilts[i] as f32,
                    rssi: rssis[e]
                        .as_ref()
                        .and_then(|r| r.get(i).copied())
                        .unwrap_or(0),
                    echo: e as u8,
                    reserved: 0,
                });
            }
        }
        let header = ScanLineHeader {
            first_beam_ns: t.host_start_ns,
            beam_interval_ns: t.beam_interval_ns,
            received_ns: t.host_receive_ns,
            published_ns: 0,
            device_start_us: t.device_start_us,
            device_transmit_us: t.device_transmit_us,
            sweep_id,
            sequence: 0,
            serial: s.serial,
            scan_counter: s.scan_counter,
            telegram_counter: s.telegram_counter,
            start_angle_rad: (first.start_angle_deg() - 90.0).to_radians() as f32,
            step_rad: first.step_deg().to_radians() as f32,
            beam_count: n as u32,
            echo_count: echoes as u32,
            tilt_first_rad: self.tilts.first().copied().unwrap_or(0.0) as f32,
            tilt_last_rad: self.tilts.last().copied().unwrap_or(0.0) as f32,
            scans_lost_before: self.lost_before,
            flags,
            scan_frequency_hz: s.scan_frequency_hz() as f32,
            reserved: 0,
        };
        self.lost_before = 0;
        Some(header)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use driver_sick::{Channel, ChannelContent, Dialect, Encoder, ScanData};

    const TICKS_PER_RAD: f64 = 1e6;

    /// Scan `k` of an LMS at 50 Hz: 100 beams over its first 10 ms, the encoder at its start
    /// reading `tilt_deg`.
    fn scan(k: u64, tilt_deg: f64) -> StampedScan {
        let start_us = 1_000_000 + k * 20_000;
        let ticks = (tilt_deg.to_radians() * TICKS_PER_RAD).round() as i64;
        StampedScan {
            scan: ScanData {
                scan_counter: k as u16,
                scan_frequency: 5000,
                measurement_frequency: 100, // × 100 Hz: 10 kHz, a beam every 0.1 ms
                encoders: vec![Encoder {
                    position: ticks as u32,
                    speed: 0,
                }],
                channels_16bit: vec![Channel {
                    content: ChannelContent::Dist(1),
                    scale: 1.0,
                    offset: 0.0,
                    start_angle: 450_000,
                    step: 10_000,
                    values: vec![5000; 100],
                }],
                ..ScanData::default()
            },
            timing: driver_sick::ScanTiming {
                device_start_us: start_us,
                device_transmit_us: start_us + 12_000,
                host_receive_ns: (start_us + 13_000) * 1000,
                host_start_ns: start_us * 1000,
                beam_interval_ns: 100_000.0,
                drift_ppm: 0.0,
            },
            order: ScanOrder::Next,
            dialect: Dialect::B,
        }
    }

    /// The lines of a tilt rising 1° a scan to 5° at scan 5, then falling 1° a scan, with the
    /// reversal counted `hysteresis_deg` back from the top.
    fn lines(hysteresis_deg: f64) -> Vec<ScanLineHeader> {
        let tilt = Tilt {
            ticks_per_rad: TICKS_PER_RAD,
            reversal_hysteresis_deg: hysteresis_deg,
            ..Tilt::default()
        };
        let mut a = Assembler::new(&tilt);
        let now = Instant::now();
        let mut out = Vec::new();
        let mut beams = Vec::new();
        for k in 0..10u64 {
            let deg = if k <= 5 { k as f64 } else { 10.0 - k as f64 };
            a.push_scan(scan(k, deg), now);
            while let Some(h) = a.next_line(now, false, &mut beams) {
                out.push(h);
            }
        }
        out
    }

    fn with(lines: &[ScanLineHeader], flag: u32) -> Vec<u16> {
        lines
            .iter()
            .filter(|h| h.flags & flag != 0)
            .map(|h| h.scan_counter)
            .collect()
    }

    #[test]
    fn a_reversal_between_two_lines_ends_the_sweep_on_the_first_of_them() {
        // Within line 5 the tilt falls 0.5° (towards scan 6's 4°): with 0.7° of hysteresis the
        // reversal is counted at line 6's first beam, between the lines. Line 5 says it ends
        // its sweep, as soon as it goes out.
        let l = lines(0.7);
        assert_eq!(l.len(), 9, "the last scan waits for a tilt past it");
        assert_eq!(with(&l, line_flags::SWEEP_END), [5]);
        assert!(with(&l, line_flags::TILT_REVERSAL).is_empty());
        assert_eq!(with(&l, line_flags::SWEEP_START), [0, 6]);
        assert_eq!(
            (l[5].sweep_id, l[6].sweep_id),
            (l[0].sweep_id, l[0].sweep_id + 1)
        );
        // With 0.2° the reversal falls inside line 5 (0.2° back at its 40th beam): that line
        // holds it, and no line needs the other flag.
        let l = lines(0.2);
        assert_eq!(with(&l, line_flags::TILT_REVERSAL), [5]);
        assert!(with(&l, line_flags::SWEEP_END).is_empty());
        assert_eq!(with(&l, line_flags::SWEEP_START), [0, 6]);
        // Either way the scorer ends the sweep at line 5.
        for h in [&lines(0.7)[5], &lines(0.2)[5]] {
            assert!(crate::feed::line_meta(h).ends_sweep);
        }
    }
}
