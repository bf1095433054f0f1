//! "Is this point within `reach` of a pile point?", asked of every point of a sweep.
//!
//! The exact test scans the pile points in the 3 × 3 cells of edge `reach` around the query. Most
//! queries never need it: a finer grid (edge `reach / 8`) over the piles' box is classified once,
//! each fine cell *inside* (every point of it lies within `reach` of a pile point in some occupied
//! cell), *outside* (no occupied cell comes within `reach` of it) or on the boundary, and only
//! boundary cells take the exact test, over the pile points of the fine cells that can reach them.
//! So the answer is the exact test's, at a table lookup for most points (the scan was an eighth of
//! `pile-eval score`'s time on a 50k-point cloud).

use crate::cloud::{KeyMap, pack};
use glam::{DVec2, DVec3};

/// Fine cells per `reach`.
const FINE_PER_REACH: f64 = 8.0;
/// Above this many fine cells (piles kilometres apart) every query takes the exact test.
const MAX_FINE_CELLS: usize = 1 << 22;

const OUTSIDE: u8 = 0;
const BOUNDARY: u8 = 1;
const INSIDE: u8 = 2;

/// The fine cells' classes over the piles' box grown by `reach`.
#[derive(Debug, Clone)]
struct Classified {
    /// Fine cell (0, 0)'s index.
    x0: i64,
    y0: i64,
    width: usize,
    height: usize,
    inv: f64,
    class: Vec<u8>,
    /// The pile points by fine cell: cell i's are `points[start[i]..start[i + 1]]`.
    start: Vec<u32>,
    points: Vec<DVec2>,
}

impl Classified {
    fn build(piles: &[DVec2], reach: f64) -> Option<Classified> {
        let fine = reach / FINE_PER_REACH;
        let inv = 1.0 / fine;
        let cell = |p: DVec2| ((p.x * inv).floor() as i64, (p.y * inv).floor() as i64);
        let mut occupied: Vec<(i64, i64)> = piles.iter().map(|&p| cell(p)).collect();
        occupied.sort_unstable();
        occupied.dedup();
        // Cells whose nearest point is within reach of an occupied cell are at most k away.
        let k = FINE_PER_REACH as i64 + 1;
        let (mut lo, mut hi) = ((i64::MAX, i64::MAX), (i64::MIN, i64::MIN));
        for &(x, y) in &occupied {
            lo = (lo.0.min(x - k), lo.1.min(y - k));
            hi = (hi.0.max(x + k), hi.1.max(y + k));
        }
        let width = usize::try_from(hi.0.checked_sub(lo.0)?.checked_add(1)?).ok()?;
        let height = usize::try_from(hi.1.checked_sub(lo.1)?.checked_add(1)?).ok()?;
        if width.checked_mul(height)? > MAX_FINE_CELLS {
            return None;
        }
        let mut class = vec![OUTSIDE; width * height];
        // In fine-cell units: the farthest and the nearest two cells dx, dy apart come.
        let r2 = FINE_PER_REACH * FINE_PER_REACH;
        let far = |d: i64| (d.abs() + 1) as f64;
        let near = |d: i64| (d.abs() - 1).max(0) as f64;
        for &(x, y) in &occupied {
            for dy in -k..=k {
                for dx in -k..=k {
                    let c = if far(dx).powi(2) + far(dy).powi(2) <= r2 {
                        INSIDE
                    } else if near(dx).powi(2) + near(dy).powi(2) <= r2 {
                        BOUNDARY
                    } else {
                        continue;
                    };
                    let i = (y + dy - lo.1) as usize * width + (x + dx - lo.0) as usize;
                    class[i] = class[i].max(c);
                }
            }
        }
        // A counting sort of the points by cell.
        let index = |p: DVec2| {
            let (x, y) = cell(p);
            (y - lo.1) as usize * width + (x - lo.0) as usize
        };
        let mut start = vec![0u32; width * height + 1];
        for &p in piles {
            start[index(p) + 1] += 1;
        }
        for i in 1..start.len() {
            start[i] += start[i - 1];
        }
        let mut fill = start.clone();
        let mut points = vec![DVec2::ZERO; piles.len()];
        for &p in piles {
            let i = index(p);
            points[fill[i] as usize] = p;
            fill[i] += 1;
        }
        Some(Classified {
            x0: lo.0,
            y0: lo.1,
            width,
            height,
            inv,
            class,
            start,
            points,
        })
    }

