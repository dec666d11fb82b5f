//! The fields of the closed-form primitives and of the triply periodic minimal surfaces,
//! built as tapes, with the primitives' exact bounding boxes.
//!
//! Each field is negative inside, zero on the surface and positive outside (a signed
//! distance, or for the cone's side and the rounded box's faces a function with the same zero
//! set and signs); the sampler needs no more.

use super::tape::{Binary, Builder, Tape, Unary};
use super::{Primitive, Tpms};
use crate::error::{Error, Result};
use crate::geometry::{dot, norm, sub, Aabb, Vec3};
use crate::grid::frame::basis_for;
use crate::solid::scene::Affine;

fn invalid(msg: String) -> Error {
    Error::InvalidParameter(msg)
}

fn finite(v: Vec3) -> bool {
    v.iter().all(|c| c.is_finite())
}

fn positive(name: &str, what: &str, v: f64) -> Result<()> {
    if v > 0.0 && v.is_finite() {
        Ok(())
    } else {
        Err(invalid(format!("{name}: {what} {v} must be positive and finite")))
    }
}

fn points(name: &str, ps: &[Vec3]) -> Result<()> {
    if ps.iter().all(|&p| finite(p)) {
        Ok(())
    } else {
        Err(invalid(format!("{name}: points must be finite")))
    }
}

/// `sqrt(a^2 + b^2 + ...)` of registers.
fn length(b: &mut Builder, parts: &[u32]) -> u32 {
    let squares: Vec<u32> = parts.iter().map(|&p| b.unary(Unary::Square, p)).collect();
    let sum = squares[1..].iter().fold(squares[0], |acc, &s| b.add(acc, s));
    b.unary(Unary::Sqrt, sum)
}

/// The coordinates of `p - origin` along the unit `axis` and across it: `(h, u1, u2)`.
fn axial(b: &mut Builder, origin: Vec3, axis: Vec3) -> (u32, u32, u32) {
    let (e1, e2) = basis_for(axis);
    let mut along = |d: Vec3| b.linear(d, -dot(d, origin));
    (along(axis), along(e1), along(e2))
}

/// The half-extent along each coordinate axis of a disk of radius `r` normal to unit `a`.
fn disk_extent(a: Vec3, r: f64) -> Vec3 {
    [0, 1, 2].map(|k| r * a[(k + 1) % 3].hypot(a[(k + 2) % 3]))
}

