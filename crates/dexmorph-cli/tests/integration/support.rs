//! Locating the shared test models and running the built binary.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The shared test models: `DEXMORPH_MODELS`, else `shared/models` beside the repository.
/// `None` with a notice when the folder is absent, except under `CI=true`, where a test that
/// would compare nothing fails instead.
pub fn models_dir() -> Option<PathBuf> {
    let dir = match std::env::var_os("DEXMORPH_MODELS") {
        Some(d) => PathBuf::from(d),
        None => Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/models"),
    };
    if dir.is_dir() {
        return Some(dir);
    }
    assert!(
        std::env::var("CI").as_deref() != Ok("true"),
        "no test models at {} (set DEXMORPH_MODELS): CI=true runs no test without them",
        dir.display()
    );
    eprintln!("SKIPPED: no test models at {} (set DEXMORPH_MODELS)", dir.display());
    None
}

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
