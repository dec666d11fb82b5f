//! `dexmorph demo`: two everyday fabrication jobs on models built into the binary, with every
//! kind of result dexmorph delivers written into one folder.
//!
//! 1. **Hollow** the 20 mm XYZ calibration cube into a 2 mm shell, `M - (M (-) B)` with `B`
//!    a ball approximation of radius 2 mm, cut open to show the wall; slice the shell for a
//!    printer, export it as a mesh, keep it as a `.dex` file.
//! 2. **Close the small gaps** of a slotted block, `(M (+) B) (-) B` with `B` of radius
//!    0.6 mm: slots narrower than 1.2 mm close, the wider one stays open.
//!
//! Pictures compare each part before and after; `summary.json` lists every figure and file.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use dexmorph::fabricate::slice_layers::SliceOptions;
use dexmorph::grid::ray_set_ops::{combine, SetOp};
use dexmorph::mesh::primitives::{cuboid, merge};
use dexmorph::offset::{offset, OffsetOptions, Operation};
use dexmorph::render::camera::View;
use dexmorph::{Axis, DexelGrid, Fit, Frame, GridStats, Mesh, Zonotope};
use dexmorph::{SampleOptions, Solid};
use dexmorph_io::{DexMetadata, DexOperation, LayerFormat};
use serde_json::{json, Map, Value};

use crate::cmd_export::export_grid;
use crate::cmd_render::picture_of;
use crate::model;
use crate::output::{write_atomically, SolidOutput, Timer, Ui};

/// The 20 mm XYZ calibration cube (see `assets/README.md`).
const XYZ_CUBE: &[u8] = include_bytes!("../assets/20mm-xyz-cube.stl");

/// Spacing of every grid of the demo, the printer's pixel and layer height, in mm.
const RESOLUTION: f64 = 0.05;
/// Wall thickness of the shell and radius of the closing, in mm.
const WALL: f64 = 2.0;
const GAP_RADIUS: f64 = 0.6;
/// Widths of the slots of the block, in mm: the first three are narrower than
/// `2 GAP_RADIUS` and close.
const SLOTS: [f64; 4] = [0.3, 0.6, 0.9, 2.0];
/// The largest distance of the exported, decimated shell mesh from the full one, in mm.
const MESH_ERROR: f64 = 0.025;
/// Side of each picture panel, in pixels.
const PANEL: (usize, usize) = (480, 400);

/// A block of five teeth on a base plate, separated by slots of the widths in [`SLOTS`].
fn slotted_block() -> Result<Mesh> {
    let (tooth, depth, base, height) = (4.0, 12.0, 3.0, 9.0);
    let mut parts = Vec::new();
    let mut x = 0.0;
    for k in 0..=SLOTS.len() {
        parts.push(cuboid([x, 0.0, base - 0.5], [x + tooth, depth, base + height]));
        x += tooth + SLOTS.get(k).copied().unwrap_or(0.0);
    }
    parts.push(cuboid([0.0, 0.0, 0.0], [x, depth, base]));
    Ok(Mesh::new(merge(&parts))?)
}

/// The ball approximation of radius `r` the demo offsets with (tolerance `r / 10`).
fn ball(r: f64) -> dexmorph::Result<Zonotope> {
    Zonotope::ball(r, r / 10.0, Fit::Best)
}

/// `ops` on `mesh` at the demo's resolution, z up.
fn offset_mesh(mesh: &Mesh, ops: &[Operation], ui: &Ui) -> Result<DexelGrid> {
    let r = offset(Solid::Mesh(mesh), ops, &ball, &OffsetOptions::new(RESOLUTION), ui.progress());
    ui.clear();
    Ok(r?.grid)
}

/// `mesh` dexelized in the frame of `grid` (a built-in model: closed, never unbalanced).
fn dexelize_like(mesh: &Mesh, grid: &DexelGrid, ui: &Ui) -> Result<DexelGrid> {
    let d = Solid::Mesh(mesh).sample(grid.frame(), &SampleOptions::default(), ui.progress());
    ui.clear();
    Ok(d?.grid)
}

