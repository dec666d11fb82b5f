"""Scenes: CSG trees of meshes, grids, voxels and implicit solids with morphology inside.

A scene is a tree of immutable nodes. Leaves are meshes (:func:`mesh`: a file, a
:class:`dexmorph.Mesh` or a trimesh object), dexel grids (:func:`grid`: a ``.dex`` file or a
:class:`dexmorph.DexelGrid`), voxel volumes (:func:`voxels`: a ``.npy``, ``.nii``,
``.nii.gz`` or ``.nrrd`` file, or a :class:`dexmorph.Voxels`), implicit solids
(:func:`implicit`: an expression in x, y, z within a box), the primitives :func:`sphere`,
:func:`box`, :func:`rounded_box`, :func:`cylinder`, :func:`cone` and :func:`torus`, and the
triply periodic minimal surfaces :func:`gyroid`, :func:`schwarz_p`, :func:`schwarz_d` and
:func:`lidinoid`; inner nodes combine them: ``a | b``, ``a & b``, ``a - b`` (or
:func:`union`, :func:`intersection`, :func:`difference` of any number of nodes),
:meth:`Node.complement` within a box, :meth:`Node.transform`, and the morphology nodes
:meth:`Node.dilate`, :meth:`Node.erode`, :meth:`Node.open`, :meth:`Node.close`,
:meth:`Node.shell` and :meth:`Node.sheet`. Arguments are checked when a node is built: a bad
one raises ValueError or TypeError with a one-line message.

A tree is the document of a scene file (``docs/scene-format.md``): :meth:`Node.to_dict`,
:meth:`Node.to_json` (which writes the file, with paths relative to its folder) and
:func:`from_json` / :func:`load` read back the same tree, ``from_json(n.to_json()) == n``.
:meth:`Node.evaluate` samples a tree into a :class:`dexmorph.DexelGrid` through the
extension's scene parser (the command line's), so a tree and its file give the same grid bit
for bit; :func:`dexmorph.offset` and :func:`dexmorph.slice` take trees as solids. Trees are
walked recursively on the Python side: wide trees (a union of 10,000 nodes) are fine, chains
deeper than Python's recursion limit (about 1,000 nested nodes) raise RecursionError.

Example::

    from dexmorph import scene

    part = scene.mesh("part.stl")
    cut = part - part.transform(rotate=(0, 0, 30), translate=(10, 0, 0))
    model = cut.dilate(1.0, shape="truncated-octahedron")
    model.to_json("model.json")
"""

from __future__ import annotations

import abc
import json
import math
import os
import typing
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
import numpy.typing as npt

from dexmorph._dexmorph import DexelGrid, Frame, Mesh, Scene, Voxels, Zonotope
from dexmorph._types import Direction, Fit, MethodName

#: Three coordinates.
Vec3 = tuple[float, float, float]

#: A box ``((x0, y0, z0), (x1, y1, z1))``.
Box = tuple[Vec3, Vec3]

#: A row-major 4x4 matrix whose last row is 0 0 0 1.
Matrix = tuple[tuple[float, float, float, float], ...]

#: What a morphology node is by: a shape name (``"ball"``, ``"cube"``, ...), a tool
#: ``"g:X,Y,Z;..."``, a :class:`dexmorph.Zonotope` or an (k, 3) array-like of generators, the
#: last two at radius 1.
ShapeArg = typing.Union[str, Zonotope, npt.ArrayLike]

#: A shape as a node keeps it: the name or tool text as given, or the generators at radius 1.
ShapeValue = typing.Union[str, tuple[Vec3, ...]]

#: The shape names of a scene file (and of ``dexmorph offset --shape``).
SHAPE_NAMES = (
    "ball",
    "cube",
    "rhombic-dodecahedron",
    "truncated-octahedron",
    "truncated-cuboctahedron",
)

_FITS = ("best", "inside", "outside")

#: A scene document as :mod:`json` reads it.
Document = dict[str, Any]


