//! Any byte string read as a `.dex` file must give `Ok` or `Err`, never a panic.
//!
//! Checksums and compression would stop almost every mutation at the first check, so an input
//! whose first byte is 1 or 2 is rebuilt first: for 1, the rest is a `.dex` file whose header
//! checksum and trailing payload checksum are set right; for 2, the rest is a header, its
//! metadata and an uncompressed payload, which is compressed and given both checksums. The
//! fuzzer then mutates the frame, the metadata, the interval counts and the depth differences
//! themselves.
#![no_main]

use dexmorph_io::read_dex;
use libfuzzer_sys::fuzz_target;

const HEADER: usize = 156;

fuzz_target!(|data: &[u8]| {
    let rebuilt;
    let bytes = match data.split_first() {
        Some((1, file)) => {
            rebuilt = with_checksums(file.to_vec(), false);
            &rebuilt[..]
        }
        Some((2, plain)) => {
            rebuilt = with_checksums(plain.to_vec(), true);
            &rebuilt[..]
        }
        _ => data,
    };
    let _ = read_dex(bytes);
});

/// Sets the header checksum and appends (or, for an already compressed file, overwrites) the
/// payload checksum; compresses the payload first when `compress` is set.
fn with_checksums(mut file: Vec<u8>, compress: bool) -> Vec<u8> {
    if file.len() < HEADER {
        return file;
    }
    let meta_len = u32::from_le_bytes(file[12..16].try_into().unwrap()) as usize;
    let payload_at = HEADER.saturating_add(meta_len);
    if payload_at > file.len() {
        return file;
    }
    let mut crc = crc32fast::Hasher::new();
    crc.update(&file[..HEADER - 4]);
    crc.update(&file[HEADER..payload_at]);
    file[HEADER - 4..HEADER].copy_from_slice(&crc.finalize().to_le_bytes());
    if compress {
        let stored = zstd::encode_all(&file[payload_at..], 1).unwrap();
        file.truncate(payload_at);
        file.extend_from_slice(&stored);
        file.extend_from_slice(&crc32fast::hash(&stored).to_le_bytes());
    } else if file.len() >= payload_at + 4 {
        let end = file.len() - 4;
        let crc = crc32fast::hash(&file[payload_at..end]);
        file[end..].copy_from_slice(&crc.to_le_bytes());
    }
    file
}
