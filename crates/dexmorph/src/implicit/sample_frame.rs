//! An implicit solid sampled along every ray of a frame, bands of rows in parallel.
//!
//! Each ray is mapped into the solid's local coordinates (`o + t d`, `t` the frame's depth)
//! and clipped to the local box (slabs) and to the grid's depth domain (the depths of the
//! box's world corners, rounded outward to `f32`). A band's rays are settled in blocks
//! ([`classify`]); each ray then resolves its records in depth order on its specialized
//! tape ([`RayTape::specialize`]): monotone spans by their ends' signs and Newton's method,
//! unsettled ones by [`find_intervals`]. The `f64` endpoints are rounded to the nearest
//! `f32`; intervals that round to nothing are dropped and intervals that round to touching
//! are merged, as the grid's invariants require.

use rayon::prelude::*;

use super::classify_blocks::{classify, Band, Kind, Record};
use super::find_crossings::{find_intervals, inside, newton, Effort, Span};
use super::interval::Dual;
use super::tape::{RayTape, Tape};
use crate::error::Result;
use crate::geometry::Aabb;
use crate::grid::dexel_grid::{assemble, enclosing_domain, DexelGrid};
use crate::grid::frame::Frame;
use crate::progress::Progress;
use crate::sample::dexelize_mesh::band_rows;

/// The minimum feature as a fraction of the ray spacing.
pub(crate) const LEAF_PER_SPACING: f64 = 1.0 / 64.0;

/// What the tape is sampled with: the world-to-local map as a 3x4 matrix and the local box.
pub(crate) struct Setup<'a> {
    pub tape: &'a Tape,
    pub to_local: [[f64; 4]; 3],
    pub local_box: Aabb,
    /// The box's corners in world coordinates.
    pub corners: [[f64; 3]; 8],
}

/// Rays per side of the blocks a band is cut into before [`classify`] splits them.
const BLOCK: usize = 16;

#[derive(Default)]
struct Scratch {
    ray: RayTape,
    stack: Vec<Span>,
    found: Vec<f64>,
    searched: Vec<f64>,
    origins: Vec<[f64; 3]>,
    spans: Vec<Option<(f64, f64)>>,
    records: Vec<Vec<Record>>,
    regs: Vec<Dual>,
}

/// The grid of the solid in `frame`, and the effort summed over the rays.
pub(crate) fn sample_frame(
    setup: &Setup,
    frame: &Frame,
    progress: &Progress,
) -> Result<(DexelGrid, Effort)> {
    let depths = setup.corners.map(|p| frame.to_local(p).2);
    let lo = depths.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = depths.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let domain = enclosing_domain(lo, hi);
    let (nu, nw) = (frame.nu(), frame.nw());
    let rows_per_band = band_rows(nu, nw);
    let bands = nw.div_ceil(rows_per_band);
    let leaf = frame.delta() * LEAF_PER_SPACING;
    let tolerance = frame.delta() * 1e-9;
    let m = &setup.to_local;
    let apply = |p: [f64; 3], w: f64| {
        [0, 1, 2].map(|i| m[i][0] * p[0] + m[i][1] * p[1] + m[i][2] * p[2] + m[i][3] * w)
    };
    let direction = apply(frame.direction(), 0.0);
    let varying = setup.tape.varying(direction);
    progress.start("implicit", nw as u64);
    let results: Vec<(Vec<u32>, Vec<f32>, Effort)> = (0..bands)
        .into_par_iter()
        .map_init(Scratch::default, |scratch, band| {
            progress.check()?;
            let rows = band * rows_per_band..((band + 1) * rows_per_band).min(nw);
            let rays = rows.len() * nu;
            let mut effort = Effort::default();
            let Scratch { ray, stack, found, searched, origins, spans, records, regs } = scratch;
            origins.clear();
            spans.clear();
            for j in rows.clone() {
                for i in 0..nu {
                    let origin = apply(frame.point(i, j, 0.0), 1.0);
                    origins.push(origin);
                    spans.push(clip(origin, direction, &setup.local_box, domain));
                }
            }
            records.resize_with(rays.max(records.len()), Vec::new);
            records[..rays].iter_mut().for_each(Vec::clear);
            let blocks = Band {
                tape: setup.tape,
                direction,
                delta: frame.delta(),
                nu,
                origins,
                spans,
                varying: &varying,
            };
            for i0 in (0..nu).step_by(BLOCK) {
                let cols = (i0, (i0 + BLOCK).min(nu));
                effort.evaluations += classify(&blocks, cols, (0, rows.len()), records, regs);
            }
            let mut counts = Vec::with_capacity(rays);
            let mut out = Vec::new();
            for r in 0..rays {
                let before = out.len();
                if let Some(span) = spans[r] {
                    let needs_tape =
                        records[r].iter().any(|x| matches!(x.kind, Kind::Monotone | Kind::Search));
                    if needs_tape {
                        ray.specialize(setup.tape, origins[r], direction);
                    }
                    found.clear();
                    let lines = (leaf, tolerance);
                    resolve(ray, span, &records[r], lines, (stack, searched), found, &mut effort);
                    push_rounded(found, domain, &mut out);
                }
                counts.push((out.len() - before) as u32);
            }
            progress.advance("implicit", rows.len() as u64)?;
            Ok((counts, out, effort))
        })
        .collect::<Result<_>>()?;
    let mut total = Effort::default();
    let mut chunks = Vec::with_capacity(results.len());
    for (counts, out, effort) in results {
        total.evaluations += effort.evaluations;
        total.unresolved += effort.unresolved;
        chunks.push((counts, out));
    }
    Ok((assemble(*frame, domain, chunks)?, total))
}

