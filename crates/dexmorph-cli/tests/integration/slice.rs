//! `dexmorph slice`: archives and folders of layers, the manifest, errors without output.

use std::io::Read;
use std::path::{Path, PathBuf};

use serde_json::Value;

use crate::support::{assert_bad_input, dexmorph};

/// An OBJ of the box `[lo, hi]`, outward-oriented.
fn box_obj(dir: &Path, lo: [f64; 3], hi: [f64; 3]) -> PathBuf {
    let mut text = String::new();
    for c in 0..8 {
        let p: Vec<f64> = (0..3).map(|k| if c >> k & 1 == 0 { lo[k] } else { hi[k] }).collect();
        text.push_str(&format!("v {} {} {}\n", p[0], p[1], p[2]));
    }
    let quads =
        [[0, 2, 3, 1], [4, 5, 7, 6], [0, 1, 5, 4], [2, 6, 7, 3], [0, 4, 6, 2], [1, 3, 7, 5]];
    for q in quads {
        text.push_str(&format!("f {} {} {}\n", q[0] + 1, q[1] + 1, q[2] + 1));
        text.push_str(&format!("f {} {} {}\n", q[0] + 1, q[2] + 1, q[3] + 1));
    }
    let path = dir.join("box.obj");
    std::fs::write(&path, text).unwrap();
    path
}

fn json_of(out: &std::process::Output) -> Value {
    assert_eq!(out.status.code(), Some(0), "stderr: {}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).expect("stdout is one JSON object")
}

fn decode_png(bytes: &[u8]) -> (u32, u32, Vec<u8>) {
    let mut reader = png::Decoder::new(std::io::Cursor::new(bytes)).read_info().unwrap();
    let mut out = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut out).unwrap();
    assert_eq!(info.color_type, png::ColorType::Grayscale);
    out.truncate(info.buffer_size());
    (info.width, info.height, out)
}

/// Pixel centres `x0 + (k + 1/2) p`, `k < count`, inside `[lo, hi]`.
fn centres_inside(x0: f64, p: f64, count: usize, lo: f64, hi: f64) -> usize {
    (0..count).filter(|&k| (lo..=hi).contains(&(x0 + (k as f64 + 0.5) * p))).count()
}

fn no_leftovers(dir: &Path) {
    let names: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert!(names.iter().all(|n| !n.ends_with(".tmp") && !n.ends_with(".old")), "{names:?}");
}

#[test]
fn slice_writes_a_zip_of_png_layers_and_its_manifest() {
    let dir = tempfile::tempdir().unwrap();
    let (lo, hi) = ([0.13, 0.21, 0.3], [1.07, 0.64, 1.3]);
    let model = box_obj(dir.path(), lo, hi);
    let zip_path = dir.path().join("layers.zip");
    let v = json_of(&dexmorph(&[
        "slice",
        model.to_str().unwrap(),
        "--layer-height",
        "0.25",
        "--pixel",
        "0.1",
        "-o",
        zip_path.to_str().unwrap(),
        "--json",
    ]));
    for key in ["rays", "intervals", "fragments", "volume", "unbalanced_rays", "bbox", "seconds"] {
        assert!(v.get(key).is_some(), "{key} missing: {v}");
    }
    assert_eq!(v["layers"], 4);
    assert_eq!(v["format"], "png");
    assert_eq!(v["image_size"], serde_json::json!([12, 7]));
    assert!((v["z0"].as_f64().unwrap() - 0.3).abs() < 1e-6);
    let bounds = &v["image_bounds"];
    let (x0, y0) = (bounds[0][0].as_f64().unwrap(), bounds[0][1].as_f64().unwrap());
    assert!((x0 - 0.0).abs() < 1e-12 && (y0 - 0.1).abs() < 1e-12, "{bounds}");

    let file = std::fs::File::open(&zip_path).unwrap();
    let mut zip = zip::ZipArchive::new(file).unwrap();
    assert_eq!(zip.len(), 5);
    assert_eq!(zip.by_index(0).unwrap().name().unwrap(), "manifest.json");
    let mut text = String::new();
    zip.by_name("manifest.json").unwrap().read_to_string(&mut text).unwrap();
    let manifest: Value = serde_json::from_str(&text).unwrap();
    assert_eq!(manifest["layers"], 4);
    assert_eq!(manifest["units"], "mm");
    assert_eq!(manifest["pixel"], 0.1);
    assert_eq!(manifest["layer_height"], 0.25);
    assert_eq!(manifest["image_size"], v["image_size"]);
    let lit_expected =
        centres_inside(x0, 0.1, 12, lo[0], hi[0]) * centres_inside(y0, 0.1, 7, lo[1], hi[1]);
    for name in manifest["files"].as_array().unwrap() {
        let mut bytes = Vec::new();
        zip.by_name(name.as_str().unwrap()).unwrap().read_to_end(&mut bytes).unwrap();
        let (w, h, pixels) = decode_png(&bytes);
        assert_eq!((w, h), (12, 7));
        assert!(pixels.iter().all(|&p| p == 0 || p == 255));
        assert_eq!(pixels.iter().filter(|&&p| p == 255).count(), lit_expected, "{name}");
    }
    no_leftovers(dir.path());
}

