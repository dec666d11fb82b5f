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
                        let (i, j) = ((r % nu) as f64, (r / nu) as f64);
                        for a in [i, i + 1.0] {
                            for b in [j, j + 1.0] {
                                for t in [f64::from(first), f64::from(last)] {
                                    let p = [0, 1, 2].map(|k| {
                                        o[k] + a * delta * u[k] + b * delta * w[k] + t * v[k]
                                    });
                                    bbox.add(p);
                                }
                            }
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
