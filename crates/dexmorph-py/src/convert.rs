//! Conversions between Python objects and the core's plain types: 3-vectors, directions,
//! bounding boxes, numpy arrays in (copied, checked) and read-only numpy views out.

use dexmorph::{Aabb, Error, Vec3};
use numpy::ndarray::{ArrayView, Dimension};
use numpy::prelude::*;
use numpy::{dtype, Element, PyArray, PyArrayDyn, PyUntypedArray};
use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;
use pyo3::types::{IntoPyDict, PyString};

use crate::core_error;

/// Three floats from any iterable of numbers (tuple, list, numpy array).
pub(crate) fn vec3(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<Vec3> {
    let values = obj.try_iter()?.map(|x| x?.extract::<f64>()).collect::<PyResult<Vec<f64>>>()?;
    <Vec3>::try_from(values.as_slice()).map_err(|_| {
        core_error(Error::InvalidParameter(format!(
            "{what} must have 3 coordinates, got {}",
            values.len()
        )))
    })
}

/// A ray direction: text as the command line's `--direction` takes it (`"z"`, `"-z"`, `"+x"`,
/// `"1,0,1"`; see [`dexmorph::parse_direction`]) or any three numbers (normalized by the core).
fn direction(obj: &Bound<'_, PyAny>) -> PyResult<Vec3> {
    if let Ok(text) = obj.cast::<PyString>() {
        return dexmorph::parse_direction(&text.to_cow()?).map_err(core_error);
    }
    vec3(obj, "direction")
}

/// A ray direction argument: an axis name, optionally signed, or three numbers (see
/// [`direction`]).
#[derive(Clone, Copy)]
pub(crate) struct Direction(pub(crate) Vec3);

impl Direction {
    /// Rays along +z, the default of `Mesh.dexelize`.
    pub(crate) const Z: Direction = Direction([0.0, 0.0, 1.0]);
}

impl<'a, 'py> FromPyObject<'a, 'py> for Direction {
    type Error = PyErr;

    fn extract(obj: Borrowed<'a, 'py, PyAny>) -> PyResult<Self> {
        direction(&obj).map(Direction)
    }
}

/// A box given as `[[xmin, ymin, zmin], [xmax, ymax, zmax]]`.
pub(crate) fn bbox(obj: &Bound<'_, PyAny>) -> PyResult<Aabb> {
    let corners =
        obj.try_iter()?.map(|c| vec3(&c?, "bbox corner")).collect::<PyResult<Vec<_>>>()?;
    match corners.as_slice() {
        [min, max] => Ok(Aabb { min: *min, max: *max }),
        _ => Err(core_error(Error::InvalidParameter(format!(
            "bbox must have 2 corners [min, max], got {}",
            corners.len()
        )))),
    }
}

/// The `bbox` layout of the stats keys, or `None` for an empty box.
pub(crate) fn bbox_value(b: &Aabb) -> Option<[[f64; 3]; 2]> {
    (!b.is_empty()).then(|| b.to_array())
}

/// `numpy.asarray(obj, dtype=T)`: numbers of any real type, cast by numpy.
pub(crate) fn number_array<'py, T: Element>(
    obj: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyArrayDyn<T>>> {
    let py = obj.py();
    let numpy = py.import("numpy")?;
    let kwargs = [("dtype", dtype::<T>(py))].into_py_dict(py)?;
    Ok(numpy.call_method("asarray", (obj,), Some(&kwargs))?.cast_into::<PyArrayDyn<T>>()?)
}

/// `numpy.asarray(obj)` as `int64`, refusing non-integer element types (a float index would
/// otherwise be truncated silently). An empty input of any type is an empty integer array.
pub(crate) fn integer_array<'py>(
    obj: &Bound<'py, PyAny>,
    what: &str,
) -> PyResult<Bound<'py, PyArrayDyn<i64>>> {
    let py = obj.py();
    let array = py.import("numpy")?.call_method1("asarray", (obj,))?;
    let untyped = array.cast::<PyUntypedArray>()?;
    let kind = untyped.dtype().kind();
    if !untyped.is_empty() && kind != b'i' && kind != b'u' {
        return Err(PyTypeError::new_err(format!(
            "{what} must be integers, got an array of {}",
            untyped.dtype()
        )));
    }
    Ok(array.call_method1("astype", (dtype::<i64>(py),))?.cast_into::<PyArrayDyn<i64>>()?)
}

/// The rows of an `(n, 3)` array (an empty array of any shape has no rows), in order.
pub(crate) fn rows3<T: Element + Copy>(
    array: &Bound<'_, PyArrayDyn<T>>,
    what: &str,
) -> PyResult<Vec<[T; 3]>> {
    if array.is_empty() {
        return Ok(Vec::new());
    }
    if array.ndim() != 2 || array.shape()[1] != 3 {
        return Err(core_error(Error::InvalidMesh(format!(
            "{what} must have shape (n, 3), got {:?}",
            array.shape()
        ))));
    }
    let flat: Vec<T> = array.readonly().as_array().iter().copied().collect();
    Ok(flat.chunks_exact(3).map(|r| [r[0], r[1], r[2]]).collect())
}

/// The elements of a one-dimensional array (an empty array of any shape has none), in order.
pub(crate) fn elements<T: Element + Copy>(
    array: &Bound<'_, PyArrayDyn<T>>,
    what: &str,
) -> PyResult<Vec<T>> {
    if array.is_empty() {
        return Ok(Vec::new());
    }
    if array.ndim() != 1 {
        return Err(core_error(Error::InvalidGrid(format!(
            "{what} must be one-dimensional, got shape {:?}",
            array.shape()
        ))));
    }
    Ok(array.readonly().as_array().iter().copied().collect())
}

/// A read-only numpy array over memory owned by `owner`, with `owner` as its base object.
///
/// # Safety
///
/// `view` must point into memory owned by `owner` that is never written, moved nor freed while
/// `owner` is alive (for instance a `Vec` inside a frozen pyclass).
pub(crate) unsafe fn readonly_view<'py, T: Element, D: Dimension>(
    view: ArrayView<'_, T, D>,
    owner: &Bound<'py, PyAny>,
) -> Bound<'py, PyArray<T, D>> {
    // SAFETY: the caller guarantees the memory stays valid and unchanged while `owner` lives,
    // and the array keeps `owner` alive as its base.
    let array = unsafe { PyArray::borrow_from_array(&view, owner.clone()) };
    array.readwrite().make_nonwriteable();
    array
}
