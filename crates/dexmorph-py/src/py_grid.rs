//! `dexmorph.DexelGrid`: per ray, the sorted intervals inside a solid.

use dexmorph::grid::ray_set_ops::{combine, complement, SetOp};
use dexmorph::offset::segment_morphology::{dilate_along, erode_along};
use std::path::PathBuf;

use dexmorph::{DexelGrid, GridStats, SampleOptions, Sampled, Sampling, Solid};
use dexmorph_io::DexMetadata;
use numpy::ndarray::ArrayView1;
use numpy::PyArray1;
use pyo3::exceptions::PyIndexError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{bbox_value, elements, integer_array, number_array, readonly_view};
use crate::py_frame::PyFrame;
use crate::py_mesh::PyMesh;
use crate::work::{cancellable, detached};
use crate::{core_error, FrameMismatchError};

/// A frame and, per ray, the sorted, disjoint closed intervals [a, b] (depths along the ray)
/// inside the solid.
///
/// Stored flat: `offsets` (rays + 1 entries) into `depths`, which holds a0 b0 a1 b1 ... ray
/// after ray; ray (i, j) is ray index j * nu + i. Grids are immutable: every operation returns
/// a new grid. Two grids are equal when their frames, domains and intervals are.
#[pyclass(name = "DexelGrid", module = "dexmorph._dexmorph", frozen)]
pub struct PyDexelGrid {
    pub(crate) grid: DexelGrid,
    unbalanced_rays: u64,
    negative_winding_rays: u64,
    clipped_triangles: u64,
    clipped_intervals: u64,
    resample_method: Option<&'static str>,
    pub(crate) metadata: Option<DexMetadata>,
    /// The name of the `.dex` file it was read from.
    pub(crate) file: Option<String>,
}

impl PyDexelGrid {
    /// The grid of a solid sampled in a frame, with what the sampling reported: a
    /// dexelization's counts of what was left out, or the resampling's method.
    pub(crate) fn from_sampled(s: Sampled) -> Self {
        match s.how {
            Sampling::Dexelized {
                unbalanced_rays,
                negative_winding_rays,
                clipped_triangles,
                ..
            } => Self {
                unbalanced_rays,
                negative_winding_rays,
                clipped_triangles,
                ..Self::derived(s.grid)
            },
            Sampling::Resampled { method, clipped_intervals } => Self {
                resample_method: Some(method.as_str()),
                clipped_intervals,
                ..Self::derived(s.grid)
            },
            Sampling::Found(_) | Sampling::Traversed(_) => Self::derived(s.grid),
            Sampling::Evaluated(report) => Self {
                unbalanced_rays: report.unbalanced_rays,
                negative_winding_rays: report.negative_winding_rays,
                ..Self::derived(s.grid)
            },
        }
    }

    /// A grid read from the `.dex` file named `file`, with the file's metadata.
    pub(crate) fn from_file(grid: DexelGrid, metadata: DexMetadata, file: String) -> Self {
        Self { metadata: Some(metadata), file: Some(file), ..Self::derived(grid) }
    }

    /// The grid of an offset, with its history: its first dexelization dropped
    /// `unbalanced_rays` rays.
    pub(crate) fn from_offset(grid: DexelGrid, unbalanced_rays: u64, history: DexMetadata) -> Self {
        Self { unbalanced_rays, metadata: Some(history), ..Self::derived(grid) }
    }

    /// A grid computed from other grids or arrays: nothing was left out of it.
    fn derived(grid: DexelGrid) -> Self {
        Self {
            grid,
            unbalanced_rays: 0,
            negative_winding_rays: 0,
            clipped_triangles: 0,
            clipped_intervals: 0,
            resample_method: None,
            metadata: None,
            file: None,
        }
    }

    /// `op(self, other)` ray by ray; grids of different frames are refused with the way to
    /// bring one into the other's frame.
    fn set_op(&self, py: Python<'_>, op: SetOp, other: &Self) -> PyResult<Self> {
        if self.grid.frame() != other.grid.frame() {
            return Err(FrameMismatchError::new_err(
                "the grids are in different frames; resample one into the other's frame first: \
                 b.resample(a.frame)",
            ));
        }
        detached(py, || combine(op, &self.grid, &other.grid)).map(Self::derived)
    }
}

