"""Implicit and voxel solids against the dense way of sampling them, side by side in one run.

1. A gyroid lattice: a gyroid of period 5 mm in a 50 mm cube, `dexmorph dexelize` of the
   scene at 0.05 mm along z on every core (its crossings found by interval arithmetic), and
   the sheet 0.6 mm thick of it (then `(G + B(0.3)) \\ (G - B(0.3))` on dexels; run once, as
   it takes minutes), against the dense evaluation of the same field at every sample of the same rays
   (`bench/dense_field.py`: numpy, 1000 x 1000 rays of 1000 samples, run on a slab of SLAB
   rows and scaled to the whole frame, since the whole takes minutes). The peer only finds the
   gyroid's sign changes, to half a spacing; dexmorph also makes the sheet. The issue's goal:
   at least 20 times faster, and under 2 s.
2. A CT label volume: a 512 x 512 x 512 NIfTI (uint8, uncompressed; three nested ellipsoids
   labelled 1, 2, 3, spacing 0.5 mm) to the grid of label 2, `dexmorph dexelize` with
   `--label 2` in the volume's own frame (rays through the voxel centres), against nibabel
   loading the same file and numpy finding the runs of label 2 along every column (the voxel
   way to the same intervals). The issue's goal: under 1 s.

Every contender runs REPS times, interleaved, each run a separate process; the median is
reported with every run in bench-out/tpms.json; peak memory is GNU time's maximum RSS.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
BIN = ROOT / "target" / "release" / "dexmorph"
OUT = ROOT / "bench-out"
WORK = OUT / "tpms"
REPS = 3
SLAB = 40
SIZE, PERIOD, DELTA, WALL = 50.0, 5.0, 0.05, 0.6
N_VOXELS = 512

RUNS_OF_LABEL = """
import sys, numpy as np, nibabel as nib
v = np.asanyarray(nib.load(sys.argv[1]).dataobj) == int(sys.argv[2])
edges = np.diff(v.astype(np.int8), axis=2, prepend=0, append=0)
print(int(np.count_nonzero(edges)))
"""


def timed(cmd: list[str]) -> dict:
    """One run in a child process: wall seconds, CPU seconds, peak memory, stdout."""
    out = subprocess.run(["/usr/bin/time", "-f", "%e %U %S %M", *cmd], check=True,
                         capture_output=True, text=True)
    wall, user, system, peak = out.stderr.strip().splitlines()[-1].split()
    return {"wall": float(wall), "cpu": float(user) + float(system),
            "peak_mib": int(peak) / 1024, "stdout": out.stdout}


def gyroid_scene() -> Path:
    """The sheet of the gyroid in the cube, as a scene file."""
    WORK.mkdir(parents=True, exist_ok=True)
    scene = WORK / "gyroid-sheet.json"
    leaf = {"gyroid": PERIOD, "box": [[0, 0, 0], [SIZE, SIZE, SIZE]]}
    scene.write_text(json.dumps({"sheet": leaf, "thickness": WALL}))
    scene.with_name("gyroid.json").write_text(json.dumps(leaf))
    return scene


def label_volume() -> Path:
    """The 512^3 label volume (three nested ellipsoids), written once."""
    import nibabel as nib

    path = WORK / f"labels-{N_VOXELS}.nii"
    if path.exists():
        return path
    WORK.mkdir(parents=True, exist_ok=True)
    c = (np.arange(N_VOXELS, dtype=np.float32) - N_VOXELS / 2) / (N_VOXELS / 2)
    r2 = (c[:, None, None] / 0.9) ** 2 + (c[None, :, None] / 0.7) ** 2 + \
        (c[None, None, :] / 0.8) ** 2
    labels = np.zeros(r2.shape, dtype=np.uint8)
    for k, radius in enumerate([1.0, 0.7, 0.4], start=1):
        labels[r2 <= radius * radius] = k
    affine = np.diag([0.5, 0.5, 0.5, 1.0])
    nib.save(nib.Nifti1Image(labels, affine), path)
    return path


def median(runs: list[dict], key: str) -> float:
    return float(np.median([r[key] for r in runs]))


def main() -> int:
    if not BIN.exists():
        print(f"build the release binary first: {BIN}", file=sys.stderr)
        return 2
    py = sys.executable
    scene, volume = gyroid_scene(), label_volume()
    ours = [str(BIN), "dexelize", str(scene), "-r", str(DELTA), "--json", "--quiet"]
    leaf = [str(BIN), "dexelize", str(scene.with_name("gyroid.json")), "-r", str(DELTA),
            "--json", "--quiet"]
    dense = [py, str(ROOT / "bench" / "dense_field.py"), "--size", str(SIZE), "--period",
             str(PERIOD), "--delta", str(DELTA), "--rows", str(SLAB)]
    voxels = [str(BIN), "dexelize", str(volume), "--label", "2", "-r", "0.5", "--json",
              "--quiet"]
    numpy_runs = [py, "-c", RUNS_OF_LABEL, str(volume), "2"]
    runs: dict[str, list[dict]] = {"gyroid": [], "dense_slab": [], "voxels": [], "numpy": []}
    runs["sheet"] = [timed(ours)]
    for _ in range(REPS):
        runs["gyroid"].append(timed(leaf))
        runs["dense_slab"].append(timed(dense))
        runs["voxels"].append(timed(voxels))
        runs["numpy"].append(timed(numpy_runs))
    rows = round(SIZE / DELTA)
    dense_whole = median(runs["dense_slab"], "wall") * rows / SLAB
    sheet = median(runs["sheet"], "wall")
    stats = json.loads(runs["sheet"][0]["stdout"])
    vstats = json.loads(runs["voxels"][0]["stdout"])
    summary = {
        "gyroid_sheet": {
            "gyroid_wall_s": median(runs["gyroid"], "wall"),
            "gyroid_cpu_s": median(runs["gyroid"], "cpu"),
            "gyroid_ratio": dense_whole / median(runs["gyroid"], "wall"),
            "dexmorph_wall_s": sheet, "dexmorph_cpu_s": median(runs["sheet"], "cpu"),
            "dexmorph_peak_mib": median(runs["sheet"], "peak_mib"),
            "dense_slab_rows": SLAB, "dense_slab_wall_s": median(runs["dense_slab"], "wall"),
            "dense_whole_wall_s_scaled": dense_whole, "ratio": dense_whole / sheet,
            "volume_mm3": stats.get("volume"), "intervals": stats.get("intervals"),
            "goal": ">= 20 x faster than dense, < 2 s",
        },
        "label_volume": {
            "voxels": N_VOXELS ** 3, "dexmorph_wall_s": median(runs["voxels"], "wall"),
            "dexmorph_peak_mib": median(runs["voxels"], "peak_mib"),
            "nibabel_numpy_wall_s": median(runs["numpy"], "wall"),
            "volume_mm3": vstats.get("volume"), "goal": "< 1 s",
        },
        "runs": {k: [{x: r[x] for x in ("wall", "cpu", "peak_mib")} for r in v]
                 for k, v in runs.items()},
    }
    OUT.mkdir(exist_ok=True)
    (OUT / "tpms.json").write_text(json.dumps(summary, indent=2))
    g, v = summary["gyroid_sheet"], summary["label_volume"]
    print(f"gyroid, dexmorph:                {g['gyroid_wall_s']:7.2f} s wall; ratio "
          f"{g['gyroid_ratio']:.1f}")
    print(f"gyroid sheet, dexmorph:          {g['dexmorph_wall_s']:7.2f} s wall, "
          f"{g['dexmorph_peak_mib']:.0f} MiB")
    print(f"dense numpy, {SLAB} rows:          {g['dense_slab_wall_s']:7.2f} s "
          f"-> {dense_whole:.1f} s for {rows} rows; ratio {g['ratio']:.1f}")
    print(f"512^3 labels, dexmorph:          {v['dexmorph_wall_s']:7.2f} s wall, "
          f"{v['dexmorph_peak_mib']:.0f} MiB")
    print(f"512^3 labels, nibabel + numpy:   {v['nibabel_numpy_wall_s']:7.2f} s wall")
    return 0


if __name__ == "__main__":
    sys.exit(main())
