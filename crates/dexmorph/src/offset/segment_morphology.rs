//! Dilation and erosion by a segment along the ray direction (Algorithm 1 of the paper).
//!
//! For a centred segment `s = [-d v, +d v]` parallel to the rays, `P(R) (+/-) s = P(R (+/-) s)`:
//! the operation acts on every ray on its own. Dilation moves each interval's ends outward by
//! `d` and merges intervals that come to touch or overlap (gaps of at most `2d` close);
//! erosion moves them inward by `d` and drops intervals of length at most `2d`. Both are the
//! exact 1D Minkowski sum and difference of the closed intervals, regularized (a closing gap
//! or a vanishing interval of zero length leaves nothing behind).
//!
//! The comparisons are made on the shifted `f32` endpoints themselves, so the output is
//! strictly increasing whatever the rounding.

use crate::error::{Error, Result};
use crate::grid::dexel_grid::{build_rays, DexelGrid};

fn check_distance(d: f64) -> Result<f32> {
    if d >= 0.0 && d.is_finite() {
        Ok(d as f32)
    } else {
        Err(Error::InvalidParameter(format!("segment half-length {d} must be finite and >= 0")))
    }
}

/// Appends to `out` the dilation of one ray's endpoints `a0 b0 a1 b1 ...` by `[-d, d]`.
pub fn dilate_ray(ray: &[f32], d: f32, out: &mut Vec<f32>) {
    let mut pairs = ray.chunks_exact(2);
    let Some(first) = pairs.next() else { return };
    out.push(first[0] - d);
    let mut end = first[1] + d;
    for p in pairs {
        let start = p[0] - d;
        if start > end {
            out.push(end);
            out.push(start);
        }
        end = p[1] + d;
    }
    out.push(end);
}

/// Appends to `out` the erosion of one ray's endpoints `a0 b0 a1 b1 ...` by `[-d, d]`.
pub fn erode_ray(ray: &[f32], d: f32, out: &mut Vec<f32>) {
    for p in ray.chunks_exact(2) {
        let (a, b) = (p[0] + d, p[1] - d);
        if a < b {
            out.push(a);
            out.push(b);
        }
    }
}

/// `grid (+) [-d v, +d v]`, ray by ray, in parallel. The depth domain grows by `d` at each end.
pub fn dilate_along(grid: &DexelGrid, d: f64) -> Result<DexelGrid> {
    let d = check_distance(d)?;
    let [lo, hi] = grid.domain();
    build_rays(*grid.frame(), [lo - d, hi + d], |r, out| dilate_ray(grid.ray(r), d, out))
}

/// `grid (-) [-d v, +d v]`, ray by ray, in parallel. The depth domain is kept.
pub fn erode_along(grid: &DexelGrid, d: f64) -> Result<DexelGrid> {
    let d = check_distance(d)?;
    build_rays(*grid.frame(), grid.domain(), |r, out| erode_ray(grid.ray(r), d, out))
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// Sorted, disjoint, non-touching closed intervals with endpoints on a coarse lattice (so
    /// ties between gaps and `2d` happen often).
    fn intervals() -> impl Strategy<Value = Vec<f32>> {
        prop::collection::vec(1u32..6, 0..16).prop_map(|steps| {
            let mut at = 0;
            let mut out: Vec<f32> = steps
                .iter()
                .map(|s| {
                    at += s;
                    at as f32 * 0.25
                })
                .collect();
            out.truncate(out.len() & !1);
            out
        })
    }

    fn member(ray: &[f32], x: f32) -> bool {
        ray.chunks_exact(2).any(|p| p[0] <= x && x <= p[1])
    }

    /// Probe points between and around every endpoint (never exactly on a result boundary
    /// unless it is a true boundary, where both sides are probed).
    fn probes(ray: &[f32], d: f32) -> Vec<f32> {
        let mut pts: Vec<f32> = ray.iter().flat_map(|&z| [z - d, z + d, z]).collect();
        pts.sort_by(f32::total_cmp);
        let mut out = Vec::new();
        for w in pts.windows(2) {
            out.push((w[0] + w[1]) * 0.5);
        }
        out.extend(pts.iter().map(|p| p - 0.01));
        out.extend(pts.iter().map(|p| p + 0.01));
        out
    }

    proptest! {
        #[test]
        fn dilation_is_the_minkowski_sum(ray in intervals(), k in 0u32..8) {
            let d = k as f32 * 0.125;
            let mut out = Vec::new();
            dilate_ray(&ray, d, &mut out);
            prop_assert!(out.windows(2).all(|w| w[0] < w[1]));
            for x in probes(&ray, d) {
                // x in S (+) [-d, d]  iff  some interval meets [x - d, x + d].
                let expected = ray.chunks_exact(2).any(|p| p[0] - d <= x && x <= p[1] + d);
                prop_assert_eq!(member(&out, x), expected, "x = {}", x);
            }
        }

        #[test]
        fn erosion_is_the_minkowski_difference(ray in intervals(), k in 0u32..8) {
            let d = k as f32 * 0.125;
            let mut out = Vec::new();
            erode_ray(&ray, d, &mut out);
            prop_assert!(out.windows(2).all(|w| w[0] < w[1]));
            for x in probes(&ray, d) {
                // x in S (-) [-d, d]  iff  [x - d, x + d] lies in one interval of S, up to the
                // regularization that drops intervals shrunk to a point.
                let expected = ray.chunks_exact(2).any(|p| p[0] + d <= x && x <= p[1] - d && p[0] + d < p[1] - d);
                prop_assert_eq!(member(&out, x), expected, "x = {}", x);
            }
        }
    }

    #[test]
    fn one_ray_by_hand() {
        let ray = [0.0, 1.0, 1.5, 2.0, 4.0, 6.0];
        let mut out = Vec::new();
        dilate_ray(&ray, 0.25, &mut out);
        assert_eq!(out, [-0.25, 2.25, 3.75, 6.25]);
        out.clear();
        erode_ray(&ray, 0.25, &mut out);
        assert_eq!(out, [0.25, 0.75, 4.25, 5.75]);
        out.clear();
        erode_ray(&ray, 0.5, &mut out);
        assert_eq!(out, [4.5, 5.5]);
        out.clear();
        dilate_ray(&ray, 0.0, &mut out);
        assert_eq!(out, ray);
    }
}
