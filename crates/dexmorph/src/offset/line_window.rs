//! Union or intersection of the copies of a grid moved by `k` lattice steps, for every `k` in
//! `[-n, n]`, at a cost independent of `n`: the van Herk / Gil–Werman sliding window
//! (M. van Herk, *Pattern Recognition Letters* 13, 1992; J. Gil and M. Werman, *IEEE PAMI* 15,
//! 1993), on interval lists instead of numbers.
//!
//! A step moves by `(du, dw)` columns (coprime integers) and `dv` in depth. Column `t` of a lattice line (the
//! columns `p0 + t (du, dw)`) receives `out[t] = op over s in [t - n, t + n] of
//! C[s] + (t - s) dv`. The line is cut into blocks of `W = 2n + 1` columns; within a block of
//! first column `b`, with `E[s] = C[s] - (s - b) dv`, the suffixes `S[s] = E[s] op ... op
//! E[end]` and prefixes `P[s] = E[b] op ... op E[s]` take one merge per column each, and the
//! window of `t` is the suffix of one block and the prefix of the next:
//! `out[t] = (S[t - n] + (t - b1) dv) op (P[t + n] + (t - b2) dv)`: three merges per column
//! whatever `n`, where repeated doubling takes `log3 (2n + 1)` three-way passes.
//!
//! Columns off the frame are empty: a window reaching past the end of its line loses those
//! columns in a union and empties an intersection, as shifted copies of the grid would.
//! With `dv = 0` no depth is computed, so the result is exactly that of moving copies; with
//! `dv != 0` each endpoint is rounded twice to `f32` (into the block's depths and back).

use rayon::prelude::*;

use crate::error::Result;
use crate::grid::dexel_grid::{build_rays, DexelGrid};
use crate::grid::ray_set_ops::{combine_rays, SetOp};
use crate::sample::memory_estimate::{try_reserve, try_reserve_exact};

/// The lattice lines of one column step over a `nu x nw` frame: the columns
/// `(i0, j0) + t (du, dw)`, each line from a column whose predecessor is off the frame.
#[derive(Debug, Clone)]
struct Lines {
    nu: usize,
    nw: usize,
    /// The step: `du > 0`, or `du = 0` and `dw > 0`; coprime.
    d: (i64, i64),
    /// The first column of each line, `(i0, j0)`.
    starts: Vec<(usize, usize)>,
}

impl Lines {
    fn new(nu: usize, nw: usize, d: (i64, i64)) -> Lines {
        let mut lines = Lines { nu, nw, d, starts: Vec::new() };
        for j in 0..nw {
            for i in 0..nu {
                if lines.back(i, j) == 0 {
                    lines.starts.push((i, j));
                }
            }
        }
        lines
    }

    fn count(&self) -> usize {
        self.starts.len()
    }

    /// How many steps back from column `(i, j)` stay on the frame.
    fn back(&self, i: usize, j: usize) -> usize {
        let (du, dw) = self.d;
        let along = |x: usize, d: i64, n: usize| match d {
            0 => usize::MAX,
            d if d > 0 => x / d as usize,
            d => (n - 1 - x) / d.unsigned_abs() as usize,
        };
        along(i, du, self.nu).min(along(j, dw, self.nw))
    }

    /// How many columns line `k` holds, and its first.
    fn line(&self, k: usize) -> ((usize, usize), usize) {
        let (i0, j0) = self.starts[k];
        let (du, dw) = self.d;
        let ahead = |x: usize, d: i64, n: usize| match d {
            0 => usize::MAX,
            d if d > 0 => (n - 1 - x) / d as usize,
            d => x / d.unsigned_abs() as usize,
        };
        ((i0, j0), 1 + ahead(i0, du, self.nu).min(ahead(j0, dw, self.nw)))
    }

    /// Line and position of column `(i, j)`.
    fn locate(&self, i: usize, j: usize, line_of_start: &[u32]) -> (usize, usize) {
        let t = self.back(i, j);
        let (i0, j0) = self.at((i, j), -(t as i64));
        (line_of_start[j0 * self.nu + i0] as usize, t)
    }

