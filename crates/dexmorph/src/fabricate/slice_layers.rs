//! Slice stacks for printers: the layers of a z-up dexel grid, bottom-up, as 8-bit images.
//!
//! A printer prints layers of height `H` whose pixels have side `P`. Layer `k` is the slab
//! `z0 + k H <= z <= z0 + (k + 1) H`, with `z0` the solid's lowest point, so the part stands
//! on the plate; the layers reach the solid's top, but for a last slab that could light no
//! pixel (less than half a layer for binary layers), which is left out: no layer is empty
//! for lack of solid. Pixel `(row, col)` of a layer covers
//! a `P x P` square: column 0 starts at the image's least `x`, row 0 at its greatest `y`, so
//! a layer reads like the part seen from above.
//!
//! A pixel's value comes from the **coverage** of its slab by the rays through it: the
//! fraction of the slab's height `H` that lies inside the solid, averaged over the rays.
//! - Binary layers ([`SliceOptions::antialias`] `None`): one ray per pixel; the pixel is lit
//!   (255) when at least half of its slab is inside, else 0. Where one surface crosses the
//!   slab, this is exactly the cross-section at the slab's mid-height sampled at the pixel
//!   centres; a feature thinner than `H/2` inside one slab is dropped, one that fills more
//!   than half is kept, which is what keeps the summed volume within `H/2` per interval end.
//! - Gray layers (`Some(N)`): `N x N` rays per pixel; the value is `255` times the mean
//!   coverage, rounded: area times depth coverage, so the sum of all layers' values times
//!   `P^2 H / 255` is the dexel volume up to the rounding to 8 bits.
//!
//! The grid must be sampled along `+z` at spacing `P / N` with its cells on the pixels:
//! [`slice_frame`] builds that frame (resample or dexelize into it). Memory does not grow
//! with the number of layers: layers are computed in batches (of [`LayerStack::batch_len`]
//! layers), each from a binary search into every ray's intervals, pixel rows in parallel.

use std::collections::VecDeque;

use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::geometry::Aabb;
use crate::grid::dexel_grid::DexelGrid;
use crate::grid::frame::{Axis, Frame};
use crate::progress::Progress;
use crate::sample::memory_estimate::{try_filled, try_reserve_exact};

/// The pixel side used for a mesh when none is asked for: a common resin printer's 0.05 mm.
pub const DEFAULT_PIXEL: f64 = 0.05;

/// The most layers a stack may have.
pub const MAX_LAYERS: usize = 1_000_000;

/// The most pixels one layer image may have (256 Mi, a 16384 x 16384 image).
pub const MAX_PIXELS: usize = 1 << 28;

/// The most rays per pixel side for anti-aliasing.
pub const MAX_ANTIALIAS: u32 = 16;

/// The pixel budget of one batch of layers (bytes of 8-bit images held at once).
const BATCH_PIXELS: usize = 32 << 20;

/// The most layers of one batch.
const MAX_BATCH: usize = 64;

/// The progress phase of slicing.
const PHASE: &str = "slice";

/// What a slice stack is made of: the printer's layer height and pixel, and how pixels are
/// shaded.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SliceOptions {
    /// Layer height `H`, in the model's units.
    pub layer_height: f64,
    /// Pixel side `P` in `x` and `y`, in the model's units.
    pub pixel: f64,
    /// `None` for binary layers (lit when at least half the slab is inside), `Some(N)` for
    /// gray coverage from `N x N` rays per pixel (`1 <= N <= MAX_ANTIALIAS`).
    pub antialias: Option<u32>,
}

impl SliceOptions {
    /// Rays per pixel side: `N`, or 1 for binary layers.
    pub fn rays_per_pixel(&self) -> u32 {
        self.antialias.unwrap_or(1)
    }

    /// The ray spacing of the grid to slice, `P / N`.
    pub fn ray_spacing(&self) -> f64 {
        self.pixel / f64::from(self.rays_per_pixel())
    }

