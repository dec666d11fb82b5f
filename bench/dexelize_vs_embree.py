"""Dexelization throughput against trimesh's embree ray casting of the same rays.

Each organic model is scaled to 64 mm (largest extent) and dexelized along z at 0.05 mm by
the `dexmorph` binary with 1 and 2 threads; then trimesh casts the same rays with all hits
through embree (embreex; the run fails without it rather than time trimesh's numpy caster).
Said plainly: this times trimesh's multi-hit loop, which casts every ray again past each hit
from Python, around embree's single-hit kernel, not a multi-hit kernel of embree's own.
Every contender runs REPS times, each run a separate process (embree's held to 2 CPUs by its
affinity mask), and the median is reported with every run in the JSON; peak resident memory
is GNU time's maximum RSS of the whole process, CPU seconds its user + system time.
Prints one table and writes bench-out/dexelize.json.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import trimesh

ROOT = Path(__file__).resolve().parents[1]
MODELS = ROOT.parent / "shared" / "models" / "organic"
BIN = ROOT / "target" / "release" / "dexmorph"
OUT = ROOT / "bench-out"
SIZE_MM = 64.0
DELTA = 0.05
REPS = 5


def scaled_copy(name: str) -> tuple[Path, trimesh.Trimesh]:
    """Writes the model scaled to SIZE_MM as a binary STL and returns it."""
    mesh = trimesh.load(MODELS / name, force="mesh", process=False)
    mesh.apply_scale(SIZE_MM / float(np.max(mesh.extents)))
    path = OUT / (Path(name).stem + "-64mm.stl")
    mesh.export(path)
    return path, mesh


def run_dexmorph(path: Path, threads: int) -> dict:
    """One dexelization in a child process; returns its JSON stats plus peak memory."""
    env = dict(os.environ, RAYON_NUM_THREADS=str(threads))
    out = subprocess.run(
        ["/usr/bin/time", "-f", "%M %U %S", str(BIN), "dexelize", str(path), "-r", str(DELTA),
         "--json", "--quiet"],
        check=True, capture_output=True, env=env, text=True,
    )
    stats = json.loads(out.stdout)
    peak, user, system = out.stderr.strip().splitlines()[-1].split()
    stats["peak_kib"] = int(peak)
    stats["cpu_seconds"] = float(user) + float(system)
    return stats


def median(runs: list[dict], seconds: Callable[[dict], float]) -> dict:
    """The median run by `seconds`, with every run's seconds (sorted)."""
    ordered = sorted(runs, key=seconds)
    return {**ordered[len(ordered) // 2], "all_seconds": [seconds(r) for r in ordered]}


EMBREE_CHILD = """
import json, sys, time
import numpy as np, trimesh
path, frame = sys.argv[1], json.loads(sys.argv[2])
mesh = trimesh.load(path, force="mesh")
if type(mesh.ray).__module__ != "trimesh.ray.ray_pyembree":
    sys.exit(f"trimesh casts with {type(mesh.ray).__module__}, not embree: install embreex")
o, u, w, v = (np.array(frame[k]) for k in ("origin", "u", "w", "direction"))
d, nu, nw = frame["delta"], frame["nu"], frame["nw"]
i, j = np.meshgrid(np.arange(nu) + 0.5, np.arange(nw) + 0.5, indexing="xy")
t0 = frame["domain"][0] - 1.0
origins = o + d * i.reshape(-1, 1) * u + d * j.reshape(-1, 1) * w + t0 * v
dirs = np.broadcast_to(v, origins.shape).copy()
start, cpu = time.perf_counter(), time.process_time()
hits, ray_ids, _ = mesh.ray.intersects_location(origins, dirs, multiple_hits=True)
seconds, cpu = time.perf_counter() - start, time.process_time() - cpu
print(json.dumps({"seconds": seconds, "cpu_seconds": cpu, "hits": int(len(hits)),
                  "engine": type(mesh.ray).__module__}))
"""


def run_embree(path: Path, frame: dict) -> dict:
    """The same rays cast by trimesh (embree) in a child process held to 2 CPUs, all hits."""
    out = subprocess.run(
        [sys.executable, "-c", EMBREE_CHILD, str(path), json.dumps(frame)],
        check=False, capture_output=True, text=True,
        preexec_fn=lambda: os.sched_setaffinity(0, range(min(2, os.cpu_count() or 2))),
    )
    if out.returncode != 0:
        sys.exit(out.stderr.strip().splitlines()[-1])
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    OUT.mkdir(exist_ok=True)
    rows = []
    for name in ("rocker-arm.obj", "fandisk.obj"):
        path, _ = scaled_copy(name)
        runs = {t: median([run_dexmorph(path, t) for _ in range(REPS)],
                          lambda s: s["seconds"]["dexelize"]) for t in (1, 2)}
        embree = median([run_embree(path, runs[1]["frame"]) for _ in range(REPS)],
                        lambda s: s["seconds"])
        frags = runs[1]["fragments"]
        row = {
            "model": name, "rays": runs[1]["rays"], "fragments": frags, "reps": REPS,
            "dexmorph_1t_s": runs[1]["seconds"]["dexelize"],
            "dexmorph_2t_s": runs[2]["seconds"]["dexelize"],
            "dexmorph_1t_all_s": runs[1]["all_seconds"], "dexmorph_2t_all_s": runs[2]["all_seconds"],
            "dexmorph_2t_cpu_s": runs[2]["cpu_seconds"],
            "embree_s": embree["seconds"], "embree_all_s": embree["all_seconds"],
            "embree_cpu_s": embree["cpu_seconds"], "embree_hits": embree["hits"],
            "embree_engine": embree["engine"],
            "peak_kib_1t": runs[1]["peak_kib"], "peak_kib_2t": runs[2]["peak_kib"],
        }
        rows.append(row)
    print(f"{'model':<16}{'rays':>10}{'fragments':>11}{'1 thread':>16}{'2 threads':>16}"
          f"{'embree':>10}{'x embree (2t)':>15}{'B/fragment':>12}{'B/ray':>8}")
    for r in rows:
        f1 = r["fragments"] / r["dexmorph_1t_s"]
        f2 = r["fragments"] / r["dexmorph_2t_s"]
        peak = r["peak_kib_2t"] * 1024
        print(f"{r['model']:<16}{r['rays']:>10}{r['fragments']:>11}"
              f"{f1 / 1e6:>9.1f} Mfr/s{f2 / 1e6:>9.1f} Mfr/s{r['embree_s']:>9.2f}s"
              f"{r['embree_s'] / r['dexmorph_2t_s']:>14.0f}x"
              f"{peak / r['fragments']:>12.1f}{peak / r['rays']:>8.1f}")
    (OUT / "dexelize.json").write_text(json.dumps(rows, indent=2))
    print(f"medians of {REPS} runs each (dexmorph: its dexelization phase; embree: trimesh's "
          "multi-hit loop over embree, held to 2 CPUs); every run in bench-out/dexelize.json")
    print(f"embree engine: {rows[0]['embree_engine']}; at {time.strftime('%Y-%m-%d %H:%M')}")


if __name__ == "__main__":
    main()
