"""dexmorph.offset: the API, and exact results on analytic and real solids.

- A lattice box grown and shrunk by a cube of whole steps is exactly a box (array equality).
- Points well clear of a dilated sphere's boundary are inside it exactly when an exact convex
  test (separating axes, cross-checked by linear programming) says the zonotope placed at the
  point meets the sphere mesh.
- On fandisk: erosion is the complement of the dilation of the complement, ray by ray; the
  closing contains the solid, the solid contains the opening; opening is idempotent.
"""

from __future__ import annotations

import _thread
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import cast

import numpy as np
import numpy.typing as npt
import pytest
import trimesh
from scipy.optimize import linprog

import dexmorph
from dexmorph import DexelGrid, Mesh, Zonotope

import dexels
import shapes

FAMILIES: list[dexmorph.ShapeName] = [
    "cube",
    "rhombic-dodecahedron",
    "truncated-octahedron",
    "truncated-cuboctahedron",
]


def same_arrays(a: DexelGrid, b: DexelGrid) -> bool:
    """Identical frames, offsets and depths (the domains may differ)."""
    return (
        a.frame == b.frame
        and np.array_equal(a.offsets, b.offsets)
        and np.array_equal(a.depths, b.depths)
    )


# -- API ----------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def sphere(models: Path) -> Mesh:
    """unit_sphere.STL: 1280 triangles inscribed in the unit sphere at the origin."""
    return dexmorph.load_mesh(models / "cad" / "unit_sphere.STL")


def test_report_describes_the_chain(sphere: Mesh) -> None:
    """The report lists operations, zonotopes, every segment step and the phases' seconds."""
    grid, report = dexmorph.offset(
        sphere,
        [("dilate", 0.2), ("erode", 0.1)],
        0.05,
        shape="truncated-octahedron",
        method="dexel",
        report=True,
    )
    assert isinstance(grid, DexelGrid)
    assert report["shape"] == "truncated-octahedron"
    assert report["fit"] == "best"
    assert [o["op"] for o in report["operations"]] == ["dilate", "erode"]
    z = Zonotope.truncated_octahedron(0.2)
    np.testing.assert_array_equal(report["operations"][0]["generators"], z.generators)
    assert report["operations"][0]["hausdorff_to_ball"] == pytest.approx(z.hausdorff_to_ball(0.2))
    assert [s["op"] for s in report["chain"]] == ["dilate"] * 6 + ["erode"] * 6
    assert {s["method"] for s in report["chain"]} == {"lattice"}
    # A length rounds by at most half a step: a diagonal step is sqrt(2) spacings long.
    assert all(0 <= s["rounding"] <= 0.5 * np.sqrt(2) for s in report["chain"])
    assert report["resamplings"] == 0
    assert report["unbalanced_rays"] == 0
    assert set(report["seconds"]) == {"surface", "dexelize", "resample", "morphology", "total"}
    assert grid.frame.delta == 0.05
    assert grid.frame.direction == (0.0, 0.0, 1.0)
    # The ball of tolerance r / 10 is made of lattice directions: no resampling.
    _, report = dexmorph.offset(sphere, [("open", 0.2)], 0.05, method="dexel", report=True)
    assert report["shape"] == "ball"
    assert len(report["operations"][0]["generators"]) == 9
    assert {s["method"] for s in report["chain"]} == {"lattice", "along-rays"}
    assert report["resamplings"] == 0
    # A tool with a generator off the lattice ((1, 3, 0) is no column step) is resampled.
    _, report = dexmorph.offset(sphere, [("open", 0.2)], 0.05, shape=oblique_tool,
                                method="dexel", report=True)
    assert "resampled" in {s["method"] for s in report["chain"]}
    assert report["resamplings"] > 0
    _, no_shortcut = dexmorph.offset(
        sphere, [("dilate", 0.2)], 0.05, shape="cube", lattice_shortcut=False, method="dexel",
        report=True
    )
    assert "lattice" not in {s["method"] for s in no_shortcut["chain"]}


