//! Generalized winding numbers of the caps that close a mesh's boundary loops.
//!
//! The generalized winding number of a triangle soup `M` (Jacobson, Kavan and Sorkine-Hornung
//! 2013) is the sum of its triangles' signed solid angles over `4 pi`. Closing every boundary
//! loop of `M` with a fan to its centroid gives caps `C` such that `M + C` has no boundary: its
//! winding number is an integer, the count the exact dexelizer reads off its crossings, and
//! `w(M) = w(M + C) - w(C)`. So only the caps' own winding number has to be evaluated, with
//! O(boundary edges) work per point, and only where it can matter:
//!
//! - **Influence balls.** A cap of area `A` inside a ball of radius `rho` around its centroid
//!   contributes at most `A / (4 pi (d - rho)^2)` at distance `d > rho` (a surface's solid
//!   angle is at most its area over the squared distance). Each cap gets the radius beyond
//!   which that bound is its share of `1/4` (shares proportional to `sqrt(A)`), so outside
//!   every ball `|w(C)| <= 1/4` and `w(M) >= 1/2` exactly when the integer count is at least 1.
//! - **Safe steps.** Off the caps, the gradient of a cap's solid angle depends on its rim
//!   alone (the Biot-Savart form `grad Omega = sum over the rim of dl x r / |r|^3`), so a cap
//!   adds at most `sum_e len_e / (4 pi d_e^2)` to `|grad w(C)|`, with `d_e` the distance to rim
//!   edge `e`; seen from beyond twice its radius, at most `2 A / (4 pi (d - rho)^3)`, from its
//!   area. Moving by `x` times the smallest of those distances grows the bound `L` to at most
//!   `L / (1 - x)^3`, so a step with `x d L / (1 - x)^3 < |v|` cannot cross a level `|v|` away
//!   ([`Caps::safe_step`]).
//!
//! Solid angles follow Van Oosterom and Strackee (1983), in `f64`, relative to the point.

use crate::geometry::{cross, dot, norm, sub, Vec3};

/// One triangle's signed solid angle at a point, for its corners `a, b, c` relative to the
/// point: positive when the point lies behind the triangle, on the side its normal
/// `(b - a) x (c - a)` points away from (inside a closed, outward mesh).
fn solid_angle(a: Vec3, b: Vec3, c: Vec3) -> f64 {
    let (la, lb, lc) = (norm(a), norm(b), norm(c));
    let det = dot(a, cross(b, c));
    let den = la * lb * lc + dot(a, b) * lc + dot(a, c) * lb + dot(b, c) * la;
    2.0 * det.atan2(den)
}

/// The distance from `p` to the segment `[a, b]`.
fn segment_distance(p: Vec3, a: Vec3, b: Vec3) -> f64 {
    let (ab, ap) = (sub(b, a), sub(p, a));
    let l2 = dot(ab, ab);
    let s = if l2 > 0.0 { (dot(ap, ab) / l2).clamp(0.0, 1.0) } else { 0.0 };
    norm(sub(ap, ab.map(|c| c * s)))
}

/// The caps closing a mesh's boundary loops, in some orthonormal coordinates.
#[derive(Debug, Clone)]
pub(crate) struct Caps {
    /// Fan triangles `(centroid, v_{k+1}, v_k)`, which reverse the loops' edges, cap after cap.
    fans: Vec<[Vec3; 3]>,
    /// Rim edges and their lengths, cap after cap (the same ranges as the fans).
    rim: Vec<(Vec3, Vec3, f64)>,
    /// Per cap: where its fans and rim edges start, its centroid, the radius of the ball
    /// around the centroid holding it, and its area (the fans' areas, unsigned).
    caps: Vec<Cap>,
    /// Per cap: its centroid and the radius beyond which it adds at most its share of 1/4.
    balls: Vec<(Vec3, f64)>,
}

#[derive(Debug, Clone, Copy)]
struct Cap {
    start: usize,
    centre: Vec3,
    radius: f64,
    area: f64,
}

