//! Orientation repair: a mesh whose triangles disagree on their orientation, or whose shells
//! face inward, turned into one that bounds its solid as the exact mesh path expects.
//!
//! [`repair_mesh`] runs four passes.
//!
//! 1. **Duplicated shells.** The directed edges are grouped by undirected edge once (a
//!    counting sort); two triangles with one vertex set share an edge and the vertex opposite
//!    it, so the edges' uses show whether any set is used twice. Only then are the triangles
//!    grouped by their vertex set (order and orientation ignored) and the distinct sets
//!    joined into components by shared edges; a component all of whose sets are used at least
//!    twice is a shell given more than once (two copies welded onto the same vertices), and
//!    only the first copy of each of its triangles is kept. A component that shares a face
//!    with another shell (two boxes touching) is left alone.
//! 2. **Consistent orientation.** Triangles are joined into *patches* across manifold edges
//!    (edges of exactly two triangles) by a union-find that also records, per triangle,
//!    whether it must flip to agree with its root (the two triangles of an edge agree when
//!    they use it in opposite directions). Non-manifold edges do not propagate: each side
//!    keeps its own orientation, and a shell touching another along an edge or at a vertex
//!    is a patch of its own. In each patch the orientation of the majority of its triangles
//!    is kept (on a tie, that of its first triangle). On a non-orientable patch (a Möbius
//!    band) the constraints that close a cycle against the others are dropped.
//! 3. **Outward.** A patch is closed when its own boundary chain (as `boundary_loops`
//!    defines it) is empty. A closed patch is reversed when the sign of its enclosed volume
//!    (divergence theorem) disagrees with its nesting depth: it must face outward when it
//!    lies inside an even number of other closed patches and inward when inside an odd number
//!    (a cavity stays a cavity, an island in it is solid again). An open patch is reversed
//!    when the volume of it closed by a fan from each boundary loop's centroid is negative.
//!    A volume within rounding of zero (a flat patch, a lone triangle) leaves the patch as
//!    it is.
//! 4. **The report**, on the repaired mesh.
//!
//! The nesting test: a closed patch `A` is inside a closed patch `S` when its bounding box is
//! inside `S`'s and its test points (the centroids of its first triangle and of its triangles
//! with the least and the greatest centroid along each axis, at most 7) are inside `S` or on
//! it, at least one inside: a shell that only overlaps `S` has extreme points outside it and
//! does not count as nested. A point is inside `S` when a ray from it along `+x` crosses `S` an
//! odd number of times. The parity is exact: projected onto the `(y, z)` plane, a triangle is
//! hit by the ray when the point lies inside its projection, decided by Shewchuk's `orient2d`
//! with the point symbolically perturbed by `(eps, eps^2)` (so a ray through an edge or a
//! vertex counts each crossing once), and the hit is ahead of the point when `orient3d` says
//! so; a point that lies on `S` itself (touching shells) decides nothing. Cost: the closed
//! patches whose boxes lie in `S`'s are found by a sort of the boxes along `x` and a binary
//! search per patch; each patch `S` with at least one such candidate bins its triangles once
//! into a grid over its `(y, z)` projection (about one cell per triangle), and each test
//! point then tests only the triangles of its cell. So the nesting costs `O(T)` for the test
//! points and the binning plus, per candidate pair, 7 points times the triangles of a cell.
//!
//! The rest is the grouping of the `3 T` directed edges (a counting sort by vertex, then a
//! parallel sort of each vertex's few edges), a union-find over the manifold edges (and one
//! over the patches for the non-manifold ones), two linear passes over the edges for the
//! boundary chains and a parallel sum of volumes; with duplicated triangles, also a parallel
//! sort of the triangles by vertex set and the edges grouped again once they are removed.

use rayon::prelude::*;
use robust::{orient2d, orient3d, Coord, Coord3D};

use crate::geometry::{sub, Aabb, Vec3};
use crate::mesh::boundary_loops::{boundary_edge_count, boundary_loops, chain_loops, sorted_edges};
use crate::mesh::Mesh;

/// What [`repair_mesh`] found and changed.
#[derive(Debug, Clone, Default, PartialEq, Eq, serde::Serialize)]
pub struct RepairReport {
    /// Connected components of the repaired mesh, triangles joined by any shared edge
    /// (manifold or not).
    pub components: usize,
    /// Boundary edges of the repaired mesh: edges with net use `!= 0`, with multiplicity
    /// (`boundary_edge_count`).
    pub boundary_edges: usize,
    /// Closed boundary loops of the repaired mesh (`boundary_loops(..).len()`).
    pub boundary_loops: usize,
    /// Undirected edges used by more than two triangles, once duplicated shells are removed.
    pub non_manifold_edges: usize,
    /// Triangles flipped to agree with their neighbours (the minority of each patch).
    pub triangles_flipped: usize,
    /// Patches (parts joined by manifold edges) reversed as a whole to face outward.
    pub components_flipped: usize,
    /// Closed patches among `components_flipped`: shells that were inside-out.
    pub inverted_shells: usize,
    /// Extra copies of shells given more than once (the same vertices, the same triangles up
    /// to order and orientation), removed.
    pub duplicated_shells: usize,
}

