//! `dexmorph.offset`: any sequence of dilations, erosions, openings and closings of a solid by a
//! zonotope, as the chain of segment operations of the core's [`dexmorph::offset`] module.

use std::time::Instant;

use dexmorph::offset::offset_report::OffsetReport;
use dexmorph::offset::{offset as core_offset, Method, OffsetOptions, Operation};
use dexmorph::zonotope::Zonotope;
use dexmorph::{Error, Family, Fit, Shape, Solid};
use dexmorph_io::{DexMetadata, DexOperation};
use pyo3::exceptions::{PyRuntimeError, PyTypeError, PyUserWarning};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyString, PyTuple};
use serde_json::json;

use crate::convert::{number_array, rows3, Direction};
use crate::core_error;
use crate::py_dex_file::this_tool;
use crate::py_grid::PyDexelGrid;
use crate::py_implicit::PyImplicit;
use crate::py_mesh::PyMesh;
use crate::py_scene::PyScene;
use crate::py_voxels::PyVoxels;
use crate::py_zonotope::{points_array, FitArg, PyZonotope};
use crate::work::cancellable;

/// The zonotope of each radius: the core's shape, or what a Python factory returned.
enum OffsetShape {
    /// A family, the ball approximation or a tool at radius 1.
    Core(Shape),
    /// What a Python factory returned for each radius of the sequence.
    Given(Vec<(f64, Zonotope)>),
}

impl OffsetShape {
    fn make(&self, r: f64) -> dexmorph::Result<Zonotope> {
        match self {
            OffsetShape::Core(shape) => shape.zonotope(r),
            OffsetShape::Given(list) => list
                .iter()
                .find(|(x, _)| x.to_bits() == r.to_bits())
                .map(|(_, z)| z.clone())
                .ok_or_else(|| Error::InvalidParameter(format!("no zonotope for radius {r}"))),
        }
    }

    /// The `shape` key of the report.
    fn name(&self) -> &'static str {
        match self {
            OffsetShape::Core(shape) => shape.name(),
            OffsetShape::Given(_) => "factory",
        }
    }

    /// The tolerance of the ball approximation of radius `r` ([`Shape::ball_tolerance`]).
    fn ball_tolerance(&self, r: f64) -> Option<f64> {
        match self {
            OffsetShape::Core(shape) => shape.ball_tolerance(r),
            OffsetShape::Given(_) => None,
        }
    }
}

/// Parses the `shape` argument: a name, a tool `g:X,Y,Z;...` or a Zonotope (at radius 1), a
/// callable `r -> Zonotope` (called here, with the GIL, once per radius) or an array-like
/// (k, 3) of generators.
fn parse_shape(
    shape: &Bound<'_, PyAny>,
    fit: Fit,
    tolerance: Option<f64>,
    ops: &[Operation],
) -> PyResult<OffsetShape> {
    if let Ok(name) = shape.cast::<PyString>() {
        let name = name.to_cow()?;
        if !(name == "ball" || name.starts_with("g:") || name.parse::<Family>().is_ok()) {
            return Err(core_error(Error::InvalidParameter(format!(
                "unknown shape '{name}' (expected cube, rhombic-dodecahedron, \
                 truncated-octahedron, truncated-cuboctahedron, ball, g:X,Y,Z;..., a Zonotope, \
                 a callable returning one, or generators of shape (k, 3))"
            ))));
        }
        return Ok(OffsetShape::Core(Shape::parse(&name, fit, tolerance).map_err(core_error)?));
    }
    if let Ok(z) = shape.cast::<PyZonotope>() {
        return Ok(OffsetShape::Core(Shape::Tool(z.get().zonotope.clone())));
    }
    if shape.is_callable() {
        let mut given: Vec<(f64, Zonotope)> = Vec::new();
        for r in ops.iter().map(|op| op.radius()).filter(|&r| r > 0.0) {
            if given.iter().any(|(x, _)| x.to_bits() == r.to_bits()) {
                continue;
            }
            let z = shape.call1((r,))?;
            let z = z.cast::<PyZonotope>().map_err(|_| {
                PyTypeError::new_err(format!(
                    "shape({r}) must return a Zonotope, got {}",
                    z.get_type().name().map(|n| n.to_string()).unwrap_or_default()
                ))
            })?;
            given.push((r, z.get().zonotope.clone()));
        }
        return Ok(OffsetShape::Given(given));
    }
    let generators = rows3(&number_array::<f64>(shape)?, "generators")?;
    Ok(OffsetShape::Core(Shape::tool(generators).map_err(core_error)?))
}

