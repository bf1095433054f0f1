//! One simulated sweep through the daemon's own code: sick-sim's scan generator → the CoLa B
//! telegram bytes → the driver's frame decoder, telegram decoder, scan tracker and clock → the
//! assembly (encoder tilt per beam, sweep cut) → the live scorer. Only the TCP socket and
//! iceoryx2 are left out; the clouds the experiments score are the ones the daemon would.

use crate::sim::device::DeviceModel;
use crate::sim::pose_error::{PoseCorruptor, PoseErrors};
use crate::sim::scanner::{ScanGenerator, ScanSettings, ScanStamp, ScannerConfig, VehiclePath};
use crate::sim::scene::Scene;
use assembly::line::Assembler;
use driver_sick::session::StampedScan;
use driver_sick::tracker::{ScanOrder, ScanTracker, fingerprint};
use driver_sick::{Body, Dialect, FrameDecoder, ScanClock, Telegram};
use glam::DQuat;
use pilepose_config::{SweepMode, Tilt, TiltSource};
use scorer::geometry::{MountParams, Rigid, StampedPose};
use scorer::incremental::{Scorer, SweepOutput};
use scorer::params::Params;
use std::time::{Duration, Instant};

/// What one simulated scan of the experiments is.
#[derive(Debug, Clone)]
pub struct Shot {
    /// The device.
    pub model: DeviceModel,
    /// The world.
    pub scene: Scene,
    /// The tilt unit: where it stands, how fast it nods, its noise.
    pub scanner: ScannerConfig,
    /// Noise seed.
    pub seed: u64,
    /// Scan frequency (1/100 Hz) and angular resolution (1/10 000°), if not the device's default.
    pub mode: Option<(u32, u32)>,
    /// Echoes asked for (`LMDscandatacfg` output channels 1…n) and remission with them, as a
    /// site with dust configures its device; 1: the first echo only, no remission.
    pub echoes: u8,
}

/// The device every scan of a run uses, and its mode.
#[derive(Debug, Clone)]
pub struct Setup {
    /// The device.
    pub model: DeviceModel,
    /// Scan frequency (1/100 Hz) and resolution (1/10 000°), if not the device's default.
    pub mode: Option<(u32, u32)>,
}

impl Default for Setup {
    fn default() -> Self {
        Setup {
            model: DeviceModel::parse("lms111").unwrap_or_else(|| unreachable!()),
            mode: None,
        }
    }
}

impl Setup {
    /// `lms111|lms511|tim781`, optionally at a resolution (degrees) and frequency (Hz) it allows.
    pub fn parse(
        device: &str,
        resolution_deg: Option<f64>,
        frequency_hz: Option<f64>,
    ) -> Result<Self, String> {
        let model = DeviceModel::parse(device)
            .ok_or_else(|| format!("--device {device:?} is not lms111, lms511 or tim781"))?;
        let mode = match (resolution_deg, frequency_hz) {
            (None, None) => None,
            (r, f) => {
                let res = r.map_or(model.default_mode.1, |d| (d * 1e4).round() as u32);
                let freq = f.map_or(model.default_mode.0, |h| (h * 100.0).round() as u32);
                if !model.modes.contains(&(freq, res)) {
                    let known: Vec<String> = model
                        .modes
                        .iter()
                        .map(|m| format!("{} Hz/{}°", f64::from(m.0) / 100.0, f64::from(m.1) / 1e4))
                        .collect();
                    return Err(format!(
                        "{device} has no such mode; it has {}",
                        known.join(", ")
                    ));
                }
                Some((freq, res))
            }
        };
        Ok(Setup { model, mode })
    }

    /// A scan of `scene` by `scanner` with this device.
    pub fn shot(&self, scene: &Scene, scanner: ScannerConfig, seed: u64) -> Shot {
        Shot {
            model: self.model.clone(),
            scene: scene.clone(),
            scanner,
            seed,
            mode: self.mode,
            echoes: 1,
        }
    }

    /// How a report names it.
    pub fn describe(&self) -> String {
        let (f, r) = self.mode.unwrap_or(self.model.default_mode);
        format!(
            "{} at {} Hz, {}°",
            self.model.ident.0,
            f64::from(f) / 100.0,
            f64::from(r) / 1e4
        )
    }
}

/// The `[tilt]` settings that read this scanner's encoder.
pub fn tilt_config(s: &ScannerConfig) -> Tilt {
    Tilt {
        source: TiltSource::SickEncoder,
        ticks_per_rad: s.ticks_per_rad,
        offset_ticks: s.encoder_offset_ticks,
        direction: s.encoder_direction,
        sweep: SweepMode::Reversal,
        ..Tilt::default()
    }
}

