//! Chained segment offsetting: any sequence of dilations and erosions of a solid by a
//! zonotope, as a chain of segment operations on dexel grids (paper sections 4.2 and 6).
//!
//! `M (+) Z = (((M (+) s_1) (+) s_2) ...) (+) s_k` and `M (-) Z = (((M (-) s_1) (-) s_2) ...)`.
//! Each segment runs in a grid where it is cheap and exact:
//! - a generator along a lattice direction of the output frame (a column step such as an axis,
//!   a face diagonal or `(1, 2)`, with any depth part: every generator of the four zonotope
//!   families and of the lattice ball approximations in a z-up frame) runs there by shifted
//!   unions (`lattice_segment`), with no resampling;
//! - any other generator runs along its own rays ([`crate::offset::segment_morphology`]) in a frame
//!   aligned with it, reached by resampling ([`crate::sample::resample`]); consecutive such generators
//!   chain from frame to frame, and a mesh input is dexelized directly along the first one.
//!
//! Every intermediate frame covers the current solid grown by what the remaining generators
//! can still add, so nothing is clipped (exactness rule 4).
//!
//! The mesh path ([`Method::Mesh`], paper section 5) takes the leading run of elementary
//! operations of one kind (all dilations or all erosions, e.g. the dilation of a closing) on a
//! closed mesh and builds its exact offset surface ([`crate::offset::mesh_offset`]), with no
//! resampling; the rest of the sequence continues on the dexel path from that surface, which
//! is dexelized where the chain first needs a grid, as an input mesh would be. When the run
//! is the whole sequence, its generators along the output rays are left out of the surface
//! and applied to its dexelization, ray by ray ([`crate::offset::segment_morphology`]): the swept
//! surface's positive-winding set on a ray is the unswept one's grown (or, through the
//! complement, shrunk) by the segment, so this is the same exact result, short of the `f32`
//! rounding of the moved endpoints, without the surface's largest step. Its requirements are
//! checked first:
//! - the mesh is closed and consistently oriented by its indices (once vertices a rounding
//!   apart are merged and T-junctions split);
//! - its winding number is never negative and, for an erosion, never above one (shells that
//!   overlap are eroded on the dexel path): the input is dexelized in the output frame to
//!   check, alongside the construction (which stops early when the check fails; the dexel
//!   path then starts from that grid when its first frame is the output frame);
//! - the memory bound of the surface's dexelization ([`crate::sample::memory_estimate`]) fits the
//!   limit.
//!
//! [`Method::Auto`] takes the mesh path when all of them hold and the run is the whole
//! sequence, and says why not otherwise; [`Method::Mesh`] fails instead, and runs the leading
//! run of a longer sequence (an opening, a closing) with the hull of what the dexel steps after
//! it do, so that both halves use one tool ([`MeshTool::DexelHull`]).

pub(crate) mod lattice_segment;
pub(crate) mod line_window;
pub mod mesh_offset;
pub mod offset_report;
pub mod segment_morphology;

use std::str::FromStr;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use crate::error::{Error, Result};
use crate::geometry::{cross, dot, norm, Aabb, Vec3};
use crate::grid::dexel_grid::DexelGrid;
use crate::grid::frame::{Axis, Frame};
use crate::grid::ray_set_ops::{combine, SetOp};
use crate::grid::stats::GridStats;
use crate::mesh::Mesh;
use crate::offset::lattice_segment::{dilate_lattice, erode_lattice, LatticeStep};
use crate::offset::mesh_offset::OffsetSurface;
use crate::offset::segment_morphology::{dilate_along, erode_along};
use crate::progress::Progress;
use crate::sample::dexelize_mesh::{
    dexelize, dexelize_along, AlongRays, Dexelization, DexelizeOptions,
};
use crate::sample::memory_estimate::{self, estimate_dexelization, MemoryEstimate};
use crate::solid::evaluate_scene::Operand;
use crate::solid::{MorphologyOptions, SampleOptions, Solid};
use crate::zonotope::{hausdorff_between, Zonotope};

/// A morphological operation by the zonotope scaled to a radius.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Operation {
    /// `A (+) Z`
    Dilate(f64),
    /// `A (-) Z`
    Erode(f64),
    /// `(A (-) Z) (+) Z`. Where one of its dexel steps resamples, the result is intersected
    /// with `A` (in the output frame), so that it lies in `A` as the opening does: the sampling
    /// of a resampling would otherwise let it out. That only removes points outside `A`, which
    /// are outside the exact opening too.
    Open(f64),
    /// `(A (+) Z) (-) Z`. Where one of its dexel steps resamples, the result is united with
    /// `A`, as [`Operation::Open`] is intersected.
    Close(f64),
}

impl Operation {
    /// The radius of the operation.
    pub fn radius(self) -> f64 {
        match self {
            Operation::Dilate(r)
            | Operation::Erode(r)
            | Operation::Open(r)
            | Operation::Close(r) => r,
        }
    }

    /// The operation of kind `name` (`dilate`, `erode`, `open` or `close`) by radius `r`.
    pub fn from_name(name: &str, r: f64) -> Result<Operation> {
        match name {
            "dilate" => Ok(Operation::Dilate(r)),
            "erode" => Ok(Operation::Erode(r)),
            "open" => Ok(Operation::Open(r)),
            "close" => Ok(Operation::Close(r)),
            other => Err(Error::InvalidParameter(format!(
                "operation '{other}' must be 'dilate', 'erode', 'open' or 'close'"
            ))),
        }
    }

    /// The kind's name: `"dilate"`, `"erode"`, `"open"` or `"close"`.
    pub fn as_str(self) -> &'static str {
        match self {
            Operation::Dilate(_) => "dilate",
            Operation::Erode(_) => "erode",
            Operation::Open(_) => "open",
            Operation::Close(_) => "close",
        }
    }

    /// The operation as its elementary dilations and erosions, in order.
    pub fn elementary(self) -> Vec<Elementary> {
        match self {
            Operation::Dilate(_) => vec![Elementary::Dilate],
            Operation::Erode(_) => vec![Elementary::Erode],
            Operation::Open(_) => vec![Elementary::Erode, Elementary::Dilate],
            Operation::Close(_) => vec![Elementary::Dilate, Elementary::Erode],
        }
    }
}

/// An elementary step of an offset: a dilation or an erosion by one zonotope.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Elementary {
    /// `A (+) Z`
    Dilate,
    /// `A (-) Z`
    Erode,
}

impl Elementary {
    /// `"dilate"` or `"erode"`.
    pub fn as_str(self) -> &'static str {
        match self {
            Elementary::Dilate => "dilate",
            Elementary::Erode => "erode",
        }
    }
}

/// How a segment operation was carried out.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SegmentMethod {
    /// Along the rays of the current grid.
    AlongRays,
    /// Shifted unions on the output lattice.
    Lattice,
    /// In a frame aligned with the generator, reached by resampling.
    Resampled,
    /// On the offset surface of the mesh path.
    Mesh,
}

impl SegmentMethod {
    /// `"along-rays"`, `"lattice"`, `"resampled"` or `"mesh"`.
    pub fn as_str(self) -> &'static str {
        match self {
            SegmentMethod::AlongRays => "along-rays",
            SegmentMethod::Lattice => "lattice",
            SegmentMethod::Resampled => "resampled",
            SegmentMethod::Mesh => "mesh",
        }
    }
}

/// Which path offsets a mesh (module documentation).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Method {
    /// The leading run of operations of one kind on the exact offset surface, the rest on
    /// dexels; fails when the mesh path's requirements do not hold.
    Mesh,
    /// Every operation on dexels.
    Dexel,
    /// The mesh path when its requirements hold and the sequence is one run of one kind, the
    /// dexel path otherwise.
    Auto,
}

impl Method {
    /// `"mesh"`, `"dexel"` or `"auto"`.
    pub fn as_str(self) -> &'static str {
        match self {
            Method::Mesh => "mesh",
            Method::Dexel => "dexel",
            Method::Auto => "auto",
        }
    }
}

impl FromStr for Method {
    type Err = Error;

    /// `mesh`, `dexel` or `auto`.
    fn from_str(s: &str) -> Result<Method> {
        match s {
            "mesh" => Ok(Method::Mesh),
            "dexel" => Ok(Method::Dexel),
            "auto" => Ok(Method::Auto),
            other => Err(Error::InvalidParameter(format!(
                "method '{other}' must be 'mesh', 'dexel' or 'auto'"
            ))),
        }
    }
}

/// Options of [`offset`].
#[derive(Debug, Clone, PartialEq)]
pub struct OffsetOptions {
    /// Spacing of the output frame.
    pub resolution: f64,
    /// Direction of the output rays (z up by default).
    pub direction: Vec3,
    /// Intermediate (generator-aligned) frames use `resolution / oversample`, and lattice
    /// generators run on the output lattice refined `k` times, `k` the smallest odd integer at
    /// least `oversample` (each coarse ray centre is a fine one, so the result is read off
    /// exactly): lengths then round to `delta / (2k)` instead of `delta / 2`. `None` chooses
    /// `k` (`auto_refinement`): the smallest that keeps every lattice generator within a
    /// quarter of the ray spacing of its length and the dexel tool within one ray spacing of
    /// the zonotope, as far as the memory limit allows.
    pub oversample: Option<f64>,
    /// Use shifted unions for lattice generators of the output frame (otherwise resample).
    pub lattice_shortcut: bool,
    /// Passed to the first dexelization of a mesh.
    pub dexelize: DexelizeOptions,
    /// Mesh path, dexel path, or the mesh path where it applies.
    pub method: Method,
    /// Bytes a dexelization may take (its bound, [`crate::sample::memory_estimate`]); `None` for
    /// [`memory_estimate::default_limit`].
    pub max_memory: Option<u64>,
}

