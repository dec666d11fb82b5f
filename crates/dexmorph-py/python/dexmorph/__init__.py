"""Offsetting solids for fabrication on dexel (ray) representations.

A :class:`Mesh` (validated, welded triangles; from arrays or :func:`load_mesh`) is sampled
along the rays of a :class:`Frame` into a :class:`DexelGrid`: per ray, the sorted closed
intervals of depth inside the solid. Grids dilate and erode by a segment along their rays
(:meth:`DexelGrid.dilate_along`, :meth:`DexelGrid.erode_along`), combine ray by ray with
grids of the same frame (``|``, ``&``, ``-``, ``~``) and resample exactly into any other frame
(:meth:`DexelGrid.resample`). :meth:`DexelGrid.save` writes a grid to a ``.dex`` file, bit for
bit, with metadata; :func:`load` reads it back. :meth:`DexelGrid.to_mesh` turns a grid back
into a closed, oriented triangle mesh, decimated under a bounded error if asked.

:func:`offset` dilates, erodes, opens and closes a mesh, a grid or a scene by a
:class:`Zonotope` (a Minkowski sum of segments: the cube, rhombic dodecahedron, truncated
octahedron and truncated cuboctahedron families, a ball approximation within a tolerance, or
any generators), as the chain of segment operations of Martinez et al. (2015), and says how
each step ran; by default (``method="auto"``) the leading run of dilations or erosions of a
closed mesh is computed exactly on the mesh (the paper's section 5), where that is exact, before
the dexel path takes over; ``method="dexel"`` runs every step on dexels.

:mod:`dexmorph.scene` builds CSG trees of meshes and grids with transforms and morphology
inside (``a | b``, ``a - b.transform(rotate=(0, 0, 30))``, ``a.dilate(1.0)``), writes and reads
them as scene files (JSON) and evaluates them into grids (:meth:`scene.Node.evaluate`);
:func:`offset` and :func:`slice` take them as solids.

Besides meshes, the solids are :class:`Implicit` (an expression ``f(x, y, z) <= 0`` within a
box, the primitives :func:`sphere`, :func:`box`, :func:`rounded_box`, :func:`cylinder`,
:func:`cone`, :func:`torus`, and the TPMS :func:`gyroid`, :func:`schwarz_p`, :func:`schwarz_d`,
:func:`lidinoid`), sampled along rays without a mesh, and :class:`Voxels` (a numpy array
indexed ``[i, j, k]`` along x, y, z, as nibabel returns it, or :func:`load_voxels` of a
``.npy``, ``.nii``, ``.nii.gz`` or ``.nrrd`` file); :func:`offset`, :func:`slice` and the
scenes take them all.

:func:`slice` cuts a solid into printer layers, bottom-up, as numpy images (binary, or gray
coverage with ``antialias``); :func:`layer_contours` and :func:`layer_svg` turn a layer image
into nested polygons and the SVG document ``dexmorph slice --format svg`` writes.

Operations are (name, radius) pairs, tuples or lists; shapes and directions also take the
command line's spellings (``shape="g:1,0,0;0,0,2"``, ``direction="-z"``). The grid
:func:`offset` returns carries its history in :attr:`DexelGrid.metadata`, which
:meth:`DexelGrid.save` writes. :class:`SliceLayers` can be iterated again and indexed.

Every failure of the core raises :class:`DexmorphError`, a :class:`ValueError` whose message
is the core's one line, as the subclass of its kind: :class:`InvalidMeshError`,
:class:`InvalidParameterError`, :class:`InvalidGridError`, :class:`FrameMismatchError`,
:class:`UnbalancedRaysError` (its ``rays`` is the count) or :class:`ResourceLimitError`. A
file that cannot be opened raises the :class:`OSError` of the reason
(:class:`FileNotFoundError`, :class:`PermissionError`, ...). Long operations release the GIL;
dexelization, resampling and offsets stop on Ctrl-C.

Example::

    import dexmorph

    mesh = dexmorph.load_mesh("part.stl")
    grid, report = dexmorph.offset(
        mesh, [("close", 1.0), ("erode", 0.5)], resolution=0.1, shape="ball", report=True
    )
    print(grid.stats()["volume"], report["resamplings"])
"""

from __future__ import annotations

from dexmorph import scene
from dexmorph._dexmorph import (
    DexelGrid,
    DexmorphError,
    Frame,
    FrameMismatchError,
    Implicit,
    InvalidGridError,
    InvalidMeshError,
    InvalidParameterError,
    Mesh,
    ResourceLimitError,
    SliceLayers,
    UnbalancedRaysError,
    Voxels,
    Zonotope,
    __version__,
    layer_contours,
    layer_svg,
    load,
    load_mesh,
    load_voxels,
)
from dexmorph._implicit import (
    box,
    cone,
    cylinder,
    gyroid,
    lidinoid,
    rounded_box,
    schwarz_d,
    schwarz_p,
    sphere,
    torus,
)
from dexmorph._solids import Solid, offset, slice
from dexmorph._types import (
    ChainStep,
    Direction,
    ErrorBound,
    Fit,
    GridMetadata,
    MemoryEstimate,
    MethodName,
    OffsetReport,
    OffsetSeconds,
    OperationName,
    OperationPair,
    OperationRecord,
    OperationReport,
    ResampleMethod,
    RunReport,
    SegmentMethod,
    ShapeName,
)

__all__ = [
    "ChainStep",
    "DexelGrid",
    "DexmorphError",
    "Direction",
    "ErrorBound",
    "Fit",
    "Frame",
    "FrameMismatchError",
    "GridMetadata",
    "Implicit",
    "InvalidGridError",
    "InvalidMeshError",
    "InvalidParameterError",
    "MemoryEstimate",
    "Mesh",
    "MethodName",
    "OffsetReport",
    "OffsetSeconds",
    "OperationName",
    "OperationPair",
    "OperationRecord",
    "OperationReport",
    "ResampleMethod",
    "ResourceLimitError",
    "RunReport",
    "SegmentMethod",
    "ShapeName",
    "SliceLayers",
    "Solid",
    "UnbalancedRaysError",
    "Voxels",
    "Zonotope",
    "__version__",
    "box",
    "cone",
    "cylinder",
    "gyroid",
    "layer_contours",
    "layer_svg",
    "lidinoid",
    "load",
    "load_mesh",
    "load_voxels",
    "offset",
    "rounded_box",
    "scene",
    "schwarz_d",
    "schwarz_p",
    "slice",
    "sphere",
    "torus",
]
