"""Mesh construction, validation errors, welding, info and file loading."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import numpy.typing as npt
import pytest

import dexmorph
from dexmorph import DexmorphError, Mesh

import shapes


def test_tetrahedron_info() -> None:
    """info() of a closed tetrahedron: counts, bbox, topology and volume."""
    vertices, faces = shapes.tetrahedron()
    mesh = Mesh(vertices, faces)
    info = mesh.info()
    assert set(info) == {
        "triangles",
        "vertices",
        "dropped_triangles",
        "bbox",
        "closed",
        "oriented",
        "volume",
        "boundary_edges",
        "non_manifold_edges",
        "misoriented_edges",
    }
    assert info["triangles"] == 4
    assert info["vertices"] == 4
    assert info["closed"] is True
    assert info["oriented"] is True
    assert info["volume"] == pytest.approx(1 / 6, rel=1e-12)
    assert info["bbox"] == [[0.0, 0.0, 0.0], [1.0, 1.0, 1.0]]
    assert mesh.bbox == [[0.0, 0.0, 0.0], [1.0, 1.0, 1.0]]
    assert (info["boundary_edges"], info["non_manifold_edges"], info["misoriented_edges"]) == (
        0,
        0,
        0,
    )
    np.testing.assert_array_equal(mesh.vertices, vertices)
    np.testing.assert_array_equal(mesh.faces, faces)
    assert repr(mesh) == "Mesh(vertices=4, triangles=4)"


def test_inverted_mesh_has_negative_volume() -> None:
    """Reversed triangles give a negative volume."""
    vertices, faces = shapes.tetrahedron()
    info = Mesh(vertices, faces[:, ::-1], inside="strict").info()
    assert info["oriented"] is True
    assert info["volume"] == pytest.approx(-1 / 6, rel=1e-12)


def test_open_mesh_info() -> None:
    """An open mesh has boundary edges and no volume."""
    vertices, faces = shapes.tetrahedron()
    info = Mesh(vertices, faces[:3]).info()
    assert info["closed"] is False
    assert info["oriented"] is False
    assert info["volume"] is None
    assert info["boundary_edges"] == 3


def test_misoriented_edges_are_counted() -> None:
    """A flipped triangle shows as misoriented edges."""
    vertices, faces = shapes.tetrahedron()
    faces = faces.copy()
    faces[0] = faces[0, ::-1]
    info = Mesh(vertices, faces, inside="strict").info()
    assert info["closed"] is True
    assert info["oriented"] is False
    assert info["misoriented_edges"] == 3
    assert info["volume"] is None


def test_accepts_lists_and_other_dtypes() -> None:
    """Lists and other numeric dtypes are converted."""
    vertices, faces = shapes.tetrahedron()
    a = Mesh(vertices.tolist(), faces.tolist())
    b = Mesh(vertices.astype(np.float32), faces.astype(np.uint16))
    np.testing.assert_array_equal(a.vertices, b.vertices)
    np.testing.assert_array_equal(a.faces, b.faces)


def test_welding_counts() -> None:
    """Duplicate positions weld (also -0.0 and 0.0) and collapsed triangles are dropped."""
    vertices, faces = shapes.tetrahedron()
    # Vertex 4 duplicates vertex 1 (with -0.0 for 0.0); triangle [1, 4, 2] collapses.
    vertices = np.vstack([vertices, [[1.0, -0.0, 0.0]]])
    faces = np.vstack([faces, [[1, 4, 2]]])
    faces[1] = [0, 4, 3]
    mesh = Mesh(vertices, faces)
    assert mesh.input_vertices == 5
    assert mesh.vertices.shape == (4, 3)
    assert mesh.dropped_triangles == 1
    assert mesh.faces.shape == (4, 3)
    np.testing.assert_array_equal(mesh.faces[1], [0, 1, 3])
    info = mesh.info()
    assert (info["vertices"], info["triangles"], info["dropped_triangles"]) == (4, 4, 1)
    assert info["closed"] is True


def test_nan_vertex_is_named() -> None:
    """A NaN coordinate raises the core's message naming the vertex."""
    vertices, faces = shapes.tetrahedron()
    vertices[2, 1] = np.nan
    with pytest.raises(DexmorphError) as caught:
        Mesh(vertices, faces)
    assert str(caught.value) == "invalid mesh: vertex 2 has a non-finite coordinate"
    assert isinstance(caught.value, ValueError)


