//! `dexmorph info`: what a mesh file or a `.dex` file holds.

use std::path::Path;

use anyhow::Result;
use dexmorph::{GridStats, MeshInfo};
use dexmorph_io::DexFile;
use serde_json::{json, Value};

use crate::cmd_dexelize::stats_json;
use crate::model::{self, Model, Solid};
use crate::output::Timer;

pub fn run(path: &Path, json: bool) -> Result<()> {
    let mut timer = Timer::start();
    let solid = model::load_solid(path)?;
    timer.lap("load");
    match solid {
        Solid::Mesh(model) => describe_mesh(path, &model, timer, json),
        Solid::Grid(file) => describe_grid(path, &file, timer, json),
    }
    Ok(())
}

/// The grid's frame, stats and metadata: the stats keys (none of its rays was dropped here),
/// `format`, `version` and `metadata` as stored.
fn describe_grid(path: &Path, file: &DexFile, mut timer: Timer, json: bool) {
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
        println!("{}", Value::Object(out));
        return;
    }
    let f = grid.frame();
    println!("{}: dexel grid (.dex version {})", path.display(), dexmorph_io::DEX_VERSION);
    println!(
        "  frame       {} x {} rays at {} along {:?}",
        f.nu(),
        f.nw(),
        f.delta(),
        f.direction()
    );
    println!("  origin      {:?}, u {:?}, w {:?}", f.origin(), f.u(), f.w());
    println!("  domain      {:?}", grid.domain());
    println!("  intervals   {}  fragments {}", s.intervals, s.fragments);
    println!("  volume      {:.6}", s.volume);
    if !s.bbox.is_empty() {
        let [lo, hi] = s.bbox.to_array();
        println!(
            "  bbox        [{:.6}, {:.6}, {:.6}] .. [{:.6}, {:.6}, {:.6}]",
            lo[0], lo[1], lo[2], hi[0], hi[1], hi[2]
        );
    }
    let source = meta.source.as_deref().unwrap_or("-");
    match &meta.units {
        Some(units) => println!("  source      {source} (lengths in {units})"),
        None => println!("  source      {source}"),
    }
    for op in &meta.operations {
        println!("  operation   {} {} ({} generators)", op.op, op.radius, op.generators.len());
    }
    if !meta.parameters.is_empty() {
        println!("  parameters  {}", Value::Object(meta.parameters.clone()));
    }
    println!("  written by  {}", if meta.tool.is_empty() { "-" } else { &meta.tool });
}

fn describe_mesh(path: &Path, model: &Model, mut timer: Timer, json: bool) {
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
            "seconds": timer.to_json(),
        });
        println!("{v}");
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
        println!(
            "  bbox        [{:.6}, {:.6}, {:.6}] .. [{:.6}, {:.6}, {:.6}]",
            lo[0], lo[1], lo[2], hi[0], hi[1], hi[2]
        );
        println!(
            "  closed      {} ({} boundary, {} non-manifold edges)",
            yes(info.closed),
            info.boundary_edges,
            info.non_manifold_edges
        );
        println!(
            "  oriented    {} ({} misoriented edges)",
            yes(info.oriented),
            info.misoriented_edges
        );
        match info.volume {
            Some(v) => println!("  volume      {v:.6}"),
            None => println!("  volume      - (not a closed, oriented surface)"),
        }
    }
}

fn yes(b: bool) -> &'static str {
    if b {
        "yes"
    } else {
        "no"
    }
}
