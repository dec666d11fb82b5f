//! Dilation by a segment along a lattice direction of the grid, without resampling.
//!
//! A generator `g` whose lateral part in the frame is `l` steps of `(pu, pw) delta`, for
//! coprime integers `pu, pw` of magnitude at most [`MAX_STEP_COMPONENT`] (the axes and the
//! face diagonals of the lattice, which carry every generator of the zonotope families, and
//! the directions such as `(1, 2)` of the lattice ball approximations), moves the solid across
//! whole columns. Sampled at the ray centres, `(rays) (+) [-g, g]` is the union over
//! `s in [-l, l]` of the grid shifted by `s (pu, pw)` columns and `s pv` in depth
//! (`pv = g.v / l`); copy `k` is the source shifted by `k` steps and swept in depth over
//! `[(k - 1/2) pv, (k + 1/2) pv]`, for `|k| <= m = round(l)`; the end copies `k = +-m` sweep
//! only to `+-l pv = +-g.v`. For the axes and the diagonals this is the exact dilation of
//! `P(R)` (the prisms of the cells) at the ray centres, for any length: for `s` in
//! `(k - 1/2, k + 1/2]` the centre of column `(i, j)` falls in source column
//! `(i - k pu, j - k pw)` (cells are half-open), and a lateral length that is not a whole
//! number of steps changes which columns reach a centre only through `m`, while the depth
//! extent is kept exactly. A longer step such as `(1, 2)` passes between whole columns, so its
//! copies are the dilation of the ray samples themselves (each ray's intervals as segments on
//! its centre) by the step's displacements, which differs from the prisms' dilation by at most
//! the cell. Either way an erosion by the same step is its exact dual on those samples, so an
//! opening stays inside its operand and a closing contains it, on every ray. The `2m + 1`
//! shifted copies are united along the lattice lines in three merges per column whatever `m`
//! ([`crate::offset::line_window`]).

use std::borrow::Cow;

use crate::error::Result;
use crate::geometry::{dot, Vec3};
use crate::grid::dexel_grid::{build_rays, DexelGrid};
use crate::grid::frame::Frame;
use crate::grid::ray_set_ops::SetOp;
use crate::offset::line_window::window_along_lines;
use crate::offset::segment_morphology::{dilate_along, erode_along};

/// The largest magnitude of a column step's components: steps such as `(1, 2)` and `(2, 1)`
/// are lattice directions, `(1, 3)` is resampled.
pub const MAX_STEP_COMPONENT: i64 = 2;

/// A generator expressed on the lattice of a frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LatticeStep {
    /// Column step along `u` per step (coprime with `dw`, at most [`MAX_STEP_COMPONENT`] in
    /// magnitude).
    pub du: i64,
    /// Column step along `w` per step.
    pub dw: i64,
    /// Depth change per step.
    pub dv: f64,
    /// Number of copies on each side of the centre: the lateral length rounded to whole steps
    /// (0: the segment stays within its column and sweeps along the rays by `dv`).
    pub steps: usize,
    /// The lateral length in steps, `l` of the module documentation (0 when `steps` is 0).
    pub reach: f64,
}

impl LatticeStep {
    /// The generator `g` on `frame`'s lattice, if its lateral part points along a column step
    /// `(du, dw)` of coprime integers of magnitude at most [`MAX_STEP_COMPONENT`] (to a
    /// relative 1e-9). `None` for any other direction.
    pub fn of(frame: &Frame, g: Vec3) -> Option<LatticeStep> {
        let (a, b, v) = (dot(g, frame.u()), dot(g, frame.w()), dot(g, frame.direction()));
        let scale = a.abs().max(b.abs()).max(v.abs());
        let lateral = a.hypot(b);
        if lateral <= 1e-9 * scale {
            return Some(LatticeStep { du: 0, dw: 0, dv: v, steps: 0, reach: 0.0 });
        }
        let (du, dw) = column_step(a, b)?;
        let reach = lateral / (frame.delta() * (du as f64).hypot(dw as f64));
        let steps = reach.round() as usize;
        if steps == 0 {
            return Some(LatticeStep { du: 0, dw: 0, dv: v, steps: 0, reach: 0.0 });
        }
        Some(LatticeStep { du, dw, dv: v / reach, steps, reach })
    }

    /// How far the lateral length is from the whole steps the copies sit at, in units of
    /// `delta`: the reach of the sampled result differs from the segment's by up to this much
    /// (a step of `(1, 2)` columns is `sqrt(5)` spacings long, so its length rounds more
    /// coarsely than an axis step's).
    pub fn rounding(&self) -> f64 {
        (self.reach - self.steps as f64).abs() * (self.du as f64).hypot(self.dw as f64)
    }