def test_infinite_vertex_is_named() -> None:
    """An infinite coordinate raises the core's message naming the vertex."""
    vertices, faces = shapes.tetrahedron()
    vertices[3, 0] = -np.inf
    with pytest.raises(DexmorphError, match=r"^invalid mesh: vertex 3 has a non-finite"):
        Mesh(vertices, faces)


def test_index_out_of_range() -> None:
    """An index past the vertices raises the core's message."""
    vertices, faces = shapes.tetrahedron()
    faces[3] = [1, 2, 7]
    with pytest.raises(DexmorphError) as caught:
        Mesh(vertices, faces)
    assert str(caught.value) == (
        "invalid mesh: triangle 3 has vertex index 7 but there are 4 vertices"
    )


def test_negative_index() -> None:
    """A negative index is reported like an index out of range."""
    vertices, faces = shapes.tetrahedron()
    faces[2] = [0, -1, 2]
    with pytest.raises(DexmorphError, match=re.escape("triangle 2 has vertex index -1")):
        Mesh(vertices, faces)


@pytest.mark.parametrize("faces", [[], np.zeros((0, 3), dtype=np.int64), np.zeros(0)])
def test_empty_faces(faces: npt.ArrayLike) -> None:
    """No triangles at all raises the core's message, whatever the empty input."""
    vertices, _ = shapes.tetrahedron()
    with pytest.raises(DexmorphError) as caught:
        Mesh(vertices, faces)
    assert str(caught.value) == "invalid mesh: no triangles"


def test_all_degenerate() -> None:
    """A mesh whose triangles all collapse is refused."""
    with pytest.raises(DexmorphError, match=r"^invalid mesh: all 1 triangles are degenerate$"):
        Mesh(np.zeros((3, 3)), [[0, 1, 2]])


def test_bad_shapes() -> None:
    """Arrays not shaped (n, 3) are refused."""
    vertices, faces = shapes.tetrahedron()
    with pytest.raises(DexmorphError, match=r"vertices must have shape \(n, 3\), got \[4, 2\]"):
        Mesh(vertices[:, :2], faces)
    with pytest.raises(DexmorphError, match=r"faces must have shape \(n, 3\), got \[12\]"):
        Mesh(vertices, faces.ravel())


def test_float_faces_are_refused() -> None:
    """Float indices are refused rather than truncated."""
    vertices, faces = shapes.tetrahedron()
    with pytest.raises(TypeError, match="faces must be integers"):
        Mesh(vertices, faces.astype(np.float64))


def test_views_are_read_only() -> None:
    """The vertices and faces are read-only views with fixed dtypes."""
    mesh = Mesh(*shapes.tetrahedron())
    assert mesh.vertices.dtype == np.float64
    assert mesh.faces.dtype == np.uint32
    with pytest.raises(ValueError, match="read-only"):
        mesh.vertices[0, 0] = 5.0
    with pytest.raises(ValueError, match="read-only"):
        mesh.faces[0, 0] = 1
    assert np.shares_memory(mesh.vertices, mesh.vertices)


def test_empty_files_raise(models: Path) -> None:
    """Every empty model file raises DexmorphError naming the file, on one line."""
    files = sorted((models / "empty").iterdir())
    assert files
    for path in files:
        with pytest.raises(DexmorphError) as caught:
            dexmorph.load_mesh(path)
        message = str(caught.value)
        assert message.startswith(f"{path}: "), message
        assert "\n" not in message