impl OffsetOptions {
    /// Output along z at `resolution`, oversampling chosen automatically, lattice shortcut on, the mesh path
    /// where it is exact ([`Method::Auto`]), default memory limit.
    pub fn new(resolution: f64) -> OffsetOptions {
        OffsetOptions {
            resolution,
            direction: Axis::Z.unit(),
            oversample: None,
            lattice_shortcut: true,
            dexelize: DexelizeOptions::default(),
            method: Method::Auto,
            max_memory: None,
        }
    }

    /// The memory limit in force: [`OffsetOptions::max_memory`] or the default.
    pub fn memory_limit(&self) -> Option<u64> {
        self.max_memory.or_else(memory_estimate::default_limit)
    }
}

/// One step of the chain, for reports.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ChainStep {
    /// Dilation or erosion (reported as `op`).
    #[serde(rename = "op")]
    pub kind: Elementary,
    /// The generator.
    pub generator: Vec3,
    /// How it ran.
    pub method: SegmentMethod,
    /// For [`SegmentMethod::Lattice`]: how far the lateral length was rounded to whole steps,
    /// in spacings of the lattice it ran on (at most half a step: 1/2 along an axis,
    /// `sqrt(2) / 2` along a diagonal); 0 otherwise.
    pub rounding: f64,
}

/// A run of consecutive segment operations on one path, for reports.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Run {
    /// [`Method::Mesh`] or [`Method::Dexel`].
    pub method: Method,
    /// Segment operations in the run (entries of [`Offset::chain`]).
    pub segments: usize,
    /// Mesh path: triangles of the offset surface; 0 otherwise.
    pub surface_triangles: usize,
}

/// The result of [`offset`].
#[derive(Debug, Clone, PartialEq)]
pub struct Offset {
    /// The solid in the output frame.
    pub grid: DexelGrid,
    /// Every segment operation in the order it ran.
    pub chain: Vec<ChainStep>,
    /// How many resamplings ran.
    pub resamplings: usize,
    /// Rays of the first dexelization that ended unbalanced (dropped).
    pub unbalanced_rays: u64,
    /// Seconds spent per phase: `surface` (the mesh path's construction), `dexelize`,
    /// `resample`, `morphology`.
    pub seconds: Vec<(&'static str, f64)>,
    /// The runs of the chain, in order, with the path each took.
    pub runs: Vec<Run>,
    /// Mesh path: the bound of its surface's dexelization.
    pub memory_estimate: Option<MemoryEstimate>,
    /// [`Method::Auto`]: why the mesh path was not taken, when it was not.
    pub mesh_declined: Option<String>,
    /// The zonotopes the mesh path ran, when it ran.
    pub mesh_tool: Option<MeshTool>,
    /// The refinement of the output lattice the dexel steps ran on (odd; 1 for none).
    pub oversample: usize,
    /// The sum, over the elementary steps, of the Hausdorff distance between the zonotope the
    /// step ran (the hull of its displacements on dexels, `LatticeStep::hull_generators`,
    /// or of a resampling's generator and cells; the exact zonotope on the mesh) and the one
    /// asked for. A dilation is within this distance of the exact one, up to the sampling of
    /// the rays; an erosion, opening or closing is exact for a tool this close to the one
    /// asked for (which bounds no distance: a feature thinner than the tool by less than this
    /// may vanish or stay).
    pub tool_error: f64,
    /// What the caller should hear about: an oversampling cut short by the memory limit, a
    /// guarantee that does not hold.
    pub warnings: Vec<String>,
}

/// How far an offset may be from the exact one, for reports ([`Offset::error_bound`]).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct ErrorBound {
    /// [`Offset::tool_error`]: the zonotopes that ran against the ones asked for.
    pub tool: f64,
    /// The ball approximations against their balls, summed over the elementary steps (0 for
    /// a family or a tool, which are what was asked for).
    pub shape: f64,
    /// `tool + shape`.
    pub total: f64,
    /// What `total` is held to: the ball's tolerance per elementary step, or one ray spacing
    /// per step for a family or a tool.
    pub target: f64,
    /// Half the diagonal of a ray cell: how far between rays the result is not sampled.
    pub sampling: f64,
}

impl ErrorBound {
    /// A warning when the bound exceeds its target.
    pub fn warning(&self) -> Option<String> {
        (self.total > self.target * (1.0 + 1e-9)).then(|| {
            format!(
                "the offset may be {} from the exact one (tool {}, ball {}), more than the {} \
                 asked for: refine the resolution or raise the oversampling",
                short(self.total),
                short(self.tool),
                short(self.shape),
                short(self.target)
            )
        })
    }
}

/// A length with 4 significant digits.
fn short(x: f64) -> String {
    if x == 0.0 {
        return "0".into();
    }
    let digits = (3 - x.abs().log10().floor() as i32).max(0) as usize;
    format!("{x:.digits$}")
}

/// Why [`Method::Auto`] runs a sequence that continues after its leading run (an opening, a
/// closing) on dexels alone. Both ways use one tool in both halves; the mesh half would have
/// to run the hull of what the dexel steps do, two to three times as many segments as the
/// zonotope, whose surface grows with their square: measured on rocker-arm opened by the
/// truncated octahedron at 0.05 mm (64 mm), 2.9 s against 0.56 s on dexels, the same volume
/// to 1e-4; by the truncated cuboctahedron at 24 rays across, 15 s against 0.05 s.
const CONTINUES_ON_DEXELS: &str = "the sequence continues on dexels after its leading run, so \
     all of it runs there: one tool for both halves, faster than the mesh path with the hull of \
     the dexel steps, which the mesh method runs";

/// The zonotopes the mesh path's run was computed with.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MeshTool {
    /// The zonotopes asked for: the run is the whole sequence, exact.
    Exact,
    /// The hull of what the dexel steps after it do with the same zonotopes
    /// (`LatticeStep::hull_generators`), so that both halves of an opening or a closing use
    /// one tool, and `open(M) <= M <= close(M)` holds on every ray of the output frame.
    DexelHull,
}

impl MeshTool {
    /// `"exact"` or `"dexel-hull"`.
    pub fn as_str(self) -> &'static str {
        match self {
            MeshTool::Exact => "exact",
            MeshTool::DexelHull => "dexel-hull",
        }
    }
}

impl Offset {
    /// The error bound of this offset of `ops` by `zonotopes` (`None` for radius 0), where
    /// `ball_tolerance(r)` is the tolerance of the ball approximation of radius `r`, or `None`
    /// for a family or a tool.
    pub fn error_bound(
        &self,
        ops: &[Operation],
        zonotopes: &[Option<Zonotope>],
        ball_tolerance: &dyn Fn(f64) -> Option<f64>,
    ) -> ErrorBound {
        let delta = self.grid.frame().delta();
        let (mut shape, mut target) = (0.0, 0.0);
        for (op, z) in ops.iter().zip(zonotopes) {
            if let Some(z) = z {
                let n = op.elementary().len() as f64;
                match ball_tolerance(op.radius()) {
                    Some(t) => {
                        shape += n * z.hausdorff_to_ball(op.radius());
                        target += n * t;
                    }
                    None => target += n * delta,
                }
            }
        }
        ErrorBound {
            tool: self.tool_error,
            shape,
            total: self.tool_error + shape,
            target,
            sampling: delta * std::f64::consts::FRAC_1_SQRT_2,
        }
    }
}

/// How far a list of generators can grow a box, componentwise: `sum_k |g_k|`, plus for each
/// generator the slack of its sampling, `2 delta` (a lattice step rounds a length by at most
/// `delta / 2`; a resampling enlarges `P(R)` by at most a cell diagonal, Lemma 1).
fn reach(generators: &[Vec3], delta: f64) -> Vec3 {
    let mut e = [0.0; 3];
    for g in generators {
        for k in 0..3 {
            e[k] += g[k].abs() + 2.0 * delta;
        }
    }
    e
}

/// Whether any interval lies on the outermost rays of the frame: growth that reached the
/// border may have been cut there.
fn touches_border(grid: &DexelGrid) -> bool {
    let f = grid.frame();
    let (nu, nw) = (f.nu(), f.nw());
    (0..nu).any(|i| !grid.ray(i).is_empty() || !grid.ray((nw - 1) * nu + i).is_empty())
        || (0..nw).any(|j| !grid.ray(j * nu).is_empty() || !grid.ray(j * nu + nu - 1).is_empty())
}

struct Chain<'a> {
    options: &'a OffsetOptions,
    progress: &'a Progress,
    /// The output frame (fixed once the first grid is made).
    output: Frame,
    chain: Vec<ChainStep>,
    resamplings: usize,
    unbalanced: u64,
    seconds: [f64; 4],
    /// The mesh path's probe, the input dexelized in the output frame, kept when the mesh
    /// path is declined: the dexel path's first dexelization of the input, if it is in that
    /// frame, is this one.
    probe: Option<Dexelization>,
    /// Set when the mesh path is taken: the memory bound of dexelizing its surface in the
    /// output frame is checked, and its generators along the output rays are left for that
    /// dexelization, which takes them.
    surface: Option<AlongRays>,
}

