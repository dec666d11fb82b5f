//! `dexmorph._dexmorph.Voxels`: a voxel solid of the core from a numpy array (indexed
//! `[i, j, k]` along x, y, z, as `nibabel`'s `get_fdata()`) or a voxel file, and
//! `load_voxels`.

use std::path::PathBuf;
use std::sync::Arc;

use dexmorph::{Affine, Error, Frame, SampleOptions, Solid, Vec3, VoxelMode, Voxels};
use dexmorph_io::VoxelOptions;
use numpy::ndarray::Ix3;
use numpy::prelude::*;
use pyo3::prelude::*;

use crate::convert::{number_array, Direction};
use crate::core_error;
use crate::file_error::io_error;
use crate::py_frame::PyFrame;
use crate::py_grid::PyDexelGrid;
use crate::work::cancellable;

/// A voxel solid: a 3D array of samples, voxel `(i, j, k)` the cube of one voxel around its
/// centre, the centres mapped into the world by an affine map (NIfTI's convention).
///
/// `Voxels(array, spacing=..., origin=(0, 0, 0))` or `Voxels(array, affine=...)`: `array` is
/// indexed `[i, j, k]` along x, y and z (as `nibabel`'s `get_fdata()` returns it, so a NIfTI
/// image's array passes as it is), booleans or numbers; `spacing` is the voxel's sides,
/// `origin` the centre of voxel (0, 0, 0), `affine` a 4 x 4 matrix from indices to the world
/// instead of both. Inside are the samples `>= threshold`, or `== label`, or (with neither)
/// the nonzero samples. `mode='cubes'` is the union of the inside voxels' cubes, exact along
/// every ray; `mode='levelset'` the set where the trilinear interpolant of the samples is at
/// least the threshold (of the indicator of `label` at 1/2, with `label`; of the nonzero
/// samples at 1/2, with neither).
#[pyclass(name = "Voxels", module = "dexmorph._dexmorph", frozen)]
pub struct PyVoxels {
    pub(crate) voxels: Arc<Voxels>,
}

/// An `InvalidParameterError` of `message`.
fn invalid(message: String) -> PyErr {
    core_error(Error::InvalidParameter(message))
}

/// The voxel mode named `mode`.
fn voxel_mode(mode: &str) -> PyResult<VoxelMode> {
    match mode {
        "cubes" => Ok(VoxelMode::Cubes),
        "levelset" => Ok(VoxelMode::Levelset),
        other => Err(invalid(format!("unknown voxel mode '{other}' (expected cubes or levelset)"))),
    }
}

/// The affine map from indices to the world: `affine`, or `spacing` and `origin`.
fn index_to_world(
    spacing: Option<Vec3>,
    origin: Option<Vec3>,
    affine: Option<[[f64; 4]; 4]>,
) -> PyResult<Affine> {
    match (affine, spacing) {
        (Some(_), Some(_)) => Err(invalid("give affine or spacing (and origin), not both".into())),
        (Some(_), None) if origin.is_some() => {
            Err(invalid("give affine or origin (with spacing), not both".into()))
        }
        (Some(m), None) => Affine::from_rows(m).map_err(core_error),
        (None, None) => Err(invalid(
            "an array holds no geometry: give spacing (the voxel's sides; origin, the centre of \
             voxel (0, 0, 0), defaults to 0) or a 4 x 4 affine"
                .into(),
        )),
        (None, Some(s)) => {
            if !s.iter().all(|&c| c > 0.0 && c.is_finite()) {
                return Err(invalid(format!("spacing {s:?} must be 3 positive lengths")));
            }
            let o = origin.unwrap_or([0.0; 3]);
            let rows = [
                [s[0], 0.0, 0.0, o[0]],
                [0.0, s[1], 0.0, o[1]],
                [0.0, 0.0, s[2], o[2]],
                [0.0, 0.0, 0.0, 1.0],
            ];
            Affine::from_rows(rows).map_err(core_error)
        }
    }
}

/// The lengths of the affine map's columns of `voxels`: the voxel's sides.
fn sides(voxels: &Voxels) -> Vec3 {
    let affine = voxels.index_to_world();
    [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]].map(|e| {
        let c = affine.apply_linear(e);
        (c[0] * c[0] + c[1] * c[1] + c[2] * c[2]).sqrt()
    })
}