    /// The column `t` steps from `(i, j)`.
    fn at(&self, (i, j): (usize, usize), t: i64) -> (usize, usize) {
        ((i as i64 + t * self.d.0) as usize, (j as i64 + t * self.d.1) as usize)
    }

    fn column(&self, start: (usize, usize), t: usize) -> usize {
        let (i, j) = self.at(start, t as i64);
        j * self.nu + i
    }
}

/// The result columns of one line, CSR.
#[derive(Default)]
struct LineOut {
    offsets: Vec<u32>,
    depths: Vec<f32>,
}

/// Per-line scratch: the block depths (CSR over the line's columns), the suffixes and the
/// running prefix.
#[derive(Default)]
struct Scratch {
    e_off: Vec<u32>,
    e: Vec<f32>,
    /// The suffix of column `s` lies in `suf[s % 2]`, at `suf_at[s]`: each is merged from the
    /// next column's, in the other buffer, straight into its own.
    suf: [Vec<f32>; 2],
    suf_at: Vec<(u32, u32)>,
    pre: Vec<f32>,
    next: Vec<f32>,
}

fn slice<'a>(off: &[u32], data: &'a [f32], k: usize) -> &'a [f32] {
    &data[off[k] as usize..off[k + 1] as usize]
}

/// Appends `list + dz` (intervals that touch after rounding merge, emptied ones go).
pub(crate) fn push_shifted(list: &[f32], dz: f32, out: &mut Vec<f32>) {
    if dz == 0.0 {
        out.extend_from_slice(list);
        return;
    }
    let start = out.len();
    for p in list.chunks_exact(2) {
        let (a, b) = (p[0] + dz, p[1] + dz);
        if a >= b {
            continue;
        }
        if out.len() > start && a <= out[out.len() - 1] {
            let last = out.len() - 1;
            out[last] = b;
        } else {
            out.extend_from_slice(&[a, b]);
        }
    }
}

/// Appends the regularized union or intersection of `a + da` and `b + db`.
fn push_combined(op: SetOp, (a, da): (&[f32], f32), (b, db): (&[f32], f32), out: &mut Vec<f32>) {
    let start = out.len();
    let (mut i, mut j) = (0, 0);
    let get = |l: &[f32], k: usize, d: f32| (l[k] + d, l[k + 1] + d);
    if op == SetOp::Intersection {
        while i < a.len() && j < b.len() {
            let ((a0, a1), (b0, b1)) = (get(a, i, da), get(b, j, db));
            let (lo, hi) = (a0.max(b0), a1.min(b1));
            if lo < hi {
                if out.len() > start && lo <= out[out.len() - 1] {
                    let last = out.len() - 1;
                    out[last] = hi;
                } else {
                    out.extend_from_slice(&[lo, hi]);
                }
            }
            if a1 < b1 {
                i += 2;
            } else {
                j += 2;
            }
        }
        return;
    }
    while i < a.len() || j < b.len() {
        let take_a = j >= b.len() || (i < a.len() && a[i] + da <= b[j] + db);
        let (lo, hi) = if take_a { get(a, i, da) } else { get(b, j, db) };
        if take_a {
            i += 2;
        } else {
            j += 2;
        }
        if lo >= hi {
            continue;
        }
        if out.len() > start && lo <= out[out.len() - 1] {
            let last = out.len() - 1;
            out[last] = out[last].max(hi);
        } else {
            out.extend_from_slice(&[lo, hi]);
        }
    }
}

