//! Oblique resampling: `P(R)` sampled along the rays of any frame, at a cost that follows
//! the surface of the solid rather than its volume.
//!
//! **Membership.** A target ray is the line `p(t) = c + t v'`. In source coordinates its
//! lateral position in cells `(x(t), y(t))` and its source depth `s(t)` are linear in `t`.
//! The point `p(t)` is in `P(R)` iff the column `(floor x, floor y)` (half-open cells: a
//! point on a boundary belongs to the larger index) has an interval `[a, b]` with
//! `a <= s(t) <= b`. Each geometric plane has one parameter, computed by one expression
//! wherever it is needed: the column boundary `x = n` at `(n - x0) (1 / dx)`, likewise for
//! `y`, and the depth plane `s = a` at `(a - s0) (1 / ds)`. The inside set of a ray is a
//! union of closed pieces whose shared ends are bitwise equal, so boxes that touch along
//! the ray merge and nothing leaks: every ray gets sorted, disjoint intervals by
//! construction.
//!
//! **Hierarchy** (the paper's hierarchical dexels, Fig. 5). Level 0 is the grid; a node of
//! level `L` covers the columns of a `2^L x 2^L` block (clipped to the grid) and stores
//! `full`, the intervals common to all its columns (their intersection), and `any`, their
//! union (coarsened, by closing its smallest gaps, when it exceeds [`CAP`] intervals; `full`
//! then keeps its [`CAP`] longest intervals: still a subset). For a target ray the walk is
//! top-down from the root: within the parameter range `[t0, t1]` where the ray's
//! projection crosses a node, where `s(t)` lies in `full` the ray is inside (one piece,
//! however many columns it crosses), where it lies outside `any` it is outside, and only
//! the remainder descends to the children, each with its own crossing range. Near a
//! surface the walk reaches the leaves; inside and outside it stops at coarse nodes, so
//! the work per ray grows with the surface crossings (times the depth of the hierarchy),
//! not with the length of the chords.
//!
//! **Rounding.** Pieces are computed in `f64`, sorted, and merged when they touch within
//! `1e-9` of the depth domain's magnitude (far below the `f32` resolution; this absorbs
//! the rounding of a ray crossing a column corner, whose `x` and `y` crossings are equal
//! in exact arithmetic only). Pieces shorter than that are dropped (regularization). The
//! merged intervals are rounded to `f32`, clamped into the domain, and those that touch or
//! vanish after rounding are merged or dropped, so the output invariants always hold.
//!
//! Rays parallel to the source direction (`dx = dy = 0`) stay in one column and are cut by
//! its intervals; rays perpendicular to it (`ds = 0`) keep one source depth, and a node is
//! then inside or outside for its whole crossing range.

use rayon::prelude::*;

use crate::error::Result;
use crate::geometry::{dot, sub};
use crate::grid::dexel_grid::DexelGrid;
use crate::grid::frame::Frame;
use crate::progress::Progress;
use crate::sample::memory_estimate::{try_reserve, try_reserve_exact};
use crate::sample::resample::{
    count_clipped, push_interval, run_rays, target_domain, to_depth, ResampleMethod, Resampled,
    PHASE,
};

/// The most intervals a coarse node keeps in `full` or `any` (see the module documentation).
pub const CAP: usize = 64;

/// `P(grid)` along the rays of any `target` frame (see the module documentation); the
/// result's domain spans the bounding box of `P(grid)` along the target direction.
///
/// Fails with [`crate::Error::Cancelled`] when `progress` is cancelled and with
/// [`crate::Error::ResourceLimit`] when the result would exceed `2^32` fragments.
pub fn resample_oblique(
    grid: &DexelGrid,
    target: &Frame,
    progress: &Progress,
) -> Result<Resampled> {
    let domain = target_domain(grid, target);
    let clipped_intervals = count_clipped(grid, target);
    progress.start(PHASE, target.rays() as u64);
    let hierarchy = Hierarchy::build(grid, progress)?;
    let rays = Rays::new(grid.frame(), target);
    let tol = tolerance(domain, target.delta());
    let out = run_rays(*target, domain, progress, Scratch::default, |sc, r, out| {
        let line = rays.line(r);
        hierarchy.trace(&line, sc);
        finish(&mut sc.pieces, tol, domain, out);
    })?;
    Ok(Resampled { grid: out, method: ResampleMethod::Oblique, clipped_intervals })
}

/// First hits of `P(grid)` along the rays of any frame: the depth of the first point of
/// each ray in `P(grid)`, which is the start of the first interval [`resample_oblique`]
/// gives (but for pieces shorter than its merge tolerance, which it drops).
///
/// The hierarchy is built once for any number of frames. The walk is the same, pruned to
/// the nearest piece (branch and bound): a node is only searched up to the nearest piece
/// found so far, and skipped if its undecided parameter range starts beyond it. Its cost
/// follows the first surface each ray meets, not all the surfaces behind it: what a
/// picture needs.
pub struct FirstHits<'a> {
    grid: &'a DexelGrid,
    hierarchy: Hierarchy<'a>,
}

