//! Slicing: layers per second of a 64 mm sphere at 0.05 mm pixels and 0.05 mm layers.
//!
//! The sphere is dexelized into its slice frame (1282 x 1282 pixels, 1280 layers) once;
//! the benchmark computes one batch of layers (binary, and 2 x 2 anti-aliased), and the
//! contours of one layer image (what an SVG layer costs beyond its pixels).

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use dexmorph::fabricate::layer_contours::layer_contours;
use dexmorph::fabricate::slice_layers::{slice_frame, LayerStack, SliceOptions};
use dexmorph::mesh::primitives::icosphere;
use dexmorph::{dexelize, DexelGrid, DexelizeOptions, Mesh, Progress};

fn sliced(antialias: Option<u32>) -> (DexelGrid, LayerStack) {
    let mesh = Mesh::new(icosphere([32.0, 32.0, 32.0], 32.0, 6)).expect("a sphere");
    let options = SliceOptions { layer_height: 0.05, pixel: 0.05, antialias };
    let frame = slice_frame(&mesh.bbox(), &options).expect("a frame");
    let d = dexelize(&mesh, &frame, &DexelizeOptions::default(), &Progress::new()).expect("grid");
    let stack = LayerStack::new(&d.grid, &options).expect("a stack");
    (d.grid, stack)
}

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("slice");
    group.sample_size(10);
    for (name, antialias) in [("binary", None), ("antialias 2", Some(2))] {
        let (grid, stack) = sliced(antialias);
        let (first, count) = (stack.layers() / 2, stack.batch_len());
        group.throughput(Throughput::Elements(count as u64));
        group.bench_function(format!("{name}, {count} layers"), |b| {
            b.iter(|| stack.render(&grid, first, count, &Progress::new()).expect("layers"))
        });
        if antialias.is_none() {
            let layer = stack.render(&grid, first, 1, &Progress::new()).expect("a layer");
            group.throughput(Throughput::Elements(1));
            group.bench_function("contours of one layer", |b| {
                b.iter(|| layer_contours(&layer[0].pixels, stack.width(), stack.height()))
            });
        }
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
