"""A checked binding of the fused kernels: each kernel is called with keyword arguments, by name,
and refuses what it was not built for instead of reading or writing outside a tensor.

The kernels' ctypes signatures are not written here: :func:`parse_prototypes` reads them from the
exported functions of ``gdp_kernels.c``, whose prototypes follow one form (see the file's header):
one parameter per line, each ``real_t*`` with a comment opening with its shape (``[H, B, D]``,
``[H + 1, B, D]``, ``[R, 1]``; "or NULL" where NULL is allowed; "scratch" for a work buffer this
binding allocates). At each call (:class:`Kernel`):

* every tensor must be a contiguous CPU tensor of the call's one dtype (float32 or float64, which
  picks the library), with exactly the shape its comment states;
* the dimensions (``H, B, D, E`` or ``R, E, A``) are read off the tensors and must agree between
  them; they, the GEMM (``blas``) and the thread count are passed by the binding, not the caller;
* a missing or unknown argument raises ``TypeError``, as for a Python function.

Each error is one line naming the kernel and the argument.
"""
from __future__ import annotations

import ctypes
import re
from dataclasses import dataclass
from pathlib import Path

import torch

from upn_trl.modules.planners.fast.kernel_build import build_libraries, mkl_function

__all__ = ["FusedKernels", "FusedKernelsUnavailable", "Kernel", "Prototype", "load_kernels", "parse_prototypes"]

_CTYPES = {"long": ctypes.c_long, "int": ctypes.c_int, "double": ctypes.c_double, "void*": ctypes.c_void_p,
           "real_t*": ctypes.c_void_p}
_FUNCTION = re.compile(r"^void (\w+)\((.*?)\) \{", re.S | re.M)
_DECLARATION = re.compile(r"(?:const\s+)?(real_t|void|long|double|int)\s*(\*?)\s*(\w+)")
_DIM = re.compile(r"(\d+)|(\w+)(?:\s*\+\s*(\d+))?")


@dataclass(frozen=True)
class TensorParam:
    """A ``real_t*`` parameter: its name, its position among the parameters, its shape (each entry
    an int, a dimension name, or ``(name, offset)`` for ``name + offset``), and whether it may be
    None (NULL) or is scratch (allocated by the binding)."""

    name: str
    index: int
    shape: tuple
    nullable: bool
    scratch: bool

    def describe(self) -> str:
        return "[" + ", ".join(f"{d[0]} + {d[1]}" if isinstance(d, tuple) else str(d) for d in self.shape) + "]"


@dataclass(frozen=True)
class Prototype:
    """One exported kernel, as :func:`parse_prototypes` reads it."""

    name: str
    argtypes: tuple
    tensors: tuple[TensorParam, ...]
    dims: dict[str, int]  # dimension name -> position of its ``long`` parameter
    scalars: dict[str, tuple[int, type]]  # the other numbers the caller passes -> (position, int or float)
    blas: int | None  # position of ``const void* blas`` (kernels with a GEMM inside)
    threads: int  # position of ``int threads``
    rows: str  # the dimension whose rows PARALLEL_ROWS splits over the threads


def _shape(comment: str) -> tuple:
    match = re.match(r"\s*\[([^\]]*)\]", comment)
    if match is None:
        raise ValueError("its comment must open with its shape, e.g. /* [H, B, D] ... */")
    shape = []
    for entry in (part.strip() for part in match.group(1).split(",")):
        dim = _DIM.fullmatch(entry)
        if dim is None:
            raise ValueError(f"cannot read the dimension {entry!r}")
        number, name, offset = dim.groups()
        shape.append(int(number) if number else (name, int(offset)) if offset else name)
    return tuple(shape)


def _parameters(text: str) -> list[tuple[str, str, str]]:
    """``(type, name, comment)`` per parameter, one line at a time: a line is one parameter and its
    comment, or parameters without comments (the dimensions, ``blas``, ``threads``)."""
    params = []
    for line in text.splitlines():
        comment = re.search(r"/\*(.*?)\*/", line)
        declarations = [d.strip() for d in re.sub(r"/\*.*?\*/", "", line).split(",") if d.strip()]
        if comment and len(declarations) != 1:
            raise ValueError(f"a commented line must declare one parameter: {line.strip()!r}")
        for declaration in declarations:
            match = _DECLARATION.fullmatch(declaration)
            if match is None:
                raise ValueError(f"cannot read the parameter {declaration!r}")
            base, pointer, name = match.groups()
            params.append((base + pointer, name, comment.group(1) if comment else ""))
    return params