impl<'a> FirstHits<'a> {
    /// Builds the hierarchy of `grid`; fails with [`crate::Error::Cancelled`] when
    /// `progress` is cancelled.
    pub fn new(grid: &'a DexelGrid, progress: &Progress) -> Result<FirstHits<'a>> {
        Ok(FirstHits { grid, hierarchy: Hierarchy::build(grid, progress)? })
    }

    /// The first-hit depth along every ray of `target`, ray `r` at index `r`
    /// (`f32::INFINITY` where it misses).
    pub fn all(&self, target: &Frame, progress: &Progress) -> Result<Vec<f32>> {
        self.trace(target, target.rays(), |k| k, progress)
    }

    /// The first-hit depth along the rays `rays` of `target`, in that order.
    pub fn some(&self, target: &Frame, rays: &[usize], progress: &Progress) -> Result<Vec<f32>> {
        self.trace(target, rays.len(), |k| rays[k], progress)
    }

    fn trace(
        &self,
        target: &Frame,
        count: usize,
        ray: impl Fn(usize) -> usize + Sync,
        progress: &Progress,
    ) -> Result<Vec<f32>> {
        const CHUNK: usize = 1024;
        let domain = target_domain(self.grid, target);
        let rays = Rays::new(self.grid.frame(), target);
        progress.start(PHASE, count as u64);
        let mut out = vec![f32::INFINITY; count];
        out.par_chunks_mut(CHUNK).enumerate().try_for_each_init(
            Scratch::default,
            |sc, (c, chunk)| {
                progress.check()?;
                for (k, d) in chunk.iter_mut().enumerate() {
                    let line = rays.line(ray(c * CHUNK + k));
                    if let Some(t) = self.hierarchy.trace_first(&line, sc) {
                        *d = to_depth(t, domain);
                    }
                }
                progress.advance(PHASE, chunk.len() as u64)
            },
        )?;
        Ok(out)
    }
}

/// The merge tolerance of [`finish`] for a depth domain.
fn tolerance(domain: [f32; 2], delta: f64) -> f64 {
    1e-9 * (f64::from(domain[0].abs().max(domain[1].abs())) + delta)
}

/// The target rays in source coordinates.
struct Rays {
    target: Frame,
    origin: [f64; 3],
    u: [f64; 3],
    w: [f64; 3],
    v: [f64; 3],
    inv_delta: f64,
    dx: f64,
    dy: f64,
    ds: f64,
}

impl Rays {
    fn new(source: &Frame, target: &Frame) -> Rays {
        let inv_delta = 1.0 / source.delta();
        let (u, w, v) = (source.u(), source.w(), source.direction());
        let d = target.direction();
        Rays {
            target: *target,
            origin: source.origin(),
            u,
            w,
            v,
            inv_delta,
            dx: dot(d, u) * inv_delta,
            dy: dot(d, w) * inv_delta,
            ds: dot(d, v),
        }
    }

    /// Target ray `r` as a line in source coordinates.
    fn line(&self, r: usize) -> Line {
        let nu = self.target.nu();
        let c = sub(self.target.point(r % nu, r / nu, 0.0), self.origin);
        Line::new(
            [dot(c, self.u) * self.inv_delta, dot(c, self.w) * self.inv_delta, dot(c, self.v)],
            [self.dx, self.dy, self.ds],
        )
    }
}

/// A target ray in source coordinates: lateral position `(x0 + t dx, y0 + t dy)` in source
/// cells (column `(i, j)` spans `[i, i + 1) x [j, j + 1)`) and source depth `s0 + t ds`.
///
/// Parameters are computed with the reciprocals `ix = 1 / dx` (and so on), always by the
/// same expression for one plane: `(n - x0) ix` for the column boundary `x = n`,
/// `(s - s0) is` for the depth plane `s`. A reciprocal that is zero marks an axis along
/// which the ray does not move (`dx = 0`, or so small that `1 / dx` overflows).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Line {
    x0: f64,
    y0: f64,
    s0: f64,
    ds: f64,
    ix: f64,
    iy: f64,
    is: f64,
}

const EMPTY: (f64, f64) = (f64::INFINITY, f64::NEG_INFINITY);
const ALL: (f64, f64) = (f64::NEG_INFINITY, f64::INFINITY);

impl Line {
    fn new([x0, y0, s0]: [f64; 3], [dx, dy, ds]: [f64; 3]) -> Line {
        let inv = |d: f64| {
            let r = 1.0 / d;
            if d != 0.0 && r.is_finite() {
                r
            } else {
                0.0
            }
        };
        Line { x0, y0, s0, ds, ix: inv(dx), iy: inv(dy), is: inv(ds) }
    }

    /// Whether the source depth is constant along the ray.
    fn flat(&self) -> bool {
        self.is == 0.0
    }

    /// The parameters where the projection lies in `[lo, hi)` along one lateral axis.
    fn range(p0: f64, inv: f64, lo: f64, hi: f64) -> (f64, f64) {
        if inv > 0.0 {
            ((lo - p0) * inv, (hi - p0) * inv)
        } else if inv < 0.0 {
            ((hi - p0) * inv, (lo - p0) * inv)
        } else if lo <= p0 && p0 < hi {
            ALL
        } else {
            EMPTY
        }
    }

    /// [`Line::range`] of `[lo, mid)` and `[mid, hi)`, with one evaluation per line.
    fn split(p0: f64, inv: f64, lo: f64, mid: f64, hi: f64) -> [(f64, f64); 2] {
        if inv == 0.0 {
            return [Line::range(p0, inv, lo, mid), Line::range(p0, inv, mid, hi)];
        }
        let (a, b, c) = ((lo - p0) * inv, (mid - p0) * inv, (hi - p0) * inv);
        if inv > 0.0 {
            [(a, b), (b, c)]
        } else {
            [(b, a), (c, b)]
        }
    }