/// The field and exact bounding box of a primitive, after checking its parameters.
pub(crate) fn primitive_field(p: &Primitive) -> Result<(Tape, Aabb)> {
    let mut b = Builder::new();
    let (root, bbox) = match *p {
        Primitive::Sphere { center, radius } => {
            points("sphere", &[center])?;
            positive("sphere", "radius", radius)?;
            let d: Vec<u32> = (0..3)
                .map(|k| {
                    let mut e = [0.0; 3];
                    e[k] = 1.0;
                    b.linear(e, -center[k])
                })
                .collect();
            let l = length(&mut b, &d);
            let r = b.constant(radius);
            let root = b.sub(l, r);
            (root, Aabb { min: center.map(|c| c - radius), max: center.map(|c| c + radius) })
        }
        Primitive::Box { min, max } => {
            points("box", &[min, max])?;
            check_box("box", min, max)?;
            let q = box_excess(&mut b, min, max, 0.0);
            let root = q[1..].iter().fold(q[0], |acc, &v| b.binary(Binary::Max, acc, v));
            (root, Aabb { min, max })
        }
        Primitive::RoundedBox { min, max, radius } => {
            points("rounded box", &[min, max])?;
            check_box("rounded box", min, max)?;
            positive("rounded box", "radius", radius)?;
            let half = (0..3).map(|k| 0.5 * (max[k] - min[k])).fold(f64::INFINITY, f64::min);
            if radius > half {
                return Err(invalid(format!(
                    "rounded box: radius {radius} exceeds half its smallest side {half}"
                )));
            }
            let q = box_excess(&mut b, min, max, radius);
            let zero = b.constant(0.0);
            let out: Vec<u32> = q.iter().map(|&v| b.binary(Binary::Max, v, zero)).collect();
            let outside = length(&mut b, &out);
            let most = q[1..].iter().fold(q[0], |acc, &v| b.binary(Binary::Max, acc, v));
            let inside = b.binary(Binary::Min, most, zero);
            let sum = b.add(outside, inside);
            let r = b.constant(radius);
            (b.sub(sum, r), Aabb { min, max })
        }
        Primitive::Cylinder { base, top, radius } => {
            points("cylinder", &[base, top])?;
            positive("cylinder", "radius", radius)?;
            let axis = sub(top, base);
            let len = norm(axis);
            positive("cylinder", "height", len)?;
            let a = axis.map(|c| c / len);
            let mid = [0, 1, 2].map(|k| 0.5 * (base[k] + top[k]));
            let (h, u1, u2) = axial(&mut b, mid, a);
            let rho = length(&mut b, &[u1, u2]);
            let r = b.constant(radius);
            let side = b.sub(rho, r);
            let ah = b.unary(Unary::Abs, h);
            let half = b.constant(0.5 * len);
            let caps = b.sub(ah, half);
            let root = b.binary(Binary::Max, side, caps);
            let e = disk_extent(a, radius);
            let bbox = Aabb {
                min: [0, 1, 2].map(|k| base[k].min(top[k]) - e[k]),
                max: [0, 1, 2].map(|k| base[k].max(top[k]) + e[k]),
            };
            (root, bbox)
        }
        Primitive::Cone { base, apex, radius } => {
            points("cone", &[base, apex])?;
            positive("cone", "radius", radius)?;
            let axis = sub(apex, base);
            let len = norm(axis);
            positive("cone", "height", len)?;
            let a = axis.map(|c| c / len);
            let (h, u1, u2) = axial(&mut b, base, a);
            let rho = length(&mut b, &[u1, u2]);
            // The distance to the side's line in the half-plane: (L rho + r h - r L) / s.
            let s = len.hypot(radius);
            let lr = b.scale(len / s, rho);
            let rh = b.scale(radius / s, h);
            let sum = b.add(lr, rh);
            let c = b.constant(radius * len / s);
            let side = b.sub(sum, c);
            let below = b.unary(Unary::Neg, h);
            let root = b.binary(Binary::Max, side, below);
            let e = disk_extent(a, radius);
            let bbox = Aabb {
                min: [0, 1, 2].map(|k| (base[k] - e[k]).min(apex[k])),
                max: [0, 1, 2].map(|k| (base[k] + e[k]).max(apex[k])),
            };
            (root, bbox)
        }
        Primitive::Torus { center, axis, major, minor } => {
            points("torus", &[center, axis])?;
            positive("torus", "major radius", major)?;
            positive("torus", "minor radius", minor)?;
            let n = norm(axis);
            positive("torus", "axis length", n)?;
            let a = axis.map(|c| c / n);
            let (h, u1, u2) = axial(&mut b, center, a);
            let rho = length(&mut b, &[u1, u2]);
            let big = b.constant(major);
            let ring = b.sub(rho, big);
            let l = length(&mut b, &[ring, h]);
            let r = b.constant(minor);
            let root = b.sub(l, r);
            let e = disk_extent(a, major);
            let bbox = Aabb {
                min: [0, 1, 2].map(|k| center[k] - e[k] - minor),
                max: [0, 1, 2].map(|k| center[k] + e[k] + minor),
            };
            (root, bbox)
        }
    };
    Ok((b.finish(root), bbox))
}

fn check_box(name: &str, min: Vec3, max: Vec3) -> Result<()> {
    if (0..3).all(|k| min[k] < max[k]) {
        Ok(())
    } else {
        Err(invalid(format!("{name}: min {min:?} must be below max {max:?} on every axis")))
    }
}

