//! `dexmorph dexelize`: sample a mesh along parallel rays (or resample a `.dex` grid into
//! them, or evaluate a scene along them), then dilate or erode along them.

use std::path::{Path, PathBuf};

use anyhow::{bail, Result};
use clap::ArgMatches;
use dexmorph::offset::segment_morphology::{dilate_along, erode_along};
use dexmorph::{
    DexelGrid, DexelizeOptions, Error, Frame, GridStats, SampleOptions, Sampled, Sampling,
};
use dexmorph_io::DexOperation;
use serde_json::{json, Value};

use crate::model::{self, Solid};
use crate::output::{fixed, unsigned_zero, write_atomically, SolidOutput, Timer, Ui};

#[derive(clap::Args)]
#[command(allow_negative_numbers = true)]
pub struct Args {
    /// The solid: a mesh (.stl, .obj, .ply or .3mf), a dexel grid (.dex), resampled, a voxel
    /// file (.npy, .nii, .nii.gz or .nrrd), traversed, or a scene (.json), evaluated.
    pub model: PathBuf,
    /// Ray spacing, in the model's units.
    #[arg(long, short)]
    pub resolution: f64,
    /// Ray direction: x, y, z (optionally signed, -z) or a vector X,Y,Z.
    #[arg(long, short, default_value = "z", allow_hyphen_values = true)]
    pub direction: String,
    /// Empty border around the model's bounding box, in model units [default: one resolution].
    #[arg(long)]
    pub margin: Option<f64>,
    /// Dilate by a segment of this half-length along the rays (repeatable; in order given).
    #[arg(long, value_name = "R")]
    pub segment_dilate: Vec<f64>,
    /// Erode by a segment of this half-length along the rays (repeatable; in order given).
    #[arg(long, value_name = "R")]
    pub segment_erode: Vec<f64>,
    #[command(flatten)]
    pub common: Common,
}

/// Options every command that samples a model shares.
#[derive(clap::Args)]
pub struct Common {
    /// Drop the intervals of rays that end unbalanced instead of failing.
    #[arg(long)]
    pub allow_unbalanced: bool,
    /// Write a depth map of the result's first hits (8-bit gray PNG, one pixel per ray).
    #[arg(long, value_name = "FILE.png")]
    pub depth_map: Option<PathBuf>,
    /// Write the result: a dexel file with its history (.dex), or its closed mesh (.stl, .obj,
    /// .ply, .3mf).
    #[arg(long, short, value_name = "FILE")]
    pub output: Option<PathBuf>,
    /// With a mesh output: decimate it within ERROR of the full mesh, both ways (as `export`).
    #[arg(long, value_name = "ERROR")]
    pub decimate: Option<f64>,
    #[command(flatten)]
    pub scale: model::Scale,
    #[command(flatten)]
    pub voxels: model::VoxelArgs,
    #[command(flatten)]
    pub inside: model::InsideArgs,
    /// Print one JSON object.
    #[arg(long)]
    pub json: bool,
    /// Memory a dexelization may take, in bytes or with a suffix (512M, 8G) [default: 4/5 of
    /// what the process may still take: available memory, `ulimit -v`, cgroup limit].
    #[arg(long, value_name = "BYTES", value_parser = parse_bytes)]
    pub max_memory: Option<u64>,
}

/// `--max-memory`: [`dexmorph::sample::memory_estimate::parse_bytes`], its error as clap wants it.
fn parse_bytes(s: &str) -> std::result::Result<u64, String> {
    dexmorph::sample::memory_estimate::parse_bytes(s).map_err(|e| e.to_string())
}

/// Writes the depth map of `grid` to `path` (atomically).
pub fn write_depth_map(path: &Path, grid: &DexelGrid) -> Result<()> {
    let (nu, nw) = (grid.frame().nu() as u32, grid.frame().nw() as u32);
    let pixels = dexmorph::render::depth_map::depth_map(grid);
    write_atomically(path, |w| Ok(dexmorph_io::write_png_gray8(w, nu, nw, &pixels)?))
}

/// A segment operation along the ray direction.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SegmentOp {
    Dilate(f64),
    Erode(f64),
}

impl SegmentOp {
    pub fn apply(self, grid: &DexelGrid) -> Result<DexelGrid> {
        Ok(match self {
            SegmentOp::Dilate(r) => dilate_along(grid, r)?,
            SegmentOp::Erode(r) => erode_along(grid, r)?,
        })
    }

    pub fn to_json(self) -> Value {
        match self {
            SegmentOp::Dilate(r) => json!({"op": "segment-dilate", "radius": r}),
            SegmentOp::Erode(r) => json!({"op": "segment-erode", "radius": r}),
        }
    }

