//! Orthographic cameras: named views, the screen basis, and the fit of a picture to the
//! projected bounds of a solid.
//!
//! A [`View`] is a unit vector `toward` pointing from the solid to the viewer and a
//! right-handed screen basis `(right, up, toward)`. Screen "up" is the projection of `+z`,
//! except for views along `±z` (within a millionth), where it is `+y`. Screen coordinates of
//! a point `p` are `(p . right, p . up, p . toward)`: larger `toward` is nearer the viewer.
//!
//! A [`Camera`] places a picture of `width x height` pixels of side `pixel` on the screen
//! plane, centred on a screen point. Each pixel holds `supersample x supersample` samples;
//! sample `(i, j)` (column `i` from the left, row `j` from the top) sits at the centre of its
//! sub-square. [`Camera::frame`] is the [`Frame`] with one ray per sample, along `-toward`,
//! with `u = right` and `w = -up`, so ray `(i, j)` is sample `(i, j)` and its depth grows
//! away from the viewer from the plane [`Camera::near`].

use crate::error::{Error, Result};
use crate::geometry::{cross, dot, norm, Vec3};
use crate::grid::dexel_grid::DexelGrid;
use crate::grid::frame::{Axis, Frame};
use crate::mesh::Mesh;

use rayon::prelude::*;

/// The most samples a picture may have (`width * height * supersample^2`): 2^25, so that the
/// per-sample buffers of a picture stay under a gigabyte.
pub const MAX_SAMPLES: usize = 1 << 25;

/// A viewing direction and its screen basis; see the module documentation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct View {
    right: Vec3,
    up: Vec3,
    toward: Vec3,
}

/// The names [`View::named`] knows.
pub const VIEW_NAMES: [&str; 7] = ["iso", "front", "back", "left", "right", "top", "bottom"];

impl View {
    /// The view from the direction `toward` (from the solid to the viewer; any non-zero
    /// finite vector).
    pub fn from_direction(toward: Vec3) -> Result<View> {
        let n = norm(toward);
        if !(n.is_finite() && n > 0.0) {
            return Err(Error::InvalidParameter(format!(
                "view direction {toward:?} must be finite and non-zero"
            )));
        }
        let d = toward.map(|c| c / n);
        let hint = if d[2].abs() > 1.0 - 1e-6 { [0.0, 1.0, 0.0] } else { [0.0, 0.0, 1.0] };
        let r = cross(hint, d);
        let right = r.map(|c| c / norm(r));
        let up = cross(d, right);
        Ok(View { right, up, toward: d })
    }

    /// A named view: `iso` (from the front-right-top corner `(1, -1, 1)`), `front` (from
    /// `-y`), `back` (`+y`), `left` (`-x`), `right` (`+x`), `top` (`+z`, screen up `+y`),
    /// `bottom` (`-z`, screen up `+y`). `None` for other names.
    pub fn named(name: &str) -> Option<View> {
        let d = match name {
            "iso" => [1.0, -1.0, 1.0],
            "front" => [0.0, -1.0, 0.0],
            "back" => [0.0, 1.0, 0.0],
            "left" => [-1.0, 0.0, 0.0],
            "right" => [1.0, 0.0, 0.0],
            "top" => [0.0, 0.0, 1.0],
            "bottom" => [0.0, 0.0, -1.0],
            _ => return None,
        };
        View::from_direction(d).ok()
    }

    /// This view turned about `+z` by `degrees` (counter-clockwise seen from above): the
    /// views of a turntable.
    pub fn turned(&self, degrees: f64) -> View {
        let (s, c) = degrees.to_radians().sin_cos();
        let d = self.toward;
        let turned = [c * d[0] - s * d[1], s * d[0] + c * d[1], d[2]];
        View::from_direction(turned).unwrap_or(*self)
    }

    /// This view of a model whose up axis is `up`: the view as if the model were first
    /// turned so that `up` points along `+z` (`y` up: `+y` to `+z` and `+z` to `-y`, so the
    /// front of a y-up model, `+z`, faces the `front` view; `x` up: `+x` to `+z`, `+y` to
    /// `+x`). `Axis::Z` leaves the view as it is.
    pub fn with_up(&self, up: Axis) -> View {
        // The screen vectors in model coordinates: the inverse of the turn applied to them.
        let back = |v: Vec3| match up {
            Axis::X => [v[2], v[0], v[1]],
            Axis::Y => [v[0], v[2], -v[1]],
            Axis::Z => v,
        };
        View { right: back(self.right), up: back(self.up), toward: back(self.toward) }
    }

