//! Evaluating a [`Scene`] in a frame: its leaves sampled where their parents need them and
//! combined ray by ray, its morphology nodes run through the offset chain.
//!
//! Every node is evaluated in a frame its parent gives:
//! - a set operation evaluates each child in the window of its own frame that covers the
//!   child ([`Frame::window`]: the same rays and depths, fewer of them) and combines the
//!   windows ray by ray ([`combine_windows`]; a union of any number of parts in one pass over
//!   the rows, [`union_windows`]), so a union of many small parts costs what the parts cost. The rays are the frame's own: a CSG of
//!   meshes is exact at the ray centres, with no resampling;
//! - a transform passes its map down: a mesh leaf is mapped before it is dexelized, a grid
//!   leaf's frame is moved (a similarity), a box of a complement is mapped as a mesh, and a
//!   morphology node offsets by the zonotope mapped by the linear part;
//! - a morphology node offsets its operand ([`crate::offset::offset`]): a (mapped) mesh leaf
//!   directly, so the exact mesh path runs where it applies; any other operand is evaluated
//!   first in the frame the offset of a grid would cover it with (its bounding box, a margin
//!   of one spacing), so chained morphology nodes hand their grids on as they are. The result
//!   is resampled into the parent's window (the same lattice: copied); what lies beyond the
//!   node's exact bounding box, the sampling slack of its lattice steps, is left out and
//!   counted ([`SceneReport::trimmed_intervals`]).
//!
//! A node named by several parents is evaluated once per frame and map. The recursion runs on
//! a thread whose stack is sized for the tree's depth, so deep trees do not overflow.

use std::collections::HashMap;
use std::sync::Arc;

use crate::error::{Error, Result};
use crate::geometry::Aabb;
use crate::grid::dexel_grid::DexelGrid;
use crate::grid::frame::Frame;
use crate::grid::ray_set_ops::{combine_windows, union_windows, SetOp};
use crate::mesh::primitives::cuboid;
use crate::mesh::{Mesh, MeshBuffer};
use crate::offset::{offset, OffsetOptions};
use crate::progress::Progress;
use crate::sample::resample::resample;
use crate::solid::scene::{Affine, Node, NodeId, Scene, SetKind};
use crate::solid::{SampleOptions, Sampling, Solid};
use crate::zonotope::Zonotope;

/// What evaluating a scene did, beside its grid.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SceneReport {
    /// Nodes evaluated (a node evaluated in two frames counts twice).
    pub evaluated: usize,
    /// Evaluations saved: a node named by several parents, evaluated once.
    pub reused: usize,
    /// Morphology nodes run through the offset chain.
    pub offsets: usize,
    /// Rays dropped as unbalanced in the leaves' dexelizations (when allowed).
    pub unbalanced_rays: u64,
    /// Rays of the leaves' dexelizations crossing inside-out regions.
    pub negative_winding_rays: u64,
    /// Intervals of morphology results beyond their node's exact bounding box (the sampling
    /// slack of lattice steps), left out.
    pub trimmed_intervals: u64,
    /// The largest [`crate::ImplicitReport::min_feature`] of the implicit leaves sampled (0
    /// without any): intervals and gaps shorter than it may be missed, longer ones never.
    pub min_feature: f64,
    /// Spans the implicit leaves' sampling could not settle
    /// ([`crate::ImplicitReport::unresolved_spans`]).
    pub unresolved_spans: u64,
    /// Function evaluations of the implicit leaves.
    pub evaluations: u64,
    /// Warnings of the offsets (why the mesh path declined, oversampling cut short).
    pub warnings: Vec<String>,
}

/// The scene's node `root` sampled along the rays of `frame`.
pub(crate) fn evaluate(
    scene: &Scene,
    root: NodeId,
    frame: &Frame,
    options: &SampleOptions,
    progress: &Progress,
) -> Result<(DexelGrid, SceneReport)> {
    if root.index() >= scene.len() {
        return Err(Error::InvalidParameter(format!("node {} is not in this scene", root.index())));
    }
    // Children come before parents: one pass gives every node's depth.
    let mut depth = vec![0usize; root.index() + 1];
    for i in 0..=root.index() {
        let d = children(&scene.entry(NodeId::from_index(i)).node)
            .iter()
            .map(|c| depth[c.index()])
            .max();
        depth[i] = d.map_or(1, |d| d + 1);
    }
    // A few KiB per level is ample for the evaluator's frames; the rest is for the work below.
    let stack = (64 << 20) + depth[root.index()] * (16 << 10);
    // The default memory limit read once, not at each of thousands of leaves (it reads the
    // process's limits from /proc).
    let limit = options.memory_limit.or_else(crate::sample::memory_estimate::default_limit);
    let options = &SampleOptions { memory_limit: limit, ..*options };
    let mut evaluator = Evaluator {
        scene,
        options,
        progress,
        cache: HashMap::new(),
        report: SceneReport::default(),
    };
    let grid = std::thread::scope(|s| {
        std::thread::Builder::new()
            .name("scene".into())
            .stack_size(stack)
            .spawn_scoped(s, || {
                let grid = evaluator.eval(root, &Affine::identity(), frame);
                (grid, evaluator.report)
            })
            .map_err(|e| Error::ResourceLimit(format!("cannot start the scene's evaluation: {e}")))?
            .join()
            .map_err(|_| Error::InvalidParameter("the scene's evaluation panicked".into()))
    })?;
    let (grid, report) = grid;
    Ok((grid?, report))
}

