"""Type stub of the extension module behind :mod:`dexmorph` (checked by ``mypy.stubtest``)."""

import os
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from typing import Literal, final, overload

import numpy as np
import numpy.typing as npt
from typing_extensions import TypeAlias

from dexmorph._types import (
    Fit,
    GridMetadata,
    MethodName,
    OffsetReport,
    OperationPair,
    ResampleMethod,
    ShapeName,
)

_Vec3: TypeAlias = tuple[float, float, float]
_Direction: TypeAlias = str | Iterable[float]
_BBox: TypeAlias = list[list[float]]
_InsideRule: TypeAlias = Literal["auto", "strict", "winding"]
_Shape: TypeAlias = ShapeName | str | Zonotope | Callable[[float], Zonotope] | npt.ArrayLike
_Ops: TypeAlias = Sequence[OperationPair] | OperationPair
_Layer: TypeAlias = tuple[float, npt.NDArray[np.uint8]]

__all__ = [
    "DexelGrid",
    "DexmorphError",
    "Frame",
    "FrameMismatchError",
    "Implicit",
    "InvalidGridError",
    "InvalidMeshError",
    "InvalidParameterError",
    "Mesh",
    "ResourceLimitError",
    "Scene",
    "SliceLayers",
    "UnbalancedRaysError",
    "Voxels",
    "Zonotope",
    "__version__",
    "layer_contours",
    "layer_svg",
    "load",
    "load_mesh",
    "load_voxels",
    "offset",
    "slice",
]
__version__: str

class DexmorphError(ValueError):
    """A failure of the dexmorph core or of a file reader; the message is the core's one line."""

class InvalidMeshError(DexmorphError):
    """Triangles that cannot describe a solid (none, bad indices, non-finite coordinates)."""

class InvalidParameterError(DexmorphError):
    """A parameter out of its domain (zero direction, non-positive spacing, unknown name, ...)."""

class InvalidGridError(DexmorphError):
    """Arrays given as a dexel grid that break its invariants."""

class FrameMismatchError(DexmorphError):
    """Grids combined ray by ray whose frames differ."""

class UnbalancedRaysError(DexmorphError):
    """Rays that ended unbalanced: the mesh is not closed and oriented along them.

    `rays` is how many.
    """

    rays: int

class ResourceLimitError(DexmorphError):
    """Work that would exceed a limit (memory, index width)."""

def load_mesh(
    path: str | os.PathLike[str], inside: _InsideRule = "auto", weld: float | None = None
) -> Mesh:
    """Read a mesh file (STL, OBJ, PLY or 3MF, by extension) and validate it as a Mesh.

    `inside` and `weld` as for `Mesh`.

    Reader and validation errors raise DexmorphError (InvalidMeshError for validation) with
    the message the command line prints; a file that cannot be opened or read raises the
    OSError of the reason (FileNotFoundError, PermissionError, ...). Runs without the GIL.
    """

def load(path: str | os.PathLike[str]) -> DexelGrid:
    """Read a dexel grid from a .dex file, with its metadata (`DexelGrid.metadata`).

    A truncated, corrupted, other-version or inconsistent file raises DexmorphError with the
    message the command line prints; a file that cannot be opened or read raises the OSError
    of the reason (FileNotFoundError, PermissionError, ...). Runs without the GIL.
    """

