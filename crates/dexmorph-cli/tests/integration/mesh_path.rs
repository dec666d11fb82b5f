//! `dexmorph offset --method`: the mesh path on real models, its reports and its limits.

use serde_json::Value;

use crate::support::{assert_bad_input, dexmorph, models_dir};

fn offset_json(args: &[&str]) -> Value {
    let mut all = vec!["offset"];
    all.extend_from_slice(args);
    all.push("--json");
    let out = dexmorph(&all);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).unwrap()
}

fn runs(v: &Value) -> Vec<(String, u64)> {
    v["runs"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| (r["method"].as_str().unwrap().to_owned(), r["segments"].as_u64().unwrap()))
        .collect()
}

#[test]
fn the_mesh_path_grows_the_unit_cube_exactly_and_reports_itself() {
    let Some(models) = models_dir() else { return };
    let cube = models.join("cad/unit_cube.STL");
    let p = cube.to_str().unwrap();
    let tool = ["-r", "0.125", "--shape", "g:1,0,0;0,1,0;0,0,1", "--dilate", "0.25"];
    let v = offset_json(&[&[p, "--method", "mesh"][..], &tool].concat());
    assert_eq!(v["volume"].as_f64().unwrap(), 1.5f64.powi(3));
    assert_eq!(runs(&v), [("mesh".to_owned(), 3)]);
    // The generator along the rays (z) is applied to the surface's dexelization.
    let methods: Vec<&str> =
        v["chain"].as_array().unwrap().iter().map(|s| s["method"].as_str().unwrap()).collect();
    assert_eq!(methods, ["mesh", "mesh", "along-rays"]);
    let e = &v["memory_estimate"];
    assert!(e["fragments"].as_u64().unwrap() >= v["fragments"].as_u64().unwrap());
    assert!(e["bytes"].as_u64().unwrap() > 0);
    assert!(v["seconds"]["surface"].as_f64().is_some());
    // The same on dexels (whole lattice steps: exact too); the default (auto) is the mesh path.
    let d = offset_json(&[&[p, "--method", "dexel"][..], &tool].concat());
    assert_eq!(runs(&d), [("dexel".to_owned(), 3)]);
    assert_eq!(d["volume"], v["volume"]);
    assert_eq!(d["memory_estimate"], Value::Null);
    let a = offset_json(&[&[p][..], &tool].concat());
    assert_eq!((a["method"].as_str(), runs(&a)), (Some("auto"), vec![("mesh".to_owned(), 3)]));
}

#[test]
fn several_shells_and_mixed_sequences_take_the_right_paths() {
    let Some(models) = models_dir() else { return };
    for (name, r, d) in [("box.STL", "0.05", "0.1"), ("pyramids.3mf", "1", "2")] {
        let path = models.join("cad").join(name);
        let p = path.to_str().unwrap();
        let common = [p, "-r", r, "--shape", "cube", "--method", "auto"];
        // An axis tool of whole steps: the dexel path is exact on P(R), the mesh path on M.
        let tool = [p, "-r", r, "--shape", "g:1,0,0;0,1,0;0,0,1", "--dilate", d];
        let dil = offset_json(&[&tool[..], &["--method", "auto"]].concat());
        assert_eq!(runs(&dil), [("mesh".to_owned(), 3)], "{name}: {dil}");
        let dex = offset_json(&tool);
        let (a, b) = (dil["volume"].as_f64().unwrap(), dex["volume"].as_f64().unwrap());
        assert!((a - b).abs() < 0.02 * b, "{name}: mesh {a} dexel {b}");
        // A closing: all on dexels by default; with the mesh method, the dilation on the mesh
        // (with the hull of what the dexel half's lattice steps do), the erosion on dexels.
        let close = offset_json(&[&common[..], &["--close", "0.2"]].concat());
        assert_eq!(runs(&close), [("dexel".to_owned(), 6)], "{name}");
        let meshed = offset_json(&[&common[..5], &["--close", "0.2", "--method", "mesh"]].concat());
        let kinds: Vec<String> = runs(&meshed).into_iter().map(|(m, _)| m).collect();
        assert_eq!(kinds, ["mesh", "dexel"], "{name}");
        assert_eq!(meshed["mesh_tool"], "dexel-hull", "{name}");
        let ero = offset_json(&[&common[..], &["--erode", "0.1"]].concat());
        let first = &runs(&ero)[0].0;
        assert!(
            first == "mesh" || ero["mesh_declined"].as_str().unwrap().contains("overlapping"),
            "{name}: {ero}"
        );
    }
}

#[test]
fn the_mesh_path_fails_clearly_when_it_cannot_run() {
    let Some(models) = models_dir() else { return };
    let sphere = models.join("cad/unit_sphere.STL");
    let p = sphere.to_str().unwrap();
    let out = dexmorph(&[
        "offset",
        p,
        "-r",
        "0.01",
        "--shape",
        "cube",
        "--dilate",
        "0.5",
        "--method",
        "mesh",
        "--max-memory",
        "64K",
    ]);
    assert_bad_input(&out, "--max-memory");
    let open = models.join("defective/Rose_Petal.stl");
    let out = dexmorph(&[
        "offset",
        open.to_str().unwrap(),
        "-r",
        "1",
        "--dilate",
        "1",
        "--method",
        "mesh",
        "--allow-unbalanced",
    ]);
    assert_bad_input(&out, "closed, consistently oriented");
}

