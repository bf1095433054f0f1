//! What a simulator is told: the device, the scene, the clock, the faults, the machine's motion.

use super::*;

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