    /// The exact test for a boundary cell's point: the pile points in the cells that can reach it.
    fn contains_exactly(&self, q: DVec2, reach: f64) -> bool {
        let (qx, qy) = (
            (q.x * self.inv).floor() as i64 - self.x0,
            (q.y * self.inv).floor() as i64 - self.y0,
        );
        let k = FINE_PER_REACH as i64 + 1;
        let r2 = reach * reach;
        let cells = FINE_PER_REACH * FINE_PER_REACH;
        let near = |d: i64| (d.abs() - 1).max(0) as f64;
        for dy in -k..=k {
            let y = qy + dy;
            if y < 0 || y as usize >= self.height {
                continue;
            }
            for dx in -k..=k {
                let x = qx + dx;
                if x < 0 || x as usize >= self.width || near(dx).powi(2) + near(dy).powi(2) > cells
                {
                    continue;
                }
                let i = y as usize * self.width + x as usize;
                let (a, b) = (self.start[i] as usize, self.start[i + 1] as usize);
                if self.points[a..b]
                    .iter()
                    .any(|p| (*p - q).length_squared() <= r2)
                {
                    return true;
                }
            }
        }
        false
    }

    fn class_of(&self, q: DVec2) -> u8 {
        let (x, y) = ((q.x * self.inv).floor(), (q.y * self.inv).floor());
        if !(x.is_finite() && y.is_finite()) {
            return OUTSIDE;
        }
        let (x, y) = (x as i64 - self.x0, y as i64 - self.y0);
        if x < 0 || y < 0 || x as usize >= self.width || y as usize >= self.height {
            return OUTSIDE;
        }
        self.class[y as usize * self.width + x as usize]
    }
}

/// The pile points' xy, indexed to answer "is this within `reach` of a pile point?".
#[derive(Debug, Clone)]
pub(crate) struct NearPiles {
    cells: KeyMap<Vec<DVec2>>,
    reach: f64,
    classified: Option<Classified>,
}

impl NearPiles {
    /// The points of `g` (ground frame) whose flag in `is_pile` is set.
    pub(crate) fn new(is_pile: impl Iterator<Item = bool>, g: &[DVec3], reach: f64) -> Self {
        let mut cells: KeyMap<Vec<DVec2>> = KeyMap::default();
        let inv = 1.0 / reach;
        let mut piles = Vec::new();
        for (pile, p) in is_pile.zip(g) {
            let xy = p.truncate();
            if pile && xy.is_finite() {
                piles.push(xy);
                if let Some(k) = cell2(xy, inv) {
                    cells.entry(k).or_default().push(xy);
                }
            }
        }
        let classified = if piles.is_empty() || !(reach > 0.0 && reach.is_finite()) {
            None
        } else {
            Classified::build(&piles, reach)
        };
        NearPiles {
            cells,
            reach,
            classified,
        }
    }

    /// Whether a pile point lies within `reach` of `q`.
    pub(crate) fn contains(&self, q: DVec2) -> bool {
        if self.cells.is_empty() {
            return false;
        }
        match &self.classified {
            Some(c) => match c.class_of(q) {
                INSIDE => true,
                OUTSIDE => false,
                _ => c.contains_exactly(q, self.reach),
            },
            None => self.contains_exactly(q),
        }
    }