    /// The parameter range where the projection lies in the columns `[x0, x1) x [y0, y1)`.
    fn footprint(&self, x: (f64, f64), y: (f64, f64)) -> (f64, f64) {
        let a = Line::range(self.x0, self.ix, x.0, x.1);
        let b = Line::range(self.y0, self.iy, y.0, y.1);
        (fmax(a.0, b.0), fmin(a.1, b.1))
    }

    /// The parameter where the source depth is `s` (needs a depth that changes).
    fn at_depth(&self, s: f32) -> f64 {
        (f64::from(s) - self.s0) * self.is
    }

    /// The parameter range where the source depth lies in `[a, b]`, within `[ta, tb]`.
    fn depth_range(&self, a: f32, b: f32, ta: f64, tb: f64) -> (f64, f64) {
        let (p, q) = (self.at_depth(a), self.at_depth(b));
        let (p, q) = if p <= q { (p, q) } else { (q, p) };
        (fmax(p, ta), fmin(q, tb))
    }
}

/// The larger of two parameters (never NaN here: one `maxsd`).
#[inline]
fn fmax(a: f64, b: f64) -> f64 {
    if a > b {
        a
    } else {
        b
    }
}

/// The smaller of two parameters.
#[inline]
fn fmin(a: f64, b: f64) -> f64 {
    if a < b {
        a
    } else {
        b
    }
}

/// Appends the piece `[p, q]`, joining it to the last one when they overlap or touch.
fn add_piece(pieces: &mut Vec<(f64, f64)>, p: f64, q: f64) {
    if let Some(last) = pieces.last_mut() {
        if last.0 <= p && p <= last.1 {
            last.1 = fmax(last.1, q);
            return;
        }
    }
    pieces.push((p, q));
}

/// Whether the closed intervals `a0 b0 a1 b1 ...` contain `s`.
fn contains(list: &[f32], s: f64) -> bool {
    let k = first_ending_after(list, s);
    k < list.len() / 2 && f64::from(list[2 * k]) <= s
}

/// The index of the first interval of `list` whose end is `>= s`.
fn first_ending_after(list: &[f32], s: f64) -> usize {
    let (mut lo, mut hi) = (0, list.len() / 2);
    while lo < hi {
        let mid = (lo + hi) / 2;
        if f64::from(list[2 * mid + 1]) < s {
            lo = mid + 1;
        } else {
            hi = mid;
        }
    }
    lo
}

/// Sorts the inside pieces of one ray, merges those that touch within `tol`, drops those
/// shorter than `tol`, rounds to `f32` and appends the intervals to `out`.
pub(crate) fn finish(pieces: &mut [(f64, f64)], tol: f64, domain: [f32; 2], out: &mut Vec<f32>) {
    pieces.sort_unstable_by(|p, q| p.0.total_cmp(&q.0));
    let start = out.len();
    let mut emit = |(a, b): (f64, f64)| {
        if b - a > tol {
            push_interval(out, start, to_depth(a, domain), to_depth(b, domain));
        }
    };
    let mut current: Option<(f64, f64)> = None;
    for &(a, b) in pieces.iter() {
        current = match current {
            Some((ca, cb)) if a <= cb + tol => Some((ca, cb.max(b))),
            Some(c) => {
                emit(c);
                Some((a, b))
            }
            None => Some((a, b)),
        };
    }
    if let Some(c) = current {
        emit(c);
    }
}

/// The `full` and `any` lists of the nodes of one coarse level, as CSR arrays.
struct Level {
    nx: usize,
    full_offsets: Vec<u32>,
    full: Vec<f32>,
    any_offsets: Vec<u32>,
    any: Vec<f32>,
}

/// The levels above the grid; level `L` has `ceil(nu / 2^L) x ceil(nw / 2^L)` nodes and the
/// last one a single node, the root.
struct Hierarchy<'a> {
    grid: &'a DexelGrid,
    nu: usize,
    nw: usize,
    levels: Vec<Level>,
}

/// A node to visit with the parameter range of the ray still undecided in it.
#[derive(Debug, Clone, Copy)]
struct Visit {
    level: u32,
    x: u32,
    y: u32,
    ta: f64,
    tb: f64,
}

/// Per-thread buffers of the walk.
#[derive(Default)]
pub(crate) struct Scratch {
    pub(crate) pieces: Vec<(f64, f64)>,
    stack: Vec<Visit>,
    undecided: Vec<(f64, f64)>,
}

/// The `(full, any)` lists of node `(x, y)` of level `l` (level 0: both are the ray).
#[inline]
fn node<'a>(
    grid: &'a DexelGrid,
    levels: &'a [Level],
    l: usize,
    x: usize,
    y: usize,
) -> (&'a [f32], &'a [f32]) {
    if l == 0 {
        let ray = grid.ray(y * grid.frame().nu() + x);
        (ray, ray)
    } else {
        let lv = &levels[l - 1];
        let n = y * lv.nx + x;
        let full = &lv.full[lv.full_offsets[n] as usize..lv.full_offsets[n + 1] as usize];
        let any = &lv.any[lv.any_offsets[n] as usize..lv.any_offsets[n + 1] as usize];
        (full, any)
    }
}

