//! Voxel solids sampled along the rays of a frame: each ray is mapped into index space, where
//! it is a line, and the cells it crosses are visited in order (3D DDA, Amanatides and Woo
//! 1987); [`crate::solid::voxels`] states what is computed.
//!
//! Cubes: the lattice of voxel cubes (faces at half-integers); runs of inside cells become
//! intervals. A line that keeps its cell along two axes over its whole crossing of the box
//! runs down one column, whose runs are read directly (word by word for the `x` axis, along
//! which bits are contiguous; a band of rays all down columns of `y` or `z` is swept layer by
//! layer, so that neighbouring rays share each word). Level set: the lattice of cells between voxel centres (faces at
//! integers); in each cell the trilinear interpolant restricted to the line is a cubic,
//! expanded exactly from the cell's eight values and solved piece by monotone piece.
//!
//! A crossing depth is `(face - q0) / d` along the axis of the face, in `f64`, rounded once to
//! `f32`: the column path and the DDA give the same depths for the same faces. Rays run in
//! bands of rows, in parallel, each band checking for cancellation.

use rayon::prelude::*;

use crate::error::Result;
use crate::grid::dexel_grid::{assemble, enclosing_domain, DexelGrid};
use crate::grid::frame::Frame;
use crate::progress::Progress;
use crate::sample::dexelize_mesh::band_rows;
use crate::sample::memory_estimate::try_reserve;
use crate::solid::voxels::{VoxelData, VoxelReport, Voxels};

/// How far outside the level set's hull (in index units) a line still counts as inside it, so
/// that rays through the outer centres, a rounding off the hull, are not lost.
const HULL_SLACK: f64 = 1e-9;

/// The line of one ray in index space, `q0 + t d`, clipped to `[t0, t1]`.
#[derive(Debug, Clone, Copy)]
struct Line {
    q0: [f64; 3],
    d: [f64; 3],
    t0: f64,
    t1: f64,
}

/// Clips `q0 + t d` to the box `[lo, hi]` (slab method): `None` when it misses it or only
/// touches it.
fn clip(q0: [f64; 3], d: [f64; 3], lo: [f64; 3], hi: [f64; 3]) -> Option<Line> {
    let (mut t0, mut t1) = (f64::NEG_INFINITY, f64::INFINITY);
    for k in 0..3 {
        if d[k] == 0.0 {
            if q0[k] < lo[k] || q0[k] > hi[k] {
                return None;
            }
        } else {
            let (a, b) = ((lo[k] - q0[k]) / d[k], (hi[k] - q0[k]) / d[k]);
            t0 = t0.max(a.min(b));
            t1 = t1.min(a.max(b));
        }
    }
    (t0 < t1).then_some(Line { q0, d, t0, t1 })
}

/// Appends the interval `[a, b]` of depths to a ray's endpoints `out[before..]`, rounded to
/// `f32` and clamped to `domain`, merged with the last one when they touch or overlap;
/// nothing when it rounds to no length.
fn push_interval(out: &mut Vec<f32>, before: usize, a: f64, b: f64, domain: [f32; 2]) {
    let clamp = |x: f64| (x as f32).clamp(domain[0], domain[1]);
    let (a, b) = (clamp(a), clamp(b));
    if b <= a {
        return;
    }
    let touching = out.len() > before;
    match out.last_mut() {
        Some(last) if touching && a <= *last => *last = last.max(b),
        _ => {
            out.push(a);
            out.push(b);
        }
    }
}

/// `x.floor()` as an integer cell index.
fn cell_of(x: f64) -> i64 {
    x.floor() as i64
}

