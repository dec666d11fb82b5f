//! Set operations between two dexel grids of one frame, ray by ray, and the complement.
//!
//! The results are regularized: the closure of the interior of the exact set result. On one
//! ray that means the union of `[0, 1]` and `[1, 2]` is `[0, 2]`, their intersection is empty,
//! and the difference `[0, 2] - [1, 3]` is `[0, 1]`. A sweep visits the distinct endpoint
//! depths of both rays in order and emits an endpoint wherever the operation's truth value on
//! the open stretch before a depth differs from the one after it.

use crate::error::{Error, Result};
use crate::grid::dexel_grid::{build_rays, DexelGrid};
use crate::grid::frame::Frame;

/// A boolean operation of two solids.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SetOp {
    /// `A | B`
    Union,
    /// `A & B`
    Intersection,
    /// `A - B`
    Difference,
}

impl SetOp {
    fn apply(self, a: bool, b: bool) -> bool {
        match self {
            SetOp::Union => a || b,
            SetOp::Intersection => a && b,
            SetOp::Difference => a && !b,
        }
    }
}

/// Appends to `out` the regularized `op` of two rays' endpoint lists.
pub fn combine_rays(op: SetOp, a: &[f32], b: &[f32], out: &mut Vec<f32>) {
    let (mut i, mut j) = (0, 0);
    let mut inside = false;
    while i < a.len() || j < b.len() {
        let z = match (a.get(i), b.get(j)) {
            (Some(&x), Some(&y)) => x.min(y),
            (Some(&x), None) => x,
            (None, Some(&y)) => y,
            (None, None) => unreachable!("loop condition"),
        };
        while i < a.len() && a[i] == z {
            i += 1;
        }
        while j < b.len() && b[j] == z {
            j += 1;
        }
        // After passing every endpoint at depth z, an odd index means inside.
        let now = op.apply(i % 2 == 1, j % 2 == 1);
        if now != inside {
            out.push(z);
            inside = now;
        }
    }
}

/// Appends to `out` the complement of one ray's endpoints within `[lo, hi]`.
pub fn complement_ray(ray: &[f32], [lo, hi]: [f32; 2], out: &mut Vec<f32>) {
    let mut start = lo;
    for p in ray.chunks_exact(2) {
        if p[0] > start {
            out.push(start);
            out.push(p[0]);
        }
        start = p[1];
    }
    if hi > start {
        out.push(start);
        out.push(hi);
    }
}

/// `op(a, b)` ray by ray; both grids must have the same frame. The domain is the hull of both.
pub fn combine(op: SetOp, a: &DexelGrid, b: &DexelGrid) -> Result<DexelGrid> {
    if a.frame() != b.frame() {
        return Err(Error::FrameMismatch(format!(
            "{op:?} needs grids of one frame; got {:?} and {:?}",
            a.frame(),
            b.frame()
        )));
    }
    let (da, db) = (a.domain(), b.domain());
    let domain = [da[0].min(db[0]), da[1].max(db[1])];
    build_rays(*a.frame(), domain, |r, out| combine_rays(op, a.ray(r), b.ray(r), out))
}

/// Ray `r` of a target frame `nu` rays wide, read in grid `g` whose ray `(0, 0)` is the
/// target's `(oi, oj)`: empty outside `g`.
fn window_ray(g: &DexelGrid, (oi, oj): (i64, i64), nu: usize, r: usize) -> &[f32] {
    let (i, j) = ((r % nu) as i64 - oi, (r / nu) as i64 - oj);
    let f = g.frame();
    if (0..f.nu() as i64).contains(&i) && (0..f.nw() as i64).contains(&j) {
        g.ray(j as usize * f.nu() + i as usize)
    } else {
        &[]
    }
}

