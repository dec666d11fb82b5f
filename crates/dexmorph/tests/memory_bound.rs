//! The byte bound of a dexelization against the heap the dexelization really takes, measured
//! by a counting allocator (its own test binary: the allocator counts the whole process, so
//! it holds one test).

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

use dexmorph::mesh::primitives::{icosphere, merge, torus};
use dexmorph::offset::mesh_offset::OffsetSurface;
use dexmorph::sample::memory_estimate::estimate_dexelization;
use dexmorph::{dexelize, DexelizeOptions, Fit, Frame, Mesh, Progress, Zonotope};

/// The system allocator, counting the bytes in use and their peak.
struct Counting;

static IN_USE: AtomicUsize = AtomicUsize::new(0);
static PEAK: AtomicUsize = AtomicUsize::new(0);

fn grew(bytes: usize) {
    let now = IN_USE.fetch_add(bytes, Ordering::Relaxed) + bytes;
    PEAK.fetch_max(now, Ordering::Relaxed);
}

// SAFETY: every call is the system allocator's, with its arguments; the counters only add.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let p = unsafe { System.alloc(layout) };
        if !p.is_null() {
            grew(layout.size());
        }
        p
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) };
        IN_USE.fetch_sub(layout.size(), Ordering::Relaxed);
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        let p = unsafe { System.realloc(ptr, layout, new_size) };
        if !p.is_null() {
            IN_USE.fetch_sub(layout.size(), Ordering::Relaxed);
            grew(new_size);
        }
        p
    }
}

#[global_allocator]
static ALLOCATOR: Counting = Counting;

/// An offset surface: `mesh` dilated by the truncated cuboctahedron of radius `r`.
fn dilated(mesh: &Mesh, r: f64) -> Mesh {
    let mut s = OffsetSurface::new(mesh).unwrap();
    for &g in Zonotope::truncated_cuboctahedron(r, Fit::Best).unwrap().generators() {
        s.dilate(g).unwrap();
    }
    s.into_mesh().unwrap()
}

#[test]
fn the_byte_bound_holds_for_the_heap_a_dexelization_takes() {
    let sphere = Mesh::new(icosphere([0.3, -0.2, 0.1], 1.0, 4)).unwrap();
    let spheres: Vec<_> =
        (0..10).map(|k| icosphere([0.1 * f64::from(k), 0.0, 0.0], 1.0, 3)).collect();
    let tori = Mesh::new(merge(&[
        torus([0.0, 0.0, 0.0], 2.0, 0.6, 64, 24),
        torus([0.0, 0.0, 0.8], 1.4, 0.4, 64, 24),
    ]))
    .unwrap();
    let cases = [
        ("sphere", sphere.clone(), 0.005),
        ("ten spheres", Mesh::new(merge(&spheres)).unwrap(), 0.01),
        ("sphere dilated", dilated(&sphere, 0.3), 0.01),
        ("tori dilated", dilated(&tori, 0.2), 0.02),
    ];
    for (name, mesh, delta) in &cases {
        for dir in [[0.0, 0.0, 1.0], [0.3, -0.5, 0.81]] {
            let frame = Frame::covering(&mesh.bbox(), dir, *delta, *delta).unwrap();
            // The estimate also starts the thread pool, whose allocations stay.
            let e = estimate_dexelization(mesh, &frame);
            let before = IN_USE.load(Ordering::Relaxed);
            PEAK.store(before, Ordering::Relaxed);
            let d = dexelize(mesh, &frame, &DexelizeOptions::default(), &Progress::new());
            let peak = (PEAK.load(Ordering::Relaxed) - before) as u64;
            drop(d.unwrap());
            // The mesh is already in memory: the bound counts it, the peak does not.
            let (v, t) = (mesh.vertices().len() as u64, mesh.triangles().len() as u64);
            let bound = e.bytes - 24 * v - 12 * t;
            println!(
                "{name} {dir:?} at {delta}: {} fragments bounded, heap peak {peak} B, bound \
                 {bound} B ({:.2} x)",
                e.fragments,
                bound as f64 / peak as f64
            );
            assert!(peak <= bound, "{name} {dir:?}: peak {peak} > bound {bound}");
        }
    }
}
