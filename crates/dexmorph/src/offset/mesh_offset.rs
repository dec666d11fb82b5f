//! Exact offsetting of a closed mesh by a chain of segments (paper section 5): a
//! self-intersecting surface whose positive-winding region is the dilation (or, through the
//! complement, the erosion), with no resampling until it is dexelized.
//!
//! # Dilation by one segment `[-g, g]`
//!
//! Let `S` be a closed oriented surface with winding number `w >= 0` everywhere, and
//! `M = {w > 0}`. Each face `f` (unit normal `n`) is a *back* face when `n . g > 0` and a
//! *front* face otherwise. Replace every back face by `f + g` and every front face by `f - g`,
//! and extrude every *silhouette* edge (one back and one front face) into the quad between its
//! two displaced copies. As chains, the new surface is `S' = S + sum_f boundary(P_f)` where
//! `P_f = f (+) [0, g]` for a back face and `f (+) [-g, 0]` for a front face, oriented
//! outward: the prisms' bottoms cancel the original faces, their tops are the displaced faces,
//! and their side walls cancel in pairs on every edge whose two faces are of one kind, leaving
//! the silhouette quads. A prism sweeps its face towards the side its normal points to
//! (`n . (+-g) >= 0`), so it enters the winding with `+1`:
//!
//! `w' = w + sum_f 1[P_f]`, hence `w' >= w >= 0`, and `{w' > 0} = M (+) [-g, g]`:
//!
//! - each prism lies in `M (+) [-g, g]`: a face bounds a region of positive winding (crossing
//!   it changes `w` by one and `w >= 0`), so `f` lies in the closure of `M`;
//! - a point `p = m + t g` of `M (+) [-g, g]` outside `M` (`|t| <= 1`, `w(m) > 0 = w(p)`) has,
//!   on the segment from `m`, a last crossing where `w` drops to 0; there the segment leaves
//!   through a face with `n . t g > 0`, a back face when `t > 0` and a front face when `t < 0`,
//!   and `p` lies in that face's prism.
//!
//! (Up to sets of measure zero: the results are regularized, as the dexelization is.) The new
//! winding is again `>= 0`, so chains of dilations stay exact: `M (+) Z` for the whole chain.
//! Faces parallel to `g` have flat prisms, which add nothing whichever side they are put on:
//! they are classified by a symbolic perturbation of the generator,
//! `g + eps e_x + eps^2 e_y + eps^3 e_z`, i.e. by the first non-zero component of the normal
//! (exact signs from `orient2d` on the coordinate planes); a face of zero area is a back face.
//! `n . g` itself is the exact sign of `orient3d(a, b, c, a - g)`, i.e. of the generator moved
//! by less than the rounding of `a - g`, the same rounding that places displaced vertices at
//! `fl(v +- g)`: the surface is exactly the one of its rounded vertices.
//!
//! # Keeping the surface closed and oriented
//!
//! The surface is stored with its half-edges: half-edge `3 t + k` runs from corner `k` to
//! corner `k + 1` of triangle `t`, and `twins` pairs it with the half-edge running back. Around
//! an old vertex `a`, the faces form one cycle per *umbrella* (walked by
//! `h -> twin(prev(h))`; a pinched vertex shared by several shells has several), and each
//! cycle alternates between maximal *runs* of back and of front faces, separated by silhouette
//! edges. Copies of `a`: one at `a + g` per back run, one at `a - g` for all the front faces of
//! the cycle (one per cycle when the cycle is of one kind). The quad of a silhouette edge
//! `a -> b` (half-edge of the back face, its twin `b -> a` in the front face) is
//! `(a-, b-, b+, a+)`, split into `(a-, b-, b+)` and `(a-, b+, a+)`; its edge `b+ -> a+` is the
//! twin of the back face's edge, `a- -> b-` of the front face's, and the diagonal is internal.
//! The vertical edge `a+ -> a-` of the quad that opens a back run at `a` is the twin of the
//! vertical edge `a- -> a+` of the quad that closes it (the run's two bounding silhouette
//! edges), and both join the run's copy `a+` to the cycle's copy `a-`. Every half-edge thus
//! gets exactly one twin running the other way: the surface stays closed and oriented, and
//! each new vertex has a single umbrella (a back copy: its run between two quads; the front
//! copy: the front runs and quads of the cycle in one ring). This is why one side is split per
//! run and the other shared: the `2 k` quads of a cycle with `k` back runs meet along the one
//! segment `[a - g, a + g]`, and they pair up only if one side of them shares a vertex.
//!
//! # Erosion
//!
//! `M (-) Z` is the complement of `M^c (+) Z` (`Z` is centrally symmetric). Inside a box `B`
//! containing `M (+) Z`, the complement is bounded by `S` reversed plus `B`: winding
//! `c = 1[B] - w`, which is `>= 0` and positive exactly on `B - M` when `w` only takes the
//! values 0 and 1 (no overlapping shells; callers check this, [`crate::offset`]). Dilating
//! that surface by the chain gives `c' >= 0` with `{c' > 0} = (B - M) (+) Z`, which contains
//! every point of `M` within `Z` of `M^c` because `B` holds `M (+) Z`: the erosion is
//! `{c' = 0}` inside `B`.
//!
//! The box never needs to be built. The construction is local to each connected component
//! and the prism identity is additive, so `c' = c_B + (-w + N)`, where `N >= 0` counts the
//! prisms of the reversed `S` containing a point, and `c_B` is the box's own sweep: a convex
//! polytope swept by a segment tiles `B (+) s - B` with its prisms, so `c_B = 1[B (+) Z]`, which
//! is 1 wherever `M` is. Hence the erosion is `{1 - w + N = 0} = {w = 1, N = 0}` there, and
//! that is `{w - N > 0}` everywhere (`w <= 1`, `N >= 0`; outside `B`, `w = 0`). The final
//! surface is the reversed `S`, dilated, reversed again: its winding is `w - N`.

