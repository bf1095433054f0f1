//! The rolling registered cloud: a voxel grid that keeps each voxel's latest sweep of observations,
//! forgets voxels a window of sweeps (or seconds) after they were last seen, and keeps every voxel's
//! neighbourhood statistics (PCA within ρ) up to date as points arrive.
//!
//! **How scooped material leaves.** By window, not by free-space carving. A tilting scanner sees its
//! whole view once per sweep, so a voxel that a full sweep did not hit is gone from the surface, and
//! with the default window of one sweep every sweep is scored on its own observations: material
//! scooped out is absent from the next sweep's cloud. Carving each beam through the grid would let a
//! longer window keep density, but at the grazing incidence of the ground near a pile's foot (8–15°
//! from 20 m) a beam passes within a voxel of the surface for a metre before it lands, so carving
//! erodes exactly the foot where candidates are, and it costs a grid walk per beam.
//!
//! **Incremental statistics.** Space is cut into cells of edge ρ; a voxel's neighbours lie in the
//! 3×3×3 cells around it. When a voxel's point changes, its cell and the 26 around it are marked
//! dirty with the current scan line; a dirty cell's voxels are recomputed once `defer_lines` lines
//! have passed without a change near it (the scan stripe has moved on), and [`VoxelCloud::flush`]
//! does the rest at the end of the sweep. The result is exactly what a batch computation on the same
//! voxels gives, because every change re-dirties the voxels it can affect.

use crate::features::{Feature, Moments};
use crate::params::{CloudParams, DetectParams};
use glam::DVec3;
use std::collections::{HashMap, VecDeque};
use std::hash::{BuildHasherDefault, Hasher};

/// A multiplicative hash for packed grid keys (the std SipHash is 3× slower here and needs no DoS
/// resistance: keys come from our own arithmetic).
#[derive(Default, Clone, Copy)]
pub struct KeyHasher(u64);

impl Hasher for KeyHasher {
    fn finish(&self) -> u64 {
        self.0
    }
    fn write(&mut self, bytes: &[u8]) {
        for b in bytes {
            self.0 =
                (self.0.rotate_left(5) ^ u64::from(*b)).wrapping_mul(0x51_7c_c1_b7_27_22_0a_95);
        }
    }
    fn write_u64(&mut self, k: u64) {
        self.0 = (k ^ (k >> 29)).wrapping_mul(0x9e37_79b9_7f4a_7c15);
        self.0 ^= self.0 >> 32;
    }
}

/// A `HashMap` keyed by packed grid keys.
pub type KeyMap<V> = HashMap<u64, V, BuildHasherDefault<KeyHasher>>;

const KEY_BITS: u32 = 21;
const KEY_HALF: i64 = 1 << (KEY_BITS - 1);

/// Packs a grid index (each coordinate within ±2²⁰) into a key.
pub fn pack(i: [i64; 3]) -> Option<u64> {
    let mut k = 0u64;
    for c in i {
        if !(-KEY_HALF..KEY_HALF).contains(&c) {
            return None;
        }
        k = (k << KEY_BITS) | (c + KEY_HALF) as u64;
    }
    Some(k)
}

/// Unpacks a key.
pub fn unpack(k: u64) -> [i64; 3] {
    let mask = (1u64 << KEY_BITS) - 1;
    [
        ((k >> (2 * KEY_BITS)) & mask) as i64 - KEY_HALF,
        ((k >> KEY_BITS) & mask) as i64 - KEY_HALF,
        (k & mask) as i64 - KEY_HALF,
    ]
}

fn grid_index(p: DVec3, inv: f64) -> [i64; 3] {
    [
        (p.x * inv).floor() as i64,
        (p.y * inv).floor() as i64,
        (p.z * inv).floor() as i64,
    ]
}

#[derive(Debug, Clone)]
struct Voxel {
    key: u64,
    /// Σ of the observations of its latest sweep, relative to the cloud's origin.
    sum: DVec3,
    n: u32,
    /// Their mean: the voxel's point, relative to the origin.
    point: DVec3,
    /// Internal sweep number of the latest observation.
    sweep: u64,
    /// Host ns of the latest observation.
    seen_ns: u64,
    feature: Option<Feature>,
    cell: u32,
    slot: u32,
}

