//! The one error type of this crate.

use std::path::PathBuf;

/// Why a mesh could not be read or an image could not be written.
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
    /// A mesh that a writer cannot encode (indices out of range, non-finite coordinates, more
    /// elements than the format can count).
    #[error("cannot write mesh: {0}")]
    MeshSize(String),
    /// A mesh writer's output failed.
    #[error("cannot write {format}: {source}")]
    WriteMesh {
        /// The format being written.
        format: &'static str,
        /// What the output said.
        source: std::io::Error,
    },
}

fn describe_extension(extension: &str) -> String {
    if extension.is_empty() {
        "(no extension)".to_string()
    } else {
        format!("'.{extension}'")
    }
}
