//! `dexmorph render`: real pictures of the requested size, silhouettes of the right area,
//! and bad input refused with exit 2 and no file.

use std::f64::consts::PI;
use std::path::Path;

use dexmorph::mesh::primitives::cuboid;
use serde_json::Value;

use crate::support::{assert_bad_input, dexmorph, models_dir};

/// A binary STL of the box `[0, 0, 0]..e`.
fn box_stl(path: &Path, e: [f64; 3]) {
    let b = cuboid([0.0; 3], e);
    let mut bytes = vec![0u8; 80];
    bytes.extend_from_slice(&(b.triangles.len() as u32).to_le_bytes());
    for t in &b.triangles {
        bytes.extend_from_slice(&[0u8; 12]);
        for &v in t {
            for c in b.vertices[v as usize] {
                bytes.extend_from_slice(&(c as f32).to_le_bytes());
            }
        }
        bytes.extend_from_slice(&[0u8; 2]);
    }
    std::fs::write(path, bytes).unwrap();
}

/// Width, height and RGBA pixels of a PNG file.
fn read_png(path: &Path) -> (u32, u32, Vec<u8>) {
    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(path).unwrap()));
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut buf).unwrap();
    assert_eq!(info.color_type, png::ColorType::Rgba);
    assert_eq!(info.bit_depth, png::BitDepth::Eight);
    buf.truncate(info.buffer_size());
    (info.width, info.height, buf)
}

/// Runs `dexmorph render ... --json` and returns the JSON and the picture.
fn render(args: &[&str], out: &Path) -> (Value, (u32, u32, Vec<u8>)) {
    let mut all = vec!["render"];
    all.extend_from_slice(args);
    all.extend_from_slice(&["-o", out.to_str().unwrap(), "--json", "--quiet"]);
    let run = dexmorph(&all);
    assert_eq!(run.status.code(), Some(0), "{}", String::from_utf8_lossy(&run.stderr));
    let json: Value = serde_json::from_slice(&run.stdout).unwrap();
    (json, read_png(out))
}

/// The covered area of a picture in model units: alpha over 255, times the pixel area.
fn lit_area(json: &Value, pixels: &[u8]) -> f64 {
    let pixel = json["pixel"].as_f64().unwrap();
    let alpha: f64 = pixels.chunks_exact(4).map(|p| f64::from(p[3])).sum();
    alpha / 255.0 * pixel * pixel
}

#[test]
fn a_picture_has_the_requested_size_and_a_transparent_background() {
    let dir = tempfile::tempdir().unwrap();
    let (model, png) = (dir.path().join("box.stl"), dir.path().join("box.png"));
    box_stl(&model, [2.0, 1.0, 1.0]);
    let m = model.to_str().unwrap();
    let (json, (w, h, px)) = render(&[m, "--size", "320x200"], &png);
    assert_eq!((w, h), (320, 200));
    assert_eq!((json["width"].as_u64(), json["height"].as_u64()), (Some(320), Some(200)));
    assert_eq!(px[..4], [0, 0, 0, 0], "the corner is background");
    assert!(px.chunks_exact(4).any(|p| p[3] == 255), "the box is opaque");
    // A turntable of 4 is a 2 x 2 sheet; a comparison puts two pictures side by side, with
    // a caption strip below.
    let (_, (w, h, _)) = render(&[m, "--size", "100", "--turntable", "4"], &png);
    assert_eq!((w, h), (200, 200));
    let (json, (w, h, _)) = render(&[m, "--size", "100", "--compare", m, "--view", "top"], &png);
    assert_eq!(w, 200);
    assert!(h > 100);
    assert_eq!(json["solids"].as_array().unwrap().len(), 2);
}

#[test]
fn a_box_from_the_top_is_a_rectangle_of_its_size() {
    let dir = tempfile::tempdir().unwrap();
    let (model, png) = (dir.path().join("box.stl"), dir.path().join("box.png"));
    box_stl(&model, [2.0, 1.0, 1.0]);
    // From the top, through dexels, and from the front of the box taken as y-up: the same
    // 2 x 1 rectangle.
    let cases = [
        &["--view", "top"][..],
        &["--view", "top", "--resolution", "0.05"][..],
        &["--view", "front", "--up", "y"][..],
    ];
    for extra in cases {
        let mut args = vec![model.to_str().unwrap(), "--size", "200x100"];
        args.extend_from_slice(extra);
        let (json, (w, h, px)) = render(&args, &png);
        let pixel = json["pixel"].as_f64().unwrap();
        // The box fills the picture but for the margin: 2 / pixel by 1 / pixel pixels.
        let opaque: Vec<(u32, u32)> = (0..h)
            .flat_map(|y| (0..w).map(move |x| (x, y)))
            .filter(|&(x, y)| px[4 * (y * w + x) as usize + 3] == 255)
            .collect();
        let xs = opaque.iter().map(|p| p.0);
        let ys = opaque.iter().map(|p| p.1);
        let (x0, x1) = (xs.clone().min().unwrap(), xs.max().unwrap());
        let (y0, y1) = (ys.clone().min().unwrap(), ys.max().unwrap());
        let (bw, bh) = (f64::from(x1 - x0 + 1), f64::from(y1 - y0 + 1));
        assert!((bw - 2.0 / pixel).abs() <= 2.0 && (bh - 1.0 / pixel).abs() <= 2.0, "{bw}x{bh}");
        assert_eq!(opaque.len() as f64, bw * bh, "the opaque pixels form a rectangle");
        assert!((lit_area(&json, &px) - 2.0).abs() < 2.0 * 3.0 * pixel, "{extra:?}");
    }
}

