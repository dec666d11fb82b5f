//! The dexel grid: a frame plus, per ray, the sorted disjoint intervals inside the solid.
//!
//! Storage is flat (CSR): `offsets` has `rays + 1` entries, ray `r` owns
//! `depths[offsets[r]..offsets[r + 1]]`, which holds `a0 b0 a1 b1 ...` with
//! `a0 < b0 < a1 < b1 < ...`: closed intervals `[a, b]` of positive length that neither
//! overlap nor touch. Depths are `f32` measured along the ray from the frame's origin plane;
//! see ARCHITECTURE.md for why single precision is enough.

use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::grid::frame::Frame;
use crate::sample::memory_estimate::{try_reserve, try_reserve_exact};

/// A frame and its per-ray intervals; see the module documentation for the invariants.
#[derive(Debug, Clone, PartialEq)]
pub struct DexelGrid {
    frame: Frame,
    domain: [f32; 2],
    offsets: Vec<u32>,
    depths: Vec<f32>,
}

impl DexelGrid {
    /// A grid with no interval on any ray; `domain` is the depth range complements are taken in.
    pub fn empty(frame: Frame, domain: [f32; 2]) -> DexelGrid {
        DexelGrid { frame, domain, offsets: vec![0; frame.rays() + 1], depths: Vec::new() }
    }

    /// A grid from its arrays, checking every invariant: `offsets` has `rays + 1` entries,
    /// starts at 0, never decreases, steps by even counts and ends at `depths.len()`; the depths
    /// of each ray are finite, strictly increasing and inside `domain`.
    pub fn from_parts(
        frame: Frame,
        domain: [f32; 2],
        offsets: Vec<u32>,
        depths: Vec<f32>,
    ) -> Result<DexelGrid> {
        if !(domain[0].is_finite() && domain[1].is_finite() && domain[0] <= domain[1]) {
            return Err(Error::InvalidGrid(format!("depth domain {domain:?} is not a range")));
        }
        if offsets.len() != frame.rays() + 1 {
            return Err(Error::InvalidGrid(format!(
                "{} offsets for {} rays (expected rays + 1)",
                offsets.len(),
                frame.rays()
            )));
        }
        if offsets[0] != 0 || offsets[frame.rays()] as usize != depths.len() {
            return Err(Error::InvalidGrid(format!(
                "offsets must run from 0 to the {} depths",
                depths.len()
            )));
        }
        for r in 0..frame.rays() {
            let (s, e) = (offsets[r], offsets[r + 1]);
            if e < s || (e - s) % 2 != 0 {
                return Err(Error::InvalidGrid(format!(
                    "ray {r} has offsets {s}..{e} (must be increasing by an even count)"
                )));
            }
            let ray = &depths[s as usize..e as usize];
            if ray.iter().any(|d| !d.is_finite() || *d < domain[0] || *d > domain[1]) {
                return Err(Error::InvalidGrid(format!(
                    "ray {r} has a depth that is not finite or outside the domain"
                )));
            }
            if ray.windows(2).any(|p| p[0] >= p[1]) {
                return Err(Error::InvalidGrid(format!(
                    "ray {r} has depths not strictly increasing"
                )));
            }
        }
        Ok(DexelGrid { frame, domain, offsets, depths })
    }

    /// Assembles a grid from per-ray results the caller guarantees valid; used by the
    /// algorithms of this crate, which produce valid rays by construction.
    pub(crate) fn from_valid_parts(
        frame: Frame,
        domain: [f32; 2],
        offsets: Vec<u32>,
        depths: Vec<f32>,
    ) -> DexelGrid {
        debug_assert_eq!(offsets.len(), frame.rays() + 1);
        debug_assert_eq!(*offsets.last().unwrap_or(&0) as usize, depths.len());
        DexelGrid { frame, domain, offsets, depths }
    }