use std::sync::atomic::{AtomicU32, Ordering};

use rayon::prelude::*;
use robust::{orient2d, orient3d, Coord, Coord3D};

use crate::error::{Error, Result};
use crate::geometry::Vec3;
use crate::mesh::mesh_closure::{merge_near_vertices, split_t_junctions};
use crate::mesh::{Mesh, MeshBuffer};

/// No half-edge (an unassigned slot).
const NONE: u32 = u32::MAX;

/// A closed, oriented triangle surface with its half-edge pairing, dilated in place by
/// segments; see the module documentation.
#[derive(Debug, Clone, PartialEq)]
pub struct OffsetSurface {
    vertices: Vec<Vec3>,
    triangles: Vec<[u32; 3]>,
    twins: Vec<u32>,
    /// A half-edge leaving each vertex, [`NONE`] for a vertex of no triangle. Every vertex
    /// has a single umbrella: [`OffsetSurface::new`] splits a pinched vertex into one per
    /// umbrella, and [`OffsetSurface::dilate`] keeps it so.
    leaving: Vec<u32>,
}

/// Vertices per chunk of the parallel umbrella walk ([`OffsetSurface::dilate`]).
const UMBRELLA_CHUNK: usize = 2048;

/// The first half-edge of quad `q` (its lower triangle's) on a surface of `nt` triangles
/// before the quads: quads follow the old triangles, two triangles each.
fn quad_half_edge(nt: usize, q: u32) -> u32 {
    3 * (nt + 2 * q as usize) as u32
}

/// What the umbrella walk of [`OffsetSurface::dilate`] makes.
struct Copies {
    /// The new vertices, chunk after chunk.
    vertices: Vec<Vec3>,
    /// A half-edge leaving each new vertex.
    leaving: Vec<u32>,
    /// Per corner (half-edge) of the old triangles: its copy, numbered within its chunk.
    corner: Vec<AtomicU32>,
    /// Per chunk of old vertices: the number of its first copy.
    chunk_starts: Vec<u32>,
    /// Per quad: the twin of its upper triangle's vertical half-edge (edge 2) and of its
    /// lower one's (edge 1).
    up_twin: Vec<AtomicU32>,
    low_twin: Vec<AtomicU32>,
}

impl OffsetSurface {
    /// The boundary of `mesh`, which must be closed and consistently oriented: every edge
    /// used by exactly two triangles, once in each direction.
    pub fn new(mesh: &Mesh) -> Result<OffsetSurface> {
        Self::from_parts(mesh.vertices().to_vec(), mesh.triangles().to_vec())
    }

    /// The reversed boundary of `mesh` (winding `-w`): dilated, then reversed again by
    /// [`OffsetSurface::into_eroded_mesh`], it gives the erosion (module documentation). Same
    /// requirements as [`OffsetSurface::new`].
    pub fn complement(mesh: &Mesh) -> Result<OffsetSurface> {
        let triangles = mesh.triangles().iter().map(|&[a, b, c]| [a, c, b]).collect();
        Self::from_parts(mesh.vertices().to_vec(), triangles)
    }

