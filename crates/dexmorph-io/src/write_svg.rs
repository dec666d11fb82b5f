//! Vector layers: the contours of a slice layer as an SVG document in millimetres.

use std::io::Write;

use dexmorph::fabricate::layer_contours::Contour;

use crate::IoError;

/// Writes the contours of one layer image (`width x height` pixels of side `pixel`, in the
/// coordinates of [`dexmorph::fabricate::layer_contours`]) as an SVG 1.1 document.
///
/// The document is `width * pixel` by `height * pixel` millimetres (`width`/`height` in `mm`,
/// the `viewBox` in millimetres, so one user unit is one millimetre), with the image's
/// orientation: `x` to the right from the image's left edge, `y` down from its top edge.
/// Each outer contour becomes one `<path>` holding it and its holes, filled black with
/// `fill-rule="evenodd"`; `title` (escaped) goes into the `<title>` element.
pub fn write_layer_svg(
    mut w: impl Write,
    contours: &[Contour],
    width: usize,
    height: usize,
    pixel: f64,
    title: &str,
) -> Result<(), IoError> {
    if width == 0 || height == 0 || !(pixel > 0.0 && pixel.is_finite()) {
        return Err(IoError::Slices(format!(
            "an SVG layer needs a positive size and pixel, got {width} x {height} pixels of {pixel}"
        )));
    }
    let mm = |px: usize| number(px as f64 * pixel);
    let (wide, high) = (mm(width), mm(height));
    let mut text = String::new();
    text.push_str("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
    text.push_str(&format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" version=\"1.1\" width=\"{wide}mm\" \
         height=\"{high}mm\" viewBox=\"0 0 {wide} {high}\">\n"
    ));
    text.push_str(&format!("<title>{}</title>\n", quick_xml::escape::escape(title)));
    let mut holes: Vec<Vec<usize>> = vec![Vec::new(); contours.len()];
    for (i, c) in contours.iter().enumerate() {
        if let (true, Some(p)) = (c.hole, c.parent) {
            holes[p].push(i);
        }
    }
    for (i, outer) in contours.iter().enumerate().filter(|(_, c)| !c.hole) {
        text.push_str("<path fill=\"black\" fill-rule=\"evenodd\" d=\"");
        for (k, c) in
            std::iter::once(outer).chain(holes[i].iter().map(|&h| &contours[h])).enumerate()
        {
            if k > 0 {
                text.push(' ');
            }
            for (j, p) in c.points.iter().enumerate() {
                text.push(if j == 0 { 'M' } else { 'L' });
                text.push_str(&number(p[0] * pixel));
                text.push(' ');
                text.push_str(&number(p[1] * pixel));
            }
            text.push('Z');
        }
        text.push_str("\"/>\n");
    }
    text.push_str("</svg>\n");
    w.write_all(text.as_bytes()).map_err(IoError::WriteSlices)
}

/// A coordinate in millimetres to a nanometre, without trailing zeros.
fn number(x: f64) -> String {
    let s = format!("{x:.6}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    match s {
        "-0" | "" => "0".to_string(),
        s => s.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square(points: &[[f64; 2]], hole: bool, parent: Option<usize>) -> Contour {
        Contour { points: points.to_vec(), hole, parent }
    }

    #[test]
    fn islands_hold_their_holes_in_millimetres() {
        let outer = square(&[[0.5, 0.5], [3.5, 0.5], [3.5, 3.5], [0.5, 3.5]], false, None);
        let hole = square(&[[1.5, 1.5], [1.5, 2.5], [2.5, 2.5], [2.5, 1.5]], true, Some(0));
        let island = square(&[[1.8, 1.8], [2.2, 1.8], [2.2, 2.2]], false, Some(1));
        let mut out = Vec::new();
        write_layer_svg(&mut out, &[outer, hole, island], 4, 4, 0.05, "layer <0> & z").unwrap();
        let text = String::from_utf8(out).unwrap();
        assert!(
            text.contains("width=\"0.2mm\" height=\"0.2mm\" viewBox=\"0 0 0.2 0.2\""),
            "{text}"
        );
        assert!(text.contains("<title>layer &lt;0&gt; &amp; z</title>"));
        let paths: Vec<&str> = text.lines().filter(|l| l.starts_with("<path")).collect();
        assert_eq!(paths.len(), 2);
        assert!(
            paths[0].contains(
                "d=\"M0.025 0.025L0.175 0.025L0.175 0.175L0.025 0.175Z \
             M0.075 0.075L0.075 0.125L0.125 0.125L0.125 0.075Z\""
            ),
            "{}",
            paths[0]
        );
        assert!(paths[1].contains("d=\"M0.09 0.09L0.11 0.09L0.11 0.11Z\""), "{}", paths[1]);
        assert!(paths.iter().all(|p| p.contains("fill-rule=\"evenodd\"")));
    }

    #[test]
    fn numbers_are_short_and_bad_sizes_are_errors() {
        assert_eq!(number(1.0), "1");
        assert_eq!(number(-0.0000001), "0");
        assert_eq!(number(0.1 + 0.2), "0.3");
        assert_eq!(number(12.3456789), "12.345679");
        let err = write_layer_svg(Vec::new(), &[], 0, 3, 0.1, "").unwrap_err();
        assert!(err.to_string().starts_with("slices: an SVG layer needs"), "{err}");
        assert!(write_layer_svg(Vec::new(), &[], 3, 3, f64::NAN, "").is_err());
    }
}
