"""The four zonotope families from their definitions, independently of dexmorph; the ball checked.

For the oracles: the tool handed to manifold3d is built here, not from dexmorph's report, and
the report is checked against it. The ball's approximation is dexmorph's own work (its lengths
come from a linear program), so `tool` takes dexmorph's and checks it against the ball's
definition here: within its tolerance of the ball, by this module's own Hausdorff distance.
"""

from __future__ import annotations

import itertools

import numpy as np
import numpy.typing as npt

import dexmorph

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


#: The ball's tolerance when an offset names none: a tenth of the radius.
BALL_TOLERANCE = 0.1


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


def hausdorff_to_ball(generators: Floats, r: float) -> float:
    """The Hausdorff distance of the zonotope to the ball of radius `r` (both centred at 0).

    The zonotope's farthest point is a vertex; the ball's farthest point from the zonotope lies
    on the normal of its nearest facet.
    """
    rv, rf = radii(generators)
    return max(rv - r, r - rf)


def tool(name: str, r: float) -> Floats:
    """The generators of a tool at radius `r`: a family's best fit, or dexmorph's ball.

    The ball (the default tolerance, best fit) must lie within BALL_TOLERANCE r of the ball.
    """
    if name != "ball":
        return best_fit(name, r)
    generators = np.asarray(dexmorph.Zonotope.ball(r, BALL_TOLERANCE * r).generators,
                            dtype=np.float64)
    distance = hausdorff_to_ball(generators, r)
    assert distance <= BALL_TOLERANCE * r * (1 + 1e-9), f"the ball is {distance} off"
    return generators
