//! The boundary of a triangle mesh as a 1-chain, split into closed loops.
//!
//! Every triangle contributes its three directed edges. For an undirected edge `{a, b}` the
//! net use is `n(a -> b) - n(b -> a)`: 0 on an edge shared by two triangles that agree on
//! their orientation, 1 on a boundary edge, 2 on an edge used twice in one direction (two
//! triangles of opposite orientation), and so on. The boundary chain holds every edge with
//! net `k != 0` `|k|` times, directed as the majority. It is the sum of the triangles'
//! boundaries, each a cycle, so every vertex has as many chain edges in as out, and the chain
//! splits into closed loops.
//!
//! Cost: the `3 T` directed edges grouped by their undirected key ([`sorted_edges`]: a
//! counting sort by the smaller vertex, then a parallel sort of each vertex's few edges), then
//! work linear in the chain's length (plus a sort of the chain) to walk the loops.

use rayon::prelude::*;

use crate::mesh::Mesh;

/// The directed edges of `triangles` (indices below `vertices`), sorted: for each, the
/// undirected key (smaller index in the high word, larger in the low), the triangle, and
/// whether the triangle runs from the smaller index to the larger. Equal keys are adjacent,
/// so `chunk_by` on the key gives each undirected edge's uses.
///
/// A counting sort by the smaller index (two linear passes) and a parallel sort of each
/// index's run, a handful of entries: several times faster than a comparison sort of the
/// whole array.
pub(crate) fn sorted_edges(triangles: &[[u32; 3]], vertices: usize) -> Vec<(u64, u32, bool)> {
    let mut start = vec![0usize; vertices + 1];
    for t in triangles {
        for k in 0..3 {
            start[t[k].min(t[(k + 1) % 3]) as usize + 1] += 1;
        }
    }
    (0..vertices).for_each(|v| start[v + 1] += start[v]);
    let mut edges = vec![(0u64, 0u32, false); 3 * triangles.len()];
    for (i, t) in triangles.iter().enumerate() {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            let (lo, hi) = (a.min(b), a.max(b));
            let at = &mut start[lo as usize];
            edges[*at] = ((u64::from(lo) << 32) | u64::from(hi), i as u32, a < b);
            *at += 1;
        }
    }
    edges.par_chunk_by_mut(|x, y| x.0 >> 32 == y.0 >> 32).for_each(|run| run.sort_unstable());
    edges
}

/// The net use of every undirected edge with net use `!= 0`: its key and the net count
/// `n(lo -> hi) - n(hi -> lo)`, in increasing key order.
fn net_uses(mesh: &Mesh) -> Vec<(u64, i64)> {
    sorted_edges(mesh.triangles(), mesh.vertices().len())
        .chunk_by(|x, y| x.0 == y.0)
        .filter_map(|run| {
            let net: i64 = run.iter().map(|e| if e.2 { 1 } else { -1 }).sum();
            (net != 0).then_some((run[0].0, net))
        })
        .collect()
}

/// The boundary chain of `triangles`: each edge with net use `k != 0`, `|k|` times, directed
/// as the majority, sorted by (source, target).
fn boundary_chain(mesh: &Mesh) -> Vec<[u32; 2]> {
    let mut chain: Vec<[u32; 2]> = Vec::new();
    for (key, net) in net_uses(mesh) {
        let (lo, hi) = ((key >> 32) as u32, key as u32);
        let edge = if net > 0 { [lo, hi] } else { [hi, lo] };
        chain.extend(std::iter::repeat_n(edge, net.unsigned_abs() as usize));
    }
    chain.par_sort_unstable();
    chain
}

