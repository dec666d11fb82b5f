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
import exact
import families
import independent

Floats = npt.NDArray[np.float64]

#: Largest extent of the models, in mm, and the resolution and radius of the offsets.
EXTENT = 64.0
DELTA = 0.1
RADIUS = 1.0
#: Distances to a dexel volume are searched this many columns around (then capped).
FAR = 16
#: Rays of each exact result sampled again by embree (independent.compare).
INDEPENDENT_RAYS = 2000
#: Endpoints (ours, and the exact ones) a wrong answer is judged on: drawn at random.
MUTATION_POINTS = 20_000
#: A regression floor, not a derived bound: the fraction of rays whose interval counts agree
#: (0.85 for rocker-arm and the truncated octahedron to 0.998 when this test was written).
COUNT_MATCH_FLOOR = 0.8


def volume(grid: dexmorph.DexelGrid) -> float:
    """The volume of a grid."""
    return float(grid.stats()["volume"])  # type: ignore[arg-type]


@dataclass
class Model:
    """A model scaled to EXTENT: as our mesh, as a trimesh and as a manifold."""

    folder: str
    name: str
    mesh: dexmorph.Mesh
    tri: trimesh.Trimesh
    manifold: manifold3d.Manifold

    def arrays(self) -> tuple[Floats, npt.NDArray[np.int64]]:
        """Its vertices and faces, as manifold3d takes them."""
        return np.asarray(self.tri.vertices), np.asarray(self.tri.faces, dtype=np.int64)


