//! `dexmorph render`: a shaded orthographic picture of a solid, a turntable sheet, or two
//! solids side by side with captions.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use dexmorph::render::camera::{Camera, View, VIEW_NAMES};
use dexmorph::render::picture::Picture;
use dexmorph::render::shade::Material;
use dexmorph::render::{cameras_at_one_scale, render, screen_box, turntable_views};
use dexmorph::Solid;
use dexmorph::{Axis, DexelGrid, Frame, GridStats, Mesh, MeshInfo};
use serde_json::json;

use crate::cmd_dexelize::{check_length, sample_solid};
use crate::model;
use crate::output::{write_atomically, Timer, Ui};

#[derive(clap::Args)]
#[command(allow_negative_numbers = true)]
pub struct Args {
    /// The solid: a mesh (.stl, .obj, .ply or .3mf), a dexel grid (.dex), a voxel file (.npy,
    /// .nii, .nii.gz or .nrrd; drawn through dexels, at its smallest voxel side unless
    /// --resolution) or a scene (.json, drawn through dexels: it needs --resolution).
    pub model: PathBuf,
    /// The output picture.
    #[arg(short, long, value_name = "FILE.png")]
    pub output: PathBuf,
    /// Where the viewer is: iso, front, back, left, right, top, bottom, or a direction
    /// X,Y,Z from the solid toward the viewer (with the up axis as z).
    #[arg(long, default_value = "iso", allow_hyphen_values = true)]
    pub view: String,
    /// The model's up axis, drawn up on screen (y for most OBJ models; their front, +z,
    /// then faces the front view).
    #[arg(long, default_value = "z", value_parser = ["x", "y", "z"])]
    pub up: String,
    /// Size of each picture in pixels: W or WxH.
    #[arg(long, default_value = "800")]
    pub size: String,
    /// N views turned about the up axis, in one sheet.
    #[arg(long, value_name = "N")]
    pub turntable: Option<usize>,
    /// A second solid, drawn beside the first at the same scale, both captioned.
    #[arg(long, value_name = "OTHER")]
    pub compare: Option<PathBuf>,
    /// The operation that made OTHER, for the caption (e.g. "dilate 1 mm, truncated octahedron").
    #[arg(long, value_name = "TEXT")]
    pub caption: Option<String>,
    /// Render through dexels: sample a mesh along z at this ray spacing first.
    #[arg(long, short, value_name = "D")]
    pub resolution: Option<f64>,
    /// Anti-aliasing: N x N samples per pixel.
    #[arg(long, value_name = "N", default_value_t = 3)]
    pub antialias: usize,
    /// Drop the intervals of rays that end unbalanced instead of failing (with --resolution).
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

/// The largest picture side accepted on the command line.
const MAX_SIDE: usize = 16384;

/// The most pixels of a whole sheet (2^26, a quarter gigabyte of RGBA).
const MAX_SHEET_PIXELS: u128 = 1 << 26;

/// Parses `W` or `WxH`.
fn parse_size(s: &str) -> Result<(usize, usize)> {
    let bad = || format!("--size '{s}' is not W or WxH (positive whole numbers of pixels)");
    let parts: Vec<&str> = s.trim().split(['x', 'X']).collect();
    let nums: Vec<usize> = parts
        .iter()
        .map(|p| p.trim().parse::<usize>())
        .collect::<Result<_, _>>()
        .with_context(bad)?;
    let (w, h) = match nums[..] {
        [w] => (w, w),
        [w, h] => (w, h),
        _ => bail!(bad()),
    };
    if w == 0 || h == 0 {
        bail!(bad());
    }
    if w > MAX_SIDE || h > MAX_SIDE {
        bail!("resource limit: --size {w}x{h} exceeds {MAX_SIDE} pixels on a side");
    }
    Ok((w, h))
}

/// Parses a named view or a direction `X,Y,Z`.
fn parse_view(s: &str) -> Result<View> {
    let t = s.trim().to_ascii_lowercase();
    if let Some(v) = View::named(&t) {
        return Ok(v);
    }
    let bad = || format!("--view '{s}' is not one of {} or X,Y,Z", VIEW_NAMES.join(", "));
    let parts: Vec<f64> = t
        .split(',')
        .map(|p| p.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .with_context(bad)?;
    let [x, y, z] = parts[..] else { bail!(bad()) };
    View::from_direction([x, y, z]).with_context(bad)
}

/// A solid read from the command line: the mesh, or the grid it was dexelized into.
enum Loaded {
    Mesh(Mesh),
    Grid(DexelGrid),
}

impl Loaded {
    fn solid(&self) -> Solid<'_> {
        match self {
            Loaded::Mesh(m) => Solid::Mesh(m),
            Loaded::Grid(g) => Solid::Grid(g),
        }
    }

    /// The enclosed volume, if the solid has one (a mesh must be closed and oriented).
    fn volume(&self) -> Option<f64> {
        match self {
            Loaded::Mesh(m) => MeshInfo::of(m).volume,
            Loaded::Grid(g) => Some(GridStats::of(g).volume),
        }
    }

    fn kind(&self) -> &'static str {
        match self {
            Loaded::Mesh(_) => "mesh",
            Loaded::Grid(_) => "grid",
        }
    }
}

