//! Frames: the geometry of a grid of parallel rays.
//!
//! A frame has a unit ray direction `v`, an orthonormal basis `(u, w)` of the plane normal to
//! `v` with `u x w = v`, an origin, a spacing `delta` and a size `(nu, nw)`. Ray `(i, j)`
//! passes through `origin + (i + 0.5) delta u + (j + 0.5) delta w` with direction `v`; a depth
//! `t` along it is the point `... + t v`. Ray `(i, j)` is stored at index `j * nu + i`.
//!
//! Frames built by [`Frame::covering`] are anchored on the lattice of multiples of `delta` in
//! the frame's own `(u, w, v)` coordinates, so two frames with one direction and one spacing
//! always share their rays where they overlap, and the three axis frames of one spacing
//! share one cubic lattice of cells.

use crate::error::{Error, Result};
use crate::geometry::{cross, dot, norm, Aabb, Vec3};

/// The coordinate axes, with their conventional frames: the basis `(u, w)` is the next two
/// axes in cyclic order, so `x: (y, z)`, `y: (z, x)`, `z: (x, y)`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Axis {
    /// Rays along +x.
    X,
    /// Rays along +y.
    Y,
    /// Rays along +z.
    Z,
}

impl Axis {
    /// The unit vector of the axis.
    pub fn unit(self) -> Vec3 {
        match self {
            Axis::X => [1.0, 0.0, 0.0],
            Axis::Y => [0.0, 1.0, 0.0],
            Axis::Z => [0.0, 0.0, 1.0],
        }
    }
}

/// A ray direction as `dexmorph --direction` and the Python API spell it: an axis `x`, `y`
/// or `z` with an optional sign (`-z`, `+x`; any case, spaces around ignored), or three
/// numbers `X,Y,Z` (returned as given, not normalized).
///
/// Fails when the text is neither, or the numbers are not finite or all zero.
pub fn parse_direction(s: &str) -> Result<Vec3> {
    let t = s.trim().to_ascii_lowercase();
    let (sign, axis) = match t.strip_prefix('-') {
        Some(rest) => (-1.0, rest),
        None => (1.0, t.strip_prefix('+').unwrap_or(&t)),
    };
    let axis = match axis {
        "x" => Some(Axis::X),
        "y" => Some(Axis::Y),
        "z" => Some(Axis::Z),
        _ => None,
    };
    if let Some(axis) = axis {
        return Ok(axis.unit().map(|c| sign * c + 0.0));
    }
    let c: Option<Vec<f64>> = s.split(',').map(|x| x.trim().parse::<f64>().ok()).collect();
    let Some(&[x, y, z]) = c.as_deref() else {
        return Err(Error::InvalidParameter(format!(
            "direction '{s}' is not x, y, z (optionally signed, as -z) or X,Y,Z"
        )));
    };
    let v = [x, y, z];
    if v.iter().any(|c| !c.is_finite()) || v.iter().all(|&c| c == 0.0) {
        return Err(Error::InvalidParameter(format!(
            "direction '{s}' must be finite and non-zero"
        )));
    }
    Ok(v)
}

/// The geometry of a grid of parallel rays; see the module documentation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Frame {
    direction: Vec3,
    u: Vec3,
    w: Vec3,
    origin: Vec3,
    delta: f64,
    nu: usize,
    nw: usize,
}

/// The most rays a frame may have: ray indices must fit 31 bits, and the offsets array
/// alone takes 8 GiB at this size.
pub const MAX_RAYS: usize = 1 << 31;

/// A right-handed orthonormal basis `(u, w)` with `u x w = v`, for a unit vector `v`.
///
/// Axis directions get the cyclic axis bases (see [`Axis`]), their negatives the same pair
/// swapped. Other directions use the branchless construction of Duff et al., "Building an
/// Orthonormal Basis, Revisited" (JCGT 2017), which is continuous except across `v_z = 0`
/// and accurate to a few ulps for every unit vector.
pub fn basis_for(v: Vec3) -> (Vec3, Vec3) {
    for axis in [Axis::X, Axis::Y, Axis::Z] {
        let a = axis.unit();
        let (u, w) = match axis {
            Axis::X => ([0.0, 1.0, 0.0], [0.0, 0.0, 1.0]),
            Axis::Y => ([0.0, 0.0, 1.0], [1.0, 0.0, 0.0]),
            Axis::Z => ([1.0, 0.0, 0.0], [0.0, 1.0, 0.0]),
        };
        if v == a {
            return (u, w);
        }
        if v == a.map(|c| -c) {
            return (w, u);
        }
    }
    let sign = 1f64.copysign(v[2]);
    let a = -1.0 / (sign + v[2]);
    let b = v[0] * v[1] * a;
    let u = [1.0 + sign * v[0] * v[0] * a, sign * b, -sign * v[0]];
    let w = [b, sign + v[1] * v[1] * a, -v[1]];
    (u, w)
}

