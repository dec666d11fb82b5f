//! Sampling along rays: meshes dexelized, grids resampled into other frames, and the memory
//! bounds that guard both.

pub(crate) mod dexelize_mesh;
pub mod dexelize_winding;
pub mod memory_estimate;
pub(crate) mod memory_limits;
pub mod resample;
pub(crate) mod resample_oblique;
pub(crate) mod sample_voxels;
pub(crate) mod winding_number;
