"""dexmorph.offset against manifold3d's exact Minkowski sum and difference on real models.

cow, fandisk, rocker-arm, cheburashka and servo, scaled to 64 mm, dilated and eroded at
r = 2 mm by each zonotope family (best fit) and the ball (tolerance r / 10) at delta = 0.1 mm;
manifold3d computes M (+) Z and M (-) Z exactly with the family's own zonotope (`families`,
built from its definition; dexmorph's ball, checked against the ball there; the report's
generators are checked against it), and dexmorph dexelizes that mesh in the result's own
frame; on 2000 of its rays embree samples it again (`independent`), and the two must agree.
cow (organic) and servo (CAD) run by default with every tool, their exact results stored
(`exact.DEXEL_ORACLE`: manifold3d takes 5 to 30 s a case); the rest is marked slow
(`pytest -m slow`) and computes them. A companion test feeds the same checker the wrong
answers (the input itself, the radius 20 % off either way, the other operation) and requires
it to reject each.

What is measured (every length in units of delta):

- ours -> exact: every endpoint of our result is a point on a ray centre; its distance to
  the exact surface (trimesh's closest point; the largest found exactly, by pruning with the
  distance to the nearest exact endpoint, an upper bound, as exact endpoints lie on the exact
  surface; the mean on 5000 random endpoints). Split by side, from the exact grid on the
  same ray (exact at ray centres): `excess` for our endpoints outside the exact solid,
  `deficit` for those inside it.
- exact -> ours: every endpoint of the exact grid, its exact distance to the boundary of our
  dexel volume P (a union of boxes; see `dexels.distance_to`), split into `back_out` (exact
  endpoints outside P) and `back_in` (inside P).
- the fraction of rays meeting either solid whose interval counts agree.

What is asserted, and why. Depth differences are ill-posed where the surface is steep (a
lateral error of delta / 2 can move a depth a lot), so the bounds are on distances, and only
on the sides where an inclusion gives them:

- P(R) of a dexelization is within delta / sqrt 2 of the solid: a point of a box is delta /
  sqrt 2 at most from its ray centre at the same depth, which is in the solid. The same holds
  for the complement (a gap box). The converse is not bounded by delta: a feature of the
  mesh thinner than a cell, or a tip between ray centres, is missed. That sampling term is
  measured on the input, in the output frame: `s_in` is the largest distance from a point of
  the mesh's surface (its vertices, points every delta / 4 along its edges and 100 000
  random points) outside its dexel volume to that volume, `s_out` the same for the points
  inside and the volume's complement. On cow they are 1.9 delta and 9.4 delta (a crevice
  narrower than a cell), elsewhere 0.5 to 1.1 delta. A point of the solid outside its dexel
  volume is within delta / sqrt 2 of the surface (its ray centre at that depth is outside),
  so it is within `s_in + delta / sqrt 2` of the dexel volume; the same for the complement
  with `s_out`. (Being sampled, s_in and s_out slightly underestimate their suprema.) The
  term is applied where it occurs: an exact endpoint q comes from points of M's surface
  within the zonotope's outer radius of q, so its own term is the largest defect of the
  surface points that near it (at least delta / 2; `oracle_offset.local_terms`), and one
  crevice of cow no longer widens the bound everywhere.
- The lattice path rounds each generator's lateral length to whole steps and sweeps the
  copies of steps with a vertical part over a half step in depth (`dexels.lattice_errors`):
  `L`, which the core's report gives per step. Each resampling adds up to 1.44 delta (the
  paper): `R = 1.44 n delta`.
- Dilation: ours is within P(M) (+) Z' with Z' within Z (+) B(L), so our endpoints outside the
  exact solid are within `R + delta / sqrt 2 + L` of it; and M (+) Z lies within our P grown
  by `R + s_in(q) + delta / sqrt 2 + L`, so each exact endpoint q outside P is that close to
  it.
- Erosion, the same for the complements: our endpoints inside the exact solid are within
  `R + delta / sqrt 2 + L` of its surface, and each exact endpoint q inside P is within
  `R + s_out(q) + delta / sqrt 2 + L` of P's boundary.

The paper's form "deviation <= 1.44 delta n + delta / sqrt 2" does not hold as such on these
models, and is not what is asserted: with n = 0 here (all four families run on the lattice),
the largest distance of our endpoints to the exact surface was up to 9.2 delta (cow eroded by
the rhombic dodecahedron: a crevice of cow narrower than a cell is missed by the input's own
sampling, so the erosion does not open it).

The other two sides are reported, not bounded: dilation may close a gap of the exact result
narrower than the errors above (exact endpoints deep inside P), and erosion may remove a
sliver of the exact result thinner than them (exact endpoints far outside P); the largest
distance of our endpoints to the exact surface on those sides follows the mesh's sampling
and slope, not delta alone.
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path
from typing import Any

import pytest

import dexmorph

import exact
import oracle_offset
from oracle_offset import DELTA, MUTATIONS, Measured, Model, violations

MODELS = [("organic", "cow.obj"), ("organic", "fandisk.obj"), ("organic", "rocker-arm.obj"),
          ("organic", "cheburashka.obj"), ("cad", "servo.stl")]
#: The radius of the offsets, mm: 20 delta, so that a radius 20 % off moves the surface by
#: 4 delta, beyond every bound (at most 2.4 delta here) by a clear margin.
ORACLE_RADIUS = 2.0
#: The cases whose checker is shown to reject the wrong answers: the family with the widest
#: bound (its lattice steps sweep in depth), on the model with the worst sampling, and the
#: ball on the CAD part.
COMPANIONS = [("organic", "cow.obj", "truncated-octahedron"), ("cad", "servo.stl", "ball")]


def cases() -> list[Any]:
    """Every model x tool x operation, slow unless a stored case (`exact.DEXEL_ORACLE`)."""
    out = []
    for folder, model in MODELS:
        for tool in exact.TOOLS:
            for op in exact.OPS:
                default = (folder, model, tool, op, ORACLE_RADIUS) in exact.DEXEL_ORACLE
                marks = () if default else (pytest.mark.slow,)
                out.append(pytest.param(folder, model, tool, op, marks=marks,
                                        id=f"{model}-{tool}-{op}"))
    return out


@lru_cache(maxsize=1)
def cached(models: Path, folder: str, name: str) -> Model:
    """The scaled model (one at a time: the cases run model by model)."""
    return oracle_offset.load(models, name, folder)


def describe(m: Measured) -> str:
    """One line of the measurements section."""
    return (
        f"largest {m.largest:.2f} (excess {m.excess:.2f}, deficit {m.deficit:.2f}), "
        f"mean {m.mean:.3f}; exact->ours out {m.back_out:.2f} in {m.back_in:.2f} "
        f"mean {m.back_mean:.3f}; s_in {m.s_in:.2f} s_out {m.s_out:.2f} "
        f"lattice {m.lattice:.2f}+{m.sweep:.2f}; resamplings {m.resamplings}; "
        f"count match {m.count_match:.4f}; seconds dexmorph {m.seconds_ours:.2f} "
        f"manifold3d {m.seconds_manifold:.1f}"
    )


@pytest.mark.parametrize(("folder", "model", "family", "op"), cases())
def test_offset_matches_manifold3d(
    models: Path,
    *,
    folder: str,
    model: str,
    family: dexmorph.ShapeName,
    op: dexmorph.OperationName,
    measured: dict[str, str],
) -> None:
    """Within the derived bounds of the exact Minkowski sum or difference (module docstring)."""
    m = oracle_offset.measure(cached(models, folder, model), family, op, radius=ORACLE_RADIUS)
    measured[f"oracle {model} {op} {family} (in delta = {DELTA} mm)"] = describe(m)
    assert m.exact_clipped == 0, "the exact result must fit in our frame"
    assert m.methods <= {"lattice", "along-rays", "resampled"}
    assert not violations(m, op), describe(m)


@pytest.mark.parametrize("mutation", MUTATIONS)
@pytest.mark.parametrize(("folder", "model", "family", "op"), [
    pytest.param(folder, model, family, op, id=f"{model}-{family}-{op}")
    for folder, model, family in COMPANIONS for op in exact.OPS
])
def test_the_oracle_rejects_wrong_answers(
    models: Path,
    *,
    folder: str,
    model: str,
    family: dexmorph.ShapeName,
    op: dexmorph.OperationName,
    mutation: str,
    measured: dict[str, str],
) -> None:
    """The checker of test_offset_matches_manifold3d fails every wrong answer of MUTATIONS.

    The input itself, the offset by a radius 20 % off either way, and the other operation,
    against the same exact result.
    """
    m = oracle_offset.measure(
        cached(models, folder, model), family, op, mutation=mutation, radius=ORACLE_RADIUS
    )
    found = violations(m, op)
    measured[f"oracle rejects {mutation}: {model} {op} {family}"] = "; ".join(found) or "accepted"
    assert found, f"{mutation} passes the oracle: {describe(m)}"
