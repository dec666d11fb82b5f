//! `dexmorph._dexmorph.Implicit`: an implicit solid of the core (an expression, a primitive or
//! a TPMS within its box), sampled along rays without a mesh.

use std::sync::Arc;

use dexmorph::{Affine, Frame, Implicit, Primitive, SampleOptions, Solid, Tpms, Vec3};
use pyo3::prelude::*;

use crate::convert::{bbox, Direction};
use crate::core_error;
use crate::py_frame::PyFrame;
use crate::py_grid::PyDexelGrid;
use crate::work::cancellable;

/// An implicit solid: the points of a box where a function of x, y, z is at most 0, a
/// closed-form primitive, or one side of a triply periodic minimal surface.
///
/// `Implicit(expression, box)` parses the expression (an error names its column) and bounds it
/// by `box`, `[[x0, y0, z0], [x1, y1, z1]]`. The primitives and TPMS are the static methods
/// (and the functions `dexmorph.sphere`, `dexmorph.gyroid`, ...). Every crossing of a ray
/// with its surface is found and refined to `f32` precision: `dexelize` needs no mesh.
#[pyclass(name = "Implicit", module = "dexmorph._dexmorph", frozen)]
pub struct PyImplicit {
    pub(crate) implicit: Arc<Implicit>,
}

impl PyImplicit {
    fn of(implicit: dexmorph::Result<Implicit>) -> PyResult<Self> {
        Ok(Self { implicit: Arc::new(implicit.map_err(core_error)?) })
    }

    fn primitive(p: Primitive) -> PyResult<Self> {
        Self::of(Implicit::primitive(p))
    }

    fn sample(&self, py: Python<'_>, frame: &Frame) -> PyResult<PyDexelGrid> {
        let solid = Solid::Implicit(&self.implicit);
        let options = SampleOptions::default();
        let sampled = cancellable(py, |progress| solid.sample(frame, &options, progress))?;
        Ok(PyDexelGrid::from_sampled(sampled))
    }
}

/// The TPMS family named `kind`.
fn tpms_kind(kind: &str) -> PyResult<Tpms> {
    Ok(match kind {
        "gyroid" => Tpms::Gyroid,
        "schwarz-p" | "schwarz_p" => Tpms::SchwarzP,
        "schwarz-d" | "schwarz_d" => Tpms::SchwarzD,
        "lidinoid" => Tpms::Lidinoid,
        other => {
            return Err(core_error(dexmorph::Error::InvalidParameter(format!(
                "unknown TPMS '{other}' (expected gyroid, schwarz-p, schwarz-d or lidinoid)"
            ))))
        }
    })
}

#[pymethods]
impl PyImplicit {
    /// The solid `expression <= 0` (in x, y and z) within `box`. Raises
    /// InvalidParameterError naming the column of a parse error.
    #[new]
    fn new(expression: &str, r#box: &Bound<'_, PyAny>) -> PyResult<Self> {
        Self::of(Implicit::expression(expression, bbox(r#box)?))
    }

    /// The ball of `radius` about `center`.
    #[staticmethod]
    #[pyo3(signature = (radius, center = [0.0; 3]))]
    fn sphere(radius: f64, center: Vec3) -> PyResult<Self> {
        Self::primitive(Primitive::Sphere { center, radius })
    }

    /// The axis-aligned box from `min` to `max`.
    #[staticmethod]
    #[pyo3(name = "box")]
    fn box_(min: Vec3, max: Vec3) -> PyResult<Self> {
        Self::primitive(Primitive::Box { min, max })
    }

    /// The box from `min` to `max`, its edges and corners rounded by `radius`.
    #[staticmethod]
    fn rounded_box(min: Vec3, max: Vec3, radius: f64) -> PyResult<Self> {
        Self::primitive(Primitive::RoundedBox { min, max, radius })
    }

    /// The capped cylinder of `radius` from the centre of its `base` to that of its `top`.
    #[staticmethod]
    fn cylinder(radius: f64, base: Vec3, top: Vec3) -> PyResult<Self> {
        Self::primitive(Primitive::Cylinder { base, top, radius })
    }

    /// The capped cone of base `radius` from the centre of its `base` to its `apex`.
    #[staticmethod]
    fn cone(radius: f64, base: Vec3, apex: Vec3) -> PyResult<Self> {
        Self::primitive(Primitive::Cone { base, apex, radius })
    }

    /// The torus about `center` around `axis`: its tube of radius `minor` at `major` from
    /// the centre.
    #[staticmethod]
    #[pyo3(signature = (major, minor, center = [0.0; 3], axis = [0.0, 0.0, 1.0]))]
    fn torus(major: f64, minor: f64, center: Vec3, axis: Vec3) -> PyResult<Self> {
        Self::primitive(Primitive::Torus { center, axis, major, minor })
    }

    /// One side of the TPMS `kind` ('gyroid', 'schwarz-p', 'schwarz-d' or 'lidinoid') of
    /// cell size `period` within `box`, its lattice turned by `rotate` (degrees about x, then
    /// y, then z) and its surface moved to `level`.
    #[staticmethod]
    #[pyo3(signature = (kind, period, r#box, rotate = [0.0; 3], level = 0.0))]
    fn tpms(
        kind: &str,
        period: f64,
        r#box: &Bound<'_, PyAny>,
        rotate: Vec3,
        level: f64,
    ) -> PyResult<Self> {
        Self::of(Implicit::tpms(tpms_kind(kind)?, period, rotate, level, bbox(r#box)?))
    }

    /// Bounding box, [[xmin, ymin, zmin], [xmax, ymax, zmax]].
    #[getter]
    fn bbox(&self) -> [[f64; 3]; 2] {
        self.implicit.bbox().to_array()
    }

    /// The solid mapped by the affine map `matrix`: 4 rows of 4 numbers, the last
    /// `[0, 0, 0, 1]`, invertible.
    fn mapped(&self, matrix: [[f64; 4]; 4]) -> PyResult<Self> {
        let affine = Affine::from_rows(matrix).map_err(core_error)?;
        Ok(Self { implicit: Arc::new(self.implicit.mapped(&affine)) })
    }

    /// Samples the solid along rays of spacing `resolution` in `direction`, on the frame
    /// covering its bounding box grown by `margin` (default: one resolution). Runs without
    /// the GIL; Ctrl-C cancels it.
    #[pyo3(
        signature = (resolution, direction = Direction::Z, margin = None),
        text_signature = "($self, resolution, direction='z', margin=None)"
    )]
    fn dexelize(
        &self,
        py: Python<'_>,
        resolution: f64,
        direction: Direction,
        margin: Option<f64>,
    ) -> PyResult<PyDexelGrid> {
        let bbox = self.implicit.bbox();
        let margin = margin.unwrap_or(resolution);
        let frame = Frame::covering(&bbox, direction.0, resolution, margin).map_err(core_error)?;
        self.sample(py, &frame)
    }

    /// Samples the solid along the rays of `frame`. Runs without the GIL; Ctrl-C cancels it.
    fn dexelize_in(&self, py: Python<'_>, frame: &PyFrame) -> PyResult<PyDexelGrid> {
        self.sample(py, &frame.frame)
    }

    fn __repr__(&self) -> String {
        let [lo, hi] = self.implicit.bbox().to_array();
        format!("Implicit(bbox=[{lo:?}, {hi:?}])")
    }
}
