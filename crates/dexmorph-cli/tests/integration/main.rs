//! The one integration-test binary: the command-line contract and the real test models.

mod cli;
mod export;
mod models;
mod support;
