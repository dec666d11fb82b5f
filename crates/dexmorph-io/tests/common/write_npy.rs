//! Writing `.npy` files for tests: for the I/O crate's scene tests and the CLI's integration
//! binary, which include this file.

use std::path::Path;

/// A `.npy` file (version 1.0) of unsigned bytes of `shape`, its data in C order (`[i, j, k]`,
/// x, y, z, k fastest).
pub fn write_npy(path: &Path, shape: [usize; 3], data: &[u8]) {
    assert_eq!(data.len(), shape.iter().product::<usize>());
    let mut header = format!(
        "{{'descr': '|u1', 'fortran_order': False, 'shape': ({}, {}, {}), }}",
        shape[0], shape[1], shape[2]
    );
    while (10 + header.len() + 1) % 64 != 0 {
        header.push(' ');
    }
    header.push('\n');
    let mut bytes = b"\x93NUMPY\x01\x00".to_vec();
    bytes.extend((header.len() as u16).to_le_bytes());
    bytes.extend(header.as_bytes());
    bytes.extend(data);
    std::fs::write(path, bytes).unwrap();
}
