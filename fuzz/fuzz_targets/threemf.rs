//! Any byte string read as 3MF must give `Ok` or `Err`, never a panic; what reads is then
//! validated by the core.
//!
//! An input whose first byte is 1 is XML rather than a package: the rest, split at the first
//! 0xFF byte, becomes the parts `3D/3dmodel.model` and `3D/Objects/object_1.model` of a valid
//! stored zip, so that the fuzzer mutates the model parts themselves instead of compressed,
//! checksummed bytes that the zip layer rejects.
#![no_main]

use std::io::{Cursor, Write};

use dexmorph_io::{read_mesh, Format};
use libfuzzer_sys::fuzz_target;
use zip::write::SimpleFileOptions;

fuzz_target!(|data: &[u8]| {
    let packed;
    let bytes = match data.split_first() {
        Some((1, xml)) => {
            packed = pack(xml);
            &packed[..]
        }
        _ => data,
    };
    if let Ok(loaded) = read_mesh(bytes, Format::ThreeMf) {
        let _ = dexmorph::Mesh::new(loaded.buffer);
    }
});

fn pack(xml: &[u8]) -> Vec<u8> {
    let (root, other) = match xml.iter().position(|&b| b == 0xff) {
        Some(i) => (&xml[..i], &xml[i + 1..]),
        None => (xml, &[][..]),
    };
    let mut zip = zip::ZipWriter::new(Cursor::new(Vec::new()));
    let options = SimpleFileOptions::default().compression_method(zip::CompressionMethod::Stored);
    for (name, part) in [("3D/3dmodel.model", root), ("3D/Objects/object_1.model", other)] {
        zip.start_file(name, options).expect("zip in memory");
        zip.write_all(part).expect("zip in memory");
    }
    zip.finish().expect("zip in memory").into_inner()
}