    fn from_parts(mut vertices: Vec<Vec3>, mut triangles: Vec<[u32; 3]>) -> Result<OffsetSurface> {
        let addressable = |triangles: &[[u32; 3]]| {
            if u32::try_from(3 * triangles.len()).is_ok() {
                Ok(())
            } else {
                Err(Error::ResourceLimit(format!(
                    "{} triangles exceed what the half-edge indices can address",
                    triangles.len()
                )))
            }
        };
        addressable(&triangles)?;
        let (mut twins, mut unpaired) = pair_half_edges(&triangles);
        // A mesh closed as a point set may not be by its indices: merge the vertices a
        // rounding apart, split the T-junctions, and pair again after each.
        type Closure = fn(&[Vec3], &[[u32; 3]], &[u32]) -> Option<Vec<[u32; 3]>>;
        for close in [merge_near_vertices as Closure, split_t_junctions] {
            if unpaired.is_empty() {
                break;
            }
            if let Some(closed) = close(&vertices, &triangles, &unpaired) {
                addressable(&closed)?;
                triangles = closed;
                (twins, unpaired) = pair_half_edges(&triangles);
            }
        }
        if !unpaired.is_empty() {
            return Err(Error::InvalidMesh(format!(
                "the mesh path needs a closed, consistently oriented mesh, but {} half-edges \
                 have no twin running the other way (a boundary, an inconsistent orientation, \
                 or a T-junction that no vertex resolves)",
                unpaired.len()
            )));
        }
        let leaving = split_umbrellas(&mut vertices, &mut triangles, &twins)?;
        Ok(OffsetSurface { vertices, triangles, twins, leaving })
    }

    /// Vertex positions (copies of one vertex are distinct entries).
    pub fn vertices(&self) -> &[Vec3] {
        &self.vertices
    }

    /// Triangles, indices into [`OffsetSurface::vertices`].
    pub fn triangles(&self) -> &[[u32; 3]] {
        &self.triangles
    }

    /// Replaces the surface by its dilation by the segment `[-g, g]` (module documentation).
    ///
    /// Fails only when the grown surface would exceed the index range.
    pub fn dilate(&mut self, g: Vec3) -> Result<()> {
        let nt = self.triangles.len();
        let back = self.classify(g);
        let is_back = |h: usize| back[h / 3];
        let twins = &self.twins;
        // Quads, one per silhouette edge, numbered by its back-face half-edge in index order.
        let silhouettes: Vec<u32> = (0..3 * nt as u32)
            .into_par_iter()
            .filter(|&h| is_back(h as usize) && !is_back(twins[h as usize] as usize))
            .collect();
        let quads = silhouettes.len();
        let total = nt + 2 * quads;
        if u32::try_from(3 * total).is_err() {
            return Err(Error::ResourceLimit(format!(
                "the offset surface would have {total} triangles, more than the half-edge \
                 indices can address"
            )));
        }
        let copies = self.umbrellas(g, &back, &silhouettes);
        if u32::try_from(copies.vertices.len()).is_err() {
            return Err(Error::ResourceLimit(format!(
                "the offset surface would have {} vertices, more than 2^32",
                copies.vertices.len()
            )));
        }
        let Copies { vertices, leaving, corner, chunk_starts, up_twin, low_twin } = copies;
        // Every corner moves to its copy: chunk-local numbers, offset by their chunk's start.
        self.triangles.par_iter_mut().enumerate().for_each(|(t, tri)| {
            for (k, v) in tri.iter_mut().enumerate() {
                let local = corner[3 * t + k].load(Ordering::Relaxed);
                *v = local + chunk_starts[*v as usize / UMBRELLA_CHUNK];
            }
        });

        self.triangles.resize(total, [0; 3]);
        let (triangles, quad_triangles) = self.triangles.split_at_mut(nt);
        let at = |h: usize| triangles[h / 3][h % 3];
        let twins = &mut self.twins;
        twins.resize(3 * total, NONE);
        let (old, new) = twins.split_at_mut(3 * nt);
        quad_triangles
            .par_chunks_mut(2)
            .zip(new.par_chunks_mut(6))
            .zip(silhouettes.par_iter())
            .enumerate()
            .for_each(|(q, ((tris, tw), &h))| {
                let (h, f) = (h as usize, old[h as usize] as usize);
                let (a_back, b_back, b_front, a_front) = (at(h), at(next(h)), at(f), at(next(f)));
                tris[0] = [a_front, b_front, b_back];
                tris[1] = [a_front, b_back, a_back];
                // The lower triangle's bottom edge pairs with the front face, its top with the
                // back face's; the diagonal is internal, and the two vertical edges meet the
                // neighbouring quads' (found by the umbrella walk).
                let l = quad_half_edge(nt, q as u32);
                let vertical =
                    (low_twin[q].load(Ordering::Relaxed), up_twin[q].load(Ordering::Relaxed));
                tw.copy_from_slice(&[f as u32, vertical.0, l + 3, l + 2, h as u32, vertical.1]);
            });
        for (q, &h) in silhouettes.iter().enumerate() {
            let l = quad_half_edge(nt, q as u32);
            let f = old[h as usize];
            old[h as usize] = l + 4;
            old[f as usize] = l;
        }
        debug_assert!(self.twins.iter().all(|&t| t != NONE));
        self.vertices = vertices;
        self.leaving = leaving;
        Ok(())
    }

