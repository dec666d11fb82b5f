//! Dexelization and segment morphology on synthetic solids at printer-like resolution.

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use dexmorph::mesh::primitives::{icosphere, merge, torus};
use dexmorph::offset::mesh_offset::OffsetSurface;
use dexmorph::offset::segment_morphology::{dilate_along, erode_along};
use dexmorph::sample::memory_estimate::{count_fragments, estimate_dexelization};
use dexmorph::{dexelize, DexelizeOptions, Frame, Mesh, Progress, Shape};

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

/// The memory bound of a dexelization against the dexelization it bounds, on the surface the
/// mesh path dexelizes: the tori dilated by the default ball at 1 mm (without its generator
/// along the rays, which the mesh path leaves to the rays), whose silhouette quads are long
/// thin triangles covering each ray many times over.
fn bench_estimate(c: &mut Criterion) {
    let (_, mesh) = &solids()[1];
    let mut surface = OffsetSurface::new(mesh).unwrap();
    for &g in Shape::default().zonotope(1.0).unwrap().generators() {
        if g[0] != 0.0 || g[1] != 0.0 {
            surface.dilate(g).unwrap();
        }
    }
    let surface = surface.into_mesh().unwrap();
    let mut group = c.benchmark_group("memory_estimate");
    group.sample_size(10);
    for delta in [0.1, 0.05] {
        let frame = Frame::covering(&surface.bbox(), [0.0, 0.0, 1.0], delta, delta).unwrap();
        group.throughput(Throughput::Elements(count_fragments(&surface, &frame).unwrap()));
        group.bench_function(format!("offset-tori-{delta}/estimate"), |b| {
            b.iter(|| estimate_dexelization(&surface, &frame))
        });
        group.bench_function(format!("offset-tori-{delta}/count_fragments"), |b| {
            b.iter(|| count_fragments(&surface, &frame).unwrap())
        });
        let opts = DexelizeOptions::default();
        group.bench_function(format!("offset-tori-{delta}/dexelize"), |b| {
            b.iter(|| dexelize(&surface, &frame, &opts, &Progress::new()).unwrap())
        });
    }
    group.finish();
}

criterion_group!(benches, bench, bench_estimate);
criterion_main!(benches);
