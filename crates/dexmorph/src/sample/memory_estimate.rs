//! The memory a dexelization will need, bounded before it starts, and the memory the machine
//! has: the offset surfaces of the mesh path cover each ray many times over (tens of millions
//! of fragments, paper Table 2), and running out must be a clear error, not an allocation
//! failure.
//!
//! The fragments of a triangle are the ray centres its projection covers. The estimate counts
//! them row by row: on each row of rays, the lattice points of the triangle's closed x-span at
//! the row, widened by the rounding of the crossings (1e-9 ray units relative), so that it is
//! an upper bound of what the dexelizer's exact test keeps and at most one point above it at
//! each end of a row. Long thin triangles (the silhouette quads of offset surfaces, paper
//! Section 4) are counted as tightly as compact ones, in time linear in their rows (the
//! dexelizer's rasterization visits the same rows, then sorts the fragments). Triangles of
//! zero projected area (exact `orient2d`) cover nothing, as in the dexelizer.
//!
//! The dexelization ([`crate::dexelize`]) holds, besides the mesh and its projected vertices,
//! its row spans and its bins of triangles per band of rows: per band in flight (one per
//! thread), the band's spans (24 bytes each, room for one per row of each triangle that
//! covers rays, in a vector that grows geometrically: up to twice that), its fragments (4 bytes each), the intervals of one
//! ray being moved along it (at most twice its fragments) and four counters per ray; for every
//! band, its resolved endpoints (4 bytes each, at most one per fragment, in a vector that grows
//! geometrically: up to 8 bytes per fragment) and one count per ray; and the assembled grid, a
//! copy of the endpoints, with its offsets. The estimate adds these up, with each row's counts
//! in the band that holds it, the bands in flight the largest ones.
//!
//! The limit an estimate is checked against is, by default, a part of what the process may
//! still take: the machine's available memory, its address-space limit and its control
//! group's limit (`memory_limits`). The large buffers that grow with the output are
//! reserved fallibly (`try_reserve_exact` and its kin), so that what the estimate misses
//! still ends in [`Error::OutOfMemory`], not an abort.

use rayon::prelude::*;
use robust::{orient2d, Coord};

use crate::error::{Error, Result};
use crate::grid::frame::Frame;
use crate::mesh::Mesh;
pub use crate::sample::dexelize_mesh::count_fragments;
use crate::sample::dexelize_mesh::{band_rows, ceil, floor};
use crate::sample::memory_limits;

/// An upper bound of what dexelizing a mesh in a frame takes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub struct MemoryEstimate {
    /// Fragments the triangles can produce (before the winding rule resolves them).
    pub fragments: u64,
    /// Bytes of the mesh, the work buffers and the result together.
    pub bytes: u64,
}

/// Bounds the fragments and the memory of [`crate::dexelize`] of `mesh` in `frame` (module
/// documentation), in one parallel pass over the triangles.
pub fn estimate_dexelization(mesh: &Mesh, frame: &Frame) -> MemoryEstimate {
    let (nu, nw) = (frame.nu(), frame.nw());
    let rows = band_rows(nu, nw);
    let bands = nw.div_ceil(rows);
    let projected: Vec<[f64; 2]> = mesh
        .vertices()
        .par_iter()
        .map(|&p| {
            let (x, y, _) = frame.to_local(p);
            [x, y]
        })
        .collect();
    let per_band = mesh
        .triangles()
        .par_iter()
        .fold(
            || vec![BandCount::default(); bands],
            |mut counts, t| {
                let tri = t.map(|i| projected[i as usize]);
                if let Some((first, last)) = rows_reached(&tri, nw) {
                    let rasterized = Rasterized::of(&tri, nu);
                    let b0 = first / rows;
                    for (k, band) in counts[b0..=last / rows].iter_mut().enumerate() {
                        band.triangles += 1;
                        if let Some(r) = &rasterized {
                            let start = (b0 + k) * rows;
                            let (a, b) = (first.max(start), last.min(start + rows - 1));
                            band.fragments += r.count(a..=b);
                            band.rows += (b - a + 1) as u64;
                        }
                    }
                }
                counts
            },
        )
        .reduce(
            || vec![BandCount::default(); bands],
            |mut a, b| {
                for (x, y) in a.iter_mut().zip(&b) {
                    x.fragments += y.fragments;
                    x.rows += y.rows;
                    x.triangles += y.triangles;
                }
                a
            },
        );
    let fragments: u64 = per_band.iter().map(|b| b.fragments).sum();
    let binned: u64 = per_band.iter().map(|b| b.triangles).sum();
    // The bands in flight: each thread's buffers are as large as the largest band it ran, and
    // a band runs on one thread, so the largest bands bound them, each buffer on its own.
    let threads = rayon::current_num_threads().max(1);
    let largest = |mut v: Vec<u64>| {
        v.sort_unstable_by(|x, y| y.cmp(x));
        v.iter().take(threads).sum::<u64>()
    };
    let keys = largest(per_band.iter().map(|b| 4 * b.fragments).collect());
    let moved = largest(per_band.iter().map(|b| 8 * b.fragments).collect());
    let spans = largest(per_band.iter().map(|b| 2 * SPAN_BYTES * b.rows).collect());
    let (v, t, rays) = (mesh.vertices().len() as u64, mesh.triangles().len() as u64, frame.rays());
    let (rays, bands, band_rays) = (rays as u64, bands as u64, (rows * nu) as u64);
    let bytes = 24 * v + 12 * t // the mesh
        + 24 * v + ROW_SPAN_BYTES * t + 4 * binned + 16 * (bands + 1) // projected, row spans, bins
        + keys + moved + spans + threads as u64 * 16 * (band_rays + 1) // bands in flight
        + 8 * fragments + 4 * rays + BAND_BYTES * bands // every band's endpoints and counts
        + 4 * fragments + 4 * (rays + 1); // the assembled grid
    MemoryEstimate { fragments, bytes }
}