@final
class Mesh:
    """A validated triangle mesh.

    Built from an (n, 3) array of vertex positions and an (m, 3) array of vertex indices per
    triangle (counter-clockwise seen from outside). The core checks coordinates are finite and
    indices in range, welds vertices at exactly the same position and drops triangles with two
    corners at one position; failures raise DexmorphError with the core's message.
    """

    def __new__(
        cls,
        vertices: npt.ArrayLike,
        faces: npt.ArrayLike,
        inside: _InsideRule = "auto",
        weld: float | None = None,
    ) -> Mesh:
        """Validate and weld a mesh given as vertex positions (n, 3) and triangles (m, 3).

        Vertices closer than `weld` (when given) are merged first. `inside` says which points
        the mesh bounds: "strict" a positive winding count (an open mesh's unbalanced rays are
        an error), "winding" a generalized winding number of at least 1/2 after orientation
        repair, "auto" strict for a closed, oriented mesh and otherwise repaired, then the
        winding rule where it stays open.
        """
    def inside_report(self) -> dict[str, object] | None:
        """What the inside rule found and did; None for a mesh dexmorph made.

        The keys of `dexmorph dexelize --json`'s `inside`: asked, ran, repaired, components,
        boundary_edges, boundary_loops, non_manifold_edges, triangles_flipped,
        components_flipped, inverted_shells, duplicated_shells, welded_vertices.
        """
    @property
    def uses_winding_rule(self) -> bool:
        """Whether the mesh's samplings take the generalized winding number (not the count)."""
    @property
    def vertices(self) -> npt.NDArray[np.float64]:
        """Welded vertex positions, (n, 3) float64, a read-only view on the mesh's memory."""
    @property
    def faces(self) -> npt.NDArray[np.uint32]:
        """Triangles as indices into `vertices`, (m, 3) uint32, a read-only view."""
    @property
    def input_vertices(self) -> int:
        """How many vertices were given before welding."""
    @property
    def dropped_triangles(self) -> int:
        """How many triangles were dropped for having two corners at one position."""
    @property
    def bbox(self) -> _BBox:
        """Bounding box of the vertices, [[xmin, ymin, zmin], [xmax, ymax, zmax]]."""
    def info(self) -> dict[str, object]:
        """Size, topology and volume, as `dexmorph info` reports them.

        Keys: triangles, vertices, dropped_triangles, bbox, closed, oriented, volume (None
        unless closed and oriented), boundary_edges, non_manifold_edges, misoriented_edges.
        """
    def dexelize(
        self,
        resolution: float,
        direction: _Direction = "z",
        margin: float | None = None,
        allow_unbalanced: bool = False,
    ) -> DexelGrid:
        """Sample the mesh along rays of spacing `resolution` in `direction`.

        The frame covers the bounding box grown by `margin` (default: one resolution).
        Unbalanced rays raise DexmorphError unless `allow_unbalanced`, which drops their
        intervals and counts them in the grid's `unbalanced_rays`. MemoryError when its
        memory bound exceeds 4/5 of what the process may still take (available memory,
        address-space and cgroup limits) or a large buffer cannot be allocated. Runs without
        the GIL; Ctrl-C cancels it.
        """
    def dexelize_in(self, frame: Frame, allow_unbalanced: bool = False) -> DexelGrid:
        """Sample the mesh along the rays of `frame` (for instance another grid's frame).

        Triangles reaching outside the frame's cells are counted in `clipped_triangles`.
        Runs without the GIL; Ctrl-C cancels it.
        """

@final
class Frame:
    """The geometry of a grid of parallel rays.

    Ray (i, j) passes through origin + (i + 0.5) delta u + (j + 0.5) delta w, has index
    j * nu + i, and depth t along it is t times the unit direction from there.
    """

    def __new__(
        cls,
        direction: Iterable[float],
        u: Iterable[float],
        w: Iterable[float],
        origin: Iterable[float],
        delta: float,
        nu: int,
        nw: int,
    ) -> Frame:
        """Build a frame from all its parts, checked by the core."""
    @staticmethod
    def covering(
        bbox: Iterable[Iterable[float]], direction: _Direction, delta: float, margin: float = 0.0
    ) -> Frame:
        """Build the lattice-anchored frame along `direction` covering `bbox` plus `margin`."""
    @property
    def direction(self) -> _Vec3:
        """Unit ray direction."""
    @property
    def u(self) -> _Vec3:
        """First in-plane basis vector (ray index i grows along it)."""
    @property
    def w(self) -> _Vec3:
        """Second in-plane basis vector (ray index j grows along it)."""
    @property
    def origin(self) -> _Vec3:
        """The corner of cell (0, 0) at depth 0."""
    @property
    def delta(self) -> float:
        """Ray spacing (cell side)."""
    @property
    def nu(self) -> int:
        """Number of rays along u."""
    @property
    def nw(self) -> int:
        """Number of rays along w."""
    @property
    def rays(self) -> int:
        """Total number of rays, nu * nw."""
    def point(self, i: int, j: int, t: float) -> _Vec3:
        """Return the point of ray (i, j) at depth t."""
    def to_local(self, p: Iterable[float]) -> _Vec3:
        """Return frame coordinates (x, y, t) of a point; ray (i, j) sits at (x, y) = (i, j)."""
    def __eq__(self, other: object, /) -> bool: ...
    def __ne__(self, other: object, /) -> bool: ...

