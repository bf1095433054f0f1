//! The simulator on the wire: a TCP listener speaking CoLa A and B, a device clock, the scan stream,
//! encoder datagrams and fault injection. The protocol itself is [`crate::protocol`].
//!
//! Several clients: each connection has its own login state and subscriptions and they share one
//! device (one configuration, one scan counter), as on a real LMS: a second client while one streams
//! is served too, and if both subscribe both get every scan. A client too slow to read loses scans
//! (counted in [`SimStats::scans_dropped`]); the device never waits for it, except with the virtual
//! clock, which is meant for one client and streams exactly as fast as that client reads.

use crate::device::DeviceModel;
use crate::follow::{PoseTrack, TrackPose};
use crate::pose_error::PoseCorruptor;
use crate::protocol::{DeviceState, Reply, Responder, raw_answer, recorded_events, refusal};
use crate::rng::Rng;
use crate::scanner::{
    ScanGenerator, ScanSettings, ScanStamp, ScannerConfig, SiteFrame, VehiclePath,
};
use crate::scene::{Scene, Scoop};
use driver_sick::{CommandType, Dialect, EncoderDatagram, FrameDecoder, ScanData, Telegram};
use std::io::{self, Read, Write};
use std::net::{SocketAddr, TcpListener, TcpStream, UdpSocket};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, RecvTimeoutError, SyncSender, TrySendError, sync_channel};
use std::sync::{Arc, Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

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

/// Everything the simulator needs.
#[derive(Debug, Clone)]
pub struct SimConfig {
    /// The device.
    pub model: DeviceModel,
    /// The scene.
    pub scene: Scene,
    /// The scanner.
    pub scanner: ScannerConfig,
    /// Seed for noise and faults.
    pub seed: u64,
    /// Where to listen (127.0.0.1:2112 by default).
    pub listen: SocketAddr,
    /// Stream as fast as the client reads, with consistent timestamps, instead of in real time.
    pub virtual_clock: bool,
    /// With the virtual clock: at most this many times real time (None: as fast as the client
    /// reads). A soak runs an hour of scanning in minutes at a steady, realistic load.
    pub speed: Option<f64>,
    /// Device µs counter at power-on.
    pub clock_start_us: u32,
    /// Scan counter of the first scan after the simulator starts (a device that has been up a
    /// while); after a power cycle the counter starts again at 0 and the clock at 0 µs.
    pub scan_counter_start: u16,
    /// Device clock drift against the host, ppm (positive: the device clock runs fast).
    pub clock_drift_ppm: f64,
    /// Faults.
    pub faults: Faults,
    /// Send encoder datagrams here.
    pub encoder_udp: Option<SocketAddr>,
    /// Encoder datagrams per second (real-time clock) or per scan period × this / scan rate (virtual).
    pub encoder_rate_hz: f64,
    /// Stream these recorded scans (with their capture times, s) instead of the scene's.
    pub replay: Option<Vec<(Option<f64>, ScanData)>>,
    /// The machine's drive (the scanner rides on it); `None`: it stands still.
    pub path: Option<VehiclePath>,
    /// Publish the machine's true pose on the `VEHICLE_POSE` iceoryx2 service under this prefix,
    /// 50 times a second, as a localisation system would (real-time clock only).
    pub pose_prefix: Option<String>,
    /// Instead of publishing poses, read them from that service: another process drives the
    /// machine (a planner), and the scanner rides where it says (real-time clock only; `path` is
    /// then unused).
    pub follow_poses: bool,
    /// Where the scene lies in the world the published poses are in.
    pub site: SiteFrame,
    /// No poses are published before this sim second (a localisation that starts late).
    pub poses_after_s: f64,
    /// From this sim second on, every published pose is moved by this much (m): a GNSS fix after
    /// dead reckoning, the jump the localisation makes when it corrects itself.
    pub pose_jump: Option<(f64, [f64; 3])>,
}

impl SimConfig {
    /// Defaults for a device and scene, listening on 127.0.0.1:2112.
    pub fn new(model: DeviceModel, scene: Scene) -> Self {
        let scanner = scene.scanner.clone().unwrap_or_default();
        SimConfig {
            model,
            scene,
            scanner,
            seed: 1,
            listen: SocketAddr::from(([127, 0, 0, 1], 2112)),
            virtual_clock: false,
            speed: None,
            clock_start_us: 0,
            scan_counter_start: 0,
            clock_drift_ppm: 0.0,
            faults: Faults::default(),
            encoder_udp: None,
            encoder_rate_hz: 200.0,
            replay: None,
            path: None,
            pose_prefix: None,
            follow_poses: false,
            site: SiteFrame::default(),
            poses_after_s: 0.0,
            pose_jump: None,
        }
    }
}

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
    destroyed_pending: AtomicU64,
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

    fn destroy_one(&self) {
        self.destroyed_pending.fetch_add(1, Ordering::Relaxed);
    }

    fn written_one(&self) {
        let n = self.destroyed_pending.swap(0, Ordering::Relaxed);
        self.destroyed.fetch_add(n, Ordering::Relaxed);
    }

    fn restarted(&self) {
        let n = self.destroyed_pending.swap(0, Ordering::Relaxed);
        self.destroyed_unseen.fetch_add(n, Ordering::Relaxed);
    }

    fn recovered(&self, kind: FaultKind) {
        let back_ns = shm_types::monotonic_ns();
        self.recoveries
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .push(Recovery { kind, back_ns });
    }
}

