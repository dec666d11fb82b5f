"""Zonotope offsets by `dexmorph offset` side by side with manifold3d, meshlib and voxels.

The issue's benchmark: each shared organic model scaled to 64 mm (largest extent), at
0.05 mm, offset by the cube, truncated octahedron and truncated cuboctahedron with dilation
0.2 mm, erosion 0.1 mm and dilation 2.0 mm. dexmorph runs the chained segment method on dexels
(``--method dexel``; ``--method auto``, the default of ``dexmorph offset``, has its own
benchmark in mesh_path_vs_peers.py) on 2 threads (RAYON_NUM_THREADS=2, median of 3 runs by
total seconds, load and dexelization included). The peers run on a subset of the matrix
(``--peer-models`` x ``--peer-shapes``, all three operations) as many times each (medians
reported, with every run's seconds), each run in a child process held to 2 CPUs by its
affinity mask (oneTBB sizes its pool by it; OMP_NUM_THREADS for BLAS) with a timeout, which
is no result, never a win. Their versions are pinned in bench/requirements.txt (manifold3d
3.5.5: its 4.0.0 Minkowski sum is 16 times slower) and printed with the table:

* manifold3d: ``minkowski_sum`` / ``minkowski_difference`` of the model by the convex hull of
  the vertices of dexmorph's zonotope (all sign combinations of its generators). Exact; its
  result is the reference of the accuracy columns. Timed: the Minkowski call only.
* meshlib: ``offsetMesh`` by +-r with a 0.05 mm voxel size, i.e. offsetting by the *ball*
  (not the zonotope). Timed: the ``offsetMesh`` call only. Its accuracy column is the volume
  of its mesh over dexmorph's volume for ``--shape ball`` at the same radius (ball rows).
* voxels: the mesh is voxelized at the same 0.05 mm by ray parity along z (numpy; not timed),
  then dilated or eroded by each generator as a digital line (a segment of 2n+1 lattice steps,
  n = the generator's cell count rounded) by shifted ORs / ANDs of a bit-packed array with
  logarithmic doubling; a short calibration against ``scipy.ndimage`` line footprints picks the
  faster engine. Timed: the morphology only; the voxelization time is reported apart.

Accuracy: the volume of the symmetric difference with manifold3d's exact result, which is
dexelized exactly on the rays of each representation (dexmorph's output frame; the voxel
columns, a voxel being the cube around its centre), over the exact volume. Unlike the signed
volume error, it cannot cancel. Every peer time excludes loading and setup, which favours the
peers. Prints one table and
writes bench-out/offset_vs_peers.json (every measurement).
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

import numpy as np
import trimesh

ROOT = Path(__file__).resolve().parents[1]
MODELS = ROOT.parent / "shared" / "models" / "organic"
BIN = ROOT / "target" / "release" / "dexmorph"
OUT = ROOT / "bench-out"
EXACT = OUT / "exact"
SIZE_MM = 64.0
DELTA = 0.05
THREADS = 2
REPS = 3
ALL_MODELS = ("cheburashka", "cow", "fandisk", "homer", "rocker-arm")
SHAPES = ("cube", "truncated-octahedron", "truncated-cuboctahedron")
OPS: tuple[tuple[str, float], ...] = (("dilate", 0.2), ("erode", 0.1), ("dilate", 2.0))

# The paper's Table 2 (GPU, 0.05 mm, 64 mm-class models), ms, per shape in SHAPES order.
PAPER_GPU_MS: dict[tuple[str, str, float], tuple[str, tuple[float, float, float]]] = {
    ("dilate", "small", 0.2): ("Raptor dilation 0.2", (622.0, 1328.0, 1992.0)),
    ("erode", "small", 0.1): ("Raptor erosion 0.1", (540.0, 1262.0, 1890.0)),
    ("dilate", "large", 2.0): ("Dragon dilation 2.1", (995.0, 1261.0, 2900.0)),
    ("erode", "large", 1.5): ("Dragon erosion 1.5", (884.0, 1527.0, 1993.0)),
}
PAPER_MESH_MS = ("Raptor dilation 0.2 (mesh-based)", (136.0, 203.0, 410.0))

Json = dict[str, Any]


def gpu_ms(op: str, radius: float, shape: str) -> tuple[str, float] | None:
    """The paper's GPU time of the comparable model and operation, if any."""
    if shape not in SHAPES:
        return None
    size = "small" if radius < 1.0 else "large"
    for (p_op, p_size, _), (label, times) in PAPER_GPU_MS.items():
        if p_op == op and p_size == size:
            return label, times[SHAPES.index(shape)]
    return None


# ----------------------------------------------------------------------------------------
# Models and dexmorph
# ----------------------------------------------------------------------------------------