def test_shapes_given_every_way_agree(sphere: Mesh) -> None:
    """A name, a Zonotope at radius 1, a factory and generators give one result."""
    ops: list[tuple[dexmorph.OperationName, float]] = [("dilate", 0.15)]
    by_name = dexmorph.offset(sphere, ops, 0.05, shape="cube")
    unit = Zonotope.cube(1.0)
    assert dexmorph.offset(sphere, ops, 0.05, shape=unit) == by_name
    assert dexmorph.offset(sphere, ops, 0.05, shape=unit.generators) == by_name
    assert dexmorph.offset(sphere, ops, 0.05, shape=Zonotope.cube) == by_name
    _, report = dexmorph.offset(sphere, ops, 0.05, shape=Zonotope.cube, report=True)
    assert report["shape"] == "factory"
    # A ball tolerance changes the zonotope of the ball only.
    _, fine = dexmorph.offset(sphere, ops, 0.05, tolerance=0.01, report=True)
    _, coarse = dexmorph.offset(sphere, ops, 0.05, report=True)
    assert len(fine["operations"][0]["generators"]) > len(coarse["operations"][0]["generators"])
    assert fine["operations"][0]["hausdorff_to_ball"] <= 0.01


def ball_dilation_violations(
    grid: DexelGrid, sphere: Mesh, r: float, tolerance: float
) -> list[str]:
    """Where a dilation's endpoints are not where M (+) Z's surface can be.

    The dilation of the inscribed unit sphere M by a ball approximation Z of radius `r` within
    `tolerance`: M lies between the balls of radius rho (its smallest facet distance) and 1,
    and Z between those of radius r - tolerance and r + tolerance, so the surface of M (+) Z
    lies between the spheres of radius rho + r - tolerance and 1 + r + tolerance; the
    endpoints are on it, up to float32 rounding.
    """
    v, f = np.asarray(sphere.vertices), np.asarray(sphere.faces)
    normals = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
    normals /= np.linalg.norm(normals, axis=1)[:, None]
    rho = float(np.abs(np.einsum("ij,ij->i", normals, v[f[:, 0]])).min())
    i, j, t = dexels.endpoints(grid)
    radius = np.linalg.norm(dexels.points(grid.frame, i, j, t), axis=1)
    lo, hi = rho + r - tolerance - 1e-5, 1 + r + tolerance + 1e-5
    out = []
    if len(radius) == 0:
        return ["no endpoints"]
    if radius.min() < lo:
        out.append(f"an endpoint at radius {radius.min():.4f} < {lo:.4f}")
    if radius.max() > hi:
        out.append(f"an endpoint at radius {radius.max():.4f} > {hi:.4f}")
    return out


def test_fine_ball_dilation_is_between_its_bounding_spheres(sphere: Mesh) -> None:
    """A ball within 0.005 of r = 0.15 dilates the sphere to where M (+) Z can be.

    The check rejects the input, the radius 20 % off either way and the erosion.
    """
    r, tolerance = 0.15, 0.005
    grid, report = dexmorph.offset(sphere, [("dilate", r)], 0.05, tolerance=tolerance,
                                   report=True)
    assert report["runs"][0]["method"] == "mesh"
    assert not ball_dilation_violations(grid, sphere, r, tolerance)
    for wrong in (
        sphere.dexelize_in(grid.frame),
        dexmorph.offset(sphere, [("dilate", 0.8 * r)], 0.05, tolerance=tolerance),
        dexmorph.offset(sphere, [("dilate", 1.2 * r)], 0.05, tolerance=tolerance),
        dexmorph.offset(sphere, [("erode", r)], 0.05, tolerance=tolerance),
    ):
        assert ball_dilation_violations(wrong, sphere, r, tolerance)


def test_fits_nest(sphere: Mesh) -> None:
    """Z inside the ball within the best fit within the one around it: dilations nest."""
    volumes = [
        dexels.volume(dexmorph.offset(sphere, [("dilate", 0.3)], 0.04, shape="cube", fit=fit))
        for fit in ("inside", "best", "outside")
    ]
    assert volumes[0] < volumes[1] < volumes[2]


