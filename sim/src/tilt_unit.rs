//! The tilt unit and the lidar on it: where they stand, how the tilt moves, the encoder's scale,
//! and the beam's imperfections (`[scanner]` and `[scanner.beams]` in a scene file). Data only: the
//! scanner ([`crate::scanner`]) turns it into beams, and a scene carries one.

use glam::{DMat3, DVec3};
use serde::{Deserialize, Serialize};

/// How the tilt moves between its limits.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum TiltProfile {
    /// Constant speed, reversing at the limits.
    #[default]
    Triangular,
    /// A sine between the limits with the same period.
    Sinusoidal,
}

/// What real beams do that ideal ones do not, each off at 0 (`[scanner.beams]` in a scene):
///
/// ```toml
/// [scanner.beams]
/// noise-per-m = 0.0005       # range σ grows by 0.5 mm per metre of range …
/// noise-incidence = 0.005    # … and by 5 mm × tan(incidence), capped at 10×
/// dropout = 0.03             # a beam returns no echo (wet or dark material)
/// dust = 0.05                # a beam meets a dust grain (or rain drop) first: a weak echo …
/// dust-rssi = 0.3            # … this strong against the surface's, and the surface on echo 2
/// ```
///
/// Mixed pixels at silhouettes are `mixed-pixel-probability` (a beam straddling a depth edge
/// returns a range between both surfaces).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case", deny_unknown_fields, default)]
pub struct BeamModel {
    /// Range noise σ added per metre of range, m/m.
    pub noise_per_m: f64,
    /// Range noise σ added per unit of tan(incidence), m.
    pub noise_incidence: f64,
    /// Probability of no echo at all.
    pub dropout: f64,
    /// Probability of a dust echo before the surface.
    pub dust: f64,
    /// A dust echo's strength relative to the surface's (0–1).
    pub dust_rssi: f64,
}

impl BeamModel {
    /// Checks the values; `Err((key, why))`.
    pub fn validate(&self) -> Result<(), (String, String)> {
        let bad = |k: &str, w: &str| Err((format!("beams.{k}"), w.to_owned()));
        for (k, v) in [
            ("noise-per-m", self.noise_per_m),
            ("noise-incidence", self.noise_incidence),
        ] {
            if !(v >= 0.0 && v.is_finite()) {
                return bad(k, "must be a finite number ≥ 0");
            }
        }
        for (k, v) in [
            ("dropout", self.dropout),
            ("dust", self.dust),
            ("dust-rssi", self.dust_rssi),
        ] {
            if !(0.0..=1.0).contains(&v) {
                return bad(k, "must be between 0 and 1");
            }
        }
        Ok(())
    }

    /// Range noise σ for a hit at range `r` and incidence whose cosine is `cos_inc`, beyond the
    /// scanner's own `base` σ.
    pub fn sigma(&self, base: f64, r: f64, cos_inc: f64) -> f64 {
        let tan = (1.0 - cos_inc * cos_inc).max(0.0).sqrt() / cos_inc.max(0.1);
        base + self.noise_per_m * r + self.noise_incidence * tan.min(10.0)
    }
}

/// The tilt unit, the lidar on it, the encoder and the sensor's imperfections.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case", deny_unknown_fields, default)]
pub struct ScannerConfig {
    /// Tilt-axis centre in the world, m.
    pub position: [f64; 3],
    /// Heading of the unit, degrees from +x towards +y.
    pub yaw_deg: f64,
    /// Optical centre relative to the tilt axis, in the tilting frame, m.
    pub mount_offset: [f64; 3],
    /// Lowest tilt (nose up is negative), degrees.
    pub tilt_min_deg: f64,
    /// Highest tilt, degrees.
    pub tilt_max_deg: f64,
    /// Sweep speed, degrees per second.
    pub sweep_speed_deg_s: f64,
    /// Triangular or sinusoidal nodding.
    pub profile: TiltProfile,
    /// Gaussian range noise, 1 σ, m.
    pub noise_m: f64,
    /// No echo beyond this range, m.
    pub max_range_m: f64,
    /// No echo when the beam meets the surface more than this far from its normal, degrees.
    pub grazing_limit_deg: f64,
    /// Probability that a beam at a silhouette (its neighbour hits something else, 0.3 m or more
    /// away) returns a mixed pixel: a range anywhere between both surfaces.
    pub mixed_pixel_probability: f64,
    /// What real beams do besides (`[scanner.beams]`; all off by default).
    pub beams: BeamModel,
    /// Encoder ticks per radian of tilt.
    pub ticks_per_rad: f64,
    /// Encoder reading at tilt 0.
    pub encoder_offset_ticks: i64,
    /// +1 if ticks grow with tilt, −1 if they fall.
    pub encoder_direction: i8,
}

