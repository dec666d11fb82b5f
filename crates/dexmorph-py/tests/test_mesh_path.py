"""The mesh path of dexmorph.offset against manifold3d's exact Minkowski sum and difference.

Every closed model of the shared `organic/` and `cad/` folders, scaled to 64 mm (largest
extent), is dilated and eroded by each zonotope family (best fit) at r = 0.2, 1 and 2 mm with
``method="auto"``, at delta = 0.1 mm: the mesh path wherever it applies (cow's folds, of
negative winding, and the erosion of box.STL's overlapping shells go to dexels: those
declines, listed in DECLINED, are expected failures here, and any other decline fails).
manifold3d computes M (+) Z and M (-) Z with the same zonotope (the hull of its vertices;
for a dilation of several outward shells, the union of each shell's sum, which is the sum of
the union; `exact`), and that exact mesh is dexelized in our result's frame.
The mesh path samples only once, at the end, so the two grids are the same sampling of the
same solid (on 2000 of its rays, embree samples the exact mesh again and must agree:
`independent`): the issue's criterion is that at least 99.99% of the rays meeting either solid
have the same interval count with every endpoint within 1e-5 of the extent (6.4e-4 mm), and
that on no ray the symmetric difference holds an interval longer than 2 delta (what is left:
rays through a vertex or edge of one surface that the other meets a rounding away).

When the two disagree beyond that, each interval of the symmetric difference longer than the
tolerance is judged by an exact test of its midpoint p, independent of both: p is in M (-) Z
when p is inside M (trimesh) and no triangle of M meets p + Z, and in M (+) Z when p is
inside M or some triangle meets p + Z (a separating-axis test of a triangle against the
zonotope: its facet normals g_i x g_j, the triangle's normal, and g_i x each edge). Rays where
the test sides with us are manifold3d's error (its Minkowski difference misses slivers of
fandisk eroded by the cube: up to 3.5 delta, at points whose whole box lies inside M); the
criterion holds on the others.

The zonotope handed to manifold3d is the family's own (`families`, built from its
definition; dexmorph's ball, checked against the ball there), and the report's generators must
be it. By default an organic model (cheburashka) and a CAD part (servo) run with every family
and the ball (tolerance r / 10) at r = 2 mm, both operations, and three small CAD models with
two families at 1 mm, their exact results stored (`exact.MESH_ORACLE`); the rest is marked
slow (``make bench-accuracy``) and computes them. A companion test feeds the same criterion
(`verdict`) the wrong answers (the input, the radius 20 % off either way, the other
operation) and requires it to reject each.
Also: the method and memory keywords, and mixed sequences against the pure dexel path.
"""

from __future__ import annotations

import itertools
import time
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any

import manifold3d
import numpy as np
import pytest
import trimesh
from conftest import MODELS

import dexmorph
from dexmorph import DexelGrid

import dexels
import exact
import families
import independent
import shapes

EXTENT = 64.0
DELTA = 0.1
FAMILIES: list[dexmorph.ShapeName] = [
    "cube",
    "rhombic-dodecahedron",
    "truncated-octahedron",
    "truncated-cuboctahedron",
]
RADII = (0.2, 1.0, 2.0)
#: Not closed (README of the models): no exact offset to compare with.
OPEN = {"featuretype.3MF"}
#: The cases the mesh path declines by design, with a word of the reason it gives: cow's
#: folds wind negatively, and box.STL's shells overlap, which only a dilation takes on the
#: mesh. Any other decline fails.
DECLINED = {
    ("organic", "cow.obj", "dilate"): "inside-out",
    ("organic", "cow.obj", "erode"): "inside-out",
    ("cad", "box.STL", "erode"): "overlapping shells",
}


def model_files(models: Path) -> list[tuple[str, str]]:
    """(folder, name) of every closed model."""
    out = []
    for folder in ("organic", "cad"):
        for p in sorted((models / folder).iterdir()):
            if p.is_file() and p.name != "README.md" and p.name not in OPEN:
                out.append((folder, p.name))
    return out


