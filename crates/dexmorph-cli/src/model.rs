//! Reading a solid named on the command line.

use std::path::Path;

use anyhow::{Context, Result};
use dexmorph::Mesh;
use dexmorph_io::LoadedMesh;

/// A mesh read from a file, validated, with what the reader found.
pub struct Model {
    /// The validated, welded mesh.
    pub mesh: Mesh,
    /// What the file reader reported (format, 3MF unit, objects).
    pub loaded: LoadedMeta,
}

/// The reader's findings besides the triangles.
pub struct LoadedMeta {
    /// Format name.
    pub format: String,
    /// The 3MF model unit, if any (coordinates are converted to millimetres).
    pub unit: Option<String>,
    /// Objects or build items read.
    pub objects: usize,
}

/// Reads and validates the mesh at `path`; errors name the file.
pub fn load(path: &Path) -> Result<Model> {
    let LoadedMesh { buffer, format, unit, objects } =
        dexmorph_io::load_mesh(path).with_context(|| path.display().to_string())?;
    let mesh = Mesh::new(buffer).with_context(|| path.display().to_string())?;
    Ok(Model { mesh, loaded: LoadedMeta { format: format!("{format:?}"), unit, objects } })
}

/// Reads and validates a mesh held in memory (the built-in models).
pub fn from_bytes(bytes: &[u8], format: dexmorph_io::Format) -> Result<Mesh> {
    let loaded = dexmorph_io::read_mesh(bytes, format)?;
    Ok(Mesh::new(loaded.buffer)?)
}
