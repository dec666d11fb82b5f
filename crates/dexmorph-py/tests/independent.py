"""An independent ray caster for the oracles: embree's multi-hit casting through trimesh.

Its crossings are counted by winding number, as dexmorph does, so self-intersecting meshes
and overlapping shells compare too.

The oracles compare dexmorph's results with manifold3d's exact meshes dexelized by dexmorph's
own dexelizer. On a sample of the rays, this module samples the exact mesh again with embree
(trimesh's `RayMeshIntersector` over `embreex`), which shares no code with dexmorph, and
compares the two samplings. `sampling_errors` checks every ray of a dexelization, with a
brute-force judge where embree differs (its multi-hit loop reports one of two coincident
triangles of overlapping shells).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
import trimesh
from trimesh.ray.ray_pyembree import RayMeshIntersector

import dexmorph

Floats = npt.NDArray[np.float64]
Ints = npt.NDArray[np.int64]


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
    order = np.lexsort((depth, index))
    r, d, t = index[order], depth[order], triangle[order]
    sign = np.where(tri.face_normals[t] @ direction < 0, 1, -1)
    # A crossing through an edge shared by two triangles may be reported by both: the second
    # of two hits of one ray at one depth, with one sign, on adjacent triangles is dropped.
    n = len(tri.faces)
    adjacent = np.sort(tri.face_adjacency, axis=1)
    adjacent_codes = adjacent[:, 0].astype(np.int64) * n + adjacent[:, 1]
    lo, hi = np.minimum(t[1:], t[:-1]), np.maximum(t[1:], t[:-1])
    twice = ((r[1:] == r[:-1]) & (d[1:] - d[:-1] <= 1e-9) & (sign[1:] == sign[:-1])
             & np.isin(lo.astype(np.int64) * n + hi, adjacent_codes))
    keep = np.concatenate([[True], ~twice])
    r, d, sign = r[keep], d[keep], sign[keep]
    # The winding number after each crossing, counted from each ray's first.
    total = np.cumsum(sign)
    first = np.searchsorted(r, r, side="left")
    winding = total - np.concatenate([[0], total])[first]
    before = winding - sign
    ends = ((before <= 0) & (winding > 0)) | ((before > 0) & (winding <= 0))
    bounds = np.searchsorted(r[ends], np.arange(len(origins) + 1), side="left")
    kept = d[ends]
    return [kept[bounds[k]:bounds[k + 1]] for k in range(len(origins))]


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


def every_ray(
    vertices: Floats, faces: npt.NDArray[np.int64], grid: dexmorph.DexelGrid
) -> list[Floats]:
    """The intervals embree finds on every ray of `grid`'s frame, as depths along its rays."""
    frame = grid.frame
    direction = np.asarray(frame.direction)
    back = float(np.ptp(vertices, axis=0).max()) + 1.0
    j, i = np.divmod(np.arange(frame.rays), frame.nu)
    origins = (np.asarray(frame.origin) + ((i + 0.5) * frame.delta)[:, None] * frame.u
               + ((j + 0.5) * frame.delta)[:, None] * frame.w - back * direction)
    tri = trimesh.Trimesh(vertices, faces, process=False)
    return [hits - back for hits in embree_intervals(tri, origins, direction)]


def differing_rays(grid: dexmorph.DexelGrid, theirs: list[Floats], tolerance: float) -> Ints:
    """The rays whose intervals differ from `theirs`.

    In number, or an endpoint by more than `tolerance`.
    """
    depths = np.asarray(grid.depths, dtype=np.float64)
    offsets = np.asarray(grid.offsets)
    out = []
    for r, hits in enumerate(theirs):
        ours = depths[offsets[r]:offsets[r + 1]]
        if len(ours) != len(hits) or (len(ours) and np.abs(ours - hits).max() > tolerance):
            out.append(r)
    return np.asarray(out, dtype=np.int64)


def grazing(vertices: Floats, faces: npt.NDArray[np.int64], frame: dexmorph.Frame,
            rays: Ints, eps: float) -> npt.NDArray[np.bool_]:
    """Whether each ray passes within `eps` of an edge of the mesh, across the rays.

    In the plane of u and w: there two samplings of the same surface may rightly differ.
    """
    origin = np.asarray(frame.origin)
    plane = (vertices - origin) @ np.stack([frame.u, frame.w]).T
    tri = trimesh.Trimesh(vertices, faces, process=False)
    a, b = plane[tri.edges_unique[:, 0]], plane[tri.edges_unique[:, 1]]
    ab = b - a
    length2 = np.maximum((ab * ab).sum(axis=1), 1e-300)
    out = np.zeros(len(rays), dtype=bool)
    for k, r in enumerate(rays):
        j, i = divmod(int(r), frame.nu)
        p = np.array([(i + 0.5) * frame.delta, (j + 0.5) * frame.delta])
        s = np.clip(((p - a) * ab).sum(axis=1) / length2, 0.0, 1.0)
        out[k] = bool((np.hypot(*(a + s[:, None] * ab - p).T) <= eps).any())
    return out


