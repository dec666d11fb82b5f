//! NumPy `.npy` arrays (format versions 1 to 3): the magic `\x93NUMPY`, a version, a header
//! length, and a Python dictionary literal with `descr`, `fortran_order` and `shape`, then the
//! elements. Three-dimensional arrays of booleans, integers and floats of any byte order.
//!
//! The header is parsed here rather than through `ndarray-npy`, which fixes the element type
//! at compile time and brings `ndarray`: the element type is only known once the header is
//! read, and the elements go straight into occupancy bits.

use std::borrow::Cow;

use crate::read_voxels::{array_size, Dtype, RawArray};
use crate::IoError;

const MAGIC: &[u8] = b"\x93NUMPY";

fn err(message: impl Into<String>) -> IoError {
    IoError::Npy(message.into())
}

/// The array of an `.npy` file.
pub(crate) fn read(bytes: &[u8]) -> Result<RawArray<'_>, IoError> {
    if !bytes.starts_with(MAGIC) || bytes.len() < 10 {
        return Err(err("not an .npy file (it does not start with \\x93NUMPY)"));
    }
    let major = bytes[6];
    let (len, start) = match major {
        1 => (usize::from(u16::from_le_bytes([bytes[8], bytes[9]])), 10),
        2 | 3 => {
            let b = bytes.get(8..12).ok_or_else(|| err("truncated header"))?;
            (u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as usize, 12)
        }
        v => return Err(err(format!("format version {v} is not supported"))),
    };
    let header = bytes.get(start..start + len).ok_or_else(|| err("truncated header"))?;
    let header = std::str::from_utf8(header).map_err(|_| err("header is not text"))?;
    let descr = string_field(header, "descr")?;
    let fortran = match raw_field(header, "fortran_order")? {
        v if v.starts_with("True") => true,
        v if v.starts_with("False") => false,
        _ => return Err(err("fortran_order is neither True nor False")),
    };
    let shape = shape_field(header)?;
    let [ni, nj, nk] = <[usize; 3]>::try_from(shape.as_slice()).map_err(|_| {
        err(format!("not a 3D array (shape {shape:?}): a voxel volume has three axes"))
    })?;
    let (dtype, big_endian) = dtype(&descr)?;
    let data = &bytes[start + len..];
    let size = array_size([ni, nj, nk], dtype, data.len()).map_err(err)?;
    Ok(RawArray {
        dims: [ni, nj, nk],
        dtype,
        big_endian,
        c_order: !fortran,
        data: Cow::Borrowed(&data[..size]),
    })
}

/// The text after `'key':` in the header dictionary.
fn raw_field<'a>(header: &'a str, key: &str) -> Result<&'a str, IoError> {
    let quoted = [format!("'{key}'"), format!("\"{key}\"")];
    let at = quoted
        .iter()
        .find_map(|q| header.find(q.as_str()).map(|at| at + q.len()))
        .ok_or_else(|| err(format!("header has no '{key}'")))?;
    let rest = header[at..].trim_start();
    let rest = rest.strip_prefix(':').ok_or_else(|| err(format!("malformed '{key}'")))?;
    Ok(rest.trim_start())
}

fn string_field(header: &str, key: &str) -> Result<String, IoError> {
    let v = raw_field(header, key)?;
    let quote = v.chars().next().filter(|c| *c == '\'' || *c == '"');
    let quote = quote.ok_or_else(|| err(format!("'{key}' is not a string")))?;
    let end = v[1..].find(quote).ok_or_else(|| err(format!("'{key}' is not a string")))?;
    Ok(v[1..1 + end].to_string())
}

fn shape_field(header: &str) -> Result<Vec<usize>, IoError> {
    let v = raw_field(header, "shape")?;
    let inner = v.strip_prefix('(').and_then(|r| r.split(')').next());
    let inner = inner.ok_or_else(|| err("shape is not a tuple"))?;
    inner
        .split(',')
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .map(|s| {
            s.trim_end_matches('L').parse::<usize>().map_err(|_| err(format!("bad shape '{s}'")))
        })
        .collect()
}

