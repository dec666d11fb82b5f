//! Shading a visible surface into an anti-aliased RGBA picture.
//!
//! A [`Surface`] holds, per sample of a [`crate::camera::Camera`], the depth of the first
//! hit (infinite where the sample sees nothing) and the unit normal there in screen
//! coordinates `(right, up, toward)`, facing the viewer. [`shade`] lights each sample with a
//! warm key light from the upper left, a cool fill light from the right, a sky-to-ground
//! ambient term, a soft specular highlight of the key light and a light rim at grazing
//! angles, on one [`Material`] colour, in linear light; each pixel is then the mean of its
//! `s x s` samples (colour over the samples that hit, alpha the fraction that hit), encoded
//! as sRGB with straight alpha. The background stays transparent.

use rayon::prelude::*;

use crate::picture::Picture;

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

/// The picture of `surface` with `s x s` samples per pixel (see the module documentation);
/// `surface` must be a whole number of pixels wide and high.
pub fn shade(surface: &Surface, s: usize, material: &Material) -> Picture {
    assert!(s > 0 && surface.width.is_multiple_of(s) && surface.height.is_multiple_of(s));
    let (w, h) = (surface.width / s, surface.height / s);
    let mut pixels = vec![0u8; 4 * w * h];
    pixels.par_chunks_mut(4 * w).enumerate().for_each(|(y, row)| {
        for x in 0..w {
            let (mut sum, mut hits) = ([0f32; 3], 0usize);
            for sy in 0..s {
                let at = (y * s + sy) * surface.width + x * s;
                for k in at..at + s {
                    if surface.depth[k].is_finite() {
                        let c = shade_normal(surface.normal[k], material);
                        (0..3).for_each(|q| sum[q] += c[q]);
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
        let mut s = Surface::empty(4, 2);
        s.depth[0] = 1.0;
        s.depth[1] = 1.0;
        s.depth[4] = 2.0;
        let p = shade(&s, 2, &Material::default());
        assert_eq!((p.width(), p.height()), (2, 1));
        assert_eq!(p.pixel(0, 0)[3], 191);
        assert_eq!(p.pixel(1, 0), [0, 0, 0, 0]);
        let one = shade_normal([0.0, 0.0, 1.0], &Material::default());
        assert_eq!(&p.pixel(0, 0)[..3], &one.map(srgb)[..]);
    }
}
