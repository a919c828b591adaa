"""Demonstrations of several robots for one model: a dataset per robot, and a sampler whose batch
holds one sub-batch per robot (what :class:`~upn_trl.objectives.MultiRobotLoss` reads)."""
from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

from tensordict import TensorDict

from upn_trl.data.collect import ensure_dataset
from upn_trl.data.sampler import DemoSampler
from upn_trl.data.storage import DemoDataset, DemoSplit


class MultiRobotDataset:
    """One :class:`~upn_trl.data.DemoDataset` per robot, keyed by its task name; ``split(name)``
    gives robot name -> that robot's :class:`~upn_trl.data.DemoSplit`."""

    def __init__(self, datasets: Mapping[str, DemoDataset]):
        if not datasets:
            raise ValueError("a multi-robot dataset needs at least one robot's dataset")
        self.datasets = dict(datasets)

    def split(self, name: str) -> dict[str, DemoSplit]:
        return {robot: dataset.split(name) for robot, dataset in self.datasets.items()}

    def __len__(self) -> int:
        return sum(len(dataset) for dataset in self.datasets.values())


def ensure_robot_datasets(robots: Sequence[str], num_demos: int, num_val_demos: int, seed: int,
                          root: str | Path, *, workers: int = 1) -> MultiRobotDataset:
    """:func:`~upn_trl.data.ensure_dataset` for each robot, in ``<root>/<robot>`` (collected if
    missing, verified either way), every robot with the same counts and seed."""
    return MultiRobotDataset({robot: ensure_dataset(robot, num_demos, num_val_demos, seed, Path(root) / robot,
                                                    workers=workers) for robot in robots})


class MultiRobotSampler:
    """A :class:`~upn_trl.data.DemoSampler` per robot; batch ``k`` is a TensorDict with one
    sub-batch per robot (``batch[robot]``), ``batch_size`` samples split as evenly as the robots
    allow (the first robots take the remainder). Robot ``i``'s sampler draws from ``seed + i``, so
    batch ``k`` is a pure function of ``(seed, k)`` and the data, as a one-robot sampler's.

    Args:
        splits: robot name -> its :class:`~upn_trl.data.DemoSplit`.
        batch_size: samples per batch over all robots (at least one per robot).
        seed: base seed.
        sampler_kwargs: the :class:`~upn_trl.data.DemoSampler` arguments every robot shares
            (``max_horizon``, ``image_size``, the curriculum, ``rank`` / ``world_size`` ...).
    """

    def __init__(self, splits: Mapping[str, DemoSplit], *, batch_size: int, seed: int, **sampler_kwargs):
        if batch_size < len(splits):
            raise ValueError(f"batch_size={batch_size}: needs at least one sample for each of the {len(splits)} robots")
        share, extra = divmod(int(batch_size), len(splits))
        self.samplers = {robot: DemoSampler(split, batch_size=share + (i < extra), seed=seed + i, **sampler_kwargs)
                         for i, (robot, split) in enumerate(splits.items())}

    def sample(self, update_index: int) -> TensorDict:
        return TensorDict({robot: sampler.sample(update_index) for robot, sampler in self.samplers.items()}, [])

    def __repr__(self) -> str:
        return f"MultiRobotSampler({', '.join(f'{r}: {s.batch_size}' for r, s in self.samplers.items())})"


def demo_sampler(split: DemoSplit | Mapping[str, DemoSplit], **kwargs) -> DemoSampler | MultiRobotSampler:
    """The sampler of a split: a :class:`~upn_trl.data.DemoSampler`, or for a multi-robot dataset's
    split (robot name -> split) a :class:`MultiRobotSampler`."""
    if isinstance(split, Mapping):
        return MultiRobotSampler(split, **kwargs)
    return DemoSampler(split, **kwargs)
