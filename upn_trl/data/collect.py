"""Collect expert demonstrations for a task and store them as a :class:`DemoDataset`.

The paper (supplementary, "Demo collection") rolls out a parametric expert per task and, where it
fails, *hindsight-renders* the rollout: the goal is moved to where the robot ended, so every stored
trajectory is a correct demonstration of reaching its (possibly relabelled) goal. Here the expert
and the relabelling are ``upn_trl.envs.expert_rollout`` (the poking task's demonstrations are its
pokes: ``upn_trl.envs.demonstrations``); this module draws the task layouts, runs the expert in chunks and writes the states, actions and layouts (no images) atomically to disk.
"""
from __future__ import annotations

import multiprocessing
import multiprocessing.connection
import os
import platform
import threading
from collections import deque
from concurrent.futures import ProcessPoolExecutor
from contextlib import contextmanager
from importlib.metadata import version
from pathlib import Path

import numpy as np
import torch
from tensordict import TensorDict
from tqdm.auto import tqdm

import upn_trl
from upn_trl.data.storage import DemoDataset, DemoWriter
from upn_trl.envs import demonstrations, task_joint_state, task_spec

DEFAULT_CHUNK_SIZE = 256
"""Demos per ``expert_rollout`` call (bounds memory; part of what the seed determines)."""

_SPLIT_STREAM = {"train": 0, "val": 1}

__all__ = ["DEFAULT_CHUNK_SIZE", "DatasetMismatchError", "collect_demos", "ensure_dataset"]


class DatasetMismatchError(ValueError):
    """An existing dataset folder holds a different dataset than the one asked for."""


def _expert_seed(seed: int, split: str, chunk_index: int) -> int:
    """Seed of one ``expert_rollout`` call, independent across (seed, split, chunk)."""
    return int(np.random.SeedSequence([seed, _SPLIT_STREAM[split], chunk_index]).generate_state(1)[0])


def _as_stored(task: str, rollout: TensorDict) -> TensorDict:
    """Convert an ``expert_rollout`` output (batch [n]) to the stored fields and dtypes."""
    qpos = rollout["qpos"].to(torch.float32)
    qvel = rollout["qvel"].to(torch.float32)
    return TensorDict(
        {
            "qpos": qpos,
            "qvel": qvel,
            "joint_state": task_joint_state(task, qpos, qvel),
            "action": rollout["action"].to(torch.float32),
            "length": rollout["length"].to(torch.int64),
            "success": rollout["success"].to(torch.bool),
            "final_distance": rollout["final_distance"].to(torch.float32),
            "layouts": rollout["layouts"],
        },
        batch_size=rollout.batch_size,
    )


def _created_by() -> dict[str, str]:
    """Versions of the code that wrote a dataset (recorded, not checked on load)."""
    packages = ("torch", "tensordict", "torchrl", "mujoco", "numpy")
    return {"upn_trl": upn_trl.__version__, **{name: version(name) for name in packages},
            "python": platform.python_version()}


def _collect_chunk(task: str, split: str, seed: int, chunk_index: int, start: int, size: int) -> dict[str, np.ndarray]:
    """One chunk's demos: its layouts (tasks ``start, ..., start + size - 1`` of the split) and the
    expert's rollouts, as stored, flattened to numpy arrays (:func:`_from_arrays` rebuilds them). A
    pure function of its arguments, so chunks may run anywhere; numpy, because torch would hand
    tensors between processes through shared-memory files, which a file-size limit or a small
    ``/dev/shm`` breaks."""
    demos = _as_stored(task, demonstrations(task, split, size, seed, start, _expert_seed(seed, split, chunk_index)))
    return {key: value.numpy() for key, value in demos.flatten_keys("/").items()}


def _from_arrays(arrays: dict[str, np.ndarray]) -> TensorDict:
    size = len(next(iter(arrays.values())))
    return TensorDict({key: torch.from_numpy(value) for key, value in arrays.items()}, batch_size=[size]).unflatten_keys("/")


def _init_worker() -> None:
    """A chunk worker: one thread (a worker per core: the experts are numpy and MuJoCo, one thread
    each), and gone when its parent is. A parent killed with SIGKILL runs no ``shutdown``, and an idle
    ``ProcessPoolExecutor`` worker would wait on its queue for ever (it holds the queue's write end
    itself, so it never reads end-of-file)."""
    torch.set_num_threads(1)
    parent = multiprocessing.parent_process()
    if parent is not None:
        threading.Thread(target=_exit_with, args=(parent.sentinel,), daemon=True, name="exit-with-parent").start()


