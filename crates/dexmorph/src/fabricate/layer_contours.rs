//! Contours of a layer image: closed, disjoint, properly nested polygons around its lit
//! pixels, for vector slices (SVG).
//!
//! **Method: marching squares at the iso-value 127.5** on the pixel values, which are the
//! coverage of each pixel scaled to 0..255 (see [`crate::fabricate::slice_layers`]). Samples sit at the
//! pixel centres; the image is padded with a ring of 0, so every contour closes. On each
//! lattice edge between a lit (`>= 128`) and an unlit sample there is one contour point,
//! placed by linear interpolation of the two values; a cell whose lit corners are diagonal
//! (a saddle) joins them when the mean of its four values exceeds 127.5 and separates them
//! otherwise. With anti-aliased (gray) layers the interpolation puts the outline where the
//! coverage crosses one half, within a fraction of a pixel of the true cross-section; with
//! binary layers it runs through the midpoints between lit and unlit pixel centres. This is
//! why marching squares was chosen over the outline of the lit pixels: it uses the sub-pixel
//! information of gray layers, and its error against the pixel outline is bounded (below).
//!
//! **Guarantees.** Every contour point lies strictly inside its lattice edge (127.5 is never
//! a pixel value), each edge holds at most one point, and each cell's segments join points
//! on different edges without crossing; so contours are simple polygons that neither cross
//! nor touch each other. Consecutive points that are exactly collinear are merged.
//! Orientation: in image coordinates (`x` right, `y` down, in pixels, pixel `(row, col)`
//! covering `[col, col + 1] x [row, row + 1]`) lit pixels are on the right of the direction
//! of travel, so outer contours have a positive shoelace area there (clockwise on screen,
//! counter-clockwise in the `x`-right, `y`-up world) and holes a negative one.
//!
//! **Area.** Compare the contours with the *pixel outline*, the unit sides between lit and
//! unlit pixels. In each cell both separate the same corners; the outline runs through the
//! cell's middle lines and the contour through points of the cell's sides, so their areas
//! in the cell differ by less than `1/4` pixel per half side of outline (one lit or unlit
//! corner cut off) or `1/2` per side (two corners on one side). Summed: the even-odd area of
//! the contours differs from the lit pixel count by less than **half a pixel times the
//! outline's length** (at most `sqrt 2` times the length of the true section boundary, so
//! within `0.71 P` times the perimeter in model units). For binary layers every point is a
//! midpoint and the difference is at most `1/8` pixel per corner of the outline.
//!
//! **Nesting.** Each row of sample centres crosses contours only at points on its
//! horizontal lattice edges, transversally; along a row, the interiors of disjoint closed
//! curves form nested or disjoint intervals, so a stack of the contours entered so far gives
//! each contour's innermost enclosing one at its first (topmost, leftmost) crossing.

use std::collections::HashMap;

use crate::error::{Error, Result};

/// One closed polygon of a layer's outline.
#[derive(Debug, Clone, PartialEq)]
pub struct Contour {
    /// The vertices in image coordinates (pixels, `x` right, `y` down from the image's top
    /// left corner), in order; the polygon closes from the last back to the first.
    pub points: Vec<[f64; 2]>,
    /// Whether lit pixels are outside this contour (a hole in the contour that encloses it).
    pub hole: bool,
    /// The index of the innermost contour enclosing this one, if any; outer contours are
    /// enclosed by holes (or nothing), holes by outer contours.
    pub parent: Option<usize>,
}

impl Contour {
    /// The signed shoelace area in square pixels: positive for outer contours, negative for
    /// holes (see the module documentation).
    pub fn signed_area(&self) -> f64 {
        let n = self.points.len();
        (0..n)
            .map(|k| {
                let (p, q) = (self.points[k], self.points[(k + 1) % n]);
                p[0] * q[1] - q[0] * p[1]
            })
            .sum::<f64>()
            / 2.0
    }

    /// The length of the closed polygon, in pixels.
    pub fn length(&self) -> f64 {
        let n = self.points.len();
        (0..n)
            .map(|k| {
                let (p, q) = (self.points[k], self.points[(k + 1) % n]);
                (q[0] - p[0]).hypot(q[1] - p[1])
            })
            .sum()
    }
}

/// The lit-pixel threshold: a pixel is lit when its value is at least this (it is above
/// the iso-value 127.5).
pub const LIT: u8 = 128;

