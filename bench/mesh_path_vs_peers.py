"""The mesh path of `dexmorph offset` against its dexel path and manifold3d, side by side.

The matrix of offset_vs_peers.py: each shared organic model scaled to 64 mm (largest extent),
at 0.05 mm, offset by the cube, truncated octahedron and truncated cuboctahedron with dilation
0.2 mm, erosion 0.1 mm and dilation 2.0 mm. dexmorph runs with ``--method auto`` (the mesh
path wherever it applies; the ``ran`` column says which ran: cow's folds send it to dexels)
and ``--method dexel`` on 2 threads (median of ``--reps`` runs by total seconds, load
included, with their range); manifold3d (the release pinned in bench/requirements.txt: 3.5.5,
16 times faster than 4.0.0 here) runs its exact ``minkowski_sum`` / ``minkowski_difference``
by the same zonotope as many times, each in a child process held to 2 CPUs with a timeout
(the Minkowski call only is timed; a timeout is no result, never a win), on ``--peer-models``.
No file of an earlier run is read: each exact result is written afresh.
Columns: seconds and fragments of each; the paper's mesh-based times (Table 2, GPU, 0.05 mm)
for comparison. Prints one table and writes bench-out/mesh_path_vs_peers.json.
"""

from __future__ import annotations

import argparse
import itertools
import json
import os
import resource
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

from offset_vs_peers import (
    BIN,
    DELTA,
    EXACT,
    OPS,
    OUT,
    SHAPES,
    THREADS,
    dexmorph_xor,
    fmt_s,
    key_of,
    peer_median,
    scaled_copy,
    versions,
)

#: The paper's Table 2, mesh-based, per shape in SHAPES order: (case, ms, fragments).
PAPER_MESH: dict[tuple[str, str], tuple[str, tuple[float, float, float], tuple[str, ...]]] = {
    ("dilate", "small"): ("Raptor dilation 0.2", (136.0, 203.0, 410.0), ("1.1M", "1.6M", "1.8M")),
    ("erode", "small"): ("Raptor erosion 0.1", (134.0, 231.0, 557.0), ("0.8M", "1.2M", "1.3M")),
    ("dilate", "large"): ("Dragon dilation 2.1", (114.0, 414.0, 715.0), ("10.5M", "33.5M", "41.0M")),
}

Json = dict[str, Any]


def paper_ms(op: str, radius: float, shape: str) -> float | None:
    """The paper's mesh-based time of the comparable case, ms."""
    entry = PAPER_MESH.get((op, "small" if radius < 1.0 else "large"))
    return entry[1][SHAPES.index(shape)] if entry else None


def run_dexmorph(path: Path, shape: str, op: str, radius: float, method: str) -> Json:
    """One offset in a child process on THREADS threads; its JSON, trimmed."""
    env = dict(os.environ, RAYON_NUM_THREADS=str(THREADS))
    cmd = [str(BIN), "offset", str(path), "-r", str(DELTA), "--shape", shape,
           f"--{op}", str(radius), "--method", method, "--json", "--quiet"]
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    out = subprocess.run(cmd, check=True, capture_output=True, env=env, text=True)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    stats = json.loads(out.stdout)
    return {
        "cpu_seconds": (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime),
        "fragments": stats["fragments"],
        "volume": stats["volume"],
        "seconds": stats["seconds"],
        "runs": stats["runs"],
        "memory_estimate": stats["memory_estimate"],
        "generators": stats["operations"][0]["generators"],
    }


