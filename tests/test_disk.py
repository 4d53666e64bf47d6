"""Writes on a full disk: one DiskFull naming the file and the space, no temporary file left."""

from __future__ import annotations

import errno
import pickle

import pytest

from step_framework.disk import DiskFull, append_bytes, stop_when_full, write_bytes, write_png
from step_framework.errors import UserError


def test_a_failed_atomic_write_keeps_the_old_file_and_leaves_no_temporary_file(tmp_path, fill_disk):
    path = tmp_path / "metrics.json"
    write_bytes(path, b"old")
    failed = fill_disk("metrics.json")
    with pytest.raises(DiskFull) as full:
        write_bytes(path, b"new metrics")
    assert failed == [str(path)]
    assert path.read_bytes() == b"old" and sorted(p.name for p in tmp_path.iterdir()) == ["metrics.json"]
    assert isinstance(full.value, UserError) and full.value.exit_code == 2
    assert f"writing {path} needs 11 B" in full.value.message and "free there" in full.value.message
    assert "--resume" in full.value.hint


def test_a_png_that_cannot_be_written_raises_naming_it(tmp_path, fill_disk):
    import numpy as np

    fill_disk("view_000.png")
    with pytest.raises(DiskFull, match="view_000.png"):
        write_png(tmp_path / "view_000.png", np.zeros((8, 8, 3), np.uint8))
    assert not list(tmp_path.iterdir())
    with pytest.raises(OSError, match="cannot encode the image for .*bad.png"):
        write_png(tmp_path / "bad.png", np.zeros((0, 0, 3), np.uint8))


def test_only_no_space_becomes_disk_full(tmp_path):
    with pytest.raises(DiskFull):
        with stop_when_full(tmp_path / "f", 3):
            raise OSError(errno.EDQUOT, "Disk quota exceeded")
    with pytest.raises(PermissionError):
        with stop_when_full(tmp_path / "f", 3):
            raise PermissionError(errno.EACCES, "Permission denied")


def test_disk_full_travels_from_a_worker_process_whole(tmp_path):
    full = DiskFull(tmp_path / "results.jsonl", 2048, 100).keeping("kept: 3 finished episode(s)")
    again = pickle.loads(pickle.dumps(full))
    assert type(again) is DiskFull and str(again) == str(full)
    assert "2.0 kB" in again.message and "100 B free" in again.message and again.hint.startswith("kept: 3")


def test_append_writes_one_line_after_another(tmp_path):
    append_bytes(tmp_path / "r.jsonl", b"a\n")
    append_bytes(tmp_path / "r.jsonl", b"b\n")
    assert (tmp_path / "r.jsonl").read_bytes() == b"a\nb\n"
