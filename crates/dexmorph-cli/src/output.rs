//! Writing results: atomic files, solids (`-o`), JSON on stdout, progress bars on stderr.

use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};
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

/// Wall-clock seconds per phase, in the order the phases ran, plus `total`: every interval
/// between laps goes to one phase, so the phases add up to `total` but for the time since the
/// last lap.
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
        self.add(name, (now - self.last).as_secs_f64());
        self.last = now;
    }

    /// Ends an interval that an operation timed itself in `parts`, its own phases: they are
    /// added, and what the interval took beyond them goes to `rest`.
    pub fn lap_parts(&mut self, rest: &str, parts: &[(&str, f64)]) {
        let now = Instant::now();
        let interval = (now - self.last).as_secs_f64();
        let mut timed = 0.0;
        for &(name, seconds) in parts {
            self.add(name, seconds);
            timed += seconds;
        }
        self.add(rest, (interval - timed).max(0.0));
        self.last = now;
    }

    fn add(&mut self, name: &str, seconds: f64) {
        let before = self.phases.get(name).and_then(Value::as_f64).unwrap_or(0.0);
        self.phases.insert(name.to_owned(), Value::from(before + seconds));
    }

    /// The `seconds` object of the stats.
    pub fn to_json(&self) -> Value {
        let mut m = self.phases.clone();
        m.insert("total".into(), Value::from(self.start.elapsed().as_secs_f64()));
        Value::Object(m)
    }
}

/// `x`, with a negative zero made positive (for printing).
pub fn unsigned_zero(x: f64) -> f64 {
    x + 0.0
}

/// `x` with `digits` decimals, never `-0.000`: a value that rounds to zero prints unsigned.
pub fn fixed(x: f64, digits: usize) -> String {
    let text = format!("{:.*}", digits, x);
    match text.strip_prefix('-') {
        Some(rest) if rest.bytes().all(|b| b == b'0' || b == b'.') => rest.to_owned(),
        _ => text,
    }
}

/// A point or vector with [`fixed`] coordinates: `[x, y, z]`.
pub fn fixed3(p: [f64; 3], digits: usize) -> String {
    format!("[{}, {}, {}]", fixed(p[0], digits), fixed(p[1], digits), fixed(p[2], digits))
}

/// `value` with every negative zero made positive.
fn without_negative_zeros(value: &mut Value) {
    match value {
        Value::Number(n) if n.as_f64() == Some(0.0) && n.is_f64() => *value = Value::from(0.0),
        Value::Array(items) => items.iter_mut().for_each(without_negative_zeros),
        Value::Object(map) => map.values_mut().for_each(without_negative_zeros),
        _ => {}
    }
}

/// What the progress bar shows: one bar per phase, replaced when a phase or a step starts,
/// whose position only moves forward.
#[derive(Default)]
struct Bars {
    bar: Option<ProgressBar>,
    step: Option<String>,
    phase: String,
    total: u64,
    done: u64,
}

impl Bars {
    /// A new bar of `total` units labelled `message`, in place of the current one.
    fn replace(&mut self, message: String, total: u64) {
        if let Some(old) = self.bar.take() {
            old.finish_and_clear();
        }
        let bar = ProgressBar::new(total);
        bar.set_style(
            ProgressStyle::with_template("{msg} [{bar:40}] {percent:>3}% {elapsed_precise}")
                .unwrap_or_else(|_| ProgressStyle::default_bar())
                .progress_chars("=> "),
        );
        bar.set_message(message);
        self.bar = Some(bar);
        self.done = 0;
    }

    fn on_step(&mut self, step: usize, steps: usize, label: &str) {
        let text = format!("[{step}/{steps}] {label}");
        self.replace(text.clone(), 1);
        self.step = Some(text);
        self.phase.clear();
    }

    fn on_phase(&mut self, phase: &str, done: u64, total: u64) {
        if self.bar.is_none() || phase != self.phase || total != self.total || done == 0 {
            let message = match &self.step {
                Some(step) => format!("{step}: {phase}"),
                None => phase.to_owned(),
            };
            self.replace(message, total);
            self.phase = phase.to_owned();
            self.total = total;
        }
        if done > self.done {
            self.done = done;
            if let Some(bar) = &self.bar {
                bar.set_position(done);
            }
        }
    }

