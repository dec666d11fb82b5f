//! Errors as values: every failure of the core is one of these, with a one-line message.

use thiserror::Error;

/// Everything that can go wrong in the core library.
///
/// Each variant renders as one line suitable for a command-line error message.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum Error {
    /// The triangle buffer cannot describe a solid (no triangles, bad indices, non-finite coordinates).
    #[error("invalid mesh: {0}")]
    InvalidMesh(String),
    /// A frame or grid parameter is out of its domain (zero direction, non-positive spacing, ...).
    #[error("invalid parameter: {0}")]
    InvalidParameter(String),
    /// Arrays handed in as a dexel grid break its invariants.
    #[error("invalid dexel grid: {0}")]
    InvalidGrid(String),
    /// Two grids combined ray by ray do not share one frame.
    #[error("frames differ: {0}")]
    FrameMismatch(String),
    /// Some rays ended with a non-zero winding counter (or went below zero): the mesh is not closed
    /// and consistently oriented along those rays.
    #[error("{rays} rays ended unbalanced (the mesh is not closed and consistently oriented along them)")]
    Unbalanced {
        /// How many rays were unbalanced.
        rays: u64,
    },
    /// Resampling a grid into a frame would cut off part of it: intervals whose boxes reach
    /// outside the frame's cells.
    #[error("resampling clipped {intervals} intervals at the edge of the frame")]
    Clipped {
        /// How many source intervals reach outside.
        intervals: u64,
    },
    /// The work would exceed a hard limit (memory, index width).
    #[error("resource limit: {0}")]
    ResourceLimit(String),
    /// The work needs more memory than it may take: its estimate exceeds the memory limit, or
    /// a large buffer could not be allocated.
    #[error("out of memory: {0}")]
    OutOfMemory(String),
    /// The operation was cancelled through its [`crate::Progress`].
    #[error("cancelled")]
    Cancelled,
}

/// Result type of the core library.
pub type Result<T> = std::result::Result<T, Error>;
