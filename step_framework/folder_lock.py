"""One writer per folder: an OS lock on ``<folder>/.lock`` for as long as a command writes there.

``step-run``, ``step-sweep``, ``step-data`` and ``step-train`` hold it on their output folder
(only the main process: worker processes write through it and never lock). A second writer
stops at once with :class:`FolderBusy`, naming the process and the host that hold the lock. The
lock is ``flock(2)``, which the kernel drops when its process ends, however it ends: a killed
run never blocks the next one. The lock file holds its holder's pid, host and command, for
that message; it is removed when the lock is given back.

Within one process the lock is re-entrant: ``step-data`` holds its dataset folder across the
run and the assembly, and the run inside takes the same lock again.
"""

from __future__ import annotations

import fcntl
import json
import os
import socket
import time
from pathlib import Path
from types import TracebackType

from .errors import UserError

LOCK_FILE = ".lock"
#: How long a refused writer waits for the holder to have written who it is (s).
HOLDER_WAIT_S = 0.5

#: The folders this process holds: resolved path -> [lock file descriptor, depth].
_HELD: dict[Path, list[int]] = {}


class FolderBusy(UserError):
    """Another process is writing to the folder."""


class FolderLock:
    """The write lock of ``folder`` (created with its parents if missing; those are removed
    again on release when left empty).

    :param setting: the key that chose the folder, for the hint (``run.out_dir``, ``out_dir``)
    :param command: what this process is, for a refused writer's message (``step-run``)
    """

    def __init__(self, folder: str | Path, setting: str = "run.out_dir", command: str = "") -> None:
        self.folder = Path(folder)
        self.setting = setting
        self.command = command
        self._key: Path | None = None
        self._created: list[Path] = []

    def __enter__(self) -> FolderLock:
        return self.acquire()

    def __exit__(self, kind: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None) -> None:
        self.release()

    def acquire(self) -> FolderLock:
        """Take the lock, or raise :class:`FolderBusy` at once; a held lock is held again."""
        key = self.folder.resolve()
        if key in _HELD:
            _HELD[key][1] += 1
        else:
            _HELD[key] = [self._lock(), 1]
        self._key = key
        return self

    def release(self) -> None:
        if self._key is None:
            return
        key, self._key = self._key, None
        held = _HELD[key]
        held[1] -= 1
        if held[1]:
            return
        del _HELD[key]
        (self.folder / LOCK_FILE).unlink(missing_ok=True)  # still ours: a newcomer checks it locked this file
        os.close(held[0])
        for created in reversed(self._created):
            try:
                created.rmdir()
            except OSError:
                break  # not empty: the run wrote there

    def _lock(self) -> int:
        path = self.folder / LOCK_FILE
        while True:
            self._make_folder()
            try:
                fd = os.open(path, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o644)
            except FileNotFoundError:
                continue  # its last holder removed the folder as we opened: make it again
            except OSError as exc:
                raise UserError(f"cannot write the run folder {self.folder}: {exc.strerror or exc}",
                                hint=f"choose a writable folder with {self.setting}=...") from None
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                holder = _holder(fd)
                os.close(fd)
                raise self._busy(holder) from None
            if _is_file_at(fd, path):
                break
            os.close(fd)  # its holder removed that file as we opened it: lock the one there now
        record = {"pid": os.getpid(), "host": socket.gethostname(), "command": self.command,
                  "since": time.strftime("%Y-%m-%dT%H:%M:%S%z")}
        try:
            os.ftruncate(fd, 0)
            os.pwrite(fd, (json.dumps(record) + "\n").encode("utf-8"), 0)
        except OSError:
            pass  # only the message of a refused writer needs it; the lock holds without it
        return fd

    def _make_folder(self) -> None:
        if self.folder.exists() and not self.folder.is_dir():
            raise UserError(f"{self.setting} {self.folder} is a file", hint=f"choose a folder with {self.setting}=...")
        missing = []
        where = self.folder
        while not where.exists() and where != where.parent:
            missing.append(where)
            where = where.parent
        try:
            self.folder.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise UserError(f"cannot write the run folder {self.folder}: {exc.strerror or exc}",
                            hint=f"choose a writable folder with {self.setting}=...") from None
        self._created = self._created or list(reversed(missing))

    def _busy(self, holder: dict[str, object]) -> FolderBusy:
        pid, host = holder.get("pid", "?"), holder.get("host", "?")
        what = f"{holder['command']} " if holder.get("command") else ""
        since = f", since {holder['since']}" if holder.get("since") else ""
        return FolderBusy(
            f"{self.folder} is being written by another process: {what}pid {pid} on host {host}{since}",
            hint=f"two writers would record every episode twice: wait for it to end (or stop it: kill {pid} on "
            f"{host}), then continue with --resume; or write elsewhere with {self.setting}=...",
        )


def check_not_written(folder: str | Path, setting: str) -> None:
    """For a reader of ``folder`` (a dataset ``step-train`` reads): raise :class:`FolderBusy`
    while another process holds its write lock, since the folder may hold old and new files side
    by side until the writer ends. The check is a moment's shared lock: it never waits."""
    path = Path(folder) / LOCK_FILE
    if Path(folder).resolve() in _HELD:
        return  # this process writes it
    try:
        fd = os.open(path, os.O_RDONLY | os.O_CLOEXEC)
    except OSError:
        return  # no lock file: nobody writes there
    try:
        fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
    except BlockingIOError:
        holder = _holder(fd)
        what = f"{holder['command']} " if holder.get("command") else ""
        pid, host = holder.get("pid", "?"), holder.get("host", "?")
        raise FolderBusy(f"{setting}: {folder} is being written by another process: {what}pid {pid} on host {host}",
                         hint="wait for it to end: until then the folder may hold old and new files side by side") from None
    finally:
        os.close(fd)  # closing gives back the shared lock


def _is_file_at(fd: int, path: Path) -> bool:
    try:
        here, there = os.fstat(fd), os.stat(path)
    except FileNotFoundError:
        return False
    return (here.st_dev, here.st_ino) == (there.st_dev, there.st_ino)


def _holder(fd: int) -> dict[str, object]:
    """Who holds the lock, as the holder wrote it (it may be a moment behind its lock)."""
    deadline = time.monotonic() + HOLDER_WAIT_S
    while True:
        try:
            data = json.loads(os.pread(fd, 4096, 0).decode("utf-8"))
            if isinstance(data, dict):
                return data
        except (OSError, ValueError):
            pass
        if time.monotonic() > deadline:
            return {}
        time.sleep(0.02)
