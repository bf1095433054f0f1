//! The daemon stamps everything on CLOCK_MONOTONIC; Foxglove's timeline reads wall-clock time. The
//! offset between the two is read once, at start, so that every message keeps its spacing: a
//! wall-clock step (NTP, GNSS time) during a session moves nothing.

/// Maps CLOCK_MONOTONIC ns to wall-clock (Unix) ns.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct WallClock {
    /// Unix ns minus monotonic ns.
    offset_ns: i128,
}

impl WallClock {
    /// The offset as it is now.
    pub fn now() -> Self {
        let wall = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_nanos() as i128);
        Self::with_offset(wall - i128::from(shm_types::monotonic_ns()))
    }

    /// A fixed offset (Unix ns minus monotonic ns).
    pub fn with_offset(offset_ns: i128) -> Self {
        WallClock { offset_ns }
    }

    /// Unix ns of a monotonic stamp (0 before the epoch, which no real stamp is).
    pub fn unix_ns(&self, monotonic_ns: u64) -> u64 {
        (i128::from(monotonic_ns) + self.offset_ns).clamp(0, i128::from(u64::MAX)) as u64
    }

    /// The same as a Foxglove timestamp.
    pub fn timestamp(&self, monotonic_ns: u64) -> foxglove::messages::Timestamp {
        let ns = self.unix_ns(monotonic_ns);
        foxglove::messages::Timestamp::new(
            (ns / 1_000_000_000).min(u64::from(u32::MAX)) as u32,
            (ns % 1_000_000_000) as u32,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn monotonic_stamps_keep_their_spacing_on_the_wall_clock() {
        let c = WallClock::with_offset(1_700_000_000_000_000_000);
        assert_eq!(c.unix_ns(5), 1_700_000_000_000_000_005);
        assert_eq!(
            c.unix_ns(2_500_000_000) - c.unix_ns(500_000_000),
            2_000_000_000
        );
        let t = c.timestamp(1_500_000_000);
        assert_eq!((t.sec(), t.nsec()), (1_700_000_001, 500_000_000));
        assert_eq!(WallClock::with_offset(-10).unix_ns(3), 0);
        let now = WallClock::now();
        let wall = now.unix_ns(shm_types::monotonic_ns());
        assert!(wall > 1_600_000_000_000_000_000, "{wall}");
    }
}