def _number(value: object, what: str) -> float:
    """A finite number (not a bool) as a float."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise TypeError(f"{what} must be a number, got {type(value).__name__}")
    x = float(value)
    if not math.isfinite(x):
        raise ValueError(f"{what} must be finite, got {x}")
    return x


def _numbers(value: object, n: int, what: str) -> tuple[float, ...]:
    """Exactly `n` finite numbers from a sequence or array."""
    if isinstance(value, (str, bytes)) or not isinstance(value, (Sequence, np.ndarray)):
        raise TypeError(f"{what} needs {n} numbers, got {type(value).__name__}")
    items = list(value)
    if len(items) != n:
        raise ValueError(f"{what} needs {n} numbers, got {len(items)}")
    return tuple(_number(x, what) for x in items)


def _vec3(value: object, what: str) -> Vec3:
    x, y, z = _numbers(value, 3, what)
    return (x, y, z)


def _shape_value(shape: object) -> ShapeValue:
    """A shape argument checked and kept as a node keeps it."""
    if isinstance(shape, str):
        if shape.startswith("g:"):
            _tool_generators(shape)
            return shape
        if shape not in SHAPE_NAMES:
            raise ValueError(
                f"unknown shape '{shape}' (expected {', '.join(SHAPE_NAMES)}, g:X,Y,Z;..., a "
                "Zonotope or generators of shape (k, 3))"
            )
        return shape
    if isinstance(shape, Zonotope):
        rows = shape.generators
    else:
        try:
            rows = np.asarray(shape, dtype=np.float64)
        except (TypeError, ValueError) as e:
            raise TypeError(
                f"shape must be a name, 'g:X,Y,Z;...', a Zonotope or generators of shape "
                f"(k, 3), got {type(shape).__name__}"
            ) from e
        if rows.ndim != 2 or rows.shape[1] != 3 or rows.shape[0] == 0:
            raise ValueError(f"generators must have shape (k, 3) with k >= 1, got {rows.shape}")
        Zonotope.from_generators(rows)
    return tuple((float(x), float(y), float(z)) for x, y, z in rows.tolist())


def _tool_generators(spec: str) -> None:
    """Checks a tool ``g:X,Y,Z;...`` as the core reads it."""
    rows = []
    for g in spec[2:].split(";"):
        if not g.strip():
            continue
        try:
            c = [float(x) for x in g.split(",")]
        except ValueError:
            c = []
        if len(c) != 3:
            raise ValueError(f"generator '{g}' of tool '{spec}' is not X,Y,Z")
        rows.append(c)
    Zonotope.from_generators(np.asarray(rows, dtype=np.float64).reshape(-1, 3))


def _fit_value(fit: object, shape: ShapeValue, default: Fit) -> Fit | None:
    """The fit a node keeps: the given or default one for a name, None for a tool."""
    if fit is not None and fit not in _FITS:
        raise ValueError(f"unknown fit '{fit}' (expected inside, outside or best)")
    if isinstance(shape, str) and not shape.startswith("g:"):
        return typing.cast(Fit, default if fit is None else fit)
    if fit is not None:
        raise ValueError("fit does not apply to a tool (generators)")
    return None


def _tolerance_value(tolerance: object, shape: ShapeValue) -> float | None:
    if tolerance is None:
        return None
    t = _number(tolerance, "tolerance")
    if shape != "ball":
        name = shape if isinstance(shape, str) and not shape.startswith("g:") else "generators"
        raise ValueError(f"tolerance applies to the ball only, not {name}")
    if t <= 0.0:
        raise ValueError(f"tolerance {t} must be positive")
    return t


def _shape_json(shape: ShapeValue) -> str | dict[str, list[list[float]]]:
    if isinstance(shape, str):
        return shape
    return {"generators": [list(g) for g in shape]}


def _shape_repr(shape: ShapeValue) -> str:
    if isinstance(shape, str):
        return repr(shape)
    return repr([list(g) for g in shape])


class _Writer:
    """How a document names its leaves.

    Paths are made relative to a folder (None: as given); leaves held in memory are refused,
    or referenced as ``<memory k>`` in the order met.
    """

    def __init__(
        self, folder: str | None, memory: list[Mesh | DexelGrid | Voxels] | None
    ) -> None:
        self.folder = folder
        self.memory = memory
        #: The index in `memory` of each object held there, by identity.
        self.index: dict[int, int] = {}

    def path(self, path: str) -> str:
        if self.folder is None:
            return path
        try:
            return os.path.relpath(os.path.abspath(path), self.folder)
        except ValueError:
            return os.path.abspath(path)

    def held(self, kind: str, obj: Mesh | DexelGrid | Voxels) -> str:
        if self.memory is None:
            raise ValueError(
                f"scene.{kind}({type(obj).__name__}) is held in memory and has no path: save "
                f"it to a file and use scene.{kind}(path) to write the scene"
            )
        k = self.index.setdefault(id(obj), len(self.memory))
        if k == len(self.memory):
            self.memory.append(obj)
        return f"<memory {k}>"


class Node(abc.ABC):
    """A node of a scene: a leaf or an operation on other nodes. Immutable.

    Nodes are equal when their trees are (leaves by path, or by the very object held in
    memory; a grid held in memory by its content).
    """

    #: The kind key of the scene file.
    kind: ClassVar[str]

    def __or__(self, other: Node) -> Node:
        """Return the union; unions of unions are flattened."""
        if not isinstance(other, Node):
            return NotImplemented
        return Union(*_flat(Union, self), *_flat(Union, other))

    def __and__(self, other: Node) -> Node:
        """Return the intersection; intersections of intersections are flattened."""
        if not isinstance(other, Node):
            return NotImplemented
        return Intersection(*_flat(Intersection, self), *_flat(Intersection, other))

    def __sub__(self, other: Node) -> Node:
        """Return the difference; ``a - b - c`` is one difference of three children."""
        if not isinstance(other, Node):
            return NotImplemented
        return Difference(*_flat(Difference, self), other)

    def complement(self, box: npt.ArrayLike) -> Complement:
        """Return the box ``[[x0, y0, z0], [x1, y1, z1]]`` minus this node."""
        return _make(Complement, self, box)

    def transform(
        self,
        *,
        scale: float | npt.ArrayLike | None = None,
        rotate: npt.ArrayLike | None = None,
        axis: npt.ArrayLike | None = None,
        angle: float | None = None,
        translate: npt.ArrayLike | None = None,
        matrix: npt.ArrayLike | None = None,
    ) -> Transform:
        """Return this node scaled, then rotated, then translated; or by a 4x4 matrix.

        Args:
            scale: A number (uniform) or 3 numbers (per axis), non-zero.
            rotate: Degrees about the fixed x, then y, then z axis, about the origin.
            axis: The axis of a rotation by `angle` degrees (instead of `rotate`).
            angle: Degrees about `axis`.
            translate: 3 numbers.
            matrix: A row-major 4x4 matrix, last row 0 0 0 1, alone.
        """
        return _make(Transform, self, scale, rotate, axis, angle, translate, matrix)

    def dilate(
        self,
        radius: float,
        shape: ShapeArg = "ball",
        fit: Fit | None = None,
        tolerance: float | None = None,
    ) -> Dilate:
        """Return the dilation by `shape` at `radius` (>= 0).

        Args:
            radius: The radius, >= 0 (0 is the identity).
            shape: A name, ``"g:X,Y,Z;..."``, a Zonotope or (k, 3) generators at radius 1.
            fit: ``"best"`` (the default), ``"inside"`` or ``"outside"``; names only.
            tolerance: The ball's Hausdorff tolerance (default: radius / 10); ball only.
        """
        return _make(Dilate, self, radius, shape, fit, tolerance)

    def erode(
        self,
        radius: float,
        shape: ShapeArg = "ball",
        fit: Fit | None = None,
        tolerance: float | None = None,
    ) -> Erode:
        """Return the erosion by `shape` at `radius`; arguments as :meth:`dilate`."""
        return _make(Erode, self, radius, shape, fit, tolerance)

    def open(
        self,
        radius: float,
        shape: ShapeArg = "ball",
        fit: Fit | None = None,
        tolerance: float | None = None,
    ) -> Open:
        """Return the opening by `shape` at `radius`; arguments as :meth:`dilate`."""
        return _make(Open, self, radius, shape, fit, tolerance)

    def close(
        self,
        radius: float,
        shape: ShapeArg = "ball",
        fit: Fit | None = None,
        tolerance: float | None = None,
    ) -> Close:
        """Return the closing by `shape` at `radius`; arguments as :meth:`dilate`."""
        return _make(Close, self, radius, shape, fit, tolerance)

    def shell(
        self,
        thickness: float,
        shape: ShapeArg = "ball",
        fit: Fit | None = None,
        tolerance: float | None = None,
    ) -> Shell:
        """Return the part within `thickness` (> 0) inside the boundary: ``M - M.erode(t)``.

        Shape, fit (default ``"best"``) and tolerance as :meth:`dilate`.
        """
        return _make(Shell, self, thickness, shape, fit, tolerance)

    def sheet(
        self,
        thickness: float,
        shape: ShapeArg = "ball",
        fit: Fit | None = None,
        tolerance: float | None = None,
    ) -> Sheet:
        """Return the set within `thickness` / 2 of the boundary (`thickness` > 0).

        Shape and tolerance as :meth:`dilate`; fit defaults to ``"outside"``, so that the
        wall is never thinner than `thickness`.
        """
        return _make(Sheet, self, thickness, shape, fit, tolerance)

    def to_dict(self) -> Document:
        """Return the scene document of this tree, as ``json.loads`` would read it.

        Leaf paths are as given. A leaf held in memory has no path: ValueError.
        """
        return self._document(_Writer(None, None))

    def to_json(self, path: str | os.PathLike[str] | None = None, indent: int | None = 2) -> str:
        """Return the scene file's text; with `path`, also write it there.

        The leaves' paths (relative to the current folder, or absolute) are written relative
        to the folder of `path`. A leaf held in memory has no path: ValueError.
        """
        folder = None if path is None else os.path.dirname(os.path.abspath(os.fspath(path)))
        text = json.dumps(self._document(_Writer(folder, None)), indent=indent) + "\n"
        if path is not None:
            with open(path, "w", encoding="utf-8") as f:
                f.write(text)
        return text

    def evaluate(
        self,
        resolution: float,
        direction: Direction = "z",
        *,
        method: MethodName = "auto",
        max_memory: int | str | None = None,
    ) -> DexelGrid:
        """Sample the scene along rays of spacing `resolution` in `direction`.

        The frame covers the scene's bounding box grown by one resolution, as
        :meth:`dexmorph.Mesh.dexelize` builds it and ``dexmorph dexelize`` does for a scene
        file. Leaves are sampled in the frames their parents need and combined ray by ray.

        Args:
            resolution: The ray spacing.
            direction: An axis name (``"z"``, ``"-x"``), ``"X,Y,Z"`` or three numbers.
            method: How the morphology nodes run: ``"auto"``, ``"mesh"`` or ``"dexel"``.
            max_memory: A bound of a dexelization's memory, bytes or ``"8G"``.

        Files are read when it is called (a leaf file that cannot be read raises the OSError
        of the reason, FileNotFoundError, PermissionError, ..., naming the node); runs without
        the GIL; Ctrl-C cancels it.
        """
        return self._parsed().evaluate(resolution, direction, method=method, max_memory=max_memory)

    def evaluate_in(
        self,
        frame: Frame,
        *,
        method: MethodName = "auto",
        max_memory: int | str | None = None,
    ) -> DexelGrid:
        """Sample the scene along the rays of `frame`; arguments as :meth:`evaluate`."""
        return self._parsed().evaluate_in(frame, method=method, max_memory=max_memory)

    def bbox(self) -> list[list[float]]:
        """Return the scene's bounding box, ``[[x0, y0, z0], [x1, y1, z1]]`` (files are read)."""
        return self._parsed().bbox

    def _parsed(self) -> Scene:
        """The tree parsed by the extension, the leaves held in memory passed along."""
        memory: list[Mesh | DexelGrid | Voxels] = []
        text = json.dumps(self._document(_Writer(None, memory)))
        return Scene(text, os.getcwd(), memory)

    @abc.abstractmethod
    def _document(self, writer: _Writer) -> Document:
        """The document of the tree, leaves named by `writer`."""

    @abc.abstractmethod
    def _expression(self) -> str:
        """The Python expression that builds the tree."""

    def __repr__(self) -> str:
        """Return the Python expression that builds the tree."""
        return self._expression()