def scaled_copy(stem: str) -> Path:
    """Writes the model scaled to SIZE_MM (largest extent) as a binary STL."""
    path = OUT / f"{stem}-64mm.stl"
    mesh = trimesh.load(MODELS / f"{stem}.obj", force="mesh", process=False)
    mesh.apply_scale(SIZE_MM / float(np.max(mesh.extents)))
    mesh.export(path)
    return path


#: The method every dexmorph run of this benchmark uses (`--method`).
METHOD = "dexel"


def run_dexmorph(path: Path, shape: str, op: str, radius: float) -> Json:
    """One offset in a child process on THREADS threads; its JSON, trimmed."""
    env = dict(os.environ, RAYON_NUM_THREADS=str(THREADS))
    cmd = [str(BIN), "offset", str(path), "-r", str(DELTA), "--shape", shape,
           f"--{op}", str(radius), "--method", METHOD, "--json", "--quiet"]
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    out = subprocess.run(cmd, check=True, capture_output=True, env=env, text=True)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    stats = json.loads(out.stdout)
    return {
        "cpu_seconds": (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime),
        "fragments": stats["fragments"],
        "volume": stats["volume"],
        "resamplings": stats["resamplings"],
        "methods": [c["method"] for c in stats["chain"]],
        "seconds": stats["seconds"],
        "generators": stats["operations"][0]["generators"],
        "hausdorff_to_ball": stats["operations"][0]["hausdorff_to_ball"],
    }


def dexmorph_xor(path: Path, case: Json, exact: str, method: str = METHOD) -> float:
    """The symmetric difference of dexmorph's result (recomputed through the Python package,
    the same core) and the exact result dexelized in its output frame, mm^3."""
    import dexmorph

    mesh = trimesh.load(path, force="mesh")
    ours = dexmorph.offset(dexmorph.Mesh(mesh.vertices, mesh.faces),
                           [(case["op"], case["radius"])], resolution=DELTA, shape=case["shape"],
                           method=method)
    return xor_volume(ours, exact_grid(exact, ours.frame))


