"""Slice stacks of real models placed off the pixel lattice, against analytic cross-sections.

A binary layer lights the pixels whose ray spends at least half the layer's slab inside the
solid; where one surface crosses the slab that is the cross-section at mid-height, sampled
at the pixel centres. Counting the centres inside a region of perimeter L misses at most a
band of half a pixel diagonal along its boundary on either side, so the lit area is within
one pixel row of perimeter, P * L, of the region's area.

Summing the layers replaces each interval end inside a slab by the nearer slab boundary,
an error of at most H / 2 per ray end: the summed volume is within H times the projected
top and bottom areas of the dexel volume.

SVG layers come from marching squares on the layer image; their even-odd area differs from
the lit pixel area by less than half a pixel per pixel side of the lit outline (see the
core's `layer_contours`), which is what the SVG check uses.
"""

from __future__ import annotations

import io
import math
from collections.abc import Callable
from pathlib import Path
from typing import NamedTuple

import numpy as np
import numpy.typing as npt
import pytest
import svgelements  # type: ignore[import-untyped]
import trimesh

import dexmorph

#: A translation by no multiple of the 0.05 pixel nor of the layer heights used here.
OFF_GRID = np.array([0.01234, 0.03771, 0.02193])
PIXEL = 0.05
#: Parsing SVG at 25.4 pixels per inch makes one pixel a millimetre.
MM_PPI = 25.4

Floats = npt.NDArray[np.float64]
#: Analytic cross-section at height z (in the model's frame): (area, perimeter).
Section = Callable[[float], tuple[float, float]]


class Case(NamedTuple):
    """A model, how it is scaled and sliced, and its analytic cross-section."""

    name: str
    scale: float
    layer_height: float


CASES = [
    Case("unit_cube.STL", 20.0, 0.1),
    Case("cylinder.stl", 4.0, 0.2),
    Case("torus.STL", 4.0, 0.1),
]


def placed(models: Path, case: Case) -> tuple[dexmorph.Mesh, trimesh.Trimesh]:
    """The model scaled and moved off the lattice, for dexmorph and for trimesh."""
    mesh = dexmorph.load_mesh(models / "cad" / case.name)
    vertices = np.asarray(mesh.vertices) * case.scale + OFF_GRID
    faces = np.asarray(mesh.faces)
    return dexmorph.Mesh(vertices, faces), trimesh.Trimesh(vertices, faces, process=False)


def ring_polygon(vertices: Floats) -> Floats:
    """The outer ring of the cylinder's bottom cap, in angular order around the axis.

    The cap has inner vertices too; the ring is the vertices farthest from the axis.
    """
    bottom = vertices[np.isclose(vertices[:, 2], vertices[:, 2].min())]
    centre = OFF_GRID[:2]
    radius = np.hypot(*(bottom[:, :2] - centre).T)
    ring = bottom[radius > radius.max() * (1 - 1e-6), :2] - centre
    return ring[np.argsort(np.arctan2(ring[:, 1], ring[:, 0]))]


def section_of(case: Case, tm: trimesh.Trimesh) -> Section:
    """The analytic cross-section of the placed model at height z."""
    s = case.scale
    if case.name == "unit_cube.STL":
        return lambda z: (s * s, 4 * s)
    if case.name == "cylinder.stl":
        # A prism over a regular polygon inscribed in the circle of radius s.
        ring = ring_polygon(np.asarray(tm.vertices))
        assert len(ring) >= 64
        x, y = ring[:, 0], ring[:, 1]
        area = 0.5 * abs(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))
        perimeter = float(np.hypot(*(np.roll(ring, -1, axis=0) - ring).T).sum())
        return lambda z: (float(area), perimeter)
    # The torus of radii R = s, r = s / 2 around z = OFF_GRID[2]: an annulus of half-width
    # sqrt(r^2 - z^2) around the circle of radius R.
    big, small = s, s / 2

    def torus(z: float) -> tuple[float, float]:
        h = z - OFF_GRID[2]
        half = math.sqrt(max(small * small - h * h, 0.0))
        return 4 * math.pi * big * half, 4 * math.pi * big

    return torus