#[test]
fn the_unit_sphere_silhouette_has_the_area_of_its_disc() {
    let Some(models) = models_dir() else { return };
    let sphere = models.join("cad/unit_sphere.STL");
    let dir = tempfile::tempdir().unwrap();
    let png = dir.path().join("sphere.png");
    let s = sphere.to_str().unwrap();
    // The mesh's silhouette is 0.5% smaller than the disc (its vertices lie on the sphere);
    // the dexel volume's, seen obliquely, is larger than the mesh's by about a quarter cell
    // along the rim, where the corners of the boxes stick out (0.8% at 0.01, 1.6% at 0.02).
    for view in ["iso", "front", "top", "0.3,-0.8,0.52"] {
        for extra in [&[][..], &["--resolution", "0.01"][..]] {
            let mut args = vec![s, "--view", view, "--size", "300", "--antialias", "2"];
            args.extend_from_slice(extra);
            let (json, (_, _, px)) = render(&args, &png);
            let area = lit_area(&json, &px);
            assert!((area / PI - 1.0).abs() < 0.01, "{view} {extra:?}: {area} vs pi");
        }
    }
}

#[test]
fn bad_input_exits_2_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let model = dir.path().join("box.stl");
    box_stl(&model, [1.0; 3]);
    let m = model.to_str().unwrap();
    let png = dir.path().join("out.png");
    let o = png.to_str().unwrap();
    let jpg = dir.path().join("out.jpg");
    let cases: [(&[&str], &str); 10] = [
        (&[m, "-o", o, "--view", "sideways"], "--view 'sideways'"),
        (&[m, "-o", o, "--view", "0,0,0"], "--view '0,0,0'"),
        (&[m, "-o", o, "--size", "0"], "--size '0'"),
        (&[m, "-o", o, "--size", "12x"], "--size '12x'"),
        (&[m, "-o", o, "--size", "100000"], "resource limit"),
        (&[m, "-o", o, "--size", "9000", "--antialias", "8"], "resource limit"),
        (
            &[m, "-o", o, "--size", "4000", "--turntable", "16", "--antialias", "1"],
            "resource limit",
        ),
        (&[m, "-o", o, "--turntable", "0"], "--turntable 0"),
        (&[m, "-o", jpg.to_str().unwrap()], ".png"),
        (&["missing.stl", "-o", o], "missing.stl"),
    ];
    for (args, needle) in cases {
        let mut all = vec!["render"];
        all.extend_from_slice(args);
        assert_bad_input(&dexmorph(&all), needle);
        assert!(std::fs::read_dir(dir.path()).unwrap().count() == 1, "{args:?} left a file");
    }
}

#[test]
fn dex_grids_render_and_compare_with_their_recorded_operations() {
    // A grid file renders through dexels as the mesh does; compared with its dilation, the
    // bigger solid covers more of the picture at the same scale.
    let dir = tempfile::tempdir().unwrap();
    let (model, png) = (dir.path().join("box.stl"), dir.path().join("cmp.png"));
    box_stl(&model, [2.0, 1.0, 1.0]);
    let (a, b) = (dir.path().join("a.dex"), dir.path().join("b.dex"));
    let m = model.to_str().unwrap();
    let run = |args: &[&str]| {
        let out = dexmorph(args);
        assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    };
    run(&["dexelize", m, "-r", "0.05", "-o", a.to_str().unwrap()]);
    let (a, b) = (a.to_str().unwrap(), b.to_str().unwrap());
    run(&["offset", a, "-r", "0.05", "--shape", "cube", "--dilate", "0.25", "-o", b]);
    let (single, (_, _, px)) = render(&[a, "--view", "top", "--size", "200x100"], &png);
    assert_eq!(single["solids"][0]["kind"], "grid");
    assert!((lit_area(&single, &px) - 2.0).abs() < 0.1, "{}", lit_area(&single, &px));
    let (json, (w, h, px)) =
        render(&[a, "--compare", b, "--view", "top", "--size", "200x100"], &png);
    assert_eq!(json["solids"][1]["kind"], "grid");
    assert_eq!(w, 400);
    let alpha = |x0: u32, x1: u32| -> u32 {
        (0..100.min(h))
            .flat_map(|y| (x0..x1).map(move |x| (x, y)))
            .filter(|&(x, y)| px[4 * (y * w + x) as usize + 3] > 0)
            .count() as u32
    };
    assert!(alpha(200, 400) > alpha(0, 200), "the dilated box is the bigger one");
}