    /// The generators of the zonotope that is the convex hull of the displacements this step
    /// applies ([`dilate_lattice`]): copy `k` moves by `k (du, dw) delta` across columns and
    /// sweeps `[(k - 1/2) dv, (k + 1/2) dv]` in depth, the end copies only to `+-reach dv`.
    ///
    /// In the plane of the step (columns `x`, depths `t` in units of `dv`) that hull is the
    /// hexagon with vertices `(m, reach)`, `(m, m - 1/2)`, `(1 - m, 1/2 - m)` and their
    /// opposites, for `m = steps >= 1`: the sum of the segments `((2m - 1) / 2) (1, 1)`,
    /// `(1/2) (1, e)` and `(1/2) (0, e)` with `e = reach - m + 1/2`. With `steps = 0` the step
    /// only sweeps the rays by `dv`. A closed solid eroded (or dilated) by these generators on
    /// the mesh, then dilated (or eroded) by the step on dexels, stays inside (or contains)
    /// the solid's own dexelization: each dexel step moves samples by displacements of the hull.
    pub fn hull_generators(&self, frame: &Frame) -> Vec<Vec3> {
        let v = frame.direction();
        let along = |t: f64| v.map(|c| c * t * self.dv);
        if self.steps == 0 {
            return vec![along(1.0)];
        }
        let d = [0, 1, 2].map(|k| {
            frame.delta() * (self.du as f64 * frame.u()[k] + self.dw as f64 * frame.w()[k])
        });
        let m = self.steps as f64;
        let e = self.reach - m + 0.5;
        let diagonal = along(1.0);
        let mut out = vec![[0, 1, 2].map(|k| 0.5 * (2.0 * m - 1.0) * (d[k] + diagonal[k]))];
        let last = along(e);
        out.push([0, 1, 2].map(|k| 0.5 * (d[k] + last[k])));
        if e * self.dv != 0.0 {
            out.push(along(0.5 * e));
        }
        out.retain(|g| g.iter().any(|&c| c != 0.0));
        out
    }

    /// The centre and the half-width of the depth sweep of the end copy `k = steps`: its
    /// sweep runs from `(steps - 1/2) dv` to `reach dv`.
    fn end_sweep(&self) -> (f64, f64) {
        let lo = self.steps as f64 - 0.5;
        (0.5 * (lo + self.reach) * self.dv, 0.5 * (self.reach - lo) * self.dv.abs())
    }
}

/// The column step `(du, dw)` along which the lateral part `(a, b)` points: coprime integers
/// of magnitude at most [`MAX_STEP_COMPONENT`] parallel to it (to a relative 1e-9).
fn column_step(a: f64, b: f64) -> Option<(i64, i64)> {
    let n = MAX_STEP_COMPONENT;
    let length = a.hypot(b);
    (-n..=n)
        .flat_map(|du| (-n..=n).map(move |dw| (du, dw)))
        .filter(|&(du, dw)| (du, dw) != (0, 0) && gcd(du.abs(), dw.abs()) == 1)
        .find(|&(du, dw)| {
            let (p, q) = (du as f64, dw as f64);
            (a * q - b * p).abs() <= 1e-9 * length * p.hypot(q) && a * p + b * q > 0.0
        })
}

fn gcd(a: i64, b: i64) -> i64 {
    if b == 0 {
        a
    } else {
        gcd(b, a % b)
    }
}

/// The grid moved by `(di, dj)` columns and `dz` in depth; columns moved off the frame are lost.
#[cfg(test)]
pub fn translate(grid: &DexelGrid, di: i64, dj: i64, dz: f64) -> Result<DexelGrid> {
    use crate::offset::line_window::push_shifted;
    let f = grid.frame();
    let (nu, nw) = (f.nu() as i64, f.nw() as i64);
    let dz32 = dz as f32;
    let [lo, hi] = grid.domain();
    build_rays(*f, [lo + dz32.min(0.0), hi + dz32.max(0.0)], |r, out| {
        let (i, j) = ((r as i64 % nu) - di, (r as i64 / nu) - dj);
        if (0..nu).contains(&i) && (0..nw).contains(&j) {
            let src = grid.ray((j * nu + i) as usize);
            push_shifted(src, dz32, out);
        }
    })
}

