//! Any byte string read as OBJ must give `Ok` or `Err`, never a panic; what reads is then
//! validated by the core.
#![no_main]

use dexmorph_io::{read_mesh, Format};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(loaded) = read_mesh(data, Format::Obj) {
        let _ = dexmorph::Mesh::new(loaded.buffer);
    }
});
