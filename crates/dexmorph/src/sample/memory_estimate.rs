//! The memory a dexelization will need, bounded before it starts, and the memory the machine
//! has: the offset surfaces of the mesh path cover each ray many times over (tens of millions
//! of fragments, paper Table 2), and running out must be a clear error, not an allocation
//! failure.
//!
//! The fragments of a triangle are the ray centres its projection covers: lattice points of a
//! triangle of area `A` and perimeter `P` in ray units. For a convex set, the count of lattice
//! points is at most `A + P / 2 + 1` (Nosarzewska 1948), and at most the rays of its bounding
//! box inside the frame; the smaller of the two bounds each triangle. The dexelization
//! ([`crate::dexelize`]) holds, besides the mesh and its projected vertices: per band of
//! rows in flight (one per thread), the band's spans (a triangle's fragments on one row, 24
//! bytes each: at most one per fragment and per row of the triangle), its fragments (4 bytes
//! each) and four counters per ray; for every band, its resolved endpoints (4 bytes each, at
//! most one per fragment), and the assembled grid, a copy of them, with its offsets. The
//! estimate adds these up from the bounds, with each triangle's bounds counted in every band
//! its rows reach.
//!
//! The limit an estimate is checked against is, by default, a part of what the process may
//! still take: the machine's available memory, its address-space limit and its control
//! group's limit (`memory_limits`). The large buffers that grow with the output are
//! reserved fallibly (`try_reserve_exact` and its kin), so that what the estimate misses
//! still ends in [`Error::OutOfMemory`], not an abort.

use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::grid::frame::Frame;
use crate::mesh::Mesh;
use crate::sample::dexelize_mesh::band_rows;
use crate::sample::memory_limits;

/// An upper bound of what dexelizing a mesh in a frame takes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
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
    // Per triangle: its fragment and span bounds and the bands it reaches.
    let per_triangle: Vec<(u64, u64, usize, usize)> = mesh
        .triangles()
        .par_iter()
        .filter_map(|t| {
            let [a, b, c] = t.map(|i| projected[i as usize]);
            let lo = |k: usize| a[k].min(b[k]).min(c[k]).ceil().max(0.0);
            let hi = |k: usize, n: usize| a[k].max(b[k]).max(c[k]).floor().min(n as f64 - 1.0);
            let (x0, x1, y0, y1) = (lo(0), hi(0, nu), lo(1), hi(1, nw));
            if x0 > x1 || y0 > y1 {
                return None;
            }
            let in_box = (x1 - x0 + 1.0) * (y1 - y0 + 1.0);
            let area = 0.5 * ((b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])).abs();
            let side = |p: [f64; 2], q: [f64; 2]| {
                let (dx, dy) = (p[0] - q[0], p[1] - q[1]);
                (dx * dx + dy * dy).sqrt()
            };
            let perimeter = side(a, b) + side(b, c) + side(c, a);
            let bound = in_box.min((area + 0.5 * perimeter + 1.0).floor());
            let spans = bound.min(y1 - y0 + 1.0);
            Some((bound as u64, spans as u64, y0 as usize / rows, y1 as usize / rows))
        })
        .collect();
    // Per band: the bytes of its fragments and spans.
    let mut band_bytes = vec![0u64; bands];
    let mut binned = 0u64;
    let mut fragments = 0u64;
    for &(f, s, b0, b1) in &per_triangle {
        fragments += f;
        binned += (b1 - b0 + 1) as u64;
        band_bytes[b0..=b1].iter_mut().for_each(|x| *x += 4 * f + 24 * s);
    }
    band_bytes.sort_unstable_by(|x, y| y.cmp(x));
    let threads = rayon::current_num_threads().max(1);
    let in_flight: u64 = band_bytes.iter().take(threads).sum();
    let (v, t, rays) = (mesh.vertices().len() as u64, mesh.triangles().len() as u64, frame.rays());
    let bytes = 24 * v + 12 * t // the mesh
        + 24 * v + 24 * t + 4 * binned // projected vertices, row spans, bins
        + in_flight + 16 * (threads * rows * nu) as u64 // band scratch
        + 8 * fragments // resolved endpoints, then the assembled grid
        + 8 * rays as u64; // counts and offsets
    MemoryEstimate { fragments, bytes }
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
    use crate::mesh::primitives::{icosphere, merge, torus};
    use crate::mesh::MeshBuffer;
    use crate::progress::Progress;
    use crate::sample::dexelize_mesh::{dexelize, DexelizeOptions};

    #[test]
    fn the_fragment_bound_holds_and_is_within_half_on_fine_grids() {
        // Ten overlapping spheres: no fragment is lost to the winding rule on the raw count,
        // which is twice the rays covered per sphere.
        let spheres: Vec<MeshBuffer> =
            (0..10).map(|k| icosphere([0.1 * f64::from(k), 0.0, 0.0], 1.0, 3)).collect();
        let mesh = Mesh::new(merge(&spheres)).unwrap();
        for delta in [0.2, 0.05, 0.01] {
            let frame = Frame::axis_covering(&mesh.bbox(), Axis::Z, delta, delta).unwrap();
            let e = estimate_dexelization(&mesh, &frame);
            let single = Mesh::new(icosphere([0.0; 3], 1.0, 3)).unwrap();
            let covered: u64 = (0..10)
                .map(|k| {
                    let m = single.map_vertices(|p| [p[0] + 0.1 * f64::from(k), p[1], p[2]]);
                    let d = dexelize(
                        &m.unwrap(),
                        &frame,
                        &DexelizeOptions::default(),
                        &Progress::new(),
                    );
                    d.unwrap().grid.fragments() as u64
                })
                .sum();
            assert!(e.fragments >= covered, "{delta}: {} < {covered}", e.fragments);
            assert!(e.bytes > 8 * e.fragments);
            if delta == 0.01 {
                assert!(
                    (e.fragments as f64) < 1.5 * covered as f64,
                    "{} vs {covered}",
                    e.fragments
                );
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
