//! The device: its state, its scan generator and its clock, and the loop that makes a scan every
//! period and hands it to every subscriber.

use super::*;

/// The device: state, generator, clock and the clients listening for scans.
pub(super) struct Device {
    pub(super) state: DeviceState,
    pub(super) generator: ScanGenerator,
    /// Sim seconds of the next scan's zero index.
    pub(super) next_scan_s: f64,
    pub(super) scan_counter: u16,
    pub(super) telegram_counter: u16,
    /// Device µs at sim time 0 of this power-on.
    pub(super) clock_start_us: u32,
    /// Host instant of sim time 0 (real-time clock).
    pub(super) origin: Instant,
    /// The same instant on CLOCK_MONOTONIC, ns.
    pub(super) origin_ns: u64,
    pub(super) subscribers: Vec<SyncSender<Arc<ScanData>>>,
    pub(super) replay_at: usize,
    /// Set while powered off.
    pub(super) power_off_until: Option<Instant>,
    /// Bumped on every power cycle; connections of an older generation close.
    pub(super) generation: u64,
}

impl Device {
    /// A device just powered on: the first time with the configured counter and clock, after a
    /// power cycle with both at zero.
    pub(super) fn new(cfg: &SimConfig, first: bool, track: &PoseTrack) -> Self {
        let mut generator =
            ScanGenerator::new(cfg.model.clone(), &cfg.scene, cfg.scanner.clone(), cfg.seed);
        generator.path = cfg.path;
        let origin_ns = shm_types::monotonic_ns();
        if cfg.follow_poses {
            generator.follow = Some((track.clone(), origin_ns));
        }
        Device {
            state: DeviceState::new(cfg.model.clone()),
            generator,
            next_scan_s: 0.0,
            scan_counter: if first { cfg.scan_counter_start } else { 0 },
            telegram_counter: 0,
            clock_start_us: if first { cfg.clock_start_us } else { 0 },
            origin: Instant::now(),
            origin_ns,
            subscribers: Vec::new(),
            replay_at: 0,
            power_off_until: None,
            generation: 0,
        }
    }
}

/// Makes the next scan (advancing the device's scan time), or `None` at the end of a replay.
pub(super) fn make_scan(shared: &Shared, dev: &mut Device) -> Option<(f64, Arc<ScanData>)> {
    made_scan(shared, dev).map(|m| (m.t, m.scan))
}

/// A scan made ahead of its send time, with what it was made from.
pub(super) struct Made {
    pub(super) t: f64,
    pub(super) stamp: ScanStamp,
    pub(super) settings: ScanSettings,
    pub(super) scan: Arc<ScanData>,
}

pub(super) fn made_scan(shared: &Shared, dev: &mut Device) -> Option<Made> {
    let settings = dev.state.active;
    let t = dev.next_scan_s;
    let start_us = shared.device_us(dev.clock_start_us, t);
    let stamp = ScanStamp {
        scan_counter: dev.scan_counter,
        telegram_counter: dev.telegram_counter,
        start_us,
        transmit_us: start_us.wrapping_add(shared.cfg.model.transmit_lead_us),
    };
    let scan = match &shared.cfg.replay {
        Some(recorded) => {
            let (time, rec) = recorded.get(dev.replay_at)?;
            let next_time = recorded.get(dev.replay_at + 1).and_then(|r| r.0);
            dev.replay_at += 1;
            let gap = match (time, next_time) {
                (Some(a), Some(b)) if b > *a => b - a,
                _ => 100.0 / f64::from(rec.scan_frequency.max(1)),
            };
            dev.next_scan_s += gap;
            rec.clone()
        }
        None => {
            dev.next_scan_s += settings.period_s();
            dev.generator.scan(t, &settings, stamp).0
        }
    };
    dev.scan_counter = dev.scan_counter.wrapping_add(1);
    dev.telegram_counter = dev.telegram_counter.wrapping_add(1);
    shared.stats.scans_made.fetch_add(1, Ordering::Relaxed);
    shared.stats.sim_us.fetch_add(
        ((dev.next_scan_s - t) * 1e6).round().max(0.0) as u64,
        Ordering::Relaxed,
    );
    Some(Made {
        t,
        stamp,
        settings,
        scan: Arc::new(scan),
    })
}

/// How long before a scan is due the real-time clock starts making it.
pub(super) const SCAN_PREPARATION: Duration = Duration::from_millis(4);

/// Real-time clock: makes a scan every period and hands it to every subscriber.
pub(super) fn device_loop(shared: &Arc<Shared>) {
    while !shared.stop.load(Ordering::SeqCst) {
        let (due, powered_off) = {
            let dev = shared.device();
            let lead = Duration::from_micros(u64::from(shared.cfg.model.transmit_lead_us));
            (
                dev.origin + Duration::from_secs_f64(dev.next_scan_s.max(0.0)) + lead,
                dev.power_off_until.is_some(),
            )
        };
        // The scan is made a little ahead and sent when due, as a device's are: ray casting takes
        // a varying millisecond or two, which would otherwise jitter the send times.
        let now = Instant::now();
        if now + SCAN_PREPARATION < due {
            std::thread::sleep((due - SCAN_PREPARATION - now).min(Duration::from_millis(20)));
            continue;
        }
        if powered_off {
            std::thread::sleep(Duration::from_millis(10));
            continue;
        }
        let scan = {
            let mut dev = shared.device();
            if !dev.state.measuring {
                dev.next_scan_s += dev.state.active.period_s();
                continue;
            }
            let Some(made) = made_scan(shared, &mut dev) else {
                // End of a replay: the device goes quiet.
                dev.next_scan_s += 1.0;
                continue;
            };
            made
        };
        let now = Instant::now();
        if now < due {
            std::thread::sleep(due - now);
        }
        let mut dev = shared.device();
        // A `Run` while the scan waited applied new settings (the client's LMDscandatacfg, say):
        // the scan goes out as they make it, as a device's next scan after `Run` would.
        let scan = if dev.state.active != scan.settings && shared.cfg.replay.is_none() {
            let settings = dev.state.active;
            Arc::new(dev.generator.scan(scan.t, &settings, scan.stamp).0)
        } else {
            scan.scan
        };
        dev.subscribers
            .retain(|tx| match tx.try_send(Arc::clone(&scan)) {
                Ok(()) => true,
                Err(TrySendError::Full(_)) => {
                    shared.stats.scans_dropped.fetch_add(1, Ordering::Relaxed);
                    true
                }
                Err(TrySendError::Disconnected(_)) => false,
            });
    }
}
