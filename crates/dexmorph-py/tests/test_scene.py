"""dexmorph.scene: building trees, their JSON documents, and what they evaluate to."""

from __future__ import annotations

import json
import os
import re
import tempfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import dexmorph
from dexmorph import scene

_finite = st.floats(-1e3, 1e3, allow_nan=False).map(lambda x: round(x, 3))
_positive = st.floats(0.01, 10.0, allow_nan=False).map(lambda x: round(x, 3) or 0.5)
_vec3 = st.tuples(_finite, _finite, _finite)
_names = st.sampled_from(scene.SHAPE_NAMES)
_tools = st.sampled_from(["g:1,0,0;0,0,2", "g:1,1,0;0,1,1;", [[1.0, 0.0, 0.0], [0.0, 0.5, 0.5]]])


@st.composite
def _transforms(draw: st.DrawFn, child: scene.Node) -> scene.Node:
    kind = draw(st.sampled_from(["trs", "axis", "matrix"]))
    if kind == "matrix":
        m = [[*draw(_vec3), draw(_finite)] for _ in range(3)] + [[0, 0, 0, 1]]
        for k in range(3):
            m[k][k] = 10.0 + abs(m[k][k])
        if np.linalg.det(np.asarray(m)[:3, :3]) == 0:
            m = np.eye(4).tolist()
        return child.transform(matrix=m)
    scale = draw(st.one_of(st.none(), _positive, st.tuples(_positive, _positive, _positive)))
    translate = draw(st.one_of(st.none(), _vec3))
    if kind == "axis":
        axis = draw(_vec3.filter(lambda a: a != (0, 0, 0)))
        return child.transform(scale=scale, axis=axis, angle=draw(_finite), translate=translate)
    rotate = draw(st.one_of(st.none(), _vec3))
    if scale is None and rotate is None and translate is None:
        rotate = (0.0, 0.0, 30.0)
    return child.transform(scale=scale, rotate=rotate, translate=translate)


@st.composite
def _by_shape(draw: st.DrawFn, child: scene.Node) -> scene.Node:
    op = draw(st.sampled_from(["dilate", "erode", "open", "close", "shell", "sheet"]))
    length = draw(_positive)
    shape = draw(st.one_of(_names, _tools))
    named = isinstance(shape, str) and not shape.startswith("g:")
    fit = draw(st.sampled_from([None, "best", "inside", "outside"])) if named else None
    tolerance = draw(st.one_of(st.none(), _positive)) if shape == "ball" else None
    method = getattr(child, op)
    return method(length, shape=shape, fit=fit, tolerance=tolerance)  # type: ignore[no-any-return]


def _extend(children: st.SearchStrategy[scene.Node]) -> st.SearchStrategy[scene.Node]:
    many = st.lists(children, min_size=1, max_size=3)
    return st.one_of(
        many.map(lambda c: scene.union(*c)),
        many.map(lambda c: scene.intersection(*c)),
        many.map(lambda c: scene.difference(*c)),
        st.tuples(children, _vec3, _vec3).map(
            lambda t: t[0].complement([np.minimum(t[1], t[2]), np.maximum(t[1], t[2])])
        ),
        children.flatmap(_transforms),
        children.flatmap(_by_shape),
    )


_leaves = st.one_of(
    st.sampled_from(["a.stl", "models/b.obj", "../c.ply"]).map(scene.mesh),
    st.sampled_from(["g.dex", "grids/h.dex"]).map(scene.grid),
)
trees = st.recursive(_leaves, _extend, max_leaves=8)


@given(trees)
@settings(max_examples=150, deadline=None)
def test_json_round_trip(tree: scene.Node) -> None:
    """from_json(to_json(t)) == t, the dict is plain JSON, repr rebuilds the tree."""
    text = tree.to_json()
    assert scene.from_json(text) == tree
    assert json.loads(text) == tree.to_dict()
    assert scene.from_dict(json.loads(json.dumps(tree.to_dict()))) == tree
    assert eval(repr(tree), {"scene": scene}) == tree
    assert hash(scene.from_json(text)) == hash(tree)


@given(trees)
@settings(max_examples=30, deadline=None)
def test_file_round_trip(tree: scene.Node) -> None:
    """A file written in a subfolder holds paths relative to it and reads back the same tree."""
    with tempfile.TemporaryDirectory() as folder:
        cwd = os.getcwd()
        os.chdir(folder)
        try:
            Path("out/deep").mkdir(parents=True)
            tree.to_json(Path("out") / "deep" / "scene.json")
            document = json.loads(Path("out/deep/scene.json").read_text())
            assert scene.load("out/deep/scene.json") == tree
            assert scene.from_json(Path("out/deep/scene.json")) == tree
        finally:
            os.chdir(cwd)
    leaves = re.findall(r'"(?:mesh|grid)": "([^"]*)"', json.dumps(document))
    assert leaves
    assert all(p.startswith("../../") for p in leaves)