    fn clear(&mut self) {
        if let Some(bar) = self.bar.take() {
            bar.finish_and_clear();
        }
        self.step = None;
        self.phase.clear();
    }
}

/// The terminal side of a run: one [`Progress`] for the whole run, cancelled by Ctrl-C,
/// drawing a bar on stderr when it is a terminal and `--quiet` is off; the warnings given,
/// on stderr and in the JSON report.
pub struct Ui {
    progress: Progress,
    bars: Option<Arc<Mutex<Bars>>>,
    warnings: Mutex<Vec<String>>,
}

impl Ui {
    /// Sets up the progress bar (if wanted) and the Ctrl-C handler.
    pub fn new(quiet: bool) -> Ui {
        let bars = (!quiet && std::io::stderr().is_terminal())
            .then(|| Arc::new(Mutex::new(Bars::default())));
        let progress = match &bars {
            Some(bars) => {
                let (phases, steps) = (bars.clone(), bars.clone());
                Progress::with_observer(Arc::new(move |phase: &str, done, total| {
                    lock(&phases).on_phase(phase, done, total);
                }))
                .with_step_observer(Arc::new(
                    move |step, steps_count, label: &str| {
                        lock(&steps).on_step(step, steps_count, label);
                    },
                ))
            }
            None => Progress::new(),
        };
        let on_interrupt = progress.clone();
        // Without the handler (already set, or no signal support) Ctrl-C simply ends the process.
        let _ = ctrlc::set_handler(move || on_interrupt.cancel());
        Ui { progress, bars, warnings: Mutex::new(Vec::new()) }
    }

    /// The handle to pass to long operations.
    pub fn progress(&self) -> &Progress {
        &self.progress
    }

    /// Removes the bar once an operation is over (a later one draws a new bar).
    pub fn clear(&self) {
        if let Some(bars) = &self.bars {
            lock(bars).clear();
        }
    }

    /// Prints `message` on stderr as a warning and keeps it for the JSON report.
    pub fn warn(&self, message: String) {
        self.clear();
        eprintln!("dexmorph: warning: {message}");
        lock(&self.warnings).push(message);
    }

    /// Prints the JSON report `out` on stdout, as one line: with the `warnings` given (an
    /// empty array when there were none), and no negative zero.
    pub fn print_json(&self, mut out: Map<String, Value>) {
        self.clear();
        let warnings = lock(&self.warnings).clone();
        out.insert("warnings".into(), Value::from(warnings));
        let mut value = Value::Object(out);
        without_negative_zeros(&mut value);
        println!("{value}");
    }
}

/// The data behind a mutex, even if a thread panicked holding it.
fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
}

/// Where `-o FILE` writes a resulting solid, in the format its extension names; made before
/// any work is done, so that a name that cannot be written fails at once.
pub enum SolidOutput {
    /// A `.dex` file: the grid and its metadata.
    Dex(PathBuf),
    /// A mesh file (`.stl`, `.obj`, `.ply`, `.3mf`): the closed mesh of the grid's dexel
    /// volume, decimated within the error if one is given.
    Mesh(PathBuf, Option<f64>),
}

impl SolidOutput {
    /// The output for `path`, by its extension (in any case): `.dex`, or a mesh format; any
    /// other is an error listing the formats.
    pub fn new(path: &Path) -> Result<SolidOutput> {
        let extension = path.extension().map(|e| e.to_string_lossy().to_ascii_lowercase());
        match extension.as_deref() {
            Some("dex") => Ok(SolidOutput::Dex(path.to_path_buf())),
            _ if dexmorph_io::Format::from_path(path).is_some() => {
                Ok(SolidOutput::Mesh(path.to_path_buf(), None))
            }
            e => bail!(
                "{}: unknown output format {} (expected .dex, .stl, .obj, .ply or .3mf)",
                path.display(),
                e.map_or("(no extension)".into(), |e| format!("'.{e}'"))
            ),
        }
    }

