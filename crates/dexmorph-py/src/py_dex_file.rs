//! `.dex` files from Python: `dexmorph.load` and `DexelGrid.save`, with the metadata block as
//! a dict (converted through JSON, the form the file stores it in).

use std::path::{Path, PathBuf};

use dexmorph::DexelGrid;
use dexmorph_io::{DexMetadata, IoError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyString};

use crate::file_error::io_error;
use crate::py_grid::PyDexelGrid;
use crate::{DexmorphError, InvalidParameterError};

/// The `tool` a file written from Python records when the metadata names none.
pub(crate) fn this_tool() -> String {
    format!("dexmorph {}", env!("CARGO_PKG_VERSION"))
}

/// A `DexmorphError` reading `path: message`, as the command line prints it.
fn file_error(path: &Path, message: impl std::fmt::Display) -> PyErr {
    DexmorphError::new_err(format!("{}: {message}", path.display()))
}

/// Refuses to save to a name without the `.dex` extension (in any case), the one format
/// `save` writes.
fn check_extension(path: &Path) -> PyResult<()> {
    match path.extension() {
        Some(e) if path.file_name().is_some() && e.eq_ignore_ascii_case("dex") => Ok(()),
        e => Err(InvalidParameterError::new_err(format!(
            "{}: save writes .dex files only, not {}; name the file *.dex",
            path.display(),
            e.map_or("a name without extension".into(), |e| format!("'.{}'", e.to_string_lossy()))
        ))),
    }
}

/// Reads a dexel grid from a `.dex` file, with its metadata (`DexelGrid.metadata`).
///
/// Every check of the format runs once (signature, version, checksums, frame, metadata, the
/// grid's invariants); a truncated, corrupted, other-version or inconsistent file raises
/// DexmorphError with the message the command line prints: the path, a colon, the reason. A
/// file that cannot be opened or read raises the OSError of the reason (FileNotFoundError,
/// PermissionError, ...). Runs without the GIL.
#[pyfunction]
pub fn load(py: Python<'_>, path: PathBuf) -> PyResult<PyDexelGrid> {
    let file = py.detach(|| dexmorph_io::load_dex(&path)).map_err(|e| io_error(&path, e))?;
    let name = path.file_name().unwrap_or(path.as_os_str()).to_string_lossy().into_owned();
    Ok(PyDexelGrid::from_file(file.grid, file.metadata, name))
}

/// Writes `grid` to `path` as a `.dex` file, atomically (a temporary file next to it, renamed
/// once complete); any other extension than `.dex` is refused before anything is written. `metadata` is a dict with the keys of the format's metadata block; without
/// one, `own` (the metadata of a loaded grid) is kept, and `tool` always defaults to this
/// library.
pub(crate) fn save(
    py: Python<'_>,
    grid: &DexelGrid,
    own: Option<&DexMetadata>,
    path: &Path,
    metadata: Option<&Bound<'_, PyAny>>,
) -> PyResult<()> {
    check_extension(path)?;
    let mut metadata = match metadata {
        Some(mapping) => from_mapping(mapping)?,
        None => own.cloned().unwrap_or_default(),
    };
    if metadata.tool.is_empty() {
        metadata.tool = this_tool();
    }
    // Checked before any file is created.
    metadata.to_json().map_err(|e| file_error(path, dexmorph_io::IoError::DexMetadata(e)))?;
    py.detach(|| write_atomically(path, grid, &metadata)).map_err(|e| io_error(path, e))
}

fn write_atomically(path: &Path, grid: &DexelGrid, metadata: &DexMetadata) -> Result<(), IoError> {
    let name = path.file_name().unwrap_or_default().to_string_lossy().into_owned();
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    let tmp = dir.join(format!(".{name}.{}.tmp", std::process::id()));
    let result = (|| {
        let file = std::fs::File::create(&tmp).map_err(IoError::DexWrite)?;
        let mut out = std::io::BufWriter::new(file);
        dexmorph_io::write_dex(&mut out, grid, metadata)?;
        let file = out.into_inner().map_err(|e| IoError::DexWrite(e.into_error()))?;
        file.sync_all().map_err(IoError::DexWrite)?;
        std::fs::rename(&tmp, path).map_err(IoError::DexWrite)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// Metadata from a mapping, through `dict` and `json.dumps` (values must be JSON: strings,
/// numbers, lists, dicts, None; `TypeError` or `ValueError` from them otherwise) and the
/// format's schema (`DexmorphError` naming the key).
fn from_mapping(mapping: &Bound<'_, PyAny>) -> PyResult<DexMetadata> {
    let py = mapping.py();
    let dict = py.get_type::<PyDict>().call1((mapping,))?;
    let kwargs = PyDict::new(py);
    kwargs.set_item("allow_nan", false)?;
    let text = py.import("json")?.call_method("dumps", (dict,), Some(&kwargs))?;
    let text = text.cast::<PyString>()?.to_cow()?.into_owned();
    let value: serde_json::Value = serde_json::from_str(&text)
        .map_err(|e| DexmorphError::new_err(format!("invalid .dex metadata: {e}")))?;
    DexMetadata::from_json(&value)
        .map_err(|e| DexmorphError::new_err(format!("invalid .dex metadata: {e}")))
}

/// The metadata as a fresh dict with every key (through `json.loads`).
pub(crate) fn to_dict<'py>(py: Python<'py>, metadata: &DexMetadata) -> PyResult<Bound<'py, PyAny>> {
    let value = metadata
        .to_json()
        .map_err(|e| DexmorphError::new_err(format!("invalid .dex metadata: {e}")))?;
    py.import("json")?.call_method1("loads", (value.to_string(),))
}
