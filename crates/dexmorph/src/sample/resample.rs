//! Resampling a dexel volume into another frame (paper sections 4.2 and 4.4.2).
//!
//! The dexel volume `P(R)` of a grid is the union of the boxes `cell(i, j) x [a, b]` with
//! half-open square cells, so neighbouring boxes never overlap and never leave a gap.
//! [`resample`] samples `P(R)` along the rays of another frame: on every new ray the new
//! intervals are exactly the stretches inside `P(R)` (closed: the closure of the union of
//! the boxes met, so boxes that touch along the ray merge), computed from exact membership
//! rather than by rasterizing box faces, so nothing can leak (exactness rule 3).
//!
//! Two methods, chosen by [`resample`] and available on their own:
//! - [`resample_axis`]: between axis frames of one lattice (same spacing, directions and
//!   bases `±` axis vectors, origins on multiples of `delta`, as [`Frame::covering`] builds
//!   them). The new endpoints are lattice planes and the work is output-sensitive: a copy,
//!   crop, pad or flip for one axis, and for two axes an exact transposition that compares
//!   neighbouring columns only where their memberships differ.
//! - [`crate::sample::resample_oblique::resample_oblique`]: any other frame, by a top-down walk of a
//!   hierarchy of column groups that stores what all and what any of their columns hold,
//!   so its cost follows the surface of the solid, not its volume.
//!
//! Both return the grid with a depth domain spanning the bounding box of `P(R)` along the
//! new direction, and report what did not fit: [`Resampled::clipped_intervals`] counts the
//! source intervals whose box reaches outside the target frame's cells (the part outside is
//! simply not sampled; a caller that must not crop checks that the count is zero).

use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::geometry::{dot, sub};
use crate::grid::dexel_grid::{assemble, DexelGrid, RAY_ROOM};
use crate::grid::frame::Frame;
use crate::grid::stats::GridStats;
use crate::progress::Progress;
use crate::sample::memory_estimate::{try_filled, try_reserve, try_reserve_exact};

pub use crate::sample::resample_oblique::resample_oblique;

/// Which resampling method ran.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ResampleMethod {
    /// Exact lattice copy or transposition between axis frames of one lattice
    /// ([`resample_axis`]).
    Axis,
    /// Hierarchical exact membership along arbitrary rays ([`resample_oblique`]).
    Oblique,
}

impl ResampleMethod {
    /// A short lower-case name (`"axis"`, `"oblique"`) for reports.
    pub fn as_str(self) -> &'static str {
        match self {
            ResampleMethod::Axis => "axis",
            ResampleMethod::Oblique => "oblique",
        }
    }
}

/// The result of a resampling: the new grid and how it was made.
#[derive(Debug, Clone, PartialEq)]
pub struct Resampled {
    /// `P(R)` sampled along the target frame's rays.
    pub grid: DexelGrid,
    /// The method that ran.
    pub method: ResampleMethod,
    /// Source intervals whose box reaches outside the target frame's cells: the part of
    /// `P(R)` outside them is missing from [`Resampled::grid`]. Zero when the target frame
    /// covers the grid's bounding box (e.g. [`Frame::covering`] of [`GridStats::bbox`]).
    pub clipped_intervals: u64,
}

/// The grid of `P(grid)` along the rays of `target`, by [`resample_axis`] when both frames
/// are axis frames of one lattice ([`same_axis_lattice`]), else by [`resample_oblique`].
///
/// Fails with [`Error::Cancelled`] when `progress` is cancelled and with
/// [`Error::ResourceLimit`] when the result would exceed `2^32` fragments.
pub fn resample(grid: &DexelGrid, target: &Frame, progress: &Progress) -> Result<Resampled> {
    if same_axis_lattice(grid.frame(), target) {
        resample_axis(grid, target, progress)
    } else {
        resample_oblique(grid, target, progress)
    }
}

/// Whether two frames are axis frames of one lattice, so that [`resample_axis`] applies:
/// the same spacing, every direction and basis vector exactly a `±` axis unit vector, and
/// every origin coordinate exactly `n * delta` for an integer `n` (as [`Frame::covering`]
/// makes them along an axis).
pub fn same_axis_lattice(a: &Frame, b: &Frame) -> bool {
    a.delta() == b.delta() && AxisFrame::of(a).is_some() && AxisFrame::of(b).is_some()
}

/// `P(grid)` along the rays of `target` for two axis frames of one lattice (see
/// [`same_axis_lattice`]); fails with [`Error::InvalidParameter`] for other frames.
///
/// Every new endpoint is a lattice plane, at the depth `±(n delta - origin)` of the target
/// frame (the same expression [`crate::dexelize`] evaluates for a vertex on that plane), so
/// boxes with faces on lattice planes resample bit for bit like dexelizing them directly.
/// - Same axis (either sign, any extent): each target ray is one source ray, copied,
///   shifted to the new depth origin and reversed if the direction flips (copy, crop, pad);
///   a depth equal to the `f32` of a lattice plane's depth becomes that plane's depth in
///   the target, so copies are bit exact in both directions.
/// - Different axes: the target ray through the lattice centres `(y_j, z_k)` of a source
///   row crosses the row's columns at the fixed source depth `z_k`; it is inside a column
///   exactly when the column's closed intervals contain `z_k`, so it changes only at cell
///   boundaries. Per row, each column's intervals become ranges of target levels `k`, and
///   merging the ranges of neighbouring columns yields the levels where membership differs,
///   each emitting one endpoint at the boundary between the two columns. Cost: the input
///   fragments plus the output fragments plus the target rays.
pub fn resample_axis(grid: &DexelGrid, target: &Frame, progress: &Progress) -> Result<Resampled> {
    let source = grid.frame();
    let (Some(s), Some(t)) = (AxisFrame::of(source), AxisFrame::of(target)) else {
        return Err(Error::InvalidParameter(
            "axis resampling needs axis-aligned frames with lattice-anchored origins".into(),
        ));
    };
    if source.delta() != target.delta() {
        return Err(Error::InvalidParameter(format!(
            "axis resampling needs one ray spacing; got {} and {}",
            source.delta(),
            target.delta()
        )));
    }
    let domain = target_domain(grid, target);
    let clipped_intervals = count_clipped(grid, target);
    let out = if s.v.axis == t.v.axis {
        progress.start(PHASE, target.rays() as u64);
        same_axis(grid, &s, &t, domain, progress)?
    } else {
        transpose(grid, &s, &t, domain, progress)?
    };
    Ok(Resampled { grid: out, method: ResampleMethod::Axis, clipped_intervals })
}

