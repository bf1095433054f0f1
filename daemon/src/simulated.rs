//! `pileposed run --sim`: a simulated SICK device (the `pilepose-sim` crate) started in-process on
//! a loopback port, and the configuration that drives the daemon against it. Only in builds with
//! the `sim` feature (the default); a packaged daemon can leave the simulator out.

use pilepose_config::{Config, TiltSource};
use pilepose_sim::device::DeviceModel;
use pilepose_sim::scanner::{SiteFrame, VehiclePath};
use pilepose_sim::scene::{Scene, Scoop};
use pilepose_sim::server::{self, SimConfig};
use std::net::SocketAddr;

/// A running simulator; dropping it stops it.
pub type Handle = server::SimHandle;

pub use pilepose_sim::cli::{parse_approach, parse_scoop, parse_site};

/// Why the simulator could not start: the exit status it deserves (2: a bad option, 1: the
/// simulator failed) and what to say.
pub type StartError = (i32, String);

/// What `run --sim` can be told beyond the device and scene.
#[derive(Debug, Clone, Default)]
pub struct Options {
    /// iceoryx2 prefix.
    pub prefix: Option<String>,
    /// A drive from, to, at speed.
    pub approach: Option<(f64, f64, f64)>,
    /// Bucket bites.
    pub scoops: Vec<Scoop>,
    /// Where the scene lies in the world the poses are published in.
    pub site: SiteFrame,
    /// No poses before this sim second.
    pub poses_after_s: f64,
    /// Another process drives the machine: read its poses instead of publishing them.
    pub follow_poses: bool,
    /// Scan frequency, Hz (`None`: the device's default).
    pub frequency_hz: Option<f64>,
}

/// The device's scan configuration at `f` Hz, at the finest resolution it allows there, over
/// its whole field of view; an error names the frequencies it has.
pub fn scan_config(model: &DeviceModel, f: f64) -> Result<driver_sick::ScanConfig, String> {
    let freq = (f * 100.0).round() as u32;
    // The finest resolution the device allows at that frequency.
    let Some(res) = model
        .modes
        .iter()
        .filter(|m| m.0 == freq)
        .map(|m| m.1)
        .min()
    else {
        let mut have: Vec<String> = model
            .modes
            .iter()
            .map(|m| format!("{}", f64::from(m.0) / 100.0))
            .collect();
        have.dedup();
        return Err(format!(
            "--frequency-hz {f}: the simulated {:?} scans at {} Hz",
            model.kind,
            have.join(", ")
        ));
    };
    Ok(driver_sick::ScanConfig {
        frequency: freq,
        sectors: vec![driver_sick::Sector {
            resolution: res,
            start: model.fov.0,
            stop: model.fov.1,
        }],
    })
}

/// Makes `cfg` ask the device for `f` Hz (as [`scan_config`] picks it).
pub fn set_frequency(cfg: &mut Config, model: &DeviceModel, f: f64) -> Result<(), String> {
    let sc = scan_config(model, f)?;
    cfg.lidar.scan_frequency_hz = Some(f);
    cfg.lidar.angular_resolution_deg = Some(f64::from(sc.sectors[0].resolution) / 10_000.0);
    Ok(())
}

