"""Broken meshes become solids: `--inside auto|strict|winding`, `--weld` and the inside report.

The solid of a broken mesh is where its generalized winding number is at least 1/2. The
oracle (`winding_oracle`) measures that volume with libigl's exact winding number; dexmorph's
grids must agree with it within its statistical error plus the grid's own sampling error,
and, point by point, at random depths on the grid's rays. Damaged copies of closed models
(holes, flipped triangles, an unwelded soup, a duplicated shell) must give the intact model's
grid on nearly every ray. Closed, oriented inputs stay bit-identical: that is the regression
manifest's job (`tests/regression`, `CLOSED_MODELS`); here it is only checked to list every
closed model.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import numpy.typing as npt
import pytest
from conftest import CI
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

import dexmorph
from dexmorph import Mesh

if not CI:
    pytest.importorskip("igl", reason="libigl (requirements-dev.txt) is the oracle")

import dexels
import shapes
import winding_oracle

Floats = npt.NDArray[np.float64]
Ints = npt.NDArray[np.int64]

ROOT = Path(__file__).resolve().parents[3]

#: The keys of the `inside` report (JSON `inside`, `Mesh.inside_report()`).
REPORT_KEYS = {
    "asked",
    "ran",
    "repaired",
    "components",
    "boundary_edges",
    "boundary_loops",
    "non_manifold_edges",
    "triangles_flipped",
    "components_flipped",
    "inverted_shells",
    "duplicated_shells",
    "welded_vertices",
}
#: The counts of the report that an orientation repair changes.
REPAIR_COUNTS = ("triangles_flipped", "components_flipped", "duplicated_shells")


def no_interior(path: Path) -> str:
    """The warning of a mesh that encloses no interior."""
    return f"{path}: the mesh encloses no interior (an open or flat sheet): the grid is empty"


def cli() -> Path:
    """The command line: `DEXMORPH_BIN`, else the newer of the release and debug builds.

    Missing, it fails the test under CI=true and skips it otherwise.
    """
    given = os.environ.get("DEXMORPH_BIN")
    if given:
        return Path(given)
    built = [p for p in (ROOT / "target" / b / "dexmorph" for b in ("release", "debug"))
             if p.is_file()]
    if built:
        return max(built, key=lambda p: p.stat().st_mtime)
    why = "no dexmorph binary built (cargo build -p dexmorph-cli, or set DEXMORPH_BIN)"
    if CI:
        pytest.fail(why)
    pytest.skip(why)


@dataclass(frozen=True)
class Run:
    """One command line run: its exit code, JSON report (None unless it parsed) and stderr."""

    code: int
    report: dict[str, object] | None
    stderr: str


def run(*args: object) -> Run:
    """Runs `dexmorph ARGS --json --quiet` on two threads."""
    env = dict(os.environ, RAYON_NUM_THREADS="2")
    done = subprocess.run(
        [str(cli()), *map(str, args), "--json", "--quiet"],
        capture_output=True, text=True, check=False, env=env,
    )
    try:
        report = json.loads(done.stdout)
    except json.JSONDecodeError:
        report = None
    return Run(done.returncode, report, done.stderr)


def succeeded(result: Run) -> dict[str, object]:
    """The JSON report of a run that must have exited 0."""
    assert result.code == 0, result.stderr
    assert isinstance(result.report, dict), result.stderr
    return result.report


def inside_report(report: dict[str, object]) -> dict[str, object]:
    """The `inside` object of a JSON report, with the contract's keys and types."""
    inside = report.get("inside")
    assert isinstance(inside, dict), f"no inside report: {sorted(report)}"
    assert set(inside) == REPORT_KEYS, sorted(inside)
    assert inside["asked"] in ("auto", "strict", "winding")
    assert inside["ran"] in ("strict", "winding")
    assert isinstance(inside["repaired"], bool)
    for key in REPORT_KEYS - {"asked", "ran", "repaired"}:
        assert isinstance(inside[key], int), (key, inside[key])
        assert inside[key] >= 0, (key, inside[key])
    return inside


# -- independent figures of a mesh ------------------------------------------------------------


def edge_uses(faces: Ints) -> tuple[Ints, Ints, Ints]:
    """Per undirected edge (a < b): its vertices, its uses and its net use n(a->b) - n(b->a)."""
    directed = faces[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2)
    lo, hi = directed.min(axis=1), directed.max(axis=1)
    sign = np.where(directed[:, 0] == lo, 1, -1)
    edges, index = np.unique(np.stack([lo, hi], axis=1), axis=0, return_inverse=True)
    index = index.reshape(-1)
    uses = np.bincount(index, minlength=len(edges))
    net = np.bincount(index, weights=sign, minlength=len(edges)).astype(np.int64)
    return edges, uses, net


