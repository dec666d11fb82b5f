//! The one error type of this crate.

use std::path::PathBuf;

/// Why a mesh or a `.dex` file could not be read, or an image or a `.dex` file written.
///
/// Every message is one line and names the format and, where it helps, the place in the file
/// (line, element, object) and the numbers involved.
#[derive(Debug, thiserror::Error)]
pub enum IoError {
    /// The file could not be read from disk.
    #[error("cannot read {}: {source}", path.display())]
    Read {
        /// The file that was asked for.
        path: PathBuf,
        /// What the operating system said.
        source: std::io::Error,
    },
    /// The file name does not end in an extension this crate reads.
    #[error("unknown mesh format {} (expected .stl, .obj, .ply or .3mf)", describe_extension(.0))]
    UnknownFormat(
        /// The extension as found, without the dot; empty when the name has none.
        String,
    ),
    /// A voxel file name that does not end in an extension [`crate::read_voxels`] reads.
    #[error("unknown voxel format {} (expected .npy, .nii, .nii.gz or .nrrd)", describe_extension(.0))]
    UnknownVoxelFormat(
        /// The extension as found, without the dot; empty when the name has none.
        String,
    ),
    /// Voxel options that do not fit the file (a missing spacing, a label and a threshold),
    /// or values the core refuses as a voxel solid.
    #[error("voxels: {0}")]
    Voxels(String),
    /// A malformed or unsupported `.npy` array (shape, dtype, size).
    #[error("NPY: {0}")]
    Npy(String),
    /// A malformed or unsupported NIfTI file.
    #[error("NIfTI: {0}")]
    Nifti(String),
    /// A malformed or unsupported NRRD file.
    #[error("NRRD: {0}")]
    Nrrd(String),
    /// A binary STL whose triangle count does not match its size (and which is no ASCII STL).
    #[error("binary STL declares {declared} triangles but the file holds {holds} ({bytes} bytes)")]
    StlTriangleCount {
        /// The count at offset 80.
        declared: u32,
        /// How many whole 50-byte records follow the 84-byte header.
        holds: usize,
        /// The size of the file.
        bytes: usize,
    },
    /// An STL file with more triangles than a mesh can index (2^32 vertices).
    #[error("STL: {0}")]
    Stl(String),
    /// An STL file that ends too early.
    #[error("truncated STL: {0}")]
    StlTruncated(String),
    /// An ASCII STL that does not follow the grammar.
    #[error("ASCII STL line {line}: {message}")]
    StlSyntax {
        /// 1-based line number.
        line: usize,
        /// What is wrong there.
        message: String,
    },
    /// A malformed OBJ file.
    #[error("OBJ line {line}: {message}")]
    Obj {
        /// 1-based line number.
        line: usize,
        /// What is wrong there.
        message: String,
    },
    /// A malformed PLY file.
    #[error("PLY: {0}")]
    Ply(String),
    /// A malformed 3MF package.
    #[error("3MF: {0}")]
    ThreeMf(String),
    /// An image that cannot be encoded as asked (dimensions, pixel count).
    #[error("PNG: {0}")]
    Png(String),
    /// The image writer failed.
    #[error("cannot write PNG: {0}")]
    Write(std::io::Error),
    /// A file read as `.dex` that does not start with the `.dex` signature.
    #[error("not a .dex file (it does not start with the .dex signature)")]
    NotDex,
    /// A `.dex` file of a format version this reader does not know.
    #[error(".dex format version {found} is not supported (this build reads version {supported})")]
    DexVersion {
        /// The version in the file.
        found: u32,
        /// The version this build reads and writes.
        supported: u32,
    },
    /// A `.dex` file that ends before its last byte.
    #[error("truncated .dex file: {0}")]
    DexTruncated(String),
    /// A `.dex` file whose bytes were changed: a checksum that does not match, a payload that
    /// does not decompress, or data after its end.
    #[error("corrupted .dex file: {0}")]
    DexCorrupted(String),
    /// A `.dex` file whose checksums match but whose contents break the rules of a frame or a
    /// dexel grid.
    #[error("invalid .dex file: {0}")]
    DexInvalid(String),
    /// Metadata that cannot be stored, or a metadata block that does not follow its schema.
    #[error("invalid .dex metadata: {0}")]
    DexMetadata(String),
    /// Reading `.dex` data failed in the underlying reader.
    #[error("cannot read .dex data: {0}")]
    DexRead(std::io::Error),
    /// Writing `.dex` data failed.
    #[error("cannot write .dex: {0}")]
    DexWrite(std::io::Error),
    /// A slice stack or layer that cannot be written as asked (sizes, archive).
    #[error("slices: {0}")]
    Slices(String),
    /// Writing a slice layer, archive or manifest failed.
    #[error("cannot write slices: {0}")]
    WriteSlices(std::io::Error),
    /// A mesh that a writer cannot encode (indices out of range, non-finite coordinates, more
    /// elements than the format can count).
    #[error("cannot write mesh: {0}")]
    MeshSize(String),
    /// A scene file (or document) that cannot be read as a scene: its JSON syntax, or a node
    /// named by its path (`/difference/1/transform`) and what is wrong there, including a leaf
    /// whose file cannot be read.
    #[error("{}", scene_message(file.as_deref(), node, message))]
    Scene {
        /// The scene file, when the document was read from one.
        file: Option<PathBuf>,
        /// The path of the node in the document, empty for an error of JSON syntax.
        node: String,
        /// What is wrong there.
        message: String,
        /// The operating system's error number, when a leaf's file could not be read.
        os_error: Option<i32>,
    },
    /// A mesh writer's output failed.
    #[error("cannot write {format}: {source}")]
    WriteMesh {
        /// The format being written.
        format: &'static str,
        /// What the output said.
        source: std::io::Error,
    },
}

fn scene_message(file: Option<&std::path::Path>, node: &str, message: &str) -> String {
    let mut parts: Vec<String> = file.map(|f| f.display().to_string()).into_iter().collect();
    if !node.is_empty() {
        parts.push(node.to_owned());
    }
    parts.push(message.to_owned());
    parts.join(": ")
}

fn describe_extension(extension: &str) -> String {
    if extension.is_empty() {
        "(no extension)".to_string()
    } else {
        format!("'.{extension}'")
    }
}
