//! The visible surface of a dexel volume: the paper's "dexelization aligned with the
//! camera".
//!
//! The grid is resampled along rays of the camera's view by exact membership in `P(R)`,
//! keeping the first hit only (`FirstHits`, whose cost follows the first surface met):
//!
//! 1. One ray per pixel gives the depth buffer of the picture; normals come from it (below).
//! 2. Anti-aliasing is adaptive: only pixels at a silhouette or an occluding edge (a
//!    neighbour of the 8 that sees nothing while the pixel sees the solid, or the other way
//!    round, or lies across a depth jump) are traced again with one ray per sample. Inside
//!    a surface every sample of a pixel sees what its centre sees, up to details finer than
//!    a pixel, which `P(R)` has only where its cells are finer than the pixels. A traced
//!    sample takes the normal of the pixel among the 3 x 3 around it whose depth is nearest
//!    to its own, so edges between two surfaces are smoothed like silhouettes.
//!
//! Normals from the depth buffer:
//!
//! 1. Per pixel, the depth slope along rows and along columns from its neighbours: the
//!    mean of both one-sided differences, or the one that exists, leaving out a neighbour
//!    that sees nothing or lies across a jump of more than `jump` (an occluding edge).
//! 2. The slopes are averaged twice over a window about one source cell wide (a tent
//!    filter), along rows then along columns, never across a missing sample or a jump.
//!    `P(R)` is a union of boxes, so seen at pixels finer than its cells it is a staircase
//!    whose treads are flat: the mean slope over a cell is the slope of the sampled
//!    surface, which is what the picture should show. At pixels as coarse as the cells the
//!    window is one pixel.
//! 3. The normal of a depth slope `(gx, gy)` (depth per pixel along a row and down a
//!    column) at pixel side `h` is `(gx, -gy, h)` normalized, in screen coordinates.

use rayon::prelude::*;

use crate::error::Result;
use crate::grid::dexel_grid::DexelGrid;
use crate::progress::Progress;
use crate::render::camera::Camera;
use crate::render::shade::{transpose, Surface};
use crate::sample::resample_oblique::FirstHits;

/// A neighbour farther in depth than this many source cells (or pixels, if larger) is
/// across an occluding edge.
const JUMP_CELLS: f64 = 6.0;

/// The visible surface of `P(grid)` seen by `camera`, one sample per ray of its frame (see
/// the module documentation).
///
/// Fails with [`crate::Error::Cancelled`] when `progress` is cancelled.
pub fn camera_dexelization(
    grid: &DexelGrid,
    camera: &Camera,
    progress: &Progress,
) -> Result<Surface> {
    let hits = FirstHits::new(grid, progress)?;
    let coarse = camera.with_supersample(1)?;
    let frame = coarse.frame()?;
    let (w, h) = (frame.nu(), frame.nw());
    let mut pixels = Surface::empty(w, h);
    pixels.depth = hits.all(&frame, progress)?;
    let (cell, pixel) = (grid.frame().delta(), camera.pixel());
    let window = (cell / pixel).round().max(1.0) as usize;
    let jump = (JUMP_CELLS * cell.max(pixel)) as f32;
    normals_from_depth(&mut pixels, pixel as f32, window, jump);
    let s = camera.supersample();
    if s == 1 {
        return Ok(pixels);
    }
    let depth = &pixels.depth;
    let near = |a: f32, b: f32| {
        a.is_finite() == b.is_finite() && (!a.is_finite() || (a - b).abs() <= jump)
    };
    let edges: Vec<usize> = (0..w * h)
        .into_par_iter()
        .filter(|&k| neighbours(k, w, h).any(|q| !near(depth[k], depth[q])))
        .collect();
    let sw = w * s;
    let samples: Vec<usize> = edges
        .iter()
        .flat_map(|&k| {
            let (x, y) = (k % w, k / w);
            (0..s * s).map(move |q| (y * s + q / s) * sw + x * s + q % s)
        })
        .collect();
    let traced = hits.some(&camera.frame()?, &samples, progress)?;
    let mut fine = Surface::empty(sw, h * s);
    fine.depth.par_chunks_mut(sw).zip(fine.normal.par_chunks_mut(sw)).enumerate().for_each(
        |(y, (d, n))| {
            for x in 0..sw {
                let k = (y / s) * w + x / s;
                d[x] = pixels.depth[k];
                n[x] = pixels.normal[k];
            }
        },
    );
    for (&r, &d) in samples.iter().zip(&traced) {
        fine.depth[r] = d;
        if d.is_finite() {
            let k = ((r / sw) / s) * w + (r % sw) / s;
            let best = std::iter::once(k)
                .chain(neighbours(k, w, h))
                .filter(|&q| depth[q].is_finite())
                .min_by(|&a, &b| (depth[a] - d).abs().total_cmp(&(depth[b] - d).abs()));
            fine.normal[r] = best.map_or([0.0, 0.0, 1.0], |q| pixels.normal[q]);
        }
    }
    Ok(fine)
}