impl Chain<'_> {
    fn timed<T>(&mut self, phase: usize, f: impl FnOnce() -> Result<T>) -> Result<T> {
        let t = Instant::now();
        let r = f();
        self.seconds[phase] += t.elapsed().as_secs_f64();
        r
    }

    fn grid_in(
        &mut self,
        solid: &mut Option<DexelGrid>,
        mesh: Option<&Mesh>,
        frame: &Frame,
    ) -> Result<DexelGrid> {
        match (solid.take(), mesh) {
            (Some(g), _) if g.frame() == frame => Ok(g),
            (Some(g), _) => {
                self.resamplings += 1;
                let progress = self.progress;
                let options = SampleOptions::default();
                let r = self.timed(1, || Solid::Grid(&g).sample(frame, &options, progress))?;
                Ok(r.grid)
            }
            (None, Some(m)) => {
                if let Some(d) = self.probe.take().filter(|d| d.grid.frame() == frame) {
                    if d.unbalanced_rays > 0 && !self.options.dexelize.allow_unbalanced {
                        return Err(Error::Unbalanced { rays: d.unbalanced_rays });
                    }
                    self.unbalanced += d.unbalanced_rays;
                    return Ok(d.grid);
                }
                let surface = if frame == &self.output { self.surface.take() } else { None };
                let (dexelize, progress) = (self.options.dexelize, self.progress);
                if let Some(along) = surface {
                    // The mesh path's surface, whose memory bound was checked with it.
                    let d =
                        self.timed(0, || dexelize_along(m, frame, &dexelize, progress, &along))?;
                    self.unbalanced += d.unbalanced_rays;
                    return Ok(d.grid);
                }
                let options = SampleOptions {
                    dexelize,
                    memory_limit: self.options.memory_limit(),
                    ..SampleOptions::default()
                };
                let sampled = self.timed(0, || Solid::Mesh(m).sample(frame, &options, progress))?;
                self.unbalanced += sampled.unbalanced_rays();
                Ok(sampled.grid)
            }
            (None, None) => Err(Error::InvalidParameter("nothing to offset".into())),
        }
    }
}

/// A chain step for progress reports, e.g. `dilate along (1,1,0)`: the generator's direction
/// scaled to a largest component of 1, to three decimals.
fn step_label(kind: Elementary, g: Vec3) -> String {
    let largest = g.iter().fold(0.0f64, |a, c| a.max(c.abs()));
    let c = g.map(|c| (c / largest * 1000.0).round() / 1000.0 + 0.0);
    let kind = kind.as_str();
    format!("{kind} along ({},{},{})", c[0], c[1], c[2])
}

fn check_radius(r: f64) -> Result<()> {
    if r >= 0.0 && r.is_finite() {
        Ok(())
    } else {
        Err(Error::InvalidParameter(format!("radius {r} must be finite and >= 0")))
    }
}

/// Applies `ops` in order to `solid`; `shape(r)` gives the zonotope of radius `r` (radius 0
/// is the identity and never calls it). The result is in the output frame of `options`.
pub fn offset(
    solid: Solid<'_>,
    ops: &[Operation],
    shape: &dyn Fn(f64) -> Result<Zonotope>,
    options: &OffsetOptions,
    progress: &Progress,
) -> Result<Offset> {
    if !(options.resolution > 0.0 && options.resolution.is_finite()) {
        return Err(Error::InvalidParameter(format!(
            "resolution {} must be positive and finite",
            options.resolution
        )));
    }
    if let Some(o) = options.oversample.filter(|o| !(*o >= 1.0 && o.is_finite())) {
        return Err(Error::InvalidParameter(format!("oversample {o} must be at least 1")));
    }
    for op in ops {
        check_radius(op.radius())?;
    }
    // Every elementary step with its zonotope; an opening's or a closing's first step, with
    // how its result is held to its operand (`clamps`).
    let mut steps: Vec<(Elementary, Zonotope)> = Vec::new();
    let mut clamps: Vec<(usize, SetOp)> = Vec::new();
    for op in ops {
        if op.radius() > 0.0 {
            let z = shape(op.radius())?;
            match op {
                Operation::Open(_) => clamps.push((steps.len(), SetOp::Intersection)),
                Operation::Close(_) => clamps.push((steps.len(), SetOp::Union)),
                _ => {}
            }
            steps.extend(op.elementary().into_iter().map(|d| (d, z.clone())));
        }
    }
    // A scene starts from its mesh (a mapped mesh leaf) or its grid.
    let operand = match solid {
        Solid::Scene(scene, root) => {
            let sample = SampleOptions {
                dexelize: options.dexelize,
                memory_limit: options.max_memory,
                morphology: MorphologyOptions {
                    method: options.method,
                    oversample: options.oversample,
                    lattice_shortcut: options.lattice_shortcut,
                },
                ..SampleOptions::default()
            };
            let (direction, delta) = (options.direction, options.resolution);
            Some(Operand::of(scene, root, direction, delta, &sample, progress)?)
        }
        // An implicit or voxel solid starts from its grid in the frame an offset covers it with.
        Solid::Implicit(_) | Solid::Voxels(_) => {
            let (direction, delta) = (options.direction, options.resolution);
            let frame = Frame::covering(&solid.bbox(), direction, delta, delta)?;
            let grid = solid.sample(&frame, &SampleOptions::default(), progress)?.grid;
            Some(Operand::Grid(grid, Box::default()))
        }
        _ => None,
    };
    let (solid, scene_report) = match &operand {
        Some(o @ Operand::Grid(_, report)) => (o.solid(), Some(report)),
        Some(o) => (o.solid(), None),
        None => (solid, None),
    };
    let (mesh, grid, start_box) = match solid {
        Solid::Mesh(m) => (Some(m), None, m.bbox()),
        Solid::Grid(g) => (None, Some(g.clone()), GridStats::of(g).bbox),
        Solid::Implicit(_) | Solid::Voxels(_) | Solid::Scene(..) => {
            unreachable!("an implicit, voxel or scene solid became its operand above")
        }
    };
    let mut warnings: Vec<String> = scene_report.map(|r| r.warnings.clone()).unwrap_or_default();
    if start_box.is_empty() {
        // Only a grid is ever empty: its offset is empty too, in its own frame.
        let frame = *grid.as_ref().expect("a mesh has a triangle").frame();
        warnings.push("the solid is empty, and so is its offset".into());
        return Ok(Offset {
            grid: DexelGrid::empty(frame, [0.0, 0.0]),
            chain: Vec::new(),
            resamplings: 0,
            unbalanced_rays: scene_report.map_or(0, |r| r.unbalanced_rays),
            seconds: ["surface", "dexelize", "resample", "morphology"].map(|p| (p, 0.0)).to_vec(),
            runs: Vec::new(),
            memory_estimate: None,
            mesh_declined: None,
            mesh_tool: None,
            oversample: 1,
            tool_error: 0.0,
            warnings,
        });
    }
    // The output frame covers the input grown by every dilation of the sequence.
    let total: Vec<Vec3> = steps
        .iter()
        .filter(|s| s.0 == Elementary::Dilate)
        .flat_map(|s| s.1.generators().to_vec())
        .collect();
    let out_box = start_box.grown(reach(&total, options.resolution));
    let coarse =
        Frame::covering(&out_box, options.direction, options.resolution, options.resolution)?;
    let leading = steps.iter().take_while(|s| s.0 == steps[0].0).count();
    let may_mesh = options.method != Method::Dexel && mesh.is_some() && leading > 0;
    let grid_size = grid.as_ref().map(|g| (g.fragments(), g.rays()));
    // The refinement of the output lattice: fixed, none when the mesh path may take the whole
    // sequence (chosen again if it declines), or chosen for the steps on dexels.
    let refine = |warnings: &mut Vec<String>| -> Result<usize> {
        Ok(match options.oversample {
            Some(o) => refinement(o),
            None => {
                let (k, limited) = auto_refinement(&coarse, &steps, options, mesh, grid_size)?;
                if let Some(w) = limited {
                    warnings.push(w);
                }
                k
            }
        })
    };
    let mut k = if may_mesh && leading == steps.len() && options.oversample.is_none() {
        1
    } else {
        refine(&mut warnings)?
    };
    let mut chain = Chain {
        options,
        progress,
        output: refined(&coarse, k)?,
        chain: Vec::new(),
        resamplings: 0,
        unbalanced: scene_report.map_or(0, |r| r.unbalanced_rays),
        seconds: [0.0; 4],
        probe: None,
        surface: None,
    };
    let mut current: Option<DexelGrid> = grid;
    let mut bbox = start_box;
    // The mesh path, for the leading run of one kind: with the zonotopes asked for when it is
    // the whole sequence, else (`Method::Mesh` only) with the hull of what the dexel steps
    // after it run.
    let mut surface: Option<Mesh> = None;
    let (mut runs, mut memory, mut mesh_declined, mut mesh_tool) = (Vec::new(), None, None, None);
    let mut tool_error = 0.0;
    match (options.method, mesh) {
        (Method::Dexel, _) => {}
        (Method::Mesh, None) => {
            return Err(Error::InvalidParameter("the mesh path needs a mesh, not a grid".into()))
        }
        (Method::Auto, Some(_)) if leading > 0 && leading < steps.len() => {
            mesh_declined = Some(CONTINUES_ON_DEXELS.into());
        }
        (_, Some(m)) if leading > 0 => {
            let whole = leading == steps.len();
            let tools = if whole {
                Ok(steps[..leading].to_vec())
            } else {
                shared_tools(&chain.output, &steps[..leading], options.lattice_shortcut)
            };
            let rest: usize = steps[leading..].iter().map(|s| s.1.generators().len()).sum();
            let kind = steps[0].0.as_str();
            progress.begin_step(1, 1 + rest, &format!("{kind} on the mesh"));
            let tried = match tools {
                Ok(run) => mesh_run(m, &run, &mut chain, whole).map(|r| (r, run)),
                Err(e) => {
                    warnings.push(format!("{e}; the mesh path ran the exact zonotope instead"));
                    let run = steps[..leading].to_vec();
                    mesh_run(m, &run, &mut chain, whole).map(|r| (r, run))
                }
            };
            match tried {
                Ok(((s, estimate), run)) => {
                    runs.push(Run {
                        method: Method::Mesh,
                        segments: chain.chain.len(),
                        surface_triangles: s.triangles().len(),
                    });
                    memory = Some(estimate);
                    surface = Some(s);
                    mesh_tool = Some(if whole { MeshTool::Exact } else { MeshTool::DexelHull });
                    for ((kind, z), (_, ran)) in steps[..leading].iter().zip(&run) {
                        tool_error += hausdorff_between(ran.generators(), z.generators());
                        for g in ran.generators().iter().filter(|_| *kind == Elementary::Dilate) {
                            bbox = bbox.grown(g.map(|c| c.abs() + 2.0 * options.resolution));
                        }
                    }
                }
                Err(Error::Cancelled) => return Err(Error::Cancelled),
                Err(e) if options.method == Method::Auto => {
                    mesh_declined = Some(e.to_string());
                    // The dexel path takes the whole sequence: refine for it.
                    let again = refine(&mut warnings)?;
                    if again != k {
                        k = again;
                        chain.output = refined(&coarse, k)?;
                        chain.probe = None;
                    }
                }
                Err(e) => return Err(e),
            }
        }
        _ => {}
    }
    let fine = options.resolution / options.oversample.unwrap_or(k as f64);
    let first = if surface.is_some() { leading } else { 0 };
    let mesh = surface.as_ref().or(mesh);
    let mut step = usize::from(surface.is_some());
    let step_count = step + steps[first..].iter().map(|s| s.1.generators().len()).sum::<usize>();
    // The operand of the opening or closing under way, when one of its steps resamples.
    let mut operand: Option<(DexelGrid, SetOp)> = None;
    for (s, &(kind, ref z)) in steps.iter().enumerate().skip(first) {
        if let Some(&(_, op)) = clamps.iter().find(|c| c.0 == s) {
            let output = chain.output;
            let resamples = z
                .generators()
                .iter()
                .any(|&g| !along_rays(&output, g) && lattice_step(&output, g, options).is_none());
            if resamples {
                // (A dexelization of the mesh here is a second one: its unbalanced rays are
                // counted once, by the chain's own.)
                let unbalanced = chain.unbalanced;
                let a = match &current {
                    Some(g) => chain.grid_in(&mut Some(g.clone()), None, &output)?,
                    None => chain.grid_in(&mut None, mesh, &output)?,
                };
                chain.unbalanced = unbalanced;
                operand = Some((a, op));
            }
        }
        // What the rest of the sequence can still add: this step's and later dilations.
        let later: Vec<Vec3> = steps[s..]
            .iter()
            .filter(|t| t.0 == Elementary::Dilate)
            .flat_map(|t| t.1.generators().to_vec())
            .collect();
        let pad = reach(&later, options.resolution);
        // Generators off the output lattice first (chained frame to frame), lattice ones last.
        let mut order: Vec<(Vec3, Option<LatticeStep>)> =
            z.generators().iter().map(|&g| (g, lattice_step(&chain.output, g, options))).collect();
        order.sort_by_key(|(_, l)| l.is_some());
        // The generators of the hull of what this step's segments do, for its tool error.
        let mut ran: Vec<Vec3> = Vec::new();
        for (g, lattice) in order {
            step += 1;
            progress.begin_step(step, step_count, &step_label(kind, g));
            let length = norm(g);
            let v = g.map(|c| c / length);
            let along_output = along_rays(&chain.output, g);
            let grid = if lattice.is_some() || along_output {
                let output = chain.output;
                chain.grid_in(&mut current, mesh, &output)?
            } else {
                let frame = Frame::covering(&bbox.grown(pad), v, fine, fine)?;
                ran.extend(resampling_cells(&frame, &chain.output));
                chain.grid_in(&mut current, mesh, &frame)?
            };
            let mut rounding = 0.0;
            let (method, next) = match lattice {
                Some(step) if !along_output => {
                    let r = chain.timed(2, || segment_lattice(&grid, &step, kind))?;
                    rounding = step.rounding();
                    ran.extend(step.hull_generators(grid.frame()));
                    (SegmentMethod::Lattice, r)
                }
                _ => {
                    let d = dot(g, grid.frame().direction()).abs();
                    let r = chain.timed(2, || match kind {
                        Elementary::Dilate => dilate_along(&grid, d),
                        Elementary::Erode => erode_along(&grid, d),
                    })?;
                    let m = if grid.frame() == &chain.output {
                        SegmentMethod::AlongRays
                    } else {
                        SegmentMethod::Resampled
                    };
                    ran.push(g);
                    (m, r)
                }
            };
            chain.chain.push(ChainStep { kind, generator: g, method, rounding });
            if kind == Elementary::Dilate {
                bbox = bbox.grown(g.map(|c| c.abs() + 2.0 * options.resolution));
            }
            current = Some(next);
            // Between segments too: a lattice step polls nothing, and an operation of a ball
            // is nine of them.
            chain.progress.check()?;
        }
        tool_error += hausdorff_between(&ran, z.generators());
        if clamps.iter().any(|c| c.0 + 1 == s) {
            if let Some((a, op)) = operand.take() {
                let output = chain.output;
                let result = chain.grid_in(&mut current, mesh, &output)?;
                current = Some(combine(op, &result, &a)?);
            }
        }
        chain.progress.check()?;
    }
    let dexel_segments = chain.chain.len() - runs.first().map_or(0, |r: &Run| r.segments);
    if dexel_segments > 0 {
        runs.push(Run { method: Method::Dexel, segments: dexel_segments, surface_triangles: 0 });
    }
    let output = chain.output;
    let grid = chain.grid_in(&mut current, mesh, &output)?;
    let grid = if k == 1 { grid } else { coarse_centres(&grid, &coarse, k)? };
    if touches_border(&grid) {
        return Err(Error::ResourceLimit(
            "the result reaches the edge of the output frame and may be clipped there".into(),
        ));
    }
    Ok(Offset {
        grid,
        chain: chain.chain,
        resamplings: chain.resamplings,
        unbalanced_rays: chain.unbalanced,
        seconds: vec![
            ("surface", chain.seconds[3]),
            ("dexelize", chain.seconds[0]),
            ("resample", chain.seconds[1]),
            ("morphology", chain.seconds[2]),
        ],
        runs,
        memory_estimate: memory,
        mesh_declined,
        mesh_tool,
        oversample: k,
        tool_error,
        warnings,
    })
}

