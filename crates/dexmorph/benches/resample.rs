//! Resampling: surface, not volume.
//!
//! A slab of fixed lateral size (4000 cells: a plate four times wider than its thickest
//! version, so its sides add half as much surface as its faces), 10 and 1000 cells thick,
//! tilted 20 degrees from z, is
//! dexelized along z and resampled along an oblique direction 15 degrees from its normal,
//! by the oblique method and (into the x frame) by the axis transposition. `core` targets
//! only the rays that cross the two large faces (the same rays for both thicknesses: the
//! same surface, 100 times the volume); `full` targets the whole slab (whose sides add
//! surface too). A 64 mm sphere at 0.05 mm gives the throughput of both methods.
//!
//! Before the criterion runs, a summary prints the thick / thin time ratios and the
//! throughputs (output fragments per second of wall time, the fastest of five runs); the
//! ratios use CPU time, which a shared machine disturbs less than the wall clock.

use std::time::Instant;

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use dexmorph::grid::frame::basis_for;
use dexmorph::mesh::primitives::{cuboid, icosphere};
use dexmorph::sample::resample::{resample_axis, resample_oblique, Resampled};
use dexmorph::{dexelize, Aabb, Axis, DexelGrid, DexelizeOptions, Frame, Mesh, Progress};

const DELTA: f64 = 0.05;
/// Lateral size of the slab, in cells.
const SIDE: f64 = 4000.0;

fn unit(v: [f64; 3]) -> [f64; 3] {
    let n = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    v.map(|c| c / n)
}

/// The slab normal (20 degrees from z) and the oblique resampling direction (15 degrees
/// from the normal).
fn directions() -> ([f64; 3], [f64; 3]) {
    let a = 20f64.to_radians();
    let n = unit([a.sin(), 0.3 * a.sin(), a.cos()]);
    let (u, w) = basis_for(n);
    let b = 15f64.to_radians();
    let v = unit([0, 1, 2].map(|k| b.cos() * n[k] + b.sin() * (0.6 * u[k] + 0.8 * w[k])));
    (n, v)
}

/// A `SIDE x SIDE x thickness` cells box centred at the origin, with normal `n`.
fn slab(thickness: f64) -> Mesh {
    let (n, _) = directions();
    let (u, w) = basis_for(n);
    let (h, t) = (0.5 * SIDE * DELTA, 0.5 * thickness * DELTA);
    let mut b = cuboid([-h, -h, -t], [h, h, t]);
    for p in &mut b.vertices {
        *p = [0, 1, 2].map(|k| p[0] * u[k] + p[1] * w[k] + p[2] * n[k]);
    }
    Mesh::new(b).unwrap()
}

fn dexel(mesh: &Mesh, frame: &Frame) -> DexelGrid {
    dexelize(mesh, frame, &DexelizeOptions::default(), &Progress::new()).unwrap().grid
}

/// On-CPU nanoseconds of all threads of this process so far (Linux), if available.
fn cpu_ns() -> Option<u64> {
    let mut total = 0;
    for task in std::fs::read_dir("/proc/self/task").ok()? {
        let stat = std::fs::read_to_string(task.ok()?.path().join("schedstat")).ok()?;
        total += stat.split_whitespace().next()?.parse::<u64>().ok()?;
    }
    Some(total)
}

/// The fastest wall time of five runs, the mean CPU time per run (all threads; on a shared
/// machine it measures the work better than the wall clock), and the last result.
fn timed(f: impl Fn() -> Resampled) -> (f64, f64, Resampled) {
    let mut best = f64::INFINITY;
    let mut last = None;
    let before = cpu_ns();
    for _ in 0..5 {
        let t = Instant::now();
        last = Some(f());
        best = best.min(t.elapsed().as_secs_f64());
    }
    let cpu = match (before, cpu_ns()) {
        (Some(a), Some(b)) => (b - a) as f64 * 1e-9 / 5.0,
        _ => f64::NAN,
    };
    (best, cpu, last.unwrap())
}

struct Case {
    name: String,
    grid: DexelGrid,
    target: Frame,
    axis: bool,
}