/// The progress phase of every resampling.
pub(crate) const PHASE: &str = "resample";

/// The depth domain of the resampled grid: the depth range of `P(grid)`'s bounding box
/// along `target`'s direction, from `target`'s origin plane, widened by four `f32` steps of
/// the source depths (the box is computed from `f32` depths, so it may sit that much inside
/// the true extent) and rounded outward to `f32`; `[0, 0]` for an empty grid.
pub(crate) fn target_domain(grid: &DexelGrid, target: &Frame) -> [f32; 2] {
    let bbox = GridStats::of(grid).bbox;
    if bbox.is_empty() {
        return [0.0, 0.0];
    }
    let (o, v) = (target.origin(), target.direction());
    let (lo, hi) = bbox
        .corners()
        .iter()
        .map(|&c| dot(sub(c, o), v))
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), d| (lo.min(d), hi.max(d)));
    let [a, b] = grid.domain();
    let slack = 4.0 * f64::from(f32::EPSILON) * f64::from(a.abs().max(b.abs()));
    crate::grid::dexel_grid::enclosing_domain(lo - slack, hi + slack)
}

/// A depth rounded to `f32` and clamped into the domain (the endpoints lie in it up to the
/// rounding of the arithmetic that placed them).
pub(crate) fn to_depth(x: f64, domain: [f32; 2]) -> f32 {
    (x as f32).clamp(domain[0], domain[1])
}

/// Appends the interval `[a, b]` to the ray that starts at `out[start]`, keeping the grid
/// invariants whatever rounding did: intervals must come in non-decreasing order of `a`;
/// one that is empty after rounding is dropped, one that touches or overlaps the previous
/// one merges with it.
pub(crate) fn push_interval(out: &mut Vec<f32>, start: usize, a: f32, b: f32) {
    if a.partial_cmp(&b) != Some(std::cmp::Ordering::Less) {
        return;
    }
    if out.len() > start {
        let last = out.last_mut().expect("non-empty");
        if a <= *last {
            *last = last.max(b);
            return;
        }
    }
    out.push(a);
    out.push(b);
}

/// Counts the intervals of `grid` whose box reaches outside `target`'s cells, laterally
/// (by more than `1e-7` cell, so boxes flush with the frame's edge are not counted).
pub(crate) fn count_clipped(grid: &DexelGrid, target: &Frame) -> u64 {
    const TOL: f64 = 1e-7;
    let f = grid.frame();
    let (nu, ds, dt) = (f.nu(), f.delta(), target.delta());
    let d = sub(f.origin(), target.origin());
    // A target lateral coordinate (in cells) of the source point (i, j, t) is
    // c0 + i cu + j cw + t cv; its extremes over a box are at the corners.
    let coef = |e| {
        (
            dot(d, e) / dt,
            ds * dot(f.u(), e) / dt,
            ds * dot(f.w(), e) / dt,
            dot(f.direction(), e) / dt,
        )
    };
    let (cx, cy) = (coef(target.u()), coef(target.w()));
    let (nx, ny) = (target.nu() as f64, target.nw() as f64);
    (0..grid.rays())
        .into_par_iter()
        .map(|r| {
            let ray = grid.ray(r);
            if ray.is_empty() {
                return 0;
            }
            let (i, j) = ((r % nu) as f64, (r / nu) as f64);
            let lateral = |c: (f64, f64, f64, f64)| {
                let (a, b) = ((i * c.1).min((i + 1.0) * c.1), (i * c.1).max((i + 1.0) * c.1));
                let (p, q) = ((j * c.2).min((j + 1.0) * c.2), (j * c.2).max((j + 1.0) * c.2));
                (c.0 + a + p, c.0 + b + q)
            };
            let ((xl, xh), (yl, yh)) = (lateral(cx), lateral(cy));
            ray.chunks_exact(2)
                .filter(|p| {
                    let (a, b) = (f64::from(p[0]), f64::from(p[1]));
                    let (xa, xb) = ((a * cx.3).min(b * cx.3), (a * cx.3).max(b * cx.3));
                    let (ya, yb) = ((a * cy.3).min(b * cy.3), (a * cy.3).max(b * cy.3));
                    xl + xa < -TOL || xh + xb > nx + TOL || yl + ya < -TOL || yh + yb > ny + TOL
                })
                .count() as u64
        })
        .sum()
}

/// Builds a grid ray by ray in parallel, in chunks of rays, with per-thread scratch state:
/// `per_ray(scratch, r, out)` appends ray `r`'s endpoints to `out`. Advances `progress` by
/// the rays of each chunk (the caller starts the phase) and stops when it is cancelled.
pub(crate) fn run_rays<S, I, F>(
    frame: Frame,
    domain: [f32; 2],
    progress: &Progress,
    init: I,
    per_ray: F,
) -> Result<DexelGrid>
where
    I: Fn() -> S + Sync + Send,
    F: Fn(&mut S, usize, &mut Vec<f32>) + Sync + Send,
{
    const CHUNK: usize = 1024;
    let rays = frame.rays();
    let chunks = (0..rays.div_ceil(CHUNK))
        .into_par_iter()
        .map_init(&init, |scratch, c| {
            progress.check()?;
            let (lo, hi) = (c * CHUNK, ((c + 1) * CHUNK).min(rays));
            let mut counts = Vec::new();
            try_reserve_exact(&mut counts, hi - lo, "a chunk of rays' counts")?;
            let mut out = Vec::new();
            for r in lo..hi {
                try_reserve(&mut out, RAY_ROOM, "the endpoints of a chunk of rays")?;
                let before = out.len();
                per_ray(scratch, r, &mut out);
                counts.push((out.len() - before) as u32);
            }
            progress.advance(PHASE, (hi - lo) as u64)?;
            Ok((counts, out))
        })
        .collect::<Result<Vec<_>>>()?;
    assemble(frame, domain, chunks)
}

