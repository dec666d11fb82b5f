"""The regression manifest: fixed commands, and hashes of what they write.

Runs a fixed list of `dexmorph` commands (dexelizations along an axis and an oblique direction,
offsets on the mesh path and on dexels, by the families, the ball and an oblique tool, from a
mesh and from a `.dex` grid, mesh exports, slice stacks and pictures, and a default dexelization
of every closed, oriented shared model, `CLOSED_MODELS`) on the shared test models and compares
a SHA-256 of each output's content with `manifest.json` beside this script:

- `.dex` grids: the frame, the depth domain, the CSR offsets and the depths (the metadata,
  which names the tool's version and the source path, is left out);
- STL exports: the triangles (the 80-byte header is left out);
- slice folders: every layer file by name (an SVG without its title, which names the source),
  and the manifest without its `source` and `tool`;
- pictures: the PNG bytes.

`--update` rewrites the manifest instead. A change that alters results updates the manifest in
the same commit and says why in its message; a reshape leaves it unchanged.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import dexmorph
import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
MANIFEST = HERE / "manifest.json"
MODELS = Path(os.environ.get("DEXMORPH_MODELS") or ROOT.parent / "shared" / "models")

SERVO = "cad/servo.stl"
CHEBURASHKA = "organic/cheburashka.obj"
FANDISK = "organic/fandisk.obj"
TORUS = "cad/torus.STL"

#: name -> arguments; `{m:PATH}` is a shared model, `{o:NAME}` an output of an earlier command
#: (or of this one), in the run's folder.
COMMANDS: dict[str, list[str]] = {
    "dexelize-z": ["dexelize", "{m:" + CHEBURASHKA + "}", "-r", "0.005", "-o", "{o:chz.dex}"],
    "dexelize-oblique": ["dexelize", "{m:" + FANDISK + "}", "-r", "0.03", "--direction",
                         "1,2,3", "-o", "{o:fan-oblique.dex}"],
    "dexelize-3mf": ["dexelize", "{m:cad/pyramids.3mf}", "-r", "0.5", "-o", "{o:pyr.dex}"],
    "offset-mesh-dilate": ["offset", "{m:" + SERVO + "}", "-r", "0.2", "--shape",
                           "truncated-octahedron", "--dilate", "1", "-o", "{o:servo-to.dex}"],
    "offset-mesh-erode": ["offset", "{m:" + FANDISK + "}", "-r", "0.03", "--shape", "cube",
                          "--erode", "0.1", "-o", "{o:fan-cube-erode.dex}"],
    "offset-dexel-dilate": ["offset", "{m:" + SERVO + "}", "-r", "0.2", "--shape",
                            "truncated-octahedron", "--dilate", "1", "--method", "dexel",
                            "-o", "{o:servo-to-dexel.dex}"],
    "offset-open-ball": ["offset", "{m:" + CHEBURASHKA + "}", "-r", "0.01", "--shape", "ball",
                         "--open", "0.03", "-o", "{o:ch-ball-open.dex}"],
    "offset-close-tc": ["offset", "{m:" + TORUS + "}", "-r", "0.05", "--shape",
                        "truncated-cuboctahedron", "--close", "0.2", "-o",
                        "{o:torus-tc-close.dex}"],
    "offset-rd-from-grid": ["offset", "{o:chz.dex}", "-r", "0.005", "--shape",
                            "rhombic-dodecahedron", "--dilate", "0.02", "--erode", "0.01",
                            "-o", "{o:ch-rd.dex}"],
    "offset-oblique-tool": ["offset", "{m:" + SERVO + "}", "-r", "0.3", "--shape",
                            "g:0.3,0.9,0;0.9,-0.2,0.4", "--dilate", "1", "-o",
                            "{o:servo-oblique.dex}"],
    "export-stl": ["export", "{o:servo-to.dex}", "-o", "{o:servo-to.stl}"],
    "export-decimated": ["export", "{o:ch-ball-open.dex}", "--decimate", "0.005", "-o",
                         "{o:ch-ball-open.stl}"],
    "slice-binary": ["slice", "{m:" + SERVO + "}", "--pixel", "0.2", "--layer-height", "0.5",
                     "-o", "{o:servo-slices/}"],
    "slice-antialiased": ["slice", "{o:servo-to.dex}", "--layer-height", "1", "--antialias",
                          "4", "-o", "{o:servo-to-slices/}"],
    "slice-svg": ["slice", "{o:torus-tc-close.dex}", "--layer-height", "0.1", "--format", "svg",
                  "-o", "{o:torus-svg/}"],
    "render-mesh": ["render", "{m:" + SERVO + "}", "--size", "256", "-o", "{o:servo.png}"],
    "render-grid": ["render", "{o:torus-tc-close.dex}", "--size", "256", "-o",
                    "{o:torus.png}"],
}

#: Every closed, consistently oriented shared model (watertight in the models' README, and the
#: three defective ones that are closed and oriented once welded), dexelized with the default
#: options at about 1/64 of its largest extent: a broken mesh's repair must leave these
#: bit-identical.
CLOSED_MODELS: dict[str, str] = {
    "organic/cheburashka.obj": "0.014",
    "organic/cow.obj": "0.16",
    "organic/fandisk.obj": "0.08",
    "organic/homer.obj": "0.013",
    "organic/rocker-arm.obj": "0.016",
    "cad/1002_tray_bottom.STL": "5.5",
    "cad/20mm-xyz-cube.stl": "0.3",
    "cad/7_8ths_cube.stl": "0.6",
    "cad/Rose_Leaves.stl": "1.5",
    "cad/angle_block.STL": "0.02",
    "cad/box.STL": "0.11",
    "cad/cylinder.stl": "0.12",
    "cad/featuretype.STL": "0.08",
    "cad/idler_riser.STL": "0.045",
    "cad/octagonal_pocket.stl": "0.0035",
    "cad/origin_inside.STL": "0.016",
    "cad/plate_holes.STL": "4.8",
    "cad/pyramids.3mf": "5.4",
    "cad/round.stl": "0.95",
    "cad/servo.stl": "0.8",
    "cad/torus.STL": "0.047",
    "cad/unit_cube.STL": "0.016",
    "cad/unit_sphere.STL": "0.03",
    "defective/P_XPM_0331_01.3mf": "1.6",
    "defective/busted.STL": "0.18",
    "defective/spot.obj": "0.027",
}
for _model, _resolution in CLOSED_MODELS.items():
    _stem = Path(_model).stem
    COMMANDS[f"dexelize-closed-{_stem}"] = ["dexelize", "{m:" + _model + "}", "-r", _resolution,
                                           "-o", "{o:closed-" + _stem + ".dex}"]


def expand(arg: str, out: Path) -> str:
    """One argument with its model or output placeholder filled in."""
    if arg.startswith("{m:"):
        return str(MODELS / arg[3:-1])
    if arg.startswith("{o:"):
        return f"{out}/{arg[3:-1]}"
    return arg


def outputs(args: list[str], out: Path) -> list[Path]:
    """The files or folders the command writes: its `-o` argument."""
    return [out / args[k + 1][3:-1].rstrip("/") for k, a in enumerate(args) if a == "-o"]


def digest(path: Path) -> str:
    """The SHA-256 of an output's content (see the module documentation)."""
    h = hashlib.sha256()
    if path.is_dir():
        for f in sorted(p for p in path.rglob("*") if p.is_file()):
            h.update(f.relative_to(path).as_posix().encode())
            if f.name == "manifest.json":
                manifest = json.loads(f.read_text())
                for volatile in ("source", "tool"):
                    manifest.pop(volatile, None)
                h.update(json.dumps(manifest, sort_keys=True).encode())
            elif f.suffix == ".svg":
                # The title names the source path.
                lines = f.read_text().splitlines()
                h.update("\n".join(x for x in lines if not x.startswith("<title>")).encode())
            else:
                h.update(f.read_bytes())
    elif path.suffix == ".dex":
        g = dexmorph.load(path)
        f = g.frame
        frame = [*f.direction, *f.u, *f.w, *f.origin, f.delta, f.nu, f.nw, *g.domain]
        h.update(np.asarray(frame, dtype=np.float64).tobytes())
        h.update(np.ascontiguousarray(g.offsets).tobytes())
        h.update(np.ascontiguousarray(g.depths).tobytes())
    elif path.suffix == ".stl":
        h.update(path.read_bytes()[80:])
    else:
        h.update(path.read_bytes())
    return h.hexdigest()