/// `|p_k - c_k| - (h_k - shrink)` per axis, for the box's centre `c` and half-sides `h`.
fn box_excess(b: &mut Builder, min: Vec3, max: Vec3, shrink: f64) -> Vec<u32> {
    (0..3)
        .map(|k| {
            let mut e = [0.0; 3];
            e[k] = 1.0;
            let d = b.linear(e, -0.5 * (min[k] + max[k]));
            let ad = b.unary(Unary::Abs, d);
            let h = b.constant(0.5 * (max[k] - min[k]) - shrink);
            b.sub(ad, h)
        })
        .collect()
}

/// The field `f(R^T p 2 pi / period) - level` of a TPMS family, `R` the rotation by
/// `rotate` degrees.
pub(crate) fn tpms_field(kind: Tpms, period: f64, rotate: Vec3, level: f64) -> Result<Tape> {
    positive(kind.as_str(), "period", period)?;
    if !finite(rotate) || !level.is_finite() {
        return Err(invalid(format!("{}: rotation and level must be finite", kind.as_str())));
    }
    let r = Affine::rotate_degrees(rotate).rows();
    let k = std::f64::consts::TAU / period;
    let mut b = Builder::new();
    // Lattice coordinate i (times m) is m k (R^T p)_i = m k sum_j R[j][i] p_j.
    let mut trig = |m: f64| {
        let coords: Vec<u32> =
            (0..3).map(|i| b.linear([0, 1, 2].map(|j| m * k * r[j][i]), 0.0)).collect();
        let s: Vec<u32> = coords.iter().map(|&c| b.unary(Unary::Sin, c)).collect();
        let c: Vec<u32> = coords.iter().map(|&c| b.unary(Unary::Cos, c)).collect();
        (s, c)
    };
    let (s, c) = trig(1.0);
    let (s2, c2) = if kind == Tpms::Lidinoid { trig(2.0) } else { (Vec::new(), Vec::new()) };
    let prod = |b: &mut Builder, f: &[u32]| f[1..].iter().fold(f[0], |acc, &v| b.mul(acc, v));
    let sum = |b: &mut Builder, f: &[u32]| f[1..].iter().fold(f[0], |acc, &v| b.add(acc, v));
    let root = match kind {
        Tpms::Gyroid => {
            let t = [
                prod(&mut b, &[s[0], c[1]]),
                prod(&mut b, &[s[1], c[2]]),
                prod(&mut b, &[s[2], c[0]]),
            ];
            sum(&mut b, &t)
        }
        Tpms::SchwarzP => sum(&mut b, &c),
        Tpms::SchwarzD => {
            let t = [
                prod(&mut b, &[s[0], s[1], s[2]]),
                prod(&mut b, &[s[0], c[1], c[2]]),
                prod(&mut b, &[c[0], s[1], c[2]]),
                prod(&mut b, &[c[0], c[1], s[2]]),
            ];
            sum(&mut b, &t)
        }
        Tpms::Lidinoid => {
            let t = [
                prod(&mut b, &[s2[0], c[1], s[2]]),
                prod(&mut b, &[s2[1], c[2], s[0]]),
                prod(&mut b, &[s2[2], c[0], s[1]]),
            ];
            let first = sum(&mut b, &t);
            let u = [
                prod(&mut b, &[c2[0], c2[1]]),
                prod(&mut b, &[c2[1], c2[2]]),
                prod(&mut b, &[c2[2], c2[0]]),
            ];
            let second = sum(&mut b, &u);
            let d = b.sub(first, second);
            let half = b.scale(0.5, d);
            let shift = b.constant(0.15);
            b.add(half, shift)
        }
    };
    let l = b.constant(level);
    let root = b.sub(root, l);
    Ok(b.finish(root))
}
