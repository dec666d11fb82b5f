//! Interval arithmetic with derivatives, enclosing the point evaluation of a tape.
//!
//! A [`Dual`] encloses, over a span of depths `t`, the values a tape's register takes there
//! (as the `f64` point evaluation computes them), an enclosure of its derivative in `t`
//! (Clarke's generalized derivative where the function has kinks, as `abs`, `min`, `max`),
//! and whether NaN may occur (`nan`: 0 never, 1 maybe, 2 always).
//!
//! Enclosure of the rounded point values: `+ - * /` and `sqrt` are correctly rounded and
//! rounding is monotone, so their point results lie between the same operations on the
//! bounds, with no widening; `powi`, `exp`, `log`, `sin`, `cos` and `tan` come from the
//! platform's library, within a few ulps, and their bounds are widened by about 5 ulps (and
//! clamped to their ranges). Where a register may jump (`floor` between two integers, `tan`
//! across a pole, a division by an interval holding 0, a power with a negative exponent of an
//! interval holding 0), its derivative is unbounded, so no span holding a jump is ever taken
//! for monotone. Infinite bounds combined where IEEE arithmetic may give NaN
//! (`inf - inf`, `0 * inf`, `inf / inf`) mark NaN possible.

use std::f64::consts::{FRAC_PI_2, PI, TAU};

use super::tape::{Binary, Unary};

/// A closed interval `[lo, hi]` of reals (bounds may be infinite).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Iv {
    pub lo: f64,
    pub hi: f64,
}

const ENTIRE: Iv = Iv { lo: f64::NEG_INFINITY, hi: f64::INFINITY };
const ZERO: Iv = Iv { lo: 0.0, hi: 0.0 };

impl Iv {
    fn point(c: f64) -> Iv {
        Iv { lo: c, hi: c }
    }

    /// Whether 0 is in the interval.
    pub(crate) fn holds_zero(&self) -> bool {
        self.lo <= 0.0 && self.hi >= 0.0
    }

    fn unbounded(&self) -> bool {
        self.lo.is_infinite() || self.hi.is_infinite()
    }

    fn hull(self, o: Iv) -> Iv {
        Iv { lo: self.lo.min(o.lo), hi: self.hi.max(o.hi) }
    }

    fn neg(self) -> Iv {
        Iv { lo: -self.hi, hi: -self.lo }
    }

    fn add(self, o: Iv) -> Iv {
        Iv { lo: self.lo + o.lo, hi: self.hi + o.hi }.or_entire()
    }

    fn sub(self, o: Iv) -> Iv {
        Iv { lo: self.lo - o.hi, hi: self.hi - o.lo }.or_entire()
    }

    fn mul(self, o: Iv) -> Iv {
        // 0 * inf counts as 0: a bound of 0 times an unbounded side contributes 0.
        let p = |a: f64, b: f64| {
            let x = a * b;
            if x.is_nan() {
                0.0
            } else {
                x
            }
        };
        let (a, b, c, d) = (p(self.lo, o.lo), p(self.lo, o.hi), p(self.hi, o.lo), p(self.hi, o.hi));
        Iv { lo: a.min(b).min(c.min(d)), hi: a.max(b).max(c.max(d)) }
    }

    /// `self / o` for `o` not holding 0.
    fn div(self, o: Iv) -> Iv {
        let (a, b, c, d) = (self.lo / o.lo, self.lo / o.hi, self.hi / o.lo, self.hi / o.hi);
        Iv { lo: a.min(b).min(c.min(d)), hi: a.max(b).max(c.max(d)) }.or_entire()
    }

    fn sqr(self) -> Iv {
        let (a, b) = (self.lo * self.lo, self.hi * self.hi);
        if self.lo >= 0.0 {
            Iv { lo: a, hi: b }
        } else if self.hi <= 0.0 {
            Iv { lo: b, hi: a }
        } else {
            Iv { lo: 0.0, hi: a.max(b) }
        }
    }

    /// NaN bounds (from `inf - inf`) become the whole line.
    fn or_entire(self) -> Iv {
        if self.lo.is_nan() || self.hi.is_nan() {
            ENTIRE
        } else {
            self
        }
    }

