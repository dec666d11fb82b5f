//! The solids dexmorph reads, and the one call that samples any of them into a frame.
//!
//! Every command reaches a dexel grid through [`Solid::sample`]: a mesh is dexelized, its
//! memory bound checked first; a grid is resampled exactly, and a frame that would clip it is
//! an error; an implicit solid ([`crate::implicit`]) has its crossings found along the rays, a
//! voxel solid ([`voxels`]) its cells traversed; a scene ([`scene`]) is evaluated
//! ([`evaluate_scene`]), its leaves sampled through this same call. Callers that can use a grid as it is (a frame they accept) do not sample it.

pub mod evaluate_scene;
pub mod scene;
pub mod voxels;

use crate::implicit::{Implicit, ImplicitReport};
use crate::offset::Method;
use crate::sample::dexelize_mesh::{dexelize, Dexelization, DexelizeOptions};
use crate::sample::dexelize_winding::WindingReport;
use crate::sample::memory_estimate::check_dexelization;
use crate::sample::resample::{resample, ResampleMethod};
use crate::{Aabb, DexelGrid, Error, Frame, GridStats, Mesh, Progress, Result};
use evaluate_scene::{evaluate, frame_box, SceneReport};
use scene::{NodeId, Scene};
use voxels::{VoxelReport, Voxels};