#[test]
fn slice_writes_svg_into_a_folder_and_replaces_only_a_previous_stack() {
    let dir = tempfile::tempdir().unwrap();
    let model = box_obj(dir.path(), [0.0, 0.0, 0.0], [1.0, 0.5, 1.0]);
    let m = model.to_str().unwrap();
    let folder = dir.path().join("stack");
    let out = format!("{}/", folder.display());
    let run = |h: &str| {
        dexmorph(&[
            "slice",
            m,
            "--layer-height",
            h,
            "--format",
            "svg",
            "--antialias",
            "2",
            "-o",
            &out,
            "--json",
        ])
    };
    let v = json_of(&run("0.25"));
    assert_eq!(v["layers"], 4);
    assert_eq!(v["antialias"], 2);
    let count = || std::fs::read_dir(&folder).unwrap().count();
    assert_eq!(count(), 5);
    let svg = std::fs::read_to_string(folder.join("layer-00003.svg")).unwrap();
    assert!(
        svg.contains("fill-rule=\"evenodd\"") && svg.contains("viewBox=\"0 0 1.1 0.6\""),
        "{svg}"
    );
    // A second run replaces the stack whole: no layer of the first run is left.
    assert_eq!(json_of(&run("0.5"))["layers"], 2);
    assert_eq!(count(), 3);
    // A folder holding anything else is refused and left as it was.
    std::fs::write(folder.join("notes.txt"), "mine").unwrap();
    assert_bad_input(&run("0.25"), "holds other files");
    assert_eq!(count(), 4);
    no_leftovers(dir.path());
}

#[test]
fn slice_rejects_bad_values_without_leaving_output() {
    let dir = tempfile::tempdir().unwrap();
    let model = box_obj(dir.path(), [0.0; 3], [1.0; 3]);
    let m = model.to_str().unwrap();
    let zip_path = dir.path().join("out.zip");
    let z = zip_path.to_str().unwrap();
    let cases: [(&[&str], &str); 9] = [
        (&["--layer-height", "0", "-o", z], "--layer-height"),
        (&["--layer-height", "-1", "-o", z], "--layer-height"),
        (&["--layer-height", "nan", "-o", z], "--layer-height"),
        (&["--layer-height", "0.1", "--pixel", "0", "-o", z], "--pixel"),
        (&["--layer-height", "0.1", "--antialias", "0", "-o", z], "--antialias 0"),
        (&["--layer-height", "0.1", "--antialias", "17", "-o", z], "between 1 and 16"),
        (&["--layer-height", "0.1", "-o", "out.png"], "expected a .zip archive or a folder"),
        (&["--layer-height", "0.1", "--pixel", "1e-5", "-o", z], "resource limit"),
        (&["--layer-height", "1e-8", "-o", z], "resource limit"),
    ];
    for (extra, needle) in cases {
        let mut args = vec!["slice", m];
        args.extend_from_slice(extra);
        assert_bad_input(&dexmorph(&args), needle);
        assert!(!zip_path.exists());
    }
    let missing = dir.path().join("missing.stl");
    assert_bad_input(
        &dexmorph(&["slice", missing.to_str().unwrap(), "--layer-height", "0.1", "-o", z]),
        "missing.stl",
    );
    assert!(!zip_path.exists());
    no_leftovers(dir.path());
}

#[cfg(unix)]
#[test]
fn ctrl_c_cancels_a_slice_without_leaving_output() {
    let dir = tempfile::tempdir().unwrap();
    let model = box_obj(dir.path(), [0.0; 3], [20.0, 20.0, 20.0]);
    let zip_path = dir.path().join("out.zip");
    // 40 000 layers of 402 x 402 pixels: far longer than the wait below.
    let child = std::process::Command::new(env!("CARGO_BIN_EXE_dexmorph"))
        .args(["slice", model.to_str().unwrap(), "--layer-height", "0.0005", "-o"])
        .arg(&zip_path)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_millis(1500));
    let sent = std::process::Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(sent.success());
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(130), "stderr: {err}");
    assert_eq!(err.trim_end(), "dexmorph: error: cancelled");
    assert!(!zip_path.exists());
    no_leftovers(dir.path());
}

