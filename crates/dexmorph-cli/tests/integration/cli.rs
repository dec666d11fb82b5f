//! The command-line contract: JSON keys, exit codes, one-line errors, no partial files.

use std::path::Path;

use serde_json::Value;

use crate::support::{assert_bad_input, dexmorph, files_in, models_dir};

fn json_of(out: &std::process::Output) -> Value {
    assert_eq!(out.status.code(), Some(0), "stderr: {}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).expect("stdout is one JSON object")
}

fn binary_stl(triangles: &[[[f32; 3]; 3]], declared: u32) -> Vec<u8> {
    let mut b = vec![0u8; 80];
    b[..5].copy_from_slice(b"solid");
    b.extend_from_slice(&declared.to_le_bytes());
    for t in triangles {
        b.extend_from_slice(&[0u8; 12]);
        for v in t {
            for c in v {
                b.extend_from_slice(&c.to_le_bytes());
            }
        }
        b.extend_from_slice(&[0u8; 2]);
    }
    b
}

const TETRA: [[[f32; 3]; 3]; 4] = [
    [[0.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]],
    [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]],
    [[0.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, 1.0, 0.0]],
    [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
];

#[test]
fn info_reports_the_unit_tetrahedron() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("tetra.stl");
    std::fs::write(&path, binary_stl(&TETRA, 4)).unwrap();
    let v = json_of(&dexmorph(&["info", path.to_str().unwrap(), "--json"]));
    assert_eq!(v["triangles"], 4);
    assert_eq!(v["vertices"], 4);
    assert_eq!(v["input_vertices"], 12);
    assert_eq!(v["closed"], true);
    assert_eq!(v["oriented"], true);
    assert!((v["volume"].as_f64().unwrap() - 1.0 / 6.0).abs() < 1e-12);
    assert_eq!(v["bbox"], serde_json::json!([[0.0, 0.0, 0.0], [1.0, 1.0, 1.0]]));
}

#[test]
fn dexelize_reports_the_stats_keys_and_applies_operations_in_order() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("tetra.stl");
    std::fs::write(&path, binary_stl(&TETRA, 4)).unwrap();
    let p = path.to_str().unwrap();
    let png = dir.path().join("depth.png");
    let v = json_of(&dexmorph(&[
        "dexelize",
        p,
        "-r",
        "0.01",
        "--json",
        "--segment-erode",
        "0.0475",
        "--segment-dilate",
        "0.0475",
        "--depth-map",
        png.to_str().unwrap(),
    ]));
    for key in ["rays", "intervals", "fragments", "volume", "unbalanced_rays", "bbox", "seconds"] {
        assert!(v.get(key).is_some(), "missing {key}: {v}");
    }
    for phase in ["load", "dexelize", "morphology", "write", "total"] {
        assert!(v["seconds"][phase].as_f64().unwrap() >= 0.0, "{phase}");
    }
    assert_eq!(v["operations"][0]["op"], "segment-erode");
    assert_eq!(v["operations"][1]["op"], "segment-dilate");
    // Opening along z by a segment of length 0.095 removes exactly the rays whose chord
    // 1 - x - y through the tetrahedron is at most 0.095, and keeps the others whole (the
    // chords are multiples of 0.01 on this grid, so none ties with the segment).
    let plain = json_of(&dexmorph(&["dexelize", p, "-r", "0.01", "--json"]));
    let (opened, whole) = (v["volume"].as_f64().unwrap(), plain["volume"].as_f64().unwrap());
    let f = &plain["frame"];
    let nu = f["nu"].as_u64().unwrap() as u32;
    let nw = f["nw"].as_u64().unwrap() as u32;
    let (x0, y0) = (f["origin"][0].as_f64().unwrap(), f["origin"][1].as_f64().unwrap());
    let mut removed = 0.0;
    for j in 0..nw {
        for i in 0..nu {
            let (x, y) = (x0 + (f64::from(i) + 0.5) * 0.01, y0 + (f64::from(j) + 0.5) * 0.01);
            let chord = 1.0 - x - y;
            if x > 0.0 && y > 0.0 && chord > 0.0 && chord <= 0.095 {
                removed += chord * 1e-4;
            }
        }
    }
    assert!(((whole - opened) - removed).abs() < 1e-6, "{whole} - {opened} vs {removed}");
    let bytes = std::fs::read(&png).unwrap();
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
    assert_eq!(u32::from_be_bytes(bytes[16..20].try_into().unwrap()), nu);
    assert_eq!(u32::from_be_bytes(bytes[20..24].try_into().unwrap()), nw);
}

