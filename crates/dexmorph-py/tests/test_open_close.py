"""Opening and closing keep their rules by default, and the report says what ran and how far.

With the default options an opening or a closing runs on dexels alone, one tool for both
halves; method='mesh' runs its leading half on the mesh with the hull of what the dexel half
does ('dexel-hull'). Either way the opening lies inside the part and the closing contains it,
on every ray of the output frame.
The oversampling is chosen (odd, at most 7) so the bound stays within one ray spacing; a
factor forced lower gives a bound above it, reported as a UserWarning and in `warnings`.
"""

from __future__ import annotations

import warnings

import pytest

import dexmorph
from dexmorph import DexelGrid, Mesh

import shapes
from oracle_offset import volume


@pytest.fixture(scope="module")
def torus() -> Mesh:
    """A closed torus, 5 x 5 x 1."""
    return Mesh(*shapes.torus(2.0, 0.5, 48, 24))


@pytest.mark.parametrize("op", ["open", "close"])
@pytest.mark.parametrize("method", ["auto", "mesh"])
def test_open_and_close_keep_their_rules(
    torus: Mesh, op: dexmorph.OperationName, method: dexmorph.MethodName
) -> None:
    """open(M) <= M <= close(M) ray by ray, with one tool in both halves."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        grid, report = dexmorph.offset(
            torus, [(op, 0.3)], 0.05, "truncated-octahedron", method=method, report=True
        )
    if method == "auto":
        assert [r["method"] for r in report["runs"]] == ["dexel"]
        assert "continues on dexels" in (report["mesh_declined"] or "")
        assert report["mesh_tool"] is None
    else:
        assert [r["method"] for r in report["runs"]] == ["mesh", "dexel"]
        assert report["mesh_tool"] == "dexel-hull"
    part = torus.dexelize_in(grid.frame)
    assert not rule_violations(op, grid, part)
    assert report["oversample"] in (3, 5, 7)
    bound = report["error_bound"]
    assert bound["total"] == pytest.approx(bound["tool"] + bound["shape"])
    assert 0 < bound["total"] <= bound["target"]
    assert report["warnings"] == []


def rule_violations(op: str, grid: DexelGrid, part: DexelGrid) -> list[str]:
    """What breaks the rules of an opening (`grid` inside `part`) or a closing, one line each.

    Up to the f32 rounding of the moved depths (3e-8 of the volume here), and not a no-op: the
    opening cuts the torus's round tube to the tool's facets, the closing fills only the steps
    of its dexel boundary around the saddle (4e-4 of the volume).
    """
    broken = (grid - part) if op == "open" else (part - grid)
    changed = (part - grid) if op == "open" else (grid - part)
    out = []
    if volume(broken) > 1e-6 * volume(part):
        out.append(f"{volume(broken):.3e} of the result on the wrong side of the part")
    if volume(changed) <= (0.01 if op == "open" else 1e-4) * volume(part):
        out.append(f"only {volume(changed):.3e} changed: a no-op")
    return out


@pytest.mark.parametrize("op", ["open", "close"])
def test_the_rule_check_rejects_wrong_answers(torus: Mesh, op: dexmorph.OperationName) -> None:
    """`rule_violations` fails the part itself and the other operation.

    A radius 20 % off keeps the rules (an opening by any tool lies inside the part), so those
    mutations are the oracles' (test_offset_oracle.py, both halves by themselves).
    """
    grid = dexmorph.offset(torus, [(op, 0.3)], 0.05, "truncated-octahedron")
    part = torus.dexelize_in(grid.frame)
    other: dexmorph.OperationName = "close" if op == "open" else "open"
    wrong = dexmorph.offset(torus, [(other, 0.3)], 0.05, "truncated-octahedron")
    assert rule_violations(op, part, part)
    assert rule_violations(op, wrong.resample(grid.frame), part)


def test_a_forced_coarse_lattice_warns(torus: Mesh) -> None:
    """oversample=1 rounds the truncated octahedron by more than a ray spacing: a warning."""
    with pytest.warns(UserWarning, match="may be .* from the exact one"):
        _, report = dexmorph.offset(
            torus, [("dilate", 1.0)], 0.1, "truncated-octahedron", oversample=1,
            method="dexel", report=True,
        )
    bound = report["error_bound"]
    assert report["oversample"] == 1
    assert bound["total"] > bound["target"]
    assert len(report["warnings"]) == 1


def test_the_default_dilation_runs_exactly_on_the_mesh(torus: Mesh) -> None:
    """A dilation alone runs the exact zonotope on the mesh: no tool error."""
    _, report = dexmorph.offset(torus, [("dilate", 0.3)], 0.05, "cube", report=True)
    assert report["mesh_tool"] == "exact"
    assert report["error_bound"]["tool"] == 0.0