    fn contains_exactly(&self, q: DVec2) -> bool {
        let inv = 1.0 / self.reach;
        let (x, y) = ((q.x * inv).floor() as i64, (q.y * inv).floor() as i64);
        let r2 = self.reach * self.reach;
        for dx in -1..=1 {
            for dy in -1..=1 {
                if let Some(ps) = pack([x + dx, y + dy, 0]).and_then(|k| self.cells.get(&k))
                    && ps.iter().any(|p| (*p - q).length_squared() <= r2)
                {
                    return true;
                }
            }
        }
        false
    }
}

fn cell2(p: DVec2, inv: f64) -> Option<u64> {
    pack([(p.x * inv).floor() as i64, (p.y * inv).floor() as i64, 0])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    #[test]
    fn near_piles_is_a_distance_whatever_the_axes() {
        let g = [DVec3::new(3.0, 4.0, 1.0), DVec3::new(50.0, 0.0, 0.0)];
        let near = NearPiles::new([true, false].into_iter(), &g, 2.0);
        for k in 0..16 {
            let a = f64::from(k) * std::f64::consts::PI / 8.0;
            let at = |r: f64| DVec2::new(3.0, 4.0) + DVec2::from_angle(a) * r;
            assert!(near.contains(at(1.99)), "1.99 m at {a} rad");
            assert!(!near.contains(at(2.01)), "2.01 m at {a} rad");
            assert!(near.contains(at(0.3)), "0.3 m at {a} rad");
            assert!(!near.contains(at(3.5)), "3.5 m at {a} rad");
        }
        // Ground points are no pile points; no pile at all holds nothing.
        assert!(!near.contains(DVec2::new(50.0, 0.0)));
        assert!(!NearPiles::new([false].into_iter(), &g[1..], 2.0).contains(DVec2::ZERO));
    }

    #[test]
    fn the_classified_grid_answers_as_the_exact_test() {
        // Two clumps of pile points, one near the other's reach, and queries all over and around
        // them: the table's answer and the scan's agree on every one.
        let mut r = Rng::new(5);
        let mut u = || (r.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
        let mut g = Vec::new();
        for _ in 0..400 {
            g.push(DVec3::new(-3.0 + 4.0 * u(), -2.0 + 3.0 * u(), u()));
            g.push(DVec3::new(6.0 + 2.0 * u(), 1.0 + 2.0 * u(), u()));
        }
        let reach = 3.7;
        let near = NearPiles::new(std::iter::repeat(true), &g, reach);
        assert!(near.classified.is_some());
        let (mut inside, mut outside, mut boundary) = (0, 0, 0);
        for _ in 0..20_000 {
            let q = DVec2::new(-12.0 + 30.0 * u(), -10.0 + 20.0 * u());
            let brute = g.iter().any(|p| (p.truncate() - q).length() <= reach);
            assert_eq!(near.contains(q), brute, "at {q}");
            assert_eq!(near.contains_exactly(q), brute, "at {q}");
            let by_cells = near.classified.as_ref().unwrap().contains_exactly(q, reach);
            assert_eq!(by_cells, brute, "at {q}");
            match near.classified.as_ref().map(|c| c.class_of(q)) {
                Some(INSIDE) => inside += 1,
                Some(OUTSIDE) => outside += 1,
                _ => boundary += 1,
            }
        }
        // The table settles most queries.
        assert!(
            boundary < (inside + outside) / 2,
            "{inside} {outside} {boundary}"
        );
    }

    #[test]
    fn piles_kilometres_apart_take_the_exact_test() {
        let g = [DVec3::new(0.0, 0.0, 1.0), DVec3::new(5000.0, 4000.0, 1.0)];
        let near = NearPiles::new(std::iter::repeat(true), &g, 4.0);
        assert!(
            near.classified.is_none(),
            "a table of 10⁷ cells is not built"
        );
        assert!(near.contains(DVec2::new(4999.0, 3998.0)));
        assert!(!near.contains(DVec2::new(2500.0, 2000.0)));
    }
}
