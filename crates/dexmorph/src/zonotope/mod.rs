//! Zonotopes: Minkowski sums of centred segments, the structuring elements of dexmorph.
//!
//! A zonotope `Z = s_1 (+) ... (+) s_k` is given by its generators `g_k`; segment `k` is
//! `[-g_k, +g_k]` (length `2 |g_k|`), so `Z` is centrally symmetric about the origin. Its
//! support function is `h(n) = sum_k |g_k . n|` (paper section 3.2). Dilating by `Z` is the
//! chain of dilations by its segments, which is what the rest of the crate computes.
//!
//! This module holds the combinatorics (facets, vertices, a closed mesh, the volume), the exact
//! Hausdorff distance to a ball, and the zonotopes that approximate a ball (paper section 6).
//!
//! Every facet of a 3D zonotope is parallel to the plane of two generators. The facets are
//! enumerated plane by plane: for the plane with unit normal `n`, the generators parallel to
//! it span the facet's zonogon, and the others shift it to the centre
//! `sum_k sign(g_k . n) g_k`. A vertex is named by its sign vector (the sign with which each
//! generator enters), which welds the mesh without any tolerance.

pub mod shape;

use std::collections::{HashMap, HashSet};
use std::f64::consts::PI;
use std::fmt;

use crate::error::{Error, Result};
use crate::geometry::{cross, dot, norm, Vec3};
use crate::mesh::MeshBuffer;

/// Two generators whose directions make an angle with sine at most this are parallel: their
/// segments are merged into one zone (the sum of two parallel centred segments is one). This
/// moves the set by at most `1e-6` times the shorter length, and keeps the facet normals of
/// the remaining pairs accurate to about `1e-10`, well within [`COPLANAR_TOL`].
const PARALLEL_TOL: f64 = 1e-6;

/// A zone whose direction makes an angle with sine at most this with a facet's plane is
/// parallel to that facet: it contributes a pair of edges to the facet's zonogon.
const COPLANAR_TOL: f64 = 1e-9;

/// The most generators [`Zonotope::ball`] will use.
pub const MAX_BALL_GENERATORS: usize = 200;

/// The fewest generators of the spread candidates of [`Zonotope::ball`], one more than the
/// largest lattice candidate.
pub const FIRST_SPREAD: usize = 40;

/// How a zonotope approximating the ball `B_r` is scaled.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Fit {
    /// `Z` within `B_r`: the farthest vertex is at distance `r`. A dilation by `Z`
    /// under-approximates the dilation by the ball, an erosion over-approximates the erosion.
    Inside,
    /// `B_r` within `Z`: the nearest facet is at distance `r`. A dilation by `Z`
    /// over-approximates the dilation by the ball, an erosion under-approximates the erosion.
    Outside,
    /// The scale that minimizes the Hausdorff distance `d_H(Z, B_r)`: the vertices stick out
    /// of the ball by as much as the facets sink into it.
    Best,
}

impl Fit {
    /// The factor that scales a shape of circumradius `rv` and inradius `rf > 0` to this fit of
    /// `B_r`: `r / rv`, `r / rf`, or the `s` with `s rv - r = r - s rf`, `2 r / (rv + rf)`.
    fn scale(self, r: f64, rv: f64, rf: f64) -> f64 {
        match self {
            Fit::Inside => r / rv,
            Fit::Outside => r / rf,
            Fit::Best => 2.0 * r / (rv + rf),
        }
    }

    /// `d_H(Z, B_1)` once a shape of circumradius `rv` and inradius `rf` is scaled to this fit
    /// of the unit ball. All three are increasing functions of `rv / rf`.
    fn relative_error(self, rv: f64, rf: f64) -> f64 {
        match self {
            Fit::Inside => 1.0 - rf / rv,
            Fit::Outside => rv / rf - 1.0,
            Fit::Best => (rv - rf) / (rv + rf),
        }
    }
}

impl fmt::Display for Fit {
    /// `inside`, `outside` or `best` ([`Fit::as_str`]).
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.pad(self.as_str())
    }
}

/// One facet of a zonotope: a convex, centrally symmetric polygon (a zonogon).
#[derive(Debug, Clone, PartialEq)]
pub struct Facet {
    /// Unit outward normal.
    pub normal: Vec3,
    /// Distance of the facet's plane from the origin: `h(normal)`.
    pub offset: f64,
    /// Corners, counter-clockwise seen from outside (from the side `normal` points to). A
    /// facet parallel to `m` (merged) generators has `2 m` corners.
    pub vertices: Vec<Vec3>,
}

/// A zonotope: the Minkowski sum of the centred segments `[-g_k, +g_k]`; see the module
/// documentation.
///
/// Generators are kept as given. For the combinatorics, generators that are parallel (the sine
/// of their angle at most `1e-6`) are merged into one *zone* whose half-length is the sum of
/// theirs, which describes the same set (to `1e-6` relative); generators whose angle with a
/// facet's plane has sine at most `1e-9` are treated as lying in it. The cost of
/// [`Zonotope::facets`], [`Zonotope::vertices`], [`Zonotope::mesh`] and of the radii is
/// `O(z^3)` for `z` zones; a zonotope with `z` zones in general position has `z (z - 1)`
/// facets and `z (z - 1) + 2` vertices.
///
/// A zonotope whose generators are all coplanar is *flat* (a zonogon, no volume), and one whose
/// generators are all parallel is a segment. Both are valid values: nothing panics on them, and
/// each method documents what it returns for them.
#[derive(Debug, Clone, PartialEq)]
pub struct Zonotope {
    generators: Vec<Vec3>,
    zones: Vec<Vec3>,
}

fn scale(a: Vec3, s: f64) -> Vec3 {
    a.map(|c| c * s)
}

fn add(a: Vec3, b: Vec3) -> Vec3 {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

fn unit(a: Vec3) -> Vec3 {
    scale(a, 1.0 / norm(a))
}

/// Merges parallel generators: each zone is the sum of the generators parallel to the one that
/// opened it, all turned to point its way.
fn merge_parallel(generators: &[Vec3]) -> Vec<Vec3> {
    let mut dirs: Vec<Vec3> = Vec::new();
    let mut zones: Vec<Vec3> = Vec::new();
    for &g in generators {
        let u = unit(g);
        match dirs.iter().position(|&d| norm(cross(d, u)) <= PARALLEL_TOL) {
            Some(z) => {
                let s = if dot(dirs[z], u) >= 0.0 { 1.0 } else { -1.0 };
                zones[z] = add(zones[z], scale(g, s));
            }
            None => {
                dirs.push(u);
                zones.push(g);
            }
        }
    }
    zones
}

/// One facet as [`Zonotope::walk_facets`] produces it: plane, corners and, when asked for, per
/// corner the sign vector that names the vertex (bit `k` set when zone `k` enters with `+`).
struct FacetWalk<'a> {
    normal: Vec3,
    offset: f64,
    vertices: &'a [Vec3],
    keys: &'a [Vec<u64>],
}

impl Zonotope {
    /// A zonotope from its generators (segment `k` is `[-g_k, +g_k]`).
    ///
    /// Fails when the list is empty, or a generator is zero, has a non-finite coordinate, or
    /// has a length that over- or underflows `f64`.
    pub fn from_generators(generators: Vec<Vec3>) -> Result<Zonotope> {
        if generators.is_empty() {
            return Err(Error::InvalidParameter("a zonotope needs at least one generator".into()));
        }
        for (i, g) in generators.iter().enumerate() {
            if g.iter().any(|c| !c.is_finite()) {
                return Err(Error::InvalidParameter(format!(
                    "generator {i} has a non-finite coordinate"
                )));
            }
            if g.iter().all(|&c| c == 0.0) {
                return Err(Error::InvalidParameter(format!("generator {i} is zero")));
            }
            let l = norm(*g);
            if !(l.is_finite() && l > 0.0 && unit(*g).iter().all(|c| c.is_finite())) {
                return Err(Error::InvalidParameter(format!(
                    "generator {i} has a length out of range ({g:?})"
                )));
            }
        }
        let zones = merge_parallel(&generators);
        Ok(Zonotope { generators, zones })
    }

    /// The tool of a text spec `g:X,Y,Z;X,Y,Z;...` (as `dexmorph offset --shape` and the
    /// Python `shape=` take it): one generator per `;`-separated triple, spaces and empty
    /// items ignored, then [`Zonotope::from_generators`].
    ///
    /// Fails when the spec does not start with `g:`, or an item is not three numbers.
    pub fn parse_tool(spec: &str) -> Result<Zonotope> {
        let body = spec.strip_prefix("g:").ok_or_else(|| {
            Error::InvalidParameter(format!("tool '{spec}' must start with g: (g:X,Y,Z;...)"))
        })?;
        let generators = body
            .split(';')
            .filter(|g| !g.trim().is_empty())
            .map(|g| {
                let c: Option<Vec<f64>> =
                    g.split(',').map(|x| x.trim().parse::<f64>().ok()).collect();
                match c.as_deref() {
                    Some(&[x, y, z]) => Ok([x, y, z]),
                    _ => Err(Error::InvalidParameter(format!("generator '{g}' is not X,Y,Z"))),
                }
            })
            .collect::<Result<Vec<Vec3>>>()?;
        Zonotope::from_generators(generators)
    }

