"""The GIL is released during long operations, and Ctrl-C cancels a dexelization."""

from __future__ import annotations

import _thread
import threading
import time

import numpy as np
import pytest

from dexmorph import Mesh

import shapes

#: A dexelization that takes a good fraction of a second: about 9 million rays through a
#: torus of 320 000 triangles.
BIG_RESOLUTION = 0.001


@pytest.fixture(scope="module")
def big_mesh() -> Mesh:
    """A fine torus, 5 x 5 x 1."""
    return Mesh(*shapes.torus(2.0, 0.5, 800, 200))


def test_dexelize_releases_the_gil(big_mesh: Mesh) -> None:
    """Another Python thread keeps running while dexelize works."""
    window: list[float] = []

    def work() -> None:
        window.append(time.perf_counter())
        big_mesh.dexelize(BIG_RESOLUTION)
        window.append(time.perf_counter())

    worker = threading.Thread(target=work)
    stamps = []
    worker.start()
    while worker.is_alive():
        # Pure Python work: it only advances while this thread holds the GIL.
        for _ in range(1000):
            pass
        stamps.append(time.perf_counter())
    worker.join()
    start, end = window
    assert end - start > 0.1, "the work is too short to tell"
    # With the GIL held by the worker, this thread would stall for the whole call; released,
    # it keeps stamping: no gap between stamps inside the call may exceed a quarter of it.
    inside = np.array([start, *(s for s in stamps if start < s < end), end])
    assert np.diff(inside).max() < 0.25 * (end - start), (
        f"main thread stalled {np.diff(inside).max():.3f} s of a {end - start:.3f} s call"
    )


def test_ctrl_c_cancels_dexelize(big_mesh: Mesh) -> None:
    """A KeyboardInterrupt stops dexelize well before it would finish."""
    start = time.perf_counter()
    big_mesh.dexelize(BIG_RESOLUTION)
    full = time.perf_counter() - start
    assert full > 0.2, "the work is too short to tell"
    timer = threading.Timer(0.02, _thread.interrupt_main)
    start = time.perf_counter()
    timer.start()
    # Were the call not cancelled, the interrupt would still be raised, but after it.
    with pytest.raises(KeyboardInterrupt):
        big_mesh.dexelize(BIG_RESOLUTION)
    stopped = time.perf_counter() - start
    timer.join()
    assert stopped < 0.6 * full, f"took {stopped:.3f} s to stop a {full:.3f} s call"