fn children(node: &Node) -> Vec<NodeId> {
    match node {
        Node::Mesh(_) | Node::Grid(_) | Node::Implicit(_) | Node::Voxels(_) => Vec::new(),
        Node::Set(_, c) => c.clone(),
        Node::Complement(c, _) | Node::Transform(c, _) | Node::Morphology(c, ..) => vec![*c],
    }
}

/// A cache key: the node, the map's bits and the frame's.
type Key = (NodeId, Vec<u64>);

fn key(id: NodeId, a: &Affine, frame: &Frame) -> Key {
    let mut bits: Vec<u64> = a.rows().iter().flatten().map(|c| c.to_bits()).collect();
    let f = frame;
    bits.extend(
        f.direction().iter().chain(&f.u()).chain(&f.w()).chain(&f.origin()).map(|c| c.to_bits()),
    );
    bits.extend([f.delta().to_bits(), f.nu() as u64, f.nw() as u64]);
    (id, bits)
}

struct Evaluator<'a> {
    scene: &'a Scene,
    options: &'a SampleOptions,
    progress: &'a Progress,
    cache: HashMap<Key, DexelGrid>,
    report: SceneReport,
}

impl Evaluator<'_> {
    fn eval(&mut self, id: NodeId, a: &Affine, frame: &Frame) -> Result<DexelGrid> {
        self.progress.check()?;
        let entry = self.scene.entry(id);
        let shared = entry.uses > 1;
        if shared {
            if let Some(g) = self.cache.get(&key(id, a, frame)) {
                self.report.reused += 1;
                return Ok(g.clone());
            }
        }
        self.report.evaluated += 1;
        let grid = match &entry.node {
            Node::Mesh(m) => self.mesh(m, a, frame)?,
            Node::Grid(g) => {
                let g = moved(g, a)?;
                self.sample(Solid::Grid(&g), frame)?
            }
            Node::Implicit(f) if a.is_identity() => self.sample(Solid::Implicit(f), frame)?,
            Node::Implicit(f) => self.sample(Solid::Implicit(&f.mapped(a)), frame)?,
            Node::Voxels(v) if a.is_identity() => self.sample(Solid::Voxels(v), frame)?,
            Node::Voxels(v) => self.sample(Solid::Voxels(&v.mapped(a)), frame)?,
            Node::Transform(c, t) => self.eval(*c, &t.then(a), frame)?,
            Node::Set(kind, c) => self.set(*kind, c, a, frame)?,
            Node::Complement(c, within) => {
                let b = Arc::new(Mesh::new(cuboid(within.min, within.max))?);
                let boxed = self.mesh(&b, a, frame)?;
                let child = self.eval_in_window(*c, a, frame)?;
                match child {
                    Some(g) => combine_windows(SetOp::Difference, &boxed, &g, frame)?,
                    None => boxed,
                }
            }
            Node::Morphology(c, op, z) => self.morphology(id, *c, *op, z, a, frame)?,
        };
        if shared {
            self.cache.insert(key(id, a, frame), grid.clone());
        }
        Ok(grid)
    }

    /// The node in the window of `frame` covering it, `None` when no ray meets it.
    fn eval_in_window(
        &mut self,
        id: NodeId,
        a: &Affine,
        frame: &Frame,
    ) -> Result<Option<DexelGrid>> {
        match window(frame, &a.bbox(&self.scene.bbox(id))) {
            Some(w) => Ok(Some(self.eval(id, a, &w)?)),
            None => Ok(None),
        }
    }

    fn sample(&mut self, solid: Solid<'_>, frame: &Frame) -> Result<DexelGrid> {
        let options = SampleOptions { clip: true, ..*self.options };
        let sampled = solid.sample(frame, &options, self.progress)?;
        match &sampled.how {
            Sampling::Dexelized { unbalanced_rays, negative_winding_rays, .. } => {
                self.report.unbalanced_rays += unbalanced_rays;
                self.report.negative_winding_rays += negative_winding_rays;
            }
            Sampling::Found(r) => {
                self.report.min_feature = self.report.min_feature.max(r.min_feature);
                self.report.unresolved_spans += r.unresolved_spans;
                self.report.evaluations += r.evaluations;
            }
            _ => {}
        }
        Ok(sampled.grid)
    }

    fn mesh(&mut self, m: &Arc<Mesh>, a: &Affine, frame: &Frame) -> Result<DexelGrid> {
        if a.is_identity() {
            return self.sample(Solid::Mesh(m), frame);
        }
        self.sample(Solid::Mesh(&mapped(m, a)?), frame)
    }

    fn set(&mut self, kind: SetKind, c: &[NodeId], a: &Affine, frame: &Frame) -> Result<DexelGrid> {
        let empty = || DexelGrid::empty(*frame, [0.0, 0.0]);
        match kind {
            SetKind::Union => {
                let mut parts = Vec::new();
                for &child in c {
                    if let Some(g) = self.eval_in_window(child, a, frame)? {
                        parts.push(g);
                    }
                }
                // In one pass over the frame's rows ([`union_windows`]).
                self.progress.check()?;
                union_windows(&parts, frame)
            }
            SetKind::Intersection | SetKind::Difference => {
                let op = if kind == SetKind::Intersection {
                    SetOp::Intersection
                } else {
                    SetOp::Difference
                };
                let mut acc = self.eval(c[0], a, frame)?;
                for &child in &c[1..] {
                    if acc.fragments() == 0 {
                        break;
                    }
                    acc = match self.eval_in_window(child, a, frame)? {
                        Some(g) => combine_windows(op, &acc, &g, frame)?,
                        None if op == SetOp::Intersection => empty(),
                        None => acc,
                    };
                }
                Ok(acc)
            }
        }
    }

    fn morphology(
        &mut self,
        id: NodeId,
        child: NodeId,
        op: crate::offset::Operation,
        z: &Zonotope,
        a: &Affine,
        frame: &Frame,
    ) -> Result<DexelGrid> {
        let tool = if a.is_identity() {
            z.clone()
        } else {
            Zonotope::from_generators(z.generators().iter().map(|&g| a.apply_linear(g)).collect())?
        };
        let m = &self.options.morphology;
        let options = OffsetOptions {
            resolution: frame.delta(),
            direction: frame.direction(),
            oversample: m.oversample,
            lattice_shortcut: m.lattice_shortcut,
            dexelize: self.options.dexelize,
            method: m.method,
            max_memory: self.options.memory_limit,
        };
        let shape = |_: f64| Ok(tool.clone());
        let (mesh, below) = mesh_below(self.scene, child, a);
        let result = match mesh {
            Some(mesh) => {
                let mesh =
                    if below.is_identity() { mesh } else { Arc::new(mapped(&mesh, &below)?) };
                offset(Solid::Mesh(&mesh), &[op], &shape, &options, self.progress)?
            }
            None => {
                let b = a.bbox(&self.scene.bbox(child));
                if b.is_empty() {
                    return Ok(DexelGrid::empty(*frame, [0.0, 0.0]));
                }
                let own = Frame::covering(&b, frame.direction(), frame.delta(), frame.delta())?;
                let operand = self.eval(child, a, &own)?;
                if operand.fragments() == 0 {
                    return Ok(DexelGrid::empty(*frame, [0.0, 0.0]));
                }
                offset(Solid::Grid(&operand), &[op], &shape, &options, self.progress)?
            }
        };
        self.report.offsets += 1;
        self.report.unbalanced_rays += result.unbalanced_rays;
        self.report.warnings.extend(result.warnings);
        let Some(w) = window(frame, &a.bbox(&self.scene.bbox(id))) else {
            self.report.trimmed_intervals += result.grid.intervals() as u64;
            return Ok(DexelGrid::empty(*frame, [0.0, 0.0]));
        };
        let placed = if result.grid.frame() == &w {
            result.grid
        } else {
            let r = resample(&result.grid, &w, self.progress)?;
            self.report.trimmed_intervals += r.clipped_intervals;
            r.grid
        };
        if &w == frame {
            Ok(placed)
        } else {
            combine_windows(SetOp::Union, &placed, &DexelGrid::empty(w, placed.domain()), frame)
        }
    }
}

