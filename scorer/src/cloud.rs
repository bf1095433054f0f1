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
//! does the rest at the end of the sweep. A voxel with too few neighbours within ρ (a distant face,
//! sparsely scanned) takes them within 2ρ, over a second grid of cells twice as large with dirty
//! marks of its own. The result is exactly what a batch computation on the same voxels gives,
//! because every change re-dirties the voxels it can affect.

use crate::features::{Feature, Moments};
use crate::frame::LocalFrame;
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
    /// Σ of the observations of its latest sweep, in the cloud's local frame.
    sum: DVec3,
    n: u32,
    /// Internal sweep number of the latest observation.
    sweep: u64,
    /// Host ns of the latest observation.
    seen_ns: u64,
    feature: Option<Feature>,
    /// Too few neighbours within ρ: its feature is taken within 2ρ.
    sparse: bool,
    /// Its fine cell and its place in it.
    cell: u32,
    slot: u32,
    /// Its coarse cell (with widening) and its place in it.
    coarse: u32,
    cslot: u32,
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

/// Cells of `edge` voxels a side, each listing its voxels, with the dirty marks and the queue of
/// cells waiting to be recomputed.
#[derive(Debug, Clone)]
struct Grid {
    edge: i64,
    map: KeyMap<u32>,
    cells: Vec<Cell>,
    free: Vec<u32>,
    due: VecDeque<u32>,
}

impl Grid {
    fn new(edge: i64) -> Self {
        Grid {
            edge: edge.max(1),
            map: KeyMap::default(),
            cells: Vec::new(),
            free: Vec::new(),
            due: VecDeque::new(),
        }
    }

    fn clear(&mut self) {
        self.map.clear();
        self.cells.clear();
        self.free.clear();
        self.due.clear();
    }

    /// Adds voxel `v` (at voxel index `index`) to its cell; returns (cell, slot).
    fn add(&mut self, index: [i64; 3], v: u32) -> (u32, u32) {
        let key = pack(index.map(|i| i.div_euclid(self.edge))).unwrap_or(0);
        let c = match self.map.get(&key) {
            Some(&c) => c,
            None => {
                let fresh = Cell {
                    key,
                    voxels: Vec::new(),
                    dirty_line: 0,
                    queued: false,
                    changed_line: 0,
                };
                let c = match self.free.pop() {
                    Some(c) => {
                        self.cells[c as usize] = fresh;
                        c
                    }
                    None => {
                        self.cells.push(fresh);
                        (self.cells.len() - 1) as u32
                    }
                };
                self.map.insert(key, c);
                c
            }
        };
        let slot = self.cells[c as usize].voxels.len() as u32;
        self.cells[c as usize].voxels.push(v);
        (c, slot)
    }

    /// Takes the voxel at `slot` out of cell `c`. Returns the voxel that took its slot, if any;
    /// an emptied cell is freed.
    fn remove(&mut self, c: u32, slot: u32) -> Option<u32> {
        let members = &mut self.cells[c as usize].voxels;
        members.swap_remove(slot as usize);
        let moved = members.get(slot as usize).copied();
        if members.is_empty() {
            let cell = &mut self.cells[c as usize];
            cell.queued = false;
            let key = cell.key;
            self.map.remove(&key);
            self.free.push(c);
        }
        moved
    }

