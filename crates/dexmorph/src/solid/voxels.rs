//! Voxel solids: a 3D array of samples mapped into the world by an affine map.
//!
//! Samples are indexed `(i, j, k)`, `i` fastest in memory (sample `i + n_x (j + n_y k)`). The
//! affine `index_to_world` maps index coordinates to the world and sends the index point
//! `(i, j, k)` to the *centre* of voxel `(i, j, k)` (the NIfTI convention). Voxel `(i, j, k)`
//! is the cube `[i - 1/2, i + 1/2] x [j - 1/2, j + 1/2] x [k - 1/2, k + 1/2]` of index space;
//! in the world it is that cube's image, a parallelepiped.
//!
//! Two readings of the array ([`VoxelMode`]):
//! - [`Voxels::cubes`]: an occupancy bit per voxel; the solid is the union of the inside
//!   voxels' parallelepipeds. Along any ray it is sampled exactly: the ray is mapped into
//!   index space, where it is a line, and the cells it crosses are visited in order (3D DDA,
//!   Amanatides and Woo, "A fast voxel traversal algorithm", Eurographics 1987); runs of inside
//!   cells become intervals whose ends are the line's crossings of the cells' faces, computed
//!   in `f64` and rounded once to `f32`. A ray that stays in one column of cells (as the
//!   rays of [`Voxels::native_frame`] do) reads the column's runs directly.
//! - [`Voxels::levelset`]: a value per voxel centre; the solid is where the trilinear
//!   interpolant of the values is at least `iso`, within the hull of the centres (the box
//!   `[0, n_x - 1] x [0, n_y - 1] x [0, n_z - 1]` of index space). Along a line the interpolant
//!   in each cell between eight centres is a cubic in the depth; it is split at the roots of
//!   its derivative into monotone pieces, and each sign change is found by bisection to the
//!   `f32` precision of the depth. Every crossing of the iso-surface is found, however close
//!   two of them are (no sampling step).
//!
//! Under [`Voxels::mapped`] the solid `S` becomes `{A p : p in S}`: the maps compose, any
//! invertible affine (shear included).

use std::sync::Arc;

use crate::error::{Error, Result};
use crate::geometry::{cross, dot, norm, Aabb, Vec3};
use crate::grid::dexel_grid::DexelGrid;
use crate::grid::frame::Frame;
use crate::progress::Progress;
use crate::sample::sample_voxels::sample_voxels;
use crate::solid::scene::Affine;

/// How a voxel array becomes a solid.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum VoxelMode {
    /// Each voxel inside is the cube (under the affine, the parallelepiped) it stands for.
    #[default]
    Cubes,
    /// The iso-surface of the trilinear interpolant of the samples.
    Levelset,
}

/// The samples of a voxel solid, shared between its mapped copies.
pub(crate) enum VoxelData {
    /// Occupancy bits: voxel `n` is inside when bit `n % 64` of word `n / 64` is set.
    Bits(Vec<u64>),
    /// Values at the voxel centres and the iso-value: inside where the interpolant is `>= iso`.
    Values(Vec<f32>, f32),
}

impl std::fmt::Debug for VoxelData {
    /// The sizes, not the samples (a volume holds millions).
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            VoxelData::Bits(b) => write!(f, "Bits({} words)", b.len()),
            VoxelData::Values(v, iso) => write!(f, "Values({} values, iso {iso})", v.len()),
        }
    }
}

/// A point map `p -> l p + t` without the checks of [`Affine`] (the inverse of a checked one).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Map {
    pub(crate) l: [[f64; 3]; 3],
    pub(crate) t: Vec3,
}

impl Map {
    fn of(a: &Affine) -> Map {
        let r = a.rows();
        Map { l: [0, 1, 2].map(|i| [r[i][0], r[i][1], r[i][2]]), t: [r[0][3], r[1][3], r[2][3]] }
    }

    /// The image of a point.
    pub(crate) fn apply(&self, p: Vec3) -> Vec3 {
        [0, 1, 2].map(|i| dot(self.l[i], p) + self.t[i])
    }

    /// The image of a vector.
    pub(crate) fn apply_linear(&self, v: Vec3) -> Vec3 {
        [0, 1, 2].map(|i| dot(self.l[i], v))
    }

    fn det(&self) -> f64 {
        dot(self.l[0], cross(self.l[1], self.l[2]))
    }