/// The mesh leaf below a chain of transforms from `id`, with the map from the leaf to the
/// node's parent (`a` after the chain's own maps); `None` when the operand is no mesh.
fn mesh_below(scene: &Scene, id: NodeId, a: &Affine) -> (Option<Arc<Mesh>>, Affine) {
    let mut at = id;
    let mut map = *a;
    loop {
        match &scene.entry(at).node {
            Node::Transform(c, t) => {
                map = t.then(&map);
                at = *c;
            }
            Node::Mesh(m) => return (Some(m.clone()), map),
            _ => return (None, map),
        }
    }
}

/// What an offset of a scene node starts from: its mesh, when the node is a (mapped) mesh
/// leaf, so the exact mesh path can run; otherwise its grid.
pub(crate) enum Operand {
    /// The leaf's mesh, mapped.
    Mesh(Arc<Mesh>),
    /// The node evaluated in the frame an offset of a grid covers it with, and the report.
    Grid(DexelGrid, Box<SceneReport>),
}

impl Operand {
    /// The operand of `root` for an offset along `direction` at spacing `delta`.
    pub(crate) fn of(
        scene: &Scene,
        root: NodeId,
        direction: crate::geometry::Vec3,
        delta: f64,
        options: &SampleOptions,
        progress: &Progress,
    ) -> Result<Operand> {
        if let (Some(m), a) = mesh_below(scene, root, &Affine::identity()) {
            return Ok(Operand::Mesh(if a.is_identity() { m } else { Arc::new(mapped(&m, &a)?) }));
        }
        // An empty node (disjoint parts intersected) is an empty grid in a frame over its leaves.
        let frame = Frame::covering(&frame_box(scene, root), direction, delta, delta)?;
        let (grid, report) = evaluate(scene, root, &frame, options, progress)?;
        Ok(Operand::Grid(grid, Box::new(report)))
    }

