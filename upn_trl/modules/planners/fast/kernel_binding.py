"""A checked binding of the fused kernels: each kernel is called with keyword arguments, by name,
and refuses what it was not built for instead of reading or writing outside a tensor.

The kernels' ctypes signatures are not written here: :func:`parse_prototypes` reads them from the
exported functions of ``gdp_kernels.c``, whose prototypes follow one form (see the file's header):
one parameter per line, each ``real_t*`` with a comment opening with its shape (``[H, B, D]``,
``[H + 1, B, D]``, ``[R, 1]``; "or NULL" where NULL is allowed; "scratch" for a work buffer this
binding allocates). At each call (:class:`Kernel`; or once, for a :class:`BoundCall` rerun on
the same buffers):

* every tensor must be a contiguous CPU tensor of the call's one dtype (float32 or float64, which
  picks the library), with exactly the shape its comment states;
* the dimensions (``H, B, D, E`` or ``R, E, A``) are read off the tensors and must agree between
  them; they, the GEMM (``blas``) and the thread count are passed by the binding, not the caller;
* arguments are keyword-only: a missing or unknown one raises ``TypeError``, as for any Python
  function.

Each error is one line naming the kernel and the argument.
"""
from __future__ import annotations

import ctypes
import re
from dataclasses import dataclass
from pathlib import Path

import torch

from upn_trl.modules.planners.fast.kernel_build import SOURCE, build_libraries, mkl_function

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
        unbound = [f"{kind} {n}" for kind, n, _ in params if kind not in _CTYPES or (kind == "void*" and n != "blas")]
        if unbound:
            raise ValueError(f"{name}: the binding passes tensors (real_t*), long, int, double and 'const void* blas' "
                             f"only, not {', '.join(unbound)}")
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


def _render(dim) -> str:
    return str(dim) if not isinstance(dim, tuple) else f"({dim[0]} + {dim[1]})"


def _render_shape(shape: tuple) -> str:
    return "(" + ", ".join(map(_render, shape)) + ("," if len(shape) == 1 else "") + ")"


class _Refused(Exception):
    """Raised inside a kernel's fast path; :meth:`Kernel.diagnose` then finds what is wrong."""


class BoundCall:
    """A kernel call whose arguments were checked once (:attr:`Kernel.bind`): calling it runs the
    kernel again on the same tensors, which it holds (so their memory stays theirs). For loops that
    rerun a kernel on buffers allocated once (test-time planning); the tensors' contents may change
    between calls, their shapes must not (nothing resizes them there)."""

    __slots__ = ("_function", "_arguments", "_tensors")

    def __init__(self, function, arguments: tuple, tensors: tuple):
        self._function, self._arguments, self._tensors = function, arguments, tensors

    def __call__(self) -> None:
        self._function(*self._arguments)


