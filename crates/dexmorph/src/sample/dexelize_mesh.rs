//! Exact dexelization of a triangle mesh along the rays of a frame.
//!
//! Every vertex is projected once into frame coordinates (ray `(i, j)` at `(i, j)`), so the
//! triangles around an edge or a vertex see identical coordinates. A ray covers a triangle
//! when its centre, perturbed by `(eps, eps^2)`, lies inside the projected triangle; with exact
//! `orient2d` (Shewchuk's adaptive predicate, `robust` crate) the perturbation reduces to a
//! tie rule on the edge direction that is antisymmetric under reversing the edge. Hence every
//! ray counts each layer of a closed surface exactly once, whatever edges and vertices it
//! passes through, and triangles of zero projected area cover nothing.
//!
//! A covered triangle adds a fragment with `+1` (front face, the ray enters) or `-1` (back
//! face). Per ray, fragments are sorted by depth, entries first at equal depth, and the solid
//! is where the running count (the winding number) is positive: overlapping shells union and
//! touching intervals merge. A ray whose count does not end at zero is *unbalanced* (the
//! surface is open or inconsistently oriented along it): its intervals are dropped and
//! counted. A ray whose count dips below zero crosses an inside-out region (an inverted
//! shell, or a fold of a self-intersecting surface); such regions are outside by the winding
//! rule, and the rays are counted so that callers can report them.
//!
//! Work is split into bands of rows; each band bins, rasterizes and resolves its own rays, so
//! threads share nothing but the read-only projected mesh.

use rayon::prelude::*;
use robust::{orient2d, Coord};

use crate::error::{Error, Result};
#[cfg(test)]
use crate::geometry::Aabb;
use crate::grid::dexel_grid::{assemble, enclosing_domain, DexelGrid};
use crate::grid::frame::Frame;
use crate::mesh::Mesh;
use crate::offset::segment_morphology::{dilate_ray, erode_ray};
use crate::progress::Progress;
use crate::sample::dexelize_winding::{WindingReport, WindingRule};
use crate::sample::memory_estimate::{try_reserve, try_reserve_exact};

/// Options of [`dexelize`].
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct DexelizeOptions {
    /// Go on when rays end unbalanced, dropping their intervals, instead of failing with
    /// [`Error::Unbalanced`].
    pub allow_unbalanced: bool,
}

/// The result of [`dexelize`]: the grid and what had to be left out of it.
#[derive(Debug, Clone, PartialEq)]
pub struct Dexelization {
    /// The intervals inside the solid, per ray.
    pub grid: DexelGrid,
    /// Rays whose winding count did not return to zero; their intervals were dropped.
    pub unbalanced_rays: u64,
    /// Rays whose winding count went below zero somewhere (inside-out or folded surface);
    /// kept, with the negative stretches outside.
    pub negative_winding_rays: u64,
    /// Triangles reaching outside the frame's cells: the part outside was not sampled.
    pub clipped_triangles: u64,
    /// Rays whose winding count rose above one somewhere (overlapping or nested shells of
    /// one orientation); kept, as the union.
    pub overlapping_rays: u64,
    /// What the winding rule did, for a mesh that takes it ([`Mesh::uses_winding_rule`]).
    pub winding: Option<WindingReport>,
}

/// `f32` bits mapped to an unsigned integer of the same order: integer order is depth order.
fn depth_key(depth: f32) -> u32 {
    // Adding +0 turns -0 into +0, so that the two zeros tie. Negative values have all their
    // bits flipped, others only the sign bit (without a branch: this runs per fragment).
    let b = (depth + 0.0).to_bits();
    b ^ (((b as i32 >> 31) as u32) | 0x8000_0000)
}

/// The depth of a [`depth_key`].
pub(crate) fn key_depth(key: u32) -> f32 {
    // The sign bit of `key` is set for depths >= 0, whose sign bit alone was flipped.
    f32::from_bits(key ^ ((!(key as i32 >> 31) as u32) | 0x8000_0000))
}

/// A projected vertex: `x, y` in ray units, `z` the depth.
type Projected = [f64; 3];

/// Samples `mesh` along every ray of `frame` (see the module documentation); a mesh that takes
/// the winding rule ([`Mesh::uses_winding_rule`]) is closed by caps and corrected near them
/// ([`crate::sample::dexelize_winding`]).
///
/// Fails with [`Error::Unbalanced`] when a ray ends unbalanced, unless
/// `options.allow_unbalanced`; with [`Error::Cancelled`] when `progress` is cancelled.
pub fn dexelize(
    mesh: &Mesh,
    frame: &Frame,
    options: &DexelizeOptions,
    progress: &Progress,
) -> Result<Dexelization> {
    dexelize_along(mesh, frame, options, progress, &AlongRays::default())
}

/// Segments along the rays applied to every ray of a dexelization as it is resolved:
/// dilations (or erosions) by `[-d, d]` for each half-length `d` in order, exactly as
/// [`crate::offset::segment_morphology::dilate_along`] (or `erode_along`) would apply them to the
/// grid, without building it again.
#[derive(Debug, Clone, Default, PartialEq)]
pub(crate) struct AlongRays {
    pub dilate: bool,
    pub half_lengths: Vec<f32>,
}