/// `a op b` in `target`, where `a`, `b` and `target` are windows of one frame
/// ([`Frame::window`]): the same rays and depths, only their extents differ. Rays of `target`
/// outside a grid's window are empty in it; the parts of `a` and `b` outside `target` are left
/// out, which is what an intersection or a difference within `a`'s window needs, and for a
/// union a `target` covering both windows loses nothing.
pub fn combine_windows(
    op: SetOp,
    a: &DexelGrid,
    b: &DexelGrid,
    target: &Frame,
) -> Result<DexelGrid> {
    let place = |g: &DexelGrid| {
        target.lattice_offset(g.frame()).ok_or_else(|| {
            Error::FrameMismatch(format!(
                "{op:?} needs windows of one frame; got {:?} and {:?}",
                target,
                g.frame()
            ))
        })
    };
    let (pa, pb) = (place(a)?, place(b)?);
    let (da, db) = (a.domain(), b.domain());
    let domain = [da[0].min(db[0]), da[1].max(db[1])];
    let nu = target.nu();
    build_rays(*target, domain, |r, out| {
        let (ra, rb) = (window_ray(a, pa, nu, r), window_ray(b, pb, nu, r));
        match op {
            SetOp::Union | SetOp::Difference if rb.is_empty() => out.extend_from_slice(ra),
            SetOp::Union if ra.is_empty() => out.extend_from_slice(rb),
            _ => combine_rays(op, ra, rb, out),
        }
    })
}

/// The complement of `grid` within its depth domain, ray by ray.
pub fn complement(grid: &DexelGrid) -> Result<DexelGrid> {
    let domain = grid.domain();
    build_rays(*grid.frame(), domain, |r, out| complement_ray(grid.ray(r), domain, out))
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn intervals() -> impl Strategy<Value = Vec<f32>> {
        prop::collection::vec(1u32..5, 0..14).prop_map(|steps| {
            let mut at = 0;
            let mut out: Vec<f32> = steps
                .iter()
                .map(|s| {
                    at += s;
                    at as f32
                })
                .collect();
            out.truncate(out.len() & !1);
            out
        })
    }

    fn member(ray: &[f32], x: f32) -> bool {
        ray.chunks_exact(2).any(|p| p[0] <= x && x <= p[1])
    }

    proptest! {
        #[test]
        fn set_ops_match_pointwise_membership(a in intervals(), b in intervals()) {
            for op in [SetOp::Union, SetOp::Intersection, SetOp::Difference] {
                let mut out = Vec::new();
                combine_rays(op, &a, &b, &mut out);
                prop_assert!(out.len() % 2 == 0);
                prop_assert!(out.windows(2).all(|w| w[0] < w[1]), "{:?}", out);
                // Endpoints are integers: the open stretches are probed at half-integers,
                // which decide the regularized result.
                for k in -2..70 {
                    let x = k as f32 + 0.5;
                    prop_assert_eq!(member(&out, x), op.apply(member(&a, x), member(&b, x)), "{:?} x = {}", op, x);
                }
            }
            let mut c = Vec::new();
            complement_ray(&a, [-3.0, 80.0], &mut c);
            prop_assert!(c.windows(2).all(|w| w[0] < w[1]));
            for k in -3..80 {
                let x = k as f32 + 0.5;
                prop_assert_eq!(member(&c, x), !member(&a, x));
            }
        }
    }

    #[test]
    fn touching_and_regularized_cases() {
        let mut out = Vec::new();
        combine_rays(SetOp::Union, &[0.0, 1.0], &[1.0, 2.0], &mut out);
        assert_eq!(out, [0.0, 2.0]);
        out.clear();
        combine_rays(SetOp::Intersection, &[0.0, 1.0], &[1.0, 2.0], &mut out);
        assert!(out.is_empty());
        out.clear();
        combine_rays(SetOp::Difference, &[0.0, 2.0], &[1.0, 3.0], &mut out);
        assert_eq!(out, [0.0, 1.0]);
        out.clear();
        combine_rays(SetOp::Difference, &[0.0, 3.0], &[1.0, 2.0], &mut out);
        assert_eq!(out, [0.0, 1.0, 2.0, 3.0]);
        out.clear();
        complement_ray(&[0.0, 1.0], [0.0, 1.0], &mut out);
        assert!(out.is_empty());
    }
}
