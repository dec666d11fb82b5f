//! Writing a triangle mesh in the format a path names: the checks and helpers the four
//! writers share.

use std::io::{Cursor, Write};
use std::path::Path;

use dexmorph::MeshBuffer;

use crate::{write_3mf, write_obj, write_ply, write_stl, Format, IoError};

/// Writes `mesh` to `w` in `format`. A 3MF package is assembled in memory (a zip needs to
/// seek back to its entries' headers) and then written out.
pub fn write_mesh(w: &mut dyn Write, format: Format, mesh: &MeshBuffer) -> Result<(), IoError> {
    match format {
        Format::Stl => write_stl(w, mesh),
        Format::Obj => write_obj(w, mesh),
        Format::Ply => write_ply(w, mesh),
        Format::ThreeMf => {
            let mut package = Cursor::new(Vec::new());
            write_3mf(&mut package, mesh)?;
            w.write_all(package.get_ref()).map_err(|e| write_error("3MF", e))
        }
    }
}

/// The format to write `path` in, by its extension (see [`Format::from_path`]).
pub fn output_format(path: &Path) -> Result<Format, IoError> {
    Format::from_path(path).ok_or_else(|| {
        IoError::UnknownFormat(
            path.extension().map(|e| e.to_string_lossy().into_owned()).unwrap_or_default(),
        )
    })
}

/// Fails unless every coordinate is finite, every index is in range and the indices fit
/// the format (`max_index` and below).
pub(crate) fn checked(mesh: &MeshBuffer, format: &str, max_index: usize) -> Result<(), IoError> {
    if mesh.vertices.len() > max_index.saturating_add(1)
        || u32::try_from(mesh.triangles.len()).is_err()
    {
        return Err(IoError::MeshSize(format!(
            "{format}: {} vertices and {} triangles exceed what the format can index",
            mesh.vertices.len(),
            mesh.triangles.len()
        )));
    }
    if let Some(i) = mesh.vertices.iter().position(|p| p.iter().any(|c| !c.is_finite())) {
        return Err(IoError::MeshSize(format!("{format}: vertex {i} is not finite")));
    }
    let n = mesh.vertices.len();
    if let Some(t) = mesh.triangles.iter().position(|t| t.iter().any(|&v| v as usize >= n)) {
        return Err(IoError::MeshSize(format!(
            "{format}: triangle {t} has a vertex index out of the {n} vertices"
        )));
    }
    Ok(())
}

/// The corners of triangle `t`, rounded to `f32`.
pub(crate) fn corners_f32(mesh: &MeshBuffer, t: &[u32; 3]) -> [[f32; 3]; 3] {
    t.map(|v| mesh.vertices[v as usize].map(|c| c as f32))
}

/// An output error of a mesh writer.
pub(crate) fn write_error(format: &'static str, source: std::io::Error) -> IoError {
    IoError::WriteMesh { format, source }
}

#[cfg(test)]
mod tests {
    use dexmorph::mesh::primitives::{icosphere, torus};

    use super::*;
    use crate::read_mesh;

    /// A mesh with coordinates that are not exact in `f32` and far from the origin.
    fn sample() -> MeshBuffer {
        let mut m = icosphere([100.123_456_789, -3.3, 0.1], 2.5, 2);
        let t = torus([0.0, 0.0, 7.0], 3.0, 1.0, 12, 8);
        let base = m.vertices.len() as u32;
        m.vertices.extend(t.vertices);
        m.triangles.extend(t.triangles.iter().map(|x| x.map(|v| v + base)));
        m
    }

    fn written(format: Format, mesh: &MeshBuffer) -> Vec<u8> {
        let mut bytes = Vec::new();
        write_mesh(&mut bytes, format, mesh).unwrap();
        bytes
    }

    #[test]
    fn obj_and_ply_read_back_bit_for_bit() {
        let mesh = sample();
        for format in [Format::Obj, Format::Ply] {
            let back = read_mesh(&written(format, &mesh), format).unwrap();
            assert_eq!(back.buffer, mesh, "{format:?}");
        }
    }

