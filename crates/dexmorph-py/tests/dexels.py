"""Numpy tools over dexel grids for the tests: membership, endpoints as points, distances.

Everything here reads only a grid's public arrays and frame, so it is independent of the core's
own queries. A grid's dexel volume P is the union of the boxes cell(i, j) x [a, b] with
half-open square cells of side delta centred on the rays.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import numpy.typing as npt

import dexmorph

Floats = npt.NDArray[np.float64]
Ints = npt.NDArray[np.int64]


class Rays(NamedTuple):
    """A grid's arrays in float64, with every endpoint keyed for one global sorted search."""

    nu: int
    nw: int
    delta: float
    offsets: Ints
    depths: Floats
    keys: Floats
    span: float
    lo: float


def rays_of(grid: dexmorph.DexelGrid) -> Rays:
    """The arrays of `grid`; endpoint k of ray r is keyed r * span + (depth - lo)."""
    frame = grid.frame
    offsets = np.asarray(grid.offsets, dtype=np.int64)
    depths = np.asarray(grid.depths, dtype=np.float64)
    lo = float(min(grid.domain[0], depths.min(initial=0.0))) - 1.0
    hi = float(max(grid.domain[1], depths.max(initial=0.0))) + 1.0
    span = 4.0 * (hi - lo)
    ray = np.repeat(np.arange(frame.rays, dtype=np.int64), np.diff(offsets))
    keys = ray * span + (depths - lo)
    return Rays(frame.nu, frame.nw, frame.delta, offsets, depths, keys, span, lo)


def _key(rays: Rays, r: Ints, t: Floats) -> Floats:
    return r * rays.span + (t - rays.lo)


def inside(rays: Rays, i: Ints, j: Ints, t: Floats) -> npt.NDArray[np.bool_]:
    """Whether depth t of ray (i, j) is inside an interval; rays off the frame are empty."""
    on = (i >= 0) & (i < rays.nu) & (j >= 0) & (j < rays.nw)
    r = np.where(on, j * rays.nu + i, 0)
    below = np.searchsorted(rays.keys, _key(rays, r, t), side="right") - rays.offsets[r]
    return on & (below % 2 == 1)


def endpoints_within(rays: Rays, i: Ints, j: Ints, t: Floats, margin: float) -> Ints:
    """How many endpoints of ray (i, j) lie in [t - margin, t + margin] (0 off the frame)."""
    on = (i >= 0) & (i < rays.nu) & (j >= 0) & (j < rays.nw)
    r = np.where(on, j * rays.nu + i, 0)
    a = np.searchsorted(rays.keys, _key(rays, r, t - margin), side="left")
    b = np.searchsorted(rays.keys, _key(rays, r, t + margin), side="right")
    return np.where(on, b - a, 0)


def clear_of_boundary(
    rays: Rays, i: Ints, j: Ints, t: Floats, margin: float
) -> npt.NDArray[np.bool_]:
    """Whether the point at depth t on the centre of ray (i, j) is `margin` clear of P's boundary.

    That is: every ray whose cell comes within `margin` of that centre (laterally) has the
    point's membership all over [t - margin, t + margin].
    """
    k = int(np.ceil(margin / rays.delta - 0.5))
    state = inside(rays, i, j, t)
    ok = np.ones(len(i), dtype=bool)
    for di in range(-k, k + 1):
        for dj in range(-k, k + 1):
            ii, jj = i + di, j + dj
            ok &= endpoints_within(rays, ii, jj, t, margin) == 0
            ok &= inside(rays, ii, jj, t) == state
    return ok


def points(frame: dexmorph.Frame, i: Ints, j: Ints, t: Floats) -> Floats:
    """The points at depth t on the centres of rays (i, j), (n, 3)."""
    d = frame.delta
    return (
        np.asarray(frame.origin)
        + np.outer((i + 0.5) * d, frame.u)
        + np.outer((j + 0.5) * d, frame.w)
        + np.outer(t, frame.direction)
    )


def endpoints(grid: dexmorph.DexelGrid) -> tuple[Ints, Ints, Floats]:
    """Every endpoint of `grid` as (i, j, depth)."""
    offsets = np.asarray(grid.offsets, dtype=np.int64)
    ray = np.repeat(np.arange(grid.frame.rays, dtype=np.int64), np.diff(offsets))
    j, i = np.divmod(ray, grid.frame.nu)
    return i, j, np.asarray(grid.depths, dtype=np.float64)


def _nearest_endpoint_gap(rays: Rays, i: Ints, j: Ints, t: Floats) -> Floats:
    """Depth distance from t to the nearest endpoint of ray (i, j) (inf if none / off frame)."""
    on = (i >= 0) & (i < rays.nu) & (j >= 0) & (j < rays.nw)
    r = np.where(on, j * rays.nu + i, 0)
    k = np.searchsorted(rays.keys, _key(rays, r, t), side="left")
    first, last = rays.offsets[r], rays.offsets[r + 1]
    gap = np.full(len(t), np.inf)
    below = k - 1
    has = on & (below >= first) & (below < last)
    gap[has] = t[has] - rays.depths[below[has]]
    has = on & (k >= first) & (k < last)
    gap[has] = np.minimum(gap[has], rays.depths[k[has]] - t[has])
    return gap


