//! # pilepose-config
//!
//! The one TOML file that configures `pileposed`. Keys are kebab-case and unknown keys are rejected.
//! Reading is two steps: [`parse`] turns text into a [`Config`] (syntax and type errors come from toml
//! with line and column), then [`Config::validate`] checks the values together and reports **every**
//! violation with its key path. [`load`] does both. `config/example.toml` documents every key and its
//! default; a test parses it.
//!
//! ```
//! let cfg = pilepose_config::load_str("[lidar]\naddress = \"192.168.0.1:2112\"\n", "inline")?;
//! assert_eq!(cfg.tilt.source, pilepose_config::TiltSource::SickEncoder);
//! # Ok::<(), pilepose_config::ConfigError>(())
//! ```

pub mod fuzzing;
mod locate;
pub mod reference;
use serde::{Deserialize, Serialize};
use std::fmt;
use std::net::SocketAddr;

/// The whole configuration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case", deny_unknown_fields, default)]
pub struct Config {
    /// The lidar.
    pub lidar: Lidar,
    /// The tilt unit and its encoder.
    pub tilt: Tilt,
    /// Where the tilt unit and the lidar sit on the machine (reloadable with SIGHUP).
    pub mount: Mount,
    /// iceoryx2 services.
    pub ipc: Ipc,
    /// The scorer (reloadable with SIGHUP).
    pub scorer: Scorer,
    /// Debugging aids.
    pub debug: Debug,
    /// Logging.
    pub log: Log,
}

/// `[mount]`: the mount chain lidar → tilt axis → vehicle (see `scorer::geometry`).
pub type Mount = scorer::geometry::MountParams;

/// `[scorer]`: every tunable of the scorer (see `scorer::params`).
pub type Scorer = scorer::params::Params;

/// `[debug]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case", deny_unknown_fields, default)]
pub struct Debug {
    /// Where SIGUSR1 writes the next scored sweep (its cloud as PLY, its candidates as JSON).
    pub snapshot_dir: Option<String>,
}

/// CoLa dialect choice.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum DialectChoice {
    /// Detect (CoLa B first, then CoLa A), without writing EIHstCola.
    #[default]
    Auto,
    /// CoLa A.
    #[serde(rename = "A")]
    A,
    /// CoLa B.
    #[serde(rename = "B")]
    B,
}

/// `[lidar]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case", deny_unknown_fields, default)]
pub struct Lidar {
    /// `host:port` of the device.
    pub address: String,
    /// Dialect.
    pub dialect: DialectChoice,
    /// SetAccessMode user level.
    pub user_level: u8,
    /// SetAccessMode password hash, 8 hex digits.
    pub password_hash: String,
    /// Set this scan frequency (Hz) at start-up; unset keeps the device's.
    pub scan_frequency_hz: Option<f64>,
    /// Set this angular resolution (degrees) at start-up, with `scan-frequency-hz`.
    pub angular_resolution_deg: Option<f64>,
    /// Ask for remission (RSSI) values.
    pub rssi: bool,
    /// Echo filter on multi-echo devices: "first", "all", "last"; unset keeps the device's.
    pub echo_filter: Option<String>,
    /// Watchdog: reconnect after this many scan periods without a scan.
    pub watchdog_scan_periods: u32,
    /// TCP connect timeout, s.
    pub connect_timeout_s: f64,
    /// Per-request answer timeout, s.
    pub request_timeout_s: f64,
    /// First reconnect delay, s.
    pub backoff_initial_s: f64,
    /// Reconnect delay cap, s.
    pub backoff_max_s: f64,
}

impl Default for Lidar {
    fn default() -> Self {
        Lidar {
            address: "192.168.0.1:2112".into(),
            dialect: DialectChoice::Auto,
            user_level: 3,
            password_hash: "F4724744".into(),
            scan_frequency_hz: None,
            angular_resolution_deg: None,
            rssi: false,
            echo_filter: None,
            watchdog_scan_periods: 10,
            connect_timeout_s: 1.0,
            request_timeout_s: 5.0,
            backoff_initial_s: 0.2,
            backoff_max_s: 1.0,
        }
    }
}

/// Where the tilt comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum TiltSource {
    /// The encoder block inside LMDscandata (LMDscandatacfg's encoder flag is set at start-up).
    #[default]
    SickEncoder,
    /// pilepose encoder datagrams over UDP (format: driver-sick `encoder_datagram`).
    Udp,
    /// No tilt unit: a fixed mount angle.
    None,
}

/// How sweeps are cut.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum SweepMode {
    /// A new sweep at every tilt reversal.
    #[default]
    Reversal,
    /// A new sweep each time the tilt leaves `sweep-range-deg` at either end.
    Range,
}

