//! Voxel volumes in: `.npy`, NIfTI-1 (`.nii`, `.nii.gz`) and NRRD (`.nrrd`) files read into a
//! [`dexmorph::Voxels`], chosen by extension ([`read_voxels`]).
//!
//! Every format becomes a raw array (dimensions, element type, byte order, bytes, memory
//! order) and an affine from index coordinates to the world; [`VoxelOptions`] then says how
//! values become a solid. Voxel `(i, j, k)` is the array's element `[i, j, k]` (as numpy and
//! nibabel index it): for NIfTI and NRRD the first axis varies fastest in the file, for
//! `.npy` the array's `fortran_order` says which does. The occupancy bits (or the values of a
//! level set) are made in parallel, a word of 64 voxels at a time.

use std::path::Path;

use dexmorph::{Affine, VoxelMode, Voxels};
use rayon::prelude::*;

use crate::IoError;

/// How the values of a voxel file become a solid.
///
/// For [`VoxelMode::Cubes`], a voxel is inside when its value equals `label`, else when it is
/// at least `threshold`, else (neither given) when it is non-zero (`true` for booleans). For
/// [`VoxelMode::Levelset`], the solid is where the trilinear interpolant of the values is at
/// least `threshold` (required), or, with `label`, where the interpolant of the indicator of
/// `value == label` is at least 1/2. Values are compared after a NIfTI file's scaling
/// (`scl_slope`, `scl_inter`).
///
/// `spacing` and `origin` give the geometry of an `.npy` array, which has none: voxel
/// `(i, j, k)` is centred at `origin + (i s_x, j s_y, k s_z)`; `spacing` is required there and
/// `origin` defaults to 0. For NIfTI and NRRD, which carry their geometry, giving either
/// replaces the header's with that same diagonal map (the other taken as 1 or 0).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct VoxelOptions {
    /// How the array is read.
    pub mode: VoxelMode,
    /// Inside at or above this value (the iso-value of a level set).
    pub threshold: Option<f64>,
    /// Inside where the value equals this label.
    pub label: Option<f64>,
    /// World size of a voxel along each index axis (positive, finite).
    pub spacing: Option<[f64; 3]>,
    /// World position of the centre of voxel `(0, 0, 0)`.
    pub origin: Option<[f64; 3]>,
}

/// Reads the voxel file at `path` as a solid, choosing the format by its extension (`.npy`,
/// `.nii`, `.nii.gz`, `.nrrd`, in any case); see [`VoxelOptions`] for what is inside.
pub fn read_voxels(path: &Path, options: &VoxelOptions) -> Result<Voxels, IoError> {
    let name = path.file_name().map(|n| n.to_string_lossy().to_ascii_lowercase());
    let name = name.unwrap_or_default();
    let format = if name.ends_with(".npy") {
        VoxelFormat::Npy
    } else if name.ends_with(".nii") || name.ends_with(".nii.gz") {
        VoxelFormat::Nifti
    } else if name.ends_with(".nrrd") {
        VoxelFormat::Nrrd
    } else {
        return Err(IoError::UnknownVoxelFormat(
            path.extension().map(|e| e.to_string_lossy().into_owned()).unwrap_or_default(),
        ));
    };
    check_options(options, format)?;
    let bytes =
        std::fs::read(path).map_err(|source| IoError::Read { path: path.to_path_buf(), source })?;
    voxels_from_bytes(&bytes, format, options)
}

/// The voxel formats [`read_voxels`] reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum VoxelFormat {
    Npy,
    Nifti,
    Nrrd,
}

/// Reads a voxel file of `format` from its bytes (a NIfTI file possibly gzipped).
pub(crate) fn voxels_from_bytes(
    bytes: &[u8],
    format: VoxelFormat,
    options: &VoxelOptions,
) -> Result<Voxels, IoError> {
    check_options(options, format)?;
    match format {
        VoxelFormat::Npy => {
            let array = crate::read_npy::read(bytes)?;
            let spacing = options.spacing.expect("checked above");
            let affine = diagonal(spacing, options.origin.unwrap_or([0.0; 3]))?;
            to_voxels(&array, affine, Scaling::default(), options)
        }
        VoxelFormat::Nifti => {
            let inflated;
            let bytes = if bytes.starts_with(&[0x1f, 0x8b]) {
                inflated = gunzip(bytes).map_err(|e| IoError::Nifti(format!("gzip: {e}")))?;
                &inflated[..]
            } else {
                bytes
            };
            let (array, affine, scaling) = crate::read_nifti::read(bytes)?;
            to_voxels(&array, geometry(affine, options)?, scaling, options)
        }
        VoxelFormat::Nrrd => {
            let (array, affine) = crate::read_nrrd::read(bytes)?;
            to_voxels(&array, geometry(affine, options)?, Scaling::default(), options)
        }
    }
}