_N = typing.TypeVar("_N", bound=Node)


def _make(cls: type[_N], *arguments: object) -> _N:
    """A node built from arguments of any type: its class checks and normalizes them."""
    return typing.cast(Callable[..., _N], cls)(*arguments)


def _flat(kind: type[SetOperation], node: Node) -> tuple[Node, ...]:
    """The children of `node` when it is of `kind`, else `node` alone."""
    if isinstance(node, kind) and type(node) is kind:
        return node.children
    return (node,)


@dataclass(frozen=True, eq=True, repr=False)
class MeshLeaf(Node):
    """A mesh: the path of a mesh file (STL, OBJ, PLY, 3MF) or a Mesh held in memory."""

    kind: ClassVar[str] = "mesh"
    source: str | Mesh

    def __post_init__(self) -> None:
        """Keeps a path normalized, or a Mesh as it is."""
        if isinstance(self.source, Mesh):
            return
        if not isinstance(self.source, (str, os.PathLike)):
            raise TypeError(
                f"scene.mesh takes a path, a Mesh or a trimesh, got {type(self.source).__name__}"
            )
        object.__setattr__(self, "source", os.path.normpath(os.fspath(self.source)))

    def _document(self, writer: _Writer) -> Document:
        if isinstance(self.source, Mesh):
            return {"mesh": writer.held("mesh", self.source)}
        return {"mesh": writer.path(self.source)}

    def _expression(self) -> str:
        return f"scene.mesh({self.source!r})"


@dataclass(frozen=True, eq=True, repr=False)
class GridLeaf(Node):
    """A dexel grid: the path of a ``.dex`` file or a DexelGrid held in memory."""

    kind: ClassVar[str] = "grid"
    source: str | DexelGrid

    def __post_init__(self) -> None:
        """Keeps a path normalized, or a DexelGrid as it is."""
        if isinstance(self.source, DexelGrid):
            return
        if not isinstance(self.source, (str, os.PathLike)):
            raise TypeError(
                f"scene.grid takes a path or a DexelGrid, got {type(self.source).__name__}"
            )
        object.__setattr__(self, "source", os.path.normpath(os.fspath(self.source)))

    def __hash__(self) -> int:
        """Hash by path (all grids held in memory share one hash: they compare by content)."""
        return hash(("grid", self.source if isinstance(self.source, str) else None))

    def _document(self, writer: _Writer) -> Document:
        if isinstance(self.source, DexelGrid):
            return {"grid": writer.held("grid", self.source)}
        return {"grid": writer.path(self.source)}

    def _expression(self) -> str:
        return f"scene.grid({self.source!r})"