    /// The cube: 3 generators along the axes (paper Figure 7a), scaled to `fit` the ball
    /// `B_r` (`r` positive and finite). Circumradius over inradius: `sqrt 3`; with
    /// [`Fit::Inside`], `d_H = (1 - sqrt(1/3)) r`.
    pub fn cube(r: f64, fit: Fit) -> Result<Zonotope> {
        family(&AXES, r, fit)
    }

    /// The rhombic dodecahedron: 4 generators along the body diagonals `(+-1, +-1, 1)`, scaled
    /// to `fit` the ball `B_r`. Circumradius over inradius: `sqrt 2`; with [`Fit::Inside`],
    /// `d_H = (1 - sqrt(1/2)) r`, with [`Fit::Best`], `(3 - 2 sqrt 2) r`.
    pub fn rhombic_dodecahedron(r: f64, fit: Fit) -> Result<Zonotope> {
        family(&BODY_DIAGONALS, r, fit)
    }

    /// The truncated octahedron: 6 generators along the face diagonals `(1, +-1, 0)`,
    /// `(1, 0, +-1)`, `(0, 1, +-1)` (paper Figure 7b), scaled to `fit` the ball `B_r`.
    /// Circumradius over inradius: `sqrt(5/3)`; with [`Fit::Inside`],
    /// `d_H = (1 - sqrt(3/5)) r`.
    pub fn truncated_octahedron(r: f64, fit: Fit) -> Result<Zonotope> {
        family(&FACE_DIAGONALS, r, fit)
    }

    /// The truncated cuboctahedron: 9 generators, the 3 axes and the 6 face diagonals, all of
    /// one length so that all edges are equal (the Archimedean solid; paper Figure 7c), scaled
    /// to `fit` the ball `B_r`. With edge 2 its vertices are the permutations of
    /// `(+-1, +-(1 + sqrt 2), +-(1 + 2 sqrt 2))`; with [`Fit::Inside`],
    /// `d_H = (1 - (1 + 2 sqrt 2) / sqrt(13 + 6 sqrt 2)) r`.
    pub fn truncated_cuboctahedron(r: f64, fit: Fit) -> Result<Zonotope> {
        family(&axes_and_face_diagonals(1.0), r, fit)
    }

    /// A zonotope within `tolerance` of the ball `B_r` (Hausdorff distance), with few
    /// generators, scaled by `fit`.
    ///
    /// Any zonotope within `eps r` of `B_r` in `R^3` has at least `c eps^(-2 + 6/5)`
    /// generators (Bourgain and Lindenstrauss, "Approximating the ball by a Minkowski sum of
    /// segments with equal length", Discrete Comput. Geom. 1993, the paper's reference 5; the
    /// bound is `eps^(-2 + 6/(n + 2))` in `R^n`). Guibas, Nguyen and Zhang ("Zonotopes as
    /// bounding volumes", SODA 2003, reference 6) fit a zonotope with few generators to given
    /// points. This function does not fit: it tries candidate shapes in increasing generator
    /// count and keeps the first whose exact distance ([`Zonotope::hausdorff_to_ball`]) after
    /// the fit scaling meets the tolerance. The candidates:
    ///
    /// - first, zonotopes of lattice directions: integer vectors with components of at most 2
    ///   (the axes, face and body diagonals, and the classes of `(1, 2, 0)`, `(1, 1, 2)` and
    ///   `(1, 2, 2)`), with 3 (the cube), 4 (the rhombic dodecahedron), 9, 13, 21, 31 and 39
    ///   generators, the lengths of each class chosen to minimize `d_H` (best fit: `0.268 r`,
    ///   `0.172 r`, `0.0762 r`, `0.0446 r`, `0.0247 r`, `0.0192 r`, `0.0137 r`). On a dexel
    ///   grid whose lattice has the axes of `x, y, z`, every one of these generators is a
    ///   column step of the lattice (`offset::lattice_segment`): the dexel path runs them
    ///   without resampling, so a ball opening stays inside its operand and is idempotent on
    ///   the lattice, like the families;
    /// - then, for the tolerances these cannot meet, from [`FIRST_SPREAD`] to
    ///   [`MAX_BALL_GENERATORS`] in steps of about 6 %: equal generators along directions
    ///   spread over the projective plane, a golden-angle spiral of equal-area heights on the
    ///   upper hemisphere relaxed by 30 steps of Coulomb repulsion between the antipodally
    ///   symmetric points `{u_k, -u_k}`. With `k` generators and [`Fit::Best`] these reach
    ///   `d_H` between `0.34 r / k` and `0.6 r / k` (lower for larger `k`), about twice that
    ///   with the one-sided fits. They are off the lattice, so the dexel path resamples for
    ///   each of them.
    ///
    /// Generators needed (`d_H / r` = 0.2, 0.1, 0.05, 0.02, 0.01; the `ball_report` test
    /// prints them): inside 9, 13, 21, 48, 92; outside 9, 13, 31, 51, 92; best 4, 9, 13, 31, 48.
    /// The densest candidate (200) reaches `1.7e-3 r` best and `3.5e-3 r` inside or outside.
    /// Trying every candidate takes about half a second in an optimized build; an easy
    /// tolerance takes a few milliseconds.
    ///
    /// [`Zonotope::ball_with_construction`] also says which candidate was taken.
    ///
    /// `r` must be positive and finite (a radius of 0 is the identity, for callers to handle),
    /// and `tolerance` too. Fails when no candidate is close enough; the message gives the
    /// best distance that is achievable with the most generators.
    pub fn ball(r: f64, tolerance: f64, fit: Fit) -> Result<Zonotope> {
        Ok(Self::ball_with_construction(r, tolerance, fit)?.0)
    }

    /// [`Zonotope::ball`], together with a one-line description of the construction taken
    /// (for instance `"rhombic dodecahedron (4 body diagonals)"`).
    pub fn ball_with_construction(r: f64, tolerance: f64, fit: Fit) -> Result<(Zonotope, String)> {
        check_radius(r)?;
        if !(tolerance > 0.0 && tolerance.is_finite()) {
            return Err(Error::InvalidParameter(format!(
                "ball tolerance {tolerance} must be positive and finite"
            )));
        }
        let want = tolerance / r;
        let mut best: Option<(f64, usize)> = None;
        for (name, generators) in ball_candidates() {
            let z = Zonotope::from_generators(generators)?;
            let (rv, rf) = z.radii();
            let e = fit.relative_error(rv, rf);
            if best.is_none_or(|b| e < b.0) {
                best = Some((e, z.generators.len()));
            }
            if e <= want {
                let z = z.scaled(fit.scale(r, rv, rf));
                if z.hausdorff_to_ball(r) <= tolerance {
                    return Ok((z, name));
                }
            }
        }
        let (e, k) = best.unwrap_or((f64::INFINITY, 0));
        Err(Error::InvalidParameter(format!(
            "ball tolerance {tolerance} is too small for radius {r}: with at most \
             {MAX_BALL_GENERATORS} generators, the {fit} fit reaches {:.3e} at best \
             ({k} generators)",
            e * r
        )))
    }

    /// The generators, as given.
    pub fn generators(&self) -> &[Vec3] {
        &self.generators
    }

    /// The support function `h(n) = sum_k |g_k . n|`, the largest `z . n` over `z` in `Z`. For
    /// a unit `n`, the distance from the origin of the supporting plane with normal `n`.
    pub fn support(&self, n: Vec3) -> f64 {
        self.generators.iter().map(|&g| dot(g, n).abs()).sum()
    }

    /// The Hausdorff distance between `Z` and the ball `B_r` centred at the origin (`r >= 0`):
    /// `max(R_v - r, r - R_f, 0)` with `R_v` = [`Zonotope::max_vertex_norm`] and `R_f` =
    /// [`Zonotope::min_facet_distance`].
    ///
    /// The formula is exact for every convex polytope that contains the origin, hence for
    /// every zonotope (centred at the origin by construction):
    ///
    /// - the farthest point of `Z` from `B_r` is at distance `max(0, max_z |z| - r)`, and the
    ///   convex function `|z|` is largest at a vertex;
    /// - for convex `Z`, the distance of a point `b` to `Z` is `max(0, max_n (b . n - h(n)))`
    ///   over unit `n`, so the farthest point of `B_r` from `Z` is at distance
    ///   `max(0, r - min_n h(n))`; when the origin is in `Z`, `min_n h(n)` is the distance
    ///   from the origin to the boundary of `Z`, which is the smallest facet offset (the
    ///   largest centred ball in `Z` touches a facet, and `h` at that facet's normal is its
    ///   offset).
    ///
    /// For a convex body away from the ball's centre the second step fails (`min_n h` may be
    /// reached at a non-facet direction). A flat zonotope has `R_f = 0`, so its distance is
    /// at least `r`.
    pub fn hausdorff_to_ball(&self, r: f64) -> f64 {
        let (rv, rf) = self.radii();
        (rv - r).max(r - rf).max(0.0)
    }

