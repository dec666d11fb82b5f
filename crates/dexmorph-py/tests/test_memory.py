"""Running out of memory under an address-space limit raises MemoryError, never aborts."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

#: The address-space limit of the child, in bytes: about seven times what Python with numpy
#: and dexmorph map (140 MiB), far below a dexelization of servo.stl at 0.001 (tens of GiB).
LIMIT = 1 << 30

CHILD = """
import resource, sys
import dexmorph
mesh = dexmorph.load_mesh(sys.argv[1])
resource.setrlimit(resource.RLIMIT_AS, ({limit}, {limit}))
try:
    {work}
except MemoryError as e:
    print("MemoryError:", e)
"""


def run_limited(model: Path, work: str) -> subprocess.CompletedProcess[str]:
    """Runs `work` (on `mesh`, read from `model`) in a child Python under RLIMIT_AS."""
    code = CHILD.format(limit=LIMIT, work=work)
    env = {**os.environ, "RAYON_NUM_THREADS": "2"}
    return subprocess.run(
        [sys.executable, "-c", code, str(model)],
        capture_output=True,
        text=True,
        env=env,
        timeout=300,
        check=False,
    )


@pytest.fixture
def servo(models: Path) -> Path:
    """The servo model of the shared test models."""
    return models / "cad" / "servo.stl"


def test_a_small_dexelization_runs_under_the_limit(servo: Path) -> None:
    """The limit leaves room for ordinary work."""
    done = run_limited(servo, "print(len(mesh.dexelize(0.5).depths))")
    assert done.returncode == 0, done.stderr
    assert int(done.stdout) > 0


def test_a_dexelization_beyond_the_limit_raises_memory_error(servo: Path) -> None:
    """The bound of a dexelization beyond the limit refuses it before it starts."""
    done = run_limited(servo, "mesh.dexelize(0.001)")
    assert done.returncode == 0, done.stderr
    assert done.stdout.startswith("MemoryError: out of memory: dexelizing would need"), done
    assert "coarser resolution" in done.stdout, done.stdout
    assert "--" not in done.stdout, done.stdout


def test_buffers_past_the_estimate_raise_memory_error(servo: Path) -> None:
    """A generous max_memory lets the dexelization start: its buffers run out, not its bound."""
    work = (
        "dexmorph.offset(mesh, [('dilate', 0.01)], 0.001, shape='cube', method='dexel', "
        "max_memory='1T')"
    )
    done = run_limited(servo, work)
    assert done.returncode == 0, done.stderr
    assert done.stdout.startswith("MemoryError: out of memory: allocating "), done
