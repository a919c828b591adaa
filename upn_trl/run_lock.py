"""One writer per output folder: an exclusive ``fcntl.flock`` held for the writer's lifetime.

Two runs on one ``out_dir`` would delete each other's half-written checkpoints, resume each other's
state (even with another config) or mix two datasets' files, so every writer (``upn_trl.train``,
``upn_trl.train_rl``, ``upn_trl.collect``, the experiment runners) holds :func:`hold_folder` on its
folder while it writes. The lock is on a small file (``<folder>/.lock``, or ``.<name>.lock`` beside a
folder that does not exist yet, such as a dataset published by a rename) that holds the owner's
PID. The kernel releases a ``flock`` when its process dies, so a ``kill -9`` leaves no stale lock:
the next run takes it at once. A second writer does not wait: it gets :class:`FolderBusyError`
(``upn_trl.cli``: one ``error:`` line naming the holder's PID, exit status 2).

The lock file is removed when the lock is released normally; one left by a killed process is
harmless (it is not locked) and is reused. A run that takes the lock checks that the file it locked
is still the one at the path (the holder may have removed it in between), so two runs can never
both believe they hold it.

Examples:
    >>> import tempfile, pathlib
    >>> out = pathlib.Path(tempfile.mkdtemp()) / "run"
    >>> with hold_folder(out):
    ...     try:
    ...         with hold_folder(out):
    ...             pass
    ...     except FolderBusyError as error:
    ...         print("refused")
    refused
"""
from __future__ import annotations

import errno
import fcntl
import os
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

LOCK_NAME = ".lock"
"""The lock file inside a folder that exists while it is written (a run's ``out_dir``)."""


class FolderBusyError(RuntimeError):
    """Another process holds the output folder's lock."""


def lock_path(folder: str | os.PathLike, *, beside: bool = False) -> Path:
    """The lock file of ``folder``: inside it, or ``beside`` it (``.<name>.lock`` in its parent)."""
    folder = Path(folder).absolute()
    return folder.parent / f".{folder.name}.lock" if beside else folder / LOCK_NAME


def _holder(path: Path) -> str:
    try:
        pid = path.read_text().strip()
    except OSError:
        pid = ""
    return f"PID {pid}" if pid.isdigit() else "a process that has not written its PID yet"


def _acquire(path: Path, folder: Path) -> int:
    while True:
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as error:
            os.close(fd)
            if error.errno not in (errno.EWOULDBLOCK, errno.EAGAIN):
                raise
            raise FolderBusyError(
                f"{folder}: in use by another run ({_holder(path)}, lock {path.name}); wait for it to finish "
                f"or choose another out_dir"
            ) from None
        try:
            same = os.stat(path).st_ino == os.fstat(fd).st_ino
        except FileNotFoundError:
            same = False
        if same:
            return fd
        os.close(fd)  # the holder removed the file between our open and our lock: lock the new one


@contextmanager
def hold_folder(folder: str | os.PathLike, *, beside: bool = False) -> Iterator[Path]:
    """Holds the exclusive lock of ``folder`` (created if missing, unless ``beside``) for the block.

    Args:
        folder: the output folder.
        beside: lock ``.<name>.lock`` in the parent instead, for a folder that is published by a
            rename and must not exist before (a dataset); the parent is created if missing.

    Yields:
        The lock file's path.

    Raises:
        FolderBusyError: another process holds the lock; the message names its PID.
    """
    folder = Path(folder).absolute()
    path = lock_path(folder, beside=beside)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd = _acquire(path, folder)
    try:
        os.ftruncate(fd, 0)
        os.write(fd, f"{os.getpid()}\n".encode())
        yield path
    finally:
        try:
            path.unlink(missing_ok=True)  # while still held: nobody can be using it
        except OSError:
            pass  # e.g. the folder became read-only; an unlocked file left behind is harmless
        os.close(fd)