def parse_prototypes(source: str) -> dict[str, Prototype]:
    """The kernels of a C source: every exported ``void name(...)`` with an ``int threads`` parameter.

    Raises:
        ValueError: a prototype that does not follow the form, naming the function and parameter.
    """
    kernels = {}
    matches = list(_FUNCTION.finditer(source))
    for number, match in enumerate(matches):
        name = match.group(1)
        try:
            params = _parameters(match.group(2))
        except ValueError as error:
            raise ValueError(f"{name}: {error}") from None
        names = [n for _, n, _ in params]
        if "threads" not in names:
            continue  # a setter (set_mkl_threads_local), not a kernel
        tensors = []
        for index, (kind, param, comment) in enumerate(params):
            if kind == "real_t*":
                try:
                    tensors.append(TensorParam(param, index, _shape(comment), nullable="or NULL" in comment,
                                               scratch="scratch" in comment))
                except ValueError as error:
                    raise ValueError(f"{name}: parameter {param}: {error}") from None
        used = {d if isinstance(d, str) else d[0] for p in tensors for d in p.shape if not isinstance(d, int)}
        stated = {d for p in tensors if not (p.scratch or p.nullable) for d in p.shape if isinstance(d, str)}
        dims = {n: i for i, (kind, n, _) in enumerate(params) if kind == "long" and n in used}
        body = source[match.end():matches[number + 1].start() if number + 1 < len(matches) else len(source)]
        rows = re.search(r"PARALLEL_ROWS\((\w+),", body)
        if used - set(dims) or used - stated or rows is None or rows.group(1) not in dims:
            raise ValueError(f"{name}: each dimension in a shape must be a long parameter that a tensor which is "
                             f"neither scratch nor nullable states, and PARALLEL_ROWS must split one of them "
                             f"(dimensions {sorted(used)}, parameters {names})")
        scalars = {n: (i, float if kind == "double" else int) for i, (kind, n, _) in enumerate(params)
                   if kind in ("long", "int", "double") and n not in dims and n != "threads"}
        kernels[name] = Prototype(name, tuple(_CTYPES[kind] for kind, _, _ in params), tuple(tensors), dims, scalars,
                                  names.index("blas") if "blas" in names else None, names.index("threads"),
                                  rows.group(1))
    return kernels


