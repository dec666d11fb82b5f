//! Splitting triangles at T-junctions: vertices that lie exactly inside an edge of another
//! triangle. Such a mesh is closed as a set of points (every ray is balanced), but not by its
//! indices: the long edge has no twin, its two halves have none either. Splitting the triangle
//! of the long edge at those vertices covers the same points and pairs every half-edge, which
//! the mesh path's half-edge structure needs ([`crate::mesh_offset`]).
//!
//! Only vertices at the ends of unpaired half-edges are candidates. A candidate `c` lies inside
//! the edge `a b` when the three points are collinear (exact `orient2d` on the three coordinate
//! planes, all zero) and `c` is strictly between `a` and `b` along the edge's longest axis
//! (exact comparisons). The triangle becomes a fan over its boundary with the points inserted,
//! from the corner opposite its edge with the most of them: with a single split edge (the
//! usual case) no triangle of the fan is degenerate.

use robust::{orient2d, Coord};

use crate::geometry::Vec3;

/// The triangles with every unpaired half-edge (`3 t + k`: corner `k` to `k + 1` of triangle
/// `t`) split at the candidate vertices inside it; `None` when no candidate lies inside any.
pub(crate) fn split_t_junctions(
    vertices: &[Vec3],
    triangles: &[[u32; 3]],
    unpaired: &[u32],
) -> Option<Vec<[u32; 3]>> {
    let mut candidates: Vec<u32> = unpaired
        .iter()
        .flat_map(|&h| {
            let t = &triangles[h as usize / 3];
            let k = h as usize % 3;
            [t[k], t[(k + 1) % 3]]
        })
        .collect();
    candidates.sort_unstable_by(|&p, &q| {
        vertices[p as usize][0].total_cmp(&vertices[q as usize][0]).then(p.cmp(&q))
    });
    candidates.dedup();
    let xs: Vec<f64> = candidates.iter().map(|&v| vertices[v as usize][0]).collect();

    // Per unpaired half-edge, the vertices inside it, in order from its start.
    let mut inserted: Vec<(u32, Vec<u32>)> = Vec::new();
    for &h in unpaired {
        let t = &triangles[h as usize / 3];
        let k = h as usize % 3;
        let (a, b) = (t[k], t[(k + 1) % 3]);
        let (pa, pb) = (vertices[a as usize], vertices[b as usize]);
        let (lo, hi) = (pa[0].min(pb[0]), pa[0].max(pb[0]));
        let first = xs.partition_point(|&x| x < lo);
        let axis = (0..3)
            .max_by(|&i, &j| (pb[i] - pa[i]).abs().total_cmp(&(pb[j] - pa[j]).abs()))
            .unwrap_or(0);
        let mut inside: Vec<u32> = candidates[first..]
            .iter()
            .take_while(|&&c| vertices[c as usize][0] <= hi)
            .copied()
            .filter(|&c| c != a && c != b && strictly_inside(pa, pb, vertices[c as usize], axis))
            .collect();
        if inside.is_empty() {
            continue;
        }
        let towards = pb[axis] > pa[axis];
        inside.sort_by(|&p, &q| {
            let (x, y) = (vertices[p as usize][axis], vertices[q as usize][axis]);
            if towards {
                x.total_cmp(&y)
            } else {
                y.total_cmp(&x)
            }
        });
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

/// Whether `c` lies on the open segment `a b` (`axis`: the segment's longest axis).
fn strictly_inside(a: Vec3, b: Vec3, c: Vec3, axis: usize) -> bool {
    let collinear = [(0, 1), (1, 2), (2, 0)].iter().all(|&(i, j)| {
        let p = |v: Vec3| Coord { x: v[i], y: v[j] };
        orient2d(p(a), p(b), p(c)) == 0.0
    });
    let (lo, hi) = (a[axis].min(b[axis]), a[axis].max(b[axis]));
    collinear && lo < c[axis] && c[axis] < hi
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
        // A vertex just off the edge splits nothing.
        let mut off = vertices.clone();
        off[2][1] = 1e-300;
        assert_eq!(split_t_junctions(&off, &triangles, &[0, 3, 6]), None);
    }
}
