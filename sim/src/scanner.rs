//! The tilting scanner: where the lidar is at every beam, what each beam hits, and the scan telegram.
//!
//! Frames: the tilt unit stands at `position` with heading `yaw-deg` (its x axis forward, z up). The
//! tilt axis is the unit's y axis; tilt φ > 0 pitches the lidar's nose **down**. The lidar's optical
//! centre sits at `mount-offset` from the tilt axis, in the tilting frame. Beam angle θ is the device
//! angle minus 90° (device 90° is straight ahead), measured in the lidar's xy plane from x towards y:
//!
//! `origin = position + Rz(yaw)·Ry(φ)·mount_offset`, `direction = Rz(yaw)·Ry(φ)·(cos θ, sin θ, 0)`.
//!
//! Beam i of a scan fires at `start + i / shot rate`, and the tilt keeps moving while the mirror
//! turns, so each beam gets its own φ: the geometry is per beam, not per scan.

use crate::device::DeviceModel;
use crate::rng::Rng;
use crate::scene::{Ground, Raycaster, Scene};
pub use crate::tilt_unit::{BeamModel, ScannerConfig, TiltProfile};
use driver_sick::{Channel, ChannelContent, DeviceTime, Encoder, ScanData, ScanDataConfig};
use glam::{DMat3, DVec2, DVec3};
use serde::{Deserialize, Serialize};

/// A straight drive of the machine carrying the tilt unit: the vehicle frame starts at `start`
/// (z = 0) heading `heading-deg`, waits `start-s`, then drives `distance-m` at `speed-m-s` and stops.
/// The scanner's `position` and `yaw-deg` are then its mount in the vehicle frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case", deny_unknown_fields)]
pub struct VehiclePath {
    /// Start (x, y), m.
    pub start: [f64; 2],
    /// Heading, degrees from +x towards +y.
    pub heading_deg: f64,
    /// Speed, m/s.
    pub speed_m_s: f64,
    /// How far it drives, m.
    pub distance_m: f64,
    /// Sim seconds before it sets off.
    #[serde(default)]
    pub start_s: f64,
}

/// Where the scene's frame lies in the world the localisation reports: the machine's published
/// pose is this transform applied to its pose in the scene (GNSS in UTM or a site grid, whatever
/// the heading). The scene itself, and so every scan, is unchanged.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SiteFrame {
    /// The scene's origin in the world, m.
    pub offset: [f64; 3],
    /// The scene's x axis from the world's, degrees towards +y.
    pub yaw_deg: f64,
}

impl SiteFrame {
    /// A scene-frame point in the world.
    pub fn point(&self, p: DVec3) -> DVec3 {
        glam::DQuat::from_rotation_z(self.yaw_deg.to_radians()) * p + DVec3::from(self.offset)
    }

    /// A scene-frame heading (rad) in the world.
    pub fn heading(&self, yaw: f64) -> f64 {
        yaw + self.yaw_deg.to_radians()
    }

    /// A world point in the scene frame.
    pub fn to_scene(&self, p: DVec3) -> DVec3 {
        glam::DQuat::from_rotation_z(-self.yaw_deg.to_radians()) * (p - DVec3::from(self.offset))
    }
}

impl VehiclePath {
    /// The vehicle's position and heading (rad) at sim time `t`.
    pub fn at(&self, t: f64) -> (DVec3, f64) {
        let yaw = self.heading_deg.to_radians();
        let driven = (self.speed_m_s * (t - self.start_s).max(0.0)).min(self.distance_m);
        let p = DVec2::from(self.start) + DVec2::from_angle(yaw) * driven;
        (p.extend(0.0), yaw)
    }

    /// The sim second it stops.
    pub fn end_s(&self) -> f64 {
        self.start_s + self.distance_m / self.speed_m_s.max(1e-9)
    }