/// [`dexelize`], then `along` on every ray.
pub(crate) fn dexelize_along(
    mesh: &Mesh,
    frame: &Frame,
    options: &DexelizeOptions,
    progress: &Progress,
    along: &AlongRays,
) -> Result<Dexelization> {
    if mesh.uses_winding_rule() {
        let (capped, rule) = WindingRule::new(mesh, frame)?;
        let mut d = dexelize_rays(&capped, frame, options, progress, along, Some(&rule))?;
        d.winding = Some(rule.report());
        return Ok(d);
    }
    dexelize_rays(mesh, frame, options, progress, along, None)
}

/// [`dexelize_along`] of a mesh under the strict rule, or of a capped mesh with its `rule`.
fn dexelize_rays(
    mesh: &Mesh,
    frame: &Frame,
    options: &DexelizeOptions,
    progress: &Progress,
    along: &AlongRays,
    rule: Option<&WindingRule>,
) -> Result<Dexelization> {
    let (nu, nw) = (frame.nu(), frame.nw());
    let projected = project(mesh, frame);

    let (xmax, ymax) = (nu as f64 - 0.5, nw as f64 - 0.5);
    let outside = |p: &Projected| p[0] < -0.5 || p[0] > xmax || p[1] < -0.5 || p[1] > ymax;
    let clipped_triangles = mesh
        .triangles()
        .par_iter()
        .filter(|t| t.iter().any(|&v| outside(&projected[v as usize])))
        .count() as u64;

    let rows_per_band = band_rows(nu, nw);
    let bands = nw.div_ceil(rows_per_band);
    let binned = bin_triangles(mesh, &projected, nw, rows_per_band, bands);
    let mut domain = depth_domain(&projected);
    if along.dilate {
        for &d in &along.half_lengths {
            domain = [domain[0] - d, domain[1] + d];
        }
    }

    let how = Resolve { along, rule };
    progress.start("dexelize", nw as u64);
    let results: Vec<Band> = (0..bands)
        .into_par_iter()
        .map_init(Scratch::default, |scratch, b| {
            progress.check()?;
            let rows = b * rows_per_band..((b + 1) * rows_per_band).min(nw);
            let tris = &binned.triangles[binned.starts[b]..binned.starts[b + 1]];
            let band = rasterize_band(mesh, &projected, tris, rows.clone(), nu, how, scratch)?;
            progress.advance("dexelize", rows.len() as u64)?;
            Ok(band)
        })
        .collect::<Result<_>>()?;

    let (mut unbalanced_rays, mut negative_winding_rays, mut overlapping_rays) = (0, 0, 0);
    let mut chunks = Vec::with_capacity(bands);
    for band in results {
        unbalanced_rays += band.unbalanced;
        negative_winding_rays += band.negative;
        overlapping_rays += band.overlapping;
        chunks.push((band.counts, band.depths));
    }
    if unbalanced_rays > 0 && !options.allow_unbalanced {
        return Err(Error::Unbalanced { rays: unbalanced_rays });
    }
    let grid = assemble(*frame, domain, chunks)?;
    Ok(Dexelization {
        grid,
        unbalanced_rays,
        negative_winding_rays,
        clipped_triangles,
        overlapping_rays,
        winding: None,
    })
}

/// The fragments [`dexelize`] of `mesh` in `frame` produces: its (triangle, ray) crossings,
/// before the rays resolve them, counted by the same rasterization without the rest (no
/// depths, no sorting). What [`crate::sample::memory_estimate::estimate_dexelization`]
/// bounds, for measuring how closely.
///
/// Fails with [`Error::OutOfMemory`] when a band's spans cannot be held.
pub fn count_fragments(mesh: &Mesh, frame: &Frame) -> Result<u64> {
    let (nu, nw) = (frame.nu(), frame.nw());
    let projected = project(mesh, frame);
    let rows_per_band = band_rows(nu, nw);
    let bands = nw.div_ceil(rows_per_band);
    let binned = bin_triangles(mesh, &projected, nw, rows_per_band, bands);
    let per_band: Vec<u64> = (0..bands)
        .into_par_iter()
        .map_init(Vec::new, |spans, b| {
            let rows = b * rows_per_band..((b + 1) * rows_per_band).min(nw);
            spans.clear();
            for &t in &binned.triangles[binned.starts[b]..binned.starts[b + 1]] {
                let tri = mesh.triangles()[t as usize].map(|v| projected[v as usize]);
                rasterize_triangle(tri, &rows, nu, spans)?;
            }
            Ok(spans.iter().map(|s| s.len() as u64).sum())
        })
        .collect::<Result<_>>()?;
    Ok(per_band.iter().sum())
}

/// Every vertex of `mesh` in `frame`'s coordinates, once.
fn project(mesh: &Mesh, frame: &Frame) -> Vec<Projected> {
    mesh.vertices()
        .par_iter()
        .map(|&p| {
            let (x, y, z) = frame.to_local(p);
            [x, y, z]
        })
        .collect()
}

