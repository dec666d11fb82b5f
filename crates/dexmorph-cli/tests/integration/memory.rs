//! Running out of memory under an address-space limit (`ulimit -v`) is bad input: exit 2, one
//! line, no output file; never an abort.

use std::path::Path;
use std::process::{Command, Output};

use crate::support::{assert_bad_input, models_dir};

/// The address-space limit of these runs, in KiB: the binary needs about 20 MiB for a small job
/// on two threads (it cannot start its threads under 14 MiB); 256 MiB leaves room for other
/// allocators and loaders, and is far below a dexelization of servo.stl at 0.001 (a billion
/// rays, tens of GiB).
const LIMIT_KIB: u64 = 256 << 10;

/// Runs `dexmorph` with `args` on two threads under `ulimit -v LIMIT_KIB`.
fn under_limit(args: &[&str]) -> Output {
    Command::new("bash")
        .arg("-c")
        .arg(format!("ulimit -v {LIMIT_KIB} && exec \"$0\" \"$@\""))
        .arg(env!("CARGO_BIN_EXE_dexmorph"))
        .args(args)
        .env("RAYON_NUM_THREADS", "2")
        .output()
        .expect("bash runs")
}

fn servo(models: &Path) -> String {
    models.join("cad/servo.stl").display().to_string()
}

#[test]
fn a_small_job_runs_under_the_limit() {
    let Some(models) = models_dir() else { return };
    let out = under_limit(&["dexelize", &servo(&models), "-r", "0.5", "--json"]);
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
}

#[test]
fn a_dexelization_beyond_the_address_space_limit_is_refused_by_its_estimate() {
    let Some(models) = models_dir() else { return };
    let dir = tempfile::tempdir().unwrap();
    let output = dir.path().join("fine.dex");
    let out =
        under_limit(&["dexelize", &servo(&models), "-r", "0.001", "-o", output.to_str().unwrap()]);
    assert_bad_input(&out, "out of memory: ");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("coarser resolution or raise --max-memory"), "{err}");
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0, "no output file");
}

#[test]
fn a_dexelization_past_its_check_fails_at_its_first_large_buffer() {
    // --max-memory lets the dexelization start: its buffers, not its estimate, run out.
    let Some(models) = models_dir() else { return };
    let dir = tempfile::tempdir().unwrap();
    let output = dir.path().join("fine.stl");
    let out = under_limit(&[
        "dexelize",
        &servo(&models),
        "-r",
        "0.001",
        "--max-memory",
        "1T",
        "-o",
        output.to_str().unwrap(),
    ]);
    assert_bad_input(&out, "out of memory: allocating ");
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0, "no output file");
}
