//! Set operations between two dexel grids of one frame, ray by ray, and the complement.
//!
//! The results are regularized: the closure of the interior of the exact set result. On one
//! ray that means the union of `[0, 1]` and `[1, 2]` is `[0, 2]`, their intersection is empty,
//! and the difference `[0, 2] - [1, 3]` is `[0, 1]`. A sweep visits the distinct endpoint
//! depths of both rays in order and emits an endpoint wherever the operation's truth value on
//! the open stretch before a depth differs from the one after it.
//!
//! Between grids ([`combine`], [`combine_windows`]) the result is also rid of what is below
//! the depth precision: an interval or a gap no longer than [`depth_precision`] is rounding,
//! not geometry (an opening's faces come back a few `f32` units off the operand's, so
//! `M \ open(M)` would otherwise keep a skin 1e-7 thick on every face the opening restores),
//! so such intervals are dropped and such gaps closed.

use crate::error::{Error, Result};
use rayon::prelude::*;

use crate::grid::dexel_grid::{build_rays, DexelGrid};
use crate::grid::frame::Frame;
use crate::sample::memory_estimate::try_reserve_exact;

/// A boolean operation of two solids.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SetOp {
    /// `A | B`
    Union,
    /// `A & B`
    Intersection,
    /// `A - B`
    Difference,
}

impl SetOp {
    fn apply(self, a: bool, b: bool) -> bool {
        match self {
            SetOp::Union => a || b,
            SetOp::Intersection => a && b,
            SetOp::Difference => a && !b,
        }
    }
}

/// Appends to `out` the regularized `op` of two rays' endpoint lists.
pub fn combine_rays(op: SetOp, a: &[f32], b: &[f32], out: &mut Vec<f32>) {
    let (mut i, mut j) = (0, 0);
    let mut inside = false;
    while i < a.len() || j < b.len() {
        let z = match (a.get(i), b.get(j)) {
            (Some(&x), Some(&y)) => x.min(y),
            (Some(&x), None) => x,
            (None, Some(&y)) => y,
            (None, None) => unreachable!("loop condition"),
        };
        while i < a.len() && a[i] == z {
            i += 1;
        }
        while j < b.len() && b[j] == z {
            j += 1;
        }
        // After passing every endpoint at depth z, an odd index means inside.
        let now = op.apply(i % 2 == 1, j % 2 == 1);
        if now != inside {
            out.push(z);
            inside = now;
        }
    }
}

/// Appends to `out` the complement of one ray's endpoints within `[lo, hi]`.
pub fn complement_ray(ray: &[f32], [lo, hi]: [f32; 2], out: &mut Vec<f32>) {
    let mut start = lo;
    for p in ray.chunks_exact(2) {
        if p[0] > start {
            out.push(start);
            out.push(p[0]);
        }
        start = p[1];
    }
    if hi > start {
        out.push(start);
        out.push(hi);
    }
}

/// The shortest length a set operation between grids of spacing `delta` keeps, at depths up
/// to `depth` in magnitude: `1e-4 delta` or 16 units in the last place of an `f32` there,
/// whichever is larger (16 units cover the rounding of a chain of a few dozen steps).
pub fn depth_precision(delta: f64, depth: f32) -> f32 {
    let ulps = 16.0 * f32::EPSILON * depth.abs();
    ((1e-4 * delta) as f32).max(ulps)
}

/// Drops the intervals of `out[from..]` no longer than the depth precision and closes the
/// gaps between them no longer than it (the gaps first, so that two nearly touching
/// intervals become one before their lengths are judged).
fn drop_below_precision(out: &mut Vec<f32>, from: usize, delta: f64) {
    let close = |a: f32, b: f32| b - a <= depth_precision(delta, a.abs().max(b.abs()));
    // In place: the gaps closed first, then the short intervals dropped.
    let (mut w, mut r) = (from, from);
    while r + 1 < out.len() {
        let (a, b) = (out[r], out[r + 1]);
        r += 2;
        if w > from && close(out[w - 1], a) {
            out[w - 1] = b;
        } else {
            out[w] = a;
            out[w + 1] = b;
            w += 2;
        }
    }
    let (mut kept, mut k) = (from, from);
    while k < w {
        if !close(out[k], out[k + 1]) {
            out[kept] = out[k];
            out[kept + 1] = out[k + 1];
            kept += 2;
        }
        k += 2;
    }
    out.truncate(kept);
}

