"""Fused CPU kernels for the per-step recursions of :mod:`upn_trl.modules.gdp_fast`.

Each recursion of the fast planner (the unroll, its adjoint, and the two reversed recursions of the
outer backward) does one small GEMM per step plus a dozen elementwise ops on ``[B, D]`` rows. On a
CPU those elementwise ops, not the GEMMs, are most of an update's time: each is a dispatch and a
pass over memory. Here each step's elementwise work is one C loop over the rows, so a step costs
one ATen GEMM and one kernel call; two more kernels do the outer backward's batched LayerNorm
statistics path over all steps at once. The math is exactly the torch ops' of ``gdp_fast``, which
stay beside them (GPUs, machines without a compiler); only the summation order differs.
``tests/modules/test_gdp_fast.py`` runs every equivalence test against the autograd reference
both ways and gradchecks the backward both ways.

The C source below is compiled once per machine with the system C compiler (``cc``, ~1 s) into
``$UPN_TRL_CACHE`` (default ``~/.cache/upn_trl``), keyed by a hash of the source, the flags and the
CPU, and written atomically, so concurrent processes share it. Without a compiler, or with
``UPN_TRL_FUSED_KERNELS=0``, :func:`kernels` returns ``None`` and ``gdp_fast`` keeps its torch-op
recursions (the same results, slower). ``-ffast-math`` lets gcc vectorise ``exp`` (glibc's libmvec)
and reassociate the row sums; no kernel tests for NaN or infinity, so NaNs still propagate.

All tensors are contiguous, on the CPU, of one dtype (float32 or float64); ``[B, D]`` row-major.
A mask is ``[B]`` of 0/1 in the same dtype (``None``: every row is valid).
"""
from __future__ import annotations

import ctypes
import hashlib
import os
import platform
import shutil
import subprocess
import tempfile
import warnings
from pathlib import Path

import torch

__all__ = ["kernels", "FusedKernels"]

