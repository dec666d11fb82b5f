//! Implicit solids: a gyroid sampled by interval subdivision against dense evaluation of the
//! same field at every sample of every ray (the peer a voxel pipeline pays).
//!
//! The case: a 50 mm cube of gyroid of period 5 mm at 0.05 mm (1000 x 1000 rays,
//! 1000 samples deep). Run with `RAYON_NUM_THREADS=2 cargo bench -p dexmorph --bench implicit`.

use std::f64::consts::TAU;
use std::time::Instant;

use criterion::{criterion_group, criterion_main, Criterion};
use dexmorph::geometry::Aabb;
use dexmorph::{Frame, Implicit, Progress, Tpms};
use rayon::prelude::*;

const SIDE: f64 = 50.0;
const PERIOD: f64 = 5.0;
const DELTA: f64 = 0.05;

/// The gyroid at every sample centre of every ray along z, written out by hand (no tape):
/// the number of samples inside.
fn dense(n: usize) -> u64 {
    let k = TAU / PERIOD;
    (0..n)
        .into_par_iter()
        .map(|j| {
            let y = (j as f64 + 0.5) * DELTA * k;
            let (sy, cy) = y.sin_cos();
            let mut inside = 0u64;
            for i in 0..n {
                let x = (i as f64 + 0.5) * DELTA * k;
                let (sx, cx) = x.sin_cos();
                for s in 0..n {
                    let z = (s as f64 + 0.5) * DELTA * k;
                    let f = sx * cy + sy * z.cos() + z.sin() * cx;
                    inside += u64::from(f <= 0.0);
                }
            }
            inside
        })
        .sum()
}

fn bench(c: &mut Criterion) {
    let bbox = Aabb { min: [0.0; 3], max: [SIDE; 3] };
    let mut group = c.benchmark_group("implicit");
    group.sample_size(10);
    for (label, rotate, direction) in [
        ("gyroid-50mm/z", [0.0; 3], [0.0, 0.0, 1.0]),
        ("gyroid-50mm-rotated/z", [30.0, 20.0, 10.0], [0.0, 0.0, 1.0]),
        ("gyroid-50mm/oblique", [0.0; 3], [0.3, -0.5, 0.81]),
    ] {
        let solid = Implicit::tpms(Tpms::Gyroid, PERIOD, rotate, 0.0, bbox).unwrap();
        let frame = Frame::covering(&bbox, direction, DELTA, 0.0).unwrap();
        let start = Instant::now();
        let (grid, report) = solid.sample(&frame, &Progress::new()).unwrap();
        eprintln!(
            "{label}: {:.3} s once, {} rays, {} intervals, {} evaluations ({:.1} per ray), \
             {} unresolved spans",
            start.elapsed().as_secs_f64(),
            grid.rays(),
            grid.intervals(),
            report.evaluations,
            report.evaluations as f64 / grid.rays() as f64,
            report.unresolved_spans
        );
        group.bench_function(label, |b| b.iter(|| solid.sample(&frame, &Progress::new()).unwrap()));
    }
    let n = (SIDE / DELTA).round() as usize;
    let start = Instant::now();
    let inside = dense(n);
    eprintln!(
        "dense peer: {:.3} s once, {} samples, {:.4} inside",
        start.elapsed().as_secs_f64(),
        n * n * n,
        inside as f64 / (n * n * n) as f64
    );
    group.bench_function("gyroid-50mm/dense-peer", |b| b.iter(|| dense(n)));
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