def median_dexmorph(path: Path, shape: str, op: str, radius: float, reps: int) -> Json:
    """The median of `reps` runs by total seconds; every total kept (sorted)."""
    runs = sorted((run_dexmorph(path, shape, op, radius) for _ in range(reps)),
                  key=lambda r: r["seconds"]["total"])
    median = runs[len(runs) // 2]
    median["all_totals"] = [r["seconds"]["total"] for r in runs]
    return median


# ----------------------------------------------------------------------------------------
# Child processes (peers); each prints JSON lines on stdout
# ----------------------------------------------------------------------------------------


def zonotope_vertices(generators: list[list[float]]) -> np.ndarray:
    """All sign combinations sum(+-g_k) of the generators."""
    g = np.asarray(generators, dtype=np.float64)
    signs = np.array(list(itertools.product((-1.0, 1.0), repeat=len(g))))
    return signs @ g


def child_manifold(path: str, op: str, generators: list[list[float]], save_to: str) -> None:
    """manifold3d's exact Minkowski sum / difference by the zonotope's convex hull; the result
    mesh is saved to `save_to` (.npz) for the accuracy columns."""
    from manifold3d import Manifold, Mesh

    mesh = trimesh.load(path, force="mesh")
    model = Manifold(Mesh(vert_properties=np.asarray(mesh.vertices, dtype=np.float32),
                          tri_verts=np.asarray(mesh.faces, dtype=np.uint32)))
    tool = Manifold.hull_points(zonotope_vertices(generators).astype(np.float32))
    start, cpu = time.perf_counter(), time.process_time()
    result = model.minkowski_sum(tool) if op == "dilate" else model.minkowski_difference(tool)
    seconds, cpu = time.perf_counter() - start, time.process_time() - cpu
    out = result.to_mesh64()
    np.savez(save_to, vertices=np.asarray(out.vert_properties, dtype=np.float64)[:, :3],
             faces=np.asarray(out.tri_verts, dtype=np.int64))
    print(json.dumps({"seconds": seconds, "cpu_seconds": cpu, "volume": result.volume(),
                      "status": str(result.status()), "triangles": result.num_tri(),
                      "input_status": str(model.status())}), flush=True)


def child_meshlib(path: str, op: str, radius: float) -> None:
    """meshlib's voxel offset (OpenVDB) by +-radius: the ball."""
    from meshlib import mrmeshpy as mr

    mesh = mr.loadMesh(path)
    params = mr.OffsetParameters()
    params.voxelSize = DELTA
    offset = radius if op == "dilate" else -radius
    start, cpu = time.perf_counter(), time.process_time()
    result = mr.offsetMesh(mr.MeshPart(mesh), offset, params)
    seconds, cpu = time.perf_counter() - start, time.process_time() - cpu
    print(json.dumps({"seconds": seconds, "cpu_seconds": cpu, "volume": result.volume(),
                      "triangles": result.topology.numValidFaces(),
                      "sign_detection": str(params.signDetectionMode)}), flush=True)


class BitGrid:
    """A solid voxel grid, bit-packed along z into uint64 words: shape (nx, ny, nwords)."""

    def __init__(self, bits: np.ndarray, nz: int) -> None:
        """Wraps packed words; `nz` is the number of meaningful z cells."""
        self.bits = bits
        self.nz = nz

    def count(self) -> int:
        """Number of solid voxels."""
        return int(np.bitwise_count(self.bits).sum(dtype=np.int64))


def voxelize(path: str, pad: float) -> tuple[BitGrid, np.ndarray]:
    """Ray-parity voxelization along z at DELTA (voxel centres), padded by `pad` mm.

    Triangles are rasterized on the xy lattice of voxel centres with numpy; each crossing
    toggles the parity of every centre above it. Returns the grid and its origin (the centre
    of voxel 0).
    """
    mesh = trimesh.load(path, force="mesh")
    tris = np.asarray(mesh.triangles, dtype=np.float64)
    lo = mesh.bounds[0] - pad
    dims = np.ceil((mesh.bounds[1] + pad - lo) / DELTA).astype(np.int64) + 1
    nx, ny, nz = (int(v) for v in dims)
    origin = lo + 0.5 * DELTA  # centres off the models' round coordinates
    nwords = (nz + 63) // 64
    # Candidate centres per triangle: its xy bounding box on the lattice.
    p = (tris - origin) / DELTA
    i0 = np.ceil(p[:, :, 0].min(1)).astype(np.int64)
    i1 = np.floor(p[:, :, 0].max(1)).astype(np.int64)
    j0 = np.ceil(p[:, :, 1].min(1)).astype(np.int64)
    j1 = np.floor(p[:, :, 1].max(1)).astype(np.int64)
    wi = np.maximum(i1 - i0 + 1, 0)
    wj = np.maximum(j1 - j0 + 1, 0)
    counts = wi * wj
    hits_i: list[np.ndarray] = []
    hits_j: list[np.ndarray] = []
    hits_k: list[np.ndarray] = []
    chunk = 4096
    for c in range(0, len(tris), chunk):
        sl = slice(c, c + chunk)
        n = counts[sl]
        t = np.repeat(np.arange(len(n)), n)
        local = np.arange(int(n.sum())) - np.repeat(np.cumsum(n) - n, n)
        ci = i0[sl][t] + local % wi[sl][t]
        cj = j0[sl][t] + local // wi[sl][t]
        a, b, d = (p[sl][t, v] for v in range(3))
        # Barycentric coordinates of (ci, cj) in the projected triangle.
        det = (b[:, 0] - a[:, 0]) * (d[:, 1] - a[:, 1]) - (d[:, 0] - a[:, 0]) * (b[:, 1] - a[:, 1])
        ok = det != 0.0
        det = np.where(ok, det, 1.0)
        u = ((ci - a[:, 0]) * (d[:, 1] - a[:, 1]) - (d[:, 0] - a[:, 0]) * (cj - a[:, 1])) / det
        v = ((b[:, 0] - a[:, 0]) * (cj - a[:, 1]) - (ci - a[:, 0]) * (b[:, 1] - a[:, 1])) / det
        inside = ok & (u >= 0.0) & (v >= 0.0) & (u + v <= 1.0)
        z = a[:, 2] + u * (b[:, 2] - a[:, 2]) + v * (d[:, 2] - a[:, 2])
        hits_i.append(ci[inside])
        hits_j.append(cj[inside])
        hits_k.append(np.ceil(z[inside]).astype(np.int64))
    hi, hj, hk = (np.concatenate(h) for h in (hits_i, hits_j, hits_k))
    bits = np.zeros((nx, ny, nwords), dtype=np.uint64)
    order = np.argsort(hi, kind="stable")
    hi, hj, hk = hi[order], hj[order], hk[order]
    slab = 64
    for x0 in range(0, nx, slab):
        x1 = min(x0 + slab, nx)
        a0, a1 = np.searchsorted(hi, [x0, x1])
        flat = ((hi[a0:a1] - x0) * ny + hj[a0:a1]) * (nwords * 64) + hk[a0:a1]
        toggles = np.bincount(flat, minlength=(x1 - x0) * ny * nwords * 64) & 1
        parity = np.cumsum(toggles.reshape(x1 - x0, ny, nwords * 64), axis=2, dtype=np.uint8)
        packed = np.packbits(parity & 1, axis=2, bitorder="little")
        bits[x0:x1] = packed.view("<u8")
    return BitGrid(bits, nz), origin


def _axis_slices(delta: int, n: int) -> tuple[slice, slice]:
    """(source, destination) slices for out[i] = src[i - delta] along one axis."""
    if delta >= 0:
        return slice(0, n - delta), slice(delta, n)
    return slice(-delta, n), slice(0, n + delta)


def shift_into(src: np.ndarray, vec: tuple[int, int, int], out: np.ndarray) -> None:
    """out[x] = src[x - vec], zeros shifted in; z is the bit axis of the packed words."""
    dx, dy, dz = vec
    nx, ny, nw = src.shape
    out.fill(0)
    if abs(dx) >= nx or abs(dy) >= ny or abs(dz) >= 64 * nw:
        return
    sx, tx = _axis_slices(dx, nx)
    sy, ty = _axis_slices(dy, ny)
    a = src[sx, sy]
    o = out[tx, ty]
    q, r = divmod(abs(dz), 64)
    if dz >= 0:
        if r == 0:
            o[..., q:] = a[..., : nw - q]
        else:
            np.left_shift(a[..., : nw - q], np.uint64(r), out=o[..., q:])
            o[..., q + 1:] |= a[..., : nw - q - 1] >> np.uint64(64 - r)
    elif r == 0:
        o[..., : nw - q] = a[..., q:]
    else:
        np.right_shift(a[..., q:], np.uint64(r), out=o[..., : nw - q])
        o[..., : nw - q - 1] |= a[..., q + 1:] << np.uint64(64 - r)


def digital_line(generator: list[float]) -> tuple[tuple[int, int, int], int]:
    """A generator as (unit lattice step, n): the segment is k * step for |k| <= n.

    The families' generators are axis or face-diagonal directions with equal components.
    """
    cells = np.asarray(generator) / DELTA
    mags = np.abs(cells[np.abs(cells) > 1e-9])
    if len(mags) == 0:
        return (0, 0, 0), 0
    if np.ptp(mags) > 1e-6 * mags.max():
        raise ValueError(f"generator {generator} is not a lattice direction")
    step = tuple(int(np.sign(c)) if abs(c) > 1e-9 else 0 for c in cells)
    return (step[0], step[1], step[2]), round(float(mags[0]))


def segment_morphology(grid: np.ndarray, step: tuple[int, int, int], n: int, dilate: bool,
                       buf: np.ndarray) -> np.ndarray:
    """Dilates (OR) or erodes (AND) by {k * step : |k| <= n} with logarithmic doubling."""
    combine = np.bitwise_or if dilate else np.bitwise_and
    shift_into(grid, (-n * step[0], -n * step[1], -n * step[2]), buf)
    result, buf = buf, grid
    length, covered = 2 * n + 1, 1
    while covered < length:
        s = min(covered, length - covered)
        shift_into(result, (s * step[0], s * step[1], s * step[2]), buf)
        combine(result, buf, out=result)
        covered += s
    return result


def scipy_line(dense: np.ndarray, step: tuple[int, int, int], n: int, dilate: bool) -> np.ndarray:
    """The same line morphology by scipy.ndimage with a line footprint (calibration)."""
    from scipy import ndimage

    size = 2 * n + 1
    foot = np.zeros((size, size, size), dtype=bool)
    for k in range(-n, n + 1):
        foot[n + k * step[0], n + k * step[1], n + k * step[2]] = True
    op = ndimage.binary_dilation if dilate else ndimage.binary_erosion
    return op(dense, structure=foot)


def calibrate(grid: BitGrid) -> Json:
    """Times one generator (x axis, n=3, dilation) on a 64-wide x slab, both engines."""
    sub = np.ascontiguousarray(grid.bits[grid.bits.shape[0] // 2 - 32: grid.bits.shape[0] // 2 + 32])
    dense = np.unpackbits(sub.view(np.uint8), axis=2, bitorder="little").astype(bool)
    start = time.perf_counter()
    scipy_line(dense, (1, 0, 0), 3, True)
    t_scipy = time.perf_counter() - start
    start = time.perf_counter()
    segment_morphology(sub.copy(), (1, 0, 0), 3, True, np.empty_like(sub))
    t_bits = time.perf_counter() - start
    return {"voxels": int(dense.size), "scipy_s": t_scipy, "bits_s": t_bits,
            "engine": "bits" if t_bits <= t_scipy else "scipy"}


def child_voxels(path: str, pad: float, cases: list[Json]) -> None:
    """Voxelizes once, then runs every case; one JSON line per case (flushed)."""
    start = time.perf_counter()
    grid, origin = voxelize(path, pad)
    vox_s = time.perf_counter() - start
    calib = calibrate(grid)
    print(json.dumps({"voxelize_s": vox_s, "shape": list(grid.bits.shape), "nz": grid.nz,
                      "origin": origin.tolist(), "model_voxels": grid.count(),
                      "calibration": calib}), flush=True)
    buf = np.empty_like(grid.bits)
    for case in cases:
        lines = [digital_line(g) for g in case["generators"]]
        dilate = case["op"] == "dilate"
        start, cpu = time.perf_counter(), time.process_time()
        if calib["engine"] == "bits":
            result = grid.bits.copy()
            for step, n in lines:
                if n > 0:
                    new = segment_morphology(result, step, n, dilate, buf)
                    result, buf = new, result
            count = int(np.bitwise_count(result).sum(dtype=np.int64))
        else:  # pragma: no cover - scipy was slower in every calibration run so far
            dense = np.unpackbits(grid.bits.view(np.uint8), axis=2, bitorder="little")
            dense = dense.astype(bool)
            for step, n in lines:
                if n > 0:
                    dense = scipy_line(dense, step, n, dilate)
            count = int(dense.sum())
        seconds, cpu = time.perf_counter() - start, time.process_time() - cpu
        xor = None
        if case.get("exact") and Path(case["exact"]).exists():
            if calib["engine"] != "bits":  # pragma: no cover
                result = np.packbits(dense, axis=2, bitorder="little").view("<u8")
            ours = voxel_columns(BitGrid(result, grid.nz), origin)
            xor = xor_volume(ours, exact_grid(case["exact"], ours.frame))
        print(json.dumps({"key": case["key"], "seconds": seconds, "cpu_seconds": cpu,
                          "voxels": count,
                          "volume": count * DELTA**3, "xor_volume": xor,
                          "lines": [[list(s), n] for s, n in lines]}), flush=True)


def exact_grid(npz: str, frame: Any) -> Any:
    """manifold3d's saved exact result dexelized (exactly) in `frame`."""
    import dexmorph

    data = np.load(npz)
    return dexmorph.Mesh(data["vertices"], data["faces"]).dexelize_in(frame)


def xor_volume(a: Any, b: Any) -> float:
    """Volume of the symmetric difference of two grids of one frame, mm^3."""
    return float((a - b).stats()["volume"]) + float((b - a).stats()["volume"])


def voxel_columns(grid: BitGrid, origin: np.ndarray) -> Any:
    """The voxel grid as dexels: each column's runs of voxels as closed intervals (a voxel is
    the cube of side DELTA around its centre), on rays through the voxel centres."""
    import dexmorph

    nx, ny, _ = grid.bits.shape
    lo = origin - 0.5 * DELTA
    frame = dexmorph.Frame((0, 0, 1), (1, 0, 0), (0, 1, 0), tuple(lo), DELTA, nx, ny)
    rays: list[np.ndarray] = []
    starts: list[np.ndarray] = []
    ends: list[np.ndarray] = []
    for x0 in range(0, nx, 64):
        sub = grid.bits[x0:x0 + 64]
        dense = np.unpackbits(sub.view(np.uint8), axis=2, bitorder="little")[:, :, :grid.nz]
        edges = np.diff(np.pad(dense, ((0, 0), (0, 0), (1, 1))).astype(np.int8), axis=2)
        i, j, k0 = np.nonzero(edges == 1)
        k1 = np.nonzero(edges == -1)[2]
        rays.append(j * nx + (i + x0))
        starts.append(k0)
        ends.append(k1)
    r, k0, k1 = (np.concatenate(x) for x in (rays, starts, ends))
    order = np.argsort(r, kind="stable")
    r, k0, k1 = r[order], k0[order], k1[order]
    depths = np.empty(2 * len(r), dtype=np.float32)
    depths[0::2] = k0 * DELTA
    depths[1::2] = k1 * DELTA
    offsets = np.zeros(nx * ny + 1, dtype=np.uint32)
    offsets[1:] = np.cumsum(2 * np.bincount(r, minlength=nx * ny))
    return dexmorph.DexelGrid.from_arrays(frame, (0.0, (grid.nz + 1) * DELTA), offsets, depths)


def held_to_threads() -> None:
    """In a child before it starts: its CPUs limited to THREADS (oneTBB, which manifold3d
    uses, reads no thread-count variable but sizes its pool by the affinity mask)."""
    os.sched_setaffinity(0, range(min(THREADS, os.cpu_count() or THREADS)))


def peer_median(args: list[str], reps: int, timeout: float, exact: Path | None = None) -> Json:
    """A peer's child run `reps` times, as many as dexmorph's: the median run's last line,
    every run's seconds (sorted) and the first error (a timeout is no result, never a win).
    `exact`, the file the child writes, is removed before each run: nothing of an earlier run
    is read."""
    done: list[Json] = []
    for _ in range(reps):
        if exact is not None:
            exact.unlink(missing_ok=True)
        lines, err = run_child(args, timeout)
        if err or not lines:
            return {"error": err or "no output", "all_seconds": [d["seconds"] for d in done]}
        done.append(lines[-1])
    done.sort(key=lambda d: d["seconds"])
    return {**done[len(done) // 2], "all_seconds": [d["seconds"] for d in done], "error": None}


def run_child(args: list[str], timeout: float) -> tuple[list[Json], str | None]:
    """Runs this script as a child held to THREADS CPUs; its JSON lines and an error (timeout
    or failure)."""
    cmd = [sys.executable, str(Path(__file__).resolve()), "--child", *args]
    env = dict(os.environ, OMP_NUM_THREADS=str(THREADS), TBB_NUM_THREADS=str(THREADS))
    try:
        out = subprocess.run(cmd, check=False, capture_output=True, text=True,
                             timeout=timeout, env=env, preexec_fn=held_to_threads)
    except subprocess.TimeoutExpired as exc:
        text = exc.stdout.decode() if isinstance(exc.stdout, bytes) else (exc.stdout or "")
        return [json.loads(x) for x in text.splitlines() if x.startswith("{")], \
            f"timeout >{timeout:.0f} s"
    lines = [json.loads(x) for x in out.stdout.splitlines() if x.startswith("{")]
    if out.returncode != 0:
        return lines, f"failed ({out.returncode}): {out.stderr.strip().splitlines()[-1:]}"
    return lines, None


# ----------------------------------------------------------------------------------------
# The run and the table
# ----------------------------------------------------------------------------------------


def key_of(model: str, shape: str, op: str, radius: float) -> str:
    """One case's key in the JSON."""
    return f"{model}/{shape}/{op}/{radius}"


def versions() -> Json:
    """The peers' versions (installed distributions)."""
    from importlib.metadata import PackageNotFoundError, version

    found: Json = {}
    for dist in ("manifold3d", "meshlib", "numpy", "scipy", "trimesh"):
        try:
            found[dist] = version(dist)
        except PackageNotFoundError:
            found[dist] = None
    return found


def fmt_s(value: float | None, err: str | None = None) -> str:
    """Seconds, or the reason there are none."""
    if value is not None:
        return f"{value:.3f}"
    return err.split(" (")[0] if err else "-"


def ratio(peer: float | None, ours: float) -> str:
    """peer / dexmorph."""
    return f"{peer / ours:.1f}x" if peer is not None else "-"


def rel(volume: float | None, exact: float | None) -> str:
    """Volume relative to the exact one, as a signed percentage error."""
    if volume is None or exact is None:
        return "-"
    return f"{100.0 * (volume / exact - 1.0):+.2f}%"


def xor_rel(xor: float | None, exact: float | None) -> str:
    """Symmetric difference relative to the exact volume, as a percentage."""
    if xor is None or exact is None:
        return "-"
    return f"{100.0 * xor / exact:.2f}%"


def main() -> None:
    """Runs the matrix, prints the table and writes the JSON."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--child", nargs="+", help=argparse.SUPPRESS)
    parser.add_argument("--models", nargs="+", default=list(ALL_MODELS))
    parser.add_argument("--peer-models", nargs="*", default=["cow", "fandisk"])
    parser.add_argument("--peer-shapes", nargs="*", default=["cube", "truncated-octahedron"])
    parser.add_argument("--timeout", type=float, default=120.0, help="per peer case, s")
    parser.add_argument("--reps", type=int, default=REPS)
    parser.add_argument("--no-ball", action="store_true",
                        help="skip dexmorph's --shape ball rows (meshlib's comparison)")
    args = parser.parse_args()
    if args.child:
        kind, *rest = args.child
        if kind == "manifold":
            child_manifold(rest[0], rest[1], json.loads(rest[2]), rest[3])
        elif kind == "meshlib":
            child_meshlib(rest[0], rest[1], float(rest[2]))
        elif kind == "voxels":
            child_voxels(rest[0], float(rest[1]), json.loads(rest[2]))
        return

    EXACT.mkdir(parents=True, exist_ok=True)
    report: Json = {
        "date": time.strftime("%Y-%m-%d %H:%M"), "delta_mm": DELTA, "size_mm": SIZE_MM,
        "threads": THREADS, "reps": args.reps, "timeout_s": args.timeout,
        "binary": str(BIN.relative_to(ROOT)), "binary_mtime": time.ctime(BIN.stat().st_mtime),
        "versions": versions(), "peer_models": args.peer_models,
        "peer_shapes": args.peer_shapes, "paper_gpu_ms": {v[0]: v[1] for v in
                                                          PAPER_GPU_MS.values()},
        "paper_mesh_ms": {PAPER_MESH_MS[0]: PAPER_MESH_MS[1]},
        "cases": {}, "voxel_models": {},
    }
    json_path = OUT / "offset_vs_peers.json"

    def save() -> None:
        json_path.write_text(json.dumps(report, indent=1))

    cases: Json = report["cases"]
    paths = {m: scaled_copy(m) for m in args.models}
    for model in args.models:
        shapes = list(SHAPES)
        if not args.no_ball and model in args.peer_models:
            shapes.append("ball")
        for shape, (op, radius) in itertools.product(shapes, OPS):
            k = key_of(model, shape, op, radius)
            dm = median_dexmorph(paths[model], shape, op, radius, args.reps)
            cases[k] = {"model": model, "shape": shape, "op": op, "radius": radius,
                        "dexmorph": dm, "peers": {}}
            print(f"dexmorph {k}: {dm['seconds']['total']:.3f} s", file=sys.stderr)
        save()

    for model in args.peer_models:
        if model not in args.models:
            continue
        path = str(paths[model])
        peer_cases = [c for c in cases.values()
                      if c["model"] == model and c["shape"] in args.peer_shapes]
        for c in peer_cases:
            k = key_of(model, c["shape"], c["op"], c["radius"])
            gens = json.dumps(c["dexmorph"]["generators"])
            exact = EXACT / (k.replace("/", "_") + ".npz")
            res = peer_median(["manifold", path, c["op"], gens, str(exact)], args.reps,
                              args.timeout, exact)
            c["peers"]["manifold3d"] = res
            if res["error"] is None:
                c["exact_mesh"] = str(exact)
                c["dexmorph"]["xor_volume"] = dexmorph_xor(paths[model], c, str(exact))
            print(f"manifold3d {k}: {res.get('seconds', res['error'])}", file=sys.stderr)
            save()
        for op, radius in OPS:
            res = peer_median(["meshlib", path, op, str(radius)], args.reps, args.timeout)
            for c in cases.values():
                if c["model"] == model and c["op"] == op and c["radius"] == radius:
                    c["peers"]["meshlib"] = res
            print(f"meshlib {model}/{op}/{radius}: {res.get('seconds', res['error'])}",
                  file=sys.stderr)
            save()
        # One voxelization for all the model's voxel cases; pad by the largest support.
        support = max(float(np.abs(np.asarray(c["dexmorph"]["generators"])).sum(0).max())
                      for c in peer_cases)
        vcases = [{"key": key_of(model, c["shape"], c["op"], c["radius"]), "op": c["op"],
                   "generators": c["dexmorph"]["generators"], "exact": c.get("exact_mesh")}
                  for c in peer_cases]
        runs: list[dict[str, Json]] = []
        err = None
        for _ in range(args.reps):
            lines, err = run_child(["voxels", path, str(support + 4 * DELTA),
                                    json.dumps(vcases)], args.timeout * (len(vcases) + 1))
            if lines:
                report["voxel_models"][model] = lines[0]
            if err:
                break
            runs.append({x["key"]: x for x in lines[1:]})
        for vc in vcases:
            got = sorted((r[vc["key"]] for r in runs if vc["key"] in r),
                         key=lambda x: x["seconds"])
            c = cases[vc["key"]]
            if err is None and len(got) == args.reps:
                c["peers"]["voxels"] = {**got[len(got) // 2], "error": None,
                                        "all_seconds": [g["seconds"] for g in got]}
            else:
                c["peers"]["voxels"] = {"error": err or "not run"}
        print(f"voxels {model}: {err or report['voxel_models'].get(model)}", file=sys.stderr)
        save()

    print_table(report)
    save()


def print_table(report: Json) -> None:
    """The side-by-side table, the paper's times and the goals per case."""
    head = (f"{'model':<12}{'shape':<24}{'op':<11}{'dm s':>7}{'dm cpu':>7}{'fragments':>10}"
            f"{'dm vol':>9}{'dm xor':>8}{'mf3d s':>9}{'cpu':>8}{'x':>7}{'vox s':>8}{'x':>7}{'vox vol':>9}{'vox xor':>9}"
            f"{'mlib s':>8}{'x':>7}{'mlib vol':>10}{'GPU ms':>8}{'<GPU':>6}{'>=10x':>7}")
    print(head)
    print("-" * len(head))
    summary: list[str] = []
    for c in report["cases"].values():
        dm = c["dexmorph"]
        ours = dm["seconds"]["total"]
        mf = c["peers"].get("manifold3d", {})
        vx = c["peers"].get("voxels", {})
        ml = c["peers"].get("meshlib", {})
        exact = mf.get("volume") if mf.get("seconds") is not None else None
        ml_vol = ml.get("volume")
        if c["shape"] == "ball":
            ml_vol_s = rel(ml_vol, dm["volume"]) + "b" if ml_vol else "-"
        else:
            ml_vol_s = f"{ml_vol:.0f}" if ml_vol else "-"
        gpu = gpu_ms(c["op"], c["radius"], c["shape"])
        gpu_ok = "-" if gpu is None else ("yes" if 1000 * ours < gpu[1] else "NO")
        # The fastest peer at equal or better accuracy (manifold3d is exact; voxels count
        # when their symmetric difference with the exact result is no larger than dexmorph's,
        # or either is unknown; meshlib, whose ball is another tool, always counts).
        dm_err = dm.get("xor_volume")
        peers = []
        if mf.get("seconds") is not None:
            peers.append(mf["seconds"])
        if vx.get("seconds") is not None:
            vx_err = vx.get("xor_volume")
            if dm_err is None or vx_err is None or vx_err <= dm_err:
                peers.append(vx["seconds"])
        if ml.get("seconds") is not None:
            peers.append(ml["seconds"])
        timed_out = [n for n, p in c["peers"].items() if p.get("error")]
        if peers:
            fastest = min(peers)
            goal10 = "yes" if fastest >= 10.0 * ours else "NO"
            if timed_out:
                goal10 += "*"
        else:
            goal10 = "-"
        c["goals"] = {"faster_than_gpu": gpu_ok, "gpu_ref": gpu, "ten_x_fastest_peer": goal10}
        print(f"{c['model']:<12}{c['shape']:<24}{c['op'] + ' ' + str(c['radius']):<11}"
              f"{ours:>7.3f}{fmt_s(dm.get('cpu_seconds')):>7}{dm['fragments']:>10}"
              f"{rel(dm['volume'], exact):>9}{xor_rel(dm.get('xor_volume'), exact):>8}"
              f"{fmt_s(mf.get('seconds'), mf.get('error')):>9}{fmt_s(mf.get('cpu_seconds')):>8}"
              f"{ratio(mf.get('seconds'), ours):>7}"
              f"{fmt_s(vx.get('seconds'), vx.get('error')):>8}{ratio(vx.get('seconds'), ours):>7}"
              f"{rel(vx.get('volume'), exact):>9}{xor_rel(vx.get('xor_volume'), exact):>9}"
              f"{fmt_s(ml.get('seconds'), ml.get('error')):>8}{ratio(ml.get('seconds'), ours):>7}"
              f"{ml_vol_s:>10}{(f'{gpu[1]:.0f}' if gpu else '-'):>8}{gpu_ok:>6}{goal10:>7}")
        if gpu_ok == "NO" or goal10.startswith("NO"):
            summary.append(f"{c['model']}/{c['shape']}/{c['op']} {c['radius']}")
    print()
    print("dm s: dexmorph total seconds (load + dexelize + morphology), 2 threads; every "
          f"contender's seconds are the median of {report['reps']} runs (all runs in the JSON). "
          "Peers' seconds exclude loading/voxelization; x = peer / dexmorph (wall).")
    print("dm cpu / cpu: CPU seconds (user + system) of the same run: dexmorph's whole process, "
          "manifold3d's timed call (every peer's in the JSON).")
    print(f"peers: each run in a child held to {report['threads']} CPUs (affinity mask; "
          "OMP_NUM_THREADS); a timeout is no result. Versions: "
          + ", ".join(f"{k} {v}" for k, v in report["versions"].items()))
    print("dm xor / vox xor: volume of the symmetric difference with manifold3d's exact result "
          "(dexelized exactly on the same rays), over the exact volume: the accuracy that counts.")
    print("dm vol / vox vol: volume error relative to manifold3d's exact result. mlib: meshlib "
          "offsetMesh by the BALL (voxel 0.05); mlib vol in mm^3, or vs dexmorph's ball (b).")
    print("<GPU: dexmorph total below the paper's GPU time of the comparable case; >=10x: the "
          "fastest peer with a result at equal or better accuracy is >= 10x slower (* = some "
          "peer timed out: no result from it, so the goal stands on the others).")
    print("Paper Table 2, GPU, 0.05 mm (cube / truncated octahedron / truncated cuboctahedron):")
    for label, times in report["paper_gpu_ms"].items():
        print(f"  {label:<36}" + " / ".join(f"{t:.0f}" for t in times) + " ms")
    for label, times in report["paper_mesh_ms"].items():
        print(f"  {label:<36}" + " / ".join(f"{t:.0f}" for t in times) + " ms")
    for model, v in report["voxel_models"].items():
        cal = v["calibration"]
        print(f"voxels {model}: grid {v['shape'][0]}x{v['shape'][1]}x{v['nz']} at {DELTA} mm, "
              f"voxelized in {v['voxelize_s']:.1f} s (not timed); engine {cal['engine']} "
              f"(calibration: bits {cal['bits_s']:.3f} s, scipy {cal['scipy_s']:.3f} s)")
    print("versions:", ", ".join(f"{k} {v}" for k, v in report["versions"].items()))
    print("goal misses:", "; ".join(summary) if summary else "none")


if __name__ == "__main__":
    main()