    /// Checks every value is in its domain.
    pub fn validate(&self) -> Result<()> {
        let length = |name: &str, v: f64| {
            if v > 0.0 && v.is_finite() {
                Ok(())
            } else {
                Err(Error::InvalidParameter(format!("{name} {v} must be positive and finite")))
            }
        };
        length("layer height", self.layer_height)?;
        length("pixel", self.pixel)?;
        match self.antialias {
            Some(n) if !(1..=MAX_ANTIALIAS).contains(&n) => Err(Error::InvalidParameter(format!(
                "antialias {n} must be between 1 and {MAX_ANTIALIAS}"
            ))),
            _ => Ok(()),
        }
    }
}

/// The z-up frame to slice a solid of bounding box `bbox` with `options`: rays along `+z`
/// at spacing `P / N`, `x` and `y` cells on a pixel lattice anchored at multiples of `P`,
/// covering the box plus one empty pixel on every side (so contours stay inside the image).
///
/// Fails with [`Error::ResourceLimit`] when the image would exceed [`MAX_PIXELS`] or the
/// grid [`crate::grid::frame::MAX_RAYS`].
pub fn slice_frame(bbox: &Aabb, options: &SliceOptions) -> Result<Frame> {
    options.validate()?;
    if bbox.is_empty() || bbox.min.iter().chain(&bbox.max).any(|c| !c.is_finite()) {
        return Err(Error::InvalidParameter("bounding box is empty or not finite".into()));
    }
    let (p, n) = (options.pixel, f64::from(options.rays_per_pixel()));
    let delta = options.ray_spacing();
    let first = |k: usize| (bbox.min[k] / p).floor() - 1.0;
    let count = |k: usize| (bbox.max[k] / p).ceil() + 1.0 - first(k);
    let (cols, rows) = (count(0), count(1));
    if cols * rows > MAX_PIXELS as f64 {
        return Err(Error::ResourceLimit(format!(
            "{cols} x {rows} pixels of side {p} exceed the limit of {MAX_PIXELS} per layer"
        )));
    }
    if cols * rows * n * n > crate::grid::frame::MAX_RAYS as f64 {
        return Err(Error::ResourceLimit(format!(
            "{cols} x {rows} pixels sampled {n} x {n} times exceed the limit of {} rays",
            crate::grid::frame::MAX_RAYS
        )));
    }
    // Origins are whole multiples of the ray spacing, as `Frame::covering` makes them, so a
    // z-up grid of that spacing resamples into this frame by an exact copy.
    let z0 = (bbox.min[2] / delta).floor() - 1.0;
    let origin = [first(0) * n * delta, first(1) * n * delta, z0 * delta];
    let (u, w) = crate::grid::frame::basis_for(Axis::Z.unit());
    let nu = (cols * n) as usize;
    let nw = (rows * n) as usize;
    Frame::new(Axis::Z.unit(), u, w, origin, delta, nu, nw)
}

/// Whether a grid of `frame` can be sliced with `options` as it is: rays along `+z` with
/// the axis basis, spacing `P / N` (to a billionth), a whole number of pixels each way.
/// [`slice_frame`] makes such frames; other grids are resampled into one first.
pub fn is_slice_frame(frame: &Frame, options: &SliceOptions) -> bool {
    let n = options.rays_per_pixel() as usize;
    let spacing = options.ray_spacing();
    frame.direction() == Axis::Z.unit()
        && frame.u() == [1.0, 0.0, 0.0]
        && frame.w() == [0.0, 1.0, 0.0]
        && (frame.delta() - spacing).abs() <= 1e-9 * spacing
        && frame.nu().is_multiple_of(n)
        && frame.nw().is_multiple_of(n)
}

/// One layer: its index from the bottom, its slab and its image.
#[derive(Debug, Clone, PartialEq)]
pub struct Layer {
    /// Index from the bottom, 0 for the layer resting on the plate.
    pub index: usize,
    /// The slab `[z_bottom, z_top]`.
    pub z: [f64; 2],
    /// `width x height` gray values, row by row from the top (greatest `y`).
    pub pixels: Vec<u8>,
}

