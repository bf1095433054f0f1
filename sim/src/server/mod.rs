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

mod config;
mod connection;
mod device;
mod encoder;
mod faults;
mod localisation;
mod stats;

pub use config::SimConfig;
use connection::*;
use device::*;
use encoder::*;
use faults::plan_gap;
pub use faults::{FaultKind, FaultPlan, Faults, Recovery};
use localisation::*;
pub use stats::SimStats;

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
