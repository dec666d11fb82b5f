//! The memory bound of a dexelization on the real models: how close it comes to the fragments
//! the dexelizer produces, what `offset` does when it is above `--max-memory`, and the
//! defective models the default method must finish.

use dexmorph::offset::mesh_offset::OffsetSurface;
use dexmorph::sample::memory_estimate::{count_fragments, estimate_dexelization};
use dexmorph::{dexelize, Axis, DexelizeOptions, Frame, Mesh, MeshInfo, Progress, Shape};
use serde_json::Value;

use crate::support::{dexmorph, files_in, models_dir};

/// Rays across the largest extent of a model: coarse, since the ratios matter, not the size.
const RAYS_ACROSS: f64 = 80.0;

/// The bound, the fragments the dexelizer produces (before the rays resolve them) and the
/// fragments of the resulting grid (its endpoints), for `mesh` along z at `delta`.
fn counts(mesh: &Mesh, delta: f64) -> (u64, u64, u64) {
    let frame = Frame::axis_covering(&mesh.bbox(), Axis::Z, delta, delta).unwrap();
    let bound = estimate_dexelization(mesh, &frame).fragments;
    let real = count_fragments(mesh, &frame).unwrap();
    let options = DexelizeOptions { allow_unbalanced: true };
    let grid = dexelize(mesh, &frame, &options, &Progress::new()).unwrap().grid;
    (bound, real, grid.fragments() as u64)
}

#[test]
fn the_fragment_bound_is_within_four_times_the_real_fragments_on_models_and_offsets() {
    let Some(dir) = models_dir() else { return };
    let mut models = files_in(&dir.join("organic"));
    models.extend(files_in(&dir.join("cad")));
    let mut worst: f64 = 1.0;
    let mut checked = 0;
    for path in &models {
        let name = path.file_name().unwrap().to_string_lossy();
        let mesh = Mesh::new(dexmorph_io::load_mesh(path).unwrap().buffer).unwrap();
        let info = MeshInfo::of(&mesh);
        if !(info.closed && info.oriented) {
            println!("{name}: not closed and oriented, skipped");
            continue;
        }
        let extent = mesh.bbox().extent().into_iter().fold(0.0, f64::max);
        let delta = extent / RAYS_ACROSS;
        let mut cases = vec![("input".to_owned(), mesh.clone())];
        // The surfaces the mesh path dexelizes (its generators along the rays included, which
        // add quads parallel to them): the default ball at two ray spacings dilated, at five
        // eroded (the surfaces cost the same at any radius: one of each keeps the test short).
        for (spacings, erode) in [(2.0, false), (5.0, true)] {
            let ball = Shape::default().zonotope(spacings * delta).unwrap();
            let mut s =
                if erode { OffsetSurface::complement(&mesh) } else { OffsetSurface::new(&mesh) }
                    .unwrap_or_else(|e| panic!("{name}: {e}"));
            for &g in ball.generators() {
                s.dilate(g).unwrap();
            }
            let surface = if erode { s.into_eroded_mesh() } else { s.into_mesh() };
            let label = format!("{} {spacings} rays", if erode { "erode" } else { "dilate" });
            cases.push((label, surface.unwrap_or_else(|e| panic!("{name}: {e}"))));
        }
        for (label, m) in &cases {
            let (bound, real, output) = counts(m, delta);
            let ratio =
                |n: u64| if n > 0 { format!("{:.3}", bound as f64 / n as f64) } else { "-".into() };
            println!(
                "{name} {label}: bound {bound}, real {real} (bound/real {}), output {output} \
                 (bound/output {}), {} triangles",
                ratio(real),
                ratio(output),
                m.triangles().len()
            );
            assert!(bound >= real, "{name} {label}: bound {bound} < real {real}");
            assert!(bound <= 4 * real, "{name} {label}: bound {bound} > 4 x {real}");
            if real > 0 {
                worst = worst.max(bound as f64 / real as f64);
            }
        }
        checked += 1;
    }
    println!("{checked} closed models, largest bound/real {worst:.3}");
    assert!(checked >= 10, "{checked} closed models");
}

fn offset_json(args: &[&str]) -> Value {
    let out = dexmorph(&[&["offset"][..], args, &["--json"]].concat());
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).unwrap()
}

#[test]
fn auto_continues_on_dexels_when_the_mesh_path_needs_more_than_the_memory_limit() {
    let Some(models) = models_dir() else { return };
    let homer = models.join("organic/homer.obj");
    let args = [homer.to_str().unwrap(), "-r", "0.005", "--dilate", "0.05"];
    let mesh = offset_json(&[&args[..], &["--method", "mesh"]].concat());
    assert_eq!(mesh["runs"][0]["method"], "mesh", "{mesh}");
    // The offset surface covers each ray many times over: half its bound is still far above
    // the input's.
    let surface = mesh["memory_estimate"]["bytes"].as_u64().unwrap();
    let limit = (surface / 2).to_string();
    let auto = offset_json(&[&args[..], &["--max-memory", &limit]].concat());
    assert_eq!(auto["runs"][0]["method"], "dexel", "{auto}");
    let declined = auto["mesh_declined"].as_str().unwrap();
    assert!(declined.contains("dexelizing the offset surface"), "{declined}");
    assert!(declined.contains("more than the memory limit of"), "{declined}");
    assert_eq!(auto["memory_estimate"], Value::Null);
    assert_eq!(auto["max_memory"].as_u64(), Some(surface / 2));
    // Both are the same dilation, the dexel path's within its tool's rounding of the exact one.
    let (a, m) = (auto["volume"].as_f64().unwrap(), mesh["volume"].as_f64().unwrap());
    assert!((a - m).abs() < 0.02 * m, "auto {a}, mesh {m}");
}

/// Regression: the petal of a rose, an open sheet with a boundary, dilated by the default
/// ball with the default method.
#[test]
fn the_default_method_dilates_the_rose_petal() {
    let Some(models) = models_dir() else { return };
    let petal = models.join("defective/Rose_Petal.stl");
    let dir = tempfile::tempdir().unwrap();
    let output = dir.path().join("petal.stl");
    let out = dexmorph(&[
        "offset",
        petal.to_str().unwrap(),
        "--dilate",
        "1.9",
        "-r",
        "0.47",
        "-o",
        output.to_str().unwrap(),
        "--json",
    ]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    println!(
        "Rose_Petal: runs {}, mesh_declined {}, volume {}",
        v["runs"], v["mesh_declined"], v["volume"]
    );
    assert!(v["volume"].as_f64().unwrap() > 0.0, "{v}");
    assert!(v["intervals"].as_u64().unwrap() > 0, "{v}");
    let written = Mesh::new(dexmorph_io::load_mesh(&output).unwrap().buffer).unwrap();
    let info = MeshInfo::of(&written);
    assert!(info.closed && info.oriented, "{info:?}");
}