#[pymethods]
impl PyDexelGrid {
    /// A grid from its arrays, checked by the core: `offsets` (integers, rays + 1 entries)
    /// starts at 0, never decreases, steps by even counts and ends at len(depths); the depths
    /// (converted to float32) of each ray are finite, strictly increasing and inside `domain`,
    /// the (lo, hi) depth range complements are taken in.
    #[staticmethod]
    fn from_arrays(
        py: Python<'_>,
        frame: &PyFrame,
        domain: (f32, f32),
        offsets: &Bound<'_, PyAny>,
        depths: &Bound<'_, PyAny>,
    ) -> PyResult<Self> {
        let offsets = elements(&integer_array(offsets, "offsets")?, "offsets")?
            .into_iter()
            .map(|o| {
                u32::try_from(o).map_err(|_| {
                    core_error(dexmorph::Error::InvalidGrid(format!(
                        "offset {o} is outside the range of uint32"
                    )))
                })
            })
            .collect::<PyResult<Vec<u32>>>()?;
        let depths = elements(&number_array::<f32>(depths)?, "depths")?;
        let frame = frame.frame;
        let grid =
            detached(py, || DexelGrid::from_parts(frame, [domain.0, domain.1], offsets, depths))?;
        Ok(Self::derived(grid))
    }

    /// The ray geometry.
    #[getter]
    fn frame(&self) -> PyFrame {
        PyFrame { frame: *self.grid.frame() }
    }

    /// The depth range (lo, hi) known to contain the solid; complements are taken within it.
    #[getter]
    fn domain(&self) -> (f32, f32) {
        let [lo, hi] = self.grid.domain();
        (lo, hi)
    }