def brute_intervals(vertices: Floats, faces: npt.NDArray[np.int64], frame: dexmorph.Frame,
                    ray: int) -> Floats:
    """The intervals of positive winding number on one ray, by testing every triangle.

    The judge where embree and dexmorph differ: every triangle the ray meets counts (two
    coincident triangles of two shells both count, which embree's multi-hit loop, stepping
    past each hit, does not), at depths along the frame's rays.
    """
    origin = np.asarray(frame.origin)
    axes = np.stack([frame.u, frame.w, frame.direction]).T
    t = ((vertices - origin) @ axes)[faces]
    j, i = divmod(ray, frame.nu)
    x, y = (i + 0.5) * frame.delta, (j + 0.5) * frame.delta
    a, b, c = t[:, 0], t[:, 1], t[:, 2]
    det = (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (c[:, 0] - a[:, 0]) * (b[:, 1] - a[:, 1])
    ok = det != 0.0
    det = np.where(ok, det, 1.0)
    u = ((x - a[:, 0]) * (c[:, 1] - a[:, 1]) - (c[:, 0] - a[:, 0]) * (y - a[:, 1])) / det
    v = ((b[:, 0] - a[:, 0]) * (y - a[:, 1]) - (x - a[:, 0]) * (b[:, 1] - a[:, 1])) / det
    met = ok & (u >= 0.0) & (v >= 0.0) & (u + v <= 1.0)
    depth = (a[:, 2] + u * (b[:, 2] - a[:, 2]) + v * (c[:, 2] - a[:, 2]))[met]
    # In the frame's right-handed (u, w, direction) axes, a positive det is a triangle whose
    # normal points along the ray: the ray leaves by its front (-1).
    sign = np.where(det[met] > 0, -1, 1)
    if len(depth) == 0:
        return depth
    order = np.argsort(depth, kind="stable")
    depth, sign = depth[order], sign[order]
    # Crossings at one depth (to rounding) count together: an entry and an exit there cancel.
    new = np.concatenate([[True], np.diff(depth) > 1e-9 * (1.0 + np.abs(depth[1:]))])
    group = np.cumsum(new) - 1
    depth, sign = depth[new], np.bincount(group, weights=sign).astype(np.int64)
    winding = np.cumsum(sign)
    before = winding - sign
    return depth[((before <= 0) & (winding > 0)) | ((before > 0) & (winding <= 0))]


def sampling_errors(
    vertices: Floats,
    faces: npt.NDArray[np.int64],
    grid: dexmorph.DexelGrid,
    tolerance: float,
    *,
    edge: float,
    theirs: list[Floats] | None = None,
) -> list[str]:
    """Every ray of `grid` (dexmorph's sampling of the mesh) that is wrong, one line each.

    Compared with another caster's intervals on every ray of the frame (`theirs`; embree's by
    default), endpoints within `tolerance`. Where the two differ, a ray passing within `edge`
    of an edge of the mesh may rightly differ (`grazing`); any other is judged by testing
    every triangle (`brute_intervals`), and is wrong when that differs from ours too.
    """
    if theirs is None:
        theirs = every_ray(vertices, faces, grid)
    differ = differing_rays(grid, theirs, tolerance)
    near_edge = grazing(vertices, faces, grid.frame, differ, edge)
    depths = np.asarray(grid.depths, dtype=np.float64)
    offsets = np.asarray(grid.offsets)
    out = []
    for r in differ[~near_edge]:
        truth = brute_intervals(vertices, faces, grid.frame, int(r))
        ours = depths[offsets[r]:offsets[r + 1]]
        if len(truth) != len(ours) or (len(ours) and np.abs(truth - ours).max() > tolerance):
            out.append(f"ray {r}: ours {ours.round(6).tolist()}, every triangle tested "
                       f"{truth.round(6).tolist()}, the other caster "
                       f"{theirs[r].round(6).tolist()}")
    return out
