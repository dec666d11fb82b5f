"""Mesh export of a 64 mm model at 0.05 mm: time per phase and triangle counts.

`cow.obj` is scaled to 64 mm (largest extent) and exported by the `dexmorph` binary along z at
0.05 mm: without decimation to STL and 3MF, and decimated at two error bounds to STL. Every
run is a separate process (best of 3 by total time, one run when decimating; peak resident
memory from GNU time). The
exported files are checked with trimesh (watertight, winding consistent; the 3MF with
dexmorph's reader, closed and oriented). Prints one table
and writes bench-out/export.json.
"""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import dexmorph
import numpy as np
import trimesh

ROOT = Path(__file__).resolve().parents[1]
MODEL = ROOT.parent / "shared" / "models" / "organic" / "cow.obj"
BIN = ROOT / "target" / "release" / "dexmorph"
OUT = ROOT / "bench-out"
SIZE_MM = 64.0
DELTA = 0.05
RUNS = [("stl", None), ("3mf", None), ("stl", 0.01), ("stl", 0.025)]


def scaled_copy() -> Path:
    """Writes the model scaled to SIZE_MM as a binary STL."""
    mesh = trimesh.load(MODEL, force="mesh", process=False)
    mesh.apply_scale(SIZE_MM / float(np.max(mesh.extents)))
    path = OUT / "cow-64mm.stl"
    mesh.export(path)
    return path


def export(source: Path, ext: str, error: float | None) -> tuple[dict, Path]:
    """The best of the exports in child processes: the JSON report plus peak memory."""
    target = OUT / f"cow-64mm-export{'' if error is None else f'-{error}'}.{ext}"
    args = [str(BIN), "export", str(source), "-r", str(DELTA), "-o", str(target), "--json", "-q"]
    if error is not None:
        args += ["--decimate", str(error)]
    best = None
    for _ in range(3 if error is None else 1):
        out = subprocess.run(
            ["/usr/bin/time", "-f", "%M", *args], check=True, capture_output=True, text=True
        )
        report = json.loads(out.stdout)
        report["peak_kib"] = int(out.stderr.strip().splitlines()[-1])
        if best is None or report["seconds"]["total"] < best["seconds"]["total"]:
            best = report
    assert best is not None
    return best, target


def main() -> None:
    """Runs the exports, checks the files, prints the table and writes the JSON."""
    OUT.mkdir(exist_ok=True)
    source = scaled_copy()
    rows = []
    print(f"cow.obj at {SIZE_MM:g} mm, {DELTA} mm rays along z")
    print(f"{'output':<10}{'decimate':>9}{'triangles':>12}{'mesh s':>8}{'decim. s':>9}"
          f"{'write s':>8}{'total s':>8}{'peak MiB':>9}  watertight")
    for ext, error in RUNS:
        report, target = export(source, ext, error)
        if ext == "3mf":
            # trimesh's 3MF loader needs lxml and networkx; the package's own reader checks it.
            info = dexmorph.load_mesh(target).info()
            ok = bool(info["closed"] and info["oriented"])
        else:
            mesh = trimesh.load(target, force="mesh")
            ok = bool(mesh.is_watertight and mesh.is_winding_consistent)
        s = report["seconds"]
        triangles = (report["decimation"] or report["mesh"])["triangles"]
        row = {
            "format": ext,
            "decimate": error,
            "triangles": triangles,
            "full_triangles": report["mesh"]["triangles"],
            "rays": report["rays"],
            "fragments": report["fragments"],
            "seconds": s,
            "peak_kib": report["peak_kib"],
            "bytes": target.stat().st_size,
            "watertight_and_consistent": ok,
        }
        rows.append(row)
        print(f"{ext:<10}{error or '-':>9}{triangles:>12}{s['mesh']:>8.2f}"
              f"{s.get('decimate', 0.0):>9.2f}{s['write']:>8.2f}{s['total']:>8.2f}"
              f"{report['peak_kib'] / 1024:>9.0f}  {ok}")
    (OUT / "export.json").write_text(json.dumps(rows, indent=1))


if __name__ == "__main__":
    main()
