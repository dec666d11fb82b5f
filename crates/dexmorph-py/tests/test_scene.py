"""dexmorph.scene: building trees, their JSON documents, and what they evaluate to."""

from __future__ import annotations

import _thread
import json
import os
import re
import subprocess
import tempfile
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from jsonschema import Draft202012Validator

import dexmorph
from dexmorph import scene

import shapes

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
    # A tolerance far below the radius needs more generators than a ball may have (an error
    # when the node is made, not a parse failure): at least 1/20 of the radius.
    relative = st.floats(0.05, 1.0).map(lambda f: round(length * f, 3) or 0.5)
    tolerance = draw(st.one_of(st.none(), relative)) if shape == "ball" else None
    method = getattr(child, op)
    return method(length, shape=shape, fit=fit, tolerance=tolerance)  # type: ignore[no-any-return]


def _extend(children: st.SearchStrategy[scene.Node]) -> st.SearchStrategy[scene.Node]:
    many = st.lists(children, min_size=1, max_size=3)
    return st.one_of(
        many.map(lambda c: scene.union(*c)),
        many.map(lambda c: scene.intersection(*c)),
        many.map(lambda c: scene.difference(*c)),
        st.tuples(children, _vec3, _vec3).map(
            lambda t: t[0].complement([np.minimum(t[1], t[2]), np.maximum(t[1], t[2]) + 1])
        ),
        children.flatmap(_transforms),
        children.flatmap(_by_shape),
    )


_leaves = st.one_of(
    st.sampled_from(["a.stl", "models/b.obj", "../c.ply"]).map(scene.mesh),
    st.sampled_from(["g.dex", "grids/h.dex"]).map(scene.grid),
)
trees = st.recursive(_leaves, _extend, max_leaves=8)


#: The scene file's JSON Schema.
SCHEMA = Draft202012Validator(
    json.loads((Path(__file__).resolve().parents[3] / "docs" / "scene.schema.json").read_text())
)


@given(trees)
@settings(max_examples=150, deadline=None)
def test_json_round_trip(tree: scene.Node) -> None:
    """from_json(to_json(t)) == t, the schema validates it, repr rebuilds the tree."""
    text = tree.to_json()
    assert [e.message for e in SCHEMA.iter_errors(json.loads(text))] == []
    assert scene.from_json(text) == tree
    assert json.loads(text) == tree.to_dict()
    assert scene.from_dict(json.loads(json.dumps(tree.to_dict()))) == tree
    assert eval(repr(tree), {"scene": scene}) == tree
    assert hash(scene.from_json(text)) == hash(tree)


#: Two meshes held in memory, the leaves of trees the extension's parser reads.
_HELD = (dexmorph.Mesh(*shapes.box((0, 0, 0), (2, 2, 2))), dexmorph.Mesh(*shapes.tetrahedron()))


@given(st.recursive(st.sampled_from(_HELD).map(scene.mesh), _extend, max_leaves=8))
@settings(max_examples=150, deadline=None)
def test_the_parser_reads_what_python_writes(tree: scene.Node) -> None:
    """The one scene parser (the extension's) accepts every tree's document as written."""
    memory: list[dexmorph.Mesh | dexmorph.DexelGrid] = []
    document = tree._document(scene._Writer(None, memory))
    parsed = dexmorph._dexmorph.Scene(json.dumps(document), ".", memory)
    assert parsed.text == json.dumps(document, separators=(",", ":"))
    assert {id(m) for m in memory} <= {id(m) for m in _HELD}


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
        (
            lambda a: a.dilate(1, fit="loose"),
            ValueError,
            r"unknown fit 'loose' \(expected inside, outside or best\)",
        ),
        (
            lambda a: a.dilate(1, shape="g:1,0,0", fit="best"),
            ValueError,
            r"fit does not apply to a tool \(generators\)",
        ),
        (
            lambda a: a.dilate(1, shape="cube", tolerance=0.1),
            ValueError,
            "tolerance applies to the ball only, not cube",
        ),
        (lambda a: a.dilate(1, tolerance=0), ValueError, "tolerance 0.0 must be positive"),
        (lambda a: a.complement([[0, 0, 0]]), ValueError, "box needs 2 corners, got 1"),
        (lambda a: a.complement([[0, 0, 1], [1, 1, 1]]), ValueError, "box needs min < max"),
        (lambda a: scene.union(), ValueError, "union needs at least one node"),
        (lambda a: scene.union(a, "b.stl"), TypeError, "union takes scene nodes, got str"),  # type: ignore[arg-type]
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
        ({"cube": 1}, ValueError, "^/cube: unknown kind 'cube'"),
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