#[derive(Debug, Clone)]
struct Cell {
    key: u64,
    voxels: Vec<u32>,
    /// Line of the latest change near it; 0 when clean.
    dirty_line: u64,
    queued: bool,
    /// Line its own voxels last changed (dedups the neighbour marking within a line).
    changed_line: u64,
}

/// Counters over the cloud's life.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct CloudCounters {
    /// Points inserted.
    pub points: u64,
    /// Voxels created.
    pub created: u64,
    /// Voxels forgotten (window, age, or a parameter change).
    pub evicted: u64,
    /// Neighbourhood statistics computed.
    pub features_computed: u64,
    /// Points dropped because they lie more than ±2²⁰ voxels from the cloud's origin.
    pub out_of_range: u64,
}

/// The moments of the points of `near` within `r` of `q`, relative to `q`.
fn moments_within(near: &[DVec3], q: DVec3, r: f64) -> Moments {
    let r2 = r * r;
    let mut m = Moments::default();
    for p in near {
        let d = *p - q;
        if d.length_squared() <= r2 {
            m.add(d);
        }
    }
    m
}

/// One voxel's point and statistics, as the scorer's pipeline sees them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CloudPoint {
    /// World position, m.
    pub position: DVec3,
    /// Neighbourhood statistics (`None`: too few neighbours).
    pub feature: Option<Feature>,
}

/// The cloud. See the [module docs](self).
#[derive(Debug, Clone)]
pub struct VoxelCloud {
    params: CloudParams,
    radius: f64,
    min_neighbours: u32,
    /// Points with too few neighbours within ρ try 2ρ (sparse, distant surfaces).
    widen: bool,
    inv_voxel: f64,
    /// Voxels along a cell's edge: cells are whole blocks of voxels, at least ρ wide, so a voxel
    /// (and any point in it) lies in exactly one cell and its neighbours within ρ in the 27 around.
    cell_voxels: i64,
    origin: Option<DVec3>,
    map: KeyMap<u32>,
    voxels: Vec<Voxel>,
    cell_map: KeyMap<u32>,
    cells: Vec<Cell>,
    free_cells: Vec<u32>,
    due: VecDeque<u32>,
    line: u64,
    sweep: u64,
    counters: CloudCounters,
    scratch: Vec<DVec3>,
}

impl VoxelCloud {
    /// An empty cloud with voxel and window settings `params` and the neighbourhood (ρ, minimum
    /// neighbour count, widening) of `detect`.
    pub fn new(params: &CloudParams, detect: &DetectParams) -> Self {
        let radius = detect.normal_radius_m.max(params.voxel_m);
        VoxelCloud {
            params: params.clone(),
            radius,
            min_neighbours: detect.min_neighbours,
            widen: detect.widen_sparse,
            inv_voxel: 1.0 / params.voxel_m,
            cell_voxels: ((radius / params.voxel_m) - 1e-9).ceil().max(1.0) as i64,
            origin: None,
            map: KeyMap::default(),
            voxels: Vec::new(),
            cell_map: KeyMap::default(),
            cells: Vec::new(),
            free_cells: Vec::new(),
            due: VecDeque::new(),
            line: 1,
            sweep: 0,
            counters: CloudCounters::default(),
            scratch: Vec::new(),
        }
    }

    /// Whether new settings need a fresh cloud (voxel size or neighbourhood changed).
    pub fn needs_rebuild(&self, params: &CloudParams, detect: &DetectParams) -> bool {
        params.voxel_m != self.params.voxel_m
            || detect.normal_radius_m.max(params.voxel_m) != self.radius
            || detect.min_neighbours != self.min_neighbours
            || detect.widen_sparse != self.widen
    }

    /// Starts over with a new grid (voxel size, neighbourhood), keeping the counters.
    pub fn rebuild(&mut self, params: &CloudParams, detect: &DetectParams) {
        let mut counters = self.counters;
        counters.evicted += self.voxels.len() as u64;
        *self = VoxelCloud::new(params, detect);
        self.counters = counters;
    }

    /// Takes new window settings that keep the grid.
    pub fn set_window(&mut self, params: &CloudParams) {
        self.params.window_sweeps = params.window_sweeps;
        self.params.max_age_s = params.max_age_s;
        self.params.max_voxels = params.max_voxels;
        self.params.max_sweep_s = params.max_sweep_s;
        self.params.defer_lines = params.defer_lines;
    }