def test_identity_and_errors(sphere: Mesh) -> None:
    """Radius 0 and no operation give the dexelization; bad arguments raise."""
    grid = dexmorph.offset(sphere, [("dilate", 0.0)], 0.05)
    assert same_arrays(grid, sphere.dexelize_in(grid.frame))
    assert dexmorph.offset(sphere, [], 0.05) == grid
    bad: list[tuple[object, type[Exception], str]] = [
        ([("grow", 0.1)], dexmorph.DexmorphError, "operation"),
        ([("dilate", -0.1)], dexmorph.DexmorphError, "radius"),
        ([("dilate", float("nan"))], dexmorph.DexmorphError, "radius"),
    ]
    for ops, error, match in bad:
        with pytest.raises(error, match=match):
            dexmorph.offset(sphere, ops, 0.05)  # type: ignore[call-overload]
    with pytest.raises(dexmorph.DexmorphError, match="unknown shape"):
        dexmorph.offset(sphere, [("dilate", 0.1)], 0.05, shape="sphere")  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="Zonotope"):
        dexmorph.offset(sphere, [("dilate", 0.1)], 0.05, shape=lambda r: r)  # type: ignore[arg-type,return-value]
    with pytest.raises(TypeError, match="a Mesh, a DexelGrid, an Implicit, a Voxels or a scene"):
        dexmorph.offset("sphere.stl", [("dilate", 0.1)], 0.05)  # type: ignore[call-overload]
    with pytest.raises(dexmorph.DexmorphError, match="tolerance"):
        dexmorph.offset(sphere, [("dilate", 0.1)], 0.05, tolerance=0.0)
    with pytest.raises(dexmorph.DexmorphError, match="oversample"):
        dexmorph.offset(sphere, [("dilate", 0.1)], 0.05, oversample=0.5)
    with pytest.raises(dexmorph.DexmorphError, match="resolution"):
        dexmorph.offset(sphere, [("dilate", 0.1)], -1.0)
    with pytest.raises(dexmorph.DexmorphError, match="fit"):
        dexmorph.offset(sphere, [("dilate", 0.1)], 0.05, fit="tight")  # type: ignore[call-overload]
    with pytest.raises(dexmorph.DexmorphError):
        dexmorph.offset(sphere, [("dilate", 0.1)], 0.05, shape=[[0.0, 0.0, 0.0]])


def test_unbalanced_input_raises_or_is_counted() -> None:
    """An open mesh fails unless allow_unbalanced, which counts the dropped rays."""
    vertices, faces = shapes.box((0, 0, 0), (1, 1, 1))
    open_box = Mesh(vertices, faces[2:], inside="strict")  # no bottom: rays along z end unbalanced
    with pytest.raises(dexmorph.DexmorphError, match="unbalanced"):
        dexmorph.offset(open_box, [("dilate", 0.1)], 0.1, shape="cube")
    grid, report = dexmorph.offset(
        open_box, [("dilate", 0.1)], 0.1, shape="cube", allow_unbalanced=True, report=True
    )
    assert report["unbalanced_rays"] > 0
    assert grid.unbalanced_rays == report["unbalanced_rays"]


def test_offset_releases_the_gil_and_stops_on_ctrl_c(models: Path) -> None:
    """Ctrl-C stops an offset well before it would finish."""
    cow = dexmorph.load_mesh(models / "organic" / "cow.obj")
    ops: list[tuple[dexmorph.OperationName, float]] = [("close", 0.3)]

    def run() -> None:
        # On the output lattice itself: a refined one would make each call minutes long.
        dexmorph.offset(cow, ops, 0.01, shape="ball", tolerance=0.03, oversample=1)

    start = time.perf_counter()
    run()
    full = time.perf_counter() - start
    assert full > 0.3, "the work is too short to tell"
    ticks: list[float] = []
    worker = threading.Thread(target=run)
    worker.start()
    while worker.is_alive():
        ticks.append(time.perf_counter())
        time.sleep(0.001)
    worker.join()
    assert np.diff(ticks).max() < 0.25 * full, "the calling thread stalled: GIL held"
    timer = threading.Timer(0.05, _thread.interrupt_main)
    start = time.perf_counter()
    timer.start()
    with pytest.raises(KeyboardInterrupt):
        run()
    stopped = time.perf_counter() - start
    timer.join()
    assert stopped < 0.6 * full, f"took {stopped:.3f} s to stop a {full:.3f} s call"


# -- 1. the exact box ----------------------------------------------------------------------