/// Rays in one band must fit the 31 bits a [`Span`] gives its length.
const MAX_BAND_RAYS: usize = (1 << 31) - 1;

/// Rows per band: enough bands to balance the threads, few enough to keep per-band setup
/// cheap, at most 16 so that a band's fragments stay in cache while they are grouped by ray
/// (64 rows made the dexelization of offset surfaces a third slower), and at most the rays a
/// [`Span`] can address.
pub(crate) fn band_rows(nu: usize, nw: usize) -> usize {
    let threads = rayon::current_num_threads().max(1);
    (nw / (8 * threads)).clamp(4, 16).min(MAX_BAND_RAYS / nu).max(1)
}

/// The depth range of the vertices, widened to the enclosing `f32` values.
fn depth_domain(projected: &[Projected]) -> [f32; 2] {
    let (lo, hi) = projected
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| (lo.min(p[2]), hi.max(p[2])));
    enclosing_domain(lo, hi)
}

/// Triangle indices listed per band of rows they may cover, as one CSR array.
struct Binned {
    starts: Vec<usize>,
    triangles: Vec<u32>,
}

/// The rows `[first, last]` whose ray centres may lie in the projected triangle, clamped to
/// the frame; `None` if no row can.
fn row_span(p: [&Projected; 3], nw: usize) -> Option<(usize, usize)> {
    let lo = ceil(p.iter().map(|v| v[1]).fold(f64::INFINITY, f64::min)).max(0.0);
    let hi = floor(p.iter().map(|v| v[1]).fold(f64::NEG_INFINITY, f64::max)).min(nw as f64 - 1.0);
    (lo <= hi).then_some((lo as usize, hi as usize))
}

fn bin_triangles(
    mesh: &Mesh,
    projected: &[Projected],
    nw: usize,
    rows_per_band: usize,
    bands: usize,
) -> Binned {
    let spans: Vec<Option<(usize, usize)>> = mesh
        .triangles()
        .par_iter()
        .map(|t| row_span(t.map(|v| &projected[v as usize]), nw))
        .collect();
    let mut starts = vec![0usize; bands + 1];
    for &(a, b) in spans.iter().flatten() {
        for band in a / rows_per_band..=b / rows_per_band {
            starts[band + 1] += 1;
        }
    }
    for b in 0..bands {
        starts[b + 1] += starts[b];
    }
    let mut fill = starts.clone();
    let mut triangles = vec![0u32; starts[bands]];
    for (t, span) in spans.iter().enumerate() {
        if let Some((a, b)) = *span {
            for band in a / rows_per_band..=b / rows_per_band {
                triangles[fill[band]] = t as u32;
                fill[band] += 1;
            }
        }
    }
    Binned { starts, triangles }
}

/// `x.floor()` without a library call for the magnitudes of ray coordinates (the baseline
/// x86-64 target has no rounding instruction, and this runs several times per row).
pub(crate) fn floor(x: f64) -> f64 {
    if x.abs() < 4.5e15 {
        let t = x as i64 as f64;
        if t > x {
            t - 1.0
        } else {
            t
        }
    } else {
        x.floor()
    }
}

/// `x.ceil()`, as [`floor`].
pub(crate) fn ceil(x: f64) -> f64 {
    -floor(-x)
}

/// Whether the ray centre `pt`, perturbed by `(eps, eps^2)`, lies strictly left of `p -> q`.
fn left_of(p: Coord<f64>, q: Coord<f64>, pt: Coord<f64>) -> bool {
    let o = orient2d(p, q, pt);
    if o != 0.0 {
        o > 0.0
    } else {
        // orient2d(p, q, pt + (eps, eps^2)) = -(q.y - p.y) eps + (q.x - p.x) eps^2.
        q.y < p.y || (q.y == p.y && q.x > p.x)
    }
}

/// The fragments of one triangle on one row: consecutive rays, all entries or all exits, at
/// depths linear from `z_first` to `z_last`.
#[derive(Debug, Clone, Copy)]
struct Span {
    /// The first ray, numbered within the band.
    ray: u32,
    /// The rays covered, shifted left by one; the low bit is set for exits.
    len_exit: u32,
    z_first: f64,
    z_last: f64,
}

impl Span {
    fn len(&self) -> usize {
        (self.len_exit >> 1) as usize
    }

    fn is_exit(&self) -> bool {
        self.len_exit & 1 == 1
    }
}

/// Buffers a worker thread reuses from band to band (fresh pages are expensive).
#[derive(Default)]
struct Scratch {
    spans: Vec<Span>,
    /// Per ray of the band: first a difference array of its fragment count (a span over rays
    /// `a..a + n` adds 1 at `a` and takes 1 at `a + n`), then the count.
    counts: Vec<u32>,
    /// The same for the entries alone.
    entries: Vec<u32>,
    /// Per ray, where its next entry goes (entries fill the ray's slots upward from its start)
    /// and where its last exit went (exits fill them downward from its end).
    up: Vec<u32>,
    down: Vec<u32>,
    /// The fragments' [`depth_key`]s, ray after ray, each ray's entries before its exits.
    keys: Vec<u32>,
    /// A ray's intervals moved by [`AlongRays`].
    moved: Vec<f32>,
    /// A ray's crossing depths and the winding count after each, for the winding rule.
    levels: Vec<(f32, i32)>,
    /// A ray's depth ranges near a cap, for the winding rule.
    near: Vec<[f64; 2]>,
}

