//! Every crossing of `f = 0` along one ray: interval subdivision, then root refinement.
//!
//! The span `[t0, t1]` of the ray inside the box is split in halves, depth first and left
//! to right, keeping the point values at both ends of each span. A span is settled, with
//! no further evaluation inside it, when the interval enclosure `F` of [`RayTape::span`]
//! shows that
//! - `F <= 0` with no NaN possible: all inside;
//! - `F > 0`, or NaN everywhere: all outside (NaN is outside);
//! - the derivative's enclosure excludes 0 and no NaN is possible: `f` is strictly
//!   monotone there, so the ends' signs tell whether there is exactly one crossing or none;
//! - the mean-value form `f(m) + F' [-h, h]` about the midpoint `m` (evaluated anyway for
//!   the split) keeps the sign of `f(m)`, with a margin of `1e-10` of the values' magnitude
//!   for the rounding of the point evaluation.
//!
//! A span no longer than `leaf` (the minimum feature) that none of these settles is
//! *unresolved*: the ends' signs alone decide it. A span with ends of opposite sides holds a
//! crossing: in a monotone span it is refined by Newton's method ([`newton`]), elsewhere by
//! the Illinois variant of regula falsi (bisection when the secant leaves the bracket or
//! stalls), until both ends of the bracket round to one `f32` or are closer than
//! `tolerance` (or, for Newton, a step inside the bracket is below a quarter `f32` step).
//!
//! Hence, along the ray: every crossing found lies in a bracket where the point values
//! change side; in settled spans crossings are exact to the `f32` depth; only inside
//! unresolved spans (shorter than `leaf`) can pairs of crossings be missed, or a crossing be
//! placed anywhere within the span, so an interval or gap longer than `leaf` is never missed.

use super::interval::Iv;
use super::tape::RayTape;

/// What one ray's search cost.
#[derive(Debug, Default, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Effort {
    /// Point and span evaluations.
    pub evaluations: u64,
    /// Spans of the minimum length that the enclosures could not settle.
    pub unresolved: u64,
}

/// A span and its ends' point values.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Span {
    a: f64,
    b: f64,
    fa: f64,
    fb: f64,
}

pub(crate) fn inside(f: f64) -> bool {
    f <= 0.0
}

/// Appends to `out` the intervals `[a, b]` of `{t in [t0, t1] : f(t) <= 0}` (endpoints in
/// increasing order, an even count); see the module documentation.
pub(crate) fn find_intervals(
    ray: &mut RayTape,
    (t0, t1): (f64, f64),
    leaf: f64,
    tolerance: f64,
    stack: &mut Vec<Span>,
    out: &mut Vec<f64>,
    effort: &mut Effort,
) {
    let f0 = ray.point(t0);
    effort.evaluations += 1;
    if ray.is_constant() {
        if inside(f0) {
            out.extend([t0, t1]);
        }
        return;
    }
    let f1 = ray.point(t1);
    effort.evaluations += 1;
    if inside(f0) {
        out.push(t0);
    }
    stack.clear();
    stack.push(Span { a: t0, b: t1, fa: f0, fb: f1 });
    while let Some(s) = stack.pop() {
        let e = ray.span(s.a, s.b);
        effort.evaluations += 1;
        if e.nan == 2 || e.v.lo > 0.0 || (e.nan == 0 && e.v.hi <= 0.0) {
            continue;
        }
        let changes = inside(s.fa) != inside(s.fb);
        if e.nan == 0 && !e.d.holds_zero() {
            if changes {
                out.push(newton(ray, (s.a, s.b), (s.fa, s.fb), None, tolerance, effort));
            }
            continue;
        }
        if s.b - s.a <= leaf {
            effort.unresolved += 1;
            if changes {
                out.push(refine(ray, s, tolerance, effort));
            }
            continue;
        }
        let m = 0.5 * (s.a + s.b);
        let fm = ray.point(m);
        effort.evaluations += 1;
        if e.nan == 0 && keeps_sign(fm, e.d, 0.5 * (s.b - s.a), e.v) {
            continue;
        }
        stack.push(Span { a: m, b: s.b, fa: fm, fb: s.fb });
        stack.push(Span { a: s.a, b: m, fa: s.fa, fb: fm });
    }
    if inside(f1) {
        out.push(t1);
    }
}

/// Whether the mean-value form `f(m) + F' [-h, h]` keeps the sign of `f(m)` on the span of
/// half-width `h` about `m`, with a margin of `1e-10` of the values' magnitude (`value`, the
/// natural enclosure) for the rounding of the point evaluation.
fn keeps_sign(fm: f64, d: Iv, h: f64, value: Iv) -> bool {
    let reach = h * d.lo.abs().max(d.hi.abs());
    let margin = 1e-10 * (value.lo.abs().max(value.hi.abs()) + fm.abs());
    reach.is_finite() && fm.abs() > reach + margin
}

/// The crossing in `s`, a span where `f` is strictly monotone with ends on opposite sides:
/// Newton's method from the root of the cubic Hermite interpolant of the ends' values and
/// slopes (`slopes`, when known; else from the secant's point), kept inside the bracket
/// (bisection when a step leaves it), until a step is below a quarter of the `f32` step at
/// the depth (or `tolerance`), or the bracket's ends round to one `f32`. The start only
/// saves steps: the bracket and the stopping rule decide the crossing.
pub(crate) fn newton(
    ray: &mut RayTape,
    (mut a, mut b): (f64, f64),
    (fa, fb): (f64, f64),
    slopes: Option<(f64, f64)>,
    tolerance: f64,
    effort: &mut Effort,
) -> f64 {
    let side_a = inside(fa);
    let mut x = start(a, b, fa, fb, slopes);
    for _ in 0..100 {
        let (fx, dx) = ray.point_slope(x);
        effort.evaluations += 1;
        if inside(fx) == side_a {
            a = x;
        } else {
            b = x;
        }
        if a as f32 == b as f32 || b - a <= tolerance {
            return 0.5 * (a + b);
        }
        let next = x - fx / dx;
        let step = (next - x).abs();
        let quarter = 0.25 * f64::from(ulp(x as f32)).max(tolerance);
        if next > a && next < b {
            if step <= quarter {
                return next;
            }
            x = next;
        } else {
            x = 0.5 * (a + b);
        }
    }
    0.5 * (a + b)
}

