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
    /// The device restarted: its counter went backwards or jumped by more than half its range,
    /// or (with [`ScanTracker::observe_timed`]) its clock went backwards, or the counter skipped far
    /// more scans than the device's clock says could have been made.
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
    /// Device µs of the last scan, when known.
    last_us: Option<u32>,
    /// The shortest device µs between consecutive scans since the last restart: the fastest the
    /// device makes them (multi-layer devices send some telegrams close together, so the
    /// shortest step, not the last, bounds how fast a gap can pass).
    period_us: Option<u32>,
    counts: ScanCounts,
}

/// A cheap fingerprint of a scan's bytes, to tell a retransmission (the same bytes again) from a
/// new scan with a reused counter (a restarted device). Two scans with one counter differ in their
/// first bytes (the device clock: time since start-up and of transmission, within the first 50
/// bytes of every LMDscandata payload) or at least in their length or last bytes, so the length
/// and the first and last 64 bytes decide; hashing whole scans cost a fifth of a dump.
pub fn fingerprint(bytes: &[u8]) -> u64 {
    let head = &bytes[..bytes.len().min(64)];
    let tail = &bytes[bytes.len().saturating_sub(64)..];
    // Eight bytes at a time, each word multiplied in and rotated (an FxHash-like mix); the last
    // partial word is zero-padded, and the length goes in first so padding cannot collide.
    let mix = |h: u64, w: u64| (h.rotate_left(5) ^ w).wrapping_mul(0x517c_c1b7_2722_0a95);
    let words = |h: u64, part: &[u8]| {
        part.chunks(8).fold(h, |h, c| {
            let mut w = [0u8; 8];
            w[..c.len()].copy_from_slice(c);
            mix(h, u64::from_le_bytes(w))
        })
    };
    words(words(mix(0, bytes.len() as u64), head), tail)
}

impl ScanTracker {
    /// A tracker that has seen nothing.
    pub fn new() -> Self {
        Self::default()
    }

    /// Classifies the next scan by its counter and the fingerprint of its bytes.
    pub fn observe(&mut self, scan_counter: u16, print: u64) -> ScanOrder {
        self.last_us = None;
        self.period_us = None;
        let order = self.classify(scan_counter, print);
        self.count(order, scan_counter, print)
    }

    /// Classifies the next scan by its counter, its fingerprint and the device's µs clock at the
    /// scan (its time since start-up), which tells a restart from a gap: a device that restarts
    /// while its u16 counter is above 32768 comes back with a counter that looks like a gap of up
    /// to 32767 scans, but its clock went back to (near) zero. The clock wraps every 71.6 minutes;
    /// a step is measured forwards modulo 2³², so a wrap is not a restart.
    pub fn observe_timed(&mut self, scan_counter: u16, print: u64, device_us: u32) -> ScanOrder {
        let mut order = self.classify(scan_counter, print);
        if let (Some(last_us), ScanOrder::Next | ScanOrder::Gap { .. }) = (self.last_us, order) {
            let elapsed = device_us.wrapping_sub(last_us);
            let went_back = elapsed > u32::MAX / 2;
            // Scans are made at a steady rate: a gap of n scans takes (n + 1) periods. Less than
            // half of that on the device's own clock cannot be a gap.
            let too_quick = match (order, self.period_us) {
                (ScanOrder::Gap { lost }, Some(p)) => {
                    u64::from(elapsed) * 2 < (u64::from(lost) + 1) * u64::from(p)
                }
                _ => false,
            };
            if went_back || too_quick {
                order = ScanOrder::Restart;
            } else if order == ScanOrder::Next {
                self.period_us = Some(self.period_us.map_or(elapsed, |p| p.min(elapsed)));
            }
        }
        if order == ScanOrder::Restart {
            self.period_us = None;
        }
        if order != ScanOrder::Duplicate {
            self.last_us = Some(device_us);
        }
        self.count(order, scan_counter, print)
    }

    fn classify(&self, scan_counter: u16, print: u64) -> ScanOrder {
        match self.last {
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
        }
    }

