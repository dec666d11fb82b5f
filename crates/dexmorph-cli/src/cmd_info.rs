//! `dexmorph info`: what a mesh file holds.

use std::path::Path;

use anyhow::Result;
use dexmorph::MeshInfo;
use serde_json::json;

use crate::model;
use crate::output::Timer;

pub fn run(path: &Path, json: bool) -> Result<()> {
    let mut timer = Timer::start();
    let model = model::load(path)?;
    timer.lap("load");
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
    Ok(())
}

fn yes(b: bool) -> &'static str {
    if b {
        "yes"
    } else {
        "no"
    }
}