    /// The circumradius: the largest norm of a vertex, which is also `max h(n)` over unit `n`.
    pub fn max_vertex_norm(&self) -> f64 {
        self.radii().0
    }

    /// The inradius about the origin: the smallest facet offset, which is also `min h(n)` over
    /// unit `n`. Zero for a flat zonotope or a segment.
    pub fn min_facet_distance(&self) -> f64 {
        self.radii().1
    }

    /// The vertices, each once (named by its sign vector, so no tolerance decides which
    /// corners of adjacent facets are one vertex). A segment has its 2 endpoints, a flat
    /// zonotope the corners of its zonogon.
    pub fn vertices(&self) -> Vec<Vec3> {
        if self.zones.len() == 1 {
            return vec![self.zones[0], scale(self.zones[0], -1.0)];
        }
        let mut seen: HashSet<Vec<u64>> = HashSet::new();
        let mut out = Vec::new();
        self.walk_facets(true, true, |f| {
            for (v, k) in f.vertices.iter().zip(f.keys) {
                if seen.insert(k.clone()) {
                    out.push(*v);
                }
            }
        });
        out
    }

    /// The facets, each with its outward unit normal, offset and corners in counter-clockwise
    /// order seen from outside.
    ///
    /// A flat zonotope has two facets, its zonogon seen from either side, with offset 0 (up to
    /// rounding); a segment has none.
    pub fn facets(&self) -> Vec<Facet> {
        let mut out = Vec::new();
        self.walk_facets(true, false, |f| {
            out.push(Facet { normal: f.normal, offset: f.offset, vertices: f.vertices.to_vec() })
        });
        out
    }

    /// A closed, outward-oriented triangulation of the boundary: each facet fanned from its
    /// first corner, vertices welded by sign vector, so every edge is used once in each
    /// direction.
    ///
    /// A flat zonotope gives its two faces (closed, oriented, zero volume); a segment gives an
    /// empty buffer.
    pub fn mesh(&self) -> MeshBuffer {
        let mut index: HashMap<Vec<u64>, u32> = HashMap::new();
        let mut mesh = MeshBuffer::default();
        let mut polygons: Vec<Vec<u32>> = Vec::new();
        self.walk_facets(true, true, |f| {
            let ids = f.vertices.iter().zip(f.keys).map(|(v, k)| {
                *index.entry(k.clone()).or_insert_with(|| {
                    mesh.vertices.push(*v);
                    (mesh.vertices.len() - 1) as u32
                })
            });
            polygons.push(ids.collect());
        });
        if let [front, back] = &mut polygons[..] {
            // Flat: fanned from one corner, the two faces would share their diagonals (each
            // then used four times). The back face is the front reversed, p1 p0 p_(m-1) .. p2,
            // and fanned from p1.
            *back =
                [front[1], front[0]].into_iter().chain(front[2..].iter().rev().copied()).collect();
        }
        for p in &polygons {
            for t in 1..p.len() - 1 {
                mesh.triangles.push([p[0], p[t], p[t + 1]]);
            }
        }
        mesh
    }

    /// `-Z`: every generator negated. A zonotope is centrally symmetric, so this is the same
    /// set; erosion by `Z` is the complement of the dilation of the complement by `-Z`, and
    /// this keeps that step explicit.
    pub fn reflected(&self) -> Zonotope {
        Zonotope {
            generators: self.generators.iter().map(|&g| scale(g, -1.0)).collect(),
            zones: self.zones.iter().map(|&g| scale(g, -1.0)).collect(),
        }
    }

    /// `s Z`: every generator times `s`.
    ///
    /// # Panics
    ///
    /// When `s` is zero or not finite, or a scaled generator leaves the range of `f64`: the
    /// result would not be a zonotope. Scale factors computed from a zonotope's own radii, as
    /// the fits do, never panic.
    pub fn scaled(&self, s: f64) -> Zonotope {
        assert!(s.is_finite() && s != 0.0, "zonotope scale {s} must be finite and non-zero");
        let z = Zonotope {
            generators: self.generators.iter().map(|&g| scale(g, s)).collect(),
            zones: self.zones.iter().map(|&g| scale(g, s)).collect(),
        };
        assert!(
            z.generators.iter().all(|&g| norm(g) > 0.0 && norm(g).is_finite()),
            "zonotope scaled by {s} leaves the range of f64"
        );
        z
    }

    /// The volume, in closed form: the sum over triples `i < j < k` of
    /// `|det(2 g_i, 2 g_j, 2 g_k)|` (a zonotope tiles into one parallelepiped per triple of
    /// generators; Shephard 1974). Zero when flat.
    pub fn volume(&self) -> f64 {
        let g = &self.zones;
        let mut v = 0.0;
        for i in 0..g.len() {
            for j in i + 1..g.len() {
                let c = cross(g[i], g[j]);
                for &gk in &g[j + 1..] {
                    v += dot(c, gk).abs();
                }
            }
        }
        8.0 * v
    }

    /// `(circumradius, inradius)` from one walk over the facets (the facet with normal `-n`
    /// mirrors the one with `n`, so only one of each pair is visited).
    fn radii(&self) -> (f64, f64) {
        if self.zones.len() == 1 {
            return (norm(self.zones[0]), 0.0);
        }
        let (mut rv2, mut rf, mut planes) = (0f64, f64::INFINITY, 0usize);
        self.walk_facets(false, false, |f| {
            planes += 1;
            rf = rf.min(f.offset);
            for &v in f.vertices {
                rv2 = rv2.max(dot(v, v));
            }
        });
        // A single facet plane is the plane of a flat zonotope.
        (rv2.sqrt(), if planes == 1 { 0.0 } else { rf })
    }

    /// Calls `visit` on every facet, or with `both_sides == false` on one facet of each
    /// opposite pair; with `keys`, the corners carry their sign vectors. A facet plane is
    /// spanned by a pair of zones and produced once, by the two lowest zones parallel to it.
    fn walk_facets(&self, both_sides: bool, keys: bool, mut visit: impl FnMut(&FacetWalk)) {
        let z = &self.zones;
        let m = z.len();
        if m < 2 {
            return;
        }
        let u: Vec<Vec3> = z.iter().map(|&g| unit(g)).collect();
        let words = if keys { m.div_ceil(64) } else { 0 };
        let mut d = vec![0.0; m];
        let mut coplanar: Vec<usize> = Vec::with_capacity(m);
        let mut order: Vec<(f64, usize, f64)> = Vec::with_capacity(m);
        let mut vertices: Vec<Vec3> = Vec::with_capacity(2 * m);
        let mut key_list: Vec<Vec<u64>> = Vec::new();
        for i in 0..m {
            'pairs: for j in i + 1..m {
                let n = unit(cross(u[i], u[j]));
                coplanar.clear();
                for k in 0..m {
                    d[k] = dot(u[k], n);
                    if k == i || k == j || d[k].abs() <= COPLANAR_TOL {
                        if k < j && k != i {
                            // A lower pair spans this plane and produces it.
                            continue 'pairs;
                        }
                        coplanar.push(k);
                    }
                }
                let offset: f64 = (0..m).map(|k| norm(z[k]) * d[k].abs()).sum();
                let sides: &[f64] = if both_sides { &[1.0, -1.0] } else { &[1.0] };
                for &side in sides {
                    let n = scale(n, side);
                    // The centre: every zone off the plane enters with the sign that pushes it
                    // along n. (`coplanar` is sorted, so membership is a merge walk.)
                    let mut centre = [0.0; 3];
                    let mut key = vec![0u64; words];
                    let mut c = 0;
                    for k in 0..m {
                        if c < coplanar.len() && coplanar[c] == k {
                            c += 1;
                        } else if side * d[k] > 0.0 {
                            centre = add(centre, z[k]);
                            if keys {
                                key[k / 64] |= 1 << (k % 64);
                            }
                        } else {
                            centre = add(centre, scale(z[k], -1.0));
                        }
                    }
                    // The zonogon: in-plane zones turned to angles in [0, pi) about n, measured
                    // from the first one, and sorted; its edges are 2 g in that order, then -2 g.
                    let a = unit(add(u[i], scale(n, -dot(u[i], n))));
                    let b = cross(n, a);
                    order.clear();
                    for &k in &coplanar {
                        let th = dot(z[k], b).atan2(dot(z[k], a));
                        order.push(match th {
                            _ if k == i => (0.0, k, 1.0),
                            th if th < 0.0 => (th + PI, k, -1.0),
                            th if th >= PI => (th - PI, k, -1.0),
                            th => (th, k, 1.0),
                        });
                    }
                    order.sort_by(|p, q| p.0.total_cmp(&q.0));
                    // The first corner: every in-plane zone enters turned back (-o).
                    let mut v = centre;
                    for &(_, k, o) in &order {
                        v = add(v, scale(z[k], -o));
                        if keys && o < 0.0 {
                            key[k / 64] |= 1 << (k % 64);
                        }
                    }
                    vertices.clear();
                    key_list.clear();
                    let q = order.len();
                    for e in 0..2 * q {
                        vertices.push(v);
                        if keys {
                            key_list.push(key.clone());
                        }
                        let (_, k, o) = order[e % q];
                        v = add(v, scale(z[k], if e < q { 2.0 * o } else { -2.0 * o }));
                        if keys {
                            key[k / 64] ^= 1 << (k % 64);
                        }
                    }
                    visit(&FacetWalk { normal: n, offset, vertices: &vertices, keys: &key_list });
                }
            }
        }
    }
}

