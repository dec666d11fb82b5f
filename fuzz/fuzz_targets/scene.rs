//! Any byte string read as a scene document must give `Ok` or `Err`, never a panic, whatever
//! its depth: every leaf's reference is offered the unit cube, so the fuzzer reaches the
//! nodes' parameters and the core's constructors instead of stopping at a missing file.
#![no_main]

use std::path::Path;
use std::sync::Arc;

use dexmorph::mesh::primitives::cuboid;
use dexmorph::Mesh;
use dexmorph_io::{parse_scene, SceneLeaf};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    let Ok(cube) = Mesh::new(cuboid([0.0; 3], [1.0; 3])) else { return };
    let cube = Arc::new(cube);
    let _ = parse_scene(text, Path::new("/nonexistent"), &|_| Some(SceneLeaf::Mesh(cube.clone())));
});