    /// The copies of every vertex for [`OffsetSurface::dilate`] by `g`, walking each vertex's
    /// umbrella once from its leaving half-edge (module documentation).
    ///
    /// Vertices are walked in parallel, in chunks of [`UMBRELLA_CHUNK`]: an umbrella's
    /// half-edges all leave its vertex, so each corner is set by one walk, and each vertical
    /// half-edge of a quad at its own end's walk. Copies are numbered within their chunk, in
    /// vertex order: the result does not depend on the threads.
    fn umbrellas(&self, g: Vec3, back: &[bool], silhouettes: &[u32]) -> Copies {
        let nt = self.triangles.len();
        let is_back = |h: usize| back[h / 3];
        let twins = &self.twins;
        let atomics =
            |n: usize| -> Vec<AtomicU32> { (0..n).map(|_| AtomicU32::new(NONE)).collect() };
        let (corner, up_twin, low_twin) =
            (atomics(3 * nt), atomics(silhouettes.len()), atomics(silhouettes.len()));
        // A back run is bounded by silhouette edges: its opening half-edge's twin and its
        // closing face's entering half-edge's twin are front faces.
        let quad = |h: usize| {
            silhouettes.binary_search(&(h as u32)).expect("a back run opens and closes on quads")
                as u32
        };
        let nv = self.vertices.len();
        let chunks: Vec<(Vec<Vec3>, Vec<u32>)> = (0..nv.div_ceil(UMBRELLA_CHUNK))
            .into_par_iter()
            .map(|c| {
                let (mut vertices, mut leaving, mut ring) = (Vec::new(), Vec::new(), Vec::new());
                let mut copy = |p: Vec3, h: usize| {
                    vertices.push(p);
                    leaving.push(h as u32);
                    vertices.len() as u32 - 1
                };
                for v in c * UMBRELLA_CHUNK..((c + 1) * UMBRELLA_CHUNK).min(nv) {
                    let h0 = self.leaving[v] as usize;
                    if h0 == NONE as usize {
                        continue;
                    }
                    ring.clear();
                    ring.extend(umbrella(twins, h0).map(|h| (h, is_back(h))));
                    let set = |h: usize, v: u32| corner[h].store(v, Ordering::Relaxed);
                    let p = self.vertices[v];
                    let plus = [p[0] + g[0], p[1] + g[1], p[2] + g[2]];
                    let minus = [p[0] - g[0], p[1] - g[1], p[2] - g[2]];
                    let m = ring.len();
                    // A back run opens where a back face follows a front one.
                    let opens = |i: usize| ring[i].1 && !ring[if i == 0 { m } else { i } - 1].1;
                    let Some(start) = (0..m).find(|&i| opens(i)) else {
                        let v = copy(if ring[0].1 { plus } else { minus }, h0);
                        ring.iter().for_each(|&(h, _)| set(h, v));
                        continue;
                    };
                    // From the first run's opening on, the cycle ends with a front face.
                    ring.rotate_left(start);
                    let front_h = ring[m - 1].0;
                    let front = copy(minus, front_h);
                    let mut run = (0, 0);
                    for i in 0..m {
                        let (h, b) = ring[i];
                        if !b {
                            set(h, front);
                            continue;
                        }
                        if i == 0 || !ring[i - 1].1 {
                            run = (copy(plus, h), h);
                        }
                        set(h, run.0);
                        if !ring[i + 1].1 {
                            // The run ends: the quad that opened it (on `run.1`, leaving this
                            // vertex) and the one that closes it (on `prev(h)`, entering it)
                            // share the vertical edge between this run's copy and the cycle's
                            // front copy.
                            let (opened, closed) = (quad(run.1), quad(prev(h)));
                            let (o, c) = (quad_half_edge(nt, opened), quad_half_edge(nt, closed));
                            up_twin[opened as usize].store(c + 1, Ordering::Relaxed);
                            low_twin[closed as usize].store(o + 5, Ordering::Relaxed);
                        }
                    }
                }
                (vertices, leaving)
            })
            .collect();
        let count = chunks.iter().map(|c| c.0.len()).sum();
        let mut copies = Copies {
            vertices: Vec::with_capacity(count),
            leaving: Vec::with_capacity(count),
            corner,
            chunk_starts: Vec::with_capacity(chunks.len()),
            up_twin,
            low_twin,
        };
        for (vertices, leaving) in chunks {
            copies.chunk_starts.push(copies.vertices.len() as u32);
            copies.vertices.extend_from_slice(&vertices);
            copies.leaving.extend_from_slice(&leaving);
        }
        copies
    }