_SOURCE = r"""
#include <math.h>
#include <stddef.h>

/* One macro body per dtype: T is float or double, EXP and SQRT its functions. */
#define KERNELS(T, SUF, EXP, SQRT)                                                                            \
/* Unroll step: z = pre + x W^T is given. LayerNorm statistics, n = (z - mean) r, h = gamma n + beta, \
   y = swish(h); x_next = m ? y : x; scale = swish'(h) gamma r m; d1 = swish'(h), d2 = swish''(h);   \
   x_next may not alias x. */ \
void unroll_step_##SUF(const T* z, const T* x, const T* gamma, const T* beta, double eps,            \
                       const T* mask, T* x_next, T* n, T* rstd, T* scale, T* d1, T* d2,             \
                       long B, long D) {                                                           \
  for (long b = 0; b < B; ++b) {                                                                   \
    const T* zr = z + b * D; const T* xr = x + b * D;                                              \
    T mean = 0, var = 0;                                                                           \
    for (long i = 0; i < D; ++i) mean += zr[i];                                                    \
    mean /= (T)D;                                                                                  \
    for (long i = 0; i < D; ++i) { T c = zr[i] - mean; var += c * c; }                             \
    var /= (T)D;                                                                                   \
    T r = (T)1 / SQRT(var + (T)eps);                                                               \
    rstd[b] = r;                                                                                   \
    T m = mask ? mask[b] : (T)1;                                                                   \
    T* restrict xn = x_next + b * D; T* restrict nr = n + b * D; T* restrict sr = scale + b * D;  \
    T* restrict d1r = d1 + b * D; T* restrict d2r = d2 + b * D;                                    \
    T gm = r * m;                                                                                  \
    _Pragma("omp simd")  /* vectorised, exp from libmvec: the rows never alias */                \
    for (long i = 0; i < D; ++i) {                                                                 \
      T nn = (zr[i] - mean) * r;                                                                   \
      T h = gamma[i] * nn + beta[i];                                                               \
      T s = (T)1 / ((T)1 + EXP(-h));                                                               \
      T om = (T)1 - s;                                                                             \
      T g1 = s * ((T)1 + h * om);                                                                  \
      nr[i] = nn;                                                                                  \
      xn[i] = h * s;                                                                               \
      sr[i] = g1 * gamma[i] * gm;                                                                  \
      d1r[i] = g1;                                                                                 \
      d2r[i] = s * om * ((T)2 + h * ((T)1 - (T)2 * s));                                            \
    }                                                                                              \
    if (m == (T)0) for (long i = 0; i < D; ++i) xn[i] = xr[i];  /* past the horizon: hold */       \
  }                                                                                                \
}                                                                                                  \
/* Adjoint step j: g = (step ? (mask ? (m ? step : g_prev) : step) : g_prev) is dL/dx_{j+1};      \
   gn = g scale_j, t = sum(gn n_j) / D, q = gn - n_j t. Writes g, q, t. */                         \
void adjoint_step_##SUF(const T* g_prev, const T* step, const T* mask, const T* scale, const T* n, \
                        T* g_out, T* q, T* t, long B, long D) {                                    \
  for (long b = 0; b < B; ++b) {                                                                   \
    const T* gp = g_prev ? g_prev + b * D : NULL; const T* st = step ? step + b * D : NULL;        \
    int take_step = st && (!mask || mask[b] != (T)0);                                              \
    const T* gr = take_step ? st : gp;                                                             \
    const T* sr = scale + b * D; const T* nr = n + b * D;                                          \
    T* go = g_out + b * D; T* qr = q + b * D;                                                      \
    T acc = 0;                                                                                     \
    for (long i = 0; i < D; ++i) { T gn = gr[i] * sr[i]; go[i] = gr[i]; qr[i] = gn; acc += gn * nr[i]; } \
    T tt = acc / (T)D;                                                                             \
    t[b] = tt;                                                                                     \
    for (long i = 0; i < D; ++i) qr[i] -= nr[i] * tt;                                              \
  }                                                                                                \
}                                                                                                  \
/* The adjoint reversed, step j (forward in time): qb = q_bar_j + g_bar W_c^T is given;           \
   rho = sum(qb n_j) / D, gn_bar = qb - n_j rho, new = gn_bar scale_j,                            \
   g_bar_out = (g_bar_prev && mask) ? (m ? new : g_bar_prev) : new. */                             \
void adjoint_reverse_step_##SUF(const T* qb, const T* n, const T* scale, const T* g_bar_prev,      \
                                const T* mask, T* gn_bar, T* rho, T* g_bar_out, long B, long D) {  \
  for (long b = 0; b < B; ++b) {                                                                   \
    const T* qr = qb + b * D; const T* nr = n + b * D; const T* sr = scale + b * D;                \
    T acc = 0;                                                                                     \
    for (long i = 0; i < D; ++i) acc += qr[i] * nr[i];                                             \
    T rh = acc / (T)D;                                                                             \
    rho[b] = rh;                                                                                   \
    int keep = g_bar_prev && mask && mask[b] == (T)0;                                              \
    T* gb = gn_bar + b * D; T* go = g_bar_out + b * D;                                             \
    const T* gp = g_bar_prev ? g_bar_prev + b * D : NULL;                                          \
    for (long i = 0; i < D; ++i) {                                                                 \
      T v = qr[i] - nr[i] * rh;                                                                    \
      gb[i] = v;                                                                                   \
      go[i] = keep ? gp[i] : v * sr[i];                                                            \
    }                                                                                              \
  }                                                                                                \
}                                                                                                  \
/* The unroll reversed, step j (backward in time): x_bar = (new ? (mask ? (m ? new : prev) : new)  \
   : prev) is dL/dx_{j+1}; e = z_stats_j + x_bar scale_j, tau = sum(x_bar scale_j n_j) / D,       \
   k = e - n_j tau. Writes x_bar and k. */                                                         \
void unroll_reverse_step_##SUF(const T* x_bar_prev, const T* new_, const T* mask, const T* z_stats, \
                               const T* scale, const T* n, T* x_bar_out, T* k, long B, long D) {  \
  for (long b = 0; b < B; ++b) {                                                                   \
    const T* xp = x_bar_prev ? x_bar_prev + b * D : NULL; const T* nw = new_ ? new_ + b * D : NULL; \
    int take_new = nw && (!mask || mask[b] != (T)0);                                               \
    const T* xr = take_new ? nw : xp;                                                              \
    const T* zs = z_stats + b * D; const T* sr = scale + b * D; const T* nr = n + b * D;           \
    T* xo = x_bar_out + b * D; T* kr = k + b * D;                                                  \
    T acc = 0;                                                                                     \
    for (long i = 0; i < D; ++i) { T xs = xr[i] * sr[i]; xo[i] = xr[i]; kr[i] = zs[i] + xs; acc += xs * nr[i]; } \
    T tau = acc / (T)D;                                                                            \
    for (long i = 0; i < D; ++i) kr[i] -= nr[i] * tau;                                             \
  }                                                                                                \
}                                                                                                  \
/* The outer backward's statistics path for all rows (steps x batch) at once, from the reversed   \
   adjoint: qb = gn_bar + n rho; n_bar = -(qb t + g scale rho); sb = gn_bar g m; tmp = sb swish';   \
   gamma_bar += tmp r (summed over rows); r_bar = sum(tmp gamma); h_bar = sb gamma r swish'';       \
   z_stats = LayerNorm input gradient of n_bar + h_bar gamma and r_bar (gdp_fast's                 \
   _layer_norm_input_grad). Writes h_bar and z_stats; adds into gamma_bar [D]. */                  \
void stats_backward_##SUF(const T* gn_bar, const T* n, const T* rho, const T* t, const T* g,        \
                          const T* scale, const T* d1, const T* d2, const T* rstd, const T* mask,   \
                          const T* gamma, T* h_bar, T* z_stats, T* gamma_bar, long R, long D) {     \
  for (long r = 0; r < R; ++r) {                                                                   \
    const long o = r * D;                                                                          \
    const T rh = rho[r], tt = t[r], rs = rstd[r], m = mask ? mask[r] : (T)1;                        \
    T r_bar = 0, sum_nb = 0, sum_nbn = 0;                                                          \
    for (long i = 0; i < D; ++i) {                                                                 \
      T gb = gn_bar[o + i], nn = n[o + i], gg = g[o + i];                                          \
      T nb = -((gb + nn * rh) * tt + gg * scale[o + i] * rh);                                      \
      T sb = gb * gg * m;                                                                          \
      T tmp = sb * d1[o + i];                                                                      \
      gamma_bar[i] += tmp * rs;                                                                    \
      r_bar += tmp * gamma[i];                                                                     \
      T hb = sb * gamma[i] * rs * d2[o + i];                                                       \
      h_bar[o + i] = hb;                                                                           \
      nb += hb * gamma[i];                                                                         \
      z_stats[o + i] = nb;                                                                         \
      sum_nb += nb; sum_nbn += nb * nn;                                                            \
    }                                                                                              \
    const T mean_nb = sum_nb / (T)D, proj = sum_nbn / (T)D, coef = r_bar * rs * rs / (T)D;          \
    for (long i = 0; i < D; ++i) {                                                                 \
      T nn = n[o + i];                                                                             \
      z_stats[o + i] = (z_stats[o + i] - mean_nb - nn * proj) * rs - nn * coef;                    \
    }                                                                                              \
  }                                                                                                \
}                                                                                                  \
/* After the reversed unroll, all rows: z_bar = k - mean(k); h_all = h_bar + x_bar swish' m;       \
   gamma_bar += h_all n, beta_bar += h_all (summed over rows). Writes z_bar. */                    \
void unroll_backward_finish_##SUF(const T* k, const T* x_bar, const T* d1, const T* mask,           \
                                  const T* h_bar, const T* n, T* z_bar, T* gamma_bar, T* beta_bar,  \
                                  long R, long D) {                                                \
  for (long r = 0; r < R; ++r) {                                                                   \
    const long o = r * D;                                                                          \
    const T m = mask ? mask[r] : (T)1;                                                             \
    T sum_k = 0;                                                                                   \
    for (long i = 0; i < D; ++i) sum_k += k[o + i];                                                \
    const T mean_k = sum_k / (T)D;                                                                 \
    for (long i = 0; i < D; ++i) {                                                                 \
      z_bar[o + i] = k[o + i] - mean_k;                                                            \
      T ha = h_bar[o + i] + x_bar[o + i] * d1[o + i] * m;                                          \
      gamma_bar[i] += ha * n[o + i];                                                               \
      beta_bar[i] += ha;                                                                           \
    }                                                                                              \
  }                                                                                                \
}

KERNELS(float, f32, expf, sqrtf)
KERNELS(double, f64, exp, sqrt)
"""