    /// The operation for a `.dex` file's history: its one generator is the segment's half
    /// along the rays of `frame` (none at radius 0).
    pub fn to_record(self, frame: &Frame) -> DexOperation {
        let (op, radius) = match self {
            SegmentOp::Dilate(r) => ("segment-dilate", r),
            SegmentOp::Erode(r) => ("segment-erode", r),
        };
        let v = frame.direction();
        let generators = if radius > 0.0 { vec![v.map(|c| c * radius)] } else { Vec::new() };
        DexOperation { op: op.into(), radius, generators }
    }
}

/// The segment operations in command-line order.
fn segment_ops(args: &Args, matches: &ArgMatches) -> Vec<SegmentOp> {
    let mut ops: Vec<(usize, SegmentOp)> = Vec::new();
    let indexed = |name: &str| matches.indices_of(name).map(|i| i.collect()).unwrap_or_default();
    let dil: Vec<usize> = indexed("segment_dilate");
    let ero: Vec<usize> = indexed("segment_erode");
    ops.extend(dil.into_iter().zip(&args.segment_dilate).map(|(i, &r)| (i, SegmentOp::Dilate(r))));
    ops.extend(ero.into_iter().zip(&args.segment_erode).map(|(i, &r)| (i, SegmentOp::Erode(r))));
    ops.sort_by_key(|(i, _)| *i);
    ops.into_iter().map(|(_, op)| op).collect()
}

/// Checks a length given on the command line.
pub fn check_length(name: &str, value: f64, positive: bool) -> Result<()> {
    let ok = value.is_finite() && if positive { value > 0.0 } else { value >= 0.0 };
    if !ok {
        let want = if positive { "a positive" } else { "a non-negative" };
        bail!("--{name} {value} must be {want} finite length");
    }
    Ok(())
}

/// `solid`, read from `path`, sampled along the rays of `frame`: the one call every command
/// makes to turn a file into a grid ([`dexmorph::Solid::sample`]). Its warnings (what a
/// mesh's dexelization left out, a scene's offsets' warnings, a scene that is empty) go to
/// `ui`; its errors name the file and the way out: an unbalanced mesh unless
/// `allow_unbalanced`, a memory bound over `max_memory` (`None`: the default limit), a frame
/// that would clip a grid.
pub fn sample_solid(
    path: &Path,
    solid: dexmorph::Solid<'_>,
    frame: &Frame,
    allow_unbalanced: bool,
    max_memory: Option<u64>,
    ui: &Ui,
) -> Result<Sampled> {
    let options = SampleOptions {
        dexelize: DexelizeOptions { allow_unbalanced },
        memory_limit: max_memory,
        ..SampleOptions::default()
    };
    let sampled = solid.sample(frame, &options, ui.progress());
    ui.clear();
    let sampled = sampled.map_err(|e| {
        explain(path, dexmorph::sample::memory_estimate::name_limit(e, "--max-memory"))
    })?;
    warn_about(ui, path, &sampled.how);
    match solid {
        dexmorph::Solid::Scene(..) => warn_if_empty(ui, path, &sampled.grid),
        dexmorph::Solid::Mesh(m) if m.uses_winding_rule() => {
            warn_if_no_interior(ui, path, &sampled.grid)
        }
        _ => {}
    }
    Ok(sampled)
}

/// Warns (through `ui`) when `grid`, the result of the scene at `path`, holds no interval:
/// an empty result (disjoint parts intersected, a part eroded away) is no error.
pub fn warn_if_empty(ui: &Ui, path: &Path, grid: &DexelGrid) {
    if grid.fragments() == 0 {
        ui.warn(format!("{}: the scene is empty: no ray of the grid crosses it", path.display()));
    }
}

/// Warns (through `ui`) when `grid`, the result of the mesh at `path` under the winding rule,
/// holds no interval: a flat or open sheet bounds nothing, which is no error.
pub fn warn_if_no_interior(ui: &Ui, path: &Path, grid: &DexelGrid) {
    if grid.fragments() == 0 {
        ui.warn(format!(
            "{}: the mesh encloses no interior (an open or flat sheet): the grid is empty",
            path.display()
        ));
    }
}

/// The name of the phase a sampling ran, for the `seconds` report.
pub fn phase(sampled: &Sampled) -> &'static str {
    match sampled.how {
        Sampling::Dexelized { .. } => "dexelize",
        Sampling::Resampled { .. } => "resample",
        Sampling::Found(_) | Sampling::Traversed(_) | Sampling::Evaluated(_) => "evaluate",
    }
}

/// A core error about the model at `path` as a one-line message naming it.
pub fn explain(path: &Path, e: Error) -> anyhow::Error {
    match e {
        Error::Unbalanced { rays } => anyhow::anyhow!(
            "{}: {rays} rays ended unbalanced (the mesh is not closed and consistently oriented \
             along them); pass --allow-unbalanced to drop those rays and go on",
            path.display()
        ),
        Error::Cancelled => anyhow::Error::new(Error::Cancelled),
        e => anyhow::Error::new(e).context(path.display().to_string()),
    }
}

