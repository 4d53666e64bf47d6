"""Shared by the data engine's end-to-end tests: running step-data, the split cache, killing a run."""

from __future__ import annotations

import io
import os
import signal
import subprocess
import sys
import time
from collections.abc import Sequence
from pathlib import Path

import pytest

from step_plugins.data import cli


def _step_data(recipe: Path, args: Sequence[str]) -> tuple[int, str, str]:
    """``step-data RECIPE ARGS`` in this process: (exit code, stdout, stderr)."""
    out, err = io.StringIO(), io.StringIO()
    code = cli.main([str(recipe), *args], out=out, err=err)
    return code, out.getvalue(), err.getvalue()


def _kill_after_first_result(recipe: Path, args: Sequence[str], results: Path) -> int:
    """Start ``step-data RECIPE ARGS`` in a fresh process, SIGKILL it (and its workers) once
    ``results`` holds a line; returns how many episodes it had recorded."""
    command = [sys.executable, "-m", "step_plugins.data.cli", str(recipe), *args]
    process = subprocess.Popen(command, start_new_session=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 600
    while time.monotonic() < deadline and process.poll() is None:
        if results.exists() and results.read_text().strip():
            break
        time.sleep(0.2)
    os.killpg(process.pid, signal.SIGKILL)
    process.wait()
    return len(results.read_text().splitlines()) if results.exists() else 0


@pytest.fixture(scope="module")
def cache(tmp_path_factory) -> Path:
    """A module's split cache (environment.params.episodes_dir): the split is built once."""
    return tmp_path_factory.mktemp("episodes")


@pytest.fixture(scope="module")
def step_data():
    """``step_data(recipe, args)``: step-data in this process, (exit code, stdout, stderr)."""
    return _step_data


@pytest.fixture(scope="module")
def kill_after_first_result():
    """``kill_after_first_result(recipe, args, results)``: a step-data process killed once
    ``results`` holds an episode; returns how many it had recorded."""
    return _kill_after_first_result