#[test]
fn malformed_files_are_one_line_errors_without_output() {
    let dir = tempfile::tempdir().unwrap();
    let at = |name: &str, bytes: &[u8]| {
        let p = dir.path().join(name);
        std::fs::write(&p, bytes).unwrap();
        p
    };
    let mut nan = TETRA;
    nan[2][1][0] = f32::NAN;
    let mut truncated = binary_stl(&TETRA, 4);
    truncated.truncate(84 + 50 * 2 + 17);
    let cases = [
        (at("truncated.stl", &truncated), "STL"),
        (at("count.stl", &binary_stl(&TETRA, 7)), "7"),
        (at("nan.stl", &binary_stl(&nan, 4)), "non-finite"),
        (at("index.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n"), "9"),
        (at("header.stl", b"solid"), "STL"),
        (at("model.xyz", b"v 0 0 0\n"), "xyz"),
        (dir.path().join("missing.stl"), "missing.stl"),
    ];
    for (path, needle) in &cases {
        let out_png = dir.path().join("out.png");
        let out = dexmorph(&[
            "dexelize",
            path.to_str().unwrap(),
            "-r",
            "0.1",
            "--depth-map",
            out_png.to_str().unwrap(),
        ]);
        assert_bad_input(&out, needle);
        assert!(!out_png.exists(), "{}: partial output left", path.display());
        assert_bad_input(&dexmorph(&["info", path.to_str().unwrap()]), needle);
    }
    let leftovers: Vec<_> =
        std::fs::read_dir(dir.path()).unwrap().map(|e| e.unwrap().path()).collect();
    assert!(leftovers.iter().all(|p| !p.to_string_lossy().ends_with(".tmp")), "{leftovers:?}");
}

#[test]
fn bad_parameters_are_one_line_errors() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("tetra.stl");
    std::fs::write(&path, binary_stl(&TETRA, 4)).unwrap();
    let p = path.to_str().unwrap();
    let cases: [(&[&str], &str); 7] = [
        (&["-r", "0"], "resolution"),
        (&["-r", "-1"], "resolution"),
        (&["-r", "nan"], "resolution"),
        (&["-r", "0.1", "--segment-dilate", "-0.5"], "segment-dilate"),
        (&["-r", "0.1", "--segment-erode", "inf"], "segment-erode"),
        (&["-r", "0.1", "-d", "0,0,0"], "direction"),
        (&["-r", "1e-7"], "resource limit"),
    ];
    for (extra, needle) in cases {
        let mut args = vec!["dexelize", p];
        args.extend_from_slice(extra);
        assert_bad_input(&dexmorph(&args), needle);
    }
}

#[test]
fn empty_models_are_described_by_info_and_errors_elsewhere() {
    let Some(models) = models_dir() else { return };
    for path in files_in(&models.join("empty")) {
        let p = path.to_str().unwrap();
        let v = json_of(&dexmorph(&["info", p, "--json"]));
        assert_eq!((v["triangles"].as_u64(), v["format"].as_str()), (Some(0), Some("Stl")));
        let out = dexmorph(&["info", p]);
        assert_eq!(out.status.code(), Some(0));
        assert!(String::from_utf8_lossy(&out.stdout).contains("holds no triangles"));
        assert_bad_input(&dexmorph(&["dexelize", p, "-r", "1"]), "no triangles");
    }
}

#[test]
fn a_missing_file_is_named_with_its_os_error_once() {
    let dir = tempfile::tempdir().unwrap();
    for name in ["missing.stl", "missing.dex"] {
        let m = dir.path().join(name);
        let m = m.to_str().unwrap();
        let z = dir.path().join("out.zip");
        let runs: [Vec<&str>; 3] = [
            vec!["info", m],
            vec!["dexelize", m, "-r", "0.1"],
            vec!["slice", m, "--layer-height", "0.1", "-o", z.to_str().unwrap()],
        ];
        for args in runs {
            let out = dexmorph(&args);
            assert_bad_input(&out, name);
            let err = String::from_utf8_lossy(&out.stderr);
            assert_eq!(err.matches("(os error 2)").count(), 1, "{err}");
            assert_eq!(err.matches(name).count(), 1, "{err}");
        }
    }
}