@final
class DexelGrid:
    """A frame and, per ray, the sorted, disjoint closed intervals inside the solid.

    Stored flat: `offsets` (rays + 1 entries) into `depths` (a0 b0 a1 b1 ..., ray after ray).
    Grids are immutable; two grids are equal when their frames, domains and intervals are.
    """

    @staticmethod
    def from_arrays(
        frame: Frame,
        domain: tuple[float, float],
        offsets: npt.ArrayLike,
        depths: npt.ArrayLike,
    ) -> DexelGrid:
        """Build a grid from its arrays, checked by the core."""
    @property
    def frame(self) -> Frame:
        """The ray geometry."""
    @property
    def domain(self) -> tuple[float, float]:
        """The depth range (lo, hi) known to contain the solid."""
    @property
    def offsets(self) -> npt.NDArray[np.uint32]:
        """CSR offsets into `depths`, rays + 1 entries: a read-only view on the grid's memory."""
    @property
    def depths(self) -> npt.NDArray[np.float32]:
        """All interval endpoints, ray after ray: a read-only view on the grid's memory."""
    @property
    def unbalanced_rays(self) -> int:
        """Rays of the dexelization that ended unbalanced (0 for grids made otherwise)."""
    @property
    def negative_winding_rays(self) -> int:
        """Rays of the dexelization whose winding count went below zero (0 otherwise)."""
    @property
    def clipped_triangles(self) -> int:
        """Triangles reaching outside the frame's cells (0 for grids made otherwise)."""
    def ray(self, i: int, j: int | None = None) -> npt.NDArray[np.float32]:
        """Return the endpoints of ray (i, j), or of ray index i: a read-only view."""
    def stats(self) -> dict[str, object]:
        """Return the stats keys: rays, intervals, fragments, volume, bbox, unbalanced_rays."""
    def to_mesh(self, decimate: float | None = None) -> Mesh:
        """Return a closed, outward-oriented, 2-manifold triangle mesh of the dexel volume.

        Vertices on the rays are the interval endpoints; intervals holding no lattice point
        are left out. With `decimate`, the result stays within that distance of the full mesh,
        both ways, at vertices and at triangle centroids and edge midpoints. Runs without the
        GIL; Ctrl-C cancels it.
        """
    def dilate_along(self, d: float) -> DexelGrid:
        """Dilate by the segment [-d, d] along the rays."""
    def erode_along(self, d: float) -> DexelGrid:
        """Erode by the segment [-d, d] along the rays."""
    def union(self, other: DexelGrid) -> DexelGrid:
        """Regularized union with a grid of the same frame (else FrameMismatchError)."""
    def intersection(self, other: DexelGrid) -> DexelGrid:
        """Regularized intersection with a grid of the same frame (else FrameMismatchError)."""
    def difference(self, other: DexelGrid) -> DexelGrid:
        """Regularized difference with a grid of the same frame (else FrameMismatchError)."""
    @property
    def clipped_intervals(self) -> int:
        """Source intervals left partly outside the frame by `resample` (0 otherwise)."""
    @property
    def resample_method(self) -> ResampleMethod | None:
        """The method `resample` ran ('axis' or 'oblique'); None for grids made otherwise."""
    def resample(self, frame: Frame) -> DexelGrid:
        """Sample the dexel volume along the rays of `frame`, exactly.

        Sets the result's `clipped_intervals` and `resample_method`. Runs without the GIL;
        Ctrl-C cancels it.
        """
    @property
    def metadata(self) -> GridMetadata | None:
        """A loaded grid's file metadata or an offset's history (a fresh dict); else None."""
    def save(
        self, path: str | os.PathLike[str], metadata: Mapping[str, object] | None = None
    ) -> None:
        """Write the grid to a .dex file, bit for bit and atomically.

        `metadata` takes any of the keys tool, source, units, operations, parameters (JSON
        values); without it the grid's own `metadata` is written. `tool` defaults to this
        library. Another extension than .dex, unknown keys or wrong types raise DexmorphError
        before anything is written; a file that cannot be created raises the OSError of the
        reason. Runs without the GIL.
        """
    def with_domain(self, domain: tuple[float, float]) -> DexelGrid:
        """Return the same solid with depth domain (lo, hi), clipped to it."""
    def complement(self) -> DexelGrid:
        """Return the complement within the depth domain."""
    def __or__(self, other: DexelGrid, /) -> DexelGrid: ...
    def __and__(self, other: DexelGrid, /) -> DexelGrid: ...
    def __sub__(self, other: DexelGrid, /) -> DexelGrid: ...
    def __invert__(self) -> DexelGrid: ...
    def __eq__(self, other: object, /) -> bool: ...
    def __ne__(self, other: object, /) -> bool: ...