/// Orientation repair (issue point 3): per component, a consistent orientation propagated
/// across manifold edges (edges of exactly two triangles; non-manifold edges do not
/// propagate, each side keeps its own); duplicated components removed; then each component
/// outward: a closed component by its signed volume with the nesting rule (a closed shell
/// inside an odd number of other closed shells faces inward: cavities stay cavities), an open
/// one by the signed volume of it closed by boundary loops' fans to each loop's centroid.
/// See the [module documentation](self) for the passes, the exact point-in-shell test and
/// their cost.
///
/// Never fails on a valid [`Mesh`]; the result keeps the vertices, and every kept triangle
/// with its vertices (possibly in reversed order), in the input's order.
pub fn repair_mesh(mesh: &Mesh) -> (Mesh, RepairReport) {
    let mut report = RepairReport::default();
    let n = mesh.vertices.len();
    let mut tris = mesh.triangles.clone();
    let mut edges = sorted_edges(&tris, n);
    if has_duplicated_triangles(&tris, &edges) {
        let (kept, duplicated) = remove_duplicated_shells(&tris, n);
        report.duplicated_shells = duplicated;
        if duplicated > 0 {
            tris = kept.iter().map(|&t| tris[t as usize]).collect();
            edges = sorted_edges(&tris, n);
        }
    }
    let topology = orient_patches(&tris, &edges);
    report.non_manifold_edges = topology.non_manifold_edges;
    report.components = topology.components;
    report.triangles_flipped = topology.flip.iter().filter(|&&f| f).count();

    let patches = topology.patches;
    let chains = net_chains(&edges, patches, |t| topology.patch[t], |t| topology.flip[t]);
    let (volume, magnitude) = patch_volumes(mesh.vertices(), &tris, &topology, &chains);
    let closed: Vec<bool> = chains.iter().map(|c| c.is_empty()).collect();
    let depth = nesting_depths(mesh.vertices(), &tris, &topology.patch, &closed);
    let reverse: Vec<bool> = (0..patches)
        .map(|p| {
            let outward = !closed[p] || depth[p].is_multiple_of(2);
            volume[p].abs() > SIGNIFICANT * magnitude[p] && (volume[p] > 0.0) != outward
        })
        .collect();
    report.components_flipped = reverse.iter().filter(|&&r| r).count();
    report.inverted_shells = (0..patches).filter(|&p| reverse[p] && closed[p]).count();
    let flipped = |t: usize| topology.flip[t] != reverse[topology.patch[t] as usize];

    let triangles: Vec<[u32; 3]> = tris
        .par_iter()
        .enumerate()
        .map(|(t, &[a, b, c])| if flipped(t) { [a, c, b] } else { [a, b, c] })
        .collect();
    let repaired = Mesh {
        vertices: mesh.vertices.clone(),
        triangles,
        input_vertices: mesh.input_vertices,
        dropped_triangles: mesh.dropped_triangles,
        winding: mesh.winding,
    };
    // The boundary of the result from the edges sorted already; `boundary_loops` on it agrees.
    let chain = net_chains(&edges, 1, |_| 0, flipped).remove(0);
    report.boundary_edges = chain.len();
    report.boundary_loops = chain_loops(&chain).len();
    debug_assert_eq!(report.boundary_edges, boundary_edge_count(&repaired));
    debug_assert_eq!(report.boundary_loops, boundary_loops(&repaired).len());
    (repaired, report)
}

/// The vertex of `tri` that is not an end of the undirected edge `key`.
fn opposite(tri: [u32; 3], key: u64) -> u32 {
    let [lo, hi] = key_ends(key);
    (tri.iter().map(|&v| u64::from(v)).sum::<u64>() - u64::from(lo) - u64::from(hi)) as u32
}

/// Whether two triangles have the same vertex set: they then share every edge, and one edge's
/// uses show it (their opposite vertices agree).
fn has_duplicated_triangles(tris: &[[u32; 3]], edges: &[(u64, u32, bool)]) -> bool {
    edges.par_chunk_by(|x, y| x.0 == y.0).any(|run| {
        run.iter().enumerate().any(|(i, x)| {
            let far = opposite(tris[x.1 as usize], x.0);
            run[i + 1..].iter().any(|y| opposite(tris[y.1 as usize], y.0) == far)
        })
    })
}

/// Pass 1: the indices of the triangles to keep (in order) and the number of shell copies
/// removed.
fn remove_duplicated_shells(triangles: &[[u32; 3]], vertices: usize) -> (Vec<u32>, usize) {
    // The triangles by vertex set: a counting sort by the smallest vertex, then each run sorted.
    let mut start = vec![0usize; vertices + 1];
    triangles.iter().for_each(|t| start[t.iter().min().map_or(0, |&v| v as usize) + 1] += 1);
    (0..vertices).for_each(|v| start[v + 1] += start[v]);
    let mut by_set = vec![([0u32; 3], 0u32); triangles.len()];
    for (t, tri) in triangles.iter().enumerate() {
        let mut set = *tri;
        set.sort_unstable();
        let at = &mut start[set[0] as usize];
        by_set[*at] = (set, t as u32);
        *at += 1;
    }
    by_set.par_chunk_by_mut(|x, y| x.0[0] == y.0[0]).for_each(|run| run.sort_unstable());
    let runs: Vec<&[([u32; 3], u32)]> = by_set.chunk_by(|x, y| x.0 == y.0).collect();
    // The distinct sets joined by shared edges.
    let sets_once: Vec<[u32; 3]> = runs.iter().map(|run| run[0].0).collect();
    let edges = sorted_edges(&sets_once, vertices);
    let mut sets = DisjointSets::new(runs.len());
    for run in edges.chunk_by(|x, y| x.0 == y.0) {
        for w in run.windows(2) {
            sets.union(w[0].1, w[1].1, false);
        }
    }
    // Per component, the least number of copies of its sets.
    let mut copies = vec![usize::MAX; runs.len()];
    for (s, run) in runs.iter().enumerate() {
        let r = sets.find(s as u32).0 as usize;
        copies[r] = copies[r].min(run.len());
    }
    let duplicated: usize = (0..runs.len())
        .filter(|&s| sets.find(s as u32).0 as usize == s && copies[s] > 1)
        .map(|s| copies[s] - 1)
        .sum();
    let mut kept: Vec<u32> = Vec::with_capacity(runs.len());
    for (s, run) in runs.iter().enumerate() {
        if copies[sets.find(s as u32).0 as usize] > 1 {
            kept.push(run[0].1);
        } else {
            kept.extend(run.iter().map(|x| x.1));
        }
    }
    kept.par_sort_unstable();
    (kept, duplicated)
}

/// The ends of an undirected edge key.
fn key_ends(key: u64) -> [u32; 2] {
    [(key >> 32) as u32, key as u32]
}

/// Union-find over triangles that also keeps, per element, the parity (flip or not) relative
/// to its parent; union by size, path compression.
struct DisjointSets {
    parent: Vec<u32>,
    parity: Vec<bool>,
    size: Vec<u32>,
}

