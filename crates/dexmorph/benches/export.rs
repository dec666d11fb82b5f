//! Meshing a dexel grid and decimating the mesh, on a 60 mm sphere at printer resolution.

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use dexmorph::fabricate::decimate::decimate;
use dexmorph::fabricate::mesh_from_dexels::mesh_from_dexels;
use dexmorph::mesh::primitives::icosphere;
use dexmorph::{dexelize, DexelGrid, DexelizeOptions, Frame, Mesh, Progress};

fn sphere_grid(delta: f64) -> DexelGrid {
    let mesh = Mesh::new(icosphere([32.0, 32.0, 32.0], 30.0, 6)).unwrap();
    let frame = Frame::covering(&mesh.bbox(), [0.0, 0.0, 1.0], delta, delta).unwrap();
    dexelize(&mesh, &frame, &DexelizeOptions::default(), &Progress::new()).unwrap().grid
}

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("export");
    group.sample_size(10);
    for delta in [0.05, 0.2] {
        let grid = sphere_grid(delta);
        let triangles = mesh_from_dexels(&grid, &Progress::new()).unwrap().mesh.triangles.len();
        group.throughput(Throughput::Elements(triangles as u64));
        group.bench_function(format!("mesh sphere-60mm at {delta} ({triangles} triangles)"), |b| {
            b.iter(|| mesh_from_dexels(&grid, &Progress::new()).unwrap())
        });
    }
    let mesh = mesh_from_dexels(&sphere_grid(0.2), &Progress::new()).unwrap().mesh;
    group.throughput(Throughput::Elements(mesh.triangles.len() as u64));
    group.bench_function(format!("decimate 0.02 ({} triangles)", mesh.triangles.len()), |b| {
        b.iter(|| decimate(&mesh, 0.02, &Progress::new()).unwrap())
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
