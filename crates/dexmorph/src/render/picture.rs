//! RGBA pictures: composition into sheets and captions drawn with the bitmap font.
//!
//! Pixels are 8-bit sRGB with straight (not premultiplied) alpha, row by row from the top.
//! Pictures are composed with the "over" operator, so transparent backgrounds stay
//! transparent.

use crate::render::bitmap_font::{self, ADVANCE, HEIGHT, LINE, WIDTH};

/// An RGBA picture; see the module documentation.
#[derive(Debug, Clone, PartialEq)]
pub struct Picture {
    width: usize,
    height: usize,
    pixels: Vec<u8>,
}

/// The colour of caption text (dark slate); it is drawn over a light halo so that it reads
/// on dark and light backgrounds alike.
const INK: [u8; 4] = [46, 52, 64, 255];
const HALO: [u8; 4] = [255, 255, 255, 210];

impl Picture {
    /// A transparent picture.
    pub fn new(width: usize, height: usize) -> Picture {
        Picture { width, height, pixels: vec![0; 4 * width * height] }
    }

    /// A picture from its pixels; panics unless there are `4 * width * height` bytes.
    pub fn from_rgba(width: usize, height: usize, pixels: Vec<u8>) -> Picture {
        assert_eq!(pixels.len(), 4 * width * height);
        Picture { width, height, pixels }
    }

    /// Width in pixels.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Height in pixels.
    pub fn height(&self) -> usize {
        self.height
    }

    /// The RGBA bytes, row by row from the top.
    pub fn pixels(&self) -> &[u8] {
        &self.pixels
    }

    /// The pixel at column `x`, row `y`.
    pub fn pixel(&self, x: usize, y: usize) -> [u8; 4] {
        let k = 4 * (y * self.width + x);
        [self.pixels[k], self.pixels[k + 1], self.pixels[k + 2], self.pixels[k + 3]]
    }

    /// The covered area in pixels: the sum of the alpha values over 255.
    pub fn coverage(&self) -> f64 {
        self.pixels.chunks_exact(4).map(|p| f64::from(p[3])).sum::<f64>() / 255.0
    }

    /// Composes the colour `c` over the pixel `(x, y)`; pixels outside are ignored.
    pub fn blend(&mut self, x: i64, y: i64, c: [u8; 4]) {
        if x < 0 || y < 0 || x >= self.width as i64 || y >= self.height as i64 || c[3] == 0 {
            return;
        }
        let k = 4 * (y as usize * self.width + x as usize);
        let dst = &mut self.pixels[k..k + 4];
        let (sa, da) = (f32::from(c[3]) / 255.0, f32::from(dst[3]) / 255.0);
        let oa = sa + da * (1.0 - sa);
        for q in 0..3 {
            let v = (f32::from(c[q]) * sa + f32::from(dst[q]) * da * (1.0 - sa)) / oa;
            dst[q] = (v + 0.5) as u8;
        }
        dst[3] = (oa * 255.0 + 0.5) as u8;
    }

    /// Composes `other` over this picture with its top-left corner at `(x, y)`.
    pub fn draw(&mut self, other: &Picture, x: i64, y: i64) {
        for j in 0..other.height {
            for i in 0..other.width {
                self.blend(x + i as i64, y + j as i64, other.pixel(i, j));
            }
        }
    }

    /// Pictures in a sheet of `columns` columns, each in a cell as large as the largest,
    /// centred in it; row after row.
    pub fn sheet(pictures: &[Picture], columns: usize) -> Picture {
        let columns = columns.clamp(1, pictures.len().max(1));
        let rows = pictures.len().div_ceil(columns);
        let cw = pictures.iter().map(|p| p.width).max().unwrap_or(0);
        let ch = pictures.iter().map(|p| p.height).max().unwrap_or(0);
        let mut out = Picture::new(cw * columns, ch * rows);
        for (k, p) in pictures.iter().enumerate() {
            let (x, y) = ((k % columns) * cw, (k / columns) * ch);
            out.draw(p, (x + (cw - p.width) / 2) as i64, (y + (ch - p.height) / 2) as i64);
        }
        out
    }

    /// The font scale of captions for a picture `width` pixels wide: about 40 characters
    /// across, smaller if a line would not fit, at least 1.
    pub fn caption_scale(width: usize, lines: &[String]) -> usize {
        let widest = lines.iter().map(|l| bitmap_font::text_width(l)).max().unwrap_or(0);
        let fit = (width * 9 / 10) / widest.max(1);
        (width / (40 * ADVANCE)).min(fit).max(1)
    }