_FLAGS = ["-O3", "-march=native", "-ffast-math", "-fopenmp-simd", "-fPIC", "-shared"]
_NAMES = ("unroll_step", "adjoint_step", "adjoint_reverse_step", "unroll_reverse_step", "stats_backward",
          "unroll_backward_finish")
_SUFFIX = {torch.float32: "f32", torch.float64: "f64"}


def _cpu_id() -> str:
    """The CPU model and its instruction-set flags (the library is built with ``-march=native``)."""
    try:
        text = Path("/proc/cpuinfo").read_text()
    except OSError:
        text = platform.processor()
    lines = [line for line in text.splitlines() if line.startswith(("model name", "flags"))][:2]
    return platform.machine() + "-" + hashlib.sha256("\n".join(lines or [text]).encode()).hexdigest()[:8]


def _build(cache_dir: Path) -> Path:
    """The compiled library for this source, flags and CPU (compiled now if missing)."""
    compiler = shutil.which(os.environ.get("CC", "cc"))
    if compiler is None:
        raise OSError("no C compiler (cc) on PATH")
    key = hashlib.sha256("\0".join([_SOURCE, *_FLAGS, _cpu_id()]).encode()).hexdigest()[:16]
    path = cache_dir / f"gdp_kernels-{key}.so"
    if path.is_file():
        return path
    cache_dir.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=cache_dir) as tmp:
        src = Path(tmp) / "gdp_kernels.c"
        src.write_text(_SOURCE)
        out = Path(tmp) / path.name
        result = subprocess.run([compiler, *_FLAGS, str(src), "-o", str(out), "-lm"], capture_output=True, text=True)
        if result.returncode != 0:
            raise OSError(f"compiling the fused kernels failed: {result.stderr.strip()[-500:]}")
        os.replace(out, path)  # atomic: a concurrent process sees the whole library or none
    return path