/// `out = a & b` for sorted closed interval lists (zero-length overlaps dropped).
fn intersect(a: &[f32], b: &[f32], out: &mut Vec<f32>) {
    out.clear();
    let (mut i, mut j) = (0, 0);
    while i < a.len() && j < b.len() {
        let (lo, hi) = (a[i].max(b[j]), a[i + 1].min(b[j + 1]));
        if lo < hi {
            out.push(lo);
            out.push(hi);
        }
        if a[i + 1] < b[j + 1] {
            i += 2;
        } else {
            j += 2;
        }
    }
}

/// `out = a | b` for sorted closed interval lists (touching intervals joined).
fn union(a: &[f32], b: &[f32], out: &mut Vec<f32>) {
    out.clear();
    let (mut i, mut j) = (0, 0);
    while i < a.len() || j < b.len() {
        let take_a = j >= b.len() || (i < a.len() && a[i] <= b[j]);
        let (lo, hi) = if take_a { (a[i], a[i + 1]) } else { (b[j], b[j + 1]) };
        if take_a {
            i += 2;
        } else {
            j += 2;
        }
        match out.last_mut() {
            Some(end) if lo <= *end => *end = end.max(hi),
            _ => {
                out.push(lo);
                out.push(hi);
            }
        }
    }
}

/// Keeps at most [`CAP`] intervals: `any` closes its smallest gaps (a superset), `full`
/// keeps its longest intervals (a subset).
fn cap(list: &mut Vec<f32>, superset: bool) {
    let n = list.len() / 2;
    if n <= CAP {
        return;
    }
    let mut keep = vec![false; n];
    if superset {
        // Gap g lies between intervals g and g + 1; keep the CAP - 1 widest.
        let mut gaps: Vec<usize> = (0..n - 1).collect();
        gaps.sort_unstable_by(|&p, &q| {
            (list[2 * q + 2] - list[2 * q + 1]).total_cmp(&(list[2 * p + 2] - list[2 * p + 1]))
        });
        for &g in &gaps[..CAP - 1] {
            keep[g] = true;
        }
        let mut out = vec![list[0]];
        for g in 0..n - 1 {
            if keep[g] {
                out.push(list[2 * g + 1]);
                out.push(list[2 * g + 2]);
            }
        }
        out.push(list[2 * n - 1]);
        *list = out;
    } else {
        let mut ids: Vec<usize> = (0..n).collect();
        ids.sort_unstable_by(|&p, &q| {
            (list[2 * q + 1] - list[2 * q]).total_cmp(&(list[2 * p + 1] - list[2 * p]))
        });
        for &k in &ids[..CAP] {
            keep[k] = true;
        }
        let out =
            (0..n).filter(|&k| keep[k]).flat_map(|k| [list[2 * k], list[2 * k + 1]]).collect();
        *list = out;
    }
}