#[test]
fn info_says_why_a_mesh_is_not_oriented_and_prints_no_negative_zero() {
    let dir = tempfile::tempdir().unwrap();
    let write = |name: &str, triangles: &[[[f32; 3]; 3]]| {
        let path = dir.path().join(name);
        std::fs::write(&path, binary_stl(triangles, triangles.len() as u32)).unwrap();
        path
    };
    let text = |path: &Path| {
        let out = dexmorph(&["info", path.to_str().unwrap()]);
        assert_eq!(out.status.code(), Some(0));
        String::from_utf8(out.stdout).unwrap()
    };
    let mut flipped = TETRA;
    flipped[3].swap(1, 2);
    let info = text(&write("flipped.stl", &flipped));
    assert!(info.contains("oriented    no (3 edges used twice in the same direction)"), "{info}");
    let info = text(&write("open.stl", &TETRA[..3]));
    assert!(info.contains("oriented    no (3 edges used by one triangle only)"), "{info}");
    // Every zero of the file is -0.0.
    let negative = TETRA.map(|t| t.map(|v| v.map(|c| if c == 0.0 { -0.0 } else { c })));
    let path = write("negative.stl", &negative);
    let info = text(&path);
    assert!(info.contains("bbox        [0.000000, 0.000000, 0.000000] .."), "{info}");
    assert!(!info.contains("-0"), "{info}");
    let out = dexmorph(&["info", path.to_str().unwrap(), "--json"]);
    assert!(!String::from_utf8_lossy(&out.stdout).contains("-0.0"));
    let p = path.to_str().unwrap();
    for args in [vec!["dexelize", p, "-r", "0.1", "-d", "-z"], vec!["dexelize", p, "-r", "0.1"]] {
        let out = dexmorph(&args);
        assert_eq!(out.status.code(), Some(0));
        assert!(!String::from_utf8_lossy(&out.stdout).contains("-0"), "{args:?}");
        let mut json = args.clone();
        json.push("--json");
        let out = dexmorph(&json);
        assert!(!String::from_utf8_lossy(&out.stdout).contains("-0.0"), "{json:?}");
    }
}

#[test]
fn scale_multiplies_the_model_and_is_recorded() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("tetra.stl");
    std::fs::write(&path, binary_stl(&TETRA, 4)).unwrap();
    let p = path.to_str().unwrap();
    let v = json_of(&dexmorph(&["info", p, "--json", "--scale", "25.4"]));
    assert_eq!(v["bbox"], serde_json::json!([[0.0, 0.0, 0.0], [25.4, 25.4, 25.4]]));
    assert_eq!(v["warnings"].as_array().map(Vec::len), Some(0));
    // 10 km across: implausible in millimetres.
    let out = dexmorph(&["info", p, "--json", "--scale", "1e7"]);
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(err.contains("10000000 x 10000000 x 10000000 units") && err.contains("5 m"), "{err}");
    assert_eq!(json_of(&out)["warnings"].as_array().map(Vec::len), Some(1));
    let dex = dir.path().join("tetra.dex");
    let d = dex.to_str().unwrap();
    let v = json_of(&dexmorph(&["dexelize", p, "-r", "0.5", "--scale", "10", "-o", d, "--json"]));
    assert!((v["volume"].as_f64().unwrap() - 1000.0 / 6.0).abs() < 20.0, "{}", v["volume"]);
    let v = json_of(&dexmorph(&["info", d, "--json"]));
    assert_eq!(
        v["metadata"]["operations"][0],
        serde_json::json!({"op": "scale", "radius": 10.0, "generators": []})
    );
    assert_bad_input(&dexmorph(&["info", d, "--scale", "2"]), "--scale applies to meshes");
    for bad in ["0", "-1", "nan", "inf"] {
        assert_bad_input(&dexmorph(&["dexelize", p, "-r", "0.1", "--scale", bad]), "--scale");
    }
    // Two samples across at 0.5: a warning, in the report too.
    let out = dexmorph(&["offset", p, "-r", "0.5", "--dilate", "0.5", "--json"]);
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(
        err.contains("the model is 1 x 1 x 1 units across") && err.contains("--scale"),
        "{err}"
    );
    assert_eq!(json_of(&out)["warnings"].as_array().map(Vec::len), Some(1));
}