/// Parses `ops`: a sequence of (name, radius) pairs, each a tuple, a list or any other
/// sequence of two; one pair alone (its first item a name) is one operation.
fn parse_ops(ops: &Bound<'_, PyAny>) -> PyResult<Vec<Operation>> {
    let items = sequence(ops)?.ok_or_else(|| not_pairs(ops))?;
    if items.first().is_some_and(|first| first.is_instance_of::<PyString>()) {
        return Ok(vec![operation(ops)?]);
    }
    items.iter().map(operation).collect()
}

/// The items of a sequence that is no string, or None for a string or a non-iterable.
fn sequence<'py>(obj: &Bound<'py, PyAny>) -> PyResult<Option<Vec<Bound<'py, PyAny>>>> {
    if obj.is_instance_of::<PyString>() {
        return Ok(None);
    }
    match obj.try_iter() {
        Ok(items) => items.collect::<PyResult<Vec<_>>>().map(Some),
        Err(_) => Ok(None),
    }
}

/// The TypeError of an `ops` argument, or one of its items, that is not made of pairs.
fn not_pairs(obj: &Bound<'_, PyAny>) -> PyErr {
    let shown = obj.repr().map(|r| r.to_string()).unwrap_or_default();
    PyTypeError::new_err(format!(
        "ops must be (name, radius) pairs such as [('close', 0.5)], got {shown}"
    ))
}

/// One (name, radius) pair.
fn operation(pair: &Bound<'_, PyAny>) -> PyResult<Operation> {
    let items = sequence(pair)?.ok_or_else(|| not_pairs(pair))?;
    let [name, radius] = items.as_slice() else { return Err(not_pairs(pair)) };
    let (name, r): (String, f64) = (name.extract()?, radius.extract()?);
    Operation::from_name(&name, r).map_err(core_error)
}

/// Parses `max_memory`: None, a number of bytes or a string with a suffix ('512M', '8G').
pub(crate) fn parse_max_memory(max_memory: Option<&Bound<'_, PyAny>>) -> PyResult<Option<u64>> {
    let Some(m) = max_memory else { return Ok(None) };
    if m.is_none() {
        return Ok(None);
    }
    if let Ok(s) = m.cast::<PyString>() {
        return dexmorph::sample::memory_estimate::parse_bytes(&s.to_cow()?)
            .map(Some)
            .map_err(core_error);
    }
    let bytes: u64 = m.extract().map_err(|_| {
        core_error(Error::InvalidParameter(
            "max_memory must be a positive number of bytes or a string such as '8G'".into(),
        ))
    })?;
    if bytes == 0 {
        return Err(core_error(Error::InvalidParameter("max_memory must be positive".into())));
    }
    Ok(Some(bytes))
}