/// What [`Caps::probe`] finds at a point.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Probe {
    /// The caps' winding number.
    pub winding: f64,
    /// The bound of its gradient's norm there.
    pub slope: f64,
    /// A distance within which every term of the bound at most grows as `(d / (d - h))^3`
    /// over a move of `h`: the nearest rim edge of a cap seen from nearby, or the nearest
    /// ball of a cap seen from afar.
    pub reach: f64,
}

impl Caps {
    /// Caps for `loops`, each a closed polygon `v0 -> v1 -> ... -> v0` running as the mesh's
    /// boundary runs (so the fans, which reverse it, close the mesh).
    pub fn new(loops: &[Vec<Vec3>]) -> Caps {
        let mut fans = Vec::new();
        let mut rim = Vec::new();
        let mut caps = Vec::with_capacity(loops.len());
        for lp in loops.iter().filter(|l| l.len() >= 3) {
            let n = lp.len() as f64;
            let c = [0, 1, 2].map(|k| lp.iter().map(|v| v[k]).sum::<f64>() / n);
            let (start, mut area, mut rho) = (fans.len(), 0.0, 0.0f64);
            for (k, &a) in lp.iter().enumerate() {
                let b = lp[(k + 1) % lp.len()];
                fans.push([c, b, a]);
                rim.push((a, b, norm(sub(b, a))));
                area += 0.5 * norm(cross(sub(a, c), sub(b, c)));
                rho = rho.max(norm(sub(a, c)));
            }
            caps.push(Cap { start, centre: c, radius: rho, area });
        }
        let shares: f64 = caps.iter().map(|c| c.area.sqrt()).sum();
        let balls = caps
            .iter()
            .map(|c| {
                if c.area == 0.0 {
                    return (c.centre, c.radius);
                }
                let share = 0.25 * c.area.sqrt() / shares;
                (c.centre, c.radius + (c.area / (4.0 * std::f64::consts::PI * share)).sqrt())
            })
            .collect();
        Caps { fans, rim, caps, balls }
    }

    /// Each cap's influence ball: centre and radius (module documentation).
    pub fn balls(&self) -> &[(Vec3, f64)] {
        &self.balls
    }

    /// The caps' winding number at `p`, its gradient bound and the bound's reach, in one
    /// pass. A cap seen from beyond twice its radius bounds its gradient by its area (a
    /// surface's solid angle has a gradient of at most `2 / r^3` per unit of area), one seen
    /// from nearer by its rim (module documentation).
    pub fn probe(&self, p: Vec3) -> Probe {
        let four_pi = 4.0 * std::f64::consts::PI;
        let (mut angle, mut slope, mut reach) = (0.0, 0.0, f64::INFINITY);
        for (k, cap) in self.caps.iter().enumerate() {
            let end = self.caps.get(k + 1).map_or(self.fans.len(), |c| c.start);
            angle += self.fans[cap.start..end]
                .iter()
                .map(|&[a, b, c]| solid_angle(sub(a, p), sub(b, p), sub(c, p)))
                .sum::<f64>();
            let d = norm(sub(p, cap.centre)) - cap.radius;
            if d > cap.radius {
                slope += 2.0 * cap.area / (d * d * d);
                reach = reach.min(d);
            } else {
                for &(a, b, len) in &self.rim[cap.start..end] {
                    let d = segment_distance(p, a, b);
                    reach = reach.min(d);
                    slope += len / (d * d);
                }
            }
        }
        Probe { winding: angle / four_pi, slope: slope / four_pi, reach }
    }

