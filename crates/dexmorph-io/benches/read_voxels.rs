//! Voxel volumes: a 512^3 label volume (uncompressed NIfTI-1, `u8`, written here) read into
//! occupancy bits and sampled into its native frame, one ray per column of voxels.
//!
//! Two geometries: isotropic 0.5 mm voxels and 0.5 x 0.5 x 1.2 mm voxels under a rotation
//! (sform), both with the rays along index z; and an oblique frame at twice the voxel spacing
//! (the DDA). Times are the fastest of three runs; the volume is checked against the count of
//! voxels times the voxel volume.

use std::time::Instant;

use dexmorph::{Frame, GridStats, Progress, VoxelMode};
use dexmorph_io::{read_voxels, VoxelOptions};

const N: usize = 512;

/// A NIfTI-1 file of `u8` labels with the sform rows `srow`.
fn nifti(labels: &[u8], srow: [[f32; 4]; 3]) -> Vec<u8> {
    nifti_of(N as i16, 2, 8, labels, srow)
}

/// A NIfTI-1 file of an `n^3` volume of `datatype` (`bitpix` bits) holding `data`.
fn nifti_of(n: i16, datatype: i16, bitpix: i16, data: &[u8], srow: [[f32; 4]; 3]) -> Vec<u8> {
    let mut b = vec![0u8; 352];
    let mut put = |at: usize, v: &[u8]| b[at..at + v.len()].copy_from_slice(v);
    put(0, &348i32.to_le_bytes());
    for (k, d) in [3i16, n, n, n, 1, 1, 1, 1].iter().enumerate() {
        put(40 + 2 * k, &d.to_le_bytes());
    }
    put(70, &datatype.to_le_bytes());
    put(72, &bitpix.to_le_bytes());
    for k in 0..8 {
        put(76 + 4 * k, &1f32.to_le_bytes());
    }
    put(108, &352f32.to_le_bytes());
    put(254, &1i16.to_le_bytes());
    for (r, row) in srow.iter().enumerate() {
        for (k, x) in row.iter().enumerate() {
            put(280 + 16 * r + 4 * k, &x.to_le_bytes());
        }
    }
    put(344, b"n+1\0");
    b.extend_from_slice(data);
    b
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
    // Label 1: a ball of radius 200 voxels; label 2: a slab through it.
    let c = (N as f64 - 1.0) / 2.0;
    let mut labels = vec![0u8; N * N * N];
    for k in 0..N {
        for j in 0..N {
            for i in 0..N {
                let r2 = (i as f64 - c).powi(2) + (j as f64 - c).powi(2) + (k as f64 - c).powi(2);
                let v = &mut labels[i + N * (j + N * k)];
                if (100..140).contains(&k) {
                    *v = 2;
                } else if r2 < 200.0 * 200.0 {
                    *v = 1;
                }
            }
        }
    }
    let count = labels.iter().filter(|&&v| v == 1).count() as f64;
    let (s, co) = (0.6f32, 0.8f32);
    let geometries = [
        (
            "isotropic 0.5",
            [[0.5, 0.0, 0.0, 0.0], [0.0, 0.5, 0.0, 0.0], [0.0, 0.0, 0.5, 0.0]],
            0.125,
        ),
        (
            "0.5 x 0.5 x 1.2 rotated",
            [[0.5 * co, -0.5 * s, 0.0, 10.0], [0.5 * s, 0.5 * co, 0.0, -4.0], [0.0, 0.0, 1.2, 2.0]],
            0.3,
        ),
    ];
    let dir = tempfile::tempdir().expect("a temporary folder");
    let options = VoxelOptions { label: Some(1.0), ..VoxelOptions::default() };
    println!(
        "{N}^3 u8 labels (uncompressed .nii, {} MB), label 1: {count} voxels",
        N * N * N / 1_000_000
    );
    for (name, srow, voxel) in geometries {
        let path = dir.path().join("labels.nii");
        std::fs::write(&path, nifti(&labels, srow)).expect("written");
        let read = fastest(|| {
            read_voxels(&path, &options).expect("read");
        });
        let voxels = read_voxels(&path, &options).expect("read");
        let frame = voxels.native_frame().expect("a native frame");
        let sample = fastest(|| {
            voxels.sample(&frame, &Progress::new()).expect("sampled");
        });
        let both = fastest(|| {
            let v = read_voxels(&path, &options).expect("read");
            let f = v.native_frame().expect("a native frame");
            v.sample(&f, &Progress::new()).expect("sampled");
        });
        let (grid, _) = voxels.sample(&frame, &Progress::new()).expect("sampled");
        let volume = GridStats::of(&grid).volume;
        let exact = count * voxel;
        // An oblique frame at twice the spacing: the DDA through the cells.
        let spacing = 2.0 * voxels.spacing();
        let oblique =
            Frame::covering(&voxels.bbox(), [1.0, 2.0, 3.0], spacing, 0.0).expect("frame");
        let dda = fastest(|| {
            voxels.sample(&oblique, &Progress::new()).expect("sampled");
        });
        let (g, report) = voxels.sample(&oblique, &Progress::new()).expect("sampled");
        let oblique_error = (GridStats::of(&g).volume - exact).abs() / exact;
        println!(
            "{name}: oblique (1,2,3) at spacing {spacing}: {} rays, {} cells, {dda:.3} s, \
             volume relative error {oblique_error:.1e}",
            oblique.rays(),
            report.cells_visited
        );
        println!(
            "{name}: read {read:.3} s, sample {sample:.3} s, read + sample {both:.3} s; \
             {} intervals, volume {volume:.3} (count x voxel {exact:.3}, relative error {:.1e})",
            grid.intervals(),
            (volume - exact).abs() / exact
        );
    }
    // A level set: 256^3 f32 samples of the distance to a sphere of radius 100 voxels.
    let m = 256usize;
    let c = (m as f64 - 1.0) / 2.0;
    let mut bytes = Vec::with_capacity(4 * m * m * m);
    for k in 0..m {
        for j in 0..m {
            for i in 0..m {
                let r = ((i as f64 - c).powi(2) + (j as f64 - c).powi(2) + (k as f64 - c).powi(2))
                    .sqrt();
                bytes.extend(((100.0 - r) as f32).to_le_bytes());
            }
        }
    }
    let srow = [[0.5, 0.0, 0.0, 0.0], [0.0, 0.5, 0.0, 0.0], [0.0, 0.0, 0.5, 0.0]];
    let path = dir.path().join("distance.nii");
    std::fs::write(&path, nifti_of(m as i16, 16, 32, &bytes, srow)).expect("written");
    let level = VoxelOptions { mode: VoxelMode::Levelset, threshold: Some(0.0), ..options };
    let level = VoxelOptions { label: None, ..level };
    let read = fastest(|| {
        read_voxels(&path, &level).expect("read");
    });
    let voxels = read_voxels(&path, &level).expect("read");
    let frame = voxels.native_frame().expect("a native frame");
    let sample = fastest(|| {
        voxels.sample(&frame, &Progress::new()).expect("sampled");
    });
    let (grid, _) = voxels.sample(&frame, &Progress::new()).expect("sampled");
    let exact = 4.0 / 3.0 * std::f64::consts::PI * 50f64.powi(3);
    let volume = GridStats::of(&grid).volume;
    println!(
        "level set {m}^3 f32 (sphere of radius 50 at 0.5): read {read:.3} s, sample {sample:.3} s; \
         volume relative error {:.1e}",
        (volume - exact).abs() / exact
    );
}