def median_run(path: Path, shape: str, op: str, radius: float, method: str, reps: int) -> Json:
    """The median of `reps` runs by total seconds, with every run's total."""
    runs = sorted((run_dexmorph(path, shape, op, radius, method) for _ in range(reps)),
                  key=lambda r: r["seconds"]["total"])
    out = runs[len(runs) // 2]
    out["all_totals"] = [r["seconds"]["total"] for r in runs]
    return out


def main() -> None:
    """Runs the matrix, prints the table and writes the JSON."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--models", nargs="+", default=["cow", "fandisk", "homer"])
    parser.add_argument("--shapes", nargs="+", default=list(SHAPES))
    parser.add_argument("--peer-models", nargs="*", default=["cow", "fandisk"])
    parser.add_argument("--timeout", type=float, default=300.0, help="per manifold3d case, s")
    parser.add_argument("--reps", type=int, default=3)
    args = parser.parse_args()
    EXACT.mkdir(parents=True, exist_ok=True)
    report: Json = {"date": time.strftime("%Y-%m-%d %H:%M"), "delta_mm": DELTA,
                    "threads": THREADS, "reps": args.reps, "versions": versions(),
                    "paper_mesh": {v[0]: v[1] for v in PAPER_MESH.values()}, "cases": {}}
    cases: Json = report["cases"]
    for model in args.models:
        path = scaled_copy(model)
        for shape, (op, radius) in itertools.product(args.shapes, OPS):
            k = key_of(model, shape, op, radius)
            c: Json = {"model": model, "shape": shape, "op": op, "radius": radius}
            c["mesh"] = median_run(path, shape, op, radius, "auto", args.reps)
            c["dexel"] = median_run(path, shape, op, radius, "dexel", args.reps)
            if model in args.peer_models:
                exact = EXACT / (k.replace("/", "_") + ".npz")
                child = ["manifold", str(path), op, json.dumps(c["mesh"]["generators"]),
                         str(exact)]
                c["manifold3d"] = peer_median(child, args.reps, args.timeout, exact)
                if c["manifold3d"]["error"] is None:
                    for method, key in (("auto", "mesh"), ("dexel", "dexel")):
                        c[key]["xor_volume"] = dexmorph_xor(path, c, str(exact), method)
            cases[k] = c
            print(f"{k}: mesh {c['mesh']['seconds']['total']:.3f} s, "
                  f"dexel {c['dexel']['seconds']['total']:.3f} s", file=sys.stderr)
            (OUT / "mesh_path_vs_peers.json").write_text(json.dumps(report, indent=1))
    print_table(report)


def xor(run: Json, exact: Json) -> str:
    """The symmetric difference with manifold3d's exact result over its volume, in %."""
    if run.get("xor_volume") is None or not exact.get("volume"):
        return "-"
    return f"{100.0 * run['xor_volume'] / exact['volume']:.3f}"


def print_table(report: Json) -> None:
    """The side-by-side table and the goals per case."""
    head = (f"{'model':<9}{'shape':<24}{'op':<11}{'ran':>6}{'mesh s':>8}{'cpu':>7}{'surface':>8}"
            f"{'fragments':>10}{'xor':>7}{'dexel s':>8}{'fragments':>10}{'xor':>7}{'mf3d s':>9}"
            f"{'cpu':>8}{'x mesh':>8}"
            f"{'x dexel':>8}{'paper':>7}"
            f"{'>=100x':>7}{'<paper':>7}")
    print(head)
    print("-" * len(head))
    for c in report["cases"].values():
        mesh, dexel = c["mesh"], c["dexel"]
        ours, on_dexels = mesh["seconds"]["total"], dexel["seconds"]["total"]
        mf = c.get("manifold3d", {})
        mf_s = mf.get("seconds")
        paper = paper_ms(c["op"], c["radius"], c["shape"])
        goal100 = "-" if mf_s is None else ("yes" if mf_s >= 100 * ours else "NO")
        below = "-" if paper is None else ("yes" if 1000 * ours < paper else "NO")
        ran = mesh["runs"][0]["method"]
        if ran != "mesh":
            # auto declined the mesh path (the input is not exact on it): no mesh-path goals.
            goal100 = below = "n/a"
        print(f"{c['model']:<9}{c['shape']:<24}{c['op'] + ' ' + str(c['radius']):<11}"
              f"{ran:>6}{ours:>8.3f}{fmt_s(mesh.get('cpu_seconds')):>7}"
              f"{mesh['seconds'].get('surface', 0.0):>8.3f}{mesh['fragments']:>10}"
              f"{xor(mesh, mf):>7}{on_dexels:>8.3f}{dexel['fragments']:>10}"
              f"{xor(dexel, mf):>7}{fmt_s(mf_s, mf.get('error')):>9}"
              f"{fmt_s(mf.get('cpu_seconds')):>8}"
              f"{(f'{mf_s / ours:.0f}x' if mf_s else '-'):>8}"
              f"{(f'{mf_s / on_dexels:.0f}x' if mf_s else '-'):>8}"
              f"{(f'{paper:.0f}' if paper else '-'):>7}{goal100:>7}{below:>7}")
    print()
    print(f"seconds: total (load + surface + dexelization), {report['threads']} threads, median "
          f"of {report['reps']} runs for every contender; surface: building the mesh path's "
          "surface; manifold3d: the Minkowski call only, in a child held to "
          f"{report['threads']} CPUs (a timeout is no result); cpu: CPU seconds (user + "
          "system) of the same run, dexmorph's whole process, manifold3d's timed call.")
    print("versions: " + ", ".join(f"{k} {v}" for k, v in report["versions"].items()))
    print("xor: the symmetric difference with manifold3d's exact result, dexelized exactly in "
          "the same frame, over the exact volume, %.")
    print("paper: Table 2, mesh-based (GPU, 0.05 mm), the comparable case, ms:")
    for label, times in report["paper_mesh"].items():
        print(f"  {label:<24}" + " / ".join(f"{t:.0f}" for t in times) + " ms")


if __name__ == "__main__":
    main()
