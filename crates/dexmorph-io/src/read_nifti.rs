//! NIfTI-1 single files (`.nii`, and `.nii.gz` inflated by the caller): the 348-byte header
//! (parsed by the `nifti` crate, either byte order), then the voxels from `vox_offset`.
//!
//! The affine is nibabel's `get_best_affine`: the sform when `sform_code > 0`, else the qform
//! (quaternion, `qfac = pixdim[0]`, offsets) when `qform_code > 0`, else nibabel's fallback
//! for neither, `diag(-pixdim[1], pixdim[2], pixdim[3])` centred on the volume (the Analyze
//! convention). Values are scaled by `scl_slope` and `scl_inter` when the slope is finite and
//! non-zero. A 4D file whose 4th and later dimensions are 1 reads as 3D. Not read: NIfTI-2,
//! `.hdr`/`.img` pairs, complex and RGB data.

use std::borrow::Cow;

use dexmorph::Affine;
use nifti::NiftiHeader;

use crate::read_voxels::{array_size, Dtype, RawArray, Scaling};
use crate::IoError;

fn err(message: impl Into<String>) -> IoError {
    IoError::Nifti(message.into())
}

/// The array, the index-to-world affine and the value scaling of a `.nii` file.
pub(crate) fn read(bytes: &[u8]) -> Result<(RawArray<'_>, Affine, Scaling), IoError> {
    if bytes.len() >= 4 {
        let size = [bytes[..4].try_into().expect("4 bytes")].map(i32::from_le_bytes)[0];
        if size == 540 || size.swap_bytes() == 540 {
            return Err(err("NIfTI-2 files are not supported (only NIfTI-1)"));
        }
    }
    let header =
        NiftiHeader::from_reader(bytes).map_err(|e| err(format!("invalid header: {e}")))?;
    if &header.magic != b"n+1\0" {
        return Err(err("not a single-file NIfTI-1 (.nii) volume (magic is not n+1)"));
    }
    let big_endian = header.endianness == nifti::Endianness::Big;
    let dim = header.dim;
    let rank = usize::from(dim[0]);
    if !(3..=7).contains(&rank) || dim[4..=rank].iter().any(|&d| d != 1) {
        return Err(err(format!(
            "not a 3D volume (dim {:?}): a voxel volume has three axes",
            &dim[1..=rank.clamp(1, 7)]
        )));
    }
    let dims = [1, 2, 3].map(|k| usize::from(dim[k]));
    if dims.contains(&0) {
        return Err(err(format!("dimensions {dims:?} must be positive")));
    }
    let dtype = match header.datatype {
        2 => Dtype::U8,
        4 => Dtype::I16,
        8 => Dtype::I32,
        16 => Dtype::F32,
        64 => Dtype::F64,
        256 => Dtype::I8,
        512 => Dtype::U16,
        768 => Dtype::U32,
        1024 => Dtype::I64,
        1280 => Dtype::U64,
        code => {
            return Err(err(format!(
                "unsupported datatype {code} (expected an integer or a real of 1 to 8 bytes)"
            )))
        }
    };
    let offset = header.vox_offset;
    if !(offset.is_finite() && offset >= 348.0) || offset.fract() != 0.0 {
        return Err(err(format!("vox_offset {offset} is not a byte offset past the header")));
    }
    let data = bytes.get(offset as usize..).unwrap_or(&[]);
    let size = array_size(dims, dtype, data.len()).map_err(err)?;
    let slope = f64::from(header.scl_slope);
    let scaling = if slope.is_finite() && slope != 0.0 {
        Scaling { slope, inter: f64::from(header.scl_inter) }
    } else {
        Scaling::default()
    };
    let scaling =
        if scaling.inter.is_finite() { scaling } else { Scaling { inter: 0.0, ..scaling } };
    let affine = best_affine(&header, dims)?;
    let array =
        RawArray { dims, dtype, big_endian, c_order: false, data: Cow::Borrowed(&data[..size]) };
    Ok((array, affine, scaling))
}

