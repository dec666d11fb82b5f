"""Dexelization throughput against trimesh's embree ray casting of the same rays.

Each organic model is scaled to 64 mm (largest extent) and dexelized along z at 0.05 mm by
the `dexmorph` binary with 1 and 2 threads (best of 5); then trimesh (with embreex) casts the
same rays with all hits. Every run is a separate process, so its peak resident memory (GNU
time's maximum RSS, the whole process with the loaded mesh) is its own.
Prints one table and writes bench-out/dexelize.json.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import trimesh

ROOT = Path(__file__).resolve().parents[1]
MODELS = ROOT.parent / "shared" / "models" / "organic"
BIN = ROOT / "target" / "release" / "dexmorph"
OUT = ROOT / "bench-out"
SIZE_MM = 64.0
DELTA = 0.05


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
        ["/usr/bin/time", "-f", "%M", str(BIN), "dexelize", str(path), "-r", str(DELTA),
         "--json", "--quiet"],
        check=True, capture_output=True, env=env, text=True,
    )
    stats = json.loads(out.stdout)
    stats["peak_kib"] = int(out.stderr.strip().splitlines()[-1])
    return stats


EMBREE_CHILD = """
import json, sys, time
import numpy as np, trimesh
path, frame = sys.argv[1], json.loads(sys.argv[2])
mesh = trimesh.load(path, force="mesh")
o, u, w, v = (np.array(frame[k]) for k in ("origin", "u", "w", "direction"))
d, nu, nw = frame["delta"], frame["nu"], frame["nw"]
i, j = np.meshgrid(np.arange(nu) + 0.5, np.arange(nw) + 0.5, indexing="xy")
t0 = frame["domain"][0] - 1.0
origins = o + d * i.reshape(-1, 1) * u + d * j.reshape(-1, 1) * w + t0 * v
dirs = np.broadcast_to(v, origins.shape).copy()
start = time.perf_counter()
hits, ray_ids, _ = mesh.ray.intersects_location(origins, dirs, multiple_hits=True)
seconds = time.perf_counter() - start
print(json.dumps({"seconds": seconds, "hits": int(len(hits)),
                  "engine": type(mesh.ray).__module__}))
"""


def run_embree(path: Path, frame: dict) -> dict:
    """The same rays cast by trimesh (embree) in a child process, all hits."""
    out = subprocess.run(
        [sys.executable, "-c", EMBREE_CHILD, str(path), json.dumps(frame)],
        check=True, capture_output=True, text=True,
    )
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    OUT.mkdir(exist_ok=True)
    rows = []
    for name in ("rocker-arm.obj", "fandisk.obj"):
        path, _ = scaled_copy(name)
        runs = {t: min((run_dexmorph(path, t) for _ in range(5)),
                       key=lambda s: s["seconds"]["dexelize"]) for t in (1, 2)}
        embree = run_embree(path, runs[1]["frame"])
        frags = runs[1]["fragments"]
        row = {
            "model": name, "rays": runs[1]["rays"], "fragments": frags,
            "dexmorph_1t_s": runs[1]["seconds"]["dexelize"],
            "dexmorph_2t_s": runs[2]["seconds"]["dexelize"],
            "embree_s": embree["seconds"], "embree_hits": embree["hits"],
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
    print(f"embree engine: {rows[0]['embree_engine']}; at {time.strftime('%Y-%m-%d %H:%M')}")


if __name__ == "__main__":
    main()