#[test]
fn offset_surfaces_of_the_real_models_stay_closed_and_oriented() {
    use dexmorph::offset::mesh_offset::OffsetSurface;
    use dexmorph::{Fit, Mesh, MeshBuffer, MeshInfo, Zonotope};

    let Some(dir) = models_dir() else { return };
    let mut models = crate::support::files_in(&dir.join("organic"));
    models.extend(
        crate::support::files_in(&dir.join("cad"))
            .into_iter()
            .filter(|p| !p.ends_with("featuretype.3MF")),
    );
    for path in &models {
        let mesh = Mesh::new(dexmorph_io::load_mesh(path).unwrap().buffer).unwrap();
        let extent = mesh.bbox().extent().into_iter().fold(0.0, f64::max);
        // The truncated cuboctahedron at 2% of the extent: 9 generators, dilation and erosion.
        let z = Zonotope::truncated_cuboctahedron(0.02 * extent, Fit::Best).unwrap();
        for erode in [false, true] {
            let mut s =
                if erode { OffsetSurface::complement(&mesh) } else { OffsetSurface::new(&mesh) }
                    .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            for &g in z.generators() {
                s.dilate(g).unwrap();
                let buffer = MeshBuffer {
                    vertices: s.vertices().to_vec(),
                    triangles: s.triangles().to_vec(),
                };
                let info = MeshInfo::of(&Mesh::from_surface(buffer).unwrap());
                assert!(info.oriented, "{} ({erode}): {info:?}", path.display());
            }
        }
    }
}

/// Regression: the default opening of servo by the truncated octahedron came out larger than
/// the part (29762.4 against 29333.3 mm^3 at 0.1 mm) and its closing smaller (28427.2): the
/// mesh half ran the exact generators, the dexel half their lattice roundings.
#[test]
fn the_default_open_and_close_of_servo_keep_their_rules() {
    let Some(models) = models_dir() else { return };
    let servo = models.join("cad/servo.stl");
    let p = servo.to_str().unwrap();
    let part = offset_json(&[p, "-r", "0.2", "--dilate", "0"])["volume"].as_f64().unwrap();
    let tool = ["-r", "0.2", "--shape", "truncated-octahedron"];
    let opened = offset_json(&[&[p, "--open", "1"][..], &tool].concat());
    let closed = offset_json(&[&[p, "--close", "1"][..], &tool].concat());
    let (o, c) = (opened["volume"].as_f64().unwrap(), closed["volume"].as_f64().unwrap());
    assert!(o < part && part < c, "open {o}, part {part}, close {c}");
    // Neither is a no-op (a closing adds little to this convex part: 22 mm^3 at 0.2 mm).
    assert!(o < 0.995 * part && c > part + 10.0, "open {o}, part {part}, close {c}");
    for v in [&opened, &closed] {
        assert_eq!(runs(v).len(), 1, "all on dexels: {v}");
        assert!(v["mesh_declined"].as_str().unwrap().contains("continues on dexels"));
        assert_eq!(v["mesh_tool"], Value::Null);
        assert!(v["oversample"].as_u64().unwrap() >= 3);
        let b = &v["error_bound"];
        assert!(b["total"].as_f64().unwrap() <= b["target"].as_f64().unwrap(), "{b}");
        assert_eq!(v["warnings"].as_array().map(Vec::len), Some(0));
    }
}

/// Regression: a truncated-octahedron dilation on dexels at `--oversample 1` rounded its
/// generators by up to half a step and nothing said so.
#[test]
fn a_lattice_rounding_beyond_the_target_is_a_warning() {
    let Some(models) = models_dir() else { return };
    let servo = models.join("cad/servo.stl");
    let p = servo.to_str().unwrap();
    let args = [p, "-r", "0.2", "--shape", "truncated-octahedron", "--dilate", "2"];
    let coarse = [&args[..], &["--method", "dexel", "--oversample", "1", "--json"]].concat();
    let out = dexmorph(&[&["offset"][..], &coarse].concat());
    assert!(out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("warning: the offset may be"), "{stderr}");
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    let b = &v["error_bound"];
    assert!(b["total"].as_f64().unwrap() > b["target"].as_f64().unwrap(), "{b}");
    assert_eq!(v["warnings"].as_array().map(Vec::len), Some(1));
    // The default refines the lattice until the bound holds.
    let auto = offset_json(&[&args[..], &["--method", "dexel"]].concat());
    assert!(auto["oversample"].as_u64().unwrap() > 1);
    let b = &auto["error_bound"];
    assert!(b["total"].as_f64().unwrap() <= b["target"].as_f64().unwrap(), "{b}");
    let bad = dexmorph(&[&["offset"][..], &args, &["--oversample", "0.5"]].concat());
    assert_eq!(bad.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&bad.stderr).contains("neither 'auto' nor a finite number"));
}
