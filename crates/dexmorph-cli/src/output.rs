//! Writing results: atomic files, solids (`-o`), JSON on stdout, progress bars on stderr.

use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

use anyhow::{bail, Context, Result};
use dexmorph::{DexelGrid, Progress};
use dexmorph_io::DexMetadata;
use indicatif::{ProgressBar, ProgressStyle};
use serde_json::{Map, Value};

/// Writes a file so that it either appears whole or not at all: the bytes go to a temporary
/// file next to `path`, which is renamed over `path` once complete.
pub fn write_atomically(
    path: &Path,
    write: impl FnOnce(&mut dyn Write) -> Result<()>,
) -> Result<()> {
    write_file_atomically(path, |file| {
        let mut out = std::io::BufWriter::new(file);
        write(&mut out)?;
        out.flush().with_context(|| format!("cannot write {}", path.display()))
    })
}

/// Like [`write_atomically`], for writers that also seek (archives): `write` gets the
/// temporary file itself, which is synced and renamed over `path` once `write` succeeds.
pub fn write_file_atomically(
    path: &Path,
    write: impl FnOnce(&mut std::fs::File) -> Result<()>,
) -> Result<()> {
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    let name =
        path.file_name().with_context(|| format!("{} is not a file path", path.display()))?;
    let tmp = dir.join(format!(".{}.{}.tmp", name.to_string_lossy(), std::process::id()));
    let result = (|| {
        let mut file = std::fs::File::create(&tmp)
            .with_context(|| format!("cannot create {}", path.display()))?;
        write(&mut file)?;
        file.sync_all().with_context(|| format!("cannot write {}", path.display()))?;
        std::fs::rename(&tmp, path).with_context(|| format!("cannot write {}", path.display()))
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// Wall-clock seconds per phase, in the order the phases ran, plus `total`.
pub struct Timer {
    start: Instant,
    last: Instant,
    phases: Map<String, Value>,
}

impl Timer {
    /// Starts the clock.
    pub fn start() -> Timer {
        let now = Instant::now();
        Timer { start: now, last: now, phases: Map::new() }
    }

    /// Ends the phase `name` (times add up if a phase runs twice).
    pub fn lap(&mut self, name: &str) {
        let now = Instant::now();
        let s = (now - self.last).as_secs_f64();
        let before = self.phases.get(name).and_then(Value::as_f64).unwrap_or(0.0);
        self.phases.insert(name.to_owned(), Value::from(before + s));
        self.last = now;
    }

    /// The `seconds` object of the stats.
    pub fn to_json(&self) -> Value {
        let mut m = self.phases.clone();
        m.insert("total".into(), Value::from(self.start.elapsed().as_secs_f64()));
        Value::Object(m)
    }
}

/// The terminal side of long operations: one [`Progress`] for the whole run, cancelled by
/// Ctrl-C, drawing a bar on stderr when it is a terminal and `--quiet` is off.
pub struct Ui {
    progress: Progress,
    bar: Option<ProgressBar>,
}

impl Ui {
    /// Sets up the progress bar (if wanted) and the Ctrl-C handler.
    pub fn new(quiet: bool) -> Ui {
        let bar = (!quiet && std::io::stderr().is_terminal()).then(|| {
            let bar = ProgressBar::new(0);
            bar.set_style(
                ProgressStyle::with_template(
                    "{msg:>10} [{bar:40}] {percent:>3}% {elapsed_precise}",
                )
                .unwrap_or_else(|_| ProgressStyle::default_bar())
                .progress_chars("=> "),
            );
            bar
        });
        let progress = match &bar {
            Some(bar) => {
                let shown = bar.clone();
                Progress::with_observer(Arc::new(move |phase: &str, done, total| {
                    if shown.length() != Some(total) {
                        shown.set_length(total);
                        shown.set_message(phase.to_owned());
                    }
                    shown.set_position(done);
                }))
            }
            None => Progress::new(),
        };
        let on_interrupt = progress.clone();
        // Without the handler (already set, or no signal support) Ctrl-C simply ends the process.
        let _ = ctrlc::set_handler(move || on_interrupt.cancel());
        Ui { progress, bar }
    }

    /// The handle to pass to long operations.
    pub fn progress(&self) -> &Progress {
        &self.progress
    }

    /// Removes the bar once a phase is over.
    pub fn clear(&self) {
        if let Some(bar) = &self.bar {
            bar.finish_and_clear();
            bar.reset();
        }
    }

    /// Prints a warning on stderr, one line, after clearing the progress bar.
    pub fn warn(&self, message: &str) {
        self.clear();
        eprintln!("dexmorph: warning: {message}");
    }
}

/// Where `-o FILE` writes a resulting solid, in the format its extension names; made before
/// any work is done, so that a name that cannot be written fails at once.
pub enum SolidOutput {
    /// A `.dex` file: the grid and its metadata.
    Dex(PathBuf),
    /// A mesh file (`.stl`, `.obj`, `.ply`, `.3mf`): the closed mesh of the grid's dexel volume.
    Mesh(PathBuf),
}

impl SolidOutput {
    /// The output for `path`, by its extension (in any case): `.dex`, or a mesh format; any
    /// other is an error listing the formats.
    pub fn new(path: &Path) -> Result<SolidOutput> {
        let extension = path.extension().map(|e| e.to_string_lossy().to_ascii_lowercase());
        match extension.as_deref() {
            Some("dex") => Ok(SolidOutput::Dex(path.to_path_buf())),
            _ if dexmorph_io::Format::from_path(path).is_some() => {
                Ok(SolidOutput::Mesh(path.to_path_buf()))
            }
            e => bail!(
                "{}: unknown output format {} (expected .dex, .stl, .obj, .ply or .3mf)",
                path.display(),
                e.map_or("(no extension)".into(), |e| format!("'.{e}'"))
            ),
        }
    }

    /// Writes `grid` atomically: with `metadata` to a `.dex` file, or as its mesh (see
    /// [`crate::cmd_export::export_grid`], whose report keys it returns; none for a `.dex`).
    pub fn write(
        &self,
        grid: &DexelGrid,
        metadata: &DexMetadata,
        ui: &Ui,
        timer: &mut Timer,
    ) -> Result<Map<String, Value>> {
        match self {
            SolidOutput::Dex(path) => {
                write_atomically(path, |w| {
                    dexmorph_io::write_dex(w, grid, metadata)
                        .with_context(|| path.display().to_string())
                })?;
                Ok(Map::new())
            }
            SolidOutput::Mesh(path) => {
                let report = crate::cmd_export::export_grid(grid, path, None, ui.progress(), timer);
                ui.clear();
                report
            }
        }
    }
}