/// `grid` without the solid in front of the plane `y = y0` (the half nearer the front view).
fn cut_open(grid: &DexelGrid, y0: f64, ui: &Ui) -> Result<DexelGrid> {
    let s = GridStats::of(grid);
    let (lo, hi) = (s.bbox.min, s.bbox.max);
    let back = cuboid([lo[0] - 1.0, y0, lo[2] - 1.0], [hi[0] + 1.0, hi[1] + 1.0, hi[2] + 1.0]);
    let back = dexelize_like(&Mesh::new(back)?, grid, ui)?;
    Ok(combine(SetOp::Intersection, grid, &back)?)
}

/// The history a `.dex` file of the demo records; `result` says what the grid is.
fn metadata(source: &str, ops: &[(&str, f64)], result: &str) -> Result<DexMetadata> {
    let mut operations = Vec::new();
    for &(op, radius) in ops {
        let generators = ball(radius)?.generators().to_vec();
        operations.push(DexOperation { op: op.into(), radius, generators });
    }
    let mut parameters = Map::new();
    parameters.insert("resolution".into(), json!(RESOLUTION));
    parameters.insert("shape".into(), json!("ball"));
    parameters.insert("result".into(), json!(result));
    Ok(DexMetadata {
        tool: format!("dexmorph {}", env!("CARGO_PKG_VERSION")),
        source: Some(source.into()),
        units: Some("millimeter".into()),
        scene: None,
        operations,
        parameters,
    })
}

/// Writes a before / after picture of two solids with captions.
fn compare(
    path: &Path,
    [a, b]: [Solid; 2],
    captions: [Vec<String>; 2],
    view: View,
    ui: &Ui,
) -> Result<()> {
    let (picture, _) = picture_of(&[a, b], &[view], PANEL, 3, Some(&captions), ui)?;
    let (w, h) = (picture.width() as u32, picture.height() as u32);
    write_atomically(path, |out| Ok(dexmorph_io::write_png_rgba8(out, w, h, picture.pixels())?))
}

fn volume_line(v: f64, reference: Option<f64>) -> String {
    match reference {
        Some(r) => format!("volume {v:.1} mm3 ({:+.1}%)", 100.0 * (v - r) / r),
        None => format!("volume {v:.1} mm3"),
    }
}