@pytest.mark.parametrize("lattice_shortcut", [True, False], ids=["lattice", "resampled"])
@pytest.mark.parametrize("direction", ["z", "x", "y"])
def test_lattice_box_offsets_are_exact_boxes(
    direction: dexmorph.Direction, lattice_shortcut: bool
) -> None:
    """A lattice box offset by a cube of whole steps is exactly the grown or shrunk box.

    The box has its faces on lattice planes; the cube is given as axis generators of 2 whole
    steps. The result has the same arrays as dexelizing the expected box in the result's
    frame, and its volume exactly. Opening and closing leave the box unchanged.
    """
    delta, r = 0.125, 0.25
    lo, hi = np.array([0.0, 0.0, 0.0]), np.array([2.0, 1.5, 1.0])
    box = Mesh(*shapes.box(tuple(lo), tuple(hi)))
    cases: list[tuple[dexmorph.OperationName, npt.NDArray[np.float64], npt.NDArray[np.float64]]]
    cases = [
        ("dilate", lo - r, hi + r),
        ("erode", lo + r, hi - r),
        ("open", lo, hi),
        ("close", lo, hi),
    ]
    for op, a, b in cases:
        grid, report = dexmorph.offset(
            box,
            [(op, r)],
            delta,
            shape=np.eye(3),
            method="dexel",
            direction=direction,
            lattice_shortcut=lattice_shortcut,
            report=True,
        )
        expected = Mesh(*shapes.box(tuple(a), tuple(b))).dexelize_in(grid.frame)
        assert expected.clipped_triangles == 0
        assert same_arrays(grid, expected), (op, report["chain"])
        assert grid.stats()["volume"] == float(np.prod(b - a)), op
        assert (report["resamplings"] == 0) == lattice_shortcut


# -- 2. the analytic sphere ----------------------------------------------------------------


class ConvexSum:
    """Exact membership in conv(V) (+) Z for a zonotope Z with generators g.

    p is in conv(V) (+) Z iff p + Z (= p - Z, Z being symmetric) meets conv(V): two convex
    polytopes are disjoint iff some axis separates them, among the face normals of both and
    the cross products of an edge direction of each (Z's edges are its generators). On an axis
    n, conv(V) projects to [min V.n, max V.n] and p + Z to p.n +- sum |g.n|.
    """

    def __init__(self, hull: trimesh.Trimesh, zonotope: Zonotope) -> None:
        """Precomputes the axes and the projections of both polytopes on them."""
        g = np.asarray(zonotope.generators)
        zm = zonotope.mesh()
        z_normals = trimesh.Trimesh(np.array(zm.vertices), np.array(zm.faces)).face_normals
        edges = hull.vertices[hull.edges_unique[:, 1]] - hull.vertices[hull.edges_unique[:, 0]]
        crosses = np.cross(edges[:, None, :], g[None, :, :]).reshape(-1, 3)
        crosses = crosses[np.linalg.norm(crosses, axis=1) > 1e-12]
        self.axes = np.concatenate([hull.face_normals, z_normals, crosses])
        projected = hull.vertices @ self.axes.T
        self.lo, self.hi = projected.min(axis=0), projected.max(axis=0)
        self.h = np.abs(g @ self.axes.T).sum(axis=0)
        self.hull, self.g = hull, g

    def contains(self, p: npt.NDArray[np.float64]) -> npt.NDArray[np.bool_]:
        """Membership of each point (n, 3)."""
        out = np.empty(len(p), dtype=bool)
        for s in range(0, len(p), 256):
            pn = p[s : s + 256] @ self.axes.T
            out[s : s + 256] = np.all((pn - self.h <= self.hi) & (pn + self.h >= self.lo), axis=1)
        return out

    def contains_lp(self, p: npt.NDArray[np.float64]) -> bool:
        """The same by linear programming: sum l_i v_i + sum m_j g_j = p, l convex, |m| <= 1."""
        v, g = self.hull.vertices, self.g
        a_eq = np.vstack([np.hstack([v.T, g.T]), np.r_[np.ones(len(v)), np.zeros(len(g))]])
        bounds = [(0, None)] * len(v) + [(-1, 1)] * len(g)
        res = linprog(
            np.zeros(len(v) + len(g)), A_eq=a_eq, b_eq=np.r_[p, 1.0], bounds=bounds, method="highs"
        )
        assert res.status in (0, 2), res.message
        return bool(res.status == 0)