@dataclass(frozen=True, eq=True, repr=False, init=False)
class SetOperation(Node):
    """A union, intersection or difference (the first child minus the others)."""

    children: tuple[Node, ...]

    def __init__(self, *children: Node) -> None:
        """Combine one or more nodes."""
        if not children:
            raise ValueError(f"{self.kind} needs at least one node")
        for c in children:
            if not isinstance(c, Node):
                raise TypeError(f"{self.kind} takes scene nodes, got {type(c).__name__}")
        object.__setattr__(self, "children", tuple(children))

    def _document(self, writer: _Writer) -> Document:
        return {self.kind: [c._document(writer) for c in self.children]}

    def _expression(self) -> str:
        return f"scene.{self.kind}({', '.join(map(repr, self.children))})"


@dataclass(frozen=True, eq=True, repr=False, init=False)
class Union(SetOperation):
    """The union of the children."""

    kind: ClassVar[str] = "union"


@dataclass(frozen=True, eq=True, repr=False, init=False)
class Intersection(SetOperation):
    """The intersection of the children."""

    kind: ClassVar[str] = "intersection"


@dataclass(frozen=True, eq=True, repr=False, init=False)
class Difference(SetOperation):
    """The first child minus the others."""

    kind: ClassVar[str] = "difference"


@dataclass(frozen=True, eq=True, repr=False)
class Complement(Node):
    """The box ``((x0, y0, z0), (x1, y1, z1))`` minus the child."""

    kind: ClassVar[str] = "complement"
    child: Node
    box: Box

    def __post_init__(self) -> None:
        """Checks the child and the box (2 corners, min < max)."""
        _check_child(self.kind, self.child)
        object.__setattr__(self, "box", _box(self.box))

    def _document(self, writer: _Writer) -> Document:
        return {self.kind: self.child._document(writer), "box": [list(c) for c in self.box]}

    def _expression(self) -> str:
        return f"{self.child!r}.complement({[list(c) for c in self.box]!r})"


def _box(corners: object, what: str = "box") -> Box:
    """Two corners ``[[x0, y0, z0], [x1, y1, z1]]``, min < max on every axis."""
    if isinstance(corners, (str, bytes)) or not isinstance(corners, (Sequence, np.ndarray)):
        raise TypeError(f"{what} must be [[x0, y0, z0], [x1, y1, z1]], got {corners!r}")
    if len(corners) != 2:
        raise ValueError(f"{what} needs 2 corners, got {len(corners)}")
    lo, hi = _vec3(corners[0], f"{what} corner"), _vec3(corners[1], f"{what} corner")
    if any(a >= b for a, b in zip(lo, hi)):
        raise ValueError(f"{what} needs min < max on every axis, got {list(lo)} to {list(hi)}")
    return (lo, hi)


def _positive(value: object, what: str) -> float:
    """A finite number > 0."""
    x = _number(value, what)
    if x <= 0.0:
        raise ValueError(f"{what} {x} must be positive")
    return x


def _corners(box: Box) -> list[list[float]]:
    return [list(c) for c in box]


@dataclass(frozen=True, eq=True, repr=False)
class VoxelsLeaf(Node):
    """A voxel volume: a voxel file's path and how to read it, or a Voxels held in memory."""

    kind: ClassVar[str] = "voxels"
    source: str | Voxels
    threshold: float | None = None
    label: float | None = None
    spacing: Vec3 | None = None
    origin: Vec3 | None = None
    mode: str | None = None

    def __post_init__(self) -> None:
        """Keeps a path normalized and its options checked, or a Voxels as it is."""
        options = (self.threshold, self.label, self.spacing, self.origin, self.mode)
        if isinstance(self.source, Voxels):
            if any(o is not None for o in options):
                raise ValueError(
                    "a Voxels is made already: threshold, label, spacing, origin and mode "
                    "apply to a file"
                )
            return
        if not isinstance(self.source, (str, os.PathLike)):
            raise TypeError(
                f"scene.voxels takes a path or a Voxels, got {type(self.source).__name__}"
            )
        object.__setattr__(self, "source", os.path.normpath(os.fspath(self.source)))
        if self.threshold is not None and self.label is not None:
            raise ValueError("threshold and label exclude each other: give one")
        for key in ("threshold", "label"):
            value = getattr(self, key)
            if value is not None:
                object.__setattr__(self, key, _number(value, key))
        if self.spacing is not None:
            sides = _vec3(self.spacing, "spacing")
            if any(c <= 0.0 for c in sides):
                raise ValueError(f"spacing {list(sides)} must be 3 positive lengths")
            object.__setattr__(self, "spacing", sides)
        if self.origin is not None:
            object.__setattr__(self, "origin", _vec3(self.origin, "origin"))
        if self.mode is not None and self.mode not in ("cubes", "levelset"):
            raise ValueError(f"unknown voxel mode '{self.mode}' (expected cubes or levelset)")
        if self.source.lower().endswith(".npy") and (self.spacing is None or self.origin is None):
            raise ValueError(
                "a .npy file holds no geometry: spacing (the voxel's sides) and origin (the "
                "centre of voxel (0, 0, 0)) are required"
            )

    def _options(self) -> dict[str, Any]:
        keys = ("threshold", "label", "spacing", "origin", "mode")
        values = {k: getattr(self, k) for k in keys}
        given = {k: v for k, v in values.items() if v is not None}
        return {k: list(v) if isinstance(v, tuple) else v for k, v in given.items()}

    def _document(self, writer: _Writer) -> Document:
        if isinstance(self.source, Voxels):
            return {"voxels": writer.held("voxels", self.source)}
        return {"voxels": writer.path(self.source), **self._options()}

    def _expression(self) -> str:
        options = "".join(f", {k}={v!r}" for k, v in self._options().items())
        return f"scene.voxels({self.source!r}{options})"