def local(frame: dexmorph.Frame, p: Floats) -> tuple[Floats, Floats, Floats]:
    """Frame coordinates of points (n, 3): (x, y) in cells and the depth t.

    Ray (i, j) is at (x, y) = (i + 0.5, j + 0.5).
    """
    q = p - np.asarray(frame.origin)
    d = frame.delta
    return q @ np.asarray(frame.u) / d, q @ np.asarray(frame.w) / d, q @ np.asarray(frame.direction)


def distance_to(
    rays: Rays,
    x: Floats,
    y: Floats,
    t: Floats,
    *,
    to_solid: npt.NDArray[np.bool_],
    reach: int,
) -> Floats:
    """The exact Euclidean distance from points to P (where `to_solid`) or to its complement.

    Points are in frame coordinates (see `local`). Distances of `reach * delta` or more come
    out as `reach * delta`.

    P is a union of boxes (column x interval) and so is its complement (column x gap, with
    the unbounded ends and the columns off the frame), so the distance to either is the least
    over the columns of sqrt(lateral^2 + vertical^2): lateral, from the point to the closed
    cell of the column; vertical, from t to that column's part of the set (0 when t is in it,
    else the depth gap to the nearest endpoint of the column).
    """
    d = rays.delta
    ci, cj = np.floor(x).astype(np.int64), np.floor(y).astype(np.int64)
    best = np.full(len(t), reach * d)
    for di in range(-reach, reach + 1):
        for dj in range(-reach, reach + 1):
            ii, jj = ci + di, cj + dj
            lx = np.maximum(np.maximum(ii - x, x - (ii + 1)), 0.0)
            ly = np.maximum(np.maximum(jj - y, y - (jj + 1)), 0.0)
            lateral = d * np.hypot(lx, ly)
            near = lateral < best
            if not near.any():
                continue
            ii, jj, tt = ii[near], jj[near], t[near]
            met = inside(rays, ii, jj, tt) == to_solid[near]
            vertical = np.where(met, 0.0, _nearest_endpoint_gap(rays, ii, jj, tt))
            best[near] = np.minimum(best[near], np.hypot(lateral[near], vertical))
    return best


def distance_to_boundary(
    rays: Rays, x: Floats, y: Floats, t: Floats, *, reach: int = 1, far: int = 6
) -> Floats:
    """The exact distance from points in frame coordinates to the boundary of P.

    To P for points outside it, to its complement for points inside; first looking `reach`
    columns around, then `far` columns for the points not settled (capped at `far * delta`).
    """
    i, j = np.floor(x).astype(np.int64), np.floor(y).astype(np.int64)
    outside = ~inside(rays, i, j, t)
    out = distance_to(rays, x, y, t, to_solid=outside, reach=reach)
    again = out >= reach * rays.delta
    if again.any():
        out[again] = distance_to(
            rays, x[again], y[again], t[again], to_solid=outside[again], reach=far
        )
    return out


def volume(grid: dexmorph.DexelGrid) -> float:
    """The volume of P, from the arrays."""
    depths = np.asarray(grid.depths, dtype=np.float64)
    return float((depths[1::2] - depths[0::2]).sum() * grid.frame.delta**2)


def column_step(a: float, b: float) -> tuple[int, int] | None:
    """The column step along which the lateral part (a, b) of a generator points.

    Coprime integers (p, q) of magnitude at most 2; None when there is none (the generator is
    resampled).
    """
    for p in range(-2, 3):
        for q in range(-2, 3):
            if (p, q) == (0, 0) or np.gcd(p, q) != 1:
                continue
            if abs(a * q - b * p) <= 1e-9 * np.hypot(a, b) * np.hypot(p, q) and a * p + b * q > 0:
                return p, q
    return None


def lattice_errors(report: dexmorph.OffsetReport, frame: dexmorph.Frame) -> tuple[float, float]:
    """What the lattice path of an offset adds to its error, from its report: (lateral, depth).

    On the output lattice refined by the report's `oversample`, a lattice step moves whole
    columns: its lateral length is rounded to whole steps (the
    report's `rounding`, a length in spacings: up to half a step, a step of (p, q) columns
    being delta |(p, q)| long), which moves the zonotope's support by at most that much; a
    step with a vertical part `pv` per step sweeps each shifted copy over
    [(k - 1/2) pv, (k + 1/2) pv] in depth, at most |pv| / 2 away from the segment. Summed over
    the steps of the chain.
    """
    u, w, v = (np.asarray(x) for x in (frame.u, frame.w, frame.direction))
    # The lattice steps ran on the output lattice refined `oversample` times.
    d = frame.delta / report["oversample"]
    lateral = depth = 0.0
    for step in report["chain"]:
        if step["method"] != "lattice":
            continue
        g = np.asarray(step["generator"])
        a, b = float(g @ u), float(g @ w)
        lateral += step["rounding"] * d
        pq = column_step(a, b)
        assert pq is not None, f"a lattice step along {g} has no column step"
        reach = np.hypot(a, b) / (d * np.hypot(*pq))
        if round(reach) > 0:
            depth += abs(float(g @ v)) / reach / 2
    return lateral, depth