@final
class Zonotope:
    """A Minkowski sum of centred segments [-g, +g], one per generator g.

    Built by the static constructors: the four families and the ball approximation (scaled to
    `fit` the ball of radius r), or any generators. Immutable; equal when the generators are.
    """

    @staticmethod
    def cube(r: float, fit: Fit = "best") -> Zonotope:
        """Return the cube (3 axis generators) fitting the ball of radius `r`."""
    @staticmethod
    def rhombic_dodecahedron(r: float, fit: Fit = "best") -> Zonotope:
        """Return the rhombic dodecahedron (4 body diagonals) fitting the ball of radius `r`."""
    @staticmethod
    def truncated_octahedron(r: float, fit: Fit = "best") -> Zonotope:
        """Return the truncated octahedron (6 face diagonals) fitting the ball of radius `r`."""
    @staticmethod
    def truncated_cuboctahedron(r: float, fit: Fit = "best") -> Zonotope:
        """Return the truncated cuboctahedron (axes and face diagonals) fitting the ball."""
    @staticmethod
    def ball(r: float, tolerance: float, fit: Fit = "best") -> Zonotope:
        """Return a zonotope within `tolerance` of the ball of radius `r`, few generators.

        Lattice directions (9 generators at r / 10, best fit) down to 0.0137 r, which the dexel
        path runs without resampling; spread directions for tighter tolerances.
        """
    @staticmethod
    def from_generators(generators: npt.ArrayLike) -> Zonotope:
        """Return the zonotope of the generators, an array-like of shape (k, 3)."""
    @property
    def generators(self) -> npt.NDArray[np.float64]:
        """The generators as given, (k, 3) float64: a read-only view."""
    @property
    def construction(self) -> str | None:
        """The family or ball construction that built it; None for other zonotopes."""
    def support(self, n: Iterable[float]) -> float:
        """Return the support function h(n) = sum |g . n|."""
    def hausdorff_to_ball(self, r: float) -> float:
        """Return the exact Hausdorff distance to the ball of radius `r` at the origin."""
    def max_vertex_norm(self) -> float:
        """Return the circumradius (largest vertex norm)."""
    def min_facet_distance(self) -> float:
        """Return the inradius about the origin (smallest facet offset; 0 when flat)."""
    def vertices(self) -> npt.NDArray[np.float64]:
        """Return the vertices, each once, as an (n, 3) float64 array."""
    def mesh(self) -> Mesh:
        """Return a closed, outward-oriented triangulation of the boundary."""
    def reflected(self) -> Zonotope:
        """Return -Z (every generator negated)."""
    def scaled(self, s: float) -> Zonotope:
        """Return s Z (every generator times s, finite and non-zero)."""
    def volume(self) -> float:
        """Return the volume, in closed form."""
    def __len__(self) -> int:
        """Return the number of generators."""
    def __eq__(self, other: object, /) -> bool: ...
    def __ne__(self, other: object, /) -> bool: ...

@final
class Scene:
    """A parsed scene: its tree (identical subtrees shared), ready to be sampled in any frame.

    Built from a scene document's JSON text, the folder its relative paths start from, and the
    meshes and grids its leaves ``"<memory 0>"``, ``"<memory 1>"``, ... refer to. Files are read
    once, when it is built. :mod:`dexmorph.scene` builds it from a tree.
    """

    def __new__(
        cls,
        text: str,
        base: str | os.PathLike[str],
        memory: Sequence[Mesh | DexelGrid | Voxels] = ...,
    ) -> Scene:
        """Parse the document; errors name the node by its path in the scene."""
    @property
    def bbox(self) -> _BBox:
        """Bounding box of the scene, [[xmin, ymin, zmin], [xmax, ymax, zmax]]."""
    @property
    def text(self) -> str:
        """The document as parsed, compact."""
    def evaluate(
        self,
        resolution: float,
        direction: _Direction = "z",
        *,
        method: MethodName = "auto",
        max_memory: int | str | None = None,
    ) -> DexelGrid:
        """Sample the scene on the frame covering its bounding box plus one resolution."""
    def evaluate_in(
        self,
        frame: Frame,
        *,
        method: MethodName = "auto",
        max_memory: int | str | None = None,
    ) -> DexelGrid:
        """Sample the scene along the rays of `frame`."""

