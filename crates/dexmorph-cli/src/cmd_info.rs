//! `dexmorph info`: what a mesh file, a `.dex` file, a voxel file or a scene file holds.

use std::path::Path;

use anyhow::Result;
use dexmorph::{GridStats, InsideReport, InsideRule, MeshInfo, VoxelMode, Voxels};
use dexmorph_io::{DexFile, ParsedScene};
use serde_json::{json, Value};

use crate::cmd_dexelize::stats_json;
use crate::model::{self, Contents, InsideArgs, LoadedMeta, Model, Scale, Solid, VoxelArgs};
use crate::output::{fixed, fixed3, unsigned_zero, Timer, Ui};

pub fn run(
    path: &Path,
    json: bool,
    scale: Scale,
    voxels: &VoxelArgs,
    inside: InsideArgs,
    ui: &Ui,
) -> Result<()> {
    let mut timer = Timer::start();
    // A mesh is described as the file has it (or as --inside leaves it), with what the rule
    // asked for (auto by default) would do to it.
    let asked = inside.inside.unwrap_or_default();
    let read_as = InsideArgs { default: Some(InsideRule::Strict), ..inside };
    let contents = model::read(path, scale, voxels, read_as)?;
    timer.lap("load");
    match contents {
        Contents::Solid(Solid::Mesh(model)) => {
            model::warn_about_units(ui, path, &model.mesh.bbox(), None, model::Rescale::Option);
            let (_, rule) = model.mesh.clone().with_inside_rule(asked, None)?;
            describe_mesh(path, &model, &rule, timer, json, ui);
        }
        Contents::Solid(Solid::Grid(file)) => describe_grid(path, &file, timer, json, ui),
        Contents::Solid(Solid::Scene(parsed)) => describe_scene(path, &parsed, timer, json, ui),
        Contents::Solid(Solid::Voxels(voxels)) => {
            model::warn_about_units(ui, path, &voxels.bbox(), None, model::Rescale::Option);
            describe_voxels(path, &voxels, timer, json, ui);
        }
        Contents::NoTriangles(loaded) => describe_empty(path, &loaded, timer, json, ui),
    }
    Ok(())
}

/// A mesh file without triangles: its format, and that it holds none.
fn describe_empty(path: &Path, loaded: &LoadedMeta, timer: Timer, json: bool, ui: &Ui) {
    if json {
        let v = json!({
            "model": path.display().to_string(),
            "format": loaded.format,
            "unit": loaded.unit,
            "objects": loaded.objects,
            "triangles": 0,
            "vertices": 0,
            "bbox": Value::Null,
            "closed": Value::Null,
            "oriented": Value::Null,
            "volume": Value::Null,
            "seconds": timer.to_json(),
        });
        ui.print_json(v.as_object().cloned().unwrap_or_default());
    } else {
        println!("{}: {} mesh", path.display(), loaded.format);
        println!("  triangles   0 (the file holds no triangles: there is no solid to offset)");
    }
}

/// A voxel file: its dimensions, voxel sides, affine map (index to world, of the voxel
/// centres), how it is a solid, the voxels inside and its bounding box.
fn describe_voxels(path: &Path, voxels: &Voxels, timer: Timer, json: bool, ui: &Ui) {
    let dims = voxels.dims();
    let spacing = model::voxel_spacing(voxels);
    let affine = voxels.index_to_world().rows();
    let mode = match voxels.mode() {
        VoxelMode::Cubes => "cubes",
        VoxelMode::Levelset => "levelset",
    };
    let inside = voxels.inside_voxels();
    let bbox = voxels.bbox();
    if json {
        let v = json!({
            "model": path.display().to_string(),
            "format": "voxels",
            "dims": dims,
            "spacing": spacing,
            "affine": affine,
            "mode": mode,
            "inside_voxels": inside,
            "bbox": if bbox.is_empty() { Value::Null } else { json!(bbox.to_array()) },
            "seconds": timer.to_json(),
        });
        ui.print_json(v.as_object().cloned().unwrap_or_default());
        return;
    }
    println!("{}: voxels ({mode})", path.display());
    println!("  dims        {} x {} x {}", dims[0], dims[1], dims[2]);
    println!("  spacing     {}", fixed3(spacing, 6));
    for (k, row) in affine.iter().take(3).enumerate() {
        let label = if k == 0 { "affine" } else { "" };
        println!("  {label:<11} {}", row.map(|c| fixed(c, 6)).join(" "));
    }
    let total = dims.iter().map(|&d| d as u64).product::<u64>();
    println!("  inside      {inside} of {total} voxels");
    if bbox.is_empty() {
        println!("  bbox        - (no voxel inside)");
    } else {
        let [lo, hi] = bbox.to_array();
        println!("  bbox        {} .. {}", fixed3(lo, 6), fixed3(hi, 6));
    }
}

