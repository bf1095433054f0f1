//! Device models: what each simulated SICK device is, allows and answers.

use driver_sick::request::{
    HASH_AUTHORIZED_CLIENT, HASH_AUTHORIZED_CLIENT_SAFETY, HASH_MAINTENANCE, HASH_SERVICE,
};

/// The simulated device types.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DeviceKind {
    /// LMS111: 25/50 Hz, 0.25°/0.5°, −45…225°, 2 echoes, 16-bit or 8-bit RSSI, encoder inputs.
    Lms111,
    /// LMS511: 25–100 Hz, 0.1667–1°, −5…185°, up to 5 echoes, 8-bit RSSI, telegram version 0.
    Lms511,
    /// TiM781 (S): 15 Hz, 0.3333°, −45…225°, 1 echo, 16-bit RSSI, no encoder.
    Tim781,
}

/// A device's fixed properties.
#[derive(Debug, Clone, PartialEq)]
pub struct DeviceModel {
    /// Which device.
    pub kind: DeviceKind,
    /// DeviceIdent name and version.
    pub ident: (&'static str, &'static str),
    /// FirmwareVersion, as the recorded device padded it.
    pub firmware: &'static str,
    /// Serial number.
    pub serial: u32,
    /// LocationName.
    pub location: &'static str,
    /// ODoprh (1/10 h) and ODpwrc.
    pub hours_tenths: u32,
    /// Power-on count.
    pub power_ons: u32,
    /// LMDscandata version field.
    pub telegram_version: u16,
    /// Device status bytes in every scan.
    pub device_status: [u8; 2],
    /// Allowed (frequency 1/100 Hz, resolution 1/10000°) pairs.
    pub modes: &'static [(u32, u32)],
    /// Default mode.
    pub default_mode: (u32, u32),
    /// Field of view start and stop, 1/10000° (device frame, 90° straight ahead).
    pub fov: (i32, i32),
    /// The output range the recorded device reported (its rounding included).
    pub output_range: (i32, i32),
    /// Echoes it can report.
    pub max_echoes: u8,
    /// RSSI is 8-bit only (LMS5xx).
    pub rssi_8bit_only: bool,
    /// RSSI is always 16-bit (TiM).
    pub rssi_16bit_only: bool,
    /// Has encoder inputs.
    pub has_encoder: bool,
    /// Password hashes accepted for level 3.
    pub level3_hashes: &'static [u32],
    /// Whether RSSI output is on by default.
    pub rssi_default: bool,
    /// µs between a scan's zero index and its transmission (LMS111 3.1 ms, LMS511 one period, TiM 6.3 ms).
    pub transmit_lead_us: u32,
}

/// LMS111 modes: 25 or 50 Hz at 0.25° or 0.5°.
const LMS111_MODES: &[(u32, u32)] = &[(2500, 2500), (2500, 5000), (5000, 2500), (5000, 5000)];
/// LMS511 modes (telegram listing): frequency × resolution combinations.
const LMS511_MODES: &[(u32, u32)] = &[
    (2500, 1667),
    (2500, 2500),
    (2500, 3333),
    (2500, 5000),
    (2500, 6667),
    (2500, 10000),
    (3500, 2500),
    (3500, 5000),
    (3500, 10000),
    (5000, 3333),
    (5000, 5000),
    (5000, 6667),
    (5000, 10000),
    (7500, 5000),
    (7500, 10000),
    (10000, 6667),
    (10000, 10000),
];
const TIM781_MODES: &[(u32, u32)] = &[(1500, 3333)];

impl DeviceModel {
    /// The model for a kind.
    pub fn new(kind: DeviceKind) -> Self {
        match kind {
            DeviceKind::Lms111 => DeviceModel {
                kind,
                ident: ("LMS1xx", "V1.80"),
                firmware: "V1.80.2  ",
                serial: 18_090_362,
                location: "not defined",
                hours_tenths: 0x456,
                power_ons: 0x3F,
                telegram_version: 1,
                device_status: [1, 0],
                modes: LMS111_MODES,
                default_mode: (5000, 5000),
                fov: (-450_000, 2_250_000),
                output_range: (-449_997, 2_249_997),
                max_echoes: 2,
                rssi_8bit_only: false,
                rssi_16bit_only: false,
                has_encoder: true,
                level3_hashes: &[HASH_AUTHORIZED_CLIENT],
                rssi_default: false,
                transmit_lead_us: 3100,
            },
            DeviceKind::Lms511 => DeviceModel {
                kind,
                ident: ("LMS5xx", "V1.80"),
                firmware: "V1.80    ",
                serial: 18_110_550,
                location: "SN 18110550",
                hours_tenths: 0x4AB,
                power_ons: 0x63,
                telegram_version: 0,
                device_status: [1, 0],
                modes: LMS511_MODES,
                default_mode: (2500, 1667),
                fov: (-50_000, 1_850_000),
                output_range: (-50_000, 1_850_000),
                max_echoes: 5,
                rssi_8bit_only: true,
                rssi_16bit_only: false,
                has_encoder: true,
                level3_hashes: &[HASH_AUTHORIZED_CLIENT],
                rssi_default: true,
                transmit_lead_us: 40_700,
            },
            DeviceKind::Tim781 => DeviceModel {
                kind,
                ident: ("TiM7xxS", "V3.13"),
                firmware: "V3.13",
                serial: 18_480_390,
                location: "not defined",
                hours_tenths: 0x418,
                power_ons: 0x20,
                telegram_version: 1,
                device_status: [0, 0],
                modes: TIM781_MODES,
                default_mode: (1500, 3333),
                fov: (-450_000, 2_250_000),
                output_range: (-450_000, 2_250_000),
                max_echoes: 1,
                rssi_8bit_only: false,
                rssi_16bit_only: true,
                has_encoder: false,
                level3_hashes: &[HASH_AUTHORIZED_CLIENT, HASH_AUTHORIZED_CLIENT_SAFETY],
                rssi_default: true,
                transmit_lead_us: 6300,
            },
        }
    }

    /// From `lms111`, `lms511`, `tim781`.
    pub fn parse(name: &str) -> Option<Self> {
        Some(Self::new(match name {
            "lms111" => DeviceKind::Lms111,
            "lms511" => DeviceKind::Lms511,
            "tim781" | "tim781s" => DeviceKind::Tim781,
            _ => return None,
        }))
    }

    /// Whether `hash` logs in at `level`.
    pub fn accepts_login(&self, level: u8, hash: u32) -> bool {
        match level {
            1 => true,
            2 => hash == HASH_MAINTENANCE,
            3 => self.level3_hashes.contains(&hash),
            4 => hash == HASH_SERVICE,
            _ => false,
        }
    }

    /// The `mLMPsetscancfg` status for a request: 0 OK, 1 frequency error, 2 resolution error,
    /// 3 resolution and area error, 4 area error.
    pub fn check_mode(&self, freq: u32, res: u32, start: i32, stop: i32) -> u8 {
        let freq_ok = self.modes.iter().any(|&(f, _)| f == freq);
        let pair_ok = self.modes.contains(&(freq, res));
        // Start and stop are fixed by the device; a request may name the full field of view or omit it.
        let area_ok = (start == self.fov.0 && stop == self.fov.1) || (start == 0 && stop == 0);
        match (freq_ok, pair_ok, area_ok) {
            (false, _, _) => 1,
            (true, true, true) => 0,
            (true, false, true) => 2,
            (true, false, false) => 3,
            (true, true, false) => 4,
        }
    }
}