    /// Voxels held.
    pub fn len(&self) -> usize {
        self.voxels.len()
    }

    /// Whether the cloud is empty.
    pub fn is_empty(&self) -> bool {
        self.voxels.is_empty()
    }

    /// Counters.
    pub fn counters(&self) -> CloudCounters {
        self.counters
    }

    /// Whether the voxel cap is reached.
    pub fn is_full(&self) -> bool {
        self.voxels.len() >= self.params.max_voxels
    }

    /// Inserts one observation made at host time `t_ns`.
    pub fn insert(&mut self, p: DVec3, t_ns: u64) {
        if !p.is_finite() {
            return;
        }
        // A local origin keeps the sums small: the world's own for a site within 10 km of it (so
        // p − origin and origin + mean are exact, and a cloud written out and read back lands
        // in the very same voxels), else a multiple of 1024 m near the first point (site
        // coordinates such as UTM). Voxel boundaries stay at whole multiples of the voxel size.
        let origin = *self.origin.get_or_insert_with(|| {
            if p.abs().max_element() < 1e4 {
                DVec3::ZERO
            } else {
                (p / 1024.0).round() * 1024.0
            }
        });
        let rel = p - origin;
        let index = grid_index(rel, self.inv_voxel);
        let Some(key) = pack(index) else {
            self.counters.out_of_range += 1;
            return;
        };
        self.counters.points += 1;
        let idx = match self.map.get(&key) {
            Some(&i) => i as usize,
            None => {
                if self.is_full() {
                    return;
                }
                self.create_voxel(key, index, rel)
            }
        };
        let sweep = self.sweep;
        let v = &mut self.voxels[idx];
        if v.sweep != sweep {
            v.sum = DVec3::ZERO;
            v.n = 0;
        }
        v.sum += rel;
        v.n += 1;
        v.point = v.sum / f64::from(v.n);
        v.sweep = sweep;
        v.seen_ns = t_ns;
        let cell = v.cell;
        self.changed(cell);
    }

    fn create_voxel(&mut self, key: u64, index: [i64; 3], rel: DVec3) -> usize {
        let ck = pack(index.map(|i| i.div_euclid(self.cell_voxels))).unwrap_or(0);
        let cell = match self.cell_map.get(&ck) {
            Some(&c) => c,
            None => {
                let fresh = Cell {
                    key: ck,
                    voxels: Vec::new(),
                    dirty_line: 0,
                    queued: false,
                    changed_line: 0,
                };
                let c = match self.free_cells.pop() {
                    Some(c) => {
                        self.cells[c as usize] = fresh;
                        c
                    }
                    None => {
                        self.cells.push(fresh);
                        (self.cells.len() - 1) as u32
                    }
                };
                self.cell_map.insert(ck, c);
                c
            }
        };
        let idx = self.voxels.len();
        let slot = self.cells[cell as usize].voxels.len() as u32;
        self.cells[cell as usize].voxels.push(idx as u32);
        self.voxels.push(Voxel {
            key,
            sum: DVec3::ZERO,
            n: 0,
            point: rel,
            sweep: self.sweep,
            seen_ns: 0,
            feature: None,
            cell,
            slot,
        });
        self.map.insert(key, idx as u32);
        self.counters.created += 1;
        idx
    }

    /// Cells around a voxel's that its neighbourhood can reach: 1, or 2 with widening.
    fn reach(&self) -> i64 {
        if self.widen { 2 } else { 1 }
    }

    /// A voxel in `cell` changed: it and the cells around it whose voxels can reach it must be
    /// recomputed.
    fn changed(&mut self, cell: u32) {
        let line = self.line;
        let ring = self.reach();
        let c = &mut self.cells[cell as usize];
        if c.changed_line == line {
            return;
        }
        c.changed_line = line;
        let [x, y, z] = unpack(c.key);
        for dx in -ring..=ring {
            for dy in -ring..=ring {
                for dz in -ring..=ring {
                    let Some(k) = pack([x + dx, y + dy, z + dz]) else {
                        continue;
                    };
                    if let Some(&n) = self.cell_map.get(&k) {
                        let nc = &mut self.cells[n as usize];
                        nc.dirty_line = line;
                        if !nc.queued {
                            nc.queued = true;
                            self.due.push_back(n);
                        }
                    }
                }
            }
        }
    }

