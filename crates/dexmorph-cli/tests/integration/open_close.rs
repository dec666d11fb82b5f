//! Opening and closing keep their guarantees on the real models: `open(M) <= M <= close(M)` on
//! every ray of the output frame, with the default method and on dexels, for every family and
//! the ball at 1, 2 and 5 ray spacings; and both are idempotent.
//!
//! The families and the ball (whose approximations are made of lattice directions) run on the
//! lattice (whole column steps of the refined output lattice, the same tool in both halves),
//! where the rules hold exactly, up to the `f32` rounding of moved depths, and openings and
//! closings are idempotent within one ray spacing; no step may resample.

use dexmorph::grid::ray_set_ops::{combine, SetOp};
use dexmorph::offset::{offset, Method, Offset, OffsetOptions, Operation, SegmentMethod};
use dexmorph::sample::resample::resample;
use dexmorph::zonotope::{Fit, Zonotope};
use dexmorph::Solid;
use dexmorph::{dexelize, DexelGrid, DexelizeOptions, Mesh, MeshInfo, Progress, Result};
use rayon::prelude::*;

use crate::support::{files_in, models_dir};

type Family = fn(f64, Fit) -> Result<Zonotope>;
/// A zonotope of radius `r`.
type Shape = Box<dyn Fn(f64) -> Result<Zonotope> + Sync>;

fn shapes() -> Vec<(&'static str, Shape)> {
    let families: [(&str, Family); 4] = [
        ("cube", Zonotope::cube),
        ("rhombic-dodecahedron", Zonotope::rhombic_dodecahedron),
        ("truncated-octahedron", Zonotope::truncated_octahedron),
        ("truncated-cuboctahedron", Zonotope::truncated_cuboctahedron),
    ];
    let mut v: Vec<(&str, Shape)> = families
        .into_iter()
        .map(|(n, f)| (n, Box::new(move |r| f(r, Fit::Best)) as Shape))
        .collect();
    v.push(("ball", Box::new(|r| Zonotope::ball(r, r / 10.0, Fit::Best))));
    v
}

/// The longest interval of `a - b`, over every ray.
fn longest(a: &DexelGrid, b: &DexelGrid) -> f32 {
    let d = combine(SetOp::Difference, a, b).unwrap();
    d.depths().chunks_exact(2).map(|p| p[1] - p[0]).fold(0.0, f32::max)
}

/// Whether every point of `a` is within one ray spacing of `b`: on the ray itself or one of its
/// eight neighbours, within one spacing in depth.
fn within(a: &DexelGrid, b: &DexelGrid) -> bool {
    let reach = 1;
    let f = b.frame();
    let (nu, nw) = (f.nu() as i64, f.nw() as i64);
    let grown = f.delta() as f32;
    let mut near: Vec<(f32, f32)> = Vec::new();
    for r in 0..a.rays() {
        let ray = a.ray(r);
        if ray.is_empty() {
            continue;
        }
        let (i, j) = ((r as i64) % nu, (r as i64) / nu);
        near.clear();
        for dj in -reach..=reach {
            for di in -reach..=reach {
                let (x, y) = (i + di, j + dj);
                if (0..nu).contains(&x) && (0..nw).contains(&y) {
                    let ray = b.ray((y * nu + x) as usize);
                    near.extend(ray.chunks_exact(2).map(|p| (p[0] - grown, p[1] + grown)));
                }
            }
        }
        near.sort_by(|x, y| x.0.total_cmp(&y.0));
        // Each interval covered by the union of the grown neighbouring intervals.
        let covered = ray.chunks_exact(2).all(|p| {
            let mut at = p[0];
            for &(lo, hi) in &near {
                if lo <= at && hi > at {
                    at = hi;
                }
            }
            at >= p[1]
        });
        if !covered {
            return false;
        }
    }
    true
}

