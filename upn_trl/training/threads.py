"""Fewer torch threads while other processes keep cores busy, and the full count back when they stop.

On a 2-core machine a second busy process (even at nice 19) takes a core the training's OpenMP team
spins on: with libgomp's default wait policy each parallel region then waits for the thread that
lost its core, and an update ran 5.5x slower (README, "One busy neighbour"). One thread on the core
that is left runs at about that core's speed instead. :class:`ThreadGovernor` measures, every few
seconds, how much CPU time the rest of the machine used (``/proc/stat`` minus this process's own
``os.times()``), and sets ``torch.set_num_threads`` to the cores left, one core per busy process
(rounded up from 0.3 of a core). It changes the count only when two checks in a row agree, so that
a short burst (an ``ls``, a compile) does not flip it.

Determinism: on an idle machine the count never changes, and the same seed gives the same numbers.
When it changes, the run's rounding changes from there on, as a different ``num_threads`` would
(measured below). ``trainer.adapt_threads=false`` keeps ``num_threads`` fixed.
A virtual machine's steal time (``/proc/stat``'s ``steal``: the hypervisor running someone else
on this vCPU) does not count as busy. It used to: on this VM, otherwise idle, 0.04-0.45 of a core
was stolen (sampled every 5 s), and the governor dropped a 47-minute training run to one thread 7
times, so one seed no longer gave one set of weights on an idle machine. Steal comes in bursts
shorter than the two agreeing 5-second readings a change needs, and no other process here is
using the core, so a change would follow noise. Measured at the main job's update (one
forward and backward, batch 64, 84 px): the loss is bit-identical at 1 and 2 threads, the gradients
are not (44% of elements differ, by up to 1.5e-6: oneDNN's convolution weight gradient, the
LayerNorm scale and shift gradients and the latent dynamics' gradients through the planner reduce
in a thread-dependent order; with oneDNN off and the LayerNorm affine written out, only the
dynamics' still differ).

Where ``/proc/stat`` cannot be read (not Linux), the governor does nothing.

Examples:
    >>> readings = iter([(0.0, 0.0, 0.0), (10.0, 19.0, 10.0), (20.0, 38.0, 20.0), (30.0, 48.0, 30.0)])
    >>> governor = ThreadGovernor(2, cores=2, check_every_s=5.0, sample=lambda: next(readings),
    ...                           set_threads=lambda n: None)
    >>> [governor.check(now) for now in (0.0, 10.0, 20.0, 30.0)]
    [None, None, 1, None]
"""
from __future__ import annotations

import math
import os
import time
from collections.abc import Callable

import torch

Sample = Callable[[], "tuple[float, float, float] | None"]
"""``(wall seconds, busy CPU seconds of the whole machine, CPU seconds of this process)``."""

_TICKS_PER_S = os.sysconf("SC_CLK_TCK") if hasattr(os, "sysconf") else 100


def machine_sample() -> tuple[float, float, float] | None:
    """Now, the machine's busy CPU seconds since boot (``/proc/stat``: all but idle and iowait),
    and this process's CPU seconds (all its threads); None where ``/proc/stat`` is not readable."""
    try:
        with open("/proc/stat", encoding="ascii") as stat:
            fields = stat.readline().split()
    except OSError:
        return None
    if not fields or fields[0] != "cpu":
        return None
    own = os.times()
    return time.monotonic(), busy_ticks(fields) / _TICKS_PER_S, own.user + own.system


def busy_ticks(fields: list[str]) -> int:
    """The busy ticks of ``/proc/stat``'s ``cpu`` line split into fields: user, nice, system, irq and
    softirq; not idle, iowait, or a VM's steal time (see the module docstring).

    Examples:
        >>> busy_ticks("cpu 10 1 5 900 7 2 3 40 0 0".split())      # user nice system idle iowait irq softirq steal
        21
    """
    user, nice, system, _idle, _iowait, irq, softirq = (int(value) for value in fields[1:8])
    return user + nice + system + irq + softirq


def available_cores() -> int:
    """The cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        return os.cpu_count() or 1


class ThreadGovernor:
    """Keeps torch's thread count at the cores other processes leave free (see the module docstring).

    Args:
        num_threads: the count on an idle machine (``trainer.num_threads``), and the most it sets.
        cores: the cores this process may use (default :func:`available_cores`).
        check_every_s: seconds between two readings of the machine's CPU time.
        busy_share: a core counts as taken once other processes use this share of one.
        sample: the reading (default :func:`machine_sample`; tests pass their own).
        set_threads: what applies a new count (default ``torch.set_num_threads``).
    """

    def __init__(self, num_threads: int, *, cores: int | None = None, check_every_s: float = 5.0,
                 busy_share: float = 0.3, sample: Sample = machine_sample,
                 set_threads: Callable[[int], None] = torch.set_num_threads):
        self.max_threads = int(num_threads)
        self.threads = self.max_threads
        self.cores = int(cores or available_cores())
        self.check_every_s = float(check_every_s)
        self.busy_share = float(busy_share)
        self._sample = sample
        self._set_threads = set_threads
        self._last = None
        self._last_check = -math.inf
        self._pending: int | None = None
        self.others = 0.0
        """Cores the other processes used over the last interval (measured)."""

    def target(self, others: float) -> int:
        """Threads for a machine whose other processes use ``others`` cores."""
        taken = max(0, math.floor(others + 1.0 - self.busy_share))
        return max(1, min(self.max_threads, self.cores - taken))

    def check(self, now: float | None = None) -> int | None:
        """Reads the machine when ``check_every_s`` has passed; returns the new thread count when it
        changed it, else None. Cheap enough to call after every update."""
        now = time.monotonic() if now is None else now
        if now - self._last_check < self.check_every_s:
            return None
        self._last_check = now
        reading = self._sample()
        if reading is None:
            return None
        previous, self._last = self._last, reading
        if previous is None or reading[0] <= previous[0]:
            return None
        wall = reading[0] - previous[0]
        self.others = max(0.0, ((reading[1] - previous[1]) - (reading[2] - previous[2])) / wall)
        wanted = self.target(self.others)
        if wanted == self.threads:
            self._pending = None
            return None
        if self._pending != wanted:  # the first check that disagrees: wait for a second one
            self._pending = wanted
            return None
        self._pending = None
        self.threads = wanted
        self._set_threads(wanted)
        return wanted
