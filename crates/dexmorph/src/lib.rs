//! # dexmorph
//!
//! Offsetting solids for fabrication on ray representations (dexels).
//!
//! The pipeline: a [`MeshBuffer`] (plain arrays from a file reader or a binding) is validated
//! into a [`Mesh`]; [`dexelize`] samples it along the rays of a [`Frame`] into a [`DexelGrid`]
//! (per ray, the sorted intervals inside the solid); [`segment_morphology`] dilates and erodes
//! those intervals by a segment along the ray direction (Algorithm 1 of Martinez et al. 2015);
//! [`ray_set_ops`] combines grids of one frame ray by ray.
//!
//! No file formats live here: see the `dexmorph-io` crate.

pub mod bitmap_font;
pub mod camera;
pub mod camera_dexelization;
mod cube_polygons;
pub mod decimate;
pub mod depth_map;
pub mod dexel_grid;
pub mod dexelize_mesh;
pub mod error;
pub mod frame;
pub mod geometry;
pub mod lattice_segment;
pub mod layer_contours;
pub mod line_window;
pub mod memory_estimate;
pub mod memory_limits;
pub mod mesh;
mod mesh_closure;
pub mod mesh_from_dexels;
pub mod mesh_offset;
pub mod mesh_topology;
pub mod offset;
pub mod picture;
pub mod primitives;
pub mod progress;
pub mod rasterize_mesh;
pub mod ray_set_ops;
pub mod render;
pub mod resample;
pub mod resample_oblique;
pub mod segment_morphology;
pub mod shade;
pub mod slice_layers;
pub mod solid;
pub mod stats;
pub mod zonotope;

pub use dexel_grid::DexelGrid;
pub use dexelize_mesh::{dexelize, Dexelization, DexelizeOptions};
pub use error::{Error, Result};
pub use frame::{parse_direction, Axis, Frame};
pub use geometry::{Aabb, Vec3};
pub use mesh::{Mesh, MeshBuffer};
pub use mesh_topology::MeshInfo;
pub use progress::Progress;
pub use solid::{SampleOptions, Sampled, Sampling, Solid};
pub use stats::GridStats;
pub use zonotope::{Fit, Zonotope};
