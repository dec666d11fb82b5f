//! Reads the project's real test models (`shared/models`, beside the repository) and checks
//! what the readers make of them against counts taken independently: triangles and raw vertex
//! counts from trimesh with `process=False` (no merging) for STL, `v` lines and fan triangles
//! counted by a script for OBJ, and for 3MF the triangles of every build item expanded through
//! its components, as trimesh's scene dump also gives. Skipped when the folder is absent
//! (failed under `CI=true`).

mod common;
use common::models;

use dexmorph::Mesh;
use dexmorph_io::{load_mesh, Format, LoadedMesh};

fn load(dir: &std::path::Path, name: &str) -> LoadedMesh {
    load_mesh(&dir.join(name)).unwrap_or_else(|e| panic!("{name}: {e}"))
}

fn bounds(mesh: &LoadedMesh) -> ([f64; 3], [f64; 3]) {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for p in &mesh.buffer.vertices {
        for k in 0..3 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    (lo, hi)
}

fn assert_close(actual: [f64; 3], expected: [f64; 3], name: &str) {
    for k in 0..3 {
        assert!(
            (actual[k] - expected[k]).abs() < 1e-9 * expected[k].abs().max(1.0),
            "{name}: {actual:?} != {expected:?}"
        );
    }
}

#[test]
fn stl_files() {
    let Some(dir) = models() else { return };
    // (file, triangles, solids); binary files count as one solid.
    let cases = [
        ("cad/1002_tray_bottom.STL", 4520, 1), // ASCII
        ("cad/20mm-xyz-cube.stl", 260, 1),
        ("cad/angle_block.STL", 704, 1), // binary, header starts with "solid"
        ("cad/box.STL", 8954, 1),
        ("cad/servo.stl", 780, 1),          // ASCII
        ("cad/unit_cube.STL", 12, 1),       // binary, header starts with "solid"
        ("defective/multibody.stl", 32, 2), // ASCII, two solids, CRLF
        ("defective/soup.stl", 100, 1),
        ("defective/teapot.stl", 894, 1),
    ];
    for (name, triangles, solids) in cases {
        let mesh = load(&dir, name);
        assert_eq!(mesh.format, Format::Stl);
        assert_eq!(mesh.buffer.triangles.len(), triangles, "{name}");
        assert_eq!(mesh.buffer.vertices.len(), 3 * triangles, "{name}");
        assert_eq!(mesh.objects, solids, "{name}");
        Mesh::new(mesh.buffer).unwrap_or_else(|e| panic!("{name}: {e}"));
    }
    let cube = load(&dir, "cad/unit_cube.STL");
    assert_eq!(bounds(&cube), ([-0.5; 3], [0.5; 3]));
    let servo = load(&dir, "cad/servo.stl");
    assert_close(bounds(&servo).0, [-9.91, -36.7, -26.67], "servo");
    assert_close(bounds(&servo).1, [9.91, 16.14, 14.73], "servo");
}

#[test]
fn empty_stl_files_give_empty_buffers() {
    let Some(dir) = models() else { return };
    for name in ["empty/empty.stl", "empty/stl_empty_ascii.stl", "empty/stl_empty_bin.stl"] {
        let mesh = load(&dir, name);
        assert!(mesh.buffer.triangles.is_empty(), "{name}");
        assert!(mesh.buffer.vertices.is_empty(), "{name}");
    }
}

#[test]
fn obj_files() {
    let Some(dir) = models() else { return };
    // (file, `v` lines, fan triangles)
    let cases = [
        ("organic/cow.obj", 2903, 5804),
        ("organic/fandisk.obj", 6475, 12946),
        ("defective/suzanne.obj", 507, 968),
        ("defective/teapot.obj", 3644, 6320),
        ("defective/spot.obj", 2930, 5856),
        ("defective/stanford-bunny.obj", 35947, 69451),
    ];
    for (name, vertices, triangles) in cases {
        let mesh = load(&dir, name);
        assert_eq!(mesh.format, Format::Obj);
        assert_eq!(mesh.buffer.vertices.len(), vertices, "{name}");
        assert_eq!(mesh.buffer.triangles.len(), triangles, "{name}");
        assert_eq!(mesh.objects, 1, "{name}");
        Mesh::new(mesh.buffer).unwrap_or_else(|e| panic!("{name}: {e}"));
    }
    let cow = load(&dir, "organic/cow.obj");
    assert_close(bounds(&cow).0, [-4.445835, -3.637036, -1.701405], "cow");
    assert_close(bounds(&cow).1, [5.998088, 2.75972, 1.701405], "cow");
}

#[test]
fn featuretype_3mf_is_in_inches() {
    let Some(dir) = models() else { return };
    let mesh = load(&dir, "cad/featuretype.3MF");
    assert_eq!(mesh.format, Format::ThreeMf);
    assert_eq!(mesh.unit.as_deref(), Some("inch"));
    assert_eq!(mesh.objects, 1);
    assert_eq!(mesh.buffer.triangles.len(), 2208);
    assert_eq!(mesh.buffer.vertices.len(), 1092);
    // trimesh reports 5 x 2.5 x 1.375 (inches, unconverted); here in millimetres.
    let (lo, hi) = bounds(&mesh);
    let size = std::array::from_fn(|k| hi[k] - lo[k]);
    assert_close(size, [127.0, 63.5, 34.925], "featuretype");
    assert_close(lo, [-63.5, -31.75, -2.73185e-16 * 25.4], "featuretype");
    Mesh::new(mesh.buffer).unwrap();
}

#[test]
fn pyramids_3mf_expands_build_items_and_components() {
    let Some(dir) = models() else { return };
    let mesh = load(&dir, "cad/pyramids.3mf");
    assert_eq!(mesh.unit.as_deref(), Some("millimeter"));
    // 9 build items: object 1 three times, 2, 3 and 4 once, the composed object 7 (of 5
    // and 6) three times.
    assert_eq!(mesh.objects, 9);
    assert_eq!(mesh.buffer.triangles.len(), 3276);
    assert_eq!(mesh.buffer.vertices.len(), 1665);
    let (lo, hi) = bounds(&mesh);
    assert_close(lo, [5.0123, 5.0236, 10.025], "pyramids");
    assert_close(hi, [351.7377, 168.105, 35.025], "pyramids");
    Mesh::new(mesh.buffer).unwrap();
}

#[test]
fn consortium_test_case_3mf() {
    let Some(dir) = models() else { return };
    let mesh = load(&dir, "defective/P_XPM_0331_01.3mf");
    assert_eq!(mesh.objects, 1);
    assert_eq!(mesh.buffer.triangles.len(), 6);
    // Five vertices, two at the same place: the item translates by (33.8, 30.25, 50.1).
    assert_eq!(mesh.buffer.vertices.len(), 5);
    assert_close(mesh.buffer.vertices[3], [63.8, 60.25, 150.1], "P_XPM_0331_01");
    assert_eq!(mesh.buffer.vertices[3], mesh.buffer.vertices[4]);
    let (lo, hi) = bounds(&mesh);
    assert_close(lo, [33.8, 30.25, 50.1], "P_XPM_0331_01");
    assert_close(hi, [133.8, 130.25, 150.1], "P_XPM_0331_01");
    // Welding the twin vertices leaves two triangles degenerate.
    let welded = Mesh::new(mesh.buffer).unwrap();
    assert_eq!(welded.triangles().len(), 4);
}