    /// Marks cell `c` and the 26 around it dirty at `line` (once per line for each cell).
    fn changed(&mut self, c: u32, line: u64) {
        let cell = &mut self.cells[c as usize];
        if cell.changed_line == line {
            return;
        }
        cell.changed_line = line;
        let [x, y, z] = unpack(cell.key);
        for dx in -1..=1 {
            for dy in -1..=1 {
                for dz in -1..=1 {
                    let Some(k) = pack([x + dx, y + dy, z + dz]) else {
                        continue;
                    };
                    if let Some(&n) = self.map.get(&k) {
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

    /// The cells whose neighbourhood has been still for `defer` lines, taken off the queue.
    fn take_due(&mut self, line: u64, defer: u64) -> Vec<u32> {
        let mut out = Vec::new();
        for _ in 0..self.due.len() {
            let Some(c) = self.due.pop_front() else { break };
            let cell = &mut self.cells[c as usize];
            if !cell.queued {
                continue; // computed already, or freed
            }
            if cell.dirty_line + defer > line {
                self.due.push_back(c);
                continue;
            }
            cell.queued = false;
            cell.dirty_line = 0;
            out.push(c);
        }
        out
    }

    /// Every queued cell, taken off the queue.
    fn take_all(&mut self) -> Vec<u32> {
        let mut out = Vec::new();
        while let Some(c) = self.due.pop_front() {
            let cell = &mut self.cells[c as usize];
            if cell.queued {
                cell.queued = false;
                cell.dirty_line = 0;
                out.push(c);
            }
        }
        out
    }

    /// The points of cell `c` and the 26 around it, in a fixed order.
    fn gather(&self, c: u32, points: &[DVec3], out: &mut Vec<DVec3>) {
        out.clear();
        let [x, y, z] = unpack(self.cells[c as usize].key);
        for dx in -1..=1 {
            for dy in -1..=1 {
                for dz in -1..=1 {
                    let Some(k) = pack([x + dx, y + dy, z + dz]) else {
                        continue;
                    };
                    if let Some(&n) = self.map.get(&k) {
                        out.extend(
                            self.cells[n as usize]
                                .voxels
                                .iter()
                                .map(|&u| points[u as usize]),
                        );
                    }
                }
            }
        }
    }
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
    /// Of which over the widened radius.
    pub features_widened: u64,
    /// Points dropped because they lie more than ±2²⁰ voxels from the cloud's origin.
    pub out_of_range: u64,
    /// Times the cloud started over at a new origin: a point came farther than a site is wide
    /// from the old one, or the first vehicle pose came after points placed without one.
    pub rebases: u64,
}

/// How far from the cloud's origin a point may lie before the cloud starts over there, m: a site
/// is smaller, and the grid keys reach further (±2¹⁹ voxels at least).
pub const REBASE_M: f64 = 10_000.0;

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

/// A voxel's computed neighbourhood: its index, whether it is sparse, its feature.
type Found = (u32, bool, Option<Feature>);

/// The cloud. See the [module docs](self).
#[derive(Debug, Clone)]
pub struct VoxelCloud {
    params: CloudParams,
    radius: f64,
    min_neighbours: u32,
    /// Points with too few neighbours within ρ take 2ρ (sparse, distant surfaces).
    widen: bool,
    inv_voxel: f64,
    /// The local frame every voxel is keyed in (see [`LocalFrame`]); `None` while empty.
    frame: Option<LocalFrame>,
    /// The heading a new frame takes: the vehicle's, as the daemon last said.
    heading: f64,
    /// Farther than this from the origin (in any coordinate), a point starts the cloud over.
    rebase_m: f64,
    map: KeyMap<u32>,
    voxels: Vec<Voxel>,
    /// Each voxel's point (the mean of its latest sweep's observations, in the local frame),
    /// apart from the rest so the neighbour scans stay in cache.
    points: Vec<DVec3>,
    /// Cells of edge ≥ ρ: a voxel (and any point in it) lies in exactly one, and its neighbours
    /// within ρ in the 27 around it.
    fine: Grid,
    /// With widening, cells of twice that edge, for the neighbours within 2ρ of sparse voxels.
    coarse: Grid,
    line: u64,
    sweep: u64,
    counters: CloudCounters,
    scratch: Vec<DVec3>,
    scratch_wide: Vec<DVec3>,
    scratch_found: Vec<Found>,
}

impl VoxelCloud {
    /// An empty cloud with voxel and window settings `params` and the neighbourhood (ρ, minimum
    /// neighbour count, widening) of `detect`.
    pub fn new(params: &CloudParams, detect: &DetectParams) -> Self {
        let radius = detect.normal_radius_m.max(params.voxel_m);
        let edge = ((radius / params.voxel_m) - 1e-9).ceil().max(1.0) as i64;
        VoxelCloud {
            params: params.clone(),
            radius,
            min_neighbours: detect.min_neighbours,
            widen: detect.widen_sparse,
            inv_voxel: 1.0 / params.voxel_m,
            frame: None,
            heading: 0.0,
            rebase_m: REBASE_M.min(f64::from(1u32 << 19) * params.voxel_m),
            map: KeyMap::default(),
            voxels: Vec::new(),
            points: Vec::new(),
            fine: Grid::new(edge),
            coarse: Grid::new(2 * edge),
            line: 1,
            sweep: 0,
            counters: CloudCounters::default(),
            scratch: Vec::new(),
            scratch_wide: Vec::new(),
            scratch_found: Vec::new(),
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

    /// The local frame every voxel is keyed in: its origin is half a voxel (along its own axes)
    /// below the first point inserted since the cloud started, its x axis the heading
    /// [`set_heading`](Self::set_heading) last gave then; or the one [`set_frame`](Self::set_frame)
    /// gave. The world's own frame while empty.
    pub fn frame(&self) -> LocalFrame {
        self.frame.unwrap_or_default()
    }

    /// The local frame's origin (see [`frame`](Self::frame)).
    pub fn origin(&self) -> DVec3 {
        self.frame().origin
    }

    /// The heading (rad, world) of the x axis of the next frame the cloud starts (when it is empty,
    /// or starts over elsewhere): the vehicle's, so the grids turn with the machine and not with
    /// the world's axes.
    pub fn set_heading(&mut self, yaw: f64) {
        if yaw.is_finite() {
            self.heading = yaw;
        }
    }

    /// Keys an empty cloud's voxels in `frame` (a snapshot read back, to land in the voxels it
    /// was written from). Ignored once the cloud holds points.
    pub fn set_frame(&mut self, frame: LocalFrame) {
        if self.voxels.is_empty() && frame.origin.is_finite() {
            self.frame = Some(frame);
        }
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
        // A local origin that follows the data keeps the sums small and every grid key in range:
        // the first point (less half a voxel, so a lattice of samples at the voxel pitch lands
        // on voxel centres, not on their boundaries), so the same points moved anywhere fall
        // into the same voxels.
        // A point farther from it than a site is wide means the vehicle is somewhere else (a
        // first pose that came late, a GNSS fix after dead reckoning): what the cloud holds is
        // of another place, so it starts over there.
        let half = DVec3::splat(0.5 * self.params.voxel_m);
        let frame = match self.frame {
            Some(f) if (p - f.origin).abs().max_element() <= self.rebase_m => f,
            Some(_) => {
                self.counters.rebases += 1;
                self.counters.evicted += self.voxels.len() as u64;
                self.clear_keep_counters();
                *self
                    .frame
                    .insert(LocalFrame::placing(p, half, self.heading))
            }
            None => *self
                .frame
                .insert(LocalFrame::placing(p, half, self.heading)),
        };
        let rel = frame.to_local(p);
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
        self.points[idx] = v.sum / f64::from(v.n);
        v.sweep = sweep;
        v.seen_ns = t_ns;
        let (cell, coarse) = (v.cell, v.coarse);
        self.changed(cell, coarse);
    }

    fn create_voxel(&mut self, key: u64, index: [i64; 3], rel: DVec3) -> usize {
        let idx = self.voxels.len() as u32;
        let (cell, slot) = self.fine.add(index, idx);
        let (coarse, cslot) = if self.widen {
            self.coarse.add(index, idx)
        } else {
            (0, 0)
        };
        self.voxels.push(Voxel {
            key,
            sum: DVec3::ZERO,
            n: 0,
            sweep: self.sweep,
            seen_ns: 0,
            feature: None,
            sparse: false,
            cell,
            slot,
            coarse,
            cslot,
        });
        self.points.push(rel);
        self.map.insert(key, idx);
        self.counters.created += 1;
        idx as usize
    }

    /// A voxel of fine cell `cell` and coarse cell `coarse` changed: the fine cells within one cell
    /// of it, and with widening the coarse cells within one coarse cell, must be recomputed.
    fn changed(&mut self, cell: u32, coarse: u32) {
        self.fine.changed(cell, self.line);
        if self.widen {
            self.coarse.changed(coarse, self.line);
        }
    }

    /// Ends a scan line: recomputes the cells whose neighbourhood has been still for
    /// `defer_lines` lines.
    pub fn end_line(&mut self) {
        let defer = u64::from(self.params.defer_lines);
        for c in self.fine.take_due(self.line, defer) {
            self.compute_fine(c);
        }
        if self.widen {
            for c in self.coarse.take_due(self.line, defer) {
                self.compute_coarse(c);
            }
        }
        self.line += 1;
    }

    /// Ends a scan line whose neighbourhoods a later [`end_line`](Self::end_line) or
    /// [`flush`](Self::flush) brings up to date: for lines placed together, whose last one waits
    /// for them anyway, so that the work is one pass (which the flush runs on two threads).
    pub fn end_line_later(&mut self) {
        self.line += 1;
    }

    /// The features of a fine cell's voxels; a voxel with too few neighbours within ρ is marked
    /// sparse and takes them within 2ρ.
    fn compute_fine(&mut self, c: u32) {
        let mut near = std::mem::take(&mut self.scratch);
        let mut found = std::mem::take(&mut self.scratch_found);
        found.clear();
        self.fine_features(c, &mut near, &mut found);
        self.set_fine(&found);
        self.scratch = near;
        self.scratch_found = found;
    }

    /// Fine cell `c`'s voxels with whether each is sparse and its feature, onto `out`.
    fn fine_features(&self, c: u32, near: &mut Vec<DVec3>, out: &mut Vec<Found>) {
        self.fine.gather(c, &self.points, near);
        for &v in &self.fine.cells[c as usize].voxels {
            let m = moments_within(near, self.points[v as usize], self.radius);
            let sparse = m.n < self.min_neighbours && self.widen;
            // A sparse voxel's widened feature comes from its coarse cell's pass, which every
            // change that reaches this fine cell has queued too (a coarse cell is two fine ones).
            let feature = if sparse {
                None
            } else {
                Feature::from_moments(&m, self.min_neighbours)
            };
            out.push((v, sparse, feature));
        }
    }

    fn set_fine(&mut self, found: &[Found]) {
        for &(v, sparse, feature) in found {
            let voxel = &mut self.voxels[v as usize];
            voxel.sparse = sparse;
            voxel.feature = feature;
        }
        self.counters.features_computed += found.len() as u64;
    }

    /// The widened features of a coarse cell's sparse voxels.
    fn compute_coarse(&mut self, c: u32) {
        let mut wide = std::mem::take(&mut self.scratch_wide);
        let mut found = std::mem::take(&mut self.scratch_found);
        found.clear();
        self.coarse_features(c, &mut wide, &mut found);
        self.set_coarse(&found);
        self.scratch_wide = wide;
        self.scratch_found = found;
    }

    /// Coarse cell `c`'s sparse voxels with their widened features, onto `out`.
    fn coarse_features(&self, c: u32, wide: &mut Vec<DVec3>, out: &mut Vec<Found>) {
        let members = &self.coarse.cells[c as usize].voxels;
        if !members.iter().any(|&v| self.voxels[v as usize].sparse) {
            return;
        }
        self.coarse.gather(c, &self.points, wide);
        for &v in members {
            if self.voxels[v as usize].sparse {
                let m = moments_within(wide, self.points[v as usize], 2.0 * self.radius);
                out.push((v, true, Feature::from_moments(&m, self.min_neighbours)));
            }
        }
    }

    fn set_coarse(&mut self, found: &[Found]) {
        for &(v, _, feature) in found {
            self.voxels[v as usize].feature = feature;
        }
        self.counters.features_widened += found.len() as u64;
    }

    /// Computes every pending neighbourhood now (the end of a sweep): the fine cells first (they
    /// decide which voxels are sparse), then the coarse ones. Each cell's features depend on the
    /// points alone, so the cells are computed on two threads and then set, as one would.
    pub fn flush(&mut self) {
        let cells = self.fine.take_all();
        let found = crate::parallel::chunked(&cells, |cells| {
            let (mut near, mut out) = (Vec::new(), Vec::new());
            for &c in cells {
                self.fine_features(c, &mut near, &mut out);
            }
            out
        });
        self.set_fine(&found);
        if self.widen {
            let cells = self.coarse.take_all();
            let found = crate::parallel::chunked(&cells, |cells| {
                let (mut wide, mut out) = (Vec::new(), Vec::new());
                for &c in cells {
                    self.coarse_features(c, &mut wide, &mut out);
                }
                out
            });
            self.set_coarse(&found);
        }
    }

    /// The voxels' points and features, in a canonical order (by grid key), so that the same voxels
    /// give the same result whatever order they were observed in. Call [`flush`](Self::flush) first.
    pub fn points(&self) -> Vec<CloudPoint> {
        let frame = self.frame();
        let mut order: Vec<(u64, u32)> = self
            .voxels
            .iter()
            .enumerate()
            .map(|(i, v)| (v.key, i as u32))
            .collect();
        order.sort_unstable_by_key(|e| e.0);
        crate::parallel::map(&order, |&(_, i)| CloudPoint {
            position: frame.to_world(self.points[i as usize]),
            // Computed in the local frame; reported, like the position, in the world's.
            feature: self.voxels[i as usize]
                .feature
                .map(|f| f.turned(|n| frame.dir_to_world(n))),
        })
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
        let (key, cell, slot, coarse, cslot) = {
            let v = &self.voxels[i];
            (v.key, v.cell, v.slot, v.coarse, v.cslot)
        };
        // Its neighbours must be recomputed (before the cells may be freed).
        self.changed(cell, coarse);
        if let Some(moved) = self.fine.remove(cell, slot) {
            self.voxels[moved as usize].slot = slot;
        }
        if self.widen
            && let Some(moved) = self.coarse.remove(coarse, cslot)
        {
            self.voxels[moved as usize].cslot = cslot;
        }
        // Out of the array: the last voxel takes its index.
        self.map.remove(&key);
        let last = self.voxels.len() - 1;
        self.voxels.swap_remove(i);
        self.points.swap_remove(i);
        if i != last {
            let m = &self.voxels[i];
            self.map.insert(m.key, i as u32);
            self.fine.cells[m.cell as usize].voxels[m.slot as usize] = i as u32;
            if self.widen {
                self.coarse.cells[m.coarse as usize].voxels[m.cslot as usize] = i as u32;
            }
        }
        self.counters.evicted += 1;
    }

    fn clear_keep_counters(&mut self) {
        // In place: the next sweep needs about as much room again.
        self.map.clear();
        self.voxels.clear();
        self.points.clear();
        self.fine.clear();
        self.coarse.clear();
    }

    /// Starts over, counted as a rebase: what the cloud holds was placed in another frame (points
    /// registered with no vehicle pose, the vehicle taken to stand at the world origin, when the
    /// first pose arrives). The next point starts a new local frame.
    pub fn start_over(&mut self) {
        self.counters.rebases += 1;
        self.clear();
    }

    /// Forgets everything (a parameter change that alters the grid).
    pub fn clear(&mut self) {
        self.counters.evicted += self.voxels.len() as u64;
        self.clear_keep_counters();
        self.frame = None;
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

    /// A batch computation: every voxel's PCA from scratch (within 2ρ when fewer than `min`
    /// within ρ), to compare the incremental one with.
    fn batch(points: &[CloudPoint], radius: f64, min: u32) -> Vec<Option<Feature>> {
        let within = |q: DVec3, r: f64| {
            let mut m = Moments::default();
            for p in points {
                let d = p.position - q;
                if d.length_squared() <= r * r {
                    m.add(d);
                }
            }
            m
        };
        points
            .iter()
            .map(|q| {
                let m = within(q.position, radius);
                if m.n >= min {
                    Feature::from_moments(&m, min)
                } else {
                    Feature::from_moments(&within(q.position, 2.0 * radius), min)
                }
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
        c.insert(DVec3::new(1.05, 2.01, 0.01), 4);
        let p = c.points();
        assert!((p[0].position - DVec3::new(1.05, 2.01, 0.01)).length() < 1e-12);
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
    fn only_a_changed_grid_or_neighbourhood_needs_a_rebuild() {
        let (cp, dp) = (params(2), detect(0.3, 5));
        let c = VoxelCloud::new(&cp, &dp);
        assert!(!c.needs_rebuild(&cp, &dp));
        // The window is not part of the grid: it changes in place.
        assert!(!c.needs_rebuild(&params(4), &dp));
        let coarser = CloudParams {
            voxel_m: 0.2,
            ..cp.clone()
        };
        assert!(c.needs_rebuild(&coarser, &dp));
        assert!(c.needs_rebuild(&cp, &detect(0.4, 5)));
        assert!(c.needs_rebuild(&cp, &detect(0.3, 6)));
        let narrow = DetectParams {
            widen_sparse: false,
            ..dp.clone()
        };
        assert!(c.needs_rebuild(&cp, &narrow));
    }

    #[test]
    fn the_counters_count_points_voxels_and_rebases() {
        let mut c = VoxelCloud::new(&params(1), &detect(0.3, 3));
        // Five voxels, two points in each.
        for i in 0..5 {
            for d in [0.01, 0.02] {
                c.insert(DVec3::new(f64::from(i) * 0.5 + d, 0.0, 0.0), 0);
            }
        }
        let k = c.counters();
        assert_eq!(
            (k.points, k.created, k.out_of_range, k.rebases),
            (10, 5, 0, 0)
        );
        assert_eq!(
            c.origin(),
            DVec3::new(0.01 - 0.05, -0.05, -0.05),
            "the first point, half a voxel down"
        );
        // A point 200 km away: the vehicle is elsewhere, and the cloud starts over there.
        let far = DVec3::new(2e5, 0.0, 0.0);
        c.insert(far, 0);
        let k = c.counters();
        assert_eq!((k.points, k.created, k.rebases, k.evicted), (11, 6, 1, 5));
        assert_eq!((c.len(), c.origin()), (1, far - DVec3::splat(0.05)));
        // 9.9 km from there is the same site.
        c.insert(far + DVec3::new(0.0, -9_900.0, 3.0), 0);
        assert_eq!((c.len(), c.counters().rebases), (2, 1));
    }

    #[test]
    fn a_late_first_pose_costs_one_sweep() {
        // The lidar starts before the localisation: the first sweep's points are near the world
        // origin, every later one at UTM coordinates. The cloud follows the data.
        let utm = DVec3::new(512_345.6, 6_543_210.9, 120.0);
        let mut c = VoxelCloud::new(&params(1), &detect(0.3, 3));
        let plane = |o: DVec3, c: &mut VoxelCloud, t: u64| {
            for i in 0..30 {
                for j in 0..30 {
                    c.insert(
                        o + DVec3::new(f64::from(i) * 0.1, f64::from(j) * 0.1, 0.0),
                        t,
                    );
                }
            }
            c.end_line();
        };
        plane(DVec3::new(5.0, 0.0, 0.0), &mut c, 0);
        c.next_sweep(1);
        for sweep in 1..4u64 {
            plane(utm, &mut c, sweep);
            c.flush();
            let pts = c.points();
            assert_eq!(pts.len(), 900, "sweep {sweep}");
            assert!(pts.iter().all(|p| (p.position - utm).length() < 5.0));
            assert!(pts.iter().all(|p| p.feature.is_some()));
            c.next_sweep(sweep + 1);
        }
        let k = c.counters();
        assert_eq!((k.rebases, k.out_of_range), (1, 0));
    }

    #[test]
    fn a_given_frame_lands_points_in_the_same_voxels() {
        let o = DVec3::new(0.05, 0.05, 0.0);
        let mut c = VoxelCloud::new(&params(1), &detect(0.3, 3));
        c.set_frame(o.into());
        c.insert(DVec3::new(0.06, 0.06, 0.01), 0);
        c.insert(DVec3::new(0.14, 0.14, 0.01), 0);
        assert_eq!((c.len(), c.origin()), (1, o), "one voxel from 0.05 to 0.15");
        c.set_frame(DVec3::ZERO.into());
        assert_eq!(c.origin(), o, "not once it holds points");
        // Turned by 45°, at UTM coordinates: voxels are cut along the frame's axes, so local
        // (0.02, 0.05) and (0.08, 0.05) share one and (0.12, 0.05) has its own.
        let f = LocalFrame::new(DVec3::new(500_000.0, 6_500_000.0, 0.0), 45f64.to_radians());
        let mut t = VoxelCloud::new(&params(1), &detect(0.3, 3));
        t.set_frame(f);
        let local = [(0.02, 0.05), (0.08, 0.05), (0.12, 0.05)].map(|(x, y)| DVec3::new(x, y, 0.05));
        for l in local {
            t.insert(f.to_world(l), 0);
        }
        assert_eq!(t.len(), 2);
        let mean = f.to_world(DVec3::new(0.05, 0.05, 0.05));
        assert!(
            t.points()
                .iter()
                .any(|p| (p.position - mean).length() < 1e-9)
        );
    }

    #[test]
    fn a_new_cloud_takes_the_vehicles_heading_and_keeps_it() {
        let mut c = VoxelCloud::new(&params(1), &detect(0.3, 3));
        c.set_heading(1.0);
        let p = DVec3::new(500_000.0, 6_500_000.0, 30.0);
        c.insert(p, 0);
        c.set_heading(2.0);
        c.insert(p + DVec3::X, 0);
        let f = c.frame();
        assert_eq!(f.yaw, 1.0);
        assert!((f.to_local(p) - DVec3::splat(0.05)).length() < 1e-9);
        // A rebase starts over with the heading given since.
        c.insert(p + DVec3::new(20_000.0, 0.0, 0.0), 0);
        assert_eq!(c.frame().yaw, 2.0);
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
                        // Far on one side the scan thins out: only every third point and line.
                        if k > 45 && (k % 3 != 0 || line % 3 != 0) {
                            continue;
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
            assert!(c.counters().features_widened > 0, "the sparse side widens");
        }
    }

    #[test]
    fn lines_ended_later_give_the_same_features() {
        // The same scan, once with every line's neighbourhoods brought up to date as it ends, once
        // in bursts of 10 lines brought up to date after the burst, once only by the flush.
        let scan = |c: &mut VoxelCloud, later: &dyn Fn(i32) -> bool| {
            for line in 0..40 {
                for k in 0..60 {
                    let x = f64::from(k) * 0.07;
                    let y = f64::from(line) * 0.06;
                    c.insert(DVec3::new(x, y, 0.3 * x + 0.1 * (3.0 * y).sin()), 0);
                }
                if later(line) {
                    c.end_line_later();
                } else {
                    c.end_line();
                }
            }
            let before_flush = c.counters().features_computed;
            c.flush();
            (c.points(), before_flush)
        };
        let mut each = VoxelCloud::new(&params(1), &detect(0.3, 5));
        let (want, early) = scan(&mut each, &|_| false);
        assert!(early > 0, "most lines are done before the flush");
        for (name, later) in [
            (
                "bursts",
                &(|line: i32| line % 10 != 9) as &dyn Fn(i32) -> bool,
            ),
            ("all by the flush", &|_| true),
        ] {
            let mut c = VoxelCloud::new(&params(1), &detect(0.3, 5));
            let (got, before_flush) = scan(&mut c, later);
            assert_eq!(got, want, "{name}");
            assert!(
                before_flush <= early,
                "{name}: {before_flush} against {early}"
            );
            if name == "all by the flush" {
                assert_eq!(before_flush, 0);
            }
        }
    }
}
