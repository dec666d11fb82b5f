//! The surface inside one lattice cube, for every corner configuration: the case table of
//! [`crate::fabricate::mesh_from_dexels`].
//!
//! A cube has corners `c = bx + 2 by + 4 bz` (`bx` along the frame's `u`, `by` along `w`, `bz`
//! along the rays), each inside or outside the solid, and twelve edges (see [`EDGE_CORNERS`]).
//! An edge whose corners differ holds one surface vertex. The surface in the cube is built
//! from its trace on the cube's six faces, not looked up in a hand-made table:
//!
//! 1. On each face, the edges holding a vertex are 0, 2 or 4. Two are joined by a segment;
//!    four (an *ambiguous* face, inside corners diagonally opposite) are joined in two
//!    segments that either cut off each inside corner (*separate*) or each outside corner
//!    (*connect*). The decision is a function of the face alone, which both cubes sharing
//!    the face see alike: horizontal faces always separate, vertical faces follow a bit
//!    given with the case (the caller sets it from the dexel depths, see
//!    [`crate::fabricate::mesh_from_dexels`]).
//! 2. Each segment is directed so that, seen from outside the cube, the inside corners are
//!    on its right. Every vertex lies on two faces and is the end of one segment in each, so
//!    the segments form disjoint directed cycles: the boundaries of the surface patches.
//! 3. Each cycle becomes a disc of triangles oriented with it, so that their normals point
//!    from inside to outside: a triangle, or a triangulation whose inner diagonals join only
//!    vertices on edges that share no cube face (the cheapest such triangulation by diagonal
//!    length, measured with the vertices at the edge midpoints), or, when no such
//!    triangulation exists, a fan around a new vertex at the cycle's centroid.
//!
//! Why the union over all cubes is a closed, oriented 2-manifold: every mesh edge is either a
//! face segment or an inner edge of one disc. A face segment is computed identically by the
//! two cubes sharing the face, lies on the boundary of exactly one disc in each, and is
//! traversed in opposite directions by them (the face is seen from opposite sides). An inner
//! edge belongs to two triangles of its disc, in opposite directions; it cannot appear in any
//! other disc: a centroid is private to its disc, and a diagonal joins two vertices whose
//! edges share no face, while two cubes holding both of those edges would share a face
//! containing both, and no face segment joins them either. So every edge is used exactly
//! twice, once in each direction. Around a vertex on a lattice edge, the four cubes sharing
//! that edge each hold one disc through it, whose triangles at the vertex form a fan between
//! its two face segments, and consecutive cubes share those segments: the fans close into one
//! cycle, so every vertex is manifold (centroids are, trivially). Three vertices on distinct
//! edges in the interior of those edges are never collinear (a line meets the boundary of a
//! cube in at most two points unless it runs along a face, where it meets at most two edges),
//! so no triangle is degenerate as long as vertices stay inside their edges.

use std::sync::OnceLock;

/// The two corners of each edge: 0..4 along `u` (at `(by, bz)` = `(e & 1, e >> 1)`), 4..8
/// along `w` (at `(bx, bz)`), 8..12 along the rays (at `(bx, by)`).
pub(crate) const EDGE_CORNERS: [(u8, u8); 12] = [
    (0, 1),
    (2, 3),
    (4, 5),
    (6, 7),
    (0, 2),
    (1, 3),
    (4, 6),
    (5, 7),
    (0, 4),
    (1, 5),
    (2, 6),
    (3, 7),
];

/// Faces as corners in cyclic order, and outward normals: `u = 0`, `u = 1`, `w = 0`, `w = 1`
/// (the vertical faces, whose ambiguity bits are given with the case), then the ray-normal
/// faces at the lower and upper level.
const FACES: [([u8; 4], [f64; 3]); 6] = [
    ([0, 2, 6, 4], [-1.0, 0.0, 0.0]),
    ([1, 3, 7, 5], [1.0, 0.0, 0.0]),
    ([0, 1, 5, 4], [0.0, -1.0, 0.0]),
    ([2, 3, 7, 6], [0.0, 1.0, 0.0]),
    ([0, 1, 3, 2], [0.0, 0.0, -1.0]),
    ([4, 5, 7, 6], [0.0, 0.0, 1.0]),
];

/// How many cases: 8 corner bits and 4 bits for the vertical faces `u = 0`, `u = 1`, `w = 0`,
/// `w = 1` (bit `8 + f` set: connect the inside corners of face `f` if it is ambiguous).
pub(crate) const CASES: usize = 1 << 12;

/// The face-ambiguity bit of vertical face `f` (0..4) in a case index.
pub(crate) const fn connect_bit(f: usize) -> usize {
    1 << (8 + f)
}

/// The surface of one case: triangles over vertex slots, slot `s < 12` the vertex on edge
/// `s`, slot `12 + p` the centroid of `centroids[p]`.
#[derive(Debug, Clone, Default, PartialEq)]
pub(crate) struct CubeCase {
    /// Triangles, oriented outward.
    pub triangles: Vec<[u8; 3]>,
    /// The cycles (edge lists) that are fanned around their centroid.
    pub centroids: Vec<Vec<u8>>,
}