    /// Screen right.
    pub fn right(&self) -> Vec3 {
        self.right
    }

    /// Screen up.
    pub fn up(&self) -> Vec3 {
        self.up
    }

    /// From the solid to the viewer.
    pub fn toward(&self) -> Vec3 {
        self.toward
    }

    /// Screen coordinates `(right, up, toward)` of a point (or of a vector).
    pub fn project(&self, p: Vec3) -> Vec3 {
        [dot(p, self.right), dot(p, self.up), dot(p, self.toward)]
    }
}

/// A box in screen coordinates: `min` and `max` of `(right, up, toward)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScreenBox {
    /// Smallest screen coordinates.
    pub min: Vec3,
    /// Largest screen coordinates.
    pub max: Vec3,
}

impl ScreenBox {
    /// The empty box.
    pub fn empty() -> ScreenBox {
        ScreenBox { min: [f64::INFINITY; 3], max: [f64::NEG_INFINITY; 3] }
    }

    /// Whether nothing was added.
    pub fn is_empty(&self) -> bool {
        (0..3).any(|k| self.min[k] > self.max[k])
    }

    /// The smallest box holding both.
    pub fn union(&self, o: &ScreenBox) -> ScreenBox {
        ScreenBox {
            min: std::array::from_fn(|k| self.min[k].min(o.min[k])),
            max: std::array::from_fn(|k| self.max[k].max(o.max[k])),
        }
    }

    /// The screen box of a mesh's vertices (exact: the projection of a triangle lies in the
    /// hull of its corners' projections).
    pub fn of_mesh(mesh: &Mesh, view: &View) -> ScreenBox {
        mesh.vertices()
            .par_iter()
            .fold(ScreenBox::empty, |b, &p| {
                let q = view.project(p);
                b.union(&ScreenBox { min: q, max: q })
            })
            .reduce(ScreenBox::empty, |a, b| a.union(&b))
    }

    /// The screen box of the dexel volume `P(grid)`: per ray, the extremes of the box
    /// `cell x [first, last]`, each screen coordinate being linear in the cell position and
    /// the depth (exact, unlike the projection of the world bounding box).
    pub fn of_grid(grid: &DexelGrid, view: &View) -> ScreenBox {
        let f = grid.frame();
        let (nu, delta) = (f.nu(), f.delta());
        let axes = [view.right, view.up, view.toward];
        let coef = axes.map(|e| {
            [
                dot(f.origin(), e),
                delta * dot(f.u(), e),
                delta * dot(f.w(), e),
                dot(f.direction(), e),
            ]
        });
        (0..grid.rays())
            .into_par_iter()
            .fold(ScreenBox::empty, |mut b, r| {
                let ray = grid.ray(r);
                if let (Some(&near), Some(&far)) = (ray.first(), ray.last()) {
                    let (i, j) = ((r % nu) as f64, (r / nu) as f64);
                    let (near, far) = (f64::from(near), f64::from(far));
                    for (k, [o, cu, cw, cv]) in coef.iter().enumerate() {
                        let base = o + i * cu + j * cw;
                        let lo = base + cu.min(0.0) + cw.min(0.0) + (near * cv).min(far * cv);
                        let hi = base + cu.max(0.0) + cw.max(0.0) + (near * cv).max(far * cv);
                        b.min[k] = b.min[k].min(lo);
                        b.max[k] = b.max[k].max(hi);
                    }
                }
                b
            })
            .reduce(ScreenBox::empty, |a, b| a.union(&b))
    }
}

/// An orthographic camera; see the module documentation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Camera {
    view: View,
    centre: [f64; 2],
    pixel: f64,
    width: usize,
    height: usize,
    supersample: usize,
    near: f64,
}

impl Camera {
    /// A camera of `width x height` pixels of side `pixel`, centred on the screen point
    /// `centre` (right, up), `supersample^2` samples per pixel, with depth 0 on the screen
    /// plane `toward = near`.
    ///
    /// Fails on a size or supersampling of zero, a pixel that is not positive and finite,
    /// and with [`Error::ResourceLimit`] beyond [`MAX_SAMPLES`] samples.
    pub fn new(
        view: View,
        centre: [f64; 2],
        pixel: f64,
        (width, height): (usize, usize),
        supersample: usize,
        near: f64,
    ) -> Result<Camera> {
        if width == 0 || height == 0 || supersample == 0 {
            return Err(Error::InvalidParameter(format!(
                "picture size {width}x{height} with {supersample}x{supersample} samples per \
                 pixel has no sample"
            )));
        }
        if !(pixel > 0.0 && pixel.is_finite()) {
            return Err(Error::InvalidParameter(format!(
                "pixel size {pixel} must be positive and finite"
            )));
        }
        if !(centre.iter().all(|c| c.is_finite()) && near.is_finite()) {
            return Err(Error::InvalidParameter("camera position must be finite".into()));
        }
        let samples = (width as u128) * (height as u128) * (supersample as u128).pow(2);
        if samples > MAX_SAMPLES as u128 {
            return Err(Error::ResourceLimit(format!(
                "a {width}x{height} picture with {supersample}x{supersample} samples per pixel \
                 needs {samples} samples, more than the limit of {MAX_SAMPLES}"
            )));
        }
        Ok(Camera { view, centre, pixel, width, height, supersample, near })
    }

