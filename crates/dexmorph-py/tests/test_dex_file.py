"""Dexel files: DexelGrid.save and dexmorph.load.

Round trips are compared bit for bit (the bit patterns of every depth, the frame's parts and
the domain), on random grids with signed zeros and subnormals, on dexelized shapes along axes
and oblique directions, and on real models; damaged files raise DexmorphError naming the file
and what is wrong, and leave nothing behind.
"""

from __future__ import annotations

import os
import struct
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import dexmorph
from dexmorph import DexelGrid, DexmorphError, Frame, Mesh

import shapes

TOOL = f"dexmorph {dexmorph.__version__}"


def assert_same_bits(a: DexelGrid, b: DexelGrid) -> None:
    """Every bit of two grids: frame, domain, offsets and depths."""
    fa, fb = a.frame, b.frame
    for part in ("direction", "u", "w", "origin"):
        assert np.array_equal(
            np.array(getattr(fa, part)).view(np.uint64), np.array(getattr(fb, part)).view(np.uint64)
        ), part
    assert struct.pack("<d", fa.delta) == struct.pack("<d", fb.delta)
    assert (fa.nu, fa.nw) == (fb.nu, fb.nw)
    assert np.array_equal(
        np.array(a.domain, np.float32).view(np.uint32),
        np.array(b.domain, np.float32).view(np.uint32),
    )
    assert a.offsets.dtype == b.offsets.dtype == np.uint32
    assert np.array_equal(a.offsets, b.offsets)
    assert np.array_equal(a.depths.view(np.uint32), b.depths.view(np.uint32))


