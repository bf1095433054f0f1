//! Radially bounded nearest-neighbour clustering (Klasing et al., ICRA 2008) with union-find: two
//! points within r are in the same cluster; clusters smaller than a minimum are dropped. The result
//! equals the connected components of the r-neighbourhood graph (the same partition as PCL's
//! `EuclideanClusterExtraction` and Open3D's DBSCAN with min_points = 1).

use crate::cloud::{KeyMap, pack};
use glam::DVec3;

struct UnionFind {
    parent: Vec<u32>,
    rank: Vec<u8>,
}

impl UnionFind {
    fn new(n: usize) -> Self {
        UnionFind {
            parent: (0..n as u32).collect(),
            rank: vec![0; n],
        }
    }

    fn find(&mut self, mut x: u32) -> u32 {
        while self.parent[x as usize] != x {
            let p = self.parent[x as usize];
            self.parent[x as usize] = self.parent[p as usize];
            x = p;
        }
        x
    }

    fn union(&mut self, a: u32, b: u32) {
        let (a, b) = (self.find(a), self.find(b));
        if a == b {
            return;
        }
        let (ra, rb) = (self.rank[a as usize], self.rank[b as usize]);
        if ra < rb {
            self.parent[a as usize] = b;
        } else {
            self.parent[b as usize] = a;
            if ra == rb {
                self.rank[a as usize] += 1;
            }
        }
    }
}

/// Clusters of `points` (any order). Returns each point's cluster (numbered 0.. by the first point
/// of each cluster in input order; `None` for points in clusters below `min_size`) and the size of
/// each kept cluster.
pub fn rbnn(points: &[DVec3], radius: f64, min_size: usize) -> (Vec<Option<u32>>, Vec<usize>) {
    let n = points.len();
    let inv = 1.0 / radius;
    let r2 = radius * radius;
    let origin = points.first().copied().unwrap_or(DVec3::ZERO);
    let cell = |p: DVec3| {
        let q = (p - origin) * inv;
        [q.x.floor() as i64, q.y.floor() as i64, q.z.floor() as i64]
    };
    let mut grid: KeyMap<Vec<u32>> = KeyMap::default();
    for (i, p) in points.iter().enumerate() {
        if let Some(k) = pack(cell(*p)) {
            grid.entry(k).or_default().push(i as u32);
        }
    }
    let mut uf = UnionFind::new(n);
    // Each pair once: the point's own cell (later points only) and the 13 cells "after" it.
    const FORWARD: [[i64; 3]; 13] = [
        [1, 0, 0],
        [-1, 1, 0],
        [0, 1, 0],
        [1, 1, 0],
        [-1, -1, 1],
        [0, -1, 1],
        [1, -1, 1],
        [-1, 0, 1],
        [0, 0, 1],
        [1, 0, 1],
        [-1, 1, 1],
        [0, 1, 1],
        [1, 1, 1],
    ];
    let cells: Vec<(u64, Vec<u32>)> = grid.into_iter().collect();
    let at: KeyMap<u32> = cells
        .iter()
        .enumerate()
        .map(|(c, (k, _))| (*k, c as u32))
        .collect();
    let close = |i: u32, j: u32| (points[j as usize] - points[i as usize]).length_squared() <= r2;
    // Within each cell first, so that it is known which cells are one component already (and
    // stay one: unions only merge). Between two such cells one pair within r joins them, and
    // none is looked for when they are joined already; on a dense surface that is most pairs.
    let mut whole = vec![false; cells.len()];
    for (c, (_, members)) in cells.iter().enumerate() {
        for (a, &i) in members.iter().enumerate() {
            for &j in &members[a + 1..] {
                if close(i, j) {
                    uf.union(i, j);
                }
            }
        }
        let root = uf.find(members[0]);
        whole[c] = members.iter().all(|&m| uf.find(m) == root);
    }
    for (c, (k, members)) in cells.iter().enumerate() {
        let [x, y, z] = crate::cloud::unpack(*k);
        for d in FORWARD {
            let Some(&o) = pack([x + d[0], y + d[1], z + d[2]]).and_then(|nk| at.get(&nk)) else {
                continue;
            };
            let other = &cells[o as usize].1;
            if whole[c] && whole[o as usize] {
                if uf.find(members[0]) != uf.find(other[0])
                    && let Some((i, j)) = members
                        .iter()
                        .find_map(|&i| other.iter().find(|&&j| close(i, j)).map(|&j| (i, j)))
                {
                    uf.union(i, j);
                }
                continue;
            }
            for &i in members {
                for &j in other {
                    if close(i, j) {
                        uf.union(i, j);
                    }
                }
            }
        }
    }
    let mut root_size = vec![0usize; n];
    for i in 0..n {
        let r = uf.find(i as u32);
        root_size[r as usize] += 1;
    }
    let mut id_of_root = vec![u32::MAX; n];
    let mut sizes = Vec::new();
    let mut labels = vec![None; n];
    for (i, label) in labels.iter_mut().enumerate() {
        let r = uf.find(i as u32) as usize;
        if root_size[r] < min_size {
            continue;
        }
        if id_of_root[r] == u32::MAX {
            id_of_root[r] = sizes.len() as u32;
            sizes.push(root_size[r]);
        }
        *label = Some(id_of_root[r]);
    }
    (labels, sizes)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn two_blobs_and_a_speck() {
        let mut pts = Vec::new();
        for i in 0..10 {
            for j in 0..10 {
                pts.push(DVec3::new(f64::from(i) * 0.1, f64::from(j) * 0.1, 0.0));
                pts.push(DVec3::new(
                    5.0 + f64::from(i) * 0.1,
                    f64::from(j) * 0.1,
                    0.2,
                ));
            }
        }
        pts.push(DVec3::new(20.0, 0.0, 0.0));
        let (labels, sizes) = rbnn(&pts, 0.15, 5);
        assert_eq!(sizes, [100, 100]);
        assert_eq!(labels[0], Some(0));
        assert_eq!(labels[1], Some(1));
        assert_eq!(labels[200], None, "the lone point is dropped");
    }

    proptest! {
        #[test]
        fn equals_connected_components_by_brute_force(
            pts in proptest::collection::vec((0.0f64..6.0, 0.0f64..6.0, 0.0f64..2.0), 1..120),
            // Radii on both sides of 1 m: the grid's cell is the radius, whatever its size.
            r in 0.1f64..2.5,
        ) {
            let pts: Vec<DVec3> = pts.into_iter().map(|(x, y, z)| DVec3::new(x, y, z)).collect();
            let (labels, _) = rbnn(&pts, r, 1);
            // Brute force: flood fill over all pairs.
            let n = pts.len();
            let mut comp = vec![usize::MAX; n];
            let mut next = 0;
            for s in 0..n {
                if comp[s] != usize::MAX { continue; }
                let mut stack = vec![s];
                comp[s] = next;
                while let Some(a) = stack.pop() {
                    for b in 0..n {
                        if comp[b] == usize::MAX && (pts[a] - pts[b]).length_squared() <= r * r {
                            comp[b] = next;
                            stack.push(b);
                        }
                    }
                }
                next += 1;
            }
            for a in 0..n {
                for b in 0..n {
                    prop_assert_eq!(labels[a] == labels[b], comp[a] == comp[b]);
                }
            }
        }
    }
}