/// A running simulator. Dropping it stops it.
pub struct SimHandle {
    /// Where it listens.
    pub addr: SocketAddr,
    /// Its counters.
    pub stats: Arc<SimStats>,
    stop: Arc<AtomicBool>,
    threads: Vec<JoinHandle<()>>,
    shared: Arc<Shared>,
}

impl SimHandle {
    /// Stops every thread and waits for them.
    pub fn stop(mut self) {
        self.shutdown();
    }

    /// The fault plan fires no more (the device goes on streaming), so a run can end with its
    /// accounting settled.
    pub fn stop_faults(&self) {
        self.shared.plan_off.store(true, Ordering::SeqCst);
    }

    fn shutdown(&mut self) {
        self.stop.store(true, Ordering::SeqCst);
        for t in self.threads.drain(..) {
            let _ = t.join();
        }
    }

    /// The device's sim time now, s (0 at power-on).
    pub fn sim_time(&self) -> f64 {
        self.shared.device().origin.elapsed().as_secs_f64()
    }

    /// A bucket takes a bite out of the piles now: `scoop.at_s` is set to the current sim time.
    /// Returns the scoop as taken.
    pub fn scoop(&self, mut scoop: Scoop) -> Scoop {
        let mut dev = self.shared.device();
        scoop.at_s = dev.origin.elapsed().as_secs_f64();
        dev.generator.add_scoop(&scoop);
        self.shared
            .scoops
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .push(scoop);
        self.stats.scoops.fetch_add(1, Ordering::Relaxed);
        log::info!(
            "sick-sim: scoop at ({:.2}, {:.2}) heading {:.1}°, {} × {} m, sim {:.2} s",
            scoop.center[0],
            scoop.center[1],
            scoop.heading_deg,
            scoop.width,
            scoop.depth,
            scoop.at_s
        );
        scoop
    }

    /// The scene as it is now: the configured one with the scoops taken at run time.
    pub fn scene_now(&self) -> Scene {
        let mut scene = self.shared.cfg.scene.clone();
        scene.scoops.extend(
            self.shared
                .scoops
                .lock()
                .unwrap_or_else(|p| p.into_inner())
                .iter(),
        );
        scene
    }

    /// The machine's true pose (position, heading in rad) at sim time `t`.
    pub fn vehicle_at(&self, t: f64) -> (glam::DVec3, f64) {
        self.shared
            .cfg
            .path
            .map_or((glam::DVec3::ZERO, 0.0), |p| p.at(t))
    }

    /// Blocks until the stop flag is raised (for the binary).
    pub fn wait(&self, stop: &AtomicBool) {
        while !stop.load(Ordering::SeqCst) && !self.stop.load(Ordering::SeqCst) {
            std::thread::sleep(Duration::from_millis(50));
        }
    }
}

impl Drop for SimHandle {
    fn drop(&mut self) {
        self.shutdown();
    }
}

/// The device: state, generator, clock and the clients listening for scans.
struct Device {
    state: DeviceState,
    generator: ScanGenerator,
    /// Sim seconds of the next scan's zero index.
    next_scan_s: f64,
    scan_counter: u16,
    telegram_counter: u16,
    /// Device µs at sim time 0 of this power-on.
    clock_start_us: u32,
    /// Host instant of sim time 0 (real-time clock).
    origin: Instant,
    /// The same instant on CLOCK_MONOTONIC, ns.
    origin_ns: u64,
    subscribers: Vec<SyncSender<Arc<ScanData>>>,
    replay_at: usize,
    /// Set while powered off.
    power_off_until: Option<Instant>,
    /// Bumped on every power cycle; connections of an older generation close.
    generation: u64,
}