class Kernel:
    """One kernel: :attr:`call` runs it, called as ``call(name=tensor_or_number, ...)`` with every
    argument the caller gives (the tensors that are not scratch, and the numbers that are not
    dimensions), keyword-only; :attr:`bind` (also ``call.bind``) checks the same arguments and
    returns the call as a :class:`BoundCall`. See the module docstring for what is checked.

    Both are functions generated from the prototype (:attr:`source`): their checks are one
    expression over the arguments, about a microsecond per tensor. On any failure
    :meth:`diagnose` walks the arguments one by one and raises the error naming the first wrong one.

    Args:
        prototype (Prototype): what :func:`parse_prototypes` read.
        functions: the ctypes function of each dtype's library.
        blas: the GEMM of each dtype (an address, or None for the kernels' own loop).
        threads: the thread count (None: ``torch.get_num_threads()`` at each call), at most the rows.
    """

    def __init__(self, prototype: Prototype, functions: dict, blas: dict, threads: int | None):
        self.prototype = prototype
        self._functions = functions
        given = [p for p in prototype.tensors if not p.scratch]
        self._dtype_from = next(p.name for p in given if not p.nullable)
        self._binders = {}  # dimension -> (argument, axis): the first tensor stating it
        for p in given:
            for axis, dim in enumerate(p.shape):
                if isinstance(dim, str) and not p.nullable:
                    self._binders.setdefault(dim, (p.name, axis))
        self.source = self._fast_path_source()
        namespace = {"_functions": functions, "_blas": blas, "_threads": threads, "_Refused": _Refused,
                     "_Bound": BoundCall, "_diagnose": self.diagnose, "_empty": torch.empty,
                     "_get_num_threads": torch.get_num_threads}
        exec(compile(self.source, f"<kernel {prototype.name}>", "exec"), namespace)  # noqa: S102
        self.call, self.bind = namespace[prototype.name], namespace[f"bind_{prototype.name}"]
        self.call.kernel = self
        self.call.bind = self.bind

    def _fast_path_source(self) -> str:
        """The Python source of :attr:`call` and :attr:`bind`: bind the dimensions, check every
        argument in one expression, allocate the scratch, then call the C function with the
        parameters in C order (or return that call, bound)."""
        proto = self.prototype
        tensors = {p.name: p for p in proto.tensors}
        kinds = {name: kind for name, (_, kind) in proto.scalars.items()}
        arguments = [p.name for p in proto.tensors if not p.scratch] + list(proto.scalars)
        order = sorted(arguments, key=lambda name: tensors[name].index if name in tensors else proto.scalars[name][0])
        head = ["    try:", f"        dtype = {self._dtype_from}.dtype", "        function = _functions[dtype]"]
        head += [f"        {dim} = {name}.shape[{axis}]" for dim, (name, axis) in self._binders.items()]
        checks = []
        for name in order:
            if name in tensors:
                check = (f"{name}.dtype is dtype and {name}.is_cpu and {name}.shape == "
                         f"{_render_shape(tensors[name].shape)} and {name}.is_contiguous()")
                checks.append(f"({name} is None or {check})" if tensors[name].nullable else check)
            else:
                number = "(int, float)" if kinds[name] is float else "int"
                checks.append(f"isinstance({name}, {number}) and not isinstance({name}, bool)")
        head += ["        if not (" + "\n                and ".join(checks) + "):", "            raise _Refused",
                 "    except (_Refused, AttributeError, IndexError, KeyError, TypeError):",
                 f"        _diagnose({', '.join(f'{n}={n}' for n in order)})"]
        call = [None] * len(proto.argtypes)
        for p in proto.tensors:
            if p.scratch:
                head.append(f"    {p.name} = _empty({_render_shape(p.shape)}, dtype=dtype)")
            call[p.index] = f"None if {p.name} is None else {p.name}.data_ptr()" if p.nullable else f"{p.name}.data_ptr()"
        for name, (index, _) in proto.scalars.items():
            call[index] = name
        for dim, index in proto.dims.items():
            call[index] = dim
        if proto.blas is not None:
            call[proto.blas] = "_blas[dtype]"
        call[proto.threads] = f"max(1, min(_threads or _get_num_threads(), {proto.rows}))"
        signature = f"(*, {', '.join(order)}):"
        held = ", ".join(p.name for p in proto.tensors) + ","
        return "\n".join([f"def {proto.name}{signature}", *head,
                          "    function(" + ",\n             ".join(call) + ")", "",
                          f"def bind_{proto.name}{signature}", *head,
                          "    return _Bound(function, (" + ",\n                             ".join(call) + "),",
                          f"                  ({held}))", ""])

    def diagnose(self, **kwargs) -> None:
        """Raises the one-line error naming the first argument of ``kwargs`` the kernel refuses."""
        proto = self.prototype
        where = f"{proto.name}: argument"
        dtype = getattr(kwargs[self._dtype_from], "dtype", None)
        if dtype not in self._functions:
            raise TypeError(f"{where} {self._dtype_from!r} must be a tensor of "
                            f"{' or '.join(map(str, self._functions))}, got {dtype or type(kwargs[self._dtype_from])}")
        dims = {}
        for param in (p for p in proto.tensors if not p.scratch):
            tensor = kwargs[param.name]
            if tensor is None and param.nullable:
                continue
            if tensor is None:
                raise TypeError(f"{where} {param.name!r} is None; only "
                                f"{[p.name for p in proto.tensors if p.nullable]} may be")
            if not isinstance(tensor, torch.Tensor):
                raise TypeError(f"{where} {param.name!r} must be a tensor, got {type(tensor).__name__}")
            if tensor.dtype is not dtype:
                raise TypeError(f"{where} {param.name!r} is {tensor.dtype}; this call's tensors are {dtype} "
                                f"(from {self._dtype_from!r})")
            if not tensor.is_cpu:
                raise ValueError(f"{where} {param.name!r} is on {tensor.device}; the kernels run on the CPU")
            if tensor.dim() != len(param.shape):
                raise ValueError(f"{where} {param.name!r} has shape {list(tensor.shape)}; the kernel reads "
                                 f"{param.describe()}")
            for dim, size in zip(param.shape, tensor.shape):
                if isinstance(dim, str) and not param.nullable:
                    dims.setdefault(dim, size)  # the first tensor stating a dimension binds it
            expected = [d if isinstance(d, int) else dims[d] if isinstance(d, str) else dims[d[0]] + d[1]
                        for d in param.shape]
            if list(tensor.shape) != expected:
                bound = ", ".join(f"{d}={v}" for d, v in dims.items())
                raise ValueError(f"{where} {param.name!r} has shape {list(tensor.shape)}; the kernel reads "
                                 f"{param.describe()} = {expected} ({bound}, from the first tensor stating each)")
            if not tensor.is_contiguous():
                raise ValueError(f"{where} {param.name!r} is not contiguous (strides {tensor.stride()}); the kernel "
                                 f"reads its rows in order")
        for name, (_, kind) in proto.scalars.items():
            value = kwargs[name]
            if isinstance(value, bool) or not isinstance(value, (int, float) if kind is float else int):
                raise TypeError(f"{where} {name!r} must be {'a number' if kind is float else 'an int'}, got {value!r}")
        raise RuntimeError(f"{proto.name}: the fast path refused arguments the diagnosis accepts (a binding bug)")


