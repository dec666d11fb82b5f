"""The default opening and closing against the exact ones, and against an earlier dexmorph.

Each shared organic model scaled to 64 mm (largest extent), opened and closed at 0.05 mm by
each zonotope family (best fit) of radius ``--radius`` with the default options (``--method
auto``, ``--oversample auto``), by this checkout's binary (or ``--after BIN``) and, with
``--before BIN``, by another build (an earlier commit) in the same run, alternating. The exact result is
manifold3d's: ``(M (-) Z) (+) Z`` for the opening, ``(M (+) Z) (-) Z`` for the closing, with Z
the hull of the zonotope's vertices, computed in a child process given ``--timeout`` seconds (a
case it does not finish has no exact result, and no symmetric difference); it is dexelized in
each result's own frame. Columns per
binary: wall seconds of the command (load to written ``.dex``), the symmetric difference with
the exact result (mm^3 and per mille of the exact volume), and how far each breaks
``open(M) <= M <= close(M)``: the volume of the opening outside M (the closing: of M outside
the closing), M dexelized in the same frame. Prints one table and writes
bench-out/open_close_vs_exact.json.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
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


def exact_in_child(vertices: np.ndarray, faces: np.ndarray, family: str, op: str,
                   radius: float, out: str) -> None:
    """manifold3d's exact opening or closing, written to `out` (npz) with its seconds."""
    z = getattr(dexmorph.Zonotope, family.replace("-", "_"))(radius)
    tool = manifold3d.Manifold.hull_points(z.vertices())
    m = manifold3d.Manifold(
        manifold3d.Mesh64(
            vert_properties=np.asarray(vertices, dtype=np.float64),
            tri_verts=np.asarray(faces, dtype=np.uint64),
        )
    )
    start = time.perf_counter()
    if op == "open":
        result = m.minkowski_difference(tool).minkowski_sum(tool)
    else:
        result = m.minkowski_sum(tool).minkowski_difference(tool)
    seconds = time.perf_counter() - start
    mesh = result.to_mesh64()
    np.savez(out, vertices=np.asarray(mesh.vert_properties)[:, :3],
             faces=np.asarray(mesh.tri_verts, dtype=np.int64), seconds=seconds)


def exact(mesh: trimesh.Trimesh, family: str, op: str, radius: float, timeout: float,
          tmp: Path) -> tuple[Any, float] | None:
    """manifold3d's exact result as a dexmorph Mesh and its seconds, computed in a child
    process; None when it took longer than `timeout` seconds (no result)."""
    out = tmp / f"exact-{family}-{op}.npz"
    out.unlink(missing_ok=True)
    child = multiprocessing.get_context("spawn").Process(
        target=exact_in_child,
        args=(np.asarray(mesh.vertices), np.asarray(mesh.faces), family, op, radius, str(out)),
    )
    child.start()
    child.join(timeout)
    if child.is_alive():
        child.kill()
        child.join()
        return None
    if child.exitcode != 0:
        raise RuntimeError(f"manifold3d failed on {family} {op} (exit {child.exitcode})")
    data = np.load(out)
    return dexmorph.Mesh(data["vertices"], data["faces"]), float(data["seconds"])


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
    """Adds to `case` the symmetric difference with the exact result (None without one) and
    the broken rule."""
    ours = dexmorph.load(dex)
    frame = ours.frame
    m = part.dexelize_in(frame)
    case["broken"] = volume(ours - m) if op == "open" else volume(m - ours)
    case["xor"] = case["exact_volume"] = None
    if exact_mesh is not None:
        theirs = exact_mesh.dexelize_in(frame)
        case["xor"] = volume((ours - theirs) | (theirs - ours))
        case["exact_volume"] = volume(theirs)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--models", nargs="*", default=list(ALL_MODELS))
    parser.add_argument("--families", nargs="*", default=list(FAMILIES))
    parser.add_argument("--ops", nargs="*", default=["open", "close"])
    parser.add_argument("--radius", type=float, default=1.0)
    parser.add_argument("--timeout", type=float, default=1200.0,
                        help="seconds manifold3d may take per exact result (then: no result)")
    parser.add_argument("--before", type=Path, help="another dexmorph binary, run alternately")
    parser.add_argument("--after", type=Path, default=BIN,
                        help="the binary to measure (default: this checkout's release build)")
    args = parser.parse_args()
    OUT.mkdir(exist_ok=True)
    binaries = {"after": args.after}
    if args.before:
        binaries = {"before": args.before, "after": args.after}
    results: list[Json] = []
    with tempfile.TemporaryDirectory() as tmp:
        for stem in args.models:
            path, mesh = scaled(stem)
            part = dexmorph.Mesh(mesh.vertices, mesh.faces)
            for family in args.families:
                for op in args.ops:
                    done = exact(mesh, family, op, args.radius, args.timeout, Path(tmp))
                    row: Json = {"model": stem, "family": family, "op": op,
                                 "manifold3d_seconds": done[1] if done else None}
                    for name, binary in binaries.items():
                        dex = Path(tmp) / f"{name}.dex"
                        case = run(binary, path, family, op, args.radius, dex)
                        compare(case, dex, done[0] if done else None, part, op)
                        row[name] = case
                    results.append(row)
                    print_row(row, list(binaries))
    meta = {"resolution": DELTA, "radius": args.radius, "threads": THREADS,
            "manifold3d": getattr(manifold3d, "__version__", "unknown")}
    (OUT / "open_close_vs_exact.json").write_text(json.dumps({"meta": meta, "cases": results},
                                                            indent=1))


def print_row(row: Json, names: list[str]) -> None:
    """One line of the table, flushed as soon as it is measured."""
    exact_s = row["manifold3d_seconds"]
    cells = [f"{row['model']:<12} {row['family']:<24} {row['op']:<5} manifold3d "
             + (f"{exact_s:7.1f} s" if exact_s is not None else "no result")]
    for name in names:
        c = row[name]
        if c["xor"] is None:
            xor = "xor: no exact result"
        else:
            permille = 1000 * c["xor"] / c["exact_volume"]
            xor = f"xor {c['xor']:8.3f} mm3 ({permille:5.2f}\u2030)"
        cells.append(f"{name}: {c['seconds']:7.2f} s  {xor}  broken {c['broken']:7.3f} mm3 "
                     f"k={c['oversample']}")
    print("  |  ".join(cells), flush=True)


if __name__ == "__main__":
    main()