def run_all(binary: Path, out: Path) -> dict[str, str]:
    """Runs every command into `out`; the hash of each output, by command and file name."""
    env = dict(os.environ, RAYON_NUM_THREADS="2")
    hashes: dict[str, str] = {}
    for name, args in COMMANDS.items():
        cmd = [str(binary), "--quiet", *(expand(a, out) for a in args)]
        done = subprocess.run(cmd, check=False, capture_output=True, text=True, env=env)
        if done.returncode != 0:
            sys.exit(f"check-hashes: {name} failed ({done.returncode}): {done.stderr.strip()}")
        for path in outputs(args, out):
            hashes[f"{name}: {path.name}"] = digest(path)
    return hashes


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--update", action="store_true", help="rewrite the manifest")
    parser.add_argument("--bin", type=Path, default=ROOT / "target" / "release" / "dexmorph",
                        help="the dexmorph binary to run (default: the release build)")
    args = parser.parse_args()
    if not MODELS.is_dir():
        sys.exit(f"check-hashes: no test models at {MODELS} (set DEXMORPH_MODELS)")
    with tempfile.TemporaryDirectory() as tmp:
        hashes = run_all(args.bin, Path(tmp))
    if args.update:
        MANIFEST.write_text(json.dumps(hashes, indent=1, sort_keys=True) + "\n")
        print(f"check-hashes: wrote {len(hashes)} hashes to {MANIFEST.relative_to(ROOT)}")
        return
    want = json.loads(MANIFEST.read_text())
    changed = sorted(k for k in set(want) | set(hashes) if want.get(k) != hashes.get(k))
    for k in changed:
        print(f"check-hashes: {k}: {want.get(k, 'absent')} in the manifest, now "
              f"{hashes.get(k, 'absent')}")
    if changed:
        sys.exit(f"check-hashes: {len(changed)} of {len(want)} outputs changed (if on purpose: "
                 "make update-hashes, and say why in the commit)")
    print(f"check-hashes: {len(hashes)} outputs as in the manifest")


if __name__ == "__main__":
    main()
