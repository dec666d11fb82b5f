"""dexmorph.Zonotope against independent geometry: scipy's convex hulls and trimesh."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import numpy.typing as npt
import pytest
import trimesh
from scipy.spatial import ConvexHull

import dexmorph
from dexmorph import Zonotope

FAMILIES: dict[str, tuple[Callable[..., Zonotope], int]] = {
    "cube": (Zonotope.cube, 3),
    "rhombic-dodecahedron": (Zonotope.rhombic_dodecahedron, 4),
    "truncated-octahedron": (Zonotope.truncated_octahedron, 6),
    "truncated-cuboctahedron": (Zonotope.truncated_cuboctahedron, 9),
}
FITS: list[dexmorph.Fit] = ["inside", "outside", "best"]


def hull_radii(z: Zonotope) -> tuple[float, float]:
    """Circumradius and inradius about the origin from scipy's hull of the vertices."""
    hull = ConvexHull(z.vertices())
    offsets = -hull.equations[:, 3]  # normal . x <= offset, unit normals
    return float(np.linalg.norm(hull.points, axis=1).max()), float(offsets.min())


@pytest.mark.parametrize("fit", FITS)
@pytest.mark.parametrize("family", sorted(FAMILIES))
def test_families_fit_the_ball(family: str, fit: dexmorph.Fit) -> None:
    """Each family has its generator count, its construction name and the asked fit."""
    make, count = FAMILIES[family]
    r = 1.7
    z = make(r, fit)
    assert len(z) == count
    assert z.generators.shape == (count, 3)
    assert z.construction == family
    rv, rf = hull_radii(z)
    assert z.max_vertex_norm() == pytest.approx(rv, rel=1e-12)
    assert z.min_facet_distance() == pytest.approx(rf, rel=1e-9)
    if fit == "inside":
        assert rv == pytest.approx(r, rel=1e-12)
    elif fit == "outside":
        assert rf == pytest.approx(r, rel=1e-9)
    else:
        assert rv - r == pytest.approx(r - rf, rel=1e-9)
    assert z.hausdorff_to_ball(r) == pytest.approx(max(rv - r, r - rf), rel=1e-9)


def test_family_distances_match_the_closed_forms() -> None:
    """The inside fits' distances documented by the core, recomputed here."""
    r = 2.0
    s2, s3 = np.sqrt(2), np.sqrt(3)
    expected = {
        "cube": 1 - np.sqrt(1 / 3),
        "rhombic-dodecahedron": 1 - np.sqrt(1 / 2),
        "truncated-octahedron": 1 - np.sqrt(3 / 5),
        "truncated-cuboctahedron": 1 - (1 + 2 * s2) / np.sqrt(13 + 6 * s2),
    }
    for family, e in expected.items():
        z = FAMILIES[family][0](r, "inside")
        assert z.hausdorff_to_ball(r) == pytest.approx(e * r, rel=1e-9), family
    assert Zonotope.rhombic_dodecahedron(r).hausdorff_to_ball(r) == pytest.approx(
        (3 - 2 * s2) * r, rel=1e-9
    )
    assert Zonotope.cube(r, "inside").volume() == pytest.approx((2 * r / s3) ** 3, rel=1e-12)


@pytest.mark.parametrize("fit", FITS)
@pytest.mark.parametrize("tolerance", [0.2, 0.05, 0.01])
def test_ball_meets_its_tolerance(fit: dexmorph.Fit, tolerance: float) -> None:
    """The ball approximation is within the tolerance, checked on scipy's hull."""
    r = 3.0
    z = Zonotope.ball(r, tolerance * r, fit)
    rv, rf = hull_radii(z)
    assert max(rv - r, r - rf, 0.0) <= tolerance * r * (1 + 1e-9)
    assert z.hausdorff_to_ball(r) == pytest.approx(max(rv - r, r - rf, 0.0), rel=1e-6, abs=1e-12)
    assert z.construction
    assert 3 <= len(z) <= 200