/// One frame axis as a world axis (0, 1, 2 for x, y, z) and a sign.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct AxisDir {
    axis: usize,
    sign: i64,
}

impl AxisDir {
    /// The axis of a vector that is exactly `±` a unit axis vector.
    fn of(e: [f64; 3]) -> Option<AxisDir> {
        let mut found = None;
        for (k, &c) in e.iter().enumerate() {
            if c == 1.0 || c == -1.0 {
                if found.is_some() {
                    return None;
                }
                found = Some(AxisDir { axis: k, sign: c as i64 });
            } else if c != 0.0 {
                return None;
            }
        }
        found
    }
}

/// An axis frame on the lattice of multiples of its spacing: the world axes of `u`, `w`,
/// `v`, and the origin as integer multiples of `delta`.
#[derive(Debug, Clone, Copy)]
struct AxisFrame {
    u: AxisDir,
    w: AxisDir,
    v: AxisDir,
    /// `origin[k] = lattice[k] * delta` exactly.
    lattice: [i64; 3],
    origin: [f64; 3],
    delta: f64,
    nu: usize,
    nw: usize,
    frame: Frame,
}

impl AxisFrame {
    fn of(f: &Frame) -> Option<AxisFrame> {
        let (u, w, v) = (AxisDir::of(f.u())?, AxisDir::of(f.w())?, AxisDir::of(f.direction())?);
        let delta = f.delta();
        let mut lattice = [0i64; 3];
        for (k, &o) in f.origin().iter().enumerate() {
            let n = (o / delta).round();
            if !(n.abs() < 9e15 && n * delta == o) {
                return None;
            }
            lattice[k] = n as i64;
        }
        Some(AxisFrame {
            u,
            w,
            v,
            lattice,
            origin: f.origin(),
            delta,
            nu: f.nu(),
            nw: f.nw(),
            frame: *f,
        })
    }

    /// The world cell index (cell `[m delta, (m + 1) delta)`) of lateral index `i` along `d`.
    fn world_cell(&self, d: AxisDir, i: i64) -> i64 {
        let n = self.lattice[d.axis];
        if d.sign > 0 {
            n + i
        } else {
            n - 1 - i
        }
    }

    /// The lateral index along `d` of world cell `m` (inverse of [`AxisFrame::world_cell`]).
    fn local_cell(&self, d: AxisDir, m: i64) -> i64 {
        let n = self.lattice[d.axis];
        if d.sign > 0 {
            m - n
        } else {
            n - 1 - m
        }
    }

    /// The depth of the world coordinate `x` along the frame's direction axis.
    fn depth_of(&self, x: f64) -> f64 {
        self.v.sign as f64 * (x - self.origin[self.v.axis])
    }
}

/// Same direction axis: each target ray is one source ray (or none), shifted and maybe
/// reversed. Depths on lattice planes map to the same planes (see [`resample_axis`]).
fn same_axis(
    grid: &DexelGrid,
    s: &AxisFrame,
    t: &AxisFrame,
    domain: [f32; 2],
    progress: &Progress,
) -> Result<DexelGrid> {
    let d = s.v.axis;
    let flip = s.v.sign != t.v.sign;
    let factor = if flip { -1.0 } else { 1.0 };
    // t_t = s_t (O_s + s_s t_s - O_t) = s_t s_s t_s + s_t (O_s - O_t); exactly t_s when the
    // depth origins agree.
    let offset = t.v.sign as f64 * (s.origin[d] - t.origin[d]);
    let swap = s.u.axis != t.u.axis;
    run_rays(
        t.frame,
        domain,
        progress,
        || (),
        |_, r, out| {
            let (it, jt) = ((r % t.nu) as i64, (r / t.nu) as i64);
            let (mu, mw) = (t.world_cell(t.u, it), t.world_cell(t.w, jt));
            let (mu, mw) = if swap { (mw, mu) } else { (mu, mw) };
            let (is, js) = (s.local_cell(s.u, mu), s.local_cell(s.w, mw));
            if is < 0 || js < 0 || is >= s.nu as i64 || js >= s.nw as i64 {
                return;
            }
            let ray = grid.ray(js as usize * s.nu + is as usize);
            let conv = |x: f32| {
                // A depth that is the f32 of a lattice plane's depth becomes that plane's depth
                // in the target (so copies between frames of one lattice are bit exact both
                // ways); any other depth is shifted.
                let m = ((s.origin[d] + s.v.sign as f64 * f64::from(x)) / s.delta).round();
                let plane = m * s.delta;
                if s.depth_of(plane) as f32 == x {
                    to_depth(t.depth_of(plane), domain)
                } else {
                    to_depth(f64::from(x) * factor + offset, domain)
                }
            };
            let start = out.len();
            if flip {
                for p in ray.chunks_exact(2).rev() {
                    push_interval(out, start, conv(p[1]), conv(p[0]));
                }
            } else {
                for p in ray.chunks_exact(2) {
                    push_interval(out, start, conv(p[0]), conv(p[1]));
                }
            }
        },
    )
}

/// One source line's contribution to the transposition: per target level `k`, the
/// boundary indices `p` (between positions `p - 1` and `p` of the line) where the target
/// ray `(line, k)` changes membership, in increasing `p`.
#[derive(Default)]
struct LineEvents {
    /// `levels + 1` offsets into `boundaries`, or empty when the line emits nothing.
    offsets: Vec<u32>,
    boundaries: Vec<u32>,
}

/// Per-thread buffers of the transposition.
#[derive(Default)]
struct LineScratch {
    previous: Vec<u32>,
    current: Vec<u32>,
    xor: Vec<u32>,
    events: Vec<(u32, u32)>,
}

