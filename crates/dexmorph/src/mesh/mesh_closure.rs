//! Closing a mesh by its indices. A mesh closed as a set of points (every ray is balanced)
//! may not be closed by its indices, which the mesh path's half-edge structure needs
//! ([`crate::offset::mesh_offset`]): files hold vertices a rounding apart that are meant to be one
//! (`2e-18` and `0`), and T-junctions, vertices that lie inside an edge of another triangle.
//! Both leave half-edges without a twin. [`merge_near_vertices`] merges the ends of unpaired
//! half-edges closer than `1e-9` of the mesh's extent; [`split_t_junctions`] splits a
//! triangle at the vertices inside its unpaired edges. Either changes the surface by slivers
//! of the tolerance's width, which close the cracks the input had.
//!
//! T-junctions: only vertices at the ends of unpaired half-edges are candidates. A candidate `c` lies inside
//! the edge `a b` when its distance to the line is at most `1e-6 (|b - a| + max |a_k|, |b_k|)`
//! and its parameter along the edge is strictly between 0 and 1. The tolerance is there for
//! meshes written in single precision (STL), where a vertex meant to be on an edge lies a
//! rounding (`6e-8` relative) off it: the input then has a crack or an overlap of that width,
//! which the split closes. The triangle becomes a fan over its boundary with the points
//! inserted, from the corner opposite its edge with the most of them: with a single split
//! edge (the usual case) no triangle of the fan is degenerate.

use crate::geometry::{cross, dot, norm, sub, Vec3};