    /// The output of `-o path` (if given) and `--decimate error` (see [`SolidOutput::new`]):
    /// a decimation error needs a mesh output.
    pub fn of_options(path: Option<&Path>, decimate: Option<f64>) -> Result<Option<SolidOutput>> {
        if let Some(e) = decimate {
            crate::cmd_dexelize::check_length("decimate", e, false)?;
        }
        match (path.map(SolidOutput::new).transpose()?, decimate) {
            (Some(SolidOutput::Mesh(path, _)), Some(e)) => {
                Ok(Some(SolidOutput::Mesh(path, Some(e))))
            }
            (Some(SolidOutput::Dex(path)), Some(_)) => bail!(
                "{}: --decimate applies to a mesh output (.stl, .obj, .ply or .3mf), not to a \
                 .dex grid",
                path.display()
            ),
            (None, Some(_)) => {
                bail!("--decimate needs a mesh output: -o FILE.stl, .obj, .ply or .3mf")
            }
            (output, None) => Ok(output),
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
            SolidOutput::Mesh(path, decimate) => {
                let report =
                    crate::cmd_export::export_grid(grid, path, *decimate, ui.progress(), timer);
                ui.clear();
                report
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bars_move_forward_within_a_phase_and_name_their_step() {
        let mut bars = Bars::default();
        bars.on_step(3, 9, "dilate along (1,1,0)");
        bars.on_phase("resample", 0, 10);
        bars.on_phase("resample", 6, 10);
        // A worker thread reporting late: the bar stays where it was.
        bars.on_phase("resample", 4, 10);
        let bar = bars.bar.clone().unwrap();
        assert_eq!(bar.position(), 6);
        assert_eq!(bar.message(), "[3/9] dilate along (1,1,0): resample");
        // A new phase of the same length is a new bar.
        bars.on_phase("dexelize", 0, 10);
        let next = bars.bar.clone().unwrap();
        assert_eq!(
            (next.position(), next.message().as_str()),
            (0, "[3/9] dilate along (1,1,0): dexelize")
        );
        assert!(bar.is_finished());
        bars.clear();
        assert!(bars.bar.is_none() && next.is_finished());
        bars.on_phase("mesh", 2, 5);
        assert_eq!(bars.bar.as_ref().unwrap().message(), "mesh");
    }

    #[test]
    fn phases_add_up_to_the_total() {
        let mut timer = Timer::start();
        std::thread::sleep(std::time::Duration::from_millis(30));
        timer.lap("load");
        std::thread::sleep(std::time::Duration::from_millis(30));
        timer.lap_parts("offset", &[("dexelize", 0.01), ("morphology", 0.005)]);
        let v = timer.to_json();
        let phase = |k: &str| v[k].as_f64().unwrap();
        assert!(phase("dexelize") == 0.01 && phase("morphology") == 0.005);
        assert!(phase("offset") > 0.01);
        let sum: f64 = ["load", "dexelize", "morphology", "offset"].iter().map(|k| phase(k)).sum();
        assert!((sum - phase("total")).abs() < 1e-3, "{v}");
    }

    #[test]
    fn numbers_never_print_as_negative_zero() {
        assert_eq!(fixed(-0.0, 6), "0.000000");
        assert_eq!(fixed(-1e-9, 3), "0.000");
        assert_eq!(fixed(-0.5, 1), "-0.5");
        assert_eq!(fixed3([-0.0, 1.0, -2.0], 1), "[0.0, 1.0, -2.0]");
        assert_eq!(format!("{:?}", [-0.0, 0.0].map(unsigned_zero)), "[0.0, 0.0]");
        let mut v = serde_json::json!({"a": [-0.0, 1.5], "b": {"c": -0.0}, "d": 0});
        without_negative_zeros(&mut v);
        assert_eq!(v.to_string(), r#"{"a":[0.0,1.5],"b":{"c":0.0},"d":0}"#);
    }
}
