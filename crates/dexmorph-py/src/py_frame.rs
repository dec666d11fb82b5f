//! `dexmorph.Frame`: the geometry of a grid of parallel rays.

use dexmorph::{Frame, Vec3};
use pyo3::prelude::*;

use crate::convert::{self, vec3, Direction};
use crate::core_error;

/// The geometry of a grid of parallel rays.
///
/// A unit ray direction, an orthonormal basis (u, w) of the plane normal to it with
/// u x w = direction, an origin, a spacing delta and a size (nu, nw). Ray (i, j) passes
/// through origin + (i + 0.5) delta u + (j + 0.5) delta w and is stored at index j * nu + i;
/// depth t along it is the point at t times the direction from there.
///
/// Frames are immutable and compare equal when all their parts are equal.
#[pyclass(name = "Frame", module = "dexmorph._dexmorph", frozen, eq)]
#[derive(Clone, PartialEq)]
pub struct PyFrame {
    /// The core frame.
    pub(crate) frame: Frame,
}

#[pymethods]
impl PyFrame {
    /// A frame from all its parts, checked by the core: the direction is normalized; u and w
    /// must be unit, orthogonal to each other and to the direction, with u x w = direction;
    /// delta positive and finite; nu and nw at least 1.
    #[new]
    fn new(
        direction: &Bound<'_, PyAny>,
        u: &Bound<'_, PyAny>,
        w: &Bound<'_, PyAny>,
        origin: &Bound<'_, PyAny>,
        delta: f64,
        nu: usize,
        nw: usize,
    ) -> PyResult<Self> {
        let frame = Frame::new(
            vec3(direction, "direction")?,
            vec3(u, "u")?,
            vec3(w, "w")?,
            vec3(origin, "origin")?,
            delta,
            nu,
            nw,
        )
        .map_err(core_error)?;
        Ok(Self { frame })
    }

    /// The frame of rays along `direction` ('x', 'y', 'z' or three numbers) with spacing
    /// `delta` whose cells cover `bbox` ([[xmin, ymin, zmin], [xmax, ymax, zmax]]) grown by
    /// `margin` on every side, anchored on the lattice of multiples of delta.
    #[staticmethod]
    #[pyo3(signature = (bbox, direction, delta, margin = 0.0))]
    fn covering(
        bbox: &Bound<'_, PyAny>,
        direction: Direction,
        delta: f64,
        margin: f64,
    ) -> PyResult<Self> {
        let frame = Frame::covering(&convert::bbox(bbox)?, direction.0, delta, margin)
            .map_err(core_error)?;
        Ok(Self { frame })
    }

    /// Unit ray direction.
    #[getter]
    fn direction(&self) -> Triple {
        triple(self.frame.direction())
    }

    /// First in-plane basis vector (ray index i grows along it).
    #[getter]
    fn u(&self) -> Triple {
        triple(self.frame.u())
    }

    /// Second in-plane basis vector (ray index j grows along it).
    #[getter]
    fn w(&self) -> Triple {
        triple(self.frame.w())
    }

    /// The corner of cell (0, 0) at depth 0.
    #[getter]
    fn origin(&self) -> Triple {
        triple(self.frame.origin())
    }

    /// Ray spacing (cell side).
    #[getter]
    fn delta(&self) -> f64 {
        self.frame.delta()
    }

    /// Number of rays along u.
    #[getter]
    fn nu(&self) -> usize {
        self.frame.nu()
    }

    /// Number of rays along w.
    #[getter]
    fn nw(&self) -> usize {
        self.frame.nw()
    }

    /// Total number of rays, nu * nw.
    #[getter]
    fn rays(&self) -> usize {
        self.frame.rays()
    }

    /// The point of ray (i, j) at depth t.
    fn point(&self, i: usize, j: usize, t: f64) -> Triple {
        triple(self.frame.point(i, j, t))
    }

    /// Frame coordinates (x, y, t) of a point: ray (i, j) sits at (x, y) = (i, j), t is the
    /// depth along the direction.
    fn to_local(&self, p: &Bound<'_, PyAny>) -> PyResult<(f64, f64, f64)> {
        Ok(self.frame.to_local(vec3(p, "point")?))
    }

    fn __repr__(&self) -> String {
        let f = &self.frame;
        format!(
            "Frame(direction={}, u={}, w={}, origin={}, delta={:?}, nu={}, nw={})",
            show(f.direction()),
            show(f.u()),
            show(f.w()),
            show(f.origin()),
            f.delta(),
            f.nu(),
            f.nw()
        )
    }
}

/// A 3-vector as Python receives it: a tuple of floats.
type Triple = (f64, f64, f64);

fn triple(v: Vec3) -> Triple {
    (v[0], v[1], v[2])
}

/// A 3-vector as Python prints a tuple of floats.
fn show(v: Vec3) -> String {
    format!("({:?}, {:?}, {:?})", v[0], v[1], v[2])
}
