//! Chained segment offsetting: any sequence of dilations and erosions of a solid by a
//! zonotope, as a chain of segment operations on dexel grids (paper sections 4.2 and 6).
//!
//! `M (+) Z = (((M (+) s_1) (+) s_2) ...) (+) s_k` and `M (-) Z = (((M (-) s_1) (-) s_2) ...)`.
//! Each segment runs in a grid where it is cheap and exact:
//! - a generator along a lattice direction of the output frame (the axes and face diagonals,
//!   which carry all four zonotope families in a z-up frame) runs there by shifted unions
//!   ([`crate::lattice_segment`]), with no resampling;
//! - any other generator runs along its own rays ([`crate::segment_morphology`]) in a frame
//!   aligned with it, reached by resampling ([`crate::resample`]); consecutive such generators
//!   chain from frame to frame, and a mesh input is dexelized directly along the first one.
//!
//! Every intermediate frame covers the current solid grown by what the remaining generators
//! can still add, so nothing is clipped (exactness rule 4).

use std::time::Instant;

use crate::dexel_grid::DexelGrid;
use crate::dexelize_mesh::{dexelize, DexelizeOptions};
use crate::error::{Error, Result};
use crate::frame::{Axis, Frame};
use crate::geometry::{dot, norm, Aabb, Vec3};
use crate::lattice_segment::{dilate_lattice, erode_lattice, LatticeStep};
use crate::mesh::Mesh;
use crate::progress::Progress;
use crate::resample::resample;
use crate::segment_morphology::{dilate_along, erode_along};
use crate::stats::GridStats;
use crate::zonotope::Zonotope;