    /// CSR offsets into `depths`, rays + 1 entries (uint32): a read-only view on the grid's
    /// memory, valid as long as the view lives.
    #[getter]
    fn offsets<'py>(slf: &Bound<'py, Self>) -> Bound<'py, PyArray1<u32>> {
        let view = ArrayView1::from(slf.get().grid.offsets());
        // SAFETY: the offsets belong to this frozen object, which never changes them.
        unsafe { readonly_view(view, slf.as_any()) }
    }

    /// All interval endpoints a0 b0 a1 b1 ..., ray after ray (float32): a read-only view on
    /// the grid's memory, valid as long as the view lives.
    #[getter]
    fn depths<'py>(slf: &Bound<'py, Self>) -> Bound<'py, PyArray1<f32>> {
        let view = ArrayView1::from(slf.get().grid.depths());
        // SAFETY: the depths belong to this frozen object, which never changes them.
        unsafe { readonly_view(view, slf.as_any()) }
    }

    /// Rays of the dexelization that ended unbalanced and lost their intervals (0 for grids
    /// made otherwise).
    #[getter]
    fn unbalanced_rays(&self) -> u64 {
        self.unbalanced_rays
    }

    /// Rays of the dexelization whose winding count went below zero somewhere (an inside-out
    /// or folded surface); they are kept, with the negative stretches outside (0 for grids
    /// made otherwise).
    #[getter]
    fn negative_winding_rays(&self) -> u64 {
        self.negative_winding_rays
    }

    /// Triangles of the dexelized mesh reaching outside the frame's cells (0 for grids made
    /// otherwise).
    #[getter]
    fn clipped_triangles(&self) -> u64 {
        self.clipped_triangles
    }

    /// For a grid made by `resample`: the source intervals whose box reached outside the
    /// target frame's cells, so that part of the solid is missing (0 for grids made otherwise).
    #[getter]
    fn clipped_intervals(&self) -> u64 {
        self.clipped_intervals
    }

    /// For a grid made by `resample`: the method that ran, 'axis' (exact lattice copy or
    /// transposition between axis frames of one lattice) or 'oblique' (hierarchical exact
    /// membership along arbitrary rays); None for grids made otherwise.
    #[getter]
    fn resample_method(&self) -> Option<&'static str> {
        self.resample_method
    }

    /// The dexel volume (the union of the boxes cell x [a, b]) sampled along the rays of
    /// `frame`: on every new ray, exactly the closed stretches inside it. The depth domain
    /// spans the volume's extent along the new direction. Parts outside the frame's cells are
    /// not sampled; the source intervals reaching there are counted in the result's
    /// `clipped_intervals` (0 when `frame` covers the grid's bbox), and `resample_method`
    /// says which method ran.
    ///
    /// Runs without the GIL; Ctrl-C cancels it.
    fn resample(&self, py: Python<'_>, frame: &PyFrame) -> PyResult<Self> {
        let target = frame.frame;
        let options = SampleOptions { clip: true, ..SampleOptions::default() };
        let solid = Solid::Grid(&self.grid);
        let r = cancellable(py, |progress| solid.sample(&target, &options, progress))?;
        Ok(Self::from_sampled(r))
    }

    /// For a grid read by `dexmorph.load`, the file's metadata, and for a result of
    /// `dexmorph.offset`, its history (as the command line writes it to a `.dex` file): a fresh
    /// dict with the keys tool, source, units, operations (dicts with op, radius, generators)
    /// and parameters; None for grids made otherwise.
    #[getter]
    fn metadata<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyAny>>> {
        self.metadata.as_ref().map(|m| crate::py_dex_file::to_dict(py, m)).transpose()
    }

    /// Writes the grid to `path` as a `.dex` file, every array and the frame bit for bit,
    /// atomically (a partial file never appears). `metadata` is a mapping with any of the keys
    /// tool, source, units, operations and parameters, of JSON values; without it the grid's
    /// own `metadata` is written (a loaded grid's, an offset's history). `tool` defaults to
    /// this library and version. A name without the `.dex` extension, unknown keys and values
    /// of the wrong type raise DexmorphError before anything is written; a file that cannot be
    /// created raises the OSError of the reason (FileNotFoundError, PermissionError, ...).
    ///
    /// Runs without the GIL.
    #[pyo3(signature = (path, metadata = None))]
    fn save(
        &self,
        py: Python<'_>,
        path: PathBuf,
        metadata: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<()> {
        crate::py_dex_file::save(py, &self.grid, self.metadata.as_ref(), &path, metadata)
    }

    /// The endpoints a0 b0 a1 b1 ... of ray (i, j), or of ray index i when j is omitted: a
    /// read-only float32 view into `depths`.
    #[pyo3(signature = (i, j = None))]
    fn ray<'py>(
        slf: &Bound<'py, Self>,
        i: i64,
        j: Option<i64>,
    ) -> PyResult<Bound<'py, PyArray1<f32>>> {
        let grid = &slf.get().grid;
        let frame = grid.frame();
        let index = match j {
            None => usize::try_from(i).ok().filter(|&r| r < frame.rays()).ok_or_else(|| {
                PyIndexError::new_err(format!("ray index {i} outside 0..{}", frame.rays()))
            })?,
            Some(j) => match (usize::try_from(i), usize::try_from(j)) {
                (Ok(a), Ok(b)) if a < frame.nu() && b < frame.nw() => b * frame.nu() + a,
                _ => {
                    return Err(PyIndexError::new_err(format!(
                        "ray ({i}, {j}) outside the {} x {} frame",
                        frame.nu(),
                        frame.nw()
                    )))
                }
            },
        };
        let view = ArrayView1::from(grid.ray(index));
        // SAFETY: the depths belong to this frozen object, which never changes them.
        Ok(unsafe { readonly_view(view, slf.as_any()) })
    }

    /// The stats keys of the command line: a dict with rays, intervals, fragments, volume
    /// (of the union of the boxes cell x [a, b]), bbox ([[xmin, ymin, zmin], [xmax, ymax,
    /// zmax]] of that union, None when there is no interval) and unbalanced_rays.
    fn stats<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let stats = py.detach(|| GridStats::of(&self.grid));
        let d = PyDict::new(py);
        d.set_item("rays", stats.rays)?;
        d.set_item("intervals", stats.intervals)?;
        d.set_item("fragments", stats.fragments)?;
        d.set_item("volume", stats.volume)?;
        d.set_item("bbox", bbox_value(&stats.bbox))?;
        d.set_item("unbalanced_rays", self.unbalanced_rays)?;
        Ok(d)
    }

    /// A closed, consistently outward-oriented, 2-manifold triangle mesh of the dexel volume:
    /// marching cubes on the lattice of the ray centres and the depth cells' centres, with the
    /// vertices on the rays at the interval endpoints themselves. Intervals that hold no
    /// lattice point (shorter than the ray spacing) are left out and gaps that hold none are
    /// closed. With `decimate` (a length in the model's units), the mesh is decimated so that
    /// every vertex of the full mesh lies within that distance of the result and the result's
    /// triangle centroids and edge midpoints within that distance of the full mesh; its
    /// vertices are vertices of the full mesh. An empty result raises DexmorphError.
    ///
    /// Runs without the GIL; Ctrl-C cancels it.
    #[pyo3(signature = (decimate = None))]
    fn to_mesh(&self, py: Python<'_>, decimate: Option<f64>) -> PyResult<PyMesh> {
        crate::py_export::to_mesh(py, &self.grid, decimate)
    }

    /// Dilation by the segment [-d, d] along the rays (d >= 0): interval ends move outward by
    /// d and gaps of at most 2d close. The depth domain grows by d at each end.
    fn dilate_along(&self, py: Python<'_>, d: f64) -> PyResult<Self> {
        detached(py, || dilate_along(&self.grid, d)).map(Self::derived)
    }

    /// Erosion by the segment [-d, d] along the rays (d >= 0): interval ends move inward by d
    /// and intervals of length at most 2d vanish. The depth domain is kept.
    fn erode_along(&self, py: Python<'_>, d: f64) -> PyResult<Self> {
        detached(py, || erode_along(&self.grid, d)).map(Self::derived)
    }

    /// Regularized union with a grid of the same frame (FrameMismatchError otherwise: resample
    /// one into the other's frame first); the domain is the hull of both.
    fn union(&self, py: Python<'_>, other: &Self) -> PyResult<Self> {
        self.set_op(py, SetOp::Union, other)
    }

    /// Regularized intersection with a grid of the same frame (FrameMismatchError otherwise: resample
    /// one into the other's frame first); the domain is the hull of both.
    fn intersection(&self, py: Python<'_>, other: &Self) -> PyResult<Self> {
        self.set_op(py, SetOp::Intersection, other)
    }

    /// Regularized difference with a grid of the same frame (FrameMismatchError otherwise: resample
    /// one into the other's frame first); the domain is the hull of both.
    fn difference(&self, py: Python<'_>, other: &Self) -> PyResult<Self> {
        self.set_op(py, SetOp::Difference, other)
    }

    /// The same solid with depth domain (lo, hi), clipped to it: intervals are cut at its
    /// ends and those left without length dropped. Use a wider domain before `complement` to
    /// take the complement in a larger region.
    fn with_domain(&self, py: Python<'_>, domain: (f32, f32)) -> PyResult<Self> {
        let (lo, hi) = domain;
        if !(lo.is_finite() && hi.is_finite() && lo <= hi) {
            return Err(core_error(dexmorph::Error::InvalidParameter(format!(
                "domain ({lo}, {hi}) must be a finite range lo <= hi"
            ))));
        }
        let grid = py.detach(|| self.grid.with_domain([lo, hi]));
        Ok(Self::derived(grid))
    }

    /// The complement within the depth domain, ray by ray.
    fn complement(&self, py: Python<'_>) -> PyResult<Self> {
        detached(py, || complement(&self.grid)).map(Self::derived)
    }

    fn __or__(&self, py: Python<'_>, other: &Self) -> PyResult<Self> {
        self.union(py, other)
    }

    fn __and__(&self, py: Python<'_>, other: &Self) -> PyResult<Self> {
        self.intersection(py, other)
    }

    fn __sub__(&self, py: Python<'_>, other: &Self) -> PyResult<Self> {
        self.difference(py, other)
    }

    fn __invert__(&self, py: Python<'_>) -> PyResult<Self> {
        self.complement(py)
    }

    fn __eq__(&self, other: &Self) -> bool {
        self.grid == other.grid
    }

    fn __repr__(&self) -> String {
        let f = self.grid.frame();
        let [lo, hi] = self.grid.domain();
        format!(
            "DexelGrid(rays={} ({} x {}), intervals={}, domain=({lo:?}, {hi:?}), delta={:?})",
            f.rays(),
            f.nu(),
            f.nw(),
            self.grid.intervals(),
            f.delta()
        )
    }
}