/// The plan of a slice stack of one grid: image size, layer count and slabs. Built once per
/// grid by [`LayerStack::new`], which checks the grid and the options; the layers are then
/// computed on demand, in any order and any number of times.
#[derive(Debug, Clone, PartialEq)]
pub struct LayerStack {
    frame: Frame,
    options: SliceOptions,
    width: usize,
    height: usize,
    z0: f64,
    z_top: f64,
    layers: usize,
}

impl LayerStack {
    /// The stack of `grid` for `options`: the grid's frame must pass [`is_slice_frame`] and
    /// the grid hold some interval. `z0` is the solid's lowest point; the layer count covers its top.
    pub fn new(grid: &DexelGrid, options: &SliceOptions) -> Result<LayerStack> {
        options.validate()?;
        let frame = *grid.frame();
        let n = options.rays_per_pixel() as usize;
        if !is_slice_frame(&frame, options) {
            return Err(Error::InvalidParameter(format!(
                "a slice stack needs a grid along +z at spacing pixel / antialias = {} with \
                 whole pixels (a frame from slice_frame)",
                options.ray_spacing()
            )));
        }
        let (width, height) = (frame.nu() / n, frame.nw() / n);
        if width * height > MAX_PIXELS {
            return Err(Error::ResourceLimit(format!(
                "{width} x {height} pixels exceed the limit of {MAX_PIXELS} per layer"
            )));
        }
        let (lo, hi) = (0..grid.rays())
            .into_par_iter()
            .filter_map(|r| {
                let ray = grid.ray(r);
                Some((*ray.first()?, *ray.last()?))
            })
            .reduce(|| (f32::INFINITY, f32::NEG_INFINITY), |a, b| (a.0.min(b.0), a.1.max(b.1)));
        if lo > hi {
            return Err(Error::InvalidParameter("nothing to slice: the solid is empty".into()));
        }
        let base = frame.origin()[2];
        // The depths are f32: their heights are given to that precision, not to f64 noise.
        let level = |d: f32| {
            let step = f64::from(f32::EPSILON) * f64::from(d.abs()).max(1.0);
            shortest_decimal(base + f64::from(d), step / 2.0)
        };
        let (z0, z_top) = (level(lo), level(hi));
        // The last slab holds the top `reach - (count - 1)` of a layer of solid at most: a
        // binary pixel is lit from half of it, a gray one from 1/510 (255 times it rounds to
        // 1). A last slab below that would be empty, and is left out.
        let reach = (z_top - z0) / options.layer_height;
        let mut count = reach.ceil().max(1.0);
        let least = if options.antialias.is_none() { 0.5 } else { 1.0 / 510.0 };
        if count > 1.0 && reach - (count - 1.0) < least {
            count -= 1.0;
        }
        if count > MAX_LAYERS as f64 {
            return Err(Error::ResourceLimit(format!(
                "{count} layers of height {} exceed the limit of {MAX_LAYERS}",
                options.layer_height
            )));
        }
        let mut stack = LayerStack {
            frame,
            options: *options,
            width,
            height,
            z0,
            z_top,
            layers: count as usize,
        };
        // A top part thinner than that, apart from the rest (a thin rim, a lid), can still
        // leave the last slabs dark: they are left out too, one at a time from the top.
        let quiet = Progress::new();
        while stack.layers > 1 {
            let last = stack.render(grid, stack.layers - 1, 1, &quiet)?;
            if last.iter().any(|l| l.pixels.iter().any(|&v| v > 0)) {
                break;
            }
            stack.layers -= 1;
        }
        Ok(stack)
    }

    /// The options the stack was made with.
    pub fn options(&self) -> &SliceOptions {
        &self.options
    }

    /// Image width in pixels (along `x`).
    pub fn width(&self) -> usize {
        self.width
    }

    /// Image height in pixels (along `y`).
    pub fn height(&self) -> usize {
        self.height
    }

    /// Number of layers.
    pub fn layers(&self) -> usize {
        self.layers
    }

    /// The bottom of layer 0: the solid's lowest point (to the precision of the depths, as
    /// [`shortest_decimal`] gives it).
    pub fn z0(&self) -> f64 {
        self.z0
    }

    /// The solid's highest point (inside the last layer, or less than a lit pixel's share of
    /// a layer above it).
    pub fn z_top(&self) -> f64 {
        self.z_top
    }