/// Visits the cells of the unit lattice `[c, c + 1]^3` that `line` crosses between its
/// `t0` and `t1`, in order: `visit(cell, ta, tb)` for each, with `cells_lo <= cell <=
/// cells_hi` (the first and last clamped into that range against rounding). Returns the
/// number of cells visited.
fn traverse(
    line: &Line,
    cells_lo: [i64; 3],
    cells_hi: [i64; 3],
    mut visit: impl FnMut([i64; 3], f64, f64),
) -> u64 {
    let Line { q0, d, t0, t1 } = *line;
    // The first cell is the one the line enters just after t0: on a face, the one it moves
    // into (a cell left after no length is skipped below).
    let mut cell = [0, 1, 2].map(|k| {
        let at = q0[k] + t0 * d[k];
        let c = if at.floor() == at && d[k] < 0.0 { at as i64 - 1 } else { cell_of(at) };
        c.clamp(cells_lo[k], cells_hi[k])
    });
    let step = d.map(|x| if x > 0.0 { 1i64 } else { -1 });
    let inv = d.map(|x| 1.0 / x);
    let face = |c: i64, k: usize| if d[k] > 0.0 { c + 1 } else { c };
    let next = |c: &[i64; 3], k: usize| {
        if d[k] == 0.0 {
            f64::INFINITY
        } else {
            (face(c[k], k) as f64 - q0[k]) * inv[k]
        }
    };
    let mut t_max = [next(&cell, 0), next(&cell, 1), next(&cell, 2)];
    let (mut t, mut visited) = (t0, 0u64);
    loop {
        let k = if t_max[0] <= t_max[1] && t_max[0] <= t_max[2] {
            0
        } else if t_max[1] <= t_max[2] {
            1
        } else {
            2
        };
        let tn = t_max[k].min(t1);
        if tn > t {
            visit(cell, t, tn);
            visited += 1;
        }
        if tn >= t1 {
            break;
        }
        cell[k] += step[k];
        if cell[k] < cells_lo[k] || cell[k] > cells_hi[k] {
            break;
        }
        t_max[k] = next(&cell, k);
        t = t.max(tn);
    }
    visited
}

/// Bit `n` of `bits`.
#[inline]
fn bit(bits: &[u64], n: usize) -> bool {
    bits[n / 64] >> (n % 64) & 1 == 1
}

/// Calls `run(first, last)` for every run of set bits in `bits[start..end)`, in order
/// (positions relative to `start`), a word at a time.
fn row_runs(bits: &[u64], start: usize, end: usize, mut run: impl FnMut(usize, usize)) {
    let mut open: Option<usize> = None;
    let mut at = start;
    while at < end {
        let (word, b) = (at / 64, at % 64);
        let take = (64 - b).min(end - at);
        let mask = if take == 64 { u64::MAX } else { (1u64 << take) - 1 };
        let w = (bits[word] >> b) & mask;
        let mut pos = 0;
        while pos < take {
            if let Some(first) = open {
                // The ones from `pos` on (the bits past `take` are zero, so this stops there).
                pos += ((!(w >> pos)).trailing_zeros() as usize).min(take - pos);
                if pos < take {
                    run(first - start, at + pos - 1 - start);
                    open = None;
                }
            } else {
                pos += ((w >> pos).trailing_zeros() as usize).min(take - pos);
                if pos < take {
                    open = Some(at + pos);
                }
            }
        }
        at += take;
    }
    if let Some(first) = open {
        run(first - start, end - 1 - start);
    }
}

/// A line that stays in one column of cells over its crossing of the box: along `axis`, the
/// cells `first..=last` of the column whose cell 0 is bit `base`.
#[derive(Debug, Clone, Copy)]
struct Column {
    axis: usize,
    base: usize,
    first: usize,
    last: usize,
}

/// How a line crosses the cubes' lattice.
enum Path {
    /// It crosses no cell of the box.
    Miss,
    /// Down one column.
    Column(Column),
    /// Through cells of several columns: the DDA.
    Cells,
}

/// The [`Path`] of `line` through the cells `lo..=hi`; `stride` of the index axes.
fn path_of(line: &Line, lo: [i64; 3], hi: [i64; 3], stride: [usize; 3]) -> Path {
    let at = |t: f64| [0, 1, 2].map(|k| line.q0[k] + t * line.d[k]);
    let (c0, c1) = (at(line.t0).map(cell_of), at(line.t1).map(cell_of));
    // A column: two axes keep their cell over the whole crossing.
    let Some(a) = (0..3).find(|&a| {
        let (b, c) = ((a + 1) % 3, (a + 2) % 3);
        line.d[a] != 0.0 && c0[b] == c1[b] && c0[c] == c1[c]
    }) else {
        return Path::Cells;
    };
    let (b, c) = ((a + 1) % 3, (a + 2) % 3);
    if c0[b] < lo[b] || c0[b] > hi[b] || c0[c] < lo[c] || c0[c] > hi[c] {
        return Path::Miss;
    }
    Path::Column(Column {
        axis: a,
        base: c0[b] as usize * stride[b] + c0[c] as usize * stride[c],
        first: c0[a].min(c1[a]).clamp(lo[a], hi[a]) as usize,
        last: c0[a].max(c1[a]).clamp(lo[a], hi[a]) as usize,
    })
}

