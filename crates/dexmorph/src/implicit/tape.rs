//! Flat tapes of an implicit function of `x, y, z`, and their specialization to one ray.
//!
//! A [`Tape`] is a list of operations in evaluation order, each writing the register of its
//! own index and reading earlier ones; its last operation is the function's value. The
//! [`Builder`] that makes it shares equal subexpressions (hash-consing) and folds operations
//! on constants, so `sin(2*pi*x)` and a second `sin(2*pi*x)` are one register.
//!
//! Along a ray `o + t d` the coordinates with `d_k = 0` are constants: [`RayTape`] folds
//! every operation depending on them alone, once per ray, and keeps the others, which the
//! point evaluator here and the interval evaluator of [`super::interval`] then run at every
//! depth. Point evaluation is in `f64`, operation by operation as written (the value that
//! decides which points are inside); `min` and `max` of a NaN are NaN, and a point whose
//! value is NaN is outside.

use std::collections::HashMap;

use super::interval::{eval_unary, sin_cos, Dual};

/// A one-argument operation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub(crate) enum Unary {
    Neg,
    Abs,
    Square,
    Sqrt,
    Sin,
    Cos,
    Tan,
    Exp,
    Log,
    Floor,
}

/// A two-argument operation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub(crate) enum Binary {
    Add,
    Sub,
    Mul,
    Div,
    Min,
    Max,
}

/// One operation of a tape; arguments are registers of earlier operations.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub(crate) enum Op {
    /// A constant, by its bits.
    Const(u64),
    /// The coordinate `x`, `y` or `z` (0, 1, 2).
    Var(u8),
    Unary(Unary, u32),
    Binary(Binary, u32, u32),
    /// An integer power (by repeated multiplication, as `f64::powi`).
    Powi(u32, i32),
}

/// `op(a)` on a point.
pub(crate) fn unary_point(op: Unary, a: f64) -> f64 {
    match op {
        Unary::Neg => -a,
        Unary::Abs => a.abs(),
        Unary::Square => a * a,
        Unary::Sqrt => a.sqrt(),
        Unary::Sin => a.sin(),
        Unary::Cos => a.cos(),
        Unary::Tan => a.tan(),
        Unary::Exp => a.exp(),
        Unary::Log => a.ln(),
        Unary::Floor => a.floor(),
    }
}

/// `op(a, b)` on a point; `min` and `max` propagate NaN.
pub(crate) fn binary_point(op: Binary, a: f64, b: f64) -> f64 {
    match op {
        Binary::Add => a + b,
        Binary::Sub => a - b,
        Binary::Mul => a * b,
        Binary::Div => a / b,
        Binary::Min => {
            if a <= b {
                a
            } else if b < a {
                b
            } else {
                f64::NAN
            }
        }
        Binary::Max => {
            if a >= b {
                a
            } else if b > a {
                b
            } else {
                f64::NAN
            }
        }
    }
}

/// A function of `x, y, z` as a flat list of operations; see the module documentation.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Tape {
    ops: Vec<Op>,
    /// For `sin(a)` and `cos(a)` of one argument, each one's index at the other's (to
    /// compute both at once); `u32::MAX` elsewhere.
    partner: Vec<u32>,
}

/// Builds a [`Tape`]: equal operations share one register, operations on constants fold.
#[derive(Debug, Default)]
pub(crate) struct Builder {
    ops: Vec<Op>,
    index: HashMap<Op, u32>,
}

impl Builder {
    pub(crate) fn new() -> Builder {
        Builder::default()
    }

    /// The operation of register `r`.
    pub(crate) fn op(&self, r: u32) -> Op {
        self.ops[r as usize]
    }

    fn constant_of(&self, r: u32) -> Option<f64> {
        match self.ops[r as usize] {
            Op::Const(bits) => Some(f64::from_bits(bits)),
            _ => None,
        }
    }

