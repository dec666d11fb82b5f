//! Welding by distance: vertices closer than a tolerance merged into one, for meshes whose
//! files hold copies of a vertex a rounding apart (STL in single precision, exports that
//! write each face's corners separately).
//!
//! The vertices are sorted into a sparse grid of cubic cells one tolerance wide (sorted by
//! cell rather than hashed), so any two vertices closer than the tolerance lie in the same
//! cell or in adjacent ones. Each cell is compared with itself and its 13 "forward"
//! neighbours (the other 13 see it as theirs), found by a sweep in the cells' order, in
//! parallel; the close pairs are joined by union-find, so merging is transitive (a chain of
//! vertices each close to the next becomes one). Cost: a parallel sort of the vertices by
//! cell, a linear sweep, and the pairs within each pair of adjacent cells, which stays linear
//! while a cell holds few vertices (a tolerance far below the edge lengths).

use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::geometry::{sub, Vec3};
use crate::mesh::Mesh;

/// Disjoint sets over vertex indices whose root is always the smallest index of its set.
struct Clusters(Vec<u32>);

impl Clusters {
    fn root(&mut self, mut v: u32) -> u32 {
        while self.0[v as usize] != v {
            let up = self.0[self.0[v as usize] as usize];
            self.0[v as usize] = up;
            v = up;
        }
        v
    }

    fn join(&mut self, a: u32, b: u32) {
        let (ra, rb) = (self.root(a), self.root(b));
        let (keep, drop) = (ra.min(rb), ra.max(rb));
        self.0[drop as usize] = keep;
    }
}

/// The grid cell of `p` for cells `tolerance` wide (saturating far from the origin, where
/// cells merge: the distance test keeps the result right, only slower).
fn cell(p: Vec3, tolerance: f64) -> [i64; 3] {
    p.map(|c| (c / tolerance).floor() as i64)
}

/// The cell rows `(dx, dy)` holding, with `dz` in `-1..=1`, 12 of the 13 forward neighbours
/// of a cell (lexicographically after it); the 13th is `(0, 0, 1)`, the next cell in order.
const ROWS: [[i64; 2]; 4] = [[0, 1], [1, -1], [1, 0], [1, 1]];

/// How many cells one parallel task sweeps.
const CELLS_PER_TASK: usize = 4096;

/// The pairs `(i, j)` of vertices closer than `tolerance`, each once (possibly more often
/// with cells saturated far from the origin).
///
/// The vertices are sorted by cell, lexicographically. A cell's forward neighbours in row
/// `(dx, dy)` are the cells from `(x + dx, y + dy, z - 1)` to `(x + dx, y + dy, z + 1)`,
/// contiguous in that order, and where that range starts only moves forward as the sweep
/// goes through the cells: one pointer per row finds them, with no hashing and in memory
/// order. Tasks of [`CELLS_PER_TASK`] cells start their pointers by binary search.
fn close_pairs(vertices: &[Vec3], tolerance: f64) -> Vec<(u32, u32)> {
    let mut order: Vec<([i64; 3], u32)> =
        vertices.par_iter().enumerate().map(|(i, &p)| (cell(p, tolerance), i as u32)).collect();
    order.par_sort_unstable();
    // Each cell: its key and its range in `order`.
    let mut cells: Vec<([i64; 3], usize, usize)> = Vec::new();
    for run in order.chunk_by(|x, y| x.0 == y.0) {
        let start = cells.last().map_or(0, |c| c.2);
        cells.push((run[0].0, start, start + run.len()));
    }
    let close = |i: u32, j: u32| {
        let d = sub(vertices[i as usize], vertices[j as usize]);
        d[0] * d[0] + d[1] * d[1] + d[2] * d[2] < tolerance * tolerance
    };
    let shifted = |key: [i64; 3], d: [i64; 3]| [0, 1, 2].map(|k| key[k].saturating_add(d[k]));
    let tasks: Vec<usize> = (0..cells.len()).step_by(CELLS_PER_TASK).collect();
    tasks
        .par_iter()
        .flat_map_iter(|&first| {
            let mine = &cells[first..(first + CELLS_PER_TASK).min(cells.len())];
            let mut pairs = Vec::new();
            let mut from = ROWS.map(|[dx, dy]| {
                let target = shifted(mine[0].0, [dx, dy, -1]);
                cells.partition_point(|c| c.0 < target)
            });
            let pair_up = |pairs: &mut Vec<(u32, u32)>,
                           here: &[([i64; 3], u32)],
                           there: &[([i64; 3], u32)]| {
                for a in here {
                    pairs.extend(there.iter().filter(|b| close(a.1, b.1)).map(|b| (a.1, b.1)));
                }
            };
            for (i, &(key, start, end)) in mine.iter().enumerate() {
                let here = &order[start..end];
                for (k, a) in here.iter().enumerate() {
                    pairs.extend(
                        here[k + 1..].iter().filter(|b| close(a.1, b.1)).map(|b| (a.1, b.1)),
                    );
                }
                if let Some(next) = cells.get(first + i + 1) {
                    if next.0 == shifted(key, [0, 0, 1]) {
                        pair_up(&mut pairs, here, &order[next.1..next.2]);
                    }
                }
                for (r, [dx, dy]) in ROWS.iter().enumerate() {
                    let (lo, hi) = (shifted(key, [*dx, *dy, -1]), shifted(key, [*dx, *dy, 1]));
                    while from[r] < cells.len() && cells[from[r]].0 < lo {
                        from[r] += 1;
                    }
                    for c in cells[from[r]..].iter().take_while(|c| c.0 <= hi) {
                        pair_up(&mut pairs, here, &order[c.1..c.2]);
                    }
                }
            }
            pairs
        })
        .collect()
}