    /// The same solid with depth domain `domain`, clipped to it (intervals cut at its ends,
    /// those left without length dropped). Panics on a domain that is not a finite range.
    pub fn with_domain(&self, domain: [f32; 2]) -> DexelGrid {
        assert!(domain[0].is_finite() && domain[1].is_finite() && domain[0] <= domain[1]);
        let inside = self.depths.iter().all(|&d| d >= domain[0] && d <= domain[1]);
        if inside {
            return DexelGrid { domain, ..self.clone() };
        }
        let mut offsets = Vec::with_capacity(self.offsets.len());
        let mut depths = Vec::with_capacity(self.depths.len());
        offsets.push(0);
        for r in 0..self.rays() {
            for p in self.ray(r).chunks_exact(2) {
                let (a, b) = (p[0].max(domain[0]), p[1].min(domain[1]));
                if a < b {
                    depths.push(a);
                    depths.push(b);
                }
            }
            offsets.push(depths.len() as u32);
        }
        DexelGrid { frame: self.frame, domain, offsets, depths }
    }

    /// The ray geometry.
    pub fn frame(&self) -> &Frame {
        &self.frame
    }

    /// The depth range `[lo, hi]` known to contain the solid; complements are taken within it.
    pub fn domain(&self) -> [f32; 2] {
        self.domain
    }

    /// CSR offsets, `rays + 1` entries.
    pub fn offsets(&self) -> &[u32] {
        &self.offsets
    }

    /// All interval endpoints, ray after ray.
    pub fn depths(&self) -> &[f32] {
        &self.depths
    }

    /// The endpoints `a0 b0 a1 b1 ...` of ray `r` (index `j * nu + i`).
    pub fn ray(&self, r: usize) -> &[f32] {
        &self.depths[self.offsets[r] as usize..self.offsets[r + 1] as usize]
    }

    /// Number of rays.
    pub fn rays(&self) -> usize {
        self.frame.rays()
    }

    /// Number of fragments (interval endpoints).
    pub fn fragments(&self) -> usize {
        self.depths.len()
    }

    /// Number of intervals.
    pub fn intervals(&self) -> usize {
        self.depths.len() / 2
    }
}

/// The `f32` range `[a, b]` enclosing the `f64` range `[lo, hi]` (rounded outward).
pub(crate) fn enclosing_domain(lo: f64, hi: f64) -> [f32; 2] {
    let (mut a, mut b) = (lo as f32, hi as f32);
    if f64::from(a) > lo {
        a = a.next_down();
    }
    if f64::from(b) < hi {
        b = b.next_up();
    }
    [a, b]
}

/// Endpoints a ray of [`build_rays`] is given room for, fallibly, before it runs: a ray
/// with more may still grow its chunk's buffer infallibly, for a few bytes.
pub(crate) const RAY_ROOM: usize = 64;

/// Builds a grid ray by ray in parallel: `per_ray(r, out)` appends ray `r`'s endpoints to
/// `out`. Rays are processed in chunks whose results are concatenated in order.
///
/// The buffers, which grow with the result, are reserved fallibly: running out of memory is
/// [`Error::OutOfMemory`].
pub(crate) fn build_rays<F>(frame: Frame, domain: [f32; 2], per_ray: F) -> Result<DexelGrid>
where
    F: Fn(usize, &mut Vec<f32>) + Sync,
{
    const CHUNK: usize = 4096;
    let rays = frame.rays();
    let chunks: Vec<(Vec<u32>, Vec<f32>)> = (0..rays.div_ceil(CHUNK))
        .into_par_iter()
        .map(|c| {
            let (lo, hi) = (c * CHUNK, ((c + 1) * CHUNK).min(rays));
            let mut counts = Vec::new();
            try_reserve_exact(&mut counts, hi - lo, "a chunk of rays' counts")?;
            let mut out = Vec::new();
            for r in lo..hi {
                try_reserve(&mut out, RAY_ROOM, "the endpoints of a chunk of rays")?;
                let before = out.len();
                per_ray(r, &mut out);
                counts.push((out.len() - before) as u32);
            }
            Ok((counts, out))
        })
        .collect::<Result<_>>()?;
    assemble(frame, domain, chunks)
}

