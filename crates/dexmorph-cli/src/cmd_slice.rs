//! `dexmorph slice`: layer stacks for printers, one PNG or SVG per layer with a JSON manifest,
//! in a zip archive or a folder.

use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use dexmorph::fabricate::layer_contours::layer_contours;
use dexmorph::fabricate::slice_layers::{
    is_slice_frame, shortest_decimal, slice_frame, Layer, LayerStack, SliceOptions, DEFAULT_PIXEL,
    MAX_ANTIALIAS,
};
use dexmorph::{DexelGrid, Frame, GridStats};
use dexmorph_io::{LayerFormat, LayerSink, SliceArchive, SliceFolder, SliceManifest};
use rayon::prelude::*;
use serde_json::{json, Value};

use crate::cmd_dexelize::{check_length, phase, sample_solid, stats_json};
use crate::model;
use crate::output::{fixed, write_file_atomically, Timer, Ui};

#[derive(clap::Args)]
#[command(allow_negative_numbers = true)]
pub struct Args {
    /// The solid: a mesh (.stl, .obj, .ply or .3mf), a dexel grid (.dex), a voxel file (.npy,
    /// .nii, .nii.gz or .nrrd) or a scene (.json).
    pub model: PathBuf,
    /// Layer height, in the model's units (millimetres for printers).
    #[arg(long, value_name = "H")]
    pub layer_height: f64,
    /// Pixel side in x and y, in the model's units [default: a grid's spacing, a voxel file's
    /// smallest voxel side, 0.05 for a mesh].
    #[arg(long, value_name = "P")]
    pub pixel: Option<f64>,
    /// Gray pixels: the part of each pixel's layer slab inside the solid, averaged over N x N
    /// rays per pixel. Without it, pixels are lit where at least half the slab is inside.
    #[arg(long, value_name = "N")]
    pub antialias: Option<u32>,
    /// Output: a .zip archive, or a folder (a path ending in '/' or an existing folder).
    #[arg(long, short)]
    pub output: PathBuf,
    /// Layer format: 8-bit gray PNG images or SVG contours in millimetres.
    #[arg(long, default_value = "png", value_parser = ["png", "svg"])]
    pub format: String,
    /// Drop the intervals of rays that end unbalanced instead of failing.
    #[arg(long)]
    pub allow_unbalanced: bool,
    /// Print one JSON object.
    #[arg(long)]
    pub json: bool,
    #[command(flatten)]
    pub scale: model::Scale,
    #[command(flatten)]
    pub voxels: model::VoxelArgs,
    #[command(flatten)]
    pub inside: model::InsideArgs,
}

/// The solid to slice, sampled in the frame of its slice stack.
struct Solid {
    grid: DexelGrid,
    unbalanced_rays: u64,
}

/// Reads the solid at `path` (a mesh or a `.dex` file) into the z-up grid of its slice stack
/// and the options it is sliced with: a mesh is dexelized straight into [`slice_frame`] of its
/// bounding box; a grid is used as it is when [`is_slice_frame`] accepts its frame, else
/// resampled into `slice_frame` of its own bounding box. `--pixel` defaults to a grid's
/// spacing and to [`DEFAULT_PIXEL`] for a mesh. The one place that turns the file into a grid.
fn load_solid(args: &Args, ui: &Ui, timer: &mut Timer) -> Result<(Solid, SliceOptions)> {
    let path = &args.model;
    let file = model::load_solid(path, args.scale, &args.voxels, args.inside)?;
    timer.lap("load");
    let pixel = args.pixel.unwrap_or(match &file {
        model::Solid::Grid(f) => f.grid.frame().delta(),
        model::Solid::Voxels(_) => file.default_resolution().unwrap_or(DEFAULT_PIXEL),
        model::Solid::Mesh(_) | model::Solid::Scene(_) => DEFAULT_PIXEL,
    });
    check_length("pixel", pixel, true)?;
    let options =
        SliceOptions { layer_height: args.layer_height, pixel, antialias: args.antialias };
    let solid = match file {
        model::Solid::Grid(f) if is_slice_frame(f.grid.frame(), &options) => {
            Solid { grid: f.grid, unbalanced_rays: 0 }
        }
        file => {
            file.warn_about_units(ui, path, Some([pixel, pixel, args.layer_height]));
            let solid = file.core();
            let frame: Frame =
                slice_frame(&solid.bbox(), &options).with_context(|| path.display().to_string())?;
            let sampled = sample_solid(path, solid, &frame, args.allow_unbalanced, None, ui)?;
            timer.lap(phase(&sampled));
            Solid { unbalanced_rays: sampled.unbalanced_rays(), grid: sampled.grid }
        }
    };
    Ok((solid, options))
}

/// Where the stack goes.
enum Target {
    Zip(PathBuf),
    Folder(PathBuf),
}

