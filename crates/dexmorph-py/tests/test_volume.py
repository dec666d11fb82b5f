"""Dexel volumes against trimesh's volumes of the same meshes.

The dexel volume is exact along each ray and samples the projection plane at the cell
centres, so it can only be wrong inside cells whose column the surface crosses. Two
tolerances follow from that.

- A bound: a point where the dexel volume and the solid disagree is within half a cell
  diagonal, delta / sqrt(2), of the surface (the horizontal segment to its cell's ray
  crosses the surface), so the volume error is at most that of a shell of thickness
  sqrt(2) delta around the surface: sqrt(2) * area * delta.
- A statistical tolerance for smooth (organic) shapes: the error of cell k is at most
  delta^2 times the oscillation of the column length L over the cell, estimated from the
  neighbouring rays; on a curved surface the signs of these errors vary from cell to cell
  like independent draws, so the total is within 4 sigma, sigma = delta^2 sqrt(sum osc_k^2).
  (Flat faces parallel to the rays make cell errors correlated, so CAD models only get the
  bound.)
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import numpy.typing as npt
import pytest
import trimesh

import dexmorph

import independent

SMOOTH = [
    "cad/unit_sphere.STL",
    "cad/torus.STL",
    "organic/cow.obj",
    "organic/fandisk.obj",
    "organic/homer.obj",
    "organic/cheburashka.obj",
    "organic/rocker-arm.obj",
]
CAD = [
    "cad/20mm-xyz-cube.stl",
    "cad/box.STL",
    "cad/cylinder.stl",
    "cad/servo.stl",
    "cad/plate_holes.STL",
    "cad/unit_cube.STL",
]
DIRECTIONS: list[dexmorph.Direction] = ["z", "x", (1.0, 2.0, 3.0)]


def column_lengths(grid: dexmorph.DexelGrid) -> npt.NDArray[np.float64]:
    """The total interval length of every ray, as an (nw, nu) image."""
    depths = grid.depths.astype(np.float64)
    running = np.concatenate([[0.0], np.cumsum(depths[1::2] - depths[0::2])])
    pairs = grid.offsets // 2
    frame = grid.frame
    lengths = running[pairs[1:]] - running[pairs[:-1]]
    return np.asarray(lengths, dtype=np.float64).reshape(frame.nw, frame.nu)


def sigma(grid: dexmorph.DexelGrid) -> float:
    """delta^2 sqrt(sum osc_k^2), the oscillation of L estimated from the 4 neighbours."""
    lengths = column_lengths(grid)
    padded = np.pad(lengths, 1)
    h, w = lengths.shape
    osc = np.zeros_like(lengths)
    for di, dj in [(0, 1), (1, 0), (0, -1), (-1, 0)]:
        neighbour = padded[1 + di : 1 + di + h, 1 + dj : 1 + dj + w]
        osc = np.maximum(osc, np.abs(neighbour - lengths))
    return grid.frame.delta**2 * float(np.sqrt(np.sum(osc**2)))


def load(models: Path, name: str) -> tuple[dexmorph.Mesh, trimesh.Trimesh, float]:
    """Our mesh, trimesh's, and the resolution of 200 rays across the largest extent."""
    mesh = dexmorph.load_mesh(models / name)
    oracle = trimesh.load_mesh(models / name, process=True)
    assert oracle.is_watertight
    extent = float(np.ptp(np.array(mesh.bbox), axis=0).max())
    return mesh, oracle, extent / 200


@pytest.mark.parametrize("direction", DIRECTIONS, ids=["z", "x", "oblique"])
@pytest.mark.parametrize("name", SMOOTH)
def test_smooth_volume(models: Path, name: str, direction: dexmorph.Direction) -> None:
    """Dexel volumes of smooth models are within 4 sigma of trimesh's."""
    mesh, oracle, resolution = load(models, name)
    grid = mesh.dexelize(resolution, direction)
    error = grid.stats()["volume"] - oracle.volume  # type: ignore[operator]
    assert abs(error) <= 4 * sigma(grid), f"error {error:.3e}, sigma {sigma(grid):.3e}"
    assert abs(error) <= np.sqrt(2) * oracle.area * resolution