/// `op(a, b)` ray by ray; both grids must have the same frame. The domain is the hull of
/// both; intervals and gaps below the depth precision are dropped ([`depth_precision`]).
pub fn combine(op: SetOp, a: &DexelGrid, b: &DexelGrid) -> Result<DexelGrid> {
    if a.frame() != b.frame() {
        return Err(Error::FrameMismatch(format!(
            "{op:?} needs grids of one frame; got {:?} and {:?}",
            a.frame(),
            b.frame()
        )));
    }
    let (da, db) = (a.domain(), b.domain());
    let domain = [da[0].min(db[0]), da[1].max(db[1])];
    let delta = a.frame().delta();
    build_rays(*a.frame(), domain, |r, out| {
        let from = out.len();
        combine_rays(op, a.ray(r), b.ray(r), out);
        drop_below_precision(out, from, delta);
    })
}

/// Ray `r` of a target frame `nu` rays wide, read in grid `g` whose ray `(0, 0)` is the
/// target's `(oi, oj)`: empty outside `g`.
fn window_ray(g: &DexelGrid, (oi, oj): (i64, i64), nu: usize, r: usize) -> &[f32] {
    let (i, j) = ((r % nu) as i64 - oi, (r / nu) as i64 - oj);
    let f = g.frame();
    if (0..f.nu() as i64).contains(&i) && (0..f.nw() as i64).contains(&j) {
        g.ray(j as usize * f.nu() + i as usize)
    } else {
        &[]
    }
}

/// `a op b` in `target`, where `a`, `b` and `target` are windows of one frame
/// ([`Frame::window`]): the same rays and depths, only their extents differ. Rays of `target`
/// outside a grid's window are empty in it; the parts of `a` and `b` outside `target` are left
/// out, which is what an intersection or a difference within `a`'s window needs, and for a
/// union a `target` covering both windows loses nothing.
pub fn combine_windows(
    op: SetOp,
    a: &DexelGrid,
    b: &DexelGrid,
    target: &Frame,
) -> Result<DexelGrid> {
    let place = |g: &DexelGrid| {
        target.lattice_offset(g.frame()).ok_or_else(|| {
            Error::FrameMismatch(format!(
                "{op:?} needs windows of one frame; got {:?} and {:?}",
                target,
                g.frame()
            ))
        })
    };
    let (pa, pb) = (place(a)?, place(b)?);
    let (da, db) = (a.domain(), b.domain());
    let domain = [da[0].min(db[0]), da[1].max(db[1])];
    let nu = target.nu();
    let delta = target.delta();
    build_rays(*target, domain, |r, out| {
        let (ra, rb) = (window_ray(a, pa, nu, r), window_ray(b, pb, nu, r));
        match op {
            SetOp::Union | SetOp::Difference if rb.is_empty() => out.extend_from_slice(ra),
            SetOp::Union if ra.is_empty() => out.extend_from_slice(rb),
            _ => {
                let from = out.len();
                combine_rays(op, ra, rb, out);
                drop_below_precision(out, from, delta);
            }
        }
    })
}