class Kernel:
    """One kernel, called as ``kernel(name=tensor_or_number, ...)`` with every argument the caller
    gives (the tensors that are not scratch, and the numbers that are not dimensions); see the
    module docstring for what is checked.

    Args:
        prototype (Prototype): what :func:`parse_prototypes` read.
        functions: the ctypes function of each dtype's library.
        blas: the GEMM of each dtype (an address, or None for the kernels' own loop).
        threads: the thread count (None: ``torch.get_num_threads()`` at each call), at most the rows.
    """

    def __init__(self, prototype: Prototype, functions: dict, blas: dict, threads: int | None):
        self.prototype, self._functions, self._threads = prototype, functions, threads
        tensors = prototype.tensors
        # (name, position, index among the tensors, nullable) of each tensor the caller gives
        self._given = tuple((p.name, p.index, k, p.nullable) for k, p in enumerate(tensors) if not p.scratch)
        self._scratch = tuple((p.index, k) for k, p in enumerate(tensors) if p.scratch)
        self._scalars = tuple((name, index, kind) for name, (index, kind) in prototype.scalars.items())
        self._accepted = {p.name for p in tensors if not p.scratch} | set(prototype.scalars)
        binders = {}  # dimension -> (argument, axis): the first tensor stating it
        for p in tensors:
            for axis, dim in enumerate(p.shape):
                if isinstance(dim, str) and not (p.nullable or p.scratch):
                    binders.setdefault(dim, (p.name, axis))
        self._dims = tuple(binders)
        self._binders = tuple(binders.values())
        self._dim_positions = tuple(prototype.dims[d] for d in self._dims)
        self._rows = self._dims.index(prototype.rows)
        self._dtype_from = next(name for name, _, _, nullable in self._given if not nullable)
        self._templates = {}  # dtype -> the argument list with the GEMM filled in
        for dtype in functions:
            template = [None] * len(prototype.argtypes)
            if prototype.blas is not None:
                template[prototype.blas] = blas[dtype]
            self._templates[dtype] = template
        self._shapes: dict[tuple, list[tuple]] = {}  # dimension values -> every tensor's shape

    def _expected(self, sizes: tuple) -> list[tuple]:
        dims = dict(zip(self._dims, sizes))

        def size(d):
            return d if isinstance(d, int) else dims[d] if isinstance(d, str) else dims[d[0]] + d[1]
        shapes = self._shapes[sizes] = [tuple(size(d) for d in p.shape) for p in self.prototype.tensors]
        return shapes

    def _refuse(self, name: str, tensor, dtype, sizes) -> None:
        """Raises the one-line error saying what is wrong with ``tensor`` as argument ``name``."""
        where = f"{self.prototype.name}: argument {name!r}"
        k, param = next((k, p) for k, p in enumerate(self.prototype.tensors) if p.name == name)
        if tensor is None:
            raise TypeError(f"{where} is None; only {[p.name for p in self.prototype.tensors if p.nullable]} may be")
        if not isinstance(tensor, torch.Tensor):
            raise TypeError(f"{where} must be a tensor, got {type(tensor).__name__}")
        if tensor.dtype is not dtype:
            raise TypeError(f"{where} is {tensor.dtype}; this call's tensors are {dtype} (from {self._dtype_from!r})")
        if not tensor.is_cpu:
            raise ValueError(f"{where} is on {tensor.device}; the kernels run on the CPU")
        if tensor.dim() != len(param.shape):
            raise ValueError(f"{where} has shape {list(tensor.shape)}; the kernel reads {param.describe()}")
        expected = self._expected(sizes)[k]
        if tensor.shape != expected:
            bound = ", ".join(f"{d}={v}" for d, v in zip(self._dims, sizes))
            raise ValueError(f"{where} has shape {list(tensor.shape)}; the kernel reads {param.describe()} = "
                             f"{list(expected)} ({bound}, from the first tensor stating each)")
        raise ValueError(f"{where} is not contiguous (strides {tensor.stride()}); the kernel reads its rows in order")

    def _sizes(self, kwargs, dtype) -> tuple:
        """The dimensions, read off the first tensor stating each (refusing one that cannot state it)."""
        sizes = []
        for name, axis in self._binders:
            tensor = kwargs[name]
            if not isinstance(tensor, torch.Tensor) or tensor.dim() <= axis:
                self._refuse(name, tensor, dtype, ())
            sizes.append(tensor.shape[axis])
        return tuple(sizes)

    def __call__(self, **kwargs) -> None:
        if kwargs.keys() != self._accepted:
            unknown, missing = sorted(kwargs.keys() - self._accepted), sorted(self._accepted - kwargs.keys())
            raise TypeError(f"{self.prototype.name}: " + (f"unexpected argument(s) {unknown}" if unknown
                                                          else f"missing argument(s) {missing}"))
        dtype = getattr(kwargs[self._dtype_from], "dtype", None)
        function = self._functions.get(dtype)
        if function is None:
            raise TypeError(f"{self.prototype.name}: argument {self._dtype_from!r} must be a tensor of "
                            f"{' or '.join(map(str, self._functions))}, got {dtype or type(kwargs[self._dtype_from])}")
        try:
            sizes = tuple(kwargs[name].shape[axis] for name, axis in self._binders)
        except (AttributeError, IndexError):
            sizes = self._sizes(kwargs, dtype)
        expected = self._shapes.get(sizes) or self._expected(sizes)
        args = self._templates[dtype].copy()
        for name, index, k, nullable in self._given:
            tensor = kwargs[name]
            if tensor is None and nullable:
                continue
            try:  # the fast path; anything else (None, not a tensor) is refused by _refuse
                ok = tensor.dtype is dtype and tensor.is_cpu and tensor.shape == expected[k] and tensor.is_contiguous()
            except AttributeError:
                ok = False
            if not ok or not isinstance(tensor, torch.Tensor):
                self._refuse(name, tensor, dtype, sizes)
            args[index] = tensor.data_ptr()
        scratch = [torch.empty(expected[k], dtype=dtype) for _, k in self._scratch]  # alive until the call returns
        for (index, _), tensor in zip(self._scratch, scratch):
            args[index] = tensor.data_ptr()
        for name, index, kind in self._scalars:
            value = kwargs[name]
            if isinstance(value, bool) or not isinstance(value, (int, float) if kind is float else int):
                raise TypeError(f"{self.prototype.name}: argument {name!r} must be "
                                f"{'a number' if kind is float else 'an int'}, got {value!r}")
            args[index] = value
        for index, size in zip(self._dim_positions, sizes):
            args[index] = size
        args[self.prototype.threads] = max(1, min(self._threads or torch.get_num_threads(), sizes[self._rows]))
        function(*args)
        del scratch