def mesh_section_area(tm: trimesh.Trimesh, z: float) -> float:
    """The exact area of the closed, outward-oriented mesh's section at height z.

    Each triangle crossing the plane adds a segment, oriented along up x normal
    (counter-clockwise seen from above), to a shoelace sum.
    """
    corners = np.asarray(tm.vertices)[np.asarray(tm.faces)]
    depth = corners[:, :, 2] - z
    total = 0.0
    for tri, d in zip(corners, depth):
        if (d > 0).all() or (d < 0).all():
            continue
        points = [
            tri[a] + (tri[b] - tri[a]) * d[a] / (d[a] - d[b])
            for a, b in ((0, 1), (1, 2), (2, 0))
            if (d[a] > 0) != (d[b] > 0)
        ]
        p, q = points[0][:2], points[1][:2]
        normal = np.cross(tri[1] - tri[0], tri[2] - tri[0])
        if np.dot(q - p, [-normal[1], normal[0]]) < 0:
            p, q = q, p
        total += 0.5 * (p[0] * q[1] - q[0] * p[1])
    return total


class Sliced(NamedTuple):
    """The layers of one case, kept for the checks."""

    layers: dexmorph.SliceLayers
    images: list[tuple[float, npt.NDArray[np.uint8]]]
    tm: trimesh.Trimesh


@pytest.fixture(scope="module", params=CASES, ids=[c.name for c in CASES])
def sliced(request: pytest.FixtureRequest, models: Path) -> tuple[Case, Sliced]:
    """Each case sliced once (binary layers at the 0.05 pixel)."""
    case: Case = request.param
    mesh, tm = placed(models, case)
    layers = dexmorph.slice(mesh, case.layer_height, pixel=PIXEL)
    images = list(layers)
    return case, Sliced(layers, images, tm)


def test_layers_start_at_the_lowest_point_and_cover_the_top(
    sliced: tuple[Case, Sliced],
) -> None:
    """z0 is the solid's lowest point; the layers reach its top but for under half a layer."""
    case, s = sliced
    lo, hi = s.tm.bounds[0], s.tm.bounds[1]
    assert abs(s.layers.z0 - lo[2]) < 1e-5
    reach = (hi[2] - lo[2]) / case.layer_height
    count = math.ceil(reach - 1e-6)
    if count > 1 and reach - (count - 1) < 0.5:
        count -= 1  # a last slab under half a layer of solid would light no pixel
    assert len(s.images) == len(s.layers) == count
    for k, (z, image) in enumerate(s.images):
        assert z == pytest.approx(s.layers.z0 + k * case.layer_height, abs=1e-9)
        assert image.shape == (s.layers.height, s.layers.width)
        assert image.dtype == np.uint8
        assert set(np.unique(image)) <= {0, 255}
    (x0, y0), (x1, y1) = s.layers.image_bounds
    assert x0 < lo[0] - PIXEL / 2
    assert y0 < lo[1] - PIXEL / 2
    assert x1 > hi[0] + PIXEL / 2
    assert y1 > hi[1] + PIXEL / 2
    assert (x1 - x0) == pytest.approx(s.layers.width * PIXEL)


def test_lit_area_matches_the_analytic_section(
    sliced: tuple[Case, Sliced], measured: dict[str, str]
) -> None:
    """Every layer's lit area is within one pixel row of perimeter of the section."""
    case, s = sliced
    section = section_of(case, s.tm)
    worst = 0.0
    for z, image in s.images:
        mid = z + case.layer_height / 2
        area, perimeter = section(mid)
        lit = np.count_nonzero(image) * PIXEL * PIXEL
        bound = PIXEL * perimeter
        if case.name == "torus.STL" and abs(mid - OFF_GRID[2]) > 0.8 * case.scale / 2:
            # Near its top and bottom the faceted torus leaves the smooth one by up to a
            # facet's half-width: there, compare with the exact section of the mesh itself.
            area = mesh_section_area(s.tm, mid)
        assert abs(lit - area) <= bound, f"z {mid}: lit {lit} section {area} bound {bound}"
        worst = max(worst, abs(lit - area) / bound)
    measured[f"slice {case.name} lit area vs section"] = f"worst {worst:.3f} of P x perimeter"


