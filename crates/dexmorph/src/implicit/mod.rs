//! Implicit solids: the points of a box where a function of x, y, z is at most 0.
//!
//! SKELETON (issue 15): the types and signatures the rest of the crate builds on; the
//! implicit-function helper replaces every body and this paragraph.

use crate::error::Result;
use crate::geometry::{Aabb, Vec3};
use crate::grid::dexel_grid::DexelGrid;
use crate::grid::frame::Frame;
use crate::progress::Progress;
use crate::solid::scene::Affine;

/// A closed-form primitive (its own bounds are its box).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Primitive {
    /// The ball of `radius` about `center`.
    Sphere { center: Vec3, radius: f64 },
    /// The axis-aligned box from `min` to `max`.
    Box { min: Vec3, max: Vec3 },
    /// The box from `min` to `max` with edges and corners rounded by `radius`.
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

/// An implicit solid: validated at construction, mapped by affine maps, sampled along rays.
#[derive(Debug, Clone)]
pub struct Implicit {
    _todo: (),
}

/// What sampling an implicit solid did.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ImplicitReport {
    /// Intervals and gaps shorter than this (in model units) may be missed; longer ones never.
    pub min_feature: f64,
    /// Function evaluations (point and interval).
    pub evaluations: u64,
}

impl Implicit {
    /// The solid `f(x, y, z) <= 0` inside `bbox`; a parse error names its column.
    pub fn expression(text: &str, bbox: Aabb) -> Result<Implicit> {
        let _ = (text, bbox);
        todo!()
    }

    /// A closed-form primitive.
    pub fn primitive(p: Primitive) -> Result<Implicit> {
        let _ = p;
        todo!()
    }

    /// One side of a TPMS of `period`, its lattice rotated by `rotate` (degrees about x, then
    /// y, then z, as [`Affine::rotate_degrees`]), shifted to the level `level`, inside `bbox`.
    pub fn tpms(kind: Tpms, period: f64, rotate: Vec3, level: f64, bbox: Aabb) -> Result<Implicit> {
        let _ = (kind, period, rotate, level, bbox);
        todo!()
    }

    /// The bounding box of the solid in world coordinates.
    pub fn bbox(&self) -> Aabb {
        todo!()
    }

    /// The solid mapped by `affine` (checked invertible by its maker).
    pub fn mapped(&self, affine: &Affine) -> Implicit {
        let _ = affine;
        todo!()
    }

    /// The solid sampled along the rays of `frame`.
    pub fn sample(
        &self,
        frame: &Frame,
        progress: &Progress,
    ) -> Result<(DexelGrid, ImplicitReport)> {
        let _ = (frame, progress);
        todo!()
    }
}