    /// The rectangle the images cover, `[[xmin, ymin], [xmax, ymax]]`: column 0 starts at
    /// `xmin`, row 0 at `ymax`.
    pub fn image_bounds(&self) -> [[f64; 2]; 2] {
        let o = self.frame.origin();
        let d = self.frame.delta();
        let (nu, nw) = (self.frame.nu() as f64, self.frame.nw() as f64);
        let tidy = |x: f64| shortest_decimal(x, 1e-9 * d);
        [[tidy(o[0]), tidy(o[1])], [tidy(o[0] + nu * d), tidy(o[1] + nw * d)]]
    }

    /// The slab `[bottom, top]` of layer `k`.
    pub fn slab(&self, k: usize) -> [f64; 2] {
        let h = self.options.layer_height;
        [self.z0 + k as f64 * h, self.z0 + (k + 1) as f64 * h]
    }

    /// How many layers are computed together: as many as fit a budget of 32 Mi pixels, at
    /// least 1 and at most 64.
    pub fn batch_len(&self) -> usize {
        (BATCH_PIXELS / (self.width * self.height).max(1)).clamp(1, MAX_BATCH)
    }

    /// Layers `first .. first + count` of `grid` (the grid the stack was made for, checked by
    /// its frame), bottom-up; advances `progress` by `count` and fails with
    /// [`Error::Cancelled`] when it is cancelled.
    pub fn render(
        &self,
        grid: &DexelGrid,
        first: usize,
        count: usize,
        progress: &Progress,
    ) -> Result<Vec<Layer>> {
        if *grid.frame() != self.frame {
            return Err(Error::FrameMismatch(
                "the grid is not the one the stack was made for".into(),
            ));
        }
        if first.checked_add(count).is_none_or(|end| end > self.layers) {
            return Err(Error::InvalidParameter(format!(
                "layers {first}..{} outside the {} of the stack",
                first.saturating_add(count),
                self.layers
            )));
        }
        progress.check()?;
        let (width, height) = (self.width, self.height);
        let rows: Vec<Vec<u8>> = (0..height)
            .into_par_iter()
            .map(|row| {
                if progress.is_cancelled() {
                    return Ok(Vec::new());
                }
                self.pixel_row(grid, height - 1 - row, first, count)
            })
            .collect::<Result<_>>()?;
        progress.advance(PHASE, count as u64)?;
        let mut layers: Vec<Layer> = (first..first + count)
            .map(|index| {
                let pixels = try_filled(width * height, 0, "a layer image")?;
                Ok(Layer { index, z: self.slab(index), pixels })
            })
            .collect::<Result<_>>()?;
        for (row, values) in rows.iter().enumerate() {
            for (k, layer) in layers.iter_mut().enumerate() {
                layer.pixels[row * width..(row + 1) * width]
                    .copy_from_slice(&values[k * width..(k + 1) * width]);
            }
        }
        Ok(layers)
    }