/// The element type and byte order of a `descr` such as `<f4` or `|b1`.
fn dtype(descr: &str) -> Result<(Dtype, bool), IoError> {
    let unsupported = || {
        err(format!(
            "unsupported dtype '{descr}' (expected booleans, integers or floats of 1 to 8 bytes)"
        ))
    };
    let mut chars = descr.chars();
    let order = chars.next().ok_or_else(unsupported)?;
    let big_endian = match order {
        '>' => true,
        '<' | '|' | '=' => cfg!(target_endian = "big") && order == '=',
        _ => return Err(unsupported()),
    };
    let dtype = match chars.as_str() {
        "b1" => Dtype::Bool,
        "u1" => Dtype::U8,
        "i1" => Dtype::I8,
        "u2" => Dtype::U16,
        "i2" => Dtype::I16,
        "u4" => Dtype::U32,
        "i4" => Dtype::I32,
        "u8" => Dtype::U64,
        "i8" => Dtype::I64,
        "f4" => Dtype::F32,
        "f8" => Dtype::F64,
        _ => return Err(unsupported()),
    };
    Ok((dtype, big_endian))
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::{read_voxels, VoxelOptions};
    use dexmorph::{Frame, GridStats, Progress, VoxelMode};

    /// An `.npy` file (version 1) of `descr` and `shape` holding `data`.
    pub(crate) fn npy(descr: &str, fortran: bool, shape: &[usize], data: &[u8]) -> Vec<u8> {
        let shape: Vec<String> = shape.iter().map(|s| s.to_string()).collect();
        let shape = if shape.len() == 1 { format!("{},", shape[0]) } else { shape.join(", ") };
        let order = if fortran { "True" } else { "False" };
        let mut header =
            format!("{{'descr': '{descr}', 'fortran_order': {order}, 'shape': ({shape}), }}");
        while (10 + header.len() + 1) % 64 != 0 {
            header.push(' ');
        }
        header.push('\n');
        let mut out = MAGIC.to_vec();
        out.extend([1, 0]);
        out.extend((header.len() as u16).to_le_bytes());
        out.extend(header.as_bytes());
        out.extend(data);
        out
    }

    #[test]
    fn reads_the_header_fields() {
        let file = npy("<i2", false, &[2, 3, 4], &[0; 48]);
        let a = read(&file).unwrap();
        assert_eq!(
            (a.dims, a.dtype, a.big_endian, a.c_order),
            ([2, 3, 4], Dtype::I16, false, true)
        );
        let file = npy(">f8", true, &[1, 1, 2], &[0; 16]);
        let a = read(&file).unwrap();
        assert_eq!((a.dtype, a.big_endian, a.c_order), (Dtype::F64, true, false));
    }

    #[test]
    fn errors_are_one_line_and_say_what() {
        let e = read(&npy("<f4", false, &[4, 4], &[0; 64])).unwrap_err().to_string();
        assert_eq!(e, "NPY: not a 3D array (shape [4, 4]): a voxel volume has three axes");
        let e = read(&npy("<c8", false, &[1, 1, 1], &[0; 8])).unwrap_err().to_string();
        assert!(e.starts_with("NPY: unsupported dtype '<c8'"), "{e}");
        let e = read(&npy("<f4", false, &[2, 2, 2], &[0; 31])).unwrap_err().to_string();
        assert_eq!(e, "NPY: dimensions [2, 2, 2] need 32 bytes of data but the file holds 31");
        assert!(read(b"PK\x03\x04 not npy").is_err());
        let good = npy("<u1", false, &[2, 2, 2], &[1; 8]);
        for n in 0..good.len() {
            let _ = read(&good[..n]);
        }
    }

    #[test]
    fn a_boolean_array_reads_as_cubes_with_its_spacing() {
        // A C-order (4, 3, 2) boolean array with element [i, j, k] set for i >= 2.
        let mut data = Vec::new();
        for i in 0..4 {
            for _j in 0..3 {
                for _k in 0..2 {
                    data.push(u8::from(i >= 2));
                }
            }
        }
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("mask.NPY");
        std::fs::write(&path, npy("|b1", false, &[4, 3, 2], &data)).unwrap();
        let e = read_voxels(&path, &VoxelOptions::default()).unwrap_err().to_string();
        assert!(e.contains("spacing"), "{e}");
        let options = VoxelOptions {
            spacing: Some([0.5, 0.5, 2.0]),
            origin: Some([10.0, 0.0, 0.0]),
            ..VoxelOptions::default()
        };
        let v = read_voxels(&path, &options).unwrap();
        assert_eq!((v.dims(), v.inside_voxels()), ([4, 3, 2], 12));
        // Voxels i = 2, 3: x from 10 + 0.75 to 10 + 1.75.
        let b = v.bbox();
        assert_eq!((b.min, b.max), ([10.75, -0.25, -1.0], [11.75, 1.25, 3.0]));
        let f = v.native_frame().unwrap();
        let (grid, _) = v.sample(&f, &Progress::new()).unwrap();
        assert!((GridStats::of(&grid).volume - 12.0 * 0.5).abs() < 1e-9);
        // As a level set of the flags at 1/2: the hull of the centres, from x = 10.5 + 0.25.
        let level = VoxelOptions { mode: VoxelMode::Levelset, threshold: Some(0.5), ..options };
        let v = read_voxels(&path, &level).unwrap();
        let f = Frame::covering(&v.bbox(), [1.0, 0.0, 0.0], 0.25, 0.0).unwrap();
        let (grid, _) = v.sample(&f, &Progress::new()).unwrap();
        let volume = GridStats::of(&grid).volume;
        // x from the iso-crossing at i = 1.5 to the last centre i = 3: 0.75 long, 1 x 2 across.
        assert!((volume - 0.75 * 1.0 * 2.0).abs() < 1e-6, "{volume}");
    }
}
