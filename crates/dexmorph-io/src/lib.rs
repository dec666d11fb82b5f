//! # dexmorph-io
//!
//! File formats at the edge of [`dexmorph`]: triangle meshes in (STL, OBJ, PLY, 3MF) as a plain
//! [`MeshBuffer`], triangle meshes out in the same four formats ([`write_mesh`]), 8-bit PNG
//! images out (depth maps, renders), and dexel grids in and out as `.dex` files
//! ([`write_dex`], [`read_dex`]). Scene files, JSON documents of CSG and morphology nodes over
//! meshes and grids, are read into a [`dexmorph::Scene`] ([`read_scene`], [`parse_scene`]).
//! Voxel volumes (`.npy`, NIfTI-1 `.nii` / `.nii.gz`, NRRD `.nrrd`) are read into a
//! [`dexmorph::Voxels`] ([`read_voxels`], [`VoxelOptions`]).
//!
//! Slice stacks for printers go out as PNG or SVG layers with a JSON manifest, in a zip archive
//! or a folder ([`SliceArchive`], [`SliceFolder`], [`write_layer_svg`]).
//!
//! The readers check the format and nothing more: the buffer they return still goes through
//! [`dexmorph::Mesh::new`], which validates coordinates and indices, welds vertices and drops
//! degenerate triangles. Every reader takes any byte string without panicking, and never
//! allocates in proportion to a count read from the file before checking that count against
//! the size of the file.

#![deny(missing_docs)]

use std::path::Path;

use dexmorph::MeshBuffer;

mod dex_format;
mod dex_metadata;
mod error;
mod read_3mf;
mod read_nifti;
mod read_npy;
mod read_nrrd;
mod read_obj;
mod read_ply;
mod read_scene;
mod read_stl;
mod read_voxels;
mod write_3mf;
mod write_mesh;
mod write_obj;
mod write_ply;
mod write_png;
mod write_slice_stack;
mod write_stl;
mod write_svg;

pub use dex_format::{
    is_dex, load_dex, read_dex, write_dex, DexFile, DEX_MAGIC, DEX_VERSION, SHUFFLE_BLOCK,
};
pub use dex_metadata::{DexMetadata, DexOperation};
pub use error::IoError;
pub use read_scene::{is_scene, parse_scene, read_scene, ParsedScene, SceneLeaf};
pub use read_voxels::{read_voxels, VoxelOptions};
pub use write_3mf::write_3mf;
pub use write_mesh::{output_format, write_mesh};
pub use write_obj::write_obj;
pub use write_ply::write_ply;
pub use write_png::{write_png_gray8, write_png_gray8_sized, write_png_rgba8};
pub use write_slice_stack::{
    layer_file_name, LayerFormat, LayerSink, SliceArchive, SliceFolder, SliceManifest, MANIFEST,
};
pub use write_stl::write_stl;
pub use write_svg::write_layer_svg;

/// A mesh file format.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Format {
    /// STL, binary or ASCII.
    Stl,
    /// Wavefront OBJ (positions and faces only).
    Obj,
    /// PLY, ASCII or binary of either byte order.
    Ply,
    /// 3D Manufacturing Format (a zip package of XML model parts).
    ThreeMf,
}

impl Format {
    /// The format named by a path's extension (`.stl`, `.obj`, `.ply`, `.3mf`, in any case),
    /// or `None` for any other extension or none.
    pub fn from_path(path: &Path) -> Option<Format> {
        let extension = path.extension()?.to_str()?.to_ascii_lowercase();
        match extension.as_str() {
            "stl" => Some(Format::Stl),
            "obj" => Some(Format::Obj),
            "ply" => Some(Format::Ply),
            "3mf" => Some(Format::ThreeMf),
            _ => None,
        }
    }
}