@pytest.mark.parametrize("sliced", CASES[:2], ids=[c.name for c in CASES[:2]], indirect=True)
def test_prism_layers_light_exactly_the_pixel_centres_in_the_section(
    sliced: tuple[Case, Sliced],
) -> None:
    """For the cube and the cylinder (prisms), each layer is the section sampled exactly."""
    case, s = sliced
    if case.name == "unit_cube.STL":
        (a, b), (c, d) = s.tm.bounds[0][:2], s.tm.bounds[1][:2]
        polygon = np.array([[a, b], [c, b], [c, d], [a, d]])
    else:
        polygon = ring_polygon(np.asarray(s.tm.vertices)) + OFF_GRID[:2]
    (x0, _), (_, y1) = s.layers.image_bounds
    x = x0 + (np.arange(s.layers.width) + 0.5) * PIXEL
    y = y1 - (np.arange(s.layers.height) + 0.5) * PIXEL
    px, py = np.meshgrid(x, y)
    expected = np.ones(px.shape, dtype=bool)
    # Convex and counter-clockwise: inside every edge's left half-plane.
    for p, q in zip(polygon, np.roll(polygon, -1, axis=0)):
        expected &= (q[0] - p[0]) * (py - p[1]) - (q[1] - p[1]) * (px - p[0]) >= 0
    for k in (0, len(s.images) // 2, len(s.images) - 1):
        assert np.array_equal(s.images[k][1] == 255, expected), f"layer {k}"


def test_layers_sum_to_the_dexel_volume(sliced: tuple[Case, Sliced]) -> None:
    """Lit area times the layer height, summed, is the grid's volume within H (top + bottom)."""
    case, s = sliced
    volume = sum(np.count_nonzero(image) for _, image in s.images) * PIXEL**2 * case.layer_height
    grid = s.layers.grid
    dexel_volume = grid.stats()["volume"]
    assert isinstance(dexel_volume, float)
    # Projected top and bottom areas: each ray's intervals have a top and a bottom end.
    intervals = np.diff(np.asarray(grid.offsets)) // 2
    top_bottom = 2 * intervals.sum() * grid.frame.delta**2
    assert abs(volume - dexel_volume) <= case.layer_height * top_bottom
    assert dexel_volume == pytest.approx(s.tm.volume, rel=0.02)


def test_gray_layers_sum_to_the_dexel_volume_exactly(models: Path) -> None:
    """With anti-aliasing, values are coverage: the sum is the volume up to 8-bit rounding."""
    case = CASES[2]
    mesh, _ = placed(models, case)
    layers = dexmorph.slice(mesh, 0.25, pixel=0.1, antialias=3)
    assert layers.antialias == 3
    assert layers.grid.frame.delta == pytest.approx(0.1 / 3)
    total, partial = 0.0, 0
    for _, image in layers:
        total += image.sum(dtype=np.float64) / 255
        partial += int(np.count_nonzero((image > 0) & (image < 255)))
    cell = 0.1 * 0.1 * 0.25
    volume = layers.grid.stats()["volume"]
    assert isinstance(volume, float)
    assert abs(total * cell - volume) <= partial * cell / 510


def svg_polygons(text: str) -> list[Floats]:
    """The closed polygons of an SVG document, in millimetres, parsed by svgelements."""
    document = svgelements.SVG.parse(io.StringIO(text), ppi=MM_PPI)
    polygons: list[Floats] = []
    for element in document.elements():
        if not isinstance(element, svgelements.Path):
            continue
        assert element.values.get("fill-rule") == "evenodd"
        points: list[tuple[float, float]] = []
        for segment in element.segments():
            if isinstance(segment, svgelements.Move):
                assert not points, "every subpath is closed before the next starts"
                points = [(segment.end.x, segment.end.y)]
            elif isinstance(segment, svgelements.Line):
                points.append((segment.end.x, segment.end.y))
            elif isinstance(segment, svgelements.Close):
                assert len(points) >= 3
                polygons.append(np.array(points))
                points = []
            else:
                pytest.fail(f"unexpected segment {segment!r}")
        assert not points, "the last subpath is closed"
    return polygons


def crossings(polygons: list[Floats]) -> int:
    """Pairs of non-adjacent edges that meet (touching counts), by brute force."""
    starts = np.concatenate([p for p in polygons])
    ends = np.concatenate([np.roll(p, -1, axis=0) for p in polygons])
    owner = np.concatenate([np.full(len(p), k) for k, p in enumerate(polygons)])
    index = np.concatenate([np.arange(len(p)) for p in polygons])
    size = np.concatenate([np.full(len(p), len(p)) for p in polygons])

    def orient(a: Floats, b: Floats, c: Floats) -> Floats:
        return (b[..., 0] - a[..., 0]) * (c[..., 1] - a[..., 1]) - (b[..., 1] - a[..., 1]) * (
            c[..., 0] - a[..., 0]
        )

    count = 0
    for i in range(len(starts)):
        a, b = starts[i], ends[i]
        c, d = starts[i + 1 :], ends[i + 1 :]
        d1, d2 = orient(c, d, a[None]), orient(c, d, b[None])
        d3, d4 = orient(a[None], b[None], c), orient(a[None], b[None], d)
        meet = (d1 * d2 <= 0) & (d3 * d4 <= 0)
        # Collinear segments meet only where their boxes overlap.
        collinear = (d1 == 0) & (d2 == 0)
        overlap = np.ones(len(c), dtype=bool)
        for k in range(2):
            lo = np.minimum(c[:, k], d[:, k])
            hi = np.maximum(c[:, k], d[:, k])
            overlap &= (lo <= max(a[k], b[k])) & (hi >= min(a[k], b[k]))
        meet &= ~collinear | overlap
        same = owner[i + 1 :] == owner[i]
        gap = np.abs(index[i + 1 :] - index[i])
        adjacent = same & ((gap == 1) | (gap == size[i] - 1))
        count += int(np.count_nonzero(meet & ~adjacent))
    return count


def inside(polygon: Floats, point: Floats) -> bool:
    """Even-odd point-in-polygon."""
    x, y = polygon[:, 0], polygon[:, 1]
    x2, y2 = np.roll(x, -1), np.roll(y, -1)
    straddle = (y > point[1]) != (y2 > point[1])
    with np.errstate(divide="ignore", invalid="ignore"):
        at = x + (point[1] - y) / (y2 - y) * (x2 - x)
    return bool(np.count_nonzero(straddle & (point[0] < at)) % 2)


def evenodd_area(polygons: list[Floats]) -> float:
    """The even-odd area: each polygon's area, signed by how many others enclose it."""
    total = 0.0
    for k, p in enumerate(polygons):
        x, y = p[:, 0], p[:, 1]
        area = 0.5 * abs(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))
        depth = sum(inside(q, p[0]) for j, q in enumerate(polygons) if j != k)
        total += area if depth % 2 == 0 else -area
    return total


