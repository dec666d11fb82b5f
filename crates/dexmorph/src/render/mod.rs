//! Shaded orthographic pictures of meshes and dexel grids, without a GPU.
//!
//! A mesh is rasterized (`rasterize_mesh`); a grid is dexelized along the camera
//! ([`mod@crate::render::camera_dexelization`]). Either way the visible surface is shaded and
//! anti-aliased ([`mod@crate::render::shade`]) into a [`Picture`] with a transparent background.
//! [`cameras_at_one_scale`] fits several solids or views into pictures of one size at one
//! pixel size, for turntables and side-by-side comparisons.

pub(crate) mod bitmap_font;
pub mod camera;
pub mod camera_dexelization;
pub mod depth_map;
pub mod picture;
pub(crate) mod rasterize_mesh;
pub mod shade;

use crate::error::{Error, Result};
use crate::progress::Progress;
use crate::render::camera::{Camera, ScreenBox, View};
use crate::render::camera_dexelization::camera_dexelization;
use crate::render::picture::Picture;
use crate::render::rasterize_mesh::rasterize_mesh;
use crate::render::shade::{shade, Material, Surface};
use crate::solid::Solid;

/// The border left around a solid, as a fraction of the picture's width and height.
pub const MARGIN: f64 = 0.04;

/// The screen box of a solid in a view.
pub fn screen_box(solid: &Solid, view: &View) -> ScreenBox {
    match solid {
        Solid::Mesh(m) => ScreenBox::of_mesh(m, view),
        Solid::Grid(g) => ScreenBox::of_grid(g, view),
        Solid::Implicit(_) | Solid::Voxels(_) | Solid::Scene(..) => {
            let b = solid.bbox();
            b.corners().iter().fold(ScreenBox::empty(), |s, &p| {
                let q = view.project(p);
                s.union(&ScreenBox { min: q, max: q })
            })
        }
    }
}

/// The visible surface of a solid seen by `camera`.
///
/// Fails with [`Error::Cancelled`] when `progress` is cancelled, and for an implicit, voxel or
/// scene solid, which is seen through its grid: sample it first ([`Solid::sample`]).
pub fn visible_surface(solid: &Solid, camera: &Camera, progress: &Progress) -> Result<Surface> {
    match solid {
        Solid::Mesh(m) => rasterize_mesh(m, camera, progress),
        Solid::Grid(g) => camera_dexelization(g, camera, progress),
        Solid::Implicit(_) | Solid::Voxels(_) | Solid::Scene(..) => Err(Error::InvalidParameter(
            "an implicit, voxel or scene solid is rendered from its grid: sample it first".into(),
        )),
    }
}

/// The shaded picture of a solid seen by `camera`, in `material`.
///
/// Fails with [`Error::Cancelled`] when `progress` is cancelled.
pub fn render(
    solid: &Solid,
    camera: &Camera,
    material: &Material,
    progress: &Progress,
) -> Result<Picture> {
    let surface = visible_surface(solid, camera, progress)?;
    Ok(shade(&surface, camera, material))
}

/// One camera per `(screen box, view)`, all of `size` pixels with `supersample^2` samples
/// per pixel and one pixel size, the smallest at which every box fits with a border of
/// [`MARGIN`]; each camera is centred on its box.
///
/// Fails on an empty box or an empty list, and as [`Camera::new`] does.
pub fn cameras_at_one_scale(
    items: &[(ScreenBox, View)],
    size: (usize, usize),
    supersample: usize,
) -> Result<Vec<Camera>> {
    if items.is_empty() || items.iter().any(|(b, _)| b.is_empty()) {
        return Err(Error::InvalidParameter("nothing to render: the solid is empty".into()));
    }
    let pixel =
        items.iter().map(|(b, _)| Camera::fitting_pixel(b, size, MARGIN)).fold(0.0, f64::max);
    items.iter().map(|(b, v)| Camera::centred(*v, b, pixel, size, supersample)).collect()
}

