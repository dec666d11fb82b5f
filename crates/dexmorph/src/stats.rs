//! Statistics of a dexel grid: the `rays`, `intervals`, `fragments`, `volume` and `bbox` keys
//! reported by every command.

use rayon::prelude::*;

use crate::dexel_grid::DexelGrid;
use crate::geometry::Aabb;

/// What a dexel grid holds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GridStats {
    /// Number of rays, `nu * nw`.
    pub rays: usize,
    /// Number of intervals.
    pub intervals: usize,
    /// Number of fragments (interval endpoints, the unit of work).
    pub fragments: usize,
    /// Volume of the dexel volume `P(R)`: the sum of interval lengths times `delta^2`.
    pub volume: f64,
    /// Bounding box of `P(R)` (the union of the boxes `cell x [a, b]`); empty if no interval.
    pub bbox: Aabb,
}

impl GridStats {
    /// Computes the statistics of `grid` in one parallel pass over its rays.
    ///
    /// Each world coordinate is linear in the ray indices and the depth, so its extremes over
    /// a ray's boxes are at the cell corner picked by the signs of `u` and `w` and at the
    /// ray's first or last depth, by the sign of `v`.
    pub fn of(grid: &DexelGrid) -> GridStats {
        let frame = grid.frame();
        let (nu, delta) = (frame.nu(), frame.delta());
        let (u, w, v, o) = (frame.u(), frame.w(), frame.direction(), frame.origin());
        let (length, bbox) = (0..grid.rays())
            .into_par_iter()
            .fold(
                || (0f64, Aabb::empty()),
                |(mut length, mut bbox), r| {
                    let ray = grid.ray(r);
                    if let (Some(&first), Some(&last)) = (ray.first(), ray.last()) {
                        length += ray.chunks_exact(2).map(|p| f64::from(p[1] - p[0])).sum::<f64>();
                        let (i, j) = ((r % nu) as f64 * delta, (r / nu) as f64 * delta);
                        let (near, far) = (f64::from(first), f64::from(last));
                        for k in 0..3 {
                            let base = o[k] + i * u[k] + j * w[k];
                            let (du, dw) = (delta * u[k], delta * w[k]);
                            let lo =
                                base + du.min(0.0) + dw.min(0.0) + (near * v[k]).min(far * v[k]);
                            let hi =
                                base + du.max(0.0) + dw.max(0.0) + (near * v[k]).max(far * v[k]);
                            bbox.min[k] = bbox.min[k].min(lo);
                            bbox.max[k] = bbox.max[k].max(hi);
                        }
                    }
                    (length, bbox)
                },
            )
            .reduce(|| (0.0, Aabb::empty()), |x, y| (x.0 + y.0, x.1.union(&y.1)));
        GridStats {
            rays: grid.rays(),
            intervals: grid.intervals(),
            fragments: grid.fragments(),
            volume: length * delta * delta,
            bbox,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frame::Frame;

    #[test]
    fn bbox_and_volume_of_oblique_boxes() {
        let v = [0.6, 0.0, 0.8];
        let (u, w) = crate::frame::basis_for(v);
        let f = Frame::new(v, u, w, [1.0, 2.0, 3.0], 0.5, 2, 1).unwrap();
        let g = DexelGrid::from_parts(f, [0.0, 4.0], vec![0, 2, 2], vec![1.0, 3.0]).unwrap();
        let s = GridStats::of(&g);
        assert_eq!((s.intervals, s.fragments, s.volume), (1, 2, 0.5));
        // The brute-force bbox of the box's eight corners.
        let mut expect = Aabb::empty();
        for a in [0.0, 0.5] {
            for b in [0.0, 0.5] {
                for t in [1.0, 3.0] {
                    expect.add(
                        [0, 1, 2].map(|k| [1.0, 2.0, 3.0][k] + a * u[k] + b * w[k] + t * v[k]),
                    );
                }
            }
        }
        for k in 0..3 {
            assert!((s.bbox.min[k] - expect.min[k]).abs() < 1e-12);
            assert!((s.bbox.max[k] - expect.max[k]).abs() < 1e-12);
        }
    }
}