/// The up to 8 neighbours of pixel `k` of a `w x h` picture.
fn neighbours(k: usize, w: usize, h: usize) -> impl Iterator<Item = usize> {
    let (x, y) = ((k % w) as i64, (k / w) as i64);
    (-1..=1i64)
        .flat_map(move |dy| (-1..=1i64).map(move |dx| (x + dx, y + dy)))
        .filter(move |&(a, b)| (a, b) != (x, y) && a >= 0 && b >= 0 && a < w as i64 && b < h as i64)
        .map(move |(a, b)| b as usize * w + a as usize)
}

/// Fills the normals of `surface` from its depths (steps 1 to 3 of the normals in the
/// module documentation), averaging slopes twice over `2 window + 1` samples.
pub fn normals_from_depth(surface: &mut Surface, spacing: f32, window: usize, jump: f32) {
    let (w, h) = (surface.width, surface.height);
    let depth = &surface.depth;
    let linked = |a: f32, b: f32| a.is_finite() && b.is_finite() && (a - b).abs() <= jump;
    // Slopes along rows (gx) and down columns (gy), NaN where the sample sees nothing.
    let slope = |k: usize, prev: Option<usize>, next: Option<usize>| {
        let d = depth[k];
        if !d.is_finite() {
            return f32::NAN;
        }
        let back = prev.filter(|&p| linked(depth[p], d)).map(|p| d - depth[p]);
        let fwd = next.filter(|&n| linked(depth[n], d)).map(|n| depth[n] - d);
        match (back, fwd) {
            (Some(a), Some(b)) => 0.5 * (a + b),
            (Some(a), None) | (None, Some(a)) => a,
            (None, None) => 0.0,
        }
    };
    let mut gx: Vec<f32> = (0..w * h)
        .into_par_iter()
        .map(|k| {
            let x = k % w;
            slope(k, (x > 0).then(|| k - 1), (x + 1 < w).then_some(k + 1))
        })
        .collect();
    let mut gy: Vec<f32> = (0..w * h)
        .into_par_iter()
        .map(|k| {
            let y = k / w;
            slope(k, (y > 0).then(|| k - w), (y + 1 < h).then_some(k + w))
        })
        .collect();
    for g in [&mut gx, &mut gy] {
        for _ in 0..2 {
            smooth_rows(g, depth, w, window, &linked);
        }
        let mut t = transpose(g, w, h);
        let dt = transpose(depth, w, h);
        for _ in 0..2 {
            smooth_rows(&mut t, &dt, h, window, &linked);
        }
        *g = transpose(&t, h, w);
    }
    surface.normal.par_iter_mut().enumerate().for_each(|(k, n)| {
        if depth[k].is_finite() {
            let v = [gx[k], -gy[k], spacing];
            let l = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
            *n = v.map(|c| c / l);
        }
    });
}