/// The `n` views of a turntable: `base` turned about `+z` by `360 k / n` degrees.
pub fn turntable_views(base: &View, n: usize) -> Vec<View> {
    (0..n).map(|k| base.turned(360.0 * k as f64 / n as f64)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::frame::{Axis, Frame};
    use crate::mesh::primitives::{cuboid, icosphere};
    use crate::mesh::Mesh;
    use crate::{dexelize, DexelGrid};

    /// The area of the convex hull of 2D points (monotone chain), an independent measure of
    /// a convex mesh's silhouette.
    fn hull_area(mut p: Vec<[f64; 2]>) -> f64 {
        p.sort_by(|a, b| a.partial_cmp(b).unwrap());
        let turn = |o: [f64; 2], a: [f64; 2], b: [f64; 2]| {
            (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
        };
        let mut hull: Vec<[f64; 2]> = Vec::new();
        for pass in 0..2 {
            let start = hull.len();
            let pts: Vec<[f64; 2]> =
                if pass == 0 { p.clone() } else { p.iter().rev().copied().collect() };
            for q in pts {
                while hull.len() >= start + 2
                    && turn(hull[hull.len() - 2], hull[hull.len() - 1], q) <= 0.0
                {
                    hull.pop();
                }
                hull.push(q);
            }
            hull.pop();
        }
        let n = hull.len();
        0.5 * (0..n).map(|k| turn([0.0, 0.0], hull[k], hull[(k + 1) % n])).sum::<f64>()
    }

    fn silhouette_area(solid: &Solid, view: &View, size: usize) -> f64 {
        let b = screen_box(solid, view);
        let cam = &cameras_at_one_scale(&[(b, *view)], (size, size), 2).unwrap()[0];
        let p = render(solid, cam, &Material::default(), &Progress::new()).unwrap();
        p.coverage() * cam.pixel() * cam.pixel()
    }

    #[test]
    fn a_convex_mesh_silhouette_has_its_projected_area() {
        let m = Mesh::new(icosphere([0.3, -0.2, 0.1], 1.0, 3)).unwrap();
        for d in [[1.0, -1.0, 1.0], [0.0, -1.0, 0.0], [0.3, 0.8, -0.5]] {
            let v = View::from_direction(d).unwrap();
            let exact = hull_area(
                m.vertices().iter().map(|&p| v.project(p)).map(|q| [q[0], q[1]]).collect(),
            );
            let area = silhouette_area(&Solid::Mesh(&m), &v, 200);
            assert!((area / exact - 1.0).abs() < 2e-3, "{d:?}: {area} vs {exact}");
        }
    }

    #[test]
    fn a_grid_silhouette_has_the_projected_area_of_its_boxes() {
        // An axis box on the lattice: P(R) is the box itself; its projection along (a, b, c)
        // has area |a| yz + |b| zx + |c| xy over the norm.
        let e = [1.0, 0.75, 0.5];
        let m = Mesh::new(cuboid([0.0; 3], e)).unwrap();
        let f = Frame::axis_covering(&m.bbox(), Axis::Z, 0.25, 0.0).unwrap();
        let g: DexelGrid = dexelize(&m, &f, &Default::default(), &Progress::new()).unwrap().grid;
        for d in [[1.0, -1.0, 1.0], [0.2, -0.9, 0.4], [0.0, 0.0, 1.0]] {
            let v = View::from_direction(d).unwrap();
            let n = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
            let exact =
                (d[0].abs() * e[1] * e[2] + d[1].abs() * e[2] * e[0] + d[2].abs() * e[0] * e[1])
                    / n;
            let area = silhouette_area(&Solid::Grid(&g), &v, 200);
            assert!((area / exact - 1.0).abs() < 3e-3, "{d:?}: {area} vs {exact}");
        }
    }

    #[test]
    fn one_scale_for_all_and_turntable_views_go_round() {
        let small = Mesh::new(cuboid([0.0; 3], [1.0; 3])).unwrap();
        let big = Mesh::new(cuboid([0.0; 3], [2.0; 3])).unwrap();
        let v = View::named("front").unwrap();
        let items = [(ScreenBox::of_mesh(&small, &v), v), (ScreenBox::of_mesh(&big, &v), v)];
        let cams = cameras_at_one_scale(&items, (100, 50), 1).unwrap();
        assert_eq!(cams[0].pixel(), cams[1].pixel());
        assert!((cams[0].pixel() - 2.0 / (50.0 * (1.0 - 2.0 * MARGIN))).abs() < 1e-12);
        let views = turntable_views(&View::named("iso").unwrap(), 4);
        assert_eq!(views.len(), 4);
        let t = views[2].toward();
        assert!(
            (t[0] + 1.0 / 3f64.sqrt()).abs() < 1e-12 && (t[1] - 1.0 / 3f64.sqrt()).abs() < 1e-12
        );
        assert!(cameras_at_one_scale(&[], (10, 10), 1).is_err());
    }
}