/// The union of many windows of one frame ([`Frame::window`]) in `target` (a window covering
/// them all), in one pass over its rows: each row sweeps the parts that cover it in the order
/// of their first column, so a ray costs what the parts on it hold, and the rays no part
/// covers cost a zero. Intervals and gaps below the depth precision are dropped where parts
/// meet ([`depth_precision`]).
pub fn union_windows(parts: &[DexelGrid], target: &Frame) -> Result<DexelGrid> {
    let (nu, nw) = (target.nu(), target.nw());
    // (first column, end column, first row, part) of each part, bucketed by row.
    let mut rows: Vec<Vec<(usize, usize, usize, usize)>> = vec![Vec::new(); nw];
    let mut domain = [f32::INFINITY, f32::NEG_INFINITY];
    for (p, g) in parts.iter().enumerate() {
        let (i0, j0) = target.lattice_offset(g.frame()).ok_or_else(|| {
            Error::FrameMismatch(format!(
                "a union needs windows of one frame; got {:?} and {:?}",
                target,
                g.frame()
            ))
        })?;
        let f = g.frame();
        let inside = i0 >= 0 && j0 >= 0 && i0 as usize + f.nu() <= nu && j0 as usize + f.nw() <= nw;
        if !inside {
            return Err(Error::FrameMismatch("a union's target must cover its parts".into()));
        }
        let (i0, j0) = (i0 as usize, j0 as usize);
        for row in &mut rows[j0..j0 + f.nw()] {
            row.push((i0, i0 + f.nu(), j0, p));
        }
        domain = [domain[0].min(g.domain()[0]), domain[1].max(g.domain()[1])];
    }
    if parts.is_empty() {
        domain = [0.0, 0.0];
    }
    let delta = target.delta();
    // Each row planned, then written once into the result: the stretches one part covers are
    // copied from it directly, only the rays several parts share are merged into a buffer.
    let plans: Vec<RowPlan> = rows
        .into_par_iter()
        .enumerate()
        .map(|(j, list)| plan_row(parts, &list, j, nu, delta))
        .collect::<Result<_>>()?;
    let total: usize = plans.iter().map(|p| p.len).sum();
    if u32::try_from(total).is_err() {
        return Err(Error::ResourceLimit(format!(
            "{total} fragments exceed the 2^32 a grid can index"
        )));
    }
    let mut offsets = Vec::new();
    try_reserve_exact(&mut offsets, target.rays() + 1, "the grid's offsets")?;
    let mut depths = Vec::new();
    try_reserve_exact(&mut depths, total, "the grid's endpoints")?;
    offsets.push(0u32);
    let mut jobs = Vec::with_capacity(plans.len());
    let mut rest_offsets = &mut offsets.spare_capacity_mut()[..target.rays()];
    let mut rest_depths = &mut depths.spare_capacity_mut()[..total];
    let mut base = 0u32;
    for plan in &plans {
        let (o, ot) = rest_offsets.split_at_mut(plan.counts.len());
        let (d, dt) = rest_depths.split_at_mut(plan.len);
        jobs.push((o, d, plan, base));
        base += plan.len as u32;
        (rest_offsets, rest_depths) = (ot, dt);
    }
    jobs.into_par_iter().for_each(|(o, d, plan, base)| {
        let mut at = base;
        for (x, &n) in o.iter_mut().zip(&plan.counts) {
            at += n;
            x.write(at);
        }
        let mut k = 0;
        for piece in &plan.pieces {
            let src = match *piece {
                Piece::Part { part, lo, hi } => &parts[part].depths()[lo..hi],
                Piece::Merged { lo, hi } => &plan.merged[lo..hi],
            };
            for (x, &v) in d[k..k + src.len()].iter_mut().zip(src) {
                x.write(v);
            }
            k += src.len();
        }
    });
    // SAFETY: every row plans a count for each of its `nu` rays and the endpoints it counts
    // (`len`), so the slices above cover the `rays` offsets after the first and the `total`
    // endpoints, and each was written from its row's plan.
    unsafe {
        offsets.set_len(target.rays() + 1);
        depths.set_len(total);
    }
    Ok(DexelGrid::from_valid_parts(*target, domain, offsets, depths))
}

/// Where a row of a union's endpoints come from, in order.
enum Piece {
    /// `parts[part].depths()[lo..hi]`.
    Part { part: usize, lo: usize, hi: usize },
    /// `merged[lo..hi]` of the row's plan.
    Merged { lo: usize, hi: usize },
}

/// A row of [`union_windows`]: each ray's endpoint count, and where the endpoints come from.
struct RowPlan {
    counts: Vec<u32>,
    pieces: Vec<Piece>,
    merged: Vec<f32>,
    len: usize,
}

/// The plan of row `j` of a union's target, `nu` rays wide, from the parts covering it
/// (`(first column, end column, first row, part)`). The row's columns cut where a part starts
/// or ends: between two cuts the parts on the rays are the same, so a stretch one part covers
/// is taken from it whole.
fn plan_row(
    parts: &[DexelGrid],
    list: &[(usize, usize, usize, usize)],
    j: usize,
    nu: usize,
    delta: f64,
) -> Result<RowPlan> {
    let mut cuts: Vec<usize> = list.iter().flat_map(|w| [w.0, w.1]).collect();
    cuts.extend([0, nu]);
    cuts.sort_unstable();
    cuts.dedup();
    let row_of = |&(i0, _, j0, p): &(usize, usize, usize, usize), i: usize| {
        let g = &parts[p];
        (p, (j - j0) * g.frame().nu() + (i - i0))
    };
    let mut counts = Vec::new();
    try_reserve_exact(&mut counts, nu, "a row of rays' counts")?;
    let (mut pieces, mut merged, mut len) = (Vec::new(), Vec::new(), 0);
    let (mut a, mut b, mut on) = (Vec::new(), Vec::new(), Vec::new());
    for span in cuts.windows(2) {
        let (start, end) = (span[0], span[1]);
        on.clear();
        on.extend(list.iter().filter(|w| w.0 <= start && start < w.1));
        match on.as_slice() {
            [] => counts.resize(counts.len() + (end - start), 0),
            [only] => {
                let (part, first) = row_of(only, start);
                let off = &parts[part].offsets()[first..=first + (end - start)];
                counts.extend(off.windows(2).map(|w| w[1] - w[0]));
                let (lo, hi) = (off[0] as usize, off[end - start] as usize);
                pieces.push(Piece::Part { part, lo, hi });
                len += hi - lo;
            }
            [first, rest @ ..] => {
                let from = merged.len();
                for i in start..end {
                    let ray = |w: &(usize, usize, usize, usize)| {
                        let (part, r) = row_of(w, i);
                        parts[part].ray(r)
                    };
                    let before = merged.len();
                    a.clear();
                    a.extend_from_slice(ray(first));
                    for w in rest {
                        b.clear();
                        combine_rays(SetOp::Union, &a, ray(w), &mut b);
                        std::mem::swap(&mut a, &mut b);
                    }
                    merged.extend_from_slice(&a);
                    drop_below_precision(&mut merged, before, delta);
                    counts.push((merged.len() - before) as u32);
                }
                pieces.push(Piece::Merged { lo: from, hi: merged.len() });
                len += merged.len() - from;
            }
        }
    }
    Ok(RowPlan { counts, pieces, merged, len })
}