/// Whether generator `g` runs along the rays of `frame`.
fn along_rays(frame: &Frame, g: Vec3) -> bool {
    norm(cross(g, frame.direction())) < 1e-12 * norm(g)
}

/// How generator `g` runs on the lattice of `frame`, where it does and the shortcut is on.
fn lattice_step(frame: &Frame, g: Vec3, options: &OffsetOptions) -> Option<LatticeStep> {
    LatticeStep::of(frame, g).filter(|_| options.lattice_shortcut)
}

/// The output lattice refined `k` times (odd `k`): each coarse ray centre is a fine one.
fn refined(coarse: &Frame, k: usize) -> Result<Frame> {
    if k == 1 {
        return Ok(*coarse);
    }
    Frame::new(
        coarse.direction(),
        coarse.u(),
        coarse.w(),
        coarse.origin(),
        coarse.delta() / k as f64,
        coarse.nu() * k,
        coarse.nw() * k,
    )
}

/// The generators of the cells a resampling into `frame` and back to `output` can move a
/// sample across: half a cell of each frame along its two lateral axes (Lemma 1).
fn resampling_cells(frame: &Frame, output: &Frame) -> Vec<Vec3> {
    let half = |f: &Frame, a: Vec3| a.map(|c| 0.5 * f.delta() * c);
    vec![
        half(frame, frame.u()),
        half(frame, frame.w()),
        half(output, output.u()),
        half(output, output.w()),
    ]
}

/// The generators the dexel path would run for `g` in the output lattice `frame`, as the hull
/// of their displacements ([`LatticeStep::hull_generators`]; `g` itself along the rays), or
/// `None` when `g` needs resampling.
fn dexel_tool(frame: &Frame, g: Vec3, lattice_shortcut: bool) -> Option<Vec<Vec3>> {
    if norm(cross(g, frame.direction())) <= 1e-12 * norm(g) {
        return Some(vec![g]);
    }
    LatticeStep::of(frame, g).filter(|_| lattice_shortcut).map(|s| s.hull_generators(frame))
}

/// The leading run's zonotopes replaced by the hulls of what the dexel steps run for them in
/// the output lattice `frame`, so that the mesh half of an opening or a closing runs the
/// dexel half's tool. An error when a generator needs resampling (no lattice direction): the
/// dexel half then moves samples by cells of other frames, which no hull of one frame holds.
fn shared_tools(
    frame: &Frame,
    run: &[(Elementary, Zonotope)],
    lattice_shortcut: bool,
) -> Result<Vec<(Elementary, Zonotope)>> {
    run.iter()
        .map(|&(kind, ref z)| {
            let mut gens = Vec::new();
            for &g in z.generators() {
                gens.extend(dexel_tool(frame, g, lattice_shortcut).ok_or_else(|| {
                    Error::InvalidParameter(format!(
                        "the generator {g:?} is on no lattice direction of the output frame, so \
                         the dexel half of this sequence resamples, and only the dexel path keeps \
                         open(M) <= M <= close(M)"
                    ))
                })?);
            }
            Ok((kind, Zonotope::from_generators(gens)?))
        })
        .collect()
}