/// The case table, built on first use.
pub(crate) fn cube_case(index: usize) -> &'static CubeCase {
    static TABLE: OnceLock<Vec<CubeCase>> = OnceLock::new();
    &TABLE.get_or_init(|| (0..CASES).map(build_case).collect())[index]
}

/// Whether face `f` of case `index` is ambiguous: two diagonally opposite inside corners.
pub(crate) fn is_ambiguous(index: usize, f: usize) -> bool {
    let inside = |c: u8| index >> c & 1 == 1;
    let [a, b, c, d] = FACES[f].0;
    inside(a) == inside(c) && inside(b) == inside(d) && inside(a) != inside(b)
}

fn corner_position(c: u8) -> [f64; 3] {
    [f64::from(c & 1), f64::from(c >> 1 & 1), f64::from(c >> 2 & 1)]
}

fn edge_of(a: u8, b: u8) -> u8 {
    EDGE_CORNERS.iter().position(|&(p, q)| (p, q) == (a.min(b), a.max(b))).expect("an edge") as u8
}

fn midpoint(e: u8) -> [f64; 3] {
    let (a, b) = EDGE_CORNERS[e as usize];
    let (p, q) = (corner_position(a), corner_position(b));
    [0, 1, 2].map(|k| 0.5 * (p[k] + q[k]))
}