    /// Every layer of `grid` bottom-up, computed a batch at a time; starts the `slice` phase
    /// of `progress` with the layer count.
    pub fn iter<'a>(&'a self, grid: &'a DexelGrid, progress: &'a Progress) -> Layers<'a> {
        progress.start(PHASE, self.layers as u64);
        Layers { stack: self, grid, progress, next: 0, batch: VecDeque::new(), failed: false }
    }

    /// The values of pixel row `pb` (counted from the least `y`) in layers `first ..
    /// first + count`: `count` runs of `width` bytes ([`Error::OutOfMemory`] when they cannot
    /// be allocated).
    fn pixel_row(
        &self,
        grid: &DexelGrid,
        pb: usize,
        first: usize,
        count: usize,
    ) -> Result<Vec<u8>> {
        let n = self.options.rays_per_pixel() as usize;
        let (width, nu) = (self.width, self.frame.nu());
        let h = self.options.layer_height;
        // Depth of layer k's bottom: base + k h, one expression for every boundary.
        let base = self.z0 - self.frame.origin()[2];
        let bottom = |k: usize| base + k as f64 * h;
        let (lo, hi) = (bottom(first), bottom(first + count));
        let mut inside = try_filled(count * width, 0f64, "a pixel row of a batch of layers")?;
        for j in pb * n..(pb + 1) * n {
            for i in 0..nu {
                let ray = grid.ray(j * nu + i);
                let start = ray.partition_point(|&d| f64::from(d) <= lo) & !1;
                let col = i / n;
                for p in ray[start..].chunks_exact(2) {
                    let (a, b) = (f64::from(p[0]), f64::from(p[1]));
                    if a >= hi {
                        break;
                    }
                    let (ka, kb) = layer_span((a - base) / h, (b - base) / h);
                    let (ka, kb) = (ka.max(first), kb.min(first + count));
                    for k in ka..kb {
                        let overlap = b.min(bottom(k + 1)) - a.max(bottom(k));
                        if overlap > 0.0 {
                            inside[(k - first) * width + col] += overlap;
                        }
                    }
                }
            }
        }
        let binary = self.options.antialias.is_none();
        let full = h * (n * n) as f64;
        let mut values = Vec::new();
        try_reserve_exact(&mut values, inside.len(), "a pixel row of a batch of layers")?;
        values.extend(inside.iter().map(|&t| {
            if binary {
                if 2.0 * t >= h {
                    255
                } else {
                    0
                }
            } else {
                // Rounded half up; the cast saturates at 255.
                (255.0 * t / full + 0.5) as u8
            }
        }));
        Ok(values)
    }
}

/// The number with the fewest significant digits within `tolerance` of `x`: `0.3` for
/// `0.30000001192092896` within `1e-8`, so that lengths computed in `f32` or rounded by `f64`
/// arithmetic read as the decimals they stand for. `x` itself when nothing shorter is near.
pub fn shortest_decimal(x: f64, tolerance: f64) -> f64 {
    if !x.is_finite() || x == 0.0 {
        return x + 0.0;
    }
    (0..17)
        .filter_map(|digits| format!("{x:.digits$e}").parse::<f64>().ok())
        .find(|r| (r - x).abs() <= tolerance)
        .map_or(x, |r| r + 0.0)
}

/// The layers `ka .. kb` that the depths `x .. y` (in layer heights above `z0`) reach:
/// `floor(x)` and `ceil(y)`, without a call to the maths library (casts truncate, and
/// saturate negative values to 0).
fn layer_span(x: f64, y: f64) -> (usize, usize) {
    let ka = x as usize;
    let kb = y as usize;
    (ka, if (kb as f64) < y { kb + 1 } else { kb })
}

/// The layers of a stack in order, a batch at a time (see [`LayerStack::iter`]); after an
/// error (cancellation) it ends.
pub struct Layers<'a> {
    stack: &'a LayerStack,
    grid: &'a DexelGrid,
    progress: &'a Progress,
    next: usize,
    batch: VecDeque<Layer>,
    failed: bool,
}

impl Iterator for Layers<'_> {
    type Item = Result<Layer>;

    fn next(&mut self) -> Option<Result<Layer>> {
        if self.batch.is_empty() && !self.failed && self.next < self.stack.layers {
            let count = self.stack.batch_len().min(self.stack.layers - self.next);
            match self.stack.render(self.grid, self.next, count, self.progress) {
                Ok(layers) => {
                    self.batch.extend(layers);
                    self.next += count;
                }
                Err(e) => {
                    self.failed = true;
                    return Some(Err(e));
                }
            }
        }
        self.batch.pop_front().map(Ok)
    }

    fn size_hint(&self) -> (usize, Option<usize>) {
        let left = if self.failed { 0 } else { self.batch.len() + self.stack.layers - self.next };
        (left, Some(left))
    }
}

#[cfg(test)]
mod tests {
    use proptest::prelude::*;

    use super::*;
    use crate::grid::stats::GridStats;
    use crate::mesh::primitives::{cuboid, merge};
    use crate::mesh::Mesh;
    use crate::sample::dexelize_mesh::{dexelize, DexelizeOptions};

    fn options(layer_height: f64, pixel: f64, antialias: Option<u32>) -> SliceOptions {
        SliceOptions { layer_height, pixel, antialias }
    }