    /// The inverse map, by cofactors; the determinant must be non-zero.
    fn inverse(&self) -> Map {
        let [a, b, c] = self.l;
        let d = self.det();
        // The rows of the inverse are the columns of the adjugate over the determinant.
        let (x, y, z) = (cross(b, c), cross(c, a), cross(a, b));
        let l = [0, 1, 2].map(|i| [x[i] / d, y[i] / d, z[i] / d]);
        let m = Map { l, t: [0.0; 3] };
        let t = m.apply_linear(self.t).map(|c| -c);
        Map { l, t }
    }

    /// Column `k` of the linear part: the image of index axis `k`.
    fn column(&self, k: usize) -> Vec3 {
        [self.l[0][k], self.l[1][k], self.l[2][k]]
    }
}

/// A voxel solid; see the module documentation.
#[derive(Debug, Clone)]
pub struct Voxels {
    dims: [usize; 3],
    data: Arc<VoxelData>,
    index_to_world: Affine,
    world_to_index: Map,
    /// Voxels inside (bits set) or samples at least the iso-value.
    inside: u64,
    /// The index box of the solid (corners in index coordinates), empty when nothing is inside.
    index_box: Aabb,
}

/// What sampling a voxel solid did.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct VoxelReport {
    /// Voxels inside: occupied voxels ([`VoxelMode::Cubes`]) or samples at least the
    /// iso-value ([`VoxelMode::Levelset`]).
    pub inside_voxels: u64,
    /// How the array was read.
    pub mode: VoxelMode,
    /// Cells the rays visited (their sum over all rays).
    pub cells_visited: u64,
    /// Rays that crossed the solid's index box.
    pub rays_crossing: u64,
}

/// The number of voxels of `dims`, checked: each at least 1, the product addressable.
fn voxel_count(dims: [usize; 3]) -> Result<usize> {
    if dims.contains(&0) {
        return Err(Error::InvalidParameter(format!("voxel dimensions {dims:?} must be positive")));
    }
    dims.iter()
        .try_fold(1usize, |n, &d| n.checked_mul(d))
        .filter(|&n| n < (1usize << 62))
        .ok_or_else(|| {
            Error::ResourceLimit(format!("voxel dimensions {dims:?} hold too many voxels"))
        })
}

/// `affine` as a map index -> world and its inverse, failing when it is singular.
fn checked_maps(affine: &Affine) -> Result<Map> {
    let m = Map::of(affine);
    let size = m.l.iter().flatten().fold(0.0f64, |a, c| a.max(c.abs()));
    let d = m.det();
    if !(d.is_finite() && d.abs() > 1e-12 * size.powi(3)) || m.t.iter().any(|c| !c.is_finite()) {
        return Err(Error::InvalidParameter(
            "a voxel affine must be finite and invertible (its matrix is singular)".into(),
        ));
    }
    Ok(m.inverse())
}

/// Counts the bits set in `bits` (a `dims` array) and the index range of the set voxels, row
/// by row in parallel: `(count, [min, max])`, or `None` for the range when no bit is set.
fn bits_extent(dims: [usize; 3], bits: &[u64]) -> (u64, Option<[[usize; 3]; 2]>) {
    use rayon::prelude::*;
    let [nx, ny, nz] = dims;
    (0..ny * nz)
        .into_par_iter()
        .map(|row| {
            let start = row * nx;
            let (count, first, last) = row_bits(bits, start, start + nx);
            let range = first.map(|f| {
                let (j, k) = (row % ny, row / ny);
                [[f - start, j, k], [last - start, j, k]]
            });
            (count, range)
        })
        .reduce(|| (0, None), merge_extents)
}

/// The samples at least `iso` in `values` (a `dims` array): their count and index range, row
/// by row in parallel, as [`bits_extent`].
fn values_extent(dims: [usize; 3], values: &[f32], iso: f32) -> (u64, Option<[[usize; 3]; 2]>) {
    use rayon::prelude::*;
    let [nx, ny, _] = dims;
    values
        .par_chunks(nx)
        .enumerate()
        .map(|(row, v)| {
            let first = v.iter().position(|&x| x >= iso);
            let count = v.iter().filter(|&&x| x >= iso).count() as u64;
            let range = first.map(|f| {
                let last = v.iter().rposition(|&x| x >= iso).expect("one at least");
                let (j, k) = (row % ny, row / ny);
                [[f, j, k], [last, j, k]]
            });
            (count, range)
        })
        .reduce(|| (0, None), merge_extents)
}

