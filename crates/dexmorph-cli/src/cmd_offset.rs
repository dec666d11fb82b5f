//! `dexmorph offset`: dilate, erode, open and close a solid by a zonotope.

use std::path::PathBuf;

use anyhow::{bail, Result};
use clap::ArgMatches;
use dexmorph::offset::offset_report::OffsetReport;
use dexmorph::offset::{offset, Method, OffsetOptions, Operation};
use dexmorph::zonotope::{Fit, Zonotope};
use dexmorph::Shape;
use dexmorph_io::DexOperation;
use serde_json::{json, Value};

use crate::cmd_dexelize::{check_length, stats_json, write_depth_map, Common};
use crate::model;
use crate::output::{fixed, SolidOutput, Timer, Ui};

#[derive(clap::Args)]
#[command(allow_negative_numbers = true)]
pub struct Args {
    /// The solid: a mesh (.stl, .obj, .ply or .3mf), a dexel grid (.dex), a voxel file (.npy,
    /// .nii, .nii.gz or .nrrd) or a scene (.json).
    pub model: PathBuf,
    /// Ray spacing of the result, in the model's units.
    #[arg(long, short)]
    pub resolution: f64,
    /// The zonotope: a ball approximation, a family, or generators `g:X,Y,Z;X,Y,Z;...` of the
    /// tool at radius 1 (scaled by each radius).
    #[arg(long, default_value = "ball")]
    pub shape: String,
    /// How a ball approximation is scaled: Z inside the ball, the ball inside Z, or the
    /// smallest Hausdorff distance.
    #[arg(long, default_value = "best", value_parser = ["inside", "outside", "best"])]
    pub fit: String,
    /// Largest Hausdorff distance from the ball for `--shape ball` [default: radius / 10].
    #[arg(long)]
    pub tolerance: Option<f64>,
    /// Trade time for accuracy: intermediate frames use resolution / K, and lattice
    /// generators run on the output lattice refined by the smallest odd integer >= K; auto
    /// refines as far as needed to keep each lattice generator within a quarter of the ray
    /// spacing of its length and each step's tool within one ray spacing of the zonotope.
    #[arg(long, value_name = "K|auto", default_value = "auto", value_parser = parse_oversample)]
    pub oversample: Oversample,
    /// Output ray direction: x, y, z or X,Y,Z.
    #[arg(long, short, default_value = "z", allow_hyphen_values = true)]
    pub direction: String,
    /// Resample for every generator, even those on the output lattice.
    #[arg(long)]
    pub no_lattice_shortcut: bool,
    /// Mesh: the leading run of dilations (or erosions) exactly on the mesh, then dexels;
    /// dexel: every operation on dexels; auto: mesh where it applies, dexel otherwise.
    #[arg(long, default_value = "auto", value_parser = ["mesh", "dexel", "auto"])]
    pub method: String,
    /// Dilate by the zonotope of radius R (repeatable; operations run in the order given).
    #[arg(long, value_name = "R")]
    pub dilate: Vec<f64>,
    /// Erode by the zonotope of radius R.
    #[arg(long, value_name = "R")]
    pub erode: Vec<f64>,
    /// Open (erode, then dilate) by the zonotope of radius R.
    #[arg(long, value_name = "R")]
    pub open: Vec<f64>,
    /// Close (dilate, then erode) by the zonotope of radius R.
    #[arg(long, value_name = "R")]
    pub close: Vec<f64>,
    #[command(flatten)]
    pub common: Common,
}

/// The operations in command-line order.
fn operations(args: &Args, matches: &ArgMatches) -> Result<Vec<Operation>> {
    let mut ops: Vec<(usize, Operation)> = Vec::new();
    type Named<'a> = (&'a str, &'a Vec<f64>, fn(f64) -> Operation);
    let lists: [Named; 4] = [
        ("dilate", &args.dilate, Operation::Dilate),
        ("erode", &args.erode, Operation::Erode),
        ("open", &args.open, Operation::Open),
        ("close", &args.close, Operation::Close),
    ];
    for (name, values, make) in lists {
        for &r in values {
            check_length(name, r, false)?;
        }
        let at: Vec<usize> = matches.indices_of(name).map(|i| i.collect()).unwrap_or_default();
        ops.extend(at.into_iter().zip(values).map(|(i, &r)| (i, make(r))));
    }
    if ops.is_empty() {
        bail!("give at least one of --dilate, --erode, --open, --close");
    }
    ops.sort_by_key(|(i, _)| *i);
    Ok(ops.into_iter().map(|(_, op)| op).collect())
}

/// The operation for a `.dex` file's history.
fn op_record(op: Operation, z: Option<&Zonotope>) -> DexOperation {
    let generators = z.map(|z| z.generators().to_vec()).unwrap_or_default();
    DexOperation { op: op.as_str().into(), radius: op.radius(), generators }
}

/// `--oversample`: a factor, or `auto` (`None`).
#[derive(Debug, Clone, Copy)]
pub struct Oversample(Option<f64>);