    /// Widened by about 5 ulps each way, for library functions.
    fn widened(self) -> Iv {
        // Infinite bounds stay (`-inf + inf` would be NaN).
        let w = |x: f64| if x.is_finite() { x.abs() * 1.2e-15 + f64::MIN_POSITIVE } else { 0.0 };
        Iv { lo: self.lo - w(self.lo), hi: self.hi + w(self.hi) }
    }

    fn clamp(self, lo: f64, hi: f64) -> Iv {
        Iv { lo: self.lo.max(lo), hi: self.hi.min(hi) }
    }
}

/// Whether `[lo, hi]` (finite) may hold a point `phase + k * period`; generous by a
/// billionth, which only widens what it decides.
fn holds_phase(v: Iv, phase: f64, period: f64) -> bool {
    let slack = 1e-9 * (1.0 + v.lo.abs().max(v.hi.abs()));
    let k = ((v.lo - slack - phase) / period).ceil();
    phase + k * period <= v.hi + slack
}

/// Enclosures of `sin` and `cos` over `v`: the values at the ends, and the extrema the
/// interval holds.
fn sin_cos_iv(v: Iv) -> (Iv, Iv) {
    let whole = Iv { lo: -1.0, hi: 1.0 };
    if v.unbounded() || v.hi - v.lo >= TAU {
        return (whole, whole);
    }
    let ((sa, ca), (sb, cb)) = (v.lo.sin_cos(), v.hi.sin_cos());
    let mut s = Iv { lo: sa.min(sb), hi: sa.max(sb) }.widened();
    let mut c = Iv { lo: ca.min(cb), hi: ca.max(cb) }.widened();
    if holds_phase(v, FRAC_PI_2, TAU) {
        s.hi = 1.0;
    }
    if holds_phase(v, -FRAC_PI_2, TAU) {
        s.lo = -1.0;
    }
    if holds_phase(v, 0.0, TAU) {
        c.hi = 1.0;
    }
    if holds_phase(v, PI, TAU) {
        c.lo = -1.0;
    }
    (s.clamp(-1.0, 1.0), c.clamp(-1.0, 1.0))
}

/// `sin(a)` and `cos(a)` over a span.
pub(crate) fn sin_cos(a: Dual) -> (Dual, Dual) {
    let nan = Dual::nan_of(a.nan, a.v.unbounded());
    let (s, c) = sin_cos_iv(a.v);
    (Dual { v: s, d: c.mul(a.d), nan }, Dual { v: c, d: s.mul(a.d).neg(), nan })
}

/// A register's values, derivatives in `t` and NaN state over a span; see the module docs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Dual {
    pub v: Iv,
    pub d: Iv,
    pub nan: u8,
}

impl Dual {
    pub(crate) fn constant(c: f64) -> Dual {
        let nan = if c.is_nan() { 2 } else { 0 };
        Dual { v: Iv::point(c), d: ZERO, nan }
    }

    /// `o + t d` for `t` in `[t0, t1]`, as the point evaluation computes it.
    pub(crate) fn linear(o: f64, d: f64, t0: f64, t1: f64) -> Dual {
        let (a, b) = (o + t0 * d, o + t1 * d);
        Dual { v: Iv { lo: a.min(b), hi: a.max(b) }, d: Iv::point(d), nan: 0 }
    }

    /// `c * self` for a finite constant `c`.
    pub(crate) fn scaled(self, c: f64) -> Dual {
        let (a, b) = (c * self.v.lo, c * self.v.hi);
        let (p, q) = (c * self.d.lo, c * self.d.hi);
        let nan = Dual::nan_of(self.nan, c == 0.0 && self.v.unbounded());
        let zero = |x: f64| if x.is_nan() { 0.0 } else { x };
        Dual {
            v: Iv { lo: zero(a.min(b)), hi: zero(a.max(b)) },
            d: Iv { lo: zero(p.min(q)), hi: zero(p.max(q)) },
            nan,
        }
    }