/// What breaks the rules for one case (`method` on `mesh` by `shape` at `r`, ray spacing
/// `delta`), or nothing.
fn broken_rules(
    mesh: &Mesh,
    shape: &(dyn Fn(f64) -> Result<Zonotope> + Sync),
    r: f64,
    delta: f64,
    method: Method,
) -> (Vec<String>, bool) {
    let options = OffsetOptions { method, ..OffsetOptions::new(delta) };
    let p = Progress::new();
    let run = |solid: Solid<'_>, op: Operation| -> Offset {
        offset(solid, &[op], shape, &options, &p)
            .unwrap_or_else(|e| panic!("{op:?} by {r} at {delta} ({method:?}): {e}"))
    };
    let opened = run(Solid::Mesh(mesh), Operation::Open(r));
    let closed = run(Solid::Mesh(mesh), Operation::Close(r));
    let on_dexels_only =
        [&opened, &closed].iter().all(|o| o.runs.iter().all(|r| r.method == Method::Dexel));
    let dexelized = |frame| dexelize(mesh, frame, &DexelizeOptions::default(), &p).unwrap().grid;
    let solid_o = dexelized(opened.grid.frame());
    let solid_c = dexelized(closed.grid.frame());
    let mut errors = Vec::new();
    if [&opened, &closed]
        .iter()
        .any(|o| o.chain.iter().any(|s| s.method == SegmentMethod::Resampled))
    {
        errors.push("a step resampled".to_string());
    }
    let b = mesh.bbox();
    let extent = (0..3).map(|k| b.max[k] - b.min[k]).fold(0.0, f64::max);
    // The f32 rounding of moved depths, relative to the part's size.
    let eps = 2e-6 * extent as f32;
    let out = longest(&opened.grid, &solid_o);
    if out > eps {
        errors.push(format!("the opening leaves M by {out}"));
    }
    let missed = longest(&solid_c, &closed.grid);
    if missed > eps {
        errors.push(format!("the closing misses M by {missed}"));
    }
    // Idempotence: opening (closing) twice in one sequence, on the same lattice, gives the
    // opening (closing) again, within one ray spacing.
    let twice = |op, once: &Offset| {
        let t = offset(Solid::Mesh(mesh), &[op, op], shape, &options, &p).unwrap();
        let g = resample(&t.grid, once.grid.frame(), &p).unwrap().grid;
        within(&once.grid, &g) && within(&g, &once.grid)
    };
    if !twice(Operation::Open(r), &opened) {
        errors.push("opening twice differs by more than one ray spacing".to_string());
    }
    if !twice(Operation::Close(r), &closed) {
        errors.push("closing twice differs by more than one ray spacing".to_string());
    }
    (errors, on_dexels_only)
}

#[test]
fn open_lies_in_the_solid_and_close_contains_it_on_every_ray() {
    let Some(dir) = models_dir() else { return };
    let mut meshes = Vec::new();
    for sub in ["cad", "organic"] {
        for path in files_in(&dir.join(sub)) {
            let mesh = Mesh::new(dexmorph_io::load_mesh(&path).unwrap().buffer).unwrap();
            let info = MeshInfo::of(&mesh);
            if info.closed && info.oriented {
                meshes.push((path.file_name().unwrap().to_string_lossy().into_owned(), mesh));
            }
        }
    }
    assert!(meshes.len() >= 19, "{} closed models", meshes.len());
    let shapes = shapes();
    let cases: Vec<(usize, usize, f64)> = (0..meshes.len())
        .flat_map(|m| (0..shapes.len()).flat_map(move |s| [1.0, 2.0, 5.0].map(|k| (m, s, k))))
        .collect();
    let failures: Vec<String> = cases
        .par_iter()
        .flat_map_iter(|&(m, s, spacings)| {
            let (name, mesh) = &meshes[m];
            let (shape_name, shape) = &shapes[s];
            let b = mesh.bbox();
            let extent = (0..3).map(|k| b.max[k] - b.min[k]).fold(0.0, f64::max);
            let delta = extent / 24.0;
            let r = spacings * delta;
            let case = |method| format!("{name} {shape_name} r = {spacings} delta {method:?}");
            let (auto, on_dexels_only) = broken_rules(mesh, &**shape, r, delta, Method::Auto);
            let mut found: Vec<String> =
                auto.into_iter().map(|e| format!("{}: {e}", case(Method::Auto))).collect();
            // Where the default ran on dexels alone, it was the dexel method.
            if !on_dexels_only {
                let (dexel, _) = broken_rules(mesh, &**shape, r, delta, Method::Dexel);
                found.extend(dexel.into_iter().map(|e| format!("{}: {e}", case(Method::Dexel))));
            }
            found
        })
        .collect();
    assert!(
        failures.is_empty(),
        "{} failures in {} cases:\n{}",
        failures.len(),
        cases.len(),
        failures.join("\n")
    );
}