/// Appends the intervals of a column's runs of inside cells `(first, last)` (increasing) to
/// `out`, in depth order.
fn column_depths(
    runs: &[(usize, usize)],
    line: &Line,
    axis: usize,
    domain: [f32; 2],
    out: &mut Vec<f32>,
) {
    let before = out.len();
    // The line may enter the column's first cell (or leave its last) through a lateral
    // face: its crossing of the column is [t0, t1].
    let (q, inv) = (line.q0[axis], 1.0 / line.d[axis]);
    let depth = |face: usize| ((face as f64 - q) * inv).clamp(line.t0, line.t1);
    if line.d[axis] > 0.0 {
        for &(f, l) in runs {
            push_interval(out, before, depth(f), depth(l + 1), domain);
        }
    } else {
        for &(f, l) in runs.iter().rev() {
            push_interval(out, before, depth(l + 1), depth(f), domain);
        }
    }
}

/// One ray of a cube solid: its intervals appended to `out`; the cells visited.
fn cubes_ray(
    bits: &[u64],
    dims: [usize; 3],
    line: &Line,
    box_cells: ([i64; 3], [i64; 3]),
    domain: [f32; 2],
    runs: &mut Vec<(usize, usize)>,
    out: &mut Vec<f32>,
) -> u64 {
    let (lo, hi) = box_cells;
    let stride = [1, dims[0], dims[0] * dims[1]];
    match path_of(line, lo, hi, stride) {
        Path::Miss => 0,
        Path::Column(Column { axis, base, first, last }) => {
            runs.clear();
            if axis == 0 {
                row_runs(bits, base + first, base + last + 1, |f, l| {
                    runs.push((first + f, first + l))
                });
            } else {
                // Strided bits: one load per cell, a branch only where the state changes.
                let (mut inside, mut from) = (false, first);
                let mut n = base + first * stride[axis];
                for i in first..=last {
                    let b = bit(bits, n);
                    if b != inside {
                        if b {
                            from = i;
                        } else {
                            runs.push((from, i - 1));
                        }
                        inside = b;
                    }
                    n += stride[axis];
                }
                if inside {
                    runs.push((from, last));
                }
            }
            column_depths(runs, line, axis, domain, out);
            (last - first + 1) as u64
        }
        Path::Cells => {
            let before = out.len();
            let (mut start, mut end) = (None, 0.0);
            let visited = traverse(line, lo, hi, |cell, ta, tb| {
                let n =
                    cell[0] as usize + stride[1] * cell[1] as usize + stride[2] * cell[2] as usize;
                if bit(bits, n) {
                    if start.is_none() {
                        start = Some(ta);
                    }
                    end = tb;
                } else if let Some(s) = start.take() {
                    push_interval(out, before, s, end, domain);
                }
            });
            if let Some(s) = start {
                push_interval(out, before, s, end, domain);
            }
            visited
        }
    }
}

/// The rays of a band that all run down columns along one strided axis (`y` or `z`), swept
/// layer by layer across the band so that neighbouring rays share each word of bits (one ray
/// at a time would touch a page per cell): `rays` pairs each column with its ray's index in
/// the band and its line. Appends each ray's endpoints, in ray order, and its count to
/// `counts` (`rays_in_band` counts in all); returns the cells visited.
#[allow(clippy::too_many_arguments)]
fn sweep_columns(
    bits: &[u64],
    stride: usize,
    rays: &[(usize, Line, Column)],
    rays_in_band: usize,
    domain: [f32; 2],
    counts: &mut Vec<u32>,
    depths: &mut Vec<f32>,
) -> Result<u64> {
    let first = rays.iter().map(|r| r.2.first).min().unwrap_or(0);
    let last = rays.iter().map(|r| r.2.last).max().unwrap_or(0);
    // Per ray: inside, and where its open run started; runs `(ray, first, last)` by layer.
    let mut state = vec![(false, 0usize); rays.len()];
    let mut runs: Vec<(u32, u32, u32)> = Vec::new();
    for layer in first..=last {
        for (r, (_, _, c)) in rays.iter().enumerate() {
            if layer < c.first || layer > c.last {
                continue;
            }
            let b = bit(bits, c.base + layer * stride);
            let s = &mut state[r];
            if b != s.0 {
                if b {
                    s.1 = layer;
                } else {
                    try_reserve(&mut runs, 1, "a band's runs of voxels")?;
                    runs.push((r as u32, s.1 as u32, layer as u32 - 1));
                }
                s.0 = b;
            }
        }
    }
    for (r, &(inside, from)) in state.iter().enumerate() {
        if inside {
            try_reserve(&mut runs, 1, "a band's runs of voxels")?;
            runs.push((r as u32, from as u32, rays[r].2.last as u32));
        }
    }
    // Grouped by ray (a stable counting sort keeps each ray's runs in layer order).
    let mut starts = vec![0usize; rays.len() + 1];
    for &(r, ..) in &runs {
        starts[r as usize + 1] += 1;
    }
    for r in 0..rays.len() {
        starts[r + 1] += starts[r];
    }
    let mut fill = starts.clone();
    let mut grouped = vec![(0usize, 0usize); runs.len()];
    for &(r, f, l) in &runs {
        grouped[fill[r as usize]] = (f as usize, l as usize);
        fill[r as usize] += 1;
    }
    let mut cells = 0u64;
    let mut next = rays.iter().enumerate().peekable();
    for ray in 0..rays_in_band {
        let before = depths.len();
        if let Some((r, (_, line, c))) = next.next_if(|(_, (at, ..))| *at == ray) {
            try_reserve(depths, 2 * (starts[r + 1] - starts[r]), "the endpoints of a band")?;
            column_depths(&grouped[starts[r]..starts[r + 1]], line, c.axis, domain, depths);
            cells += (c.last - c.first + 1) as u64;
        }
        counts.push((depths.len() - before) as u32);
    }
    Ok(cells)
}

