"""The default offset against manifold3d's exact Minkowski sum, within the bound it reports.

Each shared organic model, scaled to 64 mm, dilated by the truncated octahedron of radius 1 mm
at delta = 0.1 mm with the default method and oversampling (the mesh path where it applies,
the dexel path with the lattice refined where it does not: cow's folds). The report's
`error_bound.total` must be at most one ray spacing with no warning, and the symmetric
difference with the exact result must lie within it (oracle_offset.measure; every length in
units of delta):

- our endpoints outside the exact solid are within `total + delta / sqrt 2` of its surface:
  a point of our dexel volume is within half a cell diagonal of a ray centre of P(M) (+) Z',
  and Z' (the tool that ran) is within `tool` of Z;
- exact endpoints outside our volume are within `total + s_in + delta / sqrt 2` of it, s_in
  being how far the input's own sampling misses a feature of M (a thin fin, a crevice), taken
  near each exact endpoint (`oracle_offset.local_terms`).

A companion test shows that this check rejects the wrong answers of `MUTATIONS`.
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path

import numpy as np
import pytest

import oracle_offset
from oracle_offset import DELTA

MODELS = ["cheburashka.obj", "cow.obj", "fandisk.obj", "homer.obj", "rocker-arm.obj"]


@pytest.mark.parametrize("model", MODELS)
def test_default_dilation_is_within_its_reported_bound(
    models: Path, model: str, measured: dict[str, str]
) -> None:
    """Bound at most one ray spacing, and the exact result within it (module docstring)."""
    m = oracle_offset.measure(
        oracle_offset.load(models, model), "truncated-octahedron", "dilate", method="auto"
    )
    bound = m.report["error_bound"]
    runs = "+".join(r["method"] for r in m.report["runs"])
    measured[f"default bound {model} dilate truncated-octahedron (delta = {DELTA} mm)"] = (
        f"runs {runs}, oversample {m.report['oversample']}, bound {bound['total']:.4f} mm; "
        f"symmetric difference {m.symmetric_difference:.3f} mm^3 of {m.exact_volume:.1f}; "
        f"excess {m.excess:.2f}, back_out {m.back_out:.2f}, s_in {m.s_in:.2f} delta; "
        f"seconds dexmorph {m.seconds_ours:.2f} manifold3d {m.seconds_manifold:.1f}"
    )
    assert m.exact_clipped == 0
    assert bound["total"] <= DELTA, bound
    assert m.report["warnings"] == []
    assert not bound_violations(m), m


def bound_violations(m: oracle_offset.Measured) -> list[str]:
    """Where the exact dilation is not within the reported bound, one line each.

    Our endpoints outside the exact solid within `total + cell / sqrt 2` of its surface; exact
    endpoints outside ours within `total + s_in(q) + cell / sqrt 2` of our volume, with the
    input's sampling term where it occurs (`oracle_offset.local_terms`).
    """
    total = m.report["error_bound"]["total"] / DELTA
    cell = 1 / np.sqrt(2)
    out = []
    if m.excess > total + cell:
        out.append(f"excess {m.excess:.2f} delta > {total + cell:.2f}")
    if m.back_out_local > total + cell:
        out.append(f"back_out beyond the local s_in {m.back_out_local:.2f} delta > "
                   f"{total + cell:.2f}")
    if not m.resampled.same >= 0.999:
        out.append(f"embree samples the exact mesh otherwise: {m.resampled}")
    return out


@pytest.mark.parametrize("mutation", oracle_offset.MUTATIONS)
def test_the_bound_check_rejects_wrong_answers(models: Path, mutation: str) -> None:
    """The check of the default bound test fails every wrong answer of MUTATIONS.

    The input, the radius 20 % off either way and the erosion, on cheburashka, with the right
    answer's bound.
    """
    m = oracle_offset.measure(
        cached(models, "cheburashka.obj"), "truncated-octahedron", "dilate", method="auto",
        mutation=mutation,
    )
    assert bound_violations(m), f"{mutation} passes"


@lru_cache(maxsize=1)
def cached(models: Path, name: str) -> oracle_offset.Model:
    """The scaled model, loaded once for the companion cases."""
    return oracle_offset.load(models, name)