@dataclass(frozen=True, eq=True, repr=False)
class ImplicitLeaf(Node):
    """The points of `box` where `expression` (in x, y, z) is at most 0."""

    kind: ClassVar[str] = "implicit"
    expression: str
    box: Box

    def __post_init__(self) -> None:
        """Checks the expression is text (the core parses it) and the box."""
        if not isinstance(self.expression, str):
            raise TypeError(
                f"implicit takes an expression as a string, got {type(self.expression).__name__}"
            )
        if not self.expression.strip():
            raise ValueError("implicit takes an expression in x, y and z, got an empty string")
        object.__setattr__(self, "box", _box(self.box))

    def _document(self, writer: _Writer) -> Document:
        return {"implicit": self.expression, "box": _corners(self.box)}

    def _expression(self) -> str:
        return f"scene.implicit({self.expression!r}, {_corners(self.box)!r})"


@dataclass(frozen=True, eq=True, repr=False, init=False)
class PrimitiveLeaf(Node):
    """A closed-form primitive: its kind, the kind key's value and its parameters.

    The kinds are ``sphere``, ``box``, ``rounded-box``, ``cylinder``, ``cone`` and ``torus``.
    """

    kind: ClassVar[str] = "primitive"
    form: str
    value: float | Box
    parameters: tuple[tuple[str, float | Vec3], ...]

    def __init__(
        self, form: str, value: float | Box, parameters: dict[str, float | Vec3]
    ) -> None:
        """Keeps the checked primitive; parameters in a fixed order."""
        object.__setattr__(self, "form", form)
        object.__setattr__(self, "value", value)
        object.__setattr__(self, "parameters", tuple(parameters.items()))

    def _document(self, writer: _Writer) -> Document:
        value = _corners(self.value) if isinstance(self.value, tuple) else self.value
        rest = {k: list(v) if isinstance(v, tuple) else v for k, v in self.parameters}
        return {self.form: value, **rest}

    def _expression(self) -> str:
        name = self.form.replace("-", "_")
        if isinstance(self.value, tuple):
            lo, hi = self.value
            first = f"{list(lo)!r}, {list(hi)!r}"
        else:
            first = repr(self.value)
        rest = "".join(
            f", {k}={list(v) if isinstance(v, tuple) else v!r}" for k, v in self.parameters
        )
        return f"scene.{name}({first}{rest})"


@dataclass(frozen=True, eq=True, repr=False, init=False)
class TpmsLeaf(Node):
    """One side of a triply periodic minimal surface within a box."""

    kind: ClassVar[str] = "tpms"
    family: str
    period: float
    box: Box
    rotate: Vec3 | None
    level: float | None

    def __init__(
        self,
        family: str,
        period: float,
        box: npt.ArrayLike,
        rotate: npt.ArrayLike | None = None,
        level: float | None = None,
    ) -> None:
        """Checks the family, the period (> 0), the box, the rotation and the level."""
        if family not in TPMS_NAMES:
            raise ValueError(f"unknown TPMS '{family}' (expected {', '.join(TPMS_NAMES)})")
        object.__setattr__(self, "family", family)
        object.__setattr__(self, "period", _positive(period, "period"))
        object.__setattr__(self, "box", _box(box))
        object.__setattr__(self, "rotate", None if rotate is None else _vec3(rotate, "rotate"))
        object.__setattr__(self, "level", None if level is None else _number(level, "level"))

    def _document(self, writer: _Writer) -> Document:
        document: Document = {self.family: self.period, "box": _corners(self.box)}
        if self.rotate is not None:
            document["rotate"] = list(self.rotate)
        if self.level is not None:
            document["level"] = self.level
        return document

    def _expression(self) -> str:
        rest = "" if self.rotate is None else f", rotate={list(self.rotate)!r}"
        rest += "" if self.level is None else f", level={self.level!r}"
        name = self.family.replace("-", "_")
        return f"scene.{name}({self.period!r}, {_corners(self.box)!r}{rest})"


#: The TPMS kinds of a scene file.
TPMS_NAMES = ("gyroid", "schwarz-p", "schwarz-d", "lidinoid")


def _check_child(kind: str, child: object) -> None:
    if not isinstance(child, Node):
        raise TypeError(f"{kind} takes a scene node, got {type(child).__name__}")


@dataclass(frozen=True, eq=True, repr=False)
class Transform(Node):
    """The child scaled, then rotated, then translated; or by a 4x4 matrix."""

    kind: ClassVar[str] = "transform"
    child: Node
    #: A number (uniform) or 3 numbers.
    scale: float | Vec3 | None = None
    #: Degrees about the fixed x, then y, then z axis.
    rotate: Vec3 | None = None
    #: The axis of a rotation by `angle` degrees.
    axis: Vec3 | None = None
    angle: float | None = None
    translate: Vec3 | None = None
    #: Row-major, last row 0 0 0 1; alone.
    matrix: Matrix | None = None

    def __post_init__(self) -> None:
        """Checks and normalizes the parameters."""
        _check_child(self.kind, self.child)
        if self.matrix is not None:
            if any(
                p is not None
                for p in (self.scale, self.rotate, self.axis, self.angle, self.translate)
            ):
                raise ValueError("matrix goes alone, without scale, rotate or translate")
            object.__setattr__(self, "matrix", _matrix(self.matrix))
            return
        if all(p is None for p in (self.scale, self.rotate, self.axis, self.angle, self.translate)):
            raise ValueError("transform needs scale, rotate, axis and angle, translate or matrix")
        if self.scale is not None:
            object.__setattr__(self, "scale", _scale(self.scale))
        if self.rotate is not None:
            if self.axis is not None or self.angle is not None:
                raise ValueError("rotate goes without axis and angle")
            object.__setattr__(self, "rotate", _vec3(self.rotate, "rotate"))
        if (self.axis is None) != (self.angle is None):
            raise ValueError("axis and angle go together")
        if self.axis is not None:
            axis = _vec3(self.axis, "axis")
            if axis == (0.0, 0.0, 0.0):
                raise ValueError("axis must not be zero")
            object.__setattr__(self, "axis", axis)
            object.__setattr__(self, "angle", _number(self.angle, "angle"))
        if self.translate is not None:
            object.__setattr__(self, "translate", _vec3(self.translate, "translate"))

    def _parameters(self) -> dict[str, Any]:
        p: dict[str, Any] = {}
        if self.matrix is not None:
            p["matrix"] = [list(r) for r in self.matrix]
        if self.scale is not None:
            p["scale"] = self.scale if isinstance(self.scale, float) else list(self.scale)
        if self.rotate is not None:
            p["rotate"] = list(self.rotate)
        if self.axis is not None:
            p["rotate"] = {"axis": list(self.axis), "angle": self.angle}
        if self.translate is not None:
            p["translate"] = list(self.translate)
        return p

    def _document(self, writer: _Writer) -> Document:
        return {self.kind: self.child._document(writer), **self._parameters()}

    def _expression(self) -> str:
        fields = ("scale", "rotate", "axis", "angle", "translate", "matrix")
        args = [f"{f}={getattr(self, f)!r}" for f in fields if getattr(self, f) is not None]
        return f"{self.child!r}.transform({', '.join(args)})"