def components(faces: Ints) -> int:
    """Connected components of the triangles, joined across every shared edge."""
    directed = faces[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2)
    _, index = np.unique(np.sort(directed, axis=1), axis=0, return_inverse=True)
    triangle = np.repeat(np.arange(len(faces)), 3)
    # Triangles and edges in one graph: a triangle joins its three edges.
    node = len(faces) + index.reshape(-1)
    size = len(faces) + int(index.max()) + 1
    graph = coo_matrix((np.ones(len(node)), (triangle, node)), shape=(size, size))
    _, label = connected_components(graph, directed=False)
    return len(np.unique(label[: len(faces)]))


def solid_boundary_area(vertices: Floats, faces: Ints) -> float:
    """The triangles' area plus caps over their holes (fans to each hole's centroid).

    The boundary of the winding-number solid is (part of) the triangles plus, over each hole,
    a surface spanning it: the fan is that surface's stand-in.
    """
    corners = vertices[faces]
    area = 0.5 * np.linalg.norm(
        np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0]), axis=1
    ).sum()
    edges, _, net = edge_uses(faces)
    open_edges, weight = edges[net != 0], np.abs(net[net != 0])
    if len(open_edges) == 0:
        return float(area)
    n = len(vertices)
    graph = coo_matrix((np.ones(len(open_edges)), (open_edges[:, 0], open_edges[:, 1])),
                       shape=(n, n))
    _, label = connected_components(graph, directed=False)
    loop = label[open_edges[:, 0]]
    used = np.unique(open_edges)
    centroids = np.zeros((label.max() + 1, 3))
    np.add.at(centroids, label[used], vertices[used])
    centroids /= np.maximum(np.bincount(label[used], minlength=len(centroids)), 1)[:, None]
    a, b, c = vertices[open_edges[:, 0]], vertices[open_edges[:, 1]], centroids[loop]
    caps = 0.5 * (weight * np.linalg.norm(np.cross(a - c, b - c), axis=1)).sum()
    return float(area + caps)


def sampling_bound(vertices: Floats, faces: Ints, resolution: float) -> float:
    """A bound on a grid's volume error from sampling: boundary area * resolution / 2.

    Each ray stands for its cell; its length differs from the cell's mean length by at most
    the depth change across the cell, whose integral is below the boundary's area times the
    mean distance from a cell's centre (0.38 resolution). Checked on the closed models in
    `test_sampling_bound_holds_on_the_closed_models`.
    """
    return solid_boundary_area(vertices, faces) * resolution / 2.0


# -- a. the defective models -----------------------------------------------------------------


@dataclass(frozen=True)
class Expected:
    """What the default (`auto`) rule must do with a defective model."""

    #: The rule that ran: strict where the (repaired) mesh is closed and oriented.
    ran: str
    #: Whether the report says repaired; None where either answer keeps to the contract.
    repaired: bool | None
    #: Whether the grid must come out empty (a flat sheet).
    empty: bool = False


DEFECTIVE: dict[str, Expected] = {
    # Closed and oriented once its two degenerate triangles are dropped: a tetrahedron.
    "P_XPM_0331_01.3mf": Expected("strict", repaired=False),
    "Rose_Petal.stl": Expected("winding", repaired=None),
    "alligator.obj": Expected("winding", repaired=None, empty=True),
    "busted.STL": Expected("strict", repaired=False),
    # Closed, but both bodies inconsistently wound: repaired, then strict.
    "multibody.stl": Expected("strict", repaired=True),
    "ogre.obj": Expected("winding", repaired=None),
    # Two cubes sharing an edge: a non-manifold edge, so not closed.
    "shared.STL": Expected("winding", repaired=None),
    "soup.stl": Expected("winding", repaired=None),
    # Open in trimesh's eyes (texture seams), closed and oriented welded by position.
    "spot.obj": Expected("strict", repaired=False),
    "stanford-bunny.obj": Expected("winding", repaired=None),
    "suzanne.obj": Expected("winding", repaired=None),
    "teapot.obj": Expected("winding", repaired=None),
    "teapot.stl": Expected("winding", repaired=None),
    "woody.obj": Expected("winding", repaired=None, empty=True),
}


#: Rays across the largest extent of a defective model's grid.
RAYS_ACROSS = 100
#: Fewer for the soup of 100 separate triangles: each is a hole of its own, so every ray
#: passes near a cap and the winding sampler evaluates w all along it.
RAYS_ACROSS_SOUP = 20


def resolution_of(vertices: Floats, rays: int = RAYS_ACROSS) -> float:
    """1/rays of the largest extent, rounded to two significant digits."""
    extent = float((vertices.max(axis=0) - vertices.min(axis=0)).max())
    return float(f"{extent / rays:.2g}")