/// A solid: a closed mesh, a dexel grid in any frame, or a node of a scene.
#[derive(Debug, Clone, Copy)]
pub enum Solid<'a> {
    /// A closed mesh.
    Mesh(&'a Mesh),
    /// A dexel grid in any frame.
    Grid(&'a DexelGrid),
    /// The points of a box where a function is at most 0.
    Implicit(&'a Implicit),
    /// A voxel array mapped into the world.
    Voxels(&'a Voxels),
    /// A node of a scene: CSG of solids with morphology inside.
    Scene(&'a Scene, NodeId),
}

/// How a solid is sampled into a frame.
#[derive(Debug, Clone, Copy, Default)]
pub struct SampleOptions {
    /// For a mesh: whether unbalanced rays are dropped (else an error).
    pub dexelize: DexelizeOptions,
    /// For a mesh: the memory its dexelization may take, in bytes (`None`: the default limit,
    /// [`crate::sample::memory_estimate::default_limit`]).
    pub memory_limit: Option<u64>,
    /// For a grid: leave out what lies outside the frame instead of failing with
    /// [`Error::Clipped`] (a scene's windows, which cover what their parent needs).
    pub clip: bool,
    /// For a scene: how its morphology nodes run.
    pub morphology: MorphologyOptions,
}

/// How the morphology nodes of a scene run ([`crate::offset::OffsetOptions`], whose spacing
/// and direction are the frame's).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MorphologyOptions {
    /// The mesh path where it applies, or the dexel path.
    pub method: Method,
    /// [`crate::offset::OffsetOptions::oversample`].
    pub oversample: Option<f64>,
    /// [`crate::offset::OffsetOptions::lattice_shortcut`].
    pub lattice_shortcut: bool,
}

impl Default for MorphologyOptions {
    /// As [`crate::offset::OffsetOptions::new`]: auto method, automatic oversampling, the
    /// lattice shortcut on.
    fn default() -> MorphologyOptions {
        MorphologyOptions { method: Method::Auto, oversample: None, lattice_shortcut: true }
    }
}

/// A solid sampled in a frame, and what the sampling reported.
#[derive(Debug)]
pub struct Sampled {
    /// The grid in the frame asked for.
    pub grid: DexelGrid,
    /// How it was made.
    pub how: Sampling,
}

/// How a solid became a grid, and what that reported.
#[derive(Debug, Clone, PartialEq)]
pub enum Sampling {
    /// A mesh, dexelized: what the dexelization left out or interpreted (as in
    /// [`Dexelization`]).
    Dexelized {
        /// Rays whose intervals were dropped as unbalanced.
        unbalanced_rays: u64,
        /// Rays crossing inside-out regions, taken as outside there.
        negative_winding_rays: u64,
        /// Triangles reaching outside the frame's cells.
        clipped_triangles: u64,
        /// What the winding rule did, for a mesh that takes it.
        winding: Option<WindingReport>,
    },
    /// A grid, resampled exactly.
    Resampled {
        /// The method that ran.
        method: ResampleMethod,
        /// Source intervals reaching outside the frame's cells, left out (only with
        /// [`SampleOptions::clip`]; an error otherwise).
        clipped_intervals: u64,
    },
    /// An implicit solid, its crossings found along the rays.
    Found(ImplicitReport),
    /// A voxel solid, traversed along the rays.
    Traversed(VoxelReport),
    /// A scene, evaluated.
    Evaluated(SceneReport),
}

impl Sampled {
    fn of(d: Dexelization) -> Sampled {
        let how = Sampling::Dexelized {
            unbalanced_rays: d.unbalanced_rays,
            negative_winding_rays: d.negative_winding_rays,
            clipped_triangles: d.clipped_triangles,
            winding: d.winding,
        };
        Sampled { grid: d.grid, how }
    }

    /// Rays whose intervals were dropped as unbalanced (0 for a grid).
    pub fn unbalanced_rays(&self) -> u64 {
        match self.how {
            Sampling::Dexelized { unbalanced_rays, .. } => unbalanced_rays,
            Sampling::Resampled { .. } | Sampling::Found(_) | Sampling::Traversed(_) => 0,
            Sampling::Evaluated(ref r) => r.unbalanced_rays,
        }
    }
}

impl Solid<'_> {
    /// The solid's bounding box: the mesh's, the boxes of the grid's intervals, or the
    /// scene node's; for a scene node that is empty (an intersection of disjoint parts), the
    /// box of the scene's leaves, so that a frame can still be made for its empty grid.
    pub fn bbox(&self) -> Aabb {
        match self {
            Solid::Mesh(m) => m.bbox(),
            Solid::Grid(g) => GridStats::of(g).bbox,
            Solid::Implicit(f) => f.bbox(),
            Solid::Voxels(v) => v.bbox(),
            Solid::Scene(s, root) => frame_box(s, *root),
        }
    }

    /// The solid sampled along the rays of `frame`.
    ///
    /// A mesh is dexelized ([`dexelize`]) once its memory bound fits `options.memory_limit`
    /// ([`Error::OutOfMemory`] otherwise); a grid is resampled exactly ([`resample`]), and
    /// [`Error::Clipped`] when part of it lies outside the frame's cells (unless
    /// `options.clip`); a scene is evaluated ([`evaluate_scene`]).
    pub fn sample(
        &self,
        frame: &Frame,
        options: &SampleOptions,
        progress: &Progress,
    ) -> Result<Sampled> {
        match self {
            Solid::Mesh(m) => {
                check_dexelization(m, frame, options.memory_limit)?;
                Ok(Sampled::of(dexelize(m, frame, &options.dexelize, progress)?))
            }
            Solid::Grid(g) => {
                let r = resample(g, frame, progress)?;
                if r.clipped_intervals > 0 && !options.clip {
                    return Err(Error::Clipped { intervals: r.clipped_intervals });
                }
                let how = Sampling::Resampled {
                    method: r.method,
                    clipped_intervals: r.clipped_intervals,
                };
                Ok(Sampled { grid: r.grid, how })
            }
            Solid::Implicit(f) => {
                let (grid, report) = f.sample(frame, progress)?;
                Ok(Sampled { grid, how: Sampling::Found(report) })
            }
            Solid::Voxels(v) => {
                let (grid, report) = v.sample(frame, progress)?;
                Ok(Sampled { grid, how: Sampling::Traversed(report) })
            }
            Solid::Scene(scene, root) => {
                let (grid, report) = evaluate(scene, *root, frame, options, progress)?;
                Ok(Sampled { grid, how: Sampling::Evaluated(report) })
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::primitives::cuboid;

    fn block() -> Mesh {
        Mesh::new(cuboid([0.0; 3], [2.0, 1.0, 1.5])).unwrap()
    }

    #[test]
    fn a_mesh_and_its_grid_sample_to_the_same_rays() {
        let mesh = block();
        let own = Frame::covering(&mesh.bbox(), [0.0, 0.0, 1.0], 0.125, 0.125).unwrap();
        let p = Progress::default();
        let options = SampleOptions::default();
        let grid = Solid::Mesh(&mesh).sample(&own, &options, &p).unwrap().grid;
        let wide = Frame::covering(&mesh.bbox(), [0.0, 0.0, 1.0], 0.125, 0.5).unwrap();
        let from_mesh = Solid::Mesh(&mesh).sample(&wide, &options, &p).unwrap();
        let from_grid = Solid::Grid(&grid).sample(&wide, &options, &p).unwrap();
        let axis = Sampling::Resampled { method: ResampleMethod::Axis, clipped_intervals: 0 };
        assert_eq!(from_grid.how, axis);
        // The same intervals on the same rays (the depth domains differ: a dexelization's is
        // its vertices' range, a resampling keeps the source's).
        assert_eq!(from_mesh.grid.frame(), from_grid.grid.frame());
        assert_eq!(from_mesh.grid.offsets(), from_grid.grid.offsets());
        assert_eq!(from_mesh.grid.depths(), from_grid.grid.depths());
        assert_eq!(Solid::Grid(&grid).bbox(), GridStats::of(&grid).bbox);
    }

    #[test]
    fn a_frame_that_clips_a_grid_is_an_error_and_a_tight_memory_limit_too() {
        let mesh = block();
        let frame = Frame::covering(&mesh.bbox(), [0.0, 0.0, 1.0], 0.125, 0.125).unwrap();
        let p = Progress::default();
        let grid = Solid::Mesh(&mesh).sample(&frame, &SampleOptions::default(), &p).unwrap();
        let half = Aabb { min: [0.0; 3], max: [1.0, 1.0, 1.5] };
        let small = Frame::covering(&half, [0.0, 0.0, 1.0], 0.125, 0.0).unwrap();
        let clipped = Solid::Grid(&grid.grid).sample(&small, &SampleOptions::default(), &p);
        assert!(matches!(clipped, Err(Error::Clipped { intervals }) if intervals > 0));
        let tight = SampleOptions { memory_limit: Some(1024), ..SampleOptions::default() };
        let over = Solid::Mesh(&mesh).sample(&frame, &tight, &p);
        assert!(matches!(over, Err(Error::OutOfMemory(_))));
    }

    /// Anything becomes a grid in a frame through `Solid::sample`: the production calls of
    /// the dexelizer and the resampler outside this module and `sample/` (where they are
    /// defined) are these, each for a reason of its own.
    #[test]
    fn the_one_sampling_call_is_the_only_way_in() {
        let allowed: &[(&str, &str)] = &[
            // The mesh path's probe needs the winding counts `Sampled` does not carry, and its
            // surface's dexelization takes the generators along the rays (`dexelize_along`).
            ("dexmorph/src/offset/mod.rs", "dexelize("),
            ("dexmorph/src/offset/mod.rs", "dexelize_along("),
        ];
        let crates = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap();
        let mut found = Vec::new();
        let mut stack = vec![crates.to_path_buf()];
        while let Some(dir) = stack.pop() {
            for entry in std::fs::read_dir(&dir).unwrap() {
                let path = entry.unwrap().path();
                let name = path.strip_prefix(crates).unwrap().to_string_lossy().replace('\\', "/");
                if path.is_dir() {
                    // Sources only: benchmarks and tests call the algorithms they measure.
                    if !["target", "benches", "tests"].iter().any(|d| name.ends_with(d)) {
                        stack.push(path);
                    }
                    continue;
                }
                let skip = ["dexmorph/src/solid/", "dexmorph/src/sample/"];
                if !name.ends_with(".rs") || skip.iter().any(|s| name.starts_with(s)) {
                    continue;
                }
                let text = std::fs::read_to_string(&path).unwrap();
                let production = text.split("#[cfg(test)]").next().unwrap();
                for line in production.lines().map(str::trim) {
                    if line.starts_with("//")
                        || line.starts_with("pub fn")
                        || line.starts_with("fn ")
                    {
                        continue;
                    }
                    for call in ["dexelize(", "dexelize_along(", "resample("] {
                        let hit = line.match_indices(call).any(|(at, _)| {
                            let before = line[..at].chars().last();
                            !before.is_some_and(|c| c.is_alphanumeric() || c == '_' || c == '.')
                        });
                        if hit && !allowed.contains(&(name.as_str(), call)) {
                            found.push(format!("{name}: {line}"));
                        }
                    }
                }
            }
        }
        assert!(found.is_empty(), "sample through Solid::sample instead:\n{}", found.join("\n"));
    }
}
