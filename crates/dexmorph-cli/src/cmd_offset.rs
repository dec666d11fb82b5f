//! `dexmorph offset`: dilate, erode, open and close a solid by a zonotope.

use std::path::PathBuf;

use anyhow::{bail, Result};
use clap::ArgMatches;
use dexmorph::offset::{offset, Method, Offset, OffsetOptions, Operation, SegmentMethod};
use dexmorph::zonotope::{Fit, Zonotope};
use dexmorph_io::DexOperation;
use serde_json::{json, Value};

use crate::cmd_dexelize::{check_length, stats_json, write_depth_map, Common};
use crate::model;
use crate::output::{fixed, SolidOutput, Timer, Ui};

#[derive(clap::Args)]
#[command(allow_negative_numbers = true)]
pub struct Args {
    /// The solid: a mesh (.stl, .obj, .ply or .3mf), a dexel grid (.dex) or a scene (.json).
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

fn parse_fit(s: &str) -> Fit {
    match s {
        "inside" => Fit::Inside,
        "outside" => Fit::Outside,
        _ => Fit::Best,
    }
}

/// The zonotope of radius `r` for the options.
pub type ShapeFn = Box<dyn Fn(f64) -> dexmorph::Result<Zonotope>>;

fn shape_of(args: &Args) -> Result<(ShapeFn, &'static str)> {
    let fit = parse_fit(&args.fit);
    if let Some(t) = args.tolerance {
        check_length("tolerance", t, true)?;
    }
    let tolerance = args.tolerance;
    Ok(match args.shape.as_str() {
        "cube" => (Box::new(move |r| Zonotope::cube(r, fit)), "cube"),
        "rhombic-dodecahedron" => {
            (Box::new(move |r| Zonotope::rhombic_dodecahedron(r, fit)), "rhombic-dodecahedron")
        }
        "truncated-octahedron" => {
            (Box::new(move |r| Zonotope::truncated_octahedron(r, fit)), "truncated-octahedron")
        }
        "truncated-cuboctahedron" => (
            Box::new(move |r| Zonotope::truncated_cuboctahedron(r, fit)),
            "truncated-cuboctahedron",
        ),
        "ball" => {
            (Box::new(move |r| Zonotope::ball(r, tolerance.unwrap_or(r / 10.0), fit)), "ball")
        }
        s if s.starts_with("g:") => {
            let unit = Zonotope::parse_tool(s)?;
            let scaled = move |r: f64| {
                Zonotope::from_generators(
                    unit.generators().iter().map(|g| g.map(|c| c * r)).collect(),
                )
            };
            (Box::new(scaled), "generators")
        }
        s => bail!(
            "unknown shape '{s}' (expected cube, rhombic-dodecahedron, truncated-octahedron, \
             truncated-cuboctahedron, ball or g:X,Y,Z;...)"
        ),
    })
}

fn op_json(op: Operation, z: Option<&Zonotope>) -> Value {
    let (name, r) = match op {
        Operation::Dilate(r) => ("dilate", r),
        Operation::Erode(r) => ("erode", r),
        Operation::Open(r) => ("open", r),
        Operation::Close(r) => ("close", r),
    };
    match z {
        Some(z) => json!({
            "op": name, "radius": r, "generators": z.generators(),
            "hausdorff_to_ball": z.hausdorff_to_ball(r),
        }),
        None => json!({"op": name, "radius": r, "generators": [], "hausdorff_to_ball": 0.0}),
    }
}

/// The operation for a `.dex` file's history.
fn op_record(op: Operation, z: Option<&Zonotope>) -> DexOperation {
    let name = match op {
        Operation::Dilate(_) => "dilate",
        Operation::Erode(_) => "erode",
        Operation::Open(_) => "open",
        Operation::Close(_) => "close",
    };
    let generators = z.map(|z| z.generators().to_vec()).unwrap_or_default();
    DexOperation { op: name.into(), radius: op.radius(), generators }
}

fn method_name(m: SegmentMethod) -> &'static str {
    match m {
        SegmentMethod::AlongRays => "along-rays",
        SegmentMethod::Lattice => "lattice",
        SegmentMethod::Resampled => "resampled",
        SegmentMethod::Mesh => "mesh",
    }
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

fn parse_method(s: &str) -> Method {
    match s {
        "mesh" => Method::Mesh,
        "auto" => Method::Auto,
        _ => Method::Dexel,
    }
}

pub fn run(args: &Args, matches: &ArgMatches, ui: &Ui) -> Result<()> {
    check_length("resolution", args.resolution, true)?;
    let ops = operations(args, matches)?;
    let (shape, shape_name) = shape_of(args)?;
    let zonotopes: Vec<Option<Zonotope>> = ops
        .iter()
        .map(|op| (op.radius() > 0.0).then(|| shape(op.radius())).transpose())
        .collect::<dexmorph::Result<_>>()?;
    let mut options = OffsetOptions::new(args.resolution);
    options.direction = dexmorph::parse_direction(&args.direction)?;
    options.oversample = args.oversample.0;
    options.lattice_shortcut = !args.no_lattice_shortcut;
    options.dexelize.allow_unbalanced = args.common.allow_unbalanced;
    options.method = parse_method(&args.method);
    options.max_memory = args.common.max_memory;

    let output = SolidOutput::of_options(args.common.output.as_deref(), args.common.decimate)?;
    let scale = args.common.scale;

    let mut timer = Timer::start();
    let input = model::load_solid(&args.model, scale)?;
    timer.lap("load");
    input.warn_about_units(ui, &args.model, Some([args.resolution; 3]));
    let result = offset(input.core(), &ops, &*shape, &options, ui.progress());
    ui.clear();
    let result = result.map_err(|e| {
        let e = dexmorph::sample::memory_estimate::name_limit(e, "--max-memory");
        crate::cmd_dexelize::explain(&args.model, e)
    })?;
    let tolerance = args.tolerance;
    let ball = args.shape == "ball";
    let bound =
        result.error_bound(&ops, &zonotopes, &|r| ball.then(|| tolerance.unwrap_or(r / 10.0)));
    let mut warnings = result.warnings.clone();
    warnings.extend(bound.warning());
    for w in warnings {
        ui.warn(w);
    }
    if let model::Solid::Scene(_) = input {
        crate::cmd_dexelize::warn_if_empty(ui, &args.model, &result.grid);
    }
    let Offset {
        grid,
        chain,
        resamplings,
        unbalanced_rays,
        seconds,
        runs,
        memory_estimate,
        mesh_declined,
        mesh_tool,
        oversample,
        ..
    } = result;
    timer.lap_parts("offset", &seconds);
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
            "oversample": oversample, "lattice_shortcut": !args.no_lattice_shortcut,
            "method": args.method,
        });
        metadata.parameters = parameters.as_object().cloned().unwrap_or_default();
        written = output.write(&grid, &metadata, ui, &mut timer)?;
        timer.lap("write");
    }
    let s = dexmorph::GridStats::of(&grid);
    let mut out = stats_json(&grid, &s, unbalanced_rays);
    out.insert("model".into(), json!(args.model.display().to_string()));
    out.insert("shape".into(), json!(shape_name));
    out.insert("fit".into(), json!(args.fit));
    out.insert(
        "operations".into(),
        Value::Array(ops.iter().zip(&zonotopes).map(|(&o, z)| op_json(o, z.as_ref())).collect()),
    );
    out.insert("resamplings".into(), json!(resamplings));
    if let Some(path) = &args.common.output {
        out.insert("output".into(), json!(path.display().to_string()));
    }
    out.extend(written);
    out.insert("method".into(), json!(args.method));
    out.insert(
        "runs".into(),
        Value::Array(
            runs.iter()
                .map(|r| {
                    json!({"method": r.method.name(), "segments": r.segments,
                           "surface_triangles": r.surface_triangles})
                })
                .collect(),
        ),
    );
    out.insert(
        "memory_estimate".into(),
        memory_estimate
            .map_or(Value::Null, |e| json!({"fragments": e.fragments, "bytes": e.bytes})),
    );
    out.insert("max_memory".into(), json!(options.memory_limit()));
    out.insert("mesh_declined".into(), json!(mesh_declined));
    out.insert("mesh_tool".into(), json!(mesh_tool.map(|t| t.name())));
    out.insert("oversample".into(), json!(oversample));
    out.insert(
        "error_bound".into(),
        json!({"tool": bound.tool, "shape": bound.shape, "total": bound.total,
               "target": bound.target, "sampling": bound.sampling}),
    );
    out.insert(
        "chain".into(),
        Value::Array(
            chain
                .iter()
                .map(|s| {
                    json!({"op": if s.dilate { "dilate" } else { "erode" },
                           "generator": s.generator, "method": method_name(s.method),
                           "rounding": s.rounding})
                })
                .collect(),
        ),
    );
    out.insert("seconds".into(), timer.to_json());
    if args.common.json {
        ui.print_json(out);
    } else {
        println!("{}: offset by {shape_name} ({} fit)", args.model.display(), args.fit);
        for (op, z) in ops.iter().zip(&zonotopes) {
            let v = op_json(*op, z.as_ref());
            println!(
                "  {:<7} r = {}  ({} generators, {:.4} from the ball)",
                v["op"].as_str().unwrap_or(""),
                op.radius(),
                z.as_ref().map_or(0, |z| z.generators().len()),
                v["hausdorff_to_ball"].as_f64().unwrap_or(0.0)
            );
        }
        println!(
            "  result      {} intervals, {} fragments, volume {}",
            s.intervals,
            s.fragments,
            fixed(s.volume, 6)
        );
        println!("  resamplings {resamplings}");
        if let Some(path) = &args.common.output {
            println!("  wrote       {}", path.display());
        }
        for r in &runs {
            println!("  {:<11} {} segment operations", r.method.name(), r.segments);
        }
        if let Some(reason) = &mesh_declined {
            println!("  mesh path not taken: {reason}");
        }
    }
    Ok(())
}