/// The `[mount]` that places this scanner.
pub fn mount_config(s: &ScannerConfig) -> MountParams {
    MountParams {
        tilt_axis_position: s.position,
        tilt_axis_rpy_deg: [0.0, 0.0, s.yaw_deg],
        tilt_axis_quaternion: None,
        lidar_position: s.mount_offset,
        lidar_rpy_deg: [0.0; 3],
    }
}

/// Scans one sweep (the tilt from its lower limit to its upper) and scores it. The host clock is
/// the simulation's (sim seconds as ns, plus a fixed 0.2 ms of transport), so the stamps are exact.
pub fn sweep(shot: &Shot, params: &Params) -> Result<SweepOutput, String> {
    let half = shot.scanner.half_period_s();
    if !half.is_finite() {
        return Err("the scanner does not nod (sweep speed 0)".into());
    }
    let mut first = None;
    run(shot, params, None, half, |o, _| {
        if first.is_none() {
            first = Some(o);
        }
        false
    })?;
    first.ok_or_else(|| "no sweep was scored".to_owned())
}

/// A machine driving `path` with the scanner on it, its localisation publishing the truth
/// corrupted by `errors` (50 poses a second, seeded by the shot's seed): every sweep scored until
/// the drive has ended and one more sweep has passed.
pub fn drive(
    shot: &Shot,
    path: &VehiclePath,
    errors: &PoseErrors,
    params: &Params,
) -> Result<Vec<SweepOutput>, String> {
    let half = shot.scanner.half_period_s();
    if !half.is_finite() {
        return Err("the scanner does not nod (sweep speed 0)".into());
    }
    errors.validate()?;
    let mut outs = Vec::new();
    let until = path.end_s() + 2.0 * half;
    run(shot, params, Some((path, errors)), until, |o, _| {
        outs.push(o);
        false
    })?;
    Ok(outs)
}

/// Poses a second the simulated localisation publishes.
const POSE_RATE_HZ: f64 = 50.0;