def _scale(value: object) -> float | Vec3:
    if isinstance(value, (Sequence, np.ndarray)) and not isinstance(value, (str, bytes)):
        s: float | Vec3 = _vec3(value, "scale")
        factors: Iterable[float] = typing.cast(Vec3, s)
    else:
        s = _number(value, "scale")
        factors = (s,)
    if any(f == 0.0 for f in factors):
        raise ValueError("scale must not be zero")
    return s


def _matrix(value: object) -> Matrix:
    if isinstance(value, (str, bytes)) or not isinstance(value, (Sequence, np.ndarray)):
        raise TypeError(f"matrix needs 4 rows of 4 numbers, got {type(value).__name__}")
    rows = list(value)
    if len(rows) != 4:
        raise ValueError(f"matrix needs 4 rows of 4 numbers, got {len(rows)} rows")
    m = tuple(_numbers(r, 4, "matrix row") for r in rows)
    if m[3] != (0.0, 0.0, 0.0, 1.0):
        raise ValueError(f"matrix's last row must be 0 0 0 1, got {' '.join(map(str, m[3]))}")
    if np.linalg.det(np.asarray([r[:3] for r in m[:3]])) == 0.0:
        raise ValueError("matrix is singular")
    return typing.cast(Matrix, m)


@dataclass(frozen=True, eq=True, repr=False)
class _ByShape(Node):
    """A node computed by a shape at a length: the morphology nodes, shells and sheets."""

    #: The parameter naming the length in the scene file.
    length_key: ClassVar[str] = "radius"
    #: The fit of a shape name when none is given.
    default_fit: ClassVar[Fit] = "best"
    child: Node
    length: float
    shape: ShapeValue = "ball"
    fit: Fit | None = None
    tolerance: float | None = None

    def __post_init__(self) -> None:
        """Checks the length (>= 0, or > 0 for a thickness) and the shape's parameters."""
        _check_child(self.kind, self.child)
        length = _number(self.length, self.length_key)
        if length < 0.0 or (self.length_key == "thickness" and length == 0.0):
            bound = ">= 0" if self.length_key == "radius" else "> 0"
            raise ValueError(f"{self.length_key} {length} must be {bound}")
        object.__setattr__(self, "length", length)
        shape = _shape_value(self.shape)
        object.__setattr__(self, "shape", shape)
        object.__setattr__(self, "fit", _fit_value(self.fit, shape, self.default_fit))
        object.__setattr__(self, "tolerance", _tolerance_value(self.tolerance, shape))

    def _document(self, writer: _Writer) -> Document:
        d: Document = {self.kind: self.child._document(writer), self.length_key: self.length}
        if self.shape != "ball":
            d["shape"] = _shape_json(self.shape)
        if self.fit is not None and self.fit != self.default_fit:
            d["fit"] = self.fit
        if self.tolerance is not None:
            d["tolerance"] = self.tolerance
        return d

    def _expression(self) -> str:
        args = [repr(self.length)]
        if self.shape != "ball":
            args.append(f"shape={_shape_repr(self.shape)}")
        if self.fit is not None and self.fit != self.default_fit:
            args.append(f"fit={self.fit!r}")
        if self.tolerance is not None:
            args.append(f"tolerance={self.tolerance!r}")
        return f"{self.child!r}.{self.kind}({', '.join(args)})"


@dataclass(frozen=True, eq=True, repr=False)
class Dilate(_ByShape):
    """The dilation of the child by the shape at the radius (`length`)."""

    kind: ClassVar[str] = "dilate"


@dataclass(frozen=True, eq=True, repr=False)
class Erode(_ByShape):
    """The erosion of the child by the shape at the radius (`length`)."""

    kind: ClassVar[str] = "erode"


@dataclass(frozen=True, eq=True, repr=False)
class Open(_ByShape):
    """The opening (erosion, then dilation) of the child at the radius (`length`)."""

    kind: ClassVar[str] = "open"


@dataclass(frozen=True, eq=True, repr=False)
class Close(_ByShape):
    """The closing (dilation, then erosion) of the child at the radius (`length`)."""

    kind: ClassVar[str] = "close"


@dataclass(frozen=True, eq=True, repr=False)
class Shell(_ByShape):
    """The part of the child within the thickness (`length`) inside its boundary."""

    kind: ClassVar[str] = "shell"
    length_key: ClassVar[str] = "thickness"


@dataclass(frozen=True, eq=True, repr=False)
class Sheet(_ByShape):
    """The set within half the thickness (`length`) of the child's boundary."""

    kind: ClassVar[str] = "sheet"
    length_key: ClassVar[str] = "thickness"
    default_fit: ClassVar[Fit] = "outside"


def mesh(source: str | os.PathLike[str] | Mesh | object) -> MeshLeaf:
    """Return a mesh leaf: a file's path, a :class:`dexmorph.Mesh` or a trimesh object.

    A trimesh (anything with ``vertices`` and ``faces`` arrays) becomes a Mesh held in memory.
    """
    if hasattr(source, "vertices") and hasattr(source, "faces") and not isinstance(source, Mesh):
        source = Mesh(np.asarray(source.vertices), np.asarray(source.faces))
    return _make(MeshLeaf, source)


def grid(source: str | os.PathLike[str] | DexelGrid) -> GridLeaf:
    """Return a grid leaf: a ``.dex`` file's path or a :class:`dexmorph.DexelGrid`."""
    return _make(GridLeaf, source)


