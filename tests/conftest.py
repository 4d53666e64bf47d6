"""Shared fixtures: the toy grid plugin, recipe writers and a step-run subprocess helper."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

import pytest

TESTS = Path(__file__).resolve().parent
TOY_PLUGIN = TESTS / "toy" / "toy_plugin.py"


@dataclass
class Completed:
    returncode: int
    stdout: str
    stderr: str


def _run_step(args: list[str], cwd: Path, timeout: float = 120, env: dict[str, str] | None = None) -> Completed:
    proc = subprocess.run(
        [sys.executable, "-m", "step_framework", *args],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=timeout,
        env={**os.environ, **(env or {})},
    )
    return Completed(proc.returncode, proc.stdout, proc.stderr)


@pytest.fixture
def run_step() -> Callable[..., Completed]:
    """Run ``step-run ARGS`` in a fresh interpreter (cwd, timeout, env), as a user would."""
    return _run_step


@pytest.fixture
def write_recipe(tmp_path: Path) -> Callable[..., Path]:
    """Write a YAML recipe (dedented text) into tmp_path and return its path."""

    def write(text: str, name: str = "recipe.yaml") -> Path:
        path = tmp_path / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(textwrap.dedent(text).lstrip(), encoding="utf-8")
        return path

    return write


@pytest.fixture
def toy_recipe(write_recipe: Callable[..., Path], tmp_path: Path) -> Callable[..., Path]:
    """A runnable recipe over the toy grid world, writing its run folder under tmp_path/runs."""

    def make(env_params: str = "{}", planner_params: str = "{}", run: str = "", name: str = "toy") -> Path:
        return write_recipe(
            f"name: {name}\n"
            "seed: 3\n"
            f'plugins: ["{TOY_PLUGIN}"]\n'
            f"environment: {{type: toy_grid, params: {env_params}}}\n"
            f"planner: {{type: toy_greedy, params: {planner_params}}}\n"
            f"run: {{out_dir: '{tmp_path / 'runs' / name}', {run}}}\n",
            name=f"{name}.yaml",
        )

    return make


@pytest.fixture
def fill_disk(monkeypatch: pytest.MonkeyPatch) -> Callable[..., list[str]]:
    """``fill_disk(name, at)``: from the ``at``-th write (1-based) of a file whose name ends in
    ``name``, every write of the framework (:func:`step_framework.disk.write_all`) fails with
    ``ENOSPC``, as on a full disk (a later call starts afresh). Returns the list of files whose
    writes failed."""
    import errno

    from step_framework import disk

    failed: list[str] = []
    original = disk.write_all

    def fill(name: str, at: int = 1) -> list[str]:
        seen = [0]

        def write_all(fd: int, data: bytes, path: str | Path) -> None:
            seen[0] += str(path).endswith(name)
            if seen[0] >= at:
                failed.append(str(path))
                with disk.stop_when_full(path, len(data)):
                    raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
            original(fd, data, path)

        monkeypatch.setattr(disk, "write_all", write_all)
        return failed

    return fill


_HOLD = """
import sys, time
from step_framework.folder_lock import FolderLock
FolderLock(sys.argv[1], command="holder").acquire()
print("locked", flush=True)
time.sleep(120)
"""


@pytest.fixture
def hold_folder() -> Iterator[Callable[[Path], subprocess.Popen]]:
    """``hold_folder(path)``: another process that holds the write lock of ``path`` (command
    ``holder``) until the test ends or kills it."""
    started: list[subprocess.Popen] = []

    def hold(path: Path) -> subprocess.Popen:
        process = subprocess.Popen([sys.executable, "-c", _HOLD, str(path)], stdout=subprocess.PIPE, text=True)
        started.append(process)
        assert process.stdout is not None and process.stdout.readline().strip() == "locked"
        return process

    yield hold
    for process in started:
        process.kill()
        process.wait()
        process.stdout.close()