    fn push(&mut self, op: Op) -> u32 {
        if let Some(&r) = self.index.get(&op) {
            return r;
        }
        let r = self.ops.len() as u32;
        self.ops.push(op);
        self.index.insert(op, r);
        r
    }

    /// The constant `c`.
    pub(crate) fn constant(&mut self, c: f64) -> u32 {
        // -0 and +0 differ only through division and are kept apart.
        self.push(Op::Const(c.to_bits()))
    }

    /// The coordinate `k` (0 for x, 1 for y, 2 for z).
    pub(crate) fn var(&mut self, k: u8) -> u32 {
        self.push(Op::Var(k))
    }

    pub(crate) fn unary(&mut self, op: Unary, a: u32) -> u32 {
        match self.constant_of(a) {
            Some(c) => self.constant(unary_point(op, c)),
            None => self.push(Op::Unary(op, a)),
        }
    }

    pub(crate) fn binary(&mut self, op: Binary, a: u32, b: u32) -> u32 {
        if let (Some(x), Some(y)) = (self.constant_of(a), self.constant_of(b)) {
            return self.constant(binary_point(op, x, y));
        }
        let commutes = matches!(op, Binary::Add | Binary::Mul | Binary::Min | Binary::Max);
        let (a, b) = if commutes && b < a { (b, a) } else { (a, b) };
        self.push(Op::Binary(op, a, b))
    }

    pub(crate) fn powi(&mut self, a: u32, n: i32) -> u32 {
        match (self.constant_of(a), n) {
            (Some(c), _) => self.constant(c.powi(n)),
            (None, 0) => self.constant(1.0),
            (None, 1) => a,
            (None, 2) => self.unary(Unary::Square, a),
            _ => self.push(Op::Powi(a, n)),
        }
    }

    pub(crate) fn add(&mut self, a: u32, b: u32) -> u32 {
        self.binary(Binary::Add, a, b)
    }

    pub(crate) fn sub(&mut self, a: u32, b: u32) -> u32 {
        self.binary(Binary::Sub, a, b)
    }

    pub(crate) fn mul(&mut self, a: u32, b: u32) -> u32 {
        self.binary(Binary::Mul, a, b)
    }

    /// `c * a` for a constant `c`.
    pub(crate) fn scale(&mut self, c: f64, a: u32) -> u32 {
        let c = self.constant(c);
        self.mul(c, a)
    }

    /// `c0 + sum_k c[k] * var(k)`, skipping zero coefficients.
    pub(crate) fn linear(&mut self, c: [f64; 3], c0: f64) -> u32 {
        let mut acc = self.constant(c0);
        for (k, &ck) in c.iter().enumerate() {
            if ck != 0.0 {
                let v = self.var(k as u8);
                let term = if ck == 1.0 { v } else { self.scale(ck, v) };
                acc = if self.constant_of(acc) == Some(0.0) { term } else { self.add(acc, term) };
            }
        }
        acc
    }

    /// The tape computing register `root`: the operations it needs, in order.
    pub(crate) fn finish(self, root: u32) -> Tape {
        let mut used = vec![false; self.ops.len()];
        used[root as usize] = true;
        for r in (0..=root as usize).rev() {
            if !used[r] {
                continue;
            }
            match self.ops[r] {
                Op::Const(_) | Op::Var(_) => {}
                Op::Unary(_, a) | Op::Powi(a, _) => used[a as usize] = true,
                Op::Binary(_, a, b) => {
                    used[a as usize] = true;
                    used[b as usize] = true;
                }
            }
        }
        let mut map = vec![0u32; self.ops.len()];
        let mut ops = Vec::new();
        for r in 0..=root as usize {
            if used[r] {
                map[r] = ops.len() as u32;
                ops.push(match self.ops[r] {
                    Op::Unary(u, a) => Op::Unary(u, map[a as usize]),
                    Op::Powi(a, n) => Op::Powi(map[a as usize], n),
                    Op::Binary(b, x, y) => Op::Binary(b, map[x as usize], map[y as usize]),
                    op => op,
                });
            }
        }
        let mut partner = vec![u32::MAX; ops.len()];
        let mut trig: HashMap<u32, (Option<u32>, Option<u32>)> = HashMap::new();
        for (r, op) in ops.iter().enumerate() {
            match *op {
                Op::Unary(Unary::Sin, a) => trig.entry(a).or_default().0 = Some(r as u32),
                Op::Unary(Unary::Cos, a) => trig.entry(a).or_default().1 = Some(r as u32),
                _ => {}
            }
        }
        for pair in trig.values() {
            if let (Some(s), Some(c)) = *pair {
                partner[s as usize] = c;
                partner[c as usize] = s;
            }
        }
        Tape { ops, partner }
    }
}