/// Two `(count, index range)` pairs of [`bits_extent`] combined.
fn merge_extents(
    a: (u64, Option<[[usize; 3]; 2]>),
    b: (u64, Option<[[usize; 3]; 2]>),
) -> (u64, Option<[[usize; 3]; 2]>) {
    let range = match (a.1, b.1) {
        (Some(p), Some(q)) => {
            Some([[0, 1, 2].map(|k| p[0][k].min(q[0][k])), [0, 1, 2].map(|k| p[1][k].max(q[1][k]))])
        }
        (p, q) => p.or(q),
    };
    (a.0 + b.0, range)
}

/// The bits set in `bits[start..end)`: their count, the first and the last.
fn row_bits(bits: &[u64], start: usize, end: usize) -> (u64, Option<usize>, usize) {
    let (mut count, mut first, mut last) = (0u64, None, 0usize);
    let mut at = start;
    while at < end {
        let (word, bit) = (at / 64, at % 64);
        let take = (64 - bit).min(end - at);
        let mask = if take == 64 { u64::MAX } else { ((1u64 << take) - 1) << bit };
        let w = bits[word] & mask;
        if w != 0 {
            count += u64::from(w.count_ones());
            if first.is_none() {
                first = Some(word * 64 + w.trailing_zeros() as usize);
            }
            last = word * 64 + 63 - w.leading_zeros() as usize;
        }
        at += take;
    }
    (count, first, last)
}

impl Voxels {
    /// A solid of cubes from occupancy bits: voxel `n = i + n_x (j + n_y k)` is inside when
    /// bit `n % 64` of `bits[n / 64]` is set. `bits` must hold exactly `ceil(n / 64)` words for
    /// the `n` voxels of `dims`; bits past the last voxel are ignored. `index_to_world` maps
    /// voxel centres (index points) to the world and must be invertible.
    pub fn cubes(dims: [usize; 3], mut bits: Vec<u64>, index_to_world: Affine) -> Result<Voxels> {
        let n = voxel_count(dims)?;
        if bits.len() != n.div_ceil(64) {
            return Err(Error::InvalidParameter(format!(
                "{} occupancy words for {n} voxels (expected {})",
                bits.len(),
                n.div_ceil(64)
            )));
        }
        if n % 64 != 0 {
            *bits.last_mut().expect("at least one voxel") &= (1u64 << (n % 64)) - 1;
        }
        let world_to_index = checked_maps(&index_to_world)?;
        let (inside, range) = bits_extent(dims, &bits);
        let index_box = match range {
            Some([lo, hi]) => {
                Aabb { min: lo.map(|c| c as f64 - 0.5), max: hi.map(|c| c as f64 + 0.5) }
            }
            None => Aabb::empty(),
        };
        Ok(Voxels {
            dims,
            data: Arc::new(VoxelData::Bits(bits)),
            index_to_world,
            world_to_index,
            inside,
            index_box,
        })
    }

    /// A solid of cubes from one flag per voxel, `i` fastest ([`Voxels::cubes`] packs them).
    pub fn cubes_from_mask(
        dims: [usize; 3],
        mask: &[bool],
        index_to_world: Affine,
    ) -> Result<Voxels> {
        let n = voxel_count(dims)?;
        if mask.len() != n {
            return Err(Error::InvalidParameter(format!(
                "{} flags for voxel dimensions {dims:?} ({n} voxels)",
                mask.len()
            )));
        }
        Voxels::cubes(dims, pack_bits(mask), index_to_world)
    }

    /// A level-set solid: `values` at the voxel centres, `i` fastest, all finite; the solid is
    /// where their trilinear interpolant is at least `iso` (finite), within the hull of the
    /// centres. Each dimension must be at least 2 (the hull has a volume).
    pub fn levelset(
        dims: [usize; 3],
        values: Vec<f32>,
        iso: f32,
        index_to_world: Affine,
    ) -> Result<Voxels> {
        let n = voxel_count(dims)?;
        if dims.iter().any(|&d| d < 2) {
            return Err(Error::InvalidParameter(format!(
                "a level set needs at least 2 samples along each axis, got {dims:?}"
            )));
        }
        if values.len() != n {
            return Err(Error::InvalidParameter(format!(
                "{} values for voxel dimensions {dims:?} ({n} voxels)",
                values.len()
            )));
        }
        if !iso.is_finite() {
            return Err(Error::InvalidParameter(format!("iso-value {iso} must be finite")));
        }
        if let Some(at) = values.iter().position(|v| !v.is_finite()) {
            return Err(Error::InvalidParameter(format!(
                "voxel value {} at index {at} is not finite",
                values[at]
            )));
        }
        let world_to_index = checked_maps(&index_to_world)?;
        let (inside, range) = values_extent(dims, &values, iso);
        let (lo, hi) = range.map_or(([0; 3], [0; 3]), |[lo, hi]| (lo, hi));
        // The interpolant is below iso in every cell with all eight corners below it: the
        // solid lies in the cells around the samples at least iso.
        let index_box = if inside == 0 {
            Aabb::empty()
        } else {
            Aabb {
                min: lo.map(|c| c.saturating_sub(1) as f64),
                max: [0, 1, 2].map(|k| (hi[k] + 1).min(dims[k] - 1) as f64),
            }
        };
        Ok(Voxels {
            dims,
            data: Arc::new(VoxelData::Values(values, iso)),
            index_to_world,
            world_to_index,
            inside,
            index_box,
        })
    }

