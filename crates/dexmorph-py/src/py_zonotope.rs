//! `dexmorph.Zonotope`: a Minkowski sum of centred segments, the structuring element.

use dexmorph::zonotope::Zonotope;
use dexmorph::{Error, Family, Fit, Mesh};
use numpy::ndarray::{Array2, ArrayView2};
use numpy::{IntoPyArray, PyArray2};
use pyo3::prelude::*;

use crate::convert::{number_array, readonly_view, rows3, vec3};
use crate::core_error;
use crate::py_mesh::PyMesh;
use crate::work::detached;

/// A fit argument: `"inside"`, `"outside"` or `"best"`.
#[derive(Clone, Copy)]
pub(crate) struct FitArg(pub(crate) Fit);

impl FitArg {
    /// The default of every constructor: the smallest Hausdorff distance to the ball.
    pub(crate) const BEST: FitArg = FitArg(Fit::Best);
}

impl<'a, 'py> FromPyObject<'a, 'py> for FitArg {
    type Error = PyErr;

    fn extract(obj: Borrowed<'a, 'py, PyAny>) -> PyResult<Self> {
        let name: String = obj.extract()?;
        name.parse().map(FitArg).map_err(core_error)
    }
}

/// The points of a list of 3-vectors as an owned (n, 3) float64 numpy array.
pub(crate) fn points_array<'py>(py: Python<'py>, points: &[[f64; 3]]) -> Bound<'py, PyArray2<f64>> {
    let flat: Vec<f64> = points.iter().flatten().copied().collect();
    Array2::from_shape_vec((points.len(), 3), flat)
        .expect("n rows of 3 coordinates")
        .into_pyarray(py)
}

/// A zonotope: the Minkowski sum of the centred segments [-g, +g] of its generators g.
///
/// Centrally symmetric about the origin; its support function is h(n) = sum |g . n|. Built by
/// the static constructors (the four families and the ball approximation, scaled to fit the
/// ball of radius r, or any generators). Zonotopes are immutable and compare equal when their
/// generators are equal (in order).
#[pyclass(name = "Zonotope", module = "dexmorph._dexmorph", frozen)]
pub struct PyZonotope {
    pub(crate) zonotope: Zonotope,
    construction: Option<String>,
}

impl PyZonotope {
    fn new(zonotope: Zonotope, construction: impl Into<String>) -> Self {
        Self { zonotope, construction: Some(construction.into()) }
    }

    fn family(py: Python<'_>, family: Family, r: f64, fit: FitArg) -> PyResult<Self> {
        let z = detached(py, || family.zonotope(r, fit.0))?;
        Ok(Self::new(z, family.as_str()))
    }

    /// A zonotope computed from this one: it has no construction name.
    fn derived(zonotope: Zonotope) -> Self {
        Self { zonotope, construction: None }
    }
}

#[pymethods]
impl PyZonotope {
    /// The cube: 3 generators along the axes, scaled to `fit` the ball of radius `r`.
    #[staticmethod]
    #[pyo3(signature = (r, fit = FitArg::BEST), text_signature = "(r, fit='best')")]
    fn cube(py: Python<'_>, r: f64, fit: FitArg) -> PyResult<Self> {
        Self::family(py, Family::Cube, r, fit)
    }

    /// The rhombic dodecahedron: 4 generators along the body diagonals, scaled to `fit` the
    /// ball of radius `r`.
    #[staticmethod]
    #[pyo3(signature = (r, fit = FitArg::BEST), text_signature = "(r, fit='best')")]
    fn rhombic_dodecahedron(py: Python<'_>, r: f64, fit: FitArg) -> PyResult<Self> {
        Self::family(py, Family::RhombicDodecahedron, r, fit)
    }

    /// The truncated octahedron: 6 generators along the face diagonals, scaled to `fit` the
    /// ball of radius `r`.
    #[staticmethod]
    #[pyo3(signature = (r, fit = FitArg::BEST), text_signature = "(r, fit='best')")]
    fn truncated_octahedron(py: Python<'_>, r: f64, fit: FitArg) -> PyResult<Self> {
        Self::family(py, Family::TruncatedOctahedron, r, fit)
    }

    /// The truncated cuboctahedron: 9 equal generators (the axes and the face diagonals),
    /// scaled to `fit` the ball of radius `r`.
    #[staticmethod]
    #[pyo3(signature = (r, fit = FitArg::BEST), text_signature = "(r, fit='best')")]
    fn truncated_cuboctahedron(py: Python<'_>, r: f64, fit: FitArg) -> PyResult<Self> {
        Self::family(py, Family::TruncatedCuboctahedron, r, fit)
    }

    /// A zonotope within `tolerance` (Hausdorff distance) of the ball of radius `r`, with few
    /// generators (at most 200), scaled by `fit`; `construction` names the candidate taken.
    /// Raises DexmorphError when the tolerance cannot be met. Runs without the GIL.
    #[staticmethod]
    #[pyo3(signature = (r, tolerance, fit = FitArg::BEST), text_signature = "(r, tolerance, fit='best')")]
    fn ball(py: Python<'_>, r: f64, tolerance: f64, fit: FitArg) -> PyResult<Self> {
        let (z, name) = detached(py, || Zonotope::ball_with_construction(r, tolerance, fit.0))?;
        Ok(Self::new(z, name))
    }