fn parse_oversample(s: &str) -> std::result::Result<Oversample, String> {
    if s == "auto" {
        return Ok(Oversample(None));
    }
    match s.parse::<f64>() {
        Ok(k) if k >= 1.0 && k.is_finite() => Ok(Oversample(Some(k))),
        _ => Err(format!("'{s}' is neither 'auto' nor a finite number >= 1")),
    }
}

pub fn run(args: &Args, matches: &ArgMatches, ui: &Ui) -> Result<()> {
    check_length("resolution", args.resolution, true)?;
    let ops = operations(args, matches)?;
    let fit: Fit = args.fit.parse()?;
    if let Some(t) = args.tolerance {
        check_length("tolerance", t, true)?;
    }
    let shape = Shape::parse(&args.shape, fit, args.tolerance)?;
    let zonotopes: Vec<Option<Zonotope>> = ops
        .iter()
        .map(|op| (op.radius() > 0.0).then(|| shape.zonotope(op.radius())).transpose())
        .collect::<dexmorph::Result<_>>()?;
    let mut options = OffsetOptions::new(args.resolution);
    options.direction = dexmorph::parse_direction(&args.direction)?;
    options.oversample = args.oversample.0;
    options.lattice_shortcut = !args.no_lattice_shortcut;
    options.dexelize.allow_unbalanced = args.common.allow_unbalanced;
    options.method = args.method.parse::<Method>()?;
    options.max_memory = args.common.max_memory;

    let output = SolidOutput::of_options(args.common.output.as_deref(), args.common.decimate)?;
    let scale = args.common.scale;

    let mut timer = Timer::start();
    let input = model::load_solid(&args.model, scale, &args.common.voxels, args.common.inside)?;
    timer.lap("load");
    input.warn_about_units(ui, &args.model, Some([args.resolution; 3]));
    let result = offset(input.core(), &ops, &|r| shape.zonotope(r), &options, ui.progress());
    ui.clear();
    let result = result.map_err(|e| {
        let e = dexmorph::sample::memory_estimate::name_limit(e, "--max-memory");
        crate::cmd_dexelize::explain(&args.model, e)
    })?;
    let bound = result.error_bound(&ops, &zonotopes, &|r| shape.ball_tolerance(r));
    let report = OffsetReport::new(&result, &ops, &zonotopes, shape.name(), fit, &options, bound);
    for w in &report.warnings {
        ui.warn(w.clone());
    }
    let grid = result.grid;
    timer.lap_parts("offset", &result.seconds);
    // A dilation of a solid is never empty: an empty one comes from an empty input.
    let dilations = ops.iter().all(|op| matches!(op, Operation::Dilate(_) | Operation::Close(_)));
    if let (model::Solid::Mesh(m), true) = (&input, dilations) {
        if m.mesh.uses_winding_rule() {
            crate::cmd_dexelize::warn_if_no_interior(ui, &args.model, &grid);
        }
    }
    if let Some(path) = &args.common.depth_map {
        write_depth_map(path, &grid)?;
        timer.lap("write");
    }
    let mut written = serde_json::Map::new();
    if let Some(output) = &output {
        let mut metadata = model::metadata_of(&args.model, &input, scale);
        metadata
            .operations
            .extend(ops.iter().zip(&zonotopes).map(|(&op, z)| op_record(op, z.as_ref())));
        let parameters = json!({
            "command": "offset", "input": model::file_name(&args.model),
            "resolution": args.resolution, "direction": grid.frame().direction(),
            "shape": args.shape, "fit": args.fit, "tolerance": args.tolerance,
            "oversample": report.oversample, "lattice_shortcut": !args.no_lattice_shortcut,
            "method": args.method,
        });
        metadata.parameters = parameters.as_object().cloned().unwrap_or_default();
        written = output.write(&grid, &metadata, ui, &mut timer)?;
        timer.lap("write");
    }
    let s = dexmorph::GridStats::of(&grid);
    let mut out = stats_json(&grid, &s, report.unbalanced_rays);
    out.insert("model".into(), json!(args.model.display().to_string()));
    if let Some(inside) = input.inside_json() {
        out.insert("inside".into(), inside);
    }
    if let Some(path) = &args.common.output {
        out.insert("output".into(), json!(path.display().to_string()));
    }
    out.extend(written);
    if let Value::Object(shared) = serde_json::to_value(&report)? {
        out.extend(shared);
    }
    out.insert("seconds".into(), timer.to_json());
    if args.common.json {
        ui.print_json(out);
    } else {
        println!("{}: offset by {} ({} fit)", args.model.display(), report.shape, args.fit);
        for o in &report.operations {
            println!(
                "  {:<7} r = {}  ({} generators, {:.4} from the ball)",
                o.op,
                o.radius,
                o.generators.len(),
                o.hausdorff_to_ball
            );
        }
        println!(
            "  result      {} intervals, {} fragments, volume {}",
            s.intervals,
            s.fragments,
            fixed(s.volume, 6)
        );
        println!("  resamplings {}", report.resamplings);
        if let Some(path) = &args.common.output {
            println!("  wrote       {}", path.display());
        }
        for r in &report.runs {
            println!("  {:<11} {} segment operations", r.method.as_str(), r.segments);
        }
        if let Some(reason) = &report.mesh_declined {
            println!("  mesh path not taken: {reason}");
        }
    }
    Ok(())
}