    fn grid_of(buffer: crate::mesh::MeshBuffer, options: &SliceOptions) -> DexelGrid {
        let mesh = Mesh::new(buffer).unwrap();
        let frame = slice_frame(&mesh.bbox(), options).unwrap();
        dexelize(&mesh, &frame, &DexelizeOptions::default(), &Progress::new()).unwrap().grid
    }

    fn all_layers(stack: &LayerStack, grid: &DexelGrid) -> Vec<Layer> {
        stack.iter(grid, &Progress::new()).collect::<Result<_>>().unwrap()
    }

    /// Pixel centres `x0 + (k + 1/2) p` inside `[lo, hi]`.
    fn centres_inside(x0: f64, p: f64, count: usize, lo: f64, hi: f64) -> usize {
        (0..count).filter(|&k| (lo..=hi).contains(&(x0 + (k as f64 + 0.5) * p))).count()
    }

    #[test]
    fn binary_layers_of_an_off_grid_box_are_its_pixel_centres() {
        let (lo, hi) = ([0.13, -0.21, 0.05], [0.87, 0.64, 0.95]);
        let o = options(0.1, 0.1, None);
        let grid = grid_of(cuboid(lo, hi), &o);
        let stack = LayerStack::new(&grid, &o).unwrap();
        assert_eq!(stack.layers(), 9);
        assert!((stack.z0() - 0.05).abs() < 1e-6 && (stack.z_top() - 0.95).abs() < 1e-6);
        // One empty pixel around the box, on multiples of the pixel.
        let [[x0, y0], [x1, y1]] = stack.image_bounds();
        assert!(x0.abs() < 1e-12 && (y0 + 0.4).abs() < 1e-12, "{x0} {y0}");
        assert_eq!((stack.width(), stack.height()), (10, 12));
        assert!((x1 - 1.0).abs() < 1e-12 && (y1 - 0.8).abs() < 1e-12);
        let cols = centres_inside(x0, 0.1, stack.width(), lo[0], hi[0]);
        let rows = centres_inside(y0, 0.1, stack.height(), lo[1], hi[1]);
        let layers = all_layers(&stack, &grid);
        assert_eq!(layers.len(), 9);
        for (k, layer) in layers.iter().enumerate() {
            assert_eq!(layer.index, k);
            assert!((layer.z[0] - (0.05 + 0.1 * k as f64)).abs() < 1e-6);
            assert!(layer.pixels.iter().all(|&v| v == 0 || v == 255));
            let lit = layer.pixels.iter().filter(|&&v| v == 255).count();
            assert_eq!(lit, cols * rows, "layer {k}");
        }
        // Row 0 is the top (greatest y): the box's y range [-0.21, 0.64] holds the centres of
        // rows 2 to 9 of the 12 rows covering [-0.4, 0.8] from the top.
        let first = &layers[0].pixels;
        let lit_rows: Vec<usize> =
            (0..12).filter(|&r| first[r * 10..(r + 1) * 10].contains(&255)).collect();
        assert_eq!(lit_rows, (2..10).collect::<Vec<_>>());
    }

    #[test]
    fn no_last_layer_is_empty_and_heights_are_the_decimals() {
        // 0.9 high at layers of 0.4: the third slab would hold 0.1 of solid, a quarter of a
        // layer: no binary pixel lights, so there is none; gray pixels light from 1/510.
        let (lo, hi) = ([0.13, 0.21, 0.3], [1.07, 0.64, 1.2]);
        let binary = options(0.4, 0.1, None);
        let grid = grid_of(cuboid(lo, hi), &binary);
        let stack = LayerStack::new(&grid, &binary).unwrap();
        assert_eq!(stack.layers(), 2);
        assert_eq!((stack.z0(), stack.z_top()), (0.3, 1.2));
        let layers = all_layers(&stack, &grid);
        assert!(layers.iter().all(|l| l.pixels.contains(&255)));
        let gray = options(0.4, 0.1, Some(1));
        let stack = LayerStack::new(&grid_of(cuboid(lo, hi), &gray), &gray).unwrap();
        assert_eq!(stack.layers(), 3);
        let [[x0, y0], [x1, y1]] = stack.image_bounds();
        assert_eq!([x0, y0, x1, y1], [0.0, 0.1, 1.2, 0.8]);
    }

