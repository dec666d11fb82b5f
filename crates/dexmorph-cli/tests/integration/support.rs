//! Locating the shared test models and running the built binary.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

#[path = "../../../dexmorph-io/tests/common/mod.rs"]
mod shared_models;

/// The shared test models (`DEXMORPH_MODELS`, else `shared/models` beside the repository; a
/// failure under `CI=true` when absent), by the helper the I/O crate's tests use too.
pub use shared_models::models as models_dir;

/// Files of one models subfolder, sorted.
pub fn files_in(dir: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.unwrap().path())
        .filter(|p| p.is_file() && !p.ends_with("README.md"))
        .collect();
    v.sort();
    v
}

/// Runs `dexmorph` with `args`.
pub fn dexmorph(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_dexmorph"))
        .args(args)
        .output()
        .expect("the dexmorph binary runs")
}

/// Asserts a run failed as bad input: exit 2, one line on stderr naming `needle`, nothing on stdout.
pub fn assert_bad_input(out: &Output, needle: &str) {
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "stderr: {err}");
    assert_eq!(err.trim_end().lines().count(), 1, "one line expected: {err}");
    assert!(err.starts_with("dexmorph: error: "), "{err}");
    assert!(err.contains(needle), "'{needle}' not in: {err}");
    assert!(out.stdout.is_empty());
}
