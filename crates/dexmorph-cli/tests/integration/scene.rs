//! Scene files (`.json`) wherever a model is read: closed-form results of CSG of boxes,
//! transforms in place, every command, one-line errors naming the node, 10,000 nodes.
//!
//! The scenes of `scenes/` (beside this file) are written next to `cube.stl`, the unit cube
//! `[0, 1]^3`, which their transforms stretch into boxes.

use std::path::{Path, PathBuf};

use dexmorph::mesh::primitives::cuboid;
use serde_json::{json, Value};

use crate::support::{assert_bad_input, dexmorph};

/// The fixtures: name and text.
const SCENES: [(&str, &str); 8] = [
    ("union.json", include_str!("scenes/union.json")),
    ("difference.json", include_str!("scenes/difference.json")),
    ("moved.json", include_str!("scenes/moved.json")),
    ("turned.json", include_str!("scenes/turned.json")),
    ("turned-30.json", include_str!("scenes/turned-30.json")),
    ("dilated-union.json", include_str!("scenes/dilated-union.json")),
    ("shell.json", include_str!("scenes/shell.json")),
    ("disjoint.json", include_str!("scenes/disjoint.json")),
];

/// A folder holding `cube.stl` and every fixture scene.
fn scene_folder() -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    let mut bytes = Vec::new();
    dexmorph_io::write_stl(&mut bytes, &cuboid([0.0; 3], [1.0; 3])).unwrap();
    std::fs::write(dir.path().join("cube.stl"), bytes).unwrap();
    for (name, text) in SCENES {
        std::fs::write(dir.path().join(name), text).unwrap();
    }
    dir
}

