"""Tensor-only memory-mapped folders: what a dataset split or a checkpoint's state may hold on disk,
checked before tensordict reads it.

``TensorDict.load_memmap`` rebuilds whatever a folder's ``meta.json`` files describe, and a
non-tensor leaf (``NonTensorData``, a tensorclass) is read back with ``pickle``: a folder with an
added pickled leaf, its checksums regenerated, runs arbitrary code when loaded. Checksums catch
damage, not a hostile file. So every folder this package loads is first checked here against the
format it was written in, reading only JSON:

* every ``meta.json`` describes a plain ``TensorDict`` (no other class);
* each entry is a dense tensor of an allowed dtype with a ``<key>.memmap`` file, or (where the
  format has one) a nested ``TensorDict`` sub-folder, checked the same way;
* the keys are the format's (where it fixes them) and no other file or folder is present (a
  ``*.pickle`` file, a stray folder).

Anything else raises the caller's error naming the file; nothing is unpickled. Loaders then read
with ``allow_pickle=False`` where tensordict lets them (:meth:`DemoDataset.load
<upn_trl.data.storage.DemoDataset.load>`), as a second guard.

Examples:
    >>> import tempfile, pathlib, torch
    >>> from tensordict import TensorDict
    >>> root = pathlib.Path(tempfile.mkdtemp()) / "td"
    >>> _ = TensorDict({"x": torch.zeros(3)}, batch_size=[3]).memmap(root)
    >>> check_tensor_tree(root, dtypes={"x": "float32"}, error=ValueError)
    >>> check_tensor_tree(root, dtypes={"x": "int64"}, error=ValueError)
    Traceback (most recent call last):
    ...
    ValueError: .../td/meta.json: 'x' is torch.float32, the format stores int64
"""
from __future__ import annotations

import json
from collections.abc import Collection, Mapping
from pathlib import Path
from typing import Any

from tensordict import TensorDict
from tensordict.utils import _encode_key_for_filesystem

META_NAME = "meta.json"
TENSORDICT_TYPE = str(TensorDict)
"""``meta.json``'s ``_type`` of a plain TensorDict: the only class a loaded folder may name."""
_RESERVED = {"shape", "device", "_type"}
NUMERIC_DTYPES = frozenset({"float16", "bfloat16", "float32", "float64", "uint8", "int8", "int16", "int32", "int64",
                            "bool"})
"""Dtypes of a tensor that holds numbers (no object or string data)."""


def read_json(path: Path, error: type[Exception], what: str) -> Any:
    """The JSON at ``path``; ``error`` naming the file if it is unreadable."""
    try:
        return json.loads(path.read_text())
    except FileNotFoundError:
        raise error(f"{path}: missing") from None
    except (ValueError, UnicodeDecodeError) as failure:  # JSONDecodeError is a ValueError
        raise error(f"{path}: unreadable {what} ({type(failure).__name__}: {failure})") from None


def check_tensor_tree(folder: str | Path, *, dtypes: Mapping[str, str] | Collection[str], error: type[Exception],
                      nested: Mapping[str, Any] | None = None) -> None:
    """Checks that ``folder`` is a tensor-only memory-mapped TensorDict of the given format.

    Args:
        folder: the folder (``meta.json`` and its ``*.memmap`` files).
        dtypes: ``{key: dtype}`` (``"float32"``): exactly these tensor keys, each of its dtype; or a
            collection of dtypes any key may have (a state dict's ``tensor_00000000`` ...).
        error: raised with the file's path first.
        nested: ``{key: (dtypes, nested)}``, the sub-folders the format has (none by default).

    Raises:
        error: a ``meta.json`` that is unreadable or names another class, a non-tensor or nested
            entry the format does not have, a key, dtype or file that is not the format's.
    """
    folder = Path(folder)
    nested = dict(nested or {})
    meta_path = folder / META_NAME
    meta = read_json(meta_path, error, "tensordict metadata")
    if not isinstance(meta, dict) or meta.get("_type") != TENSORDICT_TYPE:
        kind = meta.get("_type") if isinstance(meta, dict) else type(meta).__name__
        raise error(f"{meta_path}: describes {kind!r}, not a plain TensorDict: not part of the format, refusing to load it")
    fixed_keys = isinstance(dtypes, Mapping)
    allowed_files = {META_NAME}
    found_tensors = set()
    for key, entry in meta.items():
        if key in _RESERVED:
            continue
        if not isinstance(entry, dict):
            raise error(f"{meta_path}: entry {key!r} is not a tensor description: not part of the format")
        if "type" in entry:
            if entry["type"] != "TensorDict" or key not in nested:
                raise error(f"{meta_path}: {key!r} is a {entry['type']!r} leaf, not a tensor: not part of the format, "
                            f"refusing to load it (a non-tensor leaf would be unpickled)")
            allowed_files.add(_encode_key_for_filesystem(key, robust=True))
            sub_dtypes, sub_nested = nested[key]
            check_tensor_tree(folder / _encode_key_for_filesystem(key, robust=True), dtypes=sub_dtypes, error=error,
                              nested=sub_nested)
            continue
        dtype = str(entry.get("dtype", "")).removeprefix("torch.")
        wanted = dtypes.get(key) if fixed_keys else (dtype if dtype in dtypes else None)
        if wanted is None:
            reason = "is not a key of the format" if fixed_keys else f"has dtype {entry.get('dtype')!r}, not a number's"
            raise error(f"{meta_path}: {key!r} {reason}: refusing to load it")
        if dtype != wanted:
            raise error(f"{meta_path}: {key!r} is {entry.get('dtype')}, the format stores {wanted}")
        if entry.get("is_nested", False):
            raise error(f"{meta_path}: {key!r} is a nested tensor: not part of the format")
        allowed_files.add(f"{_encode_key_for_filesystem(key, robust=True)}.memmap")
        found_tensors.add(key)
    if fixed_keys and set(dtypes) - found_tensors:
        raise error(f"{meta_path}: no {sorted(set(dtypes) - found_tensors)[0]!r} entry")
    for path in sorted(folder.iterdir()):
        if path.name not in allowed_files:
            raise error(f"{path}: not part of the format (not described by {META_NAME}): refusing to load it")
