"""Closed, outward-oriented triangle meshes built from formulas, for tests needing no files."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

Arrays = tuple[npt.NDArray[np.float64], npt.NDArray[np.int64]]


def tetrahedron() -> Arrays:
    """The corner tetrahedron (0,0,0), (1,0,0), (0,1,0), (0,0,1); volume 1/6."""
    vertices = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], dtype=np.float64)
    faces = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]], dtype=np.int64)
    return vertices, faces


def box(lo: tuple[float, float, float], hi: tuple[float, float, float]) -> Arrays:
    """The axis-aligned box [lo, hi] as 12 triangles."""
    corners = np.array(
        [[hi[k] if (c >> k) & 1 else lo[k] for k in range(3)] for c in range(8)],
        dtype=np.float64,
    )
    quads = [(0, 2, 3, 1), (4, 5, 7, 6), (0, 1, 5, 4), (2, 6, 7, 3), (0, 4, 6, 2), (1, 3, 7, 5)]
    faces = [tri for a, b, c, d in quads for tri in ((a, b, c), (a, c, d))]
    return corners, np.array(faces, dtype=np.int64)


def torus(major: float, minor: float, segments: int, sides: int) -> Arrays:
    """A torus around the z axis; `segments * sides * 2` triangles."""
    theta = 2 * np.pi * np.arange(segments) / segments
    phi = 2 * np.pi * np.arange(sides) / sides
    t, p = np.meshgrid(theta, phi, indexing="ij")
    ring = major + minor * np.cos(p)
    vertices = np.stack([ring * np.cos(t), ring * np.sin(t), minor * np.sin(p)], axis=-1).reshape(
        -1, 3
    )
    i, j = np.meshgrid(np.arange(segments), np.arange(sides), indexing="ij")
    a = i * sides + j
    b = ((i + 1) % segments) * sides + j
    c = ((i + 1) % segments) * sides + (j + 1) % sides
    d = i * sides + (j + 1) % sides
    faces = np.concatenate(
        [np.stack([a, b, c], -1).reshape(-1, 3), np.stack([a, c, d], -1).reshape(-1, 3)]
    )
    return vertices, faces.astype(np.int64)
