//! What a session needs to know: where the device is, how to log in, what to configure, how patient to be.

use crate::config_types::{OutputRange, ScanConfig, ScanDataConfig};
use crate::request::{DEFAULT_USER_LEVEL, HASH_AUTHORIZED_CLIENT, HASH_AUTHORIZED_CLIENT_SAFETY};
use crate::telegram::Dialect;
use std::time::Duration;

/// Session settings. [`SessionConfig::new`] gives the defaults for LMS1xx/LMS5xx/TiM5xx/TiM7xx.
#[derive(Debug, Clone, PartialEq)]
pub struct SessionConfig {
    /// `host:port` of the device (SICK's CoLa port is 2112; 2111 also speaks CoLa).
    pub address: String,
    /// Force a dialect; `None` detects it without writing `EIHstCola` (try CoLa B, fall back to CoLa A).
    pub dialect: Option<Dialect>,
    /// SetAccessMode user level (3 = authorized client).
    pub user_level: u8,
    /// SetAccessMode password hash (`F4724744` for LMS/TiM, `6FD62C05` for TiM7xxS).
    pub password_hash: u32,
    /// Optional `mLMPsetscancfg` (frequency and resolution); `None` keeps the device's.
    pub scan_config: Option<ScanConfig>,
    /// Optional `LMDscandatacfg` (channels, RSSI, encoder flag, time block).
    pub scan_data_config: Option<ScanDataConfig>,
    /// Optional `FREchoFilter` (LMS5xx: 0 first, 1 all, 2 last).
    pub echo_filter: Option<u8>,
    /// Optional `LMPoutputRange`.
    pub output_range: Option<OutputRange>,
    /// TCP connect timeout.
    pub connect_timeout: Duration,
    /// How long to wait for each answer.
    pub request_timeout: Duration,
    /// How long to wait for a CoLa B answer before trying CoLa A.
    pub dialect_probe_timeout: Duration,
    /// The watchdog trips after this many scan periods without a scan.
    pub watchdog_scan_periods: u32,
    /// ... but never sooner than this.
    pub watchdog_min: Duration,
    /// How long the first scan may take after `sEN LMDscandata 1` (a re-configured device can take
    /// about 30 s).
    pub first_scan_timeout: Duration,
    /// Time between the first reconnect attempts, measured from the start of one attempt to the
    /// start of the next (a connect that timed out has waited already); doubles on each failure.
    pub backoff_initial: Duration,
    /// The cap on that time. A lidar on the machine's LAN is cheap to probe, and a short outage
    /// should cost a short gap: at 1 s, streaming resumes within about a second of the device
    /// listening again, however long it was away.
    pub backoff_max: Duration,
    /// TCP keepalive idle time.
    pub keepalive: Duration,
}

impl SessionConfig {
    /// Defaults for LMS1xx/LMS5xx/TiM5xx/TiM7xx at `address`.
    pub fn new(address: impl Into<String>) -> Self {
        SessionConfig {
            address: address.into(),
            dialect: None,
            user_level: DEFAULT_USER_LEVEL,
            password_hash: HASH_AUTHORIZED_CLIENT,
            scan_config: None,
            scan_data_config: None,
            echo_filter: None,
            output_range: None,
            // A device on the LAN answers a SYN in well under a millisecond.
            connect_timeout: Duration::from_secs(1),
            request_timeout: Duration::from_secs(5),
            dialect_probe_timeout: Duration::from_secs(1),
            watchdog_scan_periods: 10,
            watchdog_min: Duration::from_millis(500),
            first_scan_timeout: Duration::from_secs(35),
            backoff_initial: Duration::from_millis(200),
            backoff_max: Duration::from_secs(1),
            keepalive: Duration::from_secs(5),
        }
    }

    /// Defaults for the TiM7xxS safety variants (their own level-3 hash).
    pub fn tim7xxs(address: impl Into<String>) -> Self {
        SessionConfig {
            password_hash: HASH_AUTHORIZED_CLIENT_SAFETY,
            ..Self::new(address)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_safety_variants_log_in_with_their_own_hash() {
        // The documented level-3 hashes: "client" and the TiM7xxS's own.
        let plain = SessionConfig::new("127.0.0.1:2112");
        let safety = SessionConfig::tim7xxs("127.0.0.1:2112");
        assert_eq!(plain.password_hash, 0xF472_4744);
        assert_eq!(safety.password_hash, 0x6FD6_2C05);
        assert_eq!(safety.address, plain.address);
        assert_eq!(safety.user_level, plain.user_level);
    }
}
