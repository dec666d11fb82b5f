//! # dexmorph-py
//!
//! The extension module `dexmorph._dexmorph` behind the Python package `dexmorph`: meshes,
//! frames and dexel grids of the [`dexmorph`] core as Python classes, with numpy arrays at the
//! edge, and the implicit and voxel solids beside them. The typed public API is the package `dexmorph` (see `python/dexmorph`); this crate
//! only converts arguments, releases the GIL around the core's work and maps its errors.
//!
//! Every failure of the core becomes a subclass of `dexmorph.DexmorphError` (a `ValueError`)
//! per kind of [`dexmorph::Error`], whose message is exactly the core's one-line `Display`;
//! running out of memory is Python's `MemoryError`, with the same message; files that cannot
//! be opened raise the `OSError` of their `errno`.

#![warn(missing_docs)]

use pyo3::prelude::*;

mod convert;
mod file_error;
mod py_dex_file;
mod py_export;
mod py_frame;
mod py_grid;
mod py_implicit;
mod py_mesh;
mod py_offset;
mod py_scene;
mod py_slice;
mod py_voxels;
mod py_zonotope;
mod work;

pyo3::create_exception!(
    dexmorph,
    DexmorphError,
    pyo3::exceptions::PyValueError,
    "A failure of the dexmorph core or of a file reader; the message is the core's one line."
);
pyo3::create_exception!(
    dexmorph,
    InvalidMeshError,
    DexmorphError,
    "Triangles that cannot describe a solid (none, bad indices, non-finite coordinates)."
);
pyo3::create_exception!(
    dexmorph,
    InvalidParameterError,
    DexmorphError,
    "A parameter out of its domain (zero direction, non-positive spacing, unknown name, ...)."
);
pyo3::create_exception!(
    dexmorph,
    InvalidGridError,
    DexmorphError,
    "Arrays given as a dexel grid that break its invariants."
);
pyo3::create_exception!(
    dexmorph,
    FrameMismatchError,
    DexmorphError,
    "Grids combined ray by ray whose frames differ."
);
pyo3::create_exception!(
    dexmorph,
    UnbalancedRaysError,
    DexmorphError,
    "Rays that ended unbalanced (the mesh is not closed and consistently oriented along them); \
     `rays` is how many."
);
pyo3::create_exception!(
    dexmorph,
    ResourceLimitError,
    DexmorphError,
    "Work that would exceed a limit (memory, index width)."
);

/// Maps a core error to the `DexmorphError` subclass of its kind (`MemoryError` for
/// [`dexmorph::Error::OutOfMemory`]), carrying its one-line message.
pub(crate) fn core_error(error: dexmorph::Error) -> PyErr {
    let message = error.to_string();
    kind_error(&error, message)
}

/// The `DexmorphError` subclass of the kind of `error` with `message` (the core's one line,
/// perhaps with the file's name in front); an unbalanced error carries its count in `rays`.
/// A cancellation (which Ctrl-C turns into `KeyboardInterrupt` before it gets here) is a plain
/// `DexmorphError`.
pub(crate) fn kind_error(error: &dexmorph::Error, message: String) -> PyErr {
    use dexmorph::Error as E;
    match error {
        E::InvalidMesh(_) => InvalidMeshError::new_err(message),
        E::InvalidParameter(_) => InvalidParameterError::new_err(message),
        E::InvalidGrid(_) => InvalidGridError::new_err(message),
        E::FrameMismatch(_) => FrameMismatchError::new_err(message),
        E::ResourceLimit(_) | E::Clipped { .. } => ResourceLimitError::new_err(message),
        E::Cancelled => DexmorphError::new_err(message),
        E::OutOfMemory(_) => pyo3::exceptions::PyMemoryError::new_err(message),
        E::Unbalanced { rays } => Python::attach(|py| {
            let err = UnbalancedRaysError::new_err(message);
            match err.value(py).setattr("rays", *rays) {
                Ok(()) => err,
                Err(e) => e,
            }
        }),
    }
}

/// The `dexmorph._dexmorph` extension module.
#[pymodule]
fn _dexmorph(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("DexmorphError", py.get_type::<DexmorphError>())?;
    m.add("InvalidMeshError", py.get_type::<InvalidMeshError>())?;
    m.add("InvalidParameterError", py.get_type::<InvalidParameterError>())?;
    m.add("InvalidGridError", py.get_type::<InvalidGridError>())?;
    m.add("FrameMismatchError", py.get_type::<FrameMismatchError>())?;
    m.add("UnbalancedRaysError", py.get_type::<UnbalancedRaysError>())?;
    m.add("ResourceLimitError", py.get_type::<ResourceLimitError>())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_class::<py_mesh::PyMesh>()?;
    m.add_class::<py_frame::PyFrame>()?;
    m.add_class::<py_grid::PyDexelGrid>()?;
    m.add_class::<py_zonotope::PyZonotope>()?;
    m.add_class::<py_scene::PyScene>()?;
    m.add_class::<py_implicit::PyImplicit>()?;
    m.add_class::<py_voxels::PyVoxels>()?;
    m.add_function(wrap_pyfunction!(py_voxels::load_voxels, m)?)?;
    m.add_function(wrap_pyfunction!(py_mesh::load_mesh, m)?)?;
    m.add_function(wrap_pyfunction!(py_offset::offset, m)?)?;
    m.add_function(wrap_pyfunction!(py_dex_file::load, m)?)?;
    m.add_class::<py_slice::PySliceLayers>()?;
    m.add_function(wrap_pyfunction!(py_slice::slice_solid, m)?)?;
    m.add_function(wrap_pyfunction!(py_slice::layer_contours, m)?)?;
    m.add_function(wrap_pyfunction!(py_slice::layer_svg, m)?)?;
    Ok(())
}
