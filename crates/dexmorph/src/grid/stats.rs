//! Statistics of a dexel grid: the `rays`, `intervals`, `fragments`, `volume` and `bbox` keys
//! reported by every command.

use rayon::prelude::*;

use crate::geometry::Aabb;
use crate::grid::dexel_grid::DexelGrid;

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
        // The box of ray `(i, j)`'s cells between the depths `near <= far`.
        let ray_box = |i: usize, j: usize, near: f32, far: f32| {
            let (i, j) = (i as f64 * delta, j as f64 * delta);
            let (near, far) = (f64::from(near), f64::from(far));
            let mut bbox = Aabb::empty();
            for k in 0..3 {
                let base = o[k] + i * u[k] + j * w[k];
                let (du, dw) = (delta * u[k], delta * w[k]);
                bbox.min[k] = base + du.min(0.0) + dw.min(0.0) + (near * v[k]).min(far * v[k]);
                bbox.max[k] = base + du.max(0.0) + dw.max(0.0) + (near * v[k]).max(far * v[k]);
            }
            bbox
        };
        // In a frame along the axes, each coordinate follows one of `i`, `j` and the depth:
        // the extremes of those over the rays give the same box as every ray's box.
        let along_axes =
            (0..3).all(|k| [u[k], w[k], v[k]].iter().filter(|c| **c != 0.0).count() <= 1);
        type Extremes = (f64, Aabb, [usize; 4], [f32; 2]);
        let none: Extremes = (
            0.0,
            Aabb::empty(),
            [usize::MAX, 0, usize::MAX, 0],
            [f32::INFINITY, f32::NEG_INFINITY],
        );
        let (length, bbox, ij, depth) = (0..grid.rays())
            .into_par_iter()
            .fold(
                || none,
                |(mut length, mut bbox, mut ij, mut depth), r| {
                    let ray = grid.ray(r);
                    if let (Some(&first), Some(&last)) = (ray.first(), ray.last()) {
                        length += ray.chunks_exact(2).map(|p| f64::from(p[1] - p[0])).sum::<f64>();
                        let (i, j) = (r % nu, r / nu);
                        if along_axes {
                            ij = [ij[0].min(i), ij[1].max(i), ij[2].min(j), ij[3].max(j)];
                            depth = [depth[0].min(first), depth[1].max(last)];
                        } else {
                            bbox = bbox.union(&ray_box(i, j, first, last));
                        }
                    }
                    (length, bbox, ij, depth)
                },
            )
            .reduce(
                || none,
                |x, y| {
                    let ij = [
                        x.2[0].min(y.2[0]),
                        x.2[1].max(y.2[1]),
                        x.2[2].min(y.2[2]),
                        x.2[3].max(y.2[3]),
                    ];
                    (x.0 + y.0, x.1.union(&y.1), ij, [x.3[0].min(y.3[0]), x.3[1].max(y.3[1])])
                },
            );
        let bbox = if along_axes && ij[0] != usize::MAX {
            [(ij[0], ij[2]), (ij[0], ij[3]), (ij[1], ij[2]), (ij[1], ij[3])]
                .iter()
                .fold(Aabb::empty(), |b, &(i, j)| b.union(&ray_box(i, j, depth[0], depth[1])))
        } else {
            bbox
        };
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
    use crate::grid::frame::Frame;

    #[test]
    fn bbox_and_volume_of_oblique_boxes() {
        let v = [0.6, 0.0, 0.8];
        let (u, w) = crate::grid::frame::basis_for(v);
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

    #[test]
    fn bbox_in_axis_frames_is_the_union_of_the_ray_boxes() {
        // Frames along the axes, some reversed, take the extremes of i, j and the depth; the
        // brute-force union of every ray's box is the reference.
        let frames = [
            ([0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]),
            ([0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]),
            ([1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]),
        ];
        for (v, u, w) in frames {
            let f = Frame::new(v, u, w, [1.0, -2.0, 3.0], 0.25, 3, 2).unwrap();
            let offsets = vec![0, 0, 2, 2, 6, 6, 6];
            let depths = vec![-1.0, 0.5, -3.0, -2.0, 1.0, 4.0];
            let g = DexelGrid::from_parts(f, [-3.0, 4.0], offsets, depths).unwrap();
            let mut expect = Aabb::empty();
            for r in 0..g.rays() {
                let ray = g.ray(r);
                let (i, j) = ((r % 3) as f64 * 0.25, (r / 3) as f64 * 0.25);
                for t in ray {
                    for (a, b) in [(0.0, 0.0), (0.25, 0.0), (0.0, 0.25), (0.25, 0.25)] {
                        let o = [1.0, -2.0, 3.0];
                        expect.add([0, 1, 2].map(|k| {
                            o[k] + (i + a) * u[k] + (j + b) * w[k] + f64::from(*t) * v[k]
                        }));
                    }
                }
            }
            let s = GridStats::of(&g);
            assert_eq!((s.bbox.min, s.bbox.max), (expect.min, expect.max), "{v:?}");
        }
    }
}