def near_whole_steps(family: dexmorph.ShapeName, r: float) -> float:
    """The delta in [0.018, 0.022] closest to whole steps for the family at radius r.

    That is, the one with the least total rounding of the lateral generator lengths.
    """
    g = np.asarray(getattr(Zonotope, family.replace("-", "_"))(r).generators)
    lateral = np.abs(g[:, :2]).max(axis=1)
    lateral = lateral[lateral > 0]
    candidates = np.arange(0.018, 0.022, 1e-5)
    rounding = [np.abs(lateral / d - np.round(lateral / d)).sum() for d in candidates]
    return float(candidates[int(np.argmin(rounding))])


@pytest.mark.parametrize("delta_choice", ["0.02", "whole-steps"])
@pytest.mark.parametrize("family", FAMILIES)
def test_dilated_sphere_matches_exact_membership(
    sphere: Mesh, family: dexmorph.ShapeName, delta_choice: str, measured: dict[str, str]
) -> None:
    """Points clear of a dilated sphere's boundary are inside exactly when they should be.

    unit_sphere.STL (+) Z at r = 0.5, delta about 0.02: points at least 2 delta from the
    result's boundary are inside it exactly when the exact convex test says so.

    "At least 2 delta from the boundary" is measured on the result's dexel volume P (boxes
    cell x interval) in 3D: the point sits on a ray centre, and every ray whose cell comes
    within the margin of it has one membership all over [t - margin, t + margin] (so the
    point's distance to the boundary of P is at least the margin in every direction).
    Measuring only along the ray is not enough: near the silhouette, where the surface is
    nearly parallel to the rays, a point far from the endpoints of its own ray can be a
    fraction of delta from the surface laterally (measured when this test was written: 8 to
    3400 disagreements in 20000 such points, depending on the family).

    The lattice path rounds each generator's lateral length to whole steps of the (refined)
    lattice, which moves the result by up to that rounding per generator (the `rounding` of
    the report; see `dexels.lattice_errors`): the margin is 2 delta plus that term (measured:
    up to 1.25 delta for the truncated cuboctahedron at delta = 0.02). The "whole-steps" cases
    pick the delta in [0.018, 0.022] that makes the rounding smallest. At r = 25 delta a
    radius 20 % off moves the surface by 5 delta, past any margin: the same check must reject
    it either way, the input itself and the erosion.
    Half the points are drawn 2 to 6 delta past the margin from an endpoint along its ray,
    half uniformly in the result's bbox; at least 2000 are kept, of both kinds.
    """
    r = 0.5
    delta = 0.02 if delta_choice == "0.02" else near_whole_steps(family, r)
    vertices, faces = np.array(sphere.vertices), np.array(sphere.faces)
    hull = trimesh.Trimesh(vertices, faces, process=False)
    assert hull.is_convex, "the exact test needs a convex mesh"
    grid, report = dexmorph.offset(
        sphere, [("dilate", r)], delta, shape=family, method="dexel", report=True
    )
    assert report["resamplings"] == 0
    rounding, _ = dexels.lattice_errors(report, grid.frame)
    margin = 2 * delta + rounding
    z = Zonotope.from_generators(report["operations"][0]["generators"])
    exact = ConvexSum(hull, z)
    points, disagree, inside = membership_disagreements(grid, exact, margin)
    key = f"sphere (+) {family} r={r} delta={delta:.5f}"
    measured[key] = (
        f"margin {margin / delta:.2f} delta (lattice rounding {rounding / delta:.2f} delta): "
        f"{points} points clear ({inside} inside), {disagree} disagree with the exact test"
    )
    assert points >= 2000
    assert inside >= 500
    assert points - inside >= 500
    assert disagree == 0, measured[key]
    # The same check rejects the input, the radius 20 % off either way and the erosion.
    wrong = {
        "no-op": sphere.dexelize_in(grid.frame),
        "radius*0.8": dexmorph.offset(sphere, [("dilate", 0.8 * r)], delta, shape=family,
                                      method="dexel"),
        "radius*1.2": dexmorph.offset(sphere, [("dilate", 1.2 * r)], delta, shape=family,
                                      method="dexel"),
        "erode": dexmorph.offset(sphere, [("erode", r)], delta, shape=family, method="dexel"),
    }
    for name, other in wrong.items():
        _, disagree, _ = membership_disagreements(other, exact, margin)
        measured[key] += f"; {name}: {disagree} disagree"
        assert disagree > 0, measured[key]


