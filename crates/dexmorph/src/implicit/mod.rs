//! Implicit solids: the points of a box where a function of x, y, z is at most 0.
//!
//! An [`Implicit`] is a function `f` of local coordinates (an expression, a closed-form
//! [`Primitive`] or a [`Tpms`] family), a local box, and an invertible affine map from local
//! to world coordinates (the identity until [`Implicit::mapped`]). The solid is
//! `{A p : p in box, f(p) <= 0}`; a point where `f` is NaN (`sqrt` or `log` of a negative,
//! `0 / 0`, ...) is outside. `f` is evaluated in `f64` exactly as written (see the
//! expression grammar below); that evaluation is the definition of the solid.
//!
//! # Sampling and its guarantee
//!
//! [`Implicit::sample`] maps the frame's rays into local coordinates and clips each to the
//! local box. Interval arithmetic encloses `f` and its derivative along the rays (enclosing
//! the `f64` point values, rounding included) over boxes of (rays, depths): blocks of 16 x
//! 16 rays are halved, in depth and then across the rays, until each piece is settled for
//! all its rays as all inside, all outside, or monotone along every ray (one crossing or
//! none, by the ends' signs); a single ray's unsettled span is searched on its own, on a
//! tape specialized to the ray, by the same rules with halving down to
//! [`ImplicitReport::min_feature`] (1/64 of the frame's ray spacing). Each bracket where the
//! point values change side is refined (Newton's method in monotone spans, regula falsi
//! elsewhere) until its ends round to one `f32` depth. The guarantee, along every ray:
//!
//! - **every interval and every gap of the solid longer than `min_feature` is found**, and
//!   none is invented: each endpoint reported is a change of side of the point values;
//! - crossings are exact to the `f32` depth (the `f32` nearest a point within a quarter
//!   `f32` step, or `1e-9` spacing, of a change of side of `f`), except inside the
//!   *unresolved* spans counted by [`ImplicitReport::unresolved_spans`]: spans shorter than
//!   `min_feature` where neither `f`'s enclosure excludes 0 nor its derivative's does
//!   (tangencies, jumps, the edges of NaN regions). There, intervals and gaps shorter than
//!   `min_feature` may be missed, and a crossing is placed within the span.
//!
//! The enclosures of `powi`, `exp`, `log`, `sin`, `cos` and `tan` assume the platform's
//! library within a few ulps of the true values (they are widened by about 5 ulps); the
//! mean-value pruning of a one-ray span keeps a margin of `1e-10` of the values'
//! magnitude for the rounding of the point evaluation.
//!
//! # Expressions
//!
//! Numbers (`2`, `0.5`, `1e-3`), the variables `x y z`, the constants `pi` and `e`, the
//! operators `+ - * / ^` (`^` binds tightest and to the right; `-x^2` is `-(x^2)`), unary
//! minus, parentheses and the functions `sqrt abs sin cos tan exp log floor`, `min` and
//! `max` of two or more arguments and `mod(a, b) = a - b floor(a / b)`. `a ^ n` with a
//! constant integer `n` is the integer power; any other exponent means `exp(b log a)`
//! (NaN for `a < 0`). A parse error is one line naming the 1-based column.
//!
//! # Primitives and TPMS
//!
//! Primitives carry signed functions with the right zero set (the exact signed distance
//! for the sphere, box and torus) and their exact bounding boxes. A [`Tpms`] of period `P`
//! is `f(R^T p 2 pi / P) - level` inside its box, `R` the rotation of
//! [`Affine::rotate_degrees`]: with `X, Y, Z` the scaled, rotated coordinates,
//! - gyroid: `sin X cos Y + sin Y cos Z + sin Z cos X`;
//! - Schwarz P: `cos X + cos Y + cos Z`;
//! - Schwarz D: `sin X sin Y sin Z + sin X cos Y cos Z + cos X sin Y cos Z + cos X cos Y sin Z`;
//! - Lidinoid: `(sin 2X cos Y sin Z + sin 2Y cos Z sin X + sin 2Z cos X sin Y) / 2
//!   - (cos 2X cos 2Y + cos 2Y cos 2Z + cos 2Z cos 2X) / 2 + 0.15`.

