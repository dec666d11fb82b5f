//! Shading a visible surface into an anti-aliased RGBA picture.
//!
//! A [`Surface`] holds, per sample of a [`crate::render::camera::Camera`], the depth of the first
//! hit (infinite where the sample sees nothing) and the unit normal there in screen
//! coordinates `(right, up, toward)`, facing the viewer. [`shade`] lights each sample with a
//! warm key light from the upper left, a cool fill light from the right, a sky-to-ground
//! ambient term, a soft specular highlight of the key light and a light rim at grazing
//! angles, on one [`Material`] colour, in linear light, darkened in creases and behind
//! occluding edges by unsharp masking of the depth buffer (Luft, Colditz and Deussen,
//! "Image enhancement by unsharp masking the depth buffer", SIGGRAPH 2006: a sample deeper
//! than the mean depth of its surroundings is darkened in proportion). Each pixel is then
//! the mean of its `s x s` samples (colour over the samples that hit, alpha the fraction
//! that hit), encoded as sRGB with straight alpha. The background stays transparent.

use rayon::prelude::*;

use crate::render::camera::Camera;
use crate::render::picture::Picture;

/// Depth and normal per sample, row by row from the top; see the module documentation.
#[derive(Debug, Clone, PartialEq)]
pub struct Surface {
    /// Samples per row.
    pub width: usize,
    /// Rows.
    pub height: usize,
    /// Depth of the first hit away from the viewer, `f32::INFINITY` where nothing is hit.
    pub depth: Vec<f32>,
    /// Unit normal in screen coordinates `(right, up, toward)` where something is hit.
    pub normal: Vec<[f32; 3]>,
}

impl Surface {
    /// A surface of `width x height` samples that hits nothing.
    pub fn empty(width: usize, height: usize) -> Surface {
        Surface {
            width,
            height,
            depth: vec![f32::INFINITY; width * height],
            normal: vec![[0.0, 0.0, 1.0]; width * height],
        }
    }

    /// How many samples hit the solid.
    pub fn hits(&self) -> usize {
        self.depth.iter().filter(|d| d.is_finite()).count()
    }
}

/// The surface colour, linear RGB in `[0, 1]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Material {
    /// Diffuse colour in linear light.
    pub colour: [f32; 3],
}

impl Default for Material {
    /// A light grey-blue (sRGB about `#B4BED0`).
    fn default() -> Material {
        Material { colour: [0.46, 0.52, 0.63] }
    }
}

/// A light: a direction toward it in screen coordinates and a linear RGB intensity.
struct Light {
    toward: [f32; 3],
    colour: [f32; 3],
}

fn unit(v: [f32; 3]) -> [f32; 3] {
    let n = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    v.map(|c| c / n)
}

fn dot(a: [f32; 3], b: [f32; 3]) -> f32 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// The key light (upper left, in front) and the fill light (right, slightly below).
fn lights() -> [Light; 2] {
    [
        Light { toward: unit([-0.45, 0.65, 0.62]), colour: [0.92, 0.88, 0.82] },
        Light { toward: unit([0.70, -0.20, 0.45]), colour: [0.24, 0.27, 0.32] },
    ]
}

/// The linear RGB colour of a surface point with unit normal `n` (screen coordinates).
pub fn shade_normal(n: [f32; 3], material: &Material) -> [f32; 3] {
    let [key, fill] = lights();
    let sky = 0.5 + 0.5 * n[1];
    let ambient = [0.10 + 0.08 * sky, 0.11 + 0.09 * sky, 0.13 + 0.11 * sky];
    let dk = dot(n, key.toward).max(0.0);
    let df = dot(n, fill.toward).max(0.0);
    let half = unit([key.toward[0], key.toward[1], key.toward[2] + 1.0]);
    let spec = 0.22 * dot(n, half).max(0.0).powi(48);
    let rim = 0.30 * (1.0 - n[2].clamp(0.0, 1.0)).powi(3);
    std::array::from_fn(|k| {
        let diffuse = ambient[k] + dk * key.colour[k] + df * fill.colour[k];
        material.colour[k] * diffuse + spec * key.colour[k] + rim * 0.8
    })
}