/// Inflates a whole gzip stream.
pub(crate) fn gunzip(bytes: &[u8]) -> std::io::Result<Vec<u8>> {
    use std::io::Read;
    let mut out = Vec::new();
    flate2::read::MultiGzDecoder::new(bytes).read_to_end(&mut out)?;
    Ok(out)
}

fn check_options(options: &VoxelOptions, format: VoxelFormat) -> Result<(), IoError> {
    if format == VoxelFormat::Npy && options.spacing.is_none() {
        return Err(IoError::Voxels(
            "an .npy array has no geometry: give its voxel spacing".into(),
        ));
    }
    if options.label.is_some() && options.threshold.is_some() {
        return Err(IoError::Voxels("give a label or a threshold, not both".into()));
    }
    if options.mode == VoxelMode::Levelset && options.label.is_none() && options.threshold.is_none()
    {
        return Err(IoError::Voxels(
            "a level set needs a threshold (its iso-value) or a label".into(),
        ));
    }
    for (what, v) in [("threshold", options.threshold), ("label", options.label)] {
        if v.is_some_and(|v| !v.is_finite()) {
            return Err(IoError::Voxels(format!("the {what} must be finite")));
        }
    }
    if let Some(s) = options.spacing {
        if s.iter().any(|&c| !(c > 0.0 && c.is_finite())) {
            return Err(IoError::Voxels(format!("voxel spacing {s:?} must be positive")));
        }
    }
    if options.origin.is_some_and(|o| o.iter().any(|c| !c.is_finite())) {
        return Err(IoError::Voxels("the origin must be finite".into()));
    }
    Ok(())
}

/// The header's affine, or the diagonal one of the options when they give a geometry.
fn geometry(header: Affine, options: &VoxelOptions) -> Result<Affine, IoError> {
    if options.spacing.is_none() && options.origin.is_none() {
        return Ok(header);
    }
    diagonal(options.spacing.unwrap_or([1.0; 3]), options.origin.unwrap_or([0.0; 3]))
}

/// `index -> origin + spacing * index`.
fn diagonal(spacing: [f64; 3], origin: [f64; 3]) -> Result<Affine, IoError> {
    let [x, y, z] = spacing;
    let [a, b, c] = origin;
    Affine::from_rows([[x, 0.0, 0.0, a], [0.0, y, 0.0, b], [0.0, 0.0, z, c], [0.0, 0.0, 0.0, 1.0]])
        .map_err(|e| IoError::Voxels(e.to_string()))
}

/// The element types of voxel arrays.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Dtype {
    Bool,
    U8,
    I8,
    U16,
    I16,
    U32,
    I32,
    U64,
    I64,
    F32,
    F64,
}

impl Dtype {
    /// Bytes per element.
    pub(crate) fn size(self) -> usize {
        match self {
            Dtype::Bool | Dtype::U8 | Dtype::I8 => 1,
            Dtype::U16 | Dtype::I16 => 2,
            Dtype::U32 | Dtype::I32 | Dtype::F32 => 4,
            Dtype::U64 | Dtype::I64 | Dtype::F64 => 8,
        }
    }
}

/// A 3D array as stored in a file.
#[derive(Debug)]
pub(crate) struct RawArray<'a> {
    /// `[n_i, n_j, n_k]`.
    pub dims: [usize; 3],
    pub dtype: Dtype,
    pub big_endian: bool,
    /// Whether `k` varies fastest in `data` (C order); otherwise `i` does.
    pub c_order: bool,
    /// Exactly the elements.
    pub data: std::borrow::Cow<'a, [u8]>,
}

/// The number of elements of `dims` and their bytes, checked against `available` bytes:
/// `what` names the format in the errors.
pub(crate) fn array_size(
    dims: [usize; 3],
    dtype: Dtype,
    available: usize,
) -> Result<usize, String> {
    let n = dims.iter().try_fold(1usize, |n, &d| n.checked_mul(d));
    let bytes = n.and_then(|n| n.checked_mul(dtype.size()));
    match bytes {
        Some(b) if b <= available => Ok(b),
        Some(b) => Err(format!(
            "dimensions {dims:?} need {b} bytes of data but the file holds {available}"
        )),
        None => Err(format!("dimensions {dims:?} are too large")),
    }
}

