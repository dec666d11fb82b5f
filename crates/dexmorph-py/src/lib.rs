//! # dexmorph-py
//!
//! The extension module `dexmorph._dexmorph` behind the Python package `dexmorph`: meshes,
//! frames and dexel grids of the [`dexmorph`] core as Python classes, with numpy arrays at the
//! edge. The typed public API is the package `dexmorph` (see `python/dexmorph`); this crate
//! only converts arguments, releases the GIL around the core's work and maps its errors.
//!
//! Every failure of the core becomes a `dexmorph.DexmorphError` (a `ValueError`) whose message
//! is exactly the core's one-line `Display`; running out of memory is Python's `MemoryError`,
//! with the same message.

#![warn(missing_docs)]

use pyo3::prelude::*;

mod convert;
mod py_dex_file;
mod py_export;
mod py_frame;
mod py_grid;
mod py_mesh;
mod py_offset;
mod py_slice;
mod py_zonotope;
mod work;

pyo3::create_exception!(
    dexmorph,
    DexmorphError,
    pyo3::exceptions::PyValueError,
    "A failure of the dexmorph core or of a mesh reader; the message is the core's one line."
);

/// Maps a core error to a `DexmorphError` carrying its one-line message (`MemoryError` for
/// [`dexmorph::Error::OutOfMemory`]).
pub(crate) fn core_error(error: dexmorph::Error) -> PyErr {
    match error {
        dexmorph::Error::OutOfMemory(_) => {
            pyo3::exceptions::PyMemoryError::new_err(error.to_string())
        }
        _ => DexmorphError::new_err(error.to_string()),
    }
}

/// The `dexmorph._dexmorph` extension module.
#[pymodule]
fn _dexmorph(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("DexmorphError", m.py().get_type::<DexmorphError>())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_class::<py_mesh::PyMesh>()?;
    m.add_class::<py_frame::PyFrame>()?;
    m.add_class::<py_grid::PyDexelGrid>()?;
    m.add_class::<py_zonotope::PyZonotope>()?;
    m.add_function(wrap_pyfunction!(py_mesh::load_mesh, m)?)?;
    m.add_function(wrap_pyfunction!(py_offset::offset, m)?)?;
    m.add_function(wrap_pyfunction!(py_dex_file::load, m)?)?;
    m.add_class::<py_slice::PySliceLayers>()?;
    m.add_function(wrap_pyfunction!(py_slice::slice_solid, m)?)?;
    m.add_function(wrap_pyfunction!(py_slice::layer_contours, m)?)?;
    m.add_function(wrap_pyfunction!(py_slice::layer_svg, m)?)?;
    Ok(())
}
