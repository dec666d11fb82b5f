//! `dexmorph.slice`: the layers of a solid for a printer as numpy images, bottom-up; and the
//! contours and SVG document of one layer image.

use std::collections::VecDeque;

use dexmorph::fabricate::layer_contours::layer_contours as core_contours;
use dexmorph::fabricate::slice_layers::{
    is_slice_frame, slice_frame, Layer, LayerStack, SliceOptions, DEFAULT_PIXEL,
};
use dexmorph::{DexelizeOptions, Error, SampleOptions, Solid};
use numpy::ndarray::Array2;
use numpy::{PyArray2, PyReadonlyArray2};
use pyo3::exceptions::{PyIndexError, PyOverflowError, PyTypeError};
use pyo3::prelude::*;

use crate::core_error;
use crate::py_grid::PyDexelGrid;
use crate::py_implicit::PyImplicit;
use crate::py_mesh::PyMesh;
use crate::py_scene::PyScene;
use crate::py_voxels::PyVoxels;
use crate::work::cancellable;

/// The layers of a solid, bottom-up: iterating yields (z, image) per layer, z the bottom of
/// the layer's slab and image a (height, width) uint8 array, row 0 at the greatest y;
/// `layers[k]` is layer k (negative k from the top), `len()` the number of layers.
///
/// Every iteration starts again from layer 0. Layers are computed a batch at a time without
/// the GIL (Ctrl-C cancels a batch), so memory does not grow with the number of layers.
#[pyclass(name = "SliceLayers", module = "dexmorph._dexmorph", frozen)]
pub struct PySliceLayers {
    grid: Py<PyDexelGrid>,
    stack: LayerStack,
}

/// One layer for Python: the bottom of its slab and its image.
type LayerTuple<'py> = (f64, Bound<'py, PyArray2<u8>>);

impl PySliceLayers {
    /// Layers `first .. first + count`, without the GIL (Ctrl-C cancels them).
    fn render(&self, py: Python<'_>, first: usize, count: usize) -> PyResult<Vec<Layer>> {
        let (stack, grid) = (&self.stack, &self.grid.get().grid);
        cancellable(py, |progress| stack.render(grid, first, count, progress))
    }

    /// Layer `k` as a Python sequence indexes it (negative from the end); IndexError outside.
    fn layer_index(&self, k: &Bound<'_, PyAny>) -> PyResult<usize> {
        let n = self.stack.layers();
        let out = || PyIndexError::new_err(format!("layer {k} outside the {n} layers"));
        let k: i64 = match k.extract() {
            Ok(k) => k,
            Err(e) if e.is_instance_of::<PyOverflowError>(k.py()) => return Err(out()),
            Err(e) => return Err(e),
        };
        let from_end =
            |k: i64| usize::try_from(k.unsigned_abs()).ok().and_then(|m| n.checked_sub(m));
        let index = if k < 0 { from_end(k) } else { usize::try_from(k).ok() };
        index.filter(|&i| i < n).ok_or_else(out)
    }

    /// A layer as Python sees it.
    fn to_python<'py>(&self, py: Python<'py>, layer: Layer) -> PyResult<LayerTuple<'py>> {
        let shape = (self.stack.height(), self.stack.width());
        let image = Array2::from_shape_vec(shape, layer.pixels)
            .map_err(|e| core_error(Error::InvalidParameter(e.to_string())))?;
        Ok((layer.z[0], PyArray2::from_owned_array(py, image)))
    }
}

#[pymethods]
impl PySliceLayers {
    fn __iter__(slf: Bound<'_, Self>) -> PySliceLayerIterator {
        PySliceLayerIterator { layers: slf.unbind(), next: 0, batch: VecDeque::new() }
    }

