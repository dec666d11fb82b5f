"""Shared fixtures: the test models next to the repository, and a summary of measured figures."""

from __future__ import annotations

from pathlib import Path

import pytest
from hypothesis.configuration import set_hypothesis_home_dir

#: Test models live in `shared/models` next to the repository root.
MODELS = Path(__file__).resolve().parents[3] / ".." / "shared" / "models"

# Hypothesis keeps its example database in this crate, wherever pytest is started from.
set_hypothesis_home_dir(str(Path(__file__).resolve().parents[1] / ".hypothesis"))

#: Figures the tests measured (oracle agreement, ...), printed after the run.
MEASURED: dict[str, str] = {}


@pytest.fixture(scope="session")
def models() -> Path:
    """The shared test models folder; skips the test when it is absent."""
    if not MODELS.is_dir():
        pytest.skip(f"test models not found at {MODELS}")
    return MODELS


@pytest.fixture(scope="session")
def measured() -> dict[str, str]:
    """A place to record figures for the end-of-run summary."""
    return MEASURED


def pytest_terminal_summary(terminalreporter: pytest.TerminalReporter) -> None:
    """Prints the figures recorded by the tests."""
    if MEASURED:
        terminalreporter.section("dexmorph measurements")
        for key, value in MEASURED.items():
            terminalreporter.write_line(f"{key}: {value}")
