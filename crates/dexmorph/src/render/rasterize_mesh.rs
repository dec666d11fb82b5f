//! The visible surface of a mesh: triangles rasterized with a depth buffer, one sample per
//! ray of a [`Camera`].
//!
//! Every triangle is drawn, whichever way it faces (a mesh need not be closed or oriented to
//! be looked at), and the nearest one wins at each sample. A sample is covered when its
//! centre is inside the triangle; edge functions are evaluated with the two ends of the
//! edge in a canonical order, so the two triangles sharing an edge compute one value and
//! its negation bit for bit, and a centre exactly on the edge goes to exactly one of them
//! (no cracks, no double hits).
//!
//! Normals are smooth across edges whose faces meet at less than [`CREASE_DEGREES`] and
//! sharp across the others: each corner of a face takes the area-weighted mean of the
//! normals of the faces around its vertex that are within the crease angle of that face,
//! and a sample interpolates its triangle's corner normals. They are turned toward the
//! viewer.
//!
//! Rows of samples are cut into bands drawn in parallel, each by the triangles binned to it.

use rayon::prelude::*;

use crate::error::Result;
use crate::geometry::{cross, dot, norm, sub, Vec3};
use crate::mesh::Mesh;
use crate::progress::Progress;
use crate::render::camera::Camera;
use crate::render::shade::Surface;

/// Faces meeting at a larger angle than this are shaded with a sharp edge.
pub const CREASE_DEGREES: f64 = 35.0;

/// Sample rows per band.
const BAND: usize = 16;

/// The progress phase of rasterization.
const PHASE: &str = "render";

/// The visible surface of `mesh` seen by `camera` (see the module documentation).
///
/// Fails with [`crate::Error::Cancelled`] when `progress` is cancelled.
pub fn rasterize_mesh(mesh: &Mesh, camera: &Camera, progress: &Progress) -> Result<Surface> {
    let (w, h) = (camera.samples_wide(), camera.samples_high());
    let view = *camera.view();
    let points: Vec<Vec3> = mesh.vertices().par_iter().map(|&p| camera.to_sample(p)).collect();
    let normals: Vec<[[f32; 3]; 3]> = corner_normals(mesh)
        .into_par_iter()
        .map(|c| c.map(|n| view.project(n).map(|x| x as f32)))
        .collect();
    let bands = h.div_ceil(BAND);
    let mut bins: Vec<Vec<u32>> = vec![Vec::new(); bands];
    for (t, tri) in mesh.triangles().iter().enumerate() {
        let ys = tri.map(|v| points[v as usize][1]);
        let lo = ys.iter().copied().fold(f64::INFINITY, f64::min).ceil().max(0.0);
        let hi = ys.iter().copied().fold(f64::NEG_INFINITY, f64::max).floor();
        if hi < lo || lo >= h as f64 {
            continue;
        }
        let (lo, hi) = (lo as usize, (hi as usize).min(h - 1));
        for bin in &mut bins[lo / BAND..=hi / BAND] {
            bin.push(t as u32);
        }
    }
    let mut surface = Surface::empty(w, h);
    progress.start(PHASE, bands as u64);
    surface
        .depth
        .par_chunks_mut(BAND * w)
        .zip(surface.normal.par_chunks_mut(BAND * w))
        .zip(bins.par_iter())
        .enumerate()
        .try_for_each(|(b, ((depth, normal), bin))| {
            progress.check()?;
            let mut band = Band { y0: b * BAND, w, depth, normal };
            for &t in bin {
                let tri = mesh.triangles()[t as usize];
                band.draw(tri.map(|v| points[v as usize]), &normals[t as usize]);
            }
            progress.advance(PHASE, 1)
        })?;
    surface.normal.par_iter_mut().for_each(|n| {
        let l = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
        *n = if l > 0.0 { n.map(|c| c / l) } else { [0.0, 0.0, 1.0] };
        if n[2] < 0.0 {
            *n = n.map(|c| -c);
        }
    });
    Ok(surface)
}

/// The rows `y0..` of the surface's buffers.
struct Band<'a> {
    y0: usize,
    w: usize,
    depth: &'a mut [f32],
    normal: &'a mut [[f32; 3]],
}

