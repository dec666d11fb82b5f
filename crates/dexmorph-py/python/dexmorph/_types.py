"""Type aliases and report layouts shared by the stub of the extension and the package."""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import TYPE_CHECKING, Literal, TypedDict, Union

import numpy as np
import numpy.typing as npt

if TYPE_CHECKING:
    from typing_extensions import NotRequired

#: A ray direction as the API takes it: an axis name, optionally signed (``"-z"``, ``"+x"``, any
#: case), ``"X,Y,Z"`` text as ``dexmorph --direction`` takes it, or three numbers (normalized by
#: the core).
Direction = Union[str, Iterable[float]]

#: How a zonotope approximating a ball is scaled: inside the ball, around it, or the smallest
#: Hausdorff distance.
Fit = Literal["inside", "outside", "best"]

#: The shape names of ``dexmorph offset --shape``.
ShapeName = Literal[
    "cube", "rhombic-dodecahedron", "truncated-octahedron", "truncated-cuboctahedron", "ball"
]

#: A morphological operation of :func:`dexmorph.offset`.
OperationName = Literal["dilate", "erode", "open", "close"]

#: One operation of :func:`dexmorph.offset`: a (name, radius) pair, as a tuple or a list.
OperationPair = Union[tuple[OperationName, float], Sequence[Union[OperationName, float]]]

#: How one segment operation of an offset ran.
SegmentMethod = Literal["along-rays", "lattice", "resampled", "mesh"]

#: Which path :func:`dexmorph.offset` takes: the exact mesh path for the leading run of one
#: kind, the dexel path, or the mesh path where it applies.
MethodName = Literal["mesh", "dexel", "auto"]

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

    #: Building the mesh path's offset surface.
    surface: float
    dexelize: float
    resample: float
    morphology: float
    total: float


class RunReport(TypedDict):
    """A run of consecutive segment operations on one path."""

    method: Literal["mesh", "dexel"]
    #: Entries of the chain in the run.
    segments: int
    #: Mesh path: triangles of the offset surface (0 for the dexel path).
    surface_triangles: int


class MemoryEstimate(TypedDict):
    """The bound of the mesh path surface's dexelization."""

    fragments: int
    bytes: int


class ErrorBound(TypedDict):
    """How far an offset may be from the exact one (``error_bound`` of an offset report)."""

    #: The zonotopes that ran (lattice-rounded or resampled steps) against the ones asked
    #: for: the sum of their Hausdorff distances over the elementary steps.
    tool: float
    #: The ball approximations against their balls (0 for a family or a tool).
    shape: float
    #: tool + shape: a dilation is within this of the exact one, up to ``sampling``; an
    #: erosion, opening or closing is exact for a tool this close to the one asked for.
    total: float
    #: What total is held to: the ball's tolerance, or one ray spacing, per elementary step.
    target: float
    #: Half the diagonal of a ray cell: how far between rays the result is not sampled.
    sampling: float


class OffsetReport(TypedDict):
    """What :func:`dexmorph.offset` did, as ``dexmorph offset --json`` reports it."""

    #: A shape name, 'generators' (a tool 'g:...', an array or a Zonotope at radius 1) or
    #: 'factory'.
    shape: str
    fit: Fit
    operations: list[OperationReport]
    chain: list[ChainStep]
    #: How many resamplings between frames ran (the error bound grows with it).
    resamplings: int
    #: Rays of the first dexelization that ended unbalanced (dropped).
    unbalanced_rays: int
    seconds: OffsetSeconds
    #: The method asked for.
    method: MethodName
    #: The runs of the chain in order, with the path each took.
    runs: list[RunReport]
    #: Mesh path: the bound of its surface's dexelization (None otherwise).
    memory_estimate: MemoryEstimate | None
    #: The memory limit in force, bytes (None: no limit known).
    max_memory: int | None
    #: Method 'auto': why the mesh path was not taken (None when it was, or not asked).
    mesh_declined: str | None
    #: The zonotopes the mesh path ran: 'exact' (the whole sequence ran there) or
    #: 'dexel-hull' (the hull of what the dexel steps after it do, so that both halves of an
    #: opening or a closing use one tool); None when it did not run.
    mesh_tool: Literal["exact", "dexel-hull"] | None
    #: The refinement of the output lattice the dexel steps ran on (odd; 1 for none).
    oversample: int
    #: How far the result may be from the exact offset.
    error_bound: ErrorBound
    #: What the caller should hear about (also given as UserWarning): a bound above its
    #: target, an oversampling cut short by the memory limit.
    warnings: list[str]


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
    #: The name of the file the solid was first sampled from (a mesh), when known.
    source: str | None
    #: The unit of every length ('millimeter' for 3MF input), None for the source's own.
    units: str | None
    #: The scene document the solid was sampled from (compact JSON), only when it was.
    scene: NotRequired[str]
    #: The operations since the solid was sampled, in order.
    operations: list[OperationRecord]
    #: Creation parameters and anything else kept; an offset's are command ('offset'), input
    #: (the file it read, or None), resolution, direction, shape (as given, or 'generators',
    #: 'factory'), fit, tolerance, oversample, lattice_shortcut and method.
    parameters: dict[str, object]