/// A mesh as read from a file.
#[derive(Debug, Clone, PartialEq)]
pub struct LoadedMesh {
    /// Positions and triangles, not yet validated: pass it to [`dexmorph::Mesh::new`].
    /// Coordinates are in the file's own unit, except for 3MF, whose coordinates are converted
    /// to millimetres.
    pub buffer: MeshBuffer,
    /// The format the mesh was read as.
    pub format: Format,
    /// The `unit` attribute of a 3MF model as found (`"millimeter"`, `"inch"`, ...); `None`
    /// when the model has none (millimetres then) and for the other formats, which carry no unit.
    pub unit: Option<String>,
    /// How many parts the file holds: solids of an ASCII STL (1 for a binary STL), objects and
    /// groups with faces of an OBJ, 1 for a PLY, build items of a 3MF.
    pub objects: usize,
}

/// Reads the mesh file at `path`, choosing the format by its extension
/// (see [`Format::from_path`]).
pub fn load_mesh(path: &Path) -> Result<LoadedMesh, IoError> {
    let format = Format::from_path(path).ok_or_else(|| {
        IoError::UnknownFormat(
            path.extension().map(|e| e.to_string_lossy().into_owned()).unwrap_or_default(),
        )
    })?;
    let bytes =
        std::fs::read(path).map_err(|source| IoError::Read { path: path.to_path_buf(), source })?;
    read_mesh(&bytes, format)
}

/// Reads a mesh of the given format from the bytes of a whole file.
pub fn read_mesh(bytes: &[u8], format: Format) -> Result<LoadedMesh, IoError> {
    match format {
        Format::Stl => read_stl::read(bytes),
        Format::Obj => read_obj::read(bytes),
        Format::Ply => read_ply::read(bytes),
        Format::ThreeMf => read_3mf::read(bytes),
    }
}

/// Reads every copy of a good file with one byte inverted and every prefix of it; returns how
/// many prefixes read without error. Every answer must be `Ok` or `Err`, never a panic.
#[cfg(test)]
pub(crate) fn read_damaged(bytes: &[u8], format: Format) -> usize {
    let mut copy = bytes.to_vec();
    for (i, &original) in bytes.iter().enumerate() {
        copy[i] = !original;
        let _ = read_mesh(&copy, format);
        copy[i] = original;
    }
    (0..=bytes.len()).filter(|&n| read_mesh(&bytes[..n], format).is_ok()).count()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn format_from_extension_ignores_case() {
        assert_eq!(Format::from_path(Path::new("a/b.STL")), Some(Format::Stl));
        assert_eq!(Format::from_path(Path::new("x.Obj")), Some(Format::Obj));
        assert_eq!(Format::from_path(Path::new("x.ply")), Some(Format::Ply));
        assert_eq!(Format::from_path(Path::new("x.3MF")), Some(Format::ThreeMf));
        assert_eq!(Format::from_path(Path::new("x.xyz")), None);
        assert_eq!(Format::from_path(Path::new("stl")), None);
    }

    #[test]
    fn unknown_extension_is_an_error_naming_it() {
        let err = load_mesh(Path::new("/nonexistent/model.xyz")).unwrap_err();
        assert_eq!(
            err.to_string(),
            "unknown mesh format '.xyz' (expected .stl, .obj, .ply or .3mf)"
        );
        let err = load_mesh(Path::new("/nonexistent/model")).unwrap_err();
        assert_eq!(
            err.to_string(),
            "unknown mesh format (no extension) (expected .stl, .obj, .ply or .3mf)"
        );
    }

    #[test]
    fn missing_file_names_the_path() {
        let err = load_mesh(Path::new("/nonexistent/dir/model.stl")).unwrap_err();
        let text = err.to_string();
        assert!(text.starts_with("cannot read /nonexistent/dir/model.stl: "), "{text}");
        assert!(matches!(err, IoError::Read { .. }));
    }

    #[test]
    fn load_mesh_reads_by_extension() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("tri.OBJ");
        std::fs::write(&path, "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n").unwrap();
        let loaded = load_mesh(&path).unwrap();
        assert_eq!(loaded.format, Format::Obj);
        assert_eq!(loaded.buffer.triangles, vec![[0, 1, 2]]);
        assert_eq!(loaded.buffer.vertices[1], [1.0, 0.0, 0.0]);
    }
}