/// Bytes of a span of the dexelizer: its first ray, its length and two depths.
const SPAN_BYTES: u64 = 24;
/// Bytes of a triangle's row range in the dexelizer's bins (`Option<(usize, usize)>`).
const ROW_SPAN_BYTES: u64 = size_of::<Option<(usize, usize)>>() as u64;
/// Bytes per band beyond its endpoints and counts: its result's header (as collected, and
/// again in its chunk for the assembly) and the smallest capacity of its endpoints.
const BAND_BYTES: u64 = 256;

/// What the triangles bring to one band of rows.
#[derive(Debug, Clone, Copy, Default)]
struct BandCount {
    /// Fragments on its rows.
    fragments: u64,
    /// Rows of the triangles that cover rays on them: the dexelizer reserves a span for each.
    rows: u64,
    /// Triangles binned to it.
    triangles: u64,
}

/// The rows whose ray centres may lie in the projected triangle (the dexelizer's bins),
/// clamped to the frame's `nw` rows; `None` if no row can.
fn rows_reached(tri: &[[f64; 2]; 3], nw: usize) -> Option<(usize, usize)> {
    let lo = ceil(tri.iter().map(|v| v[1]).fold(f64::INFINITY, f64::min)).max(0.0);
    let hi = floor(tri.iter().map(|v| v[1]).fold(f64::NEG_INFINITY, f64::max)).min(nw as f64 - 1.0);
    (lo <= hi).then_some((lo as usize, hi as usize))
}

/// A projected triangle prepared for counting its ray centres row by row.
struct Rasterized {
    /// The vertices by row.
    top: [f64; 2],
    mid: [f64; 2],
    bot: [f64; 2],
    /// `dx/dy` of the edges top-bot, top-mid and mid-bot.
    slopes: [f64; 3],
    /// The ray columns its vertices span, clamped to the frame.
    columns: [f64; 2],
    /// The rounding of its crossings is below this: they are within 1e-10 of the exact ones
    /// (the dexelizer relies on it), as they lie between its vertices.
    tolerance: f64,
}

impl Rasterized {
    /// The triangle of projected vertices `tri` in a frame of `nu` columns; `None` when it
    /// covers no ray: no column, or zero projected area (exact `orient2d`, as the dexelizer).
    fn of(tri: &[[f64; 2]; 3], nu: usize) -> Option<Rasterized> {
        let xmin = ceil(tri[0][0].min(tri[1][0]).min(tri[2][0])).max(0.0);
        let xmax = floor(tri[0][0].max(tri[1][0]).max(tri[2][0])).min(nu as f64 - 1.0);
        let c = |p: [f64; 2]| Coord { x: p[0], y: p[1] };
        if xmin > xmax || orient2d(c(tri[0]), c(tri[1]), c(tri[2])) == 0.0 {
            return None;
        }
        let mut v = *tri;
        v.sort_unstable_by(|p, q| p[1].total_cmp(&q[1]));
        let [top, mid, bot] = v;
        let slope = |p: [f64; 2], q: [f64; 2]| {
            if p[1] == q[1] {
                0.0
            } else {
                (q[0] - p[0]) / (q[1] - p[1])
            }
        };
        let slopes = [slope(top, bot), slope(top, mid), slope(mid, bot)];
        let largest = tri.iter().fold(0.0, |m: f64, p| m.max(p[0].abs()));
        Some(Rasterized {
            top,
            mid,
            bot,
            slopes,
            columns: [xmin, xmax],
            tolerance: 1e-9 * (1.0 + largest),
        })
    }