/// Applies `ops` (name, radius) pairs (tuples or lists; one pair alone is one operation) in
/// order to `solid` (a Mesh, a DexelGrid, an Implicit, a Voxels or a Scene) by the zonotope
/// `shape` (a name, a tool `g:X,Y,Z;...`, a Zonotope, a callable or generators) scaled to each
/// radius; the result is a DexelGrid whose rays along `direction` ('z', '-z', ..., 'X,Y,Z' or
/// three numbers) are `resolution` apart, covering the input grown by every dilation. With
/// `report`, also returns the chain report, whose `error_bound` says how far the result may be
/// from the exact offset.
/// `oversample` refines the lattice of the dexel steps by that factor; None (the default)
/// chooses the smallest odd factor (up to 7, within the memory limit) that keeps every
/// lattice rounding within a quarter of a ray spacing. A bound above its target (the ball's
/// tolerance, or one ray spacing) is a `UserWarning`, and in the report's `warnings`.
/// `method` picks the dexel path, the exact mesh path for the leading run of one kind, or (the
/// default, `auto`) the mesh path where it applies; `max_memory` bounds a dexelization (bytes
/// or '8G'). The result's `metadata` is its history, as `dexmorph offset -o out.dex` writes
/// it: the input's source, units and operations, these operations and the parameters.
///
/// Runs without the GIL; Ctrl-C cancels it.
#[pyfunction]
#[pyo3(
    signature = (
        solid, ops, resolution, shape = None, fit = FitArg::BEST, tolerance = None,
        oversample = None, direction = Direction::Z, lattice_shortcut = true,
        allow_unbalanced = false, report = false, method = "auto", max_memory = None,
    ),
    text_signature = "(solid, ops, resolution, shape='ball', fit='best', tolerance=None, \
                      oversample=None, direction='z', lattice_shortcut=True, \
                      allow_unbalanced=False, report=False, method='auto', max_memory=None)"
)]
#[allow(clippy::too_many_arguments)]
pub fn offset<'py>(
    py: Python<'py>,
    solid: &Bound<'py, PyAny>,
    ops: &Bound<'py, PyAny>,
    resolution: f64,
    shape: Option<&Bound<'py, PyAny>>,
    fit: FitArg,
    tolerance: Option<f64>,
    oversample: Option<f64>,
    direction: Direction,
    lattice_shortcut: bool,
    allow_unbalanced: bool,
    report: bool,
    method: &str,
    max_memory: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyAny>> {
    let start = Instant::now();
    let ops = parse_ops(ops)?;
    let method = method.parse::<Method>().map_err(core_error)?;
    let max_memory = parse_max_memory(max_memory)?;
    // The default shape, built whatever the shape: it checks the tolerance.
    let ball = Shape::parse("ball", fit.0, tolerance).map_err(core_error)?;
    let shape_text = match shape {
        Some(s) => s.extract::<String>().ok(),
        None => Some("ball".to_owned()),
    };
    let shape = match shape {
        Some(s) => parse_shape(s, fit.0, tolerance, &ops)?,
        None => OffsetShape::Core(ball),
    };
    let mesh = solid.cast::<PyMesh>().ok();
    let grid = solid.cast::<PyDexelGrid>().ok();
    let scene = solid.cast::<PyScene>().ok();
    let implicit = solid.cast::<PyImplicit>().ok();
    let voxels = solid.cast::<PyVoxels>().ok();
    // The history starts with the input's, as the command line's does (see `history`).
    let (solid, mut history, input) = match (&mesh, &grid, &scene) {
        (Some(m), _, _) => {
            let m = m.get();
            let start = DexMetadata {
                source: m.source.clone(),
                units: m.units.clone(),
                ..DexMetadata::default()
            };
            (Solid::Mesh(&m.mesh), start, m.source.clone())
        }
        (None, Some(g), _) => {
            let g = g.get();
            let own = g.metadata.clone().unwrap_or_default();
            let start = DexMetadata {
                source: own.source.or_else(|| g.file.clone()),
                units: own.units,
                operations: own.operations,
                ..DexMetadata::default()
            };
            (Solid::Grid(&g.grid), start, g.file.clone())
        }
        (None, None, Some(s)) => {
            let s = s.get();
            let start =
                DexMetadata { scene: Some(s.parsed.text.clone()), ..DexMetadata::default() };
            (s.solid(), start, None)
        }
        (None, None, None) => match (&implicit, &voxels) {
            (Some(f), _) => (Solid::Implicit(&f.get().implicit), DexMetadata::default(), None),
            (None, Some(v)) => (Solid::Voxels(&v.get().voxels), DexMetadata::default(), None),
            (None, None) => {
                return Err(PyTypeError::new_err(format!(
                    "solid must be a Mesh, a DexelGrid, an Implicit, a Voxels or a scene, got {}",
                    solid.get_type().name()?
                )))
            }
        },
    };
    let mut options = OffsetOptions::new(resolution);
    options.direction = direction.0;
    options.oversample = oversample;
    options.lattice_shortcut = lattice_shortcut;
    options.dexelize.allow_unbalanced = allow_unbalanced;
    options.method = method;
    options.max_memory = max_memory;

    let (zonotopes, result) = cancellable(py, |progress| {
        let zonotopes = ops
            .iter()
            .map(|op| (op.radius() > 0.0).then(|| shape.make(op.radius())).transpose())
            .collect::<dexmorph::Result<Vec<Option<Zonotope>>>>()?;
        let lookup = |r: f64| {
            ops.iter()
                .zip(&zonotopes)
                .find(|(op, z)| op.radius().to_bits() == r.to_bits() && z.is_some())
                .and_then(|(_, z)| z.clone())
                .map_or_else(|| shape.make(r), Ok)
        };
        let result = core_offset(solid, &ops, &lookup, &options, progress)
            .map_err(|e| dexmorph::sample::memory_estimate::name_limit(e, "max_memory"))?;
        Ok((zonotopes, result))
    })?;
    let bound = result.error_bound(&ops, &zonotopes, &|r| shape.ball_tolerance(r));
    let summary =
        OffsetReport::new(&result, &ops, &zonotopes, shape.name(), fit.0, &options, bound);
    for w in &summary.warnings {
        PyErr::warn(py, &py.get_type::<PyUserWarning>(), &std::ffi::CString::new(w.as_str())?, 1)?;
    }
    let total = start.elapsed().as_secs_f64();
    history.tool = this_tool();
    history.operations.extend(ops.iter().zip(&zonotopes).map(|(op, z)| DexOperation {
        op: op.as_str().into(),
        radius: op.radius(),
        generators: z.as_ref().map(|z| z.generators().to_vec()).unwrap_or_default(),
    }));
    let parameters = json!({
        "command": "offset", "input": input,
        "resolution": resolution, "direction": result.grid.frame().direction(),
        "shape": shape_text.unwrap_or_else(|| shape.name().to_owned()), "fit": fit.0.as_str(),
        "tolerance": tolerance, "oversample": result.oversample, "lattice_shortcut": lattice_shortcut,
        "method": method.as_str(),
    });
    history.parameters = parameters.as_object().cloned().unwrap_or_default();
    let grid = PyDexelGrid::from_offset(result.grid, result.unbalanced_rays, history);
    if !report {
        return Ok(Bound::new(py, grid)?.into_any());
    }

    let d = report_dict(py, &summary)?;
    let seconds = PyDict::new(py);
    for (name, s) in &result.seconds {
        seconds.set_item(*name, s)?;
    }
    seconds.set_item("total", total)?;
    d.set_item("seconds", seconds)?;
    Ok((grid, d).into_pyobject(py)?.into_any())
}

/// The report as a dict: its serialization (the keys and values of `dexmorph offset --json`),
/// read back by Python's `json`, with the generators as arrays: (k, 3) for an operation's
/// zonotope, a tuple for a chain step's.
fn report_dict<'py>(py: Python<'py>, report: &OffsetReport) -> PyResult<Bound<'py, PyDict>> {
    let text = serde_json::to_string(report)
        .map_err(|e| PyRuntimeError::new_err(format!("the offset report: {e}")))?;
    let d = py.import("json")?.call_method1("loads", (text,))?.cast_into::<PyDict>()?;
    let operations = d.as_any().get_item("operations")?.cast_into::<PyList>()?;
    for (o, op) in operations.iter().zip(&report.operations) {
        o.set_item("generators", points_array(py, &op.generators))?;
    }
    let chain = d.as_any().get_item("chain")?.cast_into::<PyList>()?;
    for (s, step) in chain.iter().zip(&report.chain) {
        s.set_item("generator", PyTuple::new(py, step.generator)?)?;
    }
    Ok(d)
}