/// Concatenates ordered chunks of `(per-ray counts, depths)` into one grid, its arrays
/// reserved fallibly ([`Error::OutOfMemory`]).
pub(crate) fn assemble(
    frame: Frame,
    domain: [f32; 2],
    chunks: Vec<(Vec<u32>, Vec<f32>)>,
) -> Result<DexelGrid> {
    let total: usize = chunks.iter().map(|c| c.1.len()).sum();
    if u32::try_from(total).is_err() {
        return Err(Error::ResourceLimit(format!(
            "{total} fragments exceed the 2^32 a grid can index"
        )));
    }
    let counted: usize = chunks.iter().map(|c| c.0.len()).sum();
    if counted != frame.rays() {
        return Err(Error::InvalidGrid(format!(
            "{counted} ray counts for a frame of {} rays",
            frame.rays()
        )));
    }
    let mut offsets = Vec::new();
    try_reserve_exact(&mut offsets, frame.rays() + 1, "the grid's offsets")?;
    offsets.push(0u32);
    // Each chunk's running sums, from the endpoints before it, in parallel into the reserved
    // room (the counts sum to the chunk's endpoints, so `total` bounds every sum).
    let mut parts = Vec::with_capacity(chunks.len());
    let (mut rest, mut base) = (&mut offsets.spare_capacity_mut()[..frame.rays()], 0u32);
    for (counts, d) in &chunks {
        let (head, tail) = rest.split_at_mut(counts.len());
        parts.push((head, counts, base));
        base += d.len() as u32;
        rest = tail;
    }
    parts.into_par_iter().for_each(|(dst, counts, base)| {
        let mut at = base;
        for (x, &n) in dst.iter_mut().zip(counts) {
            at += n;
            x.write(at);
        }
    });
    // SAFETY: the chunks' counts cover the frame's rays, one each, so the slices above cover
    // the `rays` elements after the first, and each was written from its chunk.
    unsafe { offsets.set_len(frame.rays() + 1) };
    // The copy runs in parallel into the reserved, not yet written room: the fresh pages of
    // the result are touched by every thread.
    let mut depths = Vec::new();
    try_reserve_exact(&mut depths, total, "the grid's endpoints")?;
    let mut slices = Vec::with_capacity(chunks.len());
    let mut rest = &mut depths.spare_capacity_mut()[..total];
    for (_, d) in &chunks {
        let (head, tail) = rest.split_at_mut(d.len());
        slices.push((head, d));
        rest = tail;
    }
    slices.into_par_iter().for_each(|(dst, src)| {
        for (x, &d) in dst.iter_mut().zip(src) {
            x.write(d);
        }
    });
    // SAFETY: the chunks' lengths sum to `total`, so the slices above cover the first `total`
    // elements of the reserved room, and each was written from its chunk.
    unsafe { depths.set_len(total) };
    Ok(DexelGrid::from_valid_parts(frame, domain, offsets, depths))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Aabb;
    use crate::grid::frame::Axis;

    fn frame() -> Frame {
        let b = Aabb { min: [0.0; 3], max: [2.0, 1.0, 1.0] };
        Frame::axis_covering(&b, Axis::Z, 1.0, 0.0).unwrap()
    }

    #[test]
    fn from_parts_checks_invariants() {
        let f = frame();
        assert_eq!(f.rays(), 2);
        let ok = DexelGrid::from_parts(f, [0.0, 1.0], vec![0, 2, 4], vec![0.0, 0.5, 0.1, 0.2]);
        assert_eq!(ok.unwrap().ray(1), &[0.1, 0.2]);
        let cases: Vec<(Vec<u32>, Vec<f32>)> = vec![
            (vec![0, 2], vec![0.0, 0.5]),
            (vec![0, 1, 2], vec![0.0, 0.5]),
            (vec![0, 2, 4], vec![0.0, 0.5, 0.3, 0.2]),
            (vec![0, 2, 4], vec![0.0, 0.5, 0.3, 1.5]),
            (vec![0, 2, 2], vec![0.0, 0.0]),
            (vec![0, 2, 2], vec![0.0, f32::NAN]),
            (vec![0, 4, 4], vec![0.0, 0.5, 0.5, 0.7]),
        ];
        for (o, d) in cases {
            assert!(
                DexelGrid::from_parts(f, [0.0, 1.0], o.clone(), d.clone()).is_err(),
                "{o:?} {d:?}"
            );
        }
    }
}
