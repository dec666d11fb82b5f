//! The one integration-test binary: the command-line contract and the real test models.

mod cli;
mod dex_files;
mod export;
mod memory;
mod memory_bound;
mod mesh_path;
mod models;
mod open_close;
mod render;
mod scene;
mod slice;
mod solids;
mod support;
