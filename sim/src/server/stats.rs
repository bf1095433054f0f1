//! Counters, readable while the simulator runs.

use super::*;

/// Counters, readable while the simulator runs.
#[derive(Debug, Default)]
pub struct SimStats {
    /// Connections accepted.
    pub connections: AtomicU64,
    /// Scans made by the device.
    pub scans_made: AtomicU64,
    /// Scan telegrams written to clients.
    pub scans_sent: AtomicU64,
    /// Scans a slow client did not get.
    pub scans_dropped: AtomicU64,
    /// Telegrams corrupted on purpose (each a scan the client cannot decode).
    pub corrupted: AtomicU64,
    /// Runs of garbage written between telegrams (they destroy no scan).
    pub garbage_runs: AtomicU64,
    /// One-shot faults that fired (close, silence, power cycle).
    pub faults_fired: AtomicU64,
    /// Encoder datagrams sent.
    pub encoder_datagrams: AtomicU64,
    /// Vehicle poses published.
    pub poses_published: AtomicU64,
    /// Vehicle poses read from another process and followed (`follow_poses`).
    pub poses_followed: AtomicU64,
    /// Scoops taken.
    pub scoops: AtomicU64,
    /// Simulated µs of scanning over every power-on (the sum of the scans' periods).
    pub sim_us: AtomicU64,
    /// Scans the faults destroyed that a client can see as lost: made but never written whole
    /// (dropped at a close or stall, or corrupted), followed by a scan that was written.
    pub destroyed: AtomicU64,
    /// Scans destroyed that no client can count: the last ones before a power cycle (the counter
    /// starts again), or before the end.
    pub destroyed_unseen: AtomicU64,
    /// Destroyed since the last scan written; becomes `destroyed` or `destroyed_unseen`.
    pub(super) destroyed_pending: AtomicU64,
    /// Plan faults fired, by [`FaultKind::ALL`] index.
    pub plan_fired: [AtomicU64; 7],
    /// When the device was back after each plan fault that cost the connection.
    pub recoveries: Mutex<Vec<Recovery>>,
}

impl SimStats {
    /// Plan faults fired of one kind.
    pub fn fired(&self, kind: FaultKind) -> u64 {
        let i = FaultKind::ALL.iter().position(|k| *k == kind).unwrap_or(0);
        self.plan_fired[i].load(Ordering::Relaxed)
    }

    /// Scans destroyed since the last one written, counted as unseen (at the end of a run).
    pub fn destroyed_pending(&self) -> u64 {
        self.destroyed_pending.load(Ordering::Relaxed)
    }

    pub(super) fn destroy_one(&self) {
        self.destroyed_pending.fetch_add(1, Ordering::Relaxed);
    }

    pub(super) fn written_one(&self) {
        let n = self.destroyed_pending.swap(0, Ordering::Relaxed);
        self.destroyed.fetch_add(n, Ordering::Relaxed);
    }

    pub(super) fn restarted(&self) {
        let n = self.destroyed_pending.swap(0, Ordering::Relaxed);
        self.destroyed_unseen.fetch_add(n, Ordering::Relaxed);
    }

    pub(super) fn recovered(&self, kind: FaultKind) {
        let back_ns = shm_types::monotonic_ns();
        self.recoveries
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .push(Recovery { kind, back_ns });
    }
}
