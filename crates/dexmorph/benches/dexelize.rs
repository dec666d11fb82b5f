//! Dexelization and segment morphology on synthetic solids at printer-like resolution.

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use dexmorph::mesh::primitives::{icosphere, merge, torus};
use dexmorph::offset::segment_morphology::{dilate_along, erode_along};
use dexmorph::{dexelize, DexelizeOptions, Frame, Mesh, Progress};

fn solids() -> Vec<(&'static str, Mesh)> {
    vec![
        ("sphere-80k", Mesh::new(icosphere([32.0, 32.0, 32.0], 30.0, 6)).unwrap()),
        (
            "tori-2x20k",
            Mesh::new(merge(&[
                torus([32.0, 32.0, 10.0], 22.0, 8.0, 200, 50),
                torus([32.0, 32.0, 22.0], 15.0, 6.0, 200, 50),
            ]))
            .unwrap(),
        ),
    ]
}

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("dexelize");
    group.sample_size(10);
    for (name, mesh) in solids() {
        for (label, dir) in [("z", [0.0, 0.0, 1.0]), ("oblique", [0.3, -0.5, 0.81])] {
            let frame = Frame::covering(&mesh.bbox(), dir, 0.05, 0.05).unwrap();
            let opts = DexelizeOptions::default();
            let d = dexelize(&mesh, &frame, &opts, &Progress::new()).unwrap();
            group.throughput(Throughput::Elements(d.grid.fragments() as u64));
            group.bench_function(format!("{name}/{label}"), |b| {
                b.iter(|| dexelize(&mesh, &frame, &opts, &Progress::new()).unwrap())
            });
        }
    }
    group.finish();

    let mut group = c.benchmark_group("segment_morphology");
    let (_, mesh) = &solids()[1];
    let frame = Frame::covering(&mesh.bbox(), [0.0, 0.0, 1.0], 0.05, 0.05).unwrap();
    let grid = dexelize(mesh, &frame, &DexelizeOptions::default(), &Progress::new()).unwrap().grid;
    group.throughput(Throughput::Elements(grid.fragments() as u64));
    group.bench_function("dilate 1mm", |b| b.iter(|| dilate_along(&grid, 1.0).unwrap()));
    group.bench_function("erode 1mm", |b| b.iter(|| erode_along(&grid, 1.0).unwrap()));
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