impl Tape {
    /// The value at `p`.
    pub(crate) fn eval(&self, p: [f64; 3]) -> f64 {
        let mut regs = vec![0.0; self.ops.len()];
        for (r, op) in self.ops.iter().enumerate() {
            regs[r] = match *op {
                Op::Const(bits) => f64::from_bits(bits),
                Op::Var(k) => p[k as usize],
                Op::Unary(u, a) => unary_point(u, regs[a as usize]),
                Op::Binary(b, x, y) => binary_point(b, regs[x as usize], regs[y as usize]),
                Op::Powi(a, n) => regs[a as usize].powi(n),
            };
        }
        regs[self.ops.len() - 1]
    }
}

impl Tape {
    /// Per register, whether it depends on a coordinate that varies along rays of
    /// `direction` (one with a nonzero component).
    pub(crate) fn varying(&self, direction: [f64; 3]) -> Vec<bool> {
        let mut varies = vec![false; self.ops.len()];
        for (r, op) in self.ops.iter().enumerate() {
            varies[r] = match *op {
                Op::Const(_) => false,
                Op::Var(k) => direction[k as usize] != 0.0,
                Op::Unary(_, a) | Op::Powi(a, _) => varies[a as usize],
                Op::Binary(_, x, y) => varies[x as usize] || varies[y as usize],
            };
        }
        varies
    }

    /// An enclosure of the value and of the derivative along the rays over a region where
    /// the coordinates range over `vars` (their derivatives along the rays in `vars[k].d`);
    /// `sin` and `cos` of one argument are enclosed together.
    ///
    /// With `only`, just the registers it marks are evaluated, the others kept from the last
    /// call: the same result when those depend on nothing that changed since then.
    pub(crate) fn enclose(
        &self,
        vars: [Dual; 3],
        regs: &mut Vec<Dual>,
        only: Option<&[bool]>,
    ) -> Dual {
        let n = self.ops.len();
        if regs.len() != n {
            regs.clear();
            regs.resize(n, Dual::constant(0.0));
        }
        for (r, op) in self.ops.iter().enumerate() {
            if only.is_some_and(|m| !m[r]) {
                continue;
            }
            regs[r] = match *op {
                Op::Const(bits) => Dual::constant(f64::from_bits(bits)),
                Op::Var(k) => vars[k as usize],
                Op::Unary(u @ (Unary::Sin | Unary::Cos), a) if self.partner[r] != u32::MAX => {
                    let p = self.partner[r] as usize;
                    if p < r {
                        // Computed with its partner (which has the same argument, so was
                        // evaluated in this pass too).
                        continue;
                    }
                    let (sin, cos) = sin_cos(regs[a as usize]);
                    let (this, other) = if u == Unary::Sin { (sin, cos) } else { (cos, sin) };
                    regs[p] = other;
                    this
                }
                Op::Unary(u, a) => eval_unary(u, regs[a as usize]),
                // By a finite constant, the products and sums of the ray tapes (the same
                // enclosures, fewer operations).
                Op::Binary(b, x, y) => {
                    match (b, self.finite_constant(x), self.finite_constant(y)) {
                        (Binary::Mul, Some(c), _) => regs[y as usize].scaled(c),
                        (Binary::Mul, _, Some(c)) => regs[x as usize].scaled(c),
                        (Binary::Add, Some(c), _) => regs[y as usize].offset(c),
                        (Binary::Add, _, Some(c)) => regs[x as usize].offset(c),
                        (Binary::Sub, _, Some(c)) => regs[x as usize].offset(-c),
                        _ => Dual::binary(b, regs[x as usize], regs[y as usize]),
                    }
                }
                Op::Powi(a, n) => regs[a as usize].powi(n),
            };
        }
        regs[n - 1]
    }