def outline_length(image: npt.NDArray[np.uint8]) -> int:
    """Unit pixel sides between a lit (>= 128) and an unlit pixel or the border."""
    lit = np.pad(image >= 128, 1)
    return int(np.count_nonzero(lit[1:] != lit[:-1]) + np.count_nonzero(lit[:, 1:] != lit[:, :-1]))


@pytest.mark.parametrize("antialias", [None, 2])
def test_svg_layers_are_closed_simple_and_hold_the_lit_area(
    models: Path, antialias: int | None
) -> None:
    """Every SVG layer parses, its polygons are closed and disjoint, its area is the lit one."""
    for case in CASES:
        mesh, _ = placed(models, case)
        layers = dexmorph.slice(mesh, case.layer_height * 4, pixel=0.1, antialias=antialias)
        for k, (_, image) in enumerate(layers):
            text = dexmorph.layer_svg(image, 0.1, title=f"{case.name} {k}")
            document = svgelements.SVG.parse(io.StringIO(text), ppi=MM_PPI)
            # At 25.4 pixels per inch a user unit is a millimetre: width and viewBox agree.
            assert document.width == pytest.approx(layers.width * 0.1)
            assert document.viewbox.width == pytest.approx(layers.width * 0.1)
            polygons = svg_polygons(text)
            if np.count_nonzero(image >= 128) == 0:
                assert polygons == []
                continue
            assert crossings(polygons) == 0, f"{case.name} layer {k}"
            lit = np.count_nonzero(image >= 128) * 0.01
            bound = outline_length(image) * 0.1 * 0.1 / 2
            assert abs(evenodd_area(polygons) - lit) < bound, f"{case.name} layer {k}"