/// The contours of the `width x height` image `pixels` (row by row from the top), parents
/// before children; an image without lit pixels has none.
pub fn layer_contours(pixels: &[u8], width: usize, height: usize) -> Result<Vec<Contour>> {
    if width.checked_mul(height) != Some(pixels.len()) {
        return Err(Error::InvalidParameter(format!(
            "a {width} x {height} image needs {} pixels, got {}",
            width.saturating_mul(height),
            pixels.len()
        )));
    }
    let lattice = Lattice::new(pixels, width, height);
    let next = lattice.segments();
    let mut contours: Vec<Contour> = Vec::new();
    let mut contour_of: HashMap<u64, usize> = HashMap::new();
    let mut stack: Vec<usize> = Vec::new();
    // Sample rows and columns are shifted by one: sample (c, r) is pixel (c - 1, r - 1), and
    // the padding ring is c = 0, c = width + 1, r = 0, r = height + 1.
    let row = width + 2;
    for r in 1..=height {
        stack.clear();
        let lit = &lattice.lit[r * row..(r + 1) * row];
        let mut c = 0;
        while c <= width {
            if c + 9 <= row && same8(lit, lit, c) {
                c += 8;
                continue;
            }
            c += 1;
            if lit[c - 1] == lit[c] {
                continue;
            }
            let c = c - 1;
            let edge = lattice.horizontal(r, c);
            let id = match contour_of.get(&edge) {
                Some(&id) => id,
                None => {
                    let id = contours.len();
                    let points = lattice.trace(edge, &next, |e| {
                        contour_of.insert(e, id);
                    });
                    contours.push(Contour {
                        points,
                        hole: !lattice.lit(c + 1, r),
                        parent: stack.last().copied(),
                    });
                    id
                }
            };
            if stack.last() == Some(&id) {
                stack.pop();
            } else {
                stack.push(id);
            }
        }
    }
    Ok(contours)
}

/// The padded sample lattice of an image and its edge numbering.
struct Lattice {
    /// The image with a ring of 0 around it, `(width + 2) x (height + 2)`.
    padded: Vec<u8>,
    /// 1 where `padded` is lit, else 0.
    lit: Vec<u8>,
    width: usize,
    height: usize,
}

/// Whether samples `c ..= c + 8` of rows `a` and `b` all agree (so the 8 cells from `c`
/// between the rows hold no contour), compared eight bytes at a time.
fn same8(a: &[u8], b: &[u8], c: usize) -> bool {
    let word = |s: &[u8], at: usize| {
        let mut bytes = [0u8; 8];
        bytes.copy_from_slice(&s[at..at + 8]);
        u64::from_ne_bytes(bytes)
    };
    let first = word(a, c);
    first == word(a, c + 1) && first == word(b, c) && first == word(b, c + 1)
}

impl Lattice {
    fn new(pixels: &[u8], width: usize, height: usize) -> Lattice {
        let mut padded = vec![0u8; (width + 2) * (height + 2)];
        for (row, values) in pixels.chunks_exact(width.max(1)).enumerate() {
            let at = (row + 1) * (width + 2) + 1;
            padded[at..at + width].copy_from_slice(values);
        }
        let lit = padded.iter().map(|&v| u8::from(v >= LIT)).collect();
        Lattice { padded, lit, width, height }
    }

    /// The value of sample `(c, r)` (0 on the padding ring).
    fn value(&self, c: usize, r: usize) -> u8 {
        self.padded[r * (self.width + 2) + c]
    }

    fn lit(&self, c: usize, r: usize) -> bool {
        self.lit[r * (self.width + 2) + c] == 1
    }

    /// The edge from sample `(c, r)` to `(c + 1, r)`.
    fn horizontal(&self, r: usize, c: usize) -> u64 {
        (r as u64 * (self.width as u64 + 1) + c as u64) * 2
    }

    /// The edge from sample `(c, r)` to `(c, r + 1)`.
    fn vertical(&self, r: usize, c: usize) -> u64 {
        (r as u64 * (self.width as u64 + 2) + c as u64) * 2 + 1
    }