@dataclass
class Dexelized:
    """A defective model dexelized by the command line, with its oracle (and its offset)."""

    path: Path
    vertices: Floats
    faces: Ints
    resolution: float
    oracle: winding_oracle.WindingVolume
    dexelize: Run
    grid: Path
    _offset: Run | None = None

    def offset(self) -> Run:
        """`offset --dilate` by twice the resolution, at the resolution (run once)."""
        if self._offset is None:
            # The soup's hundred caps make every ray walk near one; its automatic oversampling
            # (5 times the rays each way) would take most of a minute.
            fine = ("--oversample", "1") if self.path.name == "soup.stl" else ()
            self._offset = run("offset", self.path, "--dilate", 2 * self.resolution, "-r",
                               self.resolution, *fine)
        return self._offset


_DONE: dict[str, Dexelized] = {}


@pytest.fixture
def defective(models: Path, tmp_path_factory: pytest.TempPathFactory,
              request: pytest.FixtureRequest) -> Dexelized:
    """The model named by the test's `name` parameter, dexelized and offset once per run."""
    name: str = request.node.callspec.params["name"]
    if name not in _DONE:
        path = models / "defective" / name
        vertices, faces = winding_oracle.load_arrays(path)
        rays = RAYS_ACROSS_SOUP if name == "soup.stl" else RAYS_ACROSS
        resolution = resolution_of(vertices, rays)
        grid = tmp_path_factory.mktemp("defective") / f"{path.stem}.dex"
        _DONE[name] = Dexelized(
            path, vertices, faces, resolution,
            winding_oracle.stored_volume(models, f"defective/{name}"),
            run("dexelize", path, "-r", resolution, "-o", grid),
            grid,
        )
    return _DONE[name]


def test_every_defective_model_is_listed(models: Path) -> None:
    """The table above covers the defective folder, no more, no less."""
    assert {p.name for p in (models / "defective").iterdir()} == set(DEFECTIVE)


@pytest.mark.parametrize("name", sorted(DEFECTIVE))
def test_defective_model_dexelizes_to_the_winding_volume(
    defective: Dexelized, name: str, measured: dict[str, str]
) -> None:
    """`dexelize` with the defaults exits 0 and its volume is the oracle's.

    Within four standard errors of the oracle plus the grid's sampling bound; an empty grid
    (a flat sheet) comes with the no-interior warning, on stderr and in the JSON.
    """
    report = succeeded(defective.dexelize)
    volume = float(report["volume"])  # type: ignore[arg-type]
    oracle = defective.oracle
    bound = sampling_bound(defective.vertices, defective.faces, defective.resolution)
    measured[f"winding oracle {name}"] = (
        f"{oracle.volume:.6g} +- {oracle.error:.3g} (dexelized {volume:.6g} at "
        f"{defective.resolution:g}, sampling bound {bound:.3g})"
    )
    assert abs(volume - oracle.volume) <= 4 * oracle.error + bound, (volume, oracle, bound)
    warning = no_interior(defective.path)
    if DEFECTIVE[name].empty:
        assert volume == 0.0
        assert report["intervals"] == 0
        assert warning in report["warnings"]  # type: ignore[operator]
        assert warning in defective.dexelize.stderr
    else:
        assert volume > 0.0
        assert warning not in report["warnings"]  # type: ignore[operator]


@pytest.mark.parametrize("name", sorted(DEFECTIVE))
def test_defective_model_reports_its_inside_rule(defective: Dexelized, name: str) -> None:
    """The JSON `inside` report: the rule that ran, the repair, and the mesh's own counts."""
    report = succeeded(defective.dexelize)
    inside = inside_report(report)
    expected = DEFECTIVE[name]
    assert inside["asked"] == "auto"
    assert inside["ran"] == expected.ran, inside
    assert inside["welded_vertices"] == 0
    if expected.repaired is not None:
        assert inside["repaired"] is expected.repaired, inside
    if any(inside[k] for k in REPAIR_COUNTS):
        assert inside["repaired"] is True, inside
    mesh = dexmorph.load_mesh(defective.path)
    faces = np.asarray(mesh.faces, dtype=np.int64)
    _, uses, net = edge_uses(faces)
    assert inside["non_manifold_edges"] == int(np.count_nonzero(uses > 2))
    if inside["ran"] == "strict":
        assert (inside["boundary_edges"], inside["boundary_loops"]) == (0, 0), inside
        assert inside["non_manifold_edges"] == 0
        if expected.repaired is False:
            assert all(inside[k] == 0 for k in REPAIR_COUNTS), inside
    if inside["triangles_flipped"] == 0 and inside["duplicated_shells"] == 0:
        assert inside["boundary_edges"] == int(np.abs(net).sum()), inside
    if inside["duplicated_shells"] == 0 and inside["repaired"]:
        assert inside["components"] == components(faces), inside
    if inside["ran"] == "winding":
        winding = report.get("winding")
        assert isinstance(winding, dict), sorted(report)
        assert {"near_rays", "evaluations"} <= set(winding), winding
        assert all(isinstance(v, int) and v >= 0 for v in winding.values()), winding
    else:
        assert "winding" not in report


