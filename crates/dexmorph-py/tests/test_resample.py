"""DexelGrid.resample and with_domain, against dexelizing the same solid in the target frame."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import dexmorph
from dexmorph import Frame, Mesh

import dexels
import shapes


def lattice_boxes(delta: float) -> Mesh:
    """Three overlapping and touching boxes whose faces lie on multiples of delta."""
    parts = [
        shapes.box((0, 0, 0), (8 * delta, 5 * delta, 3 * delta)),
        shapes.box((2 * delta, 5 * delta, delta), (6 * delta, 9 * delta, 7 * delta)),
        shapes.box((-3 * delta, -2 * delta, 2 * delta), (delta, 2 * delta, 4 * delta)),
    ]
    vertices = np.concatenate([v for v, _ in parts])
    faces = np.concatenate([f + 8 * k for k, (_, f) in enumerate(parts)])
    return Mesh(vertices, faces)


@pytest.mark.parametrize("target", ["x", "y", "z", (-1.0, 0.0, 0.0), (0.0, 0.0, -1.0)])
def test_axis_resampling_is_exact_on_the_lattice(target: dexmorph.Direction) -> None:
    """Boxes on lattice planes resample between axis frames bit for bit like dexelizing."""
    delta = 0.25
    mesh = lattice_boxes(delta)
    grid = mesh.dexelize(delta, "z")
    frame = Frame.covering(mesh.bbox, target, delta, delta)
    resampled = grid.resample(frame)
    assert resampled.resample_method == "axis"
    assert resampled.clipped_intervals == 0
    direct = mesh.dexelize_in(frame)
    np.testing.assert_array_equal(resampled.offsets, direct.offsets)
    np.testing.assert_array_equal(resampled.depths, direct.depths)


def test_oblique_resampling_samples_the_dexel_volume(models: Path) -> None:
    """Into an oblique frame: points clear of the boundary agree with the direct sampling.

    P(R) is within delta / sqrt 2 of the solid laterally, so the resampled grid and the
    direct dexelization in the oblique frame can differ only near the boundary: at ray-centre
    points 1.5 delta clear of the resampled grid's boundary, both must agree.
    """
    mesh = dexmorph.load_mesh(models / "organic" / "cow.obj")
    delta = 0.05
    grid = mesh.dexelize(delta)
    frame = Frame.covering(grid.stats()["bbox"], (0.3, -0.5, 0.8), delta, delta)  # type: ignore[arg-type]
    resampled = grid.resample(frame)
    assert resampled.resample_method == "oblique"
    assert resampled.clipped_intervals == 0
    direct = mesh.dexelize_in(frame)
    assert dexels.volume(resampled) == pytest.approx(dexels.volume(direct), rel=0.01)
    rays = dexels.rays_of(resampled)
    rng = np.random.default_rng(3)
    n = 20000
    i0, j0, t0 = dexels.endpoints(resampled)
    k = rng.integers(0, len(t0), n)  # points 1.5 to 4 delta from an endpoint along its ray
    i, j = i0[k], j0[k]
    t = t0[k] + rng.choice([-1.0, 1.0], n) * rng.uniform(1.5 * delta, 4 * delta, n)
    clear = dexels.clear_of_boundary(rays, i, j, t, 1.5 * delta)
    ours = dexels.inside(rays, i[clear], j[clear], t[clear])
    theirs = dexels.inside(dexels.rays_of(direct), i[clear], j[clear], t[clear])
    assert ours.sum() > 1000
    assert (~ours).sum() > 1000
    np.testing.assert_array_equal(ours, theirs)


def test_clipping_is_counted_and_other_grids_say_none() -> None:
    """A target frame smaller than the solid counts the clipped intervals."""
    mesh = lattice_boxes(0.25)
    grid = mesh.dexelize(0.25)
    assert grid.resample_method is None
    assert grid.clipped_intervals == 0
    small = Frame.covering([[0, 0, 0], [1, 1, 1]], "x", 0.25)
    clipped = grid.resample(small)
    assert clipped.clipped_intervals > 0
    assert (~clipped).resample_method is None


def test_with_domain_clips_and_widens() -> None:
    """with_domain cuts intervals at its ends; a wider one makes room for the complement."""
    mesh = Mesh(*shapes.box((0, 0, 0), (1, 1, 1)))
    grid = mesh.dexelize(0.25, margin=0.0)
    lo, hi = grid.domain
    assert lo <= 0.0
    assert hi >= 1.0
    wide = grid.with_domain((lo - 1, hi + 1))
    assert wide.domain == (lo - 1, hi + 1)
    assert dexels.volume(~wide) == pytest.approx(dexels.volume(~grid) + 2 * grid.frame.rays / 16)
    cut = grid.with_domain((lo, lo + 0.5))
    assert dexels.volume(cut) == pytest.approx(0.5 - (0.0 - lo))
    with pytest.raises(dexmorph.DexmorphError, match="domain"):
        grid.with_domain((1.0, 0.0))