    /// A drive along the scanner's heading from `from_m` to `to_m` before the nearest pile foot
    /// ahead of it (measured from the tilt axis), at `speed`. `None` when no pile lies ahead.
    pub fn approach(
        scene: &Scene,
        scanner: &ScannerConfig,
        from_m: f64,
        to_m: f64,
        speed: f64,
    ) -> Option<Self> {
        let dir = DVec2::from_angle(scanner.yaw_deg.to_radians());
        let o = DVec2::new(scanner.position[0], scanner.position[1]);
        // The foot: the first point along the heading where a pile rises above the ground.
        let mut d = 0.0;
        let foot = loop {
            let p = o + dir * d;
            if scene.pile_height_at(p) - scene.ground.height_at(p) > 1e-6 {
                break d;
            }
            d += 0.01;
            if d > 200.0 {
                return None;
            }
        };
        Some(VehiclePath {
            start: (dir * (foot - from_m)).to_array(),
            heading_deg: scanner.yaw_deg,
            speed_m_s: speed,
            distance_m: from_m - to_m,
            start_s: 0.0,
        })
    }
}

/// The scan settings the device currently uses.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScanSettings {
    /// Scan frequency, 1/100 Hz.
    pub frequency: u32,
    /// Angular resolution, 1/10000°.
    pub resolution: u32,
    /// Output window start, 1/10000°.
    pub start: i32,
    /// Output window stop, 1/10000°.
    pub stop: i32,
    /// What each scan carries.
    pub content: ScanDataConfig,
}

impl ScanSettings {
    /// The device's power-on settings.
    pub fn defaults(model: &DeviceModel) -> Self {
        ScanSettings {
            frequency: model.default_mode.0,
            resolution: model.default_mode.1,
            start: model.output_range.0,
            stop: model.output_range.1,
            content: ScanDataConfig {
                remission: model.rssi_default,
                resolution: u8::from(model.rssi_16bit_only),
                ..ScanDataConfig::default()
            },
        }
    }

    /// Angle of the first beam sent, 1/10000°: a device fires on a fixed grid from the start of its
    /// field of view, and the output window takes the beam nearest its start. (An LMS111 reports
    /// its window as −44.9997°, yet its scans start at −45°.)
    pub fn first_beam(&self, fov_start: i32) -> i32 {
        let res = f64::from(self.resolution.max(1));
        let k = (f64::from(self.start - fov_start) / res).round().max(0.0);
        fov_start + (k * res).round() as i32
    }

    /// Beams per scan.
    pub fn beam_count(&self) -> usize {
        ((f64::from(self.stop - self.start) / f64::from(self.resolution)).round() as usize) + 1
    }

    /// The exact step in degrees (1667 means 1/6°).
    pub fn step_deg(&self) -> f64 {
        let n = self.beam_count();
        if n < 2 {
            return f64::from(self.resolution) / 1e4;
        }
        f64::from(self.stop - self.start) / 1e4 / (n - 1) as f64
    }

    /// Shots per second over a full turn.
    pub fn shot_rate_hz(&self) -> f64 {
        360.0 / (f64::from(self.resolution) / 1e4) * f64::from(self.frequency) / 100.0
    }

    /// Seconds per scan.
    pub fn period_s(&self) -> f64 {
        100.0 / f64::from(self.frequency)
    }
}

/// Per-beam truth, for tests and evaluation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BeamTruth {
    /// Tilt when the beam fired, rad.
    pub tilt: f64,
    /// Beam angle, rad (0 = straight ahead).
    pub theta: f64,
    /// True range to the first surface, m (None: no surface within range).
    pub range: Option<f64>,
}

/// Everything that changes from scan to scan.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct ScanStamp {
    /// Scan counter.
    pub scan_counter: u16,
    /// Telegram counter.
    pub telegram_counter: u16,
    /// Device µs at the zero index.
    pub start_us: u32,
    /// Device µs at transmission.
    pub transmit_us: u32,
}

/// Generates scans of a scene.
#[derive(Debug, Clone)]
pub struct ScanGenerator {
    /// The device.
    pub model: DeviceModel,
    /// The scanner.
    pub scanner: ScannerConfig,
    /// The machine's drive, if it moves (the scanner is then mounted on it).
    pub path: Option<VehiclePath>,
    /// A machine another process drives: its published track, and the CLOCK_MONOTONIC ns of sim
    /// second 0. Takes the place of `path`.
    pub follow: Option<(crate::follow::PoseTrack, u64)>,
    ground: Ground,
    raycaster: Raycaster,
    rng: Rng,
    /// Dropouts, dust and mixed pixels draw from their own stream, so turning one on leaves
    /// every other beam's range noise as it was (a clean and an effected run differ only by it).
    effects: Rng,
}