/// Appends `[a, b]` to the sorted intervals `found`, merging it with the last if they meet.
fn push_interval(found: &mut Vec<f64>, a: f64, b: f64) {
    match found.last_mut() {
        Some(last) if *last >= a => *last = last.max(b),
        _ => found.extend([a, b]),
    }
}

/// One ray's intervals from its records, in depth order: monotone spans by their ends'
/// signs and Newton's method, the others by the one-ray search.
fn resolve(
    ray: &mut RayTape,
    (ta, tb): (f64, f64),
    records: &[Record],
    (leaf, tolerance): (f64, f64),
    (stack, searched): (&mut Vec<Span>, &mut Vec<f64>),
    found: &mut Vec<f64>,
    effort: &mut Effort,
) {
    // The last end evaluated, its value and slope (consecutive records share their ends).
    let mut last: Option<(f64, f64, f64)> = None;
    let mut value = |ray: &mut RayTape, t: f64, effort: &mut Effort| match last {
        Some((s, f, d)) if s == t => (f, d),
        _ => {
            effort.evaluations += 1;
            let (f, d) = ray.point_slope(t);
            last = Some((t, f, d));
            (f, d)
        }
    };
    // A record clipped to the ray's span, if anything is left.
    let clipped = |k: usize| {
        let rec = records.get(k)?;
        let (a, b) = (rec.t0.max(ta), rec.t1.min(tb));
        (a < b).then_some((a, b, rec.kind))
    };
    // The side at `t` settled by the record `k`, when it is all inside or all outside and
    // has `t` at its end (`at_end`) or start.
    let settled_side = |k: Option<usize>, t: f64, at_end: bool| match k.and_then(clipped) {
        Some((a, b, kind @ (Kind::Inside | Kind::Outside))) if t == if at_end { b } else { a } => {
            Some(kind == Kind::Inside)
        }
        _ => None,
    };
    for k in 0..records.len() {
        let Some((a, b, kind)) = clipped(k) else { continue };
        match kind {
            Kind::Inside => push_interval(found, a, b),
            Kind::Outside => {}
            Kind::Monotone => {
                // The sides at the ends, from the neighbours where they settle them.
                let side_a = settled_side(k.checked_sub(1), a, true);
                let side_b = settled_side(Some(k + 1), b, false);
                let fa = side_a.is_none().then(|| value(ray, a, effort));
                let fb = side_b.is_none().then(|| value(ray, b, effort));
                let sa = side_a.unwrap_or_else(|| fa.is_some_and(|(f, _)| inside(f)));
                let sb = side_b.unwrap_or_else(|| fb.is_some_and(|(f, _)| inside(f)));
                match (sa, sb) {
                    (true, true) => push_interval(found, a, b),
                    (false, false) => {}
                    _ => {
                        let (fa, da) = fa.unwrap_or_else(|| value(ray, a, effort));
                        let (fb, db) = fb.unwrap_or_else(|| value(ray, b, effort));
                        let slopes = Some((da, db));
                        let r = newton(ray, (a, b), (fa, fb), slopes, tolerance, effort);
                        if sa {
                            push_interval(found, a, r);
                        } else {
                            push_interval(found, r, b);
                        }
                    }
                }
            }
            Kind::Search => {
                searched.clear();
                find_intervals(ray, (a, b), leaf, tolerance, stack, searched, effort);
                for p in searched.chunks_exact(2) {
                    push_interval(found, p[0], p[1]);
                }
            }
        }
    }
}

/// The depths `t` where `origin + t direction` is in the box, within the domain.
fn clip(origin: [f64; 3], direction: [f64; 3], b: &Aabb, domain: [f32; 2]) -> Option<(f64, f64)> {
    let (mut t0, mut t1) = (f64::from(domain[0]), f64::from(domain[1]));
    for k in 0..3 {
        if direction[k] == 0.0 {
            if origin[k] < b.min[k] || origin[k] > b.max[k] {
                return None;
            }
        } else {
            let p = (b.min[k] - origin[k]) / direction[k];
            let q = (b.max[k] - origin[k]) / direction[k];
            t0 = t0.max(p.min(q));
            t1 = t1.min(p.max(q));
        }
    }
    (t0 < t1).then_some((t0, t1))
}

/// Appends `found`'s intervals rounded to `f32` and clamped to `domain`, dropping the empty
/// and merging the touching.
fn push_rounded(found: &[f64], domain: [f32; 2], out: &mut Vec<f32>) {
    let start = out.len();
    for pair in found.chunks_exact(2) {
        let a = (pair[0] as f32).clamp(domain[0], domain[1]);
        let b = (pair[1] as f32).clamp(domain[0], domain[1]);
        if b <= a {
            continue;
        }
        if out.len() > start && out[out.len() - 1] >= a {
            let last = out.len() - 1;
            out[last] = out[last].max(b);
        } else {
            out.extend([a, b]);
        }
    }
}