def _exit_with(parent_sentinel: int) -> None:
    multiprocessing.connection.wait([parent_sentinel])  # ready once the parent has exited, however it ended
    os._exit(1)


def _chunks(executor, jobs, workers: int):
    """The chunks' demos in order: in this process, or on ``executor``'s workers with at most two
    chunks a worker in flight (an interrupted collection waits for those alone)."""
    if executor is None:
        yield from (_from_arrays(_collect_chunk(*job)) for job in jobs)
        return
    pending = deque()
    for job in jobs:
        pending.append(executor.submit(_collect_chunk, *job))
        if len(pending) >= 2 * workers:
            yield _from_arrays(pending.popleft().result())
    while pending:
        yield _from_arrays(pending.popleft().result())


def can_start_workers() -> bool:
    """Whether this process can start worker processes: not a daemonic one (``multiprocessing``
    pool workers may have no children), and not one whose default start method a spawned child
    cannot restore (a loky worker, where Hydra's joblib launcher runs its jobs: the child's start-up
    fails looking for the 'loky' context)."""
    return (not multiprocessing.current_process().daemon
            and multiprocessing.get_start_method(allow_none=True) in (None, "fork", "spawn", "forkserver"))


@contextmanager
def _worker_pool(workers: int):
    """Processes for the chunks (none for one worker, or where :func:`can_start_workers` says no:
    the data are the same bytes either way), stopped without the queued chunks on exit.
    Spawned, not forked: a fork of a process whose OpenMP team has run can hang in the child."""
    if workers == 1 or not can_start_workers():
        yield None
        return
    executor = ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("spawn"), initializer=_init_worker)
    try:
        yield executor
    finally:
        executor.shutdown(wait=True, cancel_futures=True)


def collect_demos(
    task: str,
    num_demos: int,
    num_val_demos: int,
    seed: int,
    out_dir: str | os.PathLike,
    chunk_size: int = DEFAULT_CHUNK_SIZE,
    progress: bool = True,
    workers: int = 1,
) -> Path:
    """Roll out the task's expert and write a dataset of demonstrations to ``out_dir``.

    Train demos use ``sample_layouts(task, "train", num_demos, seed)``, validation demos the
    disjoint ``"val"`` split. Each chunk of ``chunk_size`` layouts is one ``expert_rollout`` call
    with a seed derived from (seed, split, chunk index), so the same arguments give byte-identical
    data files.

    Args:
        task: task name, e.g. "point_fovg" (see ``upn_trl.envs.TASK_NAMES``).
        num_demos: number of training demos (>= 1).
        num_val_demos: number of validation demos (>= 0).
        seed: seed of the layouts and of the expert.
        out_dir: dataset folder to create; must not exist. Written atomically.
        chunk_size: demos per ``expert_rollout`` call.
        progress: show a tqdm progress bar.
        workers: processes that collect chunks side by side (one thread each; the data do not
            depend on it): the varying-obstacle tasks plan each layout's C-space anew.

    Returns:
        ``out_dir`` as an absolute :class:`~pathlib.Path`; open it with :meth:`DemoDataset.load`.

    Raises:
        FileExistsError: ``out_dir`` exists (a dataset is never overwritten).
        ValueError: unknown task or bad counts.

    Examples:
        >>> from upn_trl.data import collect_demos, DemoDataset
        >>> path = collect_demos("point_fovg", num_demos=16, num_val_demos=4, seed=0,
        ...                      out_dir="/tmp/point_demos")                    # doctest: +SKIP
        >>> DemoDataset.load(path).manifest["counts"]                            # doctest: +SKIP
        {'train': 16, 'val': 4}
    """
    spec = task_spec(task)
    if num_demos < 1 or num_val_demos < 0:
        raise ValueError(f"need num_demos >= 1 and num_val_demos >= 0, got {num_demos} and {num_val_demos}")
    if chunk_size < 1 or workers < 1:
        raise ValueError(f"need chunk_size >= 1 and workers >= 1, got {chunk_size} and {workers}")
    counts = {"train": num_demos, "val": num_val_demos}
    successes = {}
    with DemoWriter(out_dir) as writer, tqdm(
        total=num_demos + num_val_demos, desc=f"collect {task}", unit="demo", disable=not progress
    ) as bar, _worker_pool(workers) as executor:
        template = None
        for split, num in counts.items():
            num_success = 0
            jobs = [(task, split, seed, chunk_index, start, min(chunk_size, num - start))
                    for chunk_index, start in enumerate(range(0, num, chunk_size))]
            for (*_, start, _size), demos in zip(jobs, _chunks(executor, jobs, workers)):
                if template is None:
                    template = demos[0]
                if not writer.is_allocated(split):
                    writer.allocate(split, template, num)
                writer.write(split, start, demos)
                num_success += int(demos["success"].sum())
                bar.update(demos.batch_size[0])
            if not writer.is_allocated(split):  # an empty val split still gets its (empty) files
                writer.allocate(split, template, num)
            successes[split] = num_success
        manifest = {
            "task": task,
            "seed": seed,
            "chunk_size": chunk_size,
            "counts": counts,
            "expert_success_rate": {
                "train": successes["train"] / num_demos,
                "val": successes["val"] / num_val_demos if num_val_demos else None,
                "all": (successes["train"] + successes["val"]) / (num_demos + num_val_demos),
            },
            "robot": {
                "nq": spec.nq,
                "nv": spec.nv,
                "action_dim": spec.action_dim,
                "max_steps": int(template["action"].shape[0]),
            },
            "expert": expert_settings(task),
            "created_by": _created_by(),
        }
        return writer.commit(manifest)