const AXES: [Vec3; 3] = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];

const BODY_DIAGONALS: [Vec3; 4] =
    [[1.0, 1.0, 1.0], [1.0, -1.0, 1.0], [-1.0, 1.0, 1.0], [-1.0, -1.0, 1.0]];

const FACE_DIAGONALS: [Vec3; 6] = [
    [1.0, 1.0, 0.0],
    [1.0, -1.0, 0.0],
    [1.0, 0.0, 1.0],
    [1.0, 0.0, -1.0],
    [0.0, 1.0, 1.0],
    [0.0, 1.0, -1.0],
];

/// A class of integer directions (every permutation and sign change of the seed) and the
/// length of its unit directions.
type DirectionClass = ([i32; 3], f64);

/// The lattice candidates of [`Zonotope::ball`], in increasing generator count: classes of
/// integer directions (every permutation and sign change of a seed, one per antipodal pair),
/// each with the length of its unit directions relative to the first class. The lengths
/// minimize `d_H` after the best fit: `2 cos 15 deg = (sqrt 6 + sqrt 2) / 2` for the 9 (a
/// numerical search lands on it to 1e-15), a pattern search for the 13, and for the larger
/// sets a linear program over the support function (the lengths enter it linearly; its
/// least value over the sphere is at the facet normals, its largest at the vertices, which
/// the program adds as it goes).
const LATTICE_BALLS: [(&str, &[DirectionClass]); 7] = [
    ("cube (3 axes)", &[([1, 0, 0], 1.0)]),
    ("rhombic dodecahedron (4 body diagonals)", &[([1, 1, 1], 1.0)]),
    (
        "axes + face diagonals, lengths 1 : 2 cos 15 deg (9)",
        &[([1, 0, 0], 1.0), ([1, 1, 0], 1.931_851_652_578_136_6)],
    ),
    (
        "axes + body + face diagonals, lengths 1 : 0.913 : 1.186 (13)",
        &[
            ([1, 0, 0], 1.0),
            ([1, 1, 1], 0.913_251_717_628_008_9),
            ([1, 1, 0], 1.186_184_747_607_331),
        ],
    ),
    (
        "axes + face diagonals + (1,1,2) directions (21)",
        &[
            ([1, 0, 0], 1.0),
            ([1, 1, 0], 0.399_029_113_836_528_2),
            ([1, 1, 2], 0.841_568_246_242_033_7),
        ],
    ),
    (
        "axes + body diagonals + (1,2,0) and (1,2,2) directions (31)",
        &[
            ([1, 0, 0], 1.0),
            ([1, 1, 1], 2.261_757_498_923_839),
            ([1, 2, 0], 2.236_068_147_439_169),
            ([1, 2, 2], 1.016_504_310_701_161_5),
        ],
    ),
    (
        "axes + (1,2,0), (1,1,2) and (1,2,2) directions (39)",
        &[
            ([1, 0, 0], 1.0),
            ([1, 2, 0], 3.090_720_162_231_682),
            ([1, 1, 2], 2.058_395_741_136_215_5),
            ([1, 2, 2], 1.250_250_640_838_043_2),
        ],
    ),
];

/// The unit generators of a lattice candidate: each class's directions at its length.
fn lattice_ball(classes: &[DirectionClass]) -> Vec<Vec3> {
    let mut out = Vec::new();
    for &(seed, length) in classes {
        let mut directions: Vec<[i32; 3]> = Vec::new();
        for [a, b, c] in [[0, 1, 2], [0, 2, 1], [1, 0, 2], [1, 2, 0], [2, 0, 1], [2, 1, 0]] {
            for signs in 0..8 {
                let sign = |k: usize| if signs >> k & 1 == 1 { -1 } else { 1 };
                let d = [sign(0) * seed[a], sign(1) * seed[b], sign(2) * seed[c]];
                // One of each antipodal pair: the first nonzero component positive.
                let first = d.iter().copied().find(|&x| x != 0).unwrap_or(0);
                if first > 0 && !directions.contains(&d) {
                    directions.push(d);
                }
            }
        }
        out.extend(directions.iter().map(|d| scale(unit(d.map(f64::from)), length)));
    }
    out
}

/// Unit axes and face diagonals of length `t`.
fn axes_and_face_diagonals(t: f64) -> Vec<Vec3> {
    AXES.iter().copied().chain(FACE_DIAGONALS.iter().map(|&d| scale(unit(d), t))).collect()
}

fn check_radius(r: f64) -> Result<()> {
    if r > 0.0 && r.is_finite() {
        Ok(())
    } else {
        Err(Error::InvalidParameter(format!("ball radius {r} must be positive and finite")))
    }
}

/// A fixed shape scaled to `fit` the ball `B_r`.
fn family(generators: &[Vec3], r: f64, fit: Fit) -> Result<Zonotope> {
    check_radius(r)?;
    let z = Zonotope::from_generators(generators.to_vec())?;
    let (rv, rf) = z.radii();
    Ok(z.scaled(fit.scale(r, rv, rf)))
}

/// The candidates of [`Zonotope::ball`], unscaled, in increasing generator count, built
/// lazily (the spread sets cost `O(k^2)` per relaxation step).
fn ball_candidates() -> impl Iterator<Item = (String, Vec<Vec3>)> {
    let lattice =
        LATTICE_BALLS.iter().map(|&(name, classes)| (name.to_string(), lattice_ball(classes)));
    let spread = std::iter::successors(Some(FIRST_SPREAD), |&k| {
        (k < MAX_BALL_GENERATORS).then(|| (k + (k / 16).max(1)).min(MAX_BALL_GENERATORS))
    })
    .map(|k| (format!("{k} equal generators, spiral relaxed by repulsion"), spread_directions(k)));
    lattice.chain(spread)
}

/// The Hausdorff distance between the zonotopes with generators `a` and `b` (both centred at
/// the origin), exactly up to rounding.
///
/// For convex bodies it is the largest `|h_A(n) - h_B(n)|` over unit directions `n`. That
/// difference is linear on each cell of the arrangement of the great circles normal to the
/// generators, with gradient `c = sum_A sign(g . n) g - sum_B sign(g . n) g`, so its largest
/// absolute value lies at a vertex of the arrangement (`+-(x cross y)` for two generators), at
/// `+-c / |c|` inside a cell, or at the normalized projection of `c` onto a great circle along
/// one of its arcs (where the gradients of the two cells beside the arc project alike). Every
/// cell borders an arc, so evaluating the difference at those candidates, for the cells on
/// both sides of each arc's midpoint, finds the maximum.
pub fn hausdorff_between(a: &[Vec3], b: &[Vec3]) -> f64 {
    let gens: Vec<(Vec3, f64)> = a
        .iter()
        .map(|&g| (g, 1.0))
        .chain(b.iter().map(|&g| (g, -1.0)))
        .filter(|(g, _)| norm(*g) > 0.0)
        .collect();
    let difference = |n: Vec3| gens.iter().map(|&(g, s)| s * dot(g, n).abs()).sum::<f64>();
    let gradient =
        |n: Vec3| gens.iter().fold([0.0; 3], |c, &(g, s)| add(c, scale(g, s * dot(g, n).signum())));
    let mut best = 0.0f64;
    let mut consider = |n: Vec3| {
        let l = norm(n);
        if l > 0.0 {
            best = best.max(difference(scale(n, 1.0 / l)).abs());
        }
    };
    for &(x, _) in &gens {
        let ux = unit(x);
        let p = unit(cross(ux, if ux[0].abs() < 0.9 { [1.0, 0.0, 0.0] } else { [0.0, 1.0, 0.0] }));
        let q = cross(ux, p);
        let mut angles: Vec<f64> = Vec::new();
        for &(y, _) in &gens {
            let w = cross(ux, unit(y));
            if norm(w) > PARALLEL_TOL {
                consider(w);
                let t = dot(w, q).atan2(dot(w, p));
                angles.extend([t, t + PI]);
            }
        }
        angles.sort_by(f64::total_cmp);
        if angles.is_empty() {
            angles.push(0.0);
        }
        for (i, &t) in angles.iter().enumerate() {
            let next = angles.get(i + 1).copied().unwrap_or(angles[0] + 2.0 * PI);
            let m = 0.5 * (t + next);
            let mid = add(scale(p, m.cos()), scale(q, m.sin()));
            for side in [1e-7, -1e-7] {
                let c = gradient(add(mid, scale(ux, side)));
                consider(c);
                consider(add(c, scale(ux, -dot(c, ux))));
            }
        }
    }
    best
}