/// Different direction axes: the target rays run along one lateral axis of the source.
///
/// Naming: the target rays run along world axis `A`; the source lateral axis along `A`
/// orders the *positions* `p` of a source *line*, the other source lateral axis (world
/// axis `B`) indexes the lines, and the source depth axis `D` is the target's other
/// lateral axis, whose cells are the target *levels* `k`.
fn transpose(
    grid: &DexelGrid,
    s: &AxisFrame,
    t: &AxisFrame,
    domain: [f32; 2],
    progress: &Progress,
) -> Result<DexelGrid> {
    let a = t.v.axis;
    let (pos, line, pos_stride, line_stride, n_pos, n_lines) = if s.u.axis == a {
        (s.u, s.w, 1, s.nu, s.nu, s.nw)
    } else {
        (s.w, s.u, s.nu, 1, s.nw, s.nu)
    };
    // Which target lateral index follows B (the lines) and which D (the levels).
    let b_is_u = t.u.axis == line.axis;
    let (tb, td, n_b, n_k) = if b_is_u { (t.u, t.w, t.nu, t.nw) } else { (t.w, t.u, t.nw, t.nu) };
    let delta = s.delta;

    // Target depth of the boundary between positions p - 1 and p: a lattice plane.
    let boundary: Vec<f32> = (0..=n_pos as i64)
        .map(|p| {
            let m = if pos.sign > 0 { s.lattice[a] + p } else { s.lattice[a] - p };
            to_depth(t.depth_of(m as f64 * delta), domain)
        })
        .collect();
    let ascending = pos.sign == t.v.sign;

    // Source depth of the centre of target level k, monotone in k.
    let centre = |k: i64| s.depth_of((t.world_cell(td, k) as f64 + 0.5) * delta);
    let increasing = s.v.sign == td.sign;
    let c0 = centre(0);
    let slope = if increasing { delta } else { -delta };
    let n_k64 = n_k as i64;
    // The first level in [0, n_k] where the monotone (false then true) predicate holds,
    // n_k if none; found from an estimate of the level nearest `x` and a short walk.
    let first = |x: f64, pred: &dyn Fn(f64) -> bool| -> u32 {
        let est = ((x - c0) / slope).floor();
        let mut k = if est.is_nan() { 0 } else { est.clamp(0.0, n_k as f64) as i64 };
        let holds = |k: i64| k >= n_k64 || pred(centre(k));
        if holds(k) {
            while k > 0 && holds(k - 1) {
                k -= 1;
            }
        } else {
            while !holds(k) {
                k += 1;
            }
        }
        k as u32
    };
    // The half-open range of levels whose centre lies in the closed interval [lo, hi].
    let levels = |lo: f32, hi: f32| -> (u32, u32) {
        let (lo, hi) = (f64::from(lo), f64::from(hi));
        if increasing {
            (first(lo, &|c| c >= lo), first(hi, &|c| c > hi))
        } else {
            (first(hi, &|c| c <= hi), first(lo, &|c| c < lo))
        }
    };
    // Sorted toggles (half-open level ranges, touching ranges joined) of one column.
    let toggles = |column: &[f32], out: &mut Vec<u32>| {
        out.clear();
        let mut add = |(k0, k1): (u32, u32)| {
            if k0 >= k1 {
                return;
            }
            if out.last() == Some(&k0) {
                *out.last_mut().expect("non-empty") = k1;
            } else {
                out.push(k0);
                out.push(k1);
            }
        };
        if increasing {
            column.chunks_exact(2).for_each(|p| add(levels(p[0], p[1])));
        } else {
            column.chunks_exact(2).rev().for_each(|p| add(levels(p[0], p[1])));
        }
    };

    progress.start(PHASE, (n_lines + t.nu * t.nw) as u64);
    const LINES: usize = 64;
    let lines: Vec<LineEvents> = (0..n_lines.div_ceil(LINES))
        .into_par_iter()
        .map_init(LineScratch::default, |sc, c| {
            progress.check()?;
            let range = c * LINES..((c + 1) * LINES).min(n_lines);
            let mut done = Vec::with_capacity(range.len());
            for l in range.clone() {
                let target_b = t.local_cell(tb, s.world_cell(line, l as i64));
                if target_b < 0 || target_b >= n_b as i64 {
                    done.push(LineEvents::default());
                    continue;
                }
                let column = |p: usize| grid.ray(l * line_stride + p * pos_stride);
                done.push(line_events(n_pos, n_k, column, &toggles, sc)?);
            }
            progress.advance(PHASE, range.len() as u64)?;
            Ok(done)
        })
        .collect::<Result<Vec<_>>>()?
        .into_iter()
        .flatten()
        .collect();

    run_rays(
        t.frame,
        domain,
        progress,
        || (),
        |_, r, out| {
            let (it, jt) = ((r % t.nu) as i64, (r / t.nu) as i64);
            let (b, k) = if b_is_u { (it, jt as usize) } else { (jt, it as usize) };
            let l = s.local_cell(line, t.world_cell(tb, b));
            if l < 0 || l >= n_lines as i64 {
                return;
            }
            let events = &lines[l as usize];
            if events.offsets.is_empty() {
                return;
            }
            let ps = &events.boundaries[events.offsets[k] as usize..events.offsets[k + 1] as usize];
            let start = out.len();
            if ascending {
                for q in ps.chunks_exact(2) {
                    push_interval(out, start, boundary[q[0] as usize], boundary[q[1] as usize]);
                }
            } else {
                for q in ps.chunks_exact(2).rev() {
                    push_interval(out, start, boundary[q[1] as usize], boundary[q[0] as usize]);
                }
            }
        },
    )
}