fn cases() -> Vec<Case> {
    let (_, v) = directions();
    // The rays crossing a central 30% x 30% patch of both large faces.
    let c = 0.15 * SIDE * DELTA;
    let core =
        Frame::covering(&Aabb { min: [-c, -c, -0.01], max: [c, c, 0.01] }, v, DELTA, 0.0).unwrap();
    let mut out = Vec::new();
    for thickness in [10.0, 1000.0] {
        let mesh = slab(thickness);
        let source = Frame::axis_covering(&mesh.bbox(), Axis::Z, DELTA, DELTA).unwrap();
        let grid = dexel(&mesh, &source);
        let full = Frame::covering(&mesh.bbox(), v, DELTA, DELTA).unwrap();
        let x = Frame::axis_covering(&mesh.bbox(), Axis::X, DELTA, DELTA).unwrap();
        let t = thickness as u32;
        for (label, target, axis) in [("core", core, false), ("full", full, false), ("x", x, true)]
        {
            let name = format!("slab-{t}/{}", if axis { "axis x" } else { label });
            let name = if axis { name } else { format!("{name} oblique") };
            out.push(Case { name, grid: grid.clone(), target, axis });
        }
    }
    let sphere = Mesh::new(icosphere([32.0, 32.0, 32.0], 32.0, 6)).unwrap();
    let source = Frame::axis_covering(&sphere.bbox(), Axis::Z, DELTA, DELTA).unwrap();
    let grid = dexel(&sphere, &source);
    let x = Frame::axis_covering(&sphere.bbox(), Axis::X, DELTA, DELTA).unwrap();
    let oblique = Frame::covering(&sphere.bbox(), [0.3, -0.5, 0.81], DELTA, DELTA).unwrap();
    out.push(Case { name: "sphere-64mm/axis x".into(), grid: grid.clone(), target: x, axis: true });
    out.push(Case { name: "sphere-64mm/oblique".into(), grid, target: oblique, axis: false });
    out
}

fn run(case: &Case) -> Resampled {
    let p = Progress::new();
    if case.axis {
        resample_axis(&case.grid, &case.target, &p).unwrap()
    } else {
        resample_oblique(&case.grid, &case.target, &p).unwrap()
    }
}

fn summary(cases: &[Case]) {
    let mut cpu = std::collections::HashMap::new();
    eprintln!(
        "{:<28} {:>10} {:>10} {:>10} {:>9} {:>9} {:>11} {:>12}",
        "case", "in frags", "rays", "out frags", "wall s", "cpu s", "frags/s", "cpu ns/frag"
    );
    for case in cases {
        let (wall, seconds, r) = timed(|| run(case));
        let frags = r.grid.fragments();
        eprintln!(
            "{:<28} {:>10} {:>10} {:>10} {:>9.4} {:>9.4} {:>11.3e} {:>12.1}",
            case.name,
            case.grid.fragments(),
            r.grid.rays(),
            frags,
            wall,
            seconds,
            frags as f64 / wall,
            seconds * 1e9 / frags as f64
        );
        cpu.insert(case.name.clone(), seconds);
    }
    // Surface (in cells^2) of the slabs: the sides of the thick one add to its two faces;
    // its volume is 100 times the thin one's.
    let area = |t: f64| 2.0 * SIDE * SIDE + 4.0 * SIDE * t;
    eprintln!("slab 1000 / 10 cells thick: surface ratio {:.2}", area(1000.0) / area(10.0));
    for what in ["core oblique", "full oblique", "axis x"] {
        let (thin, thick) = (cpu[&format!("slab-10/{what}")], cpu[&format!("slab-1000/{what}")]);
        eprintln!("slab 1000 / 10 cells thick, {what}: cpu time ratio {:.2}", thick / thin);
    }
}

fn bench(c: &mut Criterion) {
    let cases = cases();
    summary(&cases);
    let mut group = c.benchmark_group("resample");
    group.sample_size(10);
    // The slabs (tens of millions of fragments) are timed by the summary only.
    for case in cases.iter().filter(|c| c.name.starts_with("sphere")) {
        let out = run(case).grid.fragments();
        group.throughput(Throughput::Elements(out as u64));
        group.bench_function(case.name.as_str(), |b| b.iter(|| run(case)));
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