impl Target {
    /// A folder for a path ending in a separator or naming an existing folder, else a zip
    /// archive, which must be named `.zip`.
    fn of(path: &Path) -> Result<Target> {
        let text = path.to_string_lossy();
        if text.ends_with('/') || text.ends_with(std::path::MAIN_SEPARATOR) || path.is_dir() {
            let folder = PathBuf::from(text.trim_end_matches(['/', std::path::MAIN_SEPARATOR]));
            if folder.as_os_str().is_empty() || folder.file_name().is_none() {
                bail!("-o {}: name a new folder for the layers", path.display());
            }
            if folder.is_dir() && !holds_only_a_stack(&folder)? {
                bail!(
                    "-o {}: the folder holds other files; name a new or empty folder, or a \
                     previous slice stack to replace",
                    folder.display()
                );
            }
            return Ok(Target::Folder(folder));
        }
        let zip = path.extension().is_some_and(|e| e.eq_ignore_ascii_case("zip"));
        if !zip {
            bail!(
                "-o {}: expected a .zip archive or a folder (a path ending in '/')",
                path.display()
            );
        }
        Ok(Target::Zip(path.to_path_buf()))
    }
}

/// Whether the folder is empty or holds nothing but a slice stack (its manifest and layers),
/// which may then be replaced.
fn holds_only_a_stack(dir: &Path) -> Result<bool> {
    let entries =
        std::fs::read_dir(dir).with_context(|| format!("cannot read {}", dir.display()))?;
    for entry in entries {
        let entry = entry.with_context(|| format!("cannot read {}", dir.display()))?;
        let name = entry.file_name().to_string_lossy().into_owned();
        let layer = name
            .strip_prefix("layer-")
            .and_then(|rest| rest.strip_suffix(".png").or_else(|| rest.strip_suffix(".svg")));
        let ours = name == dexmorph_io::MANIFEST
            || layer.is_some_and(|digits| {
                !digits.is_empty() && digits.bytes().all(|b| b.is_ascii_digit())
            });
        if !ours || !entry.file_type().is_ok_and(|t| t.is_file()) {
            return Ok(false);
        }
    }
    Ok(true)
}

/// Writes a folder so that it appears whole or not at all: the files go to a temporary
/// folder next to `dir`, renamed to `dir` once complete (a previous stack there is moved
/// aside first and removed after).
fn write_folder_atomically(dir: &Path, write: impl FnOnce(&Path) -> Result<()>) -> Result<()> {
    let parent = match dir.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    let name = dir.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let tmp = parent.join(format!(".{name}.{}.tmp", std::process::id()));
    let old = parent.join(format!(".{name}.{}.old", std::process::id()));
    let result = (|| {
        std::fs::create_dir(&tmp).with_context(|| format!("cannot create {}", dir.display()))?;
        write(&tmp)?;
        let replacing = dir.exists();
        if replacing {
            std::fs::rename(dir, &old)
                .with_context(|| format!("cannot replace {}", dir.display()))?;
        }
        if let Err(e) = std::fs::rename(&tmp, dir) {
            if replacing {
                let _ = std::fs::rename(&old, dir);
            }
            return Err(e).with_context(|| format!("cannot write {}", dir.display()));
        }
        if replacing {
            let _ = std::fs::remove_dir_all(&old);
        }
        Ok(())
    })();
    if result.is_err() {
        let _ = std::fs::remove_dir_all(&tmp);
    }
    result
}

/// The layers of `stack`, a batch at a time: computed (`slice`), encoded in parallel
/// (`encode`) and stored in order (`write`).
fn stream(
    stack: &LayerStack,
    grid: &DexelGrid,
    format: LayerFormat,
    title: &str,
    sink: &mut impl LayerSink,
    ui: &Ui,
    timer: &mut Timer,
) -> Result<()> {
    let progress = ui.progress();
    let mut layers = stack.iter(grid, progress);
    loop {
        let batch: Vec<Layer> =
            layers.by_ref().take(stack.batch_len()).collect::<dexmorph::Result<_>>()?;
        timer.lap("slice");
        if batch.is_empty() {
            break;
        }
        let encoded: Vec<Vec<u8>> = batch
            .par_iter()
            .map(|layer| encode(stack, layer, format, title))
            .collect::<Result<_>>()?;
        timer.lap("encode");
        for (layer, bytes) in batch.iter().zip(&encoded) {
            sink.add_layer(layer.index, bytes)?;
        }
        timer.lap("write");
    }
    if progress.is_cancelled() {
        return Err(dexmorph::Error::Cancelled.into());
    }
    Ok(())
}

/// One layer as a PNG image or an SVG document.
fn encode(stack: &LayerStack, layer: &Layer, format: LayerFormat, title: &str) -> Result<Vec<u8>> {
    let (w, h) = (stack.width(), stack.height());
    let mut bytes = Vec::new();
    match format {
        LayerFormat::Png => {
            let pixel = stack.options().pixel;
            dexmorph_io::write_png_gray8_sized(
                &mut bytes,
                w as u32,
                h as u32,
                &layer.pixels,
                pixel,
            )?;
        }
        LayerFormat::Svg => {
            let contours = layer_contours(&layer.pixels, w, h)?;
            let title = format!(
                "{title}: layer {} of {}, z {:.6} .. {:.6}",
                layer.index,
                stack.layers(),
                layer.z[0],
                layer.z[1]
            );
            let pixel = stack.options().pixel;
            dexmorph_io::write_layer_svg(&mut bytes, &contours, w, h, pixel, &title)?;
        }
    }
    Ok(bytes)
}