/// The triangles with the ends of unpaired half-edges (`3 t + k`: corner `k` to `k + 1` of
/// triangle `t`) that lie within `1e-9` of the mesh's extent of each other merged into one
/// index, and the triangles left with a repeated index dropped (slivers: their two remaining
/// half-edges cancel); `None` when no two are that close.
pub(crate) fn merge_near_vertices(
    vertices: &[Vec3],
    triangles: &[[u32; 3]],
    unpaired: &[u32],
) -> Option<Vec<[u32; 3]>> {
    let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
    for p in vertices {
        for k in 0..3 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    let tol = 1e-9 * norm(sub(hi, lo));
    let candidates = ends_by_x(vertices, triangles, unpaired);
    let mut to: std::collections::HashMap<u32, u32> = std::collections::HashMap::new();
    for (i, &c) in candidates.iter().enumerate() {
        let p = vertices[c as usize];
        for &d in candidates[i + 1..].iter().take_while(|&&d| vertices[d as usize][0] <= p[0] + tol)
        {
            if norm(sub(vertices[d as usize], p)) <= tol {
                let root = *to.get(&c).unwrap_or(&c);
                to.entry(d).or_insert(root);
            }
        }
    }
    if to.is_empty() {
        return None;
    }
    let out = triangles
        .iter()
        .map(|t| t.map(|v| *to.get(&v).unwrap_or(&v)))
        .filter(|t| t[0] != t[1] && t[1] != t[2] && t[0] != t[2])
        .collect();
    Some(out)
}

/// The distinct ends of the unpaired half-edges, sorted by x.
fn ends_by_x(vertices: &[Vec3], triangles: &[[u32; 3]], unpaired: &[u32]) -> Vec<u32> {
    let mut ends: Vec<u32> = unpaired
        .iter()
        .flat_map(|&h| {
            let t = &triangles[h as usize / 3];
            let k = h as usize % 3;
            [t[k], t[(k + 1) % 3]]
        })
        .collect();
    ends.sort_unstable_by(|&p, &q| {
        vertices[p as usize][0].total_cmp(&vertices[q as usize][0]).then(p.cmp(&q))
    });
    ends.dedup();
    ends
}

/// The triangles with every unpaired half-edge (`3 t + k`: corner `k` to `k + 1` of triangle
/// `t`) split at the candidate vertices inside it; `None` when no candidate lies inside any.
pub(crate) fn split_t_junctions(
    vertices: &[Vec3],
    triangles: &[[u32; 3]],
    unpaired: &[u32],
) -> Option<Vec<[u32; 3]>> {
    let candidates = ends_by_x(vertices, triangles, unpaired);
    let xs: Vec<f64> = candidates.iter().map(|&v| vertices[v as usize][0]).collect();

    // Per unpaired half-edge, the vertices inside it, in order from its start.
    let mut inserted: Vec<(u32, Vec<u32>)> = Vec::new();
    for &h in unpaired {
        let t = &triangles[h as usize / 3];
        let k = h as usize % 3;
        let (a, b) = (t[k], t[(k + 1) % 3]);
        let (pa, pb) = (vertices[a as usize], vertices[b as usize]);
        let slack = 1e-6
            * (norm(sub(pb, pa))
                + (0..3).map(|k| pa[k].abs().max(pb[k].abs())).fold(0.0, f64::max));
        let (lo, hi) = (pa[0].min(pb[0]) - slack, pa[0].max(pb[0]) + slack);
        let first = xs.partition_point(|&x| x < lo);
        let mut inside: Vec<u32> = candidates[first..]
            .iter()
            .take_while(|&&c| vertices[c as usize][0] <= hi)
            .copied()
            .filter(|&c| c != a && c != b && inside_segment(pa, pb, vertices[c as usize]))
            .collect();
        if inside.is_empty() {
            continue;
        }
        let along = |v: u32| dot(sub(vertices[v as usize], pa), sub(pb, pa));
        inside.sort_by(|&p, &q| along(p).total_cmp(&along(q)));
        inserted.push((h, inside));
    }
    if inserted.is_empty() {
        return None;
    }
    inserted.sort_unstable_by_key(|(h, _)| *h);

    let mut out: Vec<[u32; 3]> = Vec::with_capacity(triangles.len() + 2 * inserted.len());
    let mut next = inserted.iter().peekable();
    for (t, tri) in triangles.iter().enumerate() {
        let mut sides: [&[u32]; 3] = [&[], &[], &[]];
        while let Some((h, inside)) = next.next_if(|(h, _)| *h as usize / 3 == t) {
            sides[*h as usize % 3] = inside;
        }
        if sides.iter().all(|s| s.is_empty()) {
            out.push(*tri);
            continue;
        }
        // Fan from the corner opposite the most split side: corner (k + 2) % 3 of side k.
        let k = (0..3).max_by_key(|&k| sides[k].len()).unwrap_or(0);
        let apex = (k + 2) % 3;
        let mut ring: Vec<u32> = Vec::new();
        for s in 0..3 {
            let side = (apex + s) % 3;
            ring.push(tri[side]);
            ring.extend_from_slice(sides[side]);
        }
        for w in ring[1..].windows(2) {
            out.push([ring[0], w[0], w[1]]);
        }
    }
    Some(out)
}

/// Whether `c` lies inside the segment `a b`, within the tolerance (module documentation).
fn inside_segment(a: Vec3, b: Vec3, c: Vec3) -> bool {
    let (ab, ac) = (sub(b, a), sub(c, a));
    let length = norm(ab);
    let scale = (0..3).map(|k| a[k].abs().max(b[k].abs())).fold(length, f64::max);
    let t = dot(ac, ab) / (length * length);
    length > 0.0 && t > 1e-9 && t < 1.0 - 1e-9 && norm(cross(ac, ab)) / length <= 1e-6 * scale
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_t_junction_splits_the_long_edge() {
        // Above the edge (0, 0)-(2, 0) one triangle; below, two meeting at (1, 0).
        let vertices = vec![
            [0.0, 0.0, 0.0],
            [2.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [1.0, 1.0, 0.0],
            [1.0, -1.0, 0.0],
        ];
        let triangles = vec![[0, 1, 3], [1, 2, 4], [2, 0, 4]];
        // Unpaired: 0 -> 1, 1 -> 2 and 2 -> 0.
        let out = split_t_junctions(&vertices, &triangles, &[0, 3, 6]).unwrap();
        // The long edge holds vertex 2: a fan from the opposite corner 3.
        assert_eq!(out, vec![[3, 0, 2], [3, 2, 1], [1, 2, 4], [2, 0, 4]]);
        // A rounding off the edge still splits it; a visible distance does not.
        let mut near = vertices.clone();
        near[2][1] = 1e-7;
        assert_eq!(split_t_junctions(&near, &triangles, &[0, 3, 6]).unwrap(), out);
        near[2][1] = 1e-4;
        assert_eq!(split_t_junctions(&near, &triangles, &[0, 3, 6]), None);
    }
}