def voxels(
    source: str | os.PathLike[str] | Voxels,
    *,
    threshold: float | None = None,
    label: float | None = None,
    spacing: npt.ArrayLike | None = None,
    origin: npt.ArrayLike | None = None,
    mode: str | None = None,
) -> VoxelsLeaf:
    """Return a voxel leaf: a voxel file's path and how to read it, or a Voxels.

    Args:
        source: A ``.npy``, ``.nii``, ``.nii.gz`` or ``.nrrd`` file, or a
            :class:`dexmorph.Voxels` held in memory (which takes no other argument).
        threshold: The samples at or above it are inside (default: the nonzero samples).
        label: The samples equal to it are inside (instead of `threshold`).
        spacing: The voxel's sides along x, y and z (required for ``.npy``).
        origin: The centre of voxel (0, 0, 0) (required for ``.npy``).
        mode: ``"cubes"`` (the default) or ``"levelset"``.
    """
    return _make(VoxelsLeaf, source, threshold, label, spacing, origin, mode)


def implicit(expression: str, box: npt.ArrayLike) -> ImplicitLeaf:
    """Return the solid ``expression <= 0`` (in x, y and z) within `box` (required)."""
    return _make(ImplicitLeaf, expression, box)


def sphere(radius: float, center: npt.ArrayLike = (0.0, 0.0, 0.0)) -> PrimitiveLeaf:
    """Return the ball of `radius` (> 0) about `center`."""
    return PrimitiveLeaf(
        "sphere", _positive(radius, "radius"), {"center": _vec3(center, "center")}
    )


def box(lo: npt.ArrayLike, hi: npt.ArrayLike) -> PrimitiveLeaf:
    """Return the axis-aligned box from the corner `lo` to the corner `hi`."""
    return PrimitiveLeaf("box", _box((lo, hi)), {})


def rounded_box(lo: npt.ArrayLike, hi: npt.ArrayLike, radius: float) -> PrimitiveLeaf:
    """Return the box from `lo` to `hi`, its edges and corners rounded by `radius` (> 0)."""
    return PrimitiveLeaf("rounded-box", _box((lo, hi)), {"radius": _positive(radius, "radius")})


def cylinder(radius: float, base: npt.ArrayLike, top: npt.ArrayLike) -> PrimitiveLeaf:
    """Return the capped cylinder of `radius` from the centre of `base` to that of `top`."""
    parameters = {"base": _vec3(base, "base"), "top": _vec3(top, "top")}
    return PrimitiveLeaf("cylinder", _positive(radius, "radius"), dict(parameters))


def cone(radius: float, base: npt.ArrayLike, apex: npt.ArrayLike) -> PrimitiveLeaf:
    """Return the capped cone of base `radius` from the centre of `base` to its `apex`."""
    parameters = {"base": _vec3(base, "base"), "apex": _vec3(apex, "apex")}
    return PrimitiveLeaf("cone", _positive(radius, "radius"), dict(parameters))


def torus(
    major: float,
    minor: float,
    center: npt.ArrayLike = (0.0, 0.0, 0.0),
    axis: npt.ArrayLike = (0.0, 0.0, 1.0),
) -> PrimitiveLeaf:
    """Return the torus about `center` around `axis`: a tube of radius `minor` at `major`."""
    parameters: dict[str, float | Vec3] = {
        "minor": _positive(minor, "minor"),
        "center": _vec3(center, "center"),
        "axis": _vec3(axis, "axis"),
    }
    return PrimitiveLeaf("torus", _positive(major, "major"), parameters)


def gyroid(
    period: float,
    box: npt.ArrayLike,
    rotate: npt.ArrayLike | None = None,
    level: float | None = None,
) -> TpmsLeaf:
    """Return one side of the gyroid of cell size `period` within `box` (required).

    Args:
        period: The cell size, > 0.
        box: ``[[x0, y0, z0], [x1, y1, z1]]``.
        rotate: Degrees about x, then y, then z: turns the lattice within the box.
        level: The level of the surface (default 0).
    """
    return TpmsLeaf("gyroid", period, box, rotate, level)


def schwarz_p(
    period: float,
    box: npt.ArrayLike,
    rotate: npt.ArrayLike | None = None,
    level: float | None = None,
) -> TpmsLeaf:
    """Return one side of Schwarz P within `box`; arguments as :func:`gyroid`."""
    return TpmsLeaf("schwarz-p", period, box, rotate, level)


def schwarz_d(
    period: float,
    box: npt.ArrayLike,
    rotate: npt.ArrayLike | None = None,
    level: float | None = None,
) -> TpmsLeaf:
    """Return one side of Schwarz D (diamond) within `box`; arguments as :func:`gyroid`."""
    return TpmsLeaf("schwarz-d", period, box, rotate, level)


def lidinoid(
    period: float,
    box: npt.ArrayLike,
    rotate: npt.ArrayLike | None = None,
    level: float | None = None,
) -> TpmsLeaf:
    """Return one side of the lidinoid within `box`; arguments as :func:`gyroid`."""
    return TpmsLeaf("lidinoid", period, box, rotate, level)


def union(*nodes: Node) -> Union:
    """Return the union of one or more nodes."""
    return Union(*nodes)


def intersection(*nodes: Node) -> Intersection:
    """Return the intersection of one or more nodes."""
    return Intersection(*nodes)


def difference(first: Node, *others: Node) -> Difference:
    """Return `first` minus the others."""
    return Difference(first, *others)


_SETS: dict[str, type[SetOperation]] = {c.kind: c for c in (Union, Intersection, Difference)}
_BY_SHAPE: dict[str, type[_ByShape]] = {
    c.kind: c for c in (Dilate, Erode, Open, Close, Shell, Sheet)
}
_PARAMETERS: dict[str, set[str]] = {
    "mesh": set(),
    "grid": set(),
    **{k: set() for k in _SETS},
    "complement": {"box"},
    "transform": {"scale", "rotate", "translate", "matrix"},
    **{k: {"radius", "shape", "fit", "tolerance"} for k in ("dilate", "erode", "open", "close")},
    "shell": {"thickness", "shape", "fit", "tolerance"},
    "sheet": {"thickness", "shape", "fit", "tolerance"},
    "voxels": {"threshold", "label", "spacing", "origin", "mode"},
    "implicit": {"box"},
    "sphere": {"center"},
    "box": set(),
    "rounded-box": {"radius"},
    "cylinder": {"base", "top"},
    "cone": {"base", "apex"},
    "torus": {"minor", "center", "axis"},
    **{k: {"box", "rotate", "level"} for k in TPMS_NAMES},
}

