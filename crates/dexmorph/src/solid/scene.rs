//! Scenes: CSG trees of meshes and grids with morphology anywhere inside, as the paper's
//! modeler mixes them (Figure 9 highlights thin features as `(M \ ((M (-) Z1) (+) Z1)) (+) Z2`).
//!
//! A [`Scene`] holds its nodes in one array, children before parents, and every constructor
//! checks its input and returns the node's [`NodeId`]: nothing is checked again when the
//! scene is evaluated ([`crate::solid::evaluate_scene`]). Identical subtrees are one node (the
//! constructors hash-cons), so a scene that names a subtree twice evaluates it once. Trees of
//! any depth are built and dropped without recursion.
//!
//! The nodes and what they stand for:
//! - leaves: a [`Mesh`] (its positive-winding set) and a [`DexelGrid`] (`P(R)` of its rays);
//! - [`SetKind`]: union, intersection and difference (the first child minus the others),
//!   regularized as [`crate::grid::ray_set_ops`] computes them;
//! - complement within a box: the box minus the child;
//! - [`Affine`] transforms. Their maps reach the leaves (a mesh's vertices are mapped before
//!   it is dexelized) and the tools: `A(M (+) Z) = A(M) (+) L(Z)` for the linear part `L`, so
//!   a transformed offset is the offset of the transformed operand by the transformed
//!   zonotope, exactly. A grid leaf allows similarities only (rotations, mirrors, uniform
//!   scales and translations), which move its frame;
//! - morphology: an [`Operation`] by a [`Shape`], run by [`crate::offset::offset`] (the exact
//!   mesh path where it applies); `shell` and `sheet` are built from them.

use std::collections::HashMap;
use std::fmt;
use std::str::FromStr;
use std::sync::Arc;

use crate::error::{Error, Result};
use crate::geometry::{Aabb, Vec3};
use crate::grid::dexel_grid::DexelGrid;
use crate::grid::stats::GridStats;
use crate::implicit::Implicit;
use crate::mesh::Mesh;
use crate::offset::Operation;
use crate::solid::voxels::Voxels;
use crate::zonotope::shape::Shape;
use crate::zonotope::{Fit, Zonotope};

/// A node of a [`Scene`]: an index into it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct NodeId(u32);

impl NodeId {
    /// The node's index in its scene (children come before their parents).
    pub fn index(self) -> usize {
        self.0 as usize
    }

    pub(crate) fn from_index(i: usize) -> NodeId {
        NodeId(i as u32)
    }
}

/// The set operations of a scene.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum SetKind {
    /// Points in any child.
    Union,
    /// Points in every child.
    Intersection,
    /// Points in the first child and in none of the others.
    Difference,
}

impl SetKind {
    /// `union`, `intersection` or `difference`.
    pub fn as_str(self) -> &'static str {
        match self {
            SetKind::Union => "union",
            SetKind::Intersection => "intersection",
            SetKind::Difference => "difference",
        }
    }
}

impl FromStr for SetKind {
    type Err = Error;

    fn from_str(s: &str) -> Result<SetKind> {
        match s {
            "union" => Ok(SetKind::Union),
            "intersection" => Ok(SetKind::Intersection),
            "difference" => Ok(SetKind::Difference),
            _ => Err(Error::InvalidParameter(format!(
                "unknown set operation '{s}' (expected union, intersection or difference)"
            ))),
        }
    }
}

impl fmt::Display for SetKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.pad(self.as_str())
    }
}

/// An affine map `p -> L p + t`, invertible.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Affine {
    linear: [[f64; 3]; 3],
    translation: Vec3,
}

/// `(sin, cos)` of an angle in degrees, exact at multiples of 90 degrees (so a quarter turn
/// maps lattice points to lattice points bit for bit).
fn sin_cos_degrees(degrees: f64) -> (f64, f64) {
    let quarter = degrees / 90.0;
    if quarter == quarter.round() {
        match (quarter.round() as i64).rem_euclid(4) {
            0 => (0.0, 1.0),
            1 => (1.0, 0.0),
            2 => (0.0, -1.0),
            _ => (-1.0, 0.0),
        }
    } else {
        degrees.to_radians().sin_cos()
    }
}

fn mul(a: &[[f64; 3]; 3], b: &[[f64; 3]; 3]) -> [[f64; 3]; 3] {
    let mut m = [[0.0; 3]; 3];
    for (i, row) in m.iter_mut().enumerate() {
        for (j, c) in row.iter_mut().enumerate() {
            *c = (0..3).map(|k| a[i][k] * b[k][j]).sum();
        }
    }
    m
}

