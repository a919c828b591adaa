"""Checksummed folders: a manifest of every file's size and sha256, and a verifier that names the
damaged file.

Checkpoints (:mod:`upn_trl.checkpoint`, manifest ``checksums.json``) and demonstration datasets
(:mod:`upn_trl.data.storage`, manifest ``manifest.json`` beside the dataset's description) are
both folders that are written once, published by a rename, and checked on every load. They share
this protocol; each passes its own error types, so a caller still catches
``CheckpointCorruptError`` or ``DatasetCorruptError``.

The manifest is a JSON object whose ``"files"`` entry maps each path (relative to the folder,
POSIX separators) to ``{"bytes": size, "sha256": hex digest}``; other entries are the owner's.

Examples:
    >>> import tempfile, pathlib
    >>> root = pathlib.Path(tempfile.mkdtemp())
    >>> _ = (root / "weights.bin").write_bytes(b"\\x00" * 8)
    >>> manifest = write_manifest(root, "checksums.json", ["weights.bin"])
    >>> manifest["files"]["weights.bin"]["bytes"]
    8
    >>> verify_files(root, root / "checksums.json", read_manifest(root / "checksums.json", ValueError)["files"],
    ...              corrupt_error=ValueError)
    >>> _ = (root / "weights.bin").write_bytes(b"\\x00" * 4)
    >>> verify_files(root, root / "checksums.json", manifest["files"], corrupt_error=ValueError)
    Traceback (most recent call last):
    ...
    ValueError: .../weights.bin: 4 bytes, checksums.json says 8 (truncated or overwritten)
"""
from __future__ import annotations

import hashlib
import json
from collections.abc import Iterable, Mapping
from pathlib import Path, PurePath
from typing import Any

from upn_trl.io import fsync


def sha256(path: str | Path) -> str:
    """The hex sha256 of the file at ``path``."""
    with open(path, "rb") as stream:
        return hashlib.file_digest(stream, "sha256").hexdigest()


def file_table(root: str | Path, files: Iterable[str | PurePath]) -> dict[str, dict[str, Any]]:
    """``{relative path: {"bytes", "sha256"}}`` of ``files`` (paths relative to ``root``).

    Each file is fsynced before it is hashed, so a crash after the folder is published cannot leave
    zero-filled pages behind the recorded checksums (a load then reports them, never uses them)."""
    root = Path(root)
    table = {}
    for rel in sorted(PurePath(f).as_posix() for f in files):
        fsync(root / rel)
        table[rel] = {"bytes": (root / rel).stat().st_size, "sha256": sha256(root / rel)}
    return table


def write_manifest(root: str | Path, name: str, files: Iterable[str | PurePath],
                   fields: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """Writes ``<root>/<name>``: ``fields`` plus ``"files"``, the :func:`file_table` of ``files``;
    returns what it wrote. The folder is expected to be a staging folder that is renamed into
    place afterwards (the manifest itself is not written atomically)."""
    manifest = {**(fields or {}), "files": file_table(root, files)}
    path = Path(root) / name
    path.write_text(json.dumps(manifest, indent=2, sort_keys=True) + "\n")
    fsync(path)
    return manifest


def read_manifest(path: str | Path, corrupt_error: type[Exception]) -> dict[str, Any]:
    """The manifest at ``path`` as a dict.

    Raises:
        corrupt_error: the file is not a JSON object; the message names the file.
    """
    path = Path(path)
    try:
        manifest = json.loads(path.read_text())
    except (ValueError, UnicodeDecodeError) as error:  # JSONDecodeError is a ValueError
        raise corrupt_error(f"{path}: unreadable manifest ({type(error).__name__}: {error})") from None
    if not isinstance(manifest, dict):
        raise corrupt_error(f"{path}: unreadable manifest (a JSON {type(manifest).__name__}, not an object)")
    return manifest


def _entries(listed: Any, manifest_path: Path, corrupt_error: type[Exception]) -> list[tuple[str, int, str]]:
    try:
        return sorted((str(rel), int(entry["bytes"]), str(entry["sha256"])) for rel, entry in listed.items())
    except (ValueError, KeyError, TypeError, AttributeError) as error:
        raise corrupt_error(f"{manifest_path}: unreadable file table ({type(error).__name__}: {error})") from None


def verify_files(root: str | Path, manifest_path: str | Path, listed: Any, *, corrupt_error: type[Exception],
                 missing_error: type[Exception] | None = None, check_sha256: bool = True,
                 present: Iterable[str | PurePath] | None = None) -> None:
    """Checks the folder ``root`` against ``listed``, a manifest's ``"files"`` table.

    Args:
        root: the folder.
        manifest_path: the manifest the table came from (named in the messages).
        listed: ``{relative path: {"bytes", "sha256"}}``.
        corrupt_error: raised for a malformed table, a size or sha256 that differs, an unlisted file.
        missing_error: raised for a listed file that does not exist (default ``corrupt_error``).
        check_sha256: recompute every file's sha256 (about 1 s per GB); sizes are always checked.
        present: if given, the files found in the folder (relative paths) that must all be listed.

    Raises:
        corrupt_error, missing_error: the message starts with the damaged file's path.
    """
    root, manifest_path = Path(root), Path(manifest_path)
    missing_error = missing_error or corrupt_error
    entries = _entries(listed, manifest_path, corrupt_error)
    for rel, size, digest in entries:
        file = root / rel
        if not file.is_file():
            raise missing_error(f"{file}: missing (listed in {manifest_path})")
        actual = file.stat().st_size
        if actual != size:
            raise corrupt_error(f"{file}: {actual} bytes, {manifest_path.name} says {size} (truncated or overwritten)")
        if check_sha256 and sha256(file) != digest:
            raise corrupt_error(f"{file}: sha256 differs from {manifest_path} (modified or damaged)")
    if present is not None:
        names = {rel for rel, _, _ in entries}
        unlisted = sorted(p for p in (PurePath(f).as_posix() for f in present) if p not in names)
        if unlisted:
            raise corrupt_error(f"{root / unlisted[0]}: file not listed in {manifest_path}")