/// The sRGB byte of a linear value.
fn srgb(x: f32) -> u8 {
    let x = x.clamp(0.0, 1.0);
    let s = if x <= 0.003_130_8 { 12.92 * x } else { 1.055 * x.powf(1.0 / 2.4) - 0.055 };
    (s * 255.0 + 0.5) as u8
}

/// How much darker a sample gets, at most, for lying deep behind its surroundings.
const OCCLUSION: f32 = 0.5;

/// The radius of the surroundings of the depth unsharp mask, as a fraction of the larger
/// side of the picture.
const OCCLUSION_RADIUS: f64 = 0.02;

/// The picture of `surface` as seen by `camera`, whose samples it holds (see the module
/// documentation).
pub fn shade(surface: &Surface, camera: &Camera, material: &Material) -> Picture {
    let s = camera.supersample();
    assert!(surface.width == camera.samples_wide() && surface.height == camera.samples_high());
    let (w, h) = (camera.width(), camera.height());
    let radius = (OCCLUSION_RADIUS * w.max(h) as f64).round().max(1.0) as usize;
    let reach = (radius as f64 * camera.pixel()) as f32;
    let occlusion = depth_unsharp_mask(surface, s, radius, reach);
    let mut pixels = vec![0u8; 4 * w * h];
    pixels.par_chunks_mut(4 * w).enumerate().for_each(|(y, row)| {
        for x in 0..w {
            let (mut sum, mut hits) = ([0f32; 3], 0usize);
            for sy in 0..s {
                let at = (y * s + sy) * surface.width + x * s;
                let depths = &surface.depth[at..at + s];
                let normals = &surface.normal[at..at + s];
                for ((d, n), o) in depths.iter().zip(normals).zip(&occlusion[at..at + s]) {
                    if d.is_finite() {
                        let c = shade_normal(*n, material);
                        let dim = 1.0 - OCCLUSION * o;
                        (0..3).for_each(|q| sum[q] += c[q] * dim);
                        hits += 1;
                    }
                }
            }
            if hits > 0 {
                let px = &mut row[4 * x..4 * x + 4];
                for q in 0..3 {
                    px[q] = srgb(sum[q] / hits as f32);
                }
                px[3] = ((255 * hits + (s * s) / 2) / (s * s)) as u8;
            }
        }
    });
    Picture::from_rgba(w, h, pixels)
}

/// Per sample, in `[0, 1]`: how far the sample lies behind the mean depth of the samples
/// that hit within `radius` pixels (a box filter applied twice, on the sums of the pixels'
/// `s x s` samples: the mask is smooth, so pixels are fine enough), over `reach`.
fn depth_unsharp_mask(surface: &Surface, s: usize, radius: usize, reach: f32) -> Vec<f32> {
    let (sw, w, h) = (surface.width, surface.width / s, surface.height / s);
    let mut sum = vec![0f32; w * h];
    let mut count = vec![0f32; w * h];
    sum.par_chunks_mut(w).zip(count.par_chunks_mut(w)).enumerate().for_each(|(y, (sr, cr))| {
        for sy in 0..s {
            let row = &surface.depth[(y * s + sy) * sw..(y * s + sy + 1) * sw];
            for (x, d) in row.iter().enumerate() {
                if d.is_finite() {
                    sr[x / s] += d;
                    cr[x / s] += 1.0;
                }
            }
        }
    });
    let blur = |a: Vec<f32>| {
        let mut a = a;
        for _ in 0..2 {
            a = box_rows(&a, w, radius);
        }
        let mut t = transpose(&a, w, h);
        for _ in 0..2 {
            t = box_rows(&t, h, radius);
        }
        transpose(&t, h, w)
    };
    let (sum, count) = (blur(sum), blur(count));
    (0..surface.depth.len())
        .into_par_iter()
        .map(|k| {
            let (d, p) = (surface.depth[k], (k / sw / s) * w + (k % sw) / s);
            if !d.is_finite() || count[p] <= 0.0 {
                return 0.0;
            }
            ((d - sum[p] / count[p]) / reach).clamp(0.0, 1.0)
        })
        .collect()
}

