"""Offsetting solids for fabrication on dexel (ray) representations.

A :class:`Mesh` (validated, welded triangles; from arrays or :func:`load_mesh`) is sampled
along the rays of a :class:`Frame` into a :class:`DexelGrid`: per ray, the sorted closed
intervals of depth inside the solid. Grids dilate and erode by a segment along their rays
(:meth:`DexelGrid.dilate_along`, :meth:`DexelGrid.erode_along`) and combine ray by ray with
grids of the same frame (``|``, ``&``, ``-``, ``~``).

Every failure of the core raises :class:`DexmorphError`, a :class:`ValueError` whose message
is the core's one line. Long operations release the GIL; dexelization stops on Ctrl-C.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Literal, Union

from dexmorph._dexmorph import (
    DexelGrid,
    DexmorphError,
    Frame,
    Mesh,
    __version__,
    load_mesh,
)

#: A ray direction as the API takes it: an axis name, or three numbers (normalized by the core).
Direction = Union[Literal["x", "y", "z"], Iterable[float]]

__all__ = [
    "DexelGrid",
    "DexmorphError",
    "Direction",
    "Frame",
    "Mesh",
    "__version__",
    "load_mesh",
]
