//! Decimation of a closed, oriented, 2-manifold triangle mesh under a bounded error, by
//! half-edge collapses in quadric order (Garland and Heckbert 1997, without moving vertices).
//!
//! A half-edge collapse `u -> v` removes vertex `u` and the two triangles of edge `uv`, and
//! moves the other triangles of `u` to `v`, which keeps its position. Collapses run in
//! passes: each pass ranks the vertices by their cheapest collapse (the quadric error of `u`'s
//! and `v`'s original planes, area-weighted, at `v`; in parallel), then tries them in that
//! order, each along its few cheapest edges, skipping vertices whose neighbourhood changed
//! earlier in the pass (their costs are stale: they go to the next pass). Vertices refused
//! are tried again only once their neighbourhood changes; the passes end when one makes no
//! collapse. A collapse runs only if it keeps every guarantee:
//!
//! - **Error bound**, both ways, at sample points. Every vertex of the result is a vertex of
//!   the input (so it lies on the input surface), and the centroid and edge midpoints of every
//!   triangle of the result lie within `max_error` of the input surface (checked against the
//!   input triangles around the vertices involved when the triangle is made). Every removed
//!   input vertex lies within `max_error` of the result: each belongs to one triangle of the
//!   current mesh; a collapse reassigns those of the triangles it changes, and `u`, to one of
//!   the changed triangles within the bound (its own triangle's new version first), and is
//!   refused if one has none. Triangles a collapse does not change keep their vertices and
//!   their distances. Between the samples the surfaces may part by more (by the curvature
//!   over a triangle), not by whole features: a triangle cannot bridge a groove or a ridge.
//! - **Topology.** The link condition (the vertices adjacent to both `u` and `v` are exactly
//!   the two opposite the edge) and a degree of at least 4 at those two vertices (they lose
//!   one triangle each), which on a closed 2-manifold make the collapse keep it a closed
//!   2-manifold of the same genus, oriented as before.
//! - **No fold.** Every moved triangle keeps a normal within 90 degrees of its old one and
//!   is not a sliver (doubled area at least `1e-9` times its longest edge squared).
//!
//! Self-intersections elsewhere in the mesh are not searched for: the error bound keeps the
//! surface within `max_error` of the input, so two sheets further apart than `2 max_error`
//! cannot meet.

use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::geometry::{cross, dot, norm, sub, Vec3};
use crate::mesh::MeshBuffer;
use crate::progress::Progress;

/// The progress phase of [`decimate`].
pub const PHASE: &str = "decimate";

/// A decimated mesh and how far it got.
#[derive(Debug, Clone, PartialEq)]
pub struct Decimation {
    /// The result: closed, oriented and 2-manifold like the input, every vertex an input
    /// vertex.
    pub mesh: MeshBuffer,
    /// Half-edge collapses made.
    pub collapses: u64,
    /// The largest distance from a removed input vertex to the triangle of the result it was
    /// placed on (at most the bound, at least its distance to the result).
    pub max_distance: f64,
}

/// Decimates `mesh`, a closed, oriented 2-manifold (every edge in exactly two triangles, once
/// in each direction), keeping every input vertex within `max_error` of the result (see the
/// module documentation).
///
/// Fails with [`Error::InvalidParameter`] for a negative or non-finite `max_error`, with
/// [`Error::InvalidMesh`] for a mesh that is not a closed oriented 2-manifold, and with
/// [`Error::Cancelled`] when `progress` is cancelled.
pub fn decimate(mesh: &MeshBuffer, max_error: f64, progress: &Progress) -> Result<Decimation> {
    if !(max_error >= 0.0 && max_error.is_finite()) {
        return Err(Error::InvalidParameter(format!(
            "decimation error {max_error} must be finite and >= 0"
        )));
    }
    let mut state = State::new(mesh, max_error)?;
    progress.start(PHASE, mesh.vertices.len() as u64);
    let n = state.positions.len();
    // Vertices worth trying: alive, and not refused since their neighbourhood last changed.
    let mut active: Vec<u32> = (0..n as u32).collect();
    let mut pass_of_change = vec![0u32; n];
    let mut collapses = 0u64;
    for pass in 1u32.. {
        progress.check()?;
        let mut order: Vec<(f64, u32)> =
            active.par_iter().filter_map(|&u| state.cheapest(u).map(|cost| (cost, u))).collect();
        order.par_sort_unstable_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        let mut next_active = Vec::new();
        let before = collapses;
        for &(_, u) in &order {
            if pass_of_change[u as usize] == pass {
                // Its costs are stale: try it again in the next pass.
                next_active.push(u);
                continue;
            }
            let collapsed = state
                .candidates(u)
                .into_iter()
                .take(TRIES)
                .find_map(|(_, v)| state.collapse(u, v).then_some(v));
            if let Some(v) = collapsed {
                collapses += 1;
                for w in state.neighbours(v).into_iter().chain([v]) {
                    if pass_of_change[w as usize] != pass {
                        pass_of_change[w as usize] = pass;
                        next_active.push(w);
                    }
                }
            }
        }
        progress.advance(PHASE, collapses - before)?;
        if collapses == before {
            break;
        }
        next_active.sort_unstable();
        next_active.dedup();
        next_active.retain(|&u| state.alive_vertex(u));
        active = next_active;
    }
    let max_distance = state.max_distance;
    Ok(Decimation { mesh: state.compact(&mesh.vertices), collapses, max_distance })
}

