"""The API as a new user meets it: the spellings it takes, the errors it raises, its history.

- Operations are any (name, radius) pairs, tuples or lists; shapes and directions take every
  spelling the command line takes (``"g:1,0,0;0,0,2"``, ``"-z"``, ``"X,Y,Z"``).
- Missing or unreadable files raise the OSError subclasses (FileNotFoundError,
  PermissionError) with the file name; failures of the core raise a DexmorphError subclass
  per kind, and no message names a command-line flag.
- offset() results carry their history and save() writes it; save() refuses other formats.
- Set operations across frames say how to resample; SliceLayers iterates again and indexes.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import pytest

import dexmorph
from dexmorph import DexelGrid, DexmorphError, Mesh

import shapes

CLI_PARAMETERS = {
    "command",
    "input",
    "resolution",
    "direction",
    "shape",
    "fit",
    "tolerance",
    "oversample",
    "lattice_shortcut",
    "method",
}


@pytest.fixture(scope="module")
def block() -> Mesh:
    """The box [0, 2] x [0, 1] x [0, 1.5]."""
    return Mesh(*shapes.box((0.0, 0.0, 0.0), (2.0, 1.0, 1.5)))


def open_box() -> Mesh:
    """The unit box without its top face: rays through the top end unbalanced."""
    vertices, faces = shapes.box((0.0, 0.0, 0.0), (1.0, 1.0, 1.0))
    return Mesh(vertices, faces[2:], inside="strict")


def same(a: DexelGrid, b: DexelGrid) -> bool:
    """Identical frames, offsets and depths."""
    return (
        a.frame == b.frame
        and np.array_equal(a.offsets, b.offsets)
        and np.array_equal(a.depths, b.depths)
    )


# -- spellings ----------------------------------------------------------------------------


def test_operations_may_be_lists(block: Mesh) -> None:
    """[["close", 0.5]], tuples and lists mixed, and one bare pair all mean the same."""

    def run(ops: object) -> DexelGrid:
        return dexmorph.offset(block, ops, 0.25, "cube", method="dexel")  # type: ignore[call-overload, no-any-return]

    expected = run([("dilate", 0.5), ("erode", 0.25)])
    assert same(run([["dilate", 0.5], ["erode", 0.25]]), expected)
    assert same(run((["dilate", 0.5], ("erode", 0.25))), expected)
    one = run([("close", 0.5)])
    assert same(run([["close", 0.5]]), one)
    assert same(run(["close", 0.5]), one)
    for bad in ([["close", 0.5, 1]], "close", [("close",)], 3):
        with pytest.raises(TypeError, match=r"\(name, radius\) pairs"):
            run(bad)


def test_shape_takes_the_command_lines_generators(block: Mesh) -> None:
    """shape="g:1,0,0;0,0,2" is the tool of those generators at radius 1, as --shape takes it."""

    def run(shape: str | list[list[float]]) -> DexelGrid:
        return dexmorph.offset(block, [("dilate", 0.5)], 0.25, shape, method="dexel")

    by_array = run([[1, 0, 0], [0, 0, 2]])
    assert same(run("g:1,0,0;0,0,2"), by_array)
    assert same(run("g: 1, 0, 0 ; 0,0,2;"), by_array)
    with pytest.raises(dexmorph.InvalidParameterError, match="generator '1,0' is not X,Y,Z"):
        run("g:1,0")
    with pytest.raises(dexmorph.InvalidParameterError, match=r"g:X,Y,Z;\.\.\."):
        run("blob")


@pytest.mark.parametrize(
    ("spelling", "unit"),
    [
        ("-z", (0.0, 0.0, -1.0)),
        ("+x", (1.0, 0.0, 0.0)),
        ("-Y", (0.0, -1.0, 0.0)),
        (" Z ", (0.0, 0.0, 1.0)),
        ("0,0,-2", (0.0, 0.0, -1.0)),
    ],
)
def test_directions_take_the_command_lines_spellings(
    block: Mesh, spelling: str, unit: tuple[float, float, float]
) -> None:
    """Signed axis names and "X,Y,Z" text, as --direction takes them, everywhere."""
    assert block.dexelize(0.25, direction=spelling).frame.direction == unit
    assert dexmorph.Frame.covering(block.bbox, spelling, 0.25).direction == unit
    grid = dexmorph.offset(block, [("dilate", 0.25)], 0.25, "cube", direction=spelling)
    assert grid.frame.direction == unit


def test_bad_directions_name_the_spellings(block: Mesh) -> None:
    """A direction that is none of the spellings says which ones there are."""
    with pytest.raises(dexmorph.InvalidParameterError, match="'w' is not x, y, z"):
        block.dexelize(0.25, direction="w")
    with pytest.raises(dexmorph.InvalidParameterError, match="must be finite and non-zero"):
        block.dexelize(0.25, direction="0,0,0")


# -- files --------------------------------------------------------------------------------


def test_missing_files_raise_file_not_found(tmp_path: Path, block: Mesh) -> None:
    """load_mesh, load and save raise FileNotFoundError with the errno and the file name."""
    grid = block.dexelize(0.5)
    for call, path in [
        (dexmorph.load_mesh, tmp_path / "missing.stl"),
        (dexmorph.load, tmp_path / "missing.dex"),
        (grid.save, tmp_path / "no" / "such" / "folder.dex"),
    ]:
        with pytest.raises(FileNotFoundError) as caught:
            call(path)
        assert caught.value.filename == str(path)
        assert caught.value.errno is not None
    assert list(tmp_path.iterdir()) == []


#: Run as an unprivileged user by the test below: every call must raise PermissionError
#: naming its file.
PERMISSION_SCRIPT = """
import sys
import dexmorph