impl Frame {
    /// A frame from all its parts.
    ///
    /// `direction` is normalized; `(u, w)` must be unit, orthogonal to each other and to the
    /// direction, with `u x w = direction` (to 1e-9); `delta` positive and finite; at least
    /// one ray and at most [`MAX_RAYS`].
    pub fn new(
        direction: Vec3,
        u: Vec3,
        w: Vec3,
        origin: Vec3,
        delta: f64,
        nu: usize,
        nw: usize,
    ) -> Result<Frame> {
        Frame::checked(unit(direction)?, u, w, origin, delta, nu, nw)
    }

    /// A frame from the exact parts of another, as [`Frame::direction`], [`Frame::u`], ...
    /// return them (for instance read back from a file): the checks of [`Frame::new`], but the
    /// direction must already be unit (to 1e-9) and is kept bit for bit, so
    /// `Frame::from_parts(f.direction(), f.u(), f.w(), f.origin(), f.delta(), f.nu(), f.nw())`
    /// is `f` exactly.
    pub fn from_parts(
        direction: Vec3,
        u: Vec3,
        w: Vec3,
        origin: Vec3,
        delta: f64,
        nu: usize,
        nw: usize,
    ) -> Result<Frame> {
        let n = norm(direction);
        if !(n.is_finite() && (n - 1.0).abs() <= 1e-9) {
            return Err(Error::InvalidParameter(format!(
                "direction {direction:?} must be a unit vector"
            )));
        }
        Frame::checked(direction, u, w, origin, delta, nu, nw)
    }

    /// The checks of [`Frame::new`] for a unit direction `v`.
    fn checked(
        v: Vec3,
        u: Vec3,
        w: Vec3,
        origin: Vec3,
        delta: f64,
        nu: usize,
        nw: usize,
    ) -> Result<Frame> {
        let finite = |p: Vec3| p.iter().all(|c| c.is_finite());
        if !finite(u) || !finite(w) || !finite(origin) {
            return Err(Error::InvalidParameter("frame vectors must be finite".into()));
        }
        let uw = cross(u, w);
        let off = [norm(u) - 1.0, norm(w) - 1.0, dot(u, w), dot(u, v), dot(w, v)];
        if off.iter().any(|e| e.abs() > 1e-9) || (0..3).any(|k| (uw[k] - v[k]).abs() > 1e-9) {
            return Err(Error::InvalidParameter(
                "frame basis (u, w) must be orthonormal with u x w = direction".into(),
            ));
        }
        check_spacing(delta)?;
        if nu == 0 || nw == 0 {
            return Err(Error::InvalidParameter(format!("frame size {nu} x {nw} has no ray")));
        }
        match nu.checked_mul(nw) {
            Some(n) if n <= MAX_RAYS => {}
            _ => {
                return Err(Error::ResourceLimit(format!(
                    "{nu} x {nw} rays exceed the limit of {MAX_RAYS}"
                )))
            }
        }
        Ok(Frame { direction: v, u, w, origin, delta, nu, nw })
    }

    /// The frame of rays along `direction` (any non-zero vector) with spacing `delta` whose
    /// cells cover the projection of `bbox` grown by `margin` on every side, anchored on the
    /// lattice of multiples of `delta` (see the module documentation). Depth 0 is at or before
    /// the box's nearest point minus the margin.
    pub fn covering(bbox: &Aabb, direction: Vec3, delta: f64, margin: f64) -> Result<Frame> {
        let v = unit(direction)?;
        check_spacing(delta)?;
        if !(margin >= 0.0 && margin.is_finite()) {
            return Err(Error::InvalidParameter(format!("margin {margin} must be >= 0")));
        }
        if bbox.is_empty() || bbox.min.iter().chain(&bbox.max).any(|c| !c.is_finite()) {
            return Err(Error::InvalidParameter("bounding box is empty or not finite".into()));
        }
        let (u, w) = basis_for(v);
        let range = |axis: Vec3| {
            let c = bbox.corners().map(|p| dot(p, axis));
            let lo = c.iter().copied().fold(f64::INFINITY, f64::min) - margin;
            let hi = c.iter().copied().fold(f64::NEG_INFINITY, f64::max) + margin;
            (lo, hi)
        };
        let lattice = |(lo, hi): (f64, f64)| {
            let first = (lo / delta).floor();
            let count = ((hi / delta).ceil() - first).max(1.0);
            (first * delta, count)
        };
        let (u0, nu) = lattice(range(u));
        let (w0, nw) = lattice(range(w));
        let (v0, _) = lattice(range(v));
        if nu * nw > MAX_RAYS as f64 {
            return Err(Error::ResourceLimit(format!(
                "{nu} x {nw} rays at spacing {delta} exceed the limit of {MAX_RAYS}"
            )));
        }
        let origin = [0, 1, 2].map(|k| u0 * u[k] + w0 * w[k] + v0 * v[k]);
        Frame::new(v, u, w, origin, delta, nu as usize, nw as usize)
    }