/// A symmetric 4x4 quadric `(a11 a12 a13 a22 a23 a33 b1 b2 b3 c)`: `p A p + 2 b p + c`.
type Quadric = [f64; 10];

fn plane_quadric(n: Vec3, d: f64, weight: f64) -> Quadric {
    let [x, y, z] = n;
    [x * x, x * y, x * z, y * y, y * z, z * z, x * d, y * d, z * d, d * d].map(|q| q * weight)
}

fn evaluate(q: &Quadric, p: Vec3) -> f64 {
    let [x, y, z] = p;
    q[0] * x * x
        + 2.0 * q[1] * x * y
        + 2.0 * q[2] * x * z
        + q[3] * y * y
        + 2.0 * q[4] * y * z
        + q[5] * z * z
        + 2.0 * (q[6] * x + q[7] * y + q[8] * z)
        + q[9]
}

const NONE: u32 = u32::MAX;

/// How many of a vertex's cheapest collapses a pass tries before giving the vertex up until
/// its neighbourhood changes: costlier ones rarely pass the error bound when these fail.
const TRIES: usize = 4;

/// The most triangles a collapse may leave around a vertex: high valences make slivers and
/// make every later collapse there slower.
const MAX_VALENCE: usize = 16;

/// The smallest ratio of a moved triangle's doubled area to its longest edge squared: flatter
/// triangles are refused as degenerate (their normal is rounding noise).
const SLIVER: f64 = 1e-9;

struct State {
    /// Positions relative to the centre of the bounding box (for well-conditioned quadrics).
    positions: Vec<Vec3>,
    triangles: Vec<[u32; 3]>,
    alive: Vec<bool>,
    /// Live triangles around each vertex; empty once the vertex is removed.
    around: Vec<Vec<u32>>,
    quadrics: Vec<Quadric>,
    /// The input triangles, and those around each input vertex (CSR).
    input: Vec<[u32; 3]>,
    input_offsets: Vec<u32>,
    input_around: Vec<u32>,
    /// Removed vertices of each triangle: a list through `next_point`.
    first_point: Vec<u32>,
    next_point: Vec<u32>,
    max_error: f64,
    max_distance: f64,
}

