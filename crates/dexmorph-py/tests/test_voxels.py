"""Voxel solids: arrays, .npy, NIfTI (nibabel) and NRRD (pynrrd) files against their voxels.

The volume of a voxel solid is its count of inside voxels times the voxel's volume (exact
along the rays, and across them when the voxels' faces fall between ray centres); the
occupied world points of a rotated NIfTI or NRRD volume match the writer's own map of its
label voxels (nibabel's ``apply_affine``): the centroid of the dexels is the mean of the
mapped voxel centres, the box of the dexels that of the mapped voxel corners. A level set of
a sampled distance field is the ball. Errors: options that exclude each other, a ``.npy``
without its geometry.
"""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import nibabel as nib
import nrrd
import numpy as np
import numpy.typing as npt
import pytest
from nibabel.affines import apply_affine

import dexmorph
from dexmorph import scene


def volume(grid: dexmorph.DexelGrid) -> float:
    """The volume of a grid's intervals."""
    return float(grid.stats()["volume"])


def centroid(grid: dexmorph.DexelGrid) -> npt.NDArray[np.float64]:
    """The centroid of a grid's intervals: their midpoints weighted by their lengths."""
    frame = grid.frame
    total = 0.0
    moment = np.zeros(3)
    for i, j in itertools.product(range(frame.nu), range(frame.nw)):
        ends = grid.ray(i, j)
        for a, b in zip(ends[0::2], ends[1::2]):
            length = float(b) - float(a)
            moment += length * np.asarray(frame.point(i, j, (float(a) + float(b)) / 2))
            total += length
    return moment / total


def rotation(degrees_z: float, degrees_x: float) -> npt.NDArray[np.float64]:
    """A turn about z, then about x."""
    c, s = math.cos(math.radians(degrees_z)), math.sin(math.radians(degrees_z))
    z = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    c, s = math.cos(math.radians(degrees_x)), math.sin(math.radians(degrees_x))
    x = np.array([[1, 0, 0], [0, c, -s], [0, s, c]])
    return x @ z


def labels() -> npt.NDArray[np.int16]:
    """A 10 x 8 x 6 segmentation: label 3 an L of voxels, label 1 a block beside it."""
    a = np.zeros((10, 8, 6), dtype=np.int16)
    a[1:8, 1:3, 1:5] = 3
    a[1:3, 3:7, 1:5] = 3
    a[8:10, 5:8, 0:2] = 1
    return a


def oracle(affine: npt.NDArray[np.float64], inside: npt.NDArray[np.bool_]) -> tuple:
    """The mean of the mapped centres of the inside voxels, and the box of their corners."""
    index = np.argwhere(inside).astype(np.float64)
    centres = apply_affine(affine, index)
    offsets = np.array(list(itertools.product((-0.5, 0.5), repeat=3)))
    corners = apply_affine(affine, (index[:, None, :] + offsets[None, :, :]).reshape(-1, 3))
    return centres.mean(axis=0), corners.min(axis=0), corners.max(axis=0)


def check_against_oracle(
    solid: dexmorph.Voxels, affine: npt.NDArray[np.float64], inside: npt.NDArray[np.bool_]
) -> None:
    """Volume, centroid and box of `solid` sampled at 0.05 against the writer's affine."""
    count = int(np.count_nonzero(inside))
    assert solid.inside_voxels == count
    cell = abs(np.linalg.det(affine[:3, :3]))
    grid = solid.dexelize(0.05)
    assert abs(volume(grid) - count * cell) < 0.02 * count * cell, (volume(grid), count * cell)
    mean, lo, hi = oracle(affine, inside)
    half = 0.5 * min(solid.spacing)
    assert np.allclose(centroid(grid), mean, atol=0.1 * half), (centroid(grid), mean)
    box = np.asarray(grid.stats()["bbox"])
    assert np.allclose(box[0], lo, atol=half), (box, lo)
    assert np.allclose(box[1], hi, atol=half), (box, hi)


def test_a_voxel_array_has_the_volume_of_its_voxels_along_every_axis() -> None:
    """Random voxels, sides 0.5 x 1 x 2: count x 1, exactly, along x, y and z."""
    rng = np.random.default_rng(15)
    inside = rng.random((5, 6, 7)) < 0.4
    solid = dexmorph.Voxels(inside, spacing=(0.5, 1.0, 2.0), origin=(3.0, -2.0, 1.0))
    assert solid.dims == (5, 6, 7)
    assert solid.mode == "cubes"
    assert np.allclose(solid.spacing, (0.5, 1.0, 2.0))
    assert solid.inside_voxels == int(np.count_nonzero(inside))
    expected = float(np.count_nonzero(inside)) * 1.0
    for direction in ("x", "y", "-z"):
        v = volume(solid.dexelize(0.25, direction=direction))
        assert abs(v - expected) < 1e-5 * expected, (direction, v, expected)
    # The default resolution is the smallest side.
    assert solid.dexelize().frame.delta == 0.5