/// The complement of `grid` within its depth domain, ray by ray.
pub fn complement(grid: &DexelGrid) -> Result<DexelGrid> {
    let domain = grid.domain();
    build_rays(*grid.frame(), domain, |r, out| complement_ray(grid.ray(r), domain, out))
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn intervals() -> impl Strategy<Value = Vec<f32>> {
        prop::collection::vec(1u32..5, 0..14).prop_map(|steps| {
            let mut at = 0;
            let mut out: Vec<f32> = steps
                .iter()
                .map(|s| {
                    at += s;
                    at as f32
                })
                .collect();
            out.truncate(out.len() & !1);
            out
        })
    }

    fn member(ray: &[f32], x: f32) -> bool {
        ray.chunks_exact(2).any(|p| p[0] <= x && x <= p[1])
    }

    proptest! {
        #[test]
        fn set_ops_match_pointwise_membership(a in intervals(), b in intervals()) {
            for op in [SetOp::Union, SetOp::Intersection, SetOp::Difference] {
                let mut out = Vec::new();
                combine_rays(op, &a, &b, &mut out);
                prop_assert!(out.len() % 2 == 0);
                prop_assert!(out.windows(2).all(|w| w[0] < w[1]), "{:?}", out);
                // Endpoints are integers: the open stretches are probed at half-integers,
                // which decide the regularized result.
                for k in -2..70 {
                    let x = k as f32 + 0.5;
                    prop_assert_eq!(member(&out, x), op.apply(member(&a, x), member(&b, x)), "{:?} x = {}", op, x);
                }
            }
            let mut c = Vec::new();
            complement_ray(&a, [-3.0, 80.0], &mut c);
            prop_assert!(c.windows(2).all(|w| w[0] < w[1]));
            for k in -3..80 {
                let x = k as f32 + 0.5;
                prop_assert_eq!(member(&c, x), !member(&a, x));
            }
        }
    }

    #[test]
    fn touching_and_regularized_cases() {
        let mut out = Vec::new();
        combine_rays(SetOp::Union, &[0.0, 1.0], &[1.0, 2.0], &mut out);
        assert_eq!(out, [0.0, 2.0]);
        out.clear();
        combine_rays(SetOp::Intersection, &[0.0, 1.0], &[1.0, 2.0], &mut out);
        assert!(out.is_empty());
        out.clear();
        combine_rays(SetOp::Difference, &[0.0, 2.0], &[1.0, 3.0], &mut out);
        assert_eq!(out, [0.0, 1.0]);
        out.clear();
        combine_rays(SetOp::Difference, &[0.0, 3.0], &[1.0, 2.0], &mut out);
        assert_eq!(out, [0.0, 1.0, 2.0, 3.0]);
        out.clear();
        complement_ray(&[0.0, 1.0], [0.0, 1.0], &mut out);
        assert!(out.is_empty());
    }

    #[test]
    fn grids_lose_what_is_below_the_depth_precision_and_keep_the_rest() {
        use crate::grid::frame::Frame;
        let frame =
            Frame::new([0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0; 3], 0.1, 1, 1)
                .unwrap();
        let grid = |d: &[f32]| {
            DexelGrid::from_parts(frame, [0.0, 4.0], vec![0, d.len() as u32], d.to_vec()).unwrap()
        };
        let ulp = |x: f32| f32::from_bits(x.to_bits() + 1);
        // An opening's face come back one unit off: no skin is left, no slit either.
        let skin = combine(SetOp::Difference, &grid(&[0.0, 2.0]), &grid(&[0.0, ulp(2.0) - 4e-7]));
        assert_eq!(skin.unwrap().depths(), &[] as &[f32]);
        let slit = combine(SetOp::Union, &grid(&[0.0, 1.0]), &grid(&[ulp(1.0), 2.0])).unwrap();
        assert_eq!(slit.depths(), &[0.0, 2.0]);
        // A thousandth of the spacing is geometry.
        let thin = combine(SetOp::Difference, &grid(&[0.0, 2.0]), &grid(&[0.0, 1.9999])).unwrap();
        assert_eq!(thin.depths(), &[1.9999, 2.0]);
        assert!(depth_precision(0.1, 2.0) < 1e-4 * 0.1 + 1e-12);
    }
}