/// Box-filters each row of `g` (rows `w` long) over `2 window + 1` samples, within runs of
/// samples linked to their left neighbour by `linked`.
fn smooth_rows<L>(g: &mut [f32], depth: &[f32], w: usize, window: usize, linked: &L)
where
    L: Fn(f32, f32) -> bool + Sync,
{
    g.par_chunks_mut(w).zip(depth.par_chunks(w)).for_each_init(Vec::new, |prefix, (row, d)| {
        let mut x = 0;
        while x < w {
            if !d[x].is_finite() {
                x += 1;
                continue;
            }
            let mut end = x + 1;
            while end < w && linked(d[end - 1], d[end]) {
                end += 1;
            }
            prefix.clear();
            prefix.push(0f64);
            for &v in &row[x..end] {
                let last = *prefix.last().unwrap_or(&0.0);
                prefix.push(last + f64::from(v));
            }
            for (k, g) in row[x..end].iter_mut().enumerate() {
                let (a, b) = (k.saturating_sub(window), (k + window + 1).min(end - x));
                *g = ((prefix[b] - prefix[a]) / (b - a) as f64) as f32;
            }
            x = end;
        }
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_tilted_plane_gets_its_normal_and_a_jump_is_not_a_slope() {
        // Depth grows by 0.5 sample per column: the plane's normal leans right.
        let (w, h) = (12, 6);
        let mut s = Surface::empty(w, h);
        for y in 0..h {
            for x in 0..w {
                s.depth[y * w + x] = if x < 8 { 0.5 * x as f32 } else { 100.0 + 0.5 * x as f32 };
            }
        }
        s.depth[w * h - 1] = f32::INFINITY;
        normals_from_depth(&mut s, 1.0, 2, 5.0);
        let expect = {
            let l = (0.25f32 + 1.0).sqrt();
            [0.5 / l, 0.0, 1.0 / l]
        };
        for y in 0..h {
            for x in 0..w - 1 {
                let n = s.normal[y * w + x];
                for q in 0..3 {
                    assert!((n[q] - expect[q]).abs() < 1e-6, "{x},{y}: {n:?}");
                }
            }
        }
    }

    #[test]
    fn adaptive_samples_are_the_traced_samples_where_it_matters() {
        use crate::grid::frame::{Axis, Frame};
        use crate::mesh::primitives::{cuboid, icosphere, merge};
        use crate::mesh::Mesh;
        use crate::render::camera::{ScreenBox, View};
        let m = Mesh::new(merge(&[
            icosphere([0.0; 3], 1.0, 3),
            cuboid([0.5, -0.2, 0.6], [1.6, 0.3, 0.9]),
        ]))
        .unwrap();
        let f = Frame::axis_covering(&m.bbox(), Axis::Z, 0.05, 0.05).unwrap();
        let g = crate::dexelize(&m, &f, &Default::default(), &Progress::new()).unwrap().grid;
        let v = View::from_direction([0.5, -0.8, 0.4]).unwrap();
        let b = ScreenBox::of_grid(&g, &v);
        let cam =
            Camera::centred(v, &b, Camera::fitting_pixel(&b, (80, 80), 0.05), (80, 80), 3).unwrap();
        let s = camera_dexelization(&g, &cam, &Progress::new()).unwrap();
        let all = FirstHits::new(&g, &Progress::new()).unwrap();
        let full = all.all(&cam.frame().unwrap(), &Progress::new()).unwrap();
        let (mut same, mut traced) = (0, 0);
        for (k, (&a, &b)) in s.depth.iter().zip(&full).enumerate() {
            assert_eq!(a.is_finite(), b.is_finite(), "sample {k}: {a} vs {b}");
            same += usize::from(a == b);
            traced += usize::from(a != s.depth[k - k % 3]);
        }
        assert!(traced > 0 && same > traced, "{same} equal, {traced} traced apart");
    }

    #[test]
    fn a_staircase_is_shaded_as_its_mean_slope() {
        // Treads of 5 samples rising by 1 each: the mean slope is 1/5 per sample.
        let (w, h) = (40, 3);
        let mut s = Surface::empty(w, h);
        for y in 0..h {
            for x in 0..w {
                s.depth[y * w + x] = (x / 5) as f32;
            }
        }
        normals_from_depth(&mut s, 1.0, 2, 5.0);
        for x in 8..32 {
            let n = s.normal[w + x];
            let slope = n[0] / n[2];
            assert!((slope - 0.2).abs() < 1e-5, "{x}: {slope}");
        }
    }
}
