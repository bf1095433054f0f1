//! How far Table I can be trusted: beside the paper's normalised statistic, an absolute one, and
//! the statistic's sensitivity to which edge points it is taken over.
//!
//! Table I divides each point's scan-to-scan spread by the spread of the quantity over all edge
//! points and scans. A quantity that hardly varies along the edge (D_C on a cone's flank) then
//! looks inconsistent whatever its noise, and the figure moves with the pose set: leave out the
//! crease between the cones, whose values differ most, and the normaliser shrinks. So each
//! quantity also gets:
//!
//! - **relative spread**: the per-pose standard deviation over the scans (mean over the poses)
//!   divided by the quantity's typical magnitude (the mean |value| over every pose and scan): how
//!   much one scan's reading of a pose is off, in the quantity's own terms;
//! - **Table I's statistic over three pose sets**: all edge points, without the crease
//!   (|y| ≥ 1 m), and the flanks only (|y| ≥ 3 m).

use super::consistency::normalised_deviation;
use super::edge::EdgePoint;

/// Which edge points (by their y, m) a pose set keeps.
pub type Keep = fn(f64) -> bool;

/// The pose sets, by the edge point's y (m).
pub const POSE_SETS: [(&str, Keep); 3] = [
    ("all edge points", |_| true),
    ("without the crease (|y| ≥ 1 m)", |y| y.abs() >= 1.0),
    ("flanks only (|y| ≥ 3 m)", |y| y.abs() >= 3.0),
];

/// What [`measure`] finds for `N` quantities.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Trust<const N: usize> {
    /// Table I's statistic over each of [`POSE_SETS`].
    pub sets: [[f64; N]; 3],
    /// Per-pose standard deviation over the typical magnitude.
    pub relative: [f64; N],
}

/// The per-pose standard deviation over the scans (sample, mean over the poses with two or more
/// finite values) divided by the mean |value| over every finite value; NaN if there are none.
pub fn relative_spread<const N: usize>(values: &[Vec<[f64; N]>]) -> [f64; N] {
    let mut out = [f64::NAN; N];
    let points = values.first().map_or(0, Vec::len);
    for (q, slot) in out.iter_mut().enumerate() {
        let all = super::consistency::finite_of(values, q);
        if all.is_empty() {
            continue;
        }
        let magnitude = all.iter().map(|v| v.abs()).sum::<f64>() / all.len() as f64;
        let mut sds = Vec::new();
        for p in 0..points {
            let v: Vec<f64> = values
                .iter()
                .filter_map(|s| s.get(p).map(|x| x[q]))
                .filter(|v| v.is_finite())
                .collect();
            sds.extend(super::consistency::sample_sd(&v));
        }
        if !sds.is_empty() && magnitude > 0.0 {
            *slot = sds.iter().sum::<f64>() / sds.len() as f64 / magnitude;
        }
    }
    out
}

/// Both figures for `values[scan][point][quantity]` at `edge` (the same points, in order).
pub fn measure<const N: usize>(values: &[Vec<[f64; N]>], edge: &[EdgePoint]) -> Trust<N> {
    let mut sets = [[f64::NAN; N]; 3];
    for (k, (_, keep)) in POSE_SETS.iter().enumerate() {
        let picked: Vec<Vec<[f64; N]>> = values
            .iter()
            .map(|scan| {
                scan.iter()
                    .zip(edge)
                    .filter(|(_, e)| keep(e.y))
                    .map(|(v, _)| *v)
                    .collect()
            })
            .collect();
        sets[k] = normalised_deviation(&picked);
    }
    Trust {
        sets,
        relative: relative_spread(values),
    }
}

/// The mean of several seeds' figures, value by value (NaNs left out).
pub fn mean<const N: usize>(runs: &[Trust<N>]) -> Trust<N> {
    let avg = |f: &dyn Fn(&Trust<N>) -> f64| {
        let v: Vec<f64> = runs.iter().map(f).filter(|v| v.is_finite()).collect();
        if v.is_empty() {
            f64::NAN
        } else {
            v.iter().sum::<f64>() / v.len() as f64
        }
    };
    let mut out = Trust {
        sets: [[f64::NAN; N]; 3],
        relative: [f64::NAN; N],
    };
    for q in 0..N {
        for k in 0..3 {
            out.sets[k][q] = avg(&|t| t.sets[k][q]);
        }
        out.relative[q] = avg(&|t| t.relative[q]);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::DVec2;

    fn edge(ys: &[f64]) -> Vec<EdgePoint> {
        ys.iter()
            .map(|&y| EdgePoint {
                y,
                at: DVec2::new(8.0, y),
                heading: 0.0,
            })
            .collect()
    }

    #[test]
    fn the_relative_spread_is_the_noise_over_the_magnitude() {
        // Two poses at 2 and 4, each read ±0.1 over two scans: per-pose SD 0.1414, magnitude 3.
        let values = vec![vec![[1.9], [3.9]], vec![[2.1], [4.1]]];
        let r = relative_spread(&values)[0];
        assert!((r - 0.02f64.sqrt() / 3.0).abs() < 1e-12, "{r}");
        // Scaling the quantity leaves it alone; the normalised statistic too.
        let scaled: Vec<Vec<[f64; 1]>> = values
            .iter()
            .map(|s| s.iter().map(|p| [p[0] * 7.0]).collect())
            .collect();
        assert!((relative_spread(&scaled)[0] - r).abs() < 1e-12);
    }

    #[test]
    fn a_quantity_flat_along_the_edge_but_for_the_crease_looks_worse_without_it() {
        // At the crease (y = 0) the value is 5, elsewhere 1, each read with the same ±0.05.
        let ys = [-4.0, -2.0, 0.0, 2.0, 4.0];
        let scan = |e: f64| -> Vec<[f64; 1]> {
            ys.iter()
                .map(|&y| [if y == 0.0 { 5.0 } else { 1.0 } + e])
                .collect()
        };
        let values = vec![scan(-0.05), scan(0.05)];
        let t = measure(&values, &edge(&ys));
        // All points: the crease spreads the normaliser, so the noise looks small…
        assert!(t.sets[0][0] < 0.1, "{:?}", t.sets);
        // …without it the same noise is all the spread there is.
        assert!(t.sets[1][0] > 0.6, "{:?}", t.sets);
        assert!(t.sets[2][0] > 0.6, "{:?}", t.sets);
        // The absolute figure does not care: 0.0707 over a magnitude of 1.8.
        assert!(
            (t.relative[0] - 0.005f64.sqrt() / 1.8).abs() < 1e-9,
            "{}",
            t.relative[0]
        );
    }
}