/// One edge function: the 2D cross product of `q - p` with `x - p`, with `(p, q)` in
/// lexicographic order, and the sign that makes it positive inside the triangle.
struct Edge {
    p: [f64; 2],
    q: [f64; 2],
    sign: f64,
}

impl Edge {
    fn new(a: Vec3, b: Vec3, orientation: f64) -> Edge {
        let (a2, b2) = ([a[0], a[1]], [b[0], b[1]]);
        if (a2[0], a2[1]) <= (b2[0], b2[1]) {
            Edge { p: a2, q: b2, sign: orientation }
        } else {
            Edge { p: b2, q: a2, sign: -orientation }
        }
    }

    /// The signed edge function at `(x, y)`, and whether the point counts as inside: a
    /// value of exactly 0 belongs to the triangle that has the canonical edge positive.
    #[inline]
    fn eval(&self, x: f64, y: f64) -> (f64, bool) {
        let e =
            (self.q[0] - self.p[0]) * (y - self.p[1]) - (self.q[1] - self.p[1]) * (x - self.p[0]);
        let s = self.sign * e;
        (s, s > 0.0 || (e == 0.0 && self.sign > 0.0))
    }
}

impl Band<'_> {
    /// Draws the triangle with sample-space corners `c` and corner normals `n`.
    fn draw(&mut self, c: [Vec3; 3], n: &[[f32; 3]; 3]) {
        let area =
            (c[1][0] - c[0][0]) * (c[2][1] - c[0][1]) - (c[1][1] - c[0][1]) * (c[2][0] - c[0][0]);
        if area == 0.0 || !area.is_finite() {
            return;
        }
        let o = area.signum();
        // The edge opposite corner k gives the barycentric weight of k.
        let edges = [Edge::new(c[1], c[2], o), Edge::new(c[2], c[0], o), Edge::new(c[0], c[1], o)];
        let inv = 1.0 / area.abs();
        let rows = self.depth.len() / self.w;
        let (ylo, yhi) = span(c.map(|p| p[1]), self.y0, self.y0 + rows);
        let (xlo, xhi) = span(c.map(|p| p[0]), 0, self.w);
        for y in ylo..yhi {
            let yf = y as f64;
            let row = (y - self.y0) * self.w;
            for x in xlo..xhi {
                let xf = x as f64;
                let (e0, in0) = edges[0].eval(xf, yf);
                let (e1, in1) = edges[1].eval(xf, yf);
                let (e2, in2) = edges[2].eval(xf, yf);
                if !(in0 && in1 && in2) {
                    continue;
                }
                let l = [e0 * inv, e1 * inv, e2 * inv];
                let z = (l[0] * c[0][2] + l[1] * c[1][2] + l[2] * c[2][2]) as f32;
                let k = row + x;
                if z < self.depth[k] {
                    self.depth[k] = z;
                    let lf = l.map(|v| v as f32);
                    self.normal[k] = std::array::from_fn(|q| {
                        lf[0] * n[0][q] + lf[1] * n[1][q] + lf[2] * n[2][q]
                    });
                }
            }
        }
    }
}

/// The integer range `[lo, hi)` of sample positions within `[min, max]` of `v`, clipped to
/// `[a, b)`.
fn span(v: [f64; 3], a: usize, b: usize) -> (usize, usize) {
    let lo = v.iter().copied().fold(f64::INFINITY, f64::min).ceil().max(a as f64);
    let hi = (v.iter().copied().fold(f64::NEG_INFINITY, f64::max).floor() + 1.0).min(b as f64);
    if hi <= lo {
        (a, a)
    } else {
        (lo as usize, hi as usize)
    }
}