def test_document_layout() -> None:
    """The kind is the first key; defaults are left out; shapes and rotations as specified."""
    a = scene.mesh("a.stl")
    tree = (a - a.transform(rotate=(0, 0, 30), translate=(10, 0, 0))).dilate(
        1, shape="truncated-octahedron"
    )
    assert tree.to_dict() == {
        "dilate": {
            "difference": [
                {"mesh": "a.stl"},
                {
                    "transform": {"mesh": "a.stl"},
                    "rotate": [0.0, 0.0, 30.0],
                    "translate": [10.0, 0.0, 0.0],
                },
            ]
        },
        "radius": 1.0,
        "shape": "truncated-octahedron",
    }
    assert list(tree.to_dict()) == ["dilate", "radius", "shape"]
    spun = a.transform(axis=(0, 0, 1), angle=45, scale=2)
    assert spun.to_dict() == {
        "transform": {"mesh": "a.stl"},
        "scale": 2.0,
        "rotate": {"axis": [0.0, 0.0, 1.0], "angle": 45.0},
    }
    tool = a.erode(0.5, shape=dexmorph.Zonotope.from_generators([[1, 0, 0], [0, 0, 2]]))
    assert tool.to_dict()["shape"] == {"generators": [[1.0, 0.0, 0.0], [0.0, 0.0, 2.0]]}
    assert a.sheet(0.6).to_dict() == {"sheet": {"mesh": "a.stl"}, "thickness": 0.6}
    assert a.sheet(0.6, fit="best").to_dict()["fit"] == "best"
    assert a.sheet(0.6) == a.sheet(0.6, fit="outside")
    assert a.dilate(1) == a.dilate(1, fit="best")
    assert a.complement([[0, 0, 0], [1, 2, 3]]).to_dict()["box"] == [[0, 0, 0], [1, 2, 3]]


def test_operators_flatten() -> None:
    """`|` and `&` flatten chains of one kind; `a - b - c` is one difference."""
    a, b, c = scene.mesh("a.stl"), scene.mesh("b.stl"), scene.grid("c.dex")
    assert a | b | c == scene.union(a, b, c)
    assert a | (b | c) == scene.union(a, b, c)
    assert (a & b) & c == scene.intersection(a, b, c)
    assert a - b - c == scene.difference(a, b, c)
    assert a - (b - c) == scene.difference(a, scene.difference(b, c))
    assert scene.union(scene.union(a, b), c) != scene.union(a, b, c)
    assert scene.union(a, b) != scene.intersection(a, b)
    with pytest.raises(TypeError):
        _ = a | 1  # type: ignore[operator]


def test_nodes_are_immutable() -> None:
    """Assigning to a node's field raises."""
    a = scene.mesh("a.stl").dilate(1)
    with pytest.raises(AttributeError):
        a.length = 2.0  # type: ignore[misc]


def test_in_memory_leaves() -> None:
    """Meshes, trimeshes and grids held in memory build nodes but cannot be written."""
    trimesh = pytest.importorskip("trimesh")
    box = trimesh.creation.box(extents=(1, 2, 3))
    leaf = scene.mesh(box)
    assert isinstance(leaf.source, dexmorph.Mesh)
    assert leaf.source.bbox == [[-0.5, -1.0, -1.5], [0.5, 1.0, 1.5]]
    same = leaf
    assert leaf == same
    assert leaf != scene.mesh(box)
    grid = leaf.source.dexelize(0.5)
    assert scene.grid(grid) == scene.grid(leaf.source.dexelize(0.5))
    tree = scene.mesh("a.stl") | leaf.dilate(1)
    with pytest.raises(ValueError, match=r"^scene\.mesh\(Mesh\) is held in memory and has no path"):
        tree.to_json()
    with pytest.raises(ValueError, match=r"^scene\.grid\(DexelGrid\) is held in memory"):
        scene.grid(grid).to_dict()


