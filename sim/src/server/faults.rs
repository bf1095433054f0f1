//! Faults to inject: one-shot ones, and a plan that fires faults of every kind at random.

use super::*;

/// Faults to inject. Each fires as described; the one-shot ones fire once per process.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Faults {
    /// Close the connection once after this many scans in total.
    pub close_after: Option<u64>,
    /// Once, after this many scans, send nothing and answer nothing for this long.
    pub silent: Option<(u64, Duration)>,
    /// Once, after this many scans, power-cycle: drop every connection, refuse connections for this
    /// long, then come back with a fresh clock, counters and configuration.
    pub power_cycle: Option<(u64, Duration)>,
    /// Write each telegram in random fragments.
    pub fragment: bool,
    /// Every n-th scan telegram gets a bad checksum (CoLa B) or a bad character (CoLa A).
    pub bad_checksum_every: Option<u64>,
    /// Every n-th scan telegram is followed by random garbage bytes.
    pub garbage_every: Option<u64>,
    /// Every n-th scan telegram gets a wrong length: 40 000 too many in its CoLa B length field,
    /// or (CoLa A) no ETX.
    pub bad_length_every: Option<u64>,
    /// Write at most this many bytes per write, with a pause between writes.
    pub trickle: Option<usize>,
    /// Faults drawn at random again and again, for soaks and fault campaigns.
    pub plan: Option<FaultPlan>,
}

/// One kind of fault a [`FaultPlan`] draws.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum FaultKind {
    /// The device closes the connection between two telegrams.
    Close,
    /// The device stops sending and answering for the plan's outage, then resets the connection.
    Stall,
    /// Power cycle: every connection dropped, connections refused for the outage, then a fresh
    /// clock, counters and configuration.
    PowerCycle,
    /// One scan telegram with a bad checksum (CoLa B) or a bad character (CoLa A).
    BadChecksum,
    /// One scan telegram with a wrong length (CoLa B) or no ETX (CoLa A).
    BadLength,
    /// Garbage bytes after one scan telegram.
    Garbage,
    /// One scan telegram written in random fragments.
    Fragment,
}

impl FaultKind {
    /// Every kind, in a fixed order.
    pub const ALL: [FaultKind; 7] = [
        FaultKind::Close,
        FaultKind::Stall,
        FaultKind::PowerCycle,
        FaultKind::BadChecksum,
        FaultKind::BadLength,
        FaultKind::Garbage,
        FaultKind::Fragment,
    ];

    /// Its name in reports.
    pub fn name(self) -> &'static str {
        match self {
            FaultKind::Close => "close",
            FaultKind::Stall => "stall",
            FaultKind::PowerCycle => "power-cycle",
            FaultKind::BadChecksum => "bad-checksum",
            FaultKind::BadLength => "bad-length",
            FaultKind::Garbage => "garbage",
            FaultKind::Fragment => "fragment",
        }
    }

    /// Whether the client must reconnect after it.
    pub fn costs_the_connection(self) -> bool {
        matches!(
            self,
            FaultKind::Close | FaultKind::Stall | FaultKind::PowerCycle
        )
    }
}

/// Faults drawn again and again: after every `every_scans` scans sent (on average; each gap is
/// drawn from half to one and a half times it), one of `kinds`, equally likely.
#[derive(Debug, Clone, PartialEq)]
pub struct FaultPlan {
    /// Mean scans between faults.
    pub every_scans: u64,
    /// What to draw from.
    pub kinds: Vec<FaultKind>,
    /// How long stalls and power-offs last.
    pub outage: Duration,
    /// At most this many faults (None: no end).
    pub limit: Option<u64>,
}

/// When the device was available again after a fault that cost the connection.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Recovery {
    /// The fault.
    pub kind: FaultKind,
    /// CLOCK_MONOTONIC ns when the device listened and answered again.
    pub back_ns: u64,
}

/// Scans until the plan's next fault: from half to one and a half times its mean.
pub(super) fn plan_gap(plan: &FaultPlan, rng: &mut Rng) -> u64 {
    let mean = plan.every_scans.max(1);
    mean / 2 + rng.below(mean + 1)
}