#[test]
fn the_seconds_of_the_phases_add_up_to_the_total() {
    let dir = tempfile::tempdir().unwrap();
    let path = cube_stl(dir.path(), "cube.stl", 0.0, 4.0);
    let p = path.to_str().unwrap();
    let stl = dir.path().join("out.stl");
    let runs: [Vec<&str>; 3] = [
        vec!["offset", p, "-r", "0.02", "--shape", "truncated-octahedron", "--close", "0.2"],
        vec!["offset", p, "-r", "0.015", "--dilate", "0.2", "-o", stl.to_str().unwrap()],
        vec!["dexelize", p, "-r", "0.01", "--segment-dilate", "0.1", "-o", stl.to_str().unwrap()],
    ];
    for mut args in runs {
        args.push("--json");
        let v = json_of(&dexmorph(&args));
        let seconds = v["seconds"].as_object().unwrap();
        let total = seconds["total"].as_f64().unwrap();
        let sum: f64 =
            seconds.iter().filter(|(k, _)| *k != "total").map(|(_, s)| s.as_f64().unwrap()).sum();
        assert!(sum <= total + 1e-6, "{args:?}: {} > total", v["seconds"]);
        assert!(total - sum <= f64::max(0.05 * total, 0.05), "{args:?}: {}", v["seconds"]);
        assert!(total > 0.1, "{args:?}: a run too short to tell: {}", v["seconds"]);
    }
}

/// About 200 rays across the largest extent of a model.
fn resolution_for(path: &Path) -> String {
    let v = json_of(&dexmorph(&["info", path.to_str().unwrap(), "--json"]));
    let bbox = &v["bbox"];
    let ext = (0..3)
        .map(|k| bbox[1][k].as_f64().unwrap() - bbox[0][k].as_f64().unwrap())
        .fold(0.0, f64::max);
    format!("{}", ext / 200.0)
}

#[test]
fn defective_models_dexelize_by_default_and_strict_keeps_its_errors() {
    let Some(models) = models_dir() else { return };
    let mut refused = 0;
    for path in files_in(&models.join("defective")) {
        let p = path.to_str().unwrap();
        // 50 rays across (the Python tests hold the volumes to an oracle at finer spacings);
        // the soup's hundred caps make every ray walk near one: 25.
        let coarser = if p.ends_with("soup.stl") { 8.0 } else { 4.0 };
        let r = format!("{}", coarser * resolution_for(&path).parse::<f64>().unwrap());
        let auto = dexmorph(&["dexelize", p, "-r", &r, "--json"]);
        let err = String::from_utf8_lossy(&auto.stderr);
        assert_eq!(auto.status.code(), Some(0), "{p}: {err}");
        let v = json_of(&auto);
        assert_eq!(v["inside"]["asked"], "auto", "{p}");
        assert_eq!(v["unbalanced_rays"], 0, "{p}");
        if v["fragments"] == 0 {
            assert!(err.contains("the mesh encloses no interior"), "{p}: {err}");
        }
        let strict = dexmorph(&["dexelize", p, "-r", &r, "--json", "--inside", "strict"]);
        if strict.status.code() == Some(2) {
            let err = String::from_utf8_lossy(&strict.stderr);
            assert_eq!(err.trim_end().lines().count(), 1, "{err}");
            assert!(err.contains("unbalanced") && err.contains(p), "{err}");
            refused += 1;
        } else {
            assert_eq!(json_of(&strict)["inside"]["ran"], "strict", "{p}");
        }
    }
    assert!(refused >= 5, "only {refused} defective models refused by --inside strict");
}

