//! Writes the speed measurements' input cloud: one sweep of a tilting 2D lidar over the paper's
//! twin cones (h 3 m, r 6 m, 4.4 m apart) on flat ground, as XYZ text. The scanner stands 12 m
//! before the pile, 2 m up; 360 beams over ±45°, lines tilted from −35° upwards, 1 cm of range
//! noise, until N points have hit: dense near the scanner, sparse on the far flanks, as a real
//! sweep is (the 50k-point cloud holds about 7 000 voxels). With `--grid`, the scorer bench's
//! cloud instead: the same pile sampled every 0.1 m over a square, one point per voxel (a worst
//! case: 50k points are 50k voxels).
//!
//! ```sh
//! cargo run --release -p pilepose-tools --example tilt_cloud -- 50000 /tmp/tilt50k.xyz
//! time target/release/pile-eval score /tmp/tilt50k.xyz
//! cargo run --release -p pilepose-tools --example tilt_cloud -- 50000 /tmp/grid50k.xyz --grid
//! ```

use glam::DVec3;
use scorer::rng::Rng;
use std::io::Write;

const SCANNER: DVec3 = DVec3::new(-12.0, 0.0, 2.0);
const BEAMS: usize = 360;

fn height(x: f64, y: f64) -> f64 {
    let cone = |cy: f64| 3.0 * (1.0 - (x * x + (y - cy) * (y - cy)).sqrt() / 6.0);
    cone(2.2).max(cone(-2.2)).max(0.0)
}

/// The range at which a beam along `d` first meets the surface: marched in 5 cm steps, then
/// bisected.
fn cast(d: DVec3) -> Option<f64> {
    let below = |t: f64| {
        let p = SCANNER + d * t;
        p.z <= height(p.x, p.y)
    };
    let mut t = 0.5;
    while t < 40.0 {
        if below(t) {
            let (mut lo, mut hi) = (t - 0.05, t);
            for _ in 0..20 {
                let mid = 0.5 * (lo + hi);
                if below(mid) {
                    hi = mid;
                } else {
                    lo = mid;
                }
            }
            return Some(hi);
        }
        t += 0.05;
    }
    None
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let (n, out, grid) = match args.as_slice() {
        [n, out] => (n, out, false),
        [n, out, flag] if flag == "--grid" => (n, out, true),
        _ => {
            eprintln!("usage: tilt_cloud POINTS OUT.xyz [--grid]");
            std::process::exit(2);
        }
    };
    let Ok(n) = n.parse::<usize>() else {
        eprintln!("POINTS must be a count, got {n:?}");
        std::process::exit(2);
    };
    let mut rng = Rng::new(7);
    // A normal deviate from two uniforms (Box–Muller).
    let mut gauss = || {
        let u = ((rng.next_u64() >> 11) as f64 + 1.0) / (1u64 << 53) as f64;
        let v = (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
        (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
    };
    let points = if grid {
        lattice(n, &mut gauss)
    } else {
        sweep(n, &mut gauss)
    };
    let mut text = Vec::with_capacity(points.len() * 24);
    for p in &points {
        let _ = writeln!(text, "{:.4} {:.4} {:.4}", p.x, p.y, p.z);
    }
    if let Err(e) = std::fs::write(out, text) {
        eprintln!("{out}: {e}");
        std::process::exit(1);
    }
    eprintln!("{} points to {out}", points.len());
}

/// The bench's lattice: a square of `n` points 0.1 m apart, 1 cm of height noise.
fn lattice(n: usize, gauss: &mut impl FnMut() -> f64) -> Vec<DVec3> {
    let k = (n as f64).sqrt() as i32;
    let side = f64::from(k) * 0.1;
    let mut points = Vec::with_capacity(n);
    for i in 0..k {
        for j in 0..k {
            let x = -side / 2.0 + f64::from(i) * 0.1 + 0.013;
            let y = -side / 2.0 + f64::from(j) * 0.1 + 0.017;
            points.push(DVec3::new(x, y, height(x, y) + 0.01 * gauss()));
        }
    }
    points
}

/// One sweep of the tilting scanner, until `n` beams have hit.
fn sweep(n: usize, gauss: &mut impl FnMut() -> f64) -> Vec<DVec3> {
    let lines = (n as f64 / (BEAMS as f64 * 0.8)).max(1.0) as usize;
    let mut points = Vec::with_capacity(n);
    'sweep: for line in 0..lines {
        let tilt = (-35.0 + 33.0 * line as f64 / (lines.max(2) - 1) as f64).to_radians();
        for beam in 0..BEAMS {
            let azimuth = (-45.0 + 90.0 * beam as f64 / (BEAMS - 1) as f64).to_radians();
            let d = DVec3::new(
                tilt.cos() * azimuth.cos(),
                tilt.cos() * azimuth.sin(),
                tilt.sin(),
            );
            if let Some(r) = cast(d) {
                points.push(SCANNER + d * (r + 0.01 * gauss()));
                if points.len() == n {
                    break 'sweep;
                }
            }
        }
    }
    points
}