impl State {
    fn new(mesh: &MeshBuffer, max_error: f64) -> Result<State> {
        let n = mesh.vertices.len();
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for p in &mesh.vertices {
            for k in 0..3 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        let centre = [0, 1, 2].map(|k| if lo[k] <= hi[k] { 0.5 * (lo[k] + hi[k]) } else { 0.0 });
        let positions: Vec<Vec3> = mesh.vertices.iter().map(|&p| sub(p, centre)).collect();
        let mut around = vec![Vec::new(); n];
        for (t, tri) in mesh.triangles.iter().enumerate() {
            for &v in tri {
                let list = around.get_mut(v as usize).ok_or_else(|| {
                    Error::InvalidMesh(format!("triangle {t} has vertex index {v} of {n}"))
                })?;
                list.push(t as u32);
            }
        }
        check_closed_manifold(&mesh.triangles)?;
        let mut input_offsets = Vec::with_capacity(n + 1);
        input_offsets.push(0u32);
        for list in &around {
            input_offsets.push(input_offsets.last().copied().unwrap_or(0) + list.len() as u32);
        }
        let input_around: Vec<u32> = around.iter().flatten().copied().collect();
        let mut quadrics = vec![[0.0; 10]; n];
        for tri in &mesh.triangles {
            let [a, b, c] = tri.map(|v| positions[v as usize]);
            let normal = cross(sub(b, a), sub(c, a));
            let area2 = norm(normal);
            if area2 > 0.0 {
                let unit = normal.map(|x| x / area2);
                let q = plane_quadric(unit, -dot(unit, a), 0.5 * area2);
                for &v in tri {
                    let target = &mut quadrics[v as usize];
                    (0..10).for_each(|k| target[k] += q[k]);
                }
            }
        }
        Ok(State {
            positions,
            triangles: mesh.triangles.clone(),
            alive: vec![true; mesh.triangles.len()],
            around,
            quadrics,
            input: mesh.triangles.clone(),
            input_offsets,
            input_around,
            first_point: vec![NONE; mesh.triangles.len()],
            next_point: vec![NONE; n],
            max_error,
            max_distance: 0.0,
        })
    }

    fn alive_vertex(&self, u: u32) -> bool {
        !self.around[u as usize].is_empty()
    }

    /// The neighbours of `u`, each once: on an oriented 2-manifold, each neighbour follows `u`
    /// in exactly one of `u`'s triangles.
    fn neighbours(&self, u: u32) -> Vec<u32> {
        self.around[u as usize]
            .iter()
            .map(|&t| {
                let [a, b, c] = self.triangles[t as usize];
                if a == u {
                    b
                } else if b == u {
                    c
                } else {
                    a
                }
            })
            .collect()
    }

    /// The cost of `u`'s cheapest collapse, if it has a neighbour.
    fn cheapest(&self, u: u32) -> Option<f64> {
        let q = &self.quadrics[u as usize];
        self.neighbours(u)
            .into_iter()
            .map(|v| {
                let p = self.positions[v as usize];
                evaluate(q, p) + evaluate(&self.quadrics[v as usize], p)
            })
            .min_by(f64::total_cmp)
    }

    /// `u`'s collapses, cheapest first: `(cost, v)`.
    fn candidates(&self, u: u32) -> Vec<(f64, u32)> {
        let q = &self.quadrics[u as usize];
        let mut c: Vec<(f64, u32)> = self
            .neighbours(u)
            .into_iter()
            .map(|v| {
                let p = self.positions[v as usize];
                (evaluate(q, p) + evaluate(&self.quadrics[v as usize], p), v)
            })
            .collect();
        c.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        c
    }

    /// Collapses `u` into `v` if every guarantee holds; returns whether it did.
    fn collapse(&mut self, u: u32, v: u32) -> bool {
        let fan = self.around[u as usize].clone();
        if fan.len() + self.around[v as usize].len() > MAX_VALENCE + 4 {
            return false;
        }
        let shared: Vec<u32> =
            fan.iter().copied().filter(|&t| self.triangles[t as usize].contains(&v)).collect();
        if shared.len() != 2 {
            return false;
        }
        let opposite: Vec<u32> = shared
            .iter()
            .map(|&t| {
                *self.triangles[t as usize].iter().find(|&&w| w != u && w != v).expect("a third")
            })
            .collect();
        if opposite.iter().any(|&o| self.around[o as usize].len() < 4) {
            return false;
        }
        let moved: Vec<(u32, [u32; 3])> = fan
            .iter()
            .filter(|t| !shared.contains(t))
            .map(|&t| (t, self.triangles[t as usize].map(|w| if w == u { v } else { w })))
            .collect();
        for &(t, new) in &moved {
            let old = self.triangles[t as usize].map(|w| self.positions[w as usize]);
            let new = new.map(|w| self.positions[w as usize]);
            let n0 = cross(sub(old[1], old[0]), sub(old[2], old[0]));
            let n1 = cross(sub(new[1], new[0]), sub(new[2], new[0]));
            let longest = (0..3).map(|k| norm(sub(new[(k + 1) % 3], new[k]))).fold(0.0, f64::max);
            if !(dot(n0, n1) > 0.0 && norm(n1) > SLIVER * longest * longest) {
                return false;
            }
        }
        // The removed vertices to place on the moved triangles: those of the fan, and u. Each
        // needs one moved triangle within the bound: its own triangle's new version first.
        let corners: Vec<[Vec3; 3]> =
            moved.iter().map(|(_, tri)| tri.map(|w| self.positions[w as usize])).collect();
        let mut placed: Vec<(u32, u32)> = Vec::new();
        let mut worst = 0f64;
        let max2 = self.max_error * self.max_error;
        let mut place = |p: u32, own: Option<usize>| -> bool {
            let x = self.positions[p as usize];
            let order = own.into_iter().chain((0..moved.len()).filter(|&k| Some(k) != own));
            for k in order {
                let d = point_triangle_distance2(x, &corners[k]);
                if d <= max2 {
                    worst = worst.max(d);
                    placed.push((p, moved[k].0));
                    return true;
                }
            }
            false
        };
        if !place(u, None) {
            return false;
        }
        let (nu, nv) = (self.neighbours(u), self.neighbours(v));
        if nu.iter().filter(|w| nv.contains(w)).count() != 2 {
            return false;
        }
        for &t in &fan {
            let own = moved.iter().position(|&(m, _)| m == t);
            let mut p = self.first_point[t as usize];
            while p != NONE {
                if !place(p, own) {
                    return false;
                }
                p = self.next_point[p as usize];
            }
        }
        let worst = worst.sqrt();
        // The moved triangles must stay near the input surface too: their centroids and edge
        // midpoints within the bound of an input triangle around the vertices involved, tried
        // first around the vertex nearest to the sample among the triangle's corners and the
        // removed vertices placed on it.
        let involved: Vec<u32> =
            placed.iter().map(|&(p, _)| p).chain(moved.iter().flat_map(|(_, tri)| *tri)).collect();
        let input_around = |w: u32| {
            let (a, b) = (self.input_offsets[w as usize], self.input_offsets[w as usize + 1]);
            self.input_around[a as usize..b as usize].iter().copied()
        };
        let near = |x: Vec3, t: u32| {
            let corners = self.input[t as usize].map(|w| self.positions[w as usize]);
            point_triangle_distance2(x, &corners) <= max2
        };
        let mut region: Option<Vec<u32>> = None;
        for (k, c) in corners.iter().enumerate() {
            let own: Vec<u32> = moved[k]
                .1
                .into_iter()
                .chain(placed.iter().filter(|&&(_, t)| t == moved[k].0).map(|&(p, _)| p))
                .collect();
            let mid = |a: Vec3, b: Vec3| [0, 1, 2].map(|k| 0.5 * (a[k] + b[k]));
            let centroid = [0, 1, 2].map(|k| (c[0][k] + c[1][k] + c[2][k]) / 3.0);
            for x in [centroid, mid(c[0], c[1]), mid(c[1], c[2]), mid(c[2], c[0])] {
                let d2 = |w: &u32| {
                    let d = sub(self.positions[*w as usize], x);
                    dot(d, d)
                };
                let closest = *own.iter().min_by(|a, b| d2(a).total_cmp(&d2(b))).expect("corners");
                if input_around(closest).any(|t| near(x, t)) {
                    continue;
                }
                let all = region.get_or_insert_with(|| {
                    let mut r: Vec<u32> = involved.iter().flat_map(|&w| input_around(w)).collect();
                    r.sort_unstable();
                    r.dedup();
                    r
                });
                if !all.iter().any(|&t| near(x, t)) {
                    return false;
                }
            }
        }

        // Apply.
        self.max_distance = self.max_distance.max(worst);
        for &t in &shared {
            self.alive[t as usize] = false;
            for w in self.triangles[t as usize] {
                if w != u {
                    self.around[w as usize].retain(|&x| x != t);
                }
            }
        }
        for &(t, new) in &moved {
            self.triangles[t as usize] = new;
            self.around[v as usize].push(t);
        }
        for &t in &fan {
            self.first_point[t as usize] = NONE;
        }
        for &(p, t) in &placed {
            self.next_point[p as usize] = self.first_point[t as usize];
            self.first_point[t as usize] = p;
        }
        self.around[u as usize] = Vec::new();
        let qu = self.quadrics[u as usize];
        (0..10).for_each(|k| self.quadrics[v as usize][k] += qu[k]);
        true
    }

    /// The live vertices and triangles, renumbered, at their original positions.
    fn compact(&self, original: &[Vec3]) -> MeshBuffer {
        let mut index = vec![NONE; self.positions.len()];
        let mut vertices = Vec::new();
        for (v, &p) in original.iter().enumerate() {
            if !self.around[v].is_empty() {
                index[v] = vertices.len() as u32;
                vertices.push(p);
            }
        }
        let triangles = self
            .triangles
            .iter()
            .zip(&self.alive)
            .filter(|(_, &a)| a)
            .map(|(t, _)| t.map(|v| index[v as usize]))
            .collect();
        MeshBuffer { vertices, triangles }
    }
}

/// Fails unless every directed edge appears once and its reverse once.
fn check_closed_manifold(triangles: &[[u32; 3]]) -> Result<()> {
    let mut edges: Vec<(u32, u32)> =
        triangles.iter().flat_map(|t| [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])]).collect();
    edges.sort_unstable();
    if let Some(w) = edges.windows(2).find(|w| w[0] == w[1]) {
        return Err(Error::InvalidMesh(format!(
            "edge {} -> {} is used twice in one direction (not an oriented 2-manifold)",
            w[0].0, w[0].1
        )));
    }
    if let Some(&(a, b)) = edges.iter().find(|&&(a, b)| edges.binary_search(&(b, a)).is_err()) {
        return Err(Error::InvalidMesh(format!(
            "edge {a} -> {b} has no reverse (the mesh is not closed and oriented)"
        )));
    }
    Ok(())
}

