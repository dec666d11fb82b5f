"""Shared fixtures: the test models next to the repository, and a summary of measured figures."""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from hypothesis.configuration import set_hypothesis_home_dir

#: Test models: `DEXMORPH_MODELS`, else `shared/models` next to the repository root.
MODELS = Path(
    os.environ.get("DEXMORPH_MODELS")
    or Path(__file__).resolve().parents[3] / ".." / "shared" / "models"
)

#: Under `CI=true` nothing may be skipped: missing models or oracles fail the run.
CI = os.environ.get("CI") == "true"

# Hypothesis keeps its example database in this crate, wherever pytest is started from.
set_hypothesis_home_dir(str(Path(__file__).resolve().parents[1] / ".hypothesis"))

#: Figures the tests measured (oracle agreement, ...), printed after the run.
MEASURED: dict[str, str] = {}


def pytest_configure(config: pytest.Config) -> None:
    """Under CI=true, stops at once when the test models are missing."""
    if CI and not MODELS.is_dir():
        raise pytest.UsageError(
            f"no test models at {MODELS} (set DEXMORPH_MODELS): CI=true runs no test without them"
        )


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
    """Prints the figures recorded by the tests and how many tests were skipped.

    Under CI=true a skipped test fails the run.
    """
    skipped = len(terminalreporter.stats.get("skipped", []))
    terminalreporter.write_line(f"dexmorph: {skipped} tests skipped")
    if CI and skipped:
        terminalreporter.write_line("dexmorph: CI=true requires zero skipped tests", red=True)
    if MEASURED:
        terminalreporter.section("dexmorph measurements")
        for key, value in MEASURED.items():
            terminalreporter.write_line(f"{key}: {value}")


def pytest_sessionfinish(session: pytest.Session, exitstatus: int) -> None:
    """Under CI=true, a run that skipped a test fails."""
    reporter = session.config.pluginmanager.get_plugin("terminalreporter")
    if CI and reporter is not None and reporter.stats.get("skipped") and exitstatus == 0:
        session.exitstatus = pytest.ExitCode.TESTS_FAILED