@pytest.mark.parametrize("name", sorted(DEFECTIVE))
def test_defective_grid_agrees_with_the_winding_number_on_its_rays(
    defective: Dexelized, name: str
) -> None:
    """At random depths on the grid's rays, the grid holds the points where w >= 1/2.

    1000 seeded points on the ray centres, in the mesh's bounding box; points whose winding
    number is within 0.1 of 1/2 (right at the surface) are not judged. At least 99% of the
    others must agree.
    """
    succeeded(defective.dexelize)
    grid = dexmorph.load(defective.grid)
    frame = grid.frame
    rng = np.random.default_rng(16)
    lo, hi = defective.vertices.min(axis=0), defective.vertices.max(axis=0)
    n = 1000
    # Rays whose centres fall in the box, and depths spanning it (the frame is along z).
    assert frame.direction == (0.0, 0.0, 1.0)
    i = rng.integers(0, frame.nu, n)
    j = rng.integers(0, frame.nw, n)
    depth_lo = lo[2] - frame.origin[2]
    t = depth_lo + (hi[2] - lo[2]) * rng.random(n)
    points = dexels.points(frame, i, j, t)
    held = dexels.inside(dexels.rays_of(grid), i, j, t)
    w = winding_oracle.winding_numbers(defective.vertices, defective.faces, points)
    judged = np.abs(w - 0.5) > 0.1
    agree = np.count_nonzero(held[judged] == (w[judged] >= 0.5))
    assert agree >= 0.99 * np.count_nonzero(judged), (agree, np.count_nonzero(judged))


@pytest.mark.parametrize("name", sorted(DEFECTIVE))
def test_defective_model_offsets(defective: Dexelized, name: str) -> None:
    """`offset --dilate` with the defaults exits 0; the dilated solid holds the dexelized one."""
    report = succeeded(defective.offset())
    inside = inside_report(report)
    assert inside["ran"] == DEFECTIVE[name].ran
    volume = float(report["volume"])  # type: ignore[arg-type]
    dexelized = float(succeeded(defective.dexelize)["volume"])  # type: ignore[arg-type]
    if DEFECTIVE[name].empty:
        assert volume == 0.0
        assert no_interior(defective.path) in report["warnings"]  # type: ignore[operator]
    else:
        assert volume > dexelized


def test_strict_keeps_todays_errors(models: Path) -> None:
    """`--inside strict` on an open mesh fails on its unbalanced rays, as today."""
    path = models / "defective" / "stanford-bunny.obj"
    result = run("dexelize", path, "-r", "0.0016", "--inside", "strict")
    assert result.code != 0
    assert "unbalanced" in result.stderr
    allowed = succeeded(run("dexelize", path, "-r", "0.0016", "--inside", "strict",
                            "--allow-unbalanced"))
    assert allowed["unbalanced_rays"] > 0  # type: ignore[operator]
    assert inside_report(allowed)["ran"] == "strict"


def test_winding_on_a_closed_model_is_its_solid(models: Path) -> None:
    """`--inside winding` on a closed model gives its exact solid's volume, as strict does."""
    path = models / "organic" / "cow.obj"
    strict = succeeded(run("dexelize", path, "-r", "0.1", "--inside", "strict"))
    winding = succeeded(run("dexelize", path, "-r", "0.1", "--inside", "winding"))
    assert inside_report(strict)["ran"] == "strict"
    assert inside_report(winding)["ran"] == "winding"
    assert inside_report(winding)["asked"] == "winding"
    assert float(winding["volume"]) == pytest.approx(  # type: ignore[arg-type]
        float(strict["volume"]), rel=1e-3  # type: ignore[arg-type]
    )


@pytest.mark.parametrize("name", ["organic/fandisk.obj", "cad/box.STL", "defective/spot.obj"])
def test_auto_on_a_closed_model_is_strict_bit_for_bit(
    models: Path, tmp_path: Path, name: str
) -> None:
    """On a closed, oriented model, auto, strict and a weld merging nothing: one grid."""
    grids = []
    for k, flags in enumerate(([], ["--inside", "strict"], ["--weld", "1e-9"])):
        out = tmp_path / f"{k}.dex"
        report = succeeded(run("dexelize", models / name, "-r", "0.1", *flags, "-o", out))
        assert inside_report(report)["ran"] == "strict", flags
        grids.append(dexmorph.load(out))
    for grid in grids[1:]:
        assert grid.frame == grids[0].frame
        assert np.array_equal(grid.offsets, grids[0].offsets)
        assert np.array_equal(grid.depths, grids[0].depths)


def test_an_unknown_rule_and_a_bad_tolerance_are_refused(models: Path) -> None:
    """`--inside` takes auto, strict or winding; `--weld` a finite tolerance above 0."""
    path = models / "cad" / "unit_cube.STL"
    for rule in ("auto", "strict", "winding"):
        report = succeeded(run("dexelize", path, "-r", "0.1", "--inside", rule))
        assert report["volume"] == pytest.approx(1.0, rel=1e-6), rule
    assert inside_report(succeeded(run("dexelize", path, "-r", "0.1", "--weld", "1e-6")))[
        "welded_vertices"
    ] == 0
    assert run("dexelize", path, "-r", "0.1", "--inside", "maybe").code != 0
    for tolerance in ("0", "-1", "nan"):
        assert run("dexelize", path, "-r", "0.1", "--weld", tolerance).code != 0, tolerance


