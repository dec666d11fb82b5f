//! Wavefront OBJ: `v x y z` lines (shortest decimal that reads back to the same `f64`) and
//! `f a b c` lines with 1-based indices.

use std::io::Write;

use dexmorph::MeshBuffer;

use crate::write_mesh::{checked, write_error};
use crate::IoError;

/// Writes `mesh` as OBJ; coordinates read back bit for bit.
pub fn write_obj(mut w: impl Write, mesh: &MeshBuffer) -> Result<(), IoError> {
    checked(mesh, "OBJ", u32::MAX as usize)?;
    let err = |e| write_error("OBJ", e);
    writeln!(w, "# dexmorph: {} vertices, {} triangles", mesh.vertices.len(), mesh.triangles.len())
        .map_err(err)?;
    for p in &mesh.vertices {
        writeln!(w, "v {:?} {:?} {:?}", p[0], p[1], p[2]).map_err(err)?;
    }
    for t in &mesh.triangles {
        writeln!(w, "f {} {} {}", t[0] + 1, t[1] + 1, t[2] + 1).map_err(err)?;
    }
    Ok(())
}