def membership_disagreements(
    grid: DexelGrid, exact: ConvexSum, margin: float
) -> tuple[int, int, int]:
    """Points clear of the grid's boundary by `margin` whose membership differs from the exact.

    Half the points are drawn 2 to 6 delta past the margin from an endpoint along its ray,
    half uniformly in the grid's bbox. Returns the points clear of the boundary, those that
    disagree with the exact test, and those inside the grid.
    """
    delta = grid.frame.delta
    rays = dexels.rays_of(grid)
    i0, j0, t0 = dexels.endpoints(grid)
    rng = np.random.default_rng(2015)
    n = 6000
    k = rng.integers(0, len(t0), n)
    near_t = t0[k] + rng.choice([-1.0, 1.0], n) * (margin + rng.uniform(0, 4 * delta, n))
    frame = grid.frame
    far_i = rng.integers(0, frame.nu, n)
    far_j = rng.integers(0, frame.nw, n)
    far_t = rng.uniform(t0.min() - 4 * delta, t0.max() + 4 * delta, n)
    i = np.concatenate([i0[k], far_i])
    j = np.concatenate([j0[k], far_j])
    t = np.concatenate([near_t, far_t])
    clear = dexels.clear_of_boundary(rays, i, j, t, margin)
    i, j, t = i[clear], j[clear], t[clear]
    ours = dexels.inside(rays, i, j, t)
    p = dexels.points(frame, i, j, t)
    theirs = exact.contains(p)
    # The separating-axis test against linear programming, on some points of both kinds.
    for s in np.concatenate([np.flatnonzero(theirs)[:30], np.flatnonzero(~theirs)[:30]]):
        assert exact.contains_lp(p[s]) == theirs[s], p[s]
    return len(p), int(np.count_nonzero(ours != theirs)), int(ours.sum())


def test_lattice_rounding_stays_inside_the_frame(sphere: Mesh) -> None:
    """No interval of the result lies in the frame's outermost columns."""
    grid = dexmorph.offset(
        sphere, [("dilate", 0.3)], 0.02, shape="truncated-cuboctahedron", method="dexel"
    )
    counts = np.diff(np.asarray(grid.offsets)).reshape(grid.frame.nw, grid.frame.nu)
    assert counts[0].sum() + counts[-1].sum() + counts[:, 0].sum() + counts[:, -1].sum() == 0


# -- 4. duality and order on fandisk -------------------------------------------------------


@pytest.fixture(scope="module")
def fandisk(models: Path) -> tuple[Mesh, float]:
    """fandisk.obj (4.8 x 5.2 x 2.7) and its surface area."""
    mesh = dexmorph.load_mesh(models / "organic" / "fandisk.obj")
    area = trimesh.Trimesh(np.array(mesh.vertices), np.array(mesh.faces), process=False).area
    return mesh, float(area)


def float32_tolerance(*grids: DexelGrid) -> float:
    """A few float32 ulps of the largest depth: what moving a depth between frames costs."""
    largest = max(float(np.abs(g.depths).max(initial=1.0)) for g in grids)
    return 8 * float(np.spacing(np.float32(largest)))


def longest_interval(grid: DexelGrid) -> float:
    """The longest interval of the grid (0 when empty)."""
    d = np.asarray(grid.depths, dtype=np.float64)
    return float((d[1::2] - d[0::2]).max(initial=0.0))


