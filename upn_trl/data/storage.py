"""On-disk format of a demonstration dataset: an atomic writer and a verifying reader.

A dataset is a folder::

    <out_dir>/
      manifest.json        task, seed, counts, expert success rate, versions, sizes + sha256 of files
      train/               TensorDict memmap (``TensorDict.memmap_like`` / ``load_memmap``), batch [N]
        meta.json  qpos.memmap  qvel.memmap  action.memmap  joint_state.memmap  length.memmap ...
        layouts/ ...       the task layouts (``sample_layouts`` fields, after hindsight relabelling)
      val/                 same fields, batch [M]

Demonstrations are stored as simulator *states*, never images (40k reacher demos of 101 frames at
84x84 would be ~84 GB of pixels; their states are ~0.25 GB): images are rendered on the fly by
:class:`~upn_trl.data.DemoSampler`. Per demo, with ``L`` the rollout length:

* ``qpos`` float32 [L+1, nq], ``qvel`` float32 [L+1, nv], ``joint_state`` float32 [L+1, S]
  (the robot's proprioceptive input, :func:`upn_trl.envs.simulator.joint_state` of qpos and qvel),
* ``action`` float32 [L, A] (zero after ``length``), ``length`` int64 [] (valid transitions),
* ``success`` bool [] (the expert reached the original goal, i.e. before hindsight relabelling),
  ``final_distance`` float32 [],
* ``layouts`` the task layout the demo was rendered with (opaque to this package).

Writes are atomic: :class:`DemoWriter` fills a hidden temporary sibling folder and renames it onto
``out_dir`` with :func:`os.replace` only once every file and the manifest are written, so an
interrupted collection never leaves a folder at ``out_dir``. The manifest lists every file with its
size and sha256 (:mod:`upn_trl.checksums`, the protocol checkpoints use too), so
:meth:`DemoDataset.load` detects truncated or modified files.
"""
from __future__ import annotations

import os
import re
import shutil
import uuid
from contextlib import ExitStack
from pathlib import Path
from typing import Any

import torch
from tensordict import TensorDict

from upn_trl.checksums import read_manifest, verify_files, write_manifest
from upn_trl.run_lock import hold_folder
from upn_trl.tensor_files import NUMERIC_DTYPES, check_tensor_tree

FORMAT_VERSION = 2
"""Version of the folder layout above; bump it when a field's meaning or layout changes (2: the
reacher's ``joint_state`` holds ``(cos q, sin q, dq)``, see :func:`upn_trl.envs.simulator.joint_state`)."""

MANIFEST_NAME = "manifest.json"
SPLITS = ("train", "val")
SPLIT_DTYPES = {"qpos": "float32", "qvel": "float32", "joint_state": "float32", "action": "float32",
                "length": "int64", "success": "bool", "final_distance": "float32"}
"""The tensors of a split and their dtypes; ``layouts`` beside them holds numeric tensors of any name."""

__all__ = [
    "FORMAT_VERSION",
    "MANIFEST_NAME",
    "SPLITS",
    "DatasetNotFoundError",
    "DatasetCorruptError",
    "DatasetFormatError",
    "DemoWriter",
    "DemoSplit",
    "DemoDataset",
]


class DatasetNotFoundError(FileNotFoundError):
    """The dataset folder, its manifest, or a file the manifest lists does not exist."""


class DatasetCorruptError(ValueError):
    """A dataset file is truncated, modified or unreadable (size or sha256 differs from the manifest)."""


class DatasetFormatError(ValueError):
    """The dataset was written in a format version this code does not read."""


def _data_files(root: Path) -> list[Path]:
    """Every file under the split folders, as paths relative to ``root``, sorted."""
    files = []
    for split in SPLITS:
        split_dir = root / split
        if split_dir.is_dir():
            files.extend(p.relative_to(root) for p in split_dir.rglob("*") if p.is_file())
    return sorted(files, key=lambda p: p.as_posix())