# -- the oracle and the sampling bound, on the closed models ---------------------------------

#: Closed models the oracle and the sampling bound are checked on, with a resolution.
CLOSED_CHECKS = {
    "organic/cow.obj": 0.1,
    "organic/fandisk.obj": 0.05,
    "cad/servo.stl": 0.5,
    "cad/torus.STL": 0.03,
    "cad/unit_sphere.STL": 0.02,
    "defective/busted.STL": 0.1,
}


@pytest.mark.parametrize("name", sorted(CLOSED_CHECKS))
def test_oracle_finds_the_volume_of_closed_models(models: Path, name: str) -> None:
    """The oracle's volume of a closed model is its exact volume within four standard errors."""
    vertices, faces = winding_oracle.load_arrays(models / name)
    exact = Mesh(vertices, faces).info()["volume"]
    assert isinstance(exact, float)
    oracle = winding_oracle.winding_volume(vertices, faces, points=4000)
    assert abs(oracle.volume - exact) <= 4 * oracle.error, (oracle, exact)


@pytest.mark.parametrize("name", sorted(CLOSED_CHECKS))
def test_sampling_bound_holds_on_the_closed_models(
    models: Path, name: str, measured: dict[str, str]
) -> None:
    """Dexelized closed models are within `sampling_bound` of their exact volumes."""
    vertices, faces = winding_oracle.load_arrays(models / name)
    mesh = Mesh(vertices, faces)
    exact = mesh.info()["volume"]
    assert isinstance(exact, float)
    resolution = CLOSED_CHECKS[name]
    volume = float(mesh.dexelize(resolution).stats()["volume"])  # type: ignore[arg-type]
    bound = sampling_bound(vertices, faces, resolution)
    measured[f"sampling error / bound {name}"] = f"{abs(volume - exact) / bound:.3f}"
    assert abs(volume - exact) <= bound, (volume, exact, bound)


def test_stored_oracle_results_reproduce(models: Path) -> None:
    """The stored oracle results of the small models are what libigl computes today."""
    entries = winding_oracle.stored()
    assert {f"defective/{n}" for n in DEFECTIVE} <= set(entries)
    for name in ("multibody.stl", "shared.STL", "soup.stl", "suzanne.obj", "teapot.stl"):
        path = models / "defective" / name
        entry = entries[f"defective/{name}"]
        assert entry["sha256"] == winding_oracle.file_key(path), f"{name}: make fixtures"
        fresh = winding_oracle.winding_volume(*winding_oracle.load_arrays(path))
        assert (fresh.inside, fresh.points, fresh.box) == (
            entry["inside"], entry["points"], entry["box"]
        ), name


def test_oracle_on_formulas() -> None:
    """The oracle on cubes: volumes and standard errors of closed forms.

    A unit cube fills its own box, and so does the cube without its top: there w is 1 minus
    the missing face's solid angle over 4 pi, which stays below 1/2 only in the face's plane.
    Two cubes of sides 1 and 0.1 in the box [0, 2]^3 fill p = 1.001 / 8 of it.
    """
    vertices, faces = unit_cube()
    full = winding_oracle.winding_volume(vertices, faces, points=2000)
    assert (full.inside, full.volume, full.error) == (2000, 1.0, 0.0)
    top = np.all(vertices[faces][:, :, 2] == 1.0, axis=1)
    open_cube = winding_oracle.winding_volume(vertices, faces[~top], points=2000)
    assert (open_cube.inside, open_cube.volume) == (2000, 1.0)
    small_v, small_f = shapes.box((1.9, 1.9, 1.9), (2.0, 2.0, 2.0))
    pair = winding_oracle.winding_volume(
        np.concatenate([vertices, small_v]), np.concatenate([faces, small_f + 8]), points=4000
    )
    p = 1.001 / 8
    assert pair.box_volume == pytest.approx(8.0, rel=1e-12)
    assert pair.error == pytest.approx(8 * np.sqrt(p * (1 - p) / 4000), rel=0.1)
    assert abs(pair.volume - 1.001) <= 4 * pair.error


# -- b. damaged copies of closed models ------------------------------------------------------

#: Closed models and the coarse resolution of their damaged copies.
INTACT = {"organic/cow.obj": 0.16, "organic/fandisk.obj": 0.08, "cad/servo.stl": 0.8}


def write_obj(path: Path, vertices: Floats, faces: Ints) -> Path:
    """An OBJ file of the triangles, every coordinate written to round-trip."""
    lines = [f"v {x!r} {y!r} {z!r}" for x, y, z in vertices.tolist()]
    lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in faces.tolist()]
    path.write_text("\n".join(lines) + "\n")
    return path