def test_the_first_index_is_x_as_nibabel_has_it() -> None:
    """One voxel at [1, 2, 3] of unit spacing: the unit cube about (1, 2, 3)."""
    a = np.zeros((3, 4, 5), dtype=bool)
    a[1, 2, 3] = True
    solid = dexmorph.Voxels(a, spacing=(1, 1, 1))
    assert np.allclose(solid.bbox, [[0.5, 1.5, 2.5], [1.5, 2.5, 3.5]])
    affine = np.eye(4)
    affine[:3, 3] = (10, 20, 30)
    moved = dexmorph.Voxels(a, affine=affine)
    assert np.allclose(moved.bbox, [[10.5, 21.5, 32.5], [11.5, 22.5, 33.5]])
    assert np.allclose(moved.affine, affine)


def test_thresholds_labels_and_the_nonzero_samples() -> None:
    """Inside: >= threshold, == label, or nonzero."""
    a = labels().astype(np.float64)
    counts = {
        "label 3": (dict(label=3), np.count_nonzero(a == 3)),
        "label 1": (dict(label=1), np.count_nonzero(a == 1)),
        "threshold 2": (dict(threshold=2.0), np.count_nonzero(a >= 2)),
        "threshold 1": (dict(threshold=1.0), np.count_nonzero(a >= 1)),
        "nonzero": ({}, np.count_nonzero(a)),
    }
    for name, (options, count) in counts.items():
        solid = dexmorph.Voxels(a, spacing=(1, 1, 1), **options)
        assert solid.inside_voxels == count, name
        assert abs(volume(solid.dexelize(0.5)) - count) < 1e-5, name


def test_a_level_set_of_a_distance_field_is_the_ball() -> None:
    """Samples of 1 - |p| at spacing 0.1: the trilinear level set at 0 is the unit ball."""
    n = 25
    axis = (np.arange(n) - (n - 1) / 2) * 0.1
    x, y, z = np.meshgrid(axis, axis, axis, indexing="ij")
    field = 1.0 - np.sqrt(x * x + y * y + z * z)
    solid = dexmorph.Voxels(
        field, spacing=(0.1, 0.1, 0.1), origin=(axis[0],) * 3, threshold=0.0, mode="levelset"
    )
    assert solid.mode == "levelset"
    ball = 4.0 / 3.0 * math.pi
    v = volume(solid.dexelize(0.02))
    assert abs(v - ball) < 0.01 * ball, v


def test_a_rotated_nifti_image_lands_where_nibabel_maps_its_voxels(tmp_path: Path) -> None:
    """Spacing 0.5 x 0.5 x 1.2, turned and moved: volume count x 0.3, centroid and box."""
    affine = np.eye(4)
    affine[:3, :3] = rotation(30, 20) @ np.diag([0.5, 0.5, 1.2])
    affine[:3, 3] = (-4.0, 2.5, 10.0)
    data = labels()
    path = tmp_path / "segmentation.nii.gz"
    nib.save(nib.Nifti1Image(data, affine), str(path))
    solid = dexmorph.load_voxels(path, label=3)
    assert solid.dims == data.shape
    assert np.allclose(solid.affine, affine, atol=1e-5)
    assert np.allclose(solid.spacing, (0.5, 0.5, 1.2), atol=1e-6)
    check_against_oracle(solid, affine, data == 3)
    # In its own frame (rays through the voxel centres along the 1.2 side, 0.5 apart) the grid
    # holds the voxels' volume to float precision.
    native = solid.native_frame()
    assert native is not None
    assert native.delta == pytest.approx(0.5)
    exact = volume(solid.dexelize_in(native))
    assert exact == pytest.approx(int(np.count_nonzero(data == 3)) * 0.3, rel=1e-6)
    # Uncompressed too, read through a scene leaf.
    plain = tmp_path / "segmentation.nii"
    nib.save(nib.Nifti1Image(data, affine), str(plain))
    node = scene.voxels(plain, label=3)
    grid = node.evaluate(0.05)
    assert grid == solid.dexelize(0.05)


