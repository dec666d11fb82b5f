//! `.dex` files: compression ratio and write and read speed.
//!
//! Grids along z at 0.05 mm of a 64 mm sphere and a 64 mm torus (built here), and of the
//! shared test models when they sit beside the repository (`DEXMORPH_MODELS` elsewhere).
//! Speeds are in MB/s of the plain arrays (`4 (rays + 1 + fragments)` bytes), writing to and
//! reading from memory, the fastest of three runs; the ratio is those bytes over the file's.

use std::path::{Path, PathBuf};
use std::time::Instant;

use dexmorph::mesh::primitives::{icosphere, torus};
use dexmorph::{dexelize, Axis, DexelGrid, DexelizeOptions, Frame, Mesh, MeshBuffer, Progress};
use dexmorph_io::{load_mesh, read_dex, write_dex, DexMetadata};

fn grid_of(buffer: MeshBuffer, delta: f64) -> DexelGrid {
    let mesh = Mesh::new(buffer).expect("a valid mesh");
    let frame = Frame::axis_covering(&mesh.bbox(), Axis::Z, delta, delta).expect("a frame");
    let options = DexelizeOptions { allow_unbalanced: true };
    dexelize(&mesh, &frame, &options, &Progress::new()).expect("dexelized").grid
}

fn models() -> Option<PathBuf> {
    let dir = match std::env::var_os("DEXMORPH_MODELS") {
        Some(d) => PathBuf::from(d),
        None => Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/models"),
    };
    dir.is_dir().then_some(dir)
}

fn fastest(mut run: impl FnMut()) -> f64 {
    (0..3)
        .map(|_| {
            let t = Instant::now();
            run();
            t.elapsed().as_secs_f64()
        })
        .fold(f64::INFINITY, f64::min)
}

fn main() {
    let mut grids = vec![
        ("sphere, 64 mm at 0.05".to_string(), grid_of(icosphere([0.0; 3], 32.0, 6), 0.05)),
        ("torus, 64 mm at 0.05".to_string(), grid_of(torus([0.0; 3], 24.0, 8.0, 256, 128), 0.05)),
    ];
    match models() {
        Some(dir) => {
            for (name, delta) in [("cad/Rose_Leaves.stl", 0.05), ("organic/fandisk.obj", 0.005)] {
                let loaded = load_mesh(&dir.join(name)).expect("a test model");
                grids.push((format!("{name} at {delta}"), grid_of(loaded.buffer, delta)));
            }
        }
        None => println!("(no test models beside the repository: primitives only)"),
    }
    println!(
        "{:<32} {:>10} {:>11} {:>9} {:>8} {:>8} {:>8}",
        "grid", "rays", "fragments", "MB", "ratio", "write", "read"
    );
    for (name, grid) in &grids {
        let raw = 4.0 * (grid.rays() + 1 + grid.fragments()) as f64 / 1e6;
        let mut file = Vec::new();
        let write = fastest(|| {
            file.clear();
            write_dex(&mut file, grid, &DexMetadata::default()).expect("written");
        });
        let read = fastest(|| {
            let back = read_dex(&file[..]).expect("read back");
            assert!(back.grid == *grid);
        });
        println!(
            "{name:<32} {:>10} {:>11} {raw:>9.1} {:>8.1} {:>6.0}/s {:>6.0}/s",
            grid.rays(),
            grid.fragments(),
            raw * 1e6 / file.len() as f64,
            raw / write,
            raw / read
        );
    }
}