    /// A distance that a point can move from where `probe` was taken without the caps'
    /// winding number changing by `margin` or more (module documentation); 0 on the rim.
    ///
    /// Within `h = x d` of the point (`d` the probe's reach), every distance in the gradient
    /// bound is at least `(1 - x)` times what it was, so the bound is at most `L / (1 - x)^3`;
    /// `x = q / (1 + 4 q)` with `q = margin / (L d)` keeps `x / (1 - x)^3 <= q` (a test checks
    /// it), less a hundredth.
    pub fn safe_step(probe: &Probe, margin: f64) -> f64 {
        if probe.slope == 0.0 {
            return f64::INFINITY;
        }
        let q = margin / (probe.slope * probe.reach);
        0.99 * q / (1.0 + 4.0 * q) * probe.reach
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square(z: f64) -> Vec<Vec3> {
        vec![[0.0, 0.0, z], [1.0, 0.0, z], [1.0, 1.0, z], [0.0, 1.0, z]]
    }

    #[test]
    fn a_closed_tetrahedron_has_winding_one_inside_and_zero_outside() {
        let (o, x, y, z) = ([0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]);
        let tris = [[o, y, x], [o, x, z], [o, z, y], [x, y, z]];
        let w = |p: Vec3| {
            tris.iter().map(|&[a, b, c]| solid_angle(sub(a, p), sub(b, p), sub(c, p))).sum::<f64>()
                / (4.0 * std::f64::consts::PI)
        };
        assert!((w([0.1, 0.1, 0.1]) - 1.0).abs() < 1e-12);
        assert!(w([1.0, 1.0, 1.0]).abs() < 1e-12);
        assert!(w([-0.3, 0.2, 0.1]).abs() < 1e-12);
    }

    #[test]
    fn a_square_cap_subtends_the_closed_form_solid_angle() {
        // The loop runs counter-clockwise seen from +z; the fan reverses it, so it faces -z:
        // a point above it is behind it, where its winding number is positive.
        let caps = Caps::new(&[square(0.0)]);
        let h = 0.5f64;
        // A unit square seen from height h above its centre: 4 asin(1 / (1 + 4 h^2)).
        let closed = 4.0 * (1.0 / (1.0 + 4.0 * h * h)).asin() / (4.0 * std::f64::consts::PI);
        let below = caps.probe([0.5, 0.5, -h]).winding;
        let above = caps.probe([0.5, 0.5, h]).winding;
        assert!((above - closed).abs() < 1e-12, "{above} {closed}");
        assert!((below + closed).abs() < 1e-12);
    }

    #[test]
    fn outside_the_influence_balls_the_caps_add_at_most_a_quarter() {
        let caps = Caps::new(&[square(0.0), square(3.0)]);
        let mut worst = 0.0f64;
        for k in 0..2000 {
            let t = k as f64 * 0.01;
            let p = [0.5 + 4.0 * (t * 1.3).cos(), 0.5 + 4.0 * (t * 0.7).sin(), -3.0 + 0.5 * t];
            let outside = caps.balls().iter().all(|&(c, r)| norm(sub(p, c)) > r);
            if outside {
                worst = worst.max(caps.probe(p).winding.abs());
            }
        }
        assert!(worst > 0.0 && worst <= 0.25, "{worst}");
    }

    #[test]
    fn the_step_fraction_keeps_the_cubic_growth_within_the_margin() {
        for k in -60..60 {
            let q = 10f64.powf(k as f64 / 10.0);
            let x = q / (1.0 + 4.0 * q);
            assert!(x / (1.0 - x).powi(3) <= q * (1.0 + 1e-12), "{q}");
        }
    }

    #[test]
    fn safe_steps_never_change_the_winding_number_by_their_margin() {
        let caps = Caps::new(&[square(0.0)]);
        for k in 0..500 {
            let s = k as f64 / 500.0;
            // Above the cap, moving away from it or along it: steps do not cross the cap,
            // where the winding number jumps by one.
            let p =
                [-1.0 + 3.0 * s, 0.3 + 0.4 * (7.0 * s).sin(), 0.05 + 0.6 * (5.0 * s).cos().abs()];
            let probe = caps.probe(p);
            let margin = 0.1;
            let h = Caps::safe_step(&probe, margin);
            for dir in [[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.6, 0.0, 0.8]] {
                let q = [0, 1, 2].map(|i| p[i] + h * dir[i]);
                let change = (caps.probe(q).winding - probe.winding).abs();
                assert!(change < margin, "{change} over {h} from {p:?}");
            }
        }
    }
}