/// `p * (a + b s)` for a polynomial `p` in `s` of degree at most 2.
fn times_linear(p: [f64; 4], a: f64, b: f64) -> [f64; 4] {
    [a * p[0], a * p[1] + b * p[0], a * p[2] + b * p[1], a * p[3] + b * p[2]]
}

fn eval(p: &[f64; 4], s: f64) -> f64 {
    ((p[3] * s + p[2]) * s + p[1]) * s + p[0]
}

/// The roots of `a s^2 + b s + c` strictly inside `(0, len)`, sorted, at most two.
fn quadratic_roots(a: f64, b: f64, c: f64, len: f64) -> ([f64; 2], usize) {
    let mut r = [0.0; 2];
    let mut n = 0;
    let mut keep = |x: f64| {
        if x > 0.0 && x < len && n < 2 {
            r[n] = x;
            n += 1;
        }
    };
    let scale = a.abs().max(b.abs()).max(c.abs());
    if scale == 0.0 {
        return (r, 0);
    }
    if a.abs() <= 1e-14 * scale {
        if b != 0.0 {
            keep(-c / b);
        }
    } else {
        let disc = b * b - 4.0 * a * c;
        if disc >= 0.0 {
            let q = -0.5 * (b + disc.sqrt().copysign(b));
            keep(q / a);
            if q != 0.0 {
                keep(c / q);
            }
        }
    }
    if n == 2 && r[0] > r[1] {
        r.swap(0, 1);
    }
    (r, n)
}

/// A root of `p` in `[a, b]` where `p(a)` and `p(b)` differ in sign (`fa = p(a) >= 0` or
/// not), by bisection until the bracket is below the `f32` precision of the depth `t + s`.
fn bisect(p: &[f64; 4], t: f64, mut a: f64, mut b: f64, fa_inside: bool) -> f64 {
    let tol = (t.abs() + a.abs().max(b.abs())) * f64::from(f32::EPSILON) * 0.25;
    for _ in 0..80 {
        if b - a <= tol {
            break;
        }
        let m = 0.5 * (a + b);
        if (eval(p, m) >= 0.0) == fa_inside {
            a = m;
        } else {
            b = m;
        }
    }
    0.5 * (a + b)
}

