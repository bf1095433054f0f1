//! A whole tilt sweep of a scene as world points, straight from the scan generator: for tests and
//! offline experiments that want a cloud without the wire (the wire path is the daemon's).

use crate::device::DeviceModel;
use crate::scanner::{ScanGenerator, ScanSettings, ScanStamp, ScannerConfig};
use crate::scene::Scene;
use glam::DVec3;

/// The points of one sweep (from the lower tilt limit to the upper) of `scene`, as the device's
/// default mode scans it, each placed with its beam's true tilt.
pub fn sweep_points(
    model: DeviceModel,
    scene: &Scene,
    scanner: &ScannerConfig,
    seed: u64,
) -> Vec<DVec3> {
    let settings = ScanSettings::defaults(&model);
    let mut g = ScanGenerator::new(model, scene, scanner.clone(), seed);
    let half = scanner.half_period_s();
    let (period, dt) = (settings.period_s(), 1.0 / settings.shot_rate_hz());
    let mut out = Vec::new();
    let mut t = 0.0;
    let end = if half.is_finite() { half } else { period };
    while t < end {
        let (scan, truth) = g.scan(t, &settings, ScanStamp::default());
        if let Some(d) = scan.dist1() {
            for (i, (&mm, b)) in d.values.iter().zip(&truth).enumerate() {
                if mm > 0 {
                    let r = f64::from(mm) / 1000.0;
                    let (o, dir) = g.beam_at(b.theta, b.tilt, t + i as f64 * dt);
                    out.push(o + dir * r);
                }
            }
        }
        t += period;
    }
    out
}