/// Splits a balanced chain (every vertex with as many edges in as out), sorted by (source,
/// target), into simple closed loops: each loop lists `v0, v1, ...` with `v_i -> v_{i+1}` and
/// `v_last -> v0` edges of the chain, no vertex twice, and every chain edge in exactly one
/// loop. A walk that comes back to a vertex it already passed closes the loop between the two
/// visits at once, so a vertex where several loops touch ends up in several loops.
pub(crate) fn chain_loops(chain: &[[u32; 2]]) -> Vec<Vec<u32>> {
    // The chain's sources, distinct, and the range of each one's edges.
    let mut sources: Vec<u32> = Vec::new();
    let mut first: Vec<usize> = Vec::new();
    for (i, e) in chain.iter().enumerate() {
        if sources.last() != Some(&e[0]) {
            sources.push(e[0]);
            first.push(i);
        }
    }
    first.push(chain.len());
    let id = |v: u32| sources.binary_search(&v).ok();
    // The next unused edge out of each source, and each source's place on the current walk.
    let mut cursor: Vec<usize> = first[..sources.len()].to_vec();
    let mut on_walk: Vec<usize> = vec![usize::MAX; sources.len()];
    let mut loops = Vec::new();
    let mut walk: Vec<usize> = Vec::new();
    for start in 0..sources.len() {
        while cursor[start] < first[start + 1] {
            walk.clear();
            walk.push(start);
            on_walk[start] = 0;
            let mut at = start;
            while !walk.is_empty() {
                if cursor[at] == first[at + 1] {
                    // Only reachable on an unbalanced chain, which a sum of cycles never is.
                    break;
                }
                let target = chain[cursor[at]][1];
                cursor[at] += 1;
                let Some(next) = id(target) else { break };
                if on_walk[next] == usize::MAX {
                    on_walk[next] = walk.len();
                    walk.push(next);
                    at = next;
                    continue;
                }
                // Back at a vertex of the walk: the part from it on is a loop.
                let from = on_walk[next];
                loops.push(walk[from..].iter().map(|&s| sources[s]).collect());
                for &s in &walk[from + 1..] {
                    on_walk[s] = usize::MAX;
                }
                walk.truncate(from + 1);
                at = next;
                if from == 0 && cursor[start] == first[start + 1] {
                    break;
                }
            }
            for &s in &walk {
                on_walk[s] = usize::MAX;
            }
        }
    }
    loops
}

/// The boundary of the mesh as a 1-chain: for every undirected edge `{a, b}`, its net use
/// `n(a -> b) - n(b -> a)` over the triangles' directed edges; an edge with net `k != 0`
/// appears `|k|` times, directed as the majority. Every vertex of that chain has as many edges
/// in as out, so it splits into closed loops; each loop lists vertices `v0, v1, ...` with
/// `v_i -> v_{i+1}` (and `v_last -> v0`) a net directed edge of the triangles, no vertex
/// twice. Non-manifold and misoriented edges are handled by the net counts (an edge used
/// twice in one direction has net 2). Empty for a closed, consistently oriented mesh.
pub(crate) fn boundary_loops(mesh: &Mesh) -> Vec<Vec<u32>> {
    chain_loops(&boundary_chain(mesh))
}

