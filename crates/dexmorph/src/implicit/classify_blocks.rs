//! Blocks of rays settled at once: interval enclosures over boxes of (rays, depths).
//!
//! A block is a rectangle of rays `i0..i1` by `j0..j1` and a depth span `[t0, t1]`; over
//! it the local coordinates range over the hull of the corner rays' points (widened by a
//! millionth of a millionth for the rounding between rays), and [`Tape::enclose`] bounds
//! `f` and its derivative along the rays. A block is settled, for every ray in it, as
//! [`Kind::Inside`], [`Kind::Outside`] or [`Kind::Monotone`] (the derivative along the rays
//! excludes 0: on each ray at most one crossing, told by the ends' signs) by the same rules
//! as one ray's spans ([`super::find_crossings`]). An unsettled block is halved in depth
//! while its depth span is longer than its width, else halved across the rays; a single
//! ray's unsettled span is left to [`Kind::Search`], the one-ray search. Blocks are visited
//! depth first, in increasing depth for every ray, so each ray's records come in depth order.

use super::interval::{Dual, Iv};
use super::tape::Tape;

/// How a block's span is settled on each of its rays.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Kind {
    Inside,
    Outside,
    Monotone,
    Search,
}

/// A depth span of one ray and how it is settled.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Record {
    pub t0: f64,
    pub t1: f64,
    pub kind: Kind,
}

/// The rays of a band: their local origins, depth spans inside the box, and records.
pub(crate) struct Band<'a> {
    pub tape: &'a Tape,
    /// The local direction of the rays.
    pub direction: [f64; 3],
    /// The ray spacing (block widths are compared with depth spans in it).
    pub delta: f64,
    /// Rays per row.
    pub nu: usize,
    /// Per ray of the band (row-major), its local origin.
    pub origins: &'a [[f64; 3]],
    /// Per ray of the band, its depth span inside the box.
    pub spans: &'a [Option<(f64, f64)>],
    /// Per register of the tape, whether it varies along the rays ([`Tape::varying`]): the
    /// others are the same over every depth span of a rectangle of rays.
    pub varying: &'a [bool],
}

/// Settles the block `i0..i1` by `j0..j1` (rows of the band) over the depth span of its
/// rays, appending to `records[ray]`; returns the enclosures evaluated.
pub(crate) fn classify(
    band: &Band,
    (i0, i1): (usize, usize),
    (j0, j1): (usize, usize),
    records: &mut [Vec<Record>],
    regs: &mut Vec<Dual>,
) -> u64 {
    let (mut t0, mut t1) = (f64::INFINITY, f64::NEG_INFINITY);
    for j in j0..j1 {
        for &(a, b) in band.spans[j * band.nu + i0..j * band.nu + i1].iter().flatten() {
            t0 = t0.min(a);
            t1 = t1.max(b);
        }
    }
    if t0 >= t1 {
        return 0;
    }
    let mut evaluations = 0;
    settle(band, (i0, i1), (j0, j1), (t0, t1), records, (regs, false), &mut evaluations);
    evaluations
}

/// Settles a block; `kept` tells whether `regs` holds the registers that do not vary along
/// the rays for this rectangle of rays (then only the others are evaluated). Returns
/// whether they still do.
fn settle(
    band: &Band,
    (i0, i1): (usize, usize),
    (j0, j1): (usize, usize),
    (t0, t1): (f64, f64),
    records: &mut [Vec<Record>],
    (regs, kept): (&mut Vec<Dual>, bool),
    evaluations: &mut u64,
) -> bool {
    let push = |kind: Kind, records: &mut [Vec<Record>]| {
        for j in j0..j1 {
            for i in i0..i1 {
                if band.spans[j * band.nu + i].is_some() {
                    records[j * band.nu + i].push(Record { t0, t1, kind });
                }
            }
        }
    };
    let vars = coordinates(band, (i0, i1), (j0, j1), (t0, t1));
    let e = band.tape.enclose(vars, regs, kept.then_some(band.varying));
    *evaluations += 1;
    if e.nan == 2 || e.v.lo > 0.0 {
        push(Kind::Outside, records);
        return true;
    }
    if e.nan == 0 && e.v.hi <= 0.0 {
        push(Kind::Inside, records);
        return true;
    }
    if e.nan == 0 && !e.d.holds_zero() {
        push(Kind::Monotone, records);
        return true;
    }
    let (wi, wj) = (i1 - i0, j1 - j0);
    let width = wi.max(wj) as f64 * band.delta;
    if t1 - t0 > width {
        let m = 0.5 * (t0 + t1);
        // The same rectangle: what does not vary along the rays is kept, unless the first
        // half split across the rays.
        let kept = settle(band, (i0, i1), (j0, j1), (t0, m), records, (regs, true), evaluations);
        settle(band, (i0, i1), (j0, j1), (m, t1), records, (regs, kept), evaluations)
    } else if wi == 1 && wj == 1 {
        push(Kind::Search, records);
        true
    } else if wi >= wj {
        let m = i0 + wi / 2;
        settle(band, (i0, m), (j0, j1), (t0, t1), records, (regs, false), evaluations);
        settle(band, (m, i1), (j0, j1), (t0, t1), records, (regs, false), evaluations);
        false
    } else {
        let m = j0 + wj / 2;
        settle(band, (i0, i1), (j0, m), (t0, t1), records, (regs, false), evaluations);
        settle(band, (i0, i1), (m, j1), (t0, t1), records, (regs, false), evaluations);
        false
    }
}

/// The local coordinates' ranges over the block (the hull of its corner rays' points at
/// both depths, as each ray computes them, widened for the rounding between rays) and their
/// derivatives along the rays.
fn coordinates(
    band: &Band,
    (i0, i1): (usize, usize),
    (j0, j1): (usize, usize),
    (t0, t1): (f64, f64),
) -> [Dual; 3] {
    let corners = [(i0, j0), (i1 - 1, j0), (i0, j1 - 1), (i1 - 1, j1 - 1)];
    [0, 1, 2].map(|k| {
        let d = band.direction[k];
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for &(i, j) in &corners {
            let o = band.origins[j * band.nu + i][k];
            for t in [t0, t1] {
                let x = o + t * d;
                lo = lo.min(x);
                hi = hi.max(x);
            }
        }
        let pad = 1e-12 * lo.abs().max(hi.abs()) + f64::MIN_POSITIVE;
        Dual { v: Iv { lo: lo - pad, hi: hi + pad }, d: Iv { lo: d, hi: d }, nan: 0 }
    })
}