    /// The contour point on `edge`, in image coordinates.
    fn point(&self, edge: u64) -> [f64; 2] {
        let index = edge / 2;
        let (c, r, dc, dr) = if edge.is_multiple_of(2) {
            let row = self.width as u64 + 1;
            ((index % row) as usize, (index / row) as usize, 1, 0)
        } else {
            let row = self.width as u64 + 2;
            ((index % row) as usize, (index / row) as usize, 0, 1)
        };
        let a = f64::from(self.value(c, r));
        let b = f64::from(self.value(c + dc, r + dr));
        let t = (127.5 - a) / (b - a);
        let x = c as f64 - 0.5 + t * dc as f64;
        let y = r as f64 - 0.5 + t * dr as f64;
        [x, y]
    }

    /// Every directed segment, as a map from the edge it starts on to the edge it ends on.
    ///
    /// In a cell, walk the corners clockwise on screen (top left, top right, bottom right,
    /// bottom left) and number the edges between them 0 (top) to 3 (left). A segment starts
    /// on an edge going from a lit to an unlit corner and ends on one going from unlit to
    /// lit, which keeps lit on its right. A cell has one such pair, or two for a saddle: a
    /// start then pairs with the next edge when the saddle joins the lit corners (cutting
    /// off the unlit ones), with the previous edge when it separates them.
    fn segments(&self) -> HashMap<u64, u64> {
        let mut next = HashMap::new();
        let row = self.width + 2;
        for r in 0..=self.height {
            let top = &self.lit[r * row..(r + 1) * row];
            let bottom = &self.lit[(r + 1) * row..(r + 2) * row];
            let mut c = 0;
            while c <= self.width {
                if c + 9 <= row && same8(top, bottom, c) {
                    c += 8;
                    continue;
                }
                c += 1;
                let c = c - 1;
                let lit = [top[c], top[c + 1], bottom[c + 1], bottom[c]].map(|v| v == 1);
                if lit == [lit[0]; 4] {
                    continue;
                }
                let corners = [(c, r), (c + 1, r), (c + 1, r + 1), (c, r + 1)];
                let edges = [
                    self.horizontal(r, c),
                    self.vertical(r, c + 1),
                    self.horizontal(r + 1, c),
                    self.vertical(r, c),
                ];
                let starts: Vec<usize> = (0..4).filter(|&k| lit[k] && !lit[(k + 1) % 4]).collect();
                if starts.len() == 1 {
                    let end = (0..4).find(|&k| !lit[k] && lit[(k + 1) % 4]);
                    next.insert(edges[starts[0]], edges[end.unwrap_or(starts[0])]);
                } else {
                    let sum: u32 = corners.iter().map(|&(x, y)| u32::from(self.value(x, y))).sum();
                    let joined = sum > 510;
                    for &s in &starts {
                        let e = if joined { (s + 1) % 4 } else { (s + 3) % 4 };
                        next.insert(edges[s], edges[e]);
                    }
                }
            }
        }
        next
    }

    /// The points of the contour through `start`, following `next`, with exactly collinear
    /// runs merged; `visit` sees every horizontal edge of the contour.
    fn trace(
        &self,
        start: u64,
        next: &HashMap<u64, u64>,
        mut visit: impl FnMut(u64),
    ) -> Vec<[f64; 2]> {
        let mut points: Vec<[f64; 2]> = Vec::new();
        let mut edge = start;
        loop {
            if edge.is_multiple_of(2) {
                visit(edge);
            }
            push_merging(&mut points, self.point(edge));
            edge = next[&edge];
            if edge == start {
                break;
            }
        }
        // The run through the closing vertex.
        while points.len() > 3 {
            let n = points.len();
            if collinear(points[n - 2], points[n - 1], points[0]) {
                points.pop();
            } else if collinear(points[n - 1], points[0], points[1]) {
                points.remove(0);
            } else {
                break;
            }
        }
        points
    }
}

/// Whether `b` lies on the segment from `a` to `c`, exactly (zero cross product, same
/// direction).
fn collinear(a: [f64; 2], b: [f64; 2], c: [f64; 2]) -> bool {
    let (u, v) = ([b[0] - a[0], b[1] - a[1]], [c[0] - b[0], c[1] - b[1]]);
    u[0] * v[1] - u[1] * v[0] == 0.0 && u[0] * v[0] + u[1] * v[1] > 0.0
}

fn push_merging(points: &mut Vec<[f64; 2]>, p: [f64; 2]) {
    while points.len() >= 2 && collinear(points[points.len() - 2], points[points.len() - 1], p) {
        points.pop();
    }
    points.push(p);
}

#[cfg(test)]
mod tests {
    use proptest::prelude::*;

    use super::*;