/// The refinement of the output lattice for [`OffsetOptions::oversample`] `None`: the smallest
/// odd `k` (at most [`MAX_AUTO_REFINEMENT`]) at which every lattice generator's length rounds
/// by at most a quarter of the ray spacing and every elementary step's dexel tool is within one
/// ray spacing of its zonotope (Hausdorff distance), and whose grids fit the memory limit. The
/// second value is a warning when the limit stopped it short.
fn auto_refinement(
    coarse: &Frame,
    steps: &[(Elementary, Zonotope)],
    options: &OffsetOptions,
    mesh: Option<&Mesh>,
    grid: Option<(usize, usize)>,
) -> Result<(usize, Option<String>)> {
    let delta = coarse.delta();
    let good = |k: usize| -> Result<bool> {
        let frame = refined(coarse, k)?;
        let fine = delta / k as f64;
        for (_, z) in steps {
            let mut ran = Vec::new();
            for &g in z.generators() {
                match dexel_tool(&frame, g, options.lattice_shortcut) {
                    Some(hull) => {
                        let rounding = LatticeStep::of(&frame, g).map_or(0.0, |s| s.rounding());
                        if rounding * fine > 0.25 * delta * (1.0 + 1e-9) {
                            return Ok(false);
                        }
                        ran.extend(hull);
                    }
                    None => {
                        let own = Frame::covering(&coarse_box(coarse), unit_of(g), fine, fine)?;
                        ran.push(g);
                        ran.extend(resampling_cells(&own, &frame));
                    }
                }
            }
            if hausdorff_between(&ran, z.generators()) > delta * (1.0 + 1e-9) {
                return Ok(false);
            }
        }
        Ok(true)
    };
    // Bytes of the grids a chain on the refined lattice holds at once (the current one, a
    // window's inner union and the result), from the input's size.
    let bytes = |k: usize| -> Result<u64> {
        let frame = refined(coarse, k)?;
        Ok(3 * match (mesh, grid) {
            (Some(m), _) => estimate_dexelization(m, &frame).bytes,
            (None, Some((fragments, rays))) => {
                let per_ray = (fragments as u64 * 4) / (rays as u64).max(1) + 4;
                per_ray * frame.nu() as u64 * frame.nw() as u64
            }
            (None, None) => 0,
        })
    };
    let limit = options.memory_limit();
    let mut k = 1;
    while !good(k)? {
        if k + 2 > MAX_AUTO_REFINEMENT {
            return Ok((k, None));
        }
        if let Some(limit) = limit.filter(|&l| bytes(k + 2).map_or(true, |b| b > l)) {
            return Ok((
                k,
                Some(format!(
                    "the dexel steps ran on the output lattice refined {k} times: {} would \
                     keep their tool within a ray spacing but needs more than the memory \
                     limit of {}",
                    k + 2,
                    memory_estimate::human_bytes(limit)
                )),
            ));
        }
        k += 2;
    }
    Ok((k, None))
}

/// The largest refinement [`auto_refinement`] chooses.
const MAX_AUTO_REFINEMENT: usize = 7;

fn unit_of(g: Vec3) -> Vec3 {
    let l = norm(g);
    g.map(|c| c / l)
}

/// A box one cell wide at the frame's origin, to build a frame of another direction whose
/// basis is all that is needed.
fn coarse_box(frame: &Frame) -> Aabb {
    let o = frame.origin();
    Aabb { min: o, max: o.map(|c| c + frame.delta()) }
}

/// The mesh path for `run`, elementary operations all of one kind: checks its requirements
/// (module documentation), builds the offset surface and bounds its dexelization in the
/// output frame. Errors say which requirement failed.
///
/// When `whole`, the run is the whole sequence, and its generators along the output rays are
/// left out of the surface, for its dexelization (module documentation); they enter the chain
/// after the surface's, as [`SegmentMethod::AlongRays`].
fn mesh_run(
    mesh: &Mesh,
    run: &[(Elementary, Zonotope)],
    chain: &mut Chain<'_>,
    whole: bool,
) -> Result<(Mesh, MemoryEstimate)> {
    if mesh.uses_winding_rule() {
        return Err(Error::InvalidMesh(
            "the mesh path needs a closed, consistently oriented mesh, and this one takes the \
             winding rule (it is open or its orientation could not be repaired)"
                .into(),
        ));
    }
    let kind = run[0].0;
    let (output, progress) = (chain.output, chain.progress);
    let (along, generators): (Vec<Vec3>, Vec<Vec3>) = run
        .iter()
        .flat_map(|s| s.1.generators().to_vec())
        .partition(|&g| whole && generator_group(&output, g) == 2);
    memory_estimate::check(
        &estimate_dexelization(mesh, &output),
        chain.options.memory_limit(),
        "dexelizing the input to check the mesh path's requirements",
    )?;
    // The requirements' probe (a dexelization of the input) runs alongside the construction,
    // which is partly sequential. When the probe fails them, the construction stops at its
    // next generator: its surface, then partial, is dropped unused.
    let declined = AtomicBool::new(false);
    let build = || -> Result<(OffsetSurface, Vec<Vec3>)> {
        let mut surface = match kind {
            Elementary::Dilate => OffsetSurface::new(mesh)?,
            Elementary::Erode => OffsetSurface::complement(mesh)?,
        };
        let order = surface_order(&surface, &output, &generators);
        for &g in &order {
            progress.check()?;
            if declined.load(Ordering::Relaxed) {
                break;
            }
            surface.dilate(g)?;
        }
        Ok((surface, order))
    };
    let probe = || -> Result<(Dexelization, Result<()>, f64)> {
        let t = Instant::now();
        let options = DexelizeOptions { allow_unbalanced: true };
        let d = dexelize(mesh, &output, &options, progress)?;
        let verdict = mesh_requirements(&d, kind);
        declined.store(verdict.is_err(), Ordering::Relaxed);
        Ok((d, verdict, t.elapsed().as_secs_f64()))
    };
    // The probe first: on one thread the construction runs after it, and then stops before
    // its first generator if the probe failed.
    let t = Instant::now();
    let (probed, built) = rayon::join(probe, build);
    let together = t.elapsed().as_secs_f64();
    let (probe, verdict, seconds) = probed?;
    chain.seconds[0] += seconds;
    // Kept for the dexel path until the mesh path is taken.
    chain.probe = Some(probe);
    // The construction's errors come first: they say more about the input.
    let (surface, generators) = built.and_then(|b| verdict.map(|()| b))?;
    // The two ran side by side: the surface's time is what the pair took beyond the probe,
    // so that the phases add up to the wall-clock time.
    chain.seconds[3] += (together - seconds).max(0.0);
    let t = Instant::now();
    let result = match kind {
        Elementary::Dilate => surface.into_mesh()?,
        Elementary::Erode => surface.into_eroded_mesh()?,
    };
    chain.seconds[3] += t.elapsed().as_secs_f64();
    let estimate = estimate_dexelization(&result, &output);
    memory_estimate::check(
        &estimate,
        chain.options.memory_limit(),
        "dexelizing the offset surface",
    )?;
    // Only now that the mesh path is taken do its steps enter the chain, and the probe, of
    // the input, is of no more use.
    chain.probe = None;
    let half_lengths = along.iter().map(|&g| dot(g, output.direction()).abs() as f32).collect();
    chain.surface = Some(AlongRays { dilate: kind == Elementary::Dilate, half_lengths });
    chain.chain.extend(generators.iter().map(|&g| ChainStep {
        kind,
        generator: g,
        method: SegmentMethod::Mesh,
        rounding: 0.0,
    }));
    chain.chain.extend(along.iter().map(|&g| ChainStep {
        kind,
        generator: g,
        method: SegmentMethod::AlongRays,
        rounding: 0.0,
    }));
    Ok((result, estimate))
}

/// The mesh path's requirements on the winding numbers of the input, read from its
/// dexelization in the output frame (module documentation).
fn mesh_requirements(probe: &Dexelization, kind: Elementary) -> Result<()> {
    if probe.negative_winding_rays > 0 {
        return Err(Error::InvalidMesh(format!(
            "the mesh path needs a winding number >= 0 everywhere, but {} rays of the output \
             frame cross inside-out regions of the mesh",
            probe.negative_winding_rays
        )));
    }
    if kind == Elementary::Erode && probe.overlapping_rays > 0 {
        return Err(Error::InvalidMesh(format!(
            "the mesh path erodes only meshes whose shells do not overlap, but {} rays of the \
             output frame cross overlapping shells",
            probe.overlapping_rays
        )));
    }
    Ok(())
}

/// The mesh path's generators in the order whose surface is cheapest to dexelize. The sum is
/// the same in any order, but not the self-overlapping surface, whose dexelization is most of
/// the cost: every generator sweeps the quads of the ones before it.
///
/// - A generator along the rays goes last: its quads are parallel to the rays and cover
///   nothing, while any later generator would sweep their silhouettes too.
/// - The generators along the other two axes of the frame go just before it.
/// - Within each of these groups, the generator with the fewer silhouette edges on the input
///   goes first (the sort is stable), so that fewer quads are swept again.
///
/// Measured by the bound of the final dexelization's fragments at 0.05 mm against the
/// family's order:
/// - truncated cuboctahedron (axes first in the family) at r = 2 mm: 1.1 to 4.5 times fewer
///   on cheburashka, fandisk, homer and rocker-arm, dilated or eroded;
/// - cube at r = 2 mm: fandisk 2.4 times fewer (548 silhouette edges along y, 2963 along x,
///   from its nearly flat faces), rocker-arm 1.5 times; homer and cheburashka keep x first.
fn surface_order(surface: &OffsetSurface, frame: &Frame, generators: &[Vec3]) -> Vec<Vec3> {
    let mut keyed: Vec<(u8, usize, Vec3)> = generators
        .iter()
        .map(|&g| (generator_group(frame, g), surface.silhouette_edges(g), g))
        .collect();
    keyed.sort_by_key(|&(group, silhouette, _)| (group, silhouette));
    keyed.into_iter().map(|(_, _, g)| g).collect()
}

