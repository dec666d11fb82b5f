"""The default opening and closing against the exact ones, and against an earlier dexmorph.

Each shared organic model scaled to 64 mm (largest extent), opened and closed at 0.05 mm by
each zonotope family (best fit) of radius ``--radius`` with the default options (``--method
auto``, ``--oversample auto``), by this checkout's binary and, with ``--before BIN``, by
another build (an earlier commit) in the same run, alternating. The exact result is
manifold3d's: ``(M (-) Z) (+) Z`` for the opening, ``(M (+) Z) (-) Z`` for the closing, with Z
the hull of the zonotope's vertices; it is dexelized in each result's own frame. Columns per
binary: wall seconds of the command (load to written ``.dex``), the symmetric difference with
the exact result (mm^3 and per mille of the exact volume), and how far each breaks
``open(M) <= M <= close(M)``: the volume of the opening outside M (the closing: of M outside
the closing), M dexelized in the same frame. Prints one table and writes
bench-out/open_close_vs_exact.json.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import tempfile
import time
from pathlib import Path
from typing import Any

import dexmorph
import manifold3d
import numpy as np
import trimesh
from offset_vs_peers import ALL_MODELS, BIN, DELTA, MODELS, OUT, SIZE_MM, THREADS

FAMILIES = ("cube", "rhombic-dodecahedron", "truncated-octahedron", "truncated-cuboctahedron")

Json = dict[str, Any]


def scaled(stem: str) -> tuple[Path, trimesh.Trimesh]:
    """The model scaled to SIZE_MM, written as a binary STL, and as a trimesh (with the
    OBJ's shared vertices, which manifold3d needs and an STL does not keep)."""
    path = OUT / f"{stem}-64mm.stl"
    mesh = trimesh.load(MODELS / f"{stem}.obj", force="mesh", process=False)
    mesh.apply_scale(SIZE_MM / float(np.max(mesh.extents)))
    mesh.export(path)
    return path, mesh


def exact(mesh: trimesh.Trimesh, family: str, op: str, radius: float) -> tuple[Any, float]:
    """manifold3d's exact opening or closing, as a dexmorph Mesh, and its seconds."""
    z = getattr(dexmorph.Zonotope, family.replace("-", "_"))(radius)
    tool = manifold3d.Manifold.hull_points(z.vertices())
    m = manifold3d.Manifold(
        manifold3d.Mesh64(
            vert_properties=np.asarray(mesh.vertices, dtype=np.float64),
            tri_verts=np.asarray(mesh.faces, dtype=np.uint64),
        )
    )
    start = time.perf_counter()
    if op == "open":
        result = m.minkowski_difference(tool).minkowski_sum(tool)
    else:
        result = m.minkowski_sum(tool).minkowski_difference(tool)
    seconds = time.perf_counter() - start
    out = result.to_mesh64()
    vertices = np.asarray(out.vert_properties)[:, :3]
    return dexmorph.Mesh(vertices, np.asarray(out.tri_verts, dtype=np.int64)), seconds


def run(binary: Path, path: Path, family: str, op: str, radius: float, dex: Path) -> Json:
    """One default offset by `binary`, written to `dex`: its wall seconds and JSON."""
    env = dict(os.environ, RAYON_NUM_THREADS=str(THREADS))
    cmd = [str(binary), "offset", str(path), "-r", str(DELTA), "--shape", family,
           f"--{op}", str(radius), "-o", str(dex), "--json", "--quiet"]
    start = time.perf_counter()
    done = subprocess.run(cmd, check=True, capture_output=True, env=env, text=True)
    seconds = time.perf_counter() - start
    report = json.loads(done.stdout)
    return {"seconds": seconds, "volume": report["volume"],
            "oversample": report.get("oversample"), "mesh_tool": report.get("mesh_tool"),
            "runs": [r["method"] for r in report.get("runs", [])]}


def volume(grid: Any) -> float:
    """The volume of a grid, mm^3."""
    return float(grid.stats()["volume"])


def compare(case: Json, dex: Path, exact_mesh: Any, part: Any, op: str) -> None:
    """Adds to `case` the symmetric difference with the exact result and the broken rule."""
    ours = dexmorph.load(dex)
    frame = ours.frame
    theirs = exact_mesh.dexelize_in(frame)
    m = part.dexelize_in(frame)
    case["xor"] = volume((ours - theirs) | (theirs - ours))
    case["exact_volume"] = volume(theirs)
    case["broken"] = volume(ours - m) if op == "open" else volume(m - ours)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--models", nargs="*", default=list(ALL_MODELS))
    parser.add_argument("--families", nargs="*", default=list(FAMILIES))
    parser.add_argument("--ops", nargs="*", default=["open", "close"])
    parser.add_argument("--radius", type=float, default=1.0)
    parser.add_argument("--before", type=Path, help="another dexmorph binary, run alternately")
    args = parser.parse_args()
    OUT.mkdir(exist_ok=True)
    binaries = {"after": BIN}
    if args.before:
        binaries = {"before": args.before, "after": BIN}
    results: list[Json] = []
    with tempfile.TemporaryDirectory() as tmp:
        for stem in args.models:
            path, mesh = scaled(stem)
            part = dexmorph.Mesh(mesh.vertices, mesh.faces)
            for family in args.families:
                for op in args.ops:
                    exact_mesh, exact_s = exact(mesh, family, op, args.radius)
                    row: Json = {"model": stem, "family": family, "op": op,
                                 "manifold3d_seconds": exact_s}
                    for name, binary in binaries.items():
                        dex = Path(tmp) / f"{name}.dex"
                        case = run(binary, path, family, op, args.radius, dex)
                        compare(case, dex, exact_mesh, part, op)
                        row[name] = case
                    results.append(row)
                    print_row(row, list(binaries))
    meta = {"resolution": DELTA, "radius": args.radius, "threads": THREADS,
            "manifold3d": getattr(manifold3d, "__version__", "unknown")}
    (OUT / "open_close_vs_exact.json").write_text(json.dumps({"meta": meta, "cases": results},
                                                            indent=1))


def print_row(row: Json, names: list[str]) -> None:
    """One line of the table, flushed as soon as it is measured."""
    cells = [f"{row['model']:<12} {row['family']:<24} {row['op']:<5}"]
    for name in names:
        c = row[name]
        permille = 1000 * c["xor"] / c["exact_volume"]
        cells.append(f"{name}: {c['seconds']:7.2f} s  xor {c['xor']:8.3f} mm3 "
                     f"({permille:5.2f}\u2030)  broken {c['broken']:7.3f} mm3 "
                     f"k={c['oversample']}")
    print("  |  ".join(cells), flush=True)


if __name__ == "__main__":
    main()
