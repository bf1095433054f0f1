//! A developer's probe: sick-sim's scan generator straight into the live scorer (no TCP, no
//! iceoryx2, the truth tilt per beam), printing three sweeps: stage times, ground, classes, the
//! published candidates and how the pile's true flank was classified.
//!
//! `cargo run --release -p pilepose-tools --example scorer_probe -- far-pile`
use pilepose_tools::sim::device::DeviceModel;
use pilepose_tools::sim::scanner::{ScanGenerator, ScanSettings, ScanStamp};
use pilepose_tools::sim::scene::Scene;
use scorer::geometry::MountParams;
use scorer::incremental::{Echo, LineMeta, Scorer};
use scorer::params::Params;

fn main() {
    let scene_name = std::env::args().nth(1).unwrap_or("twin-cones".into());
    let model = DeviceModel::parse("lms111").unwrap();
    let scene = Scene::builtin(&scene_name).unwrap();
    let scanner = scene.scanner.clone().unwrap_or_default();
    let settings = ScanSettings::defaults(&model);
    let mut g = ScanGenerator::new(model, &scene, scanner.clone(), 1);
    let mount = MountParams {
        tilt_axis_position: scanner.position,
        tilt_axis_rpy_deg: [0.0, 0.0, scanner.yaw_deg],
        tilt_axis_quaternion: None,
        lidar_position: scanner.mount_offset,
        lidar_rpy_deg: [0.0; 3],
    };
    let mut params = Params::default();
    params.detect.widen_sparse = std::env::var("PROBE_NO_WIDEN").is_err();
    let mut s = Scorer::new(params, &mount);
    let period = settings.period_s();
    let dt = 1.0 / settings.shot_rate_hz();
    let half = scanner.half_period_s();
    let mut t = 0.0;
    let mut outs = 0;
    while outs < 3 {
        let (scan, truth) = g.scan(t, &settings, ScanStamp::default());
        let d = scan.dist1().unwrap();
        let n = d.values.len();
        let sweep = (t / half).floor() as u64;
        let ends = ((t + n as f64 * dt) / half).floor() as u64 != sweep;
        let meta = LineMeta {
            sweep_id: sweep,
            first_beam_ns: (t * 1e9) as u64,
            beam_interval_ns: dt * 1e9,
            start_angle_rad: truth[0].theta,
            step_rad: truth[1].theta - truth[0].theta,
            beam_count: n,
            echo_count: 1,
            ends_sweep: ends,
        };
        let echoes: Vec<Echo> = (0..n)
            .map(|i| Echo {
                range_m: f32::from(d.values[i]) / 1000.0,
                tilt_rad: truth[i].tilt as f32,
                rssi: 0,
            })
            .collect();
        if let Some(o) = s.push_line(&meta, &echoes) {
            outs += 1;
            let r = &o.result;
            println!(
                "sweep {} lines {} voxels {} flush {:.1} ms times {:?}",
                o.sweep_id, o.lines, o.voxels, o.flush_ms, r.times
            );
            println!(
                "  ground {:?}",
                r.ground.map(|g| (
                    g.plane.normal,
                    g.plane.offset,
                    g.inlier_fraction,
                    g.hypotheses
                ))
            );
            println!(
                "  counts {:?} piles {} volume {:.1} feet {} candidates {}",
                r.counts,
                r.piles,
                r.pile_volume,
                r.feet,
                r.candidates.len()
            );
            for &i in &o.top {
                let c = &r.candidates[i];
                println!(
                    "   ({:6.2},{:6.2}) h {:6.1}° off {:4} score {:.3} q {:?}",
                    c.position.x,
                    c.position.y,
                    c.heading.to_degrees(),
                    c.offset_deg,
                    c.score,
                    c.q.paper().map(|v| (v * 1000.0).round() / 1000.0)
                );
            }
            println!("  choice {:?}", o.choice);
            let mut hist = [0usize; 5];
            let mut neigh = Vec::new();
            for (p, c) in o.points.iter().zip(&o.result.classes) {
                if scene.on_pile(p.position, 0.05, 0.0)
                    && p.position.z - scene.ground.height_at(p.position.truncate()) > 0.5
                {
                    hist[*c as usize] += 1;
                    neigh.push(p.feature.map_or(0, |f| f.neighbours));
                }
            }
            neigh.sort();
            println!(
                "  flank classes {:?}, neighbours median {} p10 {}",
                hist,
                neigh.get(neigh.len() / 2).copied().unwrap_or(0),
                neigh.get(neigh.len() / 10).copied().unwrap_or(0)
            );
        }
        t += period;
    }
}
