"""Atomic file writes: every artefact (results JSON, GIFs, logs rewritten on resume) goes to a
temporary sibling first, is flushed to disk, and is renamed into place, so a kill or a power cut
leaves either the old file or the new one, never a truncated mix. Checkpoints and datasets are
folders and have their own publish steps (:mod:`upn_trl.checkpoint`, :mod:`upn_trl.data.storage`),
built on the same :func:`fsync`.
"""
from __future__ import annotations

import errno
import json
import os
import shutil
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Iterator


def fsync(path: str | Path) -> None:
    """Flushes a file (or a folder's entries) to disk."""
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def ensure_free_space(folder: str | Path, nbytes: int) -> None:
    """Raises ``OSError(ENOSPC)`` naming ``folder`` if its file system has less than ``nbytes`` (plus
    1 MiB) free: checked before a write through memory maps (checkpoints), which on a full disk
    would die with ``SIGBUS`` instead of raising."""
    free = shutil.disk_usage(folder).free
    if free < nbytes + 2**20:
        raise OSError(errno.ENOSPC, f"{free / 2**20:.1f} MiB free, {nbytes / 2**20:.1f} MiB needed", str(folder))


@contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """Yields a temporary path beside ``path``; once the block has written it, it is fsynced and
    renamed onto ``path``. If the block raises, the temporary file is removed and ``path`` is left
    as it was.

    The temporary name keeps ``path``'s suffix, for writers that choose a format by extension.

    Examples:
        >>> import tempfile, pathlib
        >>> target = pathlib.Path(tempfile.mkdtemp()) / "result.txt"
        >>> with atomic_path(target) as tmp:
        ...     _ = tmp.write_text("done")
        >>> target.read_text()
        'done'
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.stem}.{os.getpid()}.tmp{path.suffix}")
    try:
        yield tmp
        fsync(tmp)
        os.replace(tmp, path)
        fsync(path.parent)
    except OSError as error:
        if error.filename is None:  # a write() on a full disk names no file: name the one being written
            raise OSError(error.errno, error.strerror, str(path)) from error
        raise
    finally:
        tmp.unlink(missing_ok=True)


def write_text(text: str, path: str | Path) -> Path:
    """Writes ``text`` to ``path`` atomically."""
    with atomic_path(path) as tmp:
        tmp.write_text(text)
    return Path(path)


def write_json(results: dict[str, Any], path: str | Path) -> Path:
    """Writes ``results`` as indented JSON to ``path`` atomically."""
    return write_text(json.dumps(results, indent=2), path)