/// The resolved rays of one band of rows.
struct Band {
    /// Endpoints per ray.
    counts: Vec<u32>,
    /// The endpoints, ray after ray.
    depths: Vec<f32>,
    unbalanced: u64,
    negative: u64,
    overlapping: u64,
}

/// How a band's rays are resolved: the segments along them, and the winding rule's
/// correction when the mesh is a capped one.
#[derive(Clone, Copy)]
struct Resolve<'a> {
    along: &'a AlongRays,
    rule: Option<&'a WindingRule>,
}

/// Rasterizes the band's triangles on `rows` and resolves each ray of the band into intervals.
///
/// Fails with [`Error::ResourceLimit`] when the band has more fragments than its 2^32 slots,
/// and with [`Error::OutOfMemory`] when its buffers cannot grow.
fn rasterize_band(
    mesh: &Mesh,
    projected: &[Projected],
    triangles: &[u32],
    rows: std::ops::Range<usize>,
    nu: usize,
    how: Resolve<'_>,
    scratch: &mut Scratch,
) -> Result<Band> {
    let rays = rows.len() * nu;
    scratch.spans.clear();
    for &t in triangles {
        let tri = mesh.triangles()[t as usize].map(|v| projected[v as usize]);
        rasterize_triangle(tri, &rows, nu, &mut scratch.spans)?;
    }
    group_by_ray(scratch, rays)?;
    resolve_rays(scratch, rays, how.along, how.rule.map(|r| (r, rows.start, nu)))
}

/// Writes the spans' fragments into [`Scratch::keys`], grouped by ray (a counting sort), each
/// ray's entries before its exits; [`Scratch::counts`] and [`Scratch::entries`] then hold the
/// counts per ray.
fn group_by_ray(scratch: &mut Scratch, rays: usize) -> Result<()> {
    let Scratch { spans, counts, entries, up, down, keys, .. } = scratch;
    for c in [&mut *counts, &mut *entries] {
        c.clear();
        try_reserve_exact(c, rays + 1, "a band's counts per ray")?;
        c.resize(rays + 1, 0);
    }
    let mut total = 0u64;
    for s in spans.iter() {
        let (a, n) = (s.ray as usize, s.len());
        total += n as u64;
        counts[a] = counts[a].wrapping_add(1);
        counts[a + n] = counts[a + n].wrapping_sub(1);
        if !s.is_exit() {
            entries[a] = entries[a].wrapping_add(1);
            entries[a + n] = entries[a + n].wrapping_sub(1);
        }
    }
    let total = u32::try_from(total).map_err(|_| {
        Error::ResourceLimit(format!(
            "a band of rows would hold {total} fragments, more than the 2^32 it can address"
        ))
    })?;
    for c in [&mut *counts, &mut *entries] {
        let mut sum = 0u32;
        for x in c.iter_mut() {
            sum = sum.wrapping_add(*x);
            *x = sum;
        }
    }
    up.clear();
    down.clear();
    try_reserve_exact(up, rays, "a band's slots per ray")?;
    try_reserve_exact(down, rays, "a band's slots per ray")?;
    let mut end = 0u32;
    for &c in &counts[..rays] {
        up.push(end);
        end += c;
        down.push(end);
    }
    keys.clear();
    try_reserve_exact(keys, total as usize, "a band's fragments")?;
    keys.resize(total as usize, 0);
    for s in spans.iter() {
        let (a, n) = (s.ray as usize, s.len());
        // The depth is linear along the row: exact (robust) values at both ends, and
        // interpolation between them.
        let step = if n > 1 { (s.z_last - s.z_first) / (n - 1) as f64 } else { 0.0 };
        let key = |k: usize| {
            let depth = if k + 1 == n { s.z_last } else { s.z_first + k as f64 * step };
            depth_key(depth as f32)
        };
        if s.is_exit() {
            for (k, slot) in down[a..a + n].iter_mut().enumerate() {
                *slot -= 1;
                keys[*slot as usize] = key(k);
            }
        } else {
            for (k, slot) in up[a..a + n].iter_mut().enumerate() {
                keys[*slot as usize] = key(k);
                *slot += 1;
            }
        }
    }
    Ok(())
}