/// A NIfTI file's value scaling, `value = slope * stored + inter` (the identity by default).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Scaling {
    pub slope: f64,
    pub inter: f64,
}

impl Default for Scaling {
    fn default() -> Scaling {
        Scaling { slope: 1.0, inter: 0.0 }
    }
}

/// An element read from its bytes as `f64`.
trait Element: Copy {
    const SIZE: usize;
    fn read(bytes: &[u8], big_endian: bool) -> f64;
}

macro_rules! element {
    ($t:ty) => {
        impl Element for $t {
            const SIZE: usize = std::mem::size_of::<$t>();
            #[inline(always)]
            fn read(bytes: &[u8], big_endian: bool) -> f64 {
                let b = bytes.try_into().expect("one element");
                (if big_endian { <$t>::from_be_bytes(b) } else { <$t>::from_le_bytes(b) }) as f64
            }
        }
    };
}
element!(u8);
element!(i8);
element!(u16);
element!(i16);
element!(u32);
element!(i32);
element!(u64);
element!(i64);
element!(f32);
element!(f64);

/// Voxels per parallel task (a multiple of 64: tasks own whole words).
const TASK: usize = 64 * 1024;

/// For each voxel in index order (`i` fastest), the offset of its element in the array.
struct Order {
    dims: [usize; 3],
    c_order: bool,
}

impl Order {
    /// Calls `f(voxel, element)` for the voxels `start..end`, in order.
    #[inline(always)]
    fn each(&self, start: usize, end: usize, mut f: impl FnMut(usize, usize)) {
        let [ni, nj, nk] = self.dims;
        if !self.c_order {
            (start..end).for_each(|n| f(n, n));
            return;
        }
        let (mut i, mut j, mut k) = (start % ni, (start / ni) % nj, start / (ni * nj));
        for n in start..end {
            f(n, (i * nj + j) * nk + k);
            i += 1;
            if i == ni {
                i = 0;
                j += 1;
                if j == nj {
                    j = 0;
                    k += 1;
                }
            }
        }
    }
}

/// The occupancy words of `inside(value)` over the array, in parallel. One-byte elements go
/// through a table of the 256 answers.
fn occupancy<T: Element>(array: &RawArray<'_>, inside: impl Fn(f64) -> bool + Sync) -> Vec<u64> {
    let table: Option<[bool; 256]> =
        (T::SIZE == 1).then(|| std::array::from_fn(|b| inside(T::read(&[b as u8], false))));
    let test = |bytes: &[u8]| match &table {
        Some(t) => t[usize::from(bytes[0])],
        None => inside(T::read(bytes, array.big_endian)),
    };
    let order = Order { dims: array.dims, c_order: array.c_order };
    let n: usize = array.dims.iter().product();
    let data = &array.data[..];
    let mut words = vec![0u64; n.div_ceil(64)];
    words.par_chunks_mut(TASK / 64).enumerate().for_each(|(task, chunk)| {
        let start = task * TASK;
        let end = (start + TASK).min(n);
        if array.c_order {
            order.each(start, end, |voxel, element| {
                let at = element * T::SIZE;
                if test(&data[at..at + T::SIZE]) {
                    chunk[(voxel - start) / 64] |= 1 << (voxel % 64);
                }
            });
        } else {
            // Voxel order is element order: a word from 64 consecutive elements.
            let bytes = &data[start * T::SIZE..end * T::SIZE];
            for (word, elements) in chunk.iter_mut().zip(bytes.chunks(64 * T::SIZE)) {
                *word = elements
                    .chunks_exact(T::SIZE)
                    .enumerate()
                    .fold(0, |w, (b, e)| w | u64::from(test(e)) << b);
            }
        }
    });
    words
}

/// The values `value(v)` over the array in voxel order, in parallel.
fn values<T: Element>(array: &RawArray<'_>, value: impl Fn(f64) -> f32 + Sync) -> Vec<f32> {
    let order = Order { dims: array.dims, c_order: array.c_order };
    let n: usize = array.dims.iter().product();
    let (data, big) = (&array.data[..], array.big_endian);
    let mut out = vec![0f32; n];
    out.par_chunks_mut(TASK).enumerate().for_each(|(task, chunk)| {
        let start = task * TASK;
        order.each(start, start + chunk.len(), |voxel, element| {
            let at = element * T::SIZE;
            chunk[voxel - start] = value(T::read(&data[at..at + T::SIZE], big));
        });
    });
    out
}

