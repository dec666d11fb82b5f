//! Triangle meshes: the plain buffer at the edge of the library, and the validated, welded
//! [`Mesh`] that every algorithm takes.

pub(crate) mod boundary_loops;
pub mod inside_rule;
pub(crate) mod mesh_closure;
pub mod mesh_topology;
pub mod primitives;
pub mod repair_mesh;
mod weld_vertices;
use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hasher};

use crate::error::{Error, Result};
use crate::geometry::{Aabb, Vec3};

/// A plain triangle buffer, as file readers and bindings produce it: positions and index
/// triples, nothing checked yet. Turn it into a [`Mesh`] with [`Mesh::new`].
#[derive(Debug, Clone, Default, PartialEq)]
pub struct MeshBuffer {
    /// Vertex positions.
    pub vertices: Vec<Vec3>,
    /// Triangles as indices into `vertices`, counter-clockwise seen from outside.
    pub triangles: Vec<[u32; 3]>,
}

/// A validated triangle mesh: finite coordinates, indices in range, vertices welded by exact
/// position, triangles with a repeated vertex dropped (and counted).
#[derive(Debug, Clone, PartialEq)]
pub struct Mesh {
    vertices: Vec<Vec3>,
    triangles: Vec<[u32; 3]>,
    input_vertices: usize,
    dropped_triangles: usize,
    winding: bool,
}

/// The checks every mesh passes: at least one triangle, at most 2^32 vertices, finite
/// coordinates, indices in range.
fn validate(vertices: &[Vec3], triangles: &[[u32; 3]]) -> Result<()> {
    if triangles.is_empty() {
        return Err(Error::InvalidMesh("no triangles".into()));
    }
    if u32::try_from(vertices.len()).is_err() {
        return Err(Error::ResourceLimit(format!("{} vertices exceed 2^32", vertices.len())));
    }
    if let Some(i) = vertices.iter().position(|p| p.iter().any(|c| !c.is_finite())) {
        return Err(Error::InvalidMesh(format!("vertex {i} has a non-finite coordinate")));
    }
    let n = vertices.len();
    if let Some((t, tri)) =
        triangles.iter().enumerate().find(|(_, tri)| tri.iter().any(|&i| i as usize >= n))
    {
        return Err(Error::InvalidMesh(format!(
            "triangle {t} has vertex index {} but there are {n} vertices",
            tri.iter().copied().max().unwrap_or(0)
        )));
    }
    Ok(())
}

impl Mesh {
    /// Validates and welds a buffer.
    ///
    /// Fails on an empty buffer, a non-finite coordinate, an index out of range, or when no
    /// triangle is left once degenerate ones (two corners at the same position) are dropped.
    pub fn new(buffer: MeshBuffer) -> Result<Mesh> {
        let MeshBuffer { vertices, triangles } = buffer;
        validate(&vertices, &triangles)?;
        let n = vertices.len();

        let key = |p: &Vec3| p.map(|c| if c == 0.0 { 0u64 } else { c.to_bits() });
        let mut first: HashMap<[u64; 3], u32, BuildHasherDefault<WeldHasher>> =
            HashMap::with_capacity_and_hasher(n, Default::default());
        let mut welded = Vec::with_capacity(n);
        let remap: Vec<u32> = vertices
            .iter()
            .map(|p| {
                *first.entry(key(p)).or_insert_with(|| {
                    welded.push(*p);
                    (welded.len() - 1) as u32
                })
            })
            .collect();
        let mut kept = Vec::with_capacity(triangles.len());
        for tri in &triangles {
            let t = tri.map(|i| remap[i as usize]);
            if t[0] != t[1] && t[1] != t[2] && t[0] != t[2] {
                kept.push(t);
            }
        }
        let dropped = triangles.len() - kept.len();
        if kept.is_empty() {
            return Err(Error::InvalidMesh(format!(
                "all {} triangles are degenerate",
                triangles.len()
            )));
        }
        Ok(Mesh {
            vertices: welded,
            triangles: kept,
            input_vertices: n,
            dropped_triangles: dropped,
            winding: false,
        })
    }

    /// A mesh that keeps the buffer's exact topology: the same validation as [`Mesh::new`]
    /// (finite coordinates, indices in range, at least one triangle), but no welding, and only
    /// triangles with a repeated *index* dropped. Vertices at one position stay distinct, as
    /// the copies of a vertex in an offset surface must ([`crate::offset::mesh_offset`]); dexelizing it
    /// gives what the welded mesh would, since coverage depends on positions only.
    pub fn from_surface(buffer: MeshBuffer) -> Result<Mesh> {
        let MeshBuffer { vertices, triangles } = buffer;
        validate(&vertices, &triangles)?;
        let n = vertices.len();
        let before = triangles.len();
        let kept: Vec<[u32; 3]> = triangles
            .into_iter()
            .filter(|t| t[0] != t[1] && t[1] != t[2] && t[0] != t[2])
            .collect();
        if kept.is_empty() {
            return Err(Error::InvalidMesh(format!("all {before} triangles are degenerate")));
        }
        let dropped = before - kept.len();
        Ok(Mesh {
            vertices,
            triangles: kept,
            input_vertices: n,
            dropped_triangles: dropped,
            winding: false,
        })
    }