    /// The value of register `r` when it is a finite constant.
    fn finite_constant(&self, r: u32) -> Option<f64> {
        match self.ops[r as usize] {
            Op::Const(bits) => Some(f64::from_bits(bits)).filter(|c| c.is_finite()),
            _ => None,
        }
    }
}

/// An operation of a [`RayTape`].
#[derive(Debug, Clone, Copy)]
enum RayOp {
    /// `o_k + t d_k`.
    Var(u8),
    Unary(Unary, u32),
    Binary(Binary, u32, u32),
    Powi(u32, i32),
    /// `sin(arg)` into the operation's register and `cos(arg)` into `cos`.
    SinCos {
        arg: u32,
        cos: u32,
    },
    /// `c * x` for a finite constant `c` (exactly the product either way round).
    Scale(f64, u32),
    /// `x + c` for a finite constant `c` (`x - c` is exactly `x + (-c)`).
    Offset(f64, u32),
}

/// A tape specialized to one ray `o + t d`: the registers depending on `t` alone are
/// evaluated, the others hold constants set once; `sin` and `cos` of one argument are
/// computed together.
#[derive(Debug, Default)]
pub(crate) struct RayTape {
    origin: [f64; 3],
    direction: [f64; 3],
    /// The operations depending on `t`, with the register each writes.
    live: Vec<(u32, RayOp)>,
    /// Point registers (constants in place).
    points: Vec<f64>,
    /// Interval registers (constants in place).
    duals: Vec<Dual>,
    /// Derivatives of the point registers (0 for constants).
    slopes: Vec<f64>,
    /// Per register, whether it depends on `t`.
    varies: Vec<bool>,
    root: usize,
}

impl RayTape {
    /// Specializes `tape` to the ray `origin + t direction`, reusing this one's buffers.
    pub(crate) fn specialize(&mut self, tape: &Tape, origin: [f64; 3], direction: [f64; 3]) {
        self.origin = origin;
        self.direction = direction;
        self.live.clear();
        let n = tape.ops.len();
        self.points.clear();
        self.points.resize(n, 0.0);
        self.duals.clear();
        self.duals.resize(n, Dual::constant(0.0));
        self.slopes.clear();
        self.slopes.resize(n, 0.0);
        let varies = &mut self.varies;
        varies.clear();
        varies.resize(n, false);
        for (r, &op) in tape.ops.iter().enumerate() {
            if varies[r] {
                // The later of a sine and cosine pair, computed with the earlier.
                continue;
            }
            let points = &self.points;
            let constant = match op {
                Op::Const(bits) => Some(f64::from_bits(bits)),
                Op::Var(k) => (direction[k as usize] == 0.0).then_some(origin[k as usize]),
                Op::Unary(u, a) => {
                    (!varies[a as usize]).then(|| unary_point(u, points[a as usize]))
                }
                Op::Binary(b, x, y) => (!varies[x as usize] && !varies[y as usize])
                    .then(|| binary_point(b, points[x as usize], points[y as usize])),
                Op::Powi(a, k) => (!varies[a as usize]).then(|| points[a as usize].powi(k)),
            };
            if let Some(c) = constant {
                self.points[r] = c;
                self.duals[r] = Dual::constant(c);
                continue;
            }
            varies[r] = true;
            let p = tape.partner[r];
            let ray_op = match op {
                Op::Unary(u @ (Unary::Sin | Unary::Cos), a) if p != u32::MAX => {
                    varies[p as usize] = true;
                    let (sin, cos) = if u == Unary::Sin { (r as u32, p) } else { (p, r as u32) };
                    self.live.push((sin, RayOp::SinCos { arg: a, cos }));
                    continue;
                }
                Op::Var(k) => RayOp::Var(k),
                Op::Unary(u, a) => RayOp::Unary(u, a),
                Op::Binary(b, x, y) => {
                    let fixed = |q: u32| {
                        let c = self.points[q as usize];
                        (!varies[q as usize] && c.is_finite()).then_some(c)
                    };
                    match (b, fixed(x), fixed(y)) {
                        (Binary::Mul, Some(c), _) => RayOp::Scale(c, y),
                        (Binary::Mul, _, Some(c)) => RayOp::Scale(c, x),
                        (Binary::Add, Some(c), _) => RayOp::Offset(c, y),
                        (Binary::Add, _, Some(c)) => RayOp::Offset(c, x),
                        (Binary::Sub, _, Some(c)) => RayOp::Offset(-c, x),
                        _ => RayOp::Binary(b, x, y),
                    }
                }
                Op::Powi(a, k) => RayOp::Powi(a, k),
                Op::Const(_) => unreachable!("constants fold above"),
            };
            self.live.push((r as u32, ray_op));
        }
        self.root = n - 1;
    }

