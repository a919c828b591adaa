"""Data-parallel training under ``torchrun``: which process this is, and what the ranks agree on.

    torchrun --standalone --nproc_per_node=2 -m upn_trl.train [overrides]

``torchrun`` starts the processes and sets ``RANK`` / ``WORLD_SIZE`` / ``LOCAL_WORLD_SIZE`` /
``MASTER_ADDR`` / ``MASTER_PORT``; :meth:`ProcessGroupRun.from_environment` joins the group (gloo
on CPU, NCCL on CUDA) and :class:`torch.nn.parallel.DistributedDataParallel` averages the gradients
during ``backward``. Without those variables (``python -m upn_trl.train``) it is one process and
every method here is a no-op, so the loop in :mod:`upn_trl.train` reads the same either way.

What each rank does (:func:`upn_trl.train.train`):

* every rank draws its own slice of the global batch ``trainer.batch_size`` from the curriculum
  sampler (``DemoSampler(rank=, world_size=)``: a pure function of ``(seed, update, rank)``);
  masked means divide by the global count's per-rank share (:mod:`upn_trl.objectives.reduction`),
  so the averaged gradient is the one batch ``B`` on one process would give;
* rank 0 alone collects missing demonstrations, holds the run folder's lock, logs, validates,
  writes checkpoints and evaluates; the others wait at a barrier after each of its writes, so none
  runs ahead while a file is half written, and a rank killed there loses nothing published;
* whether an update is skipped (non-finite) and whether Ctrl-C arrived are agreed by all ranks
  (:meth:`ProcessGroupRun.all_agree`), so they never take different branches around a collective.

Resume under ``torchrun --max-restarts=N``: a killed rank makes torchrun stop and restart the whole
group, and every rank starts again from rank 0's ``checkpoints/latest``, as one process would.
"""
from __future__ import annotations

import os
from collections.abc import Callable
from contextlib import AbstractContextManager, nullcontext
from dataclasses import dataclass
from typing import TypeVar

import torch
import torch.distributed as dist

from upn_trl.objectives.reduction import sharded_batch

__all__ = ["ProcessGroupRun"]

T = TypeVar("T")


@dataclass(frozen=True)
class ProcessGroupRun:
    """This process's place in a data-parallel run (``world_size == 1``: a plain single process).

    Attributes:
        rank: 0 .. world_size - 1; rank 0 writes everything.
        world_size: processes training together.
        local_world_size: of them, those on this machine (they share its cores).
    """

    rank: int = 0
    world_size: int = 1
    local_world_size: int = 1

    @classmethod
    def from_environment(cls, device: str = "cpu") -> "ProcessGroupRun":
        """Joins the process group torchrun's variables describe (gloo on CPU, NCCL on CUDA), or
        returns the single-process run when ``WORLD_SIZE`` is unset or 1."""
        world_size = int(os.environ.get("WORLD_SIZE", "1"))
        if world_size == 1:
            return cls()
        if not dist.is_initialized():
            backend = "nccl" if str(device).startswith("cuda") else "gloo"
            restart = int(os.environ.get("TORCHELASTIC_RESTART_COUNT", "0"))
            if restart and os.environ.get("TORCHELASTIC_USE_AGENT_STORE") == "True":
                # torchrun keeps one store across restarts and hands it to the workers: a restarted
                # group would read the dead attempt's addresses there and hang (pytorch#135712).
                # Each attempt gets its own keys instead.
                store = dist.TCPStore(os.environ["MASTER_ADDR"], int(os.environ["MASTER_PORT"]), world_size,
                                      is_master=False)
                dist.init_process_group(backend, store=dist.PrefixStore(f"upn_trl/attempt-{restart}", store),
                                        rank=int(os.environ["RANK"]), world_size=world_size)
            else:
                dist.init_process_group(backend)
        return cls(rank=dist.get_rank(), world_size=dist.get_world_size(),
                   local_world_size=int(os.environ.get("LOCAL_WORLD_SIZE", str(world_size))))

    @property
    def distributed(self) -> bool:
        return self.world_size > 1

    @property
    def is_main(self) -> bool:
        return self.rank == 0

    def threads_per_rank(self, num_threads: int) -> int:
        """``num_threads`` is the machine's budget: the ranks on one machine split it."""
        return max(1, int(num_threads) // self.local_world_size)

    def wrap(self, module: torch.nn.Module) -> torch.nn.Module:
        """``module`` inside ``DistributedDataParallel`` (its forward averages gradients across the
        ranks during backward); ``module`` itself for one process. DDP also broadcasts rank 0's
        parameters at construction, so every rank starts from the same weights."""
        if not self.distributed:
            return module
        return torch.nn.parallel.DistributedDataParallel(module)

    def main_first(self, work: Callable[[], T]) -> T:
        """``work()`` on rank 0, then, once it is done, on the other ranks: rank 0 collects or
        repairs what is on disk, the others then read it."""
        if self.is_main:
            result = work()
            self.barrier()
            return result
        self.barrier()
        return work()

    def sharded_forward(self) -> AbstractContextManager:
        """The context of a training forward on this rank's slice of the batch: masked means divide
        by the whole batch's count (:func:`upn_trl.objectives.reduction.sharded_batch`); nothing
        for one process."""
        return sharded_batch() if self.distributed else nullcontext()

    def barrier(self) -> None:
        if self.distributed:
            dist.barrier()

    def all_agree(self, flag: bool) -> bool:
        """True on every rank when ``flag`` is True on every rank (one tiny all-reduce)."""
        if not self.distributed:
            return bool(flag)
        value = torch.tensor([1 if flag else 0], dtype=torch.int32)
        dist.all_reduce(value, op=dist.ReduceOp.MIN)
        return bool(value.item())

    def any_rank(self, flag: bool) -> bool:
        """True on every rank when ``flag`` is True on any rank."""
        return not self.all_agree(not flag)

    def close(self) -> None:
        if self.distributed and dist.is_initialized():
            dist.destroy_process_group()