class FusedKernelsUnavailable(RuntimeError):
    """``impl="fused"`` was asked for where the kernels cannot be built or loaded."""


class FusedKernels:
    """The compiled kernels, one function attribute per exported function of ``gdp_kernels.c``
    (``kernels.unroll(u=..., ...)``: :attr:`Kernel.call`; its ``.kernel`` is the :class:`Kernel`).

    Args:
        libraries: the library of each dtype (:func:`~.kernel_build.build_libraries`).
        blas (bool): run the GEMMs inside the kernels with torch's MKL ``?gemm_`` where torch
            exports it (False: the kernels' own loop, slower; tests use it).
        threads (int, optional): threads per call (default ``torch.get_num_threads()`` at each call).
    """

    def __init__(self, libraries: dict[torch.dtype, Path], *, blas: bool = True, threads: int | None = None):
        self.libraries, self.threads = dict(libraries), threads
        self.prototypes = parse_prototypes(SOURCE.read_text())
        loaded = {dtype: ctypes.CDLL(str(path)) for dtype, path in self.libraries.items()}
        names = {torch.float32: "sgemm_", torch.float64: "dgemm_"}
        self._blas = {dtype: mkl_function(names[dtype]) if blas else None for dtype in loaded}
        threads_local = mkl_function("MKL_Set_Num_Threads_Local") if any(self._blas.values()) else None
        for lib in loaded.values():
            # MKL one-threaded on each kernel thread. A library is shared by every instance, so one
            # without MKL's GEMM (blas=False) leaves the setting as it is instead of clearing it.
            lib.set_mkl_threads_local.argtypes, lib.set_mkl_threads_local.restype = [ctypes.c_void_p], None
            if threads_local is not None:
                lib.set_mkl_threads_local(threads_local)
        for name, prototype in self.prototypes.items():
            functions = {}
            for dtype, lib in loaded.items():
                function = getattr(lib, name)
                function.argtypes, function.restype = list(prototype.argtypes), None
                functions[dtype] = function
            setattr(self, name, Kernel(prototype, functions, self._blas, threads).call)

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