impl Mesh {
    /// Vertices closer than `tolerance` (Euclidean, model units) merged, transitively
    /// (union-find over a grid of cells `tolerance` wide), each cluster at the position
    /// of its first (lowest-index) vertex; then welded and cleaned as [`Mesh::new`] does
    /// (triangles left with a repeated vertex dropped). Returns the mesh and how many vertices
    /// were merged away. The result's [`Mesh::input_vertices`] is this mesh's, and its
    /// [`Mesh::dropped_triangles`] adds the triangles dropped here to this mesh's.
    ///
    /// Errors: [`Error::InvalidParameter`] for a tolerance that is not finite and > 0;
    /// [`Error::InvalidMesh`] when every triangle collapses.
    pub fn welded(&self, tolerance: f64) -> Result<(Mesh, usize)> {
        if !(tolerance.is_finite() && tolerance > 0.0) {
            return Err(Error::InvalidParameter(format!(
                "weld tolerance {tolerance} is not a finite positive length"
            )));
        }
        let n = self.vertices.len();
        let mut clusters = Clusters((0..n as u32).collect());
        for (a, b) in close_pairs(&self.vertices, tolerance) {
            clusters.join(a, b);
        }
        // Clusters' positions are distinct (equal positions are closer than any tolerance), so
        // numbering the roots in order is what `Mesh::new` would do with the moved vertices.
        let mut id = vec![u32::MAX; n];
        let mut vertices = Vec::new();
        for v in 0..n as u32 {
            let root = clusters.root(v) as usize;
            if id[root] == u32::MAX {
                id[root] = vertices.len() as u32;
                vertices.push(self.vertices[root]);
            }
            id[v as usize] = id[root];
        }
        let triangles: Vec<[u32; 3]> = self
            .triangles
            .iter()
            .map(|t| t.map(|v| id[v as usize]))
            .filter(|t| t[0] != t[1] && t[1] != t[2] && t[0] != t[2])
            .collect();
        if triangles.is_empty() {
            return Err(Error::InvalidMesh(format!(
                "all {} triangles collapse when welded within {tolerance}",
                self.triangles.len()
            )));
        }
        let merged = n - vertices.len();
        let dropped = self.triangles.len() - triangles.len();
        let out = Mesh {
            vertices,
            triangles,
            input_vertices: self.input_vertices,
            dropped_triangles: self.dropped_triangles + dropped,
            winding: self.winding,
        };
        Ok((out, merged))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::mesh_topology::MeshInfo;
    use crate::mesh::primitives::cuboid;
    use crate::mesh::MeshBuffer;

    /// A unit cube whose twelve triangles have corners of their own, each moved by up to
    /// `jitter` (deterministically).
    fn triangle_soup(jitter: f64) -> Mesh {
        let cube = cuboid([0.0; 3], [1.0; 3]);
        let mut vertices = Vec::new();
        let mut triangles = Vec::new();
        for (t, tri) in cube.triangles.iter().enumerate() {
            let base = vertices.len() as u32;
            for (k, &v) in tri.iter().enumerate() {
                let s = ((t * 3 + k) as f64 * 0.618_033_988_75).fract() - 0.5;
                vertices.push(cube.vertices[v as usize].map(|c| c + jitter * s));
            }
            triangles.push([base, base + 1, base + 2]);
        }
        Mesh::new(MeshBuffer { vertices, triangles }).unwrap()
    }

    #[test]
    fn a_soup_of_corners_welds_into_a_closed_cube() {
        let soup = triangle_soup(1e-6);
        assert_eq!(soup.vertices().len(), 36);
        assert!(!MeshInfo::of(&soup).closed);
        let (cube, merged) = soup.welded(1e-5).unwrap();
        assert_eq!(merged, 28);
        assert_eq!(cube.vertices().len(), 8);
        assert_eq!(cube.input_vertices(), 36);
        let info = MeshInfo::of(&cube);
        assert!(info.closed && info.oriented, "{info:?}");
        assert!((info.volume.unwrap() - 1.0).abs() < 1e-4);
        // Each cluster sits at its first vertex.
        assert_eq!(cube.vertices()[0], soup.vertices()[0]);
    }

    #[test]
    fn a_tolerance_below_the_gaps_merges_nothing() {
        let soup = triangle_soup(1e-3);
        let (same, merged) = soup.welded(1e-9).unwrap();
        assert_eq!(merged, 0);
        assert_eq!(same, soup);
    }

    #[test]
    fn merging_is_transitive_and_drops_collapsed_triangles() {
        // A chain 0 - 1 - 2 with steps below the tolerance but 0 and 2 farther apart than it;
        // the triangle over the chain collapses, the other keeps its corners.
        let m = Mesh::new(MeshBuffer {
            vertices: vec![[0.0; 3], [0.6, 0.0, 0.0], [1.2, 0.0, 0.0], [0.0, 5.0, 0.0], [5.0; 3]],
            triangles: vec![[0, 1, 3], [2, 3, 4]],
        })
        .unwrap();
        let (w, merged) = m.welded(1.0).unwrap();
        assert_eq!(merged, 2);
        assert_eq!(w.triangles(), &[[0, 1, 2]]);
        assert_eq!(w.vertices()[0], [0.0; 3]);
        assert_eq!(w.dropped_triangles(), 1);
    }

    #[test]
    fn the_sweep_spans_its_tasks() {
        // A 30^3 lattice of unit spacing: every vertex is close to its axis neighbours only,
        // and its 27000 cells make several tasks.
        let vertices: Vec<Vec3> = (0..27_000)
            .map(|i| [i % 30, i / 30 % 30, i / 900].map(|c| f64::from(c) - 15.0))
            .collect();
        let mut pairs: Vec<(u32, u32)> =
            close_pairs(&vertices, 1.01).into_iter().map(|(a, b)| (a.min(b), a.max(b))).collect();
        pairs.sort_unstable();
        assert_eq!(pairs.len(), 3 * 30 * 30 * 29);
        assert!(pairs.windows(2).all(|w| w[0] != w[1]));
        assert!(pairs.iter().all(|&(a, b)| [1, 30, 900].contains(&(b - a))));
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(64))]

