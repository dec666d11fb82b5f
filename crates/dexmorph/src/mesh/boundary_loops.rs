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
//! Cost: one parallel sort of the `3 T` directed edges by their undirected key (as
//! [`crate::mesh::mesh_topology::MeshInfo::of`] does), then work linear in the chain's length
//! (plus a sort of the chain) to walk the loops.

use rayon::prelude::*;

use crate::mesh::Mesh;

/// The undirected key of edge `a -> b` (smaller index in the high word) and its direction:
/// `1` when it runs from the smaller index to the larger, `-1` otherwise.
fn signed_edge(a: u32, b: u32) -> (u64, i8) {
    if a < b {
        ((u64::from(a) << 32) | u64::from(b), 1)
    } else {
        ((u64::from(b) << 32) | u64::from(a), -1)
    }
}

/// The net use of every undirected edge with net use `!= 0`: its key and the net count
/// `n(lo -> hi) - n(hi -> lo)`, in increasing key order.
fn net_uses(triangles: &[[u32; 3]]) -> Vec<(u64, i64)> {
    let mut edges: Vec<(u64, i8)> = triangles
        .par_iter()
        .flat_map_iter(|t| [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])])
        .map(|(a, b)| signed_edge(a, b))
        .collect();
    edges.par_sort_unstable_by_key(|e| e.0);
    edges
        .chunk_by(|x, y| x.0 == y.0)
        .filter_map(|run| {
            let net: i64 = run.iter().map(|e| i64::from(e.1)).sum();
            (net != 0).then_some((run[0].0, net))
        })
        .collect()
}

/// The boundary chain of `triangles`: each edge with net use `k != 0`, `|k|` times, directed
/// as the majority, sorted by (source, target).
pub(crate) fn boundary_chain(triangles: &[[u32; 3]]) -> Vec<[u32; 2]> {
    let mut chain: Vec<[u32; 2]> = Vec::new();
    for (key, net) in net_uses(triangles) {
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
    chain_loops(&boundary_chain(mesh.triangles()))
}

/// Number of undirected edges with net use `!= 0`, counted with multiplicity `|net|`: the
/// length of the boundary chain of [`boundary_loops`].
pub(crate) fn boundary_edge_count(mesh: &Mesh) -> usize {
    net_uses(mesh.triangles()).iter().map(|e| e.1.unsigned_abs() as usize).sum()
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
        assert_eq!(edges, boundary_chain(mesh.triangles()));
        assert_eq!(edges.len(), boundary_edge_count(mesh));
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
