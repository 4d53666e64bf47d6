"""Writing files so that a full disk is one clear stop.

Every write of the run folder goes through :func:`write_all`: a write that finds no space left
raises :class:`DiskFull`, a :class:`~step_framework.errors.UserError` naming the file, the bytes
it needed and the bytes free (the commands print it and exit 2). :func:`write_bytes` replaces a
file atomically and removes its temporary file when the write fails, so a full disk leaves no
``.<name>.<pid>.tmp`` behind.
"""

from __future__ import annotations

import errno
import os
import shutil
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from .errors import UserError

#: The errors that mean "no room": the disk is full, or the user's quota is.
NO_SPACE = frozenset({errno.ENOSPC, errno.EDQUOT})


def size_text(n: int) -> str:
    """``n`` bytes for people: ``512 B``, ``41.2 kB``, ``3.0 MB``."""
    for unit, scale in (("GB", 10**9), ("MB", 10**6), ("kB", 10**3)):
        if n >= scale:
            return f"{n / scale:.1f} {unit}"
    return f"{n} B"


class DiskFull(UserError):
    """No space left while writing ``path``; what was written before stays.

    :param needed: bytes the failed write needed
    :param free: bytes free on that file system when it failed (None: unknown)
    :param kept: what the stopped command kept, for the hint (the runner fills it in)
    """

    def __init__(self, path: str | Path, needed: int, free: int | None = None, kept: str = "") -> None:
        self.path, self.needed, self.free, self.kept = str(path), int(needed), free, kept
        free_text = "an unknown amount is free" if free is None else f"{size_text(free)} free"
        super().__init__(
            f"the disk is full: writing {path} needs {size_text(needed)}, and {free_text} there",
            hint=(f"{kept}; " if kept else "") + "free some space there, then continue with --resume",
        )

    def __reduce__(self) -> tuple[type, tuple[str, int, int | None, str]]:  # survives a worker process
        return type(self), (self.path, self.needed, self.free, self.kept)

    def keeping(self, kept: str) -> DiskFull:
        """The same stop, saying what was kept."""
        return DiskFull(self.path, self.needed, self.free, kept)


def free_bytes(path: str | Path) -> int | None:
    """Bytes free on the file system that holds ``path`` (or its nearest existing parent)."""
    where = Path(path).absolute()
    while not where.exists() and where != where.parent:
        where = where.parent
    try:
        return shutil.disk_usage(where).free
    except OSError:
        return None


@contextmanager
def stop_when_full(path: str | Path, needed: int) -> Iterator[None]:
    """Turn an ``OSError`` for no space inside the block into :class:`DiskFull` about ``path``."""
    try:
        yield
    except OSError as exc:
        if exc.errno not in NO_SPACE:
            raise
        raise DiskFull(path, needed, free_bytes(path)) from None


def write_all(fd: int, data: bytes, path: str | Path) -> None:
    """Write all of ``data`` to the open file ``fd`` (of ``path``)."""
    with stop_when_full(path, len(data)):
        written = 0
        while written < len(data):
            written += os.write(fd, data[written:])


def write_bytes(path: Path, data: bytes, durable: bool = True) -> None:
    """Replace ``path`` with ``data`` so that a reader never sees a half-written file; with
    ``durable`` the data is on disk before the call returns. A failed write leaves ``path`` as
    it was and no temporary file."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
    try:
        try:
            write_all(fd, data, path)
            if durable:
                with stop_when_full(path, len(data)):
                    os.fsync(fd)
        finally:
            os.close(fd)
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def append_bytes(path: Path, data: bytes) -> None:
    """Append ``data`` to ``path`` as one write, on disk before the call returns."""
    fd = os.open(path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
    try:
        write_all(fd, data, path)
        with stop_when_full(path, len(data)):
            os.fsync(fd)
    finally:
        os.close(fd)


def folder_bytes(folder: Path) -> int:
    """The bytes of the files under ``folder``."""
    total = 0
    for root, _, files in os.walk(folder):
        for name in files:
            try:
                total += os.lstat(os.path.join(root, name)).st_size
            except OSError:
                continue
    return total


def write_png(path: Path, image_bgr: object, params: tuple[int, ...] = ()) -> None:
    """Encode ``image_bgr`` (an OpenCV BGR array) as PNG and write it with :func:`write_bytes`
    (not durable): a frame that cannot be encoded or written raises, naming the file
    (``cv2.imwrite`` would only print ``libpng error`` and return False)."""
    import cv2

    try:
        ok, encoded = cv2.imencode(".png", image_bgr, list(params))
    except cv2.error as exc:
        raise OSError(f"cannot encode the image for {path} as PNG: {str(exc).strip()}") from None
    if not ok:
        raise OSError(f"cannot encode the image for {path} as PNG")
    write_bytes(path, encoded.tobytes(), durable=False)