impl DisjointSets {
    fn new(n: usize) -> DisjointSets {
        DisjointSets { parent: (0..n as u32).collect(), parity: vec![false; n], size: vec![1; n] }
    }

    /// The root of `v` and the parity of `v` relative to it.
    fn find(&mut self, v: u32) -> (u32, bool) {
        let (mut root, mut parity) = (v, false);
        while self.parent[root as usize] != root {
            parity ^= self.parity[root as usize];
            root = self.parent[root as usize];
        }
        let (mut x, mut px) = (v, parity);
        while self.parent[x as usize] != x {
            let (up, step) = (self.parent[x as usize], self.parity[x as usize]);
            self.parent[x as usize] = root;
            self.parity[x as usize] = px;
            x = up;
            px ^= step;
        }
        (root, parity)
    }

    /// Joins `a` and `b` with `b`'s parity relative to `a` equal to `differ`; a constraint
    /// between two elements already joined is dropped.
    fn union(&mut self, a: u32, b: u32, differ: bool) {
        let ((ra, pa), (rb, pb)) = (self.find(a), self.find(b));
        if ra == rb {
            return;
        }
        let (big, small) =
            if self.size[ra as usize] >= self.size[rb as usize] { (ra, rb) } else { (rb, ra) };
        self.parent[small as usize] = big;
        self.parity[small as usize] = pa ^ pb ^ differ;
        self.size[big as usize] += self.size[small as usize];
    }
}

/// Pass 2's result: patches, the flips that make each consistent, and the counts.
struct Topology {
    /// The patch of each triangle, numbered `0..patches` in the order of first triangles.
    patch: Vec<u32>,
    /// Whether each triangle flips to agree with its patch's majority.
    flip: Vec<bool>,
    /// The first vertex of each patch's first triangle (the origin of its volume).
    origin: Vec<u32>,
    patches: usize,
    components: usize,
    non_manifold_edges: usize,
}

/// Pass 2: patches across manifold edges with their consistent orientation, components
/// across all shared edges, and the non-manifold edge count.
fn orient_patches(tris: &[[u32; 3]], edges: &[(u64, u32, bool)]) -> Topology {
    let n = tris.len();
    let mut orient = DisjointSets::new(n);
    // The uses of the non-manifold edges, which join patches into components.
    let mut non_manifold: Vec<&[(u64, u32, bool)]> = Vec::new();
    for run in edges.chunk_by(|x, y| x.0 == y.0) {
        match run {
            [_] => {}
            // Agreeing triangles use the edge in opposite directions.
            [x, y] => orient.union(x.1, y.1, x.2 == y.2),
            _ => non_manifold.push(run),
        }
    }
    let mut patch_of_root = vec![u32::MAX; n];
    let mut patch = Vec::with_capacity(n);
    let mut parity = Vec::with_capacity(n);
    let mut origin = Vec::new();
    // Per patch: triangles, those of odd parity, and the parity of the first.
    let mut counts: Vec<(usize, usize, bool)> = Vec::new();
    for (t, tri) in tris.iter().enumerate() {
        let (root, p) = orient.find(t as u32);
        let id = &mut patch_of_root[root as usize];
        if *id == u32::MAX {
            *id = counts.len() as u32;
            counts.push((0, 0, p));
            origin.push(tri[0]);
        }
        let c = &mut counts[*id as usize];
        c.0 += 1;
        c.1 += usize::from(p);
        patch.push(*id);
        parity.push(p);
    }
    let keep_odd: Vec<bool> = counts
        .iter()
        .map(|&(all, odd, first)| if 2 * odd == all { first } else { 2 * odd > all })
        .collect();
    let flip = (0..n).map(|t| parity[t] != keep_odd[patch[t] as usize]).collect();
    let patches = counts.len();
    let mut connect = DisjointSets::new(patches);
    for run in &non_manifold {
        for w in run.windows(2) {
            connect.union(patch[w[0].1 as usize], patch[w[1].1 as usize], false);
        }
    }
    let components = (0..patches as u32).filter(|&p| connect.find(p).0 == p).count();
    Topology { patch, flip, origin, patches, components, non_manifold_edges: non_manifold.len() }
}

/// The boundary chain of each group of triangles (`group(t)` in `0..groups`) with the
/// triangles for which `flipped(t)` holds reversed, sorted by (source, target): the edges with
/// net use `k != 0` within the group, `|k|` times, directed as the majority (as
/// `boundary_loops` defines it). Empty for a closed, oriented group.
fn net_chains(
    edges: &[(u64, u32, bool)],
    groups: usize,
    group: impl Fn(usize) -> u32,
    flipped: impl Fn(usize) -> bool,
) -> Vec<Vec<[u32; 2]>> {
    let mut chains: Vec<Vec<[u32; 2]>> = vec![Vec::new(); groups];
    let mut uses: Vec<(u32, i64)> = Vec::new();
    let sign = |&(_, t, up): &(u64, u32, bool)| if up != flipped(t as usize) { 1 } else { -1 };
    for run in edges.chunk_by(|x, y| x.0 == y.0) {
        if let [x, y] = run {
            if sign(x) != sign(y) && group(x.1 as usize) == group(y.1 as usize) {
                continue;
            }
        }
        uses.clear();
        uses.extend(run.iter().map(|e| (group(e.1 as usize), sign(e))));
        uses.sort_unstable_by_key(|u| u.0);
        let [lo, hi] = key_ends(run[0].0);
        for same in uses.chunk_by(|x, y| x.0 == y.0) {
            let net: i64 = same.iter().map(|u| u.1).sum();
            let edge = if net > 0 { [lo, hi] } else { [hi, lo] };
            let chain = &mut chains[same[0].0 as usize];
            chain.extend(std::iter::repeat_n(edge, net.unsigned_abs() as usize));
        }
    }
    chains.par_iter_mut().for_each(|c| c.sort_unstable());
    chains
}

/// `det(a - o, b - o, c - o)`: six times the signed volume of the tetrahedron `o a b c`.
fn det_from(o: Vec3, a: Vec3, b: Vec3, c: Vec3) -> f64 {
    let (a, b, c) = (sub(a, o), sub(b, o), sub(c, o));
    a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0])
        + a[2] * (b[0] * c[1] - b[1] * c[0])
}

