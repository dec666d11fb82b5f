//! `dexmorph export`: a closed, oriented triangle mesh of a solid's dexel volume, written as
//! STL, OBJ, PLY or 3MF, optionally decimated under a bounded error.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use dexmorph::fabricate::decimate::decimate;
use dexmorph::fabricate::mesh_from_dexels::mesh_from_dexels;
use dexmorph::mesh::mesh_topology::enclosed_volume;
use dexmorph::{DexelGrid, Frame, GridStats, Progress};
use serde_json::{json, Map, Value};

use crate::cmd_dexelize::{check_length, phase, sample_solid, stats_json};
use crate::model;
use crate::output::{fixed, write_atomically, Timer, Ui};

#[derive(clap::Args)]
#[command(allow_negative_numbers = true)]
pub struct Args {
    /// The solid: a mesh (.stl, .obj, .ply or .3mf), a voxel file (.npy, .nii, .nii.gz or
    /// .nrrd) or a scene (.json), sampled along z at --resolution, or a dexel grid (.dex).
    pub solid: PathBuf,
    /// The mesh to write: .stl (binary), .obj, .ply (binary) or .3mf, by extension.
    #[arg(short, long, value_name = "OUT")]
    pub output: PathBuf,
    /// Ray spacing along z, in the model's units: needed for a mesh or a scene [default for a
    /// voxel file: its smallest voxel side]; a grid is resampled to it.
    #[arg(long, short)]
    pub resolution: Option<f64>,
    /// Decimate within ERROR of the full mesh, both ways, at vertices and triangle samples.
    #[arg(long, value_name = "ERROR")]
    pub decimate: Option<f64>,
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

/// The solid named on the command line as a grid, and its count of unbalanced rays: a mesh
/// dexelized along z at `--resolution`; a `.dex` grid as it is, or resampled along z at
/// `--resolution` when one is given. The one place where a solid file becomes a grid.
fn load_grid(args: &Args, ui: &Ui, timer: &mut Timer) -> Result<(DexelGrid, u64)> {
    if let Some(r) = args.resolution {
        check_length("resolution", r, true)?;
    }
    let file = model::load_solid(&args.solid, args.scale, &args.voxels, args.inside)?;
    timer.lap("load");
    let file = match (file, args.resolution) {
        (model::Solid::Grid(f), None) => return Ok((f.grid, 0)),
        (file, _) => file,
    };
    let resolution = args.resolution.or(file.default_resolution()).with_context(|| {
        let what = match &file {
            model::Solid::Scene(_) => "evaluate a scene",
            _ => "dexelize a mesh",
        };
        format!("{}: --resolution is needed to {what}", args.solid.display())
    })?;
    file.warn_about_units(ui, &args.solid, Some([resolution; 3]));
    let solid = file.core();
    let frame = Frame::covering(&solid.bbox(), [0.0, 0.0, 1.0], resolution, resolution)?;
    let sampled = sample_solid(&args.solid, solid, &frame, args.allow_unbalanced, None, ui)?;
    timer.lap(phase(&sampled));
    let unbalanced = sampled.unbalanced_rays();
    Ok((sampled.grid, unbalanced))
}

/// Meshes `grid`, decimates the mesh if asked, and writes it atomically to `path` in the
/// format its extension names; returns the `mesh` and `decimation` keys of the report.
///
/// Fails, before any work, on an unknown extension or a bad `decimate` error, and on a grid
/// whose mesh is empty (no interval holds a lattice point).
pub fn export_grid(
    grid: &DexelGrid,
    path: &Path,
    decimate_error: Option<f64>,
    progress: &Progress,
    timer: &mut Timer,
) -> Result<Map<String, Value>> {
    let format = dexmorph_io::output_format(path).with_context(|| path.display().to_string())?;
    if let Some(e) = decimate_error {
        check_length("decimate", e, false)?;
    }
    let dm = mesh_from_dexels(grid, progress)?;
    timer.lap("mesh");
    if dm.mesh.triangles.is_empty() {
        bail!(
            "nothing to export: no interval of the grid holds a lattice point ({} intervals \
             shorter than the ray spacing)",
            dm.lost_intervals
        );
    }
    let d = grid.frame().delta();
    let dexel_volume = GridStats::of(grid).volume;
    let mut report = Map::new();
    report.insert(
        "mesh".into(),
        json!({
            "triangles": dm.mesh.triangles.len(),
            "vertices": dm.mesh.vertices.len(),
            "volume": enclosed_volume(&dm.mesh),
            "dexel_volume": dexel_volume,
            "lost_intervals": dm.lost_intervals,
            "lost_volume": dm.lost_volume,
            "filled_gaps": dm.filled_gaps,
            "filled_volume": dm.filled_volume,
            "surface_cubes": dm.surface_cubes,
            "volume_bound": dm.surface_cubes as f64 * d * d * d,
        }),
    );
    let mesh = match decimate_error {
        Some(error) => {
            let result = decimate(&dm.mesh, error, progress)?;
            timer.lap("decimate");
            report.insert(
                "decimation".into(),
                json!({
                    "error": error,
                    "triangles": result.mesh.triangles.len(),
                    "vertices": result.mesh.vertices.len(),
                    "volume": enclosed_volume(&result.mesh),
                    "collapses": result.collapses,
                    "max_distance": result.max_distance,
                }),
            );
            result.mesh
        }
        None => {
            report.insert("decimation".into(), Value::Null);
            dm.mesh
        }
    };
    write_atomically(path, |w| Ok(dexmorph_io::write_mesh(w, format, &mesh)?))?;
    timer.lap("write");
    report.insert("output".into(), json!(path.display().to_string()));
    report.insert("format".into(), json!(format!("{format:?}")));
    Ok(report)
}

pub fn run(args: &Args, ui: &Ui) -> Result<()> {
    dexmorph_io::output_format(&args.output).with_context(|| args.output.display().to_string())?;
    if let Some(e) = args.decimate {
        check_length("decimate", e, false)?;
    }
    let mut timer = Timer::start();
    let (grid, unbalanced) = load_grid(args, ui, &mut timer)?;
    let report = export_grid(&grid, &args.output, args.decimate, ui.progress(), &mut timer);
    ui.clear();
    let report = report?;

    let s = GridStats::of(&grid);
    let mut out = stats_json(&grid, &s, unbalanced);
    out.insert("model".into(), json!(args.solid.display().to_string()));
    out.extend(report);
    out.insert("seconds".into(), timer.to_json());
    if args.json {
        ui.print_json(out);
        return Ok(());
    }
    let mesh = &out["mesh"];
    let number = |key: &str| fixed(mesh[key].as_f64().unwrap_or(0.0), 6);
    println!("{} -> {}", args.solid.display(), args.output.display());
    println!(
        "  mesh        {} triangles, volume {} (dexel volume {})",
        mesh["triangles"],
        number("volume"),
        number("dexel_volume")
    );
    if mesh["lost_intervals"].as_u64() != Some(0) || mesh["filled_gaps"].as_u64() != Some(0) {
        println!(
            "  thin        {} intervals lost ({}), {} gaps closed ({})",
            mesh["lost_intervals"],
            number("lost_volume"),
            mesh["filled_gaps"],
            number("filled_volume")
        );
    }
    if let Some(d) = out["decimation"].as_object() {
        println!(
            "  decimated   {} triangles within {} (largest distance {:.3e})",
            d["triangles"],
            d["error"],
            d["max_distance"].as_f64().unwrap_or(0.0)
        );
    }
    Ok(())
}