/// A morphological operation by the zonotope scaled to a radius.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Operation {
    /// `A (+) Z`
    Dilate(f64),
    /// `A (-) Z`
    Erode(f64),
    /// `(A (-) Z) (+) Z`
    Open(f64),
    /// `(A (+) Z) (-) Z`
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

    /// The operation as its elementary dilations (`true`) and erosions (`false`), in order.
    fn elementary(self) -> Vec<bool> {
        match self {
            Operation::Dilate(_) => vec![true],
            Operation::Erode(_) => vec![false],
            Operation::Open(_) => vec![false, true],
            Operation::Close(_) => vec![true, false],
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
    /// exactly): lengths then round to `delta / (2k)` instead of `delta / 2`.
    pub oversample: f64,
    /// Use shifted unions for lattice generators of the output frame (otherwise resample).
    pub lattice_shortcut: bool,
    /// Passed to the first dexelization of a mesh.
    pub dexelize: DexelizeOptions,
}

impl OffsetOptions {
    /// Output along z at `resolution`, no oversampling, lattice shortcut on.
    pub fn new(resolution: f64) -> OffsetOptions {
        OffsetOptions {
            resolution,
            direction: Axis::Z.unit(),
            oversample: 1.0,
            lattice_shortcut: true,
            dexelize: DexelizeOptions::default(),
        }
    }
}

/// One step of the chain, for reports.
#[derive(Debug, Clone, PartialEq)]
pub struct ChainStep {
    /// Dilation (`true`) or erosion.
    pub dilate: bool,
    /// The generator.
    pub generator: Vec3,
    /// How it ran.
    pub method: SegmentMethod,
    /// For [`SegmentMethod::Lattice`]: how far the lateral length was rounded to whole steps,
    /// in cells (at most 1/2); 0 otherwise.
    pub rounding: f64,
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
    /// Seconds spent per phase: `dexelize`, `resample`, `morphology`.
    pub seconds: Vec<(&'static str, f64)>,
}

/// The solid to offset: a mesh, dexelized by the chain where it suits it, or a grid.
pub enum Solid<'a> {
    /// A closed mesh.
    Mesh(&'a Mesh),
    /// A dexel grid in any frame.
    Grid(&'a DexelGrid),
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

fn grow(b: &Aabb, e: Vec3) -> Aabb {
    Aabb { min: [0, 1, 2].map(|k| b.min[k] - e[k]), max: [0, 1, 2].map(|k| b.max[k] + e[k]) }
}

struct Chain<'a> {
    options: &'a OffsetOptions,
    progress: &'a Progress,
    /// The output frame (fixed once the first grid is made).
    output: Frame,
    chain: Vec<ChainStep>,
    resamplings: usize,
    unbalanced: u64,
    seconds: [f64; 3],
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
                let r = self.timed(1, || resample(&g, frame, progress))?;
                if r.clipped_intervals > 0 {
                    return Err(Error::ResourceLimit(format!(
                        "resampling clipped {} intervals at the edge of an intermediate frame",
                        r.clipped_intervals
                    )));
                }
                Ok(r.grid)
            }
            (None, Some(m)) => {
                let (opts, progress) = (self.options.dexelize, self.progress);
                let d = self.timed(0, || dexelize(m, frame, &opts, progress))?;
                self.unbalanced += d.unbalanced_rays;
                Ok(d.grid)
            }
            (None, None) => Err(Error::InvalidParameter("nothing to offset".into())),
        }
    }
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
    if !(options.oversample >= 1.0 && options.oversample.is_finite()) {
        return Err(Error::InvalidParameter(format!(
            "oversample {} must be at least 1",
            options.oversample
        )));
    }
    for op in ops {
        check_radius(op.radius())?;
    }
    // Every elementary step with its zonotope.
    let mut steps: Vec<(bool, Zonotope)> = Vec::new();
    for op in ops {
        if op.radius() > 0.0 {
            let z = shape(op.radius())?;
            steps.extend(op.elementary().into_iter().map(|d| (d, z.clone())));
        }
    }
    let (mesh, grid, start_box) = match solid {
        Solid::Mesh(m) => (Some(m), None, m.bbox()),
        Solid::Grid(g) => (None, Some(g.clone()), GridStats::of(g).bbox),
    };
    if start_box.is_empty() {
        return Err(Error::InvalidParameter("the solid is empty".into()));
    }
    // The output frame covers the input grown by every dilation of the sequence.
    let total: Vec<Vec3> =
        steps.iter().filter(|s| s.0).flat_map(|s| s.1.generators().to_vec()).collect();
    let fine = options.resolution / options.oversample;
    let out_box = grow(&start_box, reach(&total, options.resolution));
    let coarse =
        Frame::covering(&out_box, options.direction, options.resolution, options.resolution)?;
    let k = refinement(options.oversample);
    let output = if k == 1 {
        coarse
    } else {
        Frame::new(
            coarse.direction(),
            coarse.u(),
            coarse.w(),
            coarse.origin(),
            coarse.delta() / k as f64,
            coarse.nu() * k,
            coarse.nw() * k,
        )?
    };
    let mut chain = Chain {
        options,
        progress,
        output,
        chain: Vec::new(),
        resamplings: 0,
        unbalanced: 0,
        seconds: [0.0; 3],
    };
    let mut current: Option<DexelGrid> = grid;
    let mut bbox = start_box;
    for (s, (dilate, z)) in steps.iter().enumerate() {
        // What the rest of the sequence can still add: this step's and later dilations.
        let later: Vec<Vec3> =
            steps[s..].iter().filter(|t| t.0).flat_map(|t| t.1.generators().to_vec()).collect();
        let pad = reach(&later, options.resolution);
        // Generators off the output lattice first (chained frame to frame), lattice ones last.
        let mut order: Vec<(Vec3, Option<LatticeStep>)> = z
            .generators()
            .iter()
            .map(|&g| (g, LatticeStep::of(&chain.output, g).filter(|_| options.lattice_shortcut)))
            .collect();
        order.sort_by_key(|(_, l)| l.is_some());
        for (g, lattice) in order {
            let length = norm(g);
            let v = g.map(|c| c / length);
            let along_output = norm(crate::geometry::cross(v, chain.output.direction())) < 1e-12;
            let grid = if lattice.is_some() || along_output {
                let output = chain.output;
                chain.grid_in(&mut current, mesh, &output)?
            } else {
                let frame = Frame::covering(&grow(&bbox, pad), v, fine, fine)?;
                chain.grid_in(&mut current, mesh, &frame)?
            };
            let mut rounding = 0.0;
            let (method, next) = match lattice {
                Some(step) if !along_output => {
                    let r = chain.timed(2, || segment_lattice(&grid, &step, *dilate))?;
                    rounding = step.rounding(grid.frame(), g);
                    (SegmentMethod::Lattice, r)
                }
                _ => {
                    let d = dot(g, grid.frame().direction()).abs();
                    let r = chain.timed(2, || {
                        if *dilate {
                            dilate_along(&grid, d)
                        } else {
                            erode_along(&grid, d)
                        }
                    })?;
                    let m = if grid.frame() == &chain.output {
                        SegmentMethod::AlongRays
                    } else {
                        SegmentMethod::Resampled
                    };
                    (m, r)
                }
            };
            chain.chain.push(ChainStep { dilate: *dilate, generator: g, method, rounding });
            if *dilate {
                bbox = grow(&bbox, g.map(|c| c.abs() + 2.0 * options.resolution));
            }
            current = Some(next);
        }
        chain.progress.check()?;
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
            ("dexelize", chain.seconds[0]),
            ("resample", chain.seconds[1]),
            ("morphology", chain.seconds[2]),
        ],
    })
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
    crate::dexel_grid::build_rays(*coarse, fine.domain(), |r, out| {
        let (i, j) = (r % nu, r / nu);
        out.extend_from_slice(fine.ray((k * j + half) * nuf + k * i + half));
    })
}

