//! 3MF (3D Manufacturing Format core specification 1.3): a zip package holding the content
//! types, the package relationship to the model part, and the model part `3D/3dmodel.model`
//! with one object of type `model` (its mesh) and one build item, in millimetres.

use std::io::{Seek, Write};

use dexmorph::MeshBuffer;
use zip::write::SimpleFileOptions;
use zip::{CompressionMethod, ZipWriter};

use crate::write_mesh::{checked, write_error};
use crate::IoError;

const CONTENT_TYPES: &str = r#"<?xml version="1.0" encoding="UTF-8"?>
<Types xmlns="http://schemas.openxmlformats.org/package/2006/content-types">
 <Default Extension="rels" ContentType="application/vnd.openxmlformats-package.relationships+xml"/>
 <Default Extension="model" ContentType="application/vnd.ms-package.3dmanufacturing-3dmodel+xml"/>
</Types>
"#;

const RELATIONSHIPS: &str = r#"<?xml version="1.0" encoding="UTF-8"?>
<Relationships xmlns="http://schemas.openxmlformats.org/package/2006/relationships">
 <Relationship Target="/3D/3dmodel.model" Id="rel0" Type="http://schemas.microsoft.com/3dmanufacturing/2013/01/3dmodel"/>
</Relationships>
"#;

/// Writes `mesh` (in millimetres) as a 3MF package; coordinates are rounded to `f32` and
/// written as the shortest decimals that read back to those `f32`.
pub fn write_3mf(w: impl Write + Seek, mesh: &MeshBuffer) -> Result<(), IoError> {
    checked(mesh, "3MF", u32::MAX as usize)?;
    let err = |e: zip::result::ZipError| write_error("3MF", e.into());
    let io = |e| write_error("3MF", e);
    let mut zip = ZipWriter::new(w);
    // The fastest deflate level: the model part is large and repetitive, so level 1 already
    // compresses it about fivefold.
    let options = SimpleFileOptions::default()
        .compression_method(CompressionMethod::Deflated)
        .compression_level(Some(1));
    // Zip64 once the model part may pass 4 GiB (about 60 bytes per vertex and per triangle).
    let large = (mesh.vertices.len() + mesh.triangles.len()) as u64 * 64 > u64::from(u32::MAX);
    zip.start_file("[Content_Types].xml", options).map_err(err)?;
    zip.write_all(CONTENT_TYPES.as_bytes()).map_err(io)?;
    zip.start_file("_rels/.rels", options).map_err(err)?;
    zip.write_all(RELATIONSHIPS.as_bytes()).map_err(io)?;
    zip.start_file("3D/3dmodel.model", options.large_file(large)).map_err(err)?;
    {
        let mut out = std::io::BufWriter::with_capacity(1 << 16, &mut zip);
        write_model(&mut out, mesh).map_err(io)?;
        out.flush().map_err(io)?;
    }
    zip.finish().map_err(err)?;
    Ok(())
}

fn write_model(w: &mut impl Write, mesh: &MeshBuffer) -> std::io::Result<()> {
    w.write_all(
        b"<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n\
          <model unit=\"millimeter\" xml:lang=\"en-US\" \
          xmlns=\"http://schemas.microsoft.com/3dmanufacturing/core/2015/02\">\n\
          <metadata name=\"Application\">dexmorph</metadata>\n\
          <resources>\n<object id=\"1\" type=\"model\">\n<mesh>\n<vertices>\n",
    )?;
    for p in &mesh.vertices {
        let [x, y, z] = p.map(|c| c as f32);
        writeln!(w, "<vertex x=\"{x}\" y=\"{y}\" z=\"{z}\"/>")?;
    }
    w.write_all(b"</vertices>\n<triangles>\n")?;
    for t in &mesh.triangles {
        writeln!(w, "<triangle v1=\"{}\" v2=\"{}\" v3=\"{}\"/>", t[0], t[1], t[2])?;
    }
    w.write_all(
        b"</triangles>\n</mesh>\n</object>\n</resources>\n<build>\n<item objectid=\"1\"/>\n\
          </build>\n</model>\n",
    )?;
    Ok(())
}