    /// Ends a scan line: recomputes the cells whose neighbourhood has been still for
    /// `defer_lines` lines.
    pub fn end_line(&mut self) {
        let defer = u64::from(self.params.defer_lines);
        // The queue holds the cells changed in the last few lines; one pass over it.
        for _ in 0..self.due.len() {
            let Some(c) = self.due.pop_front() else { break };
            let cell = &self.cells[c as usize];
            if !cell.queued {
                continue; // computed already, or freed
            }
            if cell.dirty_line + defer > self.line {
                self.due.push_back(c);
                continue;
            }
            self.compute_cell(c);
        }
        self.line += 1;
    }

    fn compute_cell(&mut self, c: u32) {
        let cell = &mut self.cells[c as usize];
        cell.queued = false;
        cell.dirty_line = 0;
        // Gather the 27 cells' points once; every voxel of this cell takes its neighbours from them.
        let mut near = std::mem::take(&mut self.scratch);
        self.gather(c, 1, &mut near);
        let mut wide: Vec<DVec3> = Vec::new();
        let r = self.radius;
        for k in 0..self.cells[c as usize].voxels.len() {
            let v = self.cells[c as usize].voxels[k] as usize;
            let q = self.voxels[v].point;
            let mut m = moments_within(&near, q, r);
            if m.n < self.min_neighbours && self.widen {
                // Too sparse for ρ (a far surface): take 2ρ from the 125 cells around.
                if wide.is_empty() {
                    self.gather(c, 2, &mut wide);
                }
                m = moments_within(&wide, q, 2.0 * r);
            }
            self.voxels[v].feature = Feature::from_moments(&m, self.min_neighbours);
            self.counters.features_computed += 1;
        }
        self.scratch = near;
    }

    /// The points of the cells within `ring` of cell `c`, in a fixed order.
    fn gather(&self, c: u32, ring: i64, out: &mut Vec<DVec3>) {
        out.clear();
        let [x, y, z] = unpack(self.cells[c as usize].key);
        for dx in -ring..=ring {
            for dy in -ring..=ring {
                for dz in -ring..=ring {
                    let Some(k) = pack([x + dx, y + dy, z + dz]) else {
                        continue;
                    };
                    let Some(&n) = self.cell_map.get(&k) else {
                        continue;
                    };
                    for &u in &self.cells[n as usize].voxels {
                        out.push(self.voxels[u as usize].point);
                    }
                }
            }
        }
    }

    /// Computes every pending neighbourhood now (the end of a sweep).
    pub fn flush(&mut self) {
        while let Some(c) = self.due.pop_front() {
            if self.cells[c as usize].queued {
                self.compute_cell(c);
            }
        }
    }

    /// The voxels' points and features, in a canonical order (by grid key), so that the same voxels
    /// give the same result whatever order they were observed in. Call [`flush`](Self::flush) first.
    pub fn points(&self) -> Vec<CloudPoint> {
        let origin = self.origin.unwrap_or(DVec3::ZERO);
        let mut order: Vec<(u64, u32)> = self
            .voxels
            .iter()
            .enumerate()
            .map(|(i, v)| (v.key, i as u32))
            .collect();
        order.sort_unstable_by_key(|e| e.0);
        order
            .into_iter()
            .map(|(_, i)| {
                let v = &self.voxels[i as usize];
                CloudPoint {
                    position: origin + v.point,
                    feature: v.feature,
                }
            })
            .collect()
    }

    /// Starts the next sweep: forgets the voxels that the window no longer covers (last seen
    /// `window-sweeps` sweeps ago or more, or longer ago than `max-age-s` before `now_ns`).
    pub fn next_sweep(&mut self, now_ns: u64) {
        let window = u64::from(self.params.window_sweeps.max(1));
        let max_age_ns = (self.params.max_age_s * 1e9) as u64;
        // The next sweep (self.sweep + 1) is scored on the voxels seen in its last `window` sweeps.
        let oldest_kept = (self.sweep + 2).saturating_sub(window);
        let expired = |v: &Voxel| {
            v.sweep < oldest_kept
                || (max_age_ns > 0 && now_ns.saturating_sub(v.seen_ns) > max_age_ns)
        };
        if self.voxels.iter().all(expired) {
            self.counters.evicted += self.voxels.len() as u64;
            self.clear_keep_counters();
        } else {
            let mut i = 0;
            while i < self.voxels.len() {
                if expired(&self.voxels[i]) {
                    self.remove_voxel(i);
                } else {
                    i += 1;
                }
            }
        }
        self.sweep += 1;
    }