# -- evaluation -----------------------------------------------------------------------------

#: The command line as `make test` builds it (the Rust tests run first), or DEXMORPH_BIN.
CLI = Path(
    os.environ.get("DEXMORPH_BIN")
    or Path(__file__).resolve().parents[3] / "target" / "debug" / "dexmorph"
)

#: Ray spacing of the evaluation tests: the boxes' faces sit on the lattice of cell edges.
R = 0.25


def same(a: dexmorph.DexelGrid, b: dexmorph.DexelGrid) -> bool:
    """Identical frames, offsets and depths, bit for bit."""
    return (
        a.frame == b.frame
        and np.array_equal(a.offsets, b.offsets)
        and np.array_equal(a.depths, b.depths)
    )


@pytest.fixture
def boxes(tmp_path: Path) -> tuple[Path, Path]:
    """Two STL boxes, [0, 2]^3 and [1, 3]^3, overlapping in a unit cube."""
    trimesh = pytest.importorskip("trimesh")
    paths = (tmp_path / "a.stl", tmp_path / "b.stl")
    for path, lo in zip(paths, (0.0, 1.0)):
        trimesh.creation.box(bounds=[[lo] * 3, [lo + 2.0] * 3]).export(path)
    return paths


@pytest.mark.parametrize(
    ("build", "volume"),
    [
        (lambda a, b: a | b, 15.0),
        (lambda a, b: a & b, 1.0),
        (lambda a, b: a - b, 7.0),
        (lambda a, b: b - a, 7.0),
        (lambda a, b: scene.difference(a | b, a & b), 14.0),
        (lambda a, b: a.complement([[-1, -1, -1], [4, 4, 4]]), 125.0 - 8.0),
        (lambda a, b: (a | b).complement([[0, 0, 0], [3, 3, 3]]), 27.0 - 15.0),
        (lambda a, b: a.transform(scale=0.5) & b, 0.0),
        (lambda a, b: a.transform(translate=(1, 1, 1)) - b, 0.0),
    ],
)
def test_set_operations_of_two_boxes(
    boxes: tuple[Path, Path], build: object, volume: float
) -> None:
    """Unions, intersections, differences and complements of boxes have their exact volumes."""
    a, b = (scene.mesh(p) for p in boxes)
    grid = build(a, b).evaluate(R)  # type: ignore[operator]
    assert grid.stats()["volume"] == pytest.approx(volume, rel=1e-6, abs=1e-9)


def test_leaves_in_memory_and_on_file_give_one_grid(boxes: tuple[Path, Path]) -> None:
    """A trimesh, a Mesh and a grid held in memory evaluate as their files do."""
    trimesh = pytest.importorskip("trimesh")
    a, b = (scene.mesh(p) for p in boxes)
    expected = (a - b).evaluate(R)
    in_memory = scene.mesh(trimesh.load(boxes[0])) - scene.mesh(dexmorph.load_mesh(boxes[1]))
    assert same(in_memory.evaluate(R), expected)
    assert same(scene.grid(expected).evaluate_in(expected.frame), expected)
    frame = expected.frame
    assert same((a - b).evaluate_in(frame), expected)


def test_python_tree_json_file_and_command_line_agree(
    boxes: tuple[Path, Path], tmp_path: Path
) -> None:
    """One scene built in Python, read from its file, and run by the CLI: one grid."""
    a, b = (scene.mesh(p) for p in boxes)
    tree = (a - b.transform(rotate=(0, 0, 30), translate=(0.5, 0, 0))).close(
        0.5, shape="cube"
    ) | a.shell(0.25, shape="truncated-octahedron").transform(translate=(4, 0, 0))
    path = tmp_path / "scenes" / "scene.json"
    path.parent.mkdir()
    tree.to_json(path)
    assert json.loads(path.read_text())["union"][0]["close"]["difference"][0] == {
        "mesh": "../a.stl"
    }
    expected = tree.evaluate(R)
    assert float(expected.stats()["volume"]) > 0  # type: ignore[arg-type]
    assert same(scene.load(path).evaluate(R), expected)
    if not CLI.is_file():
        pytest.skip(f"no dexmorph binary at {CLI} (cargo build, or set DEXMORPH_BIN)")
    out = tmp_path / "out.dex"
    subprocess.run(
        [str(CLI), "dexelize", str(path), "-r", str(R), "-o", str(out)],
        check=True,
        capture_output=True,
    )
    assert same(dexmorph.load(out), expected)


