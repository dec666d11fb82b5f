//! # dexmorph
//!
//! Offsetting solids for fabrication on ray representations (dexels).
//!
//! The pipeline: a [`MeshBuffer`] (plain arrays from a file reader or a binding) is validated
//! into a [`Mesh`]; [`dexelize`] samples it along the rays of a [`Frame`] into a [`DexelGrid`]
//! (per ray, the sorted intervals inside the solid); [`offset::segment_morphology`] dilates and erodes
//! those intervals by a segment along the ray direction (Algorithm 1 of Martinez et al. 2015);
//! [`grid::ray_set_ops`] combines grids of one frame ray by ray.
//!
//! No file formats live here: see the `dexmorph-io` crate.

pub mod error;
pub mod fabricate;
pub mod geometry;
pub mod grid;
pub mod implicit;
pub mod mesh;
pub mod offset;
pub mod progress;
pub mod render;
pub mod sample;
pub mod solid;
pub mod zonotope;

pub use error::{Error, Result};
pub use geometry::{Aabb, Vec3};
pub use grid::dexel_grid::DexelGrid;
pub use grid::frame::{parse_direction, Axis, Frame};
pub use grid::stats::GridStats;
pub use implicit::{Implicit, ImplicitReport, Primitive, Tpms};
pub use mesh::inside_rule::{InsideReport, InsideRule};
pub use mesh::mesh_topology::MeshInfo;
pub use mesh::repair_mesh::{repair_mesh, RepairReport};
pub use mesh::{Mesh, MeshBuffer};
pub use progress::Progress;
pub use sample::dexelize_mesh::{dexelize, Dexelization, DexelizeOptions};
pub use sample::dexelize_winding::WindingReport;
pub use solid::evaluate_scene::SceneReport;
pub use solid::scene::{Affine, NodeId, Scene, SetKind};
pub use solid::voxels::{VoxelMode, VoxelReport, Voxels};
pub use solid::{MorphologyOptions, SampleOptions, Sampled, Sampling, Solid};
pub use zonotope::shape::{Family, Shape};
pub use zonotope::{Fit, Zonotope};