    fn contours(pixels: &[u8], width: usize) -> Vec<Contour> {
        layer_contours(pixels, width, pixels.len() / width).unwrap()
    }

    /// Whether `p` is inside the polygon (even-odd crossing test).
    fn inside(polygon: &[[f64; 2]], p: [f64; 2]) -> bool {
        let mut odd = false;
        for k in 0..polygon.len() {
            let (a, b) = (polygon[k], polygon[(k + 1) % polygon.len()]);
            if (a[1] > p[1]) != (b[1] > p[1])
                && p[0] < a[0] + (p[1] - a[1]) / (b[1] - a[1]) * (b[0] - a[0])
            {
                odd = !odd;
            }
        }
        odd
    }

    fn orient(a: [f64; 2], b: [f64; 2], c: [f64; 2]) -> f64 {
        (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
    }

    /// Whether the closed segments `ab` and `cd` share a point.
    fn segments_meet(a: [f64; 2], b: [f64; 2], c: [f64; 2], d: [f64; 2]) -> bool {
        let (d1, d2) = (orient(c, d, a), orient(c, d, b));
        let (d3, d4) = (orient(a, b, c), orient(a, b, d));
        if d1 * d2 < 0.0 && d3 * d4 < 0.0 {
            return true;
        }
        let on = |p: [f64; 2], q: [f64; 2], r: [f64; 2]| {
            orient(p, q, r) == 0.0
                && r[0] >= p[0].min(q[0])
                && r[0] <= p[0].max(q[0])
                && r[1] >= p[1].min(q[1])
                && r[1] <= p[1].max(q[1])
        };
        on(c, d, a) || on(c, d, b) || on(a, b, c) || on(a, b, d)
    }

    /// Checks every guarantee of the module on one image.
    fn check(pixels: &[u8], width: usize) -> std::result::Result<(), TestCaseError> {
        let all = contours(pixels, width);
        let edges: Vec<(usize, usize, [f64; 2], [f64; 2])> = all
            .iter()
            .enumerate()
            .flat_map(|(c, contour)| {
                let n = contour.points.len();
                (0..n).map(move |k| (c, k, contour.points[k], contour.points[(k + 1) % n]))
            })
            .collect();
        for (x, &(c1, k1, a, b)) in edges.iter().enumerate() {
            for &(c2, k2, c, d) in &edges[x + 1..] {
                let n = all[c1].points.len();
                let adjacent = c1 == c2 && (k2 == (k1 + 1) % n || k1 == (k2 + 1) % n);
                if !adjacent {
                    prop_assert!(
                        !segments_meet(a, b, c, d),
                        "{:?} {:?} meet {:?} {:?}",
                        a,
                        b,
                        c,
                        d
                    );
                }
            }
        }
        let (mut area, mut length) = (0.0, 0.0);
        for (i, contour) in all.iter().enumerate() {
            prop_assert!(contour.points.len() >= 3);
            let s = contour.signed_area();
            prop_assert_eq!(s > 0.0, !contour.hole, "orientation of contour {}", i);
            area += s;
            length += contour.length();
            // The parent chain is exactly the set of contours enclosing this one.
            let p = contour.points[0];
            let enclosing: Vec<usize> =
                (0..all.len()).filter(|&j| j != i && inside(&all[j].points, p)).collect();
            let mut chain = Vec::new();
            let mut at = contour.parent;
            while let Some(j) = at {
                prop_assert!(j < i, "parents come first");
                chain.push(j);
                at = all[j].parent;
            }
            chain.sort_unstable();
            prop_assert_eq!(&chain, &enclosing, "enclosing contours of {}", i);
            prop_assert_eq!(contour.hole, chain.len() % 2 == 1);
        }
        let lit = pixels.iter().filter(|&&v| v >= LIT).count() as f64;
        // The pixel outline: unit sides between a lit and an unlit pixel (or the padding).
        let h = pixels.len() / width;
        let at = |c: i64, r: i64| {
            c >= 0
                && r >= 0
                && (c as usize) < width
                && (r as usize) < h
                && pixels[r as usize * width + c as usize] >= LIT
        };
        let mut outline = 0usize;
        for r in -1..=h as i64 {
            for c in -1..=width as i64 {
                outline +=
                    usize::from(at(c, r) != at(c + 1, r)) + usize::from(at(c, r) != at(c, r + 1));
            }
        }
        prop_assert!(
            (area - lit).abs() < outline as f64 / 2.0 || outline == 0,
            "area {} lit {} outline {} length {}",
            area,
            lit,
            outline,
            length
        );
        Ok(())
    }

    #[test]
    fn a_single_pixel_is_a_diamond_through_the_edge_midpoints() {
        let c = contours(&[255], 1);
        assert_eq!(c.len(), 1);
        assert_eq!(c[0].points, vec![[0.0, 0.5], [0.5, 0.0], [1.0, 0.5], [0.5, 1.0]]);
        assert_eq!((c[0].signed_area(), c[0].hole, c[0].parent), (0.5, false, None));
        assert!(layer_contours(&[255, 0], 3, 1).is_err());
        assert!(contours(&[0, 127, 3, 0], 2).is_empty());
    }

    #[test]
    fn collinear_runs_merge_and_a_ring_has_a_hole_inside_its_outline() {
        #[rustfmt::skip]
        let ring = [
            255, 255, 255, 255,
            255, 0,   0,   255,
            255, 255, 255, 255,
        ];
        let c = contours(&ring, 4);
        assert_eq!(c.len(), 2);
        // The outline of the 4 x 3 block, corners cut at the edge midpoints: an octagon.
        assert_eq!(c[0].points.len(), 8);
        assert_eq!((c[0].hole, c[0].parent), (false, None));
        assert_eq!(c[0].signed_area(), 12.0 - 0.5);
        // The hole around the two unlit pixels: a hexagon, lit on its outside.
        assert_eq!((c[1].hole, c[1].parent, c[1].points.len()), (true, Some(0), 6));
        assert_eq!(c[1].signed_area(), -1.5);
    }

    #[test]
    fn saddles_join_diagonal_pixels_only_when_the_centre_is_lit() {
        assert_eq!(contours(&[255, 0, 0, 255], 2).len(), 2);
        assert_eq!(contours(&[200, 100, 100, 200], 2).len(), 1);
        assert_eq!(contours(&[200, 50, 50, 200], 2).len(), 2);
        // Interpolated points: 255 and 0 cross at the midpoint, 200 and 100 at 0.725.
        let joined = contours(&[200, 100, 100, 200], 2);
        assert!(joined[0].points.iter().any(|p| (p[0] - 1.225).abs() < 1e-12));
    }

    #[test]
    fn a_binary_disc_is_within_an_eighth_of_a_pixel_per_corner() {
        let n = 41;
        let pixels: Vec<u8> = (0..n * n)
            .map(|k| {
                let (x, y) = ((k % n) as f64 - 20.0, (k / n) as f64 - 20.0);
                if x * x + y * y <= 17.3 * 17.3 {
                    255
                } else {
                    0
                }
            })
            .collect();
        let c = contours(&pixels, n);
        assert_eq!(c.len(), 1);
        let lit = pixels.iter().filter(|&&v| v == 255).count() as f64;
        let corners = c[0].points.len() as f64;
        assert!((c[0].signed_area() - lit).abs() <= corners / 8.0);
        check(&pixels, n).unwrap();
    }

    /// Random gray or binary images, and binary unions of rectangles (long uniform runs, as
    /// in real layers).
    fn images() -> impl Strategy<Value = (usize, Vec<u8>)> {
        let noise = (1..30usize, 1..12usize, any::<bool>()).prop_flat_map(|(w, h, binary)| {
            let value = if binary {
                prop_oneof![Just(0u8), Just(255u8)].boxed()
            } else {
                any::<u8>().boxed()
            };
            (Just(w), prop::collection::vec(value, w * h))
        });
        let rect = (0..30usize, 0..12usize, 1..20usize, 1..8usize, any::<u8>());
        let blocks = (1..30usize, 1..12usize, prop::collection::vec(rect, 1..4)).prop_map(
            |(w, h, rects)| {
                let mut pixels = vec![0u8; w * h];
                for (x, y, a, b, v) in rects {
                    for r in y.min(h)..(y + b).min(h) {
                        for c in x.min(w)..(x + a).min(w) {
                            pixels[r * w + c] = v.max(128);
                        }
                    }
                }
                (w, pixels)
            },
        );
        prop_oneof![noise, blocks]
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(400))]

        #[test]
        fn contours_are_simple_disjoint_nested_and_hold_the_lit_area((w, pixels) in images()) {
            check(&pixels, w)?;
        }
    }
}