/// Per triangle, the world normal at each corner (see the module documentation).
fn corner_normals(mesh: &Mesh) -> Vec<[Vec3; 3]> {
    let tris = mesh.triangles();
    // Area-weighted face normals (twice the area) and unit ones.
    let face: Vec<Vec3> = (0..tris.len())
        .into_par_iter()
        .map(|t| {
            let [a, b, c] = mesh.corners(t);
            cross(sub(b, a), sub(c, a))
        })
        .collect();
    let unit: Vec<Vec3> = face
        .iter()
        .map(|n| {
            let l = norm(*n);
            if l > 0.0 {
                n.map(|c| c / l)
            } else {
                [0.0; 3]
            }
        })
        .collect();
    // Faces around each vertex, as a CSR table.
    let nv = mesh.vertices().len();
    let mut start = vec![0usize; nv + 1];
    for tri in tris {
        for &v in tri {
            start[v as usize + 1] += 1;
        }
    }
    for v in 0..nv {
        start[v + 1] += start[v];
    }
    let mut fill = start.clone();
    let mut around = vec![0u32; start[nv]];
    for (t, tri) in tris.iter().enumerate() {
        for &v in tri {
            around[fill[v as usize]] = t as u32;
            fill[v as usize] += 1;
        }
    }
    let cos_crease = CREASE_DEGREES.to_radians().cos();
    (0..tris.len())
        .into_par_iter()
        .map(|t| {
            tris[t].map(|v| {
                let mut sum = [0.0; 3];
                for &g in &around[start[v as usize]..start[v as usize + 1]] {
                    if dot(unit[t], unit[g as usize]) >= cos_crease {
                        (0..3).for_each(|k| sum[k] += face[g as usize][k]);
                    }
                }
                let l = norm(sum);
                if l > 0.0 {
                    sum.map(|c| c / l)
                } else {
                    unit[t]
                }
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::primitives::{cuboid, icosphere};
    use crate::render::camera::{ScreenBox, View};

    fn camera(mesh: &Mesh, view: &str, size: usize, s: usize) -> Camera {
        let v = View::named(view).unwrap();
        let b = ScreenBox::of_mesh(mesh, &v);
        let px = Camera::fitting_pixel(&b, (size, size), 0.05);
        Camera::centred(v, &b, px, (size, size), s).unwrap()
    }

    #[test]
    fn a_cube_from_the_top_is_a_square_of_its_size_with_flat_normals() {
        let m = Mesh::new(cuboid([0.0, 0.0, 0.0], [2.0, 1.0, 1.0])).unwrap();
        let cam = camera(&m, "top", 64, 1);
        let s = rasterize_mesh(&m, &cam, &Progress::new()).unwrap();
        let side = cam.sample_spacing();
        let area = s.hits() as f64 * side * side;
        // The square's border crosses at most 2 (w + h) / side + 4 sample cells.
        assert!((area - 2.0).abs() <= (2.0 * 3.0 / side + 4.0) * side * side, "{area}");
        for k in 0..s.depth.len() {
            if s.depth[k].is_finite() {
                assert_eq!(s.normal[k], [0.0, 0.0, 1.0]);
                assert!((f64::from(s.depth[k]) - side).abs() < 1e-6);
            }
        }
    }

    #[test]
    fn shared_edges_leave_no_crack_and_the_nearest_face_wins() {
        // A sphere seen from an oblique direction: every sample inside the silhouette of the
        // front half is hit, and depths grow toward the rim.
        let m = Mesh::new(icosphere([0.0; 3], 1.0, 3)).unwrap();
        let cam = camera(&m, "iso", 96, 1);
        let s = rasterize_mesh(&m, &cam, &Progress::new()).unwrap();
        let c = [47.5, 47.5];
        let r = 1.0 / cam.sample_spacing();
        for y in 0..96 {
            for x in 0..96 {
                let d = ((x as f64 - c[0]).powi(2) + (y as f64 - c[1]).powi(2)).sqrt();
                if d < 0.95 * r {
                    assert!(s.depth[y * 96 + x].is_finite(), "crack at {x}, {y}");
                }
            }
        }
        let centre = s.depth[48 * 96 + 48];
        let rim = s.depth[48 * 96 + (48.0 + 0.9 * r) as usize];
        assert!(centre < rim);
    }

    #[test]
    fn cancellation_stops_the_rasterization() {
        let m = Mesh::new(icosphere([0.0; 3], 1.0, 2)).unwrap();
        let p = Progress::new();
        p.cancel();
        assert!(rasterize_mesh(&m, &camera(&m, "iso", 32, 1), &p).is_err());
    }
}
