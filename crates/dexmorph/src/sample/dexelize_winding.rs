//! The winding rule along rays: the solid where a mesh's generalized winding number is at
//! least 1/2, for meshes with holes, open shells or inconsistent orientation.
//!
//! Every boundary loop of the mesh (`mesh::boundary_loops`: the net boundary of its triangles,
//! which non-manifold and misoriented edges enter by their net use) is closed by a fan to its
//! centroid. The capped mesh has no boundary, so the exact dexelizer
//! ([`crate::dexelize`]) reads off its crossings an integer winding count on every
//! ray, balanced by construction. The mesh's own winding number is that count less the caps'
//! (`sample::winding_number`), which is below 1/4 in magnitude outside the caps'
//! influence balls: there the solid is where the count is at least 1, exactly as the strict
//! rule has it. Where a ray passes through an influence ball, the stretch inside the ball is
//! walked between crossings by safe steps of the caps' winding number (never crossing the
//! level 1/2 unseen) no shorter than `min_feature` (1/64 of the ray spacing), and each change
//! of side is refined to one `f32` depth (regula falsi, then bisection).
//!
//! **Accuracy.** Outside the influence balls the result is the exact dexelization's. Inside
//! them the winding number is evaluated exactly (in `f64`, every cap triangle's solid angle),
//! and every interval and gap longer than `min_feature` is found; shorter ones can be missed,
//! as near an implicit solid's tangencies. A crossing of the mesh itself is placed where the
//! dexelizer places it. Points within a millionth of the depth of a crossing are not
//! evaluated (the `f32` crossing and the true cap plane may differ by a rounding there), and
//! neither is a piece between two crossings that close. A mesh whose vertices all lie in one
//! plane bounds no volume: its grid is empty at once.

use std::sync::atomic::{AtomicU64, Ordering};

use crate::error::Result;
use crate::geometry::{cross, dot, norm, sub, Vec3};
use crate::grid::frame::Frame;
use crate::mesh::boundary_loops::boundary_loops;
use crate::mesh::{Mesh, MeshBuffer};
use crate::sample::winding_number::{Caps, Probe};

/// What the winding rule did: the rays through an influence ball and the winding numbers it
/// evaluated there.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct WindingReport {
    /// Boundary loops capped.
    pub caps: u64,
    /// Rays passing through a cap's influence ball.
    pub near_rays: u64,
    /// Winding numbers evaluated along them.
    pub evaluations: u64,
}

/// A cap's influence ball in frame coordinates, with the rays it may reach.
#[derive(Debug, Clone, Copy)]
struct Reach {
    centre: Vec3,
    radius: f64,
    rays: [i64; 4],
}

/// The mesh closed by its caps, and what the rays need to correct its winding count.
pub(crate) struct WindingRule {
    /// All the mesh's vertices lie in one plane: there is no interior.
    planar: bool,
    caps: Caps,
    reach: Vec<Reach>,
    delta: f64,
    min_feature: f64,
    near_rays: AtomicU64,
    evaluations: AtomicU64,
}

/// Frame coordinates in world units: `(x, y)` of ray `(i, j)` are `(i delta, j delta)`.
fn local(frame: &Frame, p: Vec3) -> Vec3 {
    let (x, y, z) = frame.to_local(p);
    [x * frame.delta(), y * frame.delta(), z]
}

impl WindingRule {
    /// The capped mesh and the rule for `frame`.
    pub fn new(mesh: &Mesh, frame: &Frame) -> Result<(Mesh, WindingRule)> {
        let loops = boundary_loops(mesh);
        let mut vertices = mesh.vertices().to_vec();
        let mut triangles = mesh.triangles().to_vec();
        for lp in &loops {
            let n = lp.len() as f64;
            let c = [0, 1, 2]
                .map(|k| lp.iter().map(|&v| mesh.vertices()[v as usize][k]).sum::<f64>() / n);
            let ci = vertices.len() as u32;
            vertices.push(c);
            for (k, &a) in lp.iter().enumerate() {
                let b = lp[(k + 1) % lp.len()];
                triangles.push([ci, b, a]);
            }
        }
        let capped = Mesh::from_surface(MeshBuffer { vertices, triangles })?;
        let polygons: Vec<Vec<Vec3>> = loops
            .iter()
            .map(|lp| lp.iter().map(|&v| local(frame, mesh.vertices()[v as usize])).collect())
            .collect();
        let caps = Caps::new(&polygons);
        let delta = frame.delta();
        let reach = caps
            .balls()
            .iter()
            .map(|&(centre, radius)| {
                let lo = |c: f64| ((c - radius) / delta).ceil() as i64;
                let hi = |c: f64| ((c + radius) / delta).floor() as i64;
                Reach {
                    centre,
                    radius,
                    rays: [lo(centre[0]), hi(centre[0]), lo(centre[1]), hi(centre[1])],
                }
            })
            .collect();
        let rule = WindingRule {
            planar: is_planar(mesh),
            caps,
            reach,
            delta,
            min_feature: delta / 64.0,
            near_rays: AtomicU64::new(0),
            evaluations: AtomicU64::new(0),
        };
        Ok((capped, rule))
    }