/// A volume counts, and may reverse its patch, when above this fraction of its magnitude
/// (the sum of the products of the corners' distances to the origin): far above the rounding
/// of the determinants (about `1e-16` of it), far below the volume of any shell of fewer than
/// `1e10` triangles. A flat patch, a single triangle, encloses no volume and is left as given.
const SIGNIFICANT: f64 = 1e-12;

/// `det_from(o, a, b, c)` and the bound `|a - o| |b - o| |c - o|` (max norms) of its size.
fn det_and_magnitude(o: Vec3, a: Vec3, b: Vec3, c: Vec3) -> (f64, f64) {
    let size = |p: Vec3| sub(p, o).iter().fold(0.0f64, |m, x| m.max(x.abs()));
    (det_from(o, a, b, c), size(a) * size(b) * size(c))
}

/// Six times the signed volume each patch encloses once consistent (relative to the patch's
/// origin vertex), an open patch closed by a fan from each boundary loop's centroid; and the
/// magnitude of that sum (see [`SIGNIFICANT`]).
fn patch_volumes(
    vertices: &[Vec3],
    tris: &[[u32; 3]],
    topology: &Topology,
    chains: &[Vec<[u32; 2]>],
) -> (Vec<f64>, Vec<f64>) {
    let origin = |p: u32| vertices[topology.origin[p as usize] as usize];
    let parts: Vec<(f64, f64)> = tris
        .par_iter()
        .enumerate()
        .map(|(t, tri)| {
            let [a, b, c] = tri.map(|v| vertices[v as usize]);
            let (d, m) = det_and_magnitude(origin(topology.patch[t]), a, b, c);
            (if topology.flip[t] { -d } else { d }, m)
        })
        .collect();
    let mut volume = vec![0.0; topology.patches];
    let mut magnitude = vec![0.0; topology.patches];
    for (t, (d, m)) in parts.into_iter().enumerate() {
        volume[topology.patch[t] as usize] += d;
        magnitude[topology.patch[t] as usize] += m;
    }
    for (p, chain) in chains.iter().enumerate().filter(|(_, c)| !c.is_empty()) {
        let o = origin(p as u32);
        for l in chain_loops(chain) {
            let mut centroid = [0.0; 3];
            for &v in &l {
                (0..3).for_each(|k| centroid[k] += vertices[v as usize][k]);
            }
            let centroid = centroid.map(|c| c / l.len() as f64);
            for i in 0..l.len() {
                let (a, b) = (vertices[l[i] as usize], vertices[l[(i + 1) % l.len()] as usize]);
                let (d, m) = det_and_magnitude(o, centroid, b, a);
                volume[p] += d;
                magnitude[p] += m;
            }
        }
    }
    (volume, magnitude)
}

/// For each patch, how many closed patches other than itself contain it (0 for open ones).
///
/// Closed patch `A` is inside closed patch `S` when its bounding box is inside `S`'s and its
/// test points, the centroids of its first triangle and of the triangles with the least and
/// the greatest centroid along each axis, are all inside `S` or on it, at least one inside.
/// Points on `S` (touching shells) decide nothing; a shell that only overlaps `S` has some
/// of its extreme points outside it.
fn nesting_depths(
    vertices: &[Vec3],
    tris: &[[u32; 3]],
    patch: &[u32],
    closed: &[bool],
) -> Vec<usize> {
    let patches = closed.len();
    let mut depth = vec![0; patches];
    if closed.iter().filter(|&&c| c).count() < 2 {
        return depth;
    }
    // The triangles of each patch, in order.
    let mut first = vec![0usize; patches + 1];
    patch.iter().for_each(|&p| first[p as usize + 1] += 1);
    (0..patches).for_each(|p| first[p + 1] += first[p]);
    let mut members = vec![0u32; tris.len()];
    let mut fill = first.clone();
    for (t, &p) in patch.iter().enumerate() {
        members[fill[p as usize]] = t as u32;
        fill[p as usize] += 1;
    }
    let centroid = |t: u32| {
        let [a, b, c] = tris[t as usize].map(|v| vertices[v as usize]);
        [0, 1, 2].map(|k| (a[k] + b[k] + c[k]) / 3.0)
    };
    let shells: Vec<u32> = (0..patches as u32).filter(|&p| closed[p as usize]).collect();
    // Each closed patch's bounding box and test triangles.
    let boxes: Vec<(Aabb, Vec<u32>)> = shells
        .par_iter()
        .map(|&p| {
            let own = &members[first[p as usize]..first[p as usize + 1]];
            let mut bbox = Aabb::empty();
            let mut extreme =
                [(f64::INFINITY, own[0]); 3].map(|x| [x, (f64::NEG_INFINITY, own[0])]);
            for &t in own {
                tris[t as usize].iter().for_each(|&v| bbox.add(vertices[v as usize]));
                let c = centroid(t);
                for k in 0..3 {
                    if c[k] < extreme[k][0].0 {
                        extreme[k][0] = (c[k], t);
                    }
                    if c[k] > extreme[k][1].0 {
                        extreme[k][1] = (c[k], t);
                    }
                }
            }
            let mut tests: Vec<u32> = std::iter::once(own[0])
                .chain(extreme.iter().flat_map(|e| [e[0].1, e[1].1]))
                .collect();
            tests.sort_unstable();
            tests.dedup();
            (bbox, tests)
        })
        .collect();
    // The closed patches by the low x of their boxes.
    let mut by_x: Vec<(f64, usize)> =
        boxes.iter().enumerate().map(|(i, b)| (b.0.min[0], i)).collect();
    by_x.sort_unstable_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    let within = |a: &Aabb, s: &Aabb| (0..3).all(|k| s.min[k] <= a.min[k] && a.max[k] <= s.max[k]);
    let inside: Vec<Vec<u32>> = (0..shells.len())
        .into_par_iter()
        .map(|i| {
            let bbox = &boxes[i].0;
            let from = by_x.partition_point(|q| q.0 < bbox.min[0]);
            let to = by_x.partition_point(|q| q.0 <= bbox.max[0]);
            let candidates: Vec<usize> = by_x[from..to]
                .iter()
                .map(|q| q.1)
                .filter(|&a| a != i && within(&boxes[a].0, bbox))
                .collect();
            if candidates.is_empty() {
                return Vec::new();
            }
            let s = shells[i] as usize;
            let rays = ShellRays::new(vertices, tris, &members[first[s]..first[s + 1]], bbox);
            candidates
                .into_iter()
                .filter(|&a| {
                    let mut any = false;
                    for &t in &boxes[a].1 {
                        match rays.contains(centroid(t)) {
                            Some(false) => return false,
                            Some(true) => any = true,
                            None => {}
                        }
                    }
                    any
                })
                .map(|a| shells[a])
                .collect()
        })
        .collect();
    for a in inside.into_iter().flatten() {
        depth[a as usize] += 1;
    }
    depth
}