    /// The ray centres on `rows` (inside the triangle's rows) that its closed x-span at each
    /// row holds, widened by the rounding of its crossings: an upper bound of the dexelizer's
    /// fragments there.
    fn count(&self, rows: std::ops::RangeInclusive<usize>) -> u64 {
        let (first, last) = (*rows.start(), *rows.end());
        // The rows above `mid` cross the upper short edge, the others the lower one.
        let split = (ceil(self.mid[1]).max(0.0) as usize).clamp(first, last + 1);
        let [_, upper, lower] = self.slopes;
        self.count_rows(first..split, self.top, upper, self.mid)
            + self.count_rows(split..last + 1, self.mid, lower, self.bot)
    }

    /// [`Rasterized::count`] on `rows` whose span is bounded by the long edge and the short
    /// edge `p -> q` of slope `short`.
    fn count_rows(
        &self,
        rows: std::ops::Range<usize>,
        p: [f64; 2],
        short: f64,
        q: [f64; 2],
    ) -> u64 {
        let Rasterized { top, bot, slopes: [long, ..], columns: [xmin, xmax], tolerance, .. } =
            *self;
        // As in the dexelizer, each crossing is clamped to its edge's extent.
        let (l0, l1) = (top[0].min(bot[0]), top[0].max(bot[0]));
        let (s0, s1) = (p[0].min(q[0]), p[0].max(q[0]));
        let mut fragments = 0;
        for j in rows {
            let y = j as f64;
            let x0 = (top[0] + (y - top[1]) * long).clamp(l0, l1);
            let x1 = (p[0] + (y - p[1]) * short).clamp(s0, s1);
            let lo = (x0.min(x1) - tolerance).max(xmin);
            let hi = (x0.max(x1) + tolerance).min(xmax);
            if lo <= hi {
                // Both are at least `xmin >= 0`: truncation is the floor.
                let (l, h) = (lo as u64, hi as u64);
                fragments += (h + 1).saturating_sub(l + u64::from((l as f64) < lo));
            }
        }
        fragments
    }
}

/// The memory the system can still give without swapping: `MemAvailable` of `/proc/meminfo`,
/// in bytes; `None` where it cannot be read (other systems).
pub fn available_memory() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    kib.checked_mul(1024)
}

/// The memory the process may still take: the smallest of [`available_memory`], its
/// address-space headroom under `RLIMIT_AS` and its control groups' headroom
/// (`memory_limits`); `None` where none of them is known.
pub fn process_headroom() -> Option<u64> {
    [available_memory(), memory_limits::address_space_headroom(), memory_limits::cgroup_headroom()]
        .into_iter()
        .flatten()
        .min()
}

/// The default memory limit: four fifths of [`process_headroom`] (`None`, no limit, where it
/// is unknown), leaving room for the small allocations no estimate counts and, under
/// `RLIMIT_AS`, for the address space that threads and allocator arenas reserve.
pub fn default_limit() -> Option<u64> {
    process_headroom().map(|m| m / 5 * 4)
}

/// The words of [`check`]'s error that [`name_limit`] recognizes it by.
const OVER_LIMIT: &str = "more than the memory limit of";

/// Fails with [`Error::OutOfMemory`], naming the estimate and the limit, when `estimate`
/// exceeds `limit` bytes. The message names no way of setting the limit: callers add theirs
/// with [`name_limit`].
pub fn check(estimate: &MemoryEstimate, limit: Option<u64>, what: &str) -> Result<()> {
    match limit {
        Some(limit) if estimate.bytes > limit => Err(Error::OutOfMemory(format!(
            "{what} would need up to {} ({} fragments), {OVER_LIMIT} {}; use a coarser \
             resolution",
            human_bytes(estimate.bytes),
            estimate.fragments,
            human_bytes(limit)
        ))),
        _ => Ok(()),
    }
}

