//! `dexmorph.Mesh` and `dexmorph.load_mesh`.

use std::path::PathBuf;
use std::sync::Arc;

use dexmorph::{
    DexelizeOptions, Error, Frame, InsideReport, InsideRule, Mesh, MeshBuffer, MeshInfo,
    SampleOptions, Solid,
};
use numpy::ndarray::ArrayView2;
use numpy::PyArray2;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{bbox_value, integer_array, number_array, readonly_view, rows3, Direction};
use crate::file_error::io_error;
use crate::kind_error;
use crate::py_frame::PyFrame;
use crate::py_grid::PyDexelGrid;
use crate::work::{cancellable, detached};

/// A validated triangle mesh.
///
/// Built from an (n, 3) array of vertex positions and an (m, 3) array of vertex indices per
/// triangle (counter-clockwise seen from outside). The core checks coordinates are finite and
/// indices in range, welds vertices at exactly the same position and drops triangles with two
/// corners at one position; failures raise DexmorphError with the core's message.
#[pyclass(name = "Mesh", module = "dexmorph._dexmorph", frozen)]
pub struct PyMesh {
    /// Shared with the scenes holding it as a leaf.
    pub(crate) mesh: Arc<Mesh>,
    /// The name of the file it was read from (the history of a grid made from it).
    pub(crate) source: Option<String>,
    /// The unit of its lengths when the file names one (3MF: millimetres).
    pub(crate) units: Option<String>,
    /// What its inside rule found and did (`None` for a mesh the core made, such as a grid's
    /// closed mesh).
    pub(crate) inside: Option<InsideReport>,
}

impl PyMesh {
    /// Wraps a validated core mesh.
    pub(crate) fn from_mesh(mesh: Mesh) -> Self {
        Self { mesh: Arc::new(mesh), source: None, units: None, inside: None }
    }
}

/// `inside`: `auto`, `strict` or `winding`, as an `InvalidParameterError`.
fn parse_rule(inside: &str) -> PyResult<InsideRule> {
    inside.parse().map_err(|e: Error| crate::core_error(e))
}

#[pymethods]
impl PyMesh {
    /// Validates and welds a mesh given as vertex positions (n, 3) and triangles (m, 3), welds
    /// vertices closer than `weld` when given, and readies it for its `inside` rule: `auto`
    /// (strict for a closed, oriented mesh, else repaired, then the winding rule where it
    /// stays open), `strict` or `winding`.
    #[new]
    #[pyo3(signature = (vertices, faces, inside = "auto", weld = None))]
    fn new(
        py: Python<'_>,
        vertices: &Bound<'_, PyAny>,
        faces: &Bound<'_, PyAny>,
        inside: &str,
        weld: Option<f64>,
    ) -> PyResult<Self> {
        let rule = parse_rule(inside)?;
        let vertices = rows3(&number_array::<f64>(vertices)?, "vertices")?;
        let faces = rows3(&integer_array(faces, "faces")?, "faces")?;
        let n = vertices.len();
        let triangles = faces
            .iter()
            .enumerate()
            .map(|(t, face)| {
                let mut tri = [0u32; 3];
                for (k, &i) in face.iter().enumerate() {
                    tri[k] = u32::try_from(i).map_err(|_| {
                        crate::core_error(Error::InvalidMesh(format!(
                            "triangle {t} has vertex index {i} but there are {n} vertices"
                        )))
                    })?;
                }
                Ok(tri)
            })
            .collect::<PyResult<Vec<_>>>()?;
        let mesh = detached(py, || Mesh::new(MeshBuffer { vertices, triangles }))?;
        let (mesh, report) = detached(py, || mesh.with_inside_rule(rule, weld))?;
        Ok(Self { inside: Some(report), ..Self::from_mesh(mesh) })
    }

    /// What the inside rule found and did, as `dexmorph dexelize --json` reports it under
    /// `inside`: the rule asked for and the one that runs, whether the mesh was repaired, its
    /// boundary, and the triangles and shells flipped or removed; `None` for a mesh made by
    /// dexmorph (a grid's closed mesh).
    fn inside_report<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyAny>>> {
        let Some(report) = &self.inside else { return Ok(None) };
        let text = serde_json::to_string(report)
            .map_err(|e| pyo3::exceptions::PyRuntimeError::new_err(e.to_string()))?;
        Ok(Some(py.import("json")?.call_method1("loads", (text,))?))
    }

    /// Whether the mesh's samplings take the generalized winding number (it is open, or its
    /// orientation could not be repaired), rather than the strict winding count.
    #[getter]
    fn uses_winding_rule(&self) -> bool {
        self.mesh.uses_winding_rule()
    }