    fn __getitem__<'py>(
        &self,
        py: Python<'py>,
        k: &Bound<'py, PyAny>,
    ) -> PyResult<LayerTuple<'py>> {
        let k = self.layer_index(k)?;
        let layer = self.render(py, k, 1)?.into_iter().next();
        let layer =
            layer.ok_or_else(|| PyIndexError::new_err(format!("layer {k} not rendered")))?;
        self.to_python(py, layer)
    }

    fn __len__(&self) -> usize {
        self.stack.layers()
    }

    /// Number of layers.
    #[getter]
    fn layers(&self) -> usize {
        self.stack.layers()
    }

    /// Image width in pixels (along x).
    #[getter]
    fn width(&self) -> usize {
        self.stack.width()
    }

    /// Image height in pixels (along y).
    #[getter]
    fn height(&self) -> usize {
        self.stack.height()
    }

    /// Pixel side, in the model's units.
    #[getter]
    fn pixel(&self) -> f64 {
        self.stack.options().pixel
    }

    /// Layer height, in the model's units.
    #[getter]
    fn layer_height(&self) -> f64 {
        self.stack.options().layer_height
    }

    /// Rays per pixel side of gray layers, or None for binary layers (255 where at least half
    /// of the pixel's slab is inside, else 0).
    #[getter]
    fn antialias(&self) -> Option<u32> {
        self.stack.options().antialias
    }

    /// The bottom of layer 0: the solid's lowest point.
    #[getter]
    fn z0(&self) -> f64 {
        self.stack.z0()
    }

    /// The rectangle the images cover, ((xmin, ymin), (xmax, ymax)): column 0 starts at xmin,
    /// row 0 at ymax.
    #[getter]
    fn image_bounds(&self) -> ((f64, f64), (f64, f64)) {
        let [lo, hi] = self.stack.image_bounds();
        ((lo[0], lo[1]), (hi[0], hi[1]))
    }

    /// The grid the layers are cut from (z-up, spacing pixel / antialias).
    #[getter]
    fn grid(&self, py: Python<'_>) -> Py<PyDexelGrid> {
        self.grid.clone_ref(py)
    }

    /// The slab (bottom, top) of layer k (negative k from the top); IndexError outside.
    fn slab(&self, k: &Bound<'_, PyAny>) -> PyResult<(f64, f64)> {
        let [lo, hi] = self.stack.slab(self.layer_index(k)?);
        Ok((lo, hi))
    }

    fn __repr__(&self) -> String {
        format!(
            "SliceLayers(layers={}, image={} x {}, pixel={:?}, layer_height={:?}, antialias={:?})",
            self.stack.layers(),
            self.stack.width(),
            self.stack.height(),
            self.stack.options().pixel,
            self.stack.options().layer_height,
            self.stack.options().antialias
        )
    }
}

/// One pass over the layers of a [`PySliceLayers`], bottom-up, a batch at a time.
#[pyclass(name = "SliceLayerIterator", module = "dexmorph._dexmorph")]
pub struct PySliceLayerIterator {
    layers: Py<PySliceLayers>,
    next: usize,
    batch: VecDeque<Layer>,
}

#[pymethods]
impl PySliceLayerIterator {
    fn __iter__(slf: PyRef<'_, Self>) -> PyRef<'_, Self> {
        slf
    }

    fn __next__<'py>(&mut self, py: Python<'py>) -> PyResult<Option<LayerTuple<'py>>> {
        let layers = self.layers.get();
        let n = layers.stack.layers();
        if self.batch.is_empty() && self.next < n {
            let count = layers.stack.batch_len().min(n - self.next);
            self.batch.extend(layers.render(py, self.next, count)?);
            self.next += count;
        }
        self.batch.pop_front().map(|layer| layers.to_python(py, layer)).transpose()
    }
}

/// The layers of `solid` (a Mesh, a DexelGrid, an Implicit, a Voxels or a Scene) for a
/// printer: layers of `layer_height` from the solid's lowest point up, pixels of side `pixel`
/// (default: 0.05 for a mesh or an implicit solid, the grid's spacing for a grid, the smallest
/// voxel side for voxels), binary, or gray coverage from `antialias` x `antialias` rays
/// per pixel. A mesh or a scene is sampled into the z-up frame of the stack; a grid is resampled
/// into it unless it already is one. Unbalanced rays of a mesh as in `Mesh.dexelize`.
///
/// Runs without the GIL; Ctrl-C cancels it.
#[pyfunction]
#[pyo3(
    name = "slice",
    signature = (solid, layer_height, pixel = None, antialias = None, allow_unbalanced = false)
)]
pub fn slice_solid(
    py: Python<'_>,
    solid: &Bound<'_, PyAny>,
    layer_height: f64,
    pixel: Option<f64>,
    antialias: Option<u32>,
    allow_unbalanced: bool,
) -> PyResult<PySliceLayers> {
    let (grid, options): (Py<PyDexelGrid>, SliceOptions) = if let Ok(mesh) = solid.cast::<PyMesh>()
    {
        let pixel = pixel.unwrap_or(DEFAULT_PIXEL);
        let options = SliceOptions { layer_height, pixel, antialias };
        let solid = Solid::Mesh(&mesh.get().mesh);
        (sampled_for(py, solid, &options, allow_unbalanced)?, options)
    } else if let Ok(scene) = solid.cast::<PyScene>() {
        let pixel = pixel.unwrap_or(DEFAULT_PIXEL);
        let options = SliceOptions { layer_height, pixel, antialias };
        (sampled_for(py, scene.get().solid(), &options, allow_unbalanced)?, options)
    } else if let Ok(grid) = solid.cast::<PyDexelGrid>() {
        let own = grid.get().grid.frame();
        let options = SliceOptions { layer_height, pixel: pixel.unwrap_or(own.delta()), antialias };
        options.validate().map_err(core_error)?;
        if is_slice_frame(own, &options) {
            (grid.clone().unbind(), options)
        } else {
            let solid = Solid::Grid(&grid.get().grid);
            (sampled_for(py, solid, &options, allow_unbalanced)?, options)
        }
    } else if let Ok(implicit) = solid.cast::<PyImplicit>() {
        let pixel = pixel.unwrap_or(DEFAULT_PIXEL);
        let options = SliceOptions { layer_height, pixel, antialias };
        let solid = Solid::Implicit(&implicit.get().implicit);
        (sampled_for(py, solid, &options, allow_unbalanced)?, options)
    } else if let Ok(voxels) = solid.cast::<PyVoxels>() {
        let v = &voxels.get().voxels;
        let pixel = pixel.unwrap_or_else(|| PyVoxels::smallest_side(v));
        let options = SliceOptions { layer_height, pixel, antialias };
        (sampled_for(py, Solid::Voxels(v), &options, allow_unbalanced)?, options)
    } else {
        return Err(PyTypeError::new_err(format!(
            "solid must be a Mesh, a DexelGrid, an Implicit, a Voxels or a scene, got {}",
            solid.get_type().name()?
        )));
    };
    let stack = {
        let g = &grid.get().grid;
        py.detach(|| LayerStack::new(g, &options)).map_err(core_error)?
    };
    Ok(PySliceLayers { grid, stack })
}

