"""Dexel grids: arrays and their views, validation, morphology and set operations.

Random grids live on a small frame with endpoints on a lattice of quarter units (exact in
float32), so that the references below compute exactly what the core should.
"""

from __future__ import annotations

import gc
from collections.abc import Callable

import numpy as np
import numpy.typing as npt
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dexmorph import DexelGrid, DexmorphError, Frame, Mesh

import shapes

FRAME = Frame.covering([[0, 0, 0], [3, 2, 1]], "z", 1.0)
DOMAIN = (0.0, 20.0)
STEP = 0.25

Rays = list[npt.NDArray[np.float64]]
Mask = npt.NDArray[np.bool_]
Truth = Callable[[Mask, Mask], Mask]


@st.composite
def ray_lists(draw: st.DrawFn) -> Rays:
    """Per ray of FRAME, sorted distinct endpoints on the quarter lattice of DOMAIN."""
    rays = []
    for _ in range(FRAME.rays):
        ticks = draw(st.lists(st.integers(0, 80), max_size=10, unique=True))
        ticks = sorted(ticks)[: len(ticks) // 2 * 2]
        rays.append(np.array(ticks, dtype=np.float64) * STEP)
    return rays


def grid_of(rays: Rays, domain: tuple[float, float] = DOMAIN) -> DexelGrid:
    """The grid holding `rays` on FRAME."""
    counts = [len(r) for r in rays]
    offsets = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
    depths = np.concatenate([np.zeros(0), *rays])
    return DexelGrid.from_arrays(FRAME, domain, offsets, depths)


def rays_of(grid: DexelGrid) -> Rays:
    """The endpoints of every ray, as float64."""
    return [grid.ray(r).astype(np.float64) for r in range(grid.frame.rays)]


def members(ray: npt.NDArray[np.float64], x: npt.NDArray[np.float64]) -> npt.NDArray[np.bool_]:
    """Whether each probe in `x` lies in one of the closed intervals of `ray`."""
    a, b = ray[0::2], ray[1::2]
    inside = (a[None, :] <= x[:, None]) & (x[:, None] <= b[None, :])
    return np.asarray(inside.any(axis=1), dtype=np.bool_)


def minkowski_sum(ray: npt.NDArray[np.float64], d: float) -> npt.NDArray[np.float64]:
    """The intervals of `ray` grown by d at both ends, those that meet or touch merged."""
    if len(ray) == 0:
        return ray
    a, b = ray[0::2] - d, ray[1::2] + d
    gap = a[1:] > b[:-1]
    starts = np.concatenate([a[:1], a[1:][gap]])
    ends = np.concatenate([b[:-1][gap], b[-1:]])
    return np.stack([starts, ends], axis=1).ravel()


def minkowski_difference(ray: npt.NDArray[np.float64], d: float) -> npt.NDArray[np.float64]:
    """The intervals of `ray` shrunk by d at both ends, those of no positive length dropped."""
    a, b = ray[0::2] + d, ray[1::2] - d
    keep = a < b
    return np.stack([a[keep], b[keep]], axis=1).ravel()


#: Probes at every eighth of a unit strictly between lattice points, over and past DOMAIN.
PROBES = np.arange(-40, 200, dtype=np.float64) * STEP + STEP / 2


def assert_valid(grid: DexelGrid) -> None:
    """The grid's arrays pass the core's checks again."""
    DexelGrid.from_arrays(grid.frame, grid.domain, grid.offsets, grid.depths)


@settings(max_examples=200, deadline=None)
@given(ray_lists(), st.integers(0, 12))
def test_dilation_is_the_minkowski_sum(rays: Rays, k: int) -> None:
    """dilate_along equals the 1D Minkowski sum of every ray's intervals."""
    d = k * STEP / 2
    result = grid_of(rays).dilate_along(d)
    assert result.domain == (DOMAIN[0] - d, DOMAIN[1] + d)
    assert_valid(result)
    for ours, ray in zip(rays_of(result), rays):
        np.testing.assert_array_equal(ours, minkowski_sum(ray, d))


@settings(max_examples=200, deadline=None)
@given(ray_lists(), st.integers(0, 12))
def test_erosion_is_the_minkowski_difference(rays: Rays, k: int) -> None:
    """erode_along equals the 1D Minkowski difference of every ray's intervals."""
    d = k * STEP / 2
    result = grid_of(rays).erode_along(d)
    assert result.domain == DOMAIN
    assert_valid(result)
    for ours, ray in zip(rays_of(result), rays):
        np.testing.assert_array_equal(ours, minkowski_difference(ray, d))


@settings(max_examples=200, deadline=None)
@given(ray_lists(), ray_lists())
def test_set_operations_match_membership(a_rays: Rays, b_rays: Rays) -> None:
    """Union, intersection and difference agree with membership at probe points."""
    a, b = grid_of(a_rays), grid_of(b_rays)
    results: dict[str, tuple[DexelGrid, DexelGrid, Truth]] = {
        "union": (a | b, a.union(b), lambda p, q: p | q),
        "intersection": (a & b, a.intersection(b), lambda p, q: p & q),
        "difference": (a - b, a.difference(b), lambda p, q: p & ~q),
    }
    for name, (by_operator, by_method, truth) in results.items():
        assert by_operator == by_method, name
        assert_valid(by_operator)
        for ours, ra, rb in zip(rays_of(by_operator), a_rays, b_rays):
            expected = truth(members(ra, PROBES), members(rb, PROBES))
            np.testing.assert_array_equal(members(ours, PROBES), expected, err_msg=name)


@settings(max_examples=200, deadline=None)
@given(ray_lists())
def test_complement(rays: Rays) -> None:
    """The complement holds the domain's points outside the grid; applied twice, nothing changes."""
    g = grid_of(rays)
    c = ~g
    assert c == g.complement()
    assert c.domain == DOMAIN
    inside = (DOMAIN[0] <= PROBES) & (DOMAIN[1] >= PROBES)
    for ours, ray in zip(rays_of(c), rays):
        np.testing.assert_array_equal(members(ours, PROBES), inside & ~members(ray, PROBES))
    assert ~~g == g
    np.testing.assert_array_equal((~~g).depths, g.depths)
    np.testing.assert_array_equal((~~g).offsets, g.offsets)


@settings(max_examples=100, deadline=None)
@given(ray_lists(), ray_lists())
def test_de_morgan(a_rays: Rays, b_rays: Rays) -> None:
    """De Morgan's laws and a - b == a & ~b hold exactly."""
    a, b = grid_of(a_rays), grid_of(b_rays)
    assert ~(a | b) == ~a & ~b
    assert ~(a & b) == ~a | ~b
    assert a - b == a & ~b


def test_grid_equality_compares_intervals() -> None:
    """Grids are equal when frame, domain and intervals are; they are unhashable."""
    rays: Rays = [np.array([1.0, 2.0])] + [np.zeros(0)] * (FRAME.rays - 1)
    assert grid_of(rays) == grid_of(rays)
    assert grid_of(rays) != grid_of([np.zeros(0)] * FRAME.rays)
    assert grid_of(rays) != grid_of(rays, (0.0, 30.0))
    assert grid_of(rays) != "grid"
    with pytest.raises(TypeError):
        hash(grid_of(rays))


def test_from_arrays_errors() -> None:
    """from_arrays reports every broken invariant with the core's message."""
    empty = np.zeros(0)
    with pytest.raises(DexmorphError, match=r"^invalid dexel grid: 2 offsets for 6 rays"):
        DexelGrid.from_arrays(FRAME, DOMAIN, [0, 0], empty)
    offsets = [0, 2, 2, 2, 2, 2, 2]
    with pytest.raises(DexmorphError, match=r"^invalid dexel grid: ray 0 has depths not strictly"):
        DexelGrid.from_arrays(FRAME, DOMAIN, offsets, [3.0, 1.0])
    with pytest.raises(DexmorphError, match=r"ray 0 has a depth that is not finite or outside"):
        DexelGrid.from_arrays(FRAME, DOMAIN, offsets, [3.0, 30.0])
    with pytest.raises(DexmorphError, match=r"ray 0 has offsets 0\.\.1"):
        DexelGrid.from_arrays(FRAME, DOMAIN, [0, 1, 2, 2, 2, 2, 2], [1.0, 2.0])
    with pytest.raises(DexmorphError, match=r"depth domain"):
        DexelGrid.from_arrays(FRAME, (1.0, 0.0), [0] * 7, empty)
    with pytest.raises(DexmorphError, match=r"offset -2 is outside the range of uint32"):
        DexelGrid.from_arrays(FRAME, DOMAIN, [0, -2, 0, 0, 0, 0, 0], empty)
    with pytest.raises(TypeError, match="offsets must be integers"):
        DexelGrid.from_arrays(FRAME, DOMAIN, np.zeros(7), empty)
    with pytest.raises(DexmorphError, match="depths must be one-dimensional"):
        DexelGrid.from_arrays(FRAME, DOMAIN, offsets, [[1.0, 2.0]])


def test_operations_need_one_frame() -> None:
    """Combining grids of different frames fails; other operands are refused."""
    a = grid_of([np.zeros(0)] * FRAME.rays)
    other = Frame.covering([[0, 0, 0], [3, 2, 1]], "z", 0.5)
    b = DexelGrid.from_arrays(other, DOMAIN, np.zeros(other.rays + 1, dtype=np.int64), [])
    with pytest.raises(DexmorphError, match=r"^the grids are in different frames; resample"):
        a | b
    with pytest.raises(TypeError):
        a | 1  # type: ignore[operator]


def test_morphology_errors() -> None:
    """Negative or NaN segment lengths raise DexmorphError."""
    g = grid_of([np.zeros(0)] * FRAME.rays)
    with pytest.raises(DexmorphError, match=r"^invalid parameter: segment half-length -1"):
        g.dilate_along(-1.0)
    with pytest.raises(DexmorphError, match=r"^invalid parameter: segment half-length NaN"):
        g.erode_along(float("nan"))


def test_ray_access() -> None:
    """ray(index) and ray(i, j) address the same rays; out-of-range rays raise IndexError."""
    rays: Rays = [np.array([float(r), r + 0.5]) for r in range(FRAME.rays)]
    g = grid_of(rays)
    nu = FRAME.nu
    for r in range(FRAME.rays):
        np.testing.assert_array_equal(g.ray(r), rays[r])
        np.testing.assert_array_equal(g.ray(r % nu, r // nu), rays[r])
    for bad in [(-1,), (FRAME.rays,), (nu, 0), (0, FRAME.nw), (-1, 0)]:
        with pytest.raises(IndexError):
            g.ray(*bad)


def test_stats_and_repr() -> None:
    """stats() has the command line's keys and values; repr summarizes the grid."""
    rays: Rays = [np.zeros(0)] * FRAME.rays
    rays[4] = np.array([1.0, 2.0, 3.0, 3.5])  # ray (1, 1)
    g = grid_of(rays)
    stats = g.stats()
    assert stats == {
        "rays": 6,
        "intervals": 2,
        "fragments": 4,
        "volume": 1.5,
        "bbox": [[1.0, 1.0, 1.0], [2.0, 2.0, 3.5]],
        "unbalanced_rays": 0,
    }
    assert grid_of([np.zeros(0)] * FRAME.rays).stats()["bbox"] is None
    assert repr(g) == "DexelGrid(rays=6 (3 x 2), intervals=2, domain=(0.0, 20.0), delta=1.0)"
    assert (g.unbalanced_rays, g.negative_winding_rays, g.clipped_triangles) == (0, 0, 0)


def test_views_are_read_only_zero_copy_and_typed() -> None:
    """The offsets and depths are read-only, typed views on the grid's memory."""
    grid = Mesh(*shapes.torus(2.0, 0.5, 48, 24)).dexelize(0.05)
    offsets, depths = grid.offsets, grid.depths
    assert offsets.dtype == np.uint32
    assert depths.dtype == np.float32
    assert offsets.shape == (grid.frame.rays + 1,)
    assert depths.shape == (int(offsets[-1]),)
    assert not offsets.flags.writeable
    assert not depths.flags.writeable
    with pytest.raises(ValueError, match="read-only"):
        depths[0] = 1.0
    with pytest.raises(ValueError, match="WRITEABLE"):
        offsets.setflags(write=True)
    # Two accesses view the same memory, owned by the grid.
    assert np.shares_memory(grid.depths, depths)
    assert np.shares_memory(grid.offsets, offsets)
    bases: list[object] = [offsets.base, depths.base, grid.ray(0).base]
    assert all(base is grid for base in bases)
    r = int(np.argmax(np.diff(offsets.astype(np.int64))))
    assert np.shares_memory(grid.ray(r), depths)


def test_views_outlive_the_name_of_their_grid() -> None:
    """Views keep their grid alive after its last name is deleted."""
    grid = Mesh(*shapes.torus(2.0, 0.5, 48, 24)).dexelize(0.05)
    expected = grid.depths.copy(), grid.offsets.copy()
    depths, offsets = grid.depths, grid.offsets
    ray = grid.ray(int(np.argmax(np.diff(offsets.astype(np.int64)))))
    ray_copy = ray.copy()
    del grid
    gc.collect()
    # Fresh allocations would reuse freed memory if the views dangled.
    _ = [np.full(len(expected[0]), -1.0, dtype=np.float32) for _ in range(8)]
    np.testing.assert_array_equal(depths, expected[0])
    np.testing.assert_array_equal(offsets, expected[1])
    np.testing.assert_array_equal(ray, ray_copy)
    assert isinstance(depths.base, DexelGrid)