/// The chain over `duration_s` of sim time; `each` takes every scored sweep and the sim time of
/// the newest scan when it came out, s (true: stop).
fn run(
    shot: &Shot,
    params: &Params,
    moving: Option<(&VehiclePath, &PoseErrors)>,
    duration_s: f64,
    mut each: impl FnMut(SweepOutput, f64) -> bool,
) -> Result<(), String> {
    let mut settings = ScanSettings::defaults(&shot.model);
    if let Some((frequency, resolution)) = shot.mode {
        if !shot.model.modes.contains(&(frequency, resolution)) {
            return Err(format!(
                "{} has no mode {} Hz at {}°",
                shot.model.ident.0,
                f64::from(frequency) / 100.0,
                f64::from(resolution) / 1e4
            ));
        }
        settings.frequency = frequency;
        settings.resolution = resolution;
    }
    // Ask for the encoder block, as the daemon's session does at start-up.
    settings.content.encoder = [1, 0];
    if shot.echoes > 1 {
        let n = shot.echoes.min(shot.model.max_echoes).min(8);
        settings.content.data_channel = [((1u16 << n) - 1) as u8, 0];
        settings.content.remission = true;
    }
    let mut generator = ScanGenerator::new(
        shot.model.clone(),
        &shot.scene,
        shot.scanner.clone(),
        shot.seed,
    );
    generator.path = moving.map(|m| *m.0);
    let mut corruptor = moving.map(|m| PoseCorruptor::new(*m.1, shot.seed));
    let mut next_pose_s = 0.0;
    let mut decoder = FrameDecoder::new();
    let mut tracker = ScanTracker::new();
    let mut clock = ScanClock::new();
    let mut assembler = Assembler::new(&tilt_config(&shot.scanner));
    let mut scorer = Scorer::new(params.clone(), &mount_config(&shot.scanner));
    let mut beams = Vec::new();
    let mut echoes = Vec::new();
    // An instant the assembler's "waited too long" never trips on: every scan is pushed in order.
    let now = Instant::now();
    let period = settings.period_s();
    let scans = (duration_s / period).ceil() as u64 + 3;
    for k in 0..scans {
        let t = k as f64 * period;
        // The localisation's poses up to the end of this scan (a line is scored once the scan
        // after it has come, so its poses are in by then), as published: late, noisy, or none.
        if let (Some(c), Some((path, _))) = (corruptor.as_mut(), moving) {
            while next_pose_s <= t + period {
                let (p, yaw) = path.at(next_pose_s);
                if let Some(q) = c.publish(next_pose_s, p, yaw)
                    && let Some(o) = scorer.push_pose(StampedPose {
                        stamp_ns: (q.stamp_s * 1e9).round() as u64,
                        pose: Rigid {
                            rotation: DQuat::from_rotation_z(q.heading),
                            translation: q.position,
                        },
                    })
                    && each(o, t)
                {
                    return Ok(());
                }
                next_pose_s += 1.0 / POSE_RATE_HZ;
            }
        }
        let start_us = (t * 1e6).round() as u32;
        let stamp = ScanStamp {
            scan_counter: k as u16,
            telegram_counter: k as u16,
            start_us,
            transmit_us: start_us.wrapping_add(shot.model.transmit_lead_us),
        };
        let (scan, _) = generator.scan(t, &settings, stamp);
        decoder.push(&Telegram::scan_event(Dialect::B, scan).encode());
        while let Some(item) = decoder.next_frame() {
            let frame = item.map_err(|e| format!("frame: {e:?}"))?;
            let telegram = Telegram::decode(&frame).map_err(|e| format!("telegram: {e}"))?;
            let Body::Scan(scan) = telegram.body else {
                continue;
            };
            let order = tracker.observe(scan.scan_counter, fingerprint(&frame.payload));
            if order == ScanOrder::Duplicate {
                continue;
            }
            let received_ns =
                ((t * 1e9) as u64) + u64::from(shot.model.transmit_lead_us) * 1000 + 200_000;
            let timing = clock.stamp(&scan, received_ns);
            assembler.push_scan(
                StampedScan {
                    scan: *scan,
                    timing,
                    order,
                    dialect: Dialect::B,
                },
                now,
            );
        }
        // The last scans go without a later tilt sample (force), as at a reconnect.
        let force = k + 1 == scans;
        while let Some(h) = assembler.next_line(now + Duration::ZERO, force, &mut beams) {
            assembly::feed::echoes(&beams, &mut echoes);
            if let Some(o) = scorer.push_line(&assembly::feed::line_meta(&h), &echoes)
                && each(o, t)
            {
                return Ok(());
            }
        }
    }
    while let Some(o) = scorer.finish() {
        if each(o, duration_s) {
            break;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_sweep_of_a_drifting_tilt_is_scored_by_the_scan_after_its_last_line() {
        // At 20.5°/s the tilt turns every 97.6 lines, so its reversals drift across the lines:
        // the fourth is counted between two lines (at the next line's first beam), the others
        // inside one. A line goes out when the scan after it brings the tilt past it, and a
        // sweep is scored as its last line goes in, whichever way its reversal fell: within a
        // period of its last beam. Without `SWEEP_END` the fourth sweep waited for the next
        // line (24.8 ms); before that, for the next chunk (0.5 s).
        let shot = Shot {
            model: DeviceModel::parse("lms111").unwrap(),
            scene: Scene::builtin("cone").unwrap(),
            scanner: ScannerConfig {
                sweep_speed_deg_s: 20.5,
                ..ScannerConfig::default()
            },
            seed: 1,
            mode: None,
            echoes: 1,
        };
        let mut late = Vec::new();
        run(&shot, &Params::default(), None, 10.0, |o, t| {
            late.push((o.sweep_id, o.lines, t - o.last_ns as f64 * 1e-9));
            false
        })
        .unwrap();
        // Five reversals in 10 s; the sixth sweep is cut by the end of the run.
        assert_eq!(late.len(), 6, "{late:?}");
        for &(sweep, lines, after_s) in &late[..5] {
            assert!((97..=100).contains(&lines), "sweep {sweep}: {lines} lines");
            assert!(
                (0.0..0.02).contains(&after_s),
                "sweep {sweep} scored {after_s} s after its last beam: {late:?}"
            );
        }
    }

    #[test]
    fn a_sweep_through_the_chain_sees_the_cone() {
        let shot = Shot {
            model: DeviceModel::parse("lms111").unwrap(),
            scene: Scene::builtin("cone").unwrap(),
            scanner: ScannerConfig::default(),
            seed: 1,
            mode: None,
            echoes: 1,
        };
        let out = sweep(&shot, &Params::default()).unwrap();
        // From −10° to 30° at 20°/s and 50 Hz: 100 lines, one sweep.
        assert!((98..=102).contains(&out.lines), "{} lines", out.lines);
        assert_eq!(out.result.piles, 1);
        let g = out.result.ground.unwrap();
        assert!(
            g.plane.normal.z > 0.99999 && g.plane.offset.abs() < 0.01,
            "{g:?}"
        );
        // Every candidate on the cone's foot (centre (12, 0), radius 5).
        for c in &out.result.candidates {
            let r = (c.position.truncate() - glam::DVec2::new(12.0, 0.0)).length();
            assert!((r - 5.0).abs() < 0.6, "{r}");
        }
    }
}