/// `k` well-spread unit directions, one per antipodal pair: a golden-angle spiral on the upper
/// hemisphere at the equal-area heights `(i + 1/2) / k`, then 30 steps of Coulomb repulsion
/// among the `2 k` points `{u_i, -u_i}` (each step moves the points along the tangential force,
/// the largest move a shrinking fraction of the mean spacing).
fn spread_directions(k: usize) -> Vec<Vec3> {
    const STEPS: usize = 30;
    let golden = PI * (3.0 - 5f64.sqrt());
    let mut u: Vec<Vec3> = (0..k)
        .map(|i| {
            let z = (i as f64 + 0.5) / k as f64;
            let s = (1.0 - z * z).sqrt();
            let a = golden * i as f64;
            [s * a.cos(), s * a.sin(), z]
        })
        .collect();
    let spacing = (2.0 * PI / k as f64).sqrt();
    let mut force = vec![[0.0; 3]; k];
    for step in 0..STEPS {
        let eta = 0.3 * spacing * (1.0 - step as f64 / STEPS as f64).max(0.02);
        force.iter_mut().for_each(|f| *f = [0.0; 3]);
        for a in 0..k {
            for b in a + 1..k {
                // Point a is pushed by b and by -b; b is pushed by a and by -a.
                let near = add(u[a], scale(u[b], -1.0));
                let far = add(u[a], u[b]);
                let pn = scale(near, dot(near, near).powf(-1.5));
                let pf = scale(far, dot(far, far).powf(-1.5));
                force[a] = add(force[a], add(pn, pf));
                force[b] = add(force[b], add(scale(pn, -1.0), pf));
            }
        }
        for (f, &p) in force.iter_mut().zip(&u) {
            *f = add(*f, scale(p, -dot(*f, p)));
        }
        let largest = force.iter().map(|&f| norm(f)).fold(0.0, f64::max);
        if !(largest > 0.0 && largest.is_finite()) {
            break;
        }
        for (p, &f) in u.iter_mut().zip(&force) {
            *p = unit(add(*p, scale(f, eta / largest)));
        }
    }
    u
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Aabb;
    use crate::grid::frame::{Axis, Frame};
    use crate::mesh::mesh_topology::MeshInfo;
    use crate::mesh::primitives::icosphere;
    use crate::mesh::Mesh;
    use crate::offset::lattice_segment::LatticeStep;

    /// One unit direction per antipodal pair of the icosahedron's `fold`-fold rotation axes
    /// (`fold` 5: its 6 vertex directions; 3: the 10 vertex directions of the dual dodecahedron).
    fn icosahedral_axes(fold: u32) -> Vec<Vec3> {
        let t = (1.0 + 5f64.sqrt()) / 2.0;
        let seeds: &[Vec3] = if fold == 5 {
            &[[0.0, 1.0, t], [0.0, -1.0, t]]
        } else {
            &[
                [1.0, 1.0, 1.0],
                [1.0, -1.0, 1.0],
                [-1.0, 1.0, 1.0],
                [-1.0, -1.0, 1.0],
                [0.0, 1.0 / t, t],
                [0.0, -1.0 / t, t],
            ]
        };
        let cyclic = |p: Vec3| [p, [p[1], p[2], p[0]], [p[2], p[0], p[1]]];
        let mut out: Vec<Vec3> = Vec::new();
        for p in seeds.iter().flat_map(|&p| cyclic(p)) {
            let u = unit(p);
            if !out.iter().any(|&d| norm(cross(d, u)) <= PARALLEL_TOL) {
                out.push(u);
            }
        }
        out
    }

    #[test]
    fn tools_parse_as_the_command_line_spells_them() {
        let z = Zonotope::parse_tool("g:1,0,0; 0 ,0,2;").unwrap();
        assert_eq!(z.generators(), &[[1.0, 0.0, 0.0], [0.0, 0.0, 2.0]]);
        for (text, needle) in [
            ("1,0,0", "must start with g:"),
            ("g:1,0", "generator '1,0' is not X,Y,Z"),
            ("g:1,0,x", "is not X,Y,Z"),
            ("g:", "at least one generator"),
            ("g:0,0,0", "generator 0 is zero"),
        ] {
            let err = Zonotope::parse_tool(text).unwrap_err();
            assert!(matches!(&err, Error::InvalidParameter(m) if m.contains(needle)), "{err}");
        }
    }

    /// A small deterministic generator of uniform numbers in [0, 1) (SplitMix64).
    struct Rng(u64);

    impl Rng {
        fn next(&mut self) -> f64 {
            self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
            let mut x = self.0;
            x = (x ^ (x >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
            x = (x ^ (x >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
            ((x ^ (x >> 31)) >> 11) as f64 / (1u64 << 53) as f64
        }

        fn direction(&mut self) -> Vec3 {
            loop {
                let p = [0, 1, 2].map(|_| 2.0 * self.next() - 1.0);
                let l = norm(p);
                if l > 1e-3 && l <= 1.0 {
                    return scale(p, 1.0 / l);
                }
            }
        }
    }

    fn close(a: f64, b: f64, tol: f64) -> bool {
        (a - b).abs() <= tol
    }

    fn families(r: f64, fit: Fit) -> Vec<(&'static str, Zonotope)> {
        vec![
            ("cube", Zonotope::cube(r, fit).unwrap()),
            ("rhombic dodecahedron", Zonotope::rhombic_dodecahedron(r, fit).unwrap()),
            ("truncated octahedron", Zonotope::truncated_octahedron(r, fit).unwrap()),
            ("truncated cuboctahedron", Zonotope::truncated_cuboctahedron(r, fit).unwrap()),
        ]
    }

    fn random_zonotope(rng: &mut Rng, k: usize) -> Zonotope {
        let g = (0..k).map(|_| scale(rng.direction(), 0.2 + rng.next())).collect();
        Zonotope::from_generators(g).unwrap()
    }

    #[test]
    fn figure_7_inside_distances() {
        let s2 = 2f64.sqrt();
        for r in [1.0, 2.5, 0.01] {
            let cube = Zonotope::cube(r, Fit::Inside).unwrap();
            let to = Zonotope::truncated_octahedron(r, Fit::Inside).unwrap();
            let tc = Zonotope::truncated_cuboctahedron(r, Fit::Inside).unwrap();
            let paper = [
                1.0 - (1.0f64 / 3.0).sqrt(),
                1.0 - (3.0f64 / 5.0).sqrt(),
                1.0 - (1.0 + 2.0 * s2) / (13.0 + 6.0 * s2).sqrt(),
            ];
            for (z, e) in [cube, to, tc].iter().zip(paper) {
                assert!(close(z.hausdorff_to_ball(r) / r, e, 1e-12), "{r}: {z:?} vs {e}");
                assert!(close(z.max_vertex_norm(), r, 1e-12 * r));
            }
            assert!(close(paper[0], 0.422, 1e-3) && close(paper[1], 0.225, 1e-3));
            assert!(close(paper[2], 0.174, 1e-3));
        }
        // The paper's cube generators: (r / sqrt 3) e_k.
        let g = Zonotope::cube(3.0, Fit::Inside).unwrap();
        for (k, gk) in g.generators().iter().enumerate() {
            for (c, &x) in gk.iter().enumerate() {
                let want = if c == k { 3.0 / 3f64.sqrt() } else { 0.0 };
                assert!(close(x, want, 1e-15));
            }
        }
    }

    #[test]
    fn rhombic_dodecahedron_by_hand() {
        // Generators (+-1, +-1, 1). Vertices sum_k s_k g_k: all signs equal give (0, 0, +-4);
        // two against two give (+-4, 0, 0) and (0, +-4, 0); one against three gives
        // (+-2, +-2, +-2). So R_v = 4 (the six 4-valent vertices; |(2, 2, 2)| = 2 sqrt 3 < 4).
        // The facet of the pair (1, 1, 1), (1, -1, 1) has normal (1, 0, -1) / sqrt 2 and offset
        // h = (0 + 0 + 2 + 2) / sqrt 2 = 2 sqrt 2, and all 12 facets are alike: R_f = 2 sqrt 2.
        // Inside: scale r / 4, d_H = r - 2 sqrt 2 r / 4 = (1 - 1/sqrt 2) r ~ 0.293 r.
        // Outside: scale r / (2 sqrt 2), d_H = 4 r / (2 sqrt 2) - r = (sqrt 2 - 1) r ~ 0.414 r.
        // Best: d_H = (4 - 2 sqrt 2) / (4 + 2 sqrt 2) r = (3 - 2 sqrt 2) r ~ 0.172 r.
        let unit_rd = Zonotope::from_generators(BODY_DIAGONALS.to_vec()).unwrap();
        assert!(close(unit_rd.max_vertex_norm(), 4.0, 1e-14));
        assert!(close(unit_rd.min_facet_distance(), 2.0 * 2f64.sqrt(), 1e-14));
        let s2 = 2f64.sqrt();
        let r = 1.7;
        let cases =
            [(Fit::Inside, 1.0 - 1.0 / s2), (Fit::Outside, s2 - 1.0), (Fit::Best, 3.0 - 2.0 * s2)];
        for (fit, e) in cases {
            let z = Zonotope::rhombic_dodecahedron(r, fit).unwrap();
            assert!(close(z.hausdorff_to_ball(r), e * r, 1e-12), "{fit}");
        }
        let mut v = unit_rd.vertices();
        v.sort_by(|a, b| a.partial_cmp(b).unwrap());
        let mut want: Vec<Vec3> = vec![];
        for k in 0..3 {
            for s in [4.0, -4.0] {
                let mut p = [0.0; 3];
                p[k] = s;
                want.push(p);
            }
        }
        for c in 0..8 {
            want.push([0, 1, 2].map(|k| if c >> k & 1 == 1 { 2.0 } else { -2.0 }));
        }
        want.sort_by(|a, b| a.partial_cmp(b).unwrap());
        assert_eq!(v.len(), 14);
        for (a, b) in v.iter().zip(&want) {
            assert!((0..3).all(|k| close(a[k], b[k], 1e-14)), "{a:?} vs {b:?}");
        }
    }

    #[test]
    fn other_fits_of_the_cube_and_the_best_fit_balances() {
        let s3 = 3f64.sqrt();
        let r = 2.0;
        let out = Zonotope::cube(r, Fit::Outside).unwrap();
        assert!(close(out.hausdorff_to_ball(r), (s3 - 1.0) * r, 1e-12));
        assert!(close(out.min_facet_distance(), r, 1e-12));
        let best = Zonotope::cube(r, Fit::Best).unwrap();
        assert!(close(best.hausdorff_to_ball(r), (2.0 - s3) * r, 1e-12));
        for (name, z) in families(r, Fit::Best) {
            let (rv, rf) = (z.max_vertex_norm(), z.min_facet_distance());
            assert!(close(rv - r, r - rf, 1e-12), "{name}");
            // Best is no worse than either one-sided fit.
            for fit in [Fit::Inside, Fit::Outside] {
                let other = families(r, fit).into_iter().find(|f| f.0 == name).unwrap().1;
                assert!(z.hausdorff_to_ball(r) <= other.hausdorff_to_ball(r) + 1e-12);
            }
        }
    }

    #[test]
    fn counts_of_vertices_and_facets() {
        let want = [(8, 6, vec![(4, 6)]), (14, 12, vec![(4, 12)]), (24, 14, vec![(4, 6), (6, 8)])];
        for ((name, z), (nv, nf, sizes)) in families(1.0, Fit::Inside).into_iter().zip(want) {
            assert_eq!(z.vertices().len(), nv, "{name}");
            let f = z.facets();
            assert_eq!(f.len(), nf, "{name}");
            for (corners, count) in sizes {
                assert_eq!(f.iter().filter(|f| f.vertices.len() == corners).count(), count);
            }
        }
        let tc = Zonotope::truncated_cuboctahedron(1.0, Fit::Inside).unwrap();
        assert_eq!(tc.vertices().len(), 48);
        let f = tc.facets();
        assert_eq!(f.len(), 26);
        for (corners, count) in [(4, 12), (6, 8), (8, 6)] {
            assert_eq!(f.iter().filter(|f| f.vertices.len() == corners).count(), count);
        }
        // The icosahedral candidates: 30 and 90 rhombi.
        for (fold, facets) in [(5, 30), (3, 90)] {
            let z = Zonotope::from_generators(icosahedral_axes(fold)).unwrap();
            let f = z.facets();
            assert_eq!(f.len(), facets);
            assert!(f.iter().all(|f| f.vertices.len() == 4));
            assert_eq!(z.vertices().len(), facets + 2);
        }
        // General position: k (k - 1) facets, k (k - 1) + 2 vertices.
        let mut rng = Rng(7);
        for k in [2, 3, 5, 11] {
            let z = random_zonotope(&mut rng, k);
            if k == 2 {
                assert_eq!((z.facets().len(), z.vertices().len()), (2, 4));
            } else {
                assert_eq!((z.facets().len(), z.vertices().len()), (k * (k - 1), k * (k - 1) + 2));
            }
        }
    }

    /// Volume of `mesh()` by the divergence theorem, after checking it is closed and oriented.
    fn mesh_volume(z: &Zonotope) -> f64 {
        let info = MeshInfo::of(&Mesh::new(z.mesh()).unwrap());
        assert!(info.closed && info.oriented, "{info:?}");
        assert_eq!(info.vertices, z.vertices().len());
        assert_eq!(info.dropped_triangles, 0);
        info.volume.unwrap()
    }

    #[test]
    fn volume_in_closed_form_matches_the_mesh_and_known_solids() {
        let half =
            Zonotope::from_generators(vec![[0.5, 0.0, 0.0], [0.0, 0.5, 0.0], [0.0, 0.0, 0.5]]);
        let half = half.unwrap();
        assert!(close(half.volume(), 1.0, 1e-15));
        // Body diagonals (+-1, +-1, 1): the cube [-2, 2]^3 with a pyramid of height 2 on each
        // face, 64 + 6 * 32/3 = 128.
        let rd = Zonotope::from_generators(BODY_DIAGONALS.to_vec()).unwrap();
        assert!(close(rd.volume(), 128.0, 1e-12));
        // Face diagonals: the truncated octahedron of edge 2 sqrt 2, volume 8 sqrt 2 a^3 = 256.
        let to = Zonotope::from_generators(FACE_DIAGONALS.to_vec()).unwrap();
        assert!(close(to.volume(), 256.0, 1e-12));
        // Unit axes and face diagonals: truncated cuboctahedron of edge 2, (22 + 14 sqrt 2) a^3.
        let tc = Zonotope::from_generators(axes_and_face_diagonals(1.0)).unwrap();
        assert!(close(tc.volume(), 8.0 * (22.0 + 14.0 * 2f64.sqrt()), 1e-11));
        let mut rng = Rng(11);
        let mut shapes = vec![half, rd, to, tc];
        shapes.extend((0..6).map(|i| random_zonotope(&mut rng, 3 + 3 * i)));
        shapes.push(Zonotope::from_generators(icosahedral_axes(3)).unwrap());
        shapes.push(Zonotope::ball(1.0, 0.02, Fit::Best).unwrap());
        for z in &shapes {
            let (v, m) = (z.volume(), mesh_volume(z));
            assert!(m > 0.0 && close(v, m, 1e-11 * v), "{v} vs {m}");
        }
    }

    #[test]
    fn facets_are_planar_ccw_and_supporting() {
        let mut rng = Rng(3);
        let mut shapes: Vec<Zonotope> = families(1.3, Fit::Best).into_iter().map(|f| f.1).collect();
        shapes.push(random_zonotope(&mut rng, 9));
        shapes.push(Zonotope::from_generators(icosahedral_axes(5)).unwrap());
        for z in &shapes {
            let verts = z.vertices();
            let facets = z.facets();
            for f in &facets {
                assert!(close(norm(f.normal), 1.0, 1e-14));
                assert!(close(f.offset, z.support(f.normal), 1e-12));
                for &v in &f.vertices {
                    assert!(close(dot(v, f.normal), f.offset, 1e-12));
                }
                // Counter-clockwise seen from outside: the area vector points along the normal.
                let c = f.vertices.len();
                let area = (0..c)
                    .map(|i| cross(f.vertices[i], f.vertices[(i + 1) % c]))
                    .fold([0.0; 3], add);
                assert!(dot(area, f.normal) > 0.0);
                // Convex: every corner turns left.
                for i in 0..c {
                    let (p, q, s) =
                        (f.vertices[i], f.vertices[(i + 1) % c], f.vertices[(i + 2) % c]);
                    let turn = cross(add(q, scale(p, -1.0)), add(s, scale(q, -1.0)));
                    assert!(dot(turn, f.normal) > 0.0);
                }
                // Supporting: no vertex beyond the plane.
                assert!(verts.iter().all(|&v| dot(v, f.normal) <= f.offset + 1e-12));
            }
            // Euler: V - E + F = 2, with E = (sum of facet corners) / 2.
            let e: usize = facets.iter().map(|f| f.vertices.len()).sum::<usize>() / 2;
            assert_eq!(verts.len() + facets.len(), e + 2);
        }
    }

    #[test]
    fn support_is_the_largest_vertex_projection() {
        let mut rng = Rng(5);
        let mut shapes: Vec<Zonotope> =
            families(1.0, Fit::Outside).into_iter().map(|f| f.1).collect();
        shapes.extend((0..4).map(|i| random_zonotope(&mut rng, 4 + 5 * i)));
        for z in &shapes {
            let v = z.vertices();
            for _ in 0..200 {
                let n = scale(rng.direction(), 0.5 + rng.next());
                let best = v.iter().map(|&p| dot(p, n)).fold(f64::NEG_INFINITY, f64::max);
                assert!(close(z.support(n), best, 1e-12 * (1.0 + best.abs())));
            }
        }
    }

    /// A brute-force bracket of `d_H(Z, B_r)` from `h` on a dense direction set `S` with
    /// covering radius `delta` (every unit vector is within chord `delta` of `S`):
    ///
    /// - `max_S h <= R_v`, and at `s` near the farthest vertex direction
    ///   `n* = v* / |v*|`, `h(s) >= v* . s = R_v (1 - |n* - s|^2 / 2)`, so
    ///   `R_v <= max_S h / (1 - delta^2 / 2)`;
    /// - `min_S h >= R_f`, and `h` is `R_v`-Lipschitz (`h(a) - h(b) <= z_a . (a - b)`), so
    ///   `R_f >= min_S h - R_v delta`.
    ///
    /// Every value of `h` at a unit vector bounds `R_v` from below and `R_f` from above, so
    /// `lower` is a valid lower bound of `d_H` whatever the sampling.
    fn sampled_bracket(z: &Zonotope, r: f64, dirs: &[Vec3], delta: f64) -> (f64, f64) {
        let h: Vec<f64> = dirs.iter().map(|&n| z.support(n)).collect();
        let max_h = h.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let min_h = h.iter().copied().fold(f64::INFINITY, f64::min);
        let lower = (max_h - r).max(r - min_h).max(0.0);
        let rv_up = max_h / (1.0 - delta * delta / 2.0);
        let upper = (rv_up - r).max(r - (min_h - rv_up * delta)).max(0.0);
        (lower, upper)
    }

    /// `d_H(Z, B_r)` by enumeration, for few generators: `R_v` is the largest `|sum s_k g_k|`
    /// over all `2^k` sign vectors (every vertex is one of these points, and they all lie in
    /// `Z`); `R_f` is the smallest `h(n)` over the normals `n` of all generator pairs (every
    /// facet normal is one of them, and `min h` over the sphere is reached at a facet normal).
    /// No merging, coplanarity grouping or zonogon walk is involved.
    fn enumerated_distance(z: &Zonotope, r: f64) -> f64 {
        let g = z.generators();
        let k = g.len();
        assert!(k <= 20);
        let mut rv2 = 0f64;
        for s in 0u32..1 << k {
            let p = (0..k).fold([0.0; 3], |p, i| {
                add(p, scale(g[i], if s >> i & 1 == 1 { 1.0 } else { -1.0 }))
            });
            rv2 = rv2.max(dot(p, p));
        }
        let mut rf = f64::INFINITY;
        for i in 0..k {
            for j in i + 1..k {
                let c = cross(g[i], g[j]);
                if norm(c) > 1e-9 * norm(g[i]) * norm(g[j]) {
                    rf = rf.min(z.support(unit(c)));
                }
            }
        }
        (rv2.sqrt() - r).max(r - rf).max(0.0)
    }

    #[test]
    fn hausdorff_to_ball_against_brute_force() {
        let sphere = icosphere([0.0; 3], 1.0, 6);
        let delta = sphere
            .triangles
            .iter()
            .flat_map(|t| [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])])
            .map(|(a, b)| {
                norm(add(sphere.vertices[a as usize], scale(sphere.vertices[b as usize], -1.0)))
            })
            .fold(0.0, f64::max);
        assert!(delta < 0.025, "{delta}");
        let mut rng = Rng(13);
        let mut cases: Vec<(Zonotope, f64)> = Vec::new();
        for fit in [Fit::Inside, Fit::Outside, Fit::Best] {
            cases.extend(families(1.0, fit).into_iter().map(|f| (f.1, 1.0)));
            cases.push((Zonotope::ball(2.0, 0.1, fit).unwrap(), 2.0));
        }
        for k in [3, 6, 12] {
            let z = random_zonotope(&mut rng, k);
            let r = z.max_vertex_norm() * (0.5 + 0.5 * rng.next());
            cases.push((z, r));
        }
        // A radius far from both radii: the distance is reached on one side only.
        cases.push((Zonotope::cube(1.0, Fit::Inside).unwrap(), 0.2));
        cases.push((Zonotope::cube(1.0, Fit::Inside).unwrap(), 5.0));
        for (z, r) in &cases {
            let exact = z.hausdorff_to_ball(*r);
            let (lower, upper) = sampled_bracket(z, *r, &sphere.vertices, delta);
            assert!(lower <= exact + 1e-12 && exact <= upper + 1e-12, "{lower} {exact} {upper}");
            // The bracket is narrow: at most R_v delta (first order, from the facet side).
            assert!(upper - lower <= 1.001 * z.max_vertex_norm() * delta + 1e-12);
            if z.generators().len() <= 20 {
                let e = enumerated_distance(z, *r);
                assert!(close(exact, e, 1e-12 * r), "{exact} vs enumerated {e}");
            }
        }
    }

    #[test]
    fn ball_meets_its_tolerance_with_the_claimed_fit() {
        for (r, tolerance) in
            [(1.0, 0.3), (1.0, 0.1), (2.5, 0.1), (0.4, 0.004), (10.0, 0.5), (1.0, 0.03)]
        {
            for fit in [Fit::Inside, Fit::Outside, Fit::Best] {
                let z = Zonotope::ball(r, tolerance, fit).unwrap();
                assert!(z.hausdorff_to_ball(r) <= tolerance, "{r} {tolerance} {fit}");
                match fit {
                    Fit::Inside => assert!(z.vertices().iter().all(|&v| norm(v) <= r + 1e-12)),
                    Fit::Outside => assert!(z.facets().iter().all(|f| f.offset >= r - 1e-12)),
                    Fit::Best => {
                        let (rv, rf) = (z.max_vertex_norm(), z.min_facet_distance());
                        assert!(close(rv - r, r - rf, 1e-12 * r));
                    }
                }
            }
        }
        // No candidate with fewer generators meets the tolerance.
        let (z, name) = Zonotope::ball_with_construction(1.0, 0.05, Fit::Inside).unwrap();
        let k = z.generators().len();
        for (other, g) in ball_candidates().take_while(|(_, g)| g.len() < k) {
            let c = Zonotope::from_generators(g).unwrap();
            let (rv, rf) = c.radii();
            assert!(Fit::Inside.relative_error(rv, rf) > 0.05, "{other} beats {name}");
        }
    }

    #[test]
    fn ball_report() {
        println!("tolerance/r  fit      generators  d_H/r     construction");
        for t in [0.2, 0.1, 0.05, 0.02, 0.01] {
            for fit in [Fit::Inside, Fit::Outside, Fit::Best] {
                let (z, name) = Zonotope::ball_with_construction(1.0, t, fit).unwrap();
                let e = z.hausdorff_to_ball(1.0);
                assert!(e <= t);
                println!("{t:<12} {fit:<8} {:<11} {e:<9.5} {name}", z.generators().len());
            }
        }
    }

    #[test]
    fn lattice_ball_lengths_are_local_minima() {
        assert_eq!(LATTICE_BALLS[2].1[1].1, 1.931_851_652_578_136_6);
        assert!(close(LATTICE_BALLS[2].1[1].1, (6f64.sqrt() + 2f64.sqrt()) / 2.0, 1e-15));
        for (name, classes) in LATTICE_BALLS {
            let rho = |lengths: &[f64]| {
                let c: Vec<_> = classes.iter().zip(lengths).map(|(&(d, _), &l)| (d, l)).collect();
                let (rv, rf) = Zonotope::from_generators(lattice_ball(&c)).unwrap().radii();
                rv / rf
            };
            let at: Vec<f64> = classes.iter().map(|c| c.1).collect();
            let count = format!("({}", lattice_ball(classes).len());
            assert!(name.contains(&count), "{name}");
            let best = rho(&at);
            if classes.len() > 1 {
                assert!(best < rho(&vec![1.0; classes.len()]) - 1e-3, "{name}");
            }
            for k in 1..classes.len() {
                for d in [1e-2, -1e-2, 1e-4, -1e-4] {
                    let mut p = at.clone();
                    p[k] *= 1.0 + d;
                    assert!(rho(&p) >= best * (1.0 - 1e-9), "{name}: length {k} by {d}");
                }
            }
        }
    }

    #[test]
    fn lattice_ball_generators_are_column_steps_of_every_axis_frame() {
        let b = Aabb { min: [0.0; 3], max: [1.0; 3] };
        for axis in [Axis::X, Axis::Y, Axis::Z] {
            let frame = Frame::axis_covering(&b, axis, 0.01, 0.0).unwrap();
            for (name, classes) in LATTICE_BALLS {
                for g in lattice_ball(classes) {
                    assert!(LatticeStep::of(&frame, g).is_some(), "{name}: {g:?} on {axis:?}");
                }
            }
        }
    }

    #[test]
    fn reflection_negates_and_scaling_scales() {
        let mut rng = Rng(17);
        let z = random_zonotope(&mut rng, 6);
        let m = z.reflected();
        for (a, b) in z.generators().iter().zip(m.generators()) {
            assert_eq!(*b, a.map(|c| -c));
        }
        // Same set: the vertices of -Z are those of Z, negated (and Z is symmetric).
        let key = |v: &Vec3| v.map(|c| (c * 1e9).round() as i64);
        let mut a: Vec<_> = z.vertices().iter().map(|v| key(&v.map(|c| -c))).collect();
        let mut b: Vec<_> = m.vertices().iter().map(key).collect();
        a.sort();
        b.sort();
        assert_eq!(a, b);
        assert!(close(z.volume(), m.volume(), 1e-12));
        let s = z.scaled(-2.5);
        assert!(close(s.volume(), 2.5f64.powi(3) * z.volume(), 1e-9));
        assert!(close(s.max_vertex_norm(), 2.5 * z.max_vertex_norm(), 1e-12));
        assert!(close(s.min_facet_distance(), 2.5 * z.min_facet_distance(), 1e-12));
        assert!(std::panic::catch_unwind(|| z.scaled(0.0)).is_err());
        assert!(std::panic::catch_unwind(|| z.scaled(f64::NAN)).is_err());
    }

    #[test]
    fn parallel_generators_merge() {
        let z = Zonotope::from_generators(vec![
            [1.0, 0.0, 0.0],
            [-2.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.0, 0.0, 1.0],
        ])
        .unwrap();
        assert_eq!(z.generators().len(), 4);
        assert_eq!(z.vertices().len(), 8);
        assert!(close(z.volume(), 8.0 * 3.0, 1e-12));
        assert!(close(mesh_volume(&z), 24.0, 1e-12));
        assert!(close(z.max_vertex_norm(), 11f64.sqrt(), 1e-14));
        assert!(close(z.min_facet_distance(), 1.0, 1e-14));
    }

    #[test]
    fn degenerate_zonotopes_do_not_panic() {
        // Flat: three coplanar generators give a hexagon.
        let flat =
            Zonotope::from_generators(vec![[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 1.0, 0.0]])
                .unwrap();
        assert_eq!(flat.vertices().len(), 6);
        let f = flat.facets();
        assert_eq!(f.len(), 2);
        assert!(f.iter().all(|f| f.vertices.len() == 6 && f.offset.abs() < 1e-15));
        assert_eq!(flat.min_facet_distance(), 0.0);
        assert!(close(flat.max_vertex_norm(), 8f64.sqrt(), 1e-14));
        assert_eq!(flat.volume(), 0.0);
        assert!(close(mesh_volume(&flat), 0.0, 1e-14));
        assert!(close(flat.hausdorff_to_ball(1.0), 8f64.sqrt() - 1.0, 1e-14));
        assert!(close(flat.hausdorff_to_ball(4.0), 4.0, 1e-14));
        // Flat with two zones: a parallelogram, both faces.
        let para = Zonotope::from_generators(vec![[1.0, 0.0, 0.0], [0.5, 1.0, 0.0]]).unwrap();
        assert_eq!((para.vertices().len(), para.facets().len()), (4, 2));
        assert_eq!(mesh_volume(&para), 0.0);
        assert_eq!(para.min_facet_distance(), 0.0);
        // A segment.
        let seg = Zonotope::from_generators(vec![[0.0, 0.0, 1.0], [0.0, 0.0, -2.0]]).unwrap();
        assert_eq!(seg.vertices().len(), 2);
        assert!(seg.facets().is_empty());
        assert!(seg.mesh().triangles.is_empty());
        assert_eq!(seg.volume(), 0.0);
        assert_eq!((seg.max_vertex_norm(), seg.min_facet_distance()), (3.0, 0.0));
        assert_eq!(seg.hausdorff_to_ball(1.0), 2.0);
        assert!(close(seg.support([0.0, 0.6, 0.8]), 2.4, 1e-15));
    }

    #[test]
    fn errors_are_one_line_messages() {
        let msg = |r: Result<Zonotope>| r.unwrap_err().to_string();
        assert_eq!(
            msg(Zonotope::from_generators(vec![])),
            "invalid parameter: a zonotope needs at least one generator"
        );
        assert_eq!(
            msg(Zonotope::from_generators(vec![[1.0, 0.0, 0.0], [0.0; 3]])),
            "invalid parameter: generator 1 is zero"
        );
        assert_eq!(
            msg(Zonotope::from_generators(vec![[f64::NAN, 0.0, 0.0]])),
            "invalid parameter: generator 0 has a non-finite coordinate"
        );
        assert!(
            msg(Zonotope::from_generators(vec![[0.0, f64::INFINITY, 1.0]])).contains("non-finite")
        );
        assert!(msg(Zonotope::from_generators(vec![[1e300, 1e300, 0.0]])).contains("out of range"));
        assert!(msg(Zonotope::from_generators(vec![[1e-320, 0.0, 0.0]])).contains("out of range"));
        for r in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            assert!(msg(Zonotope::cube(r, Fit::Best)).contains("must be positive and finite"));
            assert!(msg(Zonotope::ball(r, 0.1, Fit::Best)).contains("radius"));
        }
        for t in [0.0, -0.1, f64::NAN, f64::INFINITY] {
            assert!(msg(Zonotope::ball(1.0, t, Fit::Inside)).contains("tolerance"));
        }
        let too_small = msg(Zonotope::ball(1.0, 1e-4, Fit::Inside));
        assert!(too_small.contains("too small") && too_small.contains("at best"), "{too_small}");
        assert!(!too_small.contains('\n'));
        println!("{too_small}");
    }

    #[test]
    fn hausdorff_between_zonotopes_matches_closed_forms_and_dense_directions() {
        let cube = |e: Vec3| vec![[e[0], 0.0, 0.0], [0.0, e[1], 0.0], [0.0, 0.0, e[2]]];
        assert_eq!(hausdorff_between(&cube([1.0; 3]), &cube([1.0; 3])), 0.0);
        // Boxes: the largest |sum_k (a_k - b_k) |n_k||, which is the norm of the positive
        // (or of the negative) differences.
        assert!((hausdorff_between(&cube([1.0, 1.0, 2.0]), &cube([1.0; 3])) - 1.0).abs() < 1e-12);
        assert!(
            (hausdorff_between(&cube([2.0, 1.0, 1.0]), &cube([1.0, 2.0, 1.0])) - 1.0).abs() < 1e-12
        );
        let d = hausdorff_between(&cube([2.0, 2.0, 1.0]), &cube([1.0; 3]));
        assert!((d - 2f64.sqrt()).abs() < 1e-12, "{d}");
        // A segment against a point: its half-length; Z against s Z: (s - 1) times the
        // circumradius.
        assert!((hausdorff_between(&[[3.0, 4.0, 0.0]], &[]) - 5.0).abs() < 1e-12);
        let z = Zonotope::truncated_cuboctahedron(1.0, Fit::Best).unwrap();
        let scaled: Vec<Vec3> = z.generators().iter().map(|&g| scale(g, 1.3)).collect();
        let d = hausdorff_between(&scaled, z.generators());
        assert!((d - 0.3 * z.max_vertex_norm()).abs() < 1e-9, "{d}");
        // Random pairs: never below the maximum over many directions, and not above it by
        // more than the gap a dense sampling leaves.
        let mut rng = Rng(7);
        for _ in 0..20 {
            let a: Vec<Vec3> = (0..4).map(|_| scale(rng.direction(), rng.next())).collect();
            let b: Vec<Vec3> = (0..5).map(|_| scale(rng.direction(), rng.next())).collect();
            let exact = hausdorff_between(&a, &b);
            let h = |g: &[Vec3], n: Vec3| g.iter().map(|&x| dot(x, n).abs()).sum::<f64>();
            let sampled = (0..20000)
                .map(|_| rng.direction())
                .map(|n| (h(&a, n) - h(&b, n)).abs())
                .fold(0.0, f64::max);
            assert!(
                exact >= sampled - 1e-12 && exact <= sampled * 1.02 + 1e-9,
                "{exact} {sampled}"
            );
        }
    }
}
