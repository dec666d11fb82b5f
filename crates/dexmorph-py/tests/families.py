"""The four zonotope families from their definitions, independently of dexmorph.

For the oracles: the tool handed to manifold3d is built here, not from dexmorph's report, and
the report is checked against it.
"""

from __future__ import annotations

import itertools

import numpy as np
import numpy.typing as npt

Floats = npt.NDArray[np.float64]

_AXES = np.eye(3)
_BODY = np.array([[1, 1, 1], [1, -1, 1], [-1, 1, 1], [-1, -1, 1]]) / np.sqrt(3)
_FACE = np.array([[1, 1, 0], [1, -1, 0], [1, 0, 1], [1, 0, -1], [0, 1, 1], [0, 1, -1]]) / np.sqrt(2)
UNIT = {
    "cube": _AXES,
    "rhombic-dodecahedron": _BODY,
    "truncated-octahedron": _FACE,
    "truncated-cuboctahedron": np.vstack([_AXES, _FACE]),
}


def vertices(generators: Floats) -> Floats:
    """Every point `sum s_i g_i` with signs `s_i = +-1`: the zonotope's vertices among them."""
    signs = np.array(list(itertools.product((-1.0, 1.0), repeat=len(generators))))
    return signs @ generators


def radii(generators: Floats) -> tuple[float, float]:
    """The largest vertex norm and the smallest facet distance of the zonotope.

    Its facets are normal to the cross products of generator pairs, at the support function
    `sum |g_i . n|`.
    """
    rv = float(np.linalg.norm(vertices(generators), axis=1).max())
    normals = np.array([np.cross(a, b) for a, b in itertools.combinations(generators, 2)])
    normals = normals[np.linalg.norm(normals, axis=1) > 1e-12]
    normals /= np.linalg.norm(normals, axis=1)[:, None]
    rf = float(np.abs(normals @ generators.T).sum(axis=1).min())
    return rv, rf


def best_fit(family: str, r: float) -> Floats:
    """The family's generators at the best fit of the ball of radius `r`.

    The ball lies halfway between the zonotope's inner and outer radii: the smallest Hausdorff
    distance.
    """
    unit = UNIT[family]
    rv, rf = radii(unit)
    return unit * (2 * r / (rv + rf))


def same_generators(a: Floats, b: Floats, tolerance: float = 1e-12) -> bool:
    """Whether two generator lists are the same zonotope's: equal up to order and sign."""
    if len(a) != len(b):
        return False
    left = [np.asarray(g, dtype=np.float64) for g in b]
    for g in np.asarray(a, dtype=np.float64):
        k = next((k for k, h in enumerate(left) if min(np.abs(g - h).max(),
                                                       np.abs(g + h).max()) <= tolerance), None)
        if k is None:
            return False
        left.pop(k)
    return True