/// How much of a grid's scene the human text shows.
const SCENE_SHOWN: usize = 200;

/// A scene: its distinct nodes, its leaves (meshes and grids, each file once) and the
/// bounding box of its solid (`null` when the scene is empty by its boxes alone, an
/// intersection of disjoint parts).
fn describe_scene(path: &Path, parsed: &ParsedScene, timer: Timer, json: bool, ui: &Ui) {
    let bbox = parsed.scene.bbox(parsed.root);
    let (nodes, leaves) = (parsed.scene.len(), parsed.scene.leaves());
    if json {
        let v = json!({
            "model": path.display().to_string(),
            "format": "scene",
            "nodes": nodes,
            "leaves": leaves,
            "bbox": if bbox.is_empty() { Value::Null } else { json!(bbox.to_array()) },
            "seconds": timer.to_json(),
        });
        ui.print_json(v.as_object().cloned().unwrap_or_default());
        return;
    }
    println!("{}: scene", path.display());
    let plural = if leaves == 1 { "leaf" } else { "leaves" };
    println!("  nodes       {nodes} ({leaves} {plural}: files and implicit solids)");
    if bbox.is_empty() {
        println!("  bbox        - (empty: its parts' boxes do not meet)");
    } else {
        let [lo, hi] = bbox.to_array();
        println!("  bbox        {} .. {}", fixed3(lo, 6), fixed3(hi, 6));
    }
}

/// The grid's frame, stats and metadata: the stats keys (none of its rays was dropped here),
/// `format`, `version` and `metadata` as stored.
fn describe_grid(path: &Path, file: &DexFile, mut timer: Timer, json: bool, ui: &Ui) {
    let grid = &file.grid;
    let s = GridStats::of(grid);
    timer.lap("analyse");
    let meta = &file.metadata;
    if json {
        let mut out = stats_json(grid, &s, 0);
        out.insert("model".into(), json!(path.display().to_string()));
        out.insert("format".into(), json!("dex"));
        out.insert("version".into(), json!(dexmorph_io::DEX_VERSION));
        out.insert("metadata".into(), meta.to_json().unwrap_or(Value::Null));
        out.insert("seconds".into(), timer.to_json());
        ui.print_json(out);
        return;
    }
    let f = grid.frame();
    println!("{}: dexel grid (.dex version {})", path.display(), dexmorph_io::DEX_VERSION);
    println!(
        "  frame       {} x {} rays at {} along {:?}",
        f.nu(),
        f.nw(),
        f.delta(),
        f.direction().map(unsigned_zero)
    );
    println!(
        "  origin      {:?}, u {:?}, w {:?}",
        f.origin().map(unsigned_zero),
        f.u().map(unsigned_zero),
        f.w().map(unsigned_zero)
    );
    println!("  domain      {:?}", grid.domain());
    println!("  intervals   {}  fragments {}", s.intervals, s.fragments);
    println!("  volume      {}", fixed(s.volume, 6));
    if !s.bbox.is_empty() {
        let [lo, hi] = s.bbox.to_array();
        println!("  bbox        {} .. {}", fixed3(lo, 6), fixed3(hi, 6));
    }
    let source = meta.source.as_deref().unwrap_or("-");
    match &meta.units {
        Some(units) => println!("  source      {source} (lengths in {units})"),
        None => println!("  source      {source}"),
    }
    if let Some(scene) = &meta.scene {
        let shown: String = scene.chars().take(SCENE_SHOWN).collect();
        match scene.chars().count() {
            n if n > SCENE_SHOWN => println!("  scene       {shown}... ({n} characters)"),
            _ => println!("  scene       {scene}"),
        }
    }
    for op in &meta.operations {
        println!("  operation   {} {} ({} generators)", op.op, op.radius, op.generators.len());
    }
    if !meta.parameters.is_empty() {
        println!("  parameters  {}", Value::Object(meta.parameters.clone()));
    }
    println!("  written by  {}", if meta.tool.is_empty() { "-" } else { &meta.tool });
}