/// Appends the triangle's spans on the band's `rows` to `out` (room for them reserved
/// fallibly: [`Error::OutOfMemory`]).
fn rasterize_triangle(
    tri: [Projected; 3],
    rows: &std::ops::Range<usize>,
    nu: usize,
    out: &mut Vec<Span>,
) -> Result<()> {
    let c = |p: &Projected| Coord { x: p[0], y: p[1] };
    let o = orient2d(c(&tri[0]), c(&tri[1]), c(&tri[2]));
    if o == 0.0 {
        return Ok(());
    }
    // Positive projected orientation: the normal points along the ray, a back face.
    let (entry, [a, b, cc]) = if o > 0.0 { (false, tri) } else { (true, [tri[0], tri[2], tri[1]]) };
    let xmin = ceil(a[0].min(b[0]).min(cc[0])).max(0.0);
    let xmax = floor(a[0].max(b[0]).max(cc[0])).min(nu as f64 - 1.0);
    let Some((ja, jb)) = row_span([&a, &b, &cc], rows.end) else { return Ok(()) };
    let (ja, jb) = (ja.max(rows.start), jb);
    if xmin > xmax || ja > jb {
        return Ok(());
    }
    try_reserve(out, jb - ja + 1, "a band's spans")?;
    let edges = [(a, b), (b, cc), (cc, a)];
    let inside = |x: f64, y: f64| {
        let pt = Coord { x, y };
        edges.iter().all(|(p, q)| left_of(c(p), c(q), pt))
    };
    // The vertices by row, and dx/dy of the edges between them, so that a row's crossings
    // cost no division: the long edge spans all rows, the two short ones meet at `mid`.
    let [top, mid, bot] = {
        let mut v = [a, b, cc];
        v.sort_unstable_by(|p, q| p[1].total_cmp(&q[1]));
        v
    };
    let slope =
        |p: Projected, q: Projected| if p[1] == q[1] { 0.0 } else { (q[0] - p[0]) / (q[1] - p[1]) };
    let (long, upper, lower) = (slope(top, bot), slope(top, mid), slope(mid, bot));
    // Clamped to the edge's own extent, which the exact value respects.
    let cross = |p: Projected, q: Projected, slope: f64, y: f64| {
        (p[0] + (y - p[1]) * slope).clamp(p[0].min(q[0]), p[0].max(q[0]))
    };
    let plane = Plane::new(&a, &b, &cc, o.abs());
    for j in ja..=jb {
        let y = j as f64;
        let on_vertex = top[1] == y || mid[1] == y || bot[1] == y;
        let (xl, xr) = if on_vertex {
            // Edges along the row cross it over their whole extent.
            edges.iter().filter(|(p, q)| p[1].min(q[1]) <= y && y <= p[1].max(q[1])).fold(
                (f64::INFINITY, f64::NEG_INFINITY),
                |(xl, xr), &(p, q)| {
                    let (x0, x1) = if p[1] == q[1] {
                        (p[0].min(q[0]), p[0].max(q[0]))
                    } else {
                        let x = cross(p, q, slope(p, q), y);
                        (x, x)
                    };
                    (xl.min(x0), xr.max(x1))
                },
            )
        } else {
            let x0 = cross(top, bot, long, y);
            let x1 = if y < mid[1] { cross(top, mid, upper, y) } else { cross(mid, bot, lower, y) };
            (x0.min(x1), x0.max(x1))
        };
        let lo = (ceil(xl) - 1.0).max(xmin);
        let hi = (floor(xr) + 1.0).min(xmax);
        if lo > hi {
            continue;
        }
        // Off the vertices' rows, the centres strictly between the row's crossings xl < xr
        // are inside and the others outside; the float crossings are within 1e-10 of the
        // true ones, so only a crossing near a centre needs the exact test.
        let tol = 1e-9 * (1.0 + xl.abs().max(xr.abs()));
        let near = |x: f64| (x - floor(x + 0.5)).abs() <= tol;
        let (lo, hi) = (lo as i64, hi as i64);
        let mut l = if on_vertex || near(xl) { lo } else { (ceil(xl) as i64).max(lo) };
        if on_vertex || near(xl) {
            while l <= hi && !inside(l as f64, y) {
                l += 1;
            }
        }
        let mut r = if on_vertex || near(xr) { hi } else { (floor(xr) as i64).min(hi) };
        if on_vertex || near(xr) {
            while r >= l && !inside(r as f64, y) {
                r -= 1;
            }
        }
        if l > r {
            continue;
        }
        let (l, r) = (l as usize, r as usize);
        let zl = plane.depth(l as f64, y);
        out.push(Span {
            ray: ((j - rows.start) * nu + l) as u32,
            len_exit: ((r - l + 1) << 1 | usize::from(!entry)) as u32,
            z_first: zl,
            z_last: if r > l { plane.depth(r as f64, y) } else { zl },
        });
    }
    Ok(())
}

/// The depth of the plane of a counter-clockwise projected triangle at the ray centres inside
/// it, clamped to the vertices' depths.
///
/// The plane's gradient costs no division per point, but its error grows as the triangle
/// turns parallel to the rays: its slopes are the normal's components over twice the
/// projected area. When that is below 1e-6 of the product of two sides, the gradient would
/// lose more than 1e-10 per ray unit, and the barycentric weights of [`interpolate_depth`] are
/// used instead.
struct Plane<'a> {
    corners: [&'a Projected; 3],
    /// `dz/dx, dz/dy`, or `None` for the barycentric weights.
    gradient: Option<[f64; 2]>,
    z_range: [f64; 2],
}