mod classify_blocks;
mod find_crossings;
mod interval;
mod parse;
mod sample_frame;
mod shapes;
mod tape;
#[cfg(test)]
mod tests;

use std::str::FromStr;
use std::sync::Arc;

use crate::error::{Error, Result};
use crate::geometry::{Aabb, Vec3};
use crate::grid::dexel_grid::DexelGrid;
use crate::grid::frame::Frame;
use crate::progress::Progress;
use crate::solid::scene::Affine;
use sample_frame::{sample_frame, Setup, LEAF_PER_SPACING};
use tape::Tape;

/// A closed-form primitive (its own bounds are its box).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Primitive {
    /// The ball of `radius` about `center`.
    Sphere { center: Vec3, radius: f64 },
    /// The axis-aligned box from `min` to `max`.
    Box { min: Vec3, max: Vec3 },
    /// The box from `min` to `max` with edges and corners rounded by `radius` (at most half
    /// the smallest side).
    RoundedBox { min: Vec3, max: Vec3, radius: f64 },
    /// The capped cylinder of `radius` from `base` to `top`.
    Cylinder { base: Vec3, top: Vec3, radius: f64 },
    /// The capped cone of base `radius` from `base` to its `apex`.
    Cone { base: Vec3, apex: Vec3, radius: f64 },
    /// The torus about `center` around `axis`, tube of `minor` radius at `major` radius.
    Torus { center: Vec3, axis: Vec3, major: f64, minor: f64 },
}

/// A triply periodic minimal surface family: the solid is one side of it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Tpms {
    /// Schoen's gyroid.
    Gyroid,
    /// Schwarz P (primitive).
    SchwarzP,
    /// Schwarz D (diamond).
    SchwarzD,
    /// Lidinoid.
    Lidinoid,
}

impl Tpms {
    /// Every family, in the order of the enum.
    pub const ALL: [Tpms; 4] = [Tpms::Gyroid, Tpms::SchwarzP, Tpms::SchwarzD, Tpms::Lidinoid];

    /// The family's name: `gyroid`, `schwarz-p`, `schwarz-d` or `lidinoid`.
    pub fn as_str(self) -> &'static str {
        match self {
            Tpms::Gyroid => "gyroid",
            Tpms::SchwarzP => "schwarz-p",
            Tpms::SchwarzD => "schwarz-d",
            Tpms::Lidinoid => "lidinoid",
        }
    }
}

impl FromStr for Tpms {
    type Err = Error;

    /// A family by its [`Tpms::as_str`] name.
    fn from_str(s: &str) -> Result<Tpms> {
        Tpms::ALL.into_iter().find(|t| t.as_str() == s).ok_or_else(|| {
            let names: Vec<&str> = Tpms::ALL.iter().map(|t| t.as_str()).collect();
            Error::InvalidParameter(format!("unknown TPMS '{s}' (one of {})", names.join(", ")))
        })
    }
}

/// An implicit solid: validated at construction, mapped by affine maps, sampled along rays.
///
/// Cloning shares the function's tape.
#[derive(Debug, Clone)]
pub struct Implicit {
    tape: Arc<Tape>,
    local_box: Aabb,
    to_world: Affine,
    /// The inverse of `to_world`, as a 3x4 matrix.
    to_local: [[f64; 4]; 3],
}

/// What sampling an implicit solid did.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ImplicitReport {
    /// Intervals and gaps shorter than this (in model units) may be missed; longer ones never
    /// (see the module documentation).
    pub min_feature: f64,
    /// Function evaluations (point and interval).
    pub evaluations: u64,
    /// Spans of length at most `min_feature` the interval enclosures could not settle: only
    /// there may crossings be missed or placed off their `f32` depth.
    pub unresolved_spans: u64,
}

fn check_bbox(bbox: &Aabb) -> Result<()> {
    let finite = bbox.min.iter().chain(&bbox.max).all(|c| c.is_finite());
    if finite && (0..3).all(|k| bbox.min[k] < bbox.max[k]) {
        Ok(())
    } else {
        Err(Error::InvalidParameter(format!(
            "the box of an implicit solid must be finite with min below max on every axis, \
             not {:?} to {:?}",
            bbox.min, bbox.max
        )))
    }
}