def with_holes(vertices: Floats, faces: Ints, rng: np.random.Generator) -> tuple[Floats, Ints]:
    """0.5% of the triangles deleted (at least one)."""
    gone = rng.choice(len(faces), max(1, round(0.005 * len(faces))), replace=False)
    return vertices, np.delete(faces, gone, axis=0)


def with_flips(vertices: Floats, faces: Ints, rng: np.random.Generator) -> tuple[Floats, Ints]:
    """20% of the triangles reversed."""
    flipped = faces.copy()
    chosen = rng.choice(len(faces), round(0.2 * len(faces)), replace=False)
    flipped[chosen] = flipped[chosen][:, ::-1]
    return vertices, flipped


def as_soup(vertices: Floats, faces: Ints, rng: np.random.Generator) -> tuple[Floats, Ints]:
    """Every triangle with its own three corners, each moved by up to 1e-6 along each axis.

    Kept within the intact bounding box, so that the soup's grid has the intact one's frame.
    """
    corners = vertices[faces].reshape(-1, 3)
    corners = corners + rng.uniform(-1e-6, 1e-6, corners.shape)
    corners = np.clip(corners, vertices.min(axis=0), vertices.max(axis=0))
    return corners, np.arange(len(corners), dtype=np.int64).reshape(-1, 3)


def with_duplicate(vertices: Floats, faces: Ints, rng: np.random.Generator) -> tuple[Floats, Ints]:
    """The shell given twice, with its own copy of the vertices and its triangles shuffled."""
    copy = rng.permutation(faces) + len(vertices)
    return np.concatenate([vertices, vertices]), np.concatenate([faces, copy])


DAMAGES = {"holes": with_holes, "flips": with_flips, "soup": as_soup, "duplicate": with_duplicate}


def test_damage_generators_damage(models: Path) -> None:
    """Each generator breaks the closed model as it says (and the intact model is closed)."""
    vertices, faces = winding_oracle.load_arrays(models / "organic" / "cow.obj")
    _, uses, net = edge_uses(faces)
    assert np.all(uses == 2)
    assert np.all(net == 0)
    rng = np.random.default_rng(16)
    _, holed = with_holes(vertices, faces, rng)
    assert len(faces) - len(holed) == 29
    assert np.count_nonzero(edge_uses(holed)[1] == 1) > 0
    _, flipped = with_flips(vertices, faces, rng)
    assert np.count_nonzero(np.any(flipped != faces, axis=1)) == round(0.2 * len(faces))
    assert np.count_nonzero(edge_uses(flipped)[2]) > 0
    soup_vertices, _ = as_soup(vertices, faces, rng)
    assert len(np.unique(soup_vertices, axis=0)) == 3 * len(faces)
    assert np.abs(soup_vertices - vertices[faces].reshape(-1, 3)).max() <= 1e-6
    doubled_vertices, doubled = with_duplicate(vertices, faces, rng)
    assert len(doubled) == 2 * len(faces)
    welded = Mesh(doubled_vertices, doubled, inside="strict")
    assert welded.info()["non_manifold_edges"] == 3 * len(faces) // 2


def same_rays(a: dexmorph.DexelGrid, b: dexmorph.DexelGrid, tolerance: float) -> float:
    """The fraction of rays with as many endpoints in both grids, each within `tolerance`."""
    assert a.frame == b.frame
    offsets_a = np.asarray(a.offsets, dtype=np.int64)
    offsets_b = np.asarray(b.offsets, dtype=np.int64)
    counts_a, counts_b = np.diff(offsets_a), np.diff(offsets_b)
    same = counts_a == counts_b
    ray = np.repeat(np.arange(len(counts_a)), counts_a)[np.repeat(same, counts_a)]
    depths_a = np.asarray(a.depths, dtype=np.float64)[np.repeat(same, counts_a)]
    depths_b = np.asarray(b.depths, dtype=np.float64)[np.repeat(same, counts_b)]
    far = np.abs(depths_a - depths_b) > tolerance
    same[np.unique(ray[far])] = False
    return float(np.count_nonzero(same) / len(same))