#[test]
fn demo_writes_its_results() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let v = json_of(&dexmorph(&["demo", "-o", out.to_str().unwrap(), "--json"]));
    let summary: Value =
        serde_json::from_slice(&std::fs::read(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["shell"], v["shell"]);
    let shell = &v["shell"];
    let f = |x: &Value| x.as_f64().unwrap();
    // The XYZ cube's exact volume is 7938.68 mm^3 (models README); the shell is the solid
    // minus its erosion, which lies inside it; a 2 mm wall of a 20 mm cube leaves about 16^3.
    let (solid, core, wall) =
        (f(&shell["solid_volume"]), f(&shell["core_volume"]), f(&shell["shell_volume"]));
    assert!((solid - 7938.68).abs() / 7938.68 < 1e-3, "{solid}");
    assert!((solid - core - wall).abs() < 1e-6 * solid, "{solid} {core} {wall}");
    assert!((core - 16f64.powi(3)).abs() / 4096.0 < 0.03, "{core}");
    assert_eq!(shell["layers"], 400);
    // The block's slots of 0.3, 0.6 and 0.9 mm close (12 mm deep, 9 mm high: 194 mm^3 less
    // the dents a 0.6 mm ball leaves at their open ends); the 2 mm slot stays open.
    let closing = &v["closing"];
    let (before, after) = (f(&closing["volume_before"]), f(&closing["volume_after"]));
    assert!((before - 3016.8).abs() < 1e-3, "{before}");
    assert!((150.0..195.0).contains(&(after - before)), "{before} -> {after}");
    let closed = dexmorph_io::load_dex(&out.join("closed.dex")).unwrap();
    assert_eq!(closed.metadata.operations[0].op, "close");
    let g = &closed.grid;
    let fr = g.frame();
    // The rays through the middle of each slot (after k teeth of 4 and the slots before it):
    // the three narrow ones are filled up to the teeth's top, 12 mm, short of the dent the
    // ball leaves there (0.6 - sqrt(0.6^2 - 0.45^2) = 0.2 mm for the widest); the 2 mm one
    // meets the base only, 3 mm of solid.
    let mut x = 0.0;
    for (k, (width, solid)) in
        [(0.3, 12.0), (0.6, 12.0), (0.9, 12.0), (2.0, 3.0)].iter().enumerate()
    {
        x += 4.0;
        let (i, j, _) = fr.to_local([x + width / 2.0, 6.0, 0.0]);
        x += width;
        let ray = g.ray(j.round() as usize * fr.nu() + i.round() as usize);
        let length: f32 = ray.chunks_exact(2).map(|p| p[1] - p[0]).sum();
        let dent = if *solid > 3.0 { 0.25 } else { 0.1 };
        assert!(length <= solid + 0.01 && length >= solid - dent, "slot {k} ({width} mm): {ray:?}");
    }
    let mesh = json_of(&dexmorph(&["info", out.join("shell.stl").to_str().unwrap(), "--json"]));
    assert_eq!(mesh["closed"], true);
    assert!((f(&mesh["volume"]) - wall).abs() < 0.01 * wall, "{mesh}");
    for name in ["shell.png", "closing.png"] {
        assert_eq!(&std::fs::read(out.join(name)).unwrap()[..4], b"\x89PNG");
    }
    let zip = std::fs::File::open(out.join("shell-slices.zip")).unwrap();
    assert_eq!(zip::ZipArchive::new(zip).unwrap().len(), 401, "manifest and 400 layers");
    assert_eq!(v["files"].as_array().unwrap().len(), 6);
}

fn cube_stl(dir: &Path, name: &str, lo: f32, hi: f32) -> std::path::PathBuf {
    let c = |x: u8, y: u8, z: u8| [x, y, z].map(|b| if b == 0 { lo } else { hi });
    let quads = [
        [c(0, 0, 0), c(0, 1, 0), c(1, 1, 0), c(1, 0, 0)],
        [c(0, 0, 1), c(1, 0, 1), c(1, 1, 1), c(0, 1, 1)],
        [c(0, 0, 0), c(1, 0, 0), c(1, 0, 1), c(0, 0, 1)],
        [c(0, 1, 0), c(0, 1, 1), c(1, 1, 1), c(1, 1, 0)],
        [c(0, 0, 0), c(0, 0, 1), c(0, 1, 1), c(0, 1, 0)],
        [c(1, 0, 0), c(1, 1, 0), c(1, 1, 1), c(1, 0, 1)],
    ];
    let tris: Vec<[[f32; 3]; 3]> =
        quads.iter().flat_map(|q| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]]).collect();
    let path = dir.join(name);
    std::fs::write(&path, binary_stl(&tris, tris.len() as u32)).unwrap();
    path
}