impl ScanGenerator {
    /// A generator for a scene, deterministic for a seed.
    pub fn new(model: DeviceModel, scene: &Scene, scanner: ScannerConfig, seed: u64) -> Self {
        ScanGenerator {
            model,
            scanner,
            path: None,
            follow: None,
            ground: scene.ground,
            raycaster: Raycaster::new(scene),
            rng: Rng::new(seed),
            effects: Rng::new(seed ^ 0x005E_EDEF_FEC7_u64),
        }
    }

    /// A bucket takes a bite out of the piles (at `s.at_s`).
    pub fn add_scoop(&mut self, s: &crate::scene::Scoop) {
        self.raycaster.add_scoop(s);
    }

    /// Origin and direction of a beam in the world at sim time `t` (the vehicle's pose applied).
    pub fn beam_at(&self, theta: f64, tilt: f64, t: f64) -> (DVec3, DVec3) {
        let (o, d) = self.scanner.beam(theta, tilt);
        let pose = match (&self.follow, &self.path) {
            (Some((track, origin_ns)), _) => {
                track.at(origin_ns.saturating_add((t.max(0.0) * 1e9) as u64))
            }
            (None, Some(path)) => Some(path.at(t)),
            (None, None) => None,
        };
        match pose {
            None => (o, d),
            Some((p, yaw)) => {
                let r = DMat3::from_rotation_z(yaw);
                (p + r * o, r * d)
            }
        }
    }

    /// The scan whose first beam fires at sim time `t_start` s, and each beam's truth.
    pub fn scan(
        &mut self,
        t_start: f64,
        settings: &ScanSettings,
        stamp: ScanStamp,
    ) -> (ScanData, Vec<BeamTruth>) {
        let n = settings.beam_count();
        let step = settings.step_deg();
        let dt = 1.0 / settings.shot_rate_hz();
        let cos_limit = self.scanner.grazing_limit_deg.to_radians().cos();
        let mut truth = Vec::with_capacity(n);
        let mut ranges = Vec::with_capacity(n);
        let mut rssi = Vec::with_capacity(n);
        // The second echo of each beam (range, strength); 0 when there is none.
        let mut second: Vec<(f64, f64)> = Vec::with_capacity(n);
        // What each beam hit: a silhouette is where neighbouring beams hit different things.
        let mut surfaces = Vec::with_capacity(n);
        for i in 0..n {
            let t = t_start + i as f64 * dt;
            let tilt = self.scanner.tilt_at(t);
            let first = settings.first_beam(self.model.fov.0);
            let theta = (f64::from(first) / 1e4 + i as f64 * step - 90.0).to_radians();
            let (o, d) = self.beam_at(theta, tilt, t);
            let hit = self
                .raycaster
                .cast(o, d, self.scanner.max_range_m, &self.ground, t);
            truth.push(BeamTruth {
                tilt,
                theta,
                range: hit.map(|h| h.t),
            });
            surfaces.push(hit.map(|h| h.what));
            let beams = self.scanner.beams;
            let measured = hit.and_then(|h| {
                let cos_inc = h.normal.dot(-d).abs();
                if cos_inc < cos_limit {
                    return None; // grazing incidence: no echo comes back
                }
                if beams.dropout > 0.0 && self.effects.uniform() < beams.dropout {
                    return None; // wet or dark material: nothing comes back
                }
                let sigma = beams.sigma(self.scanner.noise_m, h.t, cos_inc);
                let r = h.t + self.rng.gaussian() * sigma;
                Some((r, cos_inc))
            });
            let mut dust = None;
            if beams.dust > 0.0 && self.effects.uniform() < beams.dust {
                // A grain or drop anywhere from half a metre out to the surface (or the range).
                let far = hit.map_or(self.scanner.max_range_m, |h| h.t);
                if far > 0.6 {
                    dust = Some(0.5 + self.effects.uniform() * (far - 0.55));
                }
            }
            match measured {
                Some((r, cos_inc)) if r > 0.05 => {
                    let strength =
                        (cos_inc * (1.0 - r / (self.scanner.max_range_m * 1.5))).clamp(0.0, 1.0);
                    match dust {
                        // The dust is the first echo, the surface the second.
                        Some(dr) if dr < r => {
                            ranges.push(dr);
                            rssi.push(strength * beams.dust_rssi);
                            second.push((r, strength));
                        }
                        _ => {
                            ranges.push(r);
                            rssi.push(strength);
                            second.push((0.0, 0.0));
                        }
                    }
                }
                _ => {
                    // Nothing came back from a surface; a dust grain may have echoed alone.
                    let (dr, strength) = dust.map_or((0.0, 0.0), |dr| (dr, 0.2 * beams.dust_rssi));
                    ranges.push(dr);
                    rssi.push(strength);
                    second.push((0.0, 0.0));
                }
            }
        }
        if self.scanner.mixed_pixel_probability > 0.0 {
            for i in 0..n.saturating_sub(1) {
                let (a, b) = (ranges[i], ranges[i + 1]);
                // A silhouette: the two beams hit different things (a pile and the ground behind
                // it), not one surface whose range changes fast (the ground near the horizon).
                if a > 0.0
                    && b > 0.0
                    && (a - b).abs() > 0.3
                    && surfaces[i] != surfaces[i + 1]
                    && self.effects.uniform() < self.scanner.mixed_pixel_probability
                {
                    // Anywhere between the two surfaces, as the spot's energy splits.
                    let f = self.effects.uniform();
                    ranges[i] = a + (b - a) * f;
                }
            }
        }
        (
            self.telegram(settings, stamp, t_start, &ranges, &rssi, &second),
            truth,
        )
    }