    fn remove_voxel(&mut self, i: usize) {
        let (key, cell, slot) = {
            let v = &self.voxels[i];
            (v.key, v.cell as usize, v.slot as usize)
        };
        // Out of its cell (the cell's last member takes its slot).
        let members = &mut self.cells[cell].voxels;
        members.swap_remove(slot);
        if let Some(&moved) = members.get(slot) {
            self.voxels[moved as usize].slot = slot as u32;
        }
        let empty = members.is_empty();
        // Out of the array (the last voxel takes its index).
        self.map.remove(&key);
        let last = self.voxels.len() - 1;
        self.voxels.swap_remove(i);
        if i != last {
            let m = &self.voxels[i];
            self.map.insert(m.key, i as u32);
            let (mc, ms) = (m.cell as usize, m.slot as usize);
            self.cells[mc].voxels[ms] = i as u32;
        }
        self.counters.evicted += 1;
        self.changed(cell as u32);
        if empty {
            let c = &mut self.cells[cell];
            c.queued = false;
            let ck = c.key;
            self.cell_map.remove(&ck);
            self.free_cells.push(cell as u32);
        }
    }

    fn clear_keep_counters(&mut self) {
        self.map.clear();
        self.voxels.clear();
        self.cell_map.clear();
        self.cells.clear();
        self.free_cells.clear();
        self.due.clear();
    }