base = sys.argv[1]
grid = dexmorph.load(base + "/open.dex")
for call, path in [
    (dexmorph.load_mesh, base + "/m.stl"),
    (dexmorph.load, base + "/g.dex"),
    (grid.save, base + "/locked/out.dex"),
]:
    try:
        call(path)
    except PermissionError as e:
        assert e.filename == path, e
    else:
        sys.exit(f"{path}: no PermissionError")
"""


def test_unreadable_files_raise_permission_error(block: Mesh) -> None:
    """Files and folders the process may not open raise PermissionError.

    When the tests run as root, the check runs without the capabilities that let root open
    anything.
    """
    with tempfile.TemporaryDirectory() as name:
        base = Path(name)
        base.chmod(0o755)
        block.dexelize(0.5).save(base / "open.dex")
        for locked in ("g.dex", "m.stl"):
            shutil.copy(base / "open.dex", base / locked)
            (base / locked).chmod(0)
        (base / "locked").mkdir(0o555)
        command = [sys.executable, "-c", PERMISSION_SCRIPT, str(base)]
        if os.geteuid() == 0:
            # Root reads and writes anything while it holds these capabilities.
            setpriv = shutil.which("setpriv")
            if setpriv is None:
                pytest.skip("running as root without setpriv to drop the file capabilities")
            command = [setpriv, "--bounding-set=-dac_override,-dac_read_search", *command]
        done = subprocess.run(command, capture_output=True, text=True, check=False)
        assert done.returncode == 0, done.stderr + done.stdout
        assert list((base / "locked").iterdir()) == []


def test_save_refuses_other_formats(tmp_path: Path, block: Mesh) -> None:
    """save("x.stl") is an error naming .dex and writes nothing; any case of .dex is fine."""
    grid = block.dexelize(0.5)
    for name in ("x.stl", "x", "x.dex.tmp"):
        with pytest.raises(ValueError, match=r"\.dex"):
            grid.save(tmp_path / name)
    assert list(tmp_path.iterdir()) == []
    grid.save(tmp_path / "X.DEX")
    assert dexmorph.load(tmp_path / "X.DEX") == grid


# -- errors -------------------------------------------------------------------------------


def test_errors_have_kinds() -> None:
    """Each kind of failure raises its own DexmorphError (still a ValueError) subclass."""
    kinds = [
        dexmorph.InvalidMeshError,
        dexmorph.InvalidParameterError,
        dexmorph.InvalidGridError,
        dexmorph.FrameMismatchError,
        dexmorph.UnbalancedRaysError,
        dexmorph.ResourceLimitError,
    ]
    assert len(set(kinds)) == len(kinds)
    for kind in kinds:
        assert issubclass(kind, DexmorphError)
        assert issubclass(kind, ValueError)
        assert kind.__name__ in dexmorph.__all__
    with pytest.raises(dexmorph.InvalidMeshError):
        Mesh([[0, 0, 0], [1, 0, 0], [0, float("nan"), 0]], [[0, 1, 2]])
    with pytest.raises(dexmorph.InvalidParameterError):
        open_box().dexelize(0.0)
    frame = dexmorph.Frame.covering([[0, 0, 0], [1, 1, 1]], "z", 0.5)
    with pytest.raises(dexmorph.InvalidGridError):
        DexelGrid.from_arrays(frame, (0.0, 1.0), [0, 1, 1, 1, 1], [0.5])


def test_unbalanced_rays_are_counted_on_the_error() -> None:
    """UnbalancedRaysError.rays is the count the message gives."""
    with pytest.raises(dexmorph.UnbalancedRaysError) as caught:
        open_box().dexelize(0.25)
    rays = caught.value.rays
    assert isinstance(rays, int)
    assert rays > 0
    assert str(caught.value).startswith(f"{rays} rays ended unbalanced")
    assert open_box().dexelize(0.25, allow_unbalanced=True).unbalanced_rays == rays
    with pytest.raises(dexmorph.UnbalancedRaysError) as again:
        dexmorph.offset(open_box(), [("dilate", 0.25)], 0.25, "cube", method="dexel")
    assert again.value.rays > 0


def test_messages_name_the_python_parameters() -> None:
    """A memory limit names max_memory, not the command line's flag."""
    sphere = Mesh(*shapes.torus(2.0, 0.5, 48, 24))
    with pytest.raises(MemoryError) as caught:
        dexmorph.offset(sphere, [("dilate", 0.5)], 0.02, "cube", method="mesh", max_memory="64K")
    message = str(caught.value)
    assert "max_memory" in message, message
    assert "--" not in message, message