@pytest.mark.parametrize(
    ("build", "error", "message"),
    [
        (lambda a: a.transform(rotate=(0, 30)), ValueError, "rotate needs 3 numbers, got 2"),
        (lambda a: a.transform(rotate="x"), TypeError, "rotate needs 3 numbers, got str"),
        (lambda a: a.transform(), ValueError, "transform needs scale, rotate"),
        (lambda a: a.transform(scale=0), ValueError, "scale must not be zero"),
        (lambda a: a.transform(scale=(1, 2)), ValueError, "scale needs 3 numbers, got 2"),
        (lambda a: a.transform(axis=(0, 0, 1)), ValueError, "axis and angle go together"),
        (lambda a: a.transform(axis=(0, 0, 0), angle=3), ValueError, "axis must not be zero"),
        (
            lambda a: a.transform(rotate=(0, 0, 1), axis=(0, 0, 1), angle=3),
            ValueError,
            "rotate goes without axis and angle",
        ),
        (
            lambda a: a.transform(matrix=np.eye(4), translate=(1, 0, 0)),
            ValueError,
            "matrix goes alone",
        ),
        (lambda a: a.transform(matrix=np.eye(3)), ValueError, "matrix needs 4 rows of 4 numbers"),
        (
            lambda a: a.transform(matrix=[[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 1, 1]]),
            ValueError,
            "matrix's last row must be 0 0 0 1, got 0.0 0.0 1.0 1.0",
        ),
        (
            lambda a: a.transform(matrix=np.diag([1.0, 0.0, 1.0, 1.0])),
            ValueError,
            "matrix is singular",
        ),
        (
            lambda a: a.transform(translate=(0, float("nan"), 0)),
            ValueError,
            "translate must be finite",
        ),
        (lambda a: a.dilate(-1), ValueError, "radius -1.0 must be >= 0"),
        (lambda a: a.dilate(True), TypeError, "radius must be a number, got bool"),
        (lambda a: a.shell(0), ValueError, "thickness 0.0 must be > 0"),
        (lambda a: a.dilate(1, shape="sphere"), ValueError, "unknown shape 'sphere'"),
        (lambda a: a.dilate(1, shape="g:1,0"), ValueError, "generator '1,0' of tool 'g:1,0'"),
        (lambda a: a.dilate(1, shape=[[1, 0]]), ValueError, r"generators must have shape \(k, 3\)"),
        (lambda a: a.dilate(1, shape=[[0, 0, 0]]), ValueError, "zero"),
        (lambda a: a.dilate(1, fit="loose"), ValueError, "fit 'loose' must be"),
        (
            lambda a: a.dilate(1, shape="g:1,0,0", fit="best"),
            ValueError,
            "fit applies to a shape name",
        ),
        (
            lambda a: a.dilate(1, shape="cube", tolerance=0.1),
            ValueError,
            "tolerance applies to the ball",
        ),
        (lambda a: a.dilate(1, tolerance=0), ValueError, "tolerance 0.0 must be positive"),
        (lambda a: a.complement([[0, 0, 0]]), ValueError, "box needs 2 corners, got 1"),
        (lambda a: a.complement([[0, 0, 1], [1, 1, 0]]), ValueError, "box corner .* is above"),
        (lambda a: scene.union(), ValueError, "union needs at least one node"),
        (lambda a: scene.union(a, "b.stl"), TypeError, "union takes scene nodes, got str"),
        (lambda a: scene.mesh(3), TypeError, "scene.mesh takes a path, a Mesh or a trimesh"),
        (scene.grid, TypeError, "scene.grid takes a path or a DexelGrid"),
    ],
)
def test_bad_arguments(build: object, error: type[Exception], message: str) -> None:
    """Bad arguments raise ValueError or TypeError with one line saying what is wrong."""
    with pytest.raises(error, match=message) as caught:
        build(scene.mesh("a.stl"))  # type: ignore[operator]
    assert "\n" not in str(caught.value)


@pytest.mark.parametrize(
    ("document", "error", "message"),
    [
        (
            {
                "difference": [
                    {"mesh": "a.stl"},
                    {"transform": {"mesh": "a.stl"}, "rotate": [0, 30]},
                ]
            },
            ValueError,
            "^/difference/1/transform: rotate needs 3 numbers, got 2$",
        ),
        (
            {"dilate": {"difference": [{"mesh": 3}]}, "radius": 1},
            TypeError,
            "^/dilate/difference/0/mesh: mesh needs a path, got int$",
        ),
        ({"mesh": "a.stl", "scale": 2}, ValueError, "^/mesh: unknown key 'scale'$"),
        ({"sphere": 1}, ValueError, "^/sphere: unknown kind 'sphere'"),
        ({}, ValueError, "^/: a node must be an object"),
        ({"union": []}, ValueError, "^/union: union needs a non-empty array of nodes$"),
        ({"dilate": {"mesh": "a.stl"}}, ValueError, "^/dilate: dilate needs a radius$"),
        ({"complement": {"mesh": "a.stl"}}, ValueError, "^/complement: complement needs a box$"),
        (
            {"erode": {"mesh": "a.stl"}, "radius": 1, "shape": {"generators": [[1, 0, 0]], "x": 1}},
            ValueError,
            "^/erode: shape object takes one key, generators$",
        ),
        (
            {"transform": {"mesh": "a.stl"}, "rotate": {"axis": [0, 0, 1]}},
            ValueError,
            "^/transform: rotate object takes the keys axis and angle$",
        ),
    ],
)
def test_bad_documents(document: object, error: type[Exception], message: str) -> None:
    """Bad documents fail on one line naming the node by its path in the scene."""
    with pytest.raises(error, match=message):
        scene.from_json(json.dumps(document))


def test_bad_files(tmp_path: Path) -> None:
    """Errors of a scene file start with its name; a missing file is FileNotFoundError."""
    path = tmp_path / "bad.json"
    path.write_text('{"union": [{"mesh": "a.stl"}, {"grid": "g.dex", "x": 1}]}')
    with pytest.raises(
        ValueError, match=rf"^{re.escape(str(path))}: /union/1/grid: unknown key 'x'$"
    ):
        scene.load(path)
    path.write_text('{"union": [')
    with pytest.raises(ValueError, match=rf"^{re.escape(str(path))}: not JSON: "):
        scene.load(path)
    path.write_text("[1]")
    with pytest.raises(ValueError, match="a scene is one node, a JSON object"):
        scene.load(path)
    with pytest.raises(FileNotFoundError):
        scene.load(tmp_path / "missing.json")