@pytest.mark.parametrize("shape", ["truncated-octahedron", "ball"])
def test_erosion_is_dual_to_dilation_ray_by_ray(
    fandisk: tuple[Mesh, float], shape: dexmorph.ShapeName
) -> None:
    """M (-) Z = complement((complement M) (+) Z) at delta = 0.05, r = 0.2, ray by ray.

    M is dexelized in a frame reaching 2 r + 3 delta past its bbox; its complement is taken
    within a depth domain 1 longer at each end, dilated, complemented back within the same
    (shifted into the dilation's frame) domain and resampled into the erosion's frame. The two
    then have the same interval count on every ray and endpoints equal up to float32 rounding
    of the depths between frames. With the ball (generators off the lattice) the chain runs
    through oblique resamplings both ways.
    """
    mesh, _ = fandisk
    delta, r = 0.05, 0.2
    frame = dexmorph.Frame.covering(mesh.bbox, "z", delta, 2 * r + 3 * delta)
    m = mesh.dexelize_in(frame)
    lo, hi = m.domain
    eroded = dexmorph.offset(m, [("erode", r)], delta, shape=shape, method="dexel")
    outside = m.with_domain((lo - 1, hi + 1)).complement()
    grown = dexmorph.offset(outside, [("dilate", r)], delta, shape=shape, method="dexel")
    shift = float(np.dot(np.subtract(frame.origin, grown.frame.origin), frame.direction))
    domain = (outside.domain[0] + shift, outside.domain[1] + shift)
    dual = grown.with_domain(domain).complement().resample(eroded.frame)
    assert dual.resample_method == "axis"
    np.testing.assert_array_equal(dual.offsets, eroded.offsets)
    np.testing.assert_allclose(
        dual.depths, eroded.depths, rtol=0, atol=float32_tolerance(dual, eroded)
    )
    assert dexels.volume(eroded) > 0.3 * dexels.volume(m)


def oblique_tool(r: float) -> Zonotope:
    """A zonotope of radius about `r` with a generator off the lattice.

    Its generator along (1, 3, 0) is no column step of the lattice: the dexel path resamples.
    """
    return Zonotope.from_generators([[0.3 * r, 0.9 * r, 0.0], [0.0, 0.0, r]])


@pytest.mark.parametrize("shape", ["truncated-octahedron", "ball", "oblique"])
def test_closing_and_opening_bracket_the_solid(
    fandisk: tuple[Mesh, float], shape: str, measured: dict[str, str]
) -> None:
    """Opening inside M inside closing; opening idempotent.

    With a lattice family or the ball (lattice directions; no resampling: exact discrete
    dilation and erosion by one structuring set, an adjunction), M - closing and opening - M
    hold only float32 slivers of the depths, and so does open(open(M)) against open(M). With
    the oblique tool the chain resamples: the opening is held inside M and the closing around
    it all the same, and open(open(M)) against open(M) (resampled into its frame) is within
    the paper's bound, a symmetric difference of at most 1.44 delta times the area of M per
    resampling.
    """
    mesh, area = fandisk
    delta, r = 0.05, 0.2
    tool: dexmorph.ShapeName | Callable[[float], Zonotope] = (
        oblique_tool if shape == "oblique" else cast(dexmorph.ShapeName, shape)
    )
    closed, close_report = dexmorph.offset(
        mesh, [("close", r)], delta, shape=tool, method="dexel", report=True
    )
    opened, open_report = dexmorph.offset(
        mesh, [("open", r)], delta, shape=tool, method="dexel", report=True
    )
    m_closed, m_opened = mesh.dexelize_in(closed.frame), mesh.dexelize_in(opened.frame)
    outside_closing = m_closed - closed
    outside_m = opened - m_opened
    # Opening twice in one sequence runs both on the same (refined) lattice.
    twice, twice_report = dexmorph.offset(
        mesh, [("open", r), ("open", r)], delta, shape=tool, method="dexel", report=True
    )
    twice = twice.resample(opened.frame)
    assert twice.clipped_intervals == 0
    sym = dexels.volume((twice - opened) | (opened - twice))
    measured[f"fandisk {shape} r={r} delta={delta}"] = (
        f"vol(M - close) {dexels.volume(outside_closing):.3g}, "
        f"vol(open - M) {dexels.volume(outside_m):.3g}, "
        f"vol(open(open) ^ open) {sym:.3g} (bound 1.44 delta area = {1.44 * delta * area:.3g}), "
        f"resamplings close {close_report['resamplings']} open {open_report['resamplings']}"
    )
    sliver = float32_tolerance(closed, opened, m_closed)
    assert longest_interval(outside_closing) <= sliver
    assert longest_interval(outside_m) <= sliver
    if shape == "oblique":
        assert close_report["resamplings"] > 0
        extra = twice_report["resamplings"] - open_report["resamplings"]
        assert sym <= 1.44 * delta * area * extra
        return
    assert close_report["resamplings"] == open_report["resamplings"] == 0
    # Each step of the chain rounds a moved depth to float32 up to twice.
    moved = sliver / 8 * 2 * len(twice_report["chain"])
    assert longest_interval(twice - opened) <= moved
    assert longest_interval(opened - twice) <= moved