/// The mean of each row of `a` (rows `w` long) over `2 radius + 1` samples, clipped at the
/// ends of the row (the divisor is always the full window, so sums of 0/1 weights and of
/// weighted values stay comparable).
fn box_rows(a: &[f32], w: usize, radius: usize) -> Vec<f32> {
    let mut out = vec![0f32; a.len()];
    let n = (2 * radius + 1) as f64;
    out.par_chunks_mut(w).zip(a.par_chunks(w)).for_each(|(o, row)| {
        let mut prefix = Vec::with_capacity(w + 1);
        prefix.push(0f64);
        for &v in row {
            let last = prefix[prefix.len() - 1];
            prefix.push(last + f64::from(v));
        }
        for (x, v) in o.iter_mut().enumerate() {
            let (lo, hi) = (x.saturating_sub(radius), (x + radius + 1).min(w));
            *v = ((prefix[hi] - prefix[lo]) / n) as f32;
        }
    });
    out
}

/// The `h x w` transpose of a `w`-wide row-major array.
pub(crate) fn transpose(a: &[f32], w: usize, h: usize) -> Vec<f32> {
    let mut out = vec![0f32; a.len()];
    out.par_chunks_mut(h).enumerate().for_each(|(x, col)| {
        for (y, v) in col.iter_mut().enumerate() {
            *v = a[y * w + x];
        }
    });
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn luminance(c: [f32; 3]) -> f32 {
        0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2]
    }

    #[test]
    fn a_face_toward_the_key_light_is_brighter_than_one_away_from_it() {
        let m = Material::default();
        let [key, _] = lights();
        let away = unit([-key.toward[0], -key.toward[1], key.toward[2].abs()]);
        assert!(luminance(shade_normal(key.toward, &m)) > 1.5 * luminance(shade_normal(away, &m)));
        let h = std::f32::consts::FRAC_1_SQRT_2;
        let up = shade_normal([0.0, h, h], &m);
        let down = shade_normal([0.0, -h, h], &m);
        assert!(luminance(up) > luminance(down));
    }

    #[test]
    fn pixels_average_their_samples_and_alpha_counts_hits() {
        let view = crate::render::camera::View::named("top").unwrap();
        let cam = Camera::new(view, [0.0; 2], 1.0, (2, 1), 2, 0.0).unwrap();
        let mut s = Surface::empty(4, 2);
        s.depth[0] = 1.0;
        s.depth[1] = 1.0;
        s.depth[4] = 1.0;
        let p = shade(&s, &cam, &Material::default());
        assert_eq!((p.width(), p.height()), (2, 1));
        assert_eq!(p.pixel(0, 0)[3], 191);
        assert_eq!(p.pixel(1, 0), [0, 0, 0, 0]);
        let one = shade_normal([0.0, 0.0, 1.0], &Material::default());
        assert_eq!(&p.pixel(0, 0)[..3], &one.map(srgb)[..]);
    }

    #[test]
    fn a_crease_is_darker_than_the_faces_around_it() {
        // A V-shaped valley along the columns: depth grows toward the middle column.
        let (w, h) = (41, 9);
        let mut s = Surface::empty(w, h);
        for k in 0..w * h {
            s.depth[k] = 20.0 - (k % w).abs_diff(20) as f32;
        }
        let occ = depth_unsharp_mask(&s, 1, 4, 4.0);
        let (mid, side) = (occ[4 * w + 20], occ[4 * w + 10]);
        assert!(mid > 0.2 && side == 0.0, "{mid} {side}");
    }
}