fn det(m: &[[f64; 3]; 3]) -> f64 {
    m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
        - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
        + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
}

impl Affine {
    /// The identity.
    pub fn identity() -> Affine {
        Affine {
            linear: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
            translation: [0.0; 3],
        }
    }

    /// `p -> p + t`.
    pub fn translate(t: Vec3) -> Affine {
        Affine { translation: t, ..Affine::identity() }
    }

    /// `p -> (s_x p_x, s_y p_y, s_z p_z)`; uniform with three equal factors.
    pub fn scale(s: Vec3) -> Affine {
        let linear = [[s[0], 0.0, 0.0], [0.0, s[1], 0.0], [0.0, 0.0, s[2]]];
        Affine { linear, ..Affine::identity() }
    }

    /// The rotation by `a_x` degrees about the x axis, then `a_y` about the fixed y axis, then
    /// `a_z` about the fixed z axis, about the origin (as OpenSCAD's `rotate([a_x, a_y, a_z])`
    /// and manifold's `rotate`); right-handed, exact at multiples of 90 degrees.
    pub fn rotate_degrees(a: Vec3) -> Affine {
        let (sx, cx) = sin_cos_degrees(a[0]);
        let (sy, cy) = sin_cos_degrees(a[1]);
        let (sz, cz) = sin_cos_degrees(a[2]);
        let rx = [[1.0, 0.0, 0.0], [0.0, cx, -sx], [0.0, sx, cx]];
        let ry = [[cy, 0.0, sy], [0.0, 1.0, 0.0], [-sy, 0.0, cy]];
        let rz = [[cz, -sz, 0.0], [sz, cz, 0.0], [0.0, 0.0, 1.0]];
        Affine { linear: mul(&rz, &mul(&ry, &rx)), ..Affine::identity() }
    }

    /// The right-handed rotation by `degrees` about `axis` (any non-zero vector) through the
    /// origin (Rodrigues' formula).
    pub fn rotate_axis_degrees(axis: Vec3, degrees: f64) -> Result<Affine> {
        let n = axis.iter().map(|c| c * c).sum::<f64>().sqrt();
        if !(n > 0.0 && n.is_finite() && degrees.is_finite()) {
            return Err(Error::InvalidParameter(format!(
                "a rotation needs a finite non-zero axis and a finite angle, got {axis:?} and \
                 {degrees}"
            )));
        }
        let [x, y, z] = axis.map(|c| c / n);
        let (s, c) = sin_cos_degrees(degrees);
        let t = 1.0 - c;
        let linear = [
            [t * x * x + c, t * x * y - s * z, t * x * z + s * y],
            [t * x * y + s * z, t * y * y + c, t * y * z - s * x],
            [t * x * z - s * y, t * y * z + s * x, t * z * z + c],
        ];
        Ok(Affine { linear, ..Affine::identity() })
    }

    /// The map of a row-major 4x4 matrix acting on `(x, y, z, 1)`: the last row must be
    /// `0 0 0 1` and the linear part invertible.
    pub fn from_rows(m: [[f64; 4]; 4]) -> Result<Affine> {
        if m.iter().flatten().any(|c| !c.is_finite()) {
            return Err(Error::InvalidParameter("a matrix must be finite".into()));
        }
        if m[3] != [0.0, 0.0, 0.0, 1.0] {
            return Err(Error::InvalidParameter(format!(
                "a matrix's last row must be 0 0 0 1, got {:?}",
                m[3]
            )));
        }
        let linear = [0, 1, 2].map(|i| [m[i][0], m[i][1], m[i][2]]);
        Affine { linear, translation: [m[0][3], m[1][3], m[2][3]] }.checked()
    }

    /// This map, then `next`.
    pub fn then(&self, next: &Affine) -> Affine {
        Affine {
            linear: mul(&next.linear, &self.linear),
            translation: next.apply(self.translation),
        }
    }

    /// The image of a point.
    pub fn apply(&self, p: Vec3) -> Vec3 {
        [0, 1, 2]
            .map(|i| (0..3).map(|k| self.linear[i][k] * p[k]).sum::<f64>() + self.translation[i])
    }

    /// The image of a vector (the linear part only).
    pub fn apply_linear(&self, v: Vec3) -> Vec3 {
        [0, 1, 2].map(|i| (0..3).map(|k| self.linear[i][k] * v[k]).sum::<f64>())
    }