#: The leaves of implicit solids: how each is built from its value and parameters.
_IMPLICITS: dict[str, Callable[[Any, dict[str, Any]], Node]] = {
    "implicit": lambda value, p: implicit(value, _required(p, "box", "an implicit")),
    "sphere": lambda value, p: sphere(value, p.get("center", (0.0, 0.0, 0.0))),
    "box": lambda value, p: box(*_box(value)),
    "rounded-box": lambda value, p: rounded_box(
        *_box(value), _required(p, "radius", "a rounded-box")
    ),
    "cylinder": lambda value, p: cylinder(
        value, _required(p, "base", "a cylinder"), _required(p, "top", "a cylinder")
    ),
    "cone": lambda value, p: cone(
        value, _required(p, "base", "a cone"), _required(p, "apex", "a cone")
    ),
    "torus": lambda value, p: torus(
        value,
        _required(p, "minor", "a torus"),
        p.get("center", (0.0, 0.0, 0.0)),
        p.get("axis", (0.0, 0.0, 1.0)),
    ),
    **{
        k: (
            lambda value, p, k=k: TpmsLeaf(
                k, value, _required(p, "box", f"a {k}"), p.get("rotate"), p.get("level")
            )
        )
        for k in TPMS_NAMES
    },
}


def _required(parameters: dict[str, Any], key: str, what: str) -> Any:  # noqa: ANN401
    """The parameter `key` of a leaf (`what`), which it cannot do without."""
    if key not in parameters:
        raise ValueError(f"{key} is required: {what} needs a {key}")
    return parameters[key]


def from_dict(document: Document, base: str | os.PathLike[str] | None = None) -> Node:
    """Return the tree of a scene document (as :func:`json.loads` reads it).

    Leaf paths are taken relative to the folder `base` (None: as written). Errors are one
    line naming the node by its path, ``/difference/1/transform: rotate needs 3 numbers``.
    """
    folder = None if base is None else os.fspath(base)
    return _parse(document, "", folder)


def _parse(obj: object, at: str, folder: str | None) -> Node:
    if not isinstance(obj, dict) or not obj:
        raise ValueError(f"{at or '/'}: a node must be an object whose first key names its kind")
    kind = next(iter(obj))
    at = f"{at}/{kind}"
    if kind not in _PARAMETERS:
        raise ValueError(f"{at}: unknown kind '{kind}' (expected {', '.join(_PARAMETERS)})")
    unknown = [k for k in obj if k != kind and k not in _PARAMETERS[kind]]
    if unknown:
        raise ValueError(f"{at}: unknown key '{unknown[0]}'")
    value = obj[kind]
    try:
        return _build(kind, value, {k: v for k, v in obj.items() if k != kind}, at, folder)
    except (TypeError, ValueError) as e:
        message = str(e)
        if message.startswith("/"):
            raise
        raise type(e)(f"{at}: {message}") from None


def _build_leaf(kind: str, value: object, parameters: dict[str, Any], folder: str | None) -> Node:
    """A leaf of the kinds of file (paths relative to `folder`) or an implicit solid."""
    if kind in _IMPLICITS:
        return _IMPLICITS[kind](value, parameters)
    if not isinstance(value, str):
        raise TypeError(f"{kind} needs a path, got {type(value).__name__}")
    path = value if folder is None else os.path.join(folder, value)
    if kind == "voxels":
        return voxels(path, **parameters)
    return MeshLeaf(path) if kind == "mesh" else GridLeaf(path)


def _build(
    kind: str, value: object, parameters: dict[str, Any], at: str, folder: str | None
) -> Node:
    if kind in ("mesh", "grid", "voxels") or kind in _IMPLICITS:
        return _build_leaf(kind, value, parameters, folder)
    if kind in _SETS:
        if not isinstance(value, list) or not value:
            raise ValueError(f"{kind} needs a non-empty array of nodes")
        return _SETS[kind](*(_parse(c, f"{at}/{i}", folder) for i, c in enumerate(value)))
    child = _parse(value, at, folder)
    if kind == "complement":
        if "box" not in parameters:
            raise ValueError("complement needs a box")
        return Complement(child, parameters["box"])
    if kind == "transform":
        return _transform(child, parameters)
    shape = parameters.get("shape", "ball")
    if isinstance(shape, dict):
        if list(shape) != ["generators"]:
            raise ValueError("shape object takes one key, generators")
        shape = shape["generators"]
    elif not isinstance(shape, str):
        raise TypeError("shape must be a name, 'g:X,Y,Z;...' or {\"generators\": [...]}")
    length_key = _BY_SHAPE[kind].length_key
    if length_key not in parameters:
        raise ValueError(f"{kind} needs a {length_key}")
    return _BY_SHAPE[kind](
        child, parameters[length_key], shape, parameters.get("fit"), parameters.get("tolerance")
    )


def _transform(child: Node, parameters: dict[str, Any]) -> Transform:
    rotate = parameters.get("rotate")
    axis: Any = None
    angle: Any = None
    if isinstance(rotate, dict):
        if set(rotate) != {"axis", "angle"}:
            raise ValueError("rotate object takes the keys axis and angle")
        axis, angle, rotate = rotate["axis"], rotate["angle"], None
    return Transform(
        child,
        parameters.get("scale"),
        rotate,
        axis,
        angle,
        parameters.get("translate"),
        parameters.get("matrix"),
    )


def from_json(text_or_path: str | os.PathLike[str]) -> Node:
    """Return the tree of a scene: its JSON text, or the path of a scene file.

    A string starting with ``{`` is the text (leaf paths as written); anything else is a
    path (leaf paths relative to the file's folder).
    """
    if isinstance(text_or_path, str) and text_or_path.lstrip().startswith("{"):
        return from_dict(_loads(text_or_path, "scene"))
    return load(text_or_path)


def load(path: str | os.PathLike[str]) -> Node:
    """Read a scene file; the leaves' paths are taken relative to its folder."""
    path = os.fspath(path)
    with open(path, encoding="utf-8") as f:
        document = _loads(f.read(), path)
    try:
        return from_dict(document, os.path.dirname(path))
    except (TypeError, ValueError) as e:
        raise type(e)(f"{path}: {e}") from None


def _loads(text: str, name: str) -> Document:
    try:
        document = json.loads(text)
    except json.JSONDecodeError as e:
        raise ValueError(f"{name}: not JSON: {e}") from None
    if not isinstance(document, dict):
        raise ValueError(f"{name}: a scene is one node, a JSON object")
    return document