/// `op` of the copies of `grid` moved by `k (du, dw)` columns and `k dv` in depth for `k` in
/// `[-n, n]` (see the module documentation); `op` is a union or an intersection.
pub fn window_along_lines(
    grid: &DexelGrid,
    (du, dw, dv): (i64, i64, f64),
    n: usize,
    op: SetOp,
) -> Result<DexelGrid> {
    // The window is symmetric: the opposite step with the opposite depth gives the same copies.
    let (d, dv) = if du < 0 || (du == 0 && dw < 0) { ((-du, -dw), -dv) } else { ((du, dw), dv) };
    let f = *grid.frame();
    let lines = Lines::new(f.nu(), f.nw(), d);
    let w = 2 * n + 1;
    let outs: Vec<LineOut> = (0..lines.count())
        .into_par_iter()
        .map_init(Scratch::default, |sc, k| {
            let (start, len) = lines.line(k);
            let column = |t: usize| grid.ray(lines.column(start, t));
            line_window(column, len, w, dv, op, sc)
        })
        .collect::<Result<_>>()?;
    let [lo, hi] = grid.domain();
    let reach = (n as f64 * dv.abs()) as f32;
    let domain = if op == SetOp::Union { [lo - reach, hi + reach] } else { [lo, hi] };
    let mut line_of_start = Vec::new();
    try_reserve_exact(&mut line_of_start, f.rays(), "the lines of the columns")?;
    line_of_start.resize(f.rays(), u32::MAX);
    for (k, &(i, j)) in lines.starts.iter().enumerate() {
        line_of_start[j * f.nu() + i] = k as u32;
    }
    build_rays(f, domain, |r, out| {
        let (line, pos) = lines.locate(r % f.nu(), r / f.nu(), &line_of_start);
        let o = &outs[line];
        out.extend_from_slice(slice(&o.offsets, &o.depths, pos));
    })
}