impl<'a> Plane<'a> {
    /// The plane of `a, b, c`, counter-clockwise in projection; `area2` is twice its
    /// projected area.
    fn new(a: &'a Projected, b: &'a Projected, c: &'a Projected, area2: f64) -> Plane<'a> {
        let z_range = [a[2].min(b[2]).min(c[2]), a[2].max(b[2]).max(c[2])];
        let (u, v) =
            ([b[0] - a[0], b[1] - a[1], b[2] - a[2]], [c[0] - a[0], c[1] - a[1], c[2] - a[2]]);
        let length = |w: [f64; 3]| (w[0] * w[0] + w[1] * w[1] + w[2] * w[2]).sqrt();
        let gradient = (area2 >= 1e-6 * length(u) * length(v)).then(|| {
            let (nx, ny) = (u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2]);
            [-nx / area2, -ny / area2]
        });
        Plane { corners: [a, b, c], gradient, z_range }
    }

    /// The depth at the ray centre `(x, y)`.
    #[inline]
    fn depth(&self, x: f64, y: f64) -> f64 {
        let [a, b, c] = self.corners;
        let z = match self.gradient {
            Some([gx, gy]) => a[2] + gx * (x - a[0]) + gy * (y - a[1]),
            None => interpolate_depth(a, b, c, x, y),
        };
        z.clamp(self.z_range[0], self.z_range[1])
    }
}

/// The depth of the triangle's plane at `(x, y)`, from barycentric weights taken as the areas
/// of the sub-triangles around the point: accurate even for slivers nearly parallel to the ray.
fn interpolate_depth(a: &Projected, b: &Projected, c: &Projected, x: f64, y: f64) -> f64 {
    let area = |p: &Projected, q: &Projected| (p[0] - x) * (q[1] - y) - (p[1] - y) * (q[0] - x);
    let (wa, wb, wc) = (area(b, c).max(0.0), area(c, a).max(0.0), area(a, b).max(0.0));
    let s = wa + wb + wc;
    if s > 0.0 {
        (wa * a[2] + wb * b[2] + wc * c[2]) / s
    } else {
        (a[2] + b[2] + c[2]) / 3.0
    }
}

/// Orders each ray's entries and exits by depth, keeps the stretches of positive winding
/// (entries first at equal depth) or, with a winding `rule` (and the band's first row and the
/// rays per row), the rule's stretches, and applies `along` to them. The band's result is
/// reserved fallibly ([`Error::OutOfMemory`]).
fn resolve_rays(
    scratch: &mut Scratch,
    rays: usize,
    along: &AlongRays,
    rule: Option<(&WindingRule, usize, usize)>,
) -> Result<Band> {
    let Scratch { counts: per_ray, entries, keys, moved, levels, near, .. } = scratch;
    let mut counts = Vec::new();
    try_reserve_exact(&mut counts, rays, "a band's endpoint counts")?;
    let mut depths = Vec::new();
    let (mut unbalanced, mut negative, mut overlapping) = (0, 0, 0);
    let mut end = 0usize;
    for r in 0..rays {
        let (n, ne) = (per_ray[r] as usize, entries[r] as usize);
        let ray = &mut keys[end..end + n];
        end += n;
        // The winding count ends at entries - exits.
        if 2 * ne != n {
            unbalanced += 1;
            counts.push(0);
            continue;
        }
        // A ray resolves into at most its fragments, and the steps along it only merge or
        // shrink its intervals.
        try_reserve(&mut depths, n, "a band's endpoints")?;
        let before = depths.len();
        let (e, x) = ray.split_at_mut(ne);
        e.sort_unstable();
        x.sort_unstable();
        if let Some((rule, row, nu)) = rule {
            winding_levels(e, x, levels);
            rule.resolve(r % nu, row + r / nu, levels, near, &mut depths);
            apply_along(&mut depths, before, along, moved);
            counts.push((depths.len() - before) as u32);
            continue;
        }
        let (mut i, mut count, mut start, mut dipped, mut above) = (0, 0i32, 0f32, false, false);
        // Balanced: the entries left after the last exit only bring the count back to zero.
        for &exit in x.iter() {
            while i < ne && e[i] <= exit {
                count += 1;
                above |= count > 1;
                if count == 1 {
                    start = key_depth(e[i]);
                }
                i += 1;
            }
            count -= 1;
            dipped |= count < 0;
            let depth = key_depth(exit);
            if count == 0 && depth > start {
                depths.push(start);
                depths.push(depth);
            }
        }
        negative += u64::from(dipped);
        overlapping += u64::from(above);
        apply_along(&mut depths, before, along, moved);
        counts.push((depths.len() - before) as u32);
    }
    Ok(Band { counts, depths, unbalanced, negative, overlapping })
}

/// Applies `along`'s segments to the ray's intervals `depths[before..]`.
fn apply_along(depths: &mut Vec<f32>, before: usize, along: &AlongRays, moved: &mut Vec<f32>) {
    for &d in &along.half_lengths {
        if depths.len() == before {
            break;
        }
        moved.clear();
        let ray = &depths[before..];
        if along.dilate {
            dilate_ray(ray, d, moved);
        } else {
            erode_ray(ray, d, moved);
        }
        depths.truncate(before);
        depths.extend_from_slice(moved);
    }
}