/// The membership changes of one source line: neighbouring columns `p - 1` and `p`
/// (empty beyond the ends) differ exactly on the symmetric difference of their level
/// ranges, found by merging their sorted toggles; each level there emits boundary `p`. The
/// events, which grow with the result, are reserved fallibly ([`Error::OutOfMemory`]).
fn line_events<'g>(
    n_pos: usize,
    n_k: usize,
    column: impl Fn(usize) -> &'g [f32],
    toggles: &impl Fn(&[f32], &mut Vec<u32>),
    sc: &mut LineScratch,
) -> Result<LineEvents> {
    let LineScratch { previous, current, xor, events } = sc;
    previous.clear();
    events.clear();
    for p in 0..=n_pos {
        if p < n_pos {
            toggles(column(p), current);
        } else {
            current.clear();
        }
        xor.clear();
        let (mut i, mut j) = (0, 0);
        while i < previous.len() && j < current.len() {
            match previous[i].cmp(&current[j]) {
                std::cmp::Ordering::Less => {
                    xor.push(previous[i]);
                    i += 1;
                }
                std::cmp::Ordering::Greater => {
                    xor.push(current[j]);
                    j += 1;
                }
                std::cmp::Ordering::Equal => {
                    i += 1;
                    j += 1;
                }
            }
        }
        xor.extend_from_slice(&previous[i..]);
        xor.extend_from_slice(&current[j..]);
        for q in xor.chunks_exact(2) {
            try_reserve(events, (q[1] - q[0]) as usize, "the boundaries of a line")?;
            events.extend((q[0]..q[1]).map(|k| (k, p as u32)));
        }
        std::mem::swap(previous, current);
    }
    if events.is_empty() {
        return Ok(LineEvents::default());
    }
    // Counting sort by level, stable: boundaries stay in increasing p.
    let mut offsets = try_filled(n_k + 1, 0u32, "the boundary offsets of a line")?;
    for &(k, _) in events.iter() {
        offsets[k as usize + 1] += 1;
    }
    for k in 0..n_k {
        offsets[k + 1] += offsets[k];
    }
    let mut fill = try_filled(n_k + 1, 0u32, "the boundary offsets of a line")?;
    fill.copy_from_slice(&offsets);
    let mut boundaries = try_filled(events.len(), 0u32, "the boundaries of a line")?;
    for &(k, p) in events.iter() {
        boundaries[fill[k as usize] as usize] = p;
        fill[k as usize] += 1;
    }
    Ok(LineEvents { offsets, boundaries })
}

/// Helpers shared by the resampling tests.
#[cfg(test)]
pub(crate) mod testing {
    use crate::geometry::Vec3;
    use crate::grid::dexel_grid::DexelGrid;
    use crate::grid::frame::Frame;
    use crate::grid::ray_set_ops::{combine_rays, SetOp};
    use crate::mesh::primitives::{cuboid, merge};
    use crate::mesh::{Mesh, MeshBuffer};
    use crate::progress::Progress;
    use crate::sample::dexelize_mesh::{dexelize, DexelizeOptions};

    /// xorshift64*: deterministic test randomness.
    pub struct Rng(pub u64);

    impl Rng {
        pub fn next(&mut self) -> u64 {
            self.0 ^= self.0 >> 12;
            self.0 ^= self.0 << 25;
            self.0 ^= self.0 >> 27;
            self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
        }

        /// Uniform in `[0, 1)`.
        pub fn unit(&mut self) -> f64 {
            (self.next() >> 11) as f64 / (1u64 << 53) as f64
        }

        /// Uniform integer in `[lo, hi)`.
        pub fn int(&mut self, lo: i64, hi: i64) -> i64 {
            lo + (self.next() % (hi - lo) as u64) as i64
        }

        /// A uniformly random unit vector.
        pub fn direction(&mut self) -> Vec3 {
            loop {
                let v = [0; 3].map(|_| 2.0 * self.unit() - 1.0);
                let n = crate::geometry::norm(v);
                if n > 0.1 && n <= 1.0 {
                    return v.map(|c| c / n);
                }
            }
        }
    }

    /// `count` boxes whose faces lie on the lattice planes `m * delta` (some overlapping,
    /// some touching).
    pub fn lattice_boxes(rng: &mut Rng, delta: f64, count: usize) -> MeshBuffer {
        let parts: Vec<MeshBuffer> = (0..count)
            .map(|_| {
                let lo = [0; 3].map(|_| rng.int(0, 24));
                let size = [0; 3].map(|_| rng.int(1, 10));
                cuboid(
                    lo.map(|m| m as f64 * delta),
                    [0, 1, 2].map(|k| (lo[k] + size[k]) as f64 * delta),
                )
            })
            .collect();
        merge(&parts)
    }

    /// `count` boxes with arbitrary real corners in `[0, extent]^3`.
    pub fn random_boxes(rng: &mut Rng, extent: f64, count: usize) -> MeshBuffer {
        let parts: Vec<MeshBuffer> = (0..count)
            .map(|_| {
                let lo = [0; 3].map(|_| rng.unit() * 0.7 * extent);
                let hi = lo.map(|c| c + (0.05 + 0.25 * rng.unit()) * extent);
                cuboid(lo, hi)
            })
            .collect();
        merge(&parts)
    }

    pub fn dexel(buffer: &MeshBuffer, frame: &Frame) -> DexelGrid {
        let mesh = Mesh::new(buffer.clone()).unwrap();
        let d = dexelize(&mesh, frame, &DexelizeOptions::default(), &Progress::new()).unwrap();
        assert_eq!(d.unbalanced_rays, 0);
        d.grid
    }

    /// The grid passes every invariant check of [`DexelGrid::from_parts`]: in particular no
    /// ray has an odd number of endpoints.
    pub fn assert_valid(g: &DexelGrid) {
        let rebuilt = DexelGrid::from_parts(
            *g.frame(),
            g.domain(),
            g.offsets().to_vec(),
            g.depths().to_vec(),
        );
        assert!(rebuilt.is_ok(), "{:?}", rebuilt.err());
    }

    fn length(ray: &[f32]) -> f64 {
        ray.chunks_exact(2).map(|p| f64::from(p[1]) - f64::from(p[0])).sum()
    }

    /// The surface area of `P(R)`: `2 delta^2` of caps per interval, plus `delta` times the
    /// length of the symmetric difference of every pair of face-neighbouring columns (a
    /// column beyond the frame is empty).
    pub fn area(g: &DexelGrid) -> f64 {
        let f = g.frame();
        let (nu, nw, delta) = (f.nu(), f.nw(), f.delta());
        let (mut side, mut u, mut i) = (0.0, Vec::new(), Vec::new());
        let mut xor = |a: &[f32], b: &[f32]| {
            u.clear();
            i.clear();
            combine_rays(SetOp::Union, a, b, &mut u);
            combine_rays(SetOp::Intersection, a, b, &mut i);
            length(&u) - length(&i)
        };
        for y in 0..nw {
            for x in 0..nu {
                let c = g.ray(y * nu + x);
                let right = if x + 1 < nu { g.ray(y * nu + x + 1) } else { &[] };
                let up = if y + 1 < nw { g.ray((y + 1) * nu + x) } else { &[] };
                side += xor(c, right) + xor(c, up);
                if x == 0 {
                    side += length(c);
                }
                if y == 0 {
                    side += length(c);
                }
            }
        }
        2.0 * delta * delta * g.intervals() as f64 + delta * side
    }