impl Default for ScannerConfig {
    fn default() -> Self {
        ScannerConfig {
            position: [0.0, 0.0, 3.0],
            yaw_deg: 0.0,
            mount_offset: [0.05, 0.0, 0.1],
            tilt_min_deg: -10.0,
            tilt_max_deg: 30.0,
            sweep_speed_deg_s: 20.0,
            profile: TiltProfile::Triangular,
            noise_m: 0.01,
            max_range_m: 40.0,
            grazing_limit_deg: 86.0,
            mixed_pixel_probability: 0.0,
            beams: BeamModel::default(),
            // 2^16 ticks per turn.
            ticks_per_rad: 65536.0 / std::f64::consts::TAU,
            encoder_offset_ticks: 0x12340,
            encoder_direction: 1,
        }
    }
}

impl ScannerConfig {
    /// Checks the values; `Err((key, why))`.
    pub fn validate(&self) -> Result<(), (String, String)> {
        let bad = |k: &str, w: &str| Err((k.to_owned(), w.to_owned()));
        if self.tilt_max_deg.is_nan()
            || self.tilt_min_deg.is_nan()
            || self.tilt_max_deg <= self.tilt_min_deg
        {
            return bad("tilt-max-deg", "must be above tilt-min-deg");
        }
        if self.tilt_min_deg < -90.0 || self.tilt_max_deg > 90.0 {
            return bad("tilt-min-deg", "tilt limits must be within ±90°");
        }
        if self.sweep_speed_deg_s.is_nan() || self.sweep_speed_deg_s < 0.0 {
            return bad("sweep-speed-deg-s", "must not be negative");
        }
        if self.noise_m.is_nan() || self.noise_m < 0.0 {
            return bad("noise-m", "must not be negative");
        }
        if !(self.max_range_m > 0.0 && self.max_range_m <= 65.0) {
            return bad("max-range-m", "must be in (0, 65] (ranges are u16 mm)");
        }
        if !(0.0..=1.0).contains(&self.mixed_pixel_probability) {
            return bad("mixed-pixel-probability", "must be between 0 and 1");
        }
        if self.ticks_per_rad.is_nan() || self.ticks_per_rad <= 0.0 {
            return bad("ticks-per-rad", "must be positive");
        }
        self.beams.validate()?;
        if self.encoder_direction != 1 && self.encoder_direction != -1 {
            return bad("encoder-direction", "must be 1 or -1");
        }
        Ok(())
    }

    fn rmin(&self) -> f64 {
        self.tilt_min_deg.to_radians()
    }
    fn rmax(&self) -> f64 {
        self.tilt_max_deg.to_radians()
    }

    /// Seconds for one sweep from one limit to the other.
    pub fn half_period_s(&self) -> f64 {
        if self.sweep_speed_deg_s <= 0.0 {
            return f64::INFINITY;
        }
        (self.tilt_max_deg - self.tilt_min_deg) / self.sweep_speed_deg_s
    }

    /// Tilt (rad) at time `t` s after the start, starting at the lower limit and rising.
    pub fn tilt_at(&self, t: f64) -> f64 {
        let (lo, hi) = (self.rmin(), self.rmax());
        let half = self.half_period_s();
        if !half.is_finite() {
            return lo;
        }
        let phase = (t / half).rem_euclid(2.0);
        match self.profile {
            TiltProfile::Triangular => {
                let f = if phase < 1.0 { phase } else { 2.0 - phase };
                lo + (hi - lo) * f
            }
            TiltProfile::Sinusoidal => {
                let mid = (lo + hi) / 2.0;
                let amp = (hi - lo) / 2.0;
                mid - amp * (std::f64::consts::PI * phase).cos()
            }
        }
    }

    /// Tilt rate (rad/s) at time `t`.
    pub fn tilt_rate_at(&self, t: f64) -> f64 {
        let dt = 1e-4;
        (self.tilt_at(t + dt) - self.tilt_at(t - dt)) / (2.0 * dt)
    }

    /// The encoder reading (wrapping u32) for a tilt.
    pub fn ticks_for(&self, tilt: f64) -> u32 {
        let t = (tilt * self.ticks_per_rad).round() as i64 * i64::from(self.encoder_direction)
            + self.encoder_offset_ticks;
        t as u32
    }

    /// The tilt a (wrapping) encoder reading stands for, the inverse of [`ticks_for`](Self::ticks_for)
    /// for tilts within ±π.
    pub fn tilt_for(&self, ticks: u32) -> f64 {
        let rel = ticks.wrapping_sub(self.encoder_offset_ticks as u32) as i32;
        f64::from(rel) * f64::from(self.encoder_direction) / self.ticks_per_rad
    }

    /// Origin and direction of a beam at device angle θ (rad, 0 = straight ahead) and tilt φ.
    pub fn beam(&self, theta: f64, tilt: f64) -> (DVec3, DVec3) {
        let r = DMat3::from_rotation_z(self.yaw_deg.to_radians()) * DMat3::from_rotation_y(tilt);
        let o = DVec3::from(self.position) + r * DVec3::from(self.mount_offset);
        let d = r * DVec3::new(theta.cos(), theta.sin(), 0.0);
        (o, d)
    }

    /// The world point of a range measurement.
    pub fn point(&self, theta: f64, tilt: f64, range_m: f64) -> DVec3 {
        let (o, d) = self.beam(theta, tilt);
        o + d * range_m
    }
}
