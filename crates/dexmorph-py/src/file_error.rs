//! Errors about files: the `OSError` of what the operating system said (FileNotFoundError,
//! PermissionError, ...) with the file's name, or a `DexmorphError` naming the file and what
//! is wrong inside it.

use std::path::Path;

use dexmorph_io::IoError;
use pyo3::exceptions::PyOSError;
use pyo3::prelude::*;

use crate::DexmorphError;

/// The error of a reader or writer of the file at `path`: an operating system failure
/// (opening, reading or writing) as [`os_error`], anything else as a `DexmorphError` reading
/// `path: message`, as the command line prints it.
pub(crate) fn io_error(path: &Path, error: IoError) -> PyErr {
    match &error {
        IoError::Read { source, .. } | IoError::DexRead(source) | IoError::DexWrite(source)
            if source.raw_os_error().is_some() =>
        {
            os_error(path, source)
        }
        _ => DexmorphError::new_err(format!("{}: {error}", path.display())),
    }
}

/// `OSError(errno, strerror, filename)`, which Python makes the subclass of the errno
/// (FileNotFoundError for ENOENT, PermissionError for EACCES, ...); an error without an errno
/// is a `DexmorphError` naming the file.
pub(crate) fn os_error(path: &Path, error: &std::io::Error) -> PyErr {
    let Some(code) = error.raw_os_error() else {
        return DexmorphError::new_err(format!("{}: {error}", path.display()));
    };
    Python::attach(|py| {
        let strerror = py
            .import("os")
            .and_then(|os| os.call_method1("strerror", (code,)))
            .and_then(|s| s.extract::<String>())
            .unwrap_or_else(|_| error.to_string());
        PyOSError::new_err((code, strerror, path.to_string_lossy().into_owned()))
    })
}
