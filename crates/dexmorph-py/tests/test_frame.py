"""Frames: construction, geometry, equality and errors."""

from __future__ import annotations

import re
from typing import Any

import numpy as np
import pytest

from dexmorph import DexmorphError, Frame


def test_covering_axis_frame() -> None:
    """An axis frame covering a box: lattice-anchored origin, size, and ray points."""
    frame = Frame.covering([[0.12, -0.3, 1.0], [0.93, 0.41, 2.0]], "z", 0.1)
    assert frame.direction == (0.0, 0.0, 1.0)
    assert frame.u == (1.0, 0.0, 0.0)
    assert frame.w == (0.0, 1.0, 0.0)
    assert (frame.nu, frame.nw, frame.rays) == (9, 8, 72)
    assert frame.delta == 0.1
    np.testing.assert_allclose(frame.origin, (0.1, -0.3, 1.0), atol=1e-12)
    np.testing.assert_allclose(frame.point(3, 5, 0.25), (0.45, 0.25, 1.25), atol=1e-12)
    x, y, t = frame.to_local(frame.point(3, 5, 0.25))
    assert (x, y, t) == pytest.approx((3.0, 5.0, 0.25), abs=1e-9)


def test_covering_with_margin_and_axes() -> None:
    """The margin widens the frame; x and y frames use the cyclic axis bases."""
    bbox = np.array([[0.12, -0.3, 1.0], [0.93, 0.41, 2.0]])
    frame = Frame.covering(bbox, "x", 0.1, margin=0.05)
    assert frame.direction == (1.0, 0.0, 0.0)
    assert (frame.u, frame.w) == ((0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
    np.testing.assert_allclose(frame.origin[1:], (-0.4, 0.9), atol=1e-12)
    assert Frame.covering(bbox, "y", 0.1).u == (0.0, 0.0, 1.0)


def test_oblique_frame_is_orthonormal() -> None:
    """An oblique frame has a right-handed orthonormal basis and covers its box."""
    frame = Frame.covering([[0, 0, 0], [1, 1, 1]], (1.0, 2.0, -2.0), 0.05)
    v, u, w = (np.array(a) for a in (frame.direction, frame.u, frame.w))
    np.testing.assert_allclose(v, np.array([1, 2, -2]) / 3, atol=1e-15)
    np.testing.assert_allclose(np.cross(u, w), v, atol=1e-12)
    np.testing.assert_allclose([u @ u, w @ w, u @ w, u @ v], [1, 1, 0, 0], atol=1e-12)
    # Every corner of the box projects into the frame's cells, at a non-negative depth.
    for corner in np.array(np.meshgrid([0, 1], [0, 1], [0, 1])).reshape(3, -1).T:
        x, y, t = frame.to_local(corner)
        assert -0.5 <= x <= frame.nu - 0.5
        assert -0.5 <= y <= frame.nw - 0.5
        assert t >= 0


def test_constructor_and_equality() -> None:
    """Frames from all their parts normalize the direction and compare by value."""
    a = Frame((0, 0, 2), (1, 0, 0), (0, 1, 0), (1, 2, 3), 0.5, 4, 3)
    assert a.direction == (0.0, 0.0, 1.0)
    assert a.origin == (1.0, 2.0, 3.0)
    assert a.point(0, 0, 0) == (1.25, 2.25, 3.0)
    b = Frame([0, 0, 1], [1, 0, 0], [0, 1, 0], [1, 2, 3], 0.5, 4, 3)
    c = Frame([0, 0, 1], [1, 0, 0], [0, 1, 0], [1, 2, 3], 0.5, 4, 2)
    assert a == b
    assert a != c
    assert a != "frame"
    assert repr(a) == (
        "Frame(direction=(0.0, 0.0, 1.0), u=(1.0, 0.0, 0.0), w=(0.0, 1.0, 0.0), "
        "origin=(1.0, 2.0, 3.0), delta=0.5, nu=4, nw=3)"
    )


def test_frame_is_immutable() -> None:
    """Frame properties cannot be assigned."""
    frame = Frame.covering([[0, 0, 0], [1, 1, 1]], "z", 0.5)
    with pytest.raises(AttributeError):
        frame.delta = 1.0  # type: ignore[misc]


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (((0, 0, 1), (1, 0, 0), (0, 0, 1), (0, 0, 0), 1.0, 1, 1), "frame basis"),
        (((0, 0, 1), (0, 1, 0), (1, 0, 0), (0, 0, 0), 1.0, 1, 1), "frame basis"),
        (((0, 0, 0), (1, 0, 0), (0, 1, 0), (0, 0, 0), 1.0, 1, 1), "direction"),
        (((0, 0, 1), (1, 0, 0), (0, 1, 0), (0, 0, 0), -1.0, 1, 1), "ray spacing -1"),
        (((0, 0, 1), (1, 0, 0), (0, 1, 0), (0, 0, 0), 1.0, 0, 1), "frame size 0 x 1"),
        (((0, 0, 1), (1, 0, 0), (0, 1, 0), (0, np.nan, 0), 1.0, 1, 1), "must be finite"),
    ],
)
def test_constructor_errors(args: tuple[Any, ...], message: str) -> None:
    """The core's frame checks reach Python with its messages."""
    with pytest.raises(DexmorphError, match=rf"^invalid parameter: .*{re.escape(message)}"):
        Frame(*args)


def test_covering_errors() -> None:
    """Bad boxes and spacings given to covering raise DexmorphError."""
    with pytest.raises(DexmorphError, match=r"^resource limit: "):
        Frame.covering([[0, 0, 0], [1, 1, 1]], "z", 1e-6)
    with pytest.raises(DexmorphError, match="bbox must have 2 corners"):
        Frame.covering([[0, 0, 0]], "z", 0.1)
    with pytest.raises(DexmorphError, match="bbox corner must have 3 coordinates, got 2"):
        Frame.covering([[0, 0], [1, 1]], "z", 0.1)
    with pytest.raises(DexmorphError, match="bounding box is empty"):
        Frame.covering([[1, 1, 1], [0, 0, 0]], "z", 0.1)
    """The core's frame checks reach Python with its messages."""