/// The most entries per triangle and cell a [`ShellRays`] grid may hold before it is coarsened.
const BIN_FILL: usize = 8;

/// A closed shell's triangles binned over their `(y, z)` projection, for exact ray parity
/// tests along `+x`.
struct ShellRays<'a> {
    vertices: &'a [Vec3],
    tris: &'a [[u32; 3]],
    lo: [f64; 2],
    scale: [f64; 2],
    cells: [usize; 2],
    /// The triangles of cell `i` are `binned[start[i]..start[i + 1]]`.
    start: Vec<usize>,
    binned: Vec<u32>,
}

impl<'a> ShellRays<'a> {
    /// Bins `own` (triangles of `tris`) over a grid of about one cell per triangle, coarsened
    /// while the triangles' cell ranges add up to more than [`BIN_FILL`] entries per triangle
    /// and cell (long slivers across the shell would otherwise fill most of the grid each).
    fn new(vertices: &'a [Vec3], tris: &'a [[u32; 3]], own: &[u32], bbox: &Aabb) -> ShellRays<'a> {
        let lo = [bbox.min[1], bbox.min[2]];
        let extent = [bbox.max[1] - lo[0], bbox.max[2] - lo[1]];
        let mut side = ((own.len() as f64).sqrt().ceil() as usize).clamp(1, 2048);
        loop {
            let cells = extent.map(|e| if e > 0.0 { side } else { 1 });
            let scale =
                [0, 1].map(|k| if extent[k] > 0.0 { cells[k] as f64 / extent[k] } else { 0.0 });
            let rays = ShellRays {
                vertices,
                tris,
                lo,
                scale,
                cells,
                start: Vec::new(),
                binned: Vec::new(),
            };
            let ranges: Vec<[[usize; 2]; 2]> = own
                .iter()
                .map(|&t| {
                    let ps = tris[t as usize].map(|v| vertices[v as usize]);
                    let (mut a, mut b) = ([usize::MAX; 2], [0; 2]);
                    for p in ps {
                        let c = rays.cell(p);
                        (0..2).for_each(|k| {
                            a[k] = a[k].min(c[k]);
                            b[k] = b[k].max(c[k]);
                        });
                    }
                    [a, b]
                })
                .collect();
            let entries: usize =
                ranges.iter().map(|[a, b]| (b[0] - a[0] + 1) * (b[1] - a[1] + 1)).sum();
            if side > 1 && entries > BIN_FILL * (own.len() + cells[0] * cells[1]) {
                side /= 2;
                continue;
            }
            return rays.binned_by(own, &ranges);
        }
    }

    /// This grid with `own`'s triangles entered in the cells of their `ranges`.
    fn binned_by(mut self, own: &[u32], ranges: &[[[usize; 2]; 2]]) -> ShellRays<'a> {
        let cells = self.cells;
        let mut start = vec![0usize; cells[0] * cells[1] + 1];
        for [a, b] in ranges {
            for i in a[0]..=b[0] {
                for j in a[1]..=b[1] {
                    start[i * cells[1] + j + 1] += 1;
                }
            }
        }
        (0..cells[0] * cells[1]).for_each(|i| start[i + 1] += start[i]);
        let mut binned = vec![0u32; start[cells[0] * cells[1]]];
        let mut fill = start.clone();
        for (&t, [a, b]) in own.iter().zip(ranges) {
            for i in a[0]..=b[0] {
                for j in a[1]..=b[1] {
                    binned[fill[i * cells[1] + j]] = t;
                    fill[i * cells[1] + j] += 1;
                }
            }
        }
        self.start = start;
        self.binned = binned;
        self
    }

    /// The grid cell of `p`'s projection (clamped into the grid).
    fn cell(&self, p: Vec3) -> [usize; 2] {
        [0, 1].map(|k| {
            let x = ((p[k + 1] - self.lo[k]) * self.scale[k]).floor();
            if x > 0.0 {
                (x as usize).min(self.cells[k] - 1)
            } else {
                0
            }
        })
    }

    /// Whether `p` is inside the shell (the ray from `p` along `+x` crosses it an odd number
    /// of times); `None` when `p` lies on it.
    fn contains(&self, p: Vec3) -> Option<bool> {
        let [i, j] = self.cell(p);
        let c = i * self.cells[1] + j;
        let mut odd = false;
        for &t in &self.binned[self.start[c]..self.start[c + 1]] {
            let tri = self.tris[t as usize].map(|v| self.vertices[v as usize]);
            match ray_crossing(tri, p) {
                Crossing::OnSurface => return None,
                Crossing::Ahead => odd = !odd,
                Crossing::Miss => {}
            }
        }
        Some(odd)
    }
}

/// How the ray from a point along `+x` meets a triangle.
#[derive(Debug, PartialEq)]
enum Crossing {
    Miss,
    Ahead,
    OnSurface,
}

fn c2(p: Vec3, axes: [usize; 2]) -> Coord<f64> {
    Coord { x: p[axes[0]], y: p[axes[1]] }
}

fn c3(p: Vec3) -> Coord3D<f64> {
    Coord3D { x: p[0], y: p[1], z: p[2] }
}