def _reserve(file: Path) -> None:
    """Gives ``file`` its disk blocks now: on a full disk this raises ``ENOSPC`` naming the file,
    where writing through the memory map would later die with ``SIGBUS``."""
    size = file.stat().st_size
    if not size:
        return
    fd = os.open(file, os.O_RDWR)
    try:
        os.posix_fallocate(fd, 0, size)
    except OSError as error:
        raise OSError(error.errno, f"reserving {size} bytes for it", str(file)) from None
    finally:
        os.close(fd)


class DemoWriter:
    """Writes a dataset into a temporary sibling of ``out_dir`` and renames it into place on commit.

    Use it as a context manager: leaving the block without :meth:`commit` (an exception, Ctrl-C)
    deletes the temporary folder, and ``out_dir`` is never created. A process killed outright
    (SIGKILL, power loss) can leave the hidden ``.<name>.partial-*`` sibling behind, never a
    folder at ``out_dir``; the next writer of ``out_dir`` removes it.

    One writer at a time: the block holds the lock ``.<name>.lock`` beside ``out_dir``
    (:func:`upn_trl.run_lock.hold_folder`), so a second collection into the same folder is refused
    (:class:`~upn_trl.run_lock.FolderBusyError`) instead of racing the first, and any partial folder
    found while holding it is a dead writer's. The memory-mapped files are given their disk blocks
    when allocated (``posix_fallocate``), so a full disk is an ``OSError`` (``ENOSPC``) naming the
    file, never a ``SIGBUS`` in the middle of a write.

    Args:
        out_dir: final dataset folder; must not exist (datasets are never overwritten).

    Examples:
        >>> with DemoWriter(out_dir) as writer:                      # doctest: +SKIP
        ...     writer.allocate("train", first_chunk[0], num=1000)
        ...     writer.write("train", 0, first_chunk)
        ...     writer.commit({"task": "point_fovg", ...})
    """

    def __init__(self, out_dir: str | os.PathLike) -> None:
        self.out_dir = Path(out_dir).absolute()
        if self.out_dir.exists():
            raise FileExistsError(
                f"{self.out_dir}: already exists; datasets are never overwritten "
                f"(delete it or choose another out_dir)"
            )
        self.tmp_dir = self.out_dir.parent / f".{self.out_dir.name}.partial-{os.getpid()}-{uuid.uuid4().hex[:8]}"
        self._splits: dict[str, TensorDict] = {}
        self._committed = False
        self._held = ExitStack()

    def __enter__(self) -> "DemoWriter":
        with ExitStack() as stack:
            stack.enter_context(hold_folder(self.out_dir, beside=True))
            if self.out_dir.exists():
                raise FileExistsError(f"{self.out_dir}: written by another run meanwhile; datasets are never overwritten")
            for stale in self.out_dir.parent.glob(f".{self.out_dir.name}.partial-*"):
                shutil.rmtree(stale, ignore_errors=True)  # a killed writer's: we hold the lock
            self.tmp_dir.mkdir()
            self._held = stack.pop_all()
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        self._splits.clear()
        try:
            if not self._committed:
                shutil.rmtree(self.tmp_dir, ignore_errors=True)
        finally:
            self._held.close()

    def allocate(self, split: str, template: TensorDict, num: int) -> TensorDict:
        """Create the memory-mapped files of ``split`` for ``num`` demos shaped like ``template``.

        Args:
            split: "train" or "val".
            template: one demo (batch size []) whose fields, shapes and dtypes every demo shares.
            num: number of demos in the split.

        Returns:
            The memory-mapped TensorDict, batch [num]; fill it with :meth:`write`.
        """
        if split not in SPLITS:
            raise ValueError(f"unknown split {split!r}; splits are {SPLITS}")
        if template.batch_dims != 0:
            raise ValueError(f"template must be a single demo (batch size []), got {template.batch_size}")
        try:
            storage = template.expand(num).memmap_like(prefix=self.tmp_dir / split)
        except RuntimeError as error:  # torch.from_file's "unable to resize file <path> ...: <strerror> (<errno>)"
            found = re.search(r"file <(.+?)>.*: (.+) \((\d+)\)$", str(error))
            if found is None:
                raise
            raise OSError(int(found[3]), found[2], found[1]) from None
        for file in sorted((self.tmp_dir / split).rglob("*.memmap")):
            _reserve(file)
        self._splits[split] = storage
        return storage

    def is_allocated(self, split: str) -> bool:
        """Whether :meth:`allocate` was called for ``split``."""
        return split in self._splits

    def write(self, split: str, start: int, demos: TensorDict) -> None:
        """Write ``demos`` (batch [n]) into rows ``start:start+n`` of ``split``."""
        self._splits[split][start : start + demos.batch_size[0]] = demos

    def commit(self, manifest: dict[str, Any]) -> Path:
        """Checksum every file, write ``manifest.json`` (plus the file table) and rename into place.

        Args:
            manifest: dataset description; ``format_version`` and ``files`` are added here.

        Returns:
            ``out_dir``.
        """
        missing = [s for s in SPLITS if s not in self._splits]
        if missing:
            raise RuntimeError(f"{self.tmp_dir}: splits {missing} were never allocated")
        self._splits.clear()  # drop the memory maps before hashing and renaming
        # every file fsynced, then hashed (upn_trl.checksums), before the rename publishes them
        write_manifest(self.tmp_dir, MANIFEST_NAME, _data_files(self.tmp_dir),
                       fields={"format_version": FORMAT_VERSION, **manifest})
        if self.out_dir.exists():
            raise FileExistsError(f"{self.out_dir}: appeared while collecting; not overwriting it")
        os.replace(self.tmp_dir, self.out_dir)
        self._committed = True
        return self.out_dir


