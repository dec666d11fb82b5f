//! Rendering: a 1024 x 1024 picture of a 64 mm model, from its mesh and from its dexel grid
//! at 0.05 mm, without a GPU.
//!
//! The model is a stack of eight tori (64 mm across and 64 mm high, about 80 000
//! triangles); along z at 0.05 mm its grid holds about ten million fragments. Before the
//! criterion runs, a summary prints the fastest wall time of three runs of each path, with
//! the default 3 x 3 anti-aliasing and with 2 x 2, and the phases of the grid path
//! (resampling along the view and shading).

use std::time::Instant;

use criterion::{criterion_group, criterion_main, Criterion};
use dexmorph::mesh::primitives::{merge, torus};
use dexmorph::render::camera::{Camera, View};
use dexmorph::render::camera_dexelization::camera_dexelization;
use dexmorph::render::shade::{shade, Material};
use dexmorph::render::{cameras_at_one_scale, render, screen_box};
use dexmorph::Solid;
use dexmorph::{dexelize, Axis, DexelGrid, Frame, Mesh, Progress};

const DELTA: f64 = 0.05;
const SIZE: usize = 1024;

fn model() -> Mesh {
    let parts: Vec<_> =
        (0..8).map(|k| torus([32.0, 32.0, 4.0 + 8.0 * k as f64], 28.0, 4.0, 160, 32)).collect();
    Mesh::new(merge(&parts)).unwrap()
}

fn grid(mesh: &Mesh) -> DexelGrid {
    let frame = Frame::axis_covering(&mesh.bbox(), Axis::Z, DELTA, DELTA).unwrap();
    dexelize(mesh, &frame, &Default::default(), &Progress::new()).unwrap().grid
}

fn camera(solid: &Solid, antialias: usize) -> Camera {
    let view = View::named("iso").unwrap();
    let b = screen_box(solid, &view);
    cameras_at_one_scale(&[(b, view)], (SIZE, SIZE), antialias).unwrap()[0]
}

/// The fastest wall time of three runs of `f`.
fn best_of_3(f: impl Fn()) -> f64 {
    (0..3)
        .map(|_| {
            let t = Instant::now();
            f();
            t.elapsed().as_secs_f64()
        })
        .fold(f64::INFINITY, f64::min)
}

fn summary(mesh: &Mesh, grid: &DexelGrid) {
    eprintln!(
        "model: {} triangles; grid at {DELTA}: {} rays, {} fragments",
        mesh.triangles().len(),
        grid.rays(),
        grid.fragments()
    );
    let m = Material::default();
    for antialias in [3, 2] {
        for (name, solid) in [("mesh", Solid::Mesh(mesh)), ("grid", Solid::Grid(grid))] {
            let cam = camera(&solid, antialias);
            let wall = best_of_3(|| {
                render(&solid, &cam, &m, &Progress::new()).unwrap();
            });
            eprintln!(
                "{name} {SIZE}x{SIZE} at {antialias}x{antialias} samples ({} rays): {wall:.3} s",
                cam.samples_wide() * cam.samples_high()
            );
        }
    }
    let cam = camera(&Solid::Grid(grid), 3);
    let t = Instant::now();
    let surface = camera_dexelization(grid, &cam, &Progress::new()).unwrap();
    let seen = t.elapsed().as_secs_f64();
    let t = Instant::now();
    shade(&surface, &cam, &m);
    eprintln!(
        "grid path phases: camera dexelization {seen:.3} s, shading {:.3} s",
        t.elapsed().as_secs_f64()
    );
}

fn bench(c: &mut Criterion) {
    let mesh = model();
    let grid = grid(&mesh);
    summary(&mesh, &grid);
    let m = Material::default();
    let mut group = c.benchmark_group("render-1024-2x2");
    group.sample_size(10);
    for (name, solid) in [("mesh", Solid::Mesh(&mesh)), ("grid", Solid::Grid(&grid))] {
        let cam = camera(&solid, 2);
        group.bench_function(name, |b| b.iter(|| render(&solid, &cam, &m, &Progress::new())));
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
