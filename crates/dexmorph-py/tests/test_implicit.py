"""Implicit solids: expressions, primitives and TPMS against closed forms.

The ball's volume, a TPMS filling half of whole cells (the gyroid is odd, Schwarz P and D
change sign under a shift by half a period), the levels ``l`` and ``-l`` of the gyroid
splitting the box between them, a gyroid sheet as its area times its thickness, the Steiner
formula of a ball dilated by a cube; the same solids through the scene builder and its
documents; errors naming the column of an expression and the node of a scene.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import dexmorph
from dexmorph import scene

#: The area of the gyroid surface in one cell of period a is 3.0915 a^2 (Schoen's value; its
#: level-set approximation is within 0.1% of it).
GYROID_AREA = 3.0915


def volume(grid: dexmorph.DexelGrid) -> float:
    """The volume of a grid's intervals."""
    return float(grid.stats()["volume"])


def test_an_expression_and_the_primitive_sphere_have_the_volume_of_the_ball() -> None:
    """Exact along each ray; across the rays, the disc sampled at the ray centres (1%)."""
    ball = 4.0 / 3.0 * math.pi * 8.0
    by_text = dexmorph.Implicit("x^2 + y^2 + z^2 - 4", [[-2, -2, -2], [2, 2, 2]])
    assert by_text.bbox == [[-2.0, -2.0, -2.0], [2.0, 2.0, 2.0]]
    for solid in (by_text, dexmorph.sphere(2.0)):
        v = volume(solid.dexelize(0.05))
        assert abs(v - ball) < 0.01 * ball, v
    moved = dexmorph.sphere(2.0, center=(1.0, 2.0, 3.0))
    assert np.allclose(moved.bbox, [[-1, 0, 1], [3, 4, 5]])
    # The box clips the expression: the ball of radius 2 within the upper half space.
    half = dexmorph.Implicit("x^2 + y^2 + z^2 - 4", [[-2, -2, 0], [2, 2, 2]])
    v = volume(half.dexelize(0.05, direction="x"))
    assert abs(v - ball / 2) < 0.01 * ball / 2, v


def test_the_primitives_have_their_closed_form_volumes() -> None:
    """Box, rounded box, cylinder, cone and torus against their formulas."""
    r, h = 1.0, 3.0
    cases = [
        (dexmorph.box((0, 0, 0), (2, 3, 1)), 6.0),
        # A box 2 x 2 x 2 rounded by 0.5: the core, the slabs, the quarter cylinders, the ball.
        (
            dexmorph.rounded_box((0, 0, 0), (2, 2, 2), 0.5),
            1.0 + 6 * 0.5 * 1.0 + 3 * math.pi * 0.25 * 1.0 + 4.0 / 3.0 * math.pi * 0.125,
        ),
        (dexmorph.cylinder(r, (0, 0, 0), (0, 0, h)), math.pi * r * r * h),
        (dexmorph.cone(r, (0, 0, 0), (0, 0, h)), math.pi * r * r * h / 3),
        (dexmorph.torus(2.0, 0.5), 2 * math.pi**2 * 2.0 * 0.25),
    ]
    for solid, expected in cases:
        v = volume(solid.dexelize(0.04))
        assert abs(v - expected) < 0.015 * expected, (solid, v, expected)
    tilted = dexmorph.cylinder(r, (0, 0, 0), (2, 2, 1))
    v = volume(tilted.dexelize(0.04))
    assert abs(v - math.pi * 3.0) < 0.02 * math.pi * 3.0, v


def test_a_tpms_fills_half_of_whole_cells_and_levels_split_the_box() -> None:
    """Gyroid, Schwarz P and D at level 0 fill half; levels l and -l of the gyroid, all."""
    box = [[0, 0, 0], [4, 4, 4]]
    for make in (dexmorph.gyroid, dexmorph.schwarz_p, dexmorph.schwarz_d):
        solid = make(2.0, box)
        assert solid.bbox == [[0.0, 0.0, 0.0], [4.0, 4.0, 4.0]]
        v = volume(solid.dexelize(0.1))
        assert abs(v - 32.0) < 0.01 * 32.0, (make.__name__, v)
    # The gyroid is odd: {f <= l} and {f <= -l} are each other's complement, inverted.
    up = volume(dexmorph.gyroid(2.0, box, level=0.4).dexelize(0.1))
    down = volume(dexmorph.gyroid(2.0, box, level=-0.4).dexelize(0.1))
    assert abs(up - down) > 4.0, (up, down)
    assert abs(up + down - 64.0) < 0.01 * 64.0, (up, down)
    # A turned lattice stays within its box.
    turned = dexmorph.lidinoid(2.0, box, rotate=(0, 0, 30))
    grid = turned.dexelize(0.1)
    lo, hi = grid.stats()["bbox"]
    assert min(lo) >= -0.1, lo
    assert max(hi) <= 4.1, hi
    assert 0.0 < volume(grid) < 64.0