fn json_of(out: &std::process::Output) -> Value {
    assert_eq!(out.status.code(), Some(0), "stderr: {}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).expect("stdout is one JSON object")
}

fn arg(path: &Path) -> &str {
    path.to_str().unwrap()
}

/// `dexmorph dexelize SCENE -r R --json` in `dir`.
fn dexelize(dir: &Path, scene: &str, r: &str) -> Value {
    json_of(&dexmorph(&["dexelize", arg(&dir.join(scene)), "-r", r, "--json", "-q"]))
}

fn bbox_of(v: &Value) -> [[f64; 3]; 2] {
    let b = &v["bbox"];
    [0, 1].map(|i| [0, 1, 2].map(|k| b[i][k].as_f64().unwrap()))
}

#[test]
fn csg_of_boxes_gives_closed_form_volumes_and_places() {
    let dir = scene_folder();
    // Boxes whose faces lie on the lattice of the rays: exact volumes and boxes.
    let exact = [
        // [0, 2] x [0, 1] x [0, 1] and [1, 3] x [0, 2] x [0, 1] overlap in a unit cube.
        ("union.json", 2.0 + 4.0 - 1.0, [[0.0, 0.0, 0.0], [3.0, 2.0, 1.0]]),
        // [0, 4]^2 x [0, 1] minus the column [1, 3]^2 through it.
        ("difference.json", 16.0 - 4.0, [[0.0, 0.0, 0.0], [4.0, 4.0, 1.0]]),
        ("moved.json", 1.0, [[10.0, 20.0, 30.0], [11.0, 21.0, 31.0]]),
        // [0, 2] x [0, 1] x [0, 1] turned by 90 degrees about z: (x, y) -> (-y, x).
        ("turned.json", 2.0, [[-1.0, 0.0, 0.0], [0.0, 2.0, 1.0]]),
        // The union dilated by the cube of half-side 0.25: the union of the dilated boxes.
        (
            "dilated-union.json",
            2.5 * 1.5 * 1.5 + 2.5 * 2.5 * 1.5 - 1.5 * 1.5 * 1.5,
            [[-0.25, -0.25, -0.25], [3.25, 2.25, 1.25]],
        ),
        // [0, 4]^2 x [0, 2] minus its erosion by the cube of half-side 0.5.
        ("shell.json", 32.0 - 3.0 * 3.0 * 1.0, [[0.0, 0.0, 0.0], [4.0, 4.0, 2.0]]),
    ];
    for (name, volume, bbox) in exact {
        let v = dexelize(dir.path(), name, "0.25");
        assert!((v["volume"].as_f64().unwrap() - volume).abs() < 1e-9, "{name}: {v}");
        assert_eq!(bbox_of(&v), bbox, "{name}");
        assert_eq!(v["unbalanced_rays"], 0);
    }
    // [0, 2] x [0, 1] x [0, 1] turned by 30 degrees about z: the volume to the sampling error
    // (the cells whose centre is misjudged lie within half a cell diagonal of the outline),
    // the box within a ray spacing.
    let d = 0.05;
    let v = dexelize(dir.path(), "turned-30.json", "0.05");
    let (c, s) = (30f64.to_radians().cos(), 30f64.to_radians().sin());
    let half_diagonal = d / 2f64.sqrt();
    let band = 6.0 * half_diagonal + std::f64::consts::PI * half_diagonal * half_diagonal;
    let volume = v["volume"].as_f64().unwrap();
    assert!((volume - 2.0).abs() <= band, "{volume} against 2 within {band}");
    let expected = [[-s, 0.0, 0.0], [2.0 * c, 2.0 * s + c, 1.0]];
    let got = bbox_of(&v);
    for i in 0..2 {
        for k in 0..3 {
            assert!((got[i][k] - expected[i][k]).abs() <= d, "{got:?} against {expected:?}");
        }
    }
}

#[test]
fn every_command_reads_a_scene_and_a_dex_output_records_it() {
    let dir = scene_folder();
    let p = |name: &str| dir.path().join(name);
    let union = p("union.json");

    let info = json_of(&dexmorph(&["info", arg(&union), "--json"]));
    assert_eq!(info["format"], "scene");
    assert_eq!(info["nodes"], 4, "the cube, two transforms, the union: {info}");
    assert_eq!(info["leaves"], 1);
    assert_eq!(info["bbox"], json!([[0.0, 0.0, 0.0], [3.0, 2.0, 1.0]]));
    let text = String::from_utf8(dexmorph(&["info", arg(&union)]).stdout).unwrap();
    assert!(text.contains("scene") && text.contains("4 (1 leaf"), "{text}");

    let grid = p("union.dex");
    let v =
        json_of(&dexmorph(&["dexelize", arg(&union), "-r", "0.25", "-o", arg(&grid), "--json"]));
    assert_eq!(v["volume"], 5.0);
    assert_eq!(v["scene"]["nodes"], 4);
    assert!(v["seconds"]["evaluate"].as_f64().is_some(), "{v}");
    let info = json_of(&dexmorph(&["info", arg(&grid), "--json"]));
    let compact: String = SCENES[0].1.split_whitespace().collect();
    assert_eq!(info["metadata"]["scene"], json!(compact));
    assert_eq!(info["metadata"]["source"], "union.json");

    // An offset of the scene, and an offset of its grid, which keeps the scene in its history.
    let tool = "g:1,0,0;0,1,0;0,0,1";
    let dilated = 2.5 * 1.5 * 1.5 + 2.5 * 2.5 * 1.5 - 1.5 * 1.5 * 1.5;
    for input in [&union, &grid] {
        let out = p("offset.dex");
        let v = json_of(&dexmorph(&[
            "offset",
            arg(input),
            "-r",
            "0.25",
            "--shape",
            tool,
            "--dilate",
            "0.25",
            "-o",
            arg(&out),
            "--json",
        ]));
        assert!((v["volume"].as_f64().unwrap() - dilated).abs() < 1e-9, "{v}");
        let info = json_of(&dexmorph(&["info", arg(&out), "--json"]));
        assert_eq!(info["metadata"]["scene"], json!(compact));
        assert_eq!(info["metadata"]["operations"][0]["op"], "dilate");
    }

    let layers = p("layers.zip");
    let v = json_of(&dexmorph(&[
        "slice",
        arg(&union),
        "--layer-height",
        "0.25",
        "--pixel",
        "0.25",
        "-o",
        arg(&layers),
        "--json",
    ]));
    assert_eq!(v["layers"], 4);
    assert_eq!(v["volume"], 5.0);

    let picture = p("union.png");
    json_of(&dexmorph(&["render", arg(&union), "-r", "0.25", "-o", arg(&picture), "--json"]));
    assert!(std::fs::read(&picture).unwrap().starts_with(b"\x89PNG"));
    let out = dexmorph(&["render", arg(&union), "-o", arg(&p("no.png"))]);
    assert_bad_input(&out, "union.json: a scene is drawn through dexels: pass --resolution");

    let mesh = p("union.stl");
    let v = json_of(&dexmorph(&["export", arg(&union), "-r", "0.25", "-o", arg(&mesh), "--json"]));
    assert_eq!(v["mesh"]["dexel_volume"], 5.0);
    assert!(v["mesh"]["triangles"].as_u64().unwrap() > 0);
    let out = dexmorph(&["export", arg(&union), "-o", arg(&mesh)]);
    assert_bad_input(&out, "union.json: --resolution is needed to evaluate a scene");
}

#[test]
fn an_empty_result_is_an_empty_grid_with_a_warning() {
    let dir = scene_folder();
    let disjoint = dir.path().join("disjoint.json");
    let info = json_of(&dexmorph(&["info", arg(&disjoint), "--json"]));
    assert_eq!(info["bbox"], Value::Null);
    let empty = dir.path().join("empty.dex");
    let out = dexmorph(&["dexelize", arg(&disjoint), "-r", "0.25", "-o", arg(&empty), "--json"]);
    let v = json_of(&out);
    assert_eq!((v["intervals"].as_u64(), v["volume"].as_f64()), (Some(0), Some(0.0)));
    let warning = "disjoint.json: the scene is empty";
    assert!(v["warnings"][0].as_str().unwrap().contains(warning), "{v}");
    assert!(String::from_utf8_lossy(&out.stderr).contains(warning));
    let info = json_of(&dexmorph(&["info", arg(&empty), "--json"]));
    assert_eq!((info["rays"].as_u64(), info["intervals"].as_u64()), (Some(36), Some(0)));
}

/// Writes `text` as `scene.json` beside the fixtures; returns its path.
fn bad_scene(dir: &Path, text: &str) -> PathBuf {
    let path = dir.join("scene.json");
    std::fs::write(&path, text).unwrap();
    path
}

#[test]
fn bad_scenes_are_one_line_errors_naming_the_file_and_the_node() {
    let dir = scene_folder();
    let cases = [
        (
            r#"{"difference": [{"mesh": "cube.stl"}, {"transform": {"mesh": "cube.stl"}, "rotate": [0, 30]}]}"#,
            "scene.json: /difference/1/transform: rotate needs 3 numbers",
        ),
        (
            r#"{"union": [{"mesh": "cube.stl"}], "color": "red"}"#,
            "scene.json: /union: unknown key 'color' (union takes no parameter)",
        ),
        (
            r#"{"dilate": {"mesh": "cube.stl"}, "radius": 1, "shap": "cube"}"#,
            "scene.json: /dilate: unknown key 'shap' (dilate takes radius, shape, fit, tolerance)",
        ),
        (
            r#"{"union": [{"mesh": "cube.stl"}, {"dilate": {"mesh": "parts/none.stl"}, "radius": 1}]}"#,
            "scene.json: /union/1/dilate/mesh: cannot read ",
        ),
        (
            r#"{"union": [{"mesh": "cube.stl"}, {"cube": 1}]}"#,
            "scene.json: /union/1: unknown kind 'cube'",
        ),
        (r#"{"shell": {"mesh": "cube.stl"}}"#, "scene.json: /shell: thickness is required"),
        (r#"{"erode": {"mesh": "cube.stl"}, "radius": -1}"#, "scene.json: /erode: radius -1"),
        (r#"{"union": [{"mesh": "cube.stl"}"#, "scene.json: invalid JSON: "),
    ];
    let outputs = ["out.zip", "out.png", "out.stl"].map(|name| dir.path().join(name));
    let [zip, png, stl] = outputs.each_ref().map(|p| arg(p));
    for (text, needle) in cases {
        let scene = bad_scene(dir.path(), text);
        let s = arg(&scene);
        let commands: [Vec<&str>; 6] = [
            vec!["info", s],
            vec!["dexelize", s, "-r", "0.25"],
            vec!["offset", s, "-r", "0.25", "--dilate", "0.5"],
            vec!["slice", s, "--layer-height", "0.25", "-o", zip],
            vec!["render", s, "-r", "0.25", "-o", png],
            vec!["export", s, "-r", "0.25", "-o", stl],
        ];
        for command in commands {
            assert_bad_input(&dexmorph(&command), needle);
        }
    }
    let missing = dir.path().join("parts/none.stl");
    let scene = bad_scene(dir.path(), r#"{"mesh": "parts/none.stl"}"#);
    let out = dexmorph(&["info", arg(&scene)]);
    assert_bad_input(&out, &format!("/mesh: cannot read {}: ", missing.display()));
    let scene = dir.path().join("union.json");
    let out = dexmorph(&["dexelize", arg(&scene), "-r", "0.25", "--scale", "2"]);
    assert_bad_input(&out, "union.json: --scale applies to meshes");
    for path in &outputs {
        assert!(!path.exists(), "{}", path.display());
    }
}

#[test]
fn ten_thousand_nodes_go_through_dexelize() {
    let dir = scene_folder();
    // A union of 100 x 100 boxes of side 0.5, one unit apart, each a transform of the cube.
    // (Written as text: `json!` would sort the keys, and the first key names the kind.)
    let boxes: Vec<String> = (0..10_000)
        .map(|k| {
            let (i, j) = (k % 100, k / 100);
            format!(r#"{{"transform": {{"mesh": "cube.stl"}}, "scale": 0.5, "translate": [{i}, {j}, 0]}}"#)
        })
        .collect();
    let flat = format!(r#"{{"union": [{}]}}"#, boxes.join(", "));
    std::fs::write(dir.path().join("flat.json"), flat).unwrap();
    let v = dexelize(dir.path(), "flat.json", "0.25");
    assert_eq!(v["scene"]["nodes"], 1 + 10_000 + 1);
    assert_eq!(v["volume"], 10_000.0 * 0.125);
    assert_eq!(v["bbox"], json!([[0.0, 0.0, 0.0], [99.5, 99.5, 0.5]]));
    // 10,000 transforms nested in each other, each moving the cube by 1/1024 along x.
    let mut deep = String::from(r#"{"mesh": "cube.stl"}"#);
    for _ in 1..10_000 {
        deep = format!(r#"{{"transform": {deep}, "translate": [0.0009765625, 0, 0]}}"#);
    }
    std::fs::write(dir.path().join("deep.json"), deep).unwrap();
    let v = dexelize(dir.path(), "deep.json", "0.25");
    assert_eq!(v["scene"]["nodes"], 10_000);
    assert_eq!(v["volume"], 1.0);
    let x0 = 9_999.0 / 1024.0;
    let info = json_of(&dexmorph(&["info", arg(&dir.path().join("deep.json")), "--json"]));
    assert_eq!(info["bbox"], json!([[x0, 0.0, 0.0], [x0 + 1.0, 1.0, 1.0]]));
}
