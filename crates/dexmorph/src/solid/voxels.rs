//! Voxel solids: a 3D array of samples mapped into the world by an affine map.
//!
//! SKELETON (issue 15): the types and signatures the rest of the crate builds on; the
//! voxel helper replaces every body and this paragraph.

use crate::error::Result;
use crate::geometry::Aabb;
use crate::grid::dexel_grid::DexelGrid;
use crate::grid::frame::Frame;
use crate::progress::Progress;
use crate::solid::scene::Affine;

/// How a voxel array becomes a solid.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum VoxelMode {
    /// Each voxel inside is the cube (under the affine, the parallelepiped) it stands for.
    #[default]
    Cubes,
    /// The iso-surface of the trilinear interpolant of the samples.
    Levelset,
}

/// A voxel solid; see the module documentation.
#[derive(Debug, Clone)]
pub struct Voxels {
    _todo: (),
}

/// What sampling a voxel solid did.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct VoxelReport {
    /// Voxels inside.
    pub inside_voxels: u64,
}

impl Voxels {
    /// The bounding box of the solid in world coordinates.
    pub fn bbox(&self) -> Aabb {
        todo!()
    }

    /// The solid mapped by `affine` (checked invertible by its maker).
    pub fn mapped(&self, affine: &Affine) -> Voxels {
        let _ = affine;
        todo!()
    }

    /// The solid sampled along the rays of `frame`.
    pub fn sample(&self, frame: &Frame, progress: &Progress) -> Result<(DexelGrid, VoxelReport)> {
        let _ = (frame, progress);
        todo!()
    }
}
