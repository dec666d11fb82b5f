"""Type aliases and report layouts shared by the stub of the extension and the package."""

from __future__ import annotations

from collections.abc import Iterable
from typing import Literal, TypedDict, Union

import numpy as np
import numpy.typing as npt

#: A ray direction as the API takes it: an axis name, or three numbers (normalized by the core).
Direction = Union[Literal["x", "y", "z"], Iterable[float]]

#: How a zonotope approximating a ball is scaled: inside the ball, around it, or the smallest
#: Hausdorff distance.
Fit = Literal["inside", "outside", "best"]

#: The shape names of ``dexmorph offset --shape``.
ShapeName = Literal[
    "cube", "rhombic-dodecahedron", "truncated-octahedron", "truncated-cuboctahedron", "ball"
]

#: A morphological operation of :func:`dexmorph.offset`.
OperationName = Literal["dilate", "erode", "open", "close"]

#: How one segment operation of an offset ran.
SegmentMethod = Literal["along-rays", "lattice", "resampled"]

#: Which resampling method made a grid (:attr:`dexmorph.DexelGrid.resample_method`).
ResampleMethod = Literal["axis", "oblique"]


class OperationReport(TypedDict):
    """One operation of an offset, with the zonotope it used."""

    op: OperationName
    radius: float
    #: The zonotope's generators, (k, 3) (empty for radius 0, the identity).
    generators: npt.NDArray[np.float64]
    #: Hausdorff distance of the zonotope to the ball of that radius.
    hausdorff_to_ball: float


class ChainStep(TypedDict):
    """One elementary segment operation, in the order it ran."""

    op: Literal["dilate", "erode"]
    generator: tuple[float, float, float]
    method: SegmentMethod
    #: For the lattice method: the lateral length added or lost by rounding the generator
    #: to whole steps of the output lattice, in units of the resolution (0 otherwise).
    rounding: float


class OffsetSeconds(TypedDict):
    """Seconds spent per phase of an offset."""

    dexelize: float
    resample: float
    morphology: float
    total: float


class OffsetReport(TypedDict):
    """What :func:`dexmorph.offset` did, as ``dexmorph offset --json`` reports it."""

    #: A shape name, 'generators' (an array or a Zonotope at radius 1) or 'factory'.
    shape: str
    fit: Fit
    operations: list[OperationReport]
    chain: list[ChainStep]
    #: How many resamplings between frames ran (the error bound grows with it).
    resamplings: int
    #: Rays of the first dexelization that ended unbalanced (dropped).
    unbalanced_rays: int
    seconds: OffsetSeconds


class OperationRecord(TypedDict):
    """One operation in the history a ``.dex`` file keeps."""

    #: 'dilate', 'erode', 'open', 'close', 'segment-dilate', 'segment-erode', ...
    op: str
    radius: float
    #: The zonotope's generators (one, ``radius * direction``, for a segment along the rays).
    generators: list[list[float]]


class GridMetadata(TypedDict):
    """The metadata block of a ``.dex`` file (:attr:`dexmorph.DexelGrid.metadata`)."""

    #: The program and version that wrote the file.
    tool: str
    #: The name of the mesh file the solid was first sampled from.
    source: str | None
    #: The unit of every length ('millimeter' for 3MF input), None for the source's own.
    units: str | None
    #: The operations since the solid was sampled, in order.
    operations: list[OperationRecord]
    #: Creation parameters (resolution, direction, shape, ...) and anything else kept.
    parameters: dict[str, object]