    /// `self + c` for a finite constant `c`.
    pub(crate) fn offset(self, c: f64) -> Dual {
        Dual { v: Iv { lo: self.v.lo + c, hi: self.v.hi + c }, d: self.d, nan: self.nan }
    }

    /// A register that may jump: its derivative is unbounded.
    fn jumping(v: Iv, nan: u8) -> Dual {
        Dual { v, d: ENTIRE, nan }
    }

    /// At least `nan`, and at least "maybe" when `maybe`.
    fn nan_of(nan: u8, maybe: bool) -> u8 {
        nan.max(u8::from(maybe))
    }

    pub(crate) fn binary(op: Binary, a: Dual, b: Dual) -> Dual {
        let nan = a.nan.max(b.nan);
        let both_unbounded = a.v.unbounded() && b.v.unbounded();
        match op {
            Binary::Add => {
                Dual { v: a.v.add(b.v), d: a.d.add(b.d), nan: Dual::nan_of(nan, both_unbounded) }
            }
            Binary::Sub => {
                Dual { v: a.v.sub(b.v), d: a.d.sub(b.d), nan: Dual::nan_of(nan, both_unbounded) }
            }
            Binary::Mul => {
                let zero_inf =
                    (a.v.holds_zero() && b.v.unbounded()) || (b.v.holds_zero() && a.v.unbounded());
                Dual {
                    v: a.v.mul(b.v),
                    d: a.d.mul(b.v).add(a.v.mul(b.d)),
                    nan: Dual::nan_of(nan, zero_inf),
                }
            }
            Binary::Div => {
                if b.v.holds_zero() {
                    return Dual::jumping(ENTIRE, Dual::nan_of(nan, a.v.holds_zero()));
                }
                let q = a.v.div(b.v);
                Dual {
                    v: q,
                    d: a.d.sub(q.mul(b.d)).div(b.v),
                    nan: Dual::nan_of(nan, both_unbounded),
                }
            }
            Binary::Min | Binary::Max => {
                let v = if op == Binary::Min {
                    Iv { lo: a.v.lo.min(b.v.lo), hi: a.v.hi.min(b.v.hi) }
                } else {
                    Iv { lo: a.v.lo.max(b.v.lo), hi: a.v.hi.max(b.v.hi) }
                };
                let a_below = a.v.hi < b.v.lo;
                let b_below = b.v.hi < a.v.lo;
                let d = match (op, a_below, b_below) {
                    (Binary::Min, true, _) | (Binary::Max, _, true) => a.d,
                    (Binary::Min, _, true) | (Binary::Max, true, _) => b.d,
                    _ => a.d.hull(b.d),
                };
                Dual { v, d, nan }
            }
        }
    }

    pub(crate) fn powi(self, n: i32) -> Dual {
        if n < 0 && self.v.holds_zero() {
            return Dual::jumping(ENTIRE, self.nan);
        }
        let v = powi_iv(self.v, n);
        let slope = powi_iv(self.v, n - 1).mul(Iv::point(f64::from(n)));
        Dual { v, d: slope.mul(self.d), nan: self.nan }
    }
}

/// An enclosure of `x.powi(n)` over `a`, for `a` not holding 0 when `n < 0`.
fn powi_iv(a: Iv, n: i32) -> Iv {
    if n == 0 {
        return Iv::point(1.0);
    }
    let (p, q) = if n % 2 == 0 {
        // Even: a function of |x| (decreasing for n < 0).
        let small = if a.holds_zero() { 0.0 } else { a.lo.abs().min(a.hi.abs()) };
        (small.powi(n), a.lo.abs().max(a.hi.abs()).powi(n))
    } else {
        (a.lo.powi(n), a.hi.powi(n))
    };
    let v = Iv { lo: p.min(q), hi: p.max(q) }.widened();
    if n % 2 == 0 {
        v.clamp(0.0, f64::INFINITY)
    } else {
        v
    }
}