@dataclass
class Scaled:
    """A model scaled to EXTENT: ours (and its arrays), manifold3d's whole and its shells."""

    mesh: dexmorph.Mesh
    arrays: tuple[np.ndarray, np.ndarray]
    manifold: manifold3d.Manifold | None
    shells: list[manifold3d.Manifold]
    #: Why manifold3d cannot take the model, if it cannot.
    refused: str | None


def to_manifold(vertices: np.ndarray, faces: np.ndarray) -> manifold3d.Manifold:
    """A manifold3d solid from arrays."""
    return manifold3d.Manifold(
        manifold3d.Mesh64(vert_properties=vertices, tri_verts=faces.astype(np.uint64))
    )


@lru_cache(maxsize=1)
def scaled(models: Path, folder: str, name: str) -> Scaled:
    """The model scaled about the origin so that its largest extent is EXTENT.

    manifold3d needs a mesh closed by its indices: when ours (welded by exact position) is
    not, trimesh's tolerant vertex merge is tried. Its shells are kept apart when all face
    outward: manifold3d's Minkowski sum of overlapping shells taken as one solid is not the
    union of theirs (box.STL: 0.03% of the rays off by up to 3 delta), and dilation
    distributes over the union.
    """
    src = dexmorph.load_mesh(models / folder / name)
    vertices = np.array(src.vertices)
    vertices *= EXTENT / np.ptp(vertices, axis=0).max()
    faces = np.array(src.faces, dtype=np.int64)
    ours = dexmorph.Mesh(vertices, faces)
    manifold = to_manifold(vertices, faces)
    tri = trimesh.Trimesh(vertices, faces, process=False)
    if manifold.status() != manifold3d.Error.NoError:
        tri = trimesh.Trimesh(vertices, faces, process=True)
        manifold = to_manifold(np.asarray(tri.vertices), np.asarray(tri.faces))
    if manifold.status() != manifold3d.Error.NoError:
        return Scaled(ours, (vertices, faces), None, [],
                      f"manifold3d refuses it: {manifold.status()}")
    parts = tri.split(only_watertight=False)
    shells = [to_manifold(np.asarray(p.vertices), np.asarray(p.faces)) for p in parts]
    if len(shells) < 2 or any(sh.volume() <= 0 for sh in shells):
        shells = [manifold]
    return Scaled(ours, (vertices, faces), manifold, shells, None)


def exact_offset(
    model: Scaled, case: Case, frame: dexmorph.Frame
) -> tuple[DexelGrid, float]:
    """manifold3d's exact result of `case` dexelized in `frame`, and its seconds.

    The stored fixture for a case of `exact.MESH_ORACLE`; else from the cache or computed.
    """
    assert model.manifold is not None
    fixture = exact.fixture_name(*case.key()) if case.key() in exact.MESH_ORACLE else None
    found = exact.exact(model.shells, model.manifold, model.arrays, case.op,
                        families.tool(case.family, case.radius), fixture=fixture)
    vertices, faces, seconds = found.vertices, found.faces, found.seconds
    if len(faces) == 0:
        # The erosion removed everything (thin parts eroded by more than half their
        # thickness): the empty grid.
        offsets = np.zeros(frame.rays + 1, dtype=np.uint32)
        empty = DexelGrid.from_arrays(frame, (0.0, 0.0), offsets, np.zeros(0, dtype=np.float32))
        return empty, seconds
    grid = dexmorph.Mesh(vertices, faces).dexelize_in(frame)
    # The oracle's sampling, by an independent ray caster on a sample of the rays.
    again = independent.compare(vertices, faces, grid, 2000)
    assert again.same >= 0.999, f"embree samples the exact mesh otherwise: {again}"
    assert again.worst <= 1e-5 * EXTENT, f"embree samples the exact mesh otherwise: {again}"
    return grid, seconds