def test_a_nrrd_volume_lands_where_its_space_directions_map_it(tmp_path: Path) -> None:
    """NRRD written by pynrrd, space directions turned: as the NIfTI case."""
    directions = (rotation(-25, 40) @ np.diag([0.5, 0.5, 1.2])).T
    origin = np.array([1.0, -3.0, 2.0])
    header = {
        "space": "right-anterior-superior",
        "space directions": directions,
        "space origin": origin,
    }
    data = labels()
    path = tmp_path / "segmentation.nrrd"
    nrrd.write(str(path), data, header)
    affine = np.eye(4)
    affine[:3, :3] = directions.T
    affine[:3, 3] = origin
    solid = dexmorph.load_voxels(path, threshold=2.5)
    assert solid.dims == data.shape
    assert np.allclose(solid.affine, affine, atol=1e-9)
    check_against_oracle(solid, affine, data >= 2.5)


def test_a_npy_file_needs_its_geometry(tmp_path: Path) -> None:
    """np.save's array with spacing and origin given; without them, one-line errors."""
    data = labels()
    path = tmp_path / "segmentation.npy"
    np.save(path, data)
    solid = dexmorph.load_voxels(path, label=3, spacing=(0.5, 0.5, 1.2), origin=(1, 2, 3))
    affine = np.diag([0.5, 0.5, 1.2, 1.0])
    affine[:3, 3] = (1, 2, 3)
    assert np.allclose(solid.affine, affine)
    check_against_oracle(solid, affine, data == 3)
    with pytest.raises(dexmorph.InvalidParameterError, match="holds no geometry: give spacing"):
        dexmorph.load_voxels(path, label=3)
    with pytest.raises(dexmorph.InvalidParameterError, match="no geometry: give spacing"):
        dexmorph.Voxels(data)
    with pytest.raises(dexmorph.InvalidParameterError, match="threshold and label exclude"):
        dexmorph.load_voxels(path, label=3, threshold=1, spacing=(1, 1, 1), origin=(0, 0, 0))
    with pytest.raises(dexmorph.InvalidParameterError, match="affine or spacing"):
        dexmorph.Voxels(data, spacing=(1, 1, 1), affine=np.eye(4))
    with pytest.raises(dexmorph.InvalidParameterError, match="unknown voxel mode 'smooth'"):
        dexmorph.Voxels(data, spacing=(1, 1, 1), mode="smooth")
    with pytest.raises(dexmorph.InvalidParameterError, match="3 dimensions"):
        dexmorph.Voxels(np.ones((2, 2)), spacing=(1, 1, 1))
    with pytest.raises(FileNotFoundError):
        dexmorph.load_voxels(tmp_path / "none.nii.gz")
    with pytest.raises(ValueError, match=r"a \.npy file holds no geometry"):
        scene.voxels(path, label=3)
    with pytest.raises(ValueError, match=r"^/voxels: a \.npy file holds no geometry"):
        scene.from_dict({"voxels": str(path)})


def test_voxels_in_scenes_offsets_and_slices() -> None:
    """A Voxels held in memory as a scene leaf; dilated by a cube; sliced."""
    a = np.zeros((4, 4, 4), dtype=bool)
    a[1:3, 1:3, 1:3] = True
    solid = dexmorph.Voxels(a, spacing=(1, 1, 1))
    # The block [0.5, 2.5]^3 and the ball of radius 1 about (5, 1.5, 1.5).
    node = scene.voxels(solid) | scene.sphere(1.0, center=(5.0, 1.5, 1.5))
    v = volume(node.evaluate(0.05))
    expected = 8.0 + 4.0 / 3.0 * math.pi
    assert abs(v - expected) < 0.01 * expected, v
    with pytest.raises(ValueError, match="a Voxels is made already"):
        scene.voxels(solid, label=1)
    with pytest.raises(ValueError, match="held in memory"):
        node.to_dict()
    # The block of side 2 dilated by the cube of half-side 0.5: the block of side 3.
    grid = dexmorph.offset(solid, [("dilate", 0.5)], resolution=0.25, shape="g:1,0,0;0,1,0;0,0,1")
    assert abs(volume(grid) - 27.0) < 1e-4, volume(grid)
    layers = dexmorph.slice(solid, 0.5)
    lit = sum(int(np.count_nonzero(image)) for _, image in layers)
    assert lit * 1.0 * 1.0 * 0.5 == pytest.approx(8.0)
    # A file leaf's document keeps its options.
    file_node = scene.voxels("ct.nii.gz", threshold=300, mode="levelset")
    assert file_node.to_dict() == {"voxels": "ct.nii.gz", "threshold": 300.0, "mode": "levelset"}
    assert scene.from_dict(file_node.to_dict()) == file_node
    assert eval(repr(file_node), {"scene": scene}) == file_node