/// `op(a)` over a span.
pub(crate) fn eval_unary(op: Unary, a: Dual) -> Dual {
    let nan = a.nan;
    match op {
        Unary::Neg => Dual { v: a.v.neg(), d: a.d.neg(), nan },
        Unary::Abs => {
            if a.v.lo >= 0.0 {
                a
            } else if a.v.hi <= 0.0 {
                Dual { v: a.v.neg(), d: a.d.neg(), nan }
            } else {
                let v = Iv { lo: 0.0, hi: (-a.v.lo).max(a.v.hi) };
                Dual { v, d: a.d.hull(a.d.neg()), nan }
            }
        }
        Unary::Square => Dual { v: a.v.sqr(), d: a.v.mul(a.d).mul(Iv::point(2.0)), nan },
        Unary::Sqrt => {
            if a.v.hi < 0.0 {
                return Dual::jumping(ZERO, 2);
            }
            let v = Iv { lo: a.v.lo.max(0.0).sqrt(), hi: a.v.hi.sqrt() };
            let nan = Dual::nan_of(nan, a.v.lo < 0.0);
            if v.lo == 0.0 {
                return Dual::jumping(v, nan);
            }
            Dual { v, d: a.d.div(v.mul(Iv::point(2.0))), nan }
        }
        Unary::Sin => sin_cos(a).0,
        Unary::Cos => sin_cos(a).1,
        Unary::Tan => {
            if a.v.unbounded() || a.v.hi - a.v.lo >= PI || holds_phase(a.v, FRAC_PI_2, PI) {
                return Dual::jumping(ENTIRE, Dual::nan_of(nan, a.v.unbounded()));
            }
            let v = Iv { lo: a.v.lo.tan(), hi: a.v.hi.tan() }.widened();
            let slope = Iv::point(1.0).add(v.sqr());
            Dual { v, d: slope.mul(a.d), nan }
        }
        Unary::Exp => {
            let v = Iv { lo: a.v.lo.exp(), hi: a.v.hi.exp() }.widened().clamp(0.0, f64::INFINITY);
            Dual { v, d: v.mul(a.d), nan }
        }
        Unary::Log => {
            if a.v.hi < 0.0 {
                return Dual::jumping(ZERO, 2);
            }
            let nan = Dual::nan_of(nan, a.v.lo < 0.0);
            let v = Iv { lo: a.v.lo.max(0.0).ln(), hi: a.v.hi.ln() }.widened();
            if a.v.lo <= 0.0 {
                return Dual::jumping(v, nan);
            }
            Dual { v, d: a.d.div(a.v), nan }
        }
        Unary::Floor => {
            let v = Iv { lo: a.v.lo.floor(), hi: a.v.hi.floor() };
            if v.lo == v.hi {
                Dual { v, d: ZERO, nan }
            } else {
                Dual::jumping(v, nan)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sine_and_cosine_bounds_hold_their_extrema() {
        let sin_iv = |v| sin_cos_iv(v).0;
        let cos_iv = |v| sin_cos_iv(v).1;
        let v = sin_iv(Iv { lo: 1.0, hi: 2.0 });
        assert_eq!(v.hi, 1.0);
        assert!(v.lo <= 1.0f64.sin() && v.lo > 0.8);
        let c = cos_iv(Iv { lo: 3.0, hi: 3.5 });
        assert_eq!(c.lo, -1.0);
        let c = cos_iv(Iv { lo: 0.5, hi: 1.0 });
        assert!(c.lo <= 1.0f64.cos() && c.hi >= 0.5f64.cos() && c.hi < 0.95);
    }

    #[test]
    fn a_division_by_an_interval_holding_zero_may_jump() {
        let a = Dual::constant(1.0);
        let b = Dual::linear(0.0, 1.0, -1.0, 1.0);
        let q = Dual::binary(Binary::Div, a, b);
        assert!(q.d.holds_zero() && q.v.holds_zero());
    }

    #[test]
    fn square_root_of_negatives_is_nan() {
        let a = Dual::linear(0.0, 1.0, -2.0, -1.0);
        assert_eq!(eval_unary(Unary::Sqrt, a).nan, 2);
        let b = Dual::linear(0.0, 1.0, -2.0, 1.0);
        assert_eq!(eval_unary(Unary::Sqrt, b).nan, 1);
    }
}