/// Where Newton's method starts in the bracket `[a, b]`: the root of the cubic Hermite
/// interpolant of the ends' values and `slopes` (by Newton's method on the cubic from the
/// secant's point), or the secant's point, or the midpoint, whichever is first strictly
/// inside the bracket.
fn start(a: f64, b: f64, fa: f64, fb: f64, slopes: Option<(f64, f64)>) -> f64 {
    let inside_bracket = |x: f64| x > a && x < b;
    let h = b - a;
    let mut s = fa / (fa - fb);
    if !(s > 0.0 && s < 1.0) {
        return 0.5 * (a + b);
    }
    if let Some((da, db)) = slopes {
        // p(s) = fa + c1 s + c2 s^2 + c3 s^3 on s in [0, 1].
        let (c1, c2, c3) =
            (h * da, 3.0 * (fb - fa) - h * (2.0 * da + db), 2.0 * (fa - fb) + h * (da + db));
        let mut u = s;
        for _ in 0..2 {
            let p = fa + u * (c1 + u * (c2 + u * c3));
            let dp = c1 + u * (2.0 * c2 + u * 3.0 * c3);
            u -= p / dp;
        }
        if u > 0.0 && u < 1.0 {
            s = u;
        }
    }
    let x = a + s * h;
    if inside_bracket(x) {
        x
    } else {
        0.5 * (a + b)
    }
}

/// The distance from `x` to the next `f32` away from zero.
fn ulp(x: f32) -> f32 {
    let x = x.abs();
    x.next_up() - x
}

/// A crossing in `s`, whose ends lie on opposite sides.
fn refine(ray: &mut RayTape, s: Span, tolerance: f64, effort: &mut Effort) -> f64 {
    let Span { mut a, mut b, mut fa, mut fb } = s;
    let side_a = inside(fa);
    // Which end moved last (for the Illinois halving), and steps that shrank the bracket
    // by less than half (two of them force a bisection).
    let (mut last, mut slow) = (0i8, 0u8);
    for _ in 0..200 {
        let w = b - a;
        if a as f32 == b as f32 || w <= tolerance {
            break;
        }
        let secant = (a * fb - b * fa) / (fb - fa);
        let c = if slow < 2 && fa.is_finite() && fb.is_finite() && secant > a && secant < b {
            secant
        } else {
            slow = 0;
            a + 0.5 * w
        };
        let fc = ray.point(c);
        effort.evaluations += 1;
        if inside(fc) == side_a {
            a = c;
            fa = fc;
            if last == -1 {
                fb *= 0.5;
            }
            last = -1;
        } else {
            b = c;
            fb = fc;
            if last == 1 {
                fa *= 0.5;
            }
            last = 1;
        }
        slow = if b - a > 0.5 * w { slow + 1 } else { 0 };
    }
    0.5 * (a + b)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::implicit::parse::parse_expression;

    fn intervals(text: &str, t: (f64, f64), leaf: f64) -> (Vec<f64>, Effort) {
        let tape = parse_expression(text).unwrap();
        let mut ray = RayTape::default();
        ray.specialize(&tape, [0.0; 3], [0.0, 0.0, 1.0]);
        let (mut stack, mut out, mut effort) = (Vec::new(), Vec::new(), Effort::default());
        find_intervals(&mut ray, t, leaf, 1e-12, &mut stack, &mut out, &mut effort);
        (out, effort)
    }

    #[test]
    fn the_crossings_of_a_polynomial_to_f32() {
        // Inside on [-2, -1] and [1, 2] (and from 3 on).
        let (out, effort) = intervals("(z*z - 1) * (z*z - 4) * (3 - z)", (-5.0, 5.0), 1e-3);
        let expect = [-2.0, -1.0, 1.0, 2.0, 3.0, 5.0];
        assert_eq!(out.len(), expect.len());
        for (x, e) in out.iter().zip(expect) {
            assert_eq!(*x as f32, e as f32, "{out:?}");
        }
        assert_eq!(effort.unresolved, 0);
    }

    #[test]
    fn tangency_and_nan_regions() {
        // (z - 1)^2 <= 0 only at z = 1: a point, no interval longer than the leaf.
        let (out, effort) = intervals("(z - 1)^2", (0.0, 2.0), 1e-3);
        assert!(out.len() <= 2 && out.chunks(2).all(|p| p[1] - p[0] <= 1e-3), "{out:?}");
        assert!(effort.unresolved > 0);
        // sqrt(z) - 1 <= 0 on [0, 1]; NaN (outside) below 0.
        let (out, _) = intervals("sqrt(z) - 1", (-3.0, 3.0), 1e-3);
        assert_eq!(out.len(), 2);
        assert!(out[0].abs() <= 1e-3 && out[1] as f32 == 1.0, "{out:?}");
        // A jump: floor(z) - 0.5 <= 0 below 1.
        let (out, _) = intervals("floor(z) - 0.5", (0.25, 3.0), 1e-3);
        assert_eq!(out.len(), 2);
        assert!(out[0] == 0.25 && (out[1] - 1.0).abs() < 1e-6, "{out:?}");
    }
}