# -- history ------------------------------------------------------------------------------


def test_offset_results_carry_their_history(tmp_path: Path, block: Mesh) -> None:
    """The operations, shape, resolution, method and source, kept by save and load."""
    block.dexelize(0.5).save(tmp_path / "start.dex", {"source": "part.stl", "units": "millimeter"})
    start = dexmorph.load(tmp_path / "start.dex")
    grid = dexmorph.offset(start, [("close", 0.5), ["dilate", 0.25]], 0.25, "cube", method="dexel")
    meta = grid.metadata
    assert meta is not None
    assert meta["tool"] == f"dexmorph {dexmorph.__version__}"
    assert (meta["source"], meta["units"]) == ("part.stl", "millimeter")
    history = [(o["op"], o["radius"]) for o in meta["operations"]]
    assert history == [("close", 0.5), ("dilate", 0.25)]
    cube = dexmorph.Zonotope.cube(0.5, "best").generators
    assert np.array_equal(np.array(meta["operations"][0]["generators"]), cube)
    params = meta["parameters"]
    assert set(params) == CLI_PARAMETERS
    assert params["command"] == "offset"
    assert params["input"] == "start.dex"
    assert (params["resolution"], params["shape"], params["method"]) == (0.25, "cube", "dexel")
    assert params["direction"] == [0.0, 0.0, 1.0]
    grid.save(tmp_path / "closed.dex")
    assert dexmorph.load(tmp_path / "closed.dex").metadata == meta
    again = dexmorph.offset(dexmorph.load(tmp_path / "closed.dex"), [("erode", 0.25)], 0.25, "cube")
    assert again.metadata is not None
    assert [o["op"] for o in again.metadata["operations"]] == ["close", "dilate", "erode"]


def test_offset_of_a_loaded_mesh_names_its_file(tmp_path: Path, models: Path) -> None:
    """A mesh read by load_mesh is the source and the input of its offset's history."""
    mesh = dexmorph.load_mesh(models / "cad" / "featuretype.STL")
    grid = dexmorph.offset(mesh, [("dilate", 0.1)], 0.1, "g:1,0,0", method="dexel")
    meta = grid.metadata
    assert meta is not None
    assert meta["source"] == meta["parameters"]["input"] == "featuretype.STL"
    assert meta["units"] is None
    assert meta["parameters"]["shape"] == "g:1,0,0"


# -- grids and layers ---------------------------------------------------------------------


def test_set_operations_across_frames_say_how_to_resample(block: Mesh) -> None:
    """Combining grids of different frames says to resample, without a dump of the frames."""
    a = block.dexelize(0.25)
    b = block.dexelize(0.5)
    for combine in (a.__or__, a.__and__, a.__sub__, a.union, a.intersection, a.difference):
        with pytest.raises(dexmorph.FrameMismatchError) as caught:
            combine(b)
        message = str(caught.value)
        assert "b.resample(a.frame)" in message, message
        assert "Frame {" not in message
    assert (a | b.resample(a.frame)).frame == a.frame


def test_slice_layers_iterate_again_and_index(block: Mesh) -> None:
    """A second loop gives every layer again; layers[k], negative k and len() work.

    slab() and indexing refuse layers out of range with IndexError.
    """
    layers = dexmorph.slice(block, layer_height=0.25, pixel=0.25)
    first = [(z, image.copy()) for z, image in layers]
    second = list(layers)
    assert len(first) == len(second) == len(layers) == 6
    for (z1, i1), (z2, i2) in zip(first, second):
        assert z1 == z2
        assert np.array_equal(i1, i2)
    for k in (0, 3, len(layers) - 1, -1, -len(layers)):
        z, image = layers[k]
        assert (z, image.tolist()) == (first[k][0], first[k][1].tolist())
        assert layers.slab(k)[0] == z
    assert layers.slab(-1) == layers.slab(len(layers) - 1)
    for k in (len(layers), -len(layers) - 1, 10**30):
        with pytest.raises(IndexError, match="layer"):
            layers[k]
        with pytest.raises(IndexError, match="layer"):
            layers.slab(k)
    one, two = iter(layers), iter(layers)
    assert next(one)[0] == next(two)[0] == next(one)[0] - 0.25