def test_a_gyroid_sheet_is_its_area_times_its_thickness() -> None:
    """The gyroid's mean curvature is zero: the wall's volume is area x t to second order."""
    cell = scene.box((0, 0, 0), (2, 2, 2))
    lattice = scene.gyroid(2.0, [[-0.5, -0.5, -0.5], [2.5, 2.5, 2.5]])
    wall = scene.intersection(lattice.sheet(0.3), cell)
    v = volume(wall.evaluate(0.05))
    expected = GYROID_AREA * 4.0 * 0.3
    # The zonotope fitted outside the ball makes the wall a little thicker, never thinner.
    assert 0.95 * expected < v < 1.2 * expected, (v, expected)


def test_offset_and_slice_take_implicit_solids() -> None:
    """A ball dilated by a cube (Steiner's formula), and the layers of the ball."""
    ball = dexmorph.sphere(1.0)
    grid = dexmorph.offset(
        ball, [("dilate", 0.5)], resolution=0.05, shape="g:1,0,0;0,1,0;0,0,1"
    )
    # The cube of side s = 1 dilated by the ball of radius 1.
    s, r = 1.0, 1.0
    steiner = s**3 + 6 * s * s * r + 3 * math.pi * s * r * r + 4.0 / 3.0 * math.pi * r**3
    assert abs(volume(grid) - steiner) < 0.02 * steiner, volume(grid)
    layers = dexmorph.slice(ball, 0.1, pixel=0.05)
    lit = sum(int(np.count_nonzero(image)) for _, image in layers)
    v = lit * 0.05 * 0.05 * 0.1
    assert abs(v - 4.0 / 3.0 * math.pi) < 0.03 * 4.0 / 3.0 * math.pi, v


def test_the_scene_builder_writes_and_reads_the_implicit_kinds() -> None:
    """Every kind's document, its round trip, its repr, and one grid from either side."""
    nodes = {
        "implicit": scene.implicit("x^2 + y^2 - 1", [[-1, -1, 0], [1, 1, 2]]),
        "sphere": scene.sphere(1.5, center=(0, 0, 3)),
        "box": scene.box((0, 0, 0), (1, 2, 3)),
        "rounded-box": scene.rounded_box((0, 0, 0), (2, 2, 2), 0.25),
        "cylinder": scene.cylinder(0.5, (0, 0, 0), (0, 0, 2)),
        "cone": scene.cone(0.5, (0, 0, 0), (0, 0, 2)),
        "torus": scene.torus(2.0, 0.5, axis=(1, 0, 0)),
        "gyroid": scene.gyroid(2.0, [[0, 0, 0], [4, 4, 4]], rotate=(0, 0, 45), level=0.1),
        "schwarz-p": scene.schwarz_p(2.0, [[0, 0, 0], [4, 4, 4]]),
        "schwarz-d": scene.schwarz_d(2.0, [[0, 0, 0], [4, 4, 4]]),
        "lidinoid": scene.lidinoid(2.0, [[0, 0, 0], [4, 4, 4]]),
    }
    for kind, node in nodes.items():
        document = node.to_dict()
        assert next(iter(document)) == kind, document
        assert scene.from_dict(json.loads(json.dumps(document))) == node
        assert eval(repr(node), {"scene": scene}) == node
    assert nodes["gyroid"].to_dict() == {
        "gyroid": 2.0,
        "box": [[0.0, 0.0, 0.0], [4.0, 4.0, 4.0]],
        "rotate": [0.0, 0.0, 45.0],
        "level": 0.1,
    }
    assert nodes["sphere"].to_dict() == {"sphere": 1.5, "center": [0.0, 0.0, 3.0]}
    # The scene's leaf and the extension's solid sample to the same grid, bit for bit.
    node = nodes["implicit"]
    direct = dexmorph.Implicit("x^2 + y^2 - 1", [[-1, -1, 0], [1, 1, 2]])
    assert node.evaluate(0.1) == direct.dexelize(0.1)
    assert node.bbox() == direct.bbox


def test_errors_name_the_column_and_the_node() -> None:
    """A parse error names its column; a missing box fails in the builder and the parser."""
    with pytest.raises(dexmorph.InvalidParameterError, match="column"):
        dexmorph.Implicit("x^2 + * y", [[0, 0, 0], [1, 1, 1]])
    with pytest.raises(dexmorph.DexmorphError, match=r"^/union/0/implicit: .*column"):
        scene.union(scene.implicit("x^2 + * y", [[0, 0, 0], [1, 1, 1]])).evaluate(0.1)
    with pytest.raises(ValueError, match=r"^/implicit: box is required: an implicit needs a box"):
        scene.from_dict({"implicit": "x^2 - 1"})
    with pytest.raises(ValueError, match=r"^/gyroid: box is required: a gyroid needs a box"):
        scene.from_dict({"gyroid": 2})
    with pytest.raises(dexmorph.DexmorphError, match=r"^/implicit: box is required"):
        dexmorph._dexmorph.Scene('{"implicit": "x^2 - 1"}', ".")
    with pytest.raises(ValueError, match=r"period 0\.0 must be positive"):
        scene.gyroid(0, [[0, 0, 0], [1, 1, 1]])
    with pytest.raises(ValueError, match="box needs min < max"):
        scene.implicit("x", [[0, 0, 0], [0, 1, 1]])
    with pytest.raises(dexmorph.InvalidParameterError, match="unknown TPMS 'gyroids'"):
        dexmorph.Implicit.tpms("gyroids", 1.0, [[0, 0, 0], [1, 1, 1]])
