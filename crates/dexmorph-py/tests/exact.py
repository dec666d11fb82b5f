"""manifold3d's exact offsets for the oracles: fixtures for `make test`, a cache for the rest.

The cases `make test` runs (`FIXTURE_CASES`: an organic and a CAD model for every tool and
both operations, for each oracle) read manifold3d's results from `fixtures/exact/`
(compressed, each with the manifold3d version that made it and its seconds); `make fixtures`
(`fixtures/make_exact.py`) computes them again. Every other case computes its result with
manifold3d and keeps it in `bench-out/oracle-cache` (a stopped sweep goes on where it was).

A result is found by a key of its input: the model's vertices and faces, the operation,
manifold3d's version and the tool's generators (a fixture's stored beside its key). A fixture
made from another input is never read: a default case whose key or tool does not match the
index fails, naming the command that makes it again.
"""

from __future__ import annotations

import hashlib
import json
import time
from dataclasses import dataclass
from importlib.metadata import version
from pathlib import Path

import manifold3d
import numpy as np
import numpy.typing as npt

import families

Floats = npt.NDArray[np.float64]
Ints = npt.NDArray[np.int64]

FIXTURES = Path(__file__).resolve().parent / "fixtures" / "exact"
INDEX = FIXTURES / "index.json"
CACHE = Path(__file__).resolve().parents[3] / "bench-out" / "oracle-cache"

#: Every tool the oracles compare: the four families and the ball (the default tolerance).
TOOLS = (*families.UNIT, "ball")
OPS = ("dilate", "erode")
Case = tuple[str, str, str, str, float]


def _every_tool(models: tuple[tuple[str, str], ...], radius: float) -> tuple[Case, ...]:
    """(folder, model, tool, operation, radius) for every tool and both operations."""
    return tuple((folder, name, tool, op, radius)
                 for folder, name in models for tool in TOOLS for op in OPS)


#: test_offset_oracle.py's default cases, models scaled to 64 mm, at 2 mm (20 delta): an
#: organic model (cow, whose crevices the dexel path samples worst) and a CAD part (servo).
DEXEL_ORACLE = _every_tool((("organic", "cow.obj"), ("cad", "servo.stl")), 2.0)
#: test_mesh_path.py's: the same at 2 mm with cheburashka as the organic model (the mesh path
#: declines cow's folds), and three small CAD models by two families at 1 mm.
MESH_ORACLE = (
    *_every_tool((("organic", "cheburashka.obj"), ("cad", "servo.stl")), 2.0),
    *(("cad", name, tool, op, 1.0)
      for name in ("7_8ths_cube.stl", "cylinder.stl", "unit_sphere.STL")
      for tool in ("cube", "truncated-octahedron") for op in OPS),
)
#: test_default_bound.py's: every organic model dilated by the truncated octahedron at 1 mm.
DEFAULT_BOUND = tuple(
    ("organic", name, "truncated-octahedron", "dilate", 1.0)
    for name in ("cheburashka.obj", "cow.obj", "fandisk.obj", "homer.obj", "rocker-arm.obj")
)
#: The cases whose exact results are stored.
FIXTURE_CASES: tuple[Case, ...] = tuple(dict.fromkeys((*DEXEL_ORACLE, *MESH_ORACLE,
                                                        *DEFAULT_BOUND)))


def fixture_name(folder: str, name: str, tool: str, op: str, radius: float) -> str:
    """The file stem of a case's fixture."""
    return f"{folder}-{Path(name).stem}-{tool}-{op}-{radius:g}"


@dataclass(frozen=True)
class Exact:
    """manifold3d's result: its mesh, its seconds when it ran, and where it was read from."""

    vertices: Floats
    faces: Ints
    seconds: float
    source: str


