//! A depth map of a dexel grid: per ray, the depth of its first interval, as 8-bit gray.

use crate::grid::dexel_grid::DexelGrid;

/// Gray pixels, one per ray, `nu` wide and `nw` high, row 0 at the top (largest `j`): 255 at
/// the nearest first hit, 64 at the farthest, 0 where the ray meets nothing.
pub fn depth_map(grid: &DexelGrid) -> Vec<u8> {
    let (nu, nw) = (grid.frame().nu(), grid.frame().nw());
    let first = |r: usize| grid.ray(r).first().copied();
    let (lo, hi) = (0..grid.rays())
        .filter_map(first)
        .fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), z| (lo.min(z), hi.max(z)));
    let span = if hi > lo { hi - lo } else { 1.0 };
    let mut pixels = vec![0u8; nu * nw];
    for j in 0..nw {
        for i in 0..nu {
            if let Some(z) = first(j * nu + i) {
                let t = (z - lo) / span;
                pixels[(nw - 1 - j) * nu + i] = (255.0 - 191.0 * t).round() as u8;
            }
        }
    }
    pixels
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Aabb;
    use crate::grid::frame::{Axis, Frame};

    #[test]
    fn nearest_is_brightest_and_rows_are_flipped() {
        let b = Aabb { min: [0.0; 3], max: [1.0, 2.0, 1.0] };
        let f = Frame::axis_covering(&b, Axis::Z, 1.0, 0.0).unwrap();
        let g =
            DexelGrid::from_parts(f, [0.0, 4.0], vec![0, 2, 4], vec![0.5, 1.0, 2.5, 3.0]).unwrap();
        assert_eq!(depth_map(&g), vec![64, 255]);
        assert_eq!(depth_map(&DexelGrid::empty(f, [0.0, 1.0])), vec![0, 0]);
    }
}