    /// Whether the function is constant along the ray (then [`RayTape::point`] is it).
    pub(crate) fn is_constant(&self) -> bool {
        self.live.is_empty()
    }

    /// The value at depth `t`.
    pub(crate) fn point(&mut self, t: f64) -> f64 {
        let regs = &mut self.points;
        for &(r, op) in &self.live {
            regs[r as usize] = match op {
                RayOp::Var(k) => self.origin[k as usize] + t * self.direction[k as usize],
                RayOp::Unary(u, a) => unary_point(u, regs[a as usize]),
                RayOp::Binary(b, x, y) => binary_point(b, regs[x as usize], regs[y as usize]),
                RayOp::Powi(a, n) => regs[a as usize].powi(n),
                RayOp::SinCos { arg, cos } => {
                    let (s, c) = regs[arg as usize].sin_cos();
                    regs[cos as usize] = c;
                    s
                }
                RayOp::Scale(c, x) => c * regs[x as usize],
                RayOp::Offset(c, x) => regs[x as usize] + c,
            };
        }
        regs[self.root]
    }

    /// The value at depth `t` and its derivative in `t` (where `f` is differentiable; a
    /// one-sided or zero slope at kinks and jumps).
    pub(crate) fn point_slope(&mut self, t: f64) -> (f64, f64) {
        let (regs, slopes) = (&mut self.points, &mut self.slopes);
        for &(r, op) in &self.live {
            let (v, d) = match op {
                RayOp::Var(k) => {
                    let d = self.direction[k as usize];
                    (self.origin[k as usize] + t * d, d)
                }
                RayOp::Unary(u, a) => {
                    let (x, dx) = (regs[a as usize], slopes[a as usize]);
                    let v = unary_point(u, x);
                    let d = match u {
                        Unary::Neg => -dx,
                        Unary::Abs => {
                            if x < 0.0 {
                                -dx
                            } else {
                                dx
                            }
                        }
                        Unary::Square => 2.0 * x * dx,
                        Unary::Sqrt => dx / (2.0 * v),
                        Unary::Sin => x.cos() * dx,
                        Unary::Cos => -x.sin() * dx,
                        Unary::Tan => (1.0 + v * v) * dx,
                        Unary::Exp => v * dx,
                        Unary::Log => dx / x,
                        Unary::Floor => 0.0,
                    };
                    (v, d)
                }
                RayOp::Binary(b, p, q) => {
                    let (x, dx, y, dy) = (
                        regs[p as usize],
                        slopes[p as usize],
                        regs[q as usize],
                        slopes[q as usize],
                    );
                    let v = binary_point(b, x, y);
                    let d = match b {
                        Binary::Add => dx + dy,
                        Binary::Sub => dx - dy,
                        Binary::Mul => dx * y + x * dy,
                        Binary::Div => (dx - v * dy) / y,
                        Binary::Min | Binary::Max => {
                            if v == x {
                                dx
                            } else {
                                dy
                            }
                        }
                    };
                    (v, d)
                }
                RayOp::Powi(a, n) => {
                    let (x, dx) = (regs[a as usize], slopes[a as usize]);
                    (x.powi(n), f64::from(n) * x.powi(n - 1) * dx)
                }
                RayOp::SinCos { arg, cos } => {
                    let (x, dx) = (regs[arg as usize], slopes[arg as usize]);
                    let (s, c) = x.sin_cos();
                    regs[cos as usize] = c;
                    slopes[cos as usize] = -s * dx;
                    (s, c * dx)
                }
                RayOp::Scale(c, x) => (c * regs[x as usize], c * slopes[x as usize]),
                RayOp::Offset(c, x) => (regs[x as usize] + c, slopes[x as usize]),
            };
            regs[r as usize] = v;
            slopes[r as usize] = d;
        }
        (regs[self.root], slopes[self.root])
    }