def key(vertices: Floats, faces: Ints, op: str, generators: Floats | None = None) -> str:
    """The key of an input: a hash of its arrays, the operation and manifold3d's version.

    A fixture's key leaves the generators out (a matrix product's last bit may differ from
    one machine's BLAS to another's): they are stored beside it and compared to a tolerance.
    """
    h = hashlib.sha1(usedforsecurity=False)
    arrays = [np.asarray(vertices, np.float64), np.asarray(faces, np.int64)]
    if generators is not None:
        arrays.append(np.asarray(generators, np.float64))
    for array in arrays:
        h.update(np.ascontiguousarray(array).tobytes())
    h.update(f"{op} {version('manifold3d')}".encode())
    return h.hexdigest()


def same_tool(stored: object, generators: Floats) -> bool:
    """Whether a fixture's stored generators are `generators`, to 1e-12 of their size."""
    kept = np.asarray(stored, dtype=np.float64)
    scale = float(np.abs(generators).max(initial=1.0))
    return kept.shape == generators.shape and bool(
        np.all(np.abs(kept - generators) <= 1e-12 * scale))


def minkowski(
    shells: list[manifold3d.Manifold], whole: manifold3d.Manifold, op: str, generators: Floats
) -> tuple[Floats, Ints, float]:
    """M (+) Z or M (-) Z, Z the hull of the zonotope's vertices: vertices, faces, seconds.

    A dilation is the union of each outward shell's sum (it distributes over the union), an
    erosion the whole's difference.
    """
    zonotope = manifold3d.Manifold.hull_points(families.vertices(np.asarray(generators)))
    start = time.perf_counter()
    if op == "dilate":
        results = [shell.minkowski_sum(zonotope) for shell in shells]
    else:
        results = [whole.minkowski_difference(zonotope)]
    seconds = time.perf_counter() - start
    vertices: list[Floats] = [np.zeros((0, 3))]
    faces: list[Ints] = [np.zeros((0, 3), dtype=np.int64)]
    base = 0
    for r in results:
        mesh = r.to_mesh64()
        v = np.asarray(mesh.vert_properties)[:, :3]
        vertices.append(v)
        faces.append(np.asarray(mesh.tri_verts, dtype=np.int64) + base)
        base += len(v)
    return np.concatenate(vertices), np.concatenate(faces), seconds


def index() -> dict[str, dict[str, object]]:
    """The stored fixtures, by name."""
    if not INDEX.exists():
        return {}
    return json.loads(INDEX.read_text())["fixtures"]  # type: ignore[no-any-return]


def exact(
    shells: list[manifold3d.Manifold],
    whole: manifold3d.Manifold,
    model: tuple[Floats, Ints],
    op: str,
    generators: Floats,
    *,
    fixture: str | None = None,
) -> Exact:
    """manifold3d's exact offset of `model` (its arrays; `shells` and `whole` as manifolds).

    With `fixture` (a default case's name), from the stored fixture, which must have been made
    from this very input; else from the cache, or computed and cached.
    """
    if fixture is not None:
        entry = index().get(fixture)
        if entry is None or entry["key"] != key(*model, op) or not same_tool(
                entry["generators"], np.asarray(generators, dtype=np.float64)):
            why = "is missing" if entry is None else (
                f"was made from another input or manifold3d (this is {version('manifold3d')})")
            raise AssertionError(
                f"the exact fixture {fixture} {why}: run `make fixtures` and commit the result"
            )
        with np.load(FIXTURES / f"{fixture}.npz") as kept:
            found = Exact(kept["vertices"], kept["faces"].astype(np.int64),
                          float(entry["seconds"]), "fixture")  # type: ignore[arg-type]
        assert len(found.faces) == entry["triangles"], f"{fixture}.npz is not its index entry"
        return found
    path = CACHE / f"{key(*model, op, generators)}.npz"
    if path.exists():
        with np.load(path) as kept:
            return Exact(kept["vertices"], kept["faces"], float(kept["seconds"]), "cache")
    vertices, faces, seconds = minkowski(shells, whole, op, generators)
    CACHE.mkdir(parents=True, exist_ok=True)
    partial = path.with_suffix(".part.npz")
    np.savez(partial, vertices=vertices, faces=faces, seconds=seconds)
    partial.replace(path)
    return Exact(vertices, faces, seconds, "computed")
