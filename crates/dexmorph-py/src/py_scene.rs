//! `dexmorph._dexmorph.Scene`: a scene document (the JSON text `dexmorph.scene` writes) read by
//! the I/O crate's one scene parser, with the meshes, grids and voxels held in memory as its
//! `<memory k>` leaves, and sampled into frames through [`Solid::sample`].

use std::path::PathBuf;
use std::sync::Arc;

use dexmorph::{Frame, SampleOptions, Solid};
use dexmorph_io::{parse_scene, DexMetadata, IoError, ParsedScene, SceneLeaf};
use pyo3::exceptions::PyOSError;
use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;
use serde_json::json;

use crate::convert::Direction;
use crate::py_dex_file::this_tool;
use crate::py_frame::PyFrame;
use crate::py_grid::PyDexelGrid;
use crate::py_mesh::PyMesh;
use crate::py_offset::parse_max_memory;
use crate::py_voxels::PyVoxels;
use crate::work::cancellable;
use crate::{core_error, DexmorphError};

/// A parsed scene: its tree (identical subtrees shared), ready to be sampled in any frame.
///
/// Built from a scene document's JSON text, the folder its relative paths start from, and the
/// meshes and grids its leaves `"<memory 0>"`, `"<memory 1>"`, ... refer to. Files are read
/// once, when it is built. `dexmorph.scene` builds it from a tree; `offset` and `slice` take it
/// as a solid.
#[pyclass(name = "Scene", module = "dexmorph._dexmorph", frozen)]
pub struct PyScene {
    pub(crate) parsed: ParsedScene,
}

impl PyScene {
    /// The scene as a core solid.
    pub(crate) fn solid(&self) -> Solid<'_> {
        Solid::Scene(&self.parsed.scene, self.parsed.root)
    }

    /// The scene sampled in `frame`, its history the scene document and `parameters`.
    fn sample(
        &self,
        py: Python<'_>,
        frame: &Frame,
        method: &str,
        max_memory: Option<&Bound<'_, PyAny>>,
        parameters: serde_json::Value,
    ) -> PyResult<PyDexelGrid> {
        let mut options = SampleOptions::default();
        options.morphology.method = method.parse().map_err(core_error)?;
        options.memory_limit = parse_max_memory(max_memory)?;
        let solid = self.solid();
        let sampled = cancellable(py, |progress| {
            solid
                .sample(frame, &options, progress)
                .map_err(|e| dexmorph::sample::memory_estimate::name_limit(e, "max_memory"))
        })?;
        let mut grid = PyDexelGrid::from_sampled(sampled);
        grid.metadata = Some(DexMetadata {
            tool: this_tool(),
            scene: Some(self.parsed.text.clone()),
            parameters: parameters.as_object().cloned().unwrap_or_default(),
            ..DexMetadata::default()
        });
        Ok(grid)
    }
}

/// A scene that cannot be parsed: the parser's one line (the node's path in the scene and what
/// is wrong there), as the `OSError` of the reason when a leaf's file could not be read
/// (FileNotFoundError, PermissionError, ...), else as a `DexmorphError`.
fn scene_error(error: IoError) -> PyErr {
    match error {
        IoError::Scene { os_error: Some(code), .. } => {
            PyOSError::new_err((code, error.to_string()))
        }
        error => DexmorphError::new_err(error.to_string()),
    }
}

/// The leaf a `<memory k>` reference names.
fn memory_leaf(memory: &[SceneLeaf], reference: &str) -> Option<SceneLeaf> {
    let k = reference.strip_prefix("<memory ")?.strip_suffix('>')?.parse::<usize>().ok()?;
    memory.get(k).cloned()
}

#[pymethods]
impl PyScene {
    /// Parses the scene document `text`, reading its files relative to `base` and taking the
    /// leaves `"<memory k>"` from `memory[k]` (Meshes, DexelGrids and Voxels). Errors name the node by
    /// its path in the scene. Runs without the GIL.
    #[new]
    #[pyo3(signature = (text, base, memory = Vec::new()))]
    fn new(
        py: Python<'_>,
        text: &str,
        base: PathBuf,
        memory: Vec<Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let memory = memory
            .iter()
            .enumerate()
            .map(|(k, leaf)| {
                if let Ok(mesh) = leaf.cast::<PyMesh>() {
                    Ok(SceneLeaf::Mesh(Arc::clone(&mesh.get().mesh)))
                } else if let Ok(grid) = leaf.cast::<PyDexelGrid>() {
                    Ok(SceneLeaf::Grid(Arc::new(grid.get().grid.clone())))
                } else if let Ok(voxels) = leaf.cast::<PyVoxels>() {
                    Ok(SceneLeaf::Voxels(Arc::clone(&voxels.get().voxels)))
                } else {
                    Err(PyTypeError::new_err(format!(
                        "memory[{k}] must be a Mesh, a DexelGrid or a Voxels, got {}",
                        leaf.get_type().name()?
                    )))
                }
            })
            .collect::<PyResult<Vec<_>>>()?;
        let given = |reference: &str| memory_leaf(&memory, reference);
        let parsed = py.detach(|| parse_scene(text, &base, &given)).map_err(scene_error)?;
        Ok(Self { parsed })
    }

    /// Bounding box of the scene, [[xmin, ymin, zmin], [xmax, ymax, zmax]].
    #[getter]
    fn bbox(&self) -> [[f64; 3]; 2] {
        self.solid().bbox().to_array()
    }

    /// The document as parsed, compact.
    #[getter]
    fn text(&self) -> &str {
        &self.parsed.text
    }

    /// Samples the scene along rays of spacing `resolution` in `direction`, on the frame
    /// covering its bounding box grown by one resolution (as `Mesh.dexelize`). `method` is that
    /// of the morphology nodes ('auto', 'mesh' or 'dexel'); `max_memory` bounds a
    /// dexelization (bytes or '8G'). The grid's `metadata` holds the scene document (`scene`)
    /// and these parameters, which `DexelGrid.save` writes. Runs without the GIL; Ctrl-C
    /// cancels it.
    #[pyo3(
        signature = (resolution, direction = Direction::Z, *, method = "auto", max_memory = None),
        text_signature = "($self, resolution, direction='z', *, method='auto', max_memory=None)"
    )]
    fn evaluate(
        &self,
        py: Python<'_>,
        resolution: f64,
        direction: Direction,
        method: &str,
        max_memory: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<PyDexelGrid> {
        let bbox = self.solid().bbox();
        let frame =
            Frame::covering(&bbox, direction.0, resolution, resolution).map_err(core_error)?;
        let parameters = json!({
            "command": "evaluate", "resolution": resolution, "direction": frame.direction(),
            "margin": resolution, "method": method,
        });
        self.sample(py, &frame, method, max_memory, parameters)
    }

    /// Samples the scene along the rays of `frame`; `method` and `max_memory` as in
    /// `evaluate`. Runs without the GIL; Ctrl-C cancels it.
    #[pyo3(signature = (frame, *, method = "auto", max_memory = None))]
    fn evaluate_in(
        &self,
        py: Python<'_>,
        frame: &PyFrame,
        method: &str,
        max_memory: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<PyDexelGrid> {
        let parameters = json!({ "command": "evaluate_in", "method": method });
        self.sample(py, &frame.frame, method, max_memory, parameters)
    }

    fn __repr__(&self) -> String {
        format!("Scene({})", self.parsed.text)
    }
}