def load(models: Path, name: str, folder: str = "organic") -> Model:
    """`folder/name` scaled about the origin so that its largest extent is EXTENT."""
    src = dexmorph.load_mesh(models / folder / name)
    vertices = np.array(src.vertices)
    vertices *= EXTENT / np.ptp(vertices, axis=0).max()
    faces = np.array(src.faces, dtype=np.int64)
    manifold = manifold3d.Manifold(
        manifold3d.Mesh64(vert_properties=vertices, tri_verts=faces.astype(np.uint64))
    )
    assert manifold.status() == manifold3d.Error.NoError, manifold.status()
    return Model(
        folder,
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
    #: The same, less the input's sampling term near each exact endpoint (its `s_in` for the
    #: points outside P, `s_out` inside): the sampling term where it occurs.
    back_out_local: float
    back_in_local: float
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
    #: dexmorph's dexelization of the exact mesh against embree's, on a sample of its rays.
    resampled: independent.Resampled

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


@dataclass
class Sampling:
    """The sampling defects of points of the model's surface (`surface_points`), in mm.

    `d_in`: how far each is from its dexel volume in a frame (0 for the points inside it);
    `d_out`: how far from the volume's complement (0 for the points outside it).
    """

    points: Floats
    d_in: Floats
    d_out: Floats


def sampling(model: Model, frame: dexmorph.Frame, samples: int) -> Sampling:
    """The sampling defects of the model's surface in `frame`.

    At points every delta / 4 along the edges and `samples` random ones.
    """
    grid = model.mesh.dexelize_in(frame)
    rays = dexels.rays_of(grid)
    p = surface_points(model.tri, samples, frame.delta / 4)
    x, y, t = dexels.local(frame, p)
    i, j = np.floor(x).astype(np.int64), np.floor(y).astype(np.int64)
    inside = dexels.inside(rays, i, j, t)
    d = dexels.distance_to_boundary(rays, x, y, t, far=FAR)
    return Sampling(p, np.where(inside, 0.0, d), np.where(inside, d, 0.0))


def local_terms(points: Floats, defects: Floats, q: Floats, radius: float, floor: float) -> Floats:
    """For each point of `q`, the largest defect of the surface points within `radius`.

    At least `floor`: only the points above it are searched.
    """
    out = np.full(len(q), floor)
    big = defects > floor
    if big.any() and len(q):
        order = np.argsort(defects[big])
        tree = cKDTree(q)
        for near, d in zip(tree.query_ball_point(points[big][order], radius),
                           defects[big][order]):
            out[near] = np.maximum(out[near], d)
    return out


def largest_distance(
    tri: trimesh.Trimesh, p: Floats, upper: Floats, enough: float = np.inf
) -> float:
    """The exact largest distance from points `p` to the surface `tri`.

    Or any distance above `enough` once one is found (all a checker needs to reject).
    Given an upper bound of each distance (inf where none is known), closest points are
    computed in growing chunks in decreasing order of the bound until the next bound cannot
    beat the largest distance found.
    """
    order = np.argsort(-upper)
    best = 0.0
    start, size = 0, 256
    while start < len(order):
        chunk = order[start : start + size]
        if upper[chunk[0]] <= best or best > enough:
            break
        _, d, _ = trimesh.proximity.closest_point(tri, p[chunk])
        best = max(best, float(d.max()))
        start, size = start + size, min(2 * size, 8192)
    return best


#: The wrong answers each oracle's checker must reject (the companion tests): the input
#: itself, the offset by a radius 20 % too small or too large, and the other operation.
MUTATIONS = ("no-op", "radius*0.8", "radius*1.2", "wrong-op")

#: manifold3d's exact results, by model, tool, operation and radius (a case and its
#: companions share one).
_EXACT: dict[tuple[str, str, str, float], tuple[exact.Exact, Floats]] = {}
#: The sampling defects of a model (`sampling`), by model and the frame they were taken in.
_SAMPLING: dict[str, tuple[dexmorph.Frame, Sampling]] = {}


def same_rays(a: dexmorph.Frame, b: dexmorph.Frame) -> bool:
    """Whether the rays of two frames lie on one lattice.

    Same axes and spacing, origins a whole number of spacings apart across the rays (the depth
    origin does not matter).
    """
    if (a.direction, a.u, a.w, a.delta) != (b.direction, b.u, b.w, b.delta):
        return False
    shift = np.subtract(b.origin, a.origin) / a.delta
    across = np.array([np.dot(shift, a.u), np.dot(shift, a.w)])
    return bool(np.all(np.abs(across - np.round(across)) < 1e-6))


def sampling_in(model: Model, frame: dexmorph.Frame) -> Sampling:
    """The model's sampling defects on the rays of `frame` (`sampling`, 100 000 random points).

    Taken once per model in its own frame, on the lattice every offset's frame shares (the
    defects are distances of surface points, the same on the same rays); again for a frame
    off that lattice.
    """
    if model.name not in _SAMPLING:
        own = model.mesh.dexelize(frame.delta).frame
        _SAMPLING[model.name] = (own, sampling(model, own, 100_000))
    own, found = _SAMPLING[model.name]
    return found if same_rays(own, frame) else sampling(model, frame, 100_000)


def exact_offset(
    model: Model, tool: str, op: dexmorph.OperationName, radius: float
) -> tuple[exact.Exact, Floats]:
    """manifold3d's M (+) Z or M (-) Z by the tool at `radius`, and the tool's generators.

    The tool is `families.tool`'s (a family's best fit, built from its definition, not from
    dexmorph's report). A case of `exact.FIXTURE_CASES` reads its stored fixture.
    """
    case = (model.folder, model.name, tool, op, radius)
    if case[1:] not in _EXACT:
        generators = families.tool(tool, radius)
        fixture = exact.fixture_name(*case) if case in exact.FIXTURE_CASES else None
        found = exact.exact([model.manifold], model.manifold, model.arrays(), op, generators,
                            fixture=fixture)
        _EXACT[case[1:]] = (found, generators)
    return _EXACT[case[1:]]


def measure(
    model: Model,
    family: dexmorph.ShapeName,
    op: dexmorph.OperationName,
    *,
    method: dexmorph.MethodName = "dexel",
    mutation: str | None = None,
    radius: float = RADIUS,
) -> Measured:
    """Offsets `model` by `family` at `radius` and measures the difference with the exact one.

    With a `mutation` (one of MUTATIONS), the grid measured is that wrong answer instead,
    against the same exact result and with the bounds of the right one's report.
    """
    start = time.perf_counter()
    ours, report = dexmorph.offset(
        model.mesh, [(op, radius)], DELTA, shape=family, method=method, report=True
    )
    seconds_ours = time.perf_counter() - start
    found, generators = exact_offset(model, family, op, radius)
    vertices, faces = found.vertices, found.faces
    assert families.same_generators(
        np.asarray(report["operations"][0]["generators"]), generators, 1e-9
    ), "the report's zonotope is not the tool's"
    frame = ours.frame
    if mutation is not None:
        ours = mutated(model, family, op, method=method, mutation=mutation, frame=frame,
                       radius=radius)
    exact_tri = trimesh.Trimesh(vertices, faces, process=False)
    theirs = dexmorph.Mesh(vertices, faces).dexelize_in(frame)

    counts_ours = np.diff(np.asarray(ours.offsets))
    counts_theirs = np.diff(np.asarray(theirs.offsets))
    met = (counts_ours > 0) | (counts_theirs > 0)
    count_match = float(np.mean(counts_ours[met] == counts_theirs[met]))

    # Our endpoints against the exact surface; which side from the exact grid on the same ray
    # (exact at the ray centres).
    i, j, t = dexels.endpoints(ours)
    ie, je, te = dexels.endpoints(theirs)
    q_all = dexels.points(frame, ie, je, te)
    rng = np.random.default_rng(1)
    if mutation is not None:
        # A wrong answer is judged on a random subset of the endpoints: every measure the
        # checker bounds is a largest value, which more points can only raise.
        i, j, t = subset((i, j, t), MUTATION_POINTS, rng)
        ie, je, te = subset((ie, je, te), MUTATION_POINTS, rng)
    p = dexels.points(frame, i, j, t)
    q = dexels.points(frame, ie, je, te)
    # An upper bound of each distance (exact endpoints lie on the exact surface), or none.
    upper, _ = cKDTree(q_all).query(p, distance_upper_bound=FAR * DELTA, workers=-1)
    inside_exact = dexels.inside(dexels.rays_of(theirs), i, j, t)
    lattice, sweep = dexels.lattice_errors(report, frame)
    # A wrong answer need only be shown to exceed its bound.
    enough = np.inf if mutation is None else DELTA * bound(report["resamplings"],
                                                         (lattice + sweep) / DELTA)
    excess = largest_distance(exact_tri, p[~inside_exact], upper[~inside_exact], enough)
    deficit = largest_distance(exact_tri, p[inside_exact], upper[inside_exact], enough)
    sample = rng.choice(len(p), size=min(len(p), 5000), replace=False)
    _, d, _ = trimesh.proximity.closest_point(exact_tri, p[sample])
    mean = float(d.mean())

    x, y, tq = dexels.local(frame, q)
    our_rays = dexels.rays_of(ours)
    # (A wrong answer's distances are capped sooner: beyond its bound plus delta / 2 is enough
    # where the sampling is good, which is all but a few places.)
    back = dexels.distance_to_boundary(our_rays, x, y, tq, far=FAR if mutation is None else 6)
    back_inside = dexels.inside(our_rays, ie, je, te)

    # The input's sampling defects, where they occur: an exact endpoint q comes from points of
    # M's surface within the zonotope's outer radius of q.
    s = sampling_in(model, frame)
    reach = float(np.linalg.norm(families.vertices(generators), axis=1).max()) + frame.delta
    floor = 0.5 * frame.delta
    s_in_at = local_terms(s.points, s.d_in, q, reach, floor)
    s_out_at = local_terms(s.points, s.d_out, q, reach, floor)
    return Measured(
        excess=excess / DELTA,
        deficit=deficit / DELTA,
        mean=mean / DELTA,
        back_out=float(back[~back_inside].max(initial=0.0)) / DELTA,
        back_in=float(back[back_inside].max(initial=0.0)) / DELTA,
        back_mean=float(back.mean()) / DELTA,
        back_out_local=float((back - s_in_at)[~back_inside].max(initial=0.0)) / DELTA,
        back_in_local=float((back - s_out_at)[back_inside].max(initial=0.0)) / DELTA,
        s_in=float(s.d_in.max(initial=0.0)) / DELTA,
        s_out=float(s.d_out.max(initial=0.0)) / DELTA,
        lattice=lattice / DELTA,
        sweep=sweep / DELTA,
        resamplings=report["resamplings"],
        methods={s["method"] for s in report["chain"]},
        count_match=count_match,
        symmetric_difference=volume((ours - theirs) | (theirs - ours)),
        exact_volume=volume(theirs),
        report=report,
        seconds_ours=seconds_ours,
        seconds_manifold=found.seconds,
        exact_clipped=theirs.clipped_triangles,
        resampled=independent.compare(vertices, faces, theirs, INDEPENDENT_RAYS),
    )


def subset(
    arrays: tuple[npt.NDArray[np.generic], ...], limit: int, rng: np.random.Generator
) -> tuple[npt.NDArray[np.generic], ...]:
    """The same `limit` random rows of each array (all of them when there are fewer)."""
    n = len(arrays[0])
    if n <= limit:
        return arrays
    pick = np.sort(rng.choice(n, size=limit, replace=False))
    return tuple(a[pick] for a in arrays)


def mutated(
    model: Model,
    family: dexmorph.ShapeName,
    op: dexmorph.OperationName,
    *,
    method: dexmorph.MethodName,
    mutation: str,
    frame: dexmorph.Frame,
    radius: float,
) -> dexmorph.DexelGrid:
    """A wrong answer (MUTATIONS) in `frame`: the input, or another offset resampled there."""
    if mutation == "no-op":
        return model.mesh.dexelize_in(frame)
    other: dexmorph.OperationName = "erode" if op == "dilate" else "dilate"
    ops = {"radius*0.8": (op, 0.8 * radius), "radius*1.2": (op, 1.2 * radius),
           "wrong-op": (other, radius)}
    grid = dexmorph.offset(model.mesh, [ops[mutation]], DELTA, shape=family, method=method)
    return grid.resample(frame)


def bound(resamplings: int, lattice: float) -> float:
    """The bound of test_offset_oracle.py's docstring beyond the sampling term, in delta.

    1.44 per resampling, half a cell diagonal and the lattice terms.
    """
    return 1.44 * resamplings + 1 / np.sqrt(2) + lattice


def violations(m: Measured, op: str) -> list[str]:
    """What breaks the derived bounds (test_offset_oracle.py's docstring), one line each."""
    limit = bound(m.resamplings, m.lattice + m.sweep)
    out = []
    if op == "dilate":
        sides = {"excess": m.excess, "back_out (beyond the local s_in)": m.back_out_local}
    else:
        sides = {"deficit": m.deficit, "back_in (beyond the local s_out)": m.back_in_local}
    for name, value in sides.items():
        if value > limit:
            out.append(f"{name} {value:.2f} delta > {limit:.2f} delta")
    if m.count_match < COUNT_MATCH_FLOOR:
        out.append(f"count match {m.count_match:.4f} < {COUNT_MATCH_FLOOR}")
    # The oracle's own sampling: embree and dexmorph agree on the exact mesh (a ray grazing an
    # edge or vertex may differ).
    if m.resampled.same < 0.999 or m.resampled.worst > 1e-5 * EXTENT:
        out.append(f"embree samples the exact mesh otherwise: {m.resampled}")
    return out
