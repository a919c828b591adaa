"""How a CPU training process sets itself up: torch's thread count and glibc's allocator.

A training update allocates and frees the same tens of megabytes of activations every step. By
default glibc serves blocks above its (adaptive) mmap threshold with fresh ``mmap`` pages and
returns freed heap tops to the kernel, so every update first-touches new pages again; on these VMs
that costs about a tenth of an update. :func:`keep_freed_memory` makes it keep them, the same
settings :mod:`upn_trl.bench.run` gives its subprocesses through ``MALLOC_*_THRESHOLD_`` (from the
constants here).
"""
from __future__ import annotations

import ctypes
import ctypes.util

import torch

# mallopt parameters (glibc's malloc.h)
_M_TRIM_THRESHOLD = -1
_M_MMAP_THRESHOLD = -3
MMAP_THRESHOLD_BYTES = 32 * 2**20      # blocks above this still come from mmap (glibc's ceiling)
TRIM_THRESHOLD_BYTES = 2**31 - 1       # return a free heap top to the kernel only past 2 GiB


def malloc_environment() -> dict[str, str]:
    """The same settings as glibc's environment variables, for a subprocess started from a fresh interpreter."""
    return {"MALLOC_MMAP_THRESHOLD_": str(MMAP_THRESHOLD_BYTES), "MALLOC_TRIM_THRESHOLD_": str(TRIM_THRESHOLD_BYTES)}


def keep_freed_memory() -> bool:
    """Tells glibc to keep freed memory for reuse instead of handing it back to the kernel.

    Returns whether it could (False where the C library is not glibc; nothing changes then)."""
    name = ctypes.util.find_library("c")
    try:
        libc = ctypes.CDLL(name)
        mallopt = libc.mallopt
    except (OSError, AttributeError, TypeError):
        return False
    mallopt.argtypes = [ctypes.c_int, ctypes.c_int]
    mallopt.restype = ctypes.c_int
    return bool(mallopt(_M_MMAP_THRESHOLD, MMAP_THRESHOLD_BYTES)) and bool(mallopt(_M_TRIM_THRESHOLD, TRIM_THRESHOLD_BYTES))


def configure_cpu(num_threads: int) -> None:
    """torch at ``num_threads`` intra-op threads, and :func:`keep_freed_memory`."""
    torch.set_num_threads(int(num_threads))
    keep_freed_memory()