/// `[tilt]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case", deny_unknown_fields, default)]
pub struct Tilt {
    /// Source.
    pub source: TiltSource,
    /// Encoder ticks per radian.
    pub ticks_per_rad: f64,
    /// Encoder reading at tilt 0.
    pub offset_ticks: i64,
    /// +1 if ticks grow with tilt (nose down), −1 if they fall.
    pub direction: i8,
    /// `udp`: where to listen.
    pub udp_listen: String,
    /// `udp`: accept datagrams only from this address (IP, or IP:port).
    pub udp_source: Option<String>,
    /// `none`: the fixed tilt, degrees.
    pub fixed_deg: f64,
    /// Sweep cutting.
    pub sweep: SweepMode,
    /// `range`: [low, high] degrees.
    pub sweep_range_deg: Option<[f64; 2]>,
    /// A reversal counts once the tilt moved back this far from its extreme, degrees.
    pub reversal_hysteresis_deg: f64,
}

impl Default for Tilt {
    fn default() -> Self {
        Tilt {
            source: TiltSource::SickEncoder,
            ticks_per_rad: 65536.0 / std::f64::consts::TAU,
            offset_ticks: 0,
            direction: 1,
            udp_listen: "127.0.0.1:5600".into(),
            udp_source: None,
            fixed_deg: 0.0,
            sweep: SweepMode::Reversal,
            sweep_range_deg: None,
            reversal_hysteresis_deg: 0.2,
        }
    }
}

/// `[ipc]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case", deny_unknown_fields, default)]
pub struct Ipc {
    /// iceoryx2 resource prefix (isolates several daemons or test runs on one machine).
    pub prefix: String,
    /// Subscribers each service allows.
    pub max_subscribers: usize,
    /// Scan lines a subscriber may queue before the oldest are overwritten.
    pub subscriber_buffer: usize,
}

impl Default for Ipc {
    fn default() -> Self {
        Ipc {
            prefix: "iox2_".into(),
            max_subscribers: 8,
            subscriber_buffer: 64,
        }
    }
}

/// `[log]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case", deny_unknown_fields, default)]
pub struct Log {
    /// error, warn, info, debug, trace.
    pub level: String,
}

impl Default for Log {
    fn default() -> Self {
        Log {
            level: "info".into(),
        }
    }
}

/// One violated rule.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Violation {
    /// Dotted key path, e.g. `tilt.ticks-per-rad`.
    pub key: String,
    /// What is wrong.
    pub message: String,
    /// The 1-based line of the file that sets the key (or its table), when it is in the file.
    pub line: Option<usize>,
}

/// Why a configuration cannot be used.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ConfigError {
    /// The file could not be read.
    #[error("{path}: cannot read: {message}")]
    Read {
        /// The file.
        path: String,
        /// The OS error.
        message: String,
    },
    /// TOML syntax, a mistyped value or an unknown key (toml's message names line and column).
    #[error("{path}: {message}")]
    Syntax {
        /// The file.
        path: String,
        /// toml's message.
        message: String,
    },
    /// Values that parse but break the rules; every one is listed.
    #[error("{path}: {}", fmt_violations(.violations))]
    Invalid {
        /// The file.
        path: String,
        /// Every violation.
        violations: Vec<Violation>,
    },
}

fn fmt_violations(v: &[Violation]) -> String {
    let lines: Vec<String> = v.iter().map(Violation::to_string).collect();
    if lines.len() == 1 {
        lines[0].clone()
    } else {
        format!("{} problems:\n  {}", lines.len(), lines.join("\n  "))
    }
}

impl fmt::Display for Violation {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.line {
            Some(line) => write!(f, "line {line}: {}: {}", self.key, self.message),
            None => write!(
                f,
                "{}: {} (not set in the file: the default)",
                self.key, self.message
            ),
        }
    }
}

/// Parses TOML text (no validation).
pub fn parse(text: &str, path: &str) -> Result<Config, ConfigError> {
    toml::from_str(text).map_err(|e| ConfigError::Syntax {
        path: path.to_owned(),
        message: e.to_string().trim_end().to_owned(),
    })
}

/// Parses and validates TOML text.
pub fn load_str(text: &str, path: &str) -> Result<Config, ConfigError> {
    let cfg = parse(text, path)?;
    let mut violations = cfg.validate();
    for v in &mut violations {
        v.line = locate::line_of(text, &v.key);
    }
    if violations.is_empty() {
        Ok(cfg)
    } else {
        Err(ConfigError::Invalid {
            path: path.to_owned(),
            violations,
        })
    }
}