    /// The silhouette edges for `g`: the quads [`OffsetSurface::dilate`] would add.
    pub fn silhouette_edges(&self, g: Vec3) -> usize {
        let back = self.classify(g);
        (0..self.twins.len()).filter(|&h| back[h / 3] && !back[self.twins[h] as usize / 3]).count()
    }

    /// Per triangle: whether it is a back face for `g` (module documentation).
    fn classify(&self, g: Vec3) -> Vec<bool> {
        let c3 = |p: Vec3| Coord3D { x: p[0], y: p[1], z: p[2] };
        self.triangles
            .par_iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| self.vertices[i as usize]);
                let d = [a[0] - g[0], a[1] - g[1], a[2] - g[2]];
                let s = orient3d(c3(a), c3(b), c3(c), c3(d));
                if s != 0.0 {
                    return s > 0.0;
                }
                // The normal's components along x, y, z: orientations in the planes yz, zx, xy.
                for (i, j) in [(1, 2), (2, 0), (0, 1)] {
                    let c2 = |p: Vec3| Coord { x: p[i], y: p[j] };
                    let o = orient2d(c2(a), c2(b), c2(c));
                    if o != 0.0 {
                        return o > 0.0;
                    }
                }
                true
            })
            .collect()
    }

    /// The surface as a [`Mesh`] with its exact topology, for dexelization.
    pub fn into_mesh(self) -> Result<Mesh> {
        Mesh::from_surface(MeshBuffer { vertices: self.vertices, triangles: self.triangles })
    }

    /// The final surface of an erosion: this one (the dilated reversed boundary) reversed
    /// (module documentation).
    pub fn into_eroded_mesh(self) -> Result<Mesh> {
        let triangles = self.triangles.into_iter().map(|[a, b, c]| [a, c, b]).collect();
        Mesh::from_surface(MeshBuffer { vertices: self.vertices, triangles })
    }
}

/// Gives each umbrella its own vertex: a vertex whose faces form several cycles (a pinched
/// vertex, shared by shells or sheets that touch there) is copied once per extra cycle, at
/// the same position, so the surface's point set and winding are unchanged. Returns a
/// half-edge leaving each vertex.
fn split_umbrellas(
    vertices: &mut Vec<Vec3>,
    triangles: &mut [[u32; 3]],
    twins: &[u32],
) -> Result<Vec<u32>> {
    let mut seen = vec![false; twins.len()];
    let mut leaving = vec![NONE; vertices.len()];
    for h0 in 0..twins.len() {
        if seen[h0] {
            continue;
        }
        let v = triangles[h0 / 3][h0 % 3] as usize;
        let owner = if leaving[v] == NONE {
            leaving[v] = h0 as u32;
            v as u32
        } else {
            vertices.push(vertices[v]);
            leaving.push(h0 as u32);
            u32::try_from(vertices.len() - 1).map_err(|_| {
                Error::ResourceLimit("the surface would have more than 2^32 vertices".into())
            })?
        };
        for h in umbrella(twins, h0) {
            seen[h] = true;
            triangles[h / 3][h % 3] = owner;
        }
    }
    Ok(leaving)
}

/// The half-edge before `h` in its triangle (the one entering `h`'s origin).
fn prev(h: usize) -> usize {
    3 * (h / 3) + (h + 2) % 3
}

/// The half-edge after `h` in its triangle.
fn next(h: usize) -> usize {
    3 * (h / 3) + (h + 1) % 3
}

/// The half-edges leaving the origin of `h0` in its umbrella, from `h0` on: each is the twin
/// of the one entering the vertex in the face before.
fn umbrella(twins: &[u32], h0: usize) -> impl Iterator<Item = usize> + '_ {
    std::iter::successors(Some(h0), move |&h| Some(twins[prev(h)] as usize).filter(|&n| n != h0))
}