    /// The row-major 4x4 matrix.
    pub fn rows(&self) -> [[f64; 4]; 4] {
        let l = &self.linear;
        let t = &self.translation;
        [
            [l[0][0], l[0][1], l[0][2], t[0]],
            [l[1][0], l[1][1], l[1][2], t[1]],
            [l[2][0], l[2][1], l[2][2], t[2]],
            [0.0, 0.0, 0.0, 1.0],
        ]
    }

    /// Whether this is the identity, exactly.
    pub fn is_identity(&self) -> bool {
        *self == Affine::identity()
    }

    /// Whether the map reverses orientation (a mirror).
    pub fn reverses(&self) -> bool {
        det(&self.linear) < 0.0
    }

    /// The scale `s` when the linear part is `s` times an orthogonal matrix (to 1e-12): a
    /// similarity, which maps a frame of rays to a frame of rays.
    pub fn similarity_scale(&self) -> Option<f64> {
        let l = &self.linear;
        let gram = |i: usize, j: usize| (0..3).map(|k| l[k][i] * l[k][j]).sum::<f64>();
        let s2 = gram(0, 0);
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-12 * s2;
        let ok = close(gram(1, 1), s2)
            && close(gram(2, 2), s2)
            && close(gram(0, 1), 0.0)
            && close(gram(0, 2), 0.0)
            && close(gram(1, 2), 0.0);
        ok.then(|| s2.sqrt())
    }

    /// The box's image's bounding box (of its corners' images).
    pub fn bbox(&self, b: &Aabb) -> Aabb {
        let mut out = Aabb::empty();
        if !b.is_empty() {
            for p in b.corners() {
                out.add(self.apply(p));
            }
        }
        out
    }

    fn checked(self) -> Result<Affine> {
        let d = det(&self.linear);
        let size = self.linear.iter().flatten().fold(0.0f64, |a, c| a.max(c.abs()));
        if !(d.is_finite() && d.abs() > 1e-12 * size.powi(3))
            || self.translation.iter().any(|c| !c.is_finite())
        {
            return Err(Error::InvalidParameter(
                "a transform must be finite and invertible (its matrix is singular)".into(),
            ));
        }
        Ok(self)
    }
}

/// One node's content.
#[derive(Debug, Clone)]
pub(crate) enum Node {
    Mesh(Arc<Mesh>),
    Grid(Arc<DexelGrid>),
    Implicit(Arc<Implicit>),
    Voxels(Arc<Voxels>),
    Set(SetKind, Vec<NodeId>),
    /// The box minus the child.
    Complement(NodeId, Aabb),
    Transform(NodeId, Affine),
    /// The operation and the zonotope of its radius (made when the node was: a radius of 0 is
    /// the identity, no node).
    Morphology(NodeId, Operation, Zonotope),
}

impl Node {
    /// Whether the node is a leaf (a solid of its own, no child).
    pub(crate) fn is_leaf(&self) -> bool {
        matches!(self, Node::Mesh(_) | Node::Grid(_) | Node::Implicit(_) | Node::Voxels(_))
    }
}

/// What a scene knows about one node.
#[derive(Debug, Clone)]
pub(crate) struct Entry {
    pub(crate) node: Node,
    /// The bounding box of the node's exact solid (for a dilation, the operand's grown by
    /// the zonotope's reach; any sampling beyond it is left out when the node is evaluated).
    pub(crate) bbox: Aabb,
    /// Whether a grid leaf is below: such a subtree allows similarities only.
    pub(crate) has_grid: bool,
    /// How many parents name the node (a node named more than once is evaluated once per
    /// frame and map it is needed in).
    pub(crate) uses: u32,
}

/// A CSG tree of solids with morphology inside; see the module documentation.
#[derive(Debug, Clone, Default)]
pub struct Scene {
    entries: Vec<Entry>,
    /// Hash-consing: each node's content, keyed by its children's ids and parameters' bits.
    known: HashMap<String, NodeId>,
}

impl Scene {
    /// An empty scene.
    pub fn new() -> Scene {
        Scene::default()
    }

    /// How many distinct nodes the scene holds.
    pub fn len(&self) -> usize {
        self.entries.len()
    }