    /// A zonotope from its generators, an array-like of shape (k, 3) with k >= 1; each must
    /// be finite and non-zero.
    #[staticmethod]
    fn from_generators(generators: &Bound<'_, PyAny>) -> PyResult<Self> {
        let g = rows3(&number_array::<f64>(generators)?, "generators")?;
        let z = Zonotope::from_generators(g).map_err(core_error)?;
        Ok(Self { zonotope: z, construction: None })
    }

    /// The generators as given, (k, 3) float64: a read-only view on the zonotope's memory.
    #[getter]
    fn generators<'py>(slf: &Bound<'py, Self>) -> Bound<'py, PyArray2<f64>> {
        let view = ArrayView2::from(slf.get().zonotope.generators());
        // SAFETY: the generators belong to this frozen object, which never changes them.
        unsafe { readonly_view(view, slf.as_any()) }
    }

    /// What built the zonotope: the family name ('cube', 'rhombic-dodecahedron',
    /// 'truncated-octahedron', 'truncated-cuboctahedron'), a description of the ball
    /// approximation taken, or None for from_generators and derived zonotopes.
    #[getter]
    fn construction(&self) -> Option<String> {
        self.construction.clone()
    }

    /// The support function h(n) = sum |g . n|: the largest z . n over z in the zonotope.
    fn support(&self, n: &Bound<'_, PyAny>) -> PyResult<f64> {
        Ok(self.zonotope.support(vec3(n, "n")?))
    }

    /// The exact Hausdorff distance to the ball of radius r >= 0 centred at the origin:
    /// max(max_vertex_norm - r, r - min_facet_distance, 0).
    fn hausdorff_to_ball(&self, py: Python<'_>, r: f64) -> PyResult<f64> {
        if !(r >= 0.0 && r.is_finite()) {
            return Err(core_error(Error::InvalidParameter(format!(
                "radius {r} must be finite and >= 0"
            ))));
        }
        Ok(py.detach(|| self.zonotope.hausdorff_to_ball(r)))
    }

    /// The circumradius: the largest norm of a vertex.
    fn max_vertex_norm(&self, py: Python<'_>) -> f64 {
        py.detach(|| self.zonotope.max_vertex_norm())
    }

    /// The inradius about the origin: the smallest facet offset (0 when flat).
    fn min_facet_distance(&self, py: Python<'_>) -> f64 {
        py.detach(|| self.zonotope.min_facet_distance())
    }

    /// The vertices, each once, as an (n, 3) float64 array.
    fn vertices<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let v = py.detach(|| self.zonotope.vertices());
        points_array(py, &v)
    }

    /// A closed, outward-oriented triangulation of the boundary (each facet fanned from a
    /// corner) as a Mesh. Raises DexmorphError for a segment (one generator direction), which
    /// has no faces.
    fn mesh(&self, py: Python<'_>) -> PyResult<PyMesh> {
        let mesh = detached(py, || {
            let buffer = self.zonotope.mesh();
            if buffer.triangles.is_empty() {
                return Err(Error::InvalidParameter(
                    "a zonotope whose generators are all parallel (a segment) has no faces".into(),
                ));
            }
            Mesh::new(buffer)
        })?;
        Ok(PyMesh::from_mesh(mesh))
    }

    /// -Z: every generator negated (the same set, as a zonotope is centrally symmetric).
    fn reflected(&self) -> Self {
        Self::derived(self.zonotope.reflected())
    }

    /// s Z: every generator times s (finite and non-zero).
    fn scaled(&self, s: f64) -> PyResult<Self> {
        let ok = s.is_finite()
            && s != 0.0
            && self.zonotope.generators().iter().all(|g| {
                let l = g.iter().map(|c| (c * s) * (c * s)).sum::<f64>().sqrt();
                l.is_finite() && l > 0.0
            });
        if !ok {
            return Err(core_error(Error::InvalidParameter(format!(
                "zonotope scale {s} must be finite and non-zero, and keep the generators in range"
            ))));
        }
        Ok(Self::derived(self.zonotope.scaled(s)))
    }

    /// The volume, in closed form (0 when flat).
    fn volume(&self, py: Python<'_>) -> f64 {
        py.detach(|| self.zonotope.volume())
    }

    /// The number of generators.
    fn __len__(&self) -> usize {
        self.zonotope.generators().len()
    }

    fn __eq__(&self, other: &Self) -> bool {
        self.zonotope.generators() == other.zonotope.generators()
    }

    fn __repr__(&self) -> String {
        let g = self.zonotope.generators();
        match &self.construction {
            Some(c) => format!("Zonotope({} generators, {c})", g.len()),
            None => format!("Zonotope({} generators)", g.len()),
        }
    }
}