/// The inverse of an invertible affine map, as a 3x4 matrix.
fn inverse(a: &Affine) -> [[f64; 4]; 3] {
    let m = a.rows();
    let c = |i: usize, j: usize| {
        let (i1, i2, j1, j2) = ((i + 1) % 3, (i + 2) % 3, (j + 1) % 3, (j + 2) % 3);
        m[j1][i1] * m[j2][i2] - m[j1][i2] * m[j2][i1]
    };
    let det = m[0][0] * c(0, 0) + m[0][1] * c(1, 0) + m[0][2] * c(2, 0);
    let mut inv = [[0.0; 4]; 3];
    for (i, row) in inv.iter_mut().enumerate() {
        for (j, x) in row.iter_mut().take(3).enumerate() {
            *x = c(i, j) / det;
        }
        row[3] = -(0..3).map(|k| row[k] * m[k][3]).sum::<f64>();
    }
    inv
}

impl Implicit {
    fn new(tape: Tape, local_box: Aabb) -> Implicit {
        let to_world = Affine::identity();
        Implicit { tape: Arc::new(tape), local_box, to_local: inverse(&to_world), to_world }
    }

    /// The solid `f(x, y, z) <= 0` inside `bbox`, `text` in the grammar of the module
    /// documentation; a parse error names its column.
    pub fn expression(text: &str, bbox: Aabb) -> Result<Implicit> {
        check_bbox(&bbox)?;
        Ok(Implicit::new(parse::parse_expression(text)?, bbox))
    }

    /// A closed-form primitive, inside its exact bounding box.
    pub fn primitive(p: Primitive) -> Result<Implicit> {
        let (tape, bbox) = shapes::primitive_field(&p)?;
        Ok(Implicit::new(tape, bbox))
    }

    /// One side of a TPMS of `period`, its lattice rotated by `rotate` (degrees about x, then
    /// y, then z, as [`Affine::rotate_degrees`]), shifted to the level `level` (the solid is
    /// `f <= level`), inside `bbox`.
    pub fn tpms(kind: Tpms, period: f64, rotate: Vec3, level: f64, bbox: Aabb) -> Result<Implicit> {
        check_bbox(&bbox)?;
        Ok(Implicit::new(shapes::tpms_field(kind, period, rotate, level)?, bbox))
    }

    /// The bounding box of the solid in world coordinates (of the mapped box's corners).
    pub fn bbox(&self) -> Aabb {
        self.to_world.bbox(&self.local_box)
    }

    /// The solid mapped by `affine` (checked invertible by its maker), shear included.
    pub fn mapped(&self, affine: &Affine) -> Implicit {
        let to_world = self.to_world.then(affine);
        Implicit { to_local: inverse(&to_world), to_world, ..self.clone() }
    }

    /// The value of the function at a world point (NaN included), as sampling sees it.
    pub fn value(&self, p: Vec3) -> f64 {
        let m = &self.to_local;
        let q = [0, 1, 2].map(|i| m[i][0] * p[0] + m[i][1] * p[1] + m[i][2] * p[2] + m[i][3]);
        self.tape.eval(q)
    }

    /// The solid sampled along the rays of `frame`, with the guarantee of the module
    /// documentation. Fails with [`Error::Cancelled`] when `progress` is cancelled.
    pub fn sample(
        &self,
        frame: &Frame,
        progress: &Progress,
    ) -> Result<(DexelGrid, ImplicitReport)> {
        let setup = Setup {
            tape: &self.tape,
            to_local: self.to_local,
            local_box: self.local_box,
            corners: self.local_box.corners().map(|p| self.to_world.apply(p)),
        };
        let (grid, effort) = sample_frame(&setup, frame, progress)?;
        let report = ImplicitReport {
            min_feature: frame.delta() * LEAF_PER_SPACING,
            evaluations: effort.evaluations,
            unresolved_spans: effort.unresolved,
        };
        Ok((grid, report))
    }
}
