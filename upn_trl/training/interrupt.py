"""Ctrl-C in a training loop: finish the update under way, save ``latest``, stop with one line.

A ``KeyboardInterrupt`` raised wherever SIGINT lands (inside the optimiser step, half-way through
a checkpoint write) leaves the run's state between two updates. :func:`deferred_interrupt` turns the
first SIGINT into a flag that the loop reads at the end of each update, where its progress, RNG
states and logs are those a checkpoint records; the loop then saves ``latest`` and raises
:class:`TrainingInterruptedError` (``upn_trl.cli``: one ``error:`` line, exit status 130). A second
SIGINT interrupts at once, as usual.
"""
from __future__ import annotations

import signal
import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager

from upn_trl.cli import RunInterruptedError


class TrainingInterruptedError(RunInterruptedError):
    """SIGINT stopped the training loop after it saved ``latest``."""


@contextmanager
def deferred_interrupt() -> Iterator[Callable[[], bool]]:
    """For the block, the first SIGINT only sets a flag; yields a function that reads it.

    Outside the main thread (where Python delivers signals) nothing changes and the flag stays
    False.

    Examples:
        >>> import os, signal
        >>> with deferred_interrupt() as interrupted:
        ...     os.kill(os.getpid(), signal.SIGINT)
        ...     print(interrupted())
        True
    """
    if threading.current_thread() is not threading.main_thread():
        yield lambda: False
        return
    requested = False

    def on_sigint(signum, frame) -> None:
        nonlocal requested
        if requested:
            raise KeyboardInterrupt
        requested = True

    previous = signal.signal(signal.SIGINT, on_sigint)
    try:
        yield lambda: requested
    finally:
        signal.signal(signal.SIGINT, previous)