    /// This picture with `lines` of text centred in a strip below it, at font scale `scale`
    /// (lines too wide for the picture are shortened with `...`).
    pub fn with_caption(&self, lines: &[String], scale: usize) -> Picture {
        let scale = scale.max(1);
        let strip = lines.len() * LINE * scale + scale * 2;
        let mut out = Picture::new(self.width, self.height + strip);
        out.draw(self, 0, 0);
        let fit = (self.width / scale + ADVANCE - WIDTH) / ADVANCE;
        for (k, line) in lines.iter().enumerate() {
            let text = shorten(line, fit);
            let w = bitmap_font::text_width(&text) * scale;
            let x = (self.width.saturating_sub(w) / 2) as i64;
            let y = (self.height + scale + k * LINE * scale + scale) as i64;
            out.draw_text(&text, x, y, scale);
        }
        out
    }

    /// Draws `text` with its top-left corner at `(x, y)`, each font pixel a `scale x scale`
    /// square, in dark ink over a light halo one font pixel wide.
    pub fn draw_text(&mut self, text: &str, x: i64, y: i64, scale: usize) {
        let s = scale.max(1) as i64;
        let chars: Vec<char> = text.chars().collect();
        let lit = |fx: i64, fy: i64| {
            if fx < 0 || fy < 0 {
                return false;
            }
            let (k, gx) = ((fx as usize) / ADVANCE, (fx as usize) % ADVANCE);
            k < chars.len() && bitmap_font::lit(chars[k], gx, fy as usize)
        };
        let (fw, fh) = ((chars.len() * ADVANCE) as i64, HEIGHT as i64);
        for fy in -1..=fh {
            for fx in -1..=fw {
                let on = lit(fx, fy);
                let near = (-1..=1).any(|dy| (-1..=1).any(|dx| lit(fx + dx, fy + dy)));
                let colour = if on {
                    INK
                } else if near {
                    HALO
                } else {
                    continue;
                };
                for py in 0..s {
                    for px in 0..s {
                        self.blend(x + fx * s + px, y + fy * s + py, colour);
                    }
                }
            }
        }
    }
}

/// `text` cut to at most `n` characters, ending in `...` when cut.
fn shorten(text: &str, n: usize) -> String {
    if text.chars().count() <= n {
        return text.to_owned();
    }
    let keep = n.saturating_sub(3);
    text.chars().take(keep).chain("...".chars()).take(n).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn over_composition_keeps_transparency_and_mixes_colours() {
        let mut p = Picture::new(2, 1);
        p.blend(0, 0, [200, 100, 0, 255]);
        p.blend(0, 0, [0, 100, 200, 128]);
        let q = p.pixel(0, 0);
        assert_eq!(q[3], 255);
        assert!((i32::from(q[0]) - 100).abs() <= 1 && (i32::from(q[2]) - 100).abs() <= 1);
        assert_eq!(p.pixel(1, 0), [0, 0, 0, 0]);
        p.blend(5, 0, [1, 1, 1, 255]);
        assert!((p.coverage() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn sheets_place_cells_row_by_row() {
        let mut a = Picture::new(2, 2);
        a.blend(0, 0, [255, 0, 0, 255]);
        let s = Picture::sheet(&[a.clone(), a.clone(), a], 2);
        assert_eq!((s.width(), s.height()), (4, 4));
        assert_eq!(s.pixel(2, 0)[0], 255);
        assert_eq!(s.pixel(0, 2)[0], 255);
        assert_eq!(s.pixel(2, 2)[3], 0);
    }

    #[test]
    fn captions_are_drawn_below_in_ink() {
        let p = Picture::new(100, 10).with_caption(&["Hi".into()], 2);
        assert_eq!(p.height(), 10 + LINE * 2 + 4);
        assert!((0..10).all(|y| (0..100).all(|x| p.pixel(x, y)[3] == 0)));
        let ink = (0..p.height()).flat_map(|y| (0..100).map(move |x| (x, y)));
        let inked: Vec<_> = ink.filter(|&(x, y)| p.pixel(x, y) == INK).collect();
        // 'H' has 17 lit font pixels, 'i' 9: 26 font pixels of 2 x 2.
        assert_eq!(inked.len(), 26 * 4);
        assert_eq!(shorten("abcdefgh", 6), "abc...");
        assert_eq!(shorten("abc", 6), "abc");
    }
}
