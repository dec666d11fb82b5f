"""The functions that take any solid: a Mesh, a DexelGrid, an Implicit, a Voxels or a scene."""

from __future__ import annotations

import typing
from collections.abc import Callable, Sequence
from typing import Literal, overload

import numpy.typing as npt

from dexmorph import _dexmorph, scene
from dexmorph._dexmorph import DexelGrid, Implicit, Mesh, SliceLayers, Voxels, Zonotope
from dexmorph._types import Direction, Fit, MethodName, OffsetReport, OperationPair

#: What :func:`offset` and :func:`slice` take: a mesh, a dexel grid, an implicit solid, a
#: voxel solid or a scene.
Solid = typing.Union[Mesh, DexelGrid, Implicit, Voxels, scene.Node]

#: What :func:`offset` offsets by: a shape name, a tool ``"g:X,Y,Z;..."``, a Zonotope or
#: generators (k, 3) at radius 1, or a callable returning the Zonotope of each radius.
ShapeSpec = typing.Union[str, Zonotope, Callable[[float], Zonotope], npt.ArrayLike]

#: The operations of :func:`offset`: (name, radius) pairs, or one pair.
Operations = typing.Union[Sequence[OperationPair], OperationPair]


def _core(solid: Solid) -> Mesh | DexelGrid | Implicit | Voxels | _dexmorph.Scene:
    """The extension's view of a solid: a scene node becomes its parsed scene."""
    if isinstance(solid, scene.Node):
        return solid._parsed()
    return solid


@overload
def offset(
    solid: Solid,
    ops: Operations,
    resolution: float,
    shape: ShapeSpec = "ball",
    fit: Fit = "best",
    tolerance: float | None = None,
    oversample: float | None = None,
    direction: Direction = "z",
    lattice_shortcut: bool = True,
    allow_unbalanced: bool = False,
    report: Literal[False] = False,
    method: MethodName = "auto",
    max_memory: int | str | None = None,
) -> DexelGrid: ...
@overload
def offset(
    solid: Solid,
    ops: Operations,
    resolution: float,
    shape: ShapeSpec = "ball",
    fit: Fit = "best",
    tolerance: float | None = None,
    oversample: float | None = None,
    direction: Direction = "z",
    lattice_shortcut: bool = True,
    allow_unbalanced: bool = False,
    *,
    report: Literal[True],
    method: MethodName = "auto",
    max_memory: int | str | None = None,
) -> tuple[DexelGrid, OffsetReport]: ...
@overload
def offset(
    solid: Solid,
    ops: Operations,
    resolution: float,
    shape: ShapeSpec = "ball",
    fit: Fit = "best",
    tolerance: float | None = None,
    oversample: float | None = None,
    direction: Direction = "z",
    lattice_shortcut: bool = True,
    allow_unbalanced: bool = False,
    report: bool = False,
    method: MethodName = "auto",
    max_memory: int | str | None = None,
) -> DexelGrid | tuple[DexelGrid, OffsetReport]: ...
# The extension's signature, positional parameters included.
def offset(  # noqa: PLR0917
    solid: Solid,
    ops: Operations,
    resolution: float,
    shape: ShapeSpec = "ball",
    fit: Fit = "best",
    tolerance: float | None = None,
    oversample: float | None = None,
    direction: Direction = "z",
    lattice_shortcut: bool = True,
    allow_unbalanced: bool = False,
    report: bool = False,
    method: MethodName = "auto",
    max_memory: int | str | None = None,
) -> DexelGrid | tuple[DexelGrid, OffsetReport]:
    """Dilate, erode, open and close a solid (any of :data:`Solid`) by a zonotope.

    Applies the (name, radius) pairs `ops` in order by `shape` scaled to each radius; the
    result's rays along `direction` are `resolution` apart. With `report`, also returns what
    ran and its error bound. Every argument is that of ``dexmorph._dexmorph.offset``, whose
    documentation has the details; a scene node is parsed (its files read) first. Runs
    without the GIL; Ctrl-C cancels it.
    """
    return _dexmorph.offset(
        _core(solid),
        ops,
        resolution,
        shape,
        fit,
        tolerance,
        oversample,
        direction,
        lattice_shortcut,
        allow_unbalanced,
        report,
        method,
        max_memory,
    )


def slice(
    solid: Solid,
    layer_height: float,
    pixel: float | None = None,
    antialias: int | None = None,
    allow_unbalanced: bool = False,
) -> SliceLayers:
    """Cut a solid (a Mesh, a DexelGrid, an Implicit, a Voxels or a scene) into printer layers.

    Layers of `layer_height` from the solid's lowest point, pixels of side `pixel` (default
    0.05, or a grid's spacing), binary or gray coverage of `antialias` x `antialias` rays a
    pixel; see ``dexmorph._dexmorph.slice``. Runs without the GIL; Ctrl-C cancels it.
    """
    return _dexmorph.slice(_core(solid), layer_height, pixel, antialias, allow_unbalanced)
