//! Scan-counter bookkeeping: lost scans (counter gaps) and duplicates (TCP retransmissions).

/// What a scan is, relative to the ones before it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ScanOrder {
    /// The first scan seen.
    First,
    /// The next scan, as expected.
    Next,
    /// `lost` scans are missing before this one.
    Gap {
        /// How many scan counters were skipped.
        lost: u16,
    },
    /// The same scan again (same counter and same bytes): a retransmission to drop.
    Duplicate,
    /// The counter went backwards or jumped by more than half its range: the device restarted.
    Restart,
}

/// Counts of [`ScanOrder`] outcomes.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ScanCounts {
    /// Scans accepted (not duplicates).
    pub scans: u64,
    /// Scans missing by counter gaps.
    pub lost: u64,
    /// Gaps seen.
    pub gaps: u64,
    /// Duplicates dropped.
    pub duplicates: u64,
    /// Counter restarts.
    pub restarts: u64,
}

/// Follows the u16 scan counter of one device.
#[derive(Debug, Clone, Default)]
pub struct ScanTracker {
    last: Option<(u16, u64)>,
    counts: ScanCounts,
}

/// A cheap fingerprint of a scan's bytes, to tell a retransmission from a new scan with a reused counter.
pub fn fingerprint(bytes: &[u8]) -> u64 {
    // FNV-1a: stable and fast enough for a few KB per scan.
    bytes.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3)
    })
}

impl ScanTracker {
    /// A tracker that has seen nothing.
    pub fn new() -> Self {
        Self::default()
    }

    /// Classifies the next scan by its counter and the fingerprint of its bytes.
    pub fn observe(&mut self, scan_counter: u16, print: u64) -> ScanOrder {
        let order = match self.last {
            None => ScanOrder::First,
            Some((last, last_print)) => {
                let step = scan_counter.wrapping_sub(last);
                if step == 0 && print == last_print {
                    ScanOrder::Duplicate
                } else if step == 1 {
                    ScanOrder::Next
                } else if step != 0 && step < 0x8000 {
                    ScanOrder::Gap { lost: step - 1 }
                } else {
                    ScanOrder::Restart
                }
            }
        };
        match order {
            ScanOrder::Duplicate => self.counts.duplicates += 1,
            ScanOrder::Gap { lost } => {
                self.counts.gaps += 1;
                self.counts.lost += u64::from(lost);
            }
            ScanOrder::Restart => self.counts.restarts += 1,
            ScanOrder::First | ScanOrder::Next => {}
        }
        if order != ScanOrder::Duplicate {
            self.counts.scans += 1;
            self.last = Some((scan_counter, print));
        }
        order
    }

    /// Forgets the last counter (after a reconnect, where a gap is expected and counted elsewhere).
    pub fn forget(&mut self) {
        self.last = None;
    }

    /// The counts so far.
    pub fn counts(&self) -> ScanCounts {
        self.counts
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gaps_duplicates_and_wrap() {
        let mut sut = ScanTracker::new();
        assert_eq!(sut.observe(65534, 1), ScanOrder::First);
        assert_eq!(sut.observe(65535, 2), ScanOrder::Next);
        assert_eq!(sut.observe(65535, 2), ScanOrder::Duplicate);
        assert_eq!(sut.observe(0, 3), ScanOrder::Next);
        assert_eq!(sut.observe(3, 4), ScanOrder::Gap { lost: 2 });
        assert_eq!(sut.observe(1, 5), ScanOrder::Restart);
        let c = sut.counts();
        assert_eq!(
            (c.scans, c.duplicates, c.lost, c.gaps, c.restarts),
            (5, 1, 2, 1, 1)
        );
    }
}