/// Number of undirected edges with net use `!= 0`, counted with multiplicity `|net|`: the
/// length of the boundary chain of [`boundary_loops`].
pub(crate) fn boundary_edge_count(mesh: &Mesh) -> usize {
    net_uses(mesh).iter().map(|e| e.1.unsigned_abs() as usize).sum()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::primitives::{cuboid, icosphere, merge};
    use crate::mesh::MeshBuffer;

    /// Checks that `loops` are simple cycles that use the boundary chain's edges exactly once.
    fn assert_loops_cover_chain(mesh: &Mesh, loops: &[Vec<u32>]) {
        let mut edges: Vec<[u32; 2]> = Vec::new();
        for l in loops {
            assert!(!l.is_empty());
            let mut seen = l.clone();
            seen.sort_unstable();
            seen.dedup();
            assert_eq!(seen.len(), l.len(), "loop {l:?} repeats a vertex");
            for i in 0..l.len() {
                edges.push([l[i], l[(i + 1) % l.len()]]);
            }
        }
        edges.sort_unstable();
        assert_eq!(edges, boundary_chain(mesh));
        assert_eq!(edges.len(), boundary_edge_count(mesh));
    }

    #[test]
    fn edges_come_sorted_as_a_comparison_sort_leaves_them() {
        let m = Mesh::new(icosphere([0.0; 3], 1.0, 3)).unwrap();
        let edges = sorted_edges(m.triangles(), m.vertices().len());
        let mut want: Vec<(u64, u32, bool)> = m
            .triangles()
            .iter()
            .enumerate()
            .flat_map(|(i, t)| {
                (0..3).map(move |k| {
                    let (a, b) = (t[k], t[(k + 1) % 3]);
                    ((u64::from(a.min(b)) << 32) | u64::from(a.max(b)), i as u32, a < b)
                })
            })
            .collect();
        want.sort_unstable();
        assert_eq!(edges, want);
    }

    #[test]
    fn closed_meshes_have_no_boundary() {
        for b in [cuboid([0.0; 3], [1.0; 3]), icosphere([0.0; 3], 1.0, 2)] {
            let m = Mesh::new(b).unwrap();
            assert!(boundary_loops(&m).is_empty());
            assert_eq!(boundary_edge_count(&m), 0);
        }
    }

    #[test]
    fn one_triangle_is_one_loop_in_its_order() {
        let m = Mesh::new(MeshBuffer {
            vertices: vec![[0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
            triangles: vec![[2, 0, 1]],
        })
        .unwrap();
        assert_eq!(boundary_loops(&m), vec![vec![0, 1, 2]]);
        assert_eq!(boundary_edge_count(&m), 3);
    }

    #[test]
    fn a_sphere_with_a_hole_has_one_loop_around_it() {
        let mut b = icosphere([0.0; 3], 1.0, 2);
        // Remove the fan of triangles around vertex 0 (a pentagonal hole).
        b.triangles.retain(|t| !t.contains(&0));
        let m = Mesh::new(b).unwrap();
        let loops = boundary_loops(&m);
        assert_eq!(loops.len(), 1);
        assert_eq!(loops[0].len(), 5);
        assert_eq!(boundary_edge_count(&m), 5);
        assert_loops_cover_chain(&m, &loops);
        // Each loop edge is a directed edge of a triangle.
        let l = &loops[0];
        for i in 0..l.len() {
            let (a, b) = (l[i], l[(i + 1) % l.len()]);
            assert!(m.triangles().iter().any(|t| (0..3).any(|k| t[k] == a && t[(k + 1) % 3] == b)));
        }
    }

    #[test]
    fn a_flipped_triangle_counts_twice_on_each_edge() {
        let mut b = cuboid([0.0; 3], [1.0; 3]);
        b.triangles[0].swap(1, 2);
        let m = Mesh::new(b).unwrap();
        // Its three edges now have net 2 each (its own reversed use plus the neighbour's).
        assert_eq!(boundary_edge_count(&m), 6);
        let loops = boundary_loops(&m);
        assert_eq!(loops.len(), 2);
        assert!(loops.iter().all(|l| l.len() == 3));
        assert_loops_cover_chain(&m, &loops);
    }

    #[test]
    fn loops_touching_at_a_vertex_split_into_simple_loops() {
        // Two triangles sharing only vertex 0 (a bow tie): one boundary, two simple loops.
        let m = Mesh::new(MeshBuffer {
            vertices: vec![
                [0.0; 3],
                [1.0, 0.0, 0.0],
                [1.0, 1.0, 0.0],
                [-1.0, 0.0, 0.0],
                [-1.0, -1.0, 0.0],
            ],
            triangles: vec![[0, 1, 2], [0, 3, 4]],
        })
        .unwrap();
        let loops = boundary_loops(&m);
        assert_eq!(loops.len(), 2);
        assert_loops_cover_chain(&m, &loops);
    }

    #[test]
    fn non_manifold_open_edges_and_separate_shells() {
        // Two open boxes (top faces removed) and a third triangle on an edge of the first.
        let mut a = cuboid([0.0; 3], [1.0; 3]);
        a.triangles.truncate(10);
        let mut b = cuboid([2.0; 3], [3.0; 3]);
        b.triangles.drain(2..4);
        let fin = MeshBuffer {
            vertices: vec![[0.0; 3], [1.0, 0.0, 0.0], [0.5, -1.0, 0.5]],
            triangles: vec![[0, 1, 2]],
        };
        let m = Mesh::new(merge(&[a, b, fin])).unwrap();
        let loops = boundary_loops(&m);
        assert_loops_cover_chain(&m, &loops);
        assert!(loops.len() >= 3);
    }
}
