//! Stamped scans into scan lines with a tilt per beam.
//!
//! A scan is held until the tilt is known past its last beam (the encoder block of the next scan,
//! or a UDP encoder datagram stamped later), so each beam's tilt is interpolated, not extrapolated;
//! after three scan periods it goes anyway, flagged. Sweep ids change at tilt reversals (or at the
//! edges of a configured range), and a line whose beams hold a reversal says so.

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
    built: u64,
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
            built: 0,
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
        let sweep_before = self.sweep.sweep_id;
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
        if sweep_id != sweep_before || self.built == 0 {
            flags |= line_flags::SWEEP_START;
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
        self.built += 1;
        self.lost_before = 0;
        Some(header)
    }
}