@pytest.mark.parametrize("damage", sorted(DAMAGES))
@pytest.mark.parametrize("name", sorted(INTACT))
def test_damaged_copy_gives_the_intact_grid(
    models: Path, tmp_path: Path, name: str, damage: str, measured: dict[str, str]
) -> None:
    """A damaged copy, dexelized with the defaults, gives the intact model's grid.

    On at least 99% of the rays (endpoints within 1/100 of the resolution) and its volume
    within 0.5%. The soup is dexelized with `--weld 1e-5`.
    """
    vertices, faces = winding_oracle.load_arrays(models / name)
    resolution = INTACT[name]
    intact = tmp_path / "intact.dex"
    succeeded(run("dexelize", models / name, "-r", resolution, "-o", intact))
    rng = np.random.default_rng(16)
    damaged = DAMAGES[damage](vertices, faces, rng)
    broken = write_obj(tmp_path / "broken.obj", *damaged)
    out = tmp_path / "broken.dex"
    weld = ["--weld", "1e-5"] if damage == "soup" else []
    report = succeeded(run("dexelize", broken, "-r", resolution, *weld, "-o", out))
    inside = inside_report(report)
    if damage == "soup":
        # Merged by the tolerance: the soup's distinct corners, less the intact vertices.
        assert inside["welded_vertices"] == len(np.unique(damaged[0], axis=0)) - len(vertices)
    if damage == "duplicate":
        assert inside["duplicated_shells"] == 1
        assert inside["ran"] == "strict"
    if damage == "flips":
        assert inside["triangles_flipped"] > 0
        assert inside["ran"] == "strict"
    if damage == "holes":
        assert inside["ran"] == "winding"
        assert inside["boundary_edges"] > 0
    a, b = dexmorph.load(intact), dexmorph.load(out)
    fraction = same_rays(a, b, resolution / 100)
    measured[f"damaged {name} {damage}: same rays"] = f"{fraction:.4f}"
    assert fraction >= 0.99
    volume_a = float(a.stats()["volume"])  # type: ignore[arg-type]
    volume_b = float(b.stats()["volume"])  # type: ignore[arg-type]
    assert volume_b == pytest.approx(volume_a, rel=0.005)


# -- c. the regression manifest covers every closed model ------------------------------------


def closed_models_of_the_readme(models: Path) -> set[str]:
    """The organic and cad models the models' README calls watertight."""
    found: set[str] = set()
    folder = ""
    for line in (models / "README.md").read_text().splitlines():
        heading = re.match(r"^## (\w+)/", line)
        if heading:
            folder = heading.group(1)
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if folder in ("organic", "cad") and len(cells) > 3 and cells[3] == "yes":
            found.add(f"{folder}/{cells[0]}")
    return found


def test_regression_manifest_dexelizes_every_closed_model(models: Path) -> None:
    """`check_hashes.CLOSED_MODELS` lists every watertight organic and cad model.

    And the manifest holds the hash of each of their dexelizations.
    """
    sys.path.insert(0, str(ROOT / "tests" / "regression"))
    try:
        import check_hashes  # noqa: PLC0415
    finally:
        sys.path.pop(0)
    closed = closed_models_of_the_readme(models)
    assert len(closed) == 23
    assert closed <= set(check_hashes.CLOSED_MODELS)
    manifest = json.loads(check_hashes.MANIFEST.read_text())
    for model in check_hashes.CLOSED_MODELS:
        stem = Path(model).stem
        assert f"dexelize-closed-{stem}: closed-{stem}.dex" in manifest, model


# -- d. the Python API -------------------------------------------------------------------------


def unit_cube() -> tuple[Floats, Ints]:
    """The unit cube, 12 triangles, outward."""
    return shapes.box((0.0, 0.0, 0.0), (1.0, 1.0, 1.0))


def test_a_closed_mesh_reports_strict_unrepaired() -> None:
    """A closed, oriented Mesh runs strict, repairs nothing, and dexelizes as before."""
    vertices, faces = unit_cube()
    mesh = Mesh(vertices, faces)
    report = mesh.inside_report()
    assert set(report) == REPORT_KEYS
    assert report["asked"] == "auto"
    assert report["ran"] == "strict"
    assert report["repaired"] is False
    assert all(report[k] == 0 for k in REPAIR_COUNTS)
    assert (report["boundary_edges"], report["boundary_loops"]) == (0, 0)
    assert report["welded_vertices"] == 0
    assert mesh.dexelize(0.25).stats()["volume"] == pytest.approx(1.0, rel=1e-12)


def test_flipped_and_inverted_meshes_are_repaired() -> None:
    """One flipped triangle, or the cube turned inside out: repaired, strict, volume 1."""
    vertices, faces = unit_cube()
    flipped = faces.copy()
    flipped[3] = flipped[3, ::-1]
    mesh = Mesh(vertices, flipped)
    report = mesh.inside_report()
    assert (report["ran"], report["repaired"], report["triangles_flipped"]) == ("strict", True, 1)
    assert mesh.dexelize(0.25).stats()["volume"] == pytest.approx(1.0, rel=1e-12)
    inverted = Mesh(vertices, faces[:, ::-1])
    report = inverted.inside_report()
    assert report["repaired"] is True
    assert (report["components_flipped"], report["inverted_shells"]) == (1, 1)
    assert inverted.dexelize(0.25).stats()["volume"] == pytest.approx(1.0, rel=1e-12)


