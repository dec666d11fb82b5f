"""Measuring an offset against manifold3d's exact Minkowski sum and difference.

See test_offset_oracle.py for what is measured and asserted.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import manifold3d
import numpy as np
import numpy.typing as npt
import trimesh
from scipy.spatial import cKDTree

import dexmorph

import dexels

Floats = npt.NDArray[np.float64]

#: Largest extent of the models, in mm, and the resolution and radius of the offsets.
EXTENT = 64.0
DELTA = 0.1
RADIUS = 1.0
#: Distances to a dexel volume are searched this many columns around (then capped).
FAR = 16


def volume(grid: dexmorph.DexelGrid) -> float:
    """The volume of a grid."""
    return float(grid.stats()["volume"])  # type: ignore[arg-type]


@dataclass
class Model:
    """A model scaled to EXTENT: as our mesh, as a trimesh and as a manifold."""

    name: str
    mesh: dexmorph.Mesh
    tri: trimesh.Trimesh
    manifold: manifold3d.Manifold


def load(models: Path, name: str) -> Model:
    """`organic/name` scaled about the origin so that its largest extent is EXTENT."""
    src = dexmorph.load_mesh(models / "organic" / name)
    vertices = np.array(src.vertices)
    vertices *= EXTENT / np.ptp(vertices, axis=0).max()
    faces = np.array(src.faces, dtype=np.int64)
    manifold = manifold3d.Manifold(
        manifold3d.Mesh64(vert_properties=vertices, tri_verts=faces.astype(np.uint64))
    )
    assert manifold.status() == manifold3d.Error.NoError, manifold.status()
    return Model(
        name,
        dexmorph.Mesh(vertices, faces),
        trimesh.Trimesh(vertices, faces, process=False),
        manifold,
    )


@dataclass
class Measured:
    """Deviations of one offset from the exact one, in units of DELTA unless said."""

    #: Our endpoints outside / inside the exact solid: largest distance to its surface.
    excess: float
    deficit: float
    #: Mean distance of our endpoints to the exact surface (on a random sample).
    mean: float
    #: Exact endpoints outside / inside our dexel volume P: largest distance to P / to the
    #: complement of P (to the boundary of P, either way), and the mean over all.
    back_out: float
    back_in: float
    back_mean: float
    #: Sampling terms of the input in the output frame: largest distance from a point of the
    #: mesh's surface outside (inside) its dexel volume to that volume (to its complement).
    s_in: float
    s_out: float
    #: The lattice path's lateral rounding and depth sweep (dexels.lattice_errors).
    lattice: float
    sweep: float
    resamplings: int
    methods: set[str]
    #: Fraction of the rays meeting either solid whose interval counts agree.
    count_match: float
    #: Volume of the symmetric difference of our grid and the exact one in its frame, and
    #: the exact volume (mm^3).
    symmetric_difference: float
    exact_volume: float
    #: dexmorph's report of the offset.
    report: dexmorph.OffsetReport
    seconds_ours: float
    seconds_manifold: float
    exact_clipped: int

    @property
    def largest(self) -> float:
        """The largest distance of one of our endpoints to the exact surface."""
        return max(self.excess, self.deficit)


def surface_points(tri: trimesh.Trimesh, samples: int, spacing: float) -> Floats:
    """Points of a mesh's surface.

    Its vertices, points every `spacing` along every edge (sharp features live on edges,
    where random points never fall) and `samples` random points on the triangles.
    """
    edges = tri.edges_unique
    a, b = tri.vertices[edges[:, 0]], tri.vertices[edges[:, 1]]
    steps = np.maximum(np.ceil(np.linalg.norm(b - a, axis=1) / spacing).astype(np.int64), 1)
    edge = np.repeat(np.arange(len(edges)), steps)
    start = np.repeat(np.cumsum(steps) - steps, steps)
    s = ((np.arange(len(edge)) - start + 0.5) / steps[edge])[:, None]
    on_edges = a[edge] * (1 - s) + b[edge] * s
    random_points, _ = trimesh.sample.sample_surface(tri, samples, seed=7)
    return np.concatenate([tri.vertices, on_edges, random_points])


def sampling_terms(model: Model, frame: dexmorph.Frame, samples: int) -> tuple[float, float]:
    """The sampling terms (s_in, s_out) of the model in `frame`, in mm.

    How far points of the model's surface (`surface_points`, every delta / 4 along the
    edges) are from its dexel volume in `frame` (those outside it) and from the volume's
    complement (those inside it).
    """
    grid = model.mesh.dexelize_in(frame)
    rays = dexels.rays_of(grid)
    p = surface_points(model.tri, samples, frame.delta / 4)
    x, y, t = dexels.local(frame, p)
    i, j = np.floor(x).astype(np.int64), np.floor(y).astype(np.int64)
    inside = dexels.inside(rays, i, j, t)
    d = dexels.distance_to_boundary(rays, x, y, t, far=FAR)
    return float(d[~inside].max(initial=0.0)), float(d[inside].max(initial=0.0))


def largest_distance(tri: trimesh.Trimesh, p: Floats, upper: Floats) -> float:
    """The exact largest distance from points `p` to the surface `tri`.

    Given an upper bound of each distance, closest points are computed in decreasing order
    of the bound until the next bound cannot beat the largest distance found.
    """
    order = np.argsort(-upper)
    best = 0.0
    for start in range(0, len(order), 8192):
        chunk = order[start : start + 8192]
        if upper[chunk[0]] <= best:
            break
        _, d, _ = trimesh.proximity.closest_point(tri, p[chunk])
        best = max(best, float(d.max()))
    return best


def measure(
    model: Model,
    family: dexmorph.ShapeName,
    op: dexmorph.OperationName,
    method: dexmorph.MethodName = "dexel",
) -> Measured:
    """Offsets `model` by `family` at RADIUS both ways and measures the difference."""
    start = time.perf_counter()
    ours, report = dexmorph.offset(
        model.mesh, [(op, RADIUS)], DELTA, shape=family, method=method, report=True
    )
    seconds_ours = time.perf_counter() - start
    zonotope = manifold3d.Manifold.hull_points(
        dexmorph.Zonotope.from_generators(report["operations"][0]["generators"]).vertices()
    )
    start = time.perf_counter()
    if op == "dilate":
        exact = model.manifold.minkowski_sum(zonotope)
    else:
        exact = model.manifold.minkowski_difference(zonotope)
    seconds_manifold = time.perf_counter() - start
    mesh64 = exact.to_mesh64()
    vertices = np.asarray(mesh64.vert_properties)[:, :3]
    faces = np.asarray(mesh64.tri_verts, dtype=np.int64)
    exact_tri = trimesh.Trimesh(vertices, faces, process=False)
    frame = ours.frame
    theirs = dexmorph.Mesh(vertices, faces).dexelize_in(frame)

    counts_ours = np.diff(np.asarray(ours.offsets))
    counts_theirs = np.diff(np.asarray(theirs.offsets))
    met = (counts_ours > 0) | (counts_theirs > 0)
    count_match = float(np.mean(counts_ours[met] == counts_theirs[met]))

    # Our endpoints against the exact surface; which side from the exact grid on the same ray
    # (exact at the ray centres).
    i, j, t = dexels.endpoints(ours)
    p = dexels.points(frame, i, j, t)
    ie, je, te = dexels.endpoints(theirs)
    q = dexels.points(frame, ie, je, te)
    upper, _ = cKDTree(q).query(p)  # exact endpoints lie on the exact surface
    inside_exact = dexels.inside(dexels.rays_of(theirs), i, j, t)
    excess = largest_distance(exact_tri, p[~inside_exact], upper[~inside_exact])
    deficit = largest_distance(exact_tri, p[inside_exact], upper[inside_exact])
    rng = np.random.default_rng(1)
    sample = rng.choice(len(p), size=min(len(p), 5000), replace=False)
    _, d, _ = trimesh.proximity.closest_point(exact_tri, p[sample])
    mean = float(d.mean())

    x, y, tq = dexels.local(frame, q)
    our_rays = dexels.rays_of(ours)
    back = dexels.distance_to_boundary(our_rays, x, y, tq, far=FAR)
    back_inside = dexels.inside(our_rays, ie, je, te)

    s_in, s_out = sampling_terms(model, frame, 100_000)
    lattice, sweep = dexels.lattice_errors(report, frame)
    return Measured(
        excess=excess / DELTA,
        deficit=deficit / DELTA,
        mean=mean / DELTA,
        back_out=float(back[~back_inside].max(initial=0.0)) / DELTA,
        back_in=float(back[back_inside].max(initial=0.0)) / DELTA,
        back_mean=float(back.mean()) / DELTA,
        s_in=s_in / DELTA,
        s_out=s_out / DELTA,
        lattice=lattice / DELTA,
        sweep=sweep / DELTA,
        resamplings=report["resamplings"],
        methods={s["method"] for s in report["chain"]},
        count_match=count_match,
        symmetric_difference=volume((ours - theirs) | (theirs - ours)),
        exact_volume=volume(theirs),
        report=report,
        seconds_ours=seconds_ours,
        seconds_manifold=seconds_manifold,
        exact_clipped=theirs.clipped_triangles,
    )