    #[test]
    fn shortest_decimals_stay_within_their_tolerance() {
        assert_eq!(shortest_decimal(f64::from(0.3f32), 2e-8), 0.3);
        assert_eq!(shortest_decimal(f64::from(0.3f32), 1e-8), 0.30000001);
        assert_eq!(shortest_decimal(0.1 + 0.2, 1e-12), 0.3);
        assert_eq!(shortest_decimal(-30.98146438896656, 1e-9), -30.981464389);
        assert_eq!(shortest_decimal(-0.0, 1.0), 0.0);
        assert!(shortest_decimal(-0.0, 1.0).is_sign_positive());
        assert_eq!(shortest_decimal(1.0 / 3.0, 0.0), 1.0 / 3.0);
    }

    #[test]
    fn gray_layers_hold_area_times_depth_coverage() {
        // A box of 0.25 x 0.5 pixels laterally, from z = 0 to 0.3: with 4 x 4 rays per pixel of
        // side 1 and layers of 0.2, the first layer is fully covered in depth, the second
        // half: 2 x 2 of 16 rays inside gives 1/8 and 1/16 of full coverage.
        let o = options(0.2, 1.0, Some(4));
        let grid = grid_of(cuboid([0.0, 0.0, 0.0], [0.5, 0.5, 0.3]), &o);
        let stack = LayerStack::new(&grid, &o).unwrap();
        assert_eq!(stack.layers(), 2);
        let layers = all_layers(&stack, &grid);
        let max: Vec<u8> = layers.iter().map(|l| *l.pixels.iter().max().unwrap()).collect();
        assert_eq!(max, vec![(255.0f64 / 4.0).round() as u8, (255.0f64 / 8.0).round() as u8]);
        assert!(layers.iter().all(|l| l.pixels.iter().filter(|&&v| v > 0).count() == 1));
    }

    #[test]
    fn render_checks_the_grid_range_and_cancellation() {
        let o = options(0.1, 0.1, None);
        let grid = grid_of(cuboid([0.0; 3], [1.0; 3]), &o);
        let stack = LayerStack::new(&grid, &o).unwrap();
        let p = Progress::new();
        assert_eq!(stack.render(&grid, 3, 4, &p).unwrap().len(), 4);
        assert!(matches!(stack.render(&grid, 8, 3, &p), Err(Error::InvalidParameter(_))));
        let other = grid_of(cuboid([0.0; 3], [2.0; 3]), &o);
        assert!(matches!(stack.render(&other, 0, 1, &p), Err(Error::FrameMismatch(_))));
        p.cancel();
        assert_eq!(stack.render(&grid, 0, 1, &p), Err(Error::Cancelled));
        let mut it = stack.iter(&grid, &p);
        assert_eq!(it.next(), Some(Err(Error::Cancelled)));
        assert_eq!(it.next(), None);
    }

    #[test]
    fn rejects_bad_options_and_grids() {
        let good = options(0.1, 0.1, None);
        for bad in [
            options(0.0, 0.1, None),
            options(0.1, -1.0, None),
            options(f64::NAN, 0.1, None),
            options(0.1, 0.1, Some(0)),
            options(0.1, 0.1, Some(MAX_ANTIALIAS + 1)),
        ] {
            assert!(matches!(bad.validate(), Err(Error::InvalidParameter(_))), "{bad:?}");
        }
        let mesh = Mesh::new(cuboid([0.0; 3], [1.0; 3])).unwrap();
        let along_x = Frame::axis_covering(&mesh.bbox(), Axis::X, 0.1, 0.0).unwrap();
        let g = dexelize(&mesh, &along_x, &DexelizeOptions::default(), &Progress::new()).unwrap();
        assert!(matches!(LayerStack::new(&g.grid, &good), Err(Error::InvalidParameter(_))));
        let frame = slice_frame(&mesh.bbox(), &good).unwrap();
        assert!(is_slice_frame(&frame, &good) && !is_slice_frame(&along_x, &good));
        assert!(!is_slice_frame(&frame, &options(0.1, 0.1, Some(2))));
        let empty = DexelGrid::empty(frame, [0.0, 1.0]);
        let err = LayerStack::new(&empty, &good).unwrap_err();
        assert_eq!(err.to_string(), "invalid parameter: nothing to slice: the solid is empty");
        let grid = grid_of(cuboid([0.0; 3], [1.0; 3]), &good);
        // The grid is at spacing 0.1: not the one for 2 x 2 rays per pixel of 0.1.
        assert!(LayerStack::new(&grid, &options(0.1, 0.1, Some(2))).is_err());
        assert!(matches!(
            LayerStack::new(&grid, &options(1e-7, 0.1, None)),
            Err(Error::ResourceLimit(_))
        ));
        assert!(matches!(
            slice_frame(&mesh.bbox(), &options(0.1, 1e-5, None)),
            Err(Error::ResourceLimit(_))
        ));
    }

