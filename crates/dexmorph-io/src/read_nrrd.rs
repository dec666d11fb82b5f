//! NRRD (`.nrrd`, format versions 1 to 5) with the data attached: a `NRRD000n` line, `field:
//! value` lines up to an empty line, then the data.
//!
//! Read: `type` (all integer spellings, `float`, `double`), `dimension: 3`, `sizes` (the first
//! axis fastest, so voxel `(i, j, k)` is sample `i + n_i (j + n_j k)`), `encoding` `raw`,
//! `gzip` (or `gz`) or `ascii` (`text`, `txt`), `endian`, `byte skip` (`-1`: the data ends the
//! file, raw only), `line skip`, `space directions` (the columns of the affine: the world
//! step along each index axis), `space origin` (the centre of sample `(0, 0, 0)`) and, without
//! space directions, `spacings` (a diagonal affine). Without either, the spacing is 1.
//!
//! The world is the header's `space` as written: a 3D Slicer file in `left-posterior-superior`
//! keeps LPS coordinates (no conversion to RAS; mirror x and y with a scene transform to put
//! it in the RAS of a NIfTI file). Refused: detached data (`data file`), `bzip2` and `hex`
//! encodings, `block` samples, and other dimensions than 3.

use std::borrow::Cow;
use std::collections::HashMap;

use dexmorph::Affine;

use crate::read_voxels::{array_size, gunzip, Dtype, RawArray};
use crate::IoError;

fn err(message: impl Into<String>) -> IoError {
    IoError::Nrrd(message.into())
}

/// The array and the index-to-world affine of an `.nrrd` file.
pub(crate) fn read(bytes: &[u8]) -> Result<(RawArray<'_>, Affine), IoError> {
    if !bytes.starts_with(b"NRRD000") {
        return Err(err("not a NRRD file (it does not start with NRRD000)"));
    }
    // The header ends at the first empty line.
    let (mut at, mut fields) = (0usize, HashMap::new());
    let mut first = true;
    loop {
        let end = bytes[at..].iter().position(|&b| b == b'\n').map(|p| at + p);
        let end = end.ok_or_else(|| err("the header does not end with an empty line"))?;
        let line = std::str::from_utf8(&bytes[at..end]).map_err(|_| err("header is not text"))?;
        let line = line.strip_suffix('\r').unwrap_or(line);
        at = end + 1;
        if first {
            first = false;
            continue;
        }
        if line.is_empty() {
            break;
        }
        if line.starts_with('#') || line.contains(":=") {
            continue;
        }
        let (key, value) = line
            .split_once(": ")
            .ok_or_else(|| err(format!("header line '{line}' is not 'field: value'")))?;
        fields.insert(key.trim().to_ascii_lowercase(), value.trim().to_string());
    }
    let field = |k: &str| fields.get(k).map(String::as_str);
    let need = |k: &str| field(k).ok_or_else(|| err(format!("the header has no '{k}' field")));
    if field("data file").or(field("datafile")).is_some() {
        return Err(err("detached data ('data file') is not supported: attach it to the header"));
    }
    let dimension = need("dimension")?;
    if dimension != "3" {
        return Err(err(format!(
            "not a 3D volume (dimension {dimension}): a voxel volume has three axes"
        )));
    }
    let sizes = numbers::<usize>(need("sizes")?, "sizes")?;
    let dims: [usize; 3] =
        sizes.clone().try_into().map_err(|_| err(format!("sizes {sizes:?} are not three")))?;
    let dtype = dtype(need("type")?)?;
    let big_endian = match field("endian") {
        Some("big") => true,
        Some("little") | None => false,
        Some(e) => return Err(err(format!("unknown endian '{e}'"))),
    };
    if dtype.size() > 1 && field("endian").is_none() && need("encoding")? != "ascii" {
        return Err(err("the header has no 'endian' field for multi-byte samples"));
    }
    for _ in 0..parse::<usize>(field("line skip").unwrap_or("0"), "line skip")? {
        let end = bytes[at..].iter().position(|&b| b == b'\n');
        at += end.ok_or_else(|| err("line skip runs past the end"))? + 1;
    }
    let skip = parse::<i64>(field("byte skip").unwrap_or("0"), "byte skip")?;
    let encoding = need("encoding")?;
    let body = &bytes[at..];
    let data: Cow<'_, [u8]> = match encoding {
        "raw" => Cow::Borrowed(body),
        "gzip" | "gz" => Cow::Owned(gunzip(body).map_err(|e| err(format!("gzip: {e}")))?),
        "ascii" | "text" | "txt" => Cow::Owned(ascii(body, dims, dtype)?),
        e => return Err(err(format!("encoding '{e}' is not supported (raw, gzip or ascii)"))),
    };
    let ascii = matches!(encoding, "ascii" | "text" | "txt");
    let n = array_size(dims, dtype, usize::MAX).map_err(err)?;
    let data = match skip {
        -1 if encoding == "raw" => {
            let start = data.len().checked_sub(n).ok_or_else(|| {
                err(format!(
                    "dimensions {dims:?} need {n} bytes of data but the file holds {}",
                    data.len()
                ))
            })?;
            slice(data, start)
        }
        s if s >= 0 && !ascii => slice(data, s as usize),
        0 => data,
        s => return Err(err(format!("byte skip {s} is not supported with {encoding} encoding"))),
    };
    let size = array_size(dims, dtype, data.len()).map_err(err)?;
    let data = match data {
        Cow::Borrowed(b) => Cow::Borrowed(&b[..size]),
        Cow::Owned(mut v) => {
            v.truncate(size);
            Cow::Owned(v)
        }
    };
    let big_endian = big_endian && !ascii;
    let affine = affine(&fields)?;
    Ok((RawArray { dims, dtype, big_endian, c_order: false, data }, affine))
}