/// The squared distance from `p` to the triangle `t` (Ericson, Real-Time Collision Detection,
/// 5.1.5: the closest point by Voronoi regions).
fn point_triangle_distance2(p: Vec3, t: &[Vec3; 3]) -> f64 {
    let [a, b, c] = *t;
    let (ab, ac, ap) = (sub(b, a), sub(c, a), sub(p, a));
    let (d1, d2) = (dot(ab, ap), dot(ac, ap));
    let closest = if d1 <= 0.0 && d2 <= 0.0 {
        a
    } else {
        let bp = sub(p, b);
        let (d3, d4) = (dot(ab, bp), dot(ac, bp));
        let cp = sub(p, c);
        let (d5, d6) = (dot(ab, cp), dot(ac, cp));
        let vc = d1 * d4 - d3 * d2;
        let vb = d5 * d2 - d1 * d6;
        let va = d3 * d6 - d5 * d4;
        let along = |o: Vec3, e: Vec3, s: f64| [0, 1, 2].map(|k| o[k] + s * e[k]);
        if d3 >= 0.0 && d4 <= d3 {
            b
        } else if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
            along(a, ab, d1 / (d1 - d3))
        } else if d6 >= 0.0 && d5 <= d6 {
            c
        } else if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
            along(a, ac, d2 / (d2 - d6))
        } else if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
            along(b, sub(c, b), (d4 - d3) / ((d4 - d3) + (d5 - d6)))
        } else {
            let denom = 1.0 / (va + vb + vc);
            let (v, w) = (vb * denom, vc * denom);
            [0, 1, 2].map(|k| a[k] + ab[k] * v + ac[k] * w)
        }
    };
    let d = sub(p, closest);
    dot(d, d)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fabricate::mesh_from_dexels::mesh_from_dexels;
    use crate::grid::frame::Frame;
    use crate::mesh::mesh_topology::checks::assert_closed_manifold;
    use crate::mesh::primitives::{cuboid, icosphere, merge, torus};
    use crate::mesh::Mesh;
    use crate::sample::dexelize_mesh::{dexelize, DexelizeOptions};

    fn dexel_mesh(buffer: MeshBuffer, delta: f64) -> MeshBuffer {
        let mesh = Mesh::new(buffer).unwrap();
        let frame = Frame::covering(&mesh.bbox(), [0.0, 0.0, 1.0], delta, delta).unwrap();
        let grid = dexelize(&mesh, &frame, &DexelizeOptions::default(), &Progress::new()).unwrap();
        mesh_from_dexels(&grid.grid, &Progress::new()).unwrap().mesh
    }

    /// Brute force: the largest distance from a vertex of `input` to the surface of `output`.
    fn hausdorff_of_vertices(input: &MeshBuffer, output: &MeshBuffer) -> f64 {
        let triangles: Vec<[Vec3; 3]> =
            output.triangles.iter().map(|t| t.map(|v| output.vertices[v as usize])).collect();
        input
            .vertices
            .iter()
            .map(|&p| {
                triangles
                    .iter()
                    .map(|t| point_triangle_distance2(p, t))
                    .fold(f64::INFINITY, f64::min)
                    .sqrt()
            })
            .fold(0.0, f64::max)
    }

    #[test]
    fn a_box_decimates_to_a_few_triangles_at_a_rounding_error() {
        let input = dexel_mesh(cuboid([0.13, -0.21, 0.05], [0.92, 0.47, 0.61]), 0.05);
        let v0 = assert_closed_manifold(&input);
        let d = decimate(&input, 1e-12, &Progress::new()).unwrap();
        let v1 = assert_closed_manifold(&d.mesh);
        // The bound holds at the vertices: the rounded vertical edges (not quite flat) let the
        // volume move by a little more than rounding.
        assert!((v1 - v0).abs() < 1e-3 * v0, "{v1} vs {v0}");
        // Six faces and the chamfers along the twelve edges and at the eight corners.
        assert!(d.mesh.triangles.len() <= 100, "{}", d.mesh.triangles.len());
        assert!(d.max_distance <= 1e-12);
    }

    #[test]
    fn curved_solids_stay_within_the_bound_and_manifold() {
        let solids = [
            icosphere([0.0, 0.0, 0.0], 1.0, 4),
            merge(&[torus([0.0, 0.0, 0.0], 1.0, 0.35, 48, 24), cuboid([-0.3; 3], [0.3; 3])]),
        ];
        for buffer in solids {
            let input = dexel_mesh(buffer, 0.08);
            let v0 = assert_closed_manifold(&input);
            for error in [0.005, 0.02] {
                let d = decimate(&input, error, &Progress::new()).unwrap();
                let v1 = assert_closed_manifold(&d.mesh);
                assert!(d.max_distance <= error);
                let measured = hausdorff_of_vertices(&input, &d.mesh);
                assert!(measured <= error * (1.0 + 1e-9), "{measured} > {error}");
                // And back: the output triangles' centroids lie within the bound of the input.
                let input_triangles: Vec<[Vec3; 3]> =
                    input.triangles.iter().map(|t| t.map(|v| input.vertices[v as usize])).collect();
                for t in &d.mesh.triangles {
                    let c = t.map(|v| d.mesh.vertices[v as usize]);
                    let centroid = [0, 1, 2].map(|k| (c[0][k] + c[1][k] + c[2][k]) / 3.0);
                    let nearest = input_triangles
                        .iter()
                        .map(|t| point_triangle_distance2(centroid, t))
                        .fold(f64::INFINITY, f64::min)
                        .sqrt();
                    assert!(nearest <= error * (1.0 + 1e-9), "centroid {nearest} > {error}");
                }
                // Every output vertex is an input vertex.
                let known: std::collections::HashSet<[u64; 3]> =
                    input.vertices.iter().map(|p| p.map(f64::to_bits)).collect();
                assert!(d.mesh.vertices.iter().all(|p| known.contains(&p.map(f64::to_bits))));
                // About the volume of a shell of thickness `error` over the surface.
                let area: f64 = input
                    .triangles
                    .iter()
                    .map(|t| {
                        let [a, b, c] = t.map(|v| input.vertices[v as usize]);
                        0.5 * norm(cross(sub(b, a), sub(c, a)))
                    })
                    .sum();
                assert!((v1 - v0).abs() < area * error, "{v1} vs {v0}");
                assert!(d.mesh.triangles.len() * 2 < input.triangles.len(), "error {error}");
            }
        }
    }

    #[test]
    fn rejects_bad_input() {
        let input = dexel_mesh(cuboid([0.0; 3], [1.0; 3]), 0.25);
        for e in [-1.0, f64::NAN, f64::INFINITY] {
            assert!(matches!(
                decimate(&input, e, &Progress::new()),
                Err(Error::InvalidParameter(_))
            ));
        }
        let mut open = input.clone();
        open.triangles.pop();
        let err = decimate(&open, 0.1, &Progress::new()).unwrap_err();
        assert!(err.to_string().contains("has no reverse"), "{err}");
        let progress = Progress::new();
        progress.cancel();
        assert_eq!(decimate(&input, 0.1, &progress), Err(Error::Cancelled));
    }
}
