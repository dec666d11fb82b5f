//! `dexmorph demo`: the main job on the built-in model, results into a folder.

use std::path::Path;

use anyhow::{Context, Result};
use dexmorph::{Frame, GridStats, MeshInfo};
use serde_json::{json, Value};

use crate::cmd_dexelize::{dexelize_model, stats_json, SegmentOp};
use crate::model;
use crate::output::{write_atomically, Timer, Ui};

/// The 20 mm XYZ calibration cube (see `assets/README.md`).
const XYZ_CUBE: &[u8] = include_bytes!("../assets/20mm-xyz-cube.stl");

pub fn run(dir: &Path, json_out: bool, ui: &Ui) -> Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let mut timer = Timer::start();
    let name = Path::new("20mm-xyz-cube.stl");
    let mesh = model::from_bytes(XYZ_CUBE, dexmorph_io::Format::Stl)?;
    let info = MeshInfo::of(&mesh);
    timer.lap("load");

    let resolution = 0.05;
    let frame = Frame::axis_covering(&mesh.bbox(), dexmorph::Axis::Z, resolution, 1.0)?;
    let d = dexelize_model(name, &mesh, &frame, false, ui.progress());
    ui.clear();
    let d = d?;
    timer.lap("dexelize");
    crate::cmd_dexelize::warn_about(name, &d);

    let ops = [SegmentOp::Dilate(0.5), SegmentOp::Erode(1.0)];
    let mut steps = vec![("dexelized", d.grid.clone())];
    let mut grid = d.grid;
    for op in ops {
        grid = op.apply(&grid)?;
        steps.push((
            if matches!(op, SegmentOp::Dilate(_)) { "dilated" } else { "eroded" },
            grid.clone(),
        ));
    }
    timer.lap("morphology");

    let mut files = Vec::new();
    for (label, g) in &steps {
        let path = dir.join(format!("depth-{label}.png"));
        crate::cmd_dexelize::write_depth_map(&path, g)?;
        files.push(path.display().to_string());
    }
    timer.lap("write");

    let stats: Vec<GridStats> = steps.iter().map(|(_, g)| GridStats::of(g)).collect();
    let last = stats.last().expect("the demo has steps");
    let mut summary = stats_json(&grid, last, d.unbalanced_rays);
    summary.insert("model".into(), json!("20mm-xyz-cube.stl (built in)"));
    summary.insert("mesh_volume".into(), json!(info.volume));
    summary.insert(
        "steps".into(),
        Value::Array(
            steps
                .iter()
                .zip(&stats)
                .map(|((label, _), s)| {
                    json!({"step": label, "intervals": s.intervals, "fragments": s.fragments, "volume": s.volume})
                })
                .collect(),
        ),
    );
    summary.insert("operations".into(), Value::Array(ops.iter().map(|o| o.to_json()).collect()));
    summary.insert("files".into(), json!(files));
    summary.insert("seconds".into(), timer.to_json());
    let summary = Value::Object(summary);
    let stats_path = dir.join("stats.json");
    write_atomically(&stats_path, |w| {
        serde_json::to_writer_pretty(&mut *w, &summary)?;
        Ok(writeln!(w)?)
    })?;
    if json_out {
        println!("{summary}");
    } else {
        println!("demo: 20 mm XYZ cube dexelized at {resolution} mm along z");
        for ((label, _), s) in steps.iter().zip(&stats) {
            println!("  {label:<10} {:>9} intervals  volume {:>10.3} mm^3", s.intervals, s.volume);
        }
        println!(
            "  wrote {} and {} depth maps into {}",
            stats_path.display(),
            files.len(),
            dir.display()
        );
    }
    Ok(())
}
