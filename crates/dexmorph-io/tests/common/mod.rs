//! Locating the shared test models: for the I/O crate's tests and the CLI's integration
//! binary, which includes this file.

use std::path::PathBuf;

/// The shared test models: `DEXMORPH_MODELS`, else `shared/models` beside the repository.
/// `None` with a notice when the folder is absent, except under `CI=true`, where a test that
/// would compare nothing fails instead.
pub fn models() -> Option<PathBuf> {
    let dir = match std::env::var_os("DEXMORPH_MODELS") {
        Some(d) => PathBuf::from(d),
        None => PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/models"),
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