    #[test]
    fn stl_and_3mf_read_back_at_f32_precision() {
        let mesh = sample();
        let f32s = |m: &MeshBuffer| -> Vec<[f32; 3]> {
            m.vertices.iter().map(|p| p.map(|c| c as f32)).collect()
        };
        let back = read_mesh(&written(Format::ThreeMf, &mesh), Format::ThreeMf).unwrap();
        assert_eq!(back.unit.as_deref(), Some("millimeter"));
        assert!(f32s(&back.buffer) == f32s(&mesh) && back.buffer.triangles == mesh.triangles);
        // An STL is a triangle soup: compare each triangle's corners.
        let back = read_mesh(&written(Format::Stl, &mesh), Format::Stl).unwrap().buffer;
        assert_eq!(back.triangles.len(), mesh.triangles.len());
        let (ours, theirs) = (f32s(&mesh), f32s(&back));
        for t in 0..mesh.triangles.len() {
            let a = mesh.triangles[t].map(|v| ours[v as usize]);
            let b = back.triangles[t].map(|v| theirs[v as usize]);
            assert!(a == b, "triangle {t}: {a:?} vs {b:?}");
        }
    }

    #[test]
    fn stl_records_carry_unit_normals() {
        let mesh = sample();
        let bytes = written(Format::Stl, &mesh);
        assert_eq!(bytes.len(), 84 + 50 * mesh.triangles.len());
        assert!(!bytes.starts_with(b"solid"));
        let f = |o: usize| f32::from_le_bytes(bytes[o..o + 4].try_into().unwrap());
        for t in 0..mesh.triangles.len() {
            let o = 84 + 50 * t;
            let n = [f(o), f(o + 4), f(o + 8)];
            let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
            assert!((len - 1.0).abs() < 1e-5, "{n:?}");
        }
    }

    #[test]
    fn the_3mf_package_has_the_core_parts() {
        let bytes = written(Format::ThreeMf, &sample());
        let mut zip = zip::ZipArchive::new(Cursor::new(bytes)).unwrap();
        let mut names: Vec<String> = zip.file_names().map(|n| n.unwrap().into_owned()).collect();
        names.sort();
        assert_eq!(names, ["3D/3dmodel.model", "[Content_Types].xml", "_rels/.rels"]);
        let mut model = String::new();
        std::io::Read::read_to_string(&mut zip.by_name("3D/3dmodel.model").unwrap(), &mut model)
            .unwrap();
        assert!(model.contains(r#"<model unit="millimeter""#), "{}", &model[..200]);
        assert!(model.contains(r#"<item objectid="1"/>"#));
    }

    #[test]
    fn bad_meshes_and_names_are_refused() {
        let mut bad = sample();
        bad.triangles[3][1] = bad.vertices.len() as u32;
        let mut nan = sample();
        nan.vertices[5][2] = f64::NAN;
        for format in [Format::Stl, Format::Obj, Format::Ply, Format::ThreeMf] {
            let e = write_mesh(&mut Vec::new(), format, &bad).unwrap_err().to_string();
            assert!(e.contains("triangle 3 has a vertex index out of"), "{e}");
            let e = write_mesh(&mut Vec::new(), format, &nan).unwrap_err().to_string();
            assert!(e.contains("vertex 5 is not finite"), "{e}");
        }
        assert_eq!(output_format(Path::new("out.PLY")).unwrap(), Format::Ply);
        let e = output_format(Path::new("out.dex")).unwrap_err().to_string();
        assert_eq!(e, "unknown mesh format '.dex' (expected .stl, .obj, .ply or .3mf)");
    }

    #[test]
    fn a_failing_output_is_an_error_naming_the_format() {
        struct Full;
        impl Write for Full {
            fn write(&mut self, _: &[u8]) -> std::io::Result<usize> {
                Err(std::io::Error::other("disk full"))
            }
            fn flush(&mut self) -> std::io::Result<()> {
                Ok(())
            }
        }
        for (format, name) in [(Format::Stl, "STL"), (Format::Obj, "OBJ"), (Format::ThreeMf, "3MF")]
        {
            let e = write_mesh(&mut Full, format, &sample()).unwrap_err().to_string();
            assert_eq!(e, format!("cannot write {name}: disk full"));
        }
    }
}