@dataclass
class Agreement:
    """How two grids of one frame agree, ray by ray."""

    #: Rays meeting either solid.
    rays: int
    #: Fraction of those with the same interval count and endpoints within the tolerance.
    same: float
    #: The longest interval of the symmetric difference, on any ray.
    worst: float


def agreement(a: DexelGrid, b: DexelGrid, tolerance: float) -> Agreement:
    """Compares two grids of one frame (module docstring)."""
    ca, cb = np.diff(np.asarray(a.offsets)), np.diff(np.asarray(b.offsets))
    met = (ca > 0) | (cb > 0)
    same = ca == cb
    da = np.asarray(a.depths, dtype=np.float64)
    db = np.asarray(b.depths, dtype=np.float64)
    # Rays of equal counts own equal slices in both depth arrays once the others are removed.
    keep_a = np.repeat(same, ca)
    keep_b = np.repeat(same, cb)
    off = np.abs(da[keep_a] - db[keep_b]) > tolerance
    ray_of = np.repeat(np.nonzero(same)[0], ca[same])
    bad = np.zeros(len(ca), dtype=bool)
    bad[ray_of[off]] = True
    agree = same & ~bad & met
    xor = [(a - b).depths, (b - a).depths]
    worst = max((float(np.max(np.diff(d)[::2])) if len(d) else 0.0) for d in xor)
    n = int(met.sum())
    # Two empty solids (a thin part eroded away) agree on every ray.
    return Agreement(rays=n, same=float(agree.sum()) / n if n else 1.0, worst=worst)


def cases() -> list[Any]:
    """Every closed model x family x radius x operation, and the ball's stored cases.

    Slow unless stored (`exact.MESH_ORACLE`).
    """
    out: list[Any] = []
    if not MODELS.is_dir():
        return out
    every = [Case(folder, name, family, r, op) for folder, name in model_files(MODELS)
             for family, r, op in itertools.product(FAMILIES, RADII, exact.OPS)]
    every += [Case(folder, name, tool, radius, op)  # type: ignore[arg-type]
              for folder, name, tool, op, radius in exact.MESH_ORACLE if tool == "ball"]
    for case in every:
        marks = () if case.key() in exact.MESH_ORACLE else (pytest.mark.slow,)
        out.append(pytest.param(case, marks=marks,
                                id=f"{case.name}-{case.family}-{case.radius}-{case.op}"))
    return out


def zonotope_meets_triangles(
    triangles: np.ndarray, centre: np.ndarray, generators: np.ndarray
) -> bool:
    """Whether the zonotope `centre + sum [-1, 1] g_i` meets any of `triangles` (n, 3, 3).

    The separating-axis theorem for two convex polytopes, with every candidate axis.
    """
    v = triangles - centre
    lo, hi = v.min(axis=1), v.max(axis=1)
    reach = np.abs(generators).sum(axis=0)
    near = np.all((lo <= reach) & (hi >= -reach), axis=1)
    v = v[near]
    if len(v) == 0:
        return False
    edges = [v[:, 1] - v[:, 0], v[:, 2] - v[:, 1], v[:, 0] - v[:, 2]]
    axes = [np.broadcast_to(np.cross(a, b), v[:, 0].shape)
            for a, b in itertools.combinations(generators, 2)]
    axes.append(np.cross(edges[0], edges[1]))
    axes += [np.cross(np.broadcast_to(g, e.shape), e) for g in generators for e in edges]
    meets = np.ones(len(v), dtype=bool)
    for ax in axes:
        proj = np.einsum("nij,nj->ni", v, ax)
        support = np.abs(ax @ generators.T).sum(axis=1)
        meets &= ~((proj.min(axis=1) > support) | (proj.max(axis=1) < -support))
    return bool(meets.any())