def test_load_mesh_accepts_str_and_path(models: Path) -> None:
    """load_mesh takes str and os.PathLike paths."""
    path = models / "cad" / "unit_cube.STL"
    a = dexmorph.load_mesh(path)
    b = dexmorph.load_mesh(str(path))
    np.testing.assert_array_equal(a.vertices, b.vertices)
    info = a.info()
    assert (info["vertices"], info["triangles"]) == (8, 12)
    assert info["volume"] == pytest.approx(1.0)


def test_load_mesh_errors_name_the_file(tmp_path: Path) -> None:
    """Reader errors carry the path and the reader's message; a missing file is an OSError."""
    missing = tmp_path / "missing.stl"
    with pytest.raises(FileNotFoundError, match=re.escape(str(missing))):
        dexmorph.load_mesh(missing)
    unknown = tmp_path / "model.xyz"
    unknown.write_text("solid")
    with pytest.raises(DexmorphError) as caught:
        dexmorph.load_mesh(unknown)
    assert str(caught.value) == (
        f"{unknown}: unknown mesh format '.xyz' (expected .stl, .obj, .ply or .3mf)"
    )


def test_load_mesh_validation_error_names_the_file(tmp_path: Path) -> None:
    """Validation errors of a loaded file carry the path and the core's message."""
    path = tmp_path / "bad.obj"
    path.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 2\n")
    with pytest.raises(DexmorphError) as caught:
        dexmorph.load_mesh(path)
    assert str(caught.value) == f"{path}: invalid mesh: all 1 triangles are degenerate"


def test_dexelize_unbalanced() -> None:
    """Unbalanced rays raise unless allowed; allowed, they are counted and dropped."""
    vertices, faces = shapes.tetrahedron()
    open_mesh = Mesh(vertices, faces[1:], inside="strict")
    with pytest.raises(DexmorphError, match=r"^\d+ rays ended unbalanced"):
        open_mesh.dexelize(0.05)
    grid = open_mesh.dexelize(0.05, allow_unbalanced=True)
    assert grid.unbalanced_rays > 0
    assert grid.stats()["unbalanced_rays"] == grid.unbalanced_rays
    # The rays below the missing face are unbalanced and lose their intervals.
    assert grid.stats()["intervals"] == 0


def test_dexelize_parameters() -> None:
    """Direction, margin and resolution shape the frame; bad values raise."""
    mesh = Mesh(*shapes.box((0, 0, 0), (1, 2, 3)))
    grid = mesh.dexelize(0.25, "x", margin=0.0)
    frame = grid.frame
    assert frame.direction == (1.0, 0.0, 0.0)
    assert (frame.nu, frame.nw) == (8, 12)
    assert grid.clipped_triangles == 0
    assert grid.negative_winding_rays == 0
    assert mesh.dexelize(0.25).frame.nu == 4 + 2
    with pytest.raises(DexmorphError, match=r"^invalid parameter: ray spacing"):
        mesh.dexelize(0.0)
    with pytest.raises(DexmorphError, match=r"^invalid parameter: margin"):
        mesh.dexelize(0.1, margin=-1.0)
    with pytest.raises(DexmorphError, match=r"^invalid parameter: direction 'w'"):
        mesh.dexelize(0.1, "w")  # type: ignore[arg-type]
    with pytest.raises(DexmorphError, match=r"^invalid parameter: direction"):
        mesh.dexelize(0.1, (0, 0, 0))


def test_dexelize_in_counts_clipped_triangles() -> None:
    """Dexelizing into a smaller frame clips and counts the triangles outside."""
    mesh = Mesh(*shapes.box((0, 0, 0), (2, 2, 2)))
    frame = dexmorph.Frame.covering([[0, 0, 0], [1, 2, 2]], "z", 0.25)
    grid = mesh.dexelize_in(frame)
    assert grid.frame == frame
    assert grid.clipped_triangles > 0
    assert grid.stats()["volume"] == pytest.approx(1 * 2 * 2)