/// The stats keys shared by every command, from a grid, its statistics and the count of its
/// unbalanced rays.
pub fn stats_json(
    grid: &DexelGrid,
    s: &GridStats,
    unbalanced: u64,
) -> serde_json::Map<String, Value> {
    let f = grid.frame();
    let mut m = serde_json::Map::new();
    m.insert("rays".into(), json!(s.rays));
    m.insert("intervals".into(), json!(s.intervals));
    m.insert("fragments".into(), json!(s.fragments));
    m.insert("volume".into(), json!(s.volume));
    m.insert("unbalanced_rays".into(), json!(unbalanced));
    m.insert("bbox".into(), if s.bbox.is_empty() { Value::Null } else { json!(s.bbox.to_array()) });
    m.insert(
        "frame".into(),
        json!({
            "direction": f.direction(), "u": f.u(), "w": f.w(), "origin": f.origin(),
            "delta": f.delta(), "nu": f.nu(), "nw": f.nw(), "domain": grid.domain(),
        }),
    );
    m
}

/// The `scene` key of a report: the scene's nodes and leaves, and what its evaluation did.
pub fn scene_json(parsed: &dexmorph_io::ParsedScene, report: &dexmorph::SceneReport) -> Value {
    json!({
        "nodes": parsed.scene.len(), "leaves": parsed.scene.leaves(),
        "evaluated": report.evaluated, "reused": report.reused, "offsets": report.offsets,
        "trimmed_intervals": report.trimmed_intervals,
        "implicit": (report.evaluations > 0).then(|| json!({
            "min_feature": report.min_feature, "unresolved_spans": report.unresolved_spans,
            "evaluations": report.evaluations,
        })),
    })
}

/// The key and value of what sampling an implicit solid (`implicit`: the smallest feature
/// it is sure to find, the spans it could not settle, its evaluations) or a voxel solid (`voxels`: the voxels inside)
/// reported; `None` for the other solids.
pub fn sampling_json(how: &Sampling) -> Option<(&'static str, Value)> {
    match how {
        Sampling::Found(r) => Some((
            "implicit",
            json!({"min_feature": r.min_feature,
                "unresolved_spans": r.unresolved_spans, "evaluations": r.evaluations}),
        )),
        Sampling::Traversed(r) => Some(("voxels", json!({"inside_voxels": r.inside_voxels}))),
        Sampling::Dexelized { winding: Some(w), .. } => Some(("winding", json!(w))),
        Sampling::Dexelized { .. } | Sampling::Resampled { .. } | Sampling::Evaluated(_) => None,
    }
}

/// Warns (through `ui`) about what the dexelization (or a scene's dexelizations and offsets)
/// had to leave out or interpret.
fn warn_about(ui: &Ui, path: &Path, how: &Sampling) {
    let (unbalanced_rays, negative_winding_rays, clipped_triangles) = match how {
        Sampling::Dexelized {
            unbalanced_rays, negative_winding_rays, clipped_triangles, ..
        } => (*unbalanced_rays, *negative_winding_rays, *clipped_triangles),
        Sampling::Resampled { .. } | Sampling::Found(_) | Sampling::Traversed(_) => return,
        Sampling::Evaluated(report) => {
            for w in &report.warnings {
                ui.warn(format!("{}: {w}", path.display()));
            }
            (report.unbalanced_rays, report.negative_winding_rays, 0)
        }
    };
    let p = path.display();
    if unbalanced_rays > 0 {
        ui.warn(format!("{p}: dropped the intervals of {unbalanced_rays} unbalanced rays"));
    }
    if negative_winding_rays > 0 {
        ui.warn(format!(
            "{p}: {negative_winding_rays} rays cross inside-out regions (inverted shells or \
             folds of a self-intersecting surface), taken as outside"
        ));
    }
    if clipped_triangles > 0 {
        ui.warn(format!(
            "{p}: {clipped_triangles} triangles reach outside the grid and were clipped"
        ));
    }
}

/// The solid at `path` along rays of `direction` spaced `resolution` apart, covering it plus
/// `margin`: a mesh is dexelized, a grid resampled exactly ([`sample_solid`]).
fn sample(
    path: &Path,
    solid: &Solid,
    direction: [f64; 3],
    resolution: f64,
    margin: f64,
    common: &Common,
    ui: &Ui,
) -> Result<Sampled> {
    solid.warn_about_units(ui, path, Some([resolution; 3]));
    let core = solid.core();
    let bbox = core.bbox();
    if bbox.is_empty() {
        // Only a grid or a voxel file can be empty: a mesh holds triangles.
        if let Solid::Voxels(_) = solid {
            bail!(
                "{}: no voxel is inside, there is nothing to sample (see --threshold, --label)",
                path.display()
            );
        }
        bail!("{}: the grid holds no interval, there is nothing to resample", path.display());
    }
    let frame = Frame::covering(&bbox, direction, resolution, margin)?;
    sample_solid(path, core, &frame, common.allow_unbalanced, common.max_memory, ui)
}