/// One ray of a level-set solid: its intervals appended to `out`; the cells visited.
fn levelset_ray(
    values: &[f32],
    iso: f32,
    dims: [usize; 3],
    line: &Line,
    box_cells: ([i64; 3], [i64; 3]),
    domain: [f32; 2],
    out: &mut Vec<f32>,
) -> u64 {
    let before = out.len();
    let stride = [1, dims[0], dims[0] * dims[1]];
    let iso = f64::from(iso);
    traverse(line, box_cells.0, box_cells.1, |cell, ta, tb| {
        let n = cell[0] as usize + stride[1] * cell[1] as usize + stride[2] * cell[2] as usize;
        let corners: [f64; 8] = std::array::from_fn(|c| {
            f64::from(values[n + (c & 1) + (c >> 1 & 1) * stride[1] + (c >> 2 & 1) * stride[2]])
        });
        // The interpolant lies between the corners' values.
        let lo = corners.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = corners.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        if hi < iso {
            return;
        }
        if lo >= iso {
            push_interval(out, before, ta, tb, domain);
            return;
        }
        // Local coordinates at ta and their rates along the line.
        let x = [0, 1, 2].map(|k| line.q0[k] + ta * line.d[k] - cell[k] as f64);
        let d = line.d;
        let mut g = [-iso, 0.0, 0.0, 0.0];
        for (corner, &v) in corners.iter().enumerate() {
            let mut p = [v, 0.0, 0.0, 0.0];
            for k in 0..3 {
                p = if corner >> k & 1 == 1 {
                    times_linear(p, x[k], d[k])
                } else {
                    times_linear(p, 1.0 - x[k], -d[k])
                };
            }
            for (gi, pi) in g.iter_mut().zip(p) {
                *gi += pi;
            }
        }
        let len = tb - ta;
        let (splits, count) = quadratic_roots(3.0 * g[3], 2.0 * g[2], g[1], len);
        let mut a = 0.0;
        for b in splits[..count].iter().copied().chain([len]) {
            let (ia, ib) = (eval(&g, a) >= 0.0, eval(&g, b) >= 0.0);
            match (ia, ib) {
                (true, true) => push_interval(out, before, ta + a, ta + b, domain),
                (true, false) => {
                    let r = bisect(&g, ta, a, b, true);
                    push_interval(out, before, ta + a, ta + r, domain);
                }
                (false, true) => {
                    let r = bisect(&g, ta, a, b, false);
                    push_interval(out, before, ta + r, ta + b, domain);
                }
                (false, false) => {}
            }
            a = b;
        }
    })
}

/// The rays of the band `rows` when every ray crossing the box runs down a column along the
/// same strided axis (`y` or `z`), with their index in the band and their line; `None`
/// otherwise (or when no ray crosses).
fn strided_columns(
    rows: &std::ops::Range<usize>,
    nu: usize,
    line_of: &impl Fn(usize, usize) -> Option<Line>,
    box_cells: ([i64; 3], [i64; 3]),
    dims: [usize; 3],
) -> Option<Vec<(usize, Line, Column)>> {
    let stride = [1, dims[0], dims[0] * dims[1]];
    let mut columns = Vec::new();
    for j in rows.clone() {
        for i in 0..nu {
            let Some(line) = line_of(i, j) else { continue };
            match path_of(&line, box_cells.0, box_cells.1, stride) {
                Path::Miss => {}
                Path::Column(c)
                    if c.axis != 0
                        && columns
                            .first()
                            .is_none_or(|f: &(usize, Line, Column)| f.2.axis == c.axis) =>
                {
                    columns.push(((j - rows.start) * nu + i, line, c));
                }
                _ => return None,
            }
        }
    }
    (!columns.is_empty()).then_some(columns)
}

/// The results of one band of rows.
struct Band {
    counts: Vec<u32>,
    depths: Vec<f32>,
    cells: u64,
    crossing: u64,
}

