//! Implicit solids, TPMS and voxel files wherever a model is read: volumes against closed
//! forms (the ball, half a gyroid's box, a gyroid sheet's area times its thickness, a voxel
//! count times the voxel's volume), the voxel options and their one-line errors.

use std::path::Path;

use serde_json::Value;

use crate::support::{assert_bad_input, dexmorph};

#[path = "../../../dexmorph-io/tests/common/write_npy.rs"]
mod test_npy;

fn json_of(out: &std::process::Output) -> Value {
    assert_eq!(out.status.code(), Some(0), "stderr: {}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).expect("stdout is one JSON object")
}

fn s(path: &Path) -> &str {
    path.to_str().unwrap()
}

fn number(v: &Value, key: &str) -> f64 {
    v[key].as_f64().unwrap_or_else(|| panic!("no {key} in {v}"))
}

/// The fixture scene `name` written into `dir`.
fn scene(dir: &Path, name: &str, text: &str) -> std::path::PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

/// A `.npy` file of unsigned bytes, indexed `[i, j, k]` (x, y, z), by `value`.
fn write_npy(path: &Path, shape: [usize; 3], value: impl Fn(usize, usize, usize) -> u8) {
    let data: Vec<u8> = (0..shape[0])
        .flat_map(|i| (0..shape[1]).flat_map(move |j| (0..shape[2]).map(move |k| (i, j, k))))
        .map(|(i, j, k)| value(i, j, k))
        .collect();
    test_npy::write_npy(path, shape, &data);
}

/// An L of voxels in a 3 x 4 x 5 array: the slab i = 0 and the slab k < 2 (label 1), the
/// rest 0 but one voxel of label 2.
fn l_shape(i: usize, j: usize, k: usize) -> u8 {
    if i == 0 || k < 2 {
        1
    } else if (i, j, k) == (2, 3, 4) {
        2
    } else {
        0
    }
}

/// Voxels of label 1 in [`l_shape`]: 4 x 5 in the slab i = 0, 2 x 4 x 2 more below k = 2.
const L_COUNT: usize = 4 * 5 + 2 * 4 * 2;

#[test]
fn an_implicit_ball_has_the_volume_of_the_ball() {
    let dir = tempfile::tempdir().unwrap();
    let path = scene(dir.path(), "ball.json", include_str!("scenes/implicit-ball.json"));
    let v = json_of(&dexmorph(&["dexelize", s(&path), "-r", "0.05", "--json", "-q"]));
    let ball = 4.0 / 3.0 * std::f64::consts::PI;
    // Exact along each ray; across the rays, the disc sampled at the ray centres.
    let volume = number(&v, "volume");
    assert!((volume - ball).abs() < 0.01 * ball, "{volume} against {ball}");
    let b = &v["bbox"];
    for k in 0..3 {
        assert!(b[0][k].as_f64().unwrap() > -1.0 - 1e-6, "{b}");
        assert!(b[1][k].as_f64().unwrap() < 1.0 + 1e-6, "{b}");
    }
}

#[test]
fn a_gyroid_fills_half_its_box_and_its_sheet_is_its_area_times_the_thickness() {
    let dir = tempfile::tempdir().unwrap();
    // The two labyrinths of the gyroid are congruent: each fills half of any whole cells.
    let path = scene(dir.path(), "gyroid.json", include_str!("scenes/gyroid.json"));
    let v = json_of(&dexmorph(&["dexelize", s(&path), "-r", "0.1", "--json", "-q"]));
    let volume = number(&v, "volume");
    assert!((volume - 32.0).abs() < 0.01 * 32.0, "{volume}");
    // The gyroid of period a has the area 3.09 a^2 in a cell (its level-set approximation
    // too, within 0.1%); its mean curvature is zero, so the sheet's volume is the area times
    // the thickness to second order; a zonotope fitted outside the ball thickens it a little.
    let path = scene(dir.path(), "sheet.json", include_str!("scenes/gyroid-sheet.json"));
    let v = json_of(&dexmorph(&["dexelize", s(&path), "-r", "0.05", "--json", "-q"]));
    let volume = number(&v, "volume");
    let expected = 3.0915 * 4.0 * 0.3;
    assert!(volume > 0.95 * expected && volume < 1.2 * expected, "{volume} against {expected}");
}

#[test]
fn a_voxel_file_is_a_model_of_every_command() {
    let dir = tempfile::tempdir().unwrap();
    let npy = dir.path().join("part.npy");
    write_npy(&npy, [3, 4, 5], l_shape);
    let voxel = ["--spacing", "0.5,1,2", "--origin", "0,0,0", "--label", "1"];
    let with = |args: &[&str]| {
        let mut all: Vec<&str> = args.to_vec();
        all.extend(voxel);
        all.extend(["--json", "-q"]);
        json_of(&dexmorph(&all))
    };
    let info = with(&["info", s(&npy)]);
    assert_eq!(info["format"], "voxels");
    assert_eq!(info["dims"], serde_json::json!([3, 4, 5]));
    assert_eq!(info["spacing"], serde_json::json!([0.5, 1.0, 2.0]));
    assert_eq!(info["inside_voxels"], L_COUNT);
    assert_eq!(info["mode"], "cubes");
    let affine = &info["affine"];
    assert_eq!(affine[0], serde_json::json!([0.5, 0.0, 0.0, 0.0]), "{affine}");
    assert_eq!(affine[2], serde_json::json!([0.0, 0.0, 2.0, 0.0]), "{affine}");
    // Voxel centres at the spacing from the origin, each voxel half a spacing around.
    assert_eq!(info["bbox"], serde_json::json!([[-0.25, -0.5, -1.0], [1.25, 3.5, 9.0]]));

    // Cubes are exact along the rays; across them, their faces fall between ray centres.
    let cell = 0.5 * 1.0 * 2.0;
    let volume = L_COUNT as f64 * cell;
    for direction in ["z", "x", "-y"] {
        let v = with(&["dexelize", s(&npy), "-r", "0.25", "-d", direction]);
        assert!((number(&v, "volume") - volume).abs() < 1e-5, "{direction}: {v}");
        assert_eq!(v["voxels"]["inside_voxels"], L_COUNT, "{v}");
    }
    // The resolution of export defaults to the smallest voxel side.
    let out = dir.path().join("part.stl");
    let v = with(&["export", s(&npy), "-o", s(&out)]);
    assert_eq!(v["frame"]["delta"], 0.5, "{v}");
    // The mesh of the dexels: their volume within its bound of the surface cubes.
    let mesh = &v["mesh"];
    assert!((number(mesh, "dexel_volume") - volume).abs() < 1e-5, "{v}");
    assert!((number(mesh, "volume") - volume).abs() <= number(mesh, "volume_bound"), "{v}");
    // A threshold of 1 takes the voxel of label 2 too; --scale 2 makes every voxel 8 times.
    let v = json_of(&dexmorph(&[
        "dexelize",
        s(&npy),
        "-r",
        "0.5",
        "--spacing",
        "0.5,1,2",
        "--origin",
        "0,0,0",
        "--threshold",
        "1",
        "--scale",
        "2",
        "--json",
        "-q",
    ]));
    let scaled = (L_COUNT + 1) as f64 * cell * 8.0;
    assert!((number(&v, "volume") - scaled).abs() < 1e-4, "{v}");
    let v = with(&["offset", s(&npy), "-r", "0.25", "--dilate", "0", "--method", "dexel"]);
    assert!((number(&v, "volume") - volume).abs() < 1e-5, "{v}");
    let sliced = dir.path().join("layers.zip");
    let v = with(&["slice", s(&npy), "--layer-height", "1", "-o", s(&sliced)]);
    assert!((number(&v, "volume") - volume).abs() < 1e-5, "{v}");
}

#[test]
fn a_scene_moves_a_voxel_leaf_read_beside_it() {
    let dir = tempfile::tempdir().unwrap();
    write_npy(&dir.path().join("part.npy"), [3, 4, 5], l_shape);
    let path = scene(dir.path(), "moved.json", include_str!("scenes/voxels-moved.json"));
    let v = json_of(&dexmorph(&["dexelize", s(&path), "-r", "0.25", "--json", "-q"]));
    assert!((number(&v, "volume") - L_COUNT as f64).abs() < 1e-5, "{v}");
    let b = &v["bbox"];
    assert!((b[0][0].as_f64().unwrap() - 9.75).abs() < 1e-6, "{b}");
    assert!((b[1][2].as_f64().unwrap() - 9.0).abs() < 1e-6, "{b}");
}

#[test]
fn voxel_options_and_files_fail_in_one_line() {
    let dir = tempfile::tempdir().unwrap();
    let npy = dir.path().join("part.npy");
    write_npy(&npy, [3, 4, 5], l_shape);
    let out = dexmorph(&["dexelize", s(&npy), "-r", "0.5"]);
    assert_bad_input(&out, "a .npy file holds no geometry: pass --spacing X,Y,Z");
    let out = dexmorph(&["info", s(&npy), "--spacing", "1,1,1"]);
    assert_bad_input(&out, "--origin X,Y,Z");
    let out = dexmorph(&["info", s(&npy), "--spacing", "1,0,1", "--origin", "0,0,0"]);
    assert_bad_input(&out, "--spacing 1,0,1 must be 3 positive lengths");
    let both = ["--spacing", "1,1,1", "--origin", "0,0,0", "--threshold", "1", "--label", "1"];
    let out = dexmorph(&[&["info", s(&npy)][..], &both[..]].concat());
    assert_bad_input(&out, "--threshold and --label exclude each other");
    let stl = dir.path().join("cube.stl");
    let mut bytes = Vec::new();
    let cube = dexmorph::mesh::primitives::cuboid([0.0; 3], [1.0; 3]);
    dexmorph_io::write_stl(&mut bytes, &cube).unwrap();
    std::fs::write(&stl, bytes).unwrap();
    let out = dexmorph(&["info", s(&stl), "--threshold", "0.5"]);
    assert_bad_input(&out, "--threshold, --label, --spacing, --origin and --voxel-mode apply");
    let unknown = dir.path().join("scan.vox");
    std::fs::write(&unknown, b"VOX 150").unwrap();
    let out = dexmorph(&["info", s(&unknown)]);
    assert_bad_input(&out, "unknown format '.vox' (expected .stl, .obj, .ply, .3mf, .dex, a voxel");
    let missing = dir.path().join("none.nii.gz");
    assert_bad_input(&dexmorph(&["info", s(&missing)]), "none.nii.gz");
    // A scene's voxel and implicit leaves fail with their node's path.
    let cases = [
        (
            r#"{"union": [{"voxels": "part.npy"}]}"#,
            "/union/0/voxels: a .npy file holds no geometry",
        ),
        (r#"{"implicit": "x^2 - 1"}"#, "/implicit: box is required: an implicit needs a box"),
        (r#"{"gyroid": 2}"#, "/gyroid: box is required: a gyroid needs a box"),
        (
            r#"{"difference": [{"sphere": 1}, {"implicit": "x +* y", "box": [[0, 0, 0], [1, 1, 1]]}]}"#,
            "/difference/1/implicit: ",
        ),
    ];
    for (text, needle) in cases {
        let path = scene(dir.path(), "bad.json", text);
        let out = dexmorph(&["dexelize", s(&path), "-r", "0.5"]);
        assert_bad_input(&out, needle);
    }
    let path =
        scene(dir.path(), "bad.json", r#"{"implicit": "x +* y", "box": [[0, 0, 0], [1, 1, 1]]}"#);
    let err = String::from_utf8_lossy(&dexmorph(&["info", s(&path)]).stderr).into_owned();
    assert!(err.contains("column"), "{err}");
}