    /// The two one-sided distances between `P(R)` and the ball `(c, r)`: how far `P(R)`
    /// reaches outside the ball (exact: the largest excess over the corners of its boxes),
    /// and how far points of the sphere (and of three inner shells) are from `P(R)`
    /// (sampled at Fibonacci points, against the boxes of the rays within 4 cells).
    pub fn distances_to_ball(g: &DexelGrid, c: Vec3, r: f64, samples: usize) -> (f64, f64) {
        let f = g.frame();
        let (nu, nw, delta) = (f.nu(), f.nw(), f.delta());
        let (o, u, w, v) = (f.origin(), f.u(), f.w(), f.direction());
        let mut outside = 0f64;
        for ray in 0..g.rays() {
            let (i, j) = ((ray % nu) as f64, (ray / nu) as f64);
            for p in g.ray(ray).chunks_exact(2) {
                for a in [i, i + 1.0] {
                    for b in [j, j + 1.0] {
                        for t in [f64::from(p[0]), f64::from(p[1])] {
                            let q = [0, 1, 2].map(|k| {
                                o[k] + a * delta * u[k] + b * delta * w[k] + t * v[k] - c[k]
                            });
                            outside = outside.max(crate::geometry::norm(q) - r);
                        }
                    }
                }
            }
        }
        let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
        let mut inside = 0f64;
        for shell in [r, r - delta, r - 2.0 * delta, 0.5 * r] {
            for s in 0..samples {
                let z = 1.0 - 2.0 * (s as f64 + 0.5) / samples as f64;
                let (rho, phi) = ((1.0 - z * z).sqrt(), golden * s as f64);
                let p = [
                    c[0] + shell * rho * phi.cos(),
                    c[1] + shell * rho * phi.sin(),
                    c[2] + shell * z,
                ];
                let (x, y, t) = f.to_local(p);
                let (x, y) = (x + 0.5, y + 0.5);
                let mut best = f64::INFINITY;
                const K: i64 = 4;
                for j in y.floor() as i64 - K..=y.floor() as i64 + K {
                    for i in x.floor() as i64 - K..=x.floor() as i64 + K {
                        if i < 0 || j < 0 || i >= nu as i64 || j >= nw as i64 {
                            continue;
                        }
                        let di = (i as f64 - x).max(x - (i + 1) as f64).max(0.0) * delta;
                        let dj = (j as f64 - y).max(y - (j + 1) as f64).max(0.0) * delta;
                        for q in g.ray(j as usize * nu + i as usize).chunks_exact(2) {
                            let dt = (f64::from(q[0]) - t).max(t - f64::from(q[1])).max(0.0);
                            best = best.min((di * di + dj * dj + dt * dt).sqrt());
                        }
                    }
                }
                inside = inside.max(best.min(K as f64 * delta));
            }
        }
        (outside.max(0.0), inside)
    }
}

#[cfg(test)]
mod tests {
    use super::testing::*;
    use super::*;
    use crate::geometry::Aabb;
    use crate::grid::frame::Axis;
    use crate::mesh::primitives::{icosphere, torus};
    use crate::mesh::Mesh;

    const AXES: [[f64; 3]; 6] = [
        [1.0, 0.0, 0.0],
        [-1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, -1.0, 0.0],
        [0.0, 0.0, 1.0],
        [0.0, 0.0, -1.0],
    ];

    fn same_rays(a: &DexelGrid, b: &DexelGrid) -> bool {
        a.frame() == b.frame()
            && a.offsets() == b.offsets()
            && a.depths().iter().zip(b.depths()).all(|(x, y)| x.to_bits() == y.to_bits())
    }

    #[test]
    fn transposition_is_exact() {
        let progress = Progress::new();
        for (seed, delta) in [(1u64, 0.1), (2, 0.125), (3, 0.05), (4, 0.3)] {
            let mut rng = Rng(seed.wrapping_mul(0x9e37_79b9_7f4a_7c15));
            let boxes = lattice_boxes(&mut rng, delta, 14);
            let bbox = Mesh::new(boxes.clone()).unwrap().bbox();
            let frame = |axis: Axis| Frame::axis_covering(&bbox, axis, delta, delta).unwrap();
            let (fx, fy, fz) = (frame(Axis::X), frame(Axis::Y), frame(Axis::Z));
            let gz = dexel(&boxes, &fz);
            let rx = resample(&gz, &fx, &progress).unwrap();
            assert_eq!((rx.method, rx.clipped_intervals), (ResampleMethod::Axis, 0));
            let ry = resample(&rx.grid, &fy, &progress).unwrap();
            let rz = resample(&ry.grid, &fz, &progress).unwrap();
            // z -> x -> y -> z reproduces the input bit for bit, and each step equals
            // dexelizing the boxes directly in its frame.
            assert!(same_rays(&rz.grid, &gz), "round trip, delta {delta}");
            assert!(same_rays(&rx.grid, &dexel(&boxes, &fx)), "z -> x, delta {delta}");
            assert!(same_rays(&ry.grid, &dexel(&boxes, &fy)), "x -> y, delta {delta}");
            let volume = GridStats::of(&gz).volume;
            for g in [&rx.grid, &ry.grid, &rz.grid] {
                assert_valid(g);
                let v = GridStats::of(g).volume;
                if delta == 0.125 {
                    assert_eq!(v, volume, "dyadic spacing: exact volumes");
                } else {
                    assert!((v - volume).abs() <= 1e-6 * volume, "{v} vs {volume}");
                }
            }
            // Every pair of signed axis frames, against direct dexelization.
            let frames: Vec<Frame> =
                AXES.iter().map(|&d| Frame::covering(&bbox, d, delta, delta).unwrap()).collect();
            let direct: Vec<DexelGrid> = frames.iter().map(|f| dexel(&boxes, f)).collect();
            for (a, src) in direct.iter().enumerate() {
                for (b, dst) in frames.iter().enumerate() {
                    let r = resample_axis(src, dst, &progress).unwrap();
                    assert!(same_rays(&r.grid, &direct[b]), "{:?} -> {:?}", AXES[a], AXES[b]);
                    assert_eq!(r.clipped_intervals, 0);
                }
            }
        }
    }