_BOX_TREES = st.recursive(
    st.sampled_from(["a.stl", "b.stl"]).map(scene.mesh),
    lambda children: st.one_of(
        st.lists(children, min_size=1, max_size=3).map(lambda c: scene.union(*c)),
        st.lists(children, min_size=1, max_size=3).map(lambda c: scene.intersection(*c)),
        st.lists(children, min_size=1, max_size=3).map(lambda c: scene.difference(*c)),
        st.tuples(children, st.integers(-4, 4)).map(
            lambda t: t[0].transform(translate=(t[1] * R, 0, -t[1] * R))
        ),
        st.tuples(children, st.sampled_from(["cube", "truncated-octahedron"])).map(
            lambda t: t[0].dilate(R, shape=t[1])
        ),
    ),
    max_leaves=4,
)


@given(_BOX_TREES)
@settings(max_examples=15, deadline=None)
def test_round_trip_gives_the_same_grid(tree: scene.Node) -> None:
    """from_json(to_json(t)) evaluates to t's grid, bit for bit, through the file too."""
    pytest.importorskip("trimesh")
    with tempfile.TemporaryDirectory() as folder:
        cwd = os.getcwd()
        os.chdir(folder)
        try:
            for path, lo in ((Path("a.stl"), 0.0), (Path("b.stl"), 1.0)):
                if not path.exists():
                    _write_box(path, lo)
            expected = tree.evaluate(R)
            assert same(scene.from_json(tree.to_json()).evaluate(R), expected)
            Path("sub").mkdir()
            tree.to_json("sub/scene.json")
            assert same(scene.load("sub/scene.json").evaluate_in(expected.frame), expected)
        finally:
            os.chdir(cwd)


def _write_box(path: Path, lo: float) -> None:
    import trimesh  # noqa: PLC0415

    trimesh.creation.box(bounds=[[lo] * 3, [lo + 2.0] * 3]).export(path)


def test_transform_is_the_mesh_transformed_before() -> None:
    """A transformed leaf is the mesh transformed by trimesh, dexelized in the same frame."""
    trimesh = pytest.importorskip("trimesh")
    box = trimesh.creation.box(bounds=[[0, 0, 0], [1, 2, 1.5]])
    shift = (2 * R, -3 * R, R)
    grid = scene.mesh(box).transform(translate=shift).evaluate(R)
    moved = box.copy()
    moved.apply_translation(shift)
    assert same(grid, dexmorph.Mesh(moved.vertices, moved.faces).dexelize_in(grid.frame))
    assert grid.frame == dexmorph.Mesh(moved.vertices, moved.faces).dexelize(R).frame

    node = scene.mesh(box).transform(scale=(1, 0.5, 2), rotate=(10, 20, 30), translate=(1, 2, 3))
    grid = node.evaluate(R)
    turned = box.copy()
    turned.apply_scale((1, 0.5, 2))
    for axis, degrees in zip(np.eye(3), (10, 20, 30)):
        turned.apply_transform(trimesh.transformations.rotation_matrix(np.radians(degrees), axis))
    turned.apply_translation((1, 2, 3))
    reference = dexmorph.Mesh(turned.vertices, turned.faces).dexelize_in(grid.frame)
    assert grid.stats()["volume"] == pytest.approx(3.0, rel=0.05)
    # The vertices differ by roundings of the rotation: the same rays are inside, and their
    # endpoints agree to far below a ray spacing.
    assert np.array_equal(grid.offsets, reference.offsets)
    assert np.allclose(grid.depths, reference.depths, atol=1e-5)

    spun = scene.mesh(box).transform(axis=(0, 0, 1), angle=30)
    assert same(spun.evaluate(R), scene.mesh(box).transform(rotate=(0, 0, 30)).evaluate(R))


