"""The broken-mesh tests' independent oracle: libigl's exact generalized winding number.

The solid of a triangle soup is where its generalized winding number w (Jacobson et al. 2013,
the sum of the triangles' signed solid angles over 4 pi) is at least 1/2. This module measures
that solid's volume by Monte Carlo, sharing no code with dexmorph: the mesh is read by trimesh
(`process=False`, then its duplicate vertices merged), libigl's exact `igl.winding_number` is
evaluated at `POINTS` seeded uniform random points of the mesh's bounding box, and the volume is
the inside fraction p times the box's volume, with the standard error
`box volume * sqrt(p (1 - p) / N)`.

Evaluating it costs (triangles x points) solid angles, about 30 s on two cores for all the
defective models: the results are stored in `fixtures/winding_oracle.json`, each with the
SHA-256 of its model file, the points, the seed and libigl's version. `stored_volume` reads a
stored result whose key still matches and computes the others again (`python winding_oracle.py`
rewrites the file: `make fixtures`).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import math
import sys
from dataclasses import asdict, dataclass
from importlib.metadata import version
from pathlib import Path

import igl
import numpy as np
import numpy.typing as npt
import trimesh

#: Random points per model.
POINTS = 20_000
#: Seed of the points (numpy's default generator).
SEED = 16
#: The stored results.
FIXTURE = Path(__file__).resolve().parent / "fixtures" / "winding_oracle.json"

Floats = npt.NDArray[np.float64]
Ints = npt.NDArray[np.int64]


@dataclass(frozen=True)
class WindingVolume:
    """The volume where w >= 1/2, by Monte Carlo over the mesh's bounding box."""

    #: Points of the box sampled.
    points: int
    #: Of them, how many had w >= 1/2.
    inside: int
    #: The bounding box sampled, [[xmin, ymin, zmin], [xmax, ymax, zmax]].
    box: list[list[float]]

    @property
    def box_volume(self) -> float:
        """The volume of the sampled box."""
        lo, hi = np.asarray(self.box, dtype=np.float64)
        return float(np.prod(hi - lo))

    @property
    def fraction(self) -> float:
        """The inside fraction p of the points."""
        return self.inside / self.points

    @property
    def volume(self) -> float:
        """The estimated volume, p times the box's volume."""
        return self.fraction * self.box_volume

    @property
    def error(self) -> float:
        """The estimate's standard error, box volume * sqrt(p (1 - p) / N)."""
        p = self.fraction
        return self.box_volume * math.sqrt(p * (1.0 - p) / self.points)


def load_arrays(path: Path) -> tuple[Floats, Ints]:
    """The mesh of a file as trimesh reads it: float64 vertices and int64 faces.

    Every body of the file, placed and concatenated, unprocessed but for merging vertices at
    one position. A mesh that trimesh finds closed but not consistently wound (the winding
    number of such a mesh is not the solid meant) is oriented by trimesh first: each body
    consistently wound, then outward (`trimesh.repair.fix_normals`, one body at a time).
    """
    loaded = trimesh.load(path, process=False, skip_materials=True)
    tri = loaded.to_mesh() if isinstance(loaded, trimesh.Scene) else loaded
    tri.merge_vertices()
    if tri.is_watertight and not tri.is_winding_consistent:
        trimesh.repair.fix_normals(tri, multibody=True)
    vertices = np.ascontiguousarray(tri.vertices, dtype=np.float64)
    faces = np.ascontiguousarray(tri.faces, dtype=np.int64)
    return vertices, faces


def winding_numbers(vertices: Floats, faces: Ints, points: Floats) -> Floats:
    """The exact generalized winding number at each point, by libigl."""
    return np.asarray(igl.winding_number(vertices, faces, np.ascontiguousarray(points)))


def winding_volume(
    vertices: Floats, faces: Ints, points: int = POINTS, seed: int = SEED
) -> WindingVolume:
    """The volume where w >= 1/2, from `points` seeded random points of the bounding box."""
    lo, hi = vertices.min(axis=0), vertices.max(axis=0)
    sample = lo + (hi - lo) * np.random.default_rng(seed).random((points, 3))
    inside = int(np.count_nonzero(winding_numbers(vertices, faces, sample) >= 0.5))
    return WindingVolume(points=points, inside=inside, box=[lo.tolist(), hi.tolist()])


def file_key(path: Path) -> str:
    """The SHA-256 of a model file's bytes."""
    return hashlib.sha256(path.read_bytes()).hexdigest()


def stored() -> dict[str, dict[str, object]]:
    """The stored results, by model path relative to the models folder."""
    if not FIXTURE.exists():
        return {}
    return json.loads(FIXTURE.read_text())["models"]  # type: ignore[no-any-return]


def _from_entry(entry: dict[str, object], sha256: str) -> WindingVolume | None:
    """A stored result if it was made from this file with today's points and seed."""
    if (entry.get("sha256"), entry.get("points"), entry.get("seed")) != (sha256, POINTS, SEED):
        return None
    return WindingVolume(
        points=int(entry["points"]),  # type: ignore[call-overload]
        inside=int(entry["inside"]),  # type: ignore[call-overload]
        box=entry["box"],  # type: ignore[arg-type]
    )


def stored_volume(models: Path, name: str) -> WindingVolume:
    """The oracle's volume of `models / name`: stored if its key matches, else computed."""
    path = models / name
    found = _from_entry(stored().get(name, {}), file_key(path))
    if found is not None:
        return found
    return winding_volume(*load_arrays(path))


def main() -> None:
    """Computes the oracle for every model of the given folders and rewrites the fixture."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--models", type=Path, required=True, help="the shared models folder")
    parser.add_argument("folders", nargs="*", default=["defective"], help="folders to measure")
    args = parser.parse_args()
    entries: dict[str, dict[str, object]] = {}
    for folder in args.folders:
        for path in sorted((args.models / folder).iterdir()):
            name = f"{folder}/{path.name}"
            result = winding_volume(*load_arrays(path))
            entries[name] = {"sha256": file_key(path), "seed": SEED, **asdict(result),
                             "volume": result.volume, "standard_error": result.error}
            print(f"{name}: {result.volume:.6g} +- {result.error:.3g}", flush=True)
    text = json.dumps({"igl": version("libigl"), "made_by": "make fixtures "
                       "(crates/dexmorph-py/tests/winding_oracle.py)", "models": entries},
                      indent=1, sort_keys=True)
    FIXTURE.write_text(text + "\n")
    print(f"{len(entries)} models in {FIXTURE}")


if __name__ == "__main__":
    sys.exit(main())