fn describe_mesh(
    path: &Path,
    model: &Model,
    rule: &InsideReport,
    mut timer: Timer,
    json: bool,
    ui: &Ui,
) {
    let info = MeshInfo::of(&model.mesh);
    timer.lap("analyse");
    if json {
        let v = json!({
            "model": path.display().to_string(),
            "format": model.loaded.format,
            "unit": model.loaded.unit,
            "objects": model.loaded.objects,
            "triangles": info.triangles,
            "vertices": info.vertices,
            "input_vertices": model.mesh.input_vertices(),
            "dropped_triangles": info.dropped_triangles,
            "bbox": info.bbox.to_array(),
            "closed": info.closed,
            "oriented": info.oriented,
            "boundary_edges": info.boundary_edges,
            "non_manifold_edges": info.non_manifold_edges,
            "misoriented_edges": info.misoriented_edges,
            "volume": info.volume,
            "inside": rule,
            "seconds": timer.to_json(),
        });
        ui.print_json(v.as_object().cloned().unwrap_or_default());
    } else {
        let [lo, hi] = info.bbox.to_array();
        println!("{}: {} mesh", path.display(), model.loaded.format);
        if let Some(unit) = &model.loaded.unit {
            println!("  unit        {unit} (converted to millimetres)");
        }
        println!(
            "  triangles   {} ({} degenerate dropped)",
            info.triangles, info.dropped_triangles
        );
        println!("  vertices    {} welded from {}", info.vertices, model.mesh.input_vertices());
        println!("  bbox        {} .. {}", fixed3(lo, 6), fixed3(hi, 6));
        println!(
            "  closed      {} ({} boundary, {} non-manifold edges)",
            yes(info.closed),
            info.boundary_edges,
            info.non_manifold_edges
        );
        println!("  oriented    {}", orientation(&info));
        match info.volume {
            Some(v) => println!("  volume      {}", fixed(v, 6)),
            None => println!("  volume      - (not a closed, oriented surface)"),
        }
        println!("  inside      {}", describe_rule(rule));
    }
}

/// What the inside rule does to a mesh, in a line: the rule that runs and the repair.
fn describe_rule(r: &InsideReport) -> String {
    let repair = &r.repair;
    let mut done = Vec::new();
    for (n, what) in [
        (repair.triangles_flipped, "triangles flipped"),
        (repair.components_flipped, "shells turned outward"),
        (repair.duplicated_shells, "duplicated shells removed"),
    ] {
        if n > 0 {
            done.push(format!("{n} {what}"));
        }
    }
    let open = if repair.boundary_loops > 0 {
        format!(", {} boundary loops capped", repair.boundary_loops)
    } else {
        String::new()
    };
    let repaired = if done.is_empty() {
        String::new()
    } else {
        format!(" after repair ({})", done.join(", "))
    };
    format!("{} runs the {} rule{repaired}{open}", r.asked, r.ran)
}

/// Whether the mesh is consistently oriented and, when not, why: the edges two triangles use
/// in the same direction, or the edges that leave it open (orientation needs a closed surface).
fn orientation(info: &MeshInfo) -> String {
    if info.oriented {
        return "yes".into();
    }
    let mut reasons = Vec::new();
    if info.misoriented_edges > 0 {
        reasons.push(format!("{} edges used twice in the same direction", info.misoriented_edges));
    }
    if info.boundary_edges > 0 {
        reasons.push(format!("{} edges used by one triangle only", info.boundary_edges));
    }
    if info.non_manifold_edges > 0 {
        reasons.push(format!("{} edges used by more than two triangles", info.non_manifold_edges));
    }
    format!("no ({})", reasons.join(", "))
}

fn yes(b: bool) -> &'static str {
    if b {
        "yes"
    } else {
        "no"
    }
}