        #[test]
        fn the_sweep_finds_exactly_the_close_pairs(
            points in proptest::collection::vec((-8i32..8, -8i32..8, -8i32..8), 1..300),
            tolerance in 0.2f64..1.5,
        ) {
            let vertices: Vec<Vec3> =
                points.iter().map(|&(x, y, z)| [x, y, z].map(|c| f64::from(c) * 0.37)).collect();
            let mut got: Vec<(u32, u32)> =
                close_pairs(&vertices, tolerance).into_iter().map(|(a, b)| (a.min(b), a.max(b))).collect();
            got.sort_unstable();
            let mut want = Vec::new();
            for i in 0..vertices.len() {
                for j in i + 1..vertices.len() {
                    let d = sub(vertices[i], vertices[j]);
                    if d[0] * d[0] + d[1] * d[1] + d[2] * d[2] < tolerance * tolerance {
                        want.push((i as u32, j as u32));
                    }
                }
            }
            proptest::prop_assert_eq!(got, want);
        }
    }

    /// Timing on a large soup, run by hand:
    /// `cargo test --release -p dexmorph --lib weld_timing -- --ignored --nocapture`.
    #[test]
    #[ignore]
    fn weld_timing() {
        let sphere = crate::mesh::primitives::icosphere([0.0; 3], 1.0, 8);
        let mut vertices = Vec::with_capacity(3 * sphere.triangles.len());
        for (i, t) in sphere.triangles.iter().enumerate() {
            for (k, &v) in t.iter().enumerate() {
                let s = ((3 * i + k) as f64 * 0.618_033_988_75).fract() - 0.5;
                vertices.push(sphere.vertices[v as usize].map(|c| c + 1e-7 * s));
            }
        }
        let n = sphere.triangles.len() as u32;
        let soup = Mesh::new(MeshBuffer {
            vertices,
            triangles: (0..n).map(|t| [3 * t, 3 * t + 1, 3 * t + 2]).collect(),
        })
        .unwrap();
        let start = std::time::Instant::now();
        let (m, merged) = soup.welded(1e-6).unwrap();
        println!(
            "welded: {} vertices to {} ({merged} merged) in {:?}",
            soup.vertices().len(),
            m.vertices().len(),
            start.elapsed()
        );
        assert_eq!(m.vertices().len(), sphere.vertices.len());
    }

    #[test]
    fn rejects_bad_tolerances_and_total_collapse() {
        let m = triangle_soup(0.0);
        for t in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            assert!(matches!(m.welded(t), Err(Error::InvalidParameter(_))), "{t}");
        }
        assert!(matches!(m.welded(10.0), Err(Error::InvalidMesh(_))));
    }
}