/// Bounds the memory of [`crate::dexelize`] of `mesh` in `frame` and [`check`]s it against
/// `limit` (`None` for [`default_limit`]) before anything large is allocated.
pub fn check_dexelization(mesh: &Mesh, frame: &Frame, limit: Option<u64>) -> Result<()> {
    match limit.or_else(default_limit) {
        Some(limit) => check(&estimate_dexelization(mesh, frame), Some(limit), "dexelizing"),
        None => Ok(()),
    }
}

/// The error of a failed allocation of a buffer of `bytes` for `what`, with what the process
/// may still take where that is known.
pub(crate) fn allocation_failed(what: &str, bytes: usize) -> Error {
    let left = process_headroom()
        .map(|m| format!(" (the process may take {} more)", human_bytes(m)))
        .unwrap_or_default();
    Error::OutOfMemory(format!(
        "allocating {} for {what} failed{left}; use a coarser resolution",
        human_bytes(bytes as u64)
    ))
}

/// Reserves room for exactly `additional` more elements in `v`, failing with
/// [`Error::OutOfMemory`] (naming `what`) instead of aborting: for the buffers that grow with
/// the output.
pub(crate) fn try_reserve_exact<T>(v: &mut Vec<T>, additional: usize, what: &str) -> Result<()> {
    v.try_reserve_exact(additional).map_err(|_| {
        allocation_failed(what, v.len().saturating_add(additional).saturating_mul(size_of::<T>()))
    })
}

/// Reserves room for at least `additional` more elements in `v` (growing it geometrically), as
/// [`try_reserve_exact`]: ahead of pushes, so that the growth of a buffer fails as an error.
pub(crate) fn try_reserve<T>(v: &mut Vec<T>, additional: usize, what: &str) -> Result<()> {
    v.try_reserve(additional).map_err(|_| {
        allocation_failed(what, v.len().saturating_add(additional).saturating_mul(size_of::<T>()))
    })
}

/// A vector of `n` copies of `value`, reserved as [`try_reserve_exact`].
pub(crate) fn try_filled<T: Clone>(n: usize, value: T, what: &str) -> Result<Vec<T>> {
    let mut v = Vec::new();
    try_reserve_exact(&mut v, n, what)?;
    v.resize(n, value);
    Ok(v)
}

/// An error of [`check`] with `setting` (how the caller sets the limit: `--max-memory` on the
/// command line, `max_memory` in Python) named as the other way out; other errors unchanged.
pub fn name_limit(error: Error, setting: &str) -> Error {
    match error {
        Error::OutOfMemory(m) if m.contains(OVER_LIMIT) => {
            Error::OutOfMemory(format!("{m} or raise {setting}"))
        }
        e => e,
    }
}

/// Parses a byte count: a number, optionally with a suffix K, M, G or T (powers of 1024;
/// `B`, `iB` and lower case accepted), e.g. `512M`, `8G`, `1.5 GiB`.
pub fn parse_bytes(s: &str) -> Result<u64> {
    let bad = || Error::InvalidParameter(format!("'{s}' is not a byte count (e.g. 512M, 8G)"));
    let t = s.trim();
    let digits = t.find(|c: char| !c.is_ascii_digit() && c != '.').unwrap_or(t.len());
    let (number, suffix) = t.split_at(digits);
    let shift = match suffix.trim().to_ascii_lowercase().as_str() {
        "" | "b" => 0,
        "k" | "kb" | "kib" => 10,
        "m" | "mb" | "mib" => 20,
        "g" | "gb" | "gib" => 30,
        "t" | "tb" | "tib" => 40,
        _ => return Err(bad()),
    };
    let value: f64 = number.parse().map_err(|_| bad())?;
    let bytes = value * (1u64 << shift) as f64;
    if !(bytes >= 1.0 && bytes < u64::MAX as f64) {
        return Err(Error::InvalidParameter(format!(
            "memory limit '{s}' must be at least one byte"
        )));
    }
    Ok(bytes as u64)
}