def test_ball_refuses_an_unreachable_tolerance() -> None:
    """Below what 200 generators reach, and for bad arguments, DexmorphError."""
    with pytest.raises(dexmorph.DexmorphError, match="too small"):
        Zonotope.ball(1.0, 1e-5)
    with pytest.raises(dexmorph.DexmorphError):
        Zonotope.ball(1.0, -0.1)
    with pytest.raises(dexmorph.DexmorphError, match="fit"):
        Zonotope.cube(1.0, "loose")  # type: ignore[arg-type]


def test_from_generators_and_general_position() -> None:
    """Any generators: support, vertices, facets, mesh and volume agree with the hull."""
    rng = np.random.default_rng(7)
    g = rng.normal(size=(7, 3))
    z = Zonotope.from_generators(g)
    assert z.construction is None
    np.testing.assert_array_equal(z.generators, g)
    assert not z.generators.flags.writeable
    vertices = z.vertices()
    assert len(vertices) == 7 * 6 + 2  # z (z - 1) + 2 in general position
    hull = ConvexHull(vertices)
    assert len(hull.vertices) == len(vertices)  # every vertex is extreme
    assert z.volume() == pytest.approx(hull.volume, rel=1e-9)
    for n in rng.normal(size=(20, 3)):
        assert z.support(n) == pytest.approx(float((vertices @ n).max()), rel=1e-9)
        assert z.support(n) == pytest.approx(float(np.abs(g @ n).sum()), rel=1e-12)
    mesh = z.mesh()
    tm = trimesh.Trimesh(np.array(mesh.vertices), np.array(mesh.faces), process=False)
    assert tm.is_watertight
    assert tm.is_winding_consistent
    assert tm.volume == pytest.approx(z.volume(), rel=1e-9)  # positive: outward-oriented
    assert tm.is_convex
    info = mesh.info()
    assert info["closed"]
    assert info["oriented"]


def test_reflected_and_scaled() -> None:
    """-Z negates the generators (the same set); s Z scales volume by |s|^3."""
    z = Zonotope.truncated_octahedron(1.0)
    minus = z.reflected()
    np.testing.assert_array_equal(minus.generators, -z.generators)
    a = np.unique(np.round(z.vertices(), 12), axis=0)
    b = np.unique(np.round(minus.vertices(), 12), axis=0)
    np.testing.assert_allclose(a, b, atol=1e-12)
    assert z.scaled(2.5).volume() == pytest.approx(2.5**3 * z.volume(), rel=1e-12)
    assert z.scaled(-1.0) == minus
    assert z == Zonotope.from_generators(z.generators)
    assert z != minus
    for s in [0.0, float("nan"), float("inf"), 1e308]:
        with pytest.raises(dexmorph.DexmorphError):
            z.scaled(s)


def test_bad_generators_and_degenerate_zonotopes() -> None:
    """Bad inputs raise DexmorphError; flat zonotopes and segments do not crash."""
    bads: list[npt.ArrayLike] = [np.zeros((0, 3)), [[0, 0, 0]], [[1, 2]], [[np.nan, 0, 1]]]
    for bad in bads:
        with pytest.raises(dexmorph.DexmorphError):
            Zonotope.from_generators(bad)
    flat = Zonotope.from_generators([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    assert flat.volume() == 0.0
    assert flat.min_facet_distance() == 0.0
    assert len(flat.vertices()) == 4
    assert flat.hausdorff_to_ball(1.0) >= 1.0
    segment = Zonotope.from_generators([[0.0, 0.0, 2.0], [0.0, 0.0, -1.0]])
    assert len(segment.vertices()) == 2
    assert segment.max_vertex_norm() == pytest.approx(3.0)
    with pytest.raises(dexmorph.DexmorphError, match="segment"):
        segment.mesh()
    with pytest.raises(dexmorph.DexmorphError):
        flat.hausdorff_to_ball(-1.0)
    assert "2 generators" in repr(flat)
