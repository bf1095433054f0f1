//! How fast the simulator generates scans: ray casting every beam of a scan of `twin-cones` and
//! building the telegram, per device model (`cargo bench -p pilepose-sim --bench sim`). Items are
//! scans; compare with the device rates (LMS111 50/s, LMS511 up to 100/s, TiM781 15/s).

use divan::counter::ItemsCount;
use pilepose_sim::device::DeviceModel;
use pilepose_sim::scanner::{ScanGenerator, ScanSettings, ScanStamp, ScannerConfig};
use pilepose_sim::scene::Scene;

fn main() {
    divan::main();
}

const SCANS: usize = 50;

#[divan::bench(args = ["lms111", "lms511", "tim781"], sample_count = 10)]
fn scans(bencher: divan::Bencher, device: &str) {
    let model = DeviceModel::parse(device).expect("model");
    let settings = ScanSettings::defaults(&model);
    let scene = Scene::builtin("twin-cones").expect("scene");
    let mut generator = ScanGenerator::new(model, &scene, ScannerConfig::default(), 1);
    bencher.counter(ItemsCount::new(SCANS)).bench_local(|| {
        let mut beams = 0;
        for k in 0..SCANS {
            let (scan, _) = generator.scan(
                k as f64 * settings.period_s(),
                &settings,
                ScanStamp::default(),
            );
            beams += scan.beam_count();
        }
        beams
    });
}

#[divan::bench(args = ["lms111", "lms511", "tim781"], sample_count = 10)]
fn scans_encoded_cola_b(bencher: divan::Bencher, device: &str) {
    let model = DeviceModel::parse(device).expect("model");
    let settings = ScanSettings::defaults(&model);
    let scene = Scene::builtin("twin-cones").expect("scene");
    let mut generator = ScanGenerator::new(model, &scene, ScannerConfig::default(), 1);
    bencher.counter(ItemsCount::new(SCANS)).bench_local(|| {
        let mut bytes = 0;
        for k in 0..SCANS {
            let (scan, _) = generator.scan(
                k as f64 * settings.period_s(),
                &settings,
                ScanStamp::default(),
            );
            bytes += driver_sick::Telegram::scan_event(driver_sick::Dialect::B, scan)
                .encode()
                .len();
        }
        bytes
    });
}