    /// What the rule did so far.
    pub fn report(&self) -> WindingReport {
        WindingReport {
            caps: self.caps.balls().len() as u64,
            near_rays: self.near_rays.load(Ordering::Relaxed),
            evaluations: self.evaluations.load(Ordering::Relaxed),
        }
    }

    /// The depth ranges of ray `(i, j)` inside an influence ball, sorted and merged.
    fn near(&self, i: usize, j: usize, out: &mut Vec<[f64; 2]>) {
        out.clear();
        let (ii, jj) = (i as i64, j as i64);
        let (x, y) = (i as f64 * self.delta, j as f64 * self.delta);
        for r in &self.reach {
            if ii < r.rays[0] || ii > r.rays[1] || jj < r.rays[2] || jj > r.rays[3] {
                continue;
            }
            let (dx, dy) = (x - r.centre[0], y - r.centre[1]);
            let h2 = r.radius * r.radius - dx * dx - dy * dy;
            if h2 > 0.0 {
                let h = h2.sqrt();
                out.push([r.centre[2] - h, r.centre[2] + h]);
            }
        }
        out.sort_unstable_by(|a, b| a[0].total_cmp(&b[0]));
        let mut merged = 0;
        for k in 0..out.len() {
            if merged > 0 && out[k][0] <= out[merged - 1][1] {
                out[merged - 1][1] = out[merged - 1][1].max(out[k][1]);
            } else {
                out[merged] = out[k];
                merged += 1;
            }
        }
        out.truncate(merged);
    }

    /// The intervals of ray `(i, j)`, from its crossings of the capped mesh: `levels` lists,
    /// by increasing depth, each distinct crossing depth and the winding count after it.
    /// Appends the intervals' endpoints to `out`.
    pub fn resolve(
        &self,
        i: usize,
        j: usize,
        levels: &[(f32, i32)],
        near: &mut Vec<[f64; 2]>,
        out: &mut Vec<f32>,
    ) {
        if self.planar {
            return;
        }
        self.near(i, j, near);
        let before = out.len();
        if near.is_empty() {
            let mut start = None;
            for &(t, level) in levels {
                match (start, level >= 1) {
                    (None, true) => start = Some(t),
                    (Some(s), false) => {
                        push(out, before, s, t);
                        start = None;
                    }
                    _ => {}
                }
            }
            return;
        }
        self.near_rays.fetch_add(1, Ordering::Relaxed);
        let (x, y) = (i as f64 * self.delta, j as f64 * self.delta);
        let mut walk = Walk { rule: self, x, y, evaluations: 0, start: None, before };
        // Pieces between consecutive breakpoints (crossings and the ends of near ranges),
        // each at one winding count.
        let (mut level, mut k, mut t) = (0i32, 0usize, f64::NEG_INFINITY);
        let mut r = 0usize;
        loop {
            let next_crossing = levels.get(k).map_or(f64::INFINITY, |c| c.0 as f64);
            let inside_near = r < near.len() && t >= near[r][0];
            let next_near = if r >= near.len() {
                f64::INFINITY
            } else if inside_near {
                near[r][1]
            } else {
                near[r][0]
            };
            let end = next_crossing.min(next_near);
            if end == f64::INFINITY {
                break;
            }
            if t > f64::NEG_INFINITY && end > t {
                if inside_near {
                    walk.piece(t, end, level, out);
                } else if level >= 1 {
                    walk.open(t);
                } else {
                    walk.close(t, out);
                }
            }
            t = end;
            if next_crossing <= next_near {
                level = levels[k].1;
                k += 1;
            }
            if inside_near && next_near <= next_crossing {
                r += 1;
            }
        }
        walk.close(t, out);
        self.evaluations.fetch_add(walk.evaluations, Ordering::Relaxed);
    }
}

/// Whether every vertex of `mesh` lies within a rounding (1e-12 of the box's diagonal) of the
/// plane of its largest triangle.
fn is_planar(mesh: &Mesh) -> bool {
    let largest = (0..mesh.triangles().len())
        .map(|t| {
            let [a, b, c] = mesh.corners(t);
            (cross(sub(b, a), sub(c, a)), a)
        })
        .max_by(|x, y| norm(x.0).total_cmp(&norm(y.0)));
    let Some((n, a)) = largest else { return true };
    let (l, e) = (norm(n), norm(mesh.bbox().extent()));
    l == 0.0 || mesh.vertices().iter().all(|&v| (dot(n, sub(v, a)) / l).abs() <= 1e-12 * e)
}

