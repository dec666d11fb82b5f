"""Slicing throughput: layers per second of `dexmorph slice` on a 64 mm model.

The cow (organic/cow.obj) is scaled to 64 mm (largest extent) and sliced at 0.05 mm pixels
and 0.05 mm layers into a zip, as binary PNG, binary SVG and 2 x 2 anti-aliased PNG layers,
with 1 and 2 threads (best of 3, each run its own process). Layers per second count the
whole stack: computing the layers, encoding them and writing the archive. A run at 0.2 mm
layers (a quarter of the layers) shows the peak memory does not follow the layer count.
Prints one table and writes bench-out/slice.json.
"""

from __future__ import annotations

import json
import os
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np
import trimesh

ROOT = Path(__file__).resolve().parents[1]
MODEL = ROOT.parent / "shared" / "models" / "organic" / "cow.obj"
BIN = ROOT / "target" / "release" / "dexmorph"
OUT = ROOT / "bench-out"
SIZE_MM = 64.0
PIXEL = 0.05


def scaled_copy() -> Path:
    """Writes the cow scaled to SIZE_MM as a binary STL."""
    mesh = trimesh.load(MODEL, force="mesh", process=False)
    mesh.apply_scale(SIZE_MM / float(np.max(mesh.extents)))
    path = OUT / "cow-64mm.stl"
    mesh.export(path)
    return path


def run_slice(path: Path, extra: list[str], threads: int, layer: float) -> dict:
    """One `dexmorph slice` into a fresh zip; its JSON stats, archive size and peak memory."""
    env = dict(os.environ, RAYON_NUM_THREADS=str(threads))
    with tempfile.TemporaryDirectory(dir=OUT) as tmp:
        zip_path = Path(tmp) / "layers.zip"
        out = subprocess.run(
            ["/usr/bin/time", "-f", "%M", str(BIN), "slice", str(path), "--layer-height",
             str(layer), "--pixel", str(PIXEL), "-o", str(zip_path), "--json", "--quiet",
             *extra],
            check=True, capture_output=True, env=env, text=True,
        )
        stats = json.loads(out.stdout)
        stats["zip_bytes"] = zip_path.stat().st_size
    stats["peak_kib"] = int(out.stderr.strip().splitlines()[-1])
    return stats


def main() -> None:
    OUT.mkdir(exist_ok=True)
    path = scaled_copy()
    variants = {"png": [], "svg": ["--format", "svg"], "png aa2": ["--antialias", "2"]}
    rows = []
    for name, extra in variants.items():
        for threads in (1, 2):
            best = min((run_slice(path, extra, threads, PIXEL) for _ in range(3)),
                       key=lambda s: s["seconds"]["total"])
            s = best["seconds"]
            stack = s.get("slice", 0) + s.get("encode", 0) + s.get("write", 0)
            rows.append({
                "variant": name, "threads": threads, "layers": best["layers"],
                "image_size": best["image_size"], "slice_s": s.get("slice", 0),
                "encode_s": s.get("encode", 0), "write_s": s.get("write", 0),
                "dexelize_s": s["dexelize"], "total_s": s["total"],
                "layers_per_s": best["layers"] / stack, "zip_bytes": best["zip_bytes"],
                "peak_kib": best["peak_kib"],
            })
    few = run_slice(path, [], 2, 4 * PIXEL)
    print(f"{'variant':<9}{'thr':>4}{'layers':>7}{'image':>11}{'slice':>8}{'encode':>8}"
          f"{'write':>7}{'layers/s':>10}{'zip MB':>8}{'peak MB':>9}")
    for r in rows:
        w, h = r["image_size"]
        print(f"{r['variant']:<9}{r['threads']:>4}{r['layers']:>7}{f'{w}x{h}':>11}"
              f"{r['slice_s']:>7.2f}s{r['encode_s']:>7.2f}s{r['write_s']:>6.2f}s"
              f"{r['layers_per_s']:>10.0f}{r['zip_bytes'] / 1e6:>8.1f}"
              f"{r['peak_kib'] / 1024:>9.0f}")
    print(f"peak memory, png, 2 threads: {rows[1]['peak_kib'] / 1024:.0f} MB for "
          f"{rows[1]['layers']} layers, {few['peak_kib'] / 1024:.0f} MB for {few['layers']}")
    result = {"rows": rows, "quarter_layers": {"layers": few["layers"],
                                               "peak_kib": few["peak_kib"]}}
    (OUT / "slice.json").write_text(json.dumps(result, indent=2))
    print(f"at {time.strftime('%Y-%m-%d %H:%M')}, load {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()