    /// The pixel side at which the screen box `b` fits `width x height` pixels with a
    /// border of `margin` (a fraction of the picture's size, on each side): the larger of
    /// the two axes' requirements. A box of no extent (a point) fits at any pixel size;
    /// 1 is returned then.
    pub fn fitting_pixel(b: &ScreenBox, (width, height): (usize, usize), margin: f64) -> f64 {
        let usable = |n: usize| (n as f64 * (1.0 - 2.0 * margin)).max(1.0);
        let px = (b.max[0] - b.min[0]) / usable(width);
        let py = (b.max[1] - b.min[1]) / usable(height);
        let p = px.max(py);
        if p > 0.0 && p.is_finite() {
            p
        } else {
            1.0
        }
    }

    /// The camera of `view` centred on the screen box `b`, at pixel side `pixel`, with depth
    /// 0 one pixel in front of the box.
    pub fn centred(
        view: View,
        b: &ScreenBox,
        pixel: f64,
        size: (usize, usize),
        supersample: usize,
    ) -> Result<Camera> {
        if b.is_empty() {
            return Err(Error::InvalidParameter("nothing to render: the solid is empty".into()));
        }
        let centre = [0.5 * (b.min[0] + b.max[0]), 0.5 * (b.min[1] + b.max[1])];
        Camera::new(view, centre, pixel, size, supersample, b.max[2] + pixel)
    }

    /// The same camera with `supersample^2` samples per pixel; fails as [`Camera::new`].
    pub fn with_supersample(&self, supersample: usize) -> Result<Camera> {
        let c = self;
        Camera::new(c.view, c.centre, c.pixel, (c.width, c.height), supersample, c.near)
    }

    /// The view.
    pub fn view(&self) -> &View {
        &self.view
    }

    /// Pixel side, in model units.
    pub fn pixel(&self) -> f64 {
        self.pixel
    }

    /// Picture width in pixels.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Picture height in pixels.
    pub fn height(&self) -> usize {
        self.height
    }

    /// Samples per pixel along each axis.
    pub fn supersample(&self) -> usize {
        self.supersample
    }

    /// Sample spacing: `pixel / supersample`.
    pub fn sample_spacing(&self) -> f64 {
        self.pixel / self.supersample as f64
    }

    /// Samples along a row, `width * supersample`.
    pub fn samples_wide(&self) -> usize {
        self.width * self.supersample
    }

    /// Sample rows, `height * supersample`.
    pub fn samples_high(&self) -> usize {
        self.height * self.supersample
    }

    /// The screen coordinate `toward` of depth 0.
    pub fn near(&self) -> f64 {
        self.near
    }

    /// Screen `(right, up)` of the top-left corner of the picture.
    pub fn top_left(&self) -> [f64; 2] {
        [
            self.centre[0] - 0.5 * self.width as f64 * self.pixel,
            self.centre[1] + 0.5 * self.height as f64 * self.pixel,
        ]
    }

    /// Sample coordinates `(x, y, depth)` of a world point: sample `(i, j)` has its centre
    /// at `(i, j)`; depth is measured from the plane [`Camera::near`] away from the viewer.
    pub fn to_sample(&self, p: Vec3) -> Vec3 {
        let q = self.view.project(p);
        let [x0, y0] = self.top_left();
        let s = self.sample_spacing();
        [(q[0] - x0) / s - 0.5, (y0 - q[1]) / s - 0.5, self.near - q[2]]
    }