    /// The array's dimensions `[n_x, n_y, n_z]`.
    pub fn dims(&self) -> [usize; 3] {
        self.dims
    }

    /// How the array is read.
    pub fn mode(&self) -> VoxelMode {
        match *self.data {
            VoxelData::Bits(_) => VoxelMode::Cubes,
            VoxelData::Values(..) => VoxelMode::Levelset,
        }
    }

    /// The map from index coordinates (voxel centres at integer points) to the world.
    pub fn index_to_world(&self) -> &Affine {
        &self.index_to_world
    }

    /// Voxels inside: occupied voxels, or samples at least the iso-value.
    pub fn inside_voxels(&self) -> u64 {
        self.inside
    }

    /// The world volume of one voxel, `|det|` of the affine's linear part.
    pub fn voxel_volume(&self) -> f64 {
        Map::of(&self.index_to_world).det().abs()
    }

    /// The spacing to sample the solid at: the shortest world length of a voxel's edges.
    pub fn spacing(&self) -> f64 {
        let m = Map::of(&self.index_to_world);
        (0..3).map(|k| norm(m.column(k))).fold(f64::INFINITY, f64::min)
    }

    /// The bounding box of the solid in world coordinates: the image of the index box around
    /// the inside voxels (cubes) or of the cells that may hold the solid (level set); empty
    /// when nothing is inside.
    pub fn bbox(&self) -> Aabb {
        self.index_to_world.bbox(&self.index_box)
    }

    /// The solid mapped by `affine` (checked invertible by its maker): the image of every
    /// point under `affine`, the maps composed.
    pub fn mapped(&self, affine: &Affine) -> Voxels {
        let index_to_world = self.index_to_world.then(affine);
        let world_to_index = Map::of(&index_to_world).inverse();
        Voxels { index_to_world, world_to_index, ..self.clone() }
    }

    /// The frame whose rays run along one index axis through the voxel centres, one ray per
    /// column of voxels, depth 0 on the array's front face and the spacing the voxels'
    /// lateral edge: in it the grid of a cube solid holds exactly the inside voxels' volume.
    ///
    /// It exists when the affine's linear part has orthogonal columns (a rotation, or mirror,
    /// times a diagonal scale, to 1e-6 relative as `f32` headers store it) and two of them of
    /// equal length (to 1e-6); the rays then run along the third. Of several candidates, the
    /// axis with the largest spacing is taken, the last of equal ones (`z` for isotropic
    /// voxels). `None` otherwise.
    pub fn native_frame(&self) -> Option<Frame> {
        let m = Map::of(&self.index_to_world);
        let c = [0, 1, 2].map(|k| m.column(k));
        let s = c.map(norm);
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-6 * a.abs().max(b.abs());
        let orthogonal = (0..3).all(|a| {
            let b = (a + 1) % 3;
            dot(c[a], c[b]).abs() <= 1e-6 * s[a] * s[b]
        });
        if !orthogonal {
            return None;
        }
        let axis = (0..3)
            .filter(|&a| close(s[(a + 1) % 3], s[(a + 2) % 3]))
            .max_by(|&a, &b| s[a].total_cmp(&s[b]).then(a.cmp(&b)))?;
        let (b, cc) = ((axis + 1) % 3, (axis + 2) % 3);
        let v = c[axis].map(|x| x / s[axis]);
        // Orthonormalized: the columns are orthogonal to `f32` precision only.
        let ub = c[b].map(|x| x / s[b]);
        let ub = {
            let p = dot(ub, v);
            let r = [0, 1, 2].map(|k| ub[k] - p * v[k]);
            r.map(|x| x / norm(r))
        };
        let delta = s[b];
        // With index space right-handed, `u` follows index axis `b` and `w` axis `c`;
        // mirrored, `u` follows `c` and `w` follows `b` (`u x w = v` either way).
        let (u, w, nu, nw) = if dot(cross(c[b], c[cc]), c[axis]) > 0.0 {
            (ub, cross(v, ub), self.dims[b], self.dims[cc])
        } else {
            (cross(ub, v), ub, self.dims[cc], self.dims[b])
        };
        // Ray (0, 0) passes the centre of the first column: the frame's corner is the array's
        // corner at index (-1/2, -1/2, -1/2) shifted onto the axis' front face.
        let corner = self.index_to_world.apply([-0.5; 3]);
        Frame::new(v, u, w, corner, delta, nu, nw).ok()
    }

