"""Demonstrations: collection with the tasks' experts, verified on-disk storage, curriculum sampler.

Depends on ``upn_trl.envs`` only (images are rendered from stored states); knows no training.
"""
from upn_trl.data.collect import DEFAULT_CHUNK_SIZE, DatasetMismatchError, collect_demos, ensure_dataset
from upn_trl.data.sampler import DemoSampler
from upn_trl.data.storage import (
    FORMAT_VERSION,
    DatasetCorruptError,
    DatasetFormatError,
    DatasetNotFoundError,
    DemoDataset,
    DemoSplit,
)

__all__ = [
    "DEFAULT_CHUNK_SIZE",
    "FORMAT_VERSION",
    "DatasetCorruptError",
    "DatasetFormatError",
    "DatasetMismatchError",
    "DatasetNotFoundError",
    "DemoDataset",
    "DemoSampler",
    "DemoSplit",
    "collect_demos",
    "ensure_dataset",
]