/// `data` from byte `start` on (empty when it is shorter).
fn slice(data: Cow<'_, [u8]>, start: usize) -> Cow<'_, [u8]> {
    match data {
        Cow::Borrowed(b) => Cow::Borrowed(b.get(start..).unwrap_or(&[])),
        Cow::Owned(v) => Cow::Owned(v.get(start..).unwrap_or(&[]).to_vec()),
    }
}

fn parse<T: std::str::FromStr>(s: &str, what: &str) -> Result<T, IoError> {
    s.trim().parse().map_err(|_| err(format!("{what} '{s}' is not a number")))
}

fn numbers<T: std::str::FromStr>(s: &str, what: &str) -> Result<Vec<T>, IoError> {
    s.split_whitespace().map(|x| parse(x, what)).collect()
}

/// The sample type of a `type` field, in any of NRRD's spellings.
fn dtype(name: &str) -> Result<Dtype, IoError> {
    Ok(match name {
        "signed char" | "int8" | "int8_t" => Dtype::I8,
        "uchar" | "unsigned char" | "uint8" | "uint8_t" => Dtype::U8,
        "short" | "short int" | "signed short" | "signed short int" | "int16" | "int16_t" => {
            Dtype::I16
        }
        "ushort" | "unsigned short" | "unsigned short int" | "uint16" | "uint16_t" => Dtype::U16,
        "int" | "signed int" | "int32" | "int32_t" => Dtype::I32,
        "uint" | "unsigned int" | "uint32" | "uint32_t" => Dtype::U32,
        "longlong"
        | "long long"
        | "long long int"
        | "signed long long"
        | "signed long long int"
        | "int64"
        | "int64_t" => Dtype::I64,
        "ulonglong" | "unsigned long long" | "unsigned long long int" | "uint64" | "uint64_t" => {
            Dtype::U64
        }
        "float" => Dtype::F32,
        "double" => Dtype::F64,
        t => {
            return Err(err(format!(
                "unsupported type '{t}' (expected an integer type, float or double)"
            )))
        }
    })
}

/// ASCII samples converted to little-endian bytes of `dtype`.
fn ascii(body: &[u8], dims: [usize; 3], dtype: Dtype) -> Result<Vec<u8>, IoError> {
    let text = std::str::from_utf8(body).map_err(|_| err("ascii data is not text"))?;
    let n = array_size(dims, dtype, usize::MAX).map_err(err)? / dtype.size();
    let mut out = Vec::with_capacity(n.min(text.len()) * dtype.size());
    for word in
        text.split(|c: char| c.is_whitespace() || c == ',').filter(|w| !w.is_empty()).take(n)
    {
        let bad = || err(format!("ascii sample '{word}' is not a {dtype:?} number"));
        match dtype {
            Dtype::F32 => out.extend(word.parse::<f32>().map_err(|_| bad())?.to_le_bytes()),
            Dtype::F64 => out.extend(word.parse::<f64>().map_err(|_| bad())?.to_le_bytes()),
            _ => {
                let v: i128 = word.parse().map_err(|_| bad())?;
                let size = dtype.size();
                let signed = matches!(dtype, Dtype::I8 | Dtype::I16 | Dtype::I32 | Dtype::I64);
                let (lo, hi) = if signed {
                    (-(1i128 << (8 * size - 1)), (1i128 << (8 * size - 1)) - 1)
                } else {
                    (0, (1i128 << (8 * size)) - 1)
                };
                if v < lo || v > hi {
                    return Err(bad());
                }
                out.extend(&v.to_le_bytes()[..size]);
            }
        }
    }
    Ok(out)
}

/// A vector `(x,y,z)` of a space field.
fn vector(s: &str) -> Result<[f64; 3], IoError> {
    let inner = s.trim().strip_prefix('(').and_then(|r| r.strip_suffix(')'));
    let inner = inner.ok_or_else(|| err(format!("'{s}' is not a vector (x,y,z)")))?;
    let v: Vec<f64> =
        inner.split(',').map(|x| parse(x, "vector component")).collect::<Result<_, _>>()?;
    v.try_into().map_err(|_| err(format!("'{s}' is not a 3D vector")))
}

/// The affine of `space directions` and `space origin`, or of `spacings`.
fn affine(fields: &HashMap<String, String>) -> Result<Affine, IoError> {
    let mut columns = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    let mut origin = [0.0; 3];
    if let Some(d) = fields.get("space directions") {
        let parts: Vec<&str> = d.split_whitespace().collect();
        if parts.len() != 3 || parts.contains(&"none") {
            return Err(err(format!("space directions '{d}' are not three vectors")));
        }
        for (k, p) in parts.iter().enumerate() {
            columns[k] = vector(p)?;
        }
        if let Some(o) = fields.get("space origin") {
            origin = vector(o)?;
        }
    } else if let Some(s) = fields.get("spacings") {
        let s = numbers::<f64>(s, "spacings")?;
        if s.len() != 3 || s.iter().any(|x| !(x.is_finite() && *x > 0.0)) {
            return Err(err(format!("spacings {s:?} are not three positive numbers")));
        }
        for k in 0..3 {
            columns[k][k] = s[k];
        }
    }
    let row = |i: usize| [columns[0][i], columns[1][i], columns[2][i], origin[i]];
    Affine::from_rows([row(0), row(1), row(2), [0.0, 0.0, 0.0, 1.0]])
        .map_err(|e| err(format!("the header's geometry: {e}")))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{read_voxels, VoxelOptions};
    use dexmorph::{GridStats, Progress};

    fn nrrd(fields: &str, data: &[u8]) -> Vec<u8> {
        let mut out = format!("NRRD0004\n# a comment\n{fields}\n").into_bytes();
        out.extend(data);
        out
    }

    #[test]
    fn reads_raw_gzip_and_ascii_with_the_space_geometry() {
        let fields = "type: unsigned short\ndimension: 3\nspace: left-posterior-superior\n\
                      sizes: 3 2 2\nendian: big\n\
                      space directions: (0,0.5,0) (0.5,0,0) (0,0,1.2)\n\
                      space origin: (1,2,3)\n";
        let values: Vec<u16> = (0..12).collect();
        let be: Vec<u8> = values.iter().flat_map(|v| v.to_be_bytes()).collect();
        let raw = nrrd(&format!("{fields}encoding: raw\n"), &be);
        let (a, affine) = read(&raw).unwrap();
        assert_eq!((a.dims, a.dtype, a.big_endian), ([3, 2, 2], Dtype::U16, true));
        // Index (2, 1, 1) lands at origin + 2 (0,0.5,0) + (0.5,0,0) + (0,0,1.2), in LPS as given.
        let p = affine.apply([2.0, 1.0, 1.0]);
        assert!((p[0] - 1.5).abs() < 1e-12 && (p[1] - 3.0).abs() < 1e-12);
        assert!((p[2] - 4.2).abs() < 1e-12);
        let mut enc = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::fast());
        std::io::Write::write_all(&mut enc, &be).unwrap();
        let gz = nrrd(&format!("{fields}encoding: gzip\n"), &enc.finish().unwrap());
        let text: String = values.iter().map(|v| format!("{v} ")).collect();
        let txt = nrrd(&format!("{fields}encoding: ascii\n"), text.as_bytes());
        let dir = tempfile::tempdir().unwrap();
        for (name, file) in [("raw.nrrd", raw), ("gz.NRRD", gz), ("txt.nrrd", txt)] {
            let path = dir.path().join(name);
            std::fs::write(&path, file).unwrap();
            let options = VoxelOptions { threshold: Some(6.0), ..VoxelOptions::default() };
            let v = read_voxels(&path, &options).unwrap();
            assert_eq!(v.inside_voxels(), 6, "{name}");
            // The voxels k = 1: 3 x 2 cells of 0.5 x 0.5 x 1.2.
            let f = v.native_frame().unwrap();
            let (grid, _) = v.sample(&f, &Progress::new()).unwrap();
            assert!((GridStats::of(&grid).volume - 6.0 * 0.3).abs() < 1e-6, "{name}");
        }
    }

    #[test]
    fn refusals_are_one_line_and_say_what() {
        let base = "type: uchar\nsizes: 2 2 2\nencoding: raw\n";
        let e = read(&nrrd(&format!("{base}dimension: 2\n"), &[0; 8])).unwrap_err().to_string();
        assert_eq!(e, "NRRD: not a 3D volume (dimension 2): a voxel volume has three axes");
        let detached = format!("{base}dimension: 3\ndata file: x.raw\n");
        let e = read(&nrrd(&detached, &[])).unwrap_err().to_string();
        assert!(e.contains("detached"), "{e}");
        let e = read(&nrrd("type: block\ndimension: 3\nsizes: 2 2 2\nencoding: raw\n", &[0; 8]))
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("NRRD: unsupported type 'block'"), "{e}");
        let e = read(&nrrd(&format!("{base}dimension: 3\n"), &[0; 7])).unwrap_err().to_string();
        assert_eq!(e, "NRRD: dimensions [2, 2, 2] need 8 bytes of data but the file holds 7");
        let spacing = format!("{base}dimension: 3\nspacings: 2 3 4\nbyte skip: -1\n");
        let file = nrrd(&spacing, &[9, 9, 1, 2, 3, 4, 5, 6, 7, 8]);
        let (a, affine) = read(&file).unwrap();
        assert_eq!(&a.data[..], &[1, 2, 3, 4, 5, 6, 7, 8]);
        assert_eq!(affine.apply([1.0, 1.0, 1.0]), [2.0, 3.0, 4.0]);
        let good = nrrd(&format!("{base}dimension: 3\n"), &[1; 8]);
        for n in 0..good.len() {
            let _ = read(&good[..n]);
        }
    }
}