/// Calls `$f::<T>` for the element type of `$array`.
macro_rules! by_dtype {
    ($array:expr, $f:ident, $($arg:expr),*) => {
        match $array.dtype {
            Dtype::Bool | Dtype::U8 => $f::<u8>($array, $($arg),*),
            Dtype::I8 => $f::<i8>($array, $($arg),*),
            Dtype::U16 => $f::<u16>($array, $($arg),*),
            Dtype::I16 => $f::<i16>($array, $($arg),*),
            Dtype::U32 => $f::<u32>($array, $($arg),*),
            Dtype::I32 => $f::<i32>($array, $($arg),*),
            Dtype::U64 => $f::<u64>($array, $($arg),*),
            Dtype::I64 => $f::<i64>($array, $($arg),*),
            Dtype::F32 => $f::<f32>($array, $($arg),*),
            Dtype::F64 => $f::<f64>($array, $($arg),*),
        }
    };
}

/// The solid of `array` under `affine` as `options` read it.
fn to_voxels(
    array: &RawArray<'_>,
    affine: Affine,
    scaling: Scaling,
    options: &VoxelOptions,
) -> Result<Voxels, IoError> {
    let Scaling { slope, inter } = scaling;
    let scaled = move |raw: f64| slope * raw + inter;
    let made = match options.mode {
        VoxelMode::Cubes => {
            let bits = match (options.label, options.threshold) {
                (Some(label), _) => by_dtype!(array, occupancy, |v| scaled(v) == label),
                (None, Some(t)) => by_dtype!(array, occupancy, |v| scaled(v) >= t),
                (None, None) => by_dtype!(array, occupancy, |v| scaled(v) != 0.0),
            };
            Voxels::cubes(array.dims, bits, affine)
        }
        VoxelMode::Levelset => {
            let (values, iso) = match (options.label, options.threshold) {
                (Some(label), _) => {
                    (by_dtype!(array, values, |v| f32::from(u8::from(scaled(v) == label))), 0.5)
                }
                (None, t) => {
                    let t = t.expect("a level set has a threshold (checked)");
                    (by_dtype!(array, values, |v| scaled(v) as f32), t as f32)
                }
            };
            Voxels::levelset(array.dims, values, iso, affine)
        }
    };
    made.map_err(|e| IoError::Voxels(e.to_string()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::borrow::Cow;

    fn array(dims: [usize; 3], c_order: bool, data: Vec<u8>, dtype: Dtype) -> RawArray<'static> {
        RawArray { dims, dtype, big_endian: false, c_order, data: Cow::Owned(data) }
    }

    #[test]
    fn c_order_arrays_are_transposed_to_i_fastest() {
        // Element [i, j, k] = 100 i + 10 j + k, stored k fastest.
        let dims = [3, 4, 5];
        let mut data = Vec::new();
        for i in 0..3u8 {
            for j in 0..4u8 {
                for k in 0..5u8 {
                    data.push(100 * i + 10 * j + k);
                }
            }
        }
        let a = array(dims, true, data, Dtype::U8);
        let v = values::<u8>(&a, |x| x as f32);
        for k in 0..5 {
            for j in 0..4 {
                for i in 0..3 {
                    assert_eq!(v[i + 3 * (j + 4 * k)], (100 * i + 10 * j + k) as f32);
                }
            }
        }
        let bits = occupancy::<u8>(&a, |x| x == 121.0);
        let n = 1 + 3 * (2 + 4);
        assert_eq!(bits, vec![1u64 << n]);
    }

    #[test]
    fn options_are_checked_in_one_line() {
        let npy = VoxelOptions::default();
        let e = check_options(&npy, VoxelFormat::Npy).unwrap_err().to_string();
        assert_eq!(e, "voxels: an .npy array has no geometry: give its voxel spacing");
        let both = VoxelOptions { label: Some(1.0), threshold: Some(2.0), ..npy };
        assert!(check_options(&both, VoxelFormat::Nifti).is_err());
        let level = VoxelOptions { mode: VoxelMode::Levelset, ..npy };
        assert!(check_options(&level, VoxelFormat::Nrrd).is_err());
        let bad = VoxelOptions { spacing: Some([1.0, 0.0, 1.0]), ..npy };
        assert!(check_options(&bad, VoxelFormat::Npy).is_err());
        let e = read_voxels(Path::new("a/volume.mha"), &npy).unwrap_err().to_string();
        assert_eq!(e, "unknown voxel format '.mha' (expected .npy, .nii, .nii.gz or .nrrd)");
    }
}