    /// The frame with one ray per sample (see the module documentation).
    pub fn frame(&self) -> Result<Frame> {
        let v = &self.view;
        let [x0, y0] = self.top_left();
        let origin = [0, 1, 2].map(|k| x0 * v.right[k] + y0 * v.up[k] + self.near * v.toward[k]);
        Frame::new(
            v.toward.map(|c| -c),
            v.right,
            v.up.map(|c| -c),
            origin,
            self.sample_spacing(),
            self.samples_wide(),
            self.samples_high(),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::primitives::cuboid;

    #[test]
    fn named_views_have_right_handed_bases_with_z_up() {
        for name in VIEW_NAMES {
            let v = View::named(name).unwrap();
            let c = cross(v.right(), v.up());
            assert!(c.iter().zip(v.toward()).all(|(a, b)| (a - b).abs() < 1e-12), "{name}");
            if name != "top" && name != "bottom" {
                assert!(v.up()[2] > 0.5, "{name}: up {:?}", v.up());
            }
        }
        assert_eq!(View::named("front").unwrap().right(), [1.0, 0.0, 0.0]);
        assert_eq!(View::named("top").unwrap().up(), [0.0, 1.0, 0.0]);
        assert_eq!(View::named("top").unwrap().right(), [1.0, 0.0, 0.0]);
        assert!(View::named("sideways").is_none());
        assert!(View::from_direction([0.0; 3]).is_err());
        assert!(View::from_direction([f64::NAN, 0.0, 1.0]).is_err());
    }

    #[test]
    fn a_y_up_model_shows_its_front_and_top() {
        let front = View::named("front").unwrap().with_up(Axis::Y);
        assert_eq!(
            (front.toward(), front.up(), front.right()),
            ([0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0])
        );
        let top = View::named("top").unwrap().with_up(Axis::Y);
        assert_eq!(top.toward(), [0.0, 1.0, 0.0]);
        let x_up = View::named("front").unwrap().with_up(Axis::X);
        assert_eq!((x_up.up(), x_up.right()), ([1.0, 0.0, 0.0], [0.0, 1.0, 0.0]));
        let iso = View::named("iso").unwrap();
        assert_eq!(iso.with_up(Axis::Z), iso);
    }

    #[test]
    fn turning_a_quarter_maps_front_to_right() {
        let v = View::named("front").unwrap().turned(90.0);
        let r = View::named("right").unwrap();
        for k in 0..3 {
            assert!((v.toward()[k] - r.toward()[k]).abs() < 1e-12);
        }
    }

    #[test]
    fn frame_rays_are_the_samples() {
        let view = View::named("iso").unwrap();
        let cam = Camera::new(view, [0.3, -0.2], 0.1, (4, 3), 2, 5.0).unwrap();
        let f = cam.frame().unwrap();
        assert_eq!((f.nu(), f.nw()), (8, 6));
        for (i, j, t) in [(0, 0, 0.0), (7, 5, 1.5), (3, 2, 0.25)] {
            let s = cam.to_sample(f.point(i, j, t));
            assert!((s[0] - i as f64).abs() < 1e-9 && (s[1] - j as f64).abs() < 1e-9, "{s:?}");
            assert!((s[2] - t).abs() < 1e-9);
        }
    }

    #[test]
    fn grid_and_mesh_screen_boxes_agree_for_a_lattice_box() {
        let m = Mesh::new(cuboid([0.0, 0.0, 0.0], [1.0, 2.0, 0.5])).unwrap();
        let f = Frame::axis_covering(&m.bbox(), crate::Axis::Z, 0.25, 0.0).unwrap();
        let g = crate::dexelize(&m, &f, &Default::default(), &Default::default()).unwrap().grid;
        for name in VIEW_NAMES {
            let v = View::named(name).unwrap();
            let (a, b) = (ScreenBox::of_mesh(&m, &v), ScreenBox::of_grid(&g, &v));
            for k in 0..3 {
                assert!((a.min[k] - b.min[k]).abs() < 1e-6, "{name} {a:?} {b:?}");
                assert!((a.max[k] - b.max[k]).abs() < 1e-6, "{name} {a:?} {b:?}");
            }
        }
    }

    #[test]
    fn limits_and_bad_sizes_are_errors() {
        let v = View::named("top").unwrap();
        assert!(Camera::new(v, [0.0; 2], 1.0, (0, 5), 2, 0.0).is_err());
        assert!(Camera::new(v, [0.0; 2], 0.0, (5, 5), 2, 0.0).is_err());
        assert!(matches!(
            Camera::new(v, [0.0; 2], 1.0, (100_000, 100_000), 2, 0.0),
            Err(Error::ResourceLimit(_))
        ));
        let b = ScreenBox { min: [0.0, 0.0, 0.0], max: [2.0, 1.0, 0.0] };
        assert!((Camera::fitting_pixel(&b, (100, 100), 0.0) - 0.02).abs() < 1e-15);
    }
}