/// Appends `[a, b]` to a ray's endpoints `out[before..]`, merged with the last interval when
/// they touch; empty intervals are dropped.
fn push(out: &mut Vec<f32>, before: usize, a: f32, b: f32) {
    if b <= a {
        return;
    }
    if out.len() > before && out[out.len() - 1] >= a {
        let last = out.len() - 1;
        out[last] = out[last].max(b);
    } else {
        out.push(a);
        out.push(b);
    }
}

/// The walk along one ray's near ranges: the interval under way and the evaluations made.
struct Walk<'a> {
    rule: &'a WindingRule,
    x: f64,
    y: f64,
    evaluations: u64,
    start: Option<f64>,
    before: usize,
}

impl Walk<'_> {
    fn open(&mut self, t: f64) {
        if self.start.is_none() {
            self.start = Some(t);
        }
    }

    fn close(&mut self, t: f64, out: &mut Vec<f32>) {
        if let Some(s) = self.start.take() {
            push(out, self.before, s as f32, t as f32);
        }
    }

    /// The mesh's winding number less 1/2 at depth `t` on a piece of count `level`.
    fn value(&mut self, t: f64, level: i32) -> (f64, Probe) {
        self.evaluations += 1;
        let probe = self.rule.caps.probe([self.x, self.y, t]);
        (level as f64 - probe.winding - 0.5, probe)
    }

    /// The piece `[a, b]` of one winding count inside a near range.
    fn piece(&mut self, a: f64, b: f64, level: i32, out: &mut Vec<f32>) {
        let pad = |t: f64| 1e-6 * t.abs().max(self.rule.delta);
        let (mut lo, hi) = (a + pad(a), b - pad(b));
        // A piece within a rounding of its crossings (two of them a few ulps apart, such as a
        // sheet and its own cap) says nothing reliable: the next piece decides.
        if lo >= hi {
            return;
        }
        let (mut v, mut probe) = self.value(lo, level);
        if v >= 0.0 {
            self.open(a);
        } else {
            self.close(a, out);
        }
        while lo < hi {
            let step = Caps::safe_step(&probe, v.abs()).max(self.rule.min_feature);
            let t = (lo + step).min(hi);
            let (w, p) = self.value(t, level);
            if (w >= 0.0) != (v >= 0.0) {
                let root = self.root(lo, v, t, w, level);
                if w >= 0.0 {
                    self.open(root);
                } else {
                    self.close(root, out);
                }
            }
            (lo, v, probe) = (t, w, p);
        }
    }

    /// The change of side in `(lo, hi)`, where the values are `vlo` and `vhi` of opposite
    /// signs, to one `f32` depth: regula falsi with the Illinois halving while the bracket is
    /// wider than 64 `f32` steps, then bisection.
    fn root(&mut self, mut lo: f64, mut vlo: f64, mut hi: f64, mut vhi: f64, level: i32) -> f64 {
        let inside = vlo >= 0.0;
        let ulp =
            |t: f64| f64::from((t as f32).abs().max(f32::MIN_POSITIVE)) * f64::from(f32::EPSILON);
        let mut kept = 0i32;
        for _ in 0..100 {
            let width = hi - lo;
            let mid = 0.5 * (lo + hi);
            if mid as f32 == hi as f32 || mid <= lo || mid >= hi {
                break;
            }
            let x = if width > 64.0 * ulp(hi) {
                (hi - vhi * width / (vhi - vlo)).clamp(lo + 0.01 * width, hi - 0.01 * width)
            } else {
                mid
            };
            let v = self.value(x, level).0;
            if (v >= 0.0) == inside {
                (lo, vlo) = (x, v);
                kept = if kept > 0 { kept + 1 } else { 1 };
                if kept > 1 {
                    vhi *= 0.5;
                }
            } else {
                (hi, vhi) = (x, v);
                kept = if kept < 0 { kept - 1 } else { -1 };
                if kept < -1 {
                    vlo *= 0.5;
                }
            }
        }
        hi
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::stats::GridStats;
    use crate::mesh::inside_rule::InsideRule;
    use crate::mesh::primitives::{cuboid, icosphere};
    use crate::progress::Progress;
    use crate::sample::dexelize_mesh::{dexelize, DexelizeOptions};

    /// The generalized winding number of a mesh at `p`, by every triangle's solid angle.
    fn brute_winding(mesh: &Mesh, p: Vec3) -> f64 {
        let total: f64 = (0..mesh.triangles().len())
            .map(|t| {
                let [a, b, c] = mesh.corners(t).map(|q| sub(q, p));
                let (la, lb, lc) = (norm(a), norm(b), norm(c));
                let den = la * lb * lc + dot(a, b) * lc + dot(a, c) * lb + dot(b, c) * la;
                2.0 * dot(a, cross(b, c)).atan2(den)
            })
            .sum();
        total / (4.0 * std::f64::consts::PI)
    }

    fn winding_mesh(buffer: MeshBuffer) -> Mesh {
        Mesh::new(buffer).unwrap().with_inside_rule(InsideRule::Winding, None).unwrap().0
    }

    fn grid_of(mesh: &Mesh, direction: Vec3, delta: f64) -> crate::grid::dexel_grid::DexelGrid {
        let frame = Frame::covering(&mesh.bbox(), direction, delta, 2.0 * delta).unwrap();
        dexelize(mesh, &frame, &DexelizeOptions::default(), &Progress::new()).unwrap().grid
    }

    /// Every sample of every ray agrees with the brute-force winding number, except within
    /// `slack` of the level 1/2 (where the two evaluations may round apart).
    fn check_against_brute_force(mesh: &Mesh, direction: Vec3, delta: f64) -> usize {
        let grid = grid_of(mesh, direction, delta);
        let frame = *grid.frame();
        let [t0, t1] = grid.domain();
        let mut checked = 0;
        for j in 0..frame.nw() {
            for i in 0..frame.nu() {
                let ray = grid.ray(j * frame.nu() + i);
                let mut t = t0 as f64 - 0.37 * delta;
                while t < t1 as f64 + delta {
                    let w = brute_winding(mesh, frame.point(i, j, t));
                    let inside = ray.chunks(2).any(|s| s[0] as f64 <= t && t <= s[1] as f64);
                    if (w - 0.5).abs() > 1e-6 {
                        assert_eq!(inside, w >= 0.5, "ray ({i}, {j}) at {t}: winding {w}");
                        checked += 1;
                    }
                    t += 0.29 * delta;
                }
            }
        }
        checked
    }

    #[test]
    fn a_closed_mesh_gives_the_strict_grid_bit_for_bit() {
        let buffer = icosphere([0.1, 0.2, 0.3], 1.0, 2);
        let strict = Mesh::new(buffer.clone()).unwrap();
        let winding = winding_mesh(buffer);
        assert!(winding.uses_winding_rule());
        for d in [[0.0, 0.0, 1.0], [0.3, -0.4, 0.8]] {
            assert_eq!(grid_of(&strict, d, 0.07), grid_of(&winding, d, 0.07));
        }
    }

    #[test]
    fn a_sphere_with_holes_matches_the_brute_force_winding_number() {
        let mut buffer = icosphere([0.0; 3], 1.0, 2);
        for t in [3, 40, 41, 200, 311] {
            buffer.triangles.remove(t);
        }
        let mesh = winding_mesh(buffer);
        let checked = check_against_brute_force(&mesh, [0.0, 0.0, 1.0], 0.12);
        assert!(checked > 5000, "{checked}");
        check_against_brute_force(&mesh, [0.48, 0.6, 0.64], 0.15);
        let volume = GridStats::of(&grid_of(&mesh, [0.0, 0.0, 1.0], 0.02)).volume;
        let closed = GridStats::of(&grid_of(
            &Mesh::new(icosphere([0.0; 3], 1.0, 2)).unwrap(),
            [0.0, 0.0, 1.0],
            0.02,
        ))
        .volume;
        assert!((volume / closed - 1.0).abs() < 0.01, "{volume} {closed}");
    }

    #[test]
    fn a_box_without_its_top_is_a_box_and_a_lone_face_is_nothing() {
        let mut open = cuboid([0.0; 3], [1.0, 1.0, 1.0]);
        let top: Vec<usize> = (0..open.triangles.len())
            .filter(|&t| open.triangles[t].iter().all(|&v| open.vertices[v as usize][2] == 1.0))
            .collect();
        assert_eq!(top.len(), 2);
        let face: Vec<[u32; 3]> = top.iter().map(|&t| open.triangles[t]).collect();
        open.triangles.retain(|t| !face.contains(t));
        let mesh = winding_mesh(open.clone());
        check_against_brute_force(&mesh, [0.0, 0.0, 1.0], 0.1);
        check_against_brute_force(&mesh, [1.0, 0.0, 0.0], 0.1);
        let sheet = winding_mesh(MeshBuffer { vertices: open.vertices, triangles: face });
        let frame = Frame::covering(&sheet.bbox(), [0.0, 0.0, 1.0], 0.05, 0.1).unwrap();
        let d = dexelize(&sheet, &frame, &DexelizeOptions::default(), &Progress::new()).unwrap();
        assert_eq!(d.grid.fragments(), 0);
        let report = d.winding.unwrap();
        assert_eq!(report.caps, 1);
        assert!(report.near_rays > 0 && report.evaluations > 0);
    }
}