def test_grids_of_scenes_keep_the_scene(boxes: tuple[Path, Path], tmp_path: Path) -> None:
    """An evaluated or offset scene's metadata holds its document, which save() writes."""
    a, b = (scene.mesh(p) for p in boxes)
    tree = a - b.transform(translate=(0.5, 0, 0))
    compact = json.dumps(tree.to_dict(), separators=(",", ":"))
    grid = tree.evaluate(R, "x")
    assert grid.metadata is not None
    assert grid.metadata["scene"] == compact
    assert grid.metadata["parameters"]["command"] == "evaluate"
    assert grid.metadata["parameters"]["direction"] == [1.0, 0.0, 0.0]
    grid.save(tmp_path / "cut.dex")
    assert dexmorph.load(tmp_path / "cut.dex").metadata == grid.metadata
    ops: list[dexmorph.OperationPair] = [("erode", 0.25)]
    offset = dexmorph.offset(tree, ops, R, "cube")
    assert offset.metadata is not None
    assert offset.metadata["scene"] == compact
    assert [op["op"] for op in offset.metadata["operations"]] == ["erode"]


def test_offset_and_slice_take_scenes(boxes: tuple[Path, Path]) -> None:
    """Offsets and slices of a scene are those of its mesh."""
    leaf = scene.mesh(boxes[0])
    mesh = dexmorph.load_mesh(boxes[0])
    ops: list[dexmorph.OperationPair] = [("dilate", 0.5)]
    assert same(dexmorph.offset(leaf, ops, R, "cube"), dexmorph.offset(mesh, ops, R, "cube"))
    # The closing of a box by a cube is the box, in the scene and step by step alike.
    erode: list[dexmorph.OperationPair] = [("erode", 0.5)]
    closed = dexmorph.offset(leaf.dilate(0.5, shape="cube"), erode, R, "cube")
    assert closed.stats()["volume"] == pytest.approx(8.0, rel=1e-6)
    # A translation by whole ray spacings moves the offset and keeps its volume.
    dilated = dexmorph.offset(mesh, ops, R, "cube").stats()
    moved = dexmorph.offset(leaf.transform(translate=(1, 0, 0)), ops, R, "cube").stats()
    assert moved["volume"] == pytest.approx(dilated["volume"], rel=1e-9)
    shifted = np.add(dilated["bbox"], [[1, 0, 0], [1, 0, 0]])  # type: ignore[call-overload]
    assert moved["bbox"] == pytest.approx(shifted)
    layers = dexmorph.slice(leaf, 0.5, pixel=R)
    assert same(layers.grid, dexmorph.slice(mesh, 0.5, pixel=R).grid)


def test_evaluation_errors(boxes: tuple[Path, Path], tmp_path: Path) -> None:
    """A missing leaf file is FileNotFoundError naming the node; a grid refuses shears."""
    a = scene.mesh(boxes[0])
    missing = a | scene.mesh(tmp_path / "missing.stl")
    with pytest.raises(FileNotFoundError, match=r"/union/1/mesh: .*missing\.stl"):
        missing.evaluate(R)
    (tmp_path / "folder.stl").mkdir()
    unreadable = a | scene.mesh(tmp_path / "folder.stl")
    with pytest.raises(IsADirectoryError, match=r"/union/1/mesh: .*folder\.stl"):
        unreadable.evaluate(R)
    grid = a.evaluate(R)
    with pytest.raises(ValueError, match="not sheared or scaled unevenly"):
        scene.grid(grid).transform(scale=(1, 2, 1)).evaluate(R)
    with pytest.raises(ValueError, match="ray spacing -1 must be positive"):
        a.evaluate(-1.0)
    with pytest.raises(ValueError, match="method"):
        a.evaluate(R, method="fast")  # type: ignore[arg-type]


def test_ctrl_c_cancels_an_evaluation() -> None:
    """A KeyboardInterrupt stops a scene's evaluation well before it would finish."""
    big = scene.mesh(dexmorph.Mesh(*shapes.torus(2.0, 0.5, 800, 200)))
    tree = big - big.transform(translate=(0.5, 0, 0))
    start = time.perf_counter()
    tree.evaluate(0.002)
    full = time.perf_counter() - start
    assert full > 0.2, "the work is too short to tell"
    timer = threading.Timer(0.02, _thread.interrupt_main)
    start = time.perf_counter()
    timer.start()
    with pytest.raises(KeyboardInterrupt):
        tree.evaluate(0.002)
    stopped = time.perf_counter() - start
    timer.join()
    assert stopped < 0.6 * full, f"took {stopped:.3f} s to stop a {full:.3f} s call"