    /// The operand as a solid.
    pub(crate) fn solid(&self) -> Solid<'_> {
        match self {
            Operand::Mesh(m) => Solid::Mesh(m),
            Operand::Grid(g, _) => Solid::Grid(g),
        }
    }
}

/// The window of `frame` over `bbox` grown by one spacing (the cells its boundary touches).
fn window(frame: &Frame, bbox: &Aabb) -> Option<Frame> {
    frame.window(&bbox.grown([frame.delta(); 3]))
}

/// A mesh's vertices mapped by `a`, its triangles turned over by a mirror so the solid stays
/// on the inside.
fn mapped(m: &Mesh, a: &Affine) -> Result<Mesh> {
    let flip = a.reverses();
    Mesh::new(MeshBuffer {
        vertices: m.vertices().iter().map(|&p| a.apply(p)).collect(),
        triangles: m
            .triangles()
            .iter()
            .map(|&[x, y, z]| if flip { [x, z, y] } else { [x, y, z] })
            .collect(),
    })
}

/// A grid moved by a similarity `a` (checked when its scene node was made): its frame's
/// vectors rotated, origin mapped, spacing and depths scaled. A mirror swaps the two lateral
/// axes (and transposes the rays) to keep the basis right-handed.
fn moved(g: &Arc<DexelGrid>, a: &Affine) -> Result<Arc<DexelGrid>> {
    if a.is_identity() {
        return Ok(g.clone());
    }
    let s = a
        .similarity_scale()
        .ok_or_else(|| Error::InvalidParameter("a dexel grid moves by similarities only".into()))?;
    let f = g.frame();
    let unit = |v| a.apply_linear(v).map(|c| c / s);
    let (v, u, w) = (unit(f.direction()), unit(f.u()), unit(f.w()));
    let scale = |x: f32| if s == 1.0 { x } else { (x as f64 * s) as f32 };
    let domain = g.domain().map(scale);
    let depths: Vec<f32> = g.depths().iter().map(|&d| scale(d)).collect();
    let origin = a.apply(f.origin());
    let delta = f.delta() * s;
    if !a.reverses() {
        let frame = Frame::from_parts(v, u, w, origin, delta, f.nu(), f.nw())?;
        return Ok(Arc::new(DexelGrid::from_parts(frame, domain, g.offsets().to_vec(), depths)?));
    }
    let frame = Frame::from_parts(v, w, u, origin, delta, f.nw(), f.nu())?;
    let (nu, nw) = (f.nu(), f.nw());
    let mut offsets = Vec::with_capacity(g.rays() + 1);
    let mut out = Vec::with_capacity(depths.len());
    offsets.push(0u32);
    for i in 0..nu {
        for j in 0..nw {
            let r = j * nu + i;
            let (lo, hi) = (g.offsets()[r] as usize, g.offsets()[r + 1] as usize);
            out.extend_from_slice(&depths[lo..hi]);
            offsets.push(out.len() as u32);
        }
    }
    Ok(Arc::new(DexelGrid::from_parts(frame, domain, offsets, out)?))
}

