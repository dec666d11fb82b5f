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
  being how far the input's own sampling misses a feature of M (a thin fin, a crevice).
"""

from __future__ import annotations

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
    total = bound["total"] / DELTA
    cell = 1 / np.sqrt(2)
    assert m.excess <= total + cell, m
    assert m.back_out <= total + m.s_in + cell, m