impl PyVoxels {
    fn sample(&self, py: Python<'_>, frame: &Frame) -> PyResult<PyDexelGrid> {
        let solid = Solid::Voxels(&self.voxels);
        let options = SampleOptions::default();
        let sampled = cancellable(py, |progress| solid.sample(frame, &options, progress))?;
        Ok(PyDexelGrid::from_sampled(sampled))
    }

    /// The lengths of the affine map's columns: the voxel's sides.
    fn sides(&self) -> Vec3 {
        sides(&self.voxels)
    }

    /// The smallest voxel side of `voxels`: the default ray spacing and pixel.
    pub(crate) fn smallest_side(voxels: &Voxels) -> f64 {
        sides(voxels).into_iter().fold(f64::MAX, f64::min)
    }
}

#[pymethods]
impl PyVoxels {
    #[new]
    #[pyo3(signature = (
        array, *, spacing = None, origin = None, affine = None, threshold = None, label = None,
        mode = "cubes"
    ))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        array: &Bound<'_, PyAny>,
        spacing: Option<Vec3>,
        origin: Option<Vec3>,
        affine: Option<[[f64; 4]; 4]>,
        threshold: Option<f64>,
        label: Option<f64>,
        mode: &str,
    ) -> PyResult<Self> {
        let mode = voxel_mode(mode)?;
        if threshold.is_some() && label.is_some() {
            return Err(invalid("threshold and label exclude each other: give one".into()));
        }
        let map = index_to_world(spacing, origin, affine)?;
        let values = number_array::<f64>(array)?;
        if values.ndim() != 3 {
            return Err(invalid(format!(
                "a voxel array has 3 dimensions [i, j, k], got shape {:?}",
                values.shape()
            )));
        }
        let readonly = values.readonly();
        let view = readonly
            .as_array()
            .into_dimensionality::<Ix3>()
            .map_err(|e| invalid(format!("a voxel array has 3 dimensions [i, j, k]: {e}")))?;
        let (nx, ny, nz) = view.dim();
        // The core's order: x fastest, then y, then z.
        let samples: Vec<f64> = view.permuted_axes([2, 1, 0]).iter().copied().collect();
        let voxels = py.detach(|| {
            let inside = |v: f64| match (threshold, label) {
                (Some(t), _) => v >= t,
                (None, Some(l)) => v == l,
                (None, None) => v != 0.0,
            };
            match (mode, threshold) {
                (VoxelMode::Levelset, Some(t)) => {
                    let levels = samples.iter().map(|&v| v as f32).collect();
                    Voxels::levelset([nx, ny, nz], levels, t as f32, map)
                }
                (VoxelMode::Levelset, None) => {
                    let levels = samples.iter().map(|&v| f32::from(u8::from(inside(v)))).collect();
                    Voxels::levelset([nx, ny, nz], levels, 0.5, map)
                }
                (VoxelMode::Cubes, _) => {
                    let mask: Vec<bool> = samples.iter().map(|&v| inside(v)).collect();
                    Voxels::cubes_from_mask([nx, ny, nz], &mask, map)
                }
            }
        });
        Ok(Self { voxels: Arc::new(voxels.map_err(core_error)?) })
    }

    /// The array's dimensions along x, y and z.
    #[getter]
    fn dims(&self) -> (usize, usize, usize) {
        let [nx, ny, nz] = self.voxels.dims();
        (nx, ny, nz)
    }

    /// The voxel's sides along its index axes (the lengths of the affine map's columns).
    #[getter]
    fn spacing(&self) -> (f64, f64, f64) {
        let [x, y, z] = self.sides();
        (x, y, z)
    }

    /// The affine map from indices (voxel centres) to the world, 4 rows of 4 numbers.
    #[getter]
    fn affine(&self) -> [[f64; 4]; 4] {
        self.voxels.index_to_world().rows()
    }

    /// 'cubes' or 'levelset'.
    #[getter]
    fn mode(&self) -> &'static str {
        match self.voxels.mode() {
            VoxelMode::Cubes => "cubes",
            VoxelMode::Levelset => "levelset",
        }
    }

    /// The voxels inside (cubes), or the samples at or above the level (levelset).
    #[getter]
    fn inside_voxels(&self) -> u64 {
        self.voxels.inside_voxels()
    }

    /// Bounding box, [[xmin, ymin, zmin], [xmax, ymax, zmax]].
    #[getter]
    fn bbox(&self) -> [[f64; 3]; 2] {
        self.voxels.bbox().to_array()
    }

    /// Samples the solid along rays of spacing `resolution` (default: the smallest voxel
    /// side) in `direction`, on the frame covering its bounding box grown by `margin`
    /// (default: one resolution). Runs without the GIL; Ctrl-C cancels it.
    #[pyo3(
        signature = (resolution = None, direction = Direction::Z, margin = None),
        text_signature = "($self, resolution=None, direction='z', margin=None)"
    )]
    fn dexelize(
        &self,
        py: Python<'_>,
        resolution: Option<f64>,
        direction: Direction,
        margin: Option<f64>,
    ) -> PyResult<PyDexelGrid> {
        let resolution = resolution.unwrap_or_else(|| Self::smallest_side(&self.voxels));
        let margin = margin.unwrap_or(resolution);
        let bbox = self.voxels.bbox();
        let frame = Frame::covering(&bbox, direction.0, resolution, margin).map_err(core_error)?;
        self.sample(py, &frame)
    }

    /// The frame whose rays run along one lattice axis through the voxel centres, at the
    /// spacing of the other two (the longest axis when two are equal, z when all three are),
    /// where a grid of cubes holds exactly the inside voxels' volume; None when no two voxel
    /// sides are equal or the lattice is sheared.
    fn native_frame(&self) -> Option<PyFrame> {
        self.voxels.native_frame().map(|frame| PyFrame { frame })
    }

    /// Samples the solid along the rays of `frame`. Runs without the GIL; Ctrl-C cancels it.
    fn dexelize_in(&self, py: Python<'_>, frame: &PyFrame) -> PyResult<PyDexelGrid> {
        self.sample(py, &frame.frame)
    }

    fn __repr__(&self) -> String {
        let [nx, ny, nz] = self.voxels.dims();
        format!("Voxels(dims=({nx}, {ny}, {nz}), mode='{}')", self.mode())
    }
}

