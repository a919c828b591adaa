"""What a checkpoint folder may hold, checked before anything but JSON is read from it.

:func:`upn_trl.checkpoint.save_components` writes ``manifest.json`` (torchrl's), ``checksums.json``
and one folder per component under ``components/``: a plain dict as ``value.json``
(``torchrl.json``), a module, optimiser or RNG state as ``state.json`` beside a ``state/`` folder of
numeric tensors (``torchrl.state_dict``). torchrl's loaders read other payloads too (a pickled
``state.pt``, objects with their own ``load``) and tensordict unpickles non-tensor leaves, so a
hostile folder with regenerated checksums could run code; :func:`check_format` refuses anything
but the format above by name. The stored config and progress are checked for the types the
trainers write, so a file that parses but holds the wrong types is one error naming it, not a crash
later.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any

from upn_trl.envs import ENV_NAMES
from upn_trl.tensor_files import NUMERIC_DTYPES, check_tensor_tree, read_json

CHECKSUMS_NAME = "checksums.json"
"""File inside each checkpoint directory: ``{"files": {relative path: {"bytes", "sha256"}}}``."""


class CheckpointCorruptError(ValueError):
    """A checkpoint file is missing, truncated, does not match its recorded checksum, or is not
    part of the checkpoint format."""


_ADAPTER_FILES = {"torchrl.state_dict": {"state.json", "state"}, "torchrl.json": {"value.json"}}
"""The component kinds :func:`save_components` writes (modules, optimisers, RNG states; plain dicts)
and the files of each."""


def check_format(path: str | Path) -> None:
    """Checks that the checkpoint folder ``path`` holds only what :func:`upn_trl.checkpoint.save_components` writes,
    reading nothing but JSON: its ``manifest.json`` and ``checksums.json``, and per component
    either ``value.json`` or a ``state.json`` beside a tensor-only ``state/`` folder
    (:func:`upn_trl.tensor_files.check_tensor_tree`).

    Raises:
        CheckpointCorruptError: naming the first file, folder or leaf that is not part of the format
            (another adapter such as a pickled ``state.pt``, a non-tensor leaf, an extra file).
    """
    path = Path(path)
    manifest_path = path / "manifest.json"
    manifest = read_json(manifest_path, CheckpointCorruptError, "checkpoint manifest")
    components = manifest.get("components") if isinstance(manifest, dict) else None
    if not isinstance(components, dict):
        raise CheckpointCorruptError(f"{manifest_path}: no component table (a 'components' object)")
    folders = {}
    for name, record in components.items():
        adapter = record.get("adapter") if isinstance(record, dict) else None
        where = record.get("path") if isinstance(record, dict) else None
        if adapter not in _ADAPTER_FILES:
            raise CheckpointCorruptError(f"{manifest_path}: component {name!r} is stored by {adapter!r}, which "
                                         f"upn_trl never writes: not part of the format, refusing to load it")
        if not isinstance(where, str) or Path(where).parent != Path("components") or Path(where).name in ("", ".", ".."):
            raise CheckpointCorruptError(f"{manifest_path}: component {name!r} at {where!r}, expected components/<name>")
        folders[Path(where).name] = (_ADAPTER_FILES[adapter], path / where)
    for root, expected in ((path, {"manifest.json", CHECKSUMS_NAME, "components"}), (path / "components", set(folders))):
        for entry in sorted(root.iterdir()):
            if entry.name not in expected:
                raise CheckpointCorruptError(f"{entry}: not part of the checkpoint format, refusing to load it")
    for expected, folder in folders.values():
        for entry in sorted(folder.iterdir()):
            if entry.name not in expected:
                raise CheckpointCorruptError(f"{entry}: not part of the checkpoint format, refusing to load it")
        if "state" in expected:
            read_json(folder / "state.json", CheckpointCorruptError, "state-dict schema")
            check_tensor_tree(folder / "state", dtypes=NUMERIC_DTYPES, error=CheckpointCorruptError)
        else:
            read_json(folder / "value.json", CheckpointCorruptError, "checkpoint value")


def component_file(path: Path, name: str) -> Path:
    """The JSON file of the checkpoint's component ``name`` (for messages)."""
    record = read_json(path / "manifest.json", CheckpointCorruptError, "checkpoint manifest")["components"].get(name, {})
    return path / str(record.get("path", f"components/?-{name}")) / "value.json"


def checked_progress(path: Path, progress: Any) -> dict[str, Any]:
    """A checkpoint's progress: a JSON object of numbers (updates, iterations, losses)."""
    if not isinstance(progress, dict) or not all(isinstance(v, (int, float)) and not isinstance(v, bool)
                                                 for v in progress.values()):
        raise CheckpointCorruptError(f"{component_file(path, 'progress')}: progress={progress!r}, expected an "
                                     f"object of numbers")
    return progress


def checked_policy_config(path: Path, config: Any) -> dict[str, Any]:
    """A policy checkpoint's config has the types :func:`upn_trl.checkpoint.save_checkpoint`'s callers
    give it: a known ``task``, positive ``image_size`` (and ``max_episode_steps``), a ``model`` config
    with a ``_target_``, a ``planner`` config or null."""
    file = component_file(path, "config")
    if not isinstance(config, dict):
        raise CheckpointCorruptError(f"{file}: a JSON {type(config).__name__}, expected the checkpoint's config (an object)")
    checks = {
        "task": (lambda v: v in ENV_NAMES, "a known task name"),
        "image_size": (_positive_int, "a positive integer"),
        "max_episode_steps": (lambda v: v is _ABSENT or _positive_int(v), "a positive integer"),
        "model": (lambda v: isinstance(v, dict) and isinstance(v.get("_target_"), str), "a model config (with _target_)"),
        "planner": (lambda v: v is None or isinstance(v, dict) and isinstance(v.get("_target_"), str),
                    "a planner config (with _target_) or null"),
    }
    for key, (valid, wanted) in checks.items():
        value = config.get(key, _ABSENT)
        if not valid(value):
            raise CheckpointCorruptError(f"{file}: {key}={'missing' if value is _ABSENT else repr(value)}, expected {wanted}")
    return config


_ABSENT = object()


def _positive_int(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool) and value >= 1