def truly_inside(
    model: Scaled, op: str, generators: np.ndarray, points: np.ndarray
) -> np.ndarray:
    """Exact membership of `points` in M (+) Z or M (-) Z (module docstring)."""
    tri = trimesh.Trimesh(np.asarray(model.mesh.vertices), np.asarray(model.mesh.faces),
                          process=False)
    triangles = np.asarray(model.mesh.vertices)[np.asarray(model.mesh.faces)]
    inside = tri.contains(points)
    meets = np.array([zonotope_meets_triangles(triangles, p, generators) for p in points])
    return (inside | meets) if op == "dilate" else (inside & ~meets)


def judged(
    model: Scaled, op: str, generators: np.ndarray, grids: tuple[DexelGrid, DexelGrid],
    tolerance: float, *, limit: int | None = None,
) -> tuple[set[int], set[int], float]:
    """Judges the symmetric difference of `grids` (ours, manifold3d's) by the exact test.

    Every interval longer than `tolerance` is judged at its midpoint (with `limit`, that many
    of them drawn at random: enough to show a wrong answer wrong, since judging more can only
    find more of our errors). Returns the rays where manifold3d is wrong, those where we are,
    and our longest wrong interval.
    """
    ours, exact = grids
    frame = ours.frame
    rays, points, ours_in, lengths = [], [], [], []
    for diff, claim in ((ours - exact, True), (exact - ours, False)):
        off, dep = np.asarray(diff.offsets), np.asarray(diff.depths, dtype=np.float64)
        for r in np.nonzero(np.diff(off))[0]:
            for lo, hi in dep[off[r]:off[r + 1]].reshape(-1, 2):
                if hi - lo > tolerance:
                    i, j = int(r % frame.nu), int(r // frame.nu)
                    rays.append(int(r))
                    points.append(frame.point(i, j, 0.5 * (lo + hi)))
                    ours_in.append(claim)
                    lengths.append(hi - lo)
    if not points:
        return set(), set(), 0.0
    if limit is not None and len(points) > limit:
        pick = np.random.default_rng(0).choice(len(points), size=limit, replace=False)
        rays, points = [rays[k] for k in pick], [points[k] for k in pick]
        ours_in, lengths = [ours_in[k] for k in pick], [lengths[k] for k in pick]
    truth = truly_inside(model, op, generators, np.asarray(points))
    oracle_wrong = {r for r, t, c in zip(rays, truth, ours_in) if t == c}
    ours_wrong = {r for r, t, c in zip(rays, truth, ours_in) if t != c}
    worst = max((n for n, t, c in zip(lengths, truth, ours_in) if t != c), default=0.0)
    return oracle_wrong - ours_wrong, ours_wrong, worst


@dataclass(frozen=True)
class Case:
    """One model, zonotope family, radius and operation."""

    folder: str
    name: str
    family: dexmorph.ShapeName
    radius: float
    op: dexmorph.OperationName

    def key(self) -> exact.Case:
        """As `exact` lists its cases: (folder, model, tool, operation, radius)."""
        return (self.folder, self.name, self.family, self.op, self.radius)


@pytest.mark.parametrize("case", cases())
def test_mesh_path_equals_the_exact_offset(
    models: Path, case: Case, measured: dict[str, str]
) -> None:
    """The mesh path's grid is the exact offset's grid (the issue's criterion)."""
    folder, name, family, radius, op = case.folder, case.name, case.family, case.radius, case.op
    model = scaled(models, folder, name)
    start = time.perf_counter()
    ours, report = dexmorph.offset(
        model.mesh, [(op, radius)], DELTA, shape=family, method="auto", report=True
    )
    seconds = time.perf_counter() - start
    declined = report["runs"][0]["method"] != "mesh"
    if (folder, name, op) in DECLINED:
        # Overlapping shells (erosion) or an inside-out region: the dexel path ran, and its
        # accuracy is the dexel oracle's business (test_offset_oracle.py). Not a pass here.
        assert declined, f"the mesh path took {name} ({op}), which it should decline"
        assert DECLINED[folder, name, op] in report["mesh_declined"], report["mesh_declined"]
        measured[f"mesh path {name} {op} {family} {radius}"] = (
            f"declined: {report['mesh_declined']}"
        )
        pytest.xfail(f"declined by design: {report['mesh_declined']}")
    assert not declined, f"the mesh path declined {name} ({op}): {report['mesh_declined']}"
    if model.refused:
        measured[f"mesh path {name} {op} {family} {radius}"] = f"no oracle: {model.refused}"
        pytest.skip(model.refused)
    generators = families.tool(family, radius)
    assert families.same_generators(
        np.asarray(report["operations"][0]["generators"]), generators, 1e-9
    ), "the report's zonotope is not the tool's"
    theirs, seconds_exact = exact_offset(model, case, ours.frame)
    assert theirs.clipped_triangles == 0, "the exact result must fit in our frame"
    text, failure = verdict(model, op, generators, (ours, theirs))
    key = f"mesh path {name} {op} {family} {radius}"
    measured[key] = f"{text}; dexmorph {seconds:.3f} s, manifold3d {seconds_exact:.2f} s"
    assert failure is None, measured[key]


def verdict(
    model: Scaled, op: str, generators: np.ndarray, grids: tuple[DexelGrid, DexelGrid],
    *, limit: int | None = None,
) -> tuple[str, str | None]:
    """The issue's criterion on (ours, exact): what was measured, and why it fails (or None).

    At least 99.99 % of the rays the same and no interval of the symmetric difference longer
    than 2 delta, after the exact test has judged the disagreements (`judged`, with `limit`).
    """
    ours, exact = grids
    a = agreement(ours, exact, 1e-5 * EXTENT)
    text = f"rays {a.rays}, same {100 * a.same:.4f}%, worst {a.worst / DELTA:.3f} delta"
    if a.same >= 0.9999 and a.worst <= 2 * DELTA:
        return text, None
    oracle_wrong, ours_wrong, worst = judged(
        model, op, generators, (ours, exact), 1e-5 * EXTENT, limit=limit
    )
    same = a.same + len(oracle_wrong) / a.rays
    text += (
        f"; judged exactly: manifold3d wrong on {len(oracle_wrong)} rays, dexmorph on "
        f"{len(ours_wrong)} (longest {worst / DELTA:.3f} delta), same {100 * same:.4f}%"
    )
    if worst > 2 * DELTA:
        return text, f"dexmorph wrong by {worst / DELTA:.2f} delta on a ray"
    if same < 0.9999:
        return text, f"only {100 * same:.4f}% of the rays the same"
    return text, None


@pytest.mark.parametrize("op", ["dilate", "erode"])
def test_the_mesh_path_oracle_rejects_wrong_answers(
    models: Path, op: dexmorph.OperationName, measured: dict[str, str]
) -> None:
    """The criterion of test_mesh_path_equals_the_exact_offset fails every wrong answer.

    On cylinder.stl by the truncated octahedron at 1 mm: the input itself, the offset by a
    radius 20 % off either way and the other operation, each in the right answer's frame,
    judged on 300 of its disagreements (enough: judging more can only find more errors).
    """
    model = scaled(models, "cad", "cylinder.stl")
    family: dexmorph.ShapeName = "truncated-octahedron"
    radius = 1.0
    ours = dexmorph.offset(model.mesh, [(op, radius)], DELTA, shape=family, method="auto")
    generators = families.tool(family, radius)
    theirs, _ = exact_offset(model, Case("cad", "cylinder.stl", family, radius, op), ours.frame)
    other: dexmorph.OperationName = "erode" if op == "dilate" else "dilate"
    wrong = {
        "no-op": model.mesh.dexelize_in(ours.frame),
        "radius*0.8": dexmorph.offset(model.mesh, [(op, 0.8 * radius)], DELTA, shape=family),
        "radius*1.2": dexmorph.offset(model.mesh, [(op, 1.2 * radius)], DELTA, shape=family),
        "wrong-op": dexmorph.offset(model.mesh, [(other, radius)], DELTA, shape=family),
    }
    assert verdict(model, op, generators, (ours, theirs))[1] is None
    for name, grid in wrong.items():
        text, failure = verdict(
            model, op, generators, (grid.resample(ours.frame), theirs), limit=300
        )
        measured[f"mesh path oracle rejects {name}: cylinder {op}"] = failure or "accepted"
        assert failure is not None, f"{name} passes: {text}"


def test_method_and_memory_keywords() -> None:
    """method= picks the path, max_memory= bounds it; the report says what ran."""
    mesh = dexmorph.Mesh(*shapes.box((0.0, 0.0, 0.0), (2.0, 1.0, 1.5)))
    grid, report = dexmorph.offset(
        mesh, [("dilate", 0.25)], 0.125, shape="cube", method="mesh", report=True
    )
    assert report["method"] == "mesh"
    [run] = report["runs"]
    assert (run["method"], run["segments"]) == ("mesh", 3)
    assert run["surface_triangles"] > 12
    # The generator along the rays (z) is applied to the surface's dexelization.
    assert [s["method"] for s in report["chain"]] == ["mesh", "mesh", "along-rays"]
    estimate = report["memory_estimate"]
    assert estimate is not None
    assert estimate["fragments"] >= grid.stats()["fragments"]
    assert report["mesh_declined"] is None
    assert report["seconds"]["surface"] >= 0.0
    # The cube's generators lie along the axes: the box grows by their length, exactly, and
    # is sampled on the ray centres (k + 1/2) delta of the lattice-anchored frame.
    g = float(np.abs(np.asarray(report["operations"][0]["generators"])).max())
    centres = (np.arange(-8, 24) + 0.5) * 0.125
    nx = np.count_nonzero((centres >= -g) & (centres <= 2 + g))
    ny = np.count_nonzero((centres >= -g) & (centres <= 1 + g))
    volume = nx * ny * 0.125**2 * (1.5 + 2 * g)
    assert grid.stats()["volume"] == pytest.approx(volume, rel=1e-6)
    _, dexel = dexmorph.offset(
        mesh, [("dilate", 0.25)], 0.125, shape="cube", method="dexel", report=True
    )
    assert dexel["method"] == "dexel"
    assert dexel["runs"] == [{"method": "dexel", "segments": 3, "surface_triangles": 0}]
    _, default = dexmorph.offset(mesh, [("dilate", 0.25)], 0.125, shape="cube", report=True)
    assert (default["method"], default["runs"][0]["method"]) == ("auto", "mesh")
    assert dexel["memory_estimate"] is None
    with pytest.raises(MemoryError, match=r"out of memory: .*or raise max_memory$"):
        dexmorph.offset(mesh, [("dilate", 0.25)], 0.01, method="mesh", max_memory="1K")
    with pytest.raises(dexmorph.DexmorphError, match="method 'fast'"):
        dexmorph.offset(mesh, [("dilate", 0.25)], 0.1, method="fast")  # type: ignore[arg-type]
    with pytest.raises(dexmorph.DexmorphError, match="byte count"):
        dexmorph.offset(mesh, [("dilate", 0.25)], 0.1, max_memory="12Q")
    with pytest.raises(dexmorph.DexmorphError, match="needs a mesh"):
        dexmorph.offset(grid, [("dilate", 0.25)], 0.1, method="mesh")
    _, limited = dexmorph.offset(
        mesh, [("dilate", 0.25)], 0.125, method="auto", max_memory=8 << 30, report=True
    )
    assert limited["max_memory"] == 8 << 30


@pytest.mark.parametrize("ops", [[("close", 1.0)], [("open", 1.0)]], ids=["close", "open"])
def test_mixed_sequences_agree_with_the_dexel_path(
    models: Path, ops: list[tuple[dexmorph.OperationName, float]], measured: dict[str, str]
) -> None:
    """Mesh then dexel against dexel only, within a cell: both run one tool.

    fandisk at 64 mm, truncated octahedron, delta 0.1 mm, method 'mesh': the leading run (a
    dilation for the closing, an erosion for the opening) runs on the mesh with the hull of
    what the dexel path's lattice steps do ('dexel-hull'), the second on dexels; by default
    ('auto') all of it runs on dexels. Both results are dexel volumes of one frame made with
    the same tool; every endpoint of one lies within the sampling of the mesh's surface (a
    cell diagonal), which only the pure dexel path does once more, of the other's boundary.
    """
    model = scaled(models, "organic", "fandisk.obj")
    family: dexmorph.ShapeName = "truncated-octahedron"
    mixed, rm = dexmorph.offset(model.mesh, ops, DELTA, shape=family, method="mesh", report=True)
    dexel = dexmorph.offset(model.mesh, ops, DELTA, shape=family, method="dexel")
    _, ra = dexmorph.offset(model.mesh, ops, DELTA, shape=family, report=True)
    assert [r["method"] for r in rm["runs"]] == ["mesh", "dexel"]
    assert rm["mesh_tool"] == "dexel-hull"
    assert [r["method"] for r in ra["runs"]] == ["dexel"]
    assert mixed.frame == dexel.frame
    bound = np.sqrt(2) * DELTA
    worst = 0.0
    for a, b in ((mixed, dexel), (dexel, mixed)):
        i, j, t = dexels.endpoints(a)
        p = dexels.points(a.frame, i, j, t)
        x, y, tq = dexels.local(a.frame, p)
        d = dexels.distance_to_boundary(dexels.rays_of(b), x, y, tq, far=16)
        worst = max(worst, float(d.max(initial=0.0)))
    va, vb = mixed.stats()["volume"], dexel.stats()["volume"]
    measured[f"mixed {ops[0][0]} fandisk"] = (
        f"largest endpoint distance {worst / DELTA:.2f} delta (bound {bound / DELTA:.2f}); "
        f"volumes {va:.1f} vs {vb:.1f}"
    )
    assert worst <= bound


def test_the_exact_membership_test_against_closed_forms() -> None:
    """The judge of the oracle's disagreements, on a box, whose offsets by a box are boxes."""
    triangle = np.array([[[-5.0, -5.0, 1.5], [5.0, -5.0, 1.5], [0.0, 5.0, 1.5]]])
    cube = np.eye(3)
    assert not zonotope_meets_triangles(triangle, np.zeros(3), cube)
    assert zonotope_meets_triangles(triangle, np.array([0.0, 0.0, 0.6]), cube)
    # A diagonal generator reaches a corner region an axis box would not.
    corner = np.array([[[0.9, 1.2, -5.0], [0.9, 1.2, 5.0], [9.0, 1.2, 0.0]]])
    assert not zonotope_meets_triangles(corner, np.zeros(3), cube)
    assert zonotope_meets_triangles(corner, np.zeros(3), np.array([[1.3, 1.3, 0.0]]))
    assert not zonotope_meets_triangles(corner, np.zeros(3), np.array([[1.1, 1.1, 0.0]]))
    vertices, faces = shapes.box((0.0, 0.0, 0.0), (4.0, 2.0, 2.0))
    model = Scaled(dexmorph.Mesh(vertices, faces), (vertices, faces), None, [], None)
    g = 0.25 * np.eye(3)
    points = np.array([[0.2, 1.0, 1.0], [0.3, 1.0, 1.0], [-0.2, 1.0, 1.0], [-0.3, 1.0, 1.0]])
    np.testing.assert_array_equal(truly_inside(model, "erode", g, points), [0, 1, 0, 0])
    np.testing.assert_array_equal(truly_inside(model, "dilate", g, points), [1, 1, 1, 0])