/// `op` (union or intersection) of the copies of `grid` moved by `k` times `unit` for every
/// `k` in `[-half, half]`: one three-way pass for `half = 1`, else the sliding window along
/// the lattice lines ([`window_along_lines`]), whose cost does not grow with `half`. Columns
/// moved off the frame are empty, which is right for an intersection whatever the frame;
/// `grid` itself, not a copy, for `half = 0`.
fn combine_copies(
    grid: &DexelGrid,
    unit: (i64, i64, f64),
    half: usize,
    op: SetOp,
) -> Result<Cow<'_, DexelGrid>> {
    Ok(match half {
        0 => Cow::Borrowed(grid),
        1 => Cow::Owned(with_shifted(grid, unit, op)?),
        _ => Cow::Owned(window_along_lines(grid, unit, half, op)?),
    })
}

/// `op(A, A moved by s, A moved by -s)` in one pass over the rays, merging the three sorted
/// lists in place of materializing the two moved grids.
fn with_shifted(grid: &DexelGrid, (di, dj, dz): (i64, i64, f64), op: SetOp) -> Result<DexelGrid> {
    let dz = dz as f32;
    merge3(
        [
            Moved { grid, di: 0, dj: 0, dz: 0.0, grow: 0.0 },
            Moved { grid, di, dj, dz, grow: 0.0 },
            Moved { grid, di: -di, dj: -dj, dz: -dz, grow: 0.0 },
        ],
        op,
    )
}

/// One input of [`merge3`]: `grid` moved by `(di, dj)` columns and `dz` in depth, each of its
/// intervals `[a, b]` read as `[a + dz - grow, b + dz + grow]` (a negative `grow` shrinks them:
/// erosion along the rays, which distributes over intersections as dilation does over unions).
#[derive(Clone, Copy)]
struct Moved<'a> {
    grid: &'a DexelGrid,
    di: i64,
    dj: i64,
    dz: f32,
    grow: f32,
}

impl<'a> Moved<'a> {
    /// The moved ray arriving at column `(i, j)`.
    #[inline]
    fn ray(&self, i: i64, j: i64) -> &'a [f32] {
        let f = self.grid.frame();
        let (i, j) = (i - self.di, j - self.dj);
        if (0..f.nu() as i64).contains(&i) && (0..f.nw() as i64).contains(&j) {
            self.grid.ray((j * f.nu() as i64 + i) as usize)
        } else {
            &[]
        }
    }

    /// The `k`-th interval of the moved ray, or `None` past its end; empty (`a >= b`) when
    /// shrinking removed it.
    #[inline]
    fn interval(&self, ray: &[f32], k: usize) -> Option<(f32, f32)> {
        ray.get(2 * k..2 * k + 2).map(|p| (p[0] + self.dz - self.grow, p[1] + self.dz + self.grow))
    }
}