struct Shared {
    cfg: SimConfig,
    /// Where another process drives the machine (`follow_poses`).
    track: PoseTrack,
    scoops: Mutex<Vec<Scoop>>,
    device: Mutex<Device>,
    stats: Arc<SimStats>,
    stop: Arc<AtomicBool>,
    fired_close: AtomicBool,
    fired_silent: AtomicBool,
    fired_power: AtomicBool,
    /// The plan's next fault (at this many scans sent) and its random draws.
    plan: Mutex<(u64, Rng)>,
    /// Set by [`SimHandle::stop_faults`]: the plan fires no more.
    plan_off: AtomicBool,
}

impl Shared {
    fn device(&self) -> MutexGuard<'_, Device> {
        self.device.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// The device clock at `sim_s` into a power-on whose clock started at `start_us`.
    fn device_us(&self, start_us: u32, sim_s: f64) -> u32 {
        let us = sim_s * 1e6 * (1.0 + self.cfg.clock_drift_ppm * 1e-6);
        start_us.wrapping_add(us.round() as i64 as u32)
    }
}

impl Device {
    /// A device just powered on: the first time with the configured counter and clock, after a
    /// power cycle with both at zero.
    fn new(cfg: &SimConfig, first: bool, track: &PoseTrack) -> Self {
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
fn make_scan(shared: &Shared, dev: &mut Device) -> Option<(f64, Arc<ScanData>)> {
    made_scan(shared, dev).map(|m| (m.t, m.scan))
}

/// A scan made ahead of its send time, with what it was made from.
struct Made {
    t: f64,
    stamp: ScanStamp,
    settings: ScanSettings,
    scan: Arc<ScanData>,
}

fn made_scan(shared: &Shared, dev: &mut Device) -> Option<Made> {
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

/// Starts the simulator.
pub fn start(cfg: SimConfig) -> io::Result<SimHandle> {
    let plan = {
        let mut rng = Rng::new(cfg.seed ^ 0x5eed_fa17);
        let first = cfg
            .faults
            .plan
            .as_ref()
            .map_or(u64::MAX, |p| plan_gap(p, &mut rng));
        (first, rng)
    };
    let listener = TcpListener::bind(cfg.listen)?;
    let addr = listener.local_addr()?;
    listener.set_nonblocking(true)?;
    let stats = Arc::new(SimStats::default());
    let stop = Arc::new(AtomicBool::new(false));
    let track = PoseTrack::new();
    let shared = Arc::new(Shared {
        device: Mutex::new(Device::new(&cfg, true, &track)),
        track,
        scoops: Mutex::new(Vec::new()),
        cfg,
        stats: Arc::clone(&stats),
        stop: Arc::clone(&stop),
        fired_close: AtomicBool::new(false),
        fired_silent: AtomicBool::new(false),
        fired_power: AtomicBool::new(false),
        plan: Mutex::new(plan),
        plan_off: AtomicBool::new(false),
    });
    let mut threads = Vec::new();
    {
        let shared = Arc::clone(&shared);
        threads.push(std::thread::spawn(move || {
            accept_loop(listener, addr, &shared)
        }));
    }
    if !shared.cfg.virtual_clock {
        let s = Arc::clone(&shared);
        threads.push(std::thread::spawn(move || device_loop(&s)));
        if let Some(target) = shared.cfg.encoder_udp {
            let s = Arc::clone(&shared);
            threads.push(std::thread::spawn(move || encoder_loop(&s, target)));
        }
        if let Some(prefix) = shared.cfg.pose_prefix.clone() {
            let s = Arc::clone(&shared);
            threads.push(std::thread::spawn(move || {
                let result = if s.cfg.follow_poses {
                    follow_loop(&s, &prefix)
                } else {
                    pose_loop(&s, &prefix)
                };
                if let Err(e) = result {
                    log::warn!("sick-sim: no vehicle poses: {e}");
                }
            }));
        }
    }
    Ok(SimHandle {
        addr,
        stats,
        stop,
        threads,
        shared,
    })
}

fn accept_loop(mut listener: TcpListener, addr: SocketAddr, shared: &Arc<Shared>) {
    let mut clients: Vec<JoinHandle<()>> = Vec::new();
    let mut listening = true;
    while !shared.stop.load(Ordering::SeqCst) {
        let off = shared.device().power_off_until;
        match (off, listening) {
            (Some(until), true) if Instant::now() < until => {
                // Powered off: nobody listens, so connects are refused.
                listening = false;
                drop(std::mem::replace(&mut listener, placeholder_listener()));
            }
            (Some(until), true) if Instant::now() >= until => {
                // The off window passed before this loop saw it: power on without rebinding.
                let mut dev = shared.device();
                let generation = dev.generation;
                *dev = Device::new(&shared.cfg, false, &shared.track);
                dev.generation = generation;
                shared.stats.recovered(FaultKind::PowerCycle);
            }
            (Some(until), false) if Instant::now() >= until => {
                if let Ok(l) = TcpListener::bind(addr)
                    && l.set_nonblocking(true).is_ok()
                {
                    listener = l;
                    listening = true;
                    let mut dev = shared.device();
                    let generation = dev.generation;
                    *dev = Device::new(&shared.cfg, false, &shared.track);
                    dev.generation = generation;
                    shared.stats.recovered(FaultKind::PowerCycle);
                    log::info!("sick-sim: powered on again");
                }
            }
            _ => {}
        }
        if !listening {
            std::thread::sleep(Duration::from_millis(10));
            continue;
        }
        match listener.accept() {
            Ok((stream, peer)) => {
                shared.stats.connections.fetch_add(1, Ordering::Relaxed);
                log::info!("sick-sim: client {peer} connected");
                let s = Arc::clone(shared);
                clients.push(std::thread::spawn(move || {
                    if let Err(e) = serve(stream, &s) {
                        log::info!("sick-sim: client {peer}: {e}");
                    }
                }));
                clients.retain(|c| !c.is_finished());
            }
            Err(e) if e.kind() == io::ErrorKind::WouldBlock => {
                std::thread::sleep(Duration::from_millis(2))
            }
            Err(e) => {
                log::warn!("sick-sim: accept: {e}");
                std::thread::sleep(Duration::from_millis(50));
            }
        }
    }
    for c in clients {
        let _ = c.join();
    }
}

/// A listener on an ephemeral loopback port, held while the real one is closed.
fn placeholder_listener() -> TcpListener {
    TcpListener::bind("127.0.0.1:0").unwrap_or_else(|_| {
        // Binding port 0 on loopback does not fail in practice; retry rather than panic.
        std::thread::sleep(Duration::from_millis(10));
        placeholder_listener()
    })
}

/// How long before a scan is due the real-time clock starts making it.
const SCAN_PREPARATION: Duration = Duration::from_millis(4);

/// Real-time clock: makes a scan every period and hands it to every subscriber.
fn device_loop(shared: &Arc<Shared>) {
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

fn encoder_datagram(shared: &Shared, dev: &Device, sim_s: f64, sequence: u16) -> EncoderDatagram {
    let s = &dev.generator.scanner;
    let tilt = s.tilt_at(sim_s);
    EncoderDatagram {
        flags: 0,
        sequence,
        device_time_us: shared.device_us(dev.clock_start_us, sim_s),
        position: s.ticks_for(tilt),
        speed: (s.tilt_rate_at(sim_s) * s.ticks_per_rad * f64::from(s.encoder_direction)).round()
            as i32,
    }
}

/// Publishes the machine's true pose 50 times a second, stamped on CLOCK_MONOTONIC at the sim time
/// it holds for (what a localisation system would publish).
fn pose_loop(shared: &Arc<Shared>, prefix: &str) -> Result<(), String> {
    use iceoryx2::prelude::*;
    let mut cfg = iceoryx2::config::Config::default();
    cfg.global.prefix =
        FileName::new(prefix.as_bytes()).map_err(|e| format!("{prefix:?}: {e:?}"))?;
    let node = NodeBuilder::new()
        .config(&cfg)
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<ipc::Service>()
        .map_err(|e| format!("{e:?}"))?;
    let svc = shm_types::open::vehicle_pose(&node, shm_types::open::Limits::default())
        .map_err(|e| e.to_string())?;
    let publisher = svc
        .publisher_builder()
        .create()
        .map_err(|e| format!("{e:?}"))?;
    let period = Duration::from_millis(20);
    let mut errors = PoseCorruptor::new(shared.cfg.scene.pose_errors, shared.cfg.seed);
    while !shared.stop.load(Ordering::SeqCst) {
        let pose = {
            let dev = shared.device();
            let t = dev.origin.elapsed().as_secs_f64();
            (dev.power_off_until.is_none() && t >= shared.cfg.poses_after_s).then(|| {
                let (p, yaw) = shared
                    .cfg
                    .path
                    .map_or((glam::DVec3::ZERO, 0.0), |path| path.at(t));
                let site = &shared.cfg.site;
                let (mut p, yaw) = (site.point(p), site.heading(yaw));
                if let Some((at, by)) = shared.cfg.pose_jump
                    && t >= at
                {
                    p += glam::DVec3::from(by);
                }
                // The localisation's errors (`[pose-errors]`): late, noisy, or none at all.
                let e = errors.publish(t, p, yaw)?;
                let q = glam::DQuat::from_rotation_z(e.heading);
                Some(shm_types::VehiclePose {
                    stamp_ns: dev.origin_ns + (e.stamp_s * 1e9) as u64,
                    position: e.position.to_array(),
                    orientation: [q.x, q.y, q.z, q.w],
                    position_sigma_m: 0.0,
                    flags: shm_types::pose_flags::VALID,
                })
            })
        };
        if let Some(p) = pose.flatten()
            && publisher.send_copy(p).is_ok()
        {
            shared.stats.poses_published.fetch_add(1, Ordering::Relaxed);
        }
        std::thread::sleep(period);
    }
    Ok(())
}

/// Reads the poses another process publishes (`follow_poses`) into the track the scanner rides on,
/// 50 times a second. Poses without `VALID`, with non-finite fields, or older than the newest are
/// left out, as the daemon leaves them out.
fn follow_loop(shared: &Arc<Shared>, prefix: &str) -> Result<(), String> {
    use iceoryx2::prelude::*;
    let mut cfg = iceoryx2::config::Config::default();
    cfg.global.prefix =
        FileName::new(prefix.as_bytes()).map_err(|e| format!("{prefix:?}: {e:?}"))?;
    let node = NodeBuilder::new()
        .config(&cfg)
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<ipc::Service>()
        .map_err(|e| format!("{e:?}"))?;
    let svc = shm_types::open::vehicle_pose(&node, shm_types::open::Limits::default())
        .map_err(|e| e.to_string())?;
    let subscriber = svc
        .subscriber_builder()
        .create()
        .map_err(|e| format!("{e:?}"))?;
    let site = shared.cfg.site;
    while !shared.stop.load(Ordering::SeqCst) {
        while let Ok(Some(sample)) = subscriber.receive() {
            let pose = *sample.payload();
            let finite = pose
                .position
                .iter()
                .chain(&pose.orientation)
                .all(|v| v.is_finite());
            if pose.flags & shm_types::pose_flags::VALID == 0 || !finite {
                continue;
            }
            let position = site.to_scene(glam::DVec3::from(pose.position));
            let yaw = crate::follow::yaw_of(pose.orientation) - site.yaw_deg.to_radians();
            if shared.track.push(TrackPose {
                stamp_ns: pose.stamp_ns,
                position,
                yaw,
            }) {
                shared.stats.poses_followed.fetch_add(1, Ordering::Relaxed);
            }
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    Ok(())
}

fn encoder_loop(shared: &Arc<Shared>, target: SocketAddr) {
    let Ok(sock) = UdpSocket::bind(SocketAddr::new(target.ip(), 0))
        .or_else(|_| UdpSocket::bind("127.0.0.1:0"))
    else {
        log::warn!("sick-sim: cannot open a UDP socket for encoder datagrams");
        return;
    };
    let period = Duration::from_secs_f64(1.0 / shared.cfg.encoder_rate_hz.max(1.0));
    let mut sequence = 0u16;
    let mut next = Instant::now();
    while !shared.stop.load(Ordering::SeqCst) {
        next += period;
        let d = {
            let dev = shared.device();
            if dev.power_off_until.is_some() {
                None
            } else {
                let sim_s = dev.origin.elapsed().as_secs_f64();
                Some(encoder_datagram(shared, &dev, sim_s, sequence))
            }
        };
        if let Some(d) = d
            && sock.send_to(&d.encode(), target).is_ok()
        {
            shared
                .stats
                .encoder_datagrams
                .fetch_add(1, Ordering::Relaxed);
            sequence = sequence.wrapping_add(1);
        }
        let now = Instant::now();
        if next > now {
            std::thread::sleep(next - now);
        } else {
            next = now;
        }
    }
}

/// Writes telegrams to one client, applying the wire faults.
struct Writer {
    stream: TcpStream,
    rng: Rng,
    scan_telegrams: u64,
    /// A wire fault the plan wants on the next scan telegram.
    force: Option<FaultKind>,
}

impl Writer {
    /// Writes one telegram with the wire faults due; `Ok(false)`: a scan went out corrupted.
    fn write(&mut self, shared: &Shared, mut bytes: Vec<u8>, is_scan: bool) -> io::Result<bool> {
        let f = &shared.cfg.faults;
        let mut intact = true;
        let force = if is_scan { self.force.take() } else { None };
        let mut fragment = f.fragment;
        if is_scan {
            self.scan_telegrams += 1;
            let due = |every: Option<u64>, kind: FaultKind| {
                force == Some(kind)
                    || every.is_some_and(|n| n > 0 && self.scan_telegrams.is_multiple_of(n))
            };
            fragment |= force == Some(FaultKind::Fragment);
            if due(f.bad_checksum_every, FaultKind::BadChecksum) && bytes.len() > 20 {
                let last = bytes.len() - 1;
                if bytes[0..4] == [2, 2, 2, 2] {
                    bytes[last] ^= 0xA5;
                } else {
                    bytes[last / 2] = b'Z';
                }
                shared.stats.corrupted.fetch_add(1, Ordering::Relaxed);
                intact = false;
            }
            if due(f.garbage_every, FaultKind::Garbage) {
                let n = 1 + self.rng.below(40) as usize;
                // Line noise without STX, so it cannot look like a frame start.
                bytes.extend((0..n).map(|_| 3 + self.rng.below(253) as u8));
                shared.stats.garbage_runs.fetch_add(1, Ordering::Relaxed);
            }
            if due(f.bad_length_every, FaultKind::BadLength) && bytes.len() > 20 {
                if bytes[0..4] == [2, 2, 2, 2] {
                    let len = u32::from_be_bytes([bytes[4], bytes[5], bytes[6], bytes[7]]);
                    bytes[4..8].copy_from_slice(&(len + 40_000).to_be_bytes());
                } else {
                    bytes.pop(); // the ETX
                }
                shared.stats.corrupted.fetch_add(1, Ordering::Relaxed);
                intact = false;
            }
        }
        if let Some(n) = f.trickle {
            for chunk in bytes.chunks(n.max(1)) {
                self.stream.write_all(chunk)?;
                std::thread::sleep(Duration::from_micros(200));
            }
            return Ok(intact);
        }
        if fragment {
            let mut at = 0;
            while at < bytes.len() {
                let n = (1 + self.rng.below(64) as usize).min(bytes.len() - at);
                self.stream.write_all(&bytes[at..at + n])?;
                at += n;
                if self.rng.below(8) == 0 {
                    std::thread::sleep(Duration::from_micros(300));
                }
            }
            return Ok(intact);
        }
        self.stream.write_all(&bytes)?;
        Ok(intact)
    }
}

/// Serves one connection until it closes, the simulator stops or a fault ends it.
fn serve(stream: TcpStream, shared: &Arc<Shared>) -> io::Result<()> {
    stream.set_nodelay(true)?;
    stream.set_read_timeout(Some(Duration::from_millis(2)))?;
    let generation = shared.device().generation;
    let mut reader = stream.try_clone()?;
    let mut writer = Writer {
        stream,
        rng: Rng::new(shared.cfg.seed ^ shared.stats.connections.load(Ordering::Relaxed)),
        scan_telegrams: 0,
        force: None,
    };
    let mut decoder = FrameDecoder::new();
    let mut responder = Responder::new();
    let mut buf = vec![0u8; 16 * 1024];
    let mut scans: Option<(Receiver<Arc<ScanData>>, Dialect)> = None;
    let mut dialect = Dialect::B;
    let mut last_events = Instant::now();
    let mut encoder_socket: Option<(UdpSocket, SocketAddr, u16)> = None;
    let mut pace: Option<(Instant, f64)> = None;
    let mut nonblocking = false;
    loop {
        if shared.stop.load(Ordering::SeqCst) {
            return Ok(());
        }
        {
            let dev = shared.device();
            if dev.generation != generation || dev.power_off_until.is_some() {
                return Ok(()); // power cycle: the connection dies with the device
            }
        }
        // While streaming a read must not wait: a 2 ms read timeout rounds up to a scheduler tick
        // (4 ms here). On the virtual clock it held the stream to ~120 scans/s; in real time it
        // delayed each scan by up to a tick, so lines reached the daemon with ±4 ms of jitter a
        // device does not have. Streaming, this loop waits on the scans instead (below).
        let streaming_wait = responder.streaming && (shared.cfg.virtual_clock || scans.is_some());
        if streaming_wait != nonblocking {
            reader.set_nonblocking(streaming_wait)?;
            nonblocking = streaming_wait;
        }
        match reader.read(&mut buf) {
            Ok(0) => return Ok(()),
            Ok(n) => decoder.push(&buf[..n]),
            Err(e)
                if matches!(
                    e.kind(),
                    io::ErrorKind::WouldBlock | io::ErrorKind::TimedOut
                ) =>
            {
                decoder.settle()
            }
            Err(e) => return Err(e),
        }
        while let Some(item) = decoder.next_frame() {
            let Ok(frame) = item else { continue };
            let t = match Telegram::decode(&frame) {
                Ok(t) => t,
                Err(e) => {
                    // A real device answers what it cannot read; silence makes a client wait for
                    // its timeout (SICK's driver, 10 s) and start over.
                    log::info!("sick-sim: cannot read a request: {e}");
                    if let Some(answer) = refusal(&frame, &e) {
                        writer.write(shared, answer.encode(), false)?;
                    }
                    continue;
                }
            };
            dialect = t.dialect;
            let replies = {
                let mut dev = shared.device();
                let before = responder.streaming;
                let replies = responder.handle(&mut dev.state, &t);
                if responder.streaming && !before && !shared.cfg.virtual_clock {
                    let (tx, rx) = sync_channel(64);
                    dev.subscribers.push(tx);
                    scans = Some((rx, t.dialect));
                }
                replies
            };
            if !responder.streaming {
                scans = None;
            }
            for r in replies {
                match r {
                    Reply::Send(answer) => {
                        writer.write(shared, answer.encode(), false)?;
                    }
                    Reply::PollScan => {
                        let scan = {
                            let mut dev = shared.device();
                            make_scan(shared, &mut dev)
                        };
                        if let Some((_, s)) = scan {
                            let mut poll = Telegram::scan_event(dialect, (*s).clone());
                            poll.kind = CommandType::Sra;
                            writer.write(shared, poll.encode(), true)?;
                        }
                    }
                }
            }
        }
        // Recorded I/O events, once a second, for what the client subscribed.
        if !responder.events.is_empty() && last_events.elapsed() >= Duration::from_secs(1) {
            last_events = Instant::now();
            for (name, hex) in recorded_events(shared.cfg.model.kind) {
                if responder.events.iter().any(|e| e == name) {
                    writer.write(
                        shared,
                        raw_answer(dialect, CommandType::Ssn, name, hex).encode(),
                        false,
                    )?;
                }
            }
        }
        if !responder.streaming {
            continue;
        }
        if shared.cfg.virtual_clock {
            // As fast as the client reads: the blocking write is the clock.
            let made = {
                let mut dev = shared.device();
                if dev.state.measuring {
                    make_scan(shared, &mut dev).map(|(t, s)| (t, s, dev.state.active.period_s()))
                } else {
                    None
                }
            };
            if let Some((t, scan, period)) = made {
                if let Some(speed) = shared.cfg.speed.filter(|s| *s > 0.0) {
                    // Paced from this connection's first scan: sim second t goes out (t − t₀) /
                    // speed after it, so an outage does not come back as a burst.
                    let (wall0, t0) = *pace.get_or_insert((Instant::now(), t));
                    let due = wall0 + Duration::from_secs_f64((t - t0).max(0.0) / speed);
                    let now = Instant::now();
                    if due > now {
                        std::thread::sleep(due - now);
                    }
                }
                if let Some(target) = shared.cfg.encoder_udp {
                    send_virtual_encoder(shared, &mut encoder_socket, target, t, period);
                }
                if !deliver(shared, &mut writer, &scan, dialect)? {
                    return Ok(());
                }
            }
            continue;
        }
        if let Some((rx, d)) = &scans {
            let d = *d;
            // Sent the moment the device clock makes it; requests are read between scans.
            let first = match rx.recv_timeout(Duration::from_millis(2)) {
                Ok(scan) => Some(scan),
                Err(RecvTimeoutError::Timeout) => None,
                Err(RecvTimeoutError::Disconnected) => {
                    scans = None;
                    None
                }
            };
            for scan in first.into_iter().chain(std::iter::from_fn(|| {
                scans.as_ref().and_then(|(rx, _)| rx.try_recv().ok())
            })) {
                if !deliver(shared, &mut writer, &scan, d)? {
                    return Ok(());
                }
            }
        }
    }
}

fn send_virtual_encoder(
    shared: &Shared,
    socket: &mut Option<(UdpSocket, SocketAddr, u16)>,
    target: SocketAddr,
    t: f64,
    period: f64,
) {
    if socket.is_none() {
        *socket = UdpSocket::bind(SocketAddr::new(target.ip(), 0))
            .ok()
            .map(|s| (s, target, 0));
    }
    let Some((sock, target, seq)) = socket else {
        return;
    };
    let n = (shared.cfg.encoder_rate_hz * period).ceil().max(1.0) as usize;
    let dev = shared.device();
    for i in 0..n {
        let d = encoder_datagram(shared, &dev, t + period * i as f64 / n as f64, *seq);
        if sock.send_to(&d.encode(), *target).is_ok() {
            shared
                .stats
                .encoder_datagrams
                .fetch_add(1, Ordering::Relaxed);
        }
        *seq = seq.wrapping_add(1);
    }
}

/// Writes one scan, applying the scan-count faults. `Ok(false)`: the connection is to be closed.
fn deliver(
    shared: &Shared,
    writer: &mut Writer,
    scan: &ScanData,
    dialect: Dialect,
) -> io::Result<bool> {
    let f = &shared.cfg.faults;
    let sent = shared.stats.scans_sent.load(Ordering::Relaxed);
    let planned = f.plan.as_ref().and_then(|plan| {
        let mut g = shared.plan.lock().unwrap_or_else(|p| p.into_inner());
        let (next_at, rng) = &mut *g;
        let fired: u64 = shared
            .stats
            .plan_fired
            .iter()
            .map(|n| n.load(Ordering::Relaxed))
            .sum();
        if sent < *next_at
            || plan.kinds.is_empty()
            || plan.limit.is_some_and(|l| fired >= l)
            || shared.plan_off.load(Ordering::SeqCst)
        {
            return None;
        }
        let kind = plan.kinds[rng.below(plan.kinds.len() as u64) as usize];
        *next_at = sent + plan_gap(plan, rng);
        let i = FaultKind::ALL.iter().position(|k| *k == kind).unwrap_or(0);
        shared.stats.plan_fired[i].fetch_add(1, Ordering::Relaxed);
        Some((kind, plan.outage))
    });
    if let Some((kind, _)) = planned {
        log::info!(
            "sick-sim: planned fault after {sent} scans, on scan counter {}: {}",
            scan.scan_counter,
            kind.name()
        );
    }
    let close = planned.is_some_and(|(k, _)| k == FaultKind::Close);
    if close
        || (f.close_after.is_some_and(|n| sent >= n)
            && !shared.fired_close.swap(true, Ordering::SeqCst))
    {
        if !close {
            shared.stats.faults_fired.fetch_add(1, Ordering::Relaxed);
            log::info!("sick-sim: fault: closing the connection after {sent} scans");
        }
        // Between telegrams: the scan just made never goes out.
        shared.stats.destroy_one();
        let _ = writer.stream.shutdown(std::net::Shutdown::Both);
        if close {
            shared.stats.recovered(FaultKind::Close);
        }
        return Ok(false);
    }
    if let Some((FaultKind::Stall, outage)) = planned {
        // Nothing for the outage, then the connection is reset: the scan held back never goes
        // out, so no byte of it can reach a client that gave up waiting.
        std::thread::sleep(outage);
        shared.stats.destroy_one();
        shared.stats.recovered(FaultKind::Stall);
        let _ = writer.stream.shutdown(std::net::Shutdown::Both);
        return Ok(false);
    }
    if let Some((n, how_long)) = f.silent
        && sent >= n
        && !shared.fired_silent.swap(true, Ordering::SeqCst)
    {
        shared.stats.faults_fired.fetch_add(1, Ordering::Relaxed);
        log::info!("sick-sim: fault: silent for {how_long:?}");
        std::thread::sleep(how_long);
        shared.stats.destroy_one();
        return Ok(true);
    }
    let power = planned.and_then(|(k, outage)| (k == FaultKind::PowerCycle).then_some(outage));
    let power = power.or_else(|| {
        f.power_cycle
            .filter(|(n, _)| sent >= *n && !shared.fired_power.swap(true, Ordering::SeqCst))
            .map(|(_, d)| {
                shared.stats.faults_fired.fetch_add(1, Ordering::Relaxed);
                d
            })
    });
    if let Some(how_long) = power {
        log::info!("sick-sim: fault: power cycle, off for {how_long:?}");
        // The scan just made, and any destroyed since the last one written, are followed by a
        // counter that starts again: no client can count them.
        shared.stats.destroy_one();
        shared.stats.restarted();
        let mut dev = shared.device();
        dev.power_off_until = Some(Instant::now() + how_long);
        dev.generation += 1;
        dev.subscribers.clear();
        let _ = writer.stream.shutdown(std::net::Shutdown::Both);
        return Ok(false);
    }
    writer.force = planned.map(|(k, _)| k);
    let intact = writer.write(
        shared,
        Telegram::scan_event(dialect, scan.clone()).encode(),
        true,
    )?;
    if intact {
        shared.stats.written_one();
    } else {
        shared.stats.destroy_one();
    }
    shared.stats.scans_sent.fetch_add(1, Ordering::Relaxed);
    Ok(true)
}

/// Scans until the plan's next fault: from half to one and a half times its mean.
fn plan_gap(plan: &FaultPlan, rng: &mut Rng) -> u64 {
    let mean = plan.every_scans.max(1);
    mean / 2 + rng.below(mean + 1)
}