    #[test]
    fn axis_copy_crop_pad_and_flip() {
        let progress = Progress::new();
        let delta = 0.1;
        let boxes = lattice_boxes(&mut Rng(77), delta, 10);
        let bbox = Mesh::new(boxes.clone()).unwrap().bbox();
        let fz = Frame::axis_covering(&bbox, Axis::Z, delta, delta).unwrap();
        let gz = dexel(&boxes, &fz);
        // Identity: the same arrays.
        let same = resample(&gz, &fz, &progress).unwrap();
        assert!(same_rays(&same.grid, &gz));
        // Pad: a wider frame on the same lattice holds the same rays, moved.
        let wide = Frame::axis_covering(&bbox, Axis::Z, delta, 7.0 * delta).unwrap();
        let padded = resample(&gz, &wide, &progress).unwrap();
        assert_eq!(padded.clipped_intervals, 0);
        assert!(same_rays(&padded.grid, &dexel(&boxes, &wide)));
        assert_eq!(padded.grid.depths().len(), gz.depths().len());
        // Crop, along the same axis and across: what is inside equals direct dexelization,
        // what is outside is counted.
        let small = Aabb {
            min: [0, 1, 2].map(|k| bbox.min[k] + 0.3 * (bbox.max[k] - bbox.min[k])),
            max: [0, 1, 2].map(|k| bbox.min[k] + 0.6 * (bbox.max[k] - bbox.min[k])),
        };
        for axis in [Axis::Z, Axis::X, Axis::Y] {
            let crop = Frame::axis_covering(&small, axis, delta, 0.0).unwrap();
            let r = resample(&gz, &crop, &progress).unwrap();
            assert!(r.clipped_intervals > 0);
            assert!(same_rays(&r.grid, &dexel(&boxes, &crop)), "{axis:?}");
        }
        // Flip: -z reverses every ray; flipping back restores it.
        let fm = Frame::covering(&bbox, [0.0, 0.0, -1.0], delta, delta).unwrap();
        let flipped = resample(&gz, &fm, &progress).unwrap();
        assert!(same_rays(&flipped.grid, &dexel(&boxes, &fm)));
        let back = resample(&flipped.grid, &fz, &progress).unwrap().grid;
        for r in 0..gz.rays() {
            if back.ray(r) != gz.ray(r) {
                println!("ray {r}: {:?} vs {:?}", back.ray(r), gz.ray(r));
            }
        }
        assert!(same_rays(&back, &gz));
        // Frames off the lattice are not axis pairs.
        let shifted = Frame::new(
            fz.direction(),
            fz.u(),
            fz.w(),
            [fz.origin()[0] + 0.5 * delta, fz.origin()[1], fz.origin()[2]],
            delta,
            fz.nu(),
            fz.nw(),
        )
        .unwrap();
        assert!(!same_axis_lattice(&fz, &shifted));
        assert!(resample_axis(&gz, &shifted, &progress).is_err());
        assert_eq!(resample(&gz, &shifted, &progress).unwrap().method, ResampleMethod::Oblique);
    }

    #[test]
    fn ties_follow_closed_intervals_and_half_open_cells() {
        // Dyadic spacing: an interval ending exactly at lattice centres. Rays through those
        // centres are inside (closed intervals), by both methods.
        let progress = Progress::new();
        let b = Aabb { min: [0.0; 3], max: [1.0; 3] };
        let fz = Frame::axis_covering(&b, Axis::Z, 0.25, 0.0).unwrap();
        let (n, column) = (fz.nu(), 5);
        let mut offsets = vec![0u32];
        let mut depths = Vec::new();
        for r in 0..fz.rays() {
            if r == column {
                depths.extend([0.125f32, 0.375]);
            }
            offsets.push(depths.len() as u32);
        }
        let g = DexelGrid::from_parts(fz, [0.0, 1.0], offsets, depths).unwrap();
        let fx = Frame::axis_covering(&b, Axis::X, 0.25, 0.0).unwrap();
        for r in [resample_axis(&g, &fx, &progress), resample_oblique(&g, &fx, &progress)] {
            let r = r.unwrap();
            // x rays: u = y, w = z; the column is at (x, y) = (1, 1); levels z = 0, 1.
            let (x, y) = (column % n, column / n);
            for k in 0..fx.nw() {
                let ray = r.grid.ray(k * fx.nu() + y);
                if k <= 1 {
                    assert_eq!(ray, [x as f32 * 0.25, (x + 1) as f32 * 0.25], "{:?}", r.method);
                } else {
                    assert!(ray.is_empty());
                }
            }
            assert_eq!(r.grid.intervals(), 2);
        }
        // A ray exactly on the boundary between two columns, parallel to them, belongs to
        // the column with the larger index.
        for (full, expect) in [(0usize, 0usize), (1, 2)] {
            let f =
                Frame::new([0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0; 3], 1.0, 2, 1)
                    .unwrap();
            let mut offsets = vec![0u32, 0, 0];
            offsets[full + 1] = 2;
            if full == 0 {
                offsets[2] = 2;
            }
            let g = DexelGrid::from_parts(f, [0.0, 1.0], offsets, vec![0.0, 1.0]).unwrap();
            let on = Frame::new(f.direction(), f.u(), f.w(), [0.5, 0.0, 0.0], 1.0, 1, 1).unwrap();
            let r = resample(&g, &on, &progress).unwrap();
            assert_eq!(r.method, ResampleMethod::Oblique);
            assert_eq!(r.grid.fragments(), expect, "column {full} full");
        }
    }