/// The twin of every half-edge, found by sorting the edges, and the half-edges left without
/// one. The half-edges of one edge pair up forward with backward (in index order when an edge
/// is used more than twice: any pairing bounds the same chain, so the winding number and the
/// offset do not depend on it); the excess of either direction is left unpaired.
fn pair_half_edges(triangles: &[[u32; 3]]) -> (Vec<u32>, Vec<u32>) {
    let mut keyed: Vec<(u64, u32)> = triangles
        .par_iter()
        .enumerate()
        .flat_map_iter(|(t, tri)| {
            (0..3).map(move |k| {
                let (a, b) = (tri[k], tri[(k + 1) % 3]);
                let key = (u64::from(a.min(b)) << 32) | u64::from(a.max(b));
                (key, (3 * t + k) as u32)
            })
        })
        .collect();
    keyed.par_sort_unstable();
    let mut twins = vec![NONE; keyed.len()];
    let forward = |h: u32| {
        let t = &triangles[h as usize / 3];
        let k = h as usize % 3;
        t[k] < t[(k + 1) % 3]
    };
    let mut unpaired = Vec::new();
    for run in keyed.chunk_by(|x, y| x.0 == y.0) {
        if let [(_, x), (_, y)] = run {
            if forward(*x) != forward(*y) {
                twins[*x as usize] = *y;
                twins[*y as usize] = *x;
                continue;
            }
        }
        let (f, b): (Vec<u32>, Vec<u32>) = run.iter().map(|p| p.1).partition(|&h| forward(h));
        for (&x, &y) in f.iter().zip(&b) {
            twins[x as usize] = y;
            twins[y as usize] = x;
        }
        let n = f.len().min(b.len());
        unpaired.extend_from_slice(&f[n..]);
        unpaired.extend_from_slice(&b[n..]);
    }
    (twins, unpaired)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::frame::{Axis, Frame};
    use crate::grid::stats::GridStats;
    use crate::mesh::mesh_topology::MeshInfo;
    use crate::mesh::primitives::{cuboid, icosphere, merge, torus};
    use crate::mesh::MeshBuffer;
    use crate::progress::Progress;
    use crate::sample::dexelize_mesh::{dexelize, DexelizeOptions};

    /// Every directed edge once and its reverse once, by vertex index (independent of twins).
    fn assert_oriented_manifold(s: &OffsetSurface) {
        let info = MeshInfo::of(&s.clone().into_mesh().unwrap());
        assert!(info.oriented, "{info:?}");
        assert_eq!(info.dropped_triangles, 0);
        for (h, &t) in s.twins.iter().enumerate() {
            assert_eq!(s.twins[t as usize] as usize, h);
        }
    }

    #[test]
    fn surfaces_stay_closed_and_oriented_on_primitives() {
        let meshes = [
            cuboid([0.0; 3], [2.0, 1.0, 1.5]),
            icosphere([0.1, 0.2, 0.3], 1.0, 2),
            torus([0.0; 3], 2.0, 0.5, 24, 12),
            merge(&[cuboid([0.0; 3], [1.0; 3]), cuboid([1.0; 3], [2.0; 3])]),
        ];
        let gens = [[0.3, 0.0, 0.0], [0.0, 0.2, 0.2], [0.1, -0.2, 0.25], [0.0, 0.0, 0.4]];
        for m in meshes {
            let mesh = Mesh::new(m).unwrap();
            let mut s = OffsetSurface::new(&mesh).unwrap();
            for g in gens {
                s.dilate(g).unwrap();
                assert_oriented_manifold(&s);
            }
        }
    }

    #[test]
    fn a_box_has_six_silhouette_edges_for_a_generic_direction() {
        // Back faces +x, +y, +z against front faces -x, -y, -z: the skew hexagon of the box.
        let s = OffsetSurface::new(&Mesh::new(cuboid([0.0; 3], [1.0, 2.0, 3.0])).unwrap()).unwrap();
        assert_eq!(s.silhouette_edges([1.0, 0.1, 0.2]), 6);
        assert_eq!(s.silhouette_edges([-0.3, 1.0, -0.7]), 6);
    }

    #[test]
    fn a_box_dilated_by_axis_segments_is_the_grown_box() {
        let mesh = Mesh::new(cuboid([0.0; 3], [2.0, 1.0, 1.5])).unwrap();
        let mut s = OffsetSurface::new(&mesh).unwrap();
        for g in [[0.25, 0.0, 0.0], [0.0, 0.5, 0.0], [0.0, 0.0, 0.75]] {
            s.dilate(g).unwrap();
        }
        let grown = Mesh::new(cuboid([-0.25, -0.5, -0.75], [2.25, 1.5, 2.25])).unwrap();
        let frame = Frame::axis_covering(&grown.bbox(), Axis::Z, 0.125, 0.25).unwrap();
        let opts = DexelizeOptions::default();
        let ours =
            dexelize(&s.clone().into_mesh().unwrap(), &frame, &opts, &Progress::new()).unwrap();
        let exact = dexelize(&grown, &frame, &opts, &Progress::new()).unwrap();
        assert_eq!(ours.grid, exact.grid);
        assert_eq!(GridStats::of(&ours.grid).volume, 2.5 * 2.0 * 3.0);
    }

    #[test]
    fn t_junctions_are_split_and_offset_exactly() {
        // The box [0, 2] x [0, 1] x [0, 1] with its top made of two squares: the vertices
        // (1, 0, 1) and (1, 1, 1) lie inside the long top edges of the side faces.
        let mut b = cuboid([0.0; 3], [2.0, 1.0, 1.0]);
        let top = b.triangles.iter().position(|t| *t == [4, 5, 7]).unwrap();
        b.triangles.drain(top..top + 2);
        b.vertices.extend([[1.0, 0.0, 1.0], [1.0, 1.0, 1.0]]);
        b.triangles.extend([[4, 8, 9], [4, 9, 6], [8, 5, 7], [8, 7, 9]]);
        let mesh = Mesh::new(b).unwrap();
        assert!(!MeshInfo::of(&mesh).closed);
        let mut s = OffsetSurface::new(&mesh).unwrap();
        assert_eq!(s.triangles().len(), 16, "each side face's triangle on a long edge split");
        for g in [[0.25, 0.0, 0.0], [0.0, 0.0, 0.5]] {
            s.dilate(g).unwrap();
            assert_oriented_manifold(&s);
        }
        let grown = Mesh::new(cuboid([-0.25, 0.0, -0.5], [2.25, 1.0, 1.5])).unwrap();
        let frame = Frame::axis_covering(&grown.bbox(), Axis::Y, 0.125, 0.25).unwrap();
        assert_same_grid(&grid(&s.into_mesh().unwrap(), &frame), &grid(&grown, &frame), 0.0);
    }

    #[test]
    fn vertices_a_rounding_apart_are_merged() {
        // A box with one corner given twice, 1e-18 apart, each copy used by some triangles
        // (as angle_block.STL holds z = 2.4e-18 and z = 0).
        let mut b = cuboid([0.0; 3], [1.0; 3]);
        b.vertices.push([0.0, 0.0, 1e-18]);
        for t in b.triangles.iter_mut().filter(|t| t.contains(&0)).take(3) {
            t.iter_mut().filter(|v| **v == 0).for_each(|v| *v = 8);
        }
        let mesh = Mesh::new(b).unwrap();
        assert!(!MeshInfo::of(&mesh).closed);
        let mut s = OffsetSurface::new(&mesh).unwrap();
        s.dilate([0.0, 0.0, 0.25]).unwrap();
        assert_oriented_manifold(&s);
        let grown = Mesh::new(cuboid([0.0, 0.0, -0.25], [1.0, 1.0, 1.25])).unwrap();
        let frame = Frame::axis_covering(&grown.bbox(), Axis::X, 0.125, 0.25).unwrap();
        assert_same_grid(&grid(&s.into_mesh().unwrap(), &frame), &grid(&grown, &frame), 0.0);
    }

    #[test]
    fn open_and_inconsistent_meshes_are_refused() {
        let mut open = cuboid([0.0; 3], [1.0; 3]);
        open.triangles.pop();
        let e = OffsetSurface::new(&Mesh::new(open).unwrap()).unwrap_err();
        assert!(e.to_string().contains("closed, consistently oriented"), "{e}");
        let mut flipped = cuboid([0.0; 3], [1.0; 3]);
        flipped.triangles[0].swap(0, 1);
        assert!(OffsetSurface::new(&Mesh::new(flipped).unwrap()).is_err());
    }

    /// The grids of two dexelizations agree: the same interval counts on every ray, and
    /// endpoints within `tol`.
    fn assert_same_grid(a: &crate::DexelGrid, b: &crate::DexelGrid, tol: f32) {
        assert_eq!(a.frame(), b.frame());
        for r in 0..a.rays() {
            let (x, y) = (a.ray(r), b.ray(r));
            assert_eq!(x.len(), y.len(), "ray {r}: {x:?} vs {y:?}");
            assert!(x.iter().zip(y).all(|(p, q)| (p - q).abs() <= tol), "ray {r}: {x:?} vs {y:?}");
        }
    }

    fn grid(mesh: &Mesh, frame: &Frame) -> crate::DexelGrid {
        dexelize(mesh, frame, &DexelizeOptions::default(), &Progress::new()).unwrap().grid
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(24))]

        /// A box dilated by random generators is the zonotope of the box's half-extents and
        /// the generators, translated to the box's centre (closed form), ray by ray.
        #[test]
        fn random_boxes_dilate_to_their_exact_zonotope(
            lo in proptest::array::uniform3(-1.0f64..1.0),
            size in proptest::array::uniform3(0.2f64..1.5),
            gens in proptest::collection::vec(proptest::array::uniform3(-0.4f64..0.4), 1..5),
        ) {
            let gens: Vec<Vec3> = gens.into_iter().filter(|g| g.iter().any(|c| c.abs() > 1e-3)).collect();
            proptest::prop_assume!(!gens.is_empty());
            let hi = [0, 1, 2].map(|k| lo[k] + size[k]);
            let mut s = OffsetSurface::new(&Mesh::new(cuboid(lo, hi)).unwrap()).unwrap();
            for &g in &gens {
                s.dilate(g).unwrap();
                assert_oriented_manifold(&s);
            }
            let mut all = gens.clone();
            all.extend([[0.5 * size[0], 0.0, 0.0], [0.0, 0.5 * size[1], 0.0], [0.0, 0.0, 0.5 * size[2]]]);
            let centre = [0, 1, 2].map(|k| 0.5 * (lo[k] + hi[k]));
            let z = crate::zonotope::Zonotope::from_generators(all).unwrap();
            let exact = Mesh::new(z.mesh()).unwrap().map_vertices(|p| [0, 1, 2].map(|k| p[k] + centre[k])).unwrap();
            let ours = s.into_mesh().unwrap();
            for dir in [Axis::Z.unit(), [0.3, -0.5, 0.8]] {
                let frame = Frame::covering(&exact.bbox(), dir, 0.05, 0.1).unwrap();
                assert_same_grid(&grid(&ours, &frame), &grid(&exact, &frame), 2e-5);
            }
        }

        /// Unions of random boxes (overlapping, touching, sharing faces or edges) stay closed
        /// and oriented under random generators, and their dilation is the union of the
        /// dilations of the boxes.
        #[test]
        fn random_box_unions_stay_manifold_and_distribute(
            boxes in proptest::collection::vec(
                (proptest::array::uniform3(0i32..4), proptest::array::uniform3(1i32..3)), 1..4),
            gens in proptest::collection::vec(proptest::array::uniform3(-2i32..3), 1..4),
        ) {
            // Coordinates on a half-unit lattice, so faces coincide and generators are parallel
            // to faces and edges: the degenerate cases.
            let parts: Vec<MeshBuffer> = boxes.iter().map(|(o, e)| {
                let lo = o.map(|c| 0.5 * f64::from(c));
                cuboid(lo, [0, 1, 2].map(|k| lo[k] + 0.5 * f64::from(e[k])))
            }).collect();
            let gens: Vec<Vec3> = gens.iter().filter(|g| g.iter().any(|&c| c != 0))
                .map(|g| g.map(|c| 0.25 * f64::from(c))).collect();
            proptest::prop_assume!(!gens.is_empty());
            let dilated = |m: MeshBuffer| {
                let mut s = OffsetSurface::new(&Mesh::from_surface(m).unwrap()).unwrap();
                for &g in &gens {
                    s.dilate(g).unwrap();
                    assert_oriented_manifold(&s);
                }
                s.into_mesh().unwrap()
            };
            let union = dilated(merge(&parts));
            let each: Vec<Mesh> = parts.into_iter().map(dilated).collect();
            let buffer = merge(&each.iter().map(|m| MeshBuffer {
                vertices: m.vertices().to_vec(), triangles: m.triangles().to_vec() }).collect::<Vec<_>>());
            let separate = Mesh::from_surface(buffer).unwrap();
            let frame = Frame::covering(&separate.bbox(), [0.2, 0.3, 0.9], 0.1, 0.1).unwrap();
            assert_same_grid(&grid(&union, &frame), &grid(&separate, &frame), 0.0);
        }
    }
}