@pytest.mark.parametrize("name", CAD + SMOOTH)
def test_volume_within_the_shell_bound(models: Path, name: str) -> None:
    """Dexel volumes of watertight models are within the shell bound; every ray is right.

    The shell bound is loose on thin parts (a plate's area times delta is much of its
    volume), so the sampling itself is checked against an independent one on every ray of
    the frame (`independent.sampling_errors`: embree, and every triangle tested where embree
    differs), endpoints within 1e-5 of the extent: a ray's symmetric difference with the
    exact one is that small, or the ray grazes an edge.
    """
    mesh, oracle, resolution = load(models, name)
    extent = float(np.ptp(np.array(mesh.bbox), axis=0).max())
    vertices, faces = np.asarray(mesh.vertices), np.asarray(mesh.faces)
    for direction in DIRECTIONS:
        grid = mesh.dexelize(resolution, direction)
        error = grid.stats()["volume"] - oracle.volume  # type: ignore[operator]
        bound = np.sqrt(2) * oracle.area * resolution
        assert abs(error) <= bound, f"{direction}: error {error:.3e}, bound {bound:.3e}"
        wrong = independent.sampling_errors(vertices, faces, grid, 1e-5 * extent,
                                            edge=1e-6 * extent)
        assert not wrong, f"{direction}: {len(wrong)} rays wrong, first {wrong[0]}"


@pytest.mark.parametrize("name", ["cad/plate_holes.STL", "cad/box.STL"])
def test_the_sampling_check_rejects_one_wrong_ray(models: Path, name: str) -> None:
    """`independent.sampling_errors` fails a dexelization with a single ray wrong.

    On the plate (where the shell bound is loosest) and on box.STL's overlapping shells
    (where embree is wrong on 1.9 % of the rays): the ray with the longest run inside, its
    intervals dropped, or its last endpoint moved by 1e-4 of the extent.
    """
    mesh, _, resolution = load(models, name)
    extent = float(np.ptp(np.array(mesh.bbox), axis=0).max())
    vertices, faces = np.asarray(mesh.vertices), np.asarray(mesh.faces)
    grid = mesh.dexelize(resolution, (1.0, 2.0, 3.0))
    offsets = np.asarray(grid.offsets, dtype=np.int64)
    depths = np.asarray(grid.depths)
    length = column_lengths(grid).ravel()
    ray = int(np.argmax(length))
    dropped = np.concatenate([depths[: offsets[ray]], depths[offsets[ray + 1]:]])
    fewer = offsets.copy()
    fewer[ray + 1:] -= offsets[ray + 1] - offsets[ray]
    moved = depths.copy()
    moved[offsets[ray + 1] - 1] += np.float32(1e-4 * extent)
    span = (float(depths.min()), float(depths.max()) + 1e-4 * extent)
    for label, (o, d) in {"dropped": (fewer, dropped), "moved": (offsets, moved)}.items():
        wrong = dexmorph.DexelGrid.from_arrays(grid.frame, span, o.astype(np.uint32), d)
        found = independent.sampling_errors(vertices, faces, wrong, 1e-5 * extent,
                                            edge=1e-6 * extent)
        assert [f.split(":")[0] for f in found] == [f"ray {ray}"], (label, found)


def test_mesh_volume_matches_trimesh(models: Path) -> None:
    """The mesh volume of info() equals trimesh's."""
    for name in SMOOTH + CAD:
        mesh, oracle, _ = load(models, name)
        assert mesh.info()["volume"] == pytest.approx(oracle.volume, rel=1e-9), name


def test_dexel_bbox_is_the_cells_around_the_model(models: Path) -> None:
    """The grid's bbox is the model's, to within one cell across the rays."""
    mesh, oracle, resolution = load(models, "organic/cow.obj")
    bbox = np.array(mesh.dexelize(resolution).stats()["bbox"])
    # Along the rays the endpoints lie on the surface, so inside the model's depth range;
    # across them, whole cells make the box differ by less than one cell.
    assert oracle.bounds[0, 2] - 1e-5 <= bbox[0, 2] < bbox[1, 2] <= oracle.bounds[1, 2] + 1e-5
    assert np.all(np.abs(bbox - oracle.bounds) <= resolution)
