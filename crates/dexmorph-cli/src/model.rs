//! Reading a solid named on the command line: a mesh, or a dexel grid from a `.dex` file.

use std::path::Path;

use anyhow::{bail, Context, Result};
use dexmorph::Mesh;
use dexmorph_io::{DexFile, DexMetadata, Format, LoadedMesh};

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

/// A solid named on the command line: a mesh, or a dexel grid from a `.dex` file.
pub enum Solid {
    /// A mesh file, read and validated.
    Mesh(Model),
    /// A `.dex` file: the grid and its metadata.
    Grid(DexFile),
}

/// Reads the solid at `path`: a `.dex` file by its extension (in any case) or, when the
/// extension is no mesh format, by its signature; otherwise a mesh (see [`load`]). Errors name
/// the file.
pub fn load_solid(path: &Path) -> Result<Solid> {
    let extension = path.extension().map(|e| e.to_string_lossy().to_ascii_lowercase());
    let dex = match extension.as_deref() {
        Some("dex") => true,
        _ if Format::from_path(path).is_some() => false,
        _ => {
            if !starts_with_dex_signature(path)? {
                bail!(
                    "{}: unknown format {} (expected .stl, .obj, .ply, .3mf or .dex)",
                    path.display(),
                    extension.map_or("(no extension)".into(), |e| format!("'.{e}'"))
                );
            }
            true
        }
    };
    if dex {
        let file = dexmorph_io::load_dex(path).with_context(|| path.display().to_string())?;
        Ok(Solid::Grid(file))
    } else {
        load(path).map(Solid::Mesh)
    }
}

fn starts_with_dex_signature(path: &Path) -> Result<bool> {
    use std::io::Read;
    let mut start = Vec::with_capacity(8);
    std::fs::File::open(path)
        .and_then(|file| file.take(8).read_to_end(&mut start))
        .with_context(|| format!("cannot read {}", path.display()))?;
    Ok(dexmorph_io::is_dex(&start))
}

/// The last component of `path`, as a file's metadata names its input.
pub fn file_name(path: &Path) -> String {
    path.file_name().unwrap_or(path.as_os_str()).to_string_lossy().into_owned()
}

/// The metadata a grid made from `solid` (read from `path`) starts with: this tool, the
/// source and units of the input, and for a grid the operations it had already been through.
pub fn metadata_of(path: &Path, solid: &Solid) -> DexMetadata {
    let tool = format!("dexmorph {}", env!("CARGO_PKG_VERSION"));
    match solid {
        Solid::Mesh(model) => DexMetadata {
            tool,
            source: Some(file_name(path)),
            // 3MF coordinates are converted to millimetres; other formats name no unit.
            units: model.loaded.unit.as_ref().map(|_| "millimeter".into()),
            ..DexMetadata::default()
        },
        Solid::Grid(file) => DexMetadata {
            tool,
            source: file.metadata.source.clone().or_else(|| Some(file_name(path))),
            units: file.metadata.units.clone(),
            operations: file.metadata.operations.clone(),
            parameters: serde_json::Map::new(),
        },
    }
}