/// Reads the solid at `path` (a mesh, a `.dex` file or a scene): a mesh itself, or with a
/// resolution the grid of its z-up dexelization at that spacing (one cell of margin); a grid
/// as it is, with the operations its file records; a scene evaluated into such a grid (it
/// needs the resolution). The one place that turns a file into a solid.
fn load_solid(path: &Path, args: &Args, ui: &Ui) -> Result<(Loaded, Vec<String>)> {
    let solid = match model::load_solid(path, args.scale, &args.voxels, args.inside)? {
        model::Solid::Grid(file) => {
            let history = file.metadata.operations.iter().map(describe_operation).collect();
            return Ok((Loaded::Grid(file.grid), history));
        }
        model::Solid::Mesh(model) if args.resolution.is_none() => {
            model::warn_about_units(ui, path, &model.mesh.bbox(), None, model::Rescale::Option);
            return Ok((Loaded::Mesh(model.mesh), Vec::new()));
        }
        solid => solid,
    };
    let delta = args.resolution.or(solid.default_resolution()).with_context(|| {
        format!("{}: a scene is drawn through dexels: pass --resolution", path.display())
    })?;
    solid.warn_about_units(ui, path, Some([delta; 3]));
    let core = solid.core();
    let frame = Frame::axis_covering(&core.bbox(), Axis::Z, delta, delta)?;
    let sampled = sample_solid(path, core, &frame, args.allow_unbalanced, None, ui)?;
    Ok((Loaded::Grid(sampled.grid), Vec::new()))
}

/// One recorded operation for a caption, e.g. `erode 2 (6 generators)`.
fn describe_operation(op: &dexmorph_io::DexOperation) -> String {
    let n = op.generators.len();
    let plural = if n == 1 { "" } else { "s" };
    format!("{} {} ({n} generator{plural})", op.op, op.radius)
}

/// The file name of a path, for captions.
fn name_of(path: &Path) -> String {
    path.file_name().map_or_else(|| path.display().to_string(), |n| n.to_string_lossy().into())
}

/// The caption lines under each of two compared solids; `history` (the operations the other
/// solid's file records) stands in for a missing `--caption`.
fn captions(
    args: &Args,
    first: &Loaded,
    other: &Loaded,
    other_path: &Path,
    history: &[String],
) -> [Vec<String>; 2] {
    let volume = |v: Option<f64>| {
        v.map_or_else(|| "volume n/a (open mesh)".into(), |v| format!("volume {v:.4}"))
    };
    let (va, vb) = (first.volume(), other.volume());
    let mut a = vec![name_of(&args.model), volume(va)];
    let change = match (va, vb) {
        (Some(a), Some(b)) if a != 0.0 => format!(" ({:+.1}%)", 100.0 * (b - a) / a),
        _ => String::new(),
    };
    let mut b = vec![name_of(other_path), format!("{}{change}", volume(vb))];
    let extra: Vec<String> = match &args.caption {
        Some(c) => vec![c.clone()],
        None => history.to_vec(),
    };
    for line in extra {
        b.push(line);
        a.push(String::new());
    }
    [a, b]
}

