r"""Scenes against independent results: manifold3d's booleans, and the figures step by step.

CSG of real meshes is held against manifold3d's booleans, and the paper's two modeling
figures against the same expressions computed step by step.

CSG: two shared models, an organic one (cheburashka, 64 mm) and a CAD part (servo, 40 mm,
rotated by [15, 30, 45] degrees and moved into it), are united, intersected and subtracted by
a `dexmorph.scene` and by manifold3d (the rotation applied to the CAD part's vertices here, with
the convention the scene format states: about x, then the fixed y, then the fixed z), and
manifold3d's result is dexelized in the scene's frame. A CSG of meshes is exact at the ray
centres, so the two are the same sampling of the same solid: the criterion is the mesh path's
(`test_mesh_path.agreement`): at least 99.99 % of the rays meeting either solid the same to
1e-5 of the extent, and no interval of the symmetric difference longer than 2 delta.

Figures: Figure 9 highlights the features thinner than a tool, `(M \ ((M - Z1) + Z1)) + Z2`;
Figure 13 offsets the difference of two rotated models. Each scene's grid equals, bit for bit,
the expression computed through the existing calls (`dexmorph.offset`, `Mesh.dexelize_in`,
`DexelGrid.resample` and the grids' set operations) in the frames the scene evaluation
documents: a morphology node's operand in the frame `Frame.covering(bbox, direction, delta,
delta)` of its bounding box, the other nodes in their parent's frame.
"""

from __future__ import annotations

from pathlib import Path

import manifold3d
import numpy as np
import pytest
from test_mesh_path import EXTENT, agreement, to_manifold

import dexmorph
from dexmorph import DexelGrid, Frame, scene

#: Ray spacing of the CSG comparisons and the figures, in mm.
DELTA = 0.1


def rotation(degrees: tuple[float, float, float]) -> np.ndarray:
    """The rotation about x, then the fixed y, then the fixed z axis (Rz @ Ry @ Rx)."""
    ax, ay, az = np.radians(degrees)
    rx = np.array([[1, 0, 0], [0, np.cos(ax), -np.sin(ax)], [0, np.sin(ax), np.cos(ax)]])
    ry = np.array([[np.cos(ay), 0, np.sin(ay)], [0, 1, 0], [-np.sin(ay), 0, np.cos(ay)]])
    rz = np.array([[np.cos(az), -np.sin(az), 0], [np.sin(az), np.cos(az), 0], [0, 0, 1]])
    return rz @ ry @ rx


def mapped(vertices: np.ndarray, matrix: np.ndarray) -> np.ndarray:
    """`vertices` mapped by a 4x4 matrix in the order the core evaluates `L p + t`.

    So the coordinates are the scene's bit for bit: ((l0 x + l1 y) + l2 z) + t.
    """
    x, y, z = vertices[:, 0], vertices[:, 1], vertices[:, 2]
    rows = [((matrix[i, 0] * x + matrix[i, 1] * y) + matrix[i, 2] * z) + matrix[i, 3]
            for i in range(3)]
    return np.stack(rows, axis=1)


def model(models: Path, folder: str, name: str, extent: float) -> tuple[np.ndarray, np.ndarray]:
    """The model's arrays, scaled to `extent` mm and centred on the origin."""
    src = dexmorph.load_mesh(models / folder / name)
    vertices = np.array(src.vertices, dtype=np.float64)
    vertices -= 0.5 * (vertices.min(axis=0) + vertices.max(axis=0))
    vertices *= extent / np.ptp(vertices, axis=0).max()
    return vertices, np.array(src.faces, dtype=np.int64)


def volume(grid: DexelGrid) -> float:
    """The grid's volume, from its stats."""
    return float(grid.stats()["volume"])  # type: ignore[arg-type]


def same_grid(a: DexelGrid, b: DexelGrid) -> None:
    """Bit for bit: the frame and both arrays."""
    assert repr(a.frame) == repr(b.frame)
    fa, fb = a.frame, b.frame
    assert (fa.direction, fa.u, fa.w, fa.origin, fa.delta, fa.nu, fa.nw) == (
        fb.direction, fb.u, fb.w, fb.origin, fb.delta, fb.nu, fb.nw)
    assert np.array_equal(np.asarray(a.offsets), np.asarray(b.offsets))
    assert np.array_equal(np.asarray(a.depths).view(np.uint32),
                          np.asarray(b.depths).view(np.uint32))