#: What a manifest written before a setting was recorded means by its absence: the expert then
#: had neither the midpoint checks nor the split steps.
_EXPERT_BEFORE_SETTINGS = {"edge_checks": False, "split_steps": False}


def expert_settings(task: str) -> dict[str, bool]:
    """What of the expert's planner a dataset's manifest records, so that demos an earlier expert
    collected are not taken for this one's: whether its path's lattice steps were checked at
    their midpoints, and whether its tracker cut the long ones into pieces (both
    ``TaskSpec.planner_edge_checks``: the 4- and 5-link reachers)."""
    coarse = task_spec(task).planner_edge_checks
    return {"edge_checks": coarse, "split_steps": coarse}


def ensure_dataset(
    task: str,
    num_demos: int,
    num_val_demos: int,
    seed: int,
    out_dir: str | os.PathLike,
    chunk_size: int = DEFAULT_CHUNK_SIZE,
    progress: bool = True,
    workers: int = 1,
) -> DemoDataset:
    """Load the dataset at ``out_dir``, collecting it first if the folder does not exist.

    An existing folder is loaded and verified (checksums) and must hold exactly the requested
    dataset; a corrupt or different one raises instead of being overwritten. Returns the loaded
    :class:`DemoDataset` (its folder is ``.path``) so the caller does not verify it twice.

    Args:
        task, num_demos, num_val_demos, seed, out_dir, chunk_size, progress, workers: as in
            :func:`collect_demos`.

    Returns:
        The verified :class:`DemoDataset` at ``out_dir``.

    Raises:
        DatasetCorruptError, DatasetNotFoundError, DatasetFormatError: ``out_dir`` exists but is
            not a loadable dataset (e.g. a folder without manifest).
        DatasetMismatchError: ``out_dir`` holds a dataset of another task, seed, size or chunking.

    Examples:
        >>> ds = ensure_dataset("point_fovg", 16, 4, seed=0, out_dir="/tmp/point16")   # doctest: +SKIP
        >>> ds.path, len(ds.split("train"))                                           # doctest: +SKIP
        (PosixPath('/tmp/point16'), 16)
    """
    out_dir = Path(out_dir).absolute()
    if not out_dir.exists():
        collect_demos(task, num_demos, num_val_demos, seed, out_dir, chunk_size, progress, workers)
    dataset = DemoDataset.load(out_dir)
    wanted = {"task": task, "seed": seed, "counts": {"train": num_demos, "val": num_val_demos}, "chunk_size": chunk_size}
    found = {key: dataset.manifest.get(key) for key in wanted}
    if found != wanted:
        raise DatasetMismatchError(
            f"{out_dir}: holds a dataset with {found}, asked for {wanted}; "
            f"choose another out_dir or delete this one"
        )
    found_expert = {**_EXPERT_BEFORE_SETTINGS, **dataset.manifest.get("expert", {})}
    expert = expert_settings(task)
    if found_expert != expert:
        raise DatasetMismatchError(
            f"{out_dir}: its demos come from an expert with {found_expert}, this code's has "
            f"{expert}; delete the folder to collect them anew"
        )
    return dataset
