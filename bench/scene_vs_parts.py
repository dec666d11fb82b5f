"""What a scene costs against its parts, side by side in one run.

1. A CSG of 10 shared meshes: five organic models and five CAD parts, each scaled to 64 mm
   (largest extent) and placed on a 5 x 2 build plate at a 60 mm pitch (neighbours overlap a
   little), each written as its own STL. `dexmorph dexelize plate.json` (their union) is timed
   against `dexmorph dexelize part.stl` for each of the ten, at 0.05 mm along z: the scene's
   wall and CPU seconds against the sum of the parts' (the parts' runs include ten process
   starts and ten STL reads, as the scene's run includes ten reads). The issue's goal: the
   scene at most 1.2 times the sum.
2. A scene of 10,001 nodes: the union of 10,000 transforms of one 0.5 mm box, a 100 x 100
   grid at a 1 mm pitch, dexelized at 0.05 mm: its time and peak memory.

Every contender runs REPS times, interleaved, each run a separate process; the median is
reported with every run in the JSON; peak resident memory is GNU time's maximum RSS, CPU
seconds its user + system time. Prints one table and writes bench-out/scene.json.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import trimesh

ROOT = Path(__file__).resolve().parents[1]
MODELS = ROOT.parent / "shared" / "models"
BIN = ROOT / "target" / "release" / "dexmorph"
OUT = ROOT / "bench-out"
WORK = OUT / "scene"
SIZE_MM = 64.0
PITCH_MM = 60.0
DELTA = 0.05
REPS = 5
PARTS = [
    ("organic", "cheburashka.obj"), ("organic", "cow.obj"), ("organic", "fandisk.obj"),
    ("organic", "homer.obj"), ("organic", "rocker-arm.obj"),
    ("cad", "servo.stl"), ("cad", "20mm-xyz-cube.stl"), ("cad", "Rose_Leaves.stl"),
    ("cad", "idler_riser.STL"), ("cad", "torus.STL"),
]


def plate() -> tuple[Path, list[Path]]:
    """Writes the ten placed parts and their union's scene; returns the scene and the parts."""
    WORK.mkdir(parents=True, exist_ok=True)
    parts = []
    for k, (folder, name) in enumerate(PARTS):
        mesh = trimesh.load(MODELS / folder / name, force="mesh", process=False)
        mesh.apply_translation(-mesh.bounds.mean(axis=0))
        mesh.apply_scale(SIZE_MM / float(np.max(mesh.extents)))
        mesh.apply_translation([(k % 5) * PITCH_MM, (k // 5) * PITCH_MM, 0.0])
        path = WORK / f"part{k}.stl"
        mesh.export(path)
        parts.append(path)
    scene = WORK / "plate.json"
    scene.write_text(json.dumps({"union": [{"mesh": p.name} for p in parts]}))
    return scene, parts


def boxes() -> Path:
    """Writes the 10,000-box scene (one box file, 10,000 translations of it)."""
    WORK.mkdir(parents=True, exist_ok=True)
    trimesh.creation.box(extents=[0.5, 0.5, 0.5]).export(WORK / "box.stl")
    nodes = [{"transform": {"mesh": "box.stl"}, "translate": [float(i), float(j), 0.0]}
             for i in range(100) for j in range(100)]
    scene = WORK / "boxes.json"
    scene.write_text(json.dumps({"union": nodes}))
    return scene


def run(path: Path) -> dict:
    """One dexelization in a child process: its wall and CPU seconds and peak memory."""
    out = subprocess.run(
        ["/usr/bin/time", "-f", "%e %U %S %M", str(BIN), "dexelize", str(path), "-r",
         str(DELTA), "--json", "--quiet"],
        check=True, capture_output=True, text=True,
    )
    wall, user, system, peak = out.stderr.strip().splitlines()[-1].split()
    stats = json.loads(out.stdout)
    return {"wall": float(wall), "cpu": float(user) + float(system), "peak_kib": int(peak),
            "fragments": stats.get("fragments"), "volume": stats.get("volume")}


def main() -> int:
    if not BIN.exists():
        print(f"build the release binary first: {BIN}", file=sys.stderr)
        return 2
    scene, parts = plate()
    many = boxes()
    runs: dict[str, list[dict]] = {"scene": [], "parts": [], "boxes": []}
    for _ in range(REPS):
        runs["scene"].append(run(scene))
        each = [run(p) for p in parts]
        runs["parts"].append({
            "wall": sum(r["wall"] for r in each), "cpu": sum(r["cpu"] for r in each),
            "peak_kib": max(r["peak_kib"] for r in each),
            "fragments": sum(r["fragments"] or 0 for r in each),
        })
        runs["boxes"].append(run(many))

    def med(name: str, key: str) -> float:
        return float(np.median([r[key] for r in runs[name]]))

    ratio_wall = med("scene", "wall") / med("parts", "wall")
    ratio_cpu = med("scene", "cpu") / med("parts", "cpu")
    summary = {
        "delta_mm": DELTA,
        "scene_of_10_meshes": {
            "scene_wall_s": med("scene", "wall"), "parts_wall_s": med("parts", "wall"),
            "scene_cpu_s": med("scene", "cpu"), "parts_cpu_s": med("parts", "cpu"),
            "ratio_wall": ratio_wall, "ratio_cpu": ratio_cpu,
            "scene_peak_mib": med("scene", "peak_kib") / 1024,
            "largest_part_peak_mib": med("parts", "peak_kib") / 1024,
            "goal": "scene <= 1.2 x the sum of the parts",
        },
        "scene_of_10001_nodes": {
            "wall_s": med("boxes", "wall"), "cpu_s": med("boxes", "cpu"),
            "peak_mib": med("boxes", "peak_kib") / 1024,
            "volume_mm3": runs["boxes"][0]["volume"],
        },
        "runs": runs,
    }
    OUT.mkdir(exist_ok=True)
    (OUT / "scene.json").write_text(json.dumps(summary, indent=2))
    s = summary["scene_of_10_meshes"]
    b = summary["scene_of_10001_nodes"]
    print(f"{'':34} {'wall s':>8} {'CPU s':>8} {'peak MiB':>9}")
    print(f"{'union of 10 meshes (scene)':34} {s['scene_wall_s']:8.2f} {s['scene_cpu_s']:8.2f} "
          f"{s['scene_peak_mib']:9.0f}")
    print(f"{'the 10 meshes one by one (sum)':34} {s['parts_wall_s']:8.2f} "
          f"{s['parts_cpu_s']:8.2f} {s['largest_part_peak_mib']:9.0f}")
    print(f"{'ratio scene / parts':34} {ratio_wall:8.2f} {ratio_cpu:8.2f}")
    print(f"{'10,000 boxes, 10,001 nodes':34} {b['wall_s']:8.2f} {b['cpu_s']:8.2f} "
          f"{b['peak_mib']:9.0f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