pub fn run(args: &Args, ui: &Ui) -> Result<()> {
    let size = parse_size(&args.size)?;
    let base = parse_view(&args.view)?;
    if let Some(r) = args.resolution {
        check_length("resolution", r, true)?;
    }
    if !(1..=8).contains(&args.antialias) {
        bail!("--antialias {} must be 1 to 8", args.antialias);
    }
    let views = match args.turntable {
        Some(0) => bail!("--turntable 0 has no view"),
        Some(n) if n > 64 => bail!("--turntable {n} exceeds 64 views"),
        Some(n) => turntable_views(&base, n),
        None => vec![base],
    };
    let up = match args.up.as_str() {
        "x" => Axis::X,
        "y" => Axis::Y,
        _ => Axis::Z,
    };
    let views: Vec<View> = views.iter().map(|v| v.with_up(up)).collect();
    let panels = views.len() * if args.compare.is_some() { 2 } else { 1 };
    let sheet = panels as u128 * size.0 as u128 * size.1 as u128;
    if sheet > MAX_SHEET_PIXELS {
        bail!(
            "resource limit: {panels} pictures of {}x{} make {sheet} pixels, more than the \
             limit of {MAX_SHEET_PIXELS}",
            size.0,
            size.1
        );
    }
    if args.caption.is_some() && args.compare.is_none() {
        bail!("--caption describes the solid of --compare; give --compare OTHER");
    }
    if args.output.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase).as_deref()
        != Some("png")
    {
        bail!("{}: the output must be a .png file", args.output.display());
    }

    let mut timer = Timer::start();
    let mut solids = Vec::new();
    let mut histories = Vec::new();
    for path in std::iter::once(&args.model).chain(&args.compare) {
        let (solid, history) = load_solid(path, args, ui)?;
        solids.push((path.clone(), solid));
        histories.push(history);
    }
    timer.lap("load");

    let captions = match &solids[..] {
        [(_, first), (path, other)] => Some(captions(args, first, other, path, &histories[1])),
        _ => None,
    };
    let shown: Vec<Solid> = solids.iter().map(|(_, s)| s.solid()).collect();
    let (picture, cam) = picture_of(&shown, &views, size, args.antialias, captions.as_ref(), ui)?;
    timer.lap("render");
    let (w, h) = (picture.width() as u32, picture.height() as u32);
    write_atomically(&args.output, |out| {
        Ok(dexmorph_io::write_png_rgba8(out, w, h, picture.pixels())?)
    })?;
    timer.lap("write");

    let out = json!({
        "output": args.output.display().to_string(),
        "width": w,
        "height": h,
        "views": views.iter().map(|v| v.toward()).collect::<Vec<_>>(),
        "pixel": cam.pixel(),
        "antialias": args.antialias,
        "solids": solids.iter().map(|(p, s)| json!({
            "model": p.display().to_string(),
            "kind": s.kind(),
            "volume": s.volume(),
        })).collect::<Vec<_>>(),
        "coverage": picture.coverage(),
        "seconds": timer.to_json(),
    });
    if args.json {
        ui.print_json(out.as_object().cloned().unwrap_or_default());
    } else {
        println!(
            "{}: {w}x{h} pixels of {:.6} ({} view{}, {} solid{})",
            args.output.display(),
            cam.pixel(),
            views.len(),
            if views.len() == 1 { "" } else { "s" },
            solids.len(),
            if solids.len() == 1 { "" } else { "s" },
        );
    }
    Ok(())
}

/// Columns of a turntable sheet: as square as possible.
/// The picture of `solids`, each seen in every view at one scale: one row per solid, or a
/// near-square sheet for a turntable of one solid; with `captions` (two solids), each row
/// captioned, the rows side by side (one view) or stacked. Also the first camera, for its
/// pixel size.
pub fn picture_of(
    solids: &[Solid],
    views: &[View],
    size: (usize, usize),
    antialias: usize,
    captions: Option<&[Vec<String>; 2]>,
    ui: &Ui,
) -> Result<(Picture, Camera)> {
    let items: Vec<_> =
        solids.iter().flat_map(|s| views.iter().map(move |v| (screen_box(s, v), *v))).collect();
    let cameras = cameras_at_one_scale(&items, size, antialias)?;
    let material = Material::default();
    let mut rows = Vec::new();
    for (k, s) in solids.iter().enumerate() {
        let mut panels = Vec::new();
        for cam in &cameras[k * views.len()..(k + 1) * views.len()] {
            let p = render(s, cam, &material, ui.progress());
            ui.clear();
            panels.push(p?);
        }
        let columns = if solids.len() > 1 { views.len() } else { columns_for(views.len()) };
        rows.push(Picture::sheet(&panels, columns));
    }
    let picture = match (captions, &rows[..]) {
        (Some([ca, cb]), [first, second]) => {
            let all: Vec<String> = ca.iter().chain(cb).cloned().collect();
            let scale = Picture::caption_scale(first.width(), &all);
            let a = first.with_caption(ca, scale);
            let b = second.with_caption(cb, scale);
            Picture::sheet(&[a, b], if views.len() > 1 { 1 } else { 2 })
        }
        _ if rows.len() == 1 => rows.swap_remove(0),
        _ => Picture::sheet(&rows, if views.len() > 1 { 1 } else { rows.len() }),
    };
    Ok((picture, cameras[0]))
}

fn columns_for(n: usize) -> usize {
    (1..=n).find(|c| c * c >= n).unwrap_or(1)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_and_views_parse() {
        assert_eq!(parse_size("640").unwrap(), (640, 640));
        assert_eq!(parse_size("640x480").unwrap(), (640, 480));
        for bad in ["0", "10x0", "x", "1x2x3", "-5", "abc"] {
            assert!(parse_size(bad).is_err(), "{bad}");
        }
        assert!(parse_size("20000").unwrap_err().to_string().contains("resource limit"));
        assert_eq!(parse_view("Top").unwrap(), View::named("top").unwrap());
        assert!(parse_view("1,-1,0.5").is_ok());
        for bad in ["sideways", "0,0,0", "1,2", "nan,1,1"] {
            assert!(parse_view(bad).is_err(), "{bad}");
        }
        assert_eq!((columns_for(1), columns_for(4), columns_for(5), columns_for(8)), (1, 2, 3, 3));
    }
}