    /// The solid sampled along the rays of `frame` (see the module documentation); fails
    /// with [`Error::Cancelled`] when `progress` is cancelled.
    pub fn sample(&self, frame: &Frame, progress: &Progress) -> Result<(DexelGrid, VoxelReport)> {
        sample_voxels(self, frame, progress)
    }

    pub(crate) fn data(&self) -> &VoxelData {
        &self.data
    }

    pub(crate) fn world_to_index(&self) -> &Map {
        &self.world_to_index
    }

    pub(crate) fn index_box(&self) -> &Aabb {
        &self.index_box
    }
}

/// Packs one flag per voxel into occupancy words as [`Voxels::cubes`] reads them.
pub fn pack_bits(mask: &[bool]) -> Vec<u64> {
    mask.chunks(64)
        .map(|c| c.iter().enumerate().fold(0u64, |w, (b, &f)| w | (u64::from(f) << b)))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::stats::GridStats;

    /// A deterministic pseudo-random mask (a linear congruential generator).
    fn mask(n: usize, seed: u64, density: f64) -> Vec<bool> {
        let mut s = seed;
        (0..n)
            .map(|_| {
                s = s
                    .wrapping_mul(6_364_136_223_846_793_005)
                    .wrapping_add(1_442_695_040_888_963_407);
                ((s >> 11) as f64 / (1u64 << 53) as f64) < density
            })
            .collect()
    }

    /// Spacing 0.5 x 0.5 x 1.2, rotated, translated.
    fn anisotropic() -> Affine {
        Affine::scale([0.5, 0.5, 1.2])
            .then(&Affine::rotate_degrees([20.0, -35.0, 50.0]))
            .then(&Affine::translate([3.0, -1.0, 2.5]))
    }

    #[test]
    fn constructors_check_their_input() {
        let id = Affine::identity();
        assert!(Voxels::cubes([0, 1, 1], vec![], id).is_err());
        assert!(Voxels::cubes([2, 2, 2], vec![0, 0], id).is_err());
        assert!(Voxels::cubes([2, 2, 2], vec![1], Affine::scale([1.0, 0.0, 1.0])).is_err());
        assert!(Voxels::cubes_from_mask([2, 2, 2], &[true; 7], id).is_err());
        assert!(Voxels::levelset([2, 2, 1], vec![0.0; 4], 0.0, id).is_err());
        assert!(Voxels::levelset([2, 2, 2], vec![0.0; 7], 0.0, id).is_err());
        assert!(Voxels::levelset([2, 2, 2], vec![f32::NAN; 8], 0.0, id).is_err());
        assert!(Voxels::levelset([2, 2, 2], vec![0.0; 8], f32::INFINITY, id).is_err());
        // Bits past the last voxel are ignored.
        let v = Voxels::cubes([3, 1, 1], vec![u64::MAX], id).unwrap();
        assert_eq!(v.inside_voxels(), 3);
        assert_eq!(v.mode(), VoxelMode::Cubes);
        assert!(format!("{v:?}").contains("Bits(1 words)"));
        let values = vec![0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0];
        let level = Voxels::levelset([2, 2, 3], values, 0.5, id).unwrap();
        assert_eq!(level.inside_voxels(), 1);
        // The cells around sample (0, 0, 2): the hull's last two layers of cells.
        assert_eq!((level.bbox().min, level.bbox().max), ([0.0, 0.0, 1.0], [1.0, 1.0, 2.0]));
    }

    #[test]
    fn a_known_voxel_lands_where_the_affine_sends_its_centre() {
        let a = anisotropic();
        let dims = [4, 3, 5];
        let mut flags = vec![false; 60];
        flags[2 + 4 * (1 + 3 * 3)] = true;
        let v = Voxels::cubes_from_mask(dims, &flags, a).unwrap();
        let centre = a.apply([2.0, 1.0, 3.0]);
        let b = v.bbox();
        for (k, c) in centre.iter().enumerate() {
            assert!((0.5 * (b.min[k] + b.max[k]) - c).abs() < 1e-12, "{b:?}");
        }
        assert!((v.voxel_volume() - 0.3).abs() < 1e-12);
        assert!((v.spacing() - 0.5).abs() < 1e-12);
        // In the native frame (rays along index z, 0.5 apart), the voxel is one interval of
        // length 1.2 on the ray through its column, centred on the centre's depth.
        let f = v.native_frame().unwrap();
        assert_eq!((f.nu(), f.nw(), f.delta()), (4, 3, 0.5));
        let (grid, report) = v.sample(&f, &Progress::new()).unwrap();
        assert_eq!((grid.intervals(), report.inside_voxels), (1, 1));
        let ray = grid.ray(f.nu() + 2);
        let (x, y, z) = f.to_local(centre);
        assert!((x - 2.0).abs() < 1e-9 && (y - 1.0).abs() < 1e-9, "{x} {y}");
        assert!((f64::from(ray[1] - ray[0]) - 1.2).abs() < 1e-6);
        assert!((0.5 * f64::from(ray[0] + ray[1]) - z).abs() < 1e-6);
    }

    #[test]
    fn native_frame_volume_is_the_count_of_voxels() {
        let dims = [9, 7, 6];
        let flags = mask(9 * 7 * 6, 3, 0.4);
        let count = flags.iter().filter(|&&f| f).count() as f64;
        // Mirrored and not: both handednesses of index space.
        for a in [anisotropic(), Affine::scale([-0.5, 0.5, 1.2]).then(&anisotropic())] {
            let v = Voxels::cubes_from_mask(dims, &flags, a).unwrap();
            let f = v.native_frame().unwrap();
            let (grid, _) = v.sample(&f, &Progress::new()).unwrap();
            let volume = GridStats::of(&grid).volume;
            let exact = count * v.voxel_volume();
            assert!((volume - exact).abs() <= 1e-6 * exact, "{volume} vs {exact}");
        }
        // Rays along index x (the lateral spacings equal), whose columns are read by words.
        let rot = Affine::rotate_degrees([0.0, 90.0, 0.0]);
        let a = Affine::scale([0.6, 0.3, 0.3]).then(&rot);
        let v = Voxels::cubes_from_mask(dims, &flags, a).unwrap();
        let f = v.native_frame().unwrap();
        assert_eq!(f.direction(), [0.0, 0.0, -1.0]);
        let (grid, report) = v.sample(&f, &Progress::new()).unwrap();
        let exact = count * 0.054;
        assert!((GridStats::of(&grid).volume - exact).abs() < 1e-6 * exact);
        assert_eq!(report.cells_visited as usize, grid.rays() * 9, "one column per ray");
        // No native frame for unequal lateral spacings or a shear.
        let uneven = Voxels::cubes_from_mask(dims, &flags, Affine::scale([1.0, 2.0, 3.0]));
        assert!(uneven.unwrap().native_frame().is_none());
        let shear = Affine::from_rows([
            [1.0, 0.5, 0.0, 0.0],
            [0.0, 1.0, 0.0, 0.0],
            [0.0, 0.0, 1.0, 0.0],
            [0.0, 0.0, 0.0, 1.0],
        ])
        .unwrap();
        let sheared = Voxels::cubes_from_mask(dims, &flags, shear).unwrap();
        assert!(sheared.native_frame().is_none());
    }

    /// Whether world point `p` is in an inside voxel (by rounding its index coordinates), or
    /// `None` when it is within `eps` of a voxel face.
    fn brute_cubes(v: &Voxels, flags: &[bool], p: Vec3, eps: f64) -> Option<bool> {
        let q = v.world_to_index().apply(p);
        if q.iter().any(|&c| ((c + 0.5) - (c + 0.5).round()).abs() < eps) {
            return None;
        }
        let c = q.map(|c| (c + 0.5).floor());
        let d = v.dims().map(|n| n as f64);
        if (0..3).any(|k| c[k] < 0.0 || c[k] >= d[k]) {
            return Some(false);
        }
        let [i, j, k] = c.map(|x| x as usize);
        Some(flags[i + v.dims()[0] * (j + v.dims()[1] * k)])
    }

    fn contains(ray: &[f32], t: f64) -> bool {
        ray.chunks_exact(2).any(|p| f64::from(p[0]) <= t && t <= f64::from(p[1]))
    }

    #[test]
    fn oblique_rays_agree_with_point_membership_and_the_volume() {
        let dims = [8, 6, 7];
        let flags = mask(8 * 6 * 7, 11, 0.5);
        let count = flags.iter().filter(|&&f| f).count() as f64;
        let shear = Affine::from_rows([
            [1.0, 0.3, -0.2, 0.0],
            [0.1, 0.9, 0.0, 1.0],
            [0.0, 0.4, 1.3, -2.0],
            [0.0, 0.0, 0.0, 1.0],
        ])
        .unwrap();
        let solid = Voxels::cubes_from_mask(dims, &flags, anisotropic()).unwrap().mapped(&shear);
        for (n, dir) in [[0.3, 0.5, 0.8], [-1.0, 0.2, 0.1], [0.0, 0.0, 1.0], [1.0, 1.0, -1.0]]
            .into_iter()
            .enumerate()
        {
            let f = Frame::covering(&solid.bbox(), dir, 0.02, 0.02).unwrap();
            let (grid, report) = solid.sample(&f, &Progress::new()).unwrap();
            assert!(report.rays_crossing > 0);
            let [lo, hi] = grid.domain().map(f64::from);
            let mut checked = 0;
            for r in (n..f.rays()).step_by(37) {
                for s in 0..40 {
                    let t = lo + (hi - lo) * (f64::from(s) + 0.37) / 40.0;
                    let p = f.point(r % f.nu(), r / f.nu(), t);
                    if let Some(inside) = brute_cubes(&solid, &flags, p, 1e-6) {
                        assert_eq!(contains(grid.ray(r), t), inside, "ray {r} at {t}");
                        checked += 1;
                    }
                }
            }
            assert!(checked > 10_000, "{checked}");
            let volume = GridStats::of(&grid).volume;
            let exact = count * solid.voxel_volume();
            assert!((volume - exact).abs() < 0.01 * exact, "{dir:?}: {volume} vs {exact}");
        }
    }

    #[test]
    fn nearly_axial_rays_mix_columns_and_cell_walks() {
        // Rays tilted off index z: in one band some stay in a column, others change columns.
        let dims = [6, 5, 8];
        let flags = mask(6 * 5 * 8, 5, 0.5);
        let v = Voxels::cubes_from_mask(dims, &flags, Affine::identity()).unwrap();
        for dir in [[0.02, 0.0, 1.0], [0.0, -0.03, -1.0], [1.0, 0.01, 0.0]] {
            let f = Frame::covering(&v.bbox(), dir, 0.1, 0.0).unwrap();
            let (grid, _) = v.sample(&f, &Progress::new()).unwrap();
            let [lo, hi] = grid.domain().map(f64::from);
            for r in 0..f.rays() {
                for s in 0..50 {
                    let t = lo + (hi - lo) * (f64::from(s) + 0.41) / 50.0;
                    let p = f.point(r % f.nu(), r / f.nu(), t);
                    if let Some(inside) = brute_cubes(&v, &flags, p, 1e-6) {
                        assert_eq!(contains(grid.ray(r), t), inside, "{dir:?} ray {r} at {t}");
                    }
                }
            }
        }
    }

    /// `r - |p - c|` at the centres of an `n^3` array of spacing `h` around the origin.
    fn sphere_field(n: usize, h: f64, c: Vec3, r: f64) -> (Vec<f32>, Affine) {
        let a = Affine::scale([h; 3]).then(&Affine::translate([-h * (n as f64 - 1.0) / 2.0; 3]));
        let mut values = Vec::with_capacity(n * n * n);
        for k in 0..n {
            for j in 0..n {
                for i in 0..n {
                    let p = a.apply([i as f64, j as f64, k as f64]);
                    let d = ((p[0] - c[0]).powi(2) + (p[1] - c[1]).powi(2) + (p[2] - c[2]).powi(2))
                        .sqrt();
                    values.push((r - d) as f32);
                }
            }
        }
        (values, a)
    }

    /// The trilinear interpolant of `values` at index point `q` (inside the hull).
    fn trilinear(v: &Voxels, values: &[f32], q: Vec3) -> f64 {
        let [nx, ny, _] = v.dims();
        let c = [0, 1, 2].map(|k| (q[k].floor() as usize).min(v.dims()[k] - 2));
        let x = [0, 1, 2].map(|k| q[k] - c[k] as f64);
        let mut f = 0.0;
        for corner in 0..8usize {
            let o = [corner & 1, corner >> 1 & 1, corner >> 2 & 1];
            let w: f64 = (0..3).map(|k| if o[k] == 1 { x[k] } else { 1.0 - x[k] }).product();
            let n = (c[0] + o[0]) + nx * ((c[1] + o[1]) + ny * (c[2] + o[2]));
            f += w * f64::from(values[n]);
        }
        f
    }

    #[test]
    fn a_sampled_sphere_distance_is_close_to_the_sphere() {
        let (n, h, r) = (26, 0.1, 1.0);
        let (values, a) = sphere_field(n, h, [0.03, -0.02, 0.05], r);
        let v = Voxels::levelset([n; 3], values.clone(), 0.0, a).unwrap();
        let exact = 4.0 / 3.0 * std::f64::consts::PI * r.powi(3);
        // Its native frame: rays along the lattice's edges, those of the hull's faces kept.
        let f = v.native_frame().unwrap();
        assert_eq!((f.nu(), f.nw(), f.delta()), (n, n, h));
        let (grid, _) = v.sample(&f, &Progress::new()).unwrap();
        let volume = GridStats::of(&grid).volume;
        assert!((volume - exact).abs() < 0.01 * exact, "native: {volume} vs {exact}");
        for dir in [[0.0, 0.0, 1.0], [0.4, -0.3, 0.8]] {
            let f = Frame::covering(&v.bbox(), dir, 0.02, 0.02).unwrap();
            let (grid, report) = v.sample(&f, &Progress::new()).unwrap();
            assert_eq!(report.mode, VoxelMode::Levelset);
            let volume = GridStats::of(&grid).volume;
            assert!((volume - exact).abs() < 0.01 * exact, "{dir:?}: {volume} vs {exact}");
            // Membership agrees with the interpolant wherever it is not near the iso-value.
            let [lo, hi] = grid.domain().map(f64::from);
            let mut checked = 0;
            for r_ in (0..f.rays()).step_by(13) {
                for s in 0..30 {
                    let t = lo + (hi - lo) * (f64::from(s) + 0.5) / 30.0;
                    let q = v.world_to_index().apply(f.point(r_ % f.nu(), r_ / f.nu(), t));
                    if q.iter().any(|&c| c < 0.0 || c > (n - 1) as f64) {
                        assert!(!contains(grid.ray(r_), t));
                        continue;
                    }
                    let g = trilinear(&v, &values, q);
                    if g.abs() > 1e-4 {
                        assert_eq!(contains(grid.ray(r_), t), g >= 0.0, "ray {r_} at {t}: {g}");
                        checked += 1;
                    }
                }
            }
            assert!(checked > 5_000, "{checked}");
        }
    }

    #[test]
    fn a_levelset_finds_crossings_a_sampling_step_would_miss() {
        // One cell, values making the interpolant along the diagonal a cubic with three
        // roots close together: f = 8 s (s - 1/2)^2 ... realized by corner values.
        let values = vec![-1.0, 1.0, 1.0, -1.0, 1.0, -1.0, -1.0, 1.0];
        let v = Voxels::levelset([2, 2, 2], values.clone(), 0.0, Affine::identity()).unwrap();
        let f = Frame::covering(&v.bbox(), [1.0, 1.0, 1.0], 0.05, 0.0).unwrap();
        let (grid, _) = v.sample(&f, &Progress::new()).unwrap();
        for r in 0..f.rays() {
            let ray = grid.ray(r);
            for &t in ray {
                let q = f.point(r % f.nu(), r / f.nu(), f64::from(t));
                let g = trilinear(&v, &values, q.map(|c| c.clamp(0.0, 1.0)));
                let on_hull = q.iter().any(|&c| c <= 1e-6 || c >= 1.0 - 1e-6);
                assert!(on_hull || g.abs() < 1e-5, "ray {r}: endpoint {t} has value {g}");
            }
        }
        let volume = GridStats::of(&grid).volume;
        // The interpolant is odd about the cell's centre: half the cell is inside.
        assert!((volume - 0.5).abs() < 0.02, "{volume}");
    }

    #[test]
    fn cancellation_stops_the_sampling() {
        let v = Voxels::cubes_from_mask([4, 4, 4], &[true; 64], Affine::identity()).unwrap();
        let f = Frame::covering(&v.bbox(), [0.2, 0.3, 1.0], 0.01, 0.0).unwrap();
        let progress = Progress::new();
        progress.cancel();
        assert_eq!(v.sample(&f, &progress).unwrap_err(), Error::Cancelled);
    }

    #[test]
    fn an_empty_array_samples_to_an_empty_grid() {
        let v = Voxels::cubes_from_mask([3, 3, 3], &[false; 27], Affine::identity()).unwrap();
        assert!(v.bbox().is_empty());
        let f = Frame::covering(&Aabb { min: [0.0; 3], max: [1.0; 3] }, [0.0, 0.0, 1.0], 0.5, 0.0)
            .unwrap();
        assert_eq!(v.sample(&f, &Progress::new()).unwrap().0.intervals(), 0);
    }
}