/// The group of [`surface_order`]: 2 along the rays, 1 along the frame's other axes, else 0.
fn generator_group(frame: &Frame, g: Vec3) -> u8 {
    let along = |axis: Vec3| norm(cross(g, axis)) <= 1e-9 * norm(g);
    if along(frame.direction()) {
        2
    } else if along(frame.u()) || along(frame.w()) {
        1
    } else {
        0
    }
}

/// The odd refinement of the output lattice for an oversampling factor.
fn refinement(oversample: f64) -> usize {
    let k = oversample.ceil().max(1.0) as usize;
    k | 1
}

/// The rays of `coarse` read off a grid on its lattice refined `k` times (odd `k`): coarse ray
/// `(i, j)` is fine ray `(k i + (k - 1) / 2, k j + (k - 1) / 2)`, through the same centre.
fn coarse_centres(fine: &DexelGrid, coarse: &Frame, k: usize) -> Result<DexelGrid> {
    let (nu, nuf, half) = (coarse.nu(), fine.frame().nu(), (k - 1) / 2);
    crate::grid::dexel_grid::build_rays(*coarse, fine.domain(), |r, out| {
        let (i, j) = (r % nu, r / nu);
        out.extend_from_slice(fine.ray((k * j + half) * nuf + k * i + half));
    })
}

