//! The one integration-test binary: the command-line contract and the real test models.

mod cli;
mod mesh_path;
mod models;
mod support;