def test_contours_nest_outer_and_hole() -> None:
    """A ring gives an outer contour and a hole inside it, oppositely oriented."""
    image = np.zeros((7, 7), dtype=np.uint8)
    image[1:6, 1:6] = 255
    image[3, 3] = 0
    contours = dexmorph.layer_contours(image)
    assert [(hole, parent) for _, hole, parent in contours] == [(False, None), (True, 0)]
    areas = []
    for points, _, _ in contours:
        x, y = points[:, 0], points[:, 1]
        areas.append(0.5 * (np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))))
    # The 5 x 5 square less its four cut corners; the hole, a diamond of half a pixel.
    assert areas == [pytest.approx(25 - 0.5), pytest.approx(-0.5)]


def test_grids_slice_as_they_are_or_resampled(models: Path) -> None:
    """A grid in a slice frame is sliced as it is, another is resampled first; same layers."""
    mesh, _ = placed(models, CASES[0])
    direct = dexmorph.slice(mesh, 0.5, pixel=0.25)
    again = dexmorph.slice(direct.grid, 0.5)
    assert again.grid is direct.grid
    first = [image for _, image in direct]
    assert all(np.array_equal(a, b) for a, (_, b) in zip(first, again))
    # An x grid of the same spacing shares the lattice: it transposes exactly into z rays.
    along_x = mesh.dexelize(0.25, direction="x")
    resampled = dexmorph.slice(along_x, 0.5)
    assert resampled.grid.resample_method == "axis"
    assert resampled.pixel == 0.25
    mid = len(first) // 2
    _, image = list(resampled)[mid]
    # The 20 mm square, 80 pixels a side, is lit in both within one pixel row of perimeter.
    assert abs(np.count_nonzero(image) - np.count_nonzero(first[mid])) <= 4 * 80
    assert abs(np.count_nonzero(image) - 80 * 80) <= 4 * 80
    tilted = mesh.dexelize(0.25, direction=(0.0, 0.6, 0.8))
    assert dexmorph.slice(tilted, 0.5).grid.resample_method == "oblique"


def test_bad_input_is_a_clear_error(models: Path) -> None:
    """Bad values and types raise with the core's message."""
    mesh, _ = placed(models, CASES[0])
    with pytest.raises(dexmorph.DexmorphError, match="layer height 0 must be positive"):
        dexmorph.slice(mesh, 0.0)
    with pytest.raises(dexmorph.DexmorphError, match="antialias 0 must be between 1 and 16"):
        dexmorph.slice(mesh, 0.1, antialias=0)
    with pytest.raises(dexmorph.DexmorphError, match="resource limit"):
        dexmorph.slice(mesh, 0.1, pixel=1e-5)
    with pytest.raises(TypeError, match="must be a Mesh, a DexelGrid, an Implicit, a Voxels or a"):
        dexmorph.slice("part.stl", 0.1)  # type: ignore[arg-type]
    layers = dexmorph.slice(mesh, 10.0, pixel=0.5)
    assert len(layers) == 2
    assert layers.slab(1) == pytest.approx((layers.z0 + 10, layers.z0 + 20))
    assert len(list(layers)) == len(list(layers)) == 2
    assert "SliceLayers(layers=2" in repr(layers)
