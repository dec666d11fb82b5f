"""Meshes of dexel grids (`DexelGrid.to_mesh`) checked by trimesh and by re-dexelizing them.

The mesh is marching cubes on the lattice of the ray centres and the depth cells' centres
(depth (m + 1/2) delta on every ray), with the vertices on the rays at the interval endpoints.
What the tests expect follows from that construction, computed here from the grid's arrays:

- Runs: an interval holding no level centre is lost; consecutive kept intervals of a ray whose
  gap holds no level centre merge. Re-dexelizing the mesh in the grid's own frame gives back
  exactly these runs: every ray is a lattice line, the mesh meets it only at its vertices
  there, and those are the runs' endpoints, kept 1/1024 of a step inside their lattice edge.
  So per ray the interval count is the runs' count and the endpoints agree within delta/1024
  (far inside the one delta asked for); the rays that differ from the grid are exactly the
  rays with a lost interval or a closed gap, counted and reported.
- Volume: the mesh's solid and the runs' dexel volume agree outside the lattice cubes whose
  corners differ, each of volume delta^3, and each such cube holds at least one triangle: the
  volumes differ by at most (triangles) * delta^3. Measured errors are far smaller; the worst
  ratio to the bound is reported.
"""

from __future__ import annotations

from pathlib import Path
from typing import NamedTuple

import numpy as np
import numpy.typing as npt
import pytest
import trimesh

import dexmorph

#: Every closed model (the models README: featuretype.3MF is the one open cad model).
CLOSED = [
    "organic/cheburashka.obj",
    "organic/cow.obj",
    "organic/fandisk.obj",
    "organic/homer.obj",
    "organic/rocker-arm.obj",
    "cad/1002_tray_bottom.STL",
    "cad/20mm-xyz-cube.stl",
    "cad/7_8ths_cube.stl",
    "cad/Rose_Leaves.stl",
    "cad/angle_block.STL",
    "cad/box.STL",
    "cad/cylinder.stl",
    "cad/featuretype.STL",
    "cad/idler_riser.STL",
    "cad/octagonal_pocket.stl",
    "cad/origin_inside.STL",
    "cad/plate_holes.STL",
    "cad/pyramids.3mf",
    "cad/round.stl",
    "cad/servo.stl",
    "cad/torus.STL",
    "cad/unit_cube.STL",
    "cad/unit_sphere.STL",
]

#: Rays across the largest extent of each model.
RAYS_ACROSS = 250

#: How far inside its lattice edge every vertex is kept, in steps (the core's EDGE_MARGIN).
EDGE_MARGIN = 1.0 / 1024.0

Floats = npt.NDArray[np.float64]
Ints = npt.NDArray[np.int64]


class Runs(NamedTuple):
    """The intervals the lattice keeps, as CSR arrays, and what it left out."""

    offsets: Ints
    depths: Floats
    lost: int
    lost_volume: float
    filled: int
    filled_volume: float
    changed_rays: int