class FusedKernelsUnavailable(RuntimeError):
    """``impl="fused"`` was asked for where the kernels cannot be built or loaded."""


class FusedKernels:
    """The compiled kernels, one :class:`Kernel` attribute per exported function of
    ``gdp_kernels.c`` (``kernels.unroll(u=..., ...)``).

    Args:
        libraries: the library of each dtype (:func:`~.kernel_build.build_libraries`).
        blas (bool): run the GEMMs inside the kernels with torch's MKL ``?gemm_`` where torch
            exports it (False: the kernels' own loop, slower; tests use it).
        threads (int, optional): threads per call (default ``torch.get_num_threads()`` at each call).
    """

    def __init__(self, libraries: dict[torch.dtype, Path], *, blas: bool = True, threads: int | None = None):
        from upn_trl.modules.planners.fast.kernel_build import SOURCE

        self.libraries, self.threads = dict(libraries), threads
        self.prototypes = parse_prototypes(SOURCE.read_text())
        loaded = {dtype: ctypes.CDLL(str(path)) for dtype, path in self.libraries.items()}
        names = {torch.float32: "sgemm_", torch.float64: "dgemm_"}
        self._blas = {dtype: mkl_function(names[dtype]) if blas else None for dtype in loaded}
        threads_local = mkl_function("MKL_Set_Num_Threads_Local") if any(self._blas.values()) else None
        for lib in loaded.values():
            # MKL one-threaded on each kernel thread (a library is shared by every instance: a NULL
            # here would only let MKL thread inside the kernels again, never break them)
            lib.set_mkl_threads_local.argtypes, lib.set_mkl_threads_local.restype = [ctypes.c_void_p], None
            lib.set_mkl_threads_local(threads_local)
        for name, prototype in self.prototypes.items():
            functions = {}
            for dtype, lib in loaded.items():
                function = getattr(lib, name)
                function.argtypes, function.restype = list(prototype.argtypes), None
                functions[dtype] = function
            setattr(self, name, Kernel(prototype, functions, self._blas, threads))

    def variant(self, *, blas: bool = True, threads: int | None = None) -> "FusedKernels":
        """The same libraries with another GEMM or thread count."""
        return FusedKernels(self.libraries, blas=blas, threads=threads)


_loaded: FusedKernels | None = None
_failure: FusedKernelsUnavailable | None = None


def load_kernels() -> FusedKernels:
    """The fused kernels, compiled on first use (cached per machine) and loaded once per process.

    Raises:
        FusedKernelsUnavailable: they cannot be built here (no C compiler, a failed compile), with
            the reason; raised again at once on later calls (no second build attempt).
    """
    global _loaded, _failure
    if _loaded is None:
        if _failure is not None:
            raise _failure
        try:
            _loaded = FusedKernels(build_libraries())
        except OSError as error:  # KernelBuildError, or a library that does not load
            _failure = FusedKernelsUnavailable(f"the fused planner kernels cannot be built here: {error}")
            raise _failure from error
    return _loaded
