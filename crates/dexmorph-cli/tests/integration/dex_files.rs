//! `.dex` files through the command line: every command reads them, `dexelize` and `offset`
//! write them (`-o`) with their history, and damaged files are one-line errors that leave no
//! output behind.

use std::path::{Path, PathBuf};
use std::process::Output;

use serde_json::{json, Value};

use crate::support::{assert_bad_input, dexmorph, models_dir};

fn json_of(out: &Output) -> Value {
    assert_eq!(out.status.code(), Some(0), "stderr: {}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).expect("stdout is one JSON object")
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// A closed binary STL of the box `[lo, hi]^3`.
fn cube_stl(dir: &Path, lo: f32, hi: f32) -> PathBuf {
    let c = |x: u8, y: u8, z: u8| [x, y, z].map(|b| if b == 0 { lo } else { hi });
    let quads = [
        [c(0, 0, 0), c(0, 1, 0), c(1, 1, 0), c(1, 0, 0)],
        [c(0, 0, 1), c(1, 0, 1), c(1, 1, 1), c(0, 1, 1)],
        [c(0, 0, 0), c(1, 0, 0), c(1, 0, 1), c(0, 0, 1)],
        [c(0, 1, 0), c(0, 1, 1), c(1, 1, 1), c(1, 1, 0)],
        [c(0, 0, 0), c(0, 0, 1), c(0, 1, 1), c(0, 1, 0)],
        [c(1, 0, 0), c(1, 1, 0), c(1, 1, 1), c(1, 0, 1)],
    ];
    let mut bytes = vec![0u8; 80];
    bytes.extend_from_slice(&12u32.to_le_bytes());
    for q in quads {
        for t in [[q[0], q[1], q[2]], [q[0], q[2], q[3]]] {
            bytes.extend_from_slice(&[0u8; 12]);
            t.iter().flatten().for_each(|v| bytes.extend_from_slice(&v.to_le_bytes()));
            bytes.extend_from_slice(&[0u8; 2]);
        }
    }
    let path = dir.join("cube.stl");
    std::fs::write(&path, bytes).unwrap();
    path
}

const STATS: [&str; 6] = ["rays", "intervals", "fragments", "volume", "bbox", "frame"];

#[test]
fn grids_go_through_dexelize_offset_and_info() {
    let dir = tempfile::tempdir().unwrap();
    let cube = cube_stl(dir.path(), 0.0, 1.0);
    let (a, b, c) = (dir.path().join("a.dex"), dir.path().join("b.dex"), dir.path().join("c.DEX"));

    let made = json_of(&dexmorph(&["dexelize", s(&cube), "-r", "0.125", "-o", s(&a), "--json"]));
    assert_eq!(made["output"], s(&a));
    let info = json_of(&dexmorph(&["info", s(&a), "--json"]));
    for key in STATS {
        assert_eq!(info[key], made[key], "{key}");
    }
    assert_eq!((info["format"].clone(), info["version"].clone()), (json!("dex"), json!(1)));
    let meta = &info["metadata"];
    assert_eq!(meta["source"], "cube.stl");
    assert_eq!(meta["tool"], format!("dexmorph {}", env!("CARGO_PKG_VERSION")));
    assert_eq!(meta["operations"], json!([]));
    assert_eq!(meta["parameters"]["command"], "dexelize");
    assert_eq!(meta["parameters"]["resolution"], 0.125);

    // An axis tool of whole steps on a lattice box grows it exactly, from the file as from
    // the mesh.
    let tool = ["-r", "0.125", "--shape", "g:1,0,0;0,1,0;0,0,1", "--dilate", "0.25", "--json"];
    let from_mesh = json_of(&dexmorph(&[&["offset", s(&cube)], &tool[..]].concat()));
    let from_file = json_of(&dexmorph(&[&["offset", s(&a), "-o", s(&b)], &tool[..]].concat()));
    assert_eq!(from_file["volume"].as_f64().unwrap(), 1.5f64.powi(3));
    let without_domain = |v: &Value| {
        let mut v = v.clone();
        v["frame"].as_object_mut().unwrap().remove("domain");
        v
    };
    for key in STATS {
        // The same rays and intervals; a resampled grid's domain is its extent, rounded out.
        assert_eq!(without_domain(&from_file)[key], without_domain(&from_mesh)[key], "{key}");
    }
    let info = json_of(&dexmorph(&["info", s(&b), "--json"]));
    assert_eq!(info["volume"], from_file["volume"]);
    let meta = &info["metadata"];
    assert_eq!(meta["source"], "cube.stl");
    assert_eq!(
        meta["operations"],
        json!([{"op": "dilate", "radius": 0.25,
                "generators": [[0.25, 0.0, 0.0], [0.0, 0.25, 0.0], [0.0, 0.0, 0.25]]}])
    );
    assert_eq!(meta["parameters"]["command"], "offset");
    assert_eq!(meta["parameters"]["input"], "a.dex");
    assert_eq!(meta["parameters"]["method"], "auto");

    // Resampled along x on the same lattice: an exact transposition of the grown box; the
    // history keeps the offset and adds the segment.
    let along_x = json_of(&dexmorph(&[
        "dexelize",
        s(&b),
        "-r",
        "0.125",
        "-d",
        "x",
        "--segment-erode",
        "0.25",
        "-o",
        s(&c),
        "--json",
    ]));
    assert_eq!(along_x["resample_method"], "axis");
    assert_eq!(along_x["volume"].as_f64().unwrap(), 1.5 * 1.5 * 1.0);
    let meta = &json_of(&dexmorph(&["info", s(&c), "--json"]))["metadata"];
    let ops: Vec<&str> =
        meta["operations"].as_array().unwrap().iter().map(|o| o["op"].as_str().unwrap()).collect();
    assert_eq!(ops, ["dilate", "segment-erode"]);
    assert_eq!(meta["operations"][1]["generators"], json!([[0.25, 0.0, 0.0]]));

    // Human text names the grid and its history.
    let text = dexmorph(&["info", s(&c)]);
    let text = String::from_utf8(text.stdout).unwrap();
    assert!(text.contains("dexel grid (.dex version 1)"), "{text}");
    assert!(text.contains("operation   segment-erode 0.25 (1 generators)"), "{text}");
}

#[test]
fn a_grid_is_known_by_its_signature_whatever_its_name() {
    let dir = tempfile::tempdir().unwrap();
    let cube = cube_stl(dir.path(), 0.0, 1.0);
    let a = dir.path().join("a.dex");
    json_of(&dexmorph(&["dexelize", s(&cube), "-r", "0.25", "-o", s(&a), "--json"]));
    for name in ["grid", "grid.bin"] {
        let renamed = dir.path().join(name);
        std::fs::copy(&a, &renamed).unwrap();
        assert_eq!(json_of(&dexmorph(&["info", s(&renamed), "--json"]))["format"], "dex");
    }
    let text = dir.path().join("notes.bin");
    std::fs::write(&text, "not a solid").unwrap();
    assert_bad_input(&dexmorph(&["info", s(&text)]), "unknown format '.bin' (expected .stl");
}

#[test]
fn damaged_files_are_one_line_errors_and_leave_no_output() {
    let dir = tempfile::tempdir().unwrap();
    let cube = cube_stl(dir.path(), 0.0, 1.0);
    let good = dir.path().join("good.dex");
    json_of(&dexmorph(&["dexelize", s(&cube), "-r", "0.1", "-o", s(&good), "--json"]));
    let bytes = std::fs::read(&good).unwrap();
    let at = |name: &str, data: &[u8]| {
        let p = dir.path().join(name);
        std::fs::write(&p, data).unwrap();
        p
    };
    let flipped = |i: usize| {
        let mut b = bytes.clone();
        b[i] ^= 0x20;
        b
    };
    let mut v7 = bytes.clone();
    v7[8..12].copy_from_slice(&7u32.to_le_bytes());
    let cases = [
        (at("empty.dex", b""), "truncated .dex file"),
        (
            at("short.dex", &bytes[..100]),
            "truncated .dex file: the file ends inside its 156-byte header",
        ),
        (at("half.dex", &bytes[..bytes.len() / 2]), "truncated .dex file"),
        (at("last.dex", &bytes[..bytes.len() - 1]), "truncated .dex file"),
        (at("header.dex", &flipped(60)), "corrupted .dex file: the header checksum"),
        (at("payload.dex", &flipped(bytes.len() - 20)), "corrupted .dex file"),
        (at("v7.dex", &v7), ".dex format version 7 is not supported"),
        (at("mesh.dex", &std::fs::read(&cube).unwrap()), "not a .dex file"),
        (dir.path().join("missing.dex"), "cannot read"),
    ];
    let out = dir.path().join("out.dex");
    for (path, needle) in &cases {
        let name = path.file_name().unwrap().to_str().unwrap();
        let runs: [&[&str]; 3] = [
            &["info", s(path)],
            &["dexelize", s(path), "-r", "0.1", "-o", s(&out)],
            &["offset", s(path), "-r", "0.1", "--dilate", "0.2", "-o", s(&out)],
        ];
        for args in runs {
            let result = dexmorph(args);
            assert_bad_input(&result, needle);
            assert_bad_input(&result, name);
            assert!(!out.exists(), "{args:?} left {}", out.display());
        }
    }
    let leftovers: Vec<_> =
        std::fs::read_dir(dir.path()).unwrap().map(|e| e.unwrap().path()).collect();
    assert!(leftovers.iter().all(|p| !p.to_string_lossy().ends_with(".tmp")), "{leftovers:?}");
}

#[test]
fn outputs_that_cannot_be_written_fail_before_the_work() {
    let dir = tempfile::tempdir().unwrap();
    // The input does not exist: an error about the output shows it was checked first.
    let missing = dir.path().join("missing.stl");
    let cases = [
        ("x.txt", "x.txt: unknown output format '.txt' (expected .dex, .stl, .obj, .ply or .3mf)"),
        ("x", "unknown output format (no extension) (expected .dex"),
    ];
    for (name, needle) in cases {
        let out = dir.path().join(name);
        let runs = [
            vec!["dexelize", s(&missing), "-r", "0.1", "-o", s(&out)],
            vec!["offset", s(&missing), "-r", "0.1", "--dilate", "0.1", "-o", s(&out)],
        ];
        for args in runs {
            assert_bad_input(&dexmorph(&args), needle);
            assert!(!out.exists());
        }
    }
    let cube = cube_stl(dir.path(), 0.0, 1.0);
    let nowhere = dir.path().join("no/such/folder/x.dex");
    assert_bad_input(
        &dexmorph(&["dexelize", s(&cube), "-r", "0.1", "-o", s(&nowhere)]),
        "cannot create",
    );
}

#[test]
fn offset_and_dexelize_write_the_closed_mesh_of_their_result() {
    // `-o part.stl` is the export of the result grid: the report's mesh volume is within
    // the export's bound of the dexel volume, and the file reads back closed.
    let dir = tempfile::tempdir().unwrap();
    let cube = cube_stl(dir.path(), 0.0, 1.0);
    for (command, name) in [("offset", "o.stl"), ("dexelize", "d.3mf")] {
        let out = dir.path().join(name);
        let mut args = vec![command, s(&cube), "-r", "0.05", "-o", s(&out), "--json"];
        if command == "offset" {
            args.extend(["--shape", "cube", "--fit", "outside", "--dilate", "0.25"]);
        }
        let run = dexmorph(&args);
        assert_eq!(run.status.code(), Some(0), "{}", String::from_utf8_lossy(&run.stderr));
        let v: serde_json::Value = serde_json::from_slice(&run.stdout).unwrap();
        let (mesh, dexels) = (v["mesh"]["volume"].as_f64().unwrap(), v["volume"].as_f64().unwrap());
        let side: f64 = if command == "offset" { 1.5 } else { 1.0 };
        assert!((dexels - side.powi(3)).abs() < 1e-4, "{command}: {dexels}");
        assert!((mesh - dexels).abs() <= 0.02 * dexels, "{command}: {mesh} vs {dexels}");
        let info = dexmorph(&["info", s(&out), "--json"]);
        let info: serde_json::Value = serde_json::from_slice(&info.stdout).unwrap();
        assert_eq!(info["closed"], true, "{info}");
    }
}

#[test]
fn offset_and_dexelize_decimate_their_mesh_output_as_export_does() {
    let dir = tempfile::tempdir().unwrap();
    let cube = cube_stl(dir.path(), 0.0, 1.0);
    for (command, name) in [("offset", "o.stl"), ("dexelize", "d.obj")] {
        let out = dir.path().join(name);
        let mut args = vec![command, s(&cube), "-r", "0.05", "-o", s(&out), "--json"];
        args.extend(["--decimate", "0.01"]);
        if command == "offset" {
            args.extend(["--shape", "ball", "--dilate", "0.25"]);
        }
        let v = json_of(&dexmorph(&args));
        let (full, kept) = (&v["mesh"], &v["decimation"]);
        assert_eq!(kept["error"], 0.01, "{command}: {v}");
        let (before, after) = (full["triangles"].as_u64().unwrap(), kept["triangles"].as_u64());
        assert!(after.unwrap() * 2 < before, "{command}: {before} -> {after:?}");
        assert!(kept["max_distance"].as_f64().unwrap() <= 0.01, "{command}");
        let info = json_of(&dexmorph(&["info", s(&out), "--json"]));
        assert_eq!((info["closed"].as_bool(), info["triangles"].as_u64()), (Some(true), after));
    }
    let dex = dir.path().join("cube.dex");
    let bad: [(Vec<&str>, &str); 3] = [
        (vec!["dexelize", s(&cube), "-r", "0.1", "--decimate", "0.01", "-o", s(&dex)], ".dex"),
        (vec!["offset", s(&cube), "-r", "0.1", "--dilate", "0.1", "--decimate", "0.01"], "-o"),
        (vec!["dexelize", s(&cube), "-r", "0.1", "--decimate", "-1", "-o", "x.stl"], "decimate"),
    ];
    for (args, needle) in bad {
        assert_bad_input(&dexmorph(&args), needle);
    }
    assert!(!dex.exists());
}

#[test]
fn real_models_offset_alike_from_the_mesh_and_from_its_grid() {
    let Some(models) = models_dir() else { return };
    let dir = tempfile::tempdir().unwrap();
    let grid = dir.path().join("servo.dex");
    let servo = models.join("cad/servo.stl");
    let made = json_of(&dexmorph(&["dexelize", s(&servo), "-r", "0.4", "-o", s(&grid), "--json"]));
    let info = json_of(&dexmorph(&["info", s(&grid), "--json"]));
    assert_eq!(info["volume"], made["volume"]);
    // On dexels both: a grid has no mesh path. On the output lattice itself: a refined one
    // would sample the mesh finer than the grid holds it.
    let offset = [
        "-r",
        "0.4",
        "--shape",
        "truncated-octahedron",
        "--close",
        "2",
        "--method",
        "dexel",
        "--oversample",
        "1",
        "--json",
    ];
    let a = json_of(&dexmorph(&[&["offset", s(&servo)], &offset[..]].concat()));
    let b = json_of(&dexmorph(&[&["offset", s(&grid)], &offset[..]].concat()));
    let (va, vb) = (a["volume"].as_f64().unwrap(), b["volume"].as_f64().unwrap());
    // The grid's depths were rounded to f32 against another depth origin: equal to 1e-6.
    assert!((va - vb).abs() <= 1e-6 * va, "{va} vs {vb}");
    assert_eq!(a["intervals"], b["intervals"]);
}
