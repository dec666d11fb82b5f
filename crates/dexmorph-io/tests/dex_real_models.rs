//! `.dex` round trips of real grids: every closed model of the shared test models
//! (`shared/models/cad` and `organic`, beside the repository) dexelized along z and along an
//! oblique direction, and an offset of one of them, read back bit for bit. Skipped when the
//! folder is absent (failed under `CI=true`).

mod common;
use common::models;

use dexmorph::offset::{offset, OffsetOptions, Operation};
use dexmorph::Solid;
use dexmorph::{dexelize, DexelGrid, DexelizeOptions, Frame, Mesh, Progress, Zonotope};
use dexmorph_io::{load_mesh, read_dex, write_dex, DexMetadata, DexOperation};

fn bits(grid: &DexelGrid) -> (Vec<u64>, Vec<u32>, Vec<u32>) {
    let f = grid.frame();
    let mut frame: Vec<u64> = [f.direction(), f.u(), f.w(), f.origin()]
        .iter()
        .flatten()
        .chain(&[f.delta()])
        .map(|c| c.to_bits())
        .collect();
    frame.extend([f.nu() as u64, f.nw() as u64]);
    frame.extend(grid.domain().map(|d| u64::from(d.to_bits())));
    (frame, grid.offsets().to_vec(), grid.depths().iter().map(|d| d.to_bits()).collect())
}

fn round_trip(grid: &DexelGrid, metadata: &DexMetadata, name: &str) -> usize {
    let mut file = Vec::new();
    write_dex(&mut file, grid, metadata).unwrap_or_else(|e| panic!("{name}: {e}"));
    let back = read_dex(&file[..]).unwrap_or_else(|e| panic!("{name}: {e}"));
    assert!(bits(&back.grid) == bits(grid), "{name}: the grid changed");
    assert_eq!(&back.metadata, metadata, "{name}");
    file.len()
}

/// The closed models of `cad/` and `organic/`.
const CLOSED: [&str; 23] = [
    "cad/1002_tray_bottom.STL",
    "cad/20mm-xyz-cube.stl",
    "cad/7_8ths_cube.stl",
    "cad/Rose_Leaves.stl",
    "cad/angle_block.STL",
    "cad/box.STL",
    "cad/cylinder.stl",
    "cad/featuretype.STL",
    "cad/idler_riser.STL",
    "cad/octagonal_pocket.stl",
    "cad/origin_inside.STL",
    "cad/plate_holes.STL",
    "cad/pyramids.3mf",
    "cad/round.stl",
    "cad/servo.stl",
    "cad/torus.STL",
    "cad/unit_cube.STL",
    "cad/unit_sphere.STL",
    "organic/cheburashka.obj",
    "organic/cow.obj",
    "organic/fandisk.obj",
    "organic/homer.obj",
    "organic/rocker-arm.obj",
];

#[test]
fn dexelized_models_round_trip_bit_for_bit() {
    let Some(dir) = models() else { return };
    for name in CLOSED {
        let loaded = load_mesh(&dir.join(name)).unwrap_or_else(|e| panic!("{name}: {e}"));
        let metadata = DexMetadata {
            tool: "dexmorph test".into(),
            source: Some(name.into()),
            units: loaded.unit.as_ref().map(|_| "millimeter".to_string()),
            ..DexMetadata::default()
        };
        let mesh = Mesh::new(loaded.buffer).unwrap();
        let extent = mesh.bbox().extent();
        let delta = extent.iter().copied().fold(0.0, f64::max) / 150.0;
        for direction in [[0.0, 0.0, 1.0], [0.36, -0.48, 0.8]] {
            let frame = Frame::covering(&mesh.bbox(), direction, delta, delta).unwrap();
            let options = DexelizeOptions { allow_unbalanced: true };
            let grid = dexelize(&mesh, &frame, &options, &Progress::new()).unwrap().grid;
            assert!(grid.fragments() > 0, "{name}");
            round_trip(&grid, &metadata, name);
        }
    }
}

#[test]
fn an_offset_grid_round_trips() {
    let Some(dir) = models() else { return };
    let mesh = Mesh::new(load_mesh(&dir.join("cad/servo.stl")).unwrap().buffer).unwrap();
    let ops = [Operation::Close(1.0), Operation::Erode(0.5)];
    let shape = |r: f64| Zonotope::ball(r, r / 5.0, dexmorph::Fit::Best);
    let result =
        offset(Solid::Mesh(&mesh), &ops, &shape, &OffsetOptions::new(0.4), &Progress::new())
            .unwrap();
    let metadata = DexMetadata {
        tool: "dexmorph test".into(),
        source: Some("servo.stl".into()),
        operations: ops
            .iter()
            .map(|op| DexOperation {
                op: match op {
                    Operation::Close(_) => "close",
                    _ => "erode",
                }
                .into(),
                radius: op.radius(),
                generators: shape(op.radius()).unwrap().generators().to_vec(),
            })
            .collect(),
        ..DexMetadata::default()
    };
    let bytes = round_trip(&result.grid, &metadata, "servo offset");
    assert!(bytes * 4 < 4 * (result.grid.rays() + result.grid.fragments()));
}