def _check_manifest_types(manifest: dict[str, Any], path: Path) -> None:
    """The manifest's fields that loading uses have the types the writer gives them."""
    counts = manifest["counts"]
    if not isinstance(manifest["task"], str):
        raise DatasetCorruptError(f"{path}: task={manifest['task']!r}, expected a task name")
    if not isinstance(counts, dict) or any(not isinstance(counts.get(s), int) or isinstance(counts.get(s), bool)
                                           or counts.get(s) < 0 for s in SPLITS):
        raise DatasetCorruptError(f"{path}: counts={counts!r}, expected {{'train': <int>, 'val': <int>}}")
    if not isinstance(manifest["files"], dict):
        raise DatasetCorruptError(f"{path}: files={type(manifest['files']).__name__}, expected the file table (an object)")


class DemoSplit:
    """One split ("train" or "val") of a :class:`DemoDataset`: memory-mapped demos of one task.

    Args:
        task: task name (``upn_trl.envs.get_task``), needed to render the stored states.
        name: "train" or "val".
        demos: TensorDict, batch [N], with the fields listed in :mod:`upn_trl.data.storage`.

    Examples:
        >>> train = DemoDataset.load("data/point_fovg-n1000-s0").split("train")   # doctest: +SKIP
        >>> len(train), train.demos["qpos"].shape                                  # doctest: +SKIP
        (1000, torch.Size([1000, 51, 2]))
    """

    def __init__(self, task: str, name: str, demos: TensorDict) -> None:
        self.task = task
        self.name = name
        self.demos = demos

    def __len__(self) -> int:
        return self.demos.batch_size[0]

    def __getitem__(self, index) -> TensorDict:
        return self.demos[index]

    def __repr__(self) -> str:
        return f"DemoSplit(task={self.task!r}, name={self.name!r}, num_demos={len(self)})"