/// One segment operation on the output lattice.
fn segment_lattice(grid: &DexelGrid, step: &LatticeStep, kind: Elementary) -> Result<DexelGrid> {
    match kind {
        Elementary::Dilate => dilate_lattice(grid, step),
        Elementary::Erode => erode_lattice(grid, step),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::ray_set_ops::{combine, complement, SetOp};
    use crate::mesh::primitives::{cuboid, icosphere, merge};
    use crate::sample::resample::resample;
    use crate::zonotope::Fit;

    fn unit_cube_tool(r: f64) -> Result<Zonotope> {
        Zonotope::from_generators(vec![[r, 0.0, 0.0], [0.0, r, 0.0], [0.0, 0.0, r]])
    }

    fn grid_of(mesh: &Mesh, frame: &Frame) -> DexelGrid {
        dexelize(mesh, frame, &DexelizeOptions::default(), &Progress::new()).unwrap().grid
    }

    fn same(a: &DexelGrid, b: &DexelGrid) -> bool {
        a.frame() == b.frame() && longest(a, b) == 0.0 && longest(b, a) == 0.0
    }

    /// The longest interval of `a - b`, ray by ray.
    fn longest(a: &DexelGrid, b: &DexelGrid) -> f32 {
        let d = combine(SetOp::Difference, a, b).unwrap();
        d.depths().chunks_exact(2).map(|p| p[1] - p[0]).fold(0.0, f32::max)
    }

    #[test]
    fn a_cancel_stops_the_chain_at_the_next_segment() {
        // Cancelled as the second of a ball dilation's nine lattice steps starts: no third.
        let steps = std::sync::Arc::new(std::sync::Mutex::new(0usize));
        let seen = steps.clone();
        let progress = Progress::new();
        let handle = progress.clone();
        let progress =
            progress.with_step_observer(std::sync::Arc::new(move |k: usize, _: usize, _: &str| {
                *seen.lock().unwrap() = k;
                if k == 2 {
                    handle.cancel();
                }
            }));
        let mesh = Mesh::new(icosphere([0.0; 3], 1.0, 3)).unwrap();
        let shape = |r| Zonotope::ball(r, r / 10.0, Fit::Best);
        let options = dexel_options(0.05);
        let result =
            offset(Solid::Mesh(&mesh), &[Operation::Dilate(0.3)], &shape, &options, &progress);
        assert!(matches!(result, Err(Error::Cancelled)), "{result:?}");
        assert_eq!(*steps.lock().unwrap(), 2);
    }

    #[test]
    fn each_step_of_the_chain_is_reported_with_its_number() {
        let steps = std::sync::Arc::new(std::sync::Mutex::new(Vec::new()));
        let seen = steps.clone();
        let progress = Progress::new().with_step_observer(std::sync::Arc::new(
            move |k: usize, n: usize, label: &str| {
                seen.lock().unwrap().push(format!("[{k}/{n}] {label}"));
            },
        ));
        let mesh = Mesh::new(cuboid([0.0; 3], [1.0; 3])).unwrap();
        let mut options = OffsetOptions::new(0.1);
        options.method = Method::Dexel;
        let ops = [Operation::Dilate(0.2), Operation::Erode(0.1)];
        offset(Solid::Mesh(&mesh), &ops, &unit_cube_tool, &options, &progress).unwrap();
        let steps = steps.lock().unwrap();
        assert_eq!(steps.len(), 6, "{steps:?}");
        assert!(steps[0].starts_with("[1/6] dilate along ("), "{steps:?}");
        assert!(steps[5].starts_with("[6/6] erode along ("), "{steps:?}");
        assert!(steps.iter().any(|s| s.ends_with("along (0,0,1)")), "{steps:?}");
        assert_eq!(step_label(Elementary::Dilate, [0.0, -0.2, 0.2]), "dilate along (0,-1,1)");
        assert_eq!(step_label(Elementary::Erode, [0.5, 0.25, 0.0]), "erode along (1,0.5,0)");
    }

    #[test]
    fn box_dilated_and_eroded_by_the_cube_is_the_exact_box() {
        let mesh = Mesh::new(cuboid([0.0; 3], [2.0, 1.5, 1.0])).unwrap();
        let p = Progress::new();
        for lattice_shortcut in [true, false] {
            let mut options = dexel_options(0.125);
            options.lattice_shortcut = lattice_shortcut;
            let run =
                |op| offset(Solid::Mesh(&mesh), &[op], &unit_cube_tool, &options, &p).unwrap();
            let d = run(Operation::Dilate(0.25));
            let grown = Mesh::new(cuboid([-0.25; 3], [2.25, 1.75, 1.25])).unwrap();
            assert!(same(&d.grid, &grid_of(&grown, d.grid.frame())), "shortcut {lattice_shortcut}");
            assert_eq!(GridStats::of(&d.grid).volume, 2.5 * 2.0 * 1.5);
            let e = run(Operation::Erode(0.25));
            let shrunk = Mesh::new(cuboid([0.25; 3], [1.75, 1.25, 0.75])).unwrap();
            assert!(
                same(&e.grid, &grid_of(&shrunk, e.grid.frame())),
                "shortcut {lattice_shortcut}"
            );
            assert_eq!(GridStats::of(&e.grid).volume, 1.5 * 1.0 * 0.5);
            assert_eq!(d.resamplings == 0, lattice_shortcut);
        }
    }

    #[test]
    fn erosion_is_dual_to_dilation_and_openings_and_closings_nest() {
        let mesh = Mesh::new(merge(&[
            icosphere([0.0; 3], 1.0, 3),
            cuboid([0.8, -0.3, -0.3], [1.6, 0.3, 0.3]),
        ]))
        .unwrap();
        let shape = |r| Zonotope::truncated_octahedron(r, Fit::Best);
        let options = dexel_options(0.05);
        let p = Progress::new();
        let m = offset(Solid::Mesh(&mesh), &[Operation::Dilate(0.0)], &shape, &options, &p)
            .unwrap()
            .grid;
        let frame = *m.frame();
        let run = |solid: Solid<'_>, op| {
            let g = offset(solid, &[op], &shape, &options, &p).unwrap().grid;
            crate::sample::resample::resample(&g, &frame, &p).unwrap().grid
        };
        let closed = run(Solid::Mesh(&mesh), Operation::Close(0.2));
        let opened = run(Solid::Mesh(&mesh), Operation::Open(0.2));
        // Closing contains M, M contains the opening (ray by ray).
        // Up to the rounding of f32 depths moved there and back.
        eprintln!("closing {:e} opening {:e}", longest(&m, &closed), longest(&opened, &m));
        assert!(longest(&m, &closed) <= 1e-6);
        assert!(longest(&opened, &m) <= 1e-6);
        assert!(GridStats::of(&opened).volume < GridStats::of(&m).volume);
        assert!(GridStats::of(&closed).volume > GridStats::of(&m).volume);
        // Erosion = complement of the dilation of the complement (Z is symmetric), with the
        // complement taken in a frame and a domain that reach past the dilation.
        let eroded = run(Solid::Grid(&m), Operation::Erode(0.2));
        let [lo, hi] = m.domain();
        let outside = complement(&m.with_domain([lo - 1.0, hi + 1.0])).unwrap();
        let grown = run(Solid::Grid(&outside), Operation::Dilate(0.2));
        let dual = complement(&grown.with_domain([lo - 1.0, hi + 1.0])).unwrap();
        let dual = dual.with_domain(eroded.domain());
        eprintln!("duality {:e} {:e}", longest(&eroded, &dual), longest(&dual, &eroded));
        assert!(longest(&eroded, &dual) <= 1e-6 && longest(&dual, &eroded) <= 1e-6);
        assert!(GridStats::of(&eroded).volume > 0.5);
    }

    #[test]
    fn oversampling_refines_the_lattice_rounding() {
        // Whole coarse steps are the exact dilation of the coarse P(R); refining the lattice
        // samples the solid itself finer. A box [0.03, 2.03] grown by 0.18 along x reaches
        // [-0.15, 2.21], which holds the coarse centres -0.0625 .. 2.1875 (19 cells); on the
        // coarse lattice the box is the cells [0, 2) grown by one step: 18 cells.
        let mesh = Mesh::new(cuboid([0.03, 0.0, 0.0], [2.03, 1.5, 1.0])).unwrap();
        let tool = |r: f64| Zonotope::from_generators(vec![[r, 0.0, 0.0]]);
        let p = Progress::new();
        let mut options = dexel_options(0.125);
        let width = |o: &OffsetOptions| {
            let d = offset(Solid::Mesh(&mesh), &[Operation::Dilate(0.18)], &tool, o, &p).unwrap();
            let b = GridStats::of(&d.grid).bbox;
            assert_eq!(d.grid.frame().delta(), 0.125);
            (b.max[0] - b.min[0], d.chain[0].rounding)
        };
        let (w, rounding) = width(&options);
        assert_eq!(w, 18.0 * 0.125);
        assert!((rounding - 0.44).abs() < 1e-9, "{rounding}");
        options.oversample = Some(2.5);
        let (w, rounding) = width(&options);
        assert_eq!(w, 19.0 * 0.125);
        assert!((rounding - 0.32).abs() < 1e-9, "{rounding}");
    }

    #[test]
    fn radius_zero_is_the_identity_and_bad_radii_are_errors() {
        let mesh = Mesh::new(cuboid([0.0; 3], [1.0; 3])).unwrap();
        let options = dexel_options(0.1);
        let p = Progress::new();
        let ops = [Operation::Dilate(0.0), Operation::Erode(0.0)];
        let id = offset(Solid::Mesh(&mesh), &ops, &unit_cube_tool, &options, &p).unwrap();
        assert_eq!(GridStats::of(&id.grid).volume, 1.0);
        assert!(id.chain.is_empty());
        for r in [-1.0, f64::NAN, f64::INFINITY] {
            let e =
                offset(Solid::Mesh(&mesh), &[Operation::Dilate(r)], &unit_cube_tool, &options, &p);
            assert!(matches!(e, Err(Error::InvalidParameter(_))), "{r}");
        }
    }

    /// The refined output frame an offset's dexel steps ran in.
    fn refined_output(o: &Offset) -> Frame {
        refined(o.grid.frame(), o.oversample).unwrap()
    }

    /// Same interval counts on every ray and endpoints within `tol`.
    fn close_to(a: &DexelGrid, b: &DexelGrid, tol: f32) -> bool {
        a.frame() == b.frame()
            && (0..a.rays()).all(|r| {
                let (x, y) = (a.ray(r), b.ray(r));
                x.len() == y.len() && x.iter().zip(y).all(|(p, q)| (p - q).abs() <= tol)
            })
    }

    /// Every operation on dexels: the tests of the chain itself, on the output lattice.
    fn dexel_options(resolution: f64) -> OffsetOptions {
        OffsetOptions {
            method: Method::Dexel,
            oversample: Some(1.0),
            ..OffsetOptions::new(resolution)
        }
    }

    fn mesh_options(resolution: f64) -> OffsetOptions {
        OffsetOptions {
            method: Method::Mesh,
            oversample: Some(1.0),
            ..OffsetOptions::new(resolution)
        }
    }

    #[test]
    fn mesh_path_box_offsets_are_their_closed_forms() {
        // Dilation: the zonotope of Z's generators and the box's half-extents, at the box's
        // centre. Erosion: the box shrunk by the support of Z along each axis.
        let (lo, hi) = ([0.1, -0.2, 0.05], [2.1, 1.3, 1.05]);
        let mesh = Mesh::new(cuboid(lo, hi)).unwrap();
        let centre = [0, 1, 2].map(|k| 0.5 * (lo[k] + hi[k]));
        let p = Progress::new();
        let families: [fn(f64, Fit) -> Result<Zonotope>; 4] = [
            Zonotope::cube,
            Zonotope::rhombic_dodecahedron,
            Zonotope::truncated_octahedron,
            Zonotope::truncated_cuboctahedron,
        ];
        for family in families {
            let shape = |r| family(r, Fit::Best);
            let z = shape(0.3).unwrap();
            let d = offset(
                Solid::Mesh(&mesh),
                &[Operation::Dilate(0.3)],
                &shape,
                &mesh_options(0.05),
                &p,
            )
            .unwrap();
            assert_eq!(d.runs.len(), 1);
            assert_eq!((d.runs[0].method, d.resamplings), (Method::Mesh, 0));
            // The generators along the rays are applied to the surface's dexelization.
            for s in &d.chain {
                let along = generator_group(d.grid.frame(), s.generator) == 2;
                let method = if along { SegmentMethod::AlongRays } else { SegmentMethod::Mesh };
                assert_eq!((s.method, s.kind), (method, Elementary::Dilate), "{z:?}");
            }
            let mut gens = z.generators().to_vec();
            gens.extend([0, 1, 2].map(|k| {
                let mut g = [0.0; 3];
                g[k] = 0.5 * (hi[k] - lo[k]);
                g
            }));
            let exact = Mesh::new(Zonotope::from_generators(gens).unwrap().mesh())
                .unwrap()
                .map_vertices(|q| [0, 1, 2].map(|k| q[k] + centre[k]))
                .unwrap();
            assert!(close_to(&d.grid, &grid_of(&exact, d.grid.frame()), 2e-5), "{z:?}");

            let e = offset(
                Solid::Mesh(&mesh),
                &[Operation::Erode(0.3)],
                &shape,
                &mesh_options(0.05),
                &p,
            )
            .unwrap();
            assert_eq!(e.runs[0].method, Method::Mesh);
            let h = [0, 1, 2].map(|k| {
                let mut n = [0.0; 3];
                n[k] = 1.0;
                z.support(n)
            });
            let shrunk =
                Mesh::new(cuboid([0, 1, 2].map(|k| lo[k] + h[k]), [0, 1, 2].map(|k| hi[k] - h[k])))
                    .unwrap();
            assert!(close_to(&e.grid, &grid_of(&shrunk, e.grid.frame()), 2e-5), "{z:?}");
        }
    }

    #[test]
    fn mesh_path_segments_along_the_rays_alone_move_the_box_faces() {
        // No generator left for the surface: the input itself is dexelized, and its rays
        // grow or shrink by the segment.
        let mesh = Mesh::new(cuboid([0.1, -0.2, 0.05], [2.1, 1.3, 1.05])).unwrap();
        let shape = |r: f64| Zonotope::from_generators(vec![[0.0, 0.0, r]]);
        let p = Progress::new();
        for (op, lo, hi) in
            [(Operation::Dilate(0.25), -0.2, 1.3), (Operation::Erode(0.25), 0.3, 0.8)]
        {
            let d = offset(Solid::Mesh(&mesh), &[op], &shape, &mesh_options(0.05), &p).unwrap();
            assert_eq!((d.runs.len(), d.runs[0].method), (1, Method::Mesh));
            assert_eq!(d.chain.len(), 1);
            assert_eq!(d.chain[0].method, SegmentMethod::AlongRays);
            let exact = Mesh::new(cuboid([0.1, -0.2, lo], [2.1, 1.3, hi])).unwrap();
            assert!(close_to(&d.grid, &grid_of(&exact, d.grid.frame()), 2e-5), "{op:?}");
        }
    }

    #[test]
    fn nested_shells_offset_exactly_on_the_mesh() {
        // A hollow box: the outer shell outward, the inner one inward (winding 0 or 1), so
        // both operations run on the mesh; by the axis tool, the closed forms are boxes.
        let hollow = |lo: f64, hi: f64, a: f64, b: f64| {
            let mut inner = cuboid([a; 3], [b; 3]);
            inner.triangles.iter_mut().for_each(|t| t.swap(1, 2));
            Mesh::new(merge(&[cuboid([lo; 3], [hi; 3]), inner])).unwrap()
        };
        let mesh = hollow(0.0, 4.0, 1.0, 3.0);
        let p = Progress::new();
        let options = mesh_options(0.125);
        for (op, exact) in [
            (Operation::Dilate(0.25), hollow(-0.25, 4.25, 1.25, 2.75)),
            (Operation::Erode(0.25), hollow(0.25, 3.75, 0.75, 3.25)),
        ] {
            let o = offset(Solid::Mesh(&mesh), &[op], &unit_cube_tool, &options, &p).unwrap();
            assert_eq!(o.runs[0].method, Method::Mesh, "{op:?}");
            assert!(close_to(&o.grid, &grid_of(&exact, o.grid.frame()), 0.0), "{op:?}");
        }
    }

    #[test]
    fn the_mesh_path_runs_axis_generators_last_and_the_ray_axis_at_the_end() {
        let mesh = Mesh::new(icosphere([0.0; 3], 1.0, 3)).unwrap();
        let shape = |r| Zonotope::truncated_cuboctahedron(r, Fit::Best);
        let p = Progress::new();
        let ops = [Operation::Dilate(0.3)];
        let o = offset(Solid::Mesh(&mesh), &ops, &shape, &mesh_options(0.05), &p).unwrap();
        let order: Vec<u8> =
            o.chain.iter().map(|s| generator_group(o.grid.frame(), s.generator)).collect();
        assert_eq!(order, [0, 0, 0, 0, 0, 0, 1, 1, 2]);
        let last = o.chain[8].generator;
        assert!(last[0] == 0.0 && last[1] == 0.0 && last[2] != 0.0, "{last:?}");
        // The family lists the axes first: the mesh path reorders it (the closed forms of
        // `mesh_path_box_offsets_are_their_closed_forms` hold in the new order).
        let z = shape(0.3).unwrap();
        assert_eq!(z.generators().len(), 9);
        assert!(
            generator_group(o.grid.frame(), z.generators()[0]) > 0,
            "the family starts with axes"
        );
    }

    #[test]
    fn openings_and_closings_that_resample_keep_their_rules() {
        // A tool's generators off the lattice are resampled: the opening is held inside the
        // solid and the closing around it, on every ray, and both still change it.
        let mesh = Mesh::new(merge(&[
            icosphere([0.0; 3], 1.0, 3),
            cuboid([0.8, -0.3, -0.3], [1.6, 0.3, 0.3]),
        ]))
        .unwrap();
        let shape = |r: f64| {
            let g = [[0.3, 0.9, 0.0], [0.9, -0.2, 0.4], [0.0, 0.0, 1.0]];
            Zonotope::from_generators(g.iter().map(|g| g.map(|c| c * r)).collect())
        };
        let p = Progress::new();
        let options = dexel_options(0.05);
        for op in [Operation::Open(0.2), Operation::Close(0.2)] {
            let o = offset(Solid::Mesh(&mesh), &[op], &shape, &options, &p).unwrap();
            assert!(o.resamplings > 0);
            assert_eq!(o.unbalanced_rays, 0);
            let solid = grid_of(&mesh, o.grid.frame());
            let (broken, changed) = match op {
                Operation::Open(_) => (longest(&o.grid, &solid), longest(&solid, &o.grid)),
                _ => (longest(&solid, &o.grid), longest(&o.grid, &solid)),
            };
            assert!(broken <= 1e-5, "{op:?}: {broken}");
            assert!(changed > 0.05, "{op:?}: {changed}");
        }
    }

    #[test]
    fn mixed_sequences_run_on_dexels_by_default_and_on_the_dexel_hull_when_asked() {
        let mesh = Mesh::new(merge(&[
            icosphere([0.0; 3], 1.0, 3),
            cuboid([0.8, -0.3, -0.3], [1.6, 0.3, 0.3]),
        ]))
        .unwrap();
        let shape = |r| Zonotope::truncated_octahedron(r, Fit::Best);
        let p = Progress::new();
        let dexel = dexel_options(0.05);
        let auto = OffsetOptions { method: Method::Auto, ..dexel.clone() };
        let on_mesh = OffsetOptions { method: Method::Mesh, ..dexel.clone() };
        let run = |ops: &[Operation], o: &OffsetOptions| {
            offset(Solid::Mesh(&mesh), ops, &shape, o, &p).unwrap()
        };
        // By default a closing runs on dexels alone, and says why.
        let closed = run(&[Operation::Close(0.2)], &auto);
        let kinds: Vec<Method> = closed.runs.iter().map(|r| r.method).collect();
        assert_eq!(kinds, [Method::Dexel]);
        assert!(closed.mesh_declined.as_deref().unwrap().contains("continues on dexels"));
        assert_eq!(closed.mesh_tool, None);
        let d = run(&[Operation::Close(0.2)], &dexel);
        assert_eq!(closed.grid, d.grid);
        // The mesh method runs the leading dilation with the hull of the dexel half's tool,
        // whose 6 steps follow.
        let meshed = run(&[Operation::Close(0.2)], &on_mesh);
        let kinds: Vec<Method> = meshed.runs.iter().map(|r| r.method).collect();
        assert_eq!(kinds, [Method::Mesh, Method::Dexel]);
        assert_eq!(meshed.mesh_tool, Some(MeshTool::DexelHull));
        let tools = shared_tools(
            &refined_output(&meshed),
            &[(Elementary::Dilate, shape(0.2).unwrap())],
            true,
        );
        let hull = tools.unwrap()[0].1.generators().len();
        assert_eq!((meshed.runs[0].segments, meshed.runs[1].segments), (hull, 6));
        // So the closing contains the solid on every ray, up to the f32 rounding of the moved
        // depths, and so does the dexel one.
        let solid = grid_of(&mesh, meshed.grid.frame());
        assert!(longest(&solid, &meshed.grid) <= 1e-5);
        assert!(longest(&grid_of(&mesh, d.grid.frame()), &d.grid) <= 1e-5);
        // Against the dexel path: the same frame, and the same tool, so within the sampling
        // of the surface's dexelization (a cell, in depth along a slope) of each other.
        assert_eq!(meshed.grid.frame(), d.grid.frame());
        let cell = 0.05 * 2f32.sqrt();
        assert!(longest(&meshed.grid, &d.grid) <= cell && longest(&d.grid, &meshed.grid) <= cell);
        // Z(0.1) (+) Z(0.1) = Z(0.2): two dilations on the mesh are the one, exactly, when
        // they are the whole sequence.
        let twice = run(&[Operation::Dilate(0.1), Operation::Dilate(0.1)], &auto);
        let once = run(&[Operation::Dilate(0.2)], &auto);
        assert_eq!((twice.mesh_tool, twice.runs[0].segments), (Some(MeshTool::Exact), 12));
        assert!(twice.tool_error < 1e-12 && twice.oversample == 1);
        let same_frame = resample(&twice.grid, once.grid.frame(), &p).unwrap().grid;
        assert!(close_to(&same_frame, &once.grid, 1e-5));
    }

    #[test]
    fn the_mesh_path_declines_what_it_cannot_do_exactly() {
        // Two overlapping spheres: dilation is exact on the mesh (winding >= 0), erosion is
        // not (the overlap has winding 2), so auto erodes on dexels and mesh refuses.
        let mesh =
            Mesh::new(merge(&[icosphere([0.0; 3], 1.0, 3), icosphere([0.9, 0.0, 0.0], 1.0, 3)]))
                .unwrap();
        let shape = |r| Zonotope::cube(r, Fit::Best);
        let p = Progress::new();
        let auto = OffsetOptions::new(0.05);
        let d = offset(Solid::Mesh(&mesh), &[Operation::Dilate(0.2)], &shape, &auto, &p).unwrap();
        assert_eq!(d.runs[0].method, Method::Mesh);
        let e = offset(Solid::Mesh(&mesh), &[Operation::Erode(0.2)], &shape, &auto, &p).unwrap();
        assert_eq!(e.runs[0].method, Method::Dexel);
        assert!(e.mesh_declined.as_deref().unwrap().contains("overlapping shells"));
        // The dexel path starts from the probe's grid, which is the dexel method's own.
        let dexel = dexel_options(0.05);
        let on_dexels = |op, o: &OffsetOptions| offset(Solid::Mesh(&mesh), &[op], &shape, o, &p);
        assert_eq!(e.grid, on_dexels(Operation::Erode(0.2), &dexel).unwrap().grid);
        let err =
            offset(Solid::Mesh(&mesh), &[Operation::Erode(0.2)], &shape, &mesh_options(0.05), &p)
                .unwrap_err();
        assert!(err.to_string().contains("overlapping shells"), "{err}");
        // A grid is no mesh; a memory limit below the bound is a resource limit.
        let g = grid_of(&mesh, d.grid.frame());
        let err =
            offset(Solid::Grid(&g), &[Operation::Dilate(0.2)], &shape, &mesh_options(0.05), &p)
                .unwrap_err();
        assert!(matches!(err, Error::InvalidParameter(_)), "{err}");
        let estimate = d.memory_estimate.unwrap();
        assert!(estimate.fragments as usize >= d.grid.fragments());
        let input = estimate_dexelization(&mesh, d.grid.frame());
        assert!(input.bytes < estimate.bytes);
        let limit = (input.bytes + estimate.bytes) / 2;
        let tight = OffsetOptions { max_memory: Some(limit), ..mesh_options(0.05) };
        let err =
            offset(Solid::Mesh(&mesh), &[Operation::Dilate(0.2)], &shape, &tight, &p).unwrap_err();
        assert!(matches!(&err, Error::OutOfMemory(m) if m.contains("memory limit")), "{err}");
        let tight_auto = OffsetOptions { method: Method::Auto, ..tight };
        let r =
            offset(Solid::Mesh(&mesh), &[Operation::Dilate(0.2)], &shape, &tight_auto, &p).unwrap();
        assert_eq!(r.runs[0].method, Method::Dexel);
        assert!(r.mesh_declined.unwrap().contains("memory limit"));
        assert_eq!(r.grid, on_dexels(Operation::Dilate(0.2), &dexel).unwrap().grid);
        // Regression: the declined mesh steps are not in the chain.
        assert_eq!(r.chain.len(), 3);
        assert!(r.chain.iter().all(|s| s.method != SegmentMethod::Mesh));
    }

    #[test]
    fn a_declined_open_mesh_is_dexelized_as_the_dexel_path_would() {
        let mut open = cuboid([0.0; 3], [1.0, 1.0, 0.5]);
        open.triangles.drain(..2);
        let mesh = Mesh::new(open).unwrap();
        let shape = |r| Zonotope::cube(r, Fit::Best);
        let p = Progress::new();
        let ops = [Operation::Dilate(0.1)];
        let run = |o: &OffsetOptions| offset(Solid::Mesh(&mesh), &ops, &shape, o, &p);
        let auto = OffsetOptions::new(0.05);
        let dexel = OffsetOptions { method: Method::Dexel, ..auto.clone() };
        let (a, d) = (run(&auto).unwrap_err(), run(&dexel).unwrap_err());
        assert!(matches!(a, Error::Unbalanced { rays } if rays > 0), "{a}");
        assert_eq!(a.to_string(), d.to_string());
        let tolerant = |o: &OffsetOptions| OffsetOptions {
            dexelize: DexelizeOptions { allow_unbalanced: true },
            ..o.clone()
        };
        let (a, d) = (run(&tolerant(&auto)).unwrap(), run(&tolerant(&dexel)).unwrap());
        assert!(a.mesh_declined.unwrap().contains("closed"));
        assert!(a.unbalanced_rays > 0);
        assert_eq!((a.grid, a.unbalanced_rays), (d.grid, d.unbalanced_rays));
    }
}
