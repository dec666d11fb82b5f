//! `dexmorph export`: meshes that read back closed and oriented in every format, decimation
//! within its bound, and the error contract.

use std::path::{Path, PathBuf};

use dexmorph::mesh::primitives::{cuboid, icosphere, merge};
use dexmorph::{Mesh, MeshBuffer, MeshInfo};
use serde_json::Value;

use crate::support::{assert_bad_input, dexmorph};

fn write_model(dir: &Path, name: &str, mesh: &MeshBuffer) -> PathBuf {
    let path = dir.join(name);
    let mut bytes = Vec::new();
    dexmorph_io::write_stl(&mut bytes, mesh).unwrap();
    std::fs::write(&path, bytes).unwrap();
    path
}

fn json_of(out: &std::process::Output) -> Value {
    assert_eq!(out.status.code(), Some(0), "stderr: {}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).expect("stdout is one JSON object")
}

fn solid() -> MeshBuffer {
    merge(&[cuboid([0.1, 0.2, 0.3], [2.1, 1.7, 1.4]), icosphere([2.0, 1.0, 1.2], 0.8, 3)])
}

#[test]
fn every_format_reads_back_closed_and_oriented_with_the_reported_volume() {
    let dir = tempfile::tempdir().unwrap();
    let model = write_model(dir.path(), "solid.stl", &solid());
    for ext in ["stl", "obj", "ply", "3mf"] {
        let out = dir.path().join(format!("out.{ext}"));
        let v = json_of(&dexmorph(&[
            "export",
            model.to_str().unwrap(),
            "-r",
            "0.05",
            "-o",
            out.to_str().unwrap(),
            "--json",
        ]));
        for key in ["rays", "intervals", "fragments", "volume", "unbalanced_rays", "bbox"] {
            assert!(v.get(key).is_some(), "{key} missing");
        }
        for phase in ["load", "dexelize", "mesh", "write", "total"] {
            assert!(v["seconds"][phase].is_f64(), "{phase} missing");
        }
        let mesh = Mesh::new(dexmorph_io::load_mesh(&out).unwrap().buffer).unwrap();
        let info = MeshInfo::of(&mesh);
        assert!(info.closed && info.oriented, "{ext}: {info:?}");
        assert_eq!(info.triangles, v["mesh"]["triangles"].as_u64().unwrap() as usize);
        let (volume, reported) = (info.volume.unwrap(), v["mesh"]["volume"].as_f64().unwrap());
        assert!((volume - reported).abs() < 1e-5 * reported, "{ext}: {volume} vs {reported}");
        let dexel = v["mesh"]["dexel_volume"].as_f64().unwrap();
        assert!((volume - dexel).abs() <= v["mesh"]["volume_bound"].as_f64().unwrap());
        assert!((volume - dexel).abs() < 0.01 * dexel, "{ext}: {volume} vs {dexel}");
        assert_eq!(v["decimation"], Value::Null);
    }
}

#[test]
fn decimation_reduces_within_its_bound_and_stays_closed() {
    let dir = tempfile::tempdir().unwrap();
    let model = write_model(dir.path(), "solid.stl", &solid());
    let out = dir.path().join("out.stl");
    let v = json_of(&dexmorph(&[
        "export",
        model.to_str().unwrap(),
        "-r",
        "0.05",
        "-o",
        out.to_str().unwrap(),
        "--decimate",
        "0.01",
        "--json",
    ]));
    let d = &v["decimation"];
    assert!(d["max_distance"].as_f64().unwrap() <= 0.01);
    let (before, after) =
        (v["mesh"]["triangles"].as_u64().unwrap(), d["triangles"].as_u64().unwrap());
    assert!(after * 4 < before, "{after} of {before}");
    let info = MeshInfo::of(&Mesh::new(dexmorph_io::load_mesh(&out).unwrap().buffer).unwrap());
    assert!(info.oriented && info.triangles as u64 == after, "{info:?}");
    assert!(v["seconds"]["decimate"].is_f64());
}

#[test]
fn bad_input_exits_2_and_leaves_no_file() {
    let dir = tempfile::tempdir().unwrap();
    let model = write_model(dir.path(), "solid.stl", &solid());
    let mut open = solid();
    open.triangles.remove(0);
    let open = write_model(dir.path(), "open.stl", &open);
    let thin = write_model(dir.path(), "thin.stl", &cuboid([0.0; 3], [1.0, 1.0, 0.01]));
    let m = model.to_str().unwrap();
    let out = dir.path().join("out.stl");
    let o = out.to_str().unwrap();
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (vec![m, "-r", "0.1", "-o", "out.xyz"], "unknown mesh format '.xyz'"),
        (vec![m, "-o", o], "--resolution is needed to dexelize a mesh"),
        (vec![m, "-r", "0", "-o", o], "--resolution 0 must be a positive finite length"),
        (vec![m, "-r", "0.1", "-o", o, "--decimate", "-1"], "--decimate -1 must be"),
        (
            vec![open.to_str().unwrap(), "-r", "0.1", "-o", o, "--inside", "strict"],
            "rays ended unbalanced",
        ),
        (vec![thin.to_str().unwrap(), "-r", "0.1", "-o", o], "nothing to export"),
        (vec!["missing.stl", "-r", "0.1", "-o", o], "missing.stl"),
    ];
    for (args, needle) in cases {
        let mut all = vec!["export"];
        all.extend(args);
        assert_bad_input(&dexmorph(&all), needle);
        assert!(!out.exists(), "{needle}: output left behind");
    }
    let leftovers: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with('.'))
        .collect();
    assert!(leftovers.is_empty(), "{leftovers:?}");
}
