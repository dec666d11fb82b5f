//! What fabrication takes from a grid: slice layers and their contours, and meshes.

pub(crate) mod cube_polygons;
pub mod decimate;
pub mod layer_contours;
pub mod mesh_from_dexels;
pub mod slice_layers;