    /// An enclosure of the values and of the derivatives in `t` on `[t0, t1]`.
    pub(crate) fn span(&mut self, t0: f64, t1: f64) -> Dual {
        let regs = &mut self.duals;
        for &(r, op) in &self.live {
            regs[r as usize] = match op {
                RayOp::Var(k) => {
                    Dual::linear(self.origin[k as usize], self.direction[k as usize], t0, t1)
                }
                RayOp::Unary(u, a) => eval_unary(u, regs[a as usize]),
                RayOp::Binary(b, x, y) => Dual::binary(b, regs[x as usize], regs[y as usize]),
                RayOp::Powi(a, n) => regs[a as usize].powi(n),
                RayOp::SinCos { arg, cos } => {
                    let (s, c) = sin_cos(regs[arg as usize]);
                    regs[cos as usize] = c;
                    s
                }
                RayOp::Scale(c, x) => regs[x as usize].scaled(c),
                RayOp::Offset(c, x) => regs[x as usize].offset(c),
            };
        }
        regs[self.root]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn equal_subexpressions_share_a_register_and_constants_fold() {
        let mut b = Builder::new();
        let x = b.var(0);
        let two = b.constant(2.0);
        let three = b.constant(3.0);
        let six = b.mul(two, three);
        let s1 = b.mul(six, x);
        let s2 = b.mul(x, six);
        assert_eq!(s1, s2);
        let sin = b.unary(Unary::Sin, s1);
        let root = b.add(sin, sin);
        let tape = b.finish(root);
        // x, 6, 6x, sin, sum (the folded 2 and 3 dropped).
        assert_eq!(tape.ops.len(), 5);
        assert_eq!(tape.eval([0.25, 0.0, 0.0]), 2.0 * 1.5f64.sin());
    }

    #[test]
    fn a_ray_tape_folds_the_fixed_coordinates_and_agrees_with_the_tape() {
        let mut b = Builder::new();
        let (x, y, z) = (b.var(0), b.var(1), b.var(2));
        let sx = b.unary(Unary::Sin, x);
        let cy = b.unary(Unary::Cos, y);
        let p = b.mul(sx, cy);
        let root = b.add(p, z);
        let tape = b.finish(root);
        let mut ray = RayTape::default();
        ray.specialize(&tape, [0.3, 0.7, 1.0], [0.0, 0.0, 2.0]);
        assert_eq!(ray.live.len(), 2);
        assert!(matches!(ray.live[0].1, RayOp::Var(2)));
        for t in [0.0, 0.5, 3.0] {
            assert_eq!(ray.point(t), tape.eval([0.3, 0.7, 1.0 + 2.0 * t]));
        }
    }
}