/// Starts a simulator on a loopback port and returns the configuration that drives it.
pub fn start(device: &str, scene: &str, o: Options) -> Result<(Config, Handle), StartError> {
    let Options {
        prefix,
        approach,
        scoops,
        site,
        poses_after_s,
        follow_poses,
        frequency_hz,
    } = o;
    if follow_poses && approach.is_some() {
        return Err((
            2,
            "--follow-poses and --approach both say who drives the machine: give one".to_owned(),
        ));
    }
    let prefix = prefix.as_deref();
    let model = DeviceModel::parse(device).ok_or_else(|| {
        (
            2,
            format!("--device {device:?} is not lms111, lms511 or tim781"),
        )
    })?;
    if let Some(f) = frequency_hz {
        scan_config(&model, f).map_err(|e| (2, e))?;
    }
    let mut scene = Scene::load(scene).map_err(|e| (2, e.to_string()))?;
    scene.scoops.extend(scoops);
    let mut sc = SimConfig::new(model, scene);
    sc.listen = SocketAddr::from(([127, 0, 0, 1], 0));
    if let Some((from, to, speed)) = approach {
        sc.path = Some(
            VehiclePath::approach(&sc.scene, &sc.scanner, from, to, speed)
                .ok_or((2, "--approach: no pile ahead of the scanner".to_owned()))?,
        );
    }
    // The simulated machine's localisation publishes where the daemon listens; or, when another
    // process drives the machine, the simulator reads what it publishes there.
    sc.pose_prefix = Some(prefix.unwrap_or("iox2_").to_owned());
    sc.follow_poses = follow_poses;
    sc.site = site;
    sc.poses_after_s = poses_after_s;
    let fixed_mount = device.starts_with("tim");
    if fixed_mount {
        // A TiM has no encoder inputs: simulate a fixed mount, pitched 15° down, and tell the daemon.
        sc.scanner.sweep_speed_deg_s = 0.0;
        sc.scanner.tilt_min_deg = 15.0;
        sc.scanner.tilt_max_deg = 16.0;
    }
    let scanner = sc.scanner.clone();
    let model = sc.model.clone();
    let handle = server::start(sc).map_err(|e| (1, format!("cannot start the simulator: {e}")))?;
    let mut cfg = Config::default();
    cfg.lidar.address = handle.addr.to_string();
    if fixed_mount {
        cfg.lidar.password_hash = "6FD62C05".into();
        cfg.tilt.source = TiltSource::None;
        cfg.tilt.fixed_deg = scanner.tilt_min_deg;
    }
    // The simulated tilt unit is mounted where the scanner config puts it.
    cfg.mount.tilt_axis_position = scanner.position;
    cfg.mount.tilt_axis_rpy_deg = [0.0, 0.0, scanner.yaw_deg];
    cfg.mount.lidar_position = scanner.mount_offset;
    cfg.tilt.ticks_per_rad = scanner.ticks_per_rad;
    cfg.tilt.offset_ticks = scanner.encoder_offset_ticks;
    cfg.tilt.direction = scanner.encoder_direction;
    if let Some(p) = prefix {
        cfg.ipc.prefix = p.to_owned();
    }
    if let Some(f) = frequency_hz {
        set_frequency(&mut cfg, &model, f).map_err(|e| (2, e))?;
    }
    Ok((cfg, handle))
}

/// `pileposed run --sim` inside this process: the simulator and the daemon's threads, stopped
/// when dropped (or by [`InProcess::stop`]). For tests and tools that want a daemon to talk to
/// without a second process.
pub struct InProcess {
    stop: std::sync::Arc<std::sync::atomic::AtomicBool>,
    thread: Option<std::thread::JoinHandle<Result<(), String>>>,
    _sim: Handle,
    prefix: String,
}

impl InProcess {
    /// Starts the simulator and the daemon on it, under `o.prefix` (which it needs: the caller's
    /// subscribers must find it).
    pub fn start(device: &str, scene: &str, o: Options) -> Result<InProcess, StartError> {
        let prefix = o.prefix.clone().ok_or((
            2,
            "an in-process daemon needs its iceoryx2 prefix".to_owned(),
        ))?;
        let (cfg, sim) = start(device, scene, o)?;
        let signals = crate::app::Signals::default();
        let stop = signals.stop.clone();
        let thread = std::thread::spawn(move || crate::app::run(cfg, None, &signals));
        Ok(InProcess {
            stop,
            thread: Some(thread),
            _sim: sim,
            prefix,
        })
    }

    /// Its iceoryx2 prefix.
    pub fn prefix(&self) -> &str {
        &self.prefix
    }

    /// Stops the daemon's threads and returns how they ended (`Ok` on a second call too).
    pub fn stop(&mut self) -> Result<(), String> {
        self.stop.store(true, std::sync::atomic::Ordering::SeqCst);
        match self.thread.take() {
            Some(t) => t
                .join()
                .unwrap_or_else(|_| Err("the daemon's thread panicked".to_owned())),
            None => Ok(()),
        }
    }
}

impl Drop for InProcess {
    fn drop(&mut self) {
        let _ = self.stop();
    }
}