@final
class Implicit:
    """An implicit solid: ``f(x, y, z) <= 0`` within a box, a primitive, or a TPMS.

    ``Implicit(expression, box)`` parses the expression (an error names its column) and bounds
    it by `box`, ``[[x0, y0, z0], [x1, y1, z1]]``; the primitives and TPMS are the static
    methods. Every crossing of a ray with its surface is found and refined to f32 precision.
    """

    def __new__(cls, expression: str, box: npt.ArrayLike) -> Implicit:
        """Parse `expression` in x, y and z and bound it by `box`."""
    @staticmethod
    def sphere(radius: float, center: Iterable[float] = ...) -> Implicit:
        """The ball of `radius` about `center`."""
    @staticmethod
    def box(min: Iterable[float], max: Iterable[float]) -> Implicit:
        """The axis-aligned box from `min` to `max`."""
    @staticmethod
    def rounded_box(min: Iterable[float], max: Iterable[float], radius: float) -> Implicit:
        """The box from `min` to `max`, its edges and corners rounded by `radius`."""
    @staticmethod
    def cylinder(radius: float, base: Iterable[float], top: Iterable[float]) -> Implicit:
        """The capped cylinder of `radius` from the centre of `base` to that of `top`."""
    @staticmethod
    def cone(radius: float, base: Iterable[float], apex: Iterable[float]) -> Implicit:
        """The capped cone of base `radius` from the centre of `base` to its `apex`."""
    @staticmethod
    def torus(
        major: float,
        minor: float,
        center: Iterable[float] = ...,
        axis: Iterable[float] = ...,
    ) -> Implicit:
        """The torus about `center` around `axis`: a tube of radius `minor` at `major`."""
    @staticmethod
    def tpms(
        kind: str,
        period: float,
        box: npt.ArrayLike,
        rotate: Iterable[float] = ...,
        level: float = 0.0,
    ) -> Implicit:
        """One side of the TPMS `kind` of cell size `period` within `box`."""
    @property
    def bbox(self) -> _BBox:
        """Bounding box, [[xmin, ymin, zmin], [xmax, ymax, zmax]]."""
    def mapped(self, matrix: Sequence[Sequence[float]]) -> Implicit:
        """The solid mapped by an invertible 4x4 affine matrix (last row 0 0 0 1)."""
    def dexelize(
        self, resolution: float, direction: _Direction = "z", margin: float | None = None
    ) -> DexelGrid:
        """Sample the solid on the frame covering its box grown by `margin` (one resolution)."""
    def dexelize_in(self, frame: Frame) -> DexelGrid:
        """Sample the solid along the rays of `frame`."""

@final
class Voxels:
    """A voxel solid: an array indexed [i, j, k] along x, y, z, its centres mapped by an affine.

    Inside are the samples >= `threshold`, or == `label`, or (with neither) the nonzero ones;
    ``mode="cubes"`` is the union of their voxels' cubes, ``mode="levelset"`` the set where the
    trilinear interpolant is at least the level. `spacing` (and `origin`, the centre of voxel
    (0, 0, 0), default 0) or a 4x4 `affine` place the voxels in the world.
    """

    def __new__(
        cls,
        array: npt.ArrayLike,
        *,
        spacing: Iterable[float] | None = None,
        origin: Iterable[float] | None = None,
        affine: Sequence[Sequence[float]] | None = None,
        threshold: float | None = None,
        label: float | None = None,
        mode: str = "cubes",
    ) -> Voxels:
        """Make the solid of an array; see the class."""
    @property
    def dims(self) -> tuple[int, int, int]:
        """The array's dimensions along x, y and z."""
    @property
    def spacing(self) -> _Vec3:
        """The voxel's sides along its index axes."""
    @property
    def affine(self) -> list[list[float]]:
        """The affine map from indices (voxel centres) to the world, 4 rows of 4."""
    @property
    def mode(self) -> str:
        """'cubes' or 'levelset'."""
    @property
    def inside_voxels(self) -> int:
        """The voxels inside (cubes), or the samples at or above the level (levelset)."""
    @property
    def bbox(self) -> _BBox:
        """Bounding box, [[xmin, ymin, zmin], [xmax, ymax, zmax]]."""
    def dexelize(
        self,
        resolution: float | None = None,
        direction: _Direction = "z",
        margin: float | None = None,
    ) -> DexelGrid:
        """Sample the solid at `resolution` (default: its smallest voxel side)."""
    def native_frame(self) -> Frame | None:
        """The frame of rays through the voxel centres along a lattice axis, or None."""
    def dexelize_in(self, frame: Frame) -> DexelGrid:
        """Sample the solid along the rays of `frame`."""