/// A ray's sorted entry and exit keys as its distinct crossing depths, each with the winding
/// count after it.
fn winding_levels(entries: &[u32], exits: &[u32], levels: &mut Vec<(f32, i32)>) {
    levels.clear();
    let (mut i, mut k, mut count) = (0, 0, 0i32);
    while i < entries.len() || k < exits.len() {
        let key = match (entries.get(i), exits.get(k)) {
            (Some(&e), Some(&x)) => e.min(x),
            (Some(&e), None) => e,
            (None, Some(&x)) => x,
            (None, None) => break,
        };
        while i < entries.len() && entries[i] == key {
            count += 1;
            i += 1;
        }
        while k < exits.len() && exits[k] == key {
            count -= 1;
            k += 1;
        }
        levels.push((key_depth(key), count));
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::frame::Axis;
    use crate::grid::stats::GridStats;
    use crate::mesh::mesh_topology::MeshInfo;
    use crate::mesh::primitives::{cuboid, icosphere, merge};
    use crate::mesh::MeshBuffer;

    fn run(buffer: MeshBuffer, direction: [f64; 3], delta: f64) -> Result<Dexelization> {
        let mesh = Mesh::new(buffer).unwrap();
        let frame = Frame::covering(&mesh.bbox(), direction, delta, delta).unwrap();
        dexelize(&mesh, &frame, &DexelizeOptions::default(), &Progress::new())
    }

    fn octahedron(c: [f64; 3], r: f64) -> MeshBuffer {
        let vertices = vec![
            [c[0] + r, c[1], c[2]],
            [c[0] - r, c[1], c[2]],
            [c[0], c[1] + r, c[2]],
            [c[0], c[1] - r, c[2]],
            [c[0], c[1], c[2] + r],
            [c[0], c[1], c[2] - r],
        ];
        let triangles = vec![
            [0, 2, 4],
            [2, 1, 4],
            [1, 3, 4],
            [3, 0, 4],
            [2, 0, 5],
            [1, 2, 5],
            [3, 1, 5],
            [0, 3, 5],
        ];
        MeshBuffer { vertices, triangles }
    }

    #[test]
    fn fast_floor_and_ceil_match_the_library() {
        for x in [-3.5, -3.0, -0.0, 0.0, 1e-300, 0.49, 2.0, 2.5, 7.999_999_999, 1e16, -1e17] {
            assert_eq!(floor(x), x.floor(), "{x}");
            assert_eq!(ceil(x), x.ceil(), "{x}");
        }
    }

    #[test]
    fn depth_keys_order_by_depth_and_round_trip() {
        assert_eq!(depth_key(-0.0), depth_key(0.0));
        let depths = [-f32::MAX, -3.5f32, -1e-30, 0.0, 1e-30, 0.25, 7.0, f32::MAX];
        let keys: Vec<u32> = depths.iter().map(|&d| depth_key(d)).collect();
        assert!(keys.windows(2).all(|k| k[0] < k[1]), "{keys:?}");
        for (&d, &k) in depths.iter().zip(&keys) {
            assert_eq!(key_depth(k).to_bits(), d.to_bits());
        }
    }

    #[test]
    fn rays_through_edges_and_vertices_count_once() {
        // Ray centres sit at odd multiples of 0.25: every box edge and vertex lies on rays.
        let d = run(cuboid([0.25, 0.25, 0.0], [1.25, 1.25, 1.0]), Axis::Z.unit(), 0.5).unwrap();
        assert_eq!(d.unbalanced_rays, 0);
        let s = GridStats::of(&d.grid);
        assert_eq!(s.intervals, 4);
        assert_eq!(s.volume, 1.0);
        for axis in [Axis::X, Axis::Y] {
            let d = run(cuboid([0.25, 0.25, 0.25], [1.25, 1.25, 1.25]), axis.unit(), 0.5).unwrap();
            assert_eq!(GridStats::of(&d.grid).volume, 1.0);
        }
    }

    #[test]
    fn octahedra_with_vertices_on_rays_stay_balanced() {
        // Apexes, equatorial vertices and edges exactly on ray centres, in every axis frame.
        // Along each axis the octahedron's chord through (a, b) is 2 max(0, r - |a| - |b|).
        for k in 0..8 {
            let c = [0.25 + 0.5 * f64::from(k), 0.75, 0.25 * f64::from(k)];
            let r = 0.5 * f64::from(k + 1);
            for axis in [Axis::X, Axis::Y, Axis::Z] {
                let d = run(octahedron(c, r), axis.unit(), 0.25).unwrap();
                assert_eq!(d.unbalanced_rays, 0);
                let f = d.grid.frame();
                for r_ in 0..f.rays() {
                    let p = f.point(r_ % f.nu(), r_ / f.nu(), 0.0);
                    let (du, dw) = (
                        crate::geometry::dot(crate::geometry::sub(p, c), f.u()),
                        crate::geometry::dot(crate::geometry::sub(p, c), f.w()),
                    );
                    let chord = 2.0 * (r - du.abs() - dw.abs()).max(0.0);
                    let ray = d.grid.ray(r_);
                    let length: f64 = ray.chunks_exact(2).map(|p| f64::from(p[1] - p[0])).sum();
                    assert!((length - chord).abs() < 1e-5, "ray {r_}: {length} vs {chord}");
                    assert!(ray.len() <= 2);
                }
            }
        }
    }

    #[test]
    fn oblique_directions_are_balanced_and_accurate() {
        let sphere = icosphere([0.3, -0.2, 0.1], 1.0, 4);
        let exact = MeshInfo::of(&Mesh::new(sphere.clone()).unwrap()).volume.unwrap();
        let dirs = [[0.3, 0.5, 0.8], [-1.0, 2.0, 0.5], [1.0, 1.0, 1.0], [0.0, -0.6, 0.8]];
        for dir in dirs {
            let d = run(sphere.clone(), dir, 0.01).unwrap();
            assert_eq!(d.unbalanced_rays, 0);
            assert_eq!(d.clipped_triangles, 0);
            let v = GridStats::of(&d.grid).volume;
            assert!((v - exact).abs() / exact < 2e-4, "{dir:?}: {v} vs {exact}");
        }
    }

    #[test]
    fn overlapping_shells_union_and_inner_shells_hollow() {
        let a = cuboid([0.0; 3], [2.0, 1.0, 1.0]);
        let b = cuboid([1.0, 0.0, 0.0], [3.0, 1.0, 1.0]);
        let d = run(merge(&[a, b]), Axis::X.unit(), 0.25).unwrap();
        assert_eq!(GridStats::of(&d.grid).volume, 3.0);
        assert_eq!(d.grid.intervals(), 16);
        assert_eq!(d.overlapping_rays, 16, "every ray crosses the overlap");

        let outer = cuboid([0.0; 3], [4.0, 4.0, 4.0]);
        let mut inner = cuboid([1.0; 3], [3.0, 3.0, 3.0]);
        inner.triangles.iter_mut().for_each(|t| t.swap(1, 2));
        let d = run(merge(&[outer, inner]), Axis::Z.unit(), 0.5).unwrap();
        assert_eq!(GridStats::of(&d.grid).volume, 64.0 - 8.0);
        assert_eq!((d.overlapping_rays, d.negative_winding_rays), (0, 0));
        assert_eq!(
            d.grid.ray(4 * d.grid.frame().nu() + 4).len(),
            4,
            "a ray through the hole has two intervals"
        );
    }

    #[test]
    fn touching_solids_merge_into_one_interval() {
        let d = run(
            merge(&[cuboid([0.0; 3], [1.0; 3]), cuboid([0.0, 0.0, 1.0], [1.0, 1.0, 2.0])]),
            Axis::Z.unit(),
            0.25,
        )
        .unwrap();
        assert!(d.grid.depths().chunks_exact(2).all(|p| p[1] - p[0] == 2.0));
        assert_eq!(d.grid.intervals(), 16);
    }

    #[test]
    fn open_and_inverted_meshes_are_unbalanced() {
        let mut open = icosphere([0.0; 3], 1.0, 2);
        open.triangles.remove(7);
        let err = run(open.clone(), [0.2, 0.3, 1.0], 0.05).unwrap_err();
        let Error::Unbalanced { rays } = err else { panic!("{err:?}") };
        assert!(rays > 0);
        let mesh = Mesh::new(open).unwrap();
        let frame = Frame::covering(&mesh.bbox(), [0.2, 0.3, 1.0], 0.05, 0.0).unwrap();
        let opts = DexelizeOptions { allow_unbalanced: true };
        let d = dexelize(&mesh, &frame, &opts, &Progress::new()).unwrap();
        assert_eq!(d.unbalanced_rays, rays);
        assert!(d.grid.intervals() > 1000);

        let mut inverted = cuboid([0.0; 3], [1.0; 3]);
        inverted.triangles.iter_mut().for_each(|t| t.swap(0, 1));
        let d = run(inverted, Axis::Z.unit(), 0.25).unwrap();
        assert_eq!((d.unbalanced_rays, d.negative_winding_rays, d.grid.intervals()), (0, 16, 0));
    }

    #[test]
    fn clipped_geometry_is_counted() {
        let mesh = Mesh::new(cuboid([0.0; 3], [2.0; 3])).unwrap();
        let small = Aabb { min: [0.0; 3], max: [1.0; 3] };
        let frame = Frame::axis_covering(&small, Axis::Z, 0.25, 0.0).unwrap();
        let d = dexelize(&mesh, &frame, &DexelizeOptions::default(), &Progress::new()).unwrap();
        assert!(d.clipped_triangles > 0);
        assert_eq!(GridStats::of(&d.grid).volume, 2.0);
    }

    #[test]
    fn cancellation_stops_the_work() {
        let mesh = Mesh::new(icosphere([0.0; 3], 1.0, 3)).unwrap();
        let frame = Frame::axis_covering(&mesh.bbox(), Axis::Z, 0.01, 0.0).unwrap();
        let progress = Progress::new();
        progress.cancel();
        let r = dexelize(&mesh, &frame, &DexelizeOptions::default(), &progress);
        assert_eq!(r.unwrap_err(), Error::Cancelled);
    }
}