    /// Forgets everything (a parameter change that alters the grid).
    pub fn clear(&mut self) {
        self.counters.evicted += self.voxels.len() as u64;
        self.clear_keep_counters();
        self.origin = None;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn detect(radius: f64, min: u32) -> DetectParams {
        DetectParams {
            normal_radius_m: radius,
            min_neighbours: min,
            ..DetectParams::default()
        }
    }

    fn params(window: u32) -> CloudParams {
        CloudParams {
            voxel_m: 0.1,
            window_sweeps: window,
            defer_lines: 2,
            ..CloudParams::default()
        }
    }

    /// A batch computation: every voxel's PCA from scratch, to compare the incremental one with.
    fn batch(points: &[CloudPoint], radius: f64, min: u32) -> Vec<Option<Feature>> {
        points
            .iter()
            .map(|q| {
                let mut m = Moments::default();
                for p in points {
                    let d = p.position - q.position;
                    if d.length_squared() <= radius * radius {
                        m.add(d);
                    }
                }
                Feature::from_moments(&m, min)
            })
            .collect()
    }

    #[test]
    fn keys_pack_and_unpack() {
        for i in [[0, 0, 0], [-1, 5, -(1 << 20)], [(1 << 20) - 1, -7, 3]] {
            assert_eq!(unpack(pack(i).unwrap()), i);
        }
        assert!(pack([1 << 20, 0, 0]).is_none());
    }

    #[test]
    fn voxels_keep_the_mean_of_their_latest_sweep() {
        let mut c = VoxelCloud::new(&params(2), &detect(0.3, 3));
        c.insert(DVec3::new(1.01, 2.02, 0.03), 1);
        c.insert(DVec3::new(1.03, 2.04, 0.05), 2);
        c.end_line();
        c.flush();
        let p = c.points();
        assert_eq!(p.len(), 1);
        assert!((p[0].position - DVec3::new(1.02, 2.03, 0.04)).length() < 1e-12);
        // Next sweep: the first observation replaces the old ones.
        c.next_sweep(3);
        c.insert(DVec3::new(1.09, 2.01, 0.01), 4);
        let p = c.points();
        assert!((p[0].position - DVec3::new(1.09, 2.01, 0.01)).length() < 1e-12);
    }

    #[test]
    fn the_window_forgets_what_a_sweep_did_not_see() {
        for window in [1u32, 2, 3] {
            let mut c = VoxelCloud::new(&params(window), &detect(0.3, 3));
            // Sweep 0 sees A and B; later sweeps see only A.
            let a = DVec3::new(0.05, 0.05, 0.05);
            let b = DVec3::new(5.05, 0.05, 0.05);
            c.insert(a, 0);
            c.insert(b, 0);
            let mut alive = Vec::new();
            for s in 1..=4u64 {
                c.next_sweep(s);
                c.insert(a, s);
                alive.push(c.len());
            }
            // B survives window − 1 sweeps after its last sighting.
            let want: Vec<usize> = (1..=4).map(|s| if s < window { 2 } else { 1 }).collect();
            assert_eq!(alive, want, "window {window}");
            assert_eq!(
                c.counters().evicted,
                if window == 1 { 5 } else { 1 },
                "window {window}"
            );
        }
    }

    #[test]
    fn site_coordinates_lose_nothing() {
        // A 20° slope at UTM-like coordinates: the normal comes out as near the origin.
        let far = DVec3::new(512_345.6, 6_543_210.9, 120.0);
        let mut c = VoxelCloud::new(&params(1), &detect(0.3, 5));
        let n = DVec3::new(20f64.to_radians().sin(), 0.0, 20f64.to_radians().cos());
        let (u, v) = (
            n.any_orthonormal_vector(),
            n.cross(n.any_orthonormal_vector()),
        );
        for i in -15..15 {
            for j in -15..15 {
                c.insert(
                    far + u * (f64::from(i) * 0.07) + v * (f64::from(j) * 0.07),
                    0,
                );
            }
        }
        c.end_line();
        c.flush();
        let pts = c.points();
        let centre = pts
            .iter()
            .min_by(|a, b| {
                (a.position - far)
                    .length()
                    .total_cmp(&(b.position - far).length())
            })
            .unwrap();
        assert!((centre.position - far).length() < 0.1);
        let f = centre.feature.unwrap();
        assert!((f.normal().dot(n) - 1.0).abs() < 1e-9, "{:?}", f.normal);
    }

    #[test]
    fn age_limit_and_cap_bound_the_cloud() {
        let mut c = VoxelCloud::new(
            &CloudParams {
                max_age_s: 1.0,
                window_sweeps: 8,
                max_voxels: 1000,
                ..params(8)
            },
            &detect(0.3, 3),
        );
        for i in 0..2000 {
            c.insert(DVec3::new(f64::from(i) * 0.2, 0.0, 0.0), 0);
        }
        assert_eq!(c.len(), 1000);
        assert!(c.is_full());
        c.insert(DVec3::new(0.0, 0.0, 0.0), 2_000_000_000);
        c.next_sweep(2_000_000_000);
        assert_eq!(c.len(), 1, "only the voxel seen within a second");
    }

    #[test]
    fn incremental_statistics_equal_a_batch_computation() {
        // A tilted plane and a bump, inserted line by line in a scan-like order, over three sweeps
        // with evictions in between (window 2), some voxels seen only in some sweeps.
        for window in [1u32, 2] {
            let mut c = VoxelCloud::new(&params(window), &detect(0.3, 5));
            for sweep in 0..3u64 {
                for line in 0..40 {
                    for k in 0..60 {
                        if (k + line + sweep as i32) % 7 == 0 {
                            continue; // dropouts that differ between sweeps
                        }
                        let x = f64::from(k) * 0.07;
                        let y = f64::from(line) * 0.06 + 0.01 * sweep as f64;
                        let z = 0.3 * x + 0.2 * (-(x - 2.0).powi(2) - (y - 1.2).powi(2)).exp();
                        c.insert(DVec3::new(x, y, z), sweep);
                    }
                    c.end_line();
                }
                c.flush();
                let pts = c.points();
                let want = batch(&pts, 0.3, 5);
                assert_eq!(pts.len(), want.len());
                for (p, w) in pts.iter().zip(&want) {
                    match (p.feature, w) {
                        (Some(a), Some(b)) => {
                            assert_eq!(a.neighbours, b.neighbours);
                            for i in 0..3 {
                                assert!((a.normal[i] - b.normal[i]).abs() < 1e-5, "{a:?} {b:?}");
                            }
                        }
                        (None, None) => {}
                        other => panic!(
                            "window {window} sweep {sweep} at {}: {other:?} (computed {})",
                            p.position,
                            c.counters().features_computed
                        ),
                    }
                }
                if sweep < 2 {
                    c.next_sweep(sweep + 1);
                }
            }
            assert!(c.counters().features_computed > 0);
        }
    }
}
