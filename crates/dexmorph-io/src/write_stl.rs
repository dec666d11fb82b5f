//! Binary STL: an 80-byte header, a triangle count, and per triangle a unit normal, three
//! corners (little-endian `f32`) and a zero attribute word.

use std::io::Write;

use dexmorph::MeshBuffer;

use crate::write_mesh::{checked, corners_f32, write_error};
use crate::IoError;

/// The header: any text not starting with `solid`, which would make readers take the file
/// for ASCII.
const HEADER: &[u8; 80] =
    b"binary STL from dexmorph                                                        ";

/// Writes `mesh` as a binary STL (coordinates rounded to `f32`, normals from the corners).
pub fn write_stl(mut w: impl Write, mesh: &MeshBuffer) -> Result<(), IoError> {
    checked(mesh, "STL", u32::MAX as usize)?;
    let err = |e| write_error("STL", e);
    w.write_all(HEADER).map_err(err)?;
    w.write_all(&(mesh.triangles.len() as u32).to_le_bytes()).map_err(err)?;
    let mut record = [0u8; 50];
    for t in &mesh.triangles {
        let c = corners_f32(mesh, t);
        let n = unit_normal(mesh, t);
        for (k, x) in n.iter().chain(c.iter().flatten()).enumerate() {
            record[4 * k..4 * k + 4].copy_from_slice(&x.to_le_bytes());
        }
        w.write_all(&record).map_err(err)?;
    }
    Ok(())
}

/// The unit normal of a triangle (right-handed), computed in `f64`; zero when degenerate.
fn unit_normal(mesh: &MeshBuffer, t: &[u32; 3]) -> [f32; 3] {
    let [a, b, c] = t.map(|v| mesh.vertices[v as usize]);
    let (e, f) = ([0, 1, 2].map(|k| b[k] - a[k]), [0, 1, 2].map(|k| c[k] - a[k]));
    let n = [e[1] * f[2] - e[2] * f[1], e[2] * f[0] - e[0] * f[2], e[0] * f[1] - e[1] * f[0]];
    let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
    if len > 0.0 {
        n.map(|x| (x / len) as f32)
    } else {
        [0.0; 3]
    }
}