    fn count(&mut self, order: ScanOrder, scan_counter: u16, print: u64) -> ScanOrder {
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

    /// Forgets the last counter and clock (the next scan is [`ScanOrder::First`]).
    pub fn forget(&mut self) {
        self.last = None;
        self.last_us = None;
        self.period_us = None;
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
    fn fingerprints_tell_different_bytes_apart() {
        let mut seen = std::collections::HashSet::new();
        let inputs: Vec<Vec<u8>> = (0..=255u8)
            .map(|b| vec![b; 10])
            .chain((0..200).map(|n| (0..n).map(|k| k as u8).collect()))
            .chain((0..100).map(|i| {
                let mut v = vec![0u8; 300];
                v[i % 64] = 1 + (i / 64) as u8; // one byte of the head differs
                v
            }))
            .collect();
        for v in &inputs {
            assert!(seen.insert(fingerprint(v)), "collision at {v:?}");
        }
        // The same bytes, the same fingerprint; the middle of a long scan is not looked at.
        let mut a = vec![5u8; 1000];
        assert_eq!(fingerprint(&a), fingerprint(&a.clone()));
        let before = fingerprint(&a);
        a[500] = 6;
        assert_eq!(fingerprint(&a), before);
        a[990] = 6;
        assert_ne!(fingerprint(&a), before, "the last 64 bytes count");
    }

    #[test]
    fn gaps_duplicates_and_wrap() {
        let mut sut = ScanTracker::new();
        assert_eq!(sut.observe(65534, 1), ScanOrder::First);
        assert_eq!(sut.observe(65535, 2), ScanOrder::Next);
        assert_eq!(sut.observe(65535, 2), ScanOrder::Duplicate);
        assert_eq!(sut.observe(0, 3), ScanOrder::Next);
        assert_eq!(sut.observe(3, 4), ScanOrder::Gap { lost: 2 });
        assert_eq!(sut.observe(1, 5), ScanOrder::Restart);
        // The same counter with other contents is no duplicate: the device started again.
        assert_eq!(sut.observe(1, 6), ScanOrder::Restart);
        // A step of half the counter's range or more is backwards: a restart, not 32 767 lost.
        let mut t = ScanTracker::new();
        t.observe(100, 1);
        assert_eq!(t.observe(100 + 0x7FFF, 2), ScanOrder::Gap { lost: 0x7FFE });
        assert_eq!(
            t.observe((100u16 + 0x7FFF).wrapping_add(0x8000), 3),
            ScanOrder::Restart
        );
        let c = sut.counts();
        assert_eq!(
            (c.scans, c.duplicates, c.lost, c.gaps, c.restarts),
            (6, 1, 2, 1, 2)
        );
    }

    #[test]
    fn a_restart_above_32768_is_a_restart_not_32767_lost_scans() {
        // Regression: the counter alone read this as a gap of 25 535 scans.
        let mut t = ScanTracker::new();
        let period = 20_000; // 50 Hz
        let mut us = 700_000_000u32;
        for c in 40_000u16..40_010 {
            t.observe_timed(c, u64::from(c), us);
            us += period;
        }
        // Power cycle: the counter and the clock start again.
        assert_eq!(t.observe_timed(0, 1, 1_500_000), ScanOrder::Restart);
        assert_eq!(t.observe_timed(1, 2, 1_520_000), ScanOrder::Next);
        let c = t.counts();
        assert_eq!((c.restarts, c.lost, c.gaps), (1, 0, 0));
        // Without the clock the same scans read as a gap (why observe_timed exists).
        let mut blind = ScanTracker::new();
        blind.observe(40_009, 9);
        assert_eq!(blind.observe(0, 1), ScanOrder::Gap { lost: 25_526 });
    }

    #[test]
    fn real_gaps_and_clock_wraps_stay_gaps() {
        let mut t = ScanTracker::new();
        // Near the end of the u32 µs range: the clock wraps between these scans.
        let mut us = u32::MAX - 50_000;
        t.observe_timed(100, 1, us);
        us = us.wrapping_add(20_000);
        assert_eq!(t.observe_timed(101, 2, us), ScanOrder::Next);
        us = us.wrapping_add(20_000);
        assert_eq!(t.observe_timed(102, 3, us), ScanOrder::Next, "wrapped");
        // Three scans lost: four periods on the device clock.
        us = us.wrapping_add(80_000);
        assert_eq!(t.observe_timed(106, 4, us), ScanOrder::Gap { lost: 3 });
        // A jump of 5 000 scans in 1 s of device time cannot be a gap at 50 Hz.
        us = us.wrapping_add(1_000_000);
        assert_eq!(t.observe_timed(5_106, 5, us), ScanOrder::Restart);
        // A long outage really is a long gap: 9 999 lost over 200 s.
        us = us.wrapping_add(20_000);
        assert_eq!(t.observe_timed(5_107, 6, us), ScanOrder::Next);
        us = us.wrapping_add(200_000_000);
        assert_eq!(
            t.observe_timed(15_107, 7, us),
            ScanOrder::Gap { lost: 9_999 }
        );
        // The boundary: a gap of n scans may come as early as (n + 1)/2 periods (jitter), no earlier.
        us = us.wrapping_add(20_000);
        assert_eq!(t.observe_timed(15_108, 8, us), ScanOrder::Next);
        us = us.wrapping_add(20_000); // 1 lost, so 2 periods due: 1 is the earliest
        assert_eq!(t.observe_timed(15_110, 9, us), ScanOrder::Gap { lost: 1 });
        us = us.wrapping_add(19_999); // 1 lost again, a microsecond too early
        assert_eq!(t.observe_timed(15_112, 10, us), ScanOrder::Restart);
        t.forget();
        t.observe_timed(15_107, 7, us);
        // A duplicate neither moves the clock nor counts.
        assert_eq!(t.observe_timed(15_107, 7, us), ScanOrder::Duplicate);
        let c = t.counts();
        assert_eq!(
            (c.scans, c.lost, c.gaps, c.restarts, c.duplicates),
            (11, 10_003, 3, 2, 1)
        );
        // Half the clock's range forwards is still forwards; one µs more is backwards (a restart).
        for (step, want) in [
            (u32::MAX / 2, ScanOrder::Next),
            (u32::MAX / 2 + 1, ScanOrder::Restart),
        ] {
            let mut t = ScanTracker::new();
            t.observe_timed(10, 1, 1000);
            assert_eq!(
                t.observe_timed(11, 2, 1000u32.wrapping_add(step)),
                want,
                "{step}"
            );
        }
        // After forget, the next scan is a first again.
        t.forget();
        assert_eq!(t.observe_timed(3, 8, 5), ScanOrder::First);
    }
}