/// The faces containing edge `e`, as a bit set.
fn faces_of_edge(e: u8) -> u8 {
    let (a, b) = EDGE_CORNERS[e as usize];
    (0..6)
        .filter(|&f| FACES[f].0.contains(&a) && FACES[f].0.contains(&b))
        .fold(0, |m, f| m | 1 << f)
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn build_case(index: usize) -> CubeCase {
    let inside = |c: u8| index >> c & 1 == 1;
    // next[e] = the edge the directed segment leaving edge e's vertex goes to.
    let mut next = [u8::MAX; 12];
    for (f, &(corners, normal)) in FACES.iter().enumerate() {
        let side = |k: usize| edge_of(corners[k], corners[(k + 1) % 4]);
        let crossing: Vec<usize> =
            (0..4).filter(|&k| inside(corners[k]) != inside(corners[(k + 1) % 4])).collect();
        // Each segment with a corner on its side that is alone or with corners of its kind.
        let segments: Vec<(u8, u8, u8)> = match crossing.len() {
            0 => Vec::new(),
            2 => {
                let (p, q) = (side(crossing[0]), side(crossing[1]));
                let (mp, mq) = (midpoint(p), midpoint(q));
                let left =
                    |c: u8| dot(normal, cross(sub(mq, mp), sub(corner_position(c), mp))) > 0.0;
                let c = *corners.iter().find(|&&c| left(c)).expect("a corner on each side");
                vec![(p, q, c)]
            }
            4 => {
                let connect = f < 4 && index & connect_bit(f) != 0;
                // Cut off each corner of the kind that is kept apart: the two sides at corner
                // k are k - 1 and k.
                (0..4)
                    .filter(|&k| inside(corners[k]) != connect)
                    .map(|k| (side((k + 3) % 4), side(k), corners[k]))
                    .collect()
            }
            _ => unreachable!("a face has an even number of sign changes"),
        };
        for (p, q, c) in segments {
            let (mp, mq) = (midpoint(p), midpoint(q));
            let left = dot(normal, cross(sub(mq, mp), sub(corner_position(c), mp))) > 0.0;
            // Inside on the right: reverse when the reference corner is inside on the left,
            // or outside on the right.
            let (from, to) = if inside(c) == left { (q, p) } else { (p, q) };
            debug_assert_eq!(next[from as usize], u8::MAX);
            next[from as usize] = to;
        }
    }
    let mut case = CubeCase::default();
    let mut seen = [false; 12];
    for start in 0..12u8 {
        if next[start as usize] == u8::MAX || seen[start as usize] {
            continue;
        }
        let mut cycle = Vec::new();
        let mut e = start;
        while !seen[e as usize] {
            seen[e as usize] = true;
            cycle.push(e);
            e = next[e as usize];
        }
        debug_assert_eq!(e, start);
        triangulate(&cycle, &mut case);
    }
    case
}

/// Appends the triangles of one cycle to `case` (see the module documentation, step 3).
fn triangulate(cycle: &[u8], case: &mut CubeCase) {
    let n = cycle.len();
    if n == 3 {
        case.triangles.push([cycle[0], cycle[1], cycle[2]]);
        return;
    }
    let allowed = |a: usize, b: usize| faces_of_edge(cycle[a]) & faces_of_edge(cycle[b]) == 0;
    let length = |a: usize, b: usize| {
        let d = sub(midpoint(cycle[a]), midpoint(cycle[b]));
        dot(d, d).sqrt()
    };
    // cost[i][j]: the cheapest triangulation of the sub-polygon i..=j closed by chord (i, j);
    // split[i][j]: its apex.
    let mut cost = vec![vec![f64::INFINITY; n]; n];
    let mut split = vec![vec![usize::MAX; n]; n];
    for i in 0..n - 1 {
        cost[i][i + 1] = 0.0;
    }
    for span in 2..n {
        for i in 0..n - span {
            let j = i + span;
            for k in i + 1..j {
                let chord = |a: usize, b: usize| {
                    if b == a + 1 {
                        Some(0.0)
                    } else if allowed(a, b) {
                        Some(length(a, b))
                    } else {
                        None
                    }
                };
                if let (Some(x), Some(y)) = (chord(i, k), chord(k, j)) {
                    let c = cost[i][k] + cost[k][j] + x + y;
                    if c < cost[i][j] {
                        cost[i][j] = c;
                        split[i][j] = k;
                    }
                }
            }
        }
    }
    if cost[0][n - 1].is_finite() {
        let mut stack = vec![(0, n - 1)];
        while let Some((i, j)) = stack.pop() {
            if j > i + 1 {
                let k = split[i][j];
                case.triangles.push([cycle[i], cycle[k], cycle[j]]);
                stack.push((i, k));
                stack.push((k, j));
            }
        }
    } else {
        let centre = 12 + case.centroids.len() as u8;
        for t in 0..n {
            case.triangles.push([centre, cycle[t], cycle[(t + 1) % n]]);
        }
        case.centroids.push(cycle.to_vec());
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn position(slot: u8, case: &CubeCase) -> [f64; 3] {
        if slot < 12 {
            midpoint(slot)
        } else {
            let cycle = &case.centroids[(slot - 12) as usize];
            let mut c = [0.0; 3];
            for &e in cycle {
                let m = midpoint(e);
                (0..3).for_each(|k| c[k] += m[k] / cycle.len() as f64);
            }
            c
        }
    }

    #[test]
    fn a_lone_inside_corner_is_cut_off_facing_away() {
        let case = cube_case(1);
        assert_eq!(case.triangles.len(), 1);
        let [a, b, c] = case.triangles[0].map(|s| position(s, case));
        let n = cross(sub(b, a), sub(c, a));
        assert!(n.iter().all(|&x| x > 0.0), "{n:?}");
    }

    /// Every case: each crossing edge's vertex is used, each directed edge of the triangles
    /// appears once, and the boundary of the patches (directed edges without their reverse)
    /// consists of face segments only, each face's segments matching the face's corners.
    #[test]
    fn every_case_is_a_set_of_oriented_discs_bounded_by_face_segments() {
        let mut centroid_cases = 0;
        for index in 0..CASES {
            let case = cube_case(index);
            centroid_cases += usize::from(!case.centroids.is_empty());
            let inside = |c: u8| index >> c & 1 == 1;
            let crossing: Vec<u8> = (0..12u8)
                .filter(|&e| {
                    let (a, b) = EDGE_CORNERS[e as usize];
                    inside(a) != inside(b)
                })
                .collect();
            let mut directed = std::collections::HashSet::new();
            for t in &case.triangles {
                for k in 0..3 {
                    assert!(directed.insert((t[k], t[(k + 1) % 3])), "case {index:#x}");
                }
            }
            let mut used: Vec<u8> =
                case.triangles.iter().flatten().copied().filter(|&s| s < 12).collect();
            used.sort_unstable();
            used.dedup();
            assert_eq!(used, crossing, "case {index:#x}");
            for &(p, q) in &directed {
                if directed.contains(&(q, p)) {
                    continue;
                }
                assert!(p < 12 && q < 12, "case {index:#x}: a centroid edge on the boundary");
                assert_ne!(faces_of_edge(p) & faces_of_edge(q), 0, "case {index:#x}");
            }
            // A patch's signed area vector points from the inside corners to the outside ones.
            let mut area = [0.0; 3];
            for t in &case.triangles {
                let [a, b, c] = t.map(|s| position(s, case));
                let n = cross(sub(b, a), sub(c, a));
                (0..3).for_each(|k| area[k] += n[k]);
            }
            let (mut ins, mut outs) = ([0.0; 3], [0.0; 3]);
            for c in 0..8u8 {
                let p = corner_position(c);
                let target = if inside(c) { &mut ins } else { &mut outs };
                (0..3).for_each(|k| target[k] += p[k]);
            }
            let ni = (0..8).filter(|&c| inside(c)).count() as f64;
            if ni > 0.0 && ni < 8.0 {
                let towards: [f64; 3] = std::array::from_fn(|k| outs[k] / (8.0 - ni) - ins[k] / ni);
                assert!(dot(area, towards) >= -1e-12, "case {index:#x}: faces inward");
            }
        }
        assert!(centroid_cases < CASES / 8, "{centroid_cases} cases need a centroid");
    }
}