    /// The axis frame covering `bbox` plus `margin`: [`Frame::covering`] along `axis`.
    pub fn axis_covering(bbox: &Aabb, axis: Axis, delta: f64, margin: f64) -> Result<Frame> {
        Frame::covering(bbox, axis.unit(), delta, margin)
    }

    /// Unit ray direction `v`.
    pub fn direction(&self) -> Vec3 {
        self.direction
    }

    /// First in-plane basis vector (ray index `i` grows along it).
    pub fn u(&self) -> Vec3 {
        self.u
    }

    /// Second in-plane basis vector (ray index `j` grows along it).
    pub fn w(&self) -> Vec3 {
        self.w
    }

    /// The corner of cell `(0, 0)` at depth 0.
    pub fn origin(&self) -> Vec3 {
        self.origin
    }

    /// Ray spacing (cell side).
    pub fn delta(&self) -> f64 {
        self.delta
    }

    /// Number of rays along `u`.
    pub fn nu(&self) -> usize {
        self.nu
    }

    /// Number of rays along `w`.
    pub fn nw(&self) -> usize {
        self.nw
    }

    /// Total number of rays, `nu * nw`.
    pub fn rays(&self) -> usize {
        self.nu * self.nw
    }

    /// The point of ray `(i, j)` at depth `t`.
    pub fn point(&self, i: usize, j: usize, t: f64) -> Vec3 {
        let a = (i as f64 + 0.5) * self.delta;
        let b = (j as f64 + 0.5) * self.delta;
        [0, 1, 2].map(|k| self.origin[k] + a * self.u[k] + b * self.w[k] + t * self.direction[k])
    }

    /// Frame coordinates of a point: `(x, y)` in units of rays, so ray `(i, j)` sits at
    /// `(i, j)`, and the depth `t` along the direction.
    pub fn to_local(&self, p: Vec3) -> (f64, f64, f64) {
        let d = [p[0] - self.origin[0], p[1] - self.origin[1], p[2] - self.origin[2]];
        (
            dot(d, self.u) / self.delta - 0.5,
            dot(d, self.w) / self.delta - 0.5,
            dot(d, self.direction),
        )
    }