/// [`Voxels::sample`].
pub(crate) fn sample_voxels(
    voxels: &Voxels,
    frame: &Frame,
    progress: &Progress,
) -> Result<(DexelGrid, VoxelReport)> {
    let mut report = VoxelReport {
        inside_voxels: voxels.inside_voxels(),
        mode: voxels.mode(),
        ..VoxelReport::default()
    };
    let ib = *voxels.index_box();
    if ib.is_empty() {
        return Ok((DexelGrid::empty(*frame, [0.0, 0.0]), report));
    }
    let to_world = voxels.index_to_world();
    let (lo, hi) = ib
        .corners()
        .iter()
        .map(|&p| frame.to_local(to_world.apply(p)).2)
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), z| (lo.min(z), hi.max(z)));
    let domain = enclosing_domain(lo, hi);

    let to_index = voxels.world_to_index();
    let d = to_index.apply_linear(frame.direction());
    let dims = voxels.dims();
    // Cubes are sampled in index coordinates shifted by 1/2, where voxel c is [c, c + 1].
    let (shift, clip_lo, clip_hi, cells_lo, cells_hi) = match voxels.data() {
        VoxelData::Bits(_) => {
            let (l, h) = (ib.min.map(|c| c + 0.5), ib.max.map(|c| c + 0.5));
            (0.5, l, h, l.map(|c| c.round() as i64), h.map(|c| c.round() as i64 - 1))
        }
        VoxelData::Values(..) => (
            0.0,
            ib.min.map(|c| c - HULL_SLACK),
            ib.max.map(|c| c + HULL_SLACK),
            ib.min.map(|c| c as i64),
            ib.max.map(|c| c as i64 - 1),
        ),
    };
    let box_cells = (cells_lo, cells_hi);
    let (nu, nw) = (frame.nu(), frame.nw());
    let rows_per_band = band_rows(nu, nw);
    let bands = nw.div_ceil(rows_per_band);
    progress.start("voxels", nw as u64);
    let results: Vec<Band> = (0..bands)
        .into_par_iter()
        .map_init(Vec::new, |runs, band| {
            progress.check()?;
            let rows = band * rows_per_band..((band + 1) * rows_per_band).min(nw);
            let mut counts = Vec::with_capacity(rows.len() * nu);
            let mut depths = Vec::new();
            let (mut cells, mut crossing) = (0u64, 0u64);
            let line_of = |i: usize, j: usize| {
                let q0 = to_index.apply(frame.point(i, j, 0.0)).map(|c| c + shift);
                clip(q0, d, clip_lo, clip_hi)
            };
            if let VoxelData::Bits(bits) = voxels.data() {
                if let Some(columns) = strided_columns(&rows, nu, &line_of, box_cells, dims) {
                    let stride = if columns[0].2.axis == 1 { dims[0] } else { dims[0] * dims[1] };
                    crossing = columns.len() as u64;
                    let n = rows.len() * nu;
                    cells =
                        sweep_columns(bits, stride, &columns, n, domain, &mut counts, &mut depths)?;
                    progress.advance("voxels", rows.len() as u64)?;
                    return Ok(Band { counts, depths, cells, crossing });
                }
            }
            for j in rows.clone() {
                for i in 0..nu {
                    try_reserve(&mut depths, 64, "the endpoints of a band of rays")?;
                    let before = depths.len();
                    if let Some(line) = line_of(i, j) {
                        crossing += 1;
                        cells += match voxels.data() {
                            VoxelData::Bits(bits) => {
                                cubes_ray(bits, dims, &line, box_cells, domain, runs, &mut depths)
                            }
                            VoxelData::Values(values, iso) => levelset_ray(
                                values,
                                *iso,
                                dims,
                                &line,
                                box_cells,
                                domain,
                                &mut depths,
                            ),
                        };
                    }
                    counts.push((depths.len() - before) as u32);
                }
            }
            progress.advance("voxels", rows.len() as u64)?;
            Ok(Band { counts, depths, cells, crossing })
        })
        .collect::<Result<_>>()?;
    let mut chunks = Vec::with_capacity(results.len());
    for band in results {
        report.cells_visited += band.cells;
        report.rays_crossing += band.crossing;
        chunks.push((band.counts, band.depths));
    }
    Ok((assemble(*frame, domain, chunks)?, report))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn row_runs_match_a_bit_by_bit_scan() {
        let mut s = 7u64;
        let bits: Vec<u64> = (0..6)
            .map(|i| {
                s = s.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1);
                match i {
                    2 => u64::MAX,
                    4 => 0,
                    _ => s & (s >> 7),
                }
            })
            .collect();
        for (start, end) in [(0, 384), (3, 200), (64, 128), (100, 101), (127, 260), (5, 5)] {
            let mut found = Vec::new();
            row_runs(&bits, start, end, |a, b| found.push((a, b)));
            let mut expected = Vec::new();
            let mut open = None;
            for n in start..end {
                match (bit(&bits, n), open) {
                    (true, None) => open = Some(n - start),
                    (false, Some(a)) => {
                        expected.push((a, n - 1 - start));
                        open = None;
                    }
                    _ => {}
                }
            }
            if let Some(a) = open {
                expected.push((a, end - 1 - start));
            }
            assert_eq!(found, expected, "{start}..{end}");
        }
    }

    #[test]
    fn quadratic_roots_are_sorted_and_inside() {
        assert_eq!(quadratic_roots(1.0, -3.0, 2.0, 5.0), ([1.0, 2.0], 2));
        assert_eq!(quadratic_roots(1.0, -3.0, 2.0, 1.5), ([1.0, 0.0], 1));
        assert_eq!(quadratic_roots(0.0, 2.0, -1.0, 1.0), ([0.5, 0.0], 1));
        assert_eq!(quadratic_roots(1.0, 0.0, 1.0, 9.0).1, 0);
        assert_eq!(quadratic_roots(0.0, 0.0, 0.0, 9.0).1, 0);
    }
}