pub fn run(args: &Args, matches: &ArgMatches, ui: &Ui) -> Result<()> {
    check_length("resolution", args.resolution, true)?;
    let margin = args.margin.unwrap_or(args.resolution);
    check_length("margin", margin, false)?;
    let direction = dexmorph::parse_direction(&args.direction)?;
    let ops = segment_ops(args, matches);
    for op in &ops {
        match *op {
            SegmentOp::Dilate(r) => check_length("segment-dilate", r, false)?,
            SegmentOp::Erode(r) => check_length("segment-erode", r, false)?,
        }
    }
    let output = SolidOutput::of_options(args.common.output.as_deref(), args.common.decimate)?;
    let scale = args.common.scale;

    let mut timer = Timer::start();
    let solid = model::load_solid(&args.model, scale, &args.common.voxels, args.common.inside)?;
    timer.lap("load");
    let sampled =
        sample(&args.model, &solid, direction, args.resolution, margin, &args.common, ui)?;
    timer.lap(phase(&sampled));
    let Sampled { mut grid, how } = sampled;
    let (counts, resample_method) = match &how {
        Sampling::Dexelized {
            unbalanced_rays, clipped_triangles, negative_winding_rays, ..
        } => ([*unbalanced_rays, *clipped_triangles, *negative_winding_rays], None),
        Sampling::Resampled { method, .. } => ([0; 3], Some(method.as_str())),
        Sampling::Found(_) | Sampling::Traversed(_) => ([0; 3], None),
        Sampling::Evaluated(report) => {
            ([report.unbalanced_rays, 0, report.negative_winding_rays], None)
        }
    };
    let frame = *grid.frame();
    for op in &ops {
        grid = op.apply(&grid)?;
    }
    if !ops.is_empty() {
        timer.lap("morphology");
    }
    if let Some(path) = &args.common.depth_map {
        write_depth_map(path, &grid)?;
        timer.lap("write");
    }
    let mut written = serde_json::Map::new();
    if let Some(output) = &output {
        let mut metadata = model::metadata_of(&args.model, &solid, scale);
        metadata.operations.extend(ops.iter().map(|op| op.to_record(&frame)));
        let parameters = json!({
            "command": "dexelize", "input": model::file_name(&args.model),
            "resolution": args.resolution, "direction": frame.direction(), "margin": margin,
        });
        metadata.parameters = parameters.as_object().cloned().unwrap_or_default();
        written = output.write(&grid, &metadata, ui, &mut timer)?;
        timer.lap("write");
    }

    let s = GridStats::of(&grid);
    let [unbalanced, clipped, negative] = counts;
    let dropped = solid.dropped_triangles();
    let mut out = stats_json(&grid, &s, unbalanced);
    out.insert("model".into(), json!(args.model.display().to_string()));
    out.insert("clipped_triangles".into(), json!(clipped));
    out.insert("negative_winding_rays".into(), json!(negative));
    out.insert("dropped_triangles".into(), json!(dropped));
    if let Some(method) = resample_method {
        out.insert("resample_method".into(), json!(method));
    }
    if let Some(inside) = solid.inside_json() {
        out.insert("inside".into(), inside);
    }
    if let (Solid::Scene(parsed), Sampling::Evaluated(report)) = (&solid, &how) {
        out.insert("scene".into(), scene_json(parsed, report));
    }
    if let Some((key, report)) = sampling_json(&how) {
        out.insert(key.into(), report);
    }
    out.insert("operations".into(), Value::Array(ops.iter().map(|o| o.to_json()).collect()));
    if let Some(path) = &args.common.output {
        out.insert("output".into(), json!(path.display().to_string()));
    }
    out.extend(written);
    out.insert("seconds".into(), timer.to_json());
    if args.common.json {
        ui.print_json(out);
    } else {
        println!(
            "{}: {} x {} rays at {} along {:?}",
            args.model.display(),
            frame.nu(),
            frame.nw(),
            frame.delta(),
            frame.direction().map(unsigned_zero)
        );
        println!("  intervals   {}  fragments {}", s.intervals, s.fragments);
        println!("  volume      {}", fixed(s.volume, 6));
        for op in &ops {
            println!("  applied     {}", op.to_json());
        }
        if let Some(path) = &args.common.output {
            println!("  wrote       {}", path.display());
        }
    }
    Ok(())
}