/// Reads, parses and validates a file.
pub fn load(path: &str) -> Result<Config, ConfigError> {
    let bytes = std::fs::read(path).map_err(|e| ConfigError::Read {
        path: path.to_owned(),
        message: e.to_string(),
    })?;
    let text = String::from_utf8(bytes).map_err(|e| {
        let at = e.utf8_error().valid_up_to();
        let line = 1 + e.as_bytes()[..at].iter().filter(|&&b| b == b'\n').count();
        ConfigError::Syntax {
            path: path.to_owned(),
            message: format!(
                "not UTF-8 text: byte offset {at} (line {line}) is {:#04x}; a TOML file is UTF-8",
                e.as_bytes()[at]
            ),
        }
    })?;
    load_str(&text, path)
}

/// The password hash as a number.
pub fn password_hash(cfg: &Lidar) -> Option<u32> {
    let h = cfg.password_hash.trim_start_matches("0x");
    (h.len() == 8)
        .then(|| u32::from_str_radix(h, 16).ok())
        .flatten()
}

impl Config {
    /// Every rule the values break, with key paths (empty: the configuration is usable).
    pub fn validate(&self) -> Vec<Violation> {
        let mut v = Vec::new();
        let mut bad = |key: &str, message: String| {
            v.push(Violation {
                key: key.to_owned(),
                message,
                line: None,
            })
        };
        let l = &self.lidar;
        if l.address.parse::<SocketAddr>().is_err()
            && !l
                .address
                .rsplit_once(':')
                .is_some_and(|(h, p)| !h.is_empty() && p.parse::<u16>().is_ok())
        {
            bad("lidar.address", format!("{:?} is not host:port", l.address));
        }
        if !(1..=4).contains(&l.user_level) {
            bad(
                "lidar.user-level",
                format!("{} is not a SOPAS user level (1–4)", l.user_level),
            );
        }
        if password_hash(l).is_none() {
            bad(
                "lidar.password-hash",
                format!("{:?} is not 8 hex digits", l.password_hash),
            );
        }
        match (l.scan_frequency_hz, l.angular_resolution_deg) {
            (Some(f), Some(r)) => {
                if !(f > 0.0 && f <= 100.0) {
                    bad(
                        "lidar.scan-frequency-hz",
                        format!("{f} is outside (0, 100]"),
                    );
                }
                if !(r > 0.0 && r <= 1.0) {
                    bad(
                        "lidar.angular-resolution-deg",
                        format!("{r} is outside (0, 1]"),
                    );
                }
            }
            (None, None) => {}
            _ => bad(
                "lidar.scan-frequency-hz",
                "scan-frequency-hz and angular-resolution-deg go together".into(),
            ),
        }
        if let Some(e) = &l.echo_filter
            && !["first", "all", "last"].contains(&e.as_str())
        {
            bad(
                "lidar.echo-filter",
                format!("{e:?} is not first, all or last"),
            );
        }
        if l.watchdog_scan_periods < 2 {
            bad("lidar.watchdog-scan-periods", "must be at least 2".into());
        }
        for (key, value) in [
            ("lidar.connect-timeout-s", l.connect_timeout_s),
            ("lidar.request-timeout-s", l.request_timeout_s),
            ("lidar.backoff-initial-s", l.backoff_initial_s),
            ("lidar.backoff-max-s", l.backoff_max_s),
        ] {
            if !(value > 0.0 && value <= 600.0) {
                bad(key, format!("{value} is outside (0, 600] seconds"));
            }
        }
        if l.backoff_max_s < l.backoff_initial_s {
            bad(
                "lidar.backoff-max-s",
                "must not be below backoff-initial-s".into(),
            );
        }
        let t = &self.tilt;
        if !(t.ticks_per_rad > 0.0 && t.ticks_per_rad.is_finite()) {
            bad(
                "tilt.ticks-per-rad",
                format!("{} must be positive", t.ticks_per_rad),
            );
        }
        if t.direction != 1 && t.direction != -1 {
            bad("tilt.direction", format!("{} must be 1 or -1", t.direction));
        }
        if t.source == TiltSource::Udp {
            if t.udp_listen.parse::<SocketAddr>().is_err() {
                bad(
                    "tilt.udp-listen",
                    format!("{:?} is not IP:port", t.udp_listen),
                );
            }
            if let Some(s) = &t.udp_source
                && s.parse::<SocketAddr>().is_err()
                && s.parse::<std::net::IpAddr>().is_err()
            {
                bad("tilt.udp-source", format!("{s:?} is not an IP or IP:port"));
            }
        }
        if !(-90.0..=90.0).contains(&t.fixed_deg) {
            bad("tilt.fixed-deg", format!("{} is outside ±90°", t.fixed_deg));
        }
        match (t.sweep, t.sweep_range_deg) {
            (SweepMode::Range, None) => bad(
                "tilt.sweep-range-deg",
                "sweep = \"range\" needs sweep-range-deg = [low, high]".into(),
            ),
            (_, Some([lo, hi])) if lo.is_nan() || hi.is_nan() || lo >= hi => bad(
                "tilt.sweep-range-deg",
                format!("[{lo}, {hi}]: low must be below high"),
            ),
            _ => {}
        }
        if !(t.reversal_hysteresis_deg >= 0.0 && t.reversal_hysteresis_deg < 10.0) {
            bad(
                "tilt.reversal-hysteresis-deg",
                format!("{} is outside [0, 10)", t.reversal_hysteresis_deg),
            );
        }
        let i = &self.ipc;
        if i.prefix.is_empty()
            || i.prefix.len() > 32
            || !i
                .prefix
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
        {
            bad(
                "ipc.prefix",
                format!("{:?} must be 1–32 of [A-Za-z0-9_-]", i.prefix),
            );
        }
        if !(1..=64).contains(&i.max_subscribers) {
            bad(
                "ipc.max-subscribers",
                format!("{} is outside 1–64", i.max_subscribers),
            );
        }
        if !(1..=4096).contains(&i.subscriber_buffer) {
            bad(
                "ipc.subscriber-buffer",
                format!("{} is outside 1–4096", i.subscriber_buffer),
            );
        }
        for (key, message) in self
            .mount
            .validate()
            .into_iter()
            .chain(self.scorer.validate())
        {
            bad(&key, message);
        }
        if let Some(d) = &self.debug.snapshot_dir
            && d.trim().is_empty()
        {
            bad(
                "debug.snapshot-dir",
                "must not be empty (leave it out instead)".into(),
            );
        }
        if !["error", "warn", "info", "debug", "trace"].contains(&self.log.level.as_str()) {
            bad(
                "log.level",
                format!(
                    "{:?} is not error, warn, info, debug or trace",
                    self.log.level
                ),
            );
        }
        v
    }

