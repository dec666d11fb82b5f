"""Winding-number dexelization against libigl's fast winding number at every sample.

The open defective models stanford-bunny.obj and ogre.obj are scaled to 64 mm (largest
extent), written as binary STL, and dexelized along z at 0.05 mm by the `dexmorph` binary with
`--inside winding` on 1 and 2 threads, and with `--inside strict --allow-unbalanced` (today's
crossing counts, the unbalanced rays dropped) on 2 threads for the winding rule's overhead.

The peer is what a user without dexmorph would run: libigl's `fast_winding_number` (the
Barnes-Hut approximation of Barill et al. 2018) at every sample of the same grid, the centre of
each depth cell of each ray (rays times depth cells), thresholded at 1/2. That gives a
classification of cell centres, not dexmorph's exact interval endpoints, and it is far too slow
to run on the whole grid: it is timed on a slab of SLAB_ROWS rows of rays spread evenly across
the grid (all their depth cells), and the queries' seconds scaled to the whole grid by the
ratio of rays (the output says so; the tree libigl builds for a call is counted once). libigl
runs in a child process held to 2 CPUs by its affinity mask. Every contender runs REPS times,
each run a separate process, and the median is reported, with every run in
bench-out/winding.json.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import trimesh

ROOT = Path(__file__).resolve().parents[1]
MODELS = Path(os.environ.get("DEXMORPH_MODELS") or ROOT.parent / "shared" / "models")
BIN = ROOT / "target" / "release" / "dexmorph"
OUT = ROOT / "bench-out"
SIZE_MM = 64.0
DELTA = 0.05
REPS = 3
THREADS = 2
#: Rows of rays (along u) in libigl's timed slab.
SLAB_ROWS = 3


def scaled_copy(name: str) -> Path:
    """Writes the defective model scaled to SIZE_MM (largest extent) as a binary STL."""
    loaded = trimesh.load(MODELS / "defective" / name, process=False, skip_materials=True)
    mesh = loaded.to_mesh() if isinstance(loaded, trimesh.Scene) else loaded
    mesh.apply_scale(SIZE_MM / float(np.max(mesh.extents)))
    path = OUT / (Path(name).stem + "-64mm.stl")
    mesh.export(path)
    return path


def run_dexmorph(path: Path, threads: int, *flags: str) -> dict:
    """One dexelization in a child process; its JSON stats plus peak memory and CPU time."""
    env = dict(os.environ, RAYON_NUM_THREADS=str(threads))
    out = subprocess.run(
        ["/usr/bin/time", "-f", "%M %U %S", str(BIN), "dexelize", str(path), "-r", str(DELTA),
         *flags, "--json", "--quiet"],
        check=False, capture_output=True, env=env, text=True,
    )
    if out.returncode != 0:
        sys.exit(f"dexmorph dexelize {path.name} {' '.join(flags)}: {out.stderr.strip()}")
    stats = json.loads(out.stdout)
    peak, user, system = out.stderr.strip().splitlines()[-1].split()
    stats["peak_kib"] = int(peak)
    stats["cpu_seconds"] = float(user) + float(system)
    return stats


def median(runs: list[dict], seconds: Callable[[dict], float]) -> dict:
    """The median run by `seconds`, with every run's seconds (sorted)."""
    ordered = sorted(runs, key=seconds)
    return {**ordered[len(ordered) // 2], "all_seconds": [seconds(r) for r in ordered]}


IGL_CHILD = """
import json, sys, time
import igl, numpy as np, trimesh
path, frame, rows = sys.argv[1], json.loads(sys.argv[2]), int(sys.argv[3])
mesh = trimesh.load(path, process=False)
V = np.ascontiguousarray(mesh.vertices, dtype=np.float64)
F = np.ascontiguousarray(mesh.faces, dtype=np.int64)
o, u, w, v = (np.array(frame[k]) for k in ("origin", "u", "w", "direction"))
d, nu, nw = frame["delta"], frame["nu"], frame["nw"]
lo, hi = frame["domain"]
cells = max(1, int(np.ceil((hi - lo) / d)))
js = ((np.arange(rows) + 0.5) * nw / rows).astype(int)
i, j, k = np.meshgrid(np.arange(nu) + 0.5, js + 0.5, np.arange(cells) + 0.5, indexing="ij")
q = (o + d * i.reshape(-1, 1) * u + d * j.reshape(-1, 1) * w
     + (lo + d * k.reshape(-1, 1)) * v)
# Each call builds libigl's tree again: its cost, from a call with one query, is paid once
# per grid, not once per slab.
start = time.perf_counter()
igl.fast_winding_number(V, F, q[:1])
build = time.perf_counter() - start
start, cpu = time.perf_counter(), time.process_time()
wn = igl.fast_winding_number(V, F, q)
seconds, cpu = time.perf_counter() - start, time.process_time() - cpu
print(json.dumps({"seconds": seconds, "build_seconds": min(build, seconds),
                  "cpu_seconds": cpu, "slab_rays": int(nu * rows),
                  "cells": cells, "queries": int(len(q)),
                  "inside": int(np.count_nonzero(wn >= 0.5))}))
"""


def run_igl(path: Path, frame: dict) -> dict:
    """libigl's fast winding number on the slab's samples, in a child held to 2 CPUs."""
    out = subprocess.run(
        [sys.executable, "-c", IGL_CHILD, str(path), json.dumps(frame), str(SLAB_ROWS)],
        check=False, capture_output=True, text=True,
        preexec_fn=lambda: os.sched_setaffinity(0, range(min(THREADS, os.cpu_count() or 2))),
    )
    if out.returncode != 0:
        sys.exit(out.stderr.strip().splitlines()[-1])
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    """Runs every contender on both models, prints the table, writes bench-out/winding.json."""
    OUT.mkdir(exist_ok=True)
    rows = []
    for name in ("stanford-bunny.obj", "ogre.obj"):
        path = scaled_copy(name)
        winding = {t: median([run_dexmorph(path, t, "--inside", "winding") for _ in range(REPS)],
                             lambda s: s["seconds"]["dexelize"]) for t in (1, THREADS)}
        strict = median([run_dexmorph(path, THREADS, "--inside", "strict", "--allow-unbalanced")
                         for _ in range(REPS)], lambda s: s["seconds"]["dexelize"])
        frame = winding[THREADS]["frame"]
        igl = median([run_igl(path, frame) for _ in range(REPS)], lambda s: s["seconds"])
        rays = winding[THREADS]["rays"]
        scale = rays / igl["slab_rays"]
        rows.append({
            "model": name, "rays": rays, "depth_cells": igl["cells"],
            "samples": rays * igl["cells"], "reps": REPS,
            "fragments": winding[THREADS]["fragments"],
            "volume_winding": winding[THREADS]["volume"], "volume_strict": strict["volume"],
            "unbalanced_rays_strict": strict["unbalanced_rays"],
            "winding_sampler": winding[THREADS].get("winding"),
            "dexmorph_winding_1t_s": winding[1]["seconds"]["dexelize"],
            "dexmorph_winding_2t_s": winding[THREADS]["seconds"]["dexelize"],
            "dexmorph_winding_1t_all_s": winding[1]["all_seconds"],
            "dexmorph_winding_2t_all_s": winding[THREADS]["all_seconds"],
            "dexmorph_winding_2t_peak_kib": winding[THREADS]["peak_kib"],
            "dexmorph_strict_2t_s": strict["seconds"]["dexelize"],
            "dexmorph_strict_2t_all_s": strict["all_seconds"],
            "igl_slab_rays": igl["slab_rays"], "igl_slab_queries": igl["queries"],
            "igl_slab_s": igl["seconds"], "igl_slab_all_s": igl["all_seconds"],
            "igl_slab_cpu_s": igl["cpu_seconds"],
            "igl_build_s": igl["build_seconds"],
            "igl_queries_per_s": igl["queries"] / (igl["seconds"] - igl["build_seconds"]),
            "igl_whole_grid_s": igl["build_seconds"]
            + (igl["seconds"] - igl["build_seconds"]) * scale,
            "igl_scale": scale,
        })
    print(f"{'model':<20}{'rays':>9}{'cells':>7}{'winding 1t':>12}{'winding 2t':>12}"
          f"{'strict 2t':>11}{'overhead':>10}{'libigl (scaled)':>17}{'x libigl':>10}"
          f"{'libigl q/s':>12}")
    for r in rows:
        print(f"{r['model']:<20}{r['rays']:>9}{r['depth_cells']:>7}"
              f"{r['dexmorph_winding_1t_s']:>11.3f}s{r['dexmorph_winding_2t_s']:>11.3f}s"
              f"{r['dexmorph_strict_2t_s']:>10.3f}s"
              f"{r['dexmorph_winding_2t_s'] / r['dexmorph_strict_2t_s']:>9.1f}x"
              f"{r['igl_whole_grid_s']:>16.0f}s"
              f"{r['igl_whole_grid_s'] / r['dexmorph_winding_2t_s']:>9.0f}x"
              f"{r['igl_queries_per_s']:>12.3g}")
    (OUT / "winding.json").write_text(json.dumps(rows, indent=2))
    print(f"medians of {REPS} runs each (dexmorph: its dexelization phase; overhead: winding "
          f"against strict --allow-unbalanced, both on {THREADS} threads)")
    for r in rows:
        print(f"libigl on {r['model']}: fast_winding_number timed on {r['igl_slab_rays']} of "
              f"{r['rays']} rays ({SLAB_ROWS} rows spread over the grid, "
              f"{r['igl_slab_queries']} queries, {r['igl_slab_s']:.2f} s of which "
              f"{r['igl_build_s']:.2f} s build its tree), the queries' seconds scaled by "
              f"{r['igl_scale']:.0f} to the whole grid ({r['samples']:.3g} samples: "
              f"~{math.ceil(r['igl_whole_grid_s'])} s), held to {THREADS} CPUs")
    print(f"every run in bench-out/winding.json; at {time.strftime('%Y-%m-%d %H:%M')}")


if __name__ == "__main__":
    main()