class DemoDataset:
    """A verified, read-only demonstration dataset on disk (see :mod:`upn_trl.data.storage`).

    Build one with :meth:`load`. ``len(dataset)`` counts the demos of all splits;
    ``dataset.split("train")`` / ``dataset.split("val")`` give :class:`DemoSplit` objects.

    Examples:
        >>> from upn_trl.data import collect_demos, DemoDataset
        >>> path = collect_demos("point_fovg", num_demos=8, num_val_demos=2, seed=0,
        ...                      out_dir="/tmp/demo_example")                   # doctest: +SKIP
        >>> ds = DemoDataset.load(path)                                          # doctest: +SKIP
        >>> ds.task, len(ds), len(ds.split("val"))                               # doctest: +SKIP
        ('point_fovg', 10, 2)
    """

    def __init__(self, path: Path, manifest: dict[str, Any], splits: dict[str, DemoSplit]) -> None:
        self.path = path
        self.manifest = manifest
        self._splits = splits

    @property
    def task(self) -> str:
        return self.manifest["task"]

    def __len__(self) -> int:
        return sum(len(s) for s in self._splits.values())

    def split(self, name: str) -> DemoSplit:
        if name not in self._splits:
            raise ValueError(f"unknown split {name!r}; splits are {tuple(self._splits)}")
        return self._splits[name]

    def __repr__(self) -> str:
        counts = ", ".join(f"{k}={len(v)}" for k, v in self._splits.items())
        return f"DemoDataset(path='{self.path}', task={self.task!r}, {counts})"

    @classmethod
    def load(cls, path: str | os.PathLike, verify_checksums: bool = True) -> "DemoDataset":
        """Open the dataset at ``path`` after checking it against its manifest.

        Args:
            path: dataset folder written by :func:`~upn_trl.data.collect_demos`.
            verify_checksums: recompute every file's sha256 (about 1 s per GB). Sizes are always
                checked.

        Raises:
            DatasetNotFoundError: the folder, its manifest or a listed file is missing.
            DatasetFormatError: the manifest's format version is not :data:`FORMAT_VERSION`.
            DatasetCorruptError: a file's size or sha256 differs from the manifest, an unlisted
                file is present, the manifest or a split is unreadable or of the wrong types, or a
                split holds anything but the format's tensors (a pickled leaf is refused by name,
                never loaded).
        """
        root = Path(path).absolute()
        if not root.is_dir():
            raise DatasetNotFoundError(f"{root}: dataset folder does not exist")
        manifest_path = root / MANIFEST_NAME
        if not manifest_path.is_file():
            raise DatasetNotFoundError(
                f"{manifest_path}: missing; {root} is not a complete dataset (no manifest is written "
                f"until a collection finishes)"
            )
        manifest = read_manifest(manifest_path, DatasetCorruptError)
        version = manifest.get("format_version")
        if version != FORMAT_VERSION:
            raise DatasetFormatError(
                f"{manifest_path}: format version {version!r}, this upn_trl reads version "
                f"{FORMAT_VERSION}; re-collect the dataset"
            )
        for key in ("task", "counts", "files"):
            if key not in manifest:
                raise DatasetCorruptError(f"{manifest_path}: manifest has no {key!r} field")
        _check_manifest_types(manifest, manifest_path)
        verify_files(root, manifest_path, manifest["files"], corrupt_error=DatasetCorruptError,
                     missing_error=DatasetNotFoundError, check_sha256=verify_checksums, present=_data_files(root))
        splits = {}
        for name in SPLITS:
            # JSON only until the split is known to hold the format's tensors and nothing else: a
            # non-tensor leaf would be unpickled (tensor_files), and pickling stays off regardless.
            check_tensor_tree(root / name, dtypes=SPLIT_DTYPES, error=DatasetCorruptError,
                              nested={"layouts": (NUMERIC_DTYPES, None)})
            try:
                demos = TensorDict.load_memmap(root / name, allow_pickle=False)
            except Exception as error:  # tensordict raises several types for a malformed meta.json
                raise DatasetCorruptError(f"{root / name}: unreadable split ({type(error).__name__}: {error})") from None
            expected = manifest["counts"][name]
            if demos.batch_size != torch.Size([expected]):
                raise DatasetCorruptError(
                    f"{root / name}: {tuple(demos.batch_size)} demos, manifest says {expected}"
                )
            splits[name] = DemoSplit(manifest["task"], name, demos)
        return cls(root, manifest, splits)