@pytest.mark.parametrize("op", ["union", "intersection", "difference"])
def test_csg_of_real_meshes_is_manifold3d_boolean_on_every_ray(
    models: Path, op: str, measured: dict[str, str]
) -> None:
    """An organic model and a rotated CAD part, combined by a scene and by manifold3d."""
    va, fa = model(models, "organic", "cheburashka.obj", 64.0)
    vb, fb = model(models, "cad", "servo.stl", 40.0)
    angles, shift = (15.0, 30.0, 45.0), np.array([4.0, -3.0, 2.0])
    a = scene.mesh(dexmorph.Mesh(va, fa))
    b = scene.mesh(dexmorph.Mesh(vb, fb)).transform(rotate=angles, translate=tuple(shift))
    node = {"union": a | b, "intersection": a & b, "difference": a - b}[op]
    ours = node.evaluate(DELTA)
    ma = to_manifold(va, fa)
    mb = to_manifold(vb @ rotation(angles).T + shift, fb)
    assert ma.status() == manifold3d.Error.NoError
    assert mb.status() == manifold3d.Error.NoError
    exact = {"union": ma + mb, "intersection": ma ^ mb, "difference": ma - mb}[op]
    out = exact.to_mesh()
    theirs = dexmorph.Mesh(np.asarray(out.vert_properties)[:, :3].astype(np.float64),
                           np.asarray(out.tri_verts).astype(np.int64)).dexelize_in(ours.frame)
    assert theirs.clipped_triangles == 0, "the exact result must fit in the scene's frame"
    a = agreement(ours, theirs, 1e-5 * EXTENT)
    text = f"rays {a.rays}, same {100 * a.same:.4f}%, worst {a.worst / DELTA:.3f} delta"
    measured[f"scene {op}: cheburashka and a rotated servo against manifold3d"] = text
    assert a.rays > 0
    assert a.same >= 0.9999, text
    assert a.worst <= 2 * DELTA, text


def test_figure_9_thin_features_equal_the_steps(models: Path) -> None:
    r"""(M \ ((M - Z1) + Z1)) + Z2 on rocker-arm: the scene is the steps, bit for bit."""
    v, f = model(models, "organic", "rocker-arm.obj", 64.0)
    mesh = dexmorph.Mesh(v, f)
    z1, z2 = ("truncated-octahedron", 1.5), ("cube", 0.4)
    m = scene.mesh(mesh)
    thin = m - m.erode(z1[1], shape=z1[0]).dilate(z1[1], shape=z1[0])
    highlighted = thin.dilate(z2[1], shape=z2[0])
    ours = highlighted.evaluate(DELTA)
    # The steps.
    eroded = dexmorph.offset(mesh, [("erode", z1[1])], DELTA, shape=z1[0])
    opened = dexmorph.offset(eroded, [("dilate", z1[1])], DELTA, shape=z1[0])
    own = Frame.covering(mesh.bbox, "z", DELTA, DELTA)
    difference = mesh.dexelize_in(own) - opened.resample(own)
    steps = dexmorph.offset(difference, [("dilate", z2[1])], DELTA, shape=z2[0])
    same_grid(ours, steps.resample(ours.frame))
    # Thin features exist on rocker-arm at this tool, and are a small part of it.
    assert 0 < volume(difference) < 0.2 * volume(mesh.dexelize_in(own))


def test_figure_13_offset_of_a_difference_of_rotated_models_equals_the_steps(
    models: Path,
) -> None:
    r"""((R1 A) \ (R2 B)) + Z: the scene (matrices) is the steps, bit for bit."""
    va, fa = model(models, "organic", "fandisk.obj", 64.0)
    vb, fb = model(models, "organic", "cheburashka.obj", 40.0)
    ra = np.eye(4)
    ra[:3, :3] = rotation((0.0, 0.0, 25.0))
    rb = np.eye(4)
    rb[:3, :3] = rotation((35.0, 10.0, -20.0))
    rb[:3, 3] = (6.0, -4.0, 8.0)
    a, b = dexmorph.Mesh(va, fa), dexmorph.Mesh(vb, fb)
    node = (scene.mesh(a).transform(matrix=ra.tolist())
            - scene.mesh(b).transform(matrix=rb.tolist())).dilate(1.0, shape="rhombic-dodecahedron")
    ours = node.evaluate(DELTA)
    a2, b2 = dexmorph.Mesh(mapped(va, ra), fa), dexmorph.Mesh(mapped(vb, rb), fb)
    own = Frame.covering(a2.bbox, "z", DELTA, DELTA)
    difference = a2.dexelize_in(own) - b2.dexelize_in(own)
    steps = dexmorph.offset(difference, [("dilate", 1.0)], DELTA, shape="rhombic-dodecahedron")
    same_grid(ours, steps.resample(ours.frame))
    assert volume(difference) < volume(a2.dexelize_in(own))