def test_a_cavity_stays_a_cavity() -> None:
    """A cube holding a half-size cube facing inward: nothing to repair, volume 1 - 1/8."""
    outer_v, outer_f = unit_cube()
    inner_v, inner_f = shapes.box((0.25, 0.25, 0.25), (0.75, 0.75, 0.75))
    vertices = np.concatenate([outer_v, inner_v])
    faces = np.concatenate([outer_f, inner_f[:, ::-1] + len(outer_v)])
    mesh = Mesh(vertices, faces)
    report = mesh.inside_report()
    assert (report["ran"], report["repaired"], report["inverted_shells"]) == ("strict", False, 0)
    assert report["components"] == 2
    assert mesh.dexelize(0.25).stats()["volume"] == pytest.approx(1 - 1 / 8, rel=1e-12)


def test_a_duplicated_shell_is_removed() -> None:
    """The cube given twice: one copy removed, volume 1."""
    vertices, faces = unit_cube()
    mesh = Mesh(*with_duplicate(vertices, faces, np.random.default_rng(16)))
    report = mesh.inside_report()
    assert (report["duplicated_shells"], report["ran"]) == (1, "strict")
    assert mesh.dexelize(0.25).stats()["volume"] == pytest.approx(1.0, rel=1e-12)


def test_weld_merges_a_jittered_soup() -> None:
    """`weld` closes a soup of the cube's triangles moved by 1e-6; without it, winding runs."""
    vertices, faces = unit_cube()
    soup_v, soup_f = as_soup(vertices, faces, np.random.default_rng(16))
    welded = Mesh(soup_v, soup_f, weld=1e-5)
    report = welded.inside_report()
    # The soup's distinct corners (kept in the cube's box, some coincide) merge into 8.
    assert report["welded_vertices"] == len(np.unique(soup_v, axis=0)) - 8
    assert (report["ran"], report["boundary_edges"]) == ("strict", 0)
    assert welded.vertices.shape == (8, 3)
    assert welded.dexelize(0.25).stats()["volume"] == pytest.approx(1.0, abs=1e-5)
    unwelded = Mesh(soup_v, soup_f)
    assert unwelded.inside_report()["welded_vertices"] == 0
    assert unwelded.inside_report()["ran"] == "winding"
    assert unwelded.dexelize(0.25).stats()["volume"] == pytest.approx(1.0, abs=1e-3)
    for tolerance in (0.0, -1e-5, float("nan"), float("inf")):
        with pytest.raises(dexmorph.InvalidParameterError):
            Mesh(soup_v, soup_f, weld=tolerance)


def test_inside_rules_of_an_open_mesh() -> None:
    """The cube without its top: auto and winding fill the cube, strict fails as today."""
    vertices, faces = unit_cube()
    top = np.all(vertices[faces][:, :, 2] == 1.0, axis=1)
    faces = faces[~top]
    auto = Mesh(vertices, faces)
    report = auto.inside_report()
    assert (report["asked"], report["ran"]) == ("auto", "winding")
    assert (report["boundary_edges"], report["boundary_loops"]) == (4, 1)
    winding = Mesh(vertices, faces, inside="winding")
    assert winding.inside_report()["asked"] == "winding"
    # w >= 1/2 all through the cube (see test_oracle_on_formulas): volume 1.
    for mesh in (auto, winding):
        volume = float(mesh.dexelize(0.05).stats()["volume"])  # type: ignore[arg-type]
        assert volume == pytest.approx(1.0, abs=sampling_bound(vertices, faces, 0.05))
    strict = Mesh(vertices, faces, inside="strict")
    assert strict.inside_report()["ran"] == "strict"
    with pytest.raises(dexmorph.UnbalancedRaysError):
        strict.dexelize(0.25)
    with pytest.raises(ValueError, match=r"maybe|auto, strict|winding"):
        Mesh(vertices, faces, inside="maybe")  # type: ignore[arg-type]


def test_load_mesh_takes_inside_and_weld(models: Path, tmp_path: Path) -> None:
    """`load_mesh(path, inside=, weld=)` reports as the command line does."""
    path = models / "defective" / "stanford-bunny.obj"
    mesh = dexmorph.load_mesh(path)
    report = mesh.inside_report()
    cli_report = inside_report(succeeded(run("dexelize", path, "-r", "0.0016")))
    assert report == cli_report
    assert dexmorph.load_mesh(path, inside="strict").inside_report()["ran"] == "strict"
    assert dexmorph.load_mesh(path, inside="winding").inside_report()["asked"] == "winding"
    vertices, faces = unit_cube()
    soup_v, soup_f = as_soup(vertices, faces, np.random.default_rng(1))
    soup = write_obj(tmp_path / "soup.obj", soup_v, soup_f)
    welded = dexmorph.load_mesh(soup, weld=1e-5)
    assert welded.inside_report()["welded_vertices"] == len(np.unique(soup_v, axis=0)) - 8
    assert welded.inside_report()["ran"] == "strict"
    cli = inside_report(succeeded(run("dexelize", soup, "-r", "0.25", "--weld", "1e-5")))
    assert cli == welded.inside_report()