/// Bytes with a binary suffix, e.g. `1.5 GiB`.
pub fn human_bytes(bytes: u64) -> String {
    const UNITS: [&str; 5] = ["B", "KiB", "MiB", "GiB", "TiB"];
    let mut x = bytes as f64;
    let mut unit = 0;
    while x >= 1024.0 && unit + 1 < UNITS.len() {
        x /= 1024.0;
        unit += 1;
    }
    if unit == 0 {
        format!("{bytes} B")
    } else {
        format!("{x:.1} {}", UNITS[unit])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::frame::Axis;
    use crate::mesh::primitives::{cuboid, icosphere, merge, torus};
    use crate::mesh::MeshBuffer;
    use crate::offset::mesh_offset::OffsetSurface;
    use crate::progress::Progress;
    use crate::sample::dexelize_mesh::{dexelize, DexelizeOptions};
    use crate::zonotope::{Fit, Zonotope};

    /// The estimate and the real fragments of `mesh` in `frame`.
    fn bound_and_real(mesh: &Mesh, frame: &Frame) -> (MemoryEstimate, u64) {
        (estimate_dexelization(mesh, frame), count_fragments(mesh, frame).unwrap())
    }

    #[test]
    fn the_counter_counts_what_the_dexelizer_produces() {
        // One sphere in generic position: every covered ray crosses it twice and keeps both.
        let mesh = Mesh::new(icosphere([0.31, -0.17, 0.05], 1.0, 3)).unwrap();
        for dir in [Axis::Z.unit(), [0.3, -0.5, 0.81]] {
            let frame = Frame::covering(&mesh.bbox(), dir, 0.03, 0.03).unwrap();
            let d = dexelize(&mesh, &frame, &DexelizeOptions::default(), &Progress::new());
            let real = count_fragments(&mesh, &frame).unwrap();
            assert_eq!(real, d.unwrap().grid.fragments() as u64, "{dir:?}");
        }
    }

    #[test]
    fn the_fragment_bound_holds_and_is_tight_on_overlapping_spheres() {
        // Ten overlapping spheres: most of their fragments are resolved away, but all count.
        let spheres: Vec<MeshBuffer> =
            (0..10).map(|k| icosphere([0.1 * f64::from(k), 0.0, 0.0], 1.0, 3)).collect();
        let mesh = Mesh::new(merge(&spheres)).unwrap();
        for delta in [0.2, 0.05, 0.01] {
            let frame = Frame::axis_covering(&mesh.bbox(), Axis::Z, delta, delta).unwrap();
            let (e, real) = bound_and_real(&mesh, &frame);
            assert!(e.fragments >= real, "{delta}: {} < {real}", e.fragments);
            // The spheres' vertices on the axis lie on rays: a few points count twice.
            assert!(e.fragments as f64 <= 1.02 * real as f64, "{delta}: {} vs {real}", e.fragments);
            assert!(e.bytes > 12 * e.fragments);
        }
    }

    #[test]
    fn the_fragment_bound_is_tight_on_the_thin_triangles_of_offset_surfaces() {
        // The silhouette quads of an offset surface are long thin triangles: a bound by area
        // and perimeter counted them several times over.
        let mesh = Mesh::new(icosphere([0.3, -0.2, 0.1], 1.0, 2)).unwrap();
        let z = Zonotope::truncated_cuboctahedron(0.3, Fit::Best).unwrap();
        for erode in [false, true] {
            let mut s =
                if erode { OffsetSurface::complement(&mesh) } else { OffsetSurface::new(&mesh) }
                    .unwrap();
            for &g in z.generators() {
                s.dilate(g).unwrap();
            }
            let surface = if erode { s.into_eroded_mesh() } else { s.into_mesh() }.unwrap();
            for (dir, delta) in
                [(Axis::Z.unit(), 0.05), (Axis::X.unit(), 0.01), ([0.2, 0.5, 0.8], 0.02)]
            {
                let frame = Frame::covering(&surface.bbox(), dir, delta, delta).unwrap();
                let (e, real) = bound_and_real(&surface, &frame);
                assert!(e.fragments >= real, "{dir:?} {delta}: {} < {real}", e.fragments);
                let ratio = e.fragments as f64 / real as f64;
                assert!(ratio <= 1.01, "{dir:?} {delta}: {} vs {real}", e.fragments);
            }
        }
    }

    #[test]
    fn the_fragment_bound_holds_when_vertices_and_edges_lie_on_rays() {
        // Every vertex and edge of these boxes lies on ray centres: the bound counts each
        // point on a shared edge in both triangles, the dexelizer in one, so within twice.
        let boxes =
            merge(&[cuboid([0.0; 3], [1.0, 2.0, 1.0]), cuboid([0.5, 0.5, 0.5], [2.0, 1.0, 3.0])]);
        let mesh = Mesh::new(boxes).unwrap();
        for axis in [Axis::X, Axis::Y, Axis::Z] {
            for delta in [0.5, 0.25, 0.125] {
                let frame = Frame::axis_covering(&mesh.bbox(), axis, delta, 0.0).unwrap();
                let (e, real) = bound_and_real(&mesh, &frame);
                assert!(e.fragments >= real, "{axis:?} {delta}: {} < {real}", e.fragments);
                assert!(e.fragments <= 2 * real, "{axis:?} {delta}: {} vs {real}", e.fragments);
            }
        }
    }

    #[test]
    fn limits_are_checked_with_a_clear_message() {
        let mesh = Mesh::new(torus([0.0; 3], 2.0, 0.5, 32, 16)).unwrap();
        let frame = Frame::axis_covering(&mesh.bbox(), Axis::Z, 0.01, 0.0).unwrap();
        let e = estimate_dexelization(&mesh, &frame);
        assert!(check(&e, None, "x").is_ok());
        assert!(check(&e, Some(e.bytes), "x").is_ok());
        let err = check(&e, Some(1 << 20), "dexelizing the surface").unwrap_err();
        assert!(matches!(err, Error::OutOfMemory(_)), "{err}");
        let msg = err.to_string();
        assert!(msg.starts_with("out of memory: dexelizing the surface would need"), "{msg}");
        assert!(msg.contains("1.0 MiB") && msg.contains("coarser resolution"), "{msg}");
        assert!(!msg.contains("--") && !msg.contains('\n'), "{msg}");
        let named = name_limit(err, "--max-memory").to_string();
        assert_eq!(named, format!("{msg} or raise --max-memory"));
        let other = Error::ResourceLimit("too many rays".into());
        assert_eq!(name_limit(other.clone(), "--max-memory"), other);
        assert!(check_dexelization(&mesh, &frame, Some(1 << 20)).is_err());
        assert!(check_dexelization(&mesh, &frame, Some(e.bytes)).is_ok());
        assert!(available_memory().is_none_or(|m| m > 0));
        assert_eq!(human_bytes(512), "512 B");
        assert_eq!(human_bytes(3 << 29), "1.5 GiB");
    }

    #[test]
    fn the_default_limit_is_within_every_headroom() {
        // The readings move with what the machine runs (other tests allocate beside this one):
        // compare readings taken while the headroom held still.
        for _ in 0..50 {
            let headroom = process_headroom();
            let limit = default_limit();
            let known = [
                available_memory(),
                memory_limits::address_space_headroom(),
                memory_limits::cgroup_headroom(),
            ];
            if process_headroom() != headroom {
                continue;
            }
            assert_eq!(limit, headroom.map(|m| m / 5 * 4));
            for k in known {
                assert!(k.is_none_or(|k| headroom.is_some_and(|h| h <= k)), "{k:?}");
            }
            return;
        }
        panic!("the memory headroom never held still for one reading");
    }

    #[test]
    fn failed_reservations_are_errors_naming_the_buffer() {
        // More than any address space: the allocator refuses it.
        let mut v: Vec<u8> = Vec::new();
        let err = try_reserve_exact(&mut v, isize::MAX as usize / 2, "the test's buffer");
        let msg = err.unwrap_err().to_string();
        assert!(msg.starts_with("out of memory: allocating "), "{msg}");
        assert!(
            msg.contains("TiB for the test's buffer failed") && msg.contains("coarser"),
            "{msg}"
        );
        // Past the largest size a vector can have.
        let mut w: Vec<u64> = Vec::new();
        assert!(matches!(try_reserve(&mut w, usize::MAX / 4, "w"), Err(Error::OutOfMemory(_))));
        assert!(matches!(try_filled(usize::MAX / 4, 0u64, "w"), Err(Error::OutOfMemory(_))));
        assert_eq!(try_filled(3, 7u64, "w"), Ok(vec![7; 3]));
    }

    #[test]
    fn byte_counts_take_binary_suffixes() {
        assert_eq!(parse_bytes("4096"), Ok(4096));
        assert_eq!(parse_bytes("512M"), Ok(512 << 20));
        assert_eq!(parse_bytes("8G"), Ok(8 << 30));
        assert_eq!(parse_bytes("1.5 GiB"), Ok(3 << 29));
        assert_eq!(parse_bytes("64kb"), Ok(64 << 10));
        for bad in ["", "G", "12Q", "-1", "0", "1e400"] {
            assert!(parse_bytes(bad).is_err(), "{bad}");
        }
    }
}