    fn telegram(
        &self,
        settings: &ScanSettings,
        stamp: ScanStamp,
        t_start: f64,
        ranges: &[f64],
        rssi: &[f64],
        second: &[(f64, f64)],
    ) -> ScanData {
        let m = &self.model;
        let c = &settings.content;
        let to_mm = |r: f64| {
            if r <= 0.0 {
                0
            } else {
                (r * 1000.0).round().clamp(1.0, 65535.0) as u16
            }
        };
        let echoes: Vec<u8> = (0..m.max_echoes)
            .filter(|e| c.data_channel[0] & (1 << e) != 0)
            .map(|e| e + 1)
            .collect();
        let echoes = if echoes.is_empty() { vec![1] } else { echoes };
        let header = |content: ChannelContent| {
            (
                content,
                1.0f32,
                0.0f32,
                settings.first_beam(m.fov.0),
                settings.resolution as u16,
            )
        };
        let mut channels_16bit = Vec::new();
        let mut channels_8bit = Vec::new();
        for &e in &echoes {
            let (content, scale, offset, start_angle, step) = header(ChannelContent::Dist(e));
            // The first echo; the second is the surface behind a dust echo; nothing behind that.
            let values = match e {
                1 => ranges.iter().map(|&r| to_mm(r)).collect(),
                2 => second.iter().map(|&(r, _)| to_mm(r)).collect(),
                _ => vec![0; ranges.len()],
            };
            channels_16bit.push(Channel {
                content,
                scale,
                offset,
                start_angle,
                step,
                values,
            });
        }
        if c.remission {
            let sixteen = m.rssi_16bit_only || (!m.rssi_8bit_only && c.resolution == 1);
            for &e in &echoes {
                let (content, scale, offset, start_angle, step) = header(ChannelContent::Rssi(e));
                if sixteen {
                    let values = (0..rssi.len())
                        .map(|i| match e {
                            1 => (rssi[i] * 60000.0) as u16,
                            2 => (second[i].1 * 60000.0) as u16,
                            _ => 0,
                        })
                        .collect();
                    channels_16bit.push(Channel {
                        content,
                        scale,
                        offset,
                        start_angle,
                        step,
                        values,
                    });
                } else {
                    let values = (0..rssi.len())
                        .map(|i| match e {
                            1 => (rssi[i] * 254.0) as u8,
                            2 => (second[i].1 * 254.0) as u8,
                            _ => 0,
                        })
                        .collect();
                    channels_8bit.push(Channel {
                        content,
                        scale,
                        offset,
                        start_angle,
                        step,
                        values,
                    });
                }
            }
        }
        let encoders = if c.encoder_enabled() && m.has_encoder {
            let tilt = self.scanner.tilt_at(t_start);
            let speed = (self.scanner.tilt_rate_at(t_start).abs() * self.scanner.ticks_per_rad)
                .min(65535.0) as u16;
            vec![Encoder {
                position: self.scanner.ticks_for(tilt),
                speed,
            }]
        } else {
            Vec::new()
        };
        let timestamp = c.time.then(|| {
            // The device RTC was never set: 1970-01-01 plus the time since power-up.
            let s = u64::from(stamp.start_us) / 1_000_000;
            DeviceTime {
                year: 1970,
                month: 1,
                day: 1,
                hour: (s / 3600 % 24) as u8,
                minute: (s / 60 % 60) as u8,
                second: (s % 60) as u8,
                microsecond: stamp.start_us % 1_000_000,
            }
        });
        ScanData {
            version: m.telegram_version,
            device_number: 1,
            serial: m.serial,
            device_status: m.device_status,
            telegram_counter: stamp.telegram_counter,
            scan_counter: stamp.scan_counter,
            time_since_startup_us: stamp.start_us,
            time_of_transmission_us: stamp.transmit_us,
            input_status: [0, 0],
            output_status: [0, 0],
            layer_angle: 0,
            scan_frequency: settings.frequency,
            measurement_frequency: (settings.shot_rate_hz() / 100.0).round() as u32,
            encoders,
            channels_16bit,
            channels_8bit,
            position: None,
            device_name: c.device_name.then(|| m.ident.0.as_bytes().to_vec()),
            comment: c.comment.then(|| b"pilepose sick-sim".to_vec()),
            timestamp,
            event: None,
            event_flag_present: true,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::device::{DeviceKind, DeviceModel};

    #[test]
    fn triangular_tilt_reverses_at_the_limits() {
        let s = ScannerConfig::default();
        assert!((s.tilt_at(0.0) - (-10f64).to_radians()).abs() < 1e-12);
        assert!((s.tilt_at(s.half_period_s()) - 30f64.to_radians()).abs() < 1e-12);
        assert!((s.tilt_at(2.0 * s.half_period_s()) - (-10f64).to_radians()).abs() < 1e-12);
        assert!((s.tilt_rate_at(0.5) - 20f64.to_radians()).abs() < 1e-6);
    }

    #[test]
    fn encoder_ticks_round_trip_to_one_tick() {
        let s = ScannerConfig {
            encoder_direction: -1,
            encoder_offset_ticks: 5,
            ..ScannerConfig::default()
        };
        for deg in [-10.0f64, -0.01, 0.0, 12.345, 30.0] {
            let t = deg.to_radians();
            let back = s.tilt_for(s.ticks_for(t));
            assert!((back - t).abs() <= 0.5 / s.ticks_per_rad + 1e-12, "{deg}");
        }
        // Counting backwards past zero wraps the u32.
        assert_eq!(
            s.ticks_for(10f64.to_radians()),
            (5i64 - (10f64.to_radians() * s.ticks_per_rad).round() as i64) as u32
        );
    }

    #[test]
    fn lms111_scan_has_the_real_shape() {
        let model = DeviceModel::new(DeviceKind::Lms111);
        let scene = Scene::builtin("twin-cones").unwrap();
        let settings = ScanSettings::defaults(&model);
        let scanner = ScannerConfig::default();
        // A quarter of the way up the sweep: tilt 10°, nose down, beams ahead meet the ground.
        let t = scanner.half_period_s() / 2.0;
        let mut g = ScanGenerator::new(model, &scene, scanner, 1);
        let (scan, truth) = g.scan(t, &settings, ScanStamp::default());
        assert_eq!(scan.beam_count(), 541);
        assert_eq!(scan.measurement_frequency, 360);
        assert_eq!(truth.len(), 541);
        let d = scan.dist1().unwrap();
        // As the real LMS111's scans say (its LMPoutputRange answer says −449 997).
        assert_eq!(d.start_angle, -450_000);
        assert!(d.values.iter().filter(|&&v| v > 0).count() > 200);
        // Straight ahead (beam 270): ground at 3 m / sin(10°) ≈ 17.3 m, or the pile in front of it.
        let ahead = truth[270].range.unwrap();
        assert!(ahead > 5.0 && ahead < 17.5, "{ahead}");
        assert!((f64::from(d.values[270]) / 1000.0 - ahead).abs() < 0.06);
    }
}
