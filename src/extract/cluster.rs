//! Euclidean (single-linkage) clustering of 3D points on a voxel hash.
//!
//! Two points belong to one cluster when a chain of points links them with every step at most
//! `tolerance` long. The grid's cells have an edge of `tolerance / sqrt(3)`, so every two points
//! of one cell are already within the tolerance: cells are the unit of the union-find, and a
//! pair of neighbouring cells (up to two cells apart) is compared point by point only while the
//! two cells are not yet in one set. The cost is linear in the number of points for any scene
//! that is not a single dense blob, and stays bounded for dense clusters (no O(n^2) pass).

use std::collections::HashMap;

use nalgebra::Vector3;

/// Cell coordinates of the voxel hash.
type CellKey = [i64; 3];

/// Groups `points` (metres, any frame) into clusters: each returned vector holds the indices
/// into `points` of one cluster, in increasing order; clusters are sorted by their first index.
///
/// `tolerance_m` must be positive and finite; otherwise every point is its own cluster.
pub fn euclidean_clusters(points: &[Vector3<f64>], tolerance_m: f64) -> Vec<Vec<usize>> {
    if !(tolerance_m.is_finite() && tolerance_m > 0.0) {
        return (0..points.len()).map(|i| vec![i]).collect();
    }
    let cell_m = tolerance_m / 3f64.sqrt();
    let tol2 = tolerance_m * tolerance_m;

    // Points of each cell; points with non-finite coordinates are singletons.
    let mut cell_of_key: HashMap<CellKey, usize> = HashMap::new();
    let mut cells: Vec<Vec<usize>> = Vec::new();
    let mut keys: Vec<CellKey> = Vec::new();
    let mut singletons = Vec::new();
    for (i, p) in points.iter().enumerate() {
        let Some(key) = cell_key(p, cell_m) else {
            singletons.push(i);
            continue;
        };
        let c = *cell_of_key.entry(key).or_insert_with(|| {
            cells.push(Vec::new());
            keys.push(key);
            cells.len() - 1
        });
        cells[c].push(i);
    }

    let mut sets = UnionFind::new(cells.len());
    for (a, key) in keys.iter().enumerate() {
        for offset in half_neighbourhood() {
            let nk = [key[0] + offset[0], key[1] + offset[1], key[2] + offset[2]];
            let Some(&b) = cell_of_key.get(&nk) else {
                continue;
            };
            if sets.find(a) == sets.find(b) {
                continue;
            }
            let linked = cells[a].iter().any(|&i| {
                cells[b]
                    .iter()
                    .any(|&j| (points[i] - points[j]).norm_squared() <= tol2)
            });
            if linked {
                sets.union(a, b);
            }
        }
    }

    let mut by_root: HashMap<usize, Vec<usize>> = HashMap::new();
    for (c, members) in cells.iter().enumerate() {
        by_root
            .entry(sets.find(c))
            .or_default()
            .extend_from_slice(members);
    }
    let mut clusters: Vec<Vec<usize>> = by_root.into_values().collect();
    clusters.extend(singletons.into_iter().map(|i| vec![i]));
    for c in &mut clusters {
        c.sort_unstable();
    }
    clusters.sort_unstable_by_key(|c| c[0]);
    clusters
}

fn cell_key(p: &Vector3<f64>, cell_m: f64) -> Option<CellKey> {
    let mut key = [0i64; 3];
    for (k, v) in key.iter_mut().zip(p.iter()) {
        let c = (v / cell_m).floor();
        // Beyond about 9e15 cells the key would saturate; such points are not a scene.
        if !c.is_finite() || c.abs() > 9.0e15 {
            return None;
        }
        *k = c as i64;
    }
    Some(key)
}

/// Offsets to the cells that can hold a point within the tolerance (up to two cells away on
/// each axis), only the lexicographically positive half: each unordered pair is visited once.
fn half_neighbourhood() -> impl Iterator<Item = [i64; 3]> {
    (-2..=2i64).flat_map(|x| {
        (-2..=2i64).flat_map(move |y| {
            (-2..=2i64)
                .map(move |z| [x, y, z])
                .filter(|o| *o > [0, 0, 0])
        })
    })
}