class FusedKernels:
    """The compiled kernels, called on tensors (see the C source for each one's math)."""

    def __init__(self, library: Path):
        self.library = library
        lib = ctypes.CDLL(str(library))
        ptr, i64, f64 = ctypes.c_void_p, ctypes.c_long, ctypes.c_double
        arg_types = {
            "unroll_step": [ptr, ptr, ptr, ptr, f64, ptr, ptr, ptr, ptr, ptr, ptr, ptr, i64, i64],
            "adjoint_step": [ptr] * 8 + [i64, i64],
            "adjoint_reverse_step": [ptr] * 8 + [i64, i64],
            "unroll_reverse_step": [ptr] * 8 + [i64, i64],
            "stats_backward": [ptr] * 14 + [i64, i64],
            "unroll_backward_finish": [ptr] * 9 + [i64, i64],
        }
        self._fns = {}
        for name in _NAMES:
            for suffix in _SUFFIX.values():
                fn = getattr(lib, f"{name}_{suffix}")
                fn.argtypes, fn.restype = arg_types[name], None
                self._fns[name, suffix] = fn

    @staticmethod
    def supports(*tensors: torch.Tensor) -> bool:
        """True when every tensor is a contiguous CPU tensor of one supported dtype."""
        dtype = tensors[0].dtype
        return dtype in _SUFFIX and all(t.device.type == "cpu" and t.dtype == dtype and t.is_contiguous()
                                        for t in tensors)

    def fn(self, name: str, dtype: torch.dtype):
        """The raw ctypes function ``name`` for ``dtype`` (arguments: data pointers, or None for NULL)."""
        return self._fns[name, _SUFFIX[dtype]]


_loaded: FusedKernels | None = None
_failed = False


def kernels() -> FusedKernels | None:
    """The fused kernels, compiled on first use; ``None`` if they cannot be built here (warned once)
    or are switched off by ``UPN_TRL_FUSED_KERNELS=0``."""
    global _loaded, _failed
    if os.environ.get("UPN_TRL_FUSED_KERNELS", "1") == "0" or _failed:
        return None
    if _loaded is None:
        cache_dir = Path(os.environ.get("UPN_TRL_CACHE", Path.home() / ".cache" / "upn_trl"))
        try:
            _loaded = FusedKernels(_build(cache_dir))
        except OSError as error:
            _failed = True
            warnings.warn(f"fused planner kernels unavailable ({error}); gdp_fast uses torch ops", stacklevel=2)
            return None
    return _loaded