@st.composite
def grids(draw: st.DrawFn) -> DexelGrid:
    """A small frame of any direction and, per ray, arbitrary sorted float32 endpoints."""
    v = np.array(draw(st.tuples(*[st.floats(-1, 1)] * 3).filter(lambda p: np.dot(p, p) > 1e-2)))
    frame = Frame.covering(
        [[-3, -2, -1], [2, 3, 4]], tuple(v), draw(st.sampled_from([0.7, 1.3, 2.9])), 0.0
    )
    values = st.one_of(
        st.sampled_from([-0.0, 0.0, 1e-40, -1e-40, -50.0, 50.0]),
        st.floats(-50, 50, width=32),
    )
    rays = []
    for _ in range(frame.rays):
        ray = sorted(set(draw(st.lists(values, max_size=8))))
        # -0.0 == 0.0: keep one of them, so that the endpoints are strictly increasing.
        rays.append(ray[: len(ray) // 2 * 2])
    offsets = np.cumsum([0] + [len(r) for r in rays])
    depths = np.array([d for r in rays for d in r], dtype=np.float32)
    return DexelGrid.from_arrays(frame, (-50.0, 50.0), offsets, depths)


@settings(max_examples=60, deadline=None)
@given(grid=grids())
def test_random_grids_round_trip_bit_for_bit(
    grid: DexelGrid, tmp_path_factory: pytest.TempPathFactory
) -> None:
    """Any frame, any float32 endpoints (signed zeros, subnormals): every bit comes back."""
    path = tmp_path_factory.mktemp("dex") / "g.dex"
    grid.save(path)
    back = dexmorph.load(path)
    assert_same_bits(back, grid)
    assert back == grid


@pytest.mark.parametrize("direction", ["z", "x", (0.3, -0.5, 0.8), (-1e-3, 1.0, 0.2)])
def test_dexelized_shapes_round_trip(direction: dexmorph.Direction, tmp_path: Path) -> None:
    """A dexelized torus along axes and oblique directions, over several shuffle blocks."""
    mesh = Mesh(*shapes.torus(3.0, 1.0, 48, 24))
    grid = mesh.dexelize(0.015, direction)
    # More than one shuffle block of 65536 values.
    assert grid.depths.size > 65_536
    grid.save(tmp_path / "torus.dex")
    back = dexmorph.load(str(tmp_path / "torus.dex"))
    assert_same_bits(back, grid)
    assert back.stats() == grid.stats()
    # The file is much smaller than the arrays it holds.
    size = os.path.getsize(tmp_path / "torus.dex")
    assert size * 3 < grid.offsets.nbytes + grid.depths.nbytes


def test_real_models_round_trip(models: Path, tmp_path: Path) -> None:
    """Real models dexelized obliquely round trip, with the metadata given."""
    for name in ["cad/Rose_Leaves.stl", "organic/fandisk.obj", "cad/pyramids.3mf"]:
        mesh = dexmorph.load_mesh(models / name)
        extent = np.ptp(np.array(mesh.bbox), axis=0).max()
        grid = mesh.dexelize(extent / 300, (0.1, 0.2, 1.0))
        grid.save(tmp_path / "m.dex", {"source": name})
        back = dexmorph.load(tmp_path / "m.dex")
        assert_same_bits(back, grid)
        assert back.metadata is not None
        assert back.metadata["source"] == name


def test_metadata_is_kept_and_defaults_filled(tmp_path: Path) -> None:
    """Given metadata comes back as given, missing keys as defaults, tool as this library."""
    grid = Mesh(*shapes.box((0, 0, 0), (1, 1, 1))).dexelize(0.25)
    assert grid.metadata is None
    given_ops = [{"op": "dilate", "radius": 0.5, "generators": [[0.5, 0, 0], [0, 0.5, 0]]}]
    grid.save(
        tmp_path / "a.dex",
        {
            "source": "box.stl",
            "units": "millimeter",
            "operations": given_ops,
            "parameters": {"resolution": 0.25, "note": ["any", {"json": True}]},
        },
    )
    meta = dexmorph.load(tmp_path / "a.dex").metadata
    assert meta == {
        "tool": TOOL,
        "source": "box.stl",
        "units": "millimeter",
        "operations": [
            {"op": "dilate", "radius": 0.5, "generators": [[0.5, 0.0, 0.0], [0.0, 0.5, 0.0]]}
        ],
        "parameters": {"resolution": 0.25, "note": ["any", {"json": True}]},
    }
    grid.save(tmp_path / "b.dex")
    assert dexmorph.load(tmp_path / "b.dex").metadata == {
        "tool": TOOL,
        "source": None,
        "units": None,
        "operations": [],
        "parameters": {},
    }
    # A loaded grid saved without metadata keeps its own; a given tool is kept.
    loaded = dexmorph.load(tmp_path / "a.dex")
    loaded.save(tmp_path / "c.dex")
    assert dexmorph.load(tmp_path / "c.dex").metadata == meta
    loaded.save(tmp_path / "d.dex", {"tool": "my script 2"})
    retooled = dexmorph.load(tmp_path / "d.dex").metadata
    assert retooled is not None
    assert retooled["tool"] == "my script 2"
    # The dict handed out is a copy.
    assert meta is not None
    meta["source"] = "changed"
    assert loaded.metadata == dict(meta, source="box.stl")
    # Grids made from a loaded grid carry no metadata.
    assert loaded.dilate_along(0.1).metadata is None


def test_bad_metadata_raises_before_writing(tmp_path: Path) -> None:
    """Metadata off the schema or not JSON raises, and no file appears."""
    grid = Mesh(*shapes.tetrahedron()).dexelize(0.25)
    cases: list[tuple[object, type[Exception], str]] = [
        ({"author": "me"}, DexmorphError, "unknown metadata key 'author'"),
        ({"source": 3}, DexmorphError, "'source' must be a string or null"),
        ({"operations": [{"op": "dilate"}]}, DexmorphError, "operation 0 needs a finite 'radius'"),
        ({"parameters": {"x": float("nan")}}, ValueError, "Out of range float"),
        ({"parameters": {"x": np.zeros(3)}}, TypeError, "not JSON serializable"),
        ([1, 2], TypeError, "dictionary"),
    ]
    for metadata, error, needle in cases:
        with pytest.raises(error, match=needle):
            grid.save(tmp_path / "x.dex", metadata)  # type: ignore[arg-type]
    assert list(tmp_path.iterdir()) == []


def test_damaged_files_raise_naming_the_file(tmp_path: Path) -> None:
    """Truncated, corrupted, other-version and foreign files raise one-line DexmorphErrors."""
    grid = Mesh(*shapes.torus(2.0, 0.5, 24, 12)).dexelize(0.1)
    good = tmp_path / "good.dex"
    grid.save(good, {"source": "torus"})
    data = good.read_bytes()

    def damaged(name: str, content: bytes) -> Path:
        path = tmp_path / name
        path.write_bytes(content)
        return path

    flipped = bytearray(data)
    flipped[len(data) // 2] ^= 0x40
    v3 = bytearray(data)
    v3[8:12] = struct.pack("<I", 3)
    cases = [
        (damaged("cut.dex", data[:-3]), "truncated .dex file"),
        (
            damaged("head.dex", data[:40]),
            "truncated .dex file: the file ends inside its 156-byte header",
        ),
        (damaged("flip.dex", bytes(flipped)), "corrupted .dex file"),
        (damaged("v3.dex", bytes(v3)), ".dex format version 3 is not supported"),
        (damaged("stl.dex", b"solid x\nendsolid x\n"), "not a .dex file"),
    ]
    for path, needle in cases:
        with pytest.raises(ValueError, match=needle) as caught:
            dexmorph.load(path)
        message = str(caught.value)
        assert isinstance(caught.value, DexmorphError)
        assert message.startswith(f"{path}: ")
        assert "\n" not in message


def test_save_failure_leaves_nothing(tmp_path: Path) -> None:
    """A save that cannot create its file raises and leaves no temporary file."""
    grid = Mesh(*shapes.tetrahedron()).dexelize(0.25)
    with pytest.raises(FileNotFoundError):
        grid.save(tmp_path / "no" / "such" / "x.dex")
    assert list(tmp_path.iterdir()) == []


def test_offset_of_a_loaded_grid_is_the_offset_of_the_grid(tmp_path: Path) -> None:
    """dexmorph.offset takes a loaded grid and gives what the original grid gives."""
    grid = Mesh(*shapes.torus(3.0, 1.0, 32, 16)).dexelize(0.1)
    grid.save(tmp_path / "t.dex")
    ops: list[tuple[dexmorph.OperationName, float]] = [("close", 0.4), ("erode", 0.2)]
    direct = dexmorph.offset(grid, ops, 0.1, shape="truncated-octahedron")
    loaded = dexmorph.load(tmp_path / "t.dex")
    from_file = dexmorph.offset(loaded, ops, 0.1, shape="truncated-octahedron")
    assert_same_bits(from_file, direct)