#[test]
fn a_dex_grid_slices_as_its_mesh_does() {
    // In the slice frame it is used as it is; at another spacing it is resampled first.
    let dir = tempfile::tempdir().unwrap();
    let model = box_obj(dir.path(), [0.13, 0.21, 0.3], [1.07, 0.64, 1.3]);
    let dex = dir.path().join("box.dex");
    let m = model.to_str().unwrap();
    json_of(&dexmorph(&["dexelize", m, "-r", "0.1", "-o", dex.to_str().unwrap(), "--json"]));
    let slice = |input: &str, pixel: &str, out: &str| {
        let zip = dir.path().join(out);
        let mut args = vec!["slice", input, "--layer-height", "0.25", "-o"];
        args.push(zip.to_str().unwrap());
        args.extend(["--json", "--pixel", pixel]);
        json_of(&dexmorph(&args))
    };
    let d = dex.to_str().unwrap();
    let (from_mesh, from_dex) = (slice(m, "0.1", "mesh.zip"), slice(d, "0.1", "dex.zip"));
    for key in ["layers", "image_size", "image_bounds", "z0", "volume"] {
        assert_eq!(from_mesh[key], from_dex[key], "{key}");
    }
    let coarse = slice(d, "0.2", "coarse.zip");
    assert_eq!(coarse["layers"], 4);
    assert_eq!(coarse["pixel"], 0.2);
    let default = json_of(&dexmorph(&[
        "slice",
        d,
        "--layer-height",
        "0.25",
        "-o",
        dir.path().join("default.zip").to_str().unwrap(),
        "--json",
    ]));
    assert_eq!(default["pixel"], 0.1, "a grid slices at its own spacing by default");
}

#[test]
fn a_stack_has_no_empty_last_layer_and_says_its_sizes_and_dates() {
    // 0.9 high at layers of 0.4: a third layer would hold a quarter layer of solid, too
    // little to light a pixel.
    let dir = tempfile::tempdir().unwrap();
    let model = box_obj(dir.path(), [0.13, 0.21, 0.3], [1.07, 0.64, 1.2]);
    let zip_path = dir.path().join("layers.zip");
    let v = json_of(&dexmorph(&[
        "slice",
        model.to_str().unwrap(),
        "--layer-height",
        "0.4",
        "--pixel",
        "0.1",
        "-o",
        zip_path.to_str().unwrap(),
        "--json",
    ]));
    assert_eq!(v["layers"], 2);
    let mut zip = zip::ZipArchive::new(std::fs::File::open(&zip_path).unwrap()).unwrap();
    let mut text = String::new();
    zip.by_name("manifest.json").unwrap().read_to_string(&mut text).unwrap();
    let manifest: Value = serde_json::from_str(&text).unwrap();
    // The lowest point and the sizes as the decimals they are, without f32 or f64 noise.
    assert_eq!(manifest["z0"], 0.3, "{text}");
    assert_eq!(v["z0"], 0.3);
    assert_eq!(manifest["bbox"], serde_json::json!([[0.1, 0.2, 0.3], [1.1, 0.6, 1.2]]), "{text}");
    assert_eq!(manifest["image_bounds"], serde_json::json!([[0.0, 0.1], [1.2, 0.8]]), "{text}");
    for i in 0..zip.len() {
        let mut file = zip.by_index(i).unwrap();
        let date = file.last_modified().unwrap();
        assert!(date.year() >= 2025, "{} dated {date:?}", file.name().unwrap());
        if file.name().unwrap().ends_with(".png") {
            let mut bytes = Vec::new();
            file.read_to_end(&mut bytes).unwrap();
            let reader = png::Decoder::new(std::io::Cursor::new(&bytes)).read_info().unwrap();
            let dims = reader.info().pixel_dims.expect("a pHYs chunk");
            assert_eq!((dims.xppu, dims.yppu, dims.unit), (10_000, 10_000, png::Unit::Meter));
            let (_, _, pixels) = decode_png(&bytes);
            assert!(pixels.contains(&255), "{} is empty", file.name().unwrap());
        }
    }
}

#[test]
fn a_model_too_small_for_millimetres_is_warned_about_and_scales() {
    let dir = tempfile::tempdir().unwrap();
    let model = box_obj(dir.path(), [0.0; 3], [0.1; 3]);
    let m = model.to_str().unwrap();
    let run = |extra: &[&str]| {
        let zip = dir.path().join("layers.zip");
        let mut args = vec!["slice", m, "--layer-height", "0.05", "--pixel", "0.05", "--json"];
        args.extend(["-o", zip.to_str().unwrap()]);
        args.extend_from_slice(extra);
        dexmorph(&args)
    };
    let out = run(&[]);
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    let v = json_of(&out);
    assert_eq!(v["layers"], 2);
    let expected = "the model is 0.1 x 0.1 x 0.1 units across";
    assert!(err.starts_with("dexmorph: warning: ") && err.contains(expected), "{err}");
    assert!(err.contains("--scale 1000 (metres) or --scale 25.4 (inches)"), "{err}");
    let warnings = v["warnings"].as_array().expect("a warnings array");
    assert_eq!(warnings.len(), 1);
    assert!(warnings[0].as_str().unwrap().contains(expected), "{warnings:?}");
    // Scaled to 1 mm: 20 layers, no warning.
    let out = run(&["--scale", "10"]);
    assert!(out.stderr.is_empty(), "{}", String::from_utf8_lossy(&out.stderr));
    let v = json_of(&out);
    assert_eq!(v["layers"], 20);
    assert_eq!(v["warnings"].as_array().map(Vec::len), Some(0));
    assert!((v["bbox"][1][0].as_f64().unwrap() - 1.0).abs() < 1e-6, "{}", v["bbox"]);
}
