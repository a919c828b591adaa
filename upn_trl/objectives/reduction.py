"""Masked means that stay exact when a batch is split across data-parallel ranks.

A masked mean ``Σ w·e / Σ w`` over one rank's shard is not the shard's share of the global batch's
mean: the shards hold different numbers of valid plan steps. DDP averages the ranks' gradients, so
each rank must divide its sum by the *global* weight divided by the number of ranks; then the
average over ranks is exactly ``Σ_all w·e / Σ_all w``, the loss one process at the whole batch
minimises. Inside :func:`sharded_batch` (entered by :func:`upn_trl.train.train` around a training
forward under ``torchrun``) :func:`masked_mean` all-reduces the weight for that; everywhere else
(one process, validation on rank 0 alone, tests) it is the plain masked mean.
"""
from __future__ import annotations

from contextlib import contextmanager
from contextvars import ContextVar
from collections.abc import Iterator

import torch
import torch.distributed as dist

__all__ = ["masked_mean", "sharded_batch"]

_SHARDED: ContextVar[bool] = ContextVar("upn_trl_sharded_batch", default=False)


@contextmanager
def sharded_batch() -> Iterator[None]:
    """Inside, the batch being reduced is this rank's shard of a batch split over every rank of
    the default process group (every rank must enter it for the same forward)."""
    token = _SHARDED.set(True)
    try:
        yield
    finally:
        _SHARDED.reset(token)


def masked_mean(weighted_sum: torch.Tensor, weight_sum: torch.Tensor) -> torch.Tensor:
    """``weighted_sum / weight_sum`` (``weight_sum`` at least 1), with ``weight_sum`` the global
    weight's per-rank share inside :func:`sharded_batch`.

    Examples:
        >>> import torch
        >>> float(masked_mean(torch.tensor(6.0), torch.tensor(3.0)))
        2.0
        >>> float(masked_mean(torch.tensor(0.0), torch.tensor(0.0)))    # nothing valid: zero, not NaN
        0.0
    """
    if _SHARDED.get() and dist.is_available() and dist.is_initialized():
        total = weight_sum.detach().clone()
        dist.all_reduce(total)
        return weighted_sum / (total.clamp_min(1.0) / dist.get_world_size())
    return weighted_sum / weight_sum.clamp_min(1.0)