/// One segment operation on the output lattice.
fn segment_lattice(grid: &DexelGrid, step: &LatticeStep, dilate: bool) -> Result<DexelGrid> {
    if dilate {
        dilate_lattice(grid, step)
    } else {
        erode_lattice(grid, step)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::primitives::{cuboid, icosphere, merge};
    use crate::ray_set_ops::{combine, complement, SetOp};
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
    fn box_dilated_and_eroded_by_the_cube_is_the_exact_box() {
        let mesh = Mesh::new(cuboid([0.0; 3], [2.0, 1.5, 1.0])).unwrap();
        let p = Progress::new();
        for lattice_shortcut in [true, false] {
            let mut options = OffsetOptions::new(0.125);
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
        let options = OffsetOptions::new(0.05);
        let p = Progress::new();
        let m = offset(Solid::Mesh(&mesh), &[Operation::Dilate(0.0)], &shape, &options, &p)
            .unwrap()
            .grid;
        let frame = *m.frame();
        let run = |solid: Solid<'_>, op| {
            let g = offset(solid, &[op], &shape, &options, &p).unwrap().grid;
            crate::resample::resample(&g, &frame, &p).unwrap().grid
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
        let mut options = OffsetOptions::new(0.125);
        let width = |o: &OffsetOptions| {
            let d = offset(Solid::Mesh(&mesh), &[Operation::Dilate(0.18)], &tool, o, &p).unwrap();
            let b = GridStats::of(&d.grid).bbox;
            assert_eq!(d.grid.frame().delta(), 0.125);
            (b.max[0] - b.min[0], d.chain[0].rounding)
        };
        let (w, rounding) = width(&options);
        assert_eq!(w, 18.0 * 0.125);
        assert!((rounding - 0.44).abs() < 1e-9, "{rounding}");
        options.oversample = 2.5;
        let (w, rounding) = width(&options);
        assert_eq!(w, 19.0 * 0.125);
        assert!((rounding - 0.32).abs() < 1e-9, "{rounding}");
    }

    #[test]
    fn radius_zero_is_the_identity_and_bad_radii_are_errors() {
        let mesh = Mesh::new(cuboid([0.0; 3], [1.0; 3])).unwrap();
        let options = OffsetOptions::new(0.1);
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
}
