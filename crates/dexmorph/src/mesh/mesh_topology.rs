//! What `dexmorph info` reports about a mesh: size, bounding box, whether it is closed and
//! consistently oriented (every edge used exactly twice, once in each direction), and its
//! volume by the divergence theorem.

use rayon::prelude::*;

use crate::geometry::{cross, dot, sub, Aabb};
use crate::mesh::{Mesh, MeshBuffer};

/// A mesh's size, topology and volume.
#[derive(Debug, Clone, PartialEq)]
pub struct MeshInfo {
    /// Triangles kept.
    pub triangles: usize,
    /// Vertices after welding.
    pub vertices: usize,
    /// Triangles dropped as degenerate.
    pub dropped_triangles: usize,
    /// Bounding box of the vertices.
    pub bbox: Aabb,
    /// Edges used by a single triangle.
    pub boundary_edges: usize,
    /// Edges used by more than two triangles.
    pub non_manifold_edges: usize,
    /// Edges used twice in the same direction (two triangles of opposite orientation).
    pub misoriented_edges: usize,
    /// Every edge is used by exactly two triangles.
    pub closed: bool,
    /// Closed, and every edge is used once in each direction.
    pub oriented: bool,
    /// Enclosed volume (divergence theorem) when the mesh is closed and oriented; negative
    /// when its triangles face inward.
    pub volume: Option<f64>,
}

impl MeshInfo {
    /// Examines `mesh`: sorts its directed edges once, then integrates the volume.
    pub fn of(mesh: &Mesh) -> MeshInfo {
        let mut edges: Vec<(u32, u32, bool)> = mesh
            .triangles()
            .iter()
            .flat_map(|t| [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])])
            .map(|(a, b)| if a < b { (a, b, true) } else { (b, a, false) })
            .collect();
        edges.sort_unstable();
        let (mut boundary, mut non_manifold, mut misoriented) = (0, 0, 0);
        for run in edges.chunk_by(|x, y| (x.0, x.1) == (y.0, y.1)) {
            match run.len() {
                1 => boundary += 1,
                2 if run[0].2 == run[1].2 => misoriented += 1,
                2 => {}
                _ => non_manifold += 1,
            }
        }
        let closed = boundary == 0 && non_manifold == 0;
        let oriented = closed && misoriented == 0;
        let bbox = mesh.bbox();
        let volume = oriented.then(|| {
            // Relative to the box centre, to keep the determinants small.
            let c = [0, 1, 2].map(|k| 0.5 * (bbox.min[k] + bbox.max[k]));
            (0..mesh.triangles().len())
                .map(|t| {
                    let [a, b, d] = mesh.corners(t).map(|p| sub(p, c));
                    dot(a, cross(b, d))
                })
                .sum::<f64>()
                / 6.0
        });
        MeshInfo {
            triangles: mesh.triangles().len(),
            vertices: mesh.vertices().len(),
            dropped_triangles: mesh.dropped_triangles(),
            bbox,
            boundary_edges: boundary,
            non_manifold_edges: non_manifold,
            misoriented_edges: misoriented,
            closed,
            oriented,
            volume,
        }
    }
}

/// The volume enclosed by the triangles of `buffer` by the divergence theorem (relative to
/// the centre of its bounding box, to keep the determinants small): the solid's volume for a
/// closed, outward-oriented mesh. Panics on an index out of range.
pub fn enclosed_volume(buffer: &MeshBuffer) -> f64 {
    let mut bbox = Aabb::empty();
    buffer.vertices.iter().for_each(|&p| bbox.add(p));
    let c = [0, 1, 2].map(|k| 0.5 * (bbox.min[k] + bbox.max[k]));
    buffer
        .triangles
        .par_iter()
        .map(|t| {
            let [a, b, d] = t.map(|v| sub(buffer.vertices[v as usize], c));
            dot(a, cross(b, d))
        })
        .sum::<f64>()
        / 6.0
}

/// Test helpers shared by the algorithms that make meshes.
#[cfg(test)]
pub(crate) mod checks {
    use crate::geometry::{cross, norm, sub};
    use crate::mesh::{Mesh, MeshBuffer};

    use super::MeshInfo;

    /// Closed, oriented, 2-manifold with manifold vertices and no degenerate triangle;
    /// returns the enclosed volume.
    pub(crate) fn assert_closed_manifold(mesh: &MeshBuffer) -> f64 {
        let m = Mesh::new(mesh.clone()).unwrap();
        assert_eq!(m.dropped_triangles(), 0);
        assert_eq!(m.vertices().len(), mesh.vertices.len(), "two vertices at one position");
        let info = MeshInfo::of(&m);
        assert!(info.closed && info.oriented, "{info:?}");
        // Each vertex's link (the opposite edges of its triangles, chained) is one cycle.
        let mut links: std::collections::HashMap<u32, Vec<(u32, u32)>> =
            std::collections::HashMap::new();
        for t in &mesh.triangles {
            for k in 0..3 {
                links.entry(t[k]).or_default().push((t[(k + 1) % 3], t[(k + 2) % 3]));
            }
            let [a, b, c] = t.map(|v| mesh.vertices[v as usize]);
            let n = cross(sub(b, a), sub(c, a));
            assert!(norm(n) > 0.0, "degenerate triangle {t:?}");
        }
        for (v, link) in &links {
            let next: std::collections::HashMap<u32, u32> = link.iter().copied().collect();
            assert_eq!(next.len(), link.len(), "vertex {v}: link edges repeat");
            let (mut at, mut steps) = (link[0].0, 0);
            loop {
                at = next[&at];
                steps += 1;
                if at == link[0].0 {
                    break;
                }
            }
            assert_eq!(steps, link.len(), "vertex {v} is not manifold");
        }
        info.volume.unwrap()
    }
}