    /// Vertex positions (welded, unless built by [`Mesh::from_surface`]).
    pub fn vertices(&self) -> &[Vec3] {
        &self.vertices
    }

    /// Triangles (indices into [`Mesh::vertices`]), degenerate ones removed.
    pub fn triangles(&self) -> &[[u32; 3]] {
        &self.triangles
    }

    /// How many vertices the buffer had before welding.
    pub fn input_vertices(&self) -> usize {
        self.input_vertices
    }

    /// How many triangles were dropped for having two corners at one position.
    pub fn dropped_triangles(&self) -> usize {
        self.dropped_triangles
    }

    /// The three corner positions of triangle `t`.
    pub fn corners(&self, t: usize) -> [Vec3; 3] {
        self.triangles[t].map(|i| self.vertices[i as usize])
    }

    /// The bounding box of the vertices.
    pub fn bbox(&self) -> Aabb {
        let mut b = Aabb::empty();
        for &p in &self.vertices {
            b.add(p);
        }
        b
    }

    /// The same mesh with every vertex mapped by `f` (for instance a scale or a rigid motion).
    ///
    /// The result is validated and welded again, since `f` may merge or break vertices; it
    /// keeps the mesh's inside rule.
    pub fn map_vertices(&self, f: impl Fn(Vec3) -> Vec3) -> Result<Mesh> {
        let mut mapped = Mesh::new(MeshBuffer {
            vertices: self.vertices.iter().map(|&p| f(p)).collect(),
            triangles: self.triangles.clone(),
        })?;
        mapped.winding = self.winding;
        Ok(mapped)
    }

    /// Whether the solid of this mesh is where its generalized winding number is at least
    /// 1/2 ([`crate::sample::dexelize_winding`]), as [`Mesh::with_inside_rule`] decides for an
    /// open or inconsistently oriented mesh; otherwise (a mesh from [`Mesh::new`]) where its
    /// winding count is positive, with unbalanced rays an error.
    pub fn uses_winding_rule(&self) -> bool {
        self.winding
    }
}

/// A fast multiplicative hash for coordinate bit patterns (the words of one vertex key are
/// mixed in turn; no protection against adversarial collisions is needed for welding).
#[derive(Default)]
struct WeldHasher(u64);

impl Hasher for WeldHasher {
    fn write(&mut self, bytes: &[u8]) {
        for chunk in bytes.chunks(8) {
            let mut word = [0u8; 8];
            word[..chunk.len()].copy_from_slice(chunk);
            self.write_u64(u64::from_le_bytes(word));
        }
    }

    fn write_u64(&mut self, x: u64) {
        self.0 = (self.0.rotate_left(5) ^ x).wrapping_mul(0x517c_c1b7_2722_0a95);
    }

    fn finish(&self) -> u64 {
        self.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tetra() -> MeshBuffer {
        MeshBuffer {
            vertices: vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
            triangles: vec![[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]],
        }
    }

    #[test]
    fn welds_by_exact_position_and_drops_degenerate() {
        let mut b = tetra();
        // A duplicate of vertex 1 (with -0.0 for 0.0) and a triangle that collapses after welding.
        b.vertices.push([1.0, -0.0, 0.0]);
        b.triangles[1] = [0, 4, 3];
        b.triangles.push([1, 4, 2]);
        let m = Mesh::new(b).unwrap();
        assert_eq!(m.vertices().len(), 4);
        assert_eq!(m.input_vertices(), 5);
        assert_eq!(m.triangles().len(), 4);
        assert_eq!(m.dropped_triangles(), 1);
        assert_eq!(m.triangles()[1], [0, 1, 3]);
    }

    #[test]
    fn rejects_bad_buffers() {
        let empty = MeshBuffer::default();
        assert!(matches!(Mesh::new(empty), Err(Error::InvalidMesh(m)) if m == "no triangles"));
        let mut nan = tetra();
        nan.vertices[2][1] = f64::NAN;
        assert!(Mesh::new(nan).unwrap_err().to_string().contains("vertex 2"));
        let mut bad = tetra();
        bad.triangles[3] = [1, 2, 7];
        assert!(Mesh::new(bad).unwrap_err().to_string().contains("index 7"));
        let flat = MeshBuffer { vertices: vec![[0.0; 3]; 3], triangles: vec![[0, 1, 2]] };
        assert!(Mesh::new(flat).unwrap_err().to_string().contains("degenerate"));
    }
}
