//! Dexelization of the real test models against their exact volumes.

use dexmorph::{dexelize, DexelizeOptions, Frame, GridStats, Mesh, Progress};

use crate::support::{files_in, models_dir};

/// Eight fixed pseudo-random unit directions (xorshift, seeded), plus the three axes.
fn directions() -> Vec<[f64; 3]> {
    let mut s = 0x9E37_79B9_7F4A_7C15u64;
    let mut next = || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    };
    let mut dirs = vec![[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    while dirs.len() < 11 {
        let v = [next(), next(), next()];
        let n = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        if n > 0.1 && n <= 1.0 {
            dirs.push(v.map(|c| c / n));
        }
    }
    dirs
}

/// Bounds on `|V(P(R)) - V(M)|` for `mesh` sampled by `frame`, as `(rigorous, lattice)`.
///
/// Rigorous: a point of `P(R)` outside `M` (or of `M` outside `P(R)`) lies in a cell column at
/// depth `t` whose centre point at `t` is on the other side of the surface, so a lateral
/// segment of length at most `r = delta / sqrt(2)` (half the cell diagonal) joins it to the
/// surface. Such points lie in the union over faces `f` of `f (+) D_r`, `D_r` the lateral
/// disc, of volume `2 r A_f |n_f x v| + pi r^2 h_f` (mixed volumes of a planar polygon and a
/// disc; `h_f` the face's extent along `v`). This bound is loose: along curved and oblique
/// faces the per-cell errors change sign and cancel.
///
/// Lattice: faces parallel to the rays do not cancel. Each is in effect moved to the cell
/// boundary nearest to it, by up to `delta / 2 (|n.u| + |n.w|)` along its normal, and both
/// faces of a plate move the same way, so their error adds up to `sum A_f delta / 2 (|n.u| +
/// |n.w|)` over the faces parallel to the rays (a CAD plate of thickness `t` sampled across
/// it is off by up to `delta / t`: `1002_tray_bottom`, 3.175 thick at `delta` = 0.89, by 12%).
fn sampling_bounds(mesh: &Mesh, frame: &Frame) -> (f64, f64) {
    let dot = |a: [f64; 3], b: [f64; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    let (v, u, w, delta) = (frame.direction(), frame.u(), frame.w(), frame.delta());
    let (mut rigorous, mut lattice) = (0.0, 0.0);
    for t in 0..mesh.triangles().len() {
        let [a, b, c] = mesh.corners(t);
        let e1 = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
        let e2 = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
        let n = [
            e1[1] * e2[2] - e1[2] * e2[1],
            e1[2] * e2[0] - e1[0] * e2[2],
            e1[0] * e2[1] - e1[1] * e2[0],
        ];
        let twice_area = dot(n, n).sqrt();
        if twice_area == 0.0 {
            continue;
        }
        let area = twice_area / 2.0;
        let along = dot(n, v).abs() / twice_area;
        let lateral = (1.0 - along * along).max(0.0).sqrt();
        let depth = [a, b, c].map(|p| dot(p, v));
        let h = depth.iter().cloned().fold(f64::MIN, f64::max)
            - depth.iter().cloned().fold(f64::MAX, f64::min);
        rigorous +=
            2f64.sqrt() * delta * area * lateral + std::f64::consts::FRAC_PI_2 * delta * delta * h;
        if along < 1e-9 {
            lattice += area * delta / 2.0 * (dot(n, u).abs() + dot(n, w).abs()) / twice_area;
        }
    }
    (rigorous, lattice)
}

/// The divergence-theorem volume of all triangles, closed or not: `angle_block.STL` has 46
/// vertex pairs between 1e-33 and 1e-16 apart (noise of its CAD export), so welded by exact
/// position it is not closed, but its volume is well defined all the same.
fn enclosed_volume(mesh: &Mesh) -> f64 {
    (0..mesh.triangles().len())
        .map(|t| {
            let [a, b, c] = mesh.corners(t);
            a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0])
                + a[2] * (b[0] * c[1] - b[1] * c[0])
        })
        .sum::<f64>()
        / 6.0
}

#[test]
fn closed_models_dexelize_balanced_with_their_volume() {
    let Some(dir) = models_dir() else { return };
    let mut models = files_in(&dir.join("organic"));
    // featuretype.3MF is the one cad model that is not watertight (see the models README).
    models
        .extend(files_in(&dir.join("cad")).into_iter().filter(|p| !p.ends_with("featuretype.3MF")));
    assert!(models.len() >= 23, "{models:?}");
    let mut worst = (0.0, String::new());
    let mut failures = Vec::new();
    for path in &models {
        let loaded = dexmorph_io::load_mesh(path).unwrap();
        let mesh = Mesh::new(loaded.buffer).unwrap();
        let exact = enclosed_volume(&mesh);
        let ext = mesh.bbox().extent();
        let delta = ext[0].max(ext[1]).max(ext[2]) / 400.0;
        for v in directions() {
            let frame = Frame::covering(&mesh.bbox(), v, delta, delta).unwrap();
            let d = dexelize(&mesh, &frame, &DexelizeOptions::default(), &Progress::new())
                .unwrap_or_else(|e| panic!("{} along {v:?}: {e}", path.display()));
            assert_eq!(d.unbalanced_rays, 0);
            assert_eq!(d.clipped_triangles, 0);
            let volume = GridStats::of(&d.grid).volume;
            let err = (volume - exact).abs();
            let (bound, lattice) = sampling_bounds(&mesh, &frame);
            // 0.5% for what cancels, plus the lattice error of faces parallel to the rays,
            // and never more than the rigorous bound.
            let tolerance = (0.005 * exact + lattice).min(bound);
            let name = path.file_name().unwrap().to_string_lossy();
            if err > tolerance {
                failures.push(format!("{name} along {v:?}: {volume} vs {exact}"));
            }
            if lattice == 0.0 && err / exact > worst.0 {
                worst = (err / exact, format!("{name} along {v:?}"));
            }
        }
    }
    assert!(failures.is_empty(), "{failures:#?}");
    eprintln!(
        "largest relative volume error without faces parallel to the rays: {:.3e} ({})",
        worst.0, worst.1
    );
}