def load_voxels(
    path: str | os.PathLike[str],
    *,
    threshold: float | None = None,
    label: float | None = None,
    spacing: Iterable[float] | None = None,
    origin: Iterable[float] | None = None,
    mode: str = "cubes",
) -> Voxels:
    """Read a voxel file (.npy, .nii, .nii.gz, .nrrd); .npy needs spacing and origin."""

@overload
def offset(
    solid: Mesh | DexelGrid | Implicit | Voxels | Scene,
    ops: _Ops,
    resolution: float,
    shape: _Shape = "ball",
    fit: Fit = "best",
    tolerance: float | None = None,
    oversample: float | None = None,
    direction: _Direction = "z",
    lattice_shortcut: bool = True,
    allow_unbalanced: bool = False,
    report: Literal[False] = False,
    method: MethodName = "auto",
    max_memory: int | str | None = None,
) -> DexelGrid: ...
@overload
def offset(
    solid: Mesh | DexelGrid | Implicit | Voxels | Scene,
    ops: _Ops,
    resolution: float,
    shape: _Shape = "ball",
    fit: Fit = "best",
    tolerance: float | None = None,
    oversample: float | None = None,
    direction: _Direction = "z",
    lattice_shortcut: bool = True,
    allow_unbalanced: bool = False,
    *,
    report: Literal[True],
    method: MethodName = "auto",
    max_memory: int | str | None = None,
) -> tuple[DexelGrid, OffsetReport]: ...
@overload
def offset(
    solid: Mesh | DexelGrid | Implicit | Voxels | Scene,
    ops: _Ops,
    resolution: float,
    shape: _Shape = "ball",
    fit: Fit = "best",
    tolerance: float | None = None,
    oversample: float | None = None,
    direction: _Direction = "z",
    lattice_shortcut: bool = True,
    allow_unbalanced: bool = False,
    report: bool = False,
    method: MethodName = "auto",
    max_memory: int | str | None = None,
) -> DexelGrid | tuple[DexelGrid, OffsetReport]: ...

@final
class SliceLayers:
    """The layers of a solid, bottom-up: iterating yields (z, image) per layer.

    z is the bottom of the layer's slab, image a (height, width) uint8 array with row 0 at the
    greatest y. Every iteration starts again from layer 0; `layers[k]` is one layer. Layers
    are computed a batch at a time without the GIL.
    """

    def __iter__(self) -> Iterator[_Layer]:
        """Iterate over the layers from layer 0, bottom-up, a batch at a time."""
    def __getitem__(self, k: int, /) -> _Layer:
        """Return layer k (negative k from the top); IndexError outside."""
    def __len__(self) -> int: ...
    @property
    def layers(self) -> int:
        """Number of layers."""
    @property
    def width(self) -> int:
        """Image width in pixels (along x)."""
    @property
    def height(self) -> int:
        """Image height in pixels (along y)."""
    @property
    def pixel(self) -> float:
        """Pixel side, in the model's units."""
    @property
    def layer_height(self) -> float:
        """Layer height, in the model's units."""
    @property
    def antialias(self) -> int | None:
        """Rays per pixel side of gray layers, or None for binary layers."""
    @property
    def z0(self) -> float:
        """The bottom of layer 0: the solid's lowest point."""
    @property
    def image_bounds(self) -> tuple[tuple[float, float], tuple[float, float]]:
        """The rectangle ((xmin, ymin), (xmax, ymax)) the images cover."""
    @property
    def grid(self) -> DexelGrid:
        """The grid the layers are cut from (z-up, spacing pixel / antialias)."""
    def slab(self, k: int) -> tuple[float, float]:
        """Return the slab (bottom, top) of layer k (negative k from the top), or IndexError."""

def slice(
    solid: Mesh | DexelGrid | Implicit | Voxels | Scene,
    layer_height: float,
    pixel: float | None = None,
    antialias: int | None = None,
    allow_unbalanced: bool = False,
) -> SliceLayers:
    """Cut a solid into printer layers: binary, or gray coverage of antialias^2 rays a pixel."""

def layer_contours(
    image: npt.NDArray[np.uint8],
) -> list[tuple[npt.NDArray[np.float64], bool, int | None]]:
    """Return (points, hole, parent) per contour of the pixels >= 128, in pixels, parents first."""

def layer_svg(image: npt.NDArray[np.uint8], pixel: float, title: str = "") -> str:
    """Return the SVG document of a layer image, in millimetres, as `dexmorph slice` writes it."""