    /// Whether the scene holds no node.
    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }

    /// The bounding box of a node's exact solid.
    pub fn bbox(&self, id: NodeId) -> Aabb {
        self.entries[id.index()].bbox
    }

    /// How many leaves (meshes and grids) the scene holds.
    pub fn leaves(&self) -> usize {
        self.entries.iter().filter(|e| e.node.is_leaf()).count()
    }

    pub(crate) fn entry(&self, id: NodeId) -> &Entry {
        &self.entries[id.index()]
    }

    fn check(&self, id: NodeId) -> Result<&Entry> {
        self.entries.get(id.index()).ok_or_else(|| {
            Error::InvalidParameter(format!("node {} is not in this scene", id.index()))
        })
    }

    fn add(&mut self, key: String, node: Node, bbox: Aabb, has_grid: bool) -> Result<NodeId> {
        if let Some(&id) = self.known.get(&key) {
            return Ok(id);
        }
        let children: Vec<NodeId> = match &node {
            Node::Mesh(_) | Node::Grid(_) | Node::Implicit(_) | Node::Voxels(_) => Vec::new(),
            Node::Set(_, c) => c.clone(),
            Node::Complement(c, _) | Node::Transform(c, _) | Node::Morphology(c, ..) => vec![*c],
        };
        if self.entries.len() >= u32::MAX as usize {
            return Err(Error::ResourceLimit("a scene holds at most 2^32 - 1 nodes".into()));
        }
        for c in children {
            self.entries[c.index()].uses += 1;
        }
        let id = NodeId(self.entries.len() as u32);
        self.entries.push(Entry { node, bbox, has_grid, uses: 0 });
        self.known.insert(key, id);
        Ok(id)
    }

    /// A mesh leaf. The same `Arc` given twice is one node.
    pub fn mesh(&mut self, mesh: Arc<Mesh>) -> NodeId {
        let key = format!("mesh {:p}", Arc::as_ptr(&mesh));
        let bbox = mesh.bbox();
        self.add(key, Node::Mesh(mesh), bbox, false).expect("a leaf has no child to check")
    }

    /// A grid leaf: `P(R)` of the grid's rays. The same `Arc` given twice is one node.
    pub fn grid(&mut self, grid: Arc<DexelGrid>) -> NodeId {
        let key = format!("grid {:p}", Arc::as_ptr(&grid));
        let bbox = GridStats::of(&grid).bbox;
        self.add(key, Node::Grid(grid), bbox, true).expect("a leaf has no child to check")
    }

    /// An implicit solid leaf. The same `Arc` given twice is one node.
    pub fn implicit(&mut self, implicit: Arc<Implicit>) -> NodeId {
        let key = format!("implicit {:p}", Arc::as_ptr(&implicit));
        let bbox = implicit.bbox();
        self.add(key, Node::Implicit(implicit), bbox, false).expect("a leaf has no child to check")
    }

    /// A voxel solid leaf. The same `Arc` given twice is one node.
    pub fn voxels(&mut self, voxels: Arc<Voxels>) -> NodeId {
        let key = format!("voxels {:p}", Arc::as_ptr(&voxels));
        let bbox = voxels.bbox();
        self.add(key, Node::Voxels(voxels), bbox, false).expect("a leaf has no child to check")
    }

    /// The union, intersection or difference (the first child minus the others) of at least
    /// one child.
    pub fn set(&mut self, kind: SetKind, children: Vec<NodeId>) -> Result<NodeId> {
        if children.is_empty() {
            return Err(Error::InvalidParameter(format!("{kind} needs at least one child")));
        }
        // A union or an intersection of a part with itself is the part.
        let mut children = children;
        if kind != SetKind::Difference {
            let mut seen = std::collections::HashSet::new();
            children.retain(|c| seen.insert(*c));
        }
        let mut bbox = match kind {
            SetKind::Union => Aabb::empty(),
            _ => self.check(children[0])?.bbox,
        };
        let mut has_grid = false;
        for &c in &children {
            let e = self.check(c)?;
            has_grid |= e.has_grid;
            bbox = match kind {
                SetKind::Union => bbox.union(&e.bbox),
                SetKind::Intersection => bbox.intersection(&e.bbox),
                SetKind::Difference => bbox,
            };
        }
        if children.len() == 1 {
            return Ok(children[0]);
        }
        let key = format!("{kind} {children:?}");
        self.add(key, Node::Set(kind, children), bbox, has_grid)
    }

    /// The points of `within` (a non-empty, finite box) outside the child.
    pub fn complement(&mut self, child: NodeId, within: Aabb) -> Result<NodeId> {
        let has_grid = self.check(child)?.has_grid;
        let finite = within.min.iter().chain(&within.max).all(|c| c.is_finite());
        if within.is_empty() || !finite || (0..3).any(|k| within.min[k] >= within.max[k]) {
            return Err(Error::InvalidParameter(format!(
                "a complement's box must be finite with min < max on every axis, got {:?} to {:?}",
                within.min, within.max
            )));
        }
        let key = format!("complement {} {:?} {:?}", child.0, within.min, within.max);
        self.add(key, Node::Complement(child, within), within, has_grid)
    }

    /// The child mapped by `affine`. A subtree holding a grid leaf allows similarities only.
    pub fn transform(&mut self, child: NodeId, affine: Affine) -> Result<NodeId> {
        let affine = affine.checked()?;
        let e = self.check(child)?;
        if e.has_grid && affine.similarity_scale().is_none() {
            return Err(Error::InvalidParameter(
                "a dexel grid can be moved, rotated, mirrored and scaled uniformly, not sheared \
                 or scaled unevenly"
                    .into(),
            ));
        }
        if affine.is_identity() {
            return Ok(child);
        }
        let bbox = match &e.node {
            Node::Mesh(m) => {
                let mut b = Aabb::empty();
                for &p in m.vertices() {
                    b.add(affine.apply(p));
                }
                b
            }
            _ => affine.bbox(&e.bbox),
        };
        let has_grid = e.has_grid;
        let key = format!("transform {} {:?}", child.0, affine.rows());
        self.add(key, Node::Transform(child, affine), bbox, has_grid)
    }

    /// The child dilated, eroded, opened or closed by `shape` at the operation's radius
    /// (finite, at least 0; 0 is the identity). The zonotope is made here, so a shape that
    /// cannot be made at this radius is an error now.
    pub fn morphology(&mut self, child: NodeId, op: Operation, shape: Shape) -> Result<NodeId> {
        let r = op.radius();
        if !(r >= 0.0 && r.is_finite()) {
            return Err(Error::InvalidParameter(format!("radius {r} must be finite and >= 0")));
        }
        let e = self.check(child)?;
        let (child_box, has_grid) = (e.bbox, e.has_grid);
        if r == 0.0 {
            return Ok(child);
        }
        let z = shape.zonotope(r)?;
        let bbox = match op {
            Operation::Dilate(_) => child_box.grown(reach(&z)),
            // An erosion and an opening lie in the operand; a closing in its convex hull.
            _ => child_box,
        };
        let key = format!("{op:?} {} {shape:?}", child.0);
        self.add(key, Node::Morphology(child, op, z), bbox, has_grid)
    }

    /// The shell of thickness `t` inside the child's boundary: `M \ (M (-) shape(t))`.
    pub fn shell(&mut self, child: NodeId, thickness: f64, shape: Shape) -> Result<NodeId> {
        check_thickness("shell", thickness)?;
        let inner = self.morphology(child, Operation::Erode(thickness), shape)?;
        self.set(SetKind::Difference, vec![child, inner])
    }

    /// The sheet of thickness `t` about the child's boundary:
    /// `(M (+) shape(t/2)) \ (M (-) shape(t/2))`. With a ball fitted outside the wall is never
    /// thinner than `t`.
    pub fn sheet(&mut self, child: NodeId, thickness: f64, shape: Shape) -> Result<NodeId> {
        check_thickness("sheet", thickness)?;
        let outer = self.morphology(child, Operation::Dilate(thickness / 2.0), shape.clone())?;
        let inner = self.morphology(child, Operation::Erode(thickness / 2.0), shape)?;
        self.set(SetKind::Difference, vec![outer, inner])
    }

    /// The ball shape of a sheet when none is named: fitted outside, a tenth of the radius.
    pub fn sheet_ball() -> Shape {
        Shape::Ball { tolerance: None, fit: Fit::Outside }
    }
}

fn check_thickness(what: &str, t: f64) -> Result<()> {
    if t > 0.0 && t.is_finite() {
        Ok(())
    } else {
        Err(Error::InvalidParameter(format!(
            "a {what}'s thickness {t} must be positive and finite"
        )))
    }
}

/// `sum_k |g_k|`, componentwise: how far a zonotope reaches along each axis.
pub(crate) fn reach(z: &Zonotope) -> Vec3 {
    let mut e = [0.0; 3];
    for g in z.generators() {
        for k in 0..3 {
            e[k] += g[k].abs();
        }
    }
    e
}
