//! Binary little-endian PLY: `double` vertex coordinates and faces as `uchar`-counted lists
//! of `int` indices.

use std::io::Write;

use dexmorph::MeshBuffer;

use crate::write_mesh::{checked, write_error};
use crate::IoError;

/// Writes `mesh` as binary little-endian PLY; coordinates read back bit for bit.
pub fn write_ply(mut w: impl Write, mesh: &MeshBuffer) -> Result<(), IoError> {
    checked(mesh, "PLY", i32::MAX as usize)?;
    let err = |e| write_error("PLY", e);
    write!(
        w,
        "ply\nformat binary_little_endian 1.0\ncomment dexmorph\nelement vertex {}\n\
         property double x\nproperty double y\nproperty double z\nelement face {}\n\
         property list uchar int vertex_indices\nend_header\n",
        mesh.vertices.len(),
        mesh.triangles.len()
    )
    .map_err(err)?;
    let mut vertex = [0u8; 24];
    for p in &mesh.vertices {
        for k in 0..3 {
            vertex[8 * k..8 * k + 8].copy_from_slice(&p[k].to_le_bytes());
        }
        w.write_all(&vertex).map_err(err)?;
    }
    let mut face = [3u8; 13];
    for t in &mesh.triangles {
        for k in 0..3 {
            face[1 + 4 * k..5 + 4 * k].copy_from_slice(&(t[k] as i32).to_le_bytes());
        }
        w.write_all(&face).map_err(err)?;
    }
    Ok(())
}