    #[test]
    fn empty_grids_and_cancellation() {
        let progress = Progress::new();
        let b = Aabb { min: [0.0; 3], max: [1.0; 3] };
        let fz = Frame::axis_covering(&b, Axis::Z, 0.1, 0.0).unwrap();
        let empty = DexelGrid::empty(fz, [0.0, 1.0]);
        for target in [Frame::axis_covering(&b, Axis::X, 0.1, 0.0).unwrap(), {
            Frame::covering(&b, [0.3, 0.2, 0.9], 0.1, 0.0).unwrap()
        }] {
            let r = resample(&empty, &target, &progress).unwrap();
            assert_eq!((r.grid.fragments(), r.grid.rays()), (0, target.rays()));
            assert_valid(&r.grid);
        }
        let g = dexel(&icosphere([0.5; 3], 0.4, 2), &fz);
        let cancelled = Progress::new();
        cancelled.cancel();
        for target in [Frame::axis_covering(&b, Axis::X, 0.1, 0.0).unwrap(), fz, {
            Frame::covering(&b, [0.3, 0.2, 0.9], 0.1, 0.0).unwrap()
        }] {
            assert_eq!(resample(&g, &target, &cancelled).unwrap_err(), Error::Cancelled);
        }
    }

    /// The acceptance criterion: through 20 random frames and back, every grid is valid (no
    /// ray with an odd number of endpoints, every CSR invariant) and no step changes the
    /// volume by more than the Lemma 1 distance times the surface area.
    #[test]
    fn no_leaks_through_random_directions() {
        let progress = Progress::new();
        let delta = 0.05;
        let solids = [
            ("lattice boxes", lattice_boxes(&mut Rng(5), 0.1, 12)),
            ("random boxes", random_boxes(&mut Rng(6), 2.0, 12)),
            ("icosphere", icosphere([0.2, -0.1, 0.3], 0.9, 3)),
            ("torus", torus([0.0, 0.0, 0.0], 0.8, 0.3, 48, 24)),
        ];
        for (name, solid) in solids {
            let mut rng = Rng(name.len() as u64 * 7919 + 1);
            let bbox = Mesh::new(solid.clone()).unwrap().bbox();
            let first = Frame::axis_covering(&bbox, Axis::Z, delta, delta).unwrap();
            let mut g = dexel(&solid, &first);
            let (mut worst, mut total) = (0f64, 0f64);
            for step in 0..=20 {
                let direction = if step < 20 { rng.direction() } else { first.direction() };
                let frame =
                    Frame::covering(&GridStats::of(&g).bbox, direction, delta, delta).unwrap();
                let r = resample(&g, &frame, &progress).unwrap();
                assert_eq!(r.clipped_intervals, 0);
                assert_valid(&r.grid);
                // Lemma 1 bounds the Hausdorff distance between P(R) and the resampled
                // volume by 1.44 delta, so the volumes differ by at most that distance times
                // the area of the surface they straddle. The area is P(R)'s own (computed
                // from the grid), not the mesh's: P(R) is the solid being resampled, and its
                // staircase area is the one the sampling differences lie along (larger than
                // the mesh's by up to sqrt(3) on oblique faces, so the bound is honest).
                let (v_in, v_out) = (GridStats::of(&g).volume, GridStats::of(&r.grid).volume);
                let bound = 1.44 * delta * area(&g);
                let change = (v_out - v_in).abs();
                assert!(change <= bound, "{name} step {step}: |{v_out} - {v_in}| > {bound}");
                worst = worst.max(change / bound);
                total += (v_out - v_in) / v_in;
                g = r.grid;
            }
            println!("{name}: worst step uses {:.3} of the bound, drift {total:+.4}", worst);
        }
    }

    /// The error the resampling adds (paper Lemma 1: 1.44 delta), measured on a sphere.
    #[test]
    fn resampling_error_on_a_sphere() {
        let progress = Progress::new();
        let (c, radius, delta) = ([0.1, -0.2, 0.05], 1.0, 0.02);
        let sphere = icosphere(c, radius, 5);
        let bbox = Mesh::new(sphere.clone()).unwrap().bbox();
        let fz = Frame::axis_covering(&bbox, Axis::Z, delta, delta).unwrap();
        let source = dexel(&sphere, &fz);
        let (so, si) = distances_to_ball(&source, c, radius, 20_000);
        let source_error = so.max(si);
        println!(
            "source (z, delta {delta}): outside {:.3} delta, inside {:.3} delta",
            so / delta,
            si / delta
        );
        let dirs =
            [[0.3, 0.5, 0.8], [1.0, 1.0, 1.0], [-1.0, 2.0, 0.5], [0.0, -0.6, 0.8], [1.0, 0.0, 0.0]];
        for d in dirs {
            let frame = Frame::covering(&bbox, d, delta, 2.0 * delta).unwrap();
            let r = resample(&source, &frame, &progress).unwrap();
            let (o, i) = distances_to_ball(&r.grid, c, radius, 20_000);
            // Along each ray: endpoints against the analytic chord, where the ray meets the
            // sphere at an angle (|n . v| >= 0.5; grazing rays amplify any lateral error).
            let (f, mut along) = (r.grid.frame(), 0f64);
            for ray in 0..r.grid.rays() {
                let p = f.point(ray % f.nu(), ray / f.nu(), 0.0);
                let q = sub(p, c);
                let b = dot(q, f.direction());
                let disc = b * b - (dot(q, q) - radius * radius);
                let depths = r.grid.ray(ray);
                if disc <= 0.0 || depths.len() != 2 {
                    continue;
                }
                let h = disc.sqrt();
                if h / radius < 0.5 {
                    continue;
                }
                let (t0, t1) = (-b - h, -b + h);
                along = along.max((f64::from(depths[0]) - t0).abs());
                along = along.max((f64::from(depths[1]) - t1).abs());
            }
            println!(
                "{d:?} ({}): outside {:.3} delta, inside {:.3} delta, along non-grazing rays {:.3} delta",
                r.method.as_str(),
                o / delta,
                i / delta,
                along / delta
            );
            assert!(o.max(i) <= 1.44 * delta + source_error, "{d:?}: {o} {i}");
        }
    }
}