/// Whether `q` lies strictly left of the directed edge `u -> v`, with `q` perturbed by
/// `(eps, eps^2)` when it lies on the edge's line.
fn left_of(u: Coord<f64>, v: Coord<f64>, q: Coord<f64>) -> bool {
    let o = orient2d(u, v, q);
    // orient2d(u, v, q + (eps, eps^2)) = o - (v.y - u.y) eps + (v.x - u.x) eps^2.
    o > 0.0 || (o == 0.0 && (v.y < u.y || (v.y == u.y && v.x > u.x)))
}

/// Whether `q` lies in the closed triangle `a b c` (counter-clockwise) of the plane.
fn in_closed(a: Coord<f64>, b: Coord<f64>, c: Coord<f64>, q: Coord<f64>) -> bool {
    orient2d(a, b, q) >= 0.0 && orient2d(b, c, q) >= 0.0 && orient2d(c, a, q) >= 0.0
}

/// The ray from `p` along `+x` against triangle `tri`, exactly: `Ahead` when the ray, moved
/// by `(eps, eps^2)` in `(y, z)`, crosses it beyond `p`; `OnSurface` when `p` lies on it.
fn ray_crossing(tri: [Vec3; 3], p: Vec3) -> Crossing {
    let yz = [1, 2];
    let [a, mut b, mut c] = tri;
    let o = orient2d(c2(a, yz), c2(b, yz), c2(c, yz));
    if o == 0.0 {
        // Parallel to the ray: never crossed, but `p` may lie on it.
        if orient3d(c3(a), c3(b), c3(c), c3(p)) != 0.0 {
            return Crossing::Miss;
        }
        for axes in [[0, 1], [0, 2]] {
            let o = orient2d(c2(a, axes), c2(b, axes), c2(c, axes));
            if o != 0.0 {
                let (b, c) = if o > 0.0 { (b, c) } else { (c, b) };
                let on = in_closed(c2(a, axes), c2(b, axes), c2(c, axes), c2(p, axes));
                return if on { Crossing::OnSurface } else { Crossing::Miss };
            }
        }
        return Crossing::Miss;
    }
    if o < 0.0 {
        std::mem::swap(&mut b, &mut c);
    }
    let (pa, pb, pc, q) = (c2(a, yz), c2(b, yz), c2(c, yz), c2(p, yz));
    if !in_closed(pa, pb, pc, q) {
        return Crossing::Miss;
    }
    // With `a b c` counter-clockwise in `(y, z)`, orient3d > 0 puts the plane ahead of `p`.
    let side = orient3d(c3(a), c3(b), c3(c), c3(p));
    if side == 0.0 {
        return Crossing::OnSurface;
    }
    if side > 0.0 && left_of(pa, pb, q) && left_of(pb, pc, q) && left_of(pc, pa, q) {
        Crossing::Ahead
    } else {
        Crossing::Miss
    }
}

#[cfg(test)]
mod tests {
    use proptest::prelude::*;

    use super::*;
    use crate::mesh::mesh_topology::MeshInfo;
    use crate::mesh::primitives::{cuboid, icosphere, merge};
    use crate::mesh::MeshBuffer;

    fn mesh(b: MeshBuffer) -> Mesh {
        Mesh::new(b).unwrap()
    }

    fn inside_out(mut b: MeshBuffer) -> MeshBuffer {
        b.triangles.iter_mut().for_each(|t| t.swap(1, 2));
        b
    }

    /// The repaired mesh is closed and oriented; returns its volume.
    fn closed_volume(m: &Mesh) -> f64 {
        let info = MeshInfo::of(m);
        assert!(info.closed && info.oriented, "{info:?}");
        info.volume.unwrap()
    }

    /// Each triangle of `got` is the one of `want` at its place, up to rotation.
    fn same_orientation(got: &[[u32; 3]], want: &[[u32; 3]]) -> bool {
        got.len() == want.len()
            && got
                .iter()
                .zip(want)
                .all(|(g, w)| (0..3).any(|r| [g[r], g[(r + 1) % 3], g[(r + 2) % 3]] == *w))
    }

    #[test]
    fn the_exact_ray_test_sees_inside_outside_and_on() {
        let cube = mesh(cuboid([0.0; 3], [1.0; 3]));
        let own: Vec<u32> = (0..12).collect();
        let rays = ShellRays::new(cube.vertices(), cube.triangles(), &own, &cube.bbox());
        assert_eq!(rays.contains([0.5, 0.5, 0.5]), Some(true));
        // Through the diagonals of the faces, an edge and a vertex of the far side.
        assert_eq!(rays.contains([0.5, 0.25, 0.25]), Some(true));
        assert_eq!(rays.contains([0.5, 0.0, 0.5]), None);
        assert_eq!(rays.contains([0.5, 0.5, 1.0]), None);
        assert_eq!(rays.contains([1.0, 0.3, 0.6]), None);
        assert_eq!(rays.contains([-0.5, 0.5, 0.5]), Some(false));
        assert_eq!(rays.contains([1.5, 0.5, 0.5]), Some(false));
        assert_eq!(rays.contains([0.5, 1.0 + 1e-12, 0.5]), Some(false));
        assert_eq!(rays.contains([0.5, 1.0 - 1e-12, 1.0 - 1e-12]), Some(true));
    }

