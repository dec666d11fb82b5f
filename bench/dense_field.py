"""The dense peer of bench/tpms_vs_dense.py: a field evaluated at every sample of every ray.

The voxel way of turning a field into intervals: the gyroid of period P evaluated with numpy
(float32) at every sample of the rays of a z frame at spacing DELTA over a cube of SIZE, row
of rays by row of rays, and each sign change along a ray taken as a crossing (the samples'
midpoint: half a spacing of error, where the dexel sampler finds each root to f32 precision).
`--rows N` evaluates the first N rows of rays only, so a long run can be timed on a slab and
scaled; it prints the rows, samples and crossings as JSON.

The evaluation is the field's expression at every point, as a user evaluating an arbitrary
field would write it: it does not use the gyroid's separability (sin x cos y tabulated per
axis), which is what makes the expression cheap for numpy but is not available for a general
expression.
"""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np


def gyroid_row(x: np.ndarray, y: float, z: np.ndarray, k: float) -> np.ndarray:
    """The gyroid at the samples (x, y, z) of one row of z rays, shape (len(x), len(z))."""
    xx, zz = np.meshgrid((k * x).astype(np.float32), (k * z).astype(np.float32), indexing="ij")
    yy = np.full_like(xx, k * y)
    return (np.sin(xx) * np.cos(yy) + np.sin(yy) * np.cos(zz) + np.sin(zz) * np.cos(xx))


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", type=float, default=50.0, help="the cube's side, mm")
    parser.add_argument("--period", type=float, default=5.0, help="the gyroid's period, mm")
    parser.add_argument("--delta", type=float, default=0.05, help="ray spacing, mm")
    parser.add_argument("--rows", type=int, default=0, help="rows of rays to run (0: all)")
    args = parser.parse_args()
    n = round(args.size / args.delta)
    centres = (np.arange(n) + 0.5) * args.delta
    k = 2.0 * np.pi / args.period
    rows = args.rows or n
    crossings = 0
    for j in range(rows):
        f = gyroid_row(centres, float(centres[j]), centres, k)
        inside = f <= 0.0
        crossings += int(np.count_nonzero(inside[:, 1:] != inside[:, :-1]))
    print(json.dumps({"rows": rows, "rays_per_row": n, "samples": rows * n * n,
                      "crossings": crossings}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