/// `solid` sampled into the z-up frame of its slice stack ([`Solid::sample`]).
fn sampled_for(
    py: Python<'_>,
    solid: Solid<'_>,
    options: &SliceOptions,
    allow_unbalanced: bool,
) -> PyResult<Py<PyDexelGrid>> {
    let frame = py.detach(|| slice_frame(&solid.bbox(), options)).map_err(core_error)?;
    let sampling = SampleOptions {
        dexelize: DexelizeOptions { allow_unbalanced },
        ..SampleOptions::default()
    };
    let sampled = cancellable(py, |progress| solid.sample(&frame, &sampling, progress))?;
    Py::new(py, PyDexelGrid::from_sampled(sampled))
}

/// One contour for Python: its points, whether it is a hole, its parent.
type ContourTuple<'py> = (Bound<'py, PyArray2<f64>>, bool, Option<usize>);

/// The contours of a layer image (a (height, width) uint8 array): closed, disjoint polygons
/// around the pixels >= 128, by marching squares at 127.5 (see the core's `layer_contours`).
/// Returns (points, hole, parent) per contour, parents first: points an (n, 2) float64
/// array in pixels (x right, y down from the image's top left corner; outer contours have a
/// positive shoelace area there, holes a negative one), hole whether lit pixels are outside
/// it, parent the index of the innermost enclosing contour or None.
#[pyfunction]
pub fn layer_contours<'py>(
    py: Python<'py>,
    image: PyReadonlyArray2<'py, u8>,
) -> PyResult<Vec<ContourTuple<'py>>> {
    let (height, width) = image.as_array().dim();
    let pixels: Vec<u8> = image.as_array().iter().copied().collect();
    let contours = py.detach(|| core_contours(&pixels, width, height)).map_err(core_error)?;
    Ok(contours
        .into_iter()
        .map(|c| {
            let n = c.points.len();
            let flat: Vec<f64> = c.points.into_iter().flatten().collect();
            let points = Array2::from_shape_vec((n, 2), flat).unwrap_or_default();
            (PyArray2::from_owned_array(py, points), c.hole, c.parent)
        })
        .collect())
}

/// The SVG document of a layer image (a (height, width) uint8 array) with pixels of side
/// `pixel` millimetres, as `dexmorph slice --format svg` writes it: width and height in mm, one
/// black evenodd path per outer contour with its holes, `title` in the title element.
#[pyfunction]
#[pyo3(signature = (image, pixel, title = ""))]
pub fn layer_svg(
    py: Python<'_>,
    image: PyReadonlyArray2<'_, u8>,
    pixel: f64,
    title: &str,
) -> PyResult<String> {
    let (height, width) = image.as_array().dim();
    let pixels: Vec<u8> = image.as_array().iter().copied().collect();
    let bytes = py
        .detach(|| {
            let contours = core_contours(&pixels, width, height).map_err(|e| e.to_string())?;
            let mut bytes = Vec::new();
            dexmorph_io::write_layer_svg(&mut bytes, &contours, width, height, pixel, title)
                .map_err(|e| e.to_string())?;
            Ok::<_, String>(bytes)
        })
        .map_err(crate::DexmorphError::new_err)?;
    String::from_utf8(bytes).map_err(|e| crate::DexmorphError::new_err(e.to_string()))
}
