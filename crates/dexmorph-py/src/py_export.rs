//! `dexmorph.DexelGrid.to_mesh`: a closed triangle mesh of a grid's dexel volume.

use dexmorph::fabricate::decimate::decimate;
use dexmorph::fabricate::mesh_from_dexels::mesh_from_dexels;
use dexmorph::{DexelGrid, Mesh};
use pyo3::prelude::*;

use crate::py_mesh::PyMesh;
use crate::work::cancellable;

/// Meshes `grid`, decimated within `error` if given, as a validated mesh.
pub(crate) fn to_mesh(py: Python<'_>, grid: &DexelGrid, error: Option<f64>) -> PyResult<PyMesh> {
    let mesh = cancellable(py, |progress| {
        let full = mesh_from_dexels(grid, progress)?.mesh;
        let buffer = match error {
            Some(e) => decimate(&full, e, progress)?.mesh,
            None => full,
        };
        Mesh::new(buffer)
    })?;
    Ok(PyMesh::from_mesh(mesh))
}