#[test]
fn offset_by_a_tool_grows_the_box_exactly_and_reports_the_chain() {
    let dir = tempfile::tempdir().unwrap();
    let path = cube_stl(dir.path(), "cube.stl", 0.0, 1.0);
    let p = path.to_str().unwrap();
    // An axis tool of whole steps on a lattice box: the dilation is the exact grown box.
    let v = json_of(&dexmorph(&[
        "offset",
        p,
        "-r",
        "0.125",
        "--shape",
        "g:1,0,0;0,1,0;0,0,1",
        "--dilate",
        "0.25",
        "--json",
    ]));
    assert_eq!(v["volume"].as_f64().unwrap(), 1.5f64.powi(3));
    assert_eq!(v["bbox"], serde_json::json!([[-0.25, -0.25, -0.25], [1.25, 1.25, 1.25]]));
    assert_eq!(v["resamplings"], 0);
    assert_eq!(v["chain"].as_array().unwrap().len(), 3);
    // Whole steps: nothing rounded. The cube family's best fit at 0.3 is not whole steps.
    assert!(v["chain"].as_array().unwrap().iter().all(|s| s["rounding"] == 0.0));
    assert_eq!(v["operations"][0]["generators"].as_array().unwrap().len(), 3);
    for phase in ["load", "dexelize", "morphology", "total"] {
        assert!(v["seconds"][phase].as_f64().is_some(), "{phase}: {v}");
    }
    // Radius 0 is the identity; operations run in the order given.
    let id = json_of(&dexmorph(&["offset", p, "-r", "0.125", "--dilate", "0", "--json"]));
    assert_eq!(id["volume"].as_f64().unwrap(), 1.0);
    let oc = json_of(&dexmorph(&[
        "offset", p, "-r", "0.125", "--shape", "cube", "--open", "0.3", "--close", "0.2", "--json",
    ]));
    let ops: Vec<&str> =
        oc["operations"].as_array().unwrap().iter().map(|o| o["op"].as_str().unwrap()).collect();
    assert_eq!(ops, ["open", "close"]);
    let lateral = oc["chain"].as_array().unwrap().iter().filter(|s| s["method"] == "lattice");
    assert!(lateral.clone().count() >= 2);
    assert!(lateral.clone().all(|s| (0.0..=0.5).contains(&s["rounding"].as_f64().unwrap())));
    assert!(lateral.clone().any(|s| s["rounding"].as_f64().unwrap() > 0.0));
    let h = oc["operations"][0]["hausdorff_to_ball"].as_f64().unwrap();
    assert!((h - 0.3 * (3f64.sqrt() - 1.0) / (3f64.sqrt() + 1.0)).abs() < 1e-9, "{h}");
}

#[test]
fn offset_rejects_bad_shapes_and_radii() {
    let dir = tempfile::tempdir().unwrap();
    let path = cube_stl(dir.path(), "cube.stl", 0.0, 1.0);
    let p = path.to_str().unwrap();
    let cases: [(&[&str], &str); 7] = [
        (&["--dilate", "-1"], "--dilate"),
        (&["--erode", "nan"], "--erode"),
        (&["--shape", "g:0,0,0", "--dilate", "1"], "zero"),
        (&["--shape", "g:", "--dilate", "1"], "at least one generator"),
        (&["--shape", "g:1,2", "--dilate", "1"], "X,Y,Z"),
        (&["--shape", "blob", "--dilate", "1"], "unknown shape"),
        (&[], "at least one of"),
    ];
    for (extra, needle) in cases {
        let mut args = vec!["offset", p, "-r", "0.1"];
        args.extend_from_slice(extra);
        assert_bad_input(&dexmorph(&args), needle);
    }
}

#[test]
fn a_closed_stdout_is_not_a_panic() {
    // Regression: `dexmorph demo | head -3` panicked on the broken pipe.
    let dir = tempfile::tempdir().unwrap();
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_dexmorph"))
        .args(["demo", "-o", dir.path().join("out").to_str().unwrap()])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let out = child.wait_with_output().unwrap();
    assert!(out.stderr.is_empty(), "{}", String::from_utf8_lossy(&out.stderr));
    assert_ne!(out.status.code(), Some(101));
}
