//! Welding by distance: vertices closer than a tolerance merged into one, for meshes whose
//! files hold copies of a vertex a rounding apart (STL in single precision, exports that
//! write each face's corners separately).
//!
//! The vertices are sorted into a hash grid of cubic cells one tolerance wide, so any two
//! vertices closer than the tolerance lie in the same cell or in adjacent ones. Each cell is
//! compared with itself and its 13 "forward" neighbours (the other 13 see it as theirs), in
//! parallel; the close pairs are joined by union-find, so merging is transitive (a chain of
//! vertices each close to the next becomes one). Cost: a sort of the vertices by cell, one
//! hash lookup per cell and neighbour, and the pairs within each pair of adjacent cells,
//! which stays linear while a cell holds few vertices (a tolerance far below the edge
//! lengths).

use std::collections::HashMap;
use std::hash::BuildHasherDefault;

use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::geometry::{sub, Vec3};
use crate::mesh::{Mesh, MeshBuffer, WeldHasher};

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

/// The pairs `(i, j)` of vertices closer than `tolerance`, each once.
fn close_pairs(vertices: &[Vec3], tolerance: f64) -> Vec<(u32, u32)> {
    let mut order: Vec<([i64; 3], u32)> =
        vertices.par_iter().enumerate().map(|(i, &p)| (cell(p, tolerance), i as u32)).collect();
    order.par_sort_unstable();
    let mut cells: Vec<(usize, usize)> = Vec::new();
    let mut index: HashMap<[i64; 3], usize, BuildHasherDefault<WeldHasher>> =
        HashMap::with_hasher(Default::default());
    for (i, run) in order.chunk_by(|x, y| x.0 == y.0).enumerate() {
        let start = cells.last().map_or(0, |c| c.1);
        cells.push((start, start + run.len()));
        index.insert(run[0].0, i);
    }
    let forward: Vec<[i64; 3]> = (-1..=1)
        .flat_map(|x| (-1..=1).flat_map(move |y| (-1..=1).map(move |z| [x, y, z])))
        .filter(|d| *d > [0, 0, 0])
        .collect();
    let close = |i: u32, j: u32| {
        let d = sub(vertices[i as usize], vertices[j as usize]);
        d[0] * d[0] + d[1] * d[1] + d[2] * d[2] < tolerance * tolerance
    };
    cells
        .par_iter()
        .flat_map_iter(|&(start, end)| {
            let here = &order[start..end];
            let mut pairs = Vec::new();
            for (k, a) in here.iter().enumerate() {
                pairs.extend(here[k + 1..].iter().filter(|b| close(a.1, b.1)).map(|b| (a.1, b.1)));
            }
            let key = here[0].0;
            for d in &forward {
                let near = [0, 1, 2].map(|k| key[k].saturating_add(d[k]));
                let Some(&c) = index.get(&near) else { continue };
                let there = &order[cells[c].0..cells[c].1];
                for a in here {
                    pairs.extend(there.iter().filter(|b| close(a.1, b.1)).map(|b| (a.1, b.1)));
                }
            }
            pairs
        })
        .collect()
}

impl Mesh {
    /// Vertices closer than `tolerance` (Euclidean, model units) merged, transitively
    /// (union-find over a hash grid of cells `tolerance` wide), each cluster at the position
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
        let vertices: Vec<Vec3> =
            (0..n as u32).map(|v| self.vertices[clusters.root(v) as usize]).collect();
        let mut out = Mesh::new(MeshBuffer { vertices, triangles: self.triangles.clone() })?;
        let merged = n - out.vertices.len();
        out.input_vertices = self.input_vertices;
        out.dropped_triangles += self.dropped_triangles;
        Ok((out, merged))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::mesh_topology::MeshInfo;
    use crate::mesh::primitives::cuboid;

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
    fn rejects_bad_tolerances_and_total_collapse() {
        let m = triangle_soup(0.0);
        for t in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            assert!(matches!(m.welded(t), Err(Error::InvalidParameter(_))), "{t}");
        }
        assert!(matches!(m.welded(10.0), Err(Error::InvalidMesh(_))));
    }
}