/// One line of `len` columns (`column(t)`), windows of `w = 2n + 1` columns; its output is
/// reserved fallibly ([`crate::Error::OutOfMemory`]).
fn line_window<'a>(
    column: impl Fn(usize) -> &'a [f32],
    len: usize,
    w: usize,
    dv: f64,
    op: SetOp,
    sc: &mut Scratch,
) -> Result<LineOut> {
    let n = w / 2;
    let base = |s: usize| s - s % w;
    let dz = |steps: i64| (steps as f64 * dv) as f32;
    let Scratch { e_off, e, suf, suf_at, pre, next } = sc;
    // E: each column in the depths of its block (the column itself when nothing moves).
    e_off.clear();
    e.clear();
    if dv != 0.0 {
        e_off.push(0);
        for s in 0..len {
            push_shifted(column(s), -dz((s - base(s)) as i64), e);
            e_off.push(e.len() as u32);
        }
    }
    let e_of = |s: usize| if dv == 0.0 { column(s) } else { slice(e_off, e, s) };
    // Suffixes, backward within each block.
    suf.iter_mut().for_each(Vec::clear);
    suf_at.clear();
    suf_at.resize(len, (0, 0));
    for s in (0..len).rev() {
        let [even, odd] = &mut *suf;
        let (own, other) = if s % 2 == 0 { (even, &*odd) } else { (odd, &*even) };
        let start = own.len();
        if s + 1 == len || (s + 1) % w == 0 {
            own.extend_from_slice(e_of(s));
        } else {
            let (a, b) = suf_at[s + 1];
            combine_rays(op, e_of(s), &other[a as usize..b as usize], own);
        }
        suf_at[s] = (start as u32, own.len() as u32);
    }
    let suffix = |s: usize| {
        let (a, b) = suf_at[s];
        &suf[s % 2][a as usize..b as usize]
    };
    // Prefixes, forward within each block, made as the windows need them (their last column
    // never decreases): `pre` is the prefix of column `made - 1`.
    let mut made = 0;
    let mut prefix_to = |hi: usize, pre: &mut Vec<f32>| {
        for s in made..=hi {
            if s == base(s) {
                pre.clear();
                pre.extend_from_slice(e_of(s));
            } else {
                next.clear();
                combine_rays(op, pre, e_of(s), next);
                std::mem::swap(pre, next);
            }
        }
        made = made.max(hi + 1);
    };
    let mut out = LineOut { offsets: Vec::new(), depths: Vec::new() };
    try_reserve_exact(&mut out.offsets, len + 1, "the offsets of a line of columns")?;
    out.offsets.push(0);
    for t in 0..len {
        let (lo, hi) = (t as i64 - n as i64, t + n);
        if op == SetOp::Intersection && (lo < 0 || hi >= len) {
            out.offsets.push(out.depths.len() as u32);
            continue;
        }
        let (lo, hi) = (lo.max(0) as usize, hi.min(len - 1));
        let (b1, b2) = (base(lo), base(hi));
        let here = |b: usize| dz(t as i64 - b as i64);
        // Room for the window's endpoints, at most those of the lists it combines.
        let what = "the endpoints of a line of columns";
        if b1 == b2 && lo != b1 {
            // The window is clipped at the end of the line to a suffix.
            try_reserve(&mut out.depths, suffix(lo).len(), what)?;
            push_shifted(suffix(lo), here(b1), &mut out.depths);
        } else {
            prefix_to(hi, pre);
            if b1 == b2 {
                // The window is one block, or clipped at the start of the line to a prefix.
                try_reserve(&mut out.depths, pre.len(), what)?;
                push_shifted(pre, here(b1), &mut out.depths);
            } else {
                try_reserve(&mut out.depths, suffix(lo).len() + pre.len(), what)?;
                push_combined(op, (suffix(lo), here(b1)), (pre, here(b2)), &mut out.depths);
            }
        }
        out.offsets.push(out.depths.len() as u32);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Aabb;
    use crate::grid::frame::{Axis, Frame};
    use crate::grid::ray_set_ops::combine;
    use crate::mesh::primitives::{icosphere, merge, torus};
    use crate::mesh::Mesh;
    use crate::offset::lattice_segment::translate;
    use crate::progress::Progress;
    use crate::sample::dexelize_mesh::{dexelize, DexelizeOptions};

    fn solid() -> DexelGrid {
        let mesh =
            merge(&[icosphere([0.3, -0.2, 0.1], 1.0, 3), torus([0.0; 3], 1.6, 0.35, 32, 16)]);
        let mesh = Mesh::new(mesh).unwrap();
        let b = Aabb { min: [-2.6, -2.4, -1.5], max: [2.4, 2.6, 1.5] };
        let frame = Frame::axis_covering(&b, Axis::Z, 0.1, 0.0).unwrap();
        dexelize(&mesh, &frame, &DexelizeOptions::default(), &Progress::new()).unwrap().grid
    }

    /// The copies moved one by one and combined.
    fn slow(g: &DexelGrid, (du, dw, dv): (i64, i64, f64), n: usize, op: SetOp) -> DexelGrid {
        let mut acc = g.clone();
        for k in 1..=n as i64 {
            for s in [k, -k] {
                acc = combine(op, &acc, &translate(g, s * du, s * dw, s as f64 * dv).unwrap())
                    .unwrap();
            }
        }
        acc
    }

    #[test]
    fn horizontal_windows_equal_the_moved_copies_exactly() {
        let g = solid();
        for d in [(1, 0), (0, 1), (1, 1), (1, -1), (-1, 1), (0, -1), (1, 2), (-2, 1), (2, -1)] {
            for (n, op) in [(1, SetOp::Union), (4, SetOp::Union), (3, SetOp::Intersection)] {
                let fast = window_along_lines(&g, (d.0, d.1, 0.0), n, op).unwrap();
                let slow = slow(&g, (d.0, d.1, 0.0), n, op);
                assert!(fast.fragments() > 100, "{d:?} {n} {op:?}");
                assert_eq!(fast.offsets(), slow.offsets(), "{d:?} {n} {op:?}");
                assert_eq!(fast.depths(), slow.depths(), "{d:?} {n} {op:?}");
            }
        }
    }

    #[test]
    fn windows_with_depth_equal_the_moved_copies_to_rounding() {
        let g = solid();
        for (d, dv) in
            [((1, 1), 0.1), ((1, -1), -0.07), ((0, 1), 0.1), ((-1, 0), 0.05), ((1, -2), 0.2)]
        {
            for (n, op) in [(5, SetOp::Union), (2, SetOp::Intersection)] {
                let fast = window_along_lines(&g, (d.0, d.1, dv), n, op).unwrap();
                let slow = slow(&g, (d.0, d.1, dv), n, op);
                assert!(fast.fragments() > 100);
                assert_eq!(fast.offsets(), slow.offsets(), "{d:?} {n} {op:?}");
                for (a, b) in fast.depths().iter().zip(slow.depths()) {
                    assert!((a - b).abs() <= 2e-6, "{d:?} {n} {op:?}: {a} vs {b}");
                }
            }
        }
    }
}