def lattice_runs(grid: dexmorph.DexelGrid) -> Runs:
    """The runs of every ray (see the module docstring), computed with numpy."""
    delta = grid.frame.delta
    offsets = np.asarray(grid.offsets, dtype=np.int64)
    d = np.asarray(grid.depths, dtype=np.float64)
    a, b = d[0::2], d[1::2]
    ray = np.repeat(np.arange(grid.frame.rays), np.diff(offsets) // 2)
    k0 = np.ceil(a / delta - 0.5)
    k1 = np.floor(b / delta - 0.5)
    kept = k0 <= k1
    lost_volume = float(np.sum((b - a)[~kept])) * delta * delta
    ray, a, b, k0, k1 = ray[kept], a[kept], b[kept], k0[kept], k1[kept]
    # A kept interval merges with the previous kept one of its ray when the gap holds no level.
    merge = np.zeros(len(a), dtype=bool)
    merge[1:] = (ray[1:] == ray[:-1]) & (k0[1:] <= k1[:-1] + 1)
    filled_volume = float(np.sum((a[1:] - b[:-1])[merge[1:]])) * delta * delta
    starts = np.flatnonzero(~merge)
    ends = np.append(starts[1:], len(a)) - 1
    run_ray = ray[starts]
    depths = np.empty(2 * len(starts))
    depths[0::2], depths[1::2] = a[starts], b[ends]
    counts = np.bincount(run_ray, minlength=grid.frame.rays)
    run_offsets = np.concatenate([[0], np.cumsum(2 * counts)])
    changed = np.zeros(grid.frame.rays, dtype=bool)
    np.logical_or.at(changed, np.repeat(np.arange(grid.frame.rays), np.diff(offsets) // 2), ~kept)
    np.logical_or.at(changed, ray[merge], True)
    return Runs(
        run_offsets,
        depths,
        int(np.sum(~kept)),
        lost_volume,
        int(np.sum(merge)),
        filled_volume,
        int(np.sum(changed)),
    )


def trimesh_of(mesh: dexmorph.Mesh) -> trimesh.Trimesh:
    """The mesh as trimesh loads it by default (vertices merged, faces processed)."""
    return trimesh.Trimesh(vertices=np.asarray(mesh.vertices), faces=np.asarray(mesh.faces))


@pytest.mark.parametrize("name", CLOSED)
def test_closed_models_export_watertight_and_redexelize_to_their_runs(
    models: Path, measured: dict[str, str], name: str
) -> None:
    """Watertight, wound consistently, the volume within the bound, the runs back.

    Watertightness and winding are trimesh's; the runs come back from re-dexelizing the mesh
    in the grid's own frame.
    """
    source = dexmorph.load_mesh(models / name)
    extent = np.ptp(np.asarray(source.bbox), axis=0).max()
    delta = float(extent / RAYS_ACROSS)
    grid = source.dexelize(delta, "z", allow_unbalanced=True)
    mesh = grid.to_mesh()
    tm = trimesh_of(mesh)
    assert len(tm.faces) == len(mesh.faces), "trimesh dropped or merged faces"
    assert tm.is_watertight, name
    assert tm.is_winding_consistent, name
    assert tm.volume > 0, "faces point inward"

    runs = lattice_runs(grid)
    dexel = float(grid.stats()["volume"]) - runs.lost_volume + runs.filled_volume
    bound = len(mesh.faces) * delta**3
    error = abs(float(tm.volume) - dexel)
    assert error <= bound, f"{name}: {tm.volume} vs {dexel} (bound {bound})"
    ratio = error / bound
    worst = measured.get("export volume error / bound (worst)", "0 -")
    if ratio > float(worst.split()[0]):
        measured["export volume error / bound (worst)"] = (
            f"{ratio:.4f} {name} ({error / dexel:.2e} of the volume)"
        )

    again = mesh.dexelize_in(grid.frame)
    assert again.unbalanced_rays == 0
    np.testing.assert_array_equal(np.asarray(again.offsets), runs.offsets, err_msg=name)
    got = np.asarray(again.depths, dtype=np.float64)
    tolerance = EDGE_MARGIN * delta + 4 * np.finfo(np.float32).eps * np.abs(runs.depths)
    assert np.all(np.abs(got - runs.depths) <= tolerance), name
    share = runs.changed_rays / max(1, int(np.count_nonzero(np.diff(grid.offsets))))
    key = "export rays changed by thin intervals or gaps (worst share)"
    if share > float(measured.get(key, "0 -").split()[0]):
        measured[key] = (
            f"{share:.4f} {name} ({runs.lost} lost, {runs.filled} gaps closed, "
            f"{runs.lost_volume / dexel:.1e} and {runs.filled_volume / dexel:.1e} of the volume)"
        )


def test_decimation_keeps_the_surface_within_its_bound(models: Path) -> None:
    """Every full-mesh vertex within the bound of the decimated surface, and back.

    Distances are trimesh's closest points; every decimated vertex is a full-mesh vertex, and
    the result stays watertight and wound consistently. The XYZ cube's engraved letters are
    what a triangle must not bridge.
    """
    cases = [("cad/unit_sphere.STL", 0.025, 0.002), ("cad/unit_sphere.STL", 0.025, 0.01),
             ("cad/20mm-xyz-cube.stl", 0.2, 0.02)]
    for name, delta, error in cases:
        grid = dexmorph.load_mesh(models / name).dexelize(delta)
        full = grid.to_mesh()
        small = grid.to_mesh(decimate=error)
        tm = trimesh_of(small)
        assert tm.is_watertight
        assert tm.is_winding_consistent
        assert len(small.faces) * 4 < len(full.faces)
        _, distance, _ = trimesh.proximity.closest_point(tm, np.asarray(full.vertices))
        assert distance.max() <= error * (1 + 1e-9), distance.max()
        # Back, anywhere on the decimated surface: the samples (centroids, edge midpoints)
        # are within the bound; between them, curvature over a triangle adds a little.
        points, _ = trimesh.sample.sample_surface(tm, 20000, seed=1)
        _, back, _ = trimesh.proximity.closest_point(trimesh_of(full), points)
        assert back.max() <= 2 * error, back.max()
        known = {tuple(p) for p in np.asarray(full.vertices)}
        assert all(tuple(p) in known for p in np.asarray(small.vertices))
        assert abs(tm.volume - trimesh_of(full).volume) < 0.01 * tm.volume


def test_bad_requests_raise() -> None:
    """An empty grid has no mesh; a negative error is refused."""
    frame = dexmorph.Frame.covering([[0, 0, 0], [1, 1, 1]], "z", 0.5)
    offsets = np.zeros(frame.rays + 1, dtype=np.int64)
    empty = dexmorph.DexelGrid.from_arrays(frame, (0.0, 1.0), offsets, [])
    with pytest.raises(dexmorph.DexmorphError, match="no triangles"):
        empty.to_mesh()
    box = dexmorph.Mesh(
        [[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0], [0, 0, 1], [1, 0, 1], [0, 1, 1], [1, 1, 1]],
        [
            [0, 2, 3], [0, 3, 1], [4, 5, 7], [4, 7, 6], [0, 1, 5], [0, 5, 4],
            [2, 6, 7], [2, 7, 3], [0, 4, 6], [0, 6, 2], [1, 3, 7], [1, 7, 5],
        ],
    )
    grid = box.dexelize(0.1)
    with pytest.raises(dexmorph.DexmorphError, match="decimation error -1"):
        grid.to_mesh(decimate=-1.0)
    mesh = grid.to_mesh()
    assert trimesh_of(mesh).is_watertight
    assert abs(trimesh_of(mesh).volume - 1.0) < 0.05