/// nibabel's `get_best_affine` (see the module documentation).
fn best_affine(h: &NiftiHeader, dims: [usize; 3]) -> Result<Affine, IoError> {
    let p = h.pixdim.map(f64::from);
    let rows = if h.sform_code > 0 {
        let r = [h.srow_x, h.srow_y, h.srow_z].map(|r| r.map(f64::from));
        [r[0], r[1], r[2], [0.0, 0.0, 0.0, 1.0]]
    } else if h.qform_code > 0 {
        let [b, c, d] = [h.quatern_b, h.quatern_c, h.quatern_d].map(f64::from);
        // a^2 may round below zero for a rotation by half a turn: then a = 0.
        let a = (1.0 - (b * b + c * c + d * d)).max(0.0).sqrt();
        let n = a * a + b * b + c * c + d * d;
        let s = if n > 0.0 { 2.0 / n } else { 0.0 };
        let r = [
            [1.0 - s * (c * c + d * d), s * (b * c - a * d), s * (b * d + a * c)],
            [s * (b * c + a * d), 1.0 - s * (b * b + d * d), s * (c * d - a * b)],
            [s * (b * d - a * c), s * (c * d + a * b), 1.0 - s * (b * b + c * c)],
        ];
        let qfac = if p[0] == -1.0 { -1.0 } else { 1.0 };
        let zoom = [p[1], p[2], p[3] * qfac];
        let t = [h.quatern_x, h.quatern_y, h.quatern_z].map(f64::from);
        let row = |i: usize| [r[i][0] * zoom[0], r[i][1] * zoom[1], r[i][2] * zoom[2], t[i]];
        [row(0), row(1), row(2), [0.0, 0.0, 0.0, 1.0]]
    } else {
        let zoom = [-p[1], p[2], p[3]];
        let t = [0, 1, 2].map(|k| -(dims[k] as f64 - 1.0) / 2.0 * zoom[k]);
        [
            [zoom[0], 0.0, 0.0, t[0]],
            [0.0, zoom[1], 0.0, t[1]],
            [0.0, 0.0, zoom[2], t[2]],
            [0.0, 0.0, 0.0, 1.0],
        ]
    };
    Affine::from_rows(rows).map_err(|e| err(format!("the header's affine: {e}")))
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::{read_voxels, VoxelOptions};
    use dexmorph::{GridStats, Progress, VoxelMode};

    /// The fields of a test header.
    #[derive(Clone)]
    pub(crate) struct Header {
        pub dim: [i16; 8],
        pub datatype: i16,
        pub bitpix: i16,
        pub pixdim: [f32; 8],
        pub scl: [f32; 2],
        pub qform_code: i16,
        pub sform_code: i16,
        pub quatern: [f32; 6],
        pub srow: [[f32; 4]; 3],
    }

    impl Header {
        pub(crate) fn u8(dims: [i16; 3]) -> Header {
            Header {
                dim: [3, dims[0], dims[1], dims[2], 1, 1, 1, 1],
                datatype: 2,
                bitpix: 8,
                pixdim: [1.0; 8],
                scl: [0.0, 0.0],
                qform_code: 0,
                sform_code: 0,
                quatern: [0.0; 6],
                srow: [[0.0; 4]; 3],
            }
        }

        /// A `.nii` file of this header and `data`, little-endian, written field by field at
        /// the offsets of the NIfTI-1 standard.
        pub(crate) fn file(&self, data: &[u8]) -> Vec<u8> {
            self.file_in(data, false)
        }

        /// [`Header::file`] in either byte order (`data` as given).
        pub(crate) fn file_in(&self, data: &[u8], big: bool) -> Vec<u8> {
            macro_rules! bytes {
                ($v:expr) => {
                    if big {
                        $v.to_be_bytes()
                    } else {
                        $v.to_le_bytes()
                    }
                };
            }
            let mut b = vec![0u8; 352];
            let put = |b: &mut Vec<u8>, at: usize, v: &[u8]| b[at..at + v.len()].copy_from_slice(v);
            put(&mut b, 0, &bytes!(348i32));
            for (k, d) in self.dim.iter().enumerate() {
                put(&mut b, 40 + 2 * k, &bytes!(d));
            }
            put(&mut b, 70, &bytes!(self.datatype));
            put(&mut b, 72, &bytes!(self.bitpix));
            for (k, p) in self.pixdim.iter().enumerate() {
                put(&mut b, 76 + 4 * k, &bytes!(p));
            }
            put(&mut b, 108, &bytes!(352f32));
            put(&mut b, 112, &bytes!(self.scl[0]));
            put(&mut b, 116, &bytes!(self.scl[1]));
            put(&mut b, 252, &bytes!(self.qform_code));
            put(&mut b, 254, &bytes!(self.sform_code));
            for (k, q) in self.quatern.iter().enumerate() {
                put(&mut b, 256 + 4 * k, &bytes!(q));
            }
            for (r, row) in self.srow.iter().enumerate() {
                for (k, x) in row.iter().enumerate() {
                    put(&mut b, 280 + 16 * r + 4 * k, &bytes!(x));
                }
            }
            put(&mut b, 344, b"n+1\0");
            b.extend_from_slice(data);
            b
        }
    }

    fn affine_of(header: &Header) -> [[f64; 4]; 4] {
        let dims = [1, 2, 3].map(|k| header.dim[k] as u8);
        let (_, a, _) = read(&header.file(&vec![0; dims.iter().map(|&d| d as usize).product()]))
            .map_err(|e| e.to_string())
            .unwrap();
        a.rows()
    }

    fn close(a: [[f64; 4]; 4], b: [[f64; 4]; 4]) -> bool {
        a.iter().flatten().zip(b.iter().flatten()).all(|(x, y)| (x - y).abs() < 1e-6)
    }

    #[test]
    fn the_affine_follows_nibabels_precedence() {
        let mut h = Header::u8([2, 3, 4]);
        h.pixdim = [1.0, 0.5, 0.5, 1.2, 1.0, 0.0, 0.0, 0.0];
        // Neither form: x mirrored, centred on the volume.
        let fallback = [
            [-0.5, 0.0, 0.0, 0.25],
            [0.0, 0.5, 0.0, -0.5],
            [0.0, 0.0, 1.2, -1.8],
            [0.0, 0.0, 0.0, 1.0],
        ];
        assert!(close(affine_of(&h), fallback), "{:?}", affine_of(&h));
        // qform: a quarter turn about z (b = c = 0, d = sin 45), qfac -1 mirrors k.
        h.qform_code = 1;
        h.pixdim[0] = -1.0;
        let s = std::f32::consts::FRAC_1_SQRT_2;
        h.quatern = [0.0, 0.0, s, 10.0, 20.0, 30.0];
        let qform = [
            [0.0, -0.5, 0.0, 10.0],
            [0.5, 0.0, 0.0, 20.0],
            [0.0, 0.0, -1.2, 30.0],
            [0.0, 0.0, 0.0, 1.0],
        ];
        assert!(close(affine_of(&h), qform), "{:?}", affine_of(&h));
        // sform wins when its code is set.
        h.sform_code = 2;
        h.srow = [[0.0, 0.0, 1.2, -5.0], [0.5, 0.0, 0.0, 6.0], [0.0, 0.5, 0.0, 7.0]];
        let sform = [
            [0.0, 0.0, 1.2, -5.0],
            [0.5, 0.0, 0.0, 6.0],
            [0.0, 0.5, 0.0, 7.0],
            [0.0, 0.0, 0.0, 1.0],
        ];
        assert!(close(affine_of(&h), sform));
    }

    #[test]
    fn reads_labels_thresholds_and_scaled_values() {
        let dir = tempfile::tempdir().unwrap();
        // i16 values v = i + 10 j + 100 k, big-endian would be the other byte order.
        let dims = [4i16, 3, 2];
        let mut h = Header::u8(dims);
        (h.datatype, h.bitpix) = (4, 16);
        h.sform_code = 1;
        h.srow = [[0.5, 0.0, 0.0, 1.0], [0.0, 0.5, 0.0, 2.0], [0.0, 0.0, 1.2, 3.0]];
        let mut data = Vec::new();
        for k in 0..2i16 {
            for j in 0..3i16 {
                for i in 0..4i16 {
                    data.extend((i + 10 * j + 100 * k).to_le_bytes());
                }
            }
        }
        let path = dir.path().join("v.nii");
        std::fs::write(&path, h.file(&data)).unwrap();
        let read = |o: VoxelOptions| read_voxels(&path, &o).unwrap();
        // Default: non-zero, all but voxel (0, 0, 0).
        assert_eq!(read(VoxelOptions::default()).inside_voxels(), 23);
        let v = read(VoxelOptions { label: Some(112.0), ..VoxelOptions::default() });
        assert_eq!(v.inside_voxels(), 1);
        let b = v.bbox();
        let centre = [0, 1, 2].map(|k| 0.5 * (b.min[k] + b.max[k]));
        let expected = [1.0 + 2.0 * 0.5, 2.0 + 0.5, 3.0 + 1.2];
        assert!((0..3).all(|k| (centre[k] - expected[k]).abs() < 1e-6), "{centre:?}");
        assert_eq!(
            read(VoxelOptions { threshold: Some(100.0), ..Default::default() }).inside_voxels(),
            12
        );
        // Scaled: value = 2 stored - 200 >= 0 for stored >= 100.
        h.scl = [2.0, -200.0];
        std::fs::write(&path, h.file(&data)).unwrap();
        assert_eq!(
            read(VoxelOptions { threshold: Some(0.0), ..Default::default() }).inside_voxels(),
            12
        );
        // Gzipped, as a level set; the native frame holds count x voxel volume for cubes.
        let gz = dir.path().join("v.nii.gz");
        let mut enc = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::fast());
        std::io::Write::write_all(&mut enc, &h.file(&data)).unwrap();
        std::fs::write(&gz, enc.finish().unwrap()).unwrap();
        let cubes = read_voxels(&gz, &VoxelOptions { threshold: Some(0.0), ..Default::default() });
        let cubes = cubes.unwrap();
        let f = cubes.native_frame().unwrap();
        let (grid, _) = cubes.sample(&f, &Progress::new()).unwrap();
        assert!((GridStats::of(&grid).volume - 12.0 * 0.3).abs() < 1e-6);
        let level =
            VoxelOptions { mode: VoxelMode::Levelset, threshold: Some(0.0), ..Default::default() };
        assert_eq!(read_voxels(&gz, &level).unwrap().mode(), VoxelMode::Levelset);
    }

    #[test]
    fn errors_are_one_line_and_say_what() {
        let mut h = Header::u8([2, 2, 2]);
        h.dim = [2, 4, 4, 1, 1, 1, 1, 1];
        let e = read(&h.file(&[0; 16])).unwrap_err().to_string();
        assert_eq!(e, "NIfTI: not a 3D volume (dim [4, 4]): a voxel volume has three axes");
        let mut h = Header::u8([2, 2, 2]);
        h.datatype = 32;
        let e = read(&h.file(&[0; 64])).unwrap_err().to_string();
        assert!(e.starts_with("NIfTI: unsupported datatype 32"), "{e}");
        let h = Header::u8([2, 2, 2]);
        let e = read(&h.file(&[0; 7])).unwrap_err().to_string();
        assert_eq!(e, "NIfTI: dimensions [2, 2, 2] need 8 bytes of data but the file holds 7");
        let mut four = Header::u8([2, 2, 2]);
        four.dim = [4, 2, 2, 2, 1, 1, 1, 1];
        assert!(read(&four.file(&[0; 8])).is_ok());
        // Big-endian: the header's byte order says how to read the samples.
        let mut be = Header::u8([2, 1, 1]);
        (be.datatype, be.bitpix) = (512, 16);
        let file = be.file_in(&[0x01, 0x00, 0x00, 0x02], true);
        let (a, _, _) = read(&file).unwrap();
        assert!(a.big_endian);
        let v = crate::read_voxels::voxels_from_bytes(
            &file,
            crate::read_voxels::VoxelFormat::Nifti,
            &VoxelOptions { label: Some(256.0), ..VoxelOptions::default() },
        )
        .unwrap();
        assert_eq!(v.inside_voxels(), 1);
        let good = h.file(&[1; 8]);
        for n in 0..good.len() {
            let _ = read(&good[..n]);
        }
    }
}