    /// Keys whose change needs a restart (everything but `[mount]`, `[scorer]`, `[debug]` and
    /// `log.level`), between two configs.
    pub fn restart_needed_for(&self, new: &Config) -> Vec<&'static str> {
        let mut out = Vec::new();
        if self.lidar != new.lidar {
            out.push("lidar");
        }
        if self.tilt != new.tilt {
            out.push("tilt");
        }
        if self.ipc != new.ipc {
            out.push("ipc");
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn example_config_parses_and_validates() {
        let text = include_str!("../example.toml");
        let cfg = load_str(text, "config/example.toml").unwrap();
        assert_eq!(cfg.lidar.address, "192.168.0.1:2112");
        assert_eq!(cfg.tilt.source, TiltSource::SickEncoder);
        // The example shows the defaults.
        assert_eq!(cfg, Config::default());
    }

    #[test]
    fn unknown_keys_are_rejected_with_line_and_column() {
        let e = load_str("[lidar]\naddres = \"1.2.3.4:2112\"\n", "c.toml").unwrap_err();
        let text = e.to_string();
        assert!(
            text.contains("line 2, column 1") && text.contains("unknown field `addres`"),
            "{text}"
        );
    }

    #[test]
    fn every_violation_is_reported_with_its_key_path() {
        let e = load_str(
            "[lidar]\naddress = \"nope\"\npassword-hash = \"123\"\n[tilt]\nticks-per-rad = -1.0\ndirection = 2\n[scorer]\ntop-k = 40\n",
            "c.toml",
        )
        .unwrap_err();
        let ConfigError::Invalid { violations, .. } = &e else {
            panic!("{e}")
        };
        let keys: Vec<&str> = violations.iter().map(|v| v.key.as_str()).collect();
        assert_eq!(
            keys,
            [
                "lidar.address",
                "lidar.password-hash",
                "tilt.ticks-per-rad",
                "tilt.direction",
                "scorer.top-k"
            ]
        );
        assert!(e.to_string().starts_with("c.toml: 5 problems:"), "{e}");
    }

    #[test]
    fn wrong_types_name_the_place() {
        let e = load_str("[ipc]\nmax-subscribers = \"many\"\n", "c.toml").unwrap_err();
        assert!(e.to_string().contains("line 2"), "{e}");
    }

    #[test]
    fn restart_keys() {
        let a = Config::default();
        let mut b = a.clone();
        b.scorer.top_k = 3;
        assert!(a.restart_needed_for(&b).is_empty());
        b.lidar.address = "10.0.0.2:2112".into();
        assert_eq!(a.restart_needed_for(&b), ["lidar"]);
    }
}