/// A box for a frame to cover the scene's node `root` with: its bounding box or, when that is
/// empty (the node is empty, as an intersection of disjoint parts), the box of the leaves.
pub(crate) fn frame_box(scene: &Scene, root: NodeId) -> Aabb {
    let b = scene.bbox(root);
    if !b.is_empty() {
        return b;
    }
    let mut all = Aabb::empty();
    for i in 0..=root.index() {
        let e = scene.entry(NodeId::from_index(i));
        if e.node.is_leaf() {
            all = all.union(&e.bbox);
        }
    }
    all
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::ray_set_ops::combine;
    use crate::offset::Operation;
    use crate::zonotope::shape::Shape;
    use crate::GridStats;

    const DELTA: f64 = 0.25;

    fn block(min: [f64; 3], max: [f64; 3]) -> Arc<Mesh> {
        Arc::new(Mesh::new(cuboid(min, max)).unwrap())
    }

    fn frame_of(b: &Aabb) -> Frame {
        Frame::covering(b, [0.0, 0.0, 1.0], DELTA, DELTA).unwrap()
    }

    fn eval(s: &Scene, root: NodeId, frame: &Frame) -> (DexelGrid, SceneReport) {
        let sampled = Solid::Scene(s, root)
            .sample(frame, &SampleOptions::default(), &Progress::default())
            .unwrap();
        let Sampling::Evaluated(report) = sampled.how else { panic!("a scene is evaluated") };
        (sampled.grid, report)
    }

    fn dexel(m: &Mesh, frame: &Frame) -> DexelGrid {
        Solid::Mesh(m).sample(frame, &SampleOptions::default(), &Progress::default()).unwrap().grid
    }

    fn same(a: &DexelGrid, b: &DexelGrid) {
        assert_eq!(a.frame(), b.frame());
        assert_eq!(a.offsets(), b.offsets());
        assert_eq!(a.depths(), b.depths());
    }

    /// The cube of half-side r.
    fn axes() -> Shape {
        Shape::tool(vec![[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]).unwrap()
    }

    fn volume(g: &DexelGrid) -> f64 {
        GridStats::of(g).volume
    }

    #[test]
    fn set_operations_of_blocks_have_their_closed_form_volumes_and_are_the_ray_set_ops() {
        let (a, b) = (block([0.0; 3], [2.0; 3]), block([1.0, 0.5, 0.0], [3.0, 2.5, 1.0]));
        let mut s = Scene::new();
        let (na, nb) = (s.mesh(a.clone()), s.mesh(b.clone()));
        let frame = frame_of(&a.bbox().union(&b.bbox()));
        let (ga, gb) = (dexel(&a, &frame), dexel(&b, &frame));
        for (kind, op, v) in [
            (SetKind::Union, SetOp::Union, 8.0 + 4.0 - 1.5),
            (SetKind::Intersection, SetOp::Intersection, 1.5),
            (SetKind::Difference, SetOp::Difference, 8.0 - 1.5),
        ] {
            let n = s.set(kind, vec![na, nb]).unwrap();
            let (g, report) = eval(&s, n, &frame);
            assert!((volume(&g) - v).abs() < 1e-9, "{kind}: {} != {v}", volume(&g));
            let direct = combine(op, &ga, &gb).unwrap();
            assert_eq!(g.offsets(), direct.offsets(), "{kind}");
            assert_eq!(g.depths(), direct.depths(), "{kind}");
            assert_eq!(report.evaluated, 3);
        }
    }

    #[test]
    fn a_union_of_many_parts_is_combined_in_windows_and_shared_parts_evaluate_once() {
        let mut s = Scene::new();
        let mut parts = Vec::new();
        for k in 0..40 {
            let x = (k % 8) as f64 * 1.5;
            let y = (k / 8) as f64 * 1.5;
            parts.push(s.mesh(block([x, y, 0.0], [x + 1.0, y + 1.0, 1.0 + 0.25 * (k % 3) as f64])));
        }
        let union = s.set(SetKind::Union, parts.clone()).unwrap();
        let frame = frame_of(&s.bbox(union));
        let (g, _) = eval(&s, union, &frame);
        let expected: f64 = (0..40).map(|k| 1.0 + 0.25 * (k % 3) as f64).sum();
        assert!((volume(&g) - expected).abs() < 1e-9);
        assert_eq!(g.frame(), &frame);
        // The same part twice is one node; a node named twice is evaluated once.
        assert_eq!(s.set(SetKind::Union, vec![parts[0], parts[0]]).unwrap(), parts[0]);
        let twice = s.set(SetKind::Difference, vec![union, parts[3]]).unwrap();
        let both = s.set(SetKind::Union, vec![twice, parts[3]]).unwrap();
        let (h, report) = eval(&s, both, &frame);
        assert!((volume(&h) - expected).abs() < 1e-9);
        assert!(report.reused >= 1, "{report:?}");
    }

    #[test]
    fn transforms_move_meshes_before_they_are_dexelized() {
        let a = block([0.0; 3], [2.0, 1.0, 1.0]);
        let mut s = Scene::new();
        let n = s.mesh(a);
        let moved = s.transform(n, Affine::translate([0.5, 0.25, -1.0])).unwrap();
        let turned = s.transform(n, Affine::rotate_degrees([0.0, 0.0, 90.0])).unwrap();
        let mirrored = s.transform(n, Affine::scale([-1.0, 1.0, 1.0])).unwrap();
        for (node, min, max) in [
            (moved, [0.5, 0.25, -1.0], [2.5, 1.25, 0.0]),
            (turned, [-1.0, 0.0, 0.0], [0.0, 2.0, 1.0]),
            (mirrored, [-2.0, 0.0, 0.0], [0.0, 1.0, 1.0]),
        ] {
            assert_eq!(s.bbox(node), Aabb { min, max });
            let frame = frame_of(&s.bbox(node));
            let (g, _) = eval(&s, node, &frame);
            same(&g, &dexel(&block(min, max), &frame));
        }
        let bad = Affine::from_rows([
            [1.0, 2.0, 0.0, 0.0],
            [2.0, 4.0, 0.0, 0.0],
            [0.0, 0.0, 1.0, 0.0],
            [0.0; 4],
        ]);
        assert!(bad.is_err());
        let singular = Affine::from_rows([
            [1.0, 2.0, 0.0, 0.0],
            [2.0, 4.0, 0.0, 0.0],
            [0.0, 0.0, 1.0, 0.0],
            [0.0, 0.0, 0.0, 1.0],
        ]);
        assert!(singular.unwrap_err().to_string().contains("singular"));
    }

    #[test]
    fn a_grid_leaf_moves_by_similarities_and_refuses_shears() {
        let a = block([0.0; 3], [2.0, 1.0, 1.0]);
        let own = frame_of(&a.bbox());
        let grid = Arc::new(dexel(&a, &own));
        let mut s = Scene::new();
        let n = s.grid(grid);
        for (t, min, max) in [
            (Affine::translate([0.5, 0.25, 0.0]), [0.5, 0.25, 0.0], [2.5, 1.25, 1.0]),
            (Affine::rotate_degrees([0.0, 0.0, 90.0]), [-1.0, 0.0, 0.0], [0.0, 2.0, 1.0]),
            (Affine::scale([1.0, -1.0, 1.0]), [0.0, -1.0, 0.0], [2.0, 0.0, 1.0]),
            (Affine::scale([2.0; 3]), [0.0; 3], [4.0, 2.0, 2.0]),
        ] {
            let node = s.transform(n, t).unwrap();
            let frame = frame_of(&Aabb { min, max });
            let (g, _) = eval(&s, node, &frame);
            assert!((volume(&g) - (0..3).map(|k| max[k] - min[k]).product::<f64>()).abs() < 1e-9);
            assert_eq!(GridStats::of(&g).bbox, Aabb { min, max });
        }
        let shear = s.transform(n, Affine::scale([1.0, 2.0, 1.0]));
        assert!(shear.unwrap_err().to_string().contains("not sheared or scaled unevenly"));
    }

    #[test]
    fn morphology_inside_csg_is_the_offset_of_its_operand_step_by_step() {
        // Figure 9's thin-feature highlighting: M \ ((M (-) Z) (+) Z), here a block with a
        // thin fin, by the cube of radius 0.5: the fin (0.5 thick) is the highlighted part.
        let body = block([0.0; 3], [4.0, 4.0, 2.0]);
        let fin = block([4.0, 1.0, 0.0], [6.0, 1.5, 2.0]);
        let mut s = Scene::new();
        let m = {
            let (b, f) = (s.mesh(body.clone()), s.mesh(fin.clone()));
            s.set(SetKind::Union, vec![b, f]).unwrap()
        };
        let cube = axes();
        let eroded = s.morphology(m, Operation::Erode(0.5), cube.clone()).unwrap();
        let opened = s.morphology(eroded, Operation::Dilate(0.5), cube.clone()).unwrap();
        let thin = s.set(SetKind::Difference, vec![m, opened]).unwrap();
        let frame = frame_of(&s.bbox(thin));
        let (g, report) = eval(&s, thin, &frame);
        assert_eq!(report.offsets, 2);
        // Step by step: the union's grid, offset twice, resampled into the frame, subtracted.
        let p = Progress::default();
        let union_frame = frame_of(&s.bbox(m));
        let mg =
            combine(SetOp::Union, &dexel(&body, &union_frame), &dexel(&fin, &union_frame)).unwrap();
        let z = |r: f64| cube.zonotope(r);
        let options = OffsetOptions::new(DELTA);
        let e = offset(Solid::Grid(&mg), &[Operation::Erode(0.5)], &z, &options, &p).unwrap().grid;
        let o = offset(Solid::Grid(&e), &[Operation::Dilate(0.5)], &z, &options, &p).unwrap().grid;
        let placed = resample(&o, &frame, &p).unwrap().grid;
        let m_here = combine(SetOp::Union, &dexel(&body, &frame), &dexel(&fin, &frame)).unwrap();
        same(&g, &combine(SetOp::Difference, &m_here, &placed).unwrap());
        // The fin is what is left: 2 x 0.5 x 2 (the cube opening keeps the 4 x 4 block).
        assert!((volume(&g) - 2.0).abs() < 1e-9, "{}", volume(&g));
    }

    #[test]
    fn shells_complements_and_empty_results() {
        let a = block([0.0; 3], [4.0; 3]);
        let mut s = Scene::new();
        let n = s.mesh(a);
        let shell = s.shell(n, 1.0, axes()).unwrap();
        let frame = frame_of(&s.bbox(n));
        assert!((volume(&eval(&s, shell, &frame).0) - (64.0 - 8.0)).abs() < 1e-9);
        let room = Aabb { min: [-1.0; 3], max: [5.0; 3] };
        let outside = s.complement(n, room).unwrap();
        let (g, _) = eval(&s, outside, &frame_of(&room));
        assert!((volume(&g) - (216.0 - 64.0)).abs() < 1e-9);
        let far = s.mesh(block([10.0; 3], [11.0; 3]));
        let none = s.set(SetKind::Intersection, vec![n, far]).unwrap();
        assert!(s.bbox(none).is_empty());
        let b = Solid::Scene(&s, none).bbox();
        let (g, _) = eval(&s, none, &frame_of(&b));
        assert_eq!(g.fragments(), 0);
        let z = |r: f64| axes().zonotope(r);
        let p = Progress::default();
        let options = OffsetOptions::new(DELTA);
        let grown = offset(Solid::Scene(&s, none), &[Operation::Dilate(1.0)], &z, &options, &p);
        let grown = grown.unwrap();
        assert_eq!(grown.grid.fragments(), 0);
        assert_eq!(grown.warnings, ["the solid is empty, and so is its offset"]);
        assert!(s.set(SetKind::Union, vec![]).is_err());
        assert!(s.morphology(n, Operation::Dilate(-1.0), Shape::default()).is_err());
        assert!(s.complement(n, Aabb { min: [0.0; 3], max: [1.0, 0.0, 1.0] }).is_err());
        assert!(s.shell(n, 0.0, Shape::default()).is_err());
    }

    #[test]
    fn an_offset_of_a_scene_is_the_offset_of_its_mesh_or_of_its_grid() {
        let p = Progress::default();
        let options = OffsetOptions::new(DELTA);
        let z = |r: f64| axes().zonotope(r);
        let a = block([0.0; 3], [2.0, 1.0, 1.0]);
        let mut s = Scene::new();
        let n = s.mesh(a.clone());
        let moved = s.transform(n, Affine::translate([1.0, 0.0, 0.0])).unwrap();
        let ops = [Operation::Dilate(0.5)];
        let of_scene = offset(Solid::Scene(&s, moved), &ops, &z, &options, &p).unwrap();
        let b = block([1.0, 0.0, 0.0], [3.0, 1.0, 1.0]);
        let of_mesh = offset(Solid::Mesh(&b), &ops, &z, &options, &p).unwrap();
        same(&of_scene.grid, &of_mesh.grid);
        assert_eq!(of_scene.runs, of_mesh.runs, "the mesh path runs on a mapped mesh leaf");
        let other = s.mesh(block([2.0, 0.0, 0.0], [3.0, 2.0, 1.0]));
        let union = s.set(SetKind::Union, vec![n, other]).unwrap();
        let of_union = offset(Solid::Scene(&s, union), &ops, &z, &options, &p).unwrap();
        let frame = Frame::covering(&s.bbox(union), [0.0, 0.0, 1.0], DELTA, DELTA).unwrap();
        let (grid, _) = eval(&s, union, &frame);
        let of_grid = offset(Solid::Grid(&grid), &ops, &z, &options, &p).unwrap();
        same(&of_union.grid, &of_grid.grid);
    }

    #[test]
    fn a_scene_ten_thousand_deep_evaluates_without_overflowing_the_stack() {
        let mut s = Scene::new();
        let mut node = s.mesh(block([0.0; 3], [1.0; 3]));
        for k in 0..10_000 {
            let step = if k % 2 == 0 { 0.25 } else { -0.25 };
            node = s.transform(node, Affine::translate([step, 0.0, 0.0])).unwrap();
            if k % 2 == 1 {
                let part = s.mesh(block([0.0; 3], [1.0, 1.0, 1.0 + (k % 7) as f64 * 0.25]));
                node = s.set(SetKind::Union, vec![node, part]).unwrap();
            }
        }
        assert!(s.len() > 10_000);
        let frame = frame_of(&s.bbox(node));
        let (g, _) = eval(&s, node, &frame);
        assert!((volume(&g) - 2.5).abs() < 1e-9, "{}", volume(&g));
    }

    /// The shortest interval, over the rays and depths at least `margin` inside `within`, that
    /// holds a crossing of `surface` (an endpoint of its intervals).
    fn thinnest_wall(grid: &DexelGrid, surface: &DexelGrid, within: &Aabb, margin: f64) -> f64 {
        let f = grid.frame();
        assert_eq!(f, surface.frame());
        let inside = |p: crate::geometry::Vec3| {
            (0..3).all(|k| p[k] > within.min[k] + margin && p[k] < within.max[k] - margin)
        };
        let mut thinnest = f64::INFINITY;
        for j in 0..f.nw() {
            for i in 0..f.nu() {
                let r = j * f.nu() + i;
                for wall in grid.ray(r).chunks(2) {
                    let (a, b) = (wall[0] as f64, wall[1] as f64);
                    if !(inside(f.point(i, j, a)) && inside(f.point(i, j, b))) {
                        continue;
                    }
                    if surface.ray(r).iter().any(|&c| a <= c as f64 && c as f64 <= b) {
                        thinnest = thinnest.min(b - a);
                    }
                }
            }
        }
        thinnest
    }

    #[test]
    fn a_gyroid_sheet_is_never_thinner_than_its_thickness_where_a_field_band_is() {
        use crate::implicit::{Implicit, Tpms};
        let (period, t, delta) = (2.0, 0.3, 0.05);
        let within = Aabb { min: [0.0; 3], max: [4.0; 3] };
        // The lattice turned so that its body diagonal (1, 1, 1) is along z, the rays: where
        // the gyroid's normal is a body diagonal, it is steepest (|grad f| = sqrt 3 k).
        let turn = [45.0, -(0.5f64.sqrt().atan().to_degrees()), 0.0];
        let gyroid = |level: f64| {
            Arc::new(Implicit::tpms(Tpms::Gyroid, period, turn, level, within).unwrap())
        };
        let mut s = Scene::new();
        let g = s.implicit(gyroid(0.0));
        let sheet = s.sheet(g, t, Scene::sheet_ball()).unwrap();
        let frame = Frame::covering(&s.bbox(sheet), [0.0, 0.0, 1.0], delta, delta).unwrap();
        let (walls, _) = eval(&s, sheet, &frame);
        let (surface, _) = eval(&s, g, &frame);
        // Every wall around a crossing of the surface is at least t thick (to f32 rounding).
        let thinnest = thinnest_wall(&walls, &surface, &within, t);
        assert!(thinnest >= t - 1e-4, "a wall {thinnest} thinner than {t}");
        // The band |f| <= c holding as much material as a wall t thick (t times the gyroid's
        // area, 3.0919 a^2 per cell of side a: Schoen) is not: it is 2c / |grad f| thick, and
        // |grad f| varies by a factor sqrt(3/2) over the gyroid, so it thins where f is steep.
        let mut band = |c: f64| {
            let (above, below) = (s.implicit(gyroid(c)), s.implicit(gyroid(-c)));
            let band = s.set(SetKind::Difference, vec![above, below]).unwrap();
            eval(&s, band, &frame).0
        };
        let cells = 4.0f64.powi(3) / period.powi(3);
        let material = t * 3.0919 * period * period * cells;
        let c0 = 0.2;
        let c = c0 * material / volume(&band(c0));
        let field = band(c);
        assert!((volume(&field) / material - 1.0).abs() < 0.05, "{} != {material}", volume(&field));
        let thinnest = thinnest_wall(&field, &surface, &within, t);
        assert!(thinnest < 0.95 * t, "the band's thinnest wall {thinnest} is no thinner than {t}");
    }
}
