//! Dexel grids: frames of parallel rays, the per-ray intervals, their set operations and
//! statistics.

pub(crate) mod dexel_grid;
pub mod frame;
pub mod ray_set_ops;
pub(crate) mod stats;
