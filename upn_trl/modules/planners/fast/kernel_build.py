"""Compiles ``gdp_kernels.c`` (shipped beside this file) into one shared library per dtype, cached.

The libraries are built with the system C compiler (``$CC``, default ``cc``; about 1-2 s) into
``$UPN_TRL_CACHE`` (default ``~/.cache/upn_trl``), keyed by a hash of the C source, the flags and
the CPU (they are built with ``-march=native``), and published atomically (compiled in a
temporary folder of the cache, then renamed), so concurrent processes share them and a killed
build leaves nothing half-written under a library's name.

OpenMP: the libraries are built with ``-fopenmp`` only when the compiler is GCC and torch runs GNU
OpenMP, so that ``libgomp.so.1`` resolves to the copy torch has loaded (one runtime, one thread
pool: the kernels' threads are torch's intra-op threads); otherwise with ``-fopenmp-simd`` (the
vectorisation pragmas only, one thread).
"""
from __future__ import annotations

import ctypes
import hashlib
import os
import platform
import shutil
import subprocess
import tempfile
from pathlib import Path

import torch

SOURCE = Path(__file__).with_name("gdp_kernels.c")
"""The kernels' C source, package data (``setup.cfg``: ``[options.package_data]``)."""

DTYPE_FLAGS = {torch.float32: [], torch.float64: ["-DREAL_DOUBLE"]}
"""The dtypes the kernels are built for and the flag that selects each one's ``real_t``."""

_FLAGS = ["-O3", "-march=native", "-ffast-math", "-fPIC", "-shared"]
if platform.machine().lower() in ("x86_64", "amd64"):
    # On AVX-512 CPUs use the full 512-bit vectors (gcc defaults to 256): the row loops' reductions
    # are latency-bound chains, half as long at 16 floats a vector. Elsewhere the flag is a no-op.
    _FLAGS.append("-mprefer-vector-width=512")


class KernelBuildError(OSError):
    """The kernels cannot be built here: no C compiler, or the compiler failed."""


def cache_dir() -> Path:
    """``$UPN_TRL_CACHE``, default ``~/.cache/upn_trl``."""
    return Path(os.environ.get("UPN_TRL_CACHE", Path.home() / ".cache" / "upn_trl"))


def _cpu_id() -> str:
    """The CPU model and its instruction-set flags (the library is built with ``-march=native``)."""
    try:
        text = Path("/proc/cpuinfo").read_text()
    except OSError:
        text = platform.processor()
    lines = [line for line in text.splitlines() if line.startswith(("model name", "flags"))][:2]
    return platform.machine() + "-" + hashlib.sha256("\n".join(lines or [text]).encode()).hexdigest()[:8]


def _torch_runs_libgomp() -> bool:
    """True when torch's intra-op threads are GNU OpenMP's, loaded in this process."""
    if "OpenMP" not in torch.__config__.parallel_info():
        return False
    try:
        return "libgomp" in Path("/proc/self/maps").read_text()
    except OSError:
        return False


def _openmp_flag(compiler: str) -> str:
    """``-fopenmp`` where the kernels' threads can be torch's own pool, else ``-fopenmp-simd``."""
    try:
        macros = subprocess.run([compiler, "-dM", "-E", "-x", "c", os.devnull], capture_output=True, text=True).stdout
    except OSError:
        macros = ""
    gcc = "__GNUC__" in macros and "__clang__" not in macros
    return "-fopenmp" if gcc and _torch_runs_libgomp() else "-fopenmp-simd"


def build_libraries(directory: Path | None = None) -> dict[torch.dtype, Path]:
    """The compiled library of each dtype in :data:`DTYPE_FLAGS` for this source, flags and CPU,
    compiled now (both at once) where missing from ``directory`` (default :func:`cache_dir`).

    Raises:
        KernelBuildError: no C compiler on ``PATH``, or the compilation failed (its last message).
    """
    directory = cache_dir() if directory is None else Path(directory)
    compiler = shutil.which(os.environ.get("CC", "cc"))
    if compiler is None:
        raise KernelBuildError(f"no C compiler ({os.environ.get('CC', 'cc')}) on PATH")
    source = SOURCE.read_text()
    flags = [*_FLAGS, _openmp_flag(compiler)]
    paths, missing = {}, {}
    for dtype, dtype_flags in DTYPE_FLAGS.items():
        key = hashlib.sha256("\0".join([source, *flags, *dtype_flags, _cpu_id()]).encode()).hexdigest()[:16]
        paths[dtype] = directory / f"gdp_kernels-{str(dtype).removeprefix('torch.')}-{key}.so"
        if not paths[dtype].is_file():
            missing[dtype] = dtype_flags
    if not missing:
        return paths
    directory.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=directory) as tmp:
        src = Path(tmp) / SOURCE.name  # the text that was hashed, even if the file changes meanwhile
        src.write_text(source)
        jobs = {dtype: subprocess.Popen([compiler, *flags, *dtype_flags, str(src), "-o",
                                         str(Path(tmp) / paths[dtype].name), "-lm"], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
                for dtype, dtype_flags in missing.items()}  # the dtypes compile side by side
        for dtype, job in jobs.items():
            _, stderr = job.communicate()
            if job.returncode != 0:
                raise KernelBuildError(f"compiling {SOURCE.name} for {dtype} failed: {stderr.strip()[-500:]}")
        for dtype in jobs:
            os.replace(Path(tmp) / paths[dtype].name, paths[dtype])  # atomic: the whole library or none
    return paths


def mkl_function(name: str) -> int | None:
    """The address of MKL's function ``name`` inside torch (``sgemm_`` / ``dgemm_``: the GEMM
    ``torch.mm`` runs), or None where torch is built without MKL or does not export it."""
    if not torch.backends.mkl.is_available():
        return None
    try:
        lib = ctypes.CDLL(str(Path(torch.__file__).parent / "lib" / "libtorch_cpu.so"))
        return ctypes.cast(getattr(lib, name), ctypes.c_void_p).value
    except (OSError, AttributeError):
        return None