/// Disjoint sets with path halving and union by size.
struct UnionFind {
    parent: Vec<usize>,
    size: Vec<usize>,
}

impl UnionFind {
    fn new(n: usize) -> Self {
        Self {
            parent: (0..n).collect(),
            size: vec![1; n],
        }
    }

    fn find(&mut self, mut x: usize) -> usize {
        while self.parent[x] != x {
            self.parent[x] = self.parent[self.parent[x]];
            x = self.parent[x];
        }
        x
    }

    fn union(&mut self, a: usize, b: usize) {
        let (mut ra, mut rb) = (self.find(a), self.find(b));
        if ra == rb {
            return;
        }
        if self.size[ra] < self.size[rb] {
            std::mem::swap(&mut ra, &mut rb);
        }
        self.parent[rb] = ra;
        self.size[ra] += self.size[rb];
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// Reference single-linkage clustering by brute force (O(n^2)), independent of the grid.
    fn brute_force(points: &[Vector3<f64>], tol: f64) -> Vec<Vec<usize>> {
        let n = points.len();
        let mut label: Vec<Option<usize>> = vec![None; n];
        let mut out = Vec::new();
        for s in 0..n {
            if label[s].is_some() {
                continue;
            }
            let id = out.len();
            let mut stack = vec![s];
            label[s] = Some(id);
            let mut members = Vec::new();
            while let Some(i) = stack.pop() {
                members.push(i);
                for j in 0..n {
                    if label[j].is_none() && (points[i] - points[j]).norm() <= tol {
                        label[j] = Some(id);
                        stack.push(j);
                    }
                }
            }
            members.sort_unstable();
            out.push(members);
        }
        out.sort_unstable_by_key(|c| c[0]);
        out
    }

    #[test]
    fn matches_brute_force_on_random_clouds() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        for trial in 0..20 {
            let n = 50 + trial * 20;
            let points: Vec<Vector3<f64>> = (0..n)
                .map(|_| {
                    Vector3::new(
                        rng.gen_range(-1.0..1.0),
                        rng.gen_range(-1.0..1.0),
                        rng.gen_range(-0.3..0.3),
                    )
                })
                .collect();
            let tol = rng.gen_range(0.05..0.2);
            assert_eq!(
                euclidean_clusters(&points, tol),
                brute_force(&points, tol),
                "trial {trial}"
            );
        }
    }

    #[test]
    fn separates_two_blobs_and_keeps_a_chain_together() {
        let mut points = Vec::new();
        // A chain of points 9 cm apart along x: one cluster at tolerance 10 cm.
        for i in 0..20 {
            points.push(Vector3::new(i as f64 * 0.09, 0.0, 0.0));
        }
        // A blob 50 cm away from the chain's end.
        for i in 0..5 {
            points.push(Vector3::new(2.21 + i as f64 * 0.01, 0.0, 0.0));
        }
        let clusters = euclidean_clusters(&points, 0.1);
        assert_eq!(clusters.len(), 2);
        assert_eq!(clusters[0].len(), 20);
        assert_eq!(clusters[1].len(), 5);
    }

    #[test]
    fn non_finite_points_and_bad_tolerance_do_not_panic() {
        let points = vec![
            Vector3::new(f64::NAN, 0.0, 0.0),
            Vector3::new(0.0, 0.0, 0.0),
            Vector3::new(0.01, 0.0, 0.0),
            Vector3::new(f64::INFINITY, 0.0, 0.0),
        ];
        let clusters = euclidean_clusters(&points, 0.05);
        assert_eq!(clusters, vec![vec![0], vec![1, 2], vec![3]]);
        assert_eq!(euclidean_clusters(&points, 0.0).len(), 4);
        assert_eq!(euclidean_clusters(&points, f64::NAN).len(), 4);
        assert!(euclidean_clusters(&[], 0.1).is_empty());
    }
}