    /// Regression: a lid thinner than half a layer above a gap left the last layer dark.
    #[test]
    fn a_thin_top_apart_from_the_rest_leaves_no_dark_last_layer() {
        let lid = cuboid([0.0, 0.0, 2.278], [0.2, 0.2, 2.328]);
        let o = options(0.33, 0.1, None);
        let grid = grid_of(merge(&[cuboid([0.0; 3], [0.2, 0.2, 1.0]), lid]), &o);
        let stack = LayerStack::new(&grid, &o).unwrap();
        let layers: Vec<Layer> = stack.iter(&grid, &Progress::new()).map(Result::unwrap).collect();
        assert!(layers.last().unwrap().pixels.iter().any(|&v| v > 0));
        assert!(stack.layers() < ((stack.z_top() - stack.z0()) / 0.33).ceil() as usize);
    }

    fn boxes() -> impl Strategy<Value = Vec<([f64; 3], [f64; 3])>> {
        let corner = || (0.0..4.0f64, 0.0..4.0f64, 0.0..3.0f64);
        let size = || (0.2..2.0f64, 0.2..2.0f64, 0.05..2.0f64);
        prop::collection::vec((corner(), size()), 1..5).prop_map(|v| {
            v.into_iter().map(|((x, y, z), (a, b, c))| ([x, y, z], [x + a, y + b, z + c])).collect()
        })
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(24))]

        /// Summing the layers gives the dexel volume: exactly up to the 8-bit rounding for gray
        /// layers, within half a layer per interval end for binary ones.
        #[test]
        fn layers_sum_to_the_dexel_volume(
            parts in boxes(),
            h in 0.05..0.4f64,
            n in prop::option::of(1..4u32),
        ) {
            let buffers: Vec<_> = parts.iter().map(|(lo, hi)| cuboid(*lo, *hi)).collect();
            let o = options(h, 0.1, n);
            let grid = grid_of(merge(&buffers), &o);
            let stack = LayerStack::new(&grid, &o).unwrap();
            let stats = GridStats::of(&grid);
            let last = stack.slab(stack.layers() - 1);
            prop_assert!(last[0] < stack.z_top());
            let cell = o.pixel * o.pixel * h;
            let (mut sum, mut partial, mut lit) = (0.0, 0usize, false);
            for layer in stack.iter(&grid, &Progress::new()) {
                let layer = layer.unwrap();
                let any = layer.pixels.iter().any(|&v| v > 0);
                lit |= any;
                // Dark only when every layer is (a solid thinner than `least` everywhere).
                if layer.index + 1 == stack.layers() {
                    prop_assert!(any || !lit, "empty last layer");
                }
                sum += layer.pixels.iter().map(|&v| f64::from(v)).sum::<f64>() / 255.0 * cell;
                partial += layer.pixels.iter().filter(|&&v| v > 0 && v < 255).count();
            }
            let bound = match n {
                None => h / 2.0 * stats.fragments as f64 * o.pixel * o.pixel,
                Some(_) => partial as f64 * cell / 510.0,
            };
            prop_assert!((sum - stats.volume).abs() <= bound + 1e-9,
                "sum {} volume {} bound {}", sum, stats.volume, bound);
        }
    }
}