/// Writes the slice stack of `grid` with `options` to `output` (a `.zip` archive or a
/// folder, as `-o` takes it) atomically, `source` naming the solid in the manifest and the
/// SVG titles; returns the stack and the manifest written. The grid's frame must pass
/// `is_slice_frame` for `options`; `stats` are the grid's.
#[allow(clippy::too_many_arguments)]
pub fn write_stack(
    grid: &DexelGrid,
    stats: &GridStats,
    options: &SliceOptions,
    format: LayerFormat,
    output: &Path,
    source: &str,
    ui: &Ui,
    timer: &mut Timer,
) -> Result<(LayerStack, SliceManifest)> {
    let target = Target::of(output)?;
    let stack = LayerStack::new(grid, options).with_context(|| source.to_owned())?;
    let manifest = SliceManifest {
        format,
        pixel: options.pixel,
        layer_height: options.layer_height,
        layers: stack.layers(),
        image_size: [stack.width(), stack.height()],
        image_bounds: stack.image_bounds(),
        bbox: manifest_bbox(stats, &stack, grid.frame().delta()),
        z0: stack.z0(),
        antialias: options.antialias,
        source: source.to_owned(),
        tool: format!("dexmorph {}", env!("CARGO_PKG_VERSION")),
    };
    let written = match &target {
        Target::Zip(path) => write_file_atomically(path, |file| {
            let mut archive = SliceArchive::new(BufWriter::new(&mut *file), &manifest)?;
            stream(&stack, grid, format, source, &mut archive, ui, timer)?;
            archive.finish()?.flush().with_context(|| format!("cannot write {}", path.display()))
        }),
        Target::Folder(dir) => write_folder_atomically(dir, |tmp| {
            let mut folder = SliceFolder::new(tmp, &manifest)?;
            stream(&stack, grid, format, source, &mut folder, ui, timer)
        }),
    };
    ui.clear();
    written?;
    timer.lap("write");
    Ok((stack, manifest))
}

/// The solid's box for the manifest, as decimals: across the rays to a billionth of their
/// spacing (no `f64` noise), along them the stack's heights (no `f32` noise).
fn manifest_bbox(stats: &GridStats, stack: &LayerStack, delta: f64) -> [[f64; 3]; 2] {
    let [lo, hi] = stats.bbox.to_array();
    let tidy = |x: f64| shortest_decimal(x, 1e-9 * delta);
    [[tidy(lo[0]), tidy(lo[1]), stack.z0()], [tidy(hi[0]), tidy(hi[1]), stack.z_top()]]
}

pub fn run(args: &Args, ui: &Ui) -> Result<()> {
    check_length("layer-height", args.layer_height, true)?;
    if let Some(pixel) = args.pixel {
        check_length("pixel", pixel, true)?;
    }
    if let Some(n) = args.antialias {
        if !(1..=MAX_ANTIALIAS).contains(&n) {
            bail!("--antialias {n} must be between 1 and {MAX_ANTIALIAS}");
        }
    }
    let format = if args.format == "svg" { LayerFormat::Svg } else { LayerFormat::Png };
    // The output is checked before the work starts, and again when it is written.
    Target::of(&args.output)?;

    let mut timer = Timer::start();
    let (solid, options) = load_solid(args, ui, &mut timer)?;
    let grid = &solid.grid;
    let stats = GridStats::of(grid);
    let source = args.model.display().to_string();
    let (stack, manifest) =
        write_stack(grid, &stats, &options, format, &args.output, &source, ui, &mut timer)?;

    let mut out = stats_json(grid, &stats, solid.unbalanced_rays);
    out.insert("model".into(), json!(source));
    out.insert("output".into(), json!(args.output.display().to_string()));
    if let Value::Object(m) = manifest.to_json() {
        for key in ["format", "pixel", "layer_height", "layers", "image_size", "image_bounds", "z0"]
        {
            out.insert(key.into(), m[key].clone());
        }
    }
    out.insert("antialias".into(), json!(args.antialias));
    out.insert("seconds".into(), timer.to_json());
    if args.json {
        ui.print_json(out);
    } else {
        println!(
            "{}: {} layers of {} from z {}, {} x {} pixels of {}{}",
            args.model.display(),
            stack.layers(),
            args.layer_height,
            fixed(manifest.z0, 6),
            stack.width(),
            stack.height(),
            options.pixel,
            match args.antialias {
                Some(n) => format!(", anti-aliased {n} x {n}"),
                None => String::new(),
            }
        );
        println!("  volume      {}", fixed(stats.volume, 6));
        println!("  written     {} ({})", args.output.display(), format.extension());
    }
    Ok(())
}
