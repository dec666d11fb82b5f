"""The primitives and triply periodic minimal surfaces as :class:`dexmorph.Implicit` solids."""

from __future__ import annotations

from collections.abc import Iterable

import numpy.typing as npt

from dexmorph._dexmorph import Implicit


def sphere(radius: float, center: Iterable[float] = (0.0, 0.0, 0.0)) -> Implicit:
    """Return the ball of `radius` about `center`."""
    return Implicit.sphere(radius, tuple(center))


def box(lo: Iterable[float], hi: Iterable[float]) -> Implicit:
    """Return the axis-aligned box from the corner `lo` to the corner `hi`."""
    return Implicit.box(tuple(lo), tuple(hi))


def rounded_box(lo: Iterable[float], hi: Iterable[float], radius: float) -> Implicit:
    """Return the box from `lo` to `hi`, its edges and corners rounded by `radius`."""
    return Implicit.rounded_box(tuple(lo), tuple(hi), radius)


def cylinder(radius: float, base: Iterable[float], top: Iterable[float]) -> Implicit:
    """Return the capped cylinder of `radius` from the centre of `base` to that of `top`."""
    return Implicit.cylinder(radius, tuple(base), tuple(top))


def cone(radius: float, base: Iterable[float], apex: Iterable[float]) -> Implicit:
    """Return the capped cone of base `radius` from the centre of `base` to its `apex`."""
    return Implicit.cone(radius, tuple(base), tuple(apex))


def torus(
    major: float,
    minor: float,
    center: Iterable[float] = (0.0, 0.0, 0.0),
    axis: Iterable[float] = (0.0, 0.0, 1.0),
) -> Implicit:
    """Return the torus about `center` around `axis`: a tube of radius `minor` at `major`."""
    return Implicit.torus(major, minor, tuple(center), tuple(axis))


def _tpms(
    kind: str,
    period: float,
    box: npt.ArrayLike,
    rotate: Iterable[float] | None,
    level: float | None,
) -> Implicit:
    turn = (0.0, 0.0, 0.0) if rotate is None else tuple(rotate)
    return Implicit.tpms(kind, period, box, turn, 0.0 if level is None else level)


def gyroid(
    period: float,
    box: npt.ArrayLike,
    rotate: Iterable[float] | None = None,
    level: float | None = None,
) -> Implicit:
    """Return one side of the gyroid of cell size `period` within `box`.

    Args:
        period: The cell size, > 0.
        box: ``[[x0, y0, z0], [x1, y1, z1]]``, required: the solid fills it.
        rotate: Degrees about x, then y, then z: turns the lattice within the box.
        level: The level of the surface (default 0): one side grows, the other shrinks.
    """
    return _tpms("gyroid", period, box, rotate, level)


def schwarz_p(
    period: float,
    box: npt.ArrayLike,
    rotate: Iterable[float] | None = None,
    level: float | None = None,
) -> Implicit:
    """Return one side of Schwarz P within `box`; arguments as :func:`gyroid`."""
    return _tpms("schwarz-p", period, box, rotate, level)


def schwarz_d(
    period: float,
    box: npt.ArrayLike,
    rotate: Iterable[float] | None = None,
    level: float | None = None,
) -> Implicit:
    """Return one side of Schwarz D (diamond) within `box`; arguments as :func:`gyroid`."""
    return _tpms("schwarz-d", period, box, rotate, level)


def lidinoid(
    period: float,
    box: npt.ArrayLike,
    rotate: Iterable[float] | None = None,
    level: float | None = None,
) -> Implicit:
    """Return one side of the lidinoid within `box`; arguments as :func:`gyroid`."""
    return _tpms("lidinoid", period, box, rotate, level)