/// Reads a voxel file (.npy, .nii, .nii.gz or .nrrd, by extension) as a Voxels solid:
/// `threshold`, `label` and `mode` as for `Voxels`; `spacing` and `origin` (the centre of
/// voxel (0, 0, 0)) are required for .npy, whose array is indexed `[i, j, k]` along x, y, z,
/// and replace a NIfTI or NRRD file's own. A file that cannot be opened raises the OSError of
/// the reason; a malformed one DexmorphError naming the file. Runs without the GIL.
#[pyfunction]
#[pyo3(signature = (
    path, *, threshold = None, label = None, spacing = None, origin = None, mode = "cubes"
))]
pub fn load_voxels(
    py: Python<'_>,
    path: PathBuf,
    threshold: Option<f64>,
    label: Option<f64>,
    spacing: Option<Vec3>,
    origin: Option<Vec3>,
    mode: &str,
) -> PyResult<PyVoxels> {
    let mode = voxel_mode(mode)?;
    if threshold.is_some() && label.is_some() {
        return Err(invalid("threshold and label exclude each other: give one".into()));
    }
    let npy = path.extension().is_some_and(|e| e.eq_ignore_ascii_case("npy"));
    if npy && (spacing.is_none() || origin.is_none()) {
        return Err(invalid(format!(
            "{}: a .npy file holds no geometry: give spacing (the voxel's sides) and origin \
             (the centre of voxel (0, 0, 0))",
            path.display()
        )));
    }
    let options = VoxelOptions { threshold, label, spacing, origin, mode };
    let voxels =
        py.detach(|| dexmorph_io::read_voxels(&path, &options)).map_err(|e| io_error(&path, e))?;
    Ok(PyVoxels { voxels: Arc::new(voxels) })
}