    /// Welded vertex positions, (n, 3) float64, a read-only view on the mesh's memory.
    #[getter]
    fn vertices<'py>(slf: &Bound<'py, Self>) -> Bound<'py, PyArray2<f64>> {
        let view = ArrayView2::from(slf.get().mesh.vertices());
        // SAFETY: the vertices belong to this frozen object, which never changes them.
        unsafe { readonly_view(view, slf.as_any()) }
    }

    /// Triangles as indices into `vertices`, (m, 3) uint32, degenerate ones removed; a
    /// read-only view on the mesh's memory.
    #[getter]
    fn faces<'py>(slf: &Bound<'py, Self>) -> Bound<'py, PyArray2<u32>> {
        let view = ArrayView2::from(slf.get().mesh.triangles());
        // SAFETY: the triangles belong to this frozen object, which never changes them.
        unsafe { readonly_view(view, slf.as_any()) }
    }

    /// How many vertices were given before welding.
    #[getter]
    fn input_vertices(&self) -> usize {
        self.mesh.input_vertices()
    }

    /// How many triangles were dropped for having two corners at one position.
    #[getter]
    fn dropped_triangles(&self) -> usize {
        self.mesh.dropped_triangles()
    }

    /// Bounding box of the vertices, [[xmin, ymin, zmin], [xmax, ymax, zmax]].
    #[getter]
    fn bbox(&self) -> [[f64; 3]; 2] {
        self.mesh.bbox().to_array()
    }

    /// Size, topology and volume, as `dexmorph info` reports them: a dict with the keys
    /// triangles, vertices, dropped_triangles, bbox, closed, oriented, volume (None unless
    /// closed and oriented), boundary_edges, non_manifold_edges, misoriented_edges.
    fn info<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let info = py.detach(|| MeshInfo::of(&self.mesh));
        let d = PyDict::new(py);
        d.set_item("triangles", info.triangles)?;
        d.set_item("vertices", info.vertices)?;
        d.set_item("dropped_triangles", info.dropped_triangles)?;
        d.set_item("bbox", bbox_value(&info.bbox))?;
        d.set_item("closed", info.closed)?;
        d.set_item("oriented", info.oriented)?;
        d.set_item("volume", info.volume)?;
        d.set_item("boundary_edges", info.boundary_edges)?;
        d.set_item("non_manifold_edges", info.non_manifold_edges)?;
        d.set_item("misoriented_edges", info.misoriented_edges)?;
        Ok(d)
    }

    /// Samples the mesh along rays of spacing `resolution` in `direction` ('x', 'y', 'z' or
    /// three numbers), on the frame covering its bounding box grown by `margin` (default: one
    /// resolution). Rays that end unbalanced (the mesh is not closed and consistently oriented
    /// along them) raise DexmorphError unless `allow_unbalanced`, which drops their intervals
    /// and counts them in the grid's `unbalanced_rays`. Raises MemoryError when its memory
    /// bound exceeds four fifths of what the process may still take (available memory, address
    /// space limit, cgroup limit) or a large buffer cannot be allocated.
    ///
    /// Runs without the GIL; Ctrl-C cancels it.
    #[pyo3(
        signature = (resolution, direction = Direction::Z, margin = None, allow_unbalanced = false),
        text_signature = "($self, resolution, direction='z', margin=None, allow_unbalanced=False)"
    )]
    fn dexelize(
        &self,
        py: Python<'_>,
        resolution: f64,
        direction: Direction,
        margin: Option<f64>,
        allow_unbalanced: bool,
    ) -> PyResult<PyDexelGrid> {
        let frame = Frame::covering(
            &self.mesh.bbox(),
            direction.0,
            resolution,
            margin.unwrap_or(resolution),
        )
        .map_err(crate::core_error)?;
        self.dexelize_frame(py, &frame, allow_unbalanced)
    }

    /// Samples the mesh along the rays of `frame` (for instance the frame of another grid, to
    /// combine the two); parts outside the frame's cells are not sampled and the triangles
    /// reaching there are counted in the grid's `clipped_triangles`. Unbalanced rays as in
    /// `dexelize`.
    ///
    /// Runs without the GIL; Ctrl-C cancels it.
    #[pyo3(signature = (frame, allow_unbalanced = false))]
    fn dexelize_in(
        &self,
        py: Python<'_>,
        frame: &PyFrame,
        allow_unbalanced: bool,
    ) -> PyResult<PyDexelGrid> {
        self.dexelize_frame(py, &frame.frame, allow_unbalanced)
    }

    fn __repr__(&self) -> String {
        format!(
            "Mesh(vertices={}, triangles={})",
            self.mesh.vertices().len(),
            self.mesh.triangles().len()
        )
    }
}

impl PyMesh {
    fn dexelize_frame(
        &self,
        py: Python<'_>,
        frame: &Frame,
        allow_unbalanced: bool,
    ) -> PyResult<PyDexelGrid> {
        let options = SampleOptions {
            dexelize: DexelizeOptions { allow_unbalanced },
            ..SampleOptions::default()
        };
        let sampled =
            cancellable(py, |progress| Solid::Mesh(&self.mesh).sample(frame, &options, progress))?;
        Ok(PyDexelGrid::from_sampled(sampled))
    }
}

/// Reads a mesh file (STL, OBJ, PLY or 3MF, chosen by the extension) and validates it as a
/// Mesh. Reader and validation errors raise DexmorphError (InvalidMeshError for validation)
/// with the message the command line prints after its `dexmorph: error: ` prefix: the path, a
/// colon, and the reader's or the core's one line; a file that cannot be opened or read raises
/// the OSError of the reason (FileNotFoundError, PermissionError, ...). Runs without the GIL.
/// `inside` and `weld` as for `Mesh`.
#[pyfunction]
#[pyo3(signature = (path, inside = "auto", weld = None))]
pub fn load_mesh(
    py: Python<'_>,
    path: PathBuf,
    inside: &str,
    weld: Option<f64>,
) -> PyResult<PyMesh> {
    let rule = parse_rule(inside)?;
    let loaded = py.detach(|| dexmorph_io::load_mesh(&path)).map_err(|e| io_error(&path, e))?;
    let (mesh, report) = py
        .detach(|| Mesh::new(loaded.buffer).and_then(|m| m.with_inside_rule(rule, weld)))
        .map_err(|e| kind_error(&e, format!("{}: {e}", path.display())))?;
    let source = path.file_name().unwrap_or(path.as_os_str()).to_string_lossy().into_owned();
    // 3MF coordinates are converted to millimetres; other formats name no unit.
    let units = loaded.unit.map(|_| "millimeter".to_owned());
    Ok(PyMesh { mesh: Arc::new(mesh), source: Some(source), units, inside: Some(report) })
}
