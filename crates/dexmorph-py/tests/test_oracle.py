"""Dexelization against ray casting by trimesh, on a real model.

For every ray of the grid, trimesh casts the same ray (from before the model, along the
frame's direction) and reports every hit. The solid is where the winding number is positive,
so the hits are resolved the same way from their own triangles' orientation: a hit on a
triangle facing the ray enters (+1), one facing away leaves (-1), and the endpoints
are where the running count starts or stops being positive. Those must equal the grid's
interval endpoints to within 1e-4 of the model's extent, on every ray but those passing
within 1e-6 of the extent of an edge (`independent.grazing`) or where testing every triangle
(`independent.brute_intervals`) sides with the grid.

The raw hit lists are compared as well, for the record: they differ from the intervals
where the model's surface intersects itself (overlapping or folded parts), since there
hits do not alternate between entering and leaving.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import pytest
import trimesh
from trimesh.ray.ray_pyembree import RayMeshIntersector as EmbreeIntersector
from trimesh.ray.ray_triangle import RayMeshIntersector as ExactIntersector

import dexmorph

import independent

RAYS_ACROSS = 200
INTERSECTORS = {"trimesh.ray.ray_triangle": ExactIntersector, "embree": EmbreeIntersector}


@pytest.fixture(scope="module")
def cow(models: Path) -> tuple[dexmorph.Mesh, trimesh.Trimesh]:
    """cow.obj, as our mesh and as a trimesh of the same welded vertices and triangles."""
    mesh = dexmorph.load_mesh(models / "organic" / "cow.obj")
    oracle = trimesh.Trimesh(np.array(mesh.vertices), np.array(mesh.faces), process=False)
    return mesh, oracle


def split(
    ray_index: npt.NDArray[np.int64], values: npt.NDArray[Any], rays: int
) -> list[npt.NDArray[Any]]:
    """`values` grouped by ray, in their order (which must already be sorted by ray)."""
    bounds = np.searchsorted(ray_index, np.arange(rays + 1))
    return [values[bounds[r] : bounds[r + 1]] for r in range(rays)]


def agreement(ours: list[npt.NDArray[Any]], theirs: list[npt.NDArray[Any]], tol: float) -> float:
    """The fraction of rays whose endpoint lists have one length and agree within `tol`."""
    same = [len(a) == len(b) and bool(np.all(np.abs(a - b) <= tol)) for a, b in zip(ours, theirs)]
    return float(np.mean(same))


@pytest.mark.parametrize("intersector", sorted(INTERSECTORS))
@pytest.mark.parametrize("direction", ["z", "x", (0.3, -0.5, 0.8)], ids=["z", "x", "oblique"])
def test_cow_matches_ray_casting(
    cow: tuple[dexmorph.Mesh, trimesh.Trimesh],
    direction: dexmorph.Direction,
    intersector: str,
    measured: dict[str, str],
) -> None:
    """Every ray's intervals equal trimesh's hits on cow.obj (acceptance criterion)."""
    mesh, oracle = cow
    extent = float(np.ptp(np.array(mesh.bbox), axis=0).max())
    grid = mesh.dexelize(extent / RAYS_ACROSS, direction)
    frame = grid.frame
    tol = 1e-4 * extent

    # Every ray of the frame, starting well before the model.
    t0 = grid.domain[0] - 0.1 * extent
    v = np.array(frame.direction)
    j, i = np.divmod(np.arange(frame.rays), frame.nu)
    origins = (
        np.array(frame.origin)
        + np.outer((i + 0.5) * frame.delta, frame.u)
        + np.outer((j + 0.5) * frame.delta, frame.w)
        + t0 * v
    )
    np.testing.assert_allclose(origins[frame.nu + 1], frame.point(1, 1, t0), atol=1e-12)
    locations, ray_index, triangle = INTERSECTORS[intersector](oracle).intersects_location(
        origins, np.tile(v, (frame.rays, 1)), multiple_hits=True
    )
    depth = t0 + np.einsum("ij,j->i", locations - origins[ray_index], v)
    enters = oracle.face_normals[triangle] @ v < 0
    # By ray, then depth, entries first at equal depth (as the core orders them).
    order = np.lexsort((~enters, depth, ray_index))
    ray_index, depth, step = ray_index[order], depth[order], np.where(enters[order], 1, -1)

    resolved = []
    for d, s in zip(split(ray_index, depth, frame.rays), split(ray_index, step, frame.rays)):
        after = np.cumsum(s)
        resolved.append(d[(after > 0) != (after - s > 0)])
    raw = split(ray_index, depth, frame.rays)
    ours = [grid.ray(r).astype(np.float64) for r in range(frame.rays)]

    vertices, faces = np.asarray(oracle.vertices), np.asarray(oracle.faces)
    wrong = independent.sampling_errors(vertices, faces, grid, tol, edge=1e-6 * extent,
                                        theirs=resolved)
    key = f"cow.obj {frame.rays} rays along {direction}, {intersector}"
    measured[key] = (
        f"{agreement(ours, resolved, tol):.5f} of rays agree with winding-resolved hits "
        f"({len(wrong)} wrong after the edge and triangle checks), "
        f"{agreement(ours, raw, tol):.5f} with raw hits"
    )
    assert not wrong, f"{len(wrong)} rays wrong, first {wrong[:1]}: {measured[key]}"
    assert np.mean([len(r) > 0 for r in ours]) > 0.2, "too few rays meet the model"
