"""The folder lock: a second writer is refused at once and told who holds the folder; a lock
of a killed process blocks nothing; the lock is re-entrant in one process and leaves no trace."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from step_framework.errors import UserError
from step_framework.folder_lock import LOCK_FILE, FolderBusy, FolderLock, check_not_written


@pytest.fixture
def holder(hold_folder, tmp_path: Path) -> subprocess.Popen:
    """Another process that holds the lock of ``tmp_path / "run"``."""
    return hold_folder(tmp_path / "run")


def test_a_second_writer_is_refused_at_once_naming_the_holder(holder, tmp_path):
    started = time.monotonic()
    with pytest.raises(FolderBusy) as refused:
        FolderLock(tmp_path / "run").acquire()
    assert time.monotonic() - started < 2
    assert refused.value.exit_code == 2
    assert f"holder pid {holder.pid} on host {socket.gethostname()}" in refused.value.message
    assert f"kill {holder.pid}" in refused.value.hint and "run.out_dir=" in refused.value.hint


def test_a_lock_left_by_a_killed_process_blocks_nothing(holder, tmp_path):
    os.kill(holder.pid, signal.SIGKILL)
    holder.wait()
    assert (tmp_path / "run" / LOCK_FILE).exists()  # a kill -9 leaves the file, not the lock
    with FolderLock(tmp_path / "run"):
        assert str(os.getpid()) in (tmp_path / "run" / LOCK_FILE).read_text()
    assert not (tmp_path / "run" / LOCK_FILE).exists()


def test_the_lock_is_reentrant_in_one_process_and_released_by_the_last_holder(tmp_path):
    folder = tmp_path / "a" / "run"
    probe = [sys.executable, "-c",
             f"from step_framework.folder_lock import FolderLock; FolderLock({str(folder)!r}).acquire()"]
    with FolderLock(folder):
        with FolderLock(folder):
            pass
        taken = subprocess.run(probe, capture_output=True, text=True)
        assert taken.returncode == 1 and "FolderBusy" in taken.stderr  # still held after the inner release
    assert subprocess.run(probe, capture_output=True).returncode == 0


def test_release_removes_the_lock_file_and_the_folders_it_made_while_empty(tmp_path):
    with FolderLock(tmp_path / "new" / "run"):
        assert (tmp_path / "new" / "run").is_dir()
    assert not (tmp_path / "new").exists()  # nothing was written: nothing is left
    with FolderLock(tmp_path / "kept"):
        (tmp_path / "kept" / "results.jsonl").write_text("{}\n")
    assert sorted(p.name for p in (tmp_path / "kept").iterdir()) == ["results.jsonl"]


def test_a_folder_that_is_a_file_is_a_user_error(tmp_path):
    (tmp_path / "taken").write_text("")
    with pytest.raises(UserError, match="is a file"):
        FolderLock(tmp_path / "taken", setting="out_dir").acquire()


def test_a_reader_is_refused_while_another_process_writes_the_folder(holder, tmp_path):
    with pytest.raises(FolderBusy) as refused:
        check_not_written(tmp_path / "run", "data.dataset")
    assert refused.value.exit_code == 2 and refused.value.message.startswith("data.dataset: ")
    assert f"pid {holder.pid} on host {socket.gethostname()}" in refused.value.message
    os.kill(holder.pid, signal.SIGKILL)
    holder.wait()
    check_not_written(tmp_path / "run", "data.dataset")  # the writer is gone: its file is no lock
    with FolderLock(tmp_path / "run"):
        check_not_written(tmp_path / "run", "data.dataset")  # this process writes it
        with FolderLock(tmp_path / "run"):  # and a reader's check left the lock as it was
            pass
    check_not_written(tmp_path / "never-written", "data.dataset")
