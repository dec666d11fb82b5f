"""An independent ray caster for the oracles: embree's multi-hit casting through trimesh.

Its crossings are counted by winding number, as dexmorph does, so self-intersecting meshes
and overlapping shells compare too.

The oracles compare dexmorph's results with manifold3d's exact meshes dexelized by dexmorph's
own dexelizer. On a sample of the rays, this module samples the exact mesh again with embree
(trimesh's `RayMeshIntersector` over `embreex`), which shares no code with dexmorph, and
compares the two samplings.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
import trimesh
from trimesh.ray.ray_pyembree import RayMeshIntersector

import dexmorph

Floats = npt.NDArray[np.float64]


@dataclass(frozen=True)
class Resampled:
    """How dexmorph's sampling of a mesh agrees with embree's on a sample of the rays."""

    rays: int
    #: Fraction of the sampled rays with the same number of crossings.
    same: float
    #: Largest endpoint difference on those rays (mm).
    worst: float


def embree_intervals(tri: trimesh.Trimesh, origins: Floats, direction: Floats) -> list[Floats]:
    """The endpoints of each ray's intervals of positive winding number.

    Depths from each ray's origin along `direction`; inside as dexmorph defines it: every
    crossing counts +1 where the ray enters a triangle's back side and -1 where it leaves by
    the front.
    """
    caster = RayMeshIntersector(tri)
    directions = np.broadcast_to(direction, origins.shape)
    locations, index, triangle = caster.intersects_location(
        origins, directions, multiple_hits=True
    )
    depth = (locations - origins[index]) @ direction
    sign = np.where(tri.face_normals[triangle] @ direction < 0, 1, -1)
    adjacent = {tuple(sorted(pair)) for pair in tri.face_adjacency.tolist()}
    out: list[Floats] = []
    for r in range(len(origins)):
        here = np.flatnonzero(index == r)
        here = here[np.argsort(depth[here])]
        d, s, t = depth[here], sign[here], triangle[here]
        # A crossing through an edge shared by two triangles may be reported by both.
        keep = np.ones(len(d), dtype=bool)
        for k in range(1, len(d)):
            pair = (min(t[k - 1], t[k]), max(t[k - 1], t[k]))
            keep[k] = d[k] - d[k - 1] > 1e-9 or s[k] != s[k - 1] or pair not in adjacent
        d, s = d[keep], s[keep]
        winding = np.cumsum(s)
        before = np.concatenate([[0], winding[:-1]])
        ends = ((before <= 0) & (winding > 0)) | ((before > 0) & (winding <= 0))
        out.append(d[ends])
    return out


def compare(
    vertices: Floats, faces: npt.NDArray[np.int64], grid: dexmorph.DexelGrid, rays: int,
    seed: int = 0,
) -> Resampled:
    """The `grid` dexmorph made of the mesh, against embree on `rays` random rays meeting it."""
    frame = grid.frame
    counts = np.diff(np.asarray(grid.offsets))
    met = np.flatnonzero(counts > 0)
    rng = np.random.default_rng(seed)
    chosen = rng.choice(met, size=min(rays, len(met)), replace=False)
    direction = np.asarray(frame.direction)
    # Start well before the frame's origin plane, so every crossing is ahead of the ray.
    back = float(np.ptp(vertices, axis=0).max()) + 1.0
    origins = np.array([frame.point(int(r % frame.nu), int(r // frame.nu), -back)
                        for r in chosen])
    tri = trimesh.Trimesh(vertices, faces, process=False)
    theirs = embree_intervals(tri, origins, direction)
    depths = np.asarray(grid.depths, dtype=np.float64)
    offsets = np.asarray(grid.offsets)
    same, worst = 0, 0.0
    for r, hits in zip(chosen, theirs):
        ours = depths[offsets[r]:offsets[r + 1]] + back
        if len(ours) == len(hits):
            same += 1
            worst = max(worst, float(np.abs(ours - hits).max(initial=0.0)))
    return Resampled(rays=len(chosen), same=same / max(len(chosen), 1), worst=worst)