impl<'a> Hierarchy<'a> {
    fn build(grid: &'a DexelGrid, progress: &Progress) -> Result<Hierarchy<'a>> {
        let (nu, nw) = (grid.frame().nu(), grid.frame().nw());
        let mut levels: Vec<Level> = Vec::new();
        let (mut nx, mut ny) = (nu, nw);
        while nx > 1 || ny > 1 {
            progress.check()?;
            let (px, py) = (nx.div_ceil(2), ny.div_ceil(2));
            let l = levels.len();
            let what = "a level of the resampling hierarchy";
            let rows: Vec<_> = (0..py)
                .into_par_iter()
                .map(|y| {
                    let (mut full_counts, mut full) = (Vec::new(), Vec::new());
                    let (mut any_counts, mut any) = (Vec::new(), Vec::new());
                    try_reserve_exact(&mut full_counts, px, what)?;
                    try_reserve_exact(&mut any_counts, px, what)?;
                    let (mut f, mut g, mut tmp) = (Vec::new(), Vec::new(), Vec::new());
                    for x in 0..px {
                        let mut first = true;
                        for (cx, cy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
                            let (x2, y2) = (2 * x + cx, 2 * y + cy);
                            if x2 >= nx || y2 >= ny {
                                continue;
                            }
                            let (cf, ca) = node(grid, &levels, l, x2, y2);
                            if first {
                                f.clear();
                                f.extend_from_slice(cf);
                                g.clear();
                                g.extend_from_slice(ca);
                                first = false;
                            } else {
                                if !f.is_empty() {
                                    intersect(&f, cf, &mut tmp);
                                    std::mem::swap(&mut f, &mut tmp);
                                }
                                union(&g, ca, &mut tmp);
                                std::mem::swap(&mut g, &mut tmp);
                            }
                        }
                        cap(&mut f, false);
                        cap(&mut g, true);
                        full_counts.push(f.len() as u32);
                        try_reserve(&mut full, f.len(), what)?;
                        full.extend_from_slice(&f);
                        any_counts.push(g.len() as u32);
                        try_reserve(&mut any, g.len(), what)?;
                        any.extend_from_slice(&g);
                    }
                    Ok((full_counts, full, any_counts, any))
                })
                .collect::<Result<_>>()?;
            let mut level = Level {
                nx: px,
                full_offsets: Vec::new(),
                full: Vec::new(),
                any_offsets: Vec::new(),
                any: Vec::new(),
            };
            let (full, any) = rows.iter().fold((0, 0), |(f, a), r| (f + r.1.len(), a + r.3.len()));
            try_reserve_exact(&mut level.full_offsets, px * py + 1, what)?;
            try_reserve_exact(&mut level.any_offsets, px * py + 1, what)?;
            try_reserve_exact(&mut level.full, full, what)?;
            try_reserve_exact(&mut level.any, any, what)?;
            level.full_offsets.push(0);
            level.any_offsets.push(0);
            for (full_counts, full, any_counts, any) in rows {
                let (mut f, mut a) = (level.full.len() as u32, level.any.len() as u32);
                for (cf, ca) in full_counts.into_iter().zip(any_counts) {
                    f += cf;
                    a += ca;
                    level.full_offsets.push(f);
                    level.any_offsets.push(a);
                }
                level.full.extend_from_slice(&full);
                level.any.extend_from_slice(&any);
            }
            levels.push(level);
            nx = px;
            ny = py;
        }
        Ok(Hierarchy { grid, nu, nw, levels })
    }

    /// The lists of node `(x, y)` of level `l`.
    fn node(&self, l: usize, x: usize, y: usize) -> (&[f32], &[f32]) {
        node(self.grid, &self.levels, l, x, y)
    }

    /// Collects in `sc.pieces` the parameter ranges where `line` is inside `P(R)`.
    fn trace(&self, line: &Line, sc: &mut Scratch) {
        if self.trace_start(line, sc).is_none() {
            return;
        }
        while let Some(v) = sc.stack.pop() {
            self.visit(v, line, sc);
        }
    }

    /// Clears the scratch buffers and pushes the root with the parameter range where `line`
    /// may meet `P(R)`; `None` if it cannot.
    fn trace_start(&self, line: &Line, sc: &mut Scratch) -> Option<()> {
        sc.pieces.clear();
        sc.stack.clear();
        let top = self.levels.len();
        let (_, any) = self.node(top, 0, 0);
        if any.is_empty() {
            return None;
        }
        let (mut ta, mut tb) = line.footprint((0.0, self.nu as f64), (0.0, self.nw as f64));
        if !line.flat() {
            let (p, q) = line.depth_range(any[0], any[any.len() - 1], ta, tb);
            (ta, tb) = (p, q);
        }
        if !(ta < tb && ta.is_finite() && tb.is_finite()) {
            return None;
        }
        sc.stack.push(Visit { level: top as u32, x: 0, y: 0, ta, tb });
        Some(())
    }

    /// The parameter of the first point of `line` inside `P(R)`, if any: [`Hierarchy::trace`]
    /// searching each node only up to the nearest piece found.
    fn trace_first(&self, line: &Line, sc: &mut Scratch) -> Option<f64> {
        self.trace_start(line, sc)?;
        let mut best = f64::INFINITY;
        while let Some(v) = sc.stack.pop() {
            if v.ta >= best {
                continue;
            }
            sc.pieces.clear();
            self.visit(Visit { tb: v.tb.min(best), ..v }, line, sc);
            best = sc.pieces.iter().fold(best, |b, p| b.min(p.0));
        }
        best.is_finite().then_some(best)
    }

    /// One node: pieces where the ray is surely inside, descent where undecided.
    fn visit(&self, v: Visit, line: &Line, sc: &mut Scratch) {
        let Visit { level, x, y, ta, tb } = v;
        let (full, any) = self.node(level as usize, x as usize, y as usize);
        let Scratch { pieces, stack, undecided } = sc;
        undecided.clear();
        if line.flat() {
            if contains(full, line.s0) {
                add_piece(pieces, ta, tb);
            } else if level > 0 && contains(any, line.s0) {
                undecided.push((ta, tb));
            }
        } else {
            let (sa, sb) = (line.s0 + line.ds * ta, line.s0 + line.ds * tb);
            let (lo, hi) = (fmin(sa, sb), fmax(sa, sb));
            // A slightly wider window: the exact cut is made in parameter space.
            let eps = 1e-9 * (lo.abs() + hi.abs()) + f64::MIN_POSITIVE;
            let (lo, hi) = (lo - eps, hi + eps);
            let mut inside = |a: f32, b: f32| {
                let (p, q) = line.depth_range(a, b, ta, tb);
                if p <= q {
                    add_piece(pieces, p, q);
                }
            };
            if level == 0 {
                let mut k = first_ending_after(full, lo);
                while 2 * k < full.len() && f64::from(full[2 * k]) <= hi {
                    inside(full[2 * k], full[2 * k + 1]);
                    k += 1;
                }
            } else {
                let mut gap = |a: f32, b: f32| {
                    let (p, q) = line.depth_range(a, b, ta, tb);
                    if p < q {
                        undecided.push((p, q));
                    }
                };
                let mut fi = first_ending_after(full, lo);
                let mut ai = first_ending_after(any, lo);
                while 2 * ai < any.len() && f64::from(any[2 * ai]) <= hi {
                    let (a0, a1) = (any[2 * ai], any[2 * ai + 1]);
                    let mut cursor = a0;
                    while 2 * fi < full.len() && full[2 * fi] <= a1 {
                        let (f0, f1) = (full[2 * fi], full[2 * fi + 1]);
                        if f64::from(f0) > hi {
                            break;
                        }
                        if f0 > cursor {
                            gap(cursor, f0);
                        }
                        inside(f0, f1);
                        cursor = cursor.max(f1);
                        fi += 1;
                    }
                    if a1 > cursor {
                        gap(cursor, a1);
                    }
                    ai += 1;
                }
            }
        }
        if undecided.is_empty() {
            return;
        }
        let child = level - 1;
        let (x0, xm, x1) = Hierarchy::span3(level, x, self.nu);
        let (y0, ym, y1) = Hierarchy::span3(level, y, self.nw);
        let rx = Line::split(line.x0, line.ix, x0, xm.min(x1), x1);
        let ry = Line::split(line.y0, line.iy, y0, ym.min(y1), y1);
        let (nx, ny) = (1 + usize::from(xm < x1), 1 + usize::from(ym < y1));
        let first = stack.len();
        for (cy, ry) in ry.iter().take(ny).enumerate() {
            for (cx, rx) in rx.iter().take(nx).enumerate() {
                let (p, q) = (fmax(rx.0, ry.0), fmin(rx.1, ry.1));
                if p.partial_cmp(&q) != Some(std::cmp::Ordering::Less) {
                    continue;
                }
                for &(u0, u1) in undecided.iter() {
                    let (a, b) = (fmax(u0, p), fmin(u1, q));
                    if a < b {
                        stack.push(Visit {
                            level: child,
                            x: 2 * x + cx as u32,
                            y: 2 * y + cy as u32,
                            ta: a,
                            tb: b,
                        });
                    }
                }
            }
        }
        // Visit in increasing parameter order (pop order), so pieces come nearly sorted.
        let pushed = &mut stack[first..];
        for k in 1..pushed.len() {
            let mut m = k;
            while m > 0 && pushed[m - 1].ta < pushed[m].ta {
                pushed.swap(m - 1, m);
                m -= 1;
            }
        }
    }

    /// The first, middle and end column of node `i` of level `l` (the end clipped to `n`).
    fn span3(l: u32, i: u32, n: usize) -> (f64, f64, f64) {
        let lo = (i as usize) << l;
        let mid = lo + (1usize << (l - 1));
        let hi = (lo + (1usize << l)).min(n);
        (lo as f64, mid as f64, hi as f64)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Aabb;
    use crate::grid::frame::{basis_for, Axis};
    use crate::grid::stats::GridStats;
    use crate::mesh::primitives::icosphere;
    use crate::mesh::Mesh;
    use crate::sample::resample::resample_axis;
    use crate::sample::resample::testing::*;

    /// The simple O(volume) method: every target ray against every column of the grid.
    fn brute_force(grid: &DexelGrid, target: &Frame) -> DexelGrid {
        let domain = target_domain(grid, target);
        let rays = Rays::new(grid.frame(), target);
        let tol = tolerance(domain, target.delta());
        let f = grid.frame();
        crate::grid::dexel_grid::build_rays(*target, domain, |r, out| {
            let line = rays.line(r);
            let mut pieces = Vec::new();
            for j in 0..f.nw() {
                for i in 0..f.nu() {
                    let column = grid.ray(j * f.nu() + i);
                    let (x, y) = (i as f64, j as f64);
                    let (p, q) = line.footprint((x, x + 1.0), (y, y + 1.0));
                    if p > q || p.is_nan() || q.is_nan() {
                        continue;
                    }
                    if line.flat() {
                        if contains(column, line.s0) {
                            pieces.push((p, q));
                        }
                    } else {
                        for c in column.chunks_exact(2) {
                            let (a, b) = line.depth_range(c[0], c[1], p, q);
                            if a <= b {
                                pieces.push((a, b));
                            }
                        }
                    }
                }
            }
            finish(&mut pieces, tol, domain, out);
        })
        .unwrap()
    }

    /// Same rays, same interval counts, endpoints within `tol`; returns how many endpoints
    /// are not bitwise equal.
    fn compare(a: &DexelGrid, b: &DexelGrid, tol: f32, what: &str) -> usize {
        assert_eq!(a.frame(), b.frame(), "{what}");
        let mut differ = 0;
        for r in 0..a.rays() {
            let (p, q) = (a.ray(r), b.ray(r));
            assert_eq!(p.len(), q.len(), "{what}: ray {r}: {p:?} vs {q:?}");
            for (x, y) in p.iter().zip(q) {
                assert!((x - y).abs() <= tol, "{what}: ray {r}: {p:?} vs {q:?}");
                differ += usize::from(x.to_bits() != y.to_bits());
            }
        }
        differ
    }

    /// Frames to resample into: random, parallel, antiparallel, nearly parallel, perpendicular
    /// and nearly perpendicular to the source direction, with other spacings and bases.
    fn targets(source: &Frame, bbox: &Aabb, rng: &mut Rng) -> Vec<(String, Frame)> {
        let delta = source.delta();
        let v = source.direction();
        let mut out = Vec::new();
        for k in 0..5 {
            let d = rng.direction();
            let spacing = delta * (0.6 + 0.8 * rng.unit());
            out.push((format!("random {k}"), Frame::covering(bbox, d, spacing, delta).unwrap()));
        }
        let (u, w) = (source.u(), source.w());
        // Parallel with a rotated basis, another spacing and an off-lattice origin.
        let (c, s) = (0.5f64.cos(), 0.5f64.sin());
        let ru = [0, 1, 2].map(|k| c * u[k] + s * w[k]);
        let rw = [0, 1, 2].map(|k| -s * u[k] + c * w[k]);
        let centre = [0, 1, 2].map(|k| 0.5 * (bbox.min[k] + bbox.max[k]));
        let span = (0..3).map(|k| bbox.max[k] - bbox.min[k]).fold(0.0, f64::max);
        let n = (1.6 * span / (0.7 * delta)) as usize;
        let corner = [0, 1, 2]
            .map(|k| centre[k] - 0.8 * span * (ru[k] + rw[k]) - 0.8 * span * v[k] + 0.013 * delta);
        out.push((
            "parallel, rotated".into(),
            Frame::new(v, ru, rw, corner, 0.7 * delta, n, n).unwrap(),
        ));
        out.push(("parallel, spacing".into(), Frame::covering(bbox, v, 1.3 * delta, 0.0).unwrap()));
        let back = v.map(|c| -c);
        out.push(("antiparallel".into(), Frame::covering(bbox, back, 0.9 * delta, 0.0).unwrap()));
        let tilt = [0, 1, 2].map(|k| v[k] + 1e-7 * u[k] - 2e-7 * w[k]);
        out.push(("nearly parallel".into(), Frame::covering(bbox, tilt, delta, 0.0).unwrap()));
        let side = [0, 1, 2].map(|k| 0.6 * u[k] + 0.8 * w[k]);
        out.push(("perpendicular".into(), Frame::covering(bbox, side, 0.8 * delta, 0.0).unwrap()));
        let near = [0, 1, 2].map(|k| u[k] + 0.3 * w[k] + 1e-7 * v[k]);
        out.push(("nearly perpendicular".into(), Frame::covering(bbox, near, delta, 0.0).unwrap()));
        out
    }

    #[test]
    fn matches_the_brute_force() {
        let progress = Progress::new();
        let delta = 0.1;
        let mut rng = Rng(99);
        let solids = [
            ("random boxes", random_boxes(&mut rng, 1.5, 8)),
            ("lattice boxes", lattice_boxes(&mut rng, delta, 6)),
            ("icosphere", icosphere([0.7, 0.6, 0.8], 0.65, 2)),
        ];
        for (name, solid) in solids {
            let bbox = Mesh::new(solid.clone()).unwrap().bbox();
            for dir in [Axis::Z.unit(), [0.4, -0.3, 0.85]] {
                let source = Frame::covering(&bbox, dir, delta, delta).unwrap();
                let grid = dexel(&solid, &source);
                let bbox = GridStats::of(&grid).bbox;
                let mut identical = 0;
                for (what, target) in targets(&source, &bbox, &mut rng) {
                    let fast = resample_oblique(&grid, &target, &progress).unwrap();
                    assert_eq!(fast.method, ResampleMethod::Oblique);
                    assert_valid(&fast.grid);
                    assert_eq!(fast.clipped_intervals, 0, "{what}");
                    let slow = brute_force(&grid, &target);
                    let what = format!("{name}, source {dir:?}, {what}");
                    let differ = compare(&fast.grid, &slow, 1e-5, &what);
                    identical += usize::from(differ == 0);
                    assert!(fast.grid.fragments() > 0, "{what}");
                }
                assert!(identical >= 10, "{name}: only {identical} grids bitwise identical");
            }
        }
    }

    #[test]
    fn first_hits_are_the_starts_of_the_first_intervals() {
        let progress = Progress::new();
        let delta = 0.1;
        let mut rng = Rng(7);
        let solids = [
            ("random boxes", random_boxes(&mut rng, 1.5, 12)),
            ("lattice boxes", lattice_boxes(&mut rng, delta, 10)),
        ];
        for (name, solid) in solids {
            let bbox = Mesh::new(solid.clone()).unwrap().bbox();
            let source = Frame::covering(&bbox, [0.4, -0.3, 0.85], delta, delta).unwrap();
            let grid = dexel(&solid, &source);
            let bbox = GridStats::of(&grid).bbox;
            for (what, target) in targets(&source, &bbox, &mut rng) {
                let full = resample_oblique(&grid, &target, &progress).unwrap().grid;
                let hits = FirstHits::new(&grid, &progress).unwrap();
                let first = hits.all(&target, &progress).unwrap();
                let odd: Vec<usize> = (0..target.rays()).filter(|r| r % 2 == 1).collect();
                let some = hits.some(&target, &odd, &progress).unwrap();
                assert!(odd.iter().zip(&some).all(|(&r, &d)| d.to_bits() == first[r].to_bits()));
                let mut hits = 0;
                for (r, &d) in first.iter().enumerate() {
                    let want = full.ray(r).first().copied().unwrap_or(f32::INFINITY);
                    assert_eq!(d, want, "{name}, {what}: ray {r}");
                    hits += usize::from(d.is_finite());
                }
                assert!(hits > 0, "{name}, {what}");
            }
        }
    }

    #[test]
    fn matches_the_transposition_on_axis_pairs() {
        let progress = Progress::new();
        let delta = 0.1;
        let boxes = lattice_boxes(&mut Rng(3), delta, 12);
        let bbox = Mesh::new(boxes.clone()).unwrap().bbox();
        let axes = [
            [1.0, 0.0, 0.0],
            [-1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.0, -1.0, 0.0],
            [0.0, 0.0, 1.0],
            [0.0, 0.0, -1.0],
        ];
        for a in axes {
            let grid = dexel(&boxes, &Frame::covering(&bbox, a, delta, delta).unwrap());
            for b in axes {
                let target = Frame::covering(&bbox, b, delta, 2.0 * delta).unwrap();
                let exact = resample_axis(&grid, &target, &progress).unwrap();
                let oblique = resample_oblique(&grid, &target, &progress).unwrap();
                assert_eq!(exact.clipped_intervals, oblique.clipped_intervals);
                compare(&oblique.grid, &exact.grid, 1e-5, &format!("{a:?} -> {b:?}"));
            }
        }
    }

    #[test]
    fn finishing_merges_touching_pieces_across_rounding() {
        // Two pieces meeting at the midpoint between two f32 values, one f64 ulp apart: the
        // ends round to different f32 values, so only the tolerance merges them.
        let mid = 1.0 + f64::from(f32::EPSILON) / 2.0;
        let (lo, hi) = (mid.next_down(), mid.next_up());
        assert_ne!(lo as f32, hi as f32);
        let mut out = Vec::new();
        let mut pieces = vec![(hi, 2.0), (0.0, lo), (2.0, 2.0), (3.0, 3.0 + 1e-12)];
        finish(&mut pieces, tolerance([0.0, 4.0], 0.1), [0.0, 4.0], &mut out);
        assert_eq!(out, [0.0, 2.0], "touching pieces merge, slivers are dropped");
        // Pieces rounding onto one f32 value merge or vanish; all ends land in the domain.
        out.clear();
        let mut pieces = vec![(-1.0, 0.5), (0.5 + 1e-9, 0.5 + 2e-9), (1.0, 1.0 + 1e-9), (4.5, 5.0)];
        finish(&mut pieces, 1e-12, [0.0, 4.0], &mut out);
        assert_eq!(out, [0.0, 0.5]);
    }

    #[test]
    fn interval_list_operations() {
        let mut out = Vec::new();
        intersect(&[0.0, 2.0, 3.0, 5.0], &[1.0, 3.0, 4.0, 6.0], &mut out);
        assert_eq!(out, [1.0, 2.0, 4.0, 5.0]);
        intersect(&[0.0, 1.0], &[1.0, 2.0], &mut out);
        assert!(out.is_empty());
        union(&[0.0, 1.0, 4.0, 5.0], &[1.0, 2.0, 6.0, 7.0], &mut out);
        assert_eq!(out, [0.0, 2.0, 4.0, 5.0, 6.0, 7.0]);
        assert!(contains(&[0.0, 1.0, 2.0, 3.0], 1.0) && contains(&[0.0, 1.0, 2.0, 3.0], 2.0));
        assert!(!contains(&[0.0, 1.0, 2.0, 3.0], 1.5) && !contains(&[0.0, 1.0], 1.0001));
        // Capping: `any` closes its smallest gaps, `full` keeps its longest intervals.
        let list: Vec<f32> = (0..200)
            .flat_map(|k| [k as f32 * 10.0, k as f32 * 10.0 + 1.0 + (k % 7) as f32])
            .collect();
        let (mut any, mut full) = (list.clone(), list.clone());
        cap(&mut any, true);
        cap(&mut full, false);
        assert_eq!((any.len() / 2, full.len() / 2), (CAP, CAP));
        assert_eq!((any[0], any[any.len() - 1]), (list[0], list[list.len() - 1]));
        let member = |l: &[f32], s: f64| contains(l, s);
        for k in 0..4000 {
            let s = k as f64 * 0.5 + 0.25;
            assert!(!member(&list, s) || member(&any, s), "any must contain the list");
            assert!(!member(&full, s) || member(&list, s), "full must lie in the list");
        }
    }

    #[test]
    fn lines_through_corners_merge() {
        // Cells (i, 2i) and (i, 2i + 1) stacked into a staircase that touches itself only at
        // the corners (i, 2i), and a ray along (1, 2, 0) through those corners: there the x
        // and y crossings agree in exact arithmetic only, yet the pieces must merge into one
        // interval. Origins and spacings vary so that the rounding varies.
        let progress = Progress::new();
        let n = 12usize;
        let mut split = 0;
        for k in 0..40 {
            let delta = 0.1 + 0.0037 * k as f64;
            let origin = [0.7 + 0.013 * k as f64, -0.3 - 0.029 * k as f64, 0.0];
            let (u, w, v) = ([1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]);
            let f = Frame::new(v, u, w, origin, delta, n, 2 * n).unwrap();
            let mut offsets = vec![0u32];
            let mut depths = Vec::new();
            for r in 0..f.rays() {
                if (r / n) / 2 == r % n {
                    depths.extend([0.0f32, 1.0]);
                }
                offsets.push(depths.len() as u32);
            }
            let grid = DexelGrid::from_parts(f, [0.0, 1.0], offsets, depths).unwrap();
            let d = [1.0 / 5f64.sqrt(), 2.0 / 5f64.sqrt(), 0.0];
            let (tu, tw) = basis_for(d);
            let h = 0.1 + 0.02 * k as f64;
            let back = [0, 1, 2]
                .map(|m| [origin[0], origin[1], h][m] - 3.0 * d[m] - 0.5 * 0.01 * (tu[m] + tw[m]));
            let through = Frame::new(d, tu, tw, back, 0.01, 1, 1).unwrap();
            let r = resample_oblique(&grid, &through, &progress).unwrap();
            split += usize::from(r.grid.intervals() != 1);
            let len: f64 = r.grid.depths().chunks_exact(2).map(|q| f64::from(q[1] - q[0])).sum();
            let chord = n as f64 * delta * 5f64.sqrt();
            assert!((len - chord).abs() < 1e-5, "{k}: {len} vs {chord}");
        }
        assert_eq!(split, 0, "rays through corners split into several intervals");
    }
}