    #[test]
    fn the_ray_test_on_a_drum_of_slivers_with_a_coarsened_grid() {
        // A drum along x whose caps are fans of 200 slivers from their centres.
        let n = 200u32;
        let mut vertices = vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]];
        for i in 0..n {
            let a = std::f64::consts::TAU * f64::from(i) / f64::from(n);
            vertices.push([0.0, a.cos(), a.sin()]);
            vertices.push([1.0, a.cos(), a.sin()]);
        }
        let rim = |i: u32, top: u32| 2 + 2 * (i % n) + top;
        let mut tris = Vec::new();
        for i in 0..n {
            tris.push([0, rim(i + 1, 0), rim(i, 0)]);
            tris.push([1, rim(i, 1), rim(i + 1, 1)]);
            tris.push([rim(i, 0), rim(i + 1, 0), rim(i + 1, 1)]);
            tris.push([rim(i, 0), rim(i + 1, 1), rim(i, 1)]);
        }
        let own: Vec<u32> = (0..tris.len() as u32).collect();
        let mut bbox = Aabb::empty();
        vertices.iter().for_each(|&p| bbox.add(p));
        let rays = ShellRays::new(&vertices, &tris, &own, &bbox);
        assert!(rays.cells[0] < 29, "{:?}", rays.cells);
        assert!(rays.binned.len() <= BIN_FILL * (own.len() + rays.cells[0] * rays.cells[1]));
        for k in 0..500 {
            let a = f64::from(k) * 2.399_963;
            let r = f64::from(k % 50) / 49.0 * 1.2;
            let x = [0.5, -0.2, 1.3][k as usize % 3];
            let p = [x, r * a.cos(), r * a.sin()];
            let want = x == 0.5 && r < 0.999;
            if x != 0.5 || (r - 1.0).abs() > 1e-3 {
                assert_eq!(rays.contains(p), Some(want), "{p:?}");
            }
        }
        // On a cap, at its centre and on a rim vertex.
        assert_eq!(rays.contains([0.0, 0.0, 0.0]), None);
        assert_eq!(rays.contains([1.0, 0.2, 0.1]), None);
        assert_eq!(rays.contains([0.4, 1.0, 0.0]), None);
    }

    #[test]
    fn an_intact_cube_is_left_alone() {
        let cube = mesh(cuboid([0.0; 3], [1.0; 3]));
        let (m, r) = repair_mesh(&cube);
        assert_eq!(m, cube);
        assert_eq!(r, RepairReport { components: 1, ..RepairReport::default() });
    }

    #[test]
    fn a_cube_with_a_fifth_of_its_triangles_flipped() {
        let mut b = cuboid([0.0; 3], [1.0; 3]);
        let original = b.triangles.clone();
        for t in [0, 5, 10] {
            b.triangles[t].swap(0, 1);
        }
        let (m, r) = repair_mesh(&mesh(b));
        assert!((closed_volume(&m) - 1.0).abs() < 1e-12);
        assert!(same_orientation(m.triangles(), &original));
        assert_eq!(r.triangles_flipped, 3);
        assert_eq!((r.components_flipped, r.inverted_shells, r.boundary_edges), (0, 0, 0));
    }

    #[test]
    fn a_cube_turned_inside_out() {
        let (m, r) = repair_mesh(&mesh(inside_out(cuboid([0.0; 3], [1.0; 3]))));
        assert!((closed_volume(&m) - 1.0).abs() < 1e-12);
        assert_eq!((r.triangles_flipped, r.components_flipped, r.inverted_shells), (0, 1, 1));
    }

    #[test]
    fn a_cavity_stays_a_cavity_whichever_way_it_faced() {
        let outer = cuboid([0.0; 3], [1.0; 3]);
        let inner = cuboid([0.25; 3], [0.75; 3]);
        let cases = [
            (outer.clone(), inside_out(inner.clone()), 0),
            (outer.clone(), inner.clone(), 1),
            (inside_out(outer.clone()), inner.clone(), 2),
        ];
        for (a, b, flips) in cases {
            let (m, r) = repair_mesh(&mesh(merge(&[a, b])));
            assert!((closed_volume(&m) - (1.0 - 0.125)).abs() < 1e-12, "{r:?}");
            assert_eq!((r.components, r.components_flipped, r.inverted_shells), (2, flips, flips));
        }
        // An island inside the cavity is solid again.
        let island = inside_out(cuboid([0.4; 3], [0.6; 3]));
        let (m, r) = repair_mesh(&mesh(merge(&[outer, inner, island])));
        assert!((closed_volume(&m) - (1.0 - 0.125 + 0.008)).abs() < 1e-12, "{r:?}");
        assert_eq!(r.components_flipped, 2);
    }

    #[test]
    fn many_cavities_in_a_sphere_all_face_inward() {
        use crate::mesh::mesh_topology::enclosed_volume;
        // 27 small spheres in a big one, given in alternating orientations, and one outside.
        let big = icosphere([0.0; 3], 10.0, 3);
        let mut parts = vec![big.clone()];
        let mut want = enclosed_volume(&big);
        for k in 0..27 {
            let c = [k % 3, k / 3 % 3, k / 9].map(|i| 4.0 * (f64::from(i) - 1.0));
            let small = icosphere(c, 1.5, 1);
            want -= enclosed_volume(&small);
            parts.push(if k % 2 == 0 { inside_out(small) } else { small });
        }
        let outside = icosphere([20.0, 0.0, 0.0], 1.0, 1);
        want += enclosed_volume(&outside);
        parts.push(inside_out(outside));
        let (m, r) = repair_mesh(&mesh(merge(&parts)));
        assert!((closed_volume(&m) - want).abs() < 1e-9 * want, "{r:?}");
        assert_eq!((r.components, r.components_flipped, r.inverted_shells), (29, 14, 14));
    }

    #[test]
    fn overlapping_shells_are_not_nested() {
        use crate::mesh::mesh_topology::enclosed_volume;
        // A small sphere poking out of a big one (its box inside the big one's), given
        // inside-out: both end up outward.
        let big = icosphere([0.0; 3], 2.0, 2);
        let small = icosphere([1.3, 1.3, 0.0], 0.4, 2);
        let want = enclosed_volume(&big) + enclosed_volume(&small);
        let (m, r) = repair_mesh(&mesh(merge(&[big, inside_out(small)])));
        assert!(
            (enclosed_volume(&MeshBuffer {
                vertices: m.vertices().to_vec(),
                triangles: m.triangles().to_vec()
            }) - want)
                .abs()
                < 1e-9
        );
        assert_eq!((r.components, r.components_flipped, r.inverted_shells), (2, 1, 1));
    }

    #[test]
    fn a_second_copy_of_a_shell_is_removed() {
        let cube = cuboid([0.0; 3], [1.0; 3]);
        for copy in [cube.clone(), inside_out(cube.clone())] {
            let (m, r) = repair_mesh(&mesh(merge(&[copy, cube.clone(), cube.clone()])));
            assert_eq!(m.triangles().len(), 12);
            assert!((closed_volume(&m) - 1.0).abs() < 1e-12);
            assert_eq!((r.duplicated_shells, r.components, r.non_manifold_edges), (2, 1, 0));
        }
        // Two boxes sharing a face keep both copies of it.
        let touching = mesh(merge(&[cube.clone(), cuboid([1.0, 0.0, 0.0], [2.0, 1.0, 1.0])]));
        let (m, r) = repair_mesh(&touching);
        assert_eq!(m, touching);
        assert_eq!((r.duplicated_shells, r.components_flipped, r.triangles_flipped), (0, 0, 0));
    }

    #[test]
    fn a_sphere_with_a_hole() {
        let mut b = icosphere([0.0; 3], 1.0, 2);
        b.triangles.retain(|t| !t.contains(&0));
        let original = b.triangles.clone();
        for b in [b.clone(), inside_out(b)] {
            let (m, r) = repair_mesh(&mesh(b));
            assert!(same_orientation(m.triangles(), &original));
            assert_eq!((r.boundary_loops, r.boundary_edges, r.components), (1, 5, 1));
            assert_eq!(r.inverted_shells, 0);
        }
    }

    #[test]
    fn a_bow_tie_of_two_tetrahedra_sharing_an_edge() {
        // Tetrahedra on the edge {0, 1} (the z axis), one on each side of it.
        let vertices = vec![
            [0.0, 0.0, 0.0],
            [0.0, 0.0, 1.0],
            [1.0, 0.0, 0.5],
            [1.0, 1.0, 0.5],
            [-1.0, 0.0, 0.5],
            [-1.0, -1.0, 0.5],
        ];
        let tetra = |a: u32, b: u32, c: u32, d: u32| [[a, c, b], [a, b, d], [a, d, c], [b, c, d]];
        let mut triangles: Vec<[u32; 3]> = tetra(0, 1, 2, 3).to_vec();
        triangles.extend(tetra(0, 1, 4, 5).map(|mut t| {
            t.swap(1, 2);
            t
        }));
        let (m, r) = repair_mesh(&mesh(MeshBuffer { vertices, triangles }));
        let info = MeshInfo::of(&m);
        assert_eq!((info.non_manifold_edges, info.boundary_edges), (1, 0));
        assert_eq!((r.non_manifold_edges, r.components, r.boundary_edges), (1, 1, 0));
        assert_eq!((r.components_flipped, r.inverted_shells), (1, 1));
        // Both outward: each tetrahedron's volume is positive.
        for part in [&m.triangles()[..4], &m.triangles()[4..]] {
            let v = crate::mesh::mesh_topology::enclosed_volume(&MeshBuffer {
                vertices: m.vertices().to_vec(),
                triangles: part.to_vec(),
            });
            assert!((v - 1.0 / 6.0).abs() < 1e-12, "{v}");
        }
    }

    #[test]
    fn a_moebius_band_does_not_break_it() {
        let n = 12u32;
        let vertices: Vec<Vec3> = (0..n)
            .flat_map(|i| {
                let a = std::f64::consts::TAU * f64::from(i) / f64::from(n);
                let (h, r) = ((a / 2.0).cos() * 0.3, 1.0 + (a / 2.0).sin() * 0.3);
                let (h2, r2) = (-h, 2.0 - r);
                [[r * a.cos(), r * a.sin(), h], [r2 * a.cos(), r2 * a.sin(), h2]]
            })
            .collect();
        let mut triangles = Vec::new();
        for i in 0..n {
            let (a, b) = (2 * i, 2 * i + 1);
            let (c, d) = if i + 1 < n { (2 * i + 2, 2 * i + 3) } else { (1, 0) };
            triangles.extend([[a, b, d], [a, d, c]]);
        }
        let (m, r) = repair_mesh(&mesh(MeshBuffer { vertices, triangles }));
        assert_eq!(m.triangles().len(), 2 * n as usize);
        assert_eq!(r.components, 1);
        assert!(r.boundary_edges > 0);
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]

        #[test]
        fn random_flips_of_an_icosphere_repair_to_the_intact_orientation(
            flips in proptest::collection::vec(any::<bool>(), 320),
        ) {
            let mut b = icosphere([0.3, -0.2, 0.1], 1.0, 2);
            let original = b.triangles.clone();
            for (t, &f) in b.triangles.iter_mut().zip(&flips) {
                if f {
                    t.swap(0, 2);
                }
            }
            let (m, r) = repair_mesh(&mesh(b));
            prop_assert!(same_orientation(m.triangles(), &original));
            let flipped = flips.iter().filter(|&&f| f).count();
            prop_assert_eq!(r.triangles_flipped, flipped.min(320 - flipped));
            prop_assert_eq!(r.boundary_edges, 0);
        }
    }

    /// Timing on a large mesh, run by hand:
    /// `cargo test --release -p dexmorph --lib repair_timing -- --ignored --nocapture`.
    #[test]
    #[ignore]
    fn repair_timing() {
        let time = |name: &str, b: MeshBuffer| {
            let m = mesh(b);
            let start = std::time::Instant::now();
            let (out, r) = repair_mesh(&m);
            let took = start.elapsed();
            println!("{name}: {} triangles in {took:?}: {r:?}", out.triangles().len());
            let start = std::time::Instant::now();
            let info = MeshInfo::of(&m);
            println!("  MeshInfo::of (for scale): {:?}, closed {}", start.elapsed(), info.closed);
        };
        let mut b = icosphere([0.0; 3], 1.0, 8);
        for (t, tri) in b.triangles.iter_mut().enumerate() {
            if t % 7 == 0 {
                tri.swap(0, 1);
            }
        }
        time("icosphere, every 7th triangle flipped", b.clone());
        time("the same, twice", merge(&[b.clone(), b]));
        // A sphere of 330k triangles holding 4096 inside-out spheres of 320 each.
        let mut parts = vec![icosphere([0.0; 3], 100.0, 7)];
        for k in 0..4096 {
            let c = [k % 16, k / 16 % 16, k / 256].map(|i| 7.0 * f64::from(i) - 52.5);
            parts.push(inside_out(icosphere(c, 2.0, 2)));
        }
        time("a sphere with 4096 cavities", merge(&parts));
    }
}