/// `op` (union or intersection) of three moved grids of one frame, in one pass over the rays.
fn merge3(sources: [Moved<'_>; 3], op: SetOp) -> Result<DexelGrid> {
    let f = *sources[0].grid.frame();
    let nu = f.nu() as i64;
    let mut domain = [f32::INFINITY, f32::NEG_INFINITY];
    for s in &sources {
        let [lo, hi] = s.grid.domain();
        let g = s.grow.max(0.0);
        domain = [domain[0].min(lo + s.dz - g), domain[1].max(hi + s.dz + g)];
    }
    build_rays(f, domain, |r, out| {
        let (i, j) = (r as i64 % nu, r as i64 / nu);
        // The sources stay in place and only the three slices move: copying the sources per
        // ray made this loop twice as slow.
        let rays = [sources[0].ray(i, j), sources[1].ray(i, j), sources[2].ray(i, j)];
        let heads = Heads::new(&sources, rays);
        match op {
            SetOp::Intersection => intersect3(heads, out),
            _ => union3(heads, out),
        }
    })
}

/// The three moved rays being merged, each with its next interval (`a = +inf` once exhausted).
struct Heads<'a, 's> {
    sources: &'s [Moved<'a>; 3],
    rays: [&'a [f32]; 3],
    at: [usize; 3],
    head: [(f32, f32); 3],
}

impl<'a, 's> Heads<'a, 's> {
    #[inline]
    fn new(sources: &'s [Moved<'a>; 3], rays: [&'a [f32]; 3]) -> Heads<'a, 's> {
        let mut h = Heads { sources, rays, at: [0; 3], head: [(0.0, 0.0); 3] };
        for s in 0..3 {
            h.head[s] = h.read(s, 0);
        }
        h
    }

    #[inline]
    fn read(&self, s: usize, k: usize) -> (f32, f32) {
        self.sources[s].interval(self.rays[s], k).unwrap_or((f32::INFINITY, f32::INFINITY))
    }

    #[inline]
    fn advance(&mut self, s: usize) {
        self.at[s] += 1;
        self.head[s] = self.read(s, self.at[s]);
    }
}

/// Appends the union of three moved rays (touching intervals merge).
fn union3(mut h: Heads<'_, '_>, out: &mut Vec<f32>) {
    let mut current: Option<(f32, f32)> = None;
    loop {
        let [x, y, z] = [h.head[0].0, h.head[1].0, h.head[2].0];
        let s = if x <= y {
            if x <= z {
                0
            } else {
                2
            }
        } else if y <= z {
            1
        } else {
            2
        };
        let (a, b) = h.head[s];
        if a == f32::INFINITY {
            break;
        }
        h.advance(s);
        if a >= b {
            continue;
        }
        current = match current {
            Some((ca, cb)) if a <= cb => Some((ca, cb.max(b))),
            Some((ca, cb)) => {
                out.extend_from_slice(&[ca, cb]);
                Some((a, b))
            }
            None => Some((a, b)),
        };
    }
    if let Some((ca, cb)) = current {
        out.extend_from_slice(&[ca, cb]);
    }
}

/// Appends the intersection of three moved rays (intervals of positive length only; an
/// emptied interval ends before the latest start, so it yields nothing and is passed over).
fn intersect3(mut h: Heads<'_, '_>, out: &mut Vec<f32>) {
    let start = out.len();
    loop {
        let [p, q, r] = h.head;
        if p.0 == f32::INFINITY || q.0 == f32::INFINITY || r.0 == f32::INFINITY {
            return;
        }
        let a = p.0.max(q.0).max(r.0);
        let s = if p.1 <= q.1 {
            if p.1 <= r.1 {
                0
            } else {
                2
            }
        } else if q.1 <= r.1 {
            1
        } else {
            2
        };
        let b = h.head[s].1;
        if a < b {
            if out.len() > start && a <= out[out.len() - 1] {
                let last = out.len() - 1;
                out[last] = b;
            } else {
                out.extend_from_slice(&[a, b]);
            }
        }
        h.advance(s);
    }
}

/// `grid (+) [-g, g]` for the generator described by `step` (see the module documentation).
pub fn dilate_lattice(grid: &DexelGrid, step: &LatticeStep) -> Result<DexelGrid> {
    let LatticeStep { du, dw, dv, steps: m, .. } = *step;
    if m == 0 {
        return dilate_along(grid, dv.abs());
    }
    let unit = (du, dw, dv);
    if dv == 0.0 {
        return Ok(combine_copies(grid, unit, m, SetOp::Union)?.into_owned());
    }
    // Copies 1 - m .. m - 1 sweep [(k - 1/2) dv, (k + 1/2) dv] in depth, the end copies from
    // (m - 1/2) dv to the segment's end: the inner union grown by dv / 2 and the two end
    // copies grown by their half sweeps, united in one pass.
    let inner = combine_copies(grid, unit, m - 1, SetOp::Union)?;
    let (centre, half) = step.end_sweep();
    let (mi, centre, half) = (m as i64, centre as f32, half as f32);
    merge3(
        [
            Moved { grid: &inner, di: 0, dj: 0, dz: 0.0, grow: (0.5 * dv.abs()) as f32 },
            Moved { grid, di: mi * du, dj: mi * dw, dz: centre, grow: half },
            Moved { grid, di: -mi * du, dj: -mi * dw, dz: -centre, grow: half },
        ],
        SetOp::Union,
    )
}

/// `grid (-) [-g, g]` for the generator described by `step`: a point stays if every point of
/// the segment around it is in the solid, so copy `k` (the source `k` steps away, swept over
/// the depths of `s` in `[k - 1/2, k + 1/2)`) is eroded in depth instead of dilated, and the
/// copies are intersected (the inner ones eroded by dv / 2 together, the end ones by their
/// half sweeps).
pub fn erode_lattice(grid: &DexelGrid, step: &LatticeStep) -> Result<DexelGrid> {
    let LatticeStep { du, dw, dv, steps: m, .. } = *step;
    if m == 0 {
        return erode_along(grid, dv.abs());
    }
    let unit = (du, dw, dv);
    if dv == 0.0 {
        return Ok(combine_copies(grid, unit, m, SetOp::Intersection)?.into_owned());
    }
    let inner = combine_copies(grid, unit, m - 1, SetOp::Intersection)?;
    let (centre, half) = step.end_sweep();
    let (mi, centre, half) = (m as i64, centre as f32, half as f32);
    merge3(
        [
            Moved { grid: &inner, di: 0, dj: 0, dz: 0.0, grow: -(0.5 * dv.abs()) as f32 },
            Moved { grid, di: -mi * du, dj: -mi * dw, dz: -centre, grow: -half },
            Moved { grid, di: mi * du, dj: mi * dw, dz: centre, grow: -half },
        ],
        SetOp::Intersection,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::{norm, Aabb};
    use crate::grid::frame::Axis;
    use crate::grid::ray_set_ops::combine;
    use crate::grid::stats::GridStats;
    use crate::mesh::primitives::cuboid;
    use crate::mesh::Mesh;
    use crate::progress::Progress;
    use crate::sample::dexelize_mesh::{dexelize, DexelizeOptions};

    fn boxed(min: Vec3, max: Vec3, pad: f64, delta: f64) -> DexelGrid {
        let mesh = Mesh::new(cuboid(min, max)).unwrap();
        let b = Aabb { min: min.map(|c| c - pad), max: max.map(|c| c + pad) };
        let frame = Frame::axis_covering(&b, Axis::Z, delta, 0.0).unwrap();
        dexelize(&mesh, &frame, &DexelizeOptions::default(), &Progress::new()).unwrap().grid
    }

    #[test]
    fn classifies_lattice_directions() {
        let f = boxed([0.0; 3], [1.0; 3], 0.0, 0.25).frame().to_owned();
        assert_eq!(
            LatticeStep::of(&f, [0.5, 0.0, 0.0]),
            Some(LatticeStep { du: 1, dw: 0, dv: 0.0, steps: 2, reach: 2.0 })
        );
        assert_eq!(
            LatticeStep::of(&f, [-0.5, 0.5, 1.0]),
            Some(LatticeStep { du: -1, dw: 1, dv: 0.5, steps: 2, reach: 2.0 })
        );
        assert_eq!(LatticeStep::of(&f, [0.0, 0.0, 0.3]).unwrap().steps, 0);
        // A (1, 2) step is sqrt(5) spacings long: 1.1 steps round to 1, 0.1 step = 0.22 delta.
        let s = LatticeStep::of(&f, [0.275, -0.55, 0.2]).unwrap();
        assert_eq!((s.du, s.dw, s.steps), (1, -2, 1));
        assert!((s.reach - 1.1).abs() < 1e-12 && (s.rounding() - 0.1 * 5f64.sqrt()).abs() < 1e-12);
        // Diagonal roundings are lengths too: 0.4 of a step of sqrt(2) spacings.
        let s = LatticeStep::of(&f, [0.35, 0.35, 0.0]).unwrap();
        assert!((s.rounding() - 0.4 * 2f64.sqrt()).abs() < 1e-12, "{s:?}");
        assert_eq!(LatticeStep::of(&f, [0.5, 0.2, 0.0]), None);
        assert_eq!(LatticeStep::of(&f, [0.75, 0.25, 0.0]), None);
    }

    #[test]
    fn box_dilated_along_axes_is_the_grown_box() {
        // A box whose faces sit on cell boundaries, grown by 3 steps along x and 2 along y.
        let g = boxed([0.0; 3], [1.0, 1.0, 1.0], 1.0, 0.125);
        let step_x = LatticeStep::of(g.frame(), [0.375, 0.0, 0.0]).unwrap();
        let step_y = LatticeStep::of(g.frame(), [0.0, 0.25, 0.0]).unwrap();
        let d = dilate_lattice(&dilate_lattice(&g, &step_x).unwrap(), &step_y).unwrap();
        let grown = Mesh::new(cuboid([-0.375, -0.25, 0.0], [1.375, 1.25, 1.0])).unwrap();
        let opts = DexelizeOptions::default();
        let expect = dexelize(&grown, g.frame(), &opts, &Progress::new()).unwrap().grid;
        for r in 0..d.rays() {
            assert_eq!(d.ray(r), expect.ray(r), "ray {r}");
        }
        assert_eq!(GridStats::of(&d).volume, 1.75 * 1.5);
    }

    #[test]
    fn erosion_by_a_diagonal_generator_matches_pointwise_membership() {
        // p stays iff p + s g lies in P(R) for every s in [-1, 1].
        let delta = 0.125;
        let g = boxed([0.0; 3], [1.5, 1.25, 1.0], 0.25, delta);
        let gen = [-2.0 * delta, 2.0 * delta, 0.2];
        let step = LatticeStep::of(g.frame(), gen).unwrap();
        let e = erode_lattice(&g, &step).unwrap();
        let f = *g.frame();
        let inside = |x: f64, y: f64, z: f64| {
            (0.0..1.5).contains(&x) && (0.0..1.25).contains(&y) && (0.0..=1.0).contains(&z)
        };
        let mut kept = 0;
        for r in 0..f.rays() {
            let (i, j) = (r % f.nu(), r / f.nu());
            for k in 0..30 {
                let t = -0.1 + 0.04 * k as f64 + 0.0123;
                let p = f.point(i, j, t);
                let expected = (0..=2000).all(|q| {
                    let s = -1.0 + q as f64 / 1000.0;
                    inside(p[0] + s * gen[0], p[1] + s * gen[1], p[2] + s * gen[2])
                });
                let got = e.ray(r).chunks_exact(2).any(|w| w[0] <= t as f32 && t as f32 <= w[1]);
                assert_eq!(got, expected, "ray ({i}, {j}) depth {t}");
                kept += usize::from(got);
            }
        }
        assert!(kept > 100);
    }

    #[test]
    fn one_pass_three_way_merge_equals_moving_and_combining() {
        let mesh = Mesh::new(crate::mesh::primitives::icosphere([0.0; 3], 1.0, 3)).unwrap();
        let b = Aabb { min: [-1.5; 3], max: [1.5; 3] };
        let frame = Frame::axis_covering(&b, Axis::Z, 0.1, 0.0).unwrap();
        let g =
            dexelize(&mesh, &frame, &DexelizeOptions::default(), &Progress::new()).unwrap().grid;
        for (shift, op) in [((2, -2, 0.3), SetOp::Union), ((3, 0, -0.2), SetOp::Intersection)] {
            let (di, dj, dz) = shift;
            let plus = translate(&g, di, dj, dz).unwrap();
            let minus = translate(&g, -di, -dj, -dz).unwrap();
            let slow = combine(op, &combine(op, &g, &plus).unwrap(), &minus).unwrap();
            let fast = with_shifted(&g, shift, op).unwrap();
            assert!(fast.fragments() > 100);
            assert_eq!((fast.offsets(), fast.depths()), (slow.offsets(), slow.depths()), "{op:?}");
        }
    }

    #[test]
    fn fused_end_copies_equal_moving_sweeping_and_combining() {
        // The one-pass merge of the inner union and the two end copies against the steps
        // written out: translate, sweep along the rays, combine.
        let mesh = Mesh::new(crate::mesh::primitives::icosphere([0.0; 3], 1.0, 3)).unwrap();
        let b = Aabb { min: [-2.0; 3], max: [2.0; 3] };
        let frame = Frame::axis_covering(&b, Axis::Z, 0.1, 0.0).unwrap();
        let g =
            dexelize(&mesh, &frame, &DexelizeOptions::default(), &Progress::new()).unwrap().grid;
        for gen in [
            [0.3, 0.3, 0.27],
            [-0.5, 0.0, -0.4],
            [0.1, -0.1, 0.05],
            [0.26, 0.0, 0.2],
            [0.2, 0.4, 0.3],
            [-0.4, 0.2, 0.0],
        ] {
            let step = LatticeStep::of(&frame, gen).unwrap();
            let LatticeStep { du, dw, dv, steps: m, .. } = step;
            let (centre, q) = step.end_sweep();
            let (mi, half) = (m as i64, 0.5 * dv.abs());
            let unit = (du, dw, dv);
            let union = |a: &DexelGrid, b: &DexelGrid| combine(SetOp::Union, a, b).unwrap();
            let inter = |a: &DexelGrid, b: &DexelGrid| combine(SetOp::Intersection, a, b).unwrap();
            let inner = combine_copies(&g, unit, m - 1, SetOp::Union).unwrap();
            let mut slow = dilate_along(&inner, half).unwrap();
            for (di, dj, dz) in [(mi * du, mi * dw, centre), (-mi * du, -mi * dw, -centre)] {
                slow = union(&slow, &dilate_along(&translate(&g, di, dj, dz).unwrap(), q).unwrap());
            }
            let fast = dilate_lattice(&g, &step).unwrap();
            assert_eq!((fast.offsets(), fast.depths()), (slow.offsets(), slow.depths()), "{gen:?}");
            let eroded = erode_along(&g, half).unwrap();
            let mut slow =
                combine_copies(&eroded, unit, m - 1, SetOp::Intersection).unwrap().into_owned();
            for (di, dj, dz) in [(-mi * du, -mi * dw, -centre), (mi * du, mi * dw, centre)] {
                slow = inter(&slow, &erode_along(&translate(&g, di, dj, dz).unwrap(), q).unwrap());
            }
            let fast = erode_lattice(&g, &step).unwrap();
            assert!(fast.fragments() > 50);
            assert_eq!((fast.offsets(), fast.depths()), (slow.offsets(), slow.depths()), "{gen:?}");
        }
    }

    #[test]
    fn a_longer_step_dilates_the_samples_by_its_displacements() {
        // One sample, column (5, 5) of 11 x 11, depths [1, 2], dilated by g = 1.3 (1, 2, 1):
        // copy k lands k (1, 2) columns away, swept over [(k - 1/2), (k + 1/2)] clipped to
        // [-1.3, 1.3] in depth; the columns the segment passes between stay empty.
        let frame =
            Frame::new([0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0; 3], 1.0, 11, 11)
                .unwrap();
        let source = 5 * 11 + 5;
        let offsets = (0..=121).map(|r| if r > source { 2 } else { 0 }).collect();
        let g = DexelGrid::from_parts(frame, [0.0, 4.0], offsets, vec![1.0, 2.0]).unwrap();
        let step = LatticeStep::of(&frame, [1.3, 2.6, 1.3]).unwrap();
        assert_eq!((step.du, step.dw, step.steps), (1, 2, 1));
        let d = dilate_lattice(&g, &step).unwrap();
        for (k, want) in [(-1i64, [-0.3, 1.5]), (0, [0.5, 2.5]), (1, [1.5, 3.3])] {
            let got = d.ray(((5 + 2 * k) * 11 + 5 + k) as usize);
            assert_eq!(got.len(), 2, "copy {k}");
            assert!((0..2).all(|e| (f64::from(got[e]) - want[e]).abs() < 1e-6), "{got:?} {want:?}");
        }
        assert_eq!((0..d.rays()).filter(|&r| !d.ray(r).is_empty()).count(), 3);
        // Opening the dilation by the same step gives it back: erosion is the exact dual.
        let opened = dilate_lattice(&erode_lattice(&d, &step).unwrap(), &step).unwrap();
        assert_eq!((opened.offsets(), opened.depths()), (d.offsets(), d.depths()));
    }

    #[test]
    fn a_reach_between_whole_steps_is_the_exact_dilation_of_the_prisms() {
        // One prism, column 5 of 11, depths [1, 2], dilated by g = (2.6 delta, 0, 1.3): at the
        // centre of column 5 + k, `s` runs over [k - 1/2, k + 1/2] clipped to [-2.6, 2.6] and
        // the prism is swept over `s * 0.5` in depth, in closed form.
        let frame =
            Frame::new([0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0; 3], 1.0, 11, 1)
                .unwrap();
        let mut offsets = vec![0u32; 12];
        offsets[6..].fill(2);
        let g = DexelGrid::from_parts(frame, [0.0, 4.0], offsets, vec![1.0, 2.0]).unwrap();
        let step = LatticeStep::of(&frame, [2.6, 0.0, 1.3]).unwrap();
        assert_eq!((step.steps, step.reach, step.dv), (3, 2.6, 0.5));
        let d = dilate_lattice(&g, &step).unwrap();
        for k in -3i64..=3 {
            let (lo, hi) = ((k as f64 - 0.5).max(-2.6), (k as f64 + 0.5).min(2.6));
            let (got, want) = (d.ray((5 + k) as usize), [1.0 + 0.5 * lo, 2.0 + 0.5 * hi]);
            assert_eq!(got.len(), 2, "column {}", 5 + k);
            assert!((0..2).all(|e| (f64::from(got[e]) - want[e]).abs() < 1e-6), "{got:?} {want:?}");
        }
        assert!(d.ray(1).is_empty() && d.ray(9).is_empty());
        // Erosion is its dual: the complement's dilation, on a solid column block.
        let solid = DexelGrid::from_parts(
            frame,
            [0.0, 10.0],
            (0..12).map(|r| 2 * r).collect(),
            [0.0f32, 10.0].repeat(11),
        )
        .unwrap();
        let e = erode_lattice(&solid, &step).unwrap();
        let r = e.ray(5);
        assert!(r.len() == 2 && (r[0] - 1.3).abs() < 1e-6 && (r[1] - 8.7).abs() < 1e-6, "{r:?}");
        assert!(e.ray(2).is_empty() && e.ray(8).is_empty() && !e.ray(3).is_empty());
    }

    #[test]
    fn growth_up_to_the_frame_edge_is_not_clipped() {
        // The frame leaves exactly the growth as margin: no copy may fall off it on the way.
        let g = boxed([0.0; 3], [1.0; 3], 0.5, 0.125);
        let step = LatticeStep::of(g.frame(), [0.5, 0.0, 0.0]).unwrap();
        let d = dilate_lattice(&g, &step).unwrap();
        assert_eq!(GridStats::of(&d).volume, 2.0);
        assert_eq!(GridStats::of(&d).bbox.min[0], -0.5);
        assert_eq!(GridStats::of(&d).bbox.max[0], 1.5);
    }

    #[test]
    fn diagonal_generator_with_depth_matches_pointwise_membership() {
        // Box dilated by [-g, g] with g = (2 delta, 2 delta, 0.3): a centre point p is inside
        // iff p - s g lies in P(R) for some s in [-1, 1]; probe finely in s.
        let delta = 0.125;
        let g = boxed([0.0; 3], [0.5, 0.75, 0.5], 0.5, delta);
        let gen = [2.0 * delta, 2.0 * delta, 0.3];
        let step = LatticeStep::of(g.frame(), gen).unwrap();
        let d = dilate_lattice(&g, &step).unwrap();
        let f = *g.frame();
        let inside = |x: f64, y: f64, z: f64| {
            (0.0..0.5).contains(&x) && (0.0..0.75).contains(&y) && (0.0..=0.5).contains(&z)
        };
        for r in 0..f.rays() {
            let (i, j) = (r % f.nu(), r / f.nu());
            for k in 0..40 {
                let t = -0.6 + 0.04 * k as f64 + 0.013;
                let p = f.point(i, j, t);
                // P(R) of a lattice box is the box itself with half-open lateral faces.
                let expected = (0..=2000).any(|q| {
                    let s = -1.0 + q as f64 / 1000.0;
                    inside(p[0] - s * gen[0], p[1] - s * gen[1], p[2] - s * gen[2])
                });
                let depth = t as f32;
                let got = d.ray(r).chunks_exact(2).any(|w| w[0] <= depth && depth <= w[1]);
                assert_eq!(got, expected, "ray ({i}, {j}) depth {t}");
            }
        }
    }

    #[test]
    fn hull_generators_are_the_hull_of_the_displacements() {
        // Every displacement of the step (copy k: k columns, depths (k -+ 1/2) dv, the end copies
        // only to reach dv) lies in the hull, and every vertex of the hull is a displacement.
        let f = boxed([0.0; 3], [1.0; 3], 0.0, 0.1).frame().to_owned();
        for g in [
            [0.252, 0.0, 0.252],
            [0.25, 0.25, 0.0],
            [0.0, -0.3, 0.07],
            [0.04, 0.0, 0.04],
            [0.33, -0.33, -0.2],
            [0.149, 0.0, 0.3],
            [0.2, 0.4, 0.3],
            [-0.43, 0.215, -0.1],
        ] {
            let step = LatticeStep::of(&f, g).unwrap();
            let hull =
                crate::zonotope::Zonotope::from_generators(step.hull_generators(&f)).unwrap();
            let d = f.delta();
            let lateral = |k: f64| {
                [0, 1, 2].map(|c| k * d * (step.du as f64 * f.u()[c] + step.dw as f64 * f.w()[c]))
            };
            // The hull lies in the plane of the lateral step and the rays (or on the rays):
            // a point of that plane is inside when no direction of the plane separates it.
            let v = f.direction();
            let e = lateral(1.0);
            let a = if norm(e) > 0.0 { e.map(|c| c / norm(e)) } else { f.u() };
            let inside = |p: Vec3| {
                let off_plane = [0, 1, 2].map(|c| p[c] - dot(p, a) * a[c] - dot(p, v) * v[c]);
                norm(off_plane) < 1e-12
                    && (0..3600).all(|i| {
                        let t = i as f64 * std::f64::consts::PI / 1800.0;
                        let n = [0, 1, 2].map(|c| t.cos() * a[c] + t.sin() * v[c]);
                        dot(p, n) <= hull.support(n) + 1e-12
                    })
            };
            let m = step.steps as i64;
            let at = |k: i64, t: f64| {
                let l = lateral(k as f64);
                [0, 1, 2].map(|c| l[c] + t * step.dv * v[c])
            };
            let sweep = |k: i64| {
                let (lo, hi) = (k as f64 - 0.5, k as f64 + 0.5);
                if m == 0 {
                    (-1.0, 1.0)
                } else {
                    (lo.max(-step.reach), hi.min(step.reach))
                }
            };
            for k in -m..=m {
                let (lo, hi) = sweep(k);
                for i in 0..=10 {
                    let t = lo + (hi - lo) * i as f64 / 10.0;
                    assert!(inside(at(k, t)), "{g:?} {k} {t}");
                }
            }
            for p in hull.vertices() {
                let found = (-m..=m).any(|k| {
                    let (lo, hi) = sweep(k);
                    let base = at(k, 0.0);
                    let off = [0, 1, 2].map(|c| p[c] - base[c]);
                    if step.dv == 0.0 {
                        return norm(off) < 1e-12;
                    }
                    let t = dot(off, v) / step.dv;
                    let rest = [0, 1, 2].map(|c| off[c] - t * step.dv * v[c]);
                    norm(rest) < 1e-12 && t >= lo - 1e-9 && t <= hi + 1e-9
                });
                assert!(found, "{g:?}: hull vertex {p:?} is no displacement");
            }
        }
    }
}