pub fn run(dir: &Path, json_out: bool, ui: &Ui) -> Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let mut timer = Timer::start();
    let file = |name: &str| -> PathBuf { dir.join(name) };
    let mut files: Vec<String> = Vec::new();
    let mut record = |p: &Path| files.push(p.display().to_string());

    // 1. The shell of the XYZ cube.
    let cube = model::from_bytes(XYZ_CUBE, dexmorph_io::Format::Stl)?;
    let core = offset_mesh(&cube, &[Operation::Erode(WALL)], ui)?;
    let solid = dexelize_like(&cube, &core, ui)?;
    let shell = combine(SetOp::Difference, &solid, &core)?;
    timer.lap("shell");
    let (s_solid, s_shell) = (GridStats::of(&solid), GridStats::of(&shell));
    let mid_y = 0.5 * (s_solid.bbox.min[1] + s_solid.bbox.max[1]);
    let view = View::named("iso").expect("iso is a view");
    let picture = file("shell.png");
    compare(
        &picture,
        [Solid::Mesh(&cube), Solid::Grid(&cut_open(&shell, mid_y, ui)?)],
        [
            vec!["20mm-xyz-cube.stl".into(), volume_line(s_solid.volume, None)],
            vec![
                format!("shell {WALL} mm, cut open"),
                volume_line(s_shell.volume, Some(s_solid.volume)),
            ],
        ],
        view,
        ui,
    )?;
    record(&picture);
    let shell_dex = file("shell.dex");
    let meta = metadata("20mm-xyz-cube.stl", &[("erode", WALL)], "source - erosion")?;
    SolidOutput::new(&shell_dex)?.write(&shell, &meta, ui, &mut timer)?;
    record(&shell_dex);
    let slices = file("shell-slices.zip");
    let options = SliceOptions { layer_height: RESOLUTION, pixel: RESOLUTION, antialias: None };
    let (stack, _) = crate::cmd_slice::write_stack(
        &shell,
        &s_shell,
        &options,
        LayerFormat::Png,
        &slices,
        "shell.dex",
        ui,
        &mut timer,
    )?;
    record(&slices);
    // The mesh for a slicer: from the shell at twice the spacing, decimated within
    // [`MESH_ERROR`] (3.5 million triangles at 0.05 mm become about ten thousand).
    let stl = file("shell.stl");
    let coarse = Frame::axis_covering(&s_shell.bbox, Axis::Z, 2.0 * RESOLUTION, 2.0 * RESOLUTION)?;
    let coarse = Solid::Grid(&shell).sample(&coarse, &SampleOptions::default(), ui.progress());
    ui.clear();
    let coarse = coarse?.grid;
    let mesh_report = export_grid(&coarse, &stl, Some(MESH_ERROR), ui.progress(), &mut timer);
    ui.clear();
    let mesh_report = mesh_report?;
    record(&stl);
    timer.lap("shell outputs");

    // 2. The slotted block, closed.
    let block = slotted_block()?;
    let closed = offset_mesh(&block, &[Operation::Close(GAP_RADIUS)], ui)?;
    let before = dexelize_like(&block, &closed, ui)?;
    timer.lap("closing");
    let (s_before, s_closed) = (GridStats::of(&before), GridStats::of(&closed));
    let picture = file("closing.png");
    compare(
        &picture,
        [Solid::Mesh(&block), Solid::Grid(&closed)],
        [
            vec!["slotted block".into(), volume_line(s_before.volume, None)],
            vec![
                format!("closed by {GAP_RADIUS} mm"),
                volume_line(s_closed.volume, Some(s_before.volume)),
            ],
        ],
        view,
        ui,
    )?;
    record(&picture);
    let closed_dex = file("closed.dex");
    let meta = metadata("slotted block", &[("close", GAP_RADIUS)], "closing")?;
    SolidOutput::new(&closed_dex)?.write(&closed, &meta, ui, &mut timer)?;
    record(&closed_dex);
    timer.lap("closing outputs");

    let summary = json!({
        "resolution": RESOLUTION,
        "shell": {
            "model": "20mm-xyz-cube.stl (built in)",
            "wall": WALL,
            "solid_volume": s_solid.volume,
            "core_volume": GridStats::of(&core).volume,
            "shell_volume": s_shell.volume,
            "layers": stack.layers(),
            "mesh": Value::Object(mesh_report),
        },
        "closing": {
            "model": "slotted block (built in)",
            "slots": SLOTS,
            "radius": GAP_RADIUS,
            "volume_before": s_before.volume,
            "volume_after": s_closed.volume,
        },
        "files": files,
        "seconds": timer.to_json(),
    });
    let summary_path = file("summary.json");
    write_atomically(&summary_path, |w| {
        serde_json::to_writer_pretty(&mut *w, &summary)?;
        Ok(writeln!(w)?)
    })?;
    if json_out {
        println!("{summary}");
    } else {
        println!(
            "demo: the 20 mm XYZ cube hollowed into a {WALL} mm shell ({:.1} of {:.1} mm3 kept), \
             a slotted block closed by {GAP_RADIUS} mm ({:+.1} mm3), at {RESOLUTION} mm",
            s_shell.volume,
            s_solid.volume,
            s_closed.volume - s_before.volume
        );
        println!(
            "  wrote {} files and {} into {}",
            files.len(),
            summary_path.display(),
            dir.display()
        );
    }
    Ok(())
}