    /// The sub-frame of this one made of the rays whose cells meet the projection of `bbox`:
    /// the same direction, basis, spacing and depth origin plane, so its depths are this
    /// frame's and its rays are some of this frame's rays, found by [`Frame::lattice_offset`].
    /// `None` when no ray's cell meets it (or the box is empty).
    pub fn window(&self, bbox: &Aabb) -> Option<Frame> {
        if bbox.is_empty() {
            return None;
        }
        let (mut ilo, mut ihi, mut jlo, mut jhi) =
            (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
        for p in bbox.corners() {
            let d = [p[0] - self.origin[0], p[1] - self.origin[1], p[2] - self.origin[2]];
            let (a, b) = (dot(d, self.u) / self.delta, dot(d, self.w) / self.delta);
            (ilo, ihi, jlo, jhi) = (ilo.min(a), ihi.max(a), jlo.min(b), jhi.max(b));
        }
        let i0 = ilo.floor().max(0.0);
        let i1 = ihi.ceil().min(self.nu as f64);
        let j0 = jlo.floor().max(0.0);
        let j1 = jhi.ceil().min(self.nw as f64);
        if !(i1 > i0 && j1 > j0) {
            return None;
        }
        let (i0, j0) = (i0 as usize, j0 as usize);
        let (nu, nw) = (i1 as usize - i0, j1 as usize - j0);
        if (i0, j0, nu, nw) == (0, 0, self.nu, self.nw) {
            return Some(*self);
        }
        Some(Frame { origin: self.shifted_origin(i0, j0), nu, nw, ..*self })
    }

    /// The origin of ray `(i, j)`'s cell corner on the depth origin plane. Where this frame's
    /// origin lies on the lattice of multiples of `delta` (as [`Frame::covering`] anchors it),
    /// the new origin is computed as [`Frame::covering`] would compute it, so that an axis
    /// frame's window is an axis frame of the same lattice bit for bit.
    fn shifted_origin(&self, i: usize, j: usize) -> Vec3 {
        let (u0, w0, v0) =
            (dot(self.origin, self.u), dot(self.origin, self.w), dot(self.origin, self.direction));
        let on_lattice = |c: f64| (c / self.delta).round() * self.delta == c;
        if on_lattice(u0) && on_lattice(w0) {
            let u0 = ((u0 / self.delta).round() + i as f64) * self.delta;
            let w0 = ((w0 / self.delta).round() + j as f64) * self.delta;
            let origin =
                [0, 1, 2].map(|k| u0 * self.u[k] + w0 * self.w[k] + v0 * self.direction[k]);
            if origin_matches(&origin, &self.origin, &self.u, &self.w, self.delta, i, j) {
                return origin;
            }
        }
        let (a, b) = (i as f64 * self.delta, j as f64 * self.delta);
        [0, 1, 2].map(|k| self.origin[k] + a * self.u[k] + b * self.w[k])
    }

    /// Where ray `(0, 0)` of `other` is among this frame's rays, `(i, j)`, when the two frames
    /// share direction, basis, spacing and depth origin plane and their origins differ by
    /// whole ray steps (windows of one frame, [`Frame::window`]); `None` otherwise.
    pub fn lattice_offset(&self, other: &Frame) -> Option<(i64, i64)> {
        if (self.direction, self.u, self.w, self.delta)
            != (other.direction, other.u, other.w, other.delta)
        {
            return None;
        }
        let d = [0, 1, 2].map(|k| other.origin[k] - self.origin[k]);
        let (a, b) = (dot(d, self.u) / self.delta, dot(d, self.w) / self.delta);
        let depth = dot(d, self.direction) / self.delta;
        let whole = |x: f64| (x - x.round()).abs() <= 1e-6;
        (whole(a) && whole(b) && depth.abs() <= 1e-6).then(|| (a.round() as i64, b.round() as i64))
    }
}

fn unit(direction: Vec3) -> Result<Vec3> {
    let n = norm(direction);
    if !(n.is_finite() && n > 0.0) {
        return Err(Error::InvalidParameter(format!(
            "direction {direction:?} must be finite and non-zero"
        )));
    }
    Ok(direction.map(|c| c / n))
}

/// Whether `origin` is `base` moved by `(i, j)` ray steps, to a millionth of a spacing.
fn origin_matches(
    origin: &Vec3,
    base: &Vec3,
    u: &Vec3,
    w: &Vec3,
    delta: f64,
    i: usize,
    j: usize,
) -> bool {
    (0..3).all(|k| {
        let expected = base[k] + (i as f64 * u[k] + j as f64 * w[k]) * delta;
        (origin[k] - expected).abs() <= 1e-6 * delta
    })
}

fn check_spacing(delta: f64) -> Result<()> {
    if delta > 0.0 && delta.is_finite() {
        Ok(())
    } else {
        Err(Error::InvalidParameter(format!("ray spacing {delta} must be positive and finite")))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn directions_parse_as_the_command_line_spells_them() {
        for (text, v) in [
            ("z", [0.0, 0.0, 1.0]),
            ("-z", [0.0, 0.0, -1.0]),
            ("+X", [1.0, 0.0, 0.0]),
            (" -y ", [0.0, -1.0, 0.0]),
            ("0, 0.5,-2", [0.0, 0.5, -2.0]),
        ] {
            let d = parse_direction(text).unwrap();
            assert_eq!(d, v, "{text}");
            assert!(d.iter().all(|c| *c != 0.0 || c.is_sign_positive()), "{text}: {d:?}");
        }
        for (text, needle) in [
            ("w", "is not x, y, z"),
            ("--z", "is not x, y, z"),
            ("1,2", "is not x, y, z"),
            ("0,0,0", "finite and non-zero"),
            ("inf,0,0", "finite and non-zero"),
        ] {
            let err = parse_direction(text).unwrap_err();
            assert!(matches!(&err, Error::InvalidParameter(m) if m.contains(needle)), "{err}");
        }
    }

    #[test]
    fn bases_are_right_handed_and_orthonormal() {
        let dirs = [
            [1.0, 0.0, 0.0],
            [0.0, -1.0, 0.0],
            [0.0, 0.0, -1.0],
            [0.3, -0.4, 0.866],
            [1e-9, 1.0, -1e-9],
            [0.5, 0.5, -std::f64::consts::FRAC_1_SQRT_2],
            [-0.0, 0.0, 1.0],
        ];
        for d in dirs {
            let v = unit(d).unwrap();
            let (u, w) = basis_for(v);
            assert!(Frame::new(v, u, w, [0.0; 3], 1.0, 1, 1).is_ok(), "{d:?}");
        }
        assert_eq!(basis_for([0.0, 0.0, 1.0]), ([1.0, 0.0, 0.0], [0.0, 1.0, 0.0]));
        assert_eq!(basis_for([0.0, 0.0, -1.0]), ([0.0, 1.0, 0.0], [1.0, 0.0, 0.0]));
    }

    #[test]
    fn covering_frames_are_lattice_anchored() {
        let b = Aabb { min: [0.12, -0.3, 1.0], max: [0.93, 0.41, 2.0] };
        let f = Frame::axis_covering(&b, Axis::Z, 0.1, 0.0).unwrap();
        assert_eq!((f.nu(), f.nw()), (9, 8));
        assert!((f.origin()[0] - 0.1).abs() < 1e-12 && (f.origin()[1] + 0.3).abs() < 1e-12);
        let (x, y, t) = f.to_local(f.point(3, 5, 0.25));
        assert!((x - 3.0).abs() < 1e-9 && (y - 5.0).abs() < 1e-9 && (t - 0.25).abs() < 1e-12);
        let g = Frame::axis_covering(&b, Axis::X, 0.1, 0.05).unwrap();
        assert!((g.origin()[1] + 0.4).abs() < 1e-12 && (g.origin()[2] - 0.9).abs() < 1e-12);
    }

    #[test]
    fn from_parts_keeps_every_bit() {
        // Renormalizing a unit vector moves some directions by an ulp: `new` cannot rebuild
        // every frame exactly, `from_parts` must.
        let mut renormalized = 0;
        for k in 0..1000 {
            let t = f64::from(k);
            let v = unit([(t * 0.37).sin(), (t * 1.91).cos(), (t * 0.73).sin() + 0.1]).unwrap();
            let (u, w) = basis_for(v);
            let f = Frame::new(v, u, w, [0.1 * t, -2.5, 1e-3], 0.05, 7, 3).unwrap();
            let g = Frame::from_parts(f.direction(), f.u(), f.w(), f.origin(), 0.05, 7, 3);
            assert_eq!(g.unwrap(), f);
            renormalized +=
                usize::from(Frame::new(f.direction(), u, w, f.origin(), 0.05, 7, 3) != Ok(f));
        }
        assert!(renormalized > 0);
        let (x, y) = ([1.0, 0.0, 0.0], [0.0, 1.0, 0.0]);
        assert!(Frame::from_parts([0.0, 0.0, 2.0], x, y, [0.0; 3], 1.0, 1, 1).is_err());
        assert!(Frame::from_parts([f64::NAN, 0.0, 1.0], x, y, [0.0; 3], 1.0, 1, 1).is_err());
        assert!(Frame::from_parts([0.0, 0.0, 1.0], x, y, [0.0; 3], 0.0, 1, 1).is_err());
        assert!(Frame::from_parts([0.0, 0.0, 1.0], y, x, [0.0; 3], 1.0, 1, 1).is_err());
    }

    #[test]
    fn rejects_bad_parameters() {
        let b = Aabb { min: [0.0; 3], max: [1.0; 3] };
        assert!(Frame::covering(&b, [0.0; 3], 0.1, 0.0).is_err());
        assert!(Frame::covering(&b, [0.0, 0.0, 1.0], 0.0, 0.0).is_err());
        assert!(Frame::covering(&b, [0.0, 0.0, 1.0], f64::NAN, 0.0).is_err());
        assert!(Frame::covering(&b, [0.0, 0.0, 1.0], 0.1, -1.0).is_err());
        assert!(matches!(
            Frame::covering(&b, [0.0, 0.0, 1.0], 1e-6, 0.0),
            Err(Error::ResourceLimit(_))
        ));
    }
}
