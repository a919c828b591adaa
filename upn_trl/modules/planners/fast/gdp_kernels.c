/* Fused CPU kernels for the recursions of GDP's hand-written adjoint
   (upn_trl/modules/planners/fast/: torch_ops.py states the same math as torch ops, fused_ops.py
   calls these).

   Each recursion of the fast planner (the unroll, its adjoint, and the two reversed recursions of
   the outer backward) does one small GEMM per step plus a dozen elementwise ops on [B, D] rows.
   Here one call runs a whole recursion: every step's GEMM and its elementwise work, fused into one
   loop over the rows; the reversed recursions also do the outer backward's LayerNorm statistics
   path and its finish, step by step while the rows are in cache. Only the summation order differs
   from the torch ops.

   Compiled once per dtype (-DREAL_DOUBLE: float64, else float32) into its own library, by
   kernel_build.py. kernel_binding.py reads the exported prototypes below to build each kernel's
   ctypes signature and to check every tensor it is given, so each prototype follows one form:
   one parameter per line, every real_t* parameter with a comment opening with its shape,
   "[H, B, D]" ("or NULL" where NULL is allowed; "scratch": a work buffer the binding allocates);
   the dimension parameters (long H, B, D, E or R, E, A) are filled from those shapes, and
   `blas` and `threads` by the binding. All tensors are contiguous, on the CPU, of one dtype,
   time-major [H, B, D]; per-row scalars [H, B, 1]; masks [H, B, 1] 0/1 in the same dtype.

   Threads: a sample's recursion never reads another sample's rows, so the rows named in
   PARALLEL_ROWS are split over threads that each run every step of their rows, with no
   synchronisation until the end. The GEMM inside is torch's MKL ?gemm_ where torch exports it,
   else a plain loop of the kernels' own. -ffast-math lets gcc vectorise exp (glibc's libmvec) and
   reassociate the row sums; no kernel tests for NaN or infinity, so NaNs still propagate. */

#ifdef REAL_DOUBLE
typedef double real_t;
#define EXP exp
#define SQRT sqrt
#else
typedef float real_t;
#define EXP expf
#define SQRT sqrtf
#endif

#include <math.h>
#include <stddef.h>
#include <stdlib.h>

/* MKL_Set_Num_Threads_Local (mkl_set_num_threads_local in mkl_service.h) when the GEMM is MKL's:
   each kernel thread runs its GEMMs on one MKL thread. (Inside a one-thread team, as for a batch of
   one, MKL would otherwise open a nested team of its own per call, which libgomp does not pool:
   ~60 us per GEMM.) */
typedef int (*mkl_threads_local_t)(int);
static mkl_threads_local_t mkl_threads_local = NULL;
void set_mkl_threads_local(void* fn) { mkl_threads_local = (mkl_threads_local_t)fn; }

/* Rows [b0, b1) of the batch for this thread: a sample's recursion never reads another sample's
   rows, so each thread runs every step of its own rows with no synchronisation. Built with
   -fopenmp only where that is the OpenMP runtime torch already runs (its own libgomp), so the
   threads are torch's intra-op threads; otherwise one thread. */
#ifdef _OPENMP
#include <omp.h>
#define PARALLEL_ROWS(B, threads)                                                                  \
  _Pragma("omp parallel num_threads(threads)") {                                                   \
    const int tid = omp_get_thread_num(), nt = omp_get_num_threads();                              \
    const long b0 = (B) * tid / nt, b1 = (B) * (tid + 1) / nt;                                     \
    const int mkl_previous = mkl_threads_local ? mkl_threads_local(1) : 0;
#else
#define PARALLEL_ROWS(B, threads) {                                                                \
    const int tid = 0; const long b0 = 0, b1 = (B); (void)tid;                                     \
    const int mkl_previous = mkl_threads_local ? mkl_threads_local(1) : 0;
#endif
#define END_PARALLEL_ROWS if (mkl_threads_local) mkl_threads_local(mkl_previous); }
/* The loops over a row's D (or E) entries are marked for vectorisation: inside the outlined
   parallel region gcc cannot prove the row pointers distinct, so it would not vectorise them
   (sums are reductions; -ffast-math lets them be reassociated anyway). */
#define DO_PRAGMA(...) _Pragma(#__VA_ARGS__)
#define SIMD DO_PRAGMA(omp simd)
#define SIMD_SUM(...) DO_PRAGMA(omp simd reduction(+:__VA_ARGS__))


/* C[m, n] = A[m, k] B[k, n] + beta C (beta 0 or 1), all row-major and contiguous. `blas` is the BLAS
   ?gemm_ (Fortran ABI, column-major: the row-major product is computed as C^T = B^T A^T) or NULL
   for the loop below. */
typedef void (*blas_gemm_t)(const char*, const char*, const int*, const int*, const int*, const real_t*,
                            const real_t*, const int*, const real_t*, const int*, const real_t*, real_t*,
                            const int*);
static void gemm(const void* blas, long m, long n, long k, const real_t* A, const real_t* B, real_t beta,
                 real_t* C) {
  if (m <= 0) return;
  if (blas) {
    const int M = (int)m, N = (int)n, K = (int)k;
    const real_t one = 1;
    ((blas_gemm_t)blas)("N", "N", &N, &M, &K, &one, B, &N, A, &K, &beta, C, &N);
    return;
  }
  for (long i = 0; i < m; ++i) {
    real_t* restrict c = C + i * n;
    if (beta == (real_t)0) for (long j = 0; j < n; ++j) c[j] = 0;
    for (long p = 0; p < k; ++p) {
      const real_t a = A[i * k + p];
      const real_t* restrict b = B + p * n;
      _Pragma("omp simd")
      for (long j = 0; j < n; ++j) c[j] += a * b[j];
    }
  }
}

/* C[m, n] += A[k, m]^T B[k, n], row-major and contiguous: a weight gradient summed over k rows. */
static void gemm_tn_acc(const void* blas, long m, long n, long k, const real_t* A, const real_t* B, real_t* C) {
  if (k <= 0) return;
  if (blas) {  /* column-major: C^T += B^T A */
    const int M = (int)m, N = (int)n, K = (int)k;
    const real_t one = 1;
    ((blas_gemm_t)blas)("N", "T", &N, &M, &K, &one, B, &N, A, &M, &one, C, &N);
    return;
  }
  for (long p = 0; p < k; ++p)
    for (long i = 0; i < m; ++i) {
      const real_t a = A[p * m + i];
      real_t* restrict c = C + i * n;
      const real_t* restrict b = B + p * n;
      SIMD for (long j = 0; j < n; ++j) c[j] += a * b[j];
    }
}

/* One row of y = swish(LN(z)) given LN's statistics (mean, r): n = (z - mean) r, h = gamma n + beta,
   y = swish(h), d1 = swish'(h), d2 = swish''(h), scale = swish'(h) gamma g (g = r, times the row's
   mask in the unroll). n may be z itself: each entry is read before it is written. */
static inline void ln_swish_row(const real_t* z, real_t mean, real_t r, real_t g, const real_t* gamma,
                                const real_t* beta, long D, real_t* n, real_t* y, real_t* scale, real_t* d1,
                                real_t* d2) {
  SIMD for (long i = 0; i < D; ++i) {  /* exp from libmvec */
    const real_t nn = (z[i] - mean) * r;
    const real_t h = gamma[i] * nn + beta[i];
    const real_t s = (real_t)1 / ((real_t)1 + EXP(-h));
    const real_t om = (real_t)1 - s;
    const real_t g1 = s * ((real_t)1 + h * om);
    n[i] = nn;
    y[i] = h * s;
    scale[i] = g1 * gamma[i] * g;
    d1[i] = g1;
    d2[i] = s * om * ((real_t)2 + h * ((real_t)1 - (real_t)2 * s));
  }
}

/* The unroll, forward in time, rows [b0, b1) of every step. x[0] = x0 is given; per step j:
   z = x_j W_x^T + u_j W_u^T + b (w_x_t = W_x^T [D, D], u [H, B, E] the action encodings,
   w_u_t = W_u^T [E, D]); LayerNorm statistics, n = (z - mean) r, h = gamma n + beta, y = swish(h);
   x_{j+1} = m ? y : x_j; scale = swish'(h) gamma r m; d1 = swish'(h), d2 = swish''(h). */
void unroll(const real_t* u,        /* [H, B, E] the action encodings u_j */
            const real_t* w_u_t,    /* [E, D] W_u^T */
            const real_t* bias,     /* [D] b */
            const real_t* w_x_t,    /* [D, D] W_x^T */
            const real_t* gamma,    /* [D] the LayerNorm's scale */
            const real_t* beta,     /* [D] the LayerNorm's shift */
            double eps,
            const real_t* masks,    /* [H, B, 1] 0/1 per step and row, or NULL: every row valid */
            long hmin,              /* every row is valid before step hmin */
            real_t* x,              /* [H + 1, B, D] x[0] = x0 given; x[1..H] written */
            real_t* n,              /* [H, B, D] */
            real_t* rstd,           /* [H, B, 1] */
            real_t* scale,          /* [H, B, D] */
            real_t* d1,             /* [H, B, D] */
            real_t* d2,             /* [H, B, D] */
            real_t* work,           /* [B, D] scratch */
            long H, long B, long D, long E, const void* blas, int threads) {
  PARALLEL_ROWS(B, threads)
  for (long j = 0; j < H; ++j) {
    gemm(blas, b1 - b0, D, E, u + (j * B + b0) * E, w_u_t, 0, work + b0 * D);
    gemm(blas, b1 - b0, D, D, x + (j * B + b0) * D, w_x_t, 1, work + b0 * D);
    for (long b = b0; b < b1; ++b) {
      const long o = (j * B + b) * D;
      real_t* restrict z = work + b * D;
      real_t mean = 0, var = 0;
      SIMD_SUM(mean) for (long i = 0; i < D; ++i) { z[i] += bias[i]; mean += z[i]; }
      mean /= (real_t)D;
      SIMD_SUM(var) for (long i = 0; i < D; ++i) { real_t c = z[i] - mean; var += c * c; }
      var /= (real_t)D;
      const real_t r = (real_t)1 / SQRT(var + (real_t)eps);
      const real_t m = (masks && j >= hmin) ? masks[j * B + b] : (real_t)1;
      const real_t gm = r * m;
      rstd[j * B + b] = r;
      const real_t* restrict xr = x + o;
      real_t* restrict xn = x + o + B * D;
      ln_swish_row(z, mean, r, gm, gamma, beta, D, n + o, xn, scale + o, d1 + o, d2 + o);
      if (m == (real_t)0) for (long i = 0; i < D; ++i) xn[i] = xr[i];  /* past the horizon: hold */
    }
  }
  END_PARALLEL_ROWS
}

/* The adjoint, backward in time from g_T = dL/dx_T. Per step j: g_j is dL/dx_{j+1} (g_T for the
   last step; else step = q_{j+1} (C W_x), held past step j+1's horizon: m_{j+1} ? step : g_{j+1});
   gn = g_j scale_j, t_j = sum(gn n_j) / D, q_j = gn - n_j t_j; and the cotangent of the action
   encodings, grad_u_j = q_j (C W_u) [H, B, E] (w_u_c = C W_u [D, E]). */
void adjoint(const real_t* g_T,     /* [B, D] dL/dx_T */
             const real_t* n,       /* [H, B, D] */
             const real_t* scale,   /* [H, B, D] */
             const real_t* w_c,     /* [D, D] C W_x */
             const real_t* w_u_c,   /* [D, E] C W_u */
             const real_t* masks,   /* [H, B, 1] 0/1 per step and row, or NULL: every row valid */
             long hmin,             /* every row is valid before step hmin */
             real_t* g,             /* [H, B, D] */
             real_t* q,             /* [H, B, D] */
             real_t* t,             /* [H, B, 1] */
             real_t* grad_u,        /* [H, B, E] */
             real_t* work,          /* [B, D] scratch */
             long H, long B, long D, long E, const void* blas, int threads) {
  PARALLEL_ROWS(B, threads)
  for (long j = H - 1; j >= 0; --j) {
    for (long b = b0; b < b1; ++b) {
      const long o = (j * B + b) * D;
      const real_t* restrict src;
      if (j == H - 1) src = g_T + b * D;
      else src = (masks && j + 1 >= hmin && masks[(j + 1) * B + b] == (real_t)0) ? g + o + B * D : work + b * D;
      const real_t* restrict sr = scale + o; const real_t* restrict nr = n + o;
      real_t* restrict gr = g + o; real_t* restrict qr = q + o;
      real_t acc = 0;
      SIMD_SUM(acc) for (long i = 0; i < D; ++i) {
        const real_t gn = src[i] * sr[i]; gr[i] = src[i]; qr[i] = gn; acc += gn * nr[i];
      }
      const real_t tt = acc / (real_t)D;
      t[j * B + b] = tt;
      SIMD for (long i = 0; i < D; ++i) qr[i] -= nr[i] * tt;
    }
    gemm(blas, b1 - b0, E, D, q + (j * B + b0) * D, w_u_c, 0, grad_u + (j * B + b0) * E);
    if (j > 0) gemm(blas, b1 - b0, D, D, q + (j * B + b0) * D, w_c, 0, work + b0 * D);
  }
  END_PARALLEL_ROWS
}

/* The adjoint reversed (forward in time) from grad_u_bar [H, B, E] (the cotangent of the adjoint's
   grad_u), with the outer backward's statistics path of each step fused in. Per step j:
   qb = grad_u_bar_j (C W_u)^T (+ g_bar_j (C W_x)^T for j > 0; w_u_c_t = (C W_u)^T, w_c_t = (C W_x)^T);
   rho = sum(qb n_j) / D, gn_bar = qb - n_j rho; g_bar_{j+1} = (j > 0 and m_j = 0) ? g_bar_j : gn_bar scale_j.
   Then, of q = gn - n t and scale = m swish'(h) gamma r: n_bar = -((gn_bar + n rho) t + g scale rho);
   sb = gn_bar g m; tmp = sb swish'; gamma_bar += tmp r; r_bar = sum(tmp gamma); h_bar = sb gamma r swish'';
   z_stats = the LayerNorm input gradient of (n_bar + h_bar gamma, r_bar). g_bar is [H + 1, B, D]
   (g_bar[0] unused); gamma_bar [D] is added into. And the weight gradients of the adjoint's two GEMMs,
   summed over steps and rows (added into): w_c_bar += q_j^T g_bar_j (j > 0; [D, D], of C W_x) and
   w_u_c_bar += q_j^T grad_u_bar_j ([D, E], of C W_u). */
void adjoint_reversed(const real_t* grad_u_bar,  /* [H, B, E] */
                      const real_t* w_u_c_t,     /* [E, D] (C W_u)^T */
                      const real_t* n,           /* [H, B, D] */
                      const real_t* scale,       /* [H, B, D] */
                      const real_t* w_c_t,       /* [D, D] (C W_x)^T */
                      const real_t* masks,       /* [H, B, 1] 0/1 per step and row, or NULL: every row valid */
                      long hmin,                 /* every row is valid before step hmin */
                      const real_t* t,           /* [H, B, 1] */
                      const real_t* g,           /* [H, B, D] */
                      const real_t* q,           /* [H, B, D] */
                      const real_t* d1,          /* [H, B, D] */
                      const real_t* d2,          /* [H, B, D] */
                      const real_t* rstd,        /* [H, B, 1] */
                      const real_t* gamma,       /* [D] */
                      real_t* g_bar,             /* [H + 1, B, D] g_bar[0] unused */
                      real_t* h_bar,             /* [H, B, D] */
                      real_t* z_stats,           /* [H, B, D] */
                      real_t* gamma_bar,         /* [D] added into */
                      real_t* w_c_bar,           /* [D, D] added into */
                      real_t* w_u_c_bar,         /* [D, E] added into */
                      real_t* work,              /* [B, D] scratch */
                      long H, long B, long D, long E, const void* blas, int threads) {
  const long part = D + D * D + D * E;
  real_t* partial = calloc((size_t)threads * part, sizeof(real_t));
  PARALLEL_ROWS(B, threads)
  real_t* restrict gamma_part = partial + tid * part;
  real_t* w_c_part = gamma_part + D; real_t* w_u_part = w_c_part + D * D;
  for (long j = 0; j < H; ++j) {
    const real_t* q_rows = q + (j * B + b0) * D;
    gemm(blas, b1 - b0, D, E, grad_u_bar + (j * B + b0) * E, w_u_c_t, 0, work + b0 * D);
    gemm_tn_acc(blas, D, E, b1 - b0, q_rows, grad_u_bar + (j * B + b0) * E, w_u_part);
    if (j > 0) {
      gemm(blas, b1 - b0, D, D, g_bar + (j * B + b0) * D, w_c_t, 1, work + b0 * D);
      gemm_tn_acc(blas, D, D, b1 - b0, q_rows, g_bar + (j * B + b0) * D, w_c_part);
    }
    for (long b = b0; b < b1; ++b) {
      const long o = (j * B + b) * D, row = j * B + b;
      real_t* restrict qb = work + b * D;
      const real_t* restrict nr = n + o; const real_t* restrict sr = scale + o;
      real_t acc = 0;
      SIMD_SUM(acc) for (long i = 0; i < D; ++i) acc += qb[i] * nr[i];
      const real_t rh = acc / (real_t)D;
      const real_t m = masks ? masks[row] : (real_t)1;
      const int keep = j > 0 && j >= hmin && m == (real_t)0;
      const real_t* restrict gp = g_bar + o;
      real_t* restrict go = g_bar + o + B * D;
      SIMD for (long i = 0; i < D; ++i) qb[i] -= nr[i] * rh;  /* qb is gn_bar from here */
      if (keep) { SIMD for (long i = 0; i < D; ++i) go[i] = gp[i]; }
      else { SIMD for (long i = 0; i < D; ++i) go[i] = qb[i] * sr[i]; }
      /* the statistics path of step j */
      const real_t tt = t[row], rs = rstd[row];
      const real_t* restrict gg = g + o; const real_t* restrict d1r = d1 + o; const real_t* restrict d2r = d2 + o;
      real_t* restrict hb = h_bar + o; real_t* restrict zs = z_stats + o;
      real_t r_bar = 0, sum_nb = 0, sum_nbn = 0;
      SIMD_SUM(r_bar, sum_nb, sum_nbn) for (long i = 0; i < D; ++i) {
        const real_t gb = qb[i], nn = nr[i];
        real_t nb = -((gb + nn * rh) * tt + gg[i] * sr[i] * rh);
        const real_t sb = gb * gg[i] * m;
        const real_t tmp = sb * d1r[i];
        gamma_part[i] += tmp * rs;
        r_bar += tmp * gamma[i];
        const real_t hv = sb * gamma[i] * rs * d2r[i];
        hb[i] = hv;
        nb += hv * gamma[i];
        zs[i] = nb;
        sum_nb += nb; sum_nbn += nb * nn;
      }
      const real_t mean_nb = sum_nb / (real_t)D, proj = sum_nbn / (real_t)D, coef = r_bar * rs * rs / (real_t)D;
      SIMD for (long i = 0; i < D; ++i) zs[i] = (zs[i] - mean_nb - nr[i] * proj) * rs - nr[i] * coef;
    }
  }
  END_PARALLEL_ROWS
  for (int p = 0; p < threads; ++p) {  /* a fixed order: the same sums for the same thread count */
    const real_t* s = partial + p * part;
    for (long i = 0; i < D; ++i) gamma_bar[i] += s[i];
    for (long i = 0; i < D * D; ++i) w_c_bar[i] += s[D + i];
    for (long i = 0; i < D * E; ++i) w_u_c_bar[i] += s[D + D * D + i];
  }
  free(partial);
}

/* The unroll reversed (backward in time) from x_bar_T = dL/dx_T, with the last of the outer
   backward fused in. Per step j: x_bar = dL/dx_{j+1} (x_bar_T for the last step; else
   new = k_{j+1} (C W_x), held past step j+1's horizon); e = z_stats_j + x_bar scale_j,
   tau = sum(x_bar scale_j n_j) / D, k = e - n_j tau; z_bar_j = k - mean(k);
   h_all = h_bar_j + x_bar swish'_j m_j: gamma_bar += h_all n_j, beta_bar += h_all. Finally
   x0_bar = (m_0 ? k_0 (C W_x) : x_bar entering step 0); u_bar_j = z_bar_j W_u [H, B, E] (w_u [D, E]), the
   cotangent of the action encodings. Added into (summed over steps and rows): gamma_bar, beta_bar,
   bias_bar += z_bar, and the transition weight's gradients w_x_bar += z_bar_j^T x_j [D, D] and
   w_u_bar += z_bar_j^T u_j [D, E] (x [H + 1, B, D] the unroll's latents, u [H, B, E]). */
void unroll_reversed(const real_t* x_bar_T,   /* [B, D] dL/dx_T */
                     const real_t* z_stats,   /* [H, B, D] */
                     const real_t* scale,     /* [H, B, D] */
                     const real_t* n,         /* [H, B, D] */
                     const real_t* d1,        /* [H, B, D] */
                     const real_t* h_bar,     /* [H, B, D] */
                     const real_t* w_c,       /* [D, D] C W_x */
                     const real_t* w_u,       /* [D, E] W_u */
                     const real_t* x,         /* [H, B, D] the latent before each step */
                     const real_t* u,         /* [H, B, E] the action encodings */
                     const real_t* masks,     /* [H, B, 1] 0/1 per step and row, or NULL: every row valid */
                     long hmin,               /* every row is valid before step hmin */
                     real_t* z_bar,           /* [H, B, D] */
                     real_t* u_bar,           /* [H, B, E] */
                     real_t* x0_bar,          /* [B, D] */
                     real_t* gamma_bar,       /* [D] added into */
                     real_t* beta_bar,        /* [D] added into */
                     real_t* bias_bar,        /* [D] added into */
                     real_t* w_x_bar,         /* [D, D] added into */
                     real_t* w_u_bar,         /* [D, E] added into */
                     real_t* work,            /* [3, B, D] scratch */
                     long H, long B, long D, long E, const void* blas, int threads) {
  const long part = 3 * D + D * D + D * E;
  real_t* partial = calloc((size_t)threads * part, sizeof(real_t));
  PARALLEL_ROWS(B, threads)
  real_t* restrict gamma_part = partial + tid * part;
  real_t* restrict beta_part = gamma_part + D;
  real_t* restrict bias_part = gamma_part + 2 * D;
  real_t* w_x_part = gamma_part + 3 * D; real_t* w_u_part = w_x_part + D * D;
  /* work rows: [0, B) the GEMM's output, [B, 2B) x_bar of the current step, [2B, 3B) k */
  real_t* new_ = work; real_t* xcur = work + B * D; real_t* kbuf = work + 2 * B * D;
  for (long j = H - 1; j >= 0; --j) {
    for (long b = b0; b < b1; ++b) {
      const long o = (j * B + b) * D, row = j * B + b;
      real_t* restrict xr = xcur + b * D;
      if (j == H - 1) for (long i = 0; i < D; ++i) xr[i] = x_bar_T[b * D + i];
      else if (!(masks && j + 1 >= hmin && masks[(j + 1) * B + b] == (real_t)0))
        for (long i = 0; i < D; ++i) xr[i] = new_[b * D + i];
      const real_t* restrict zs = z_stats + o; const real_t* restrict sr = scale + o;
      const real_t* restrict nr = n + o; const real_t* restrict d1r = d1 + o; const real_t* restrict hb = h_bar + o;
      real_t* restrict kr = kbuf + b * D; real_t* restrict zb = z_bar + o;
      const real_t m = masks ? masks[row] : (real_t)1;
      real_t acc = 0;
      SIMD_SUM(acc) for (long i = 0; i < D; ++i) { const real_t xs = xr[i] * sr[i]; kr[i] = zs[i] + xs; acc += xs * nr[i]; }
      const real_t tau = acc / (real_t)D;
      real_t sum_k = 0;
      SIMD_SUM(sum_k) for (long i = 0; i < D; ++i) { kr[i] -= nr[i] * tau; sum_k += kr[i]; }
      const real_t mean_k = sum_k / (real_t)D;
      SIMD for (long i = 0; i < D; ++i) {
        zb[i] = kr[i] - mean_k;
        bias_part[i] += zb[i];
        const real_t ha = hb[i] + xr[i] * d1r[i] * m;
        gamma_part[i] += ha * nr[i];
        beta_part[i] += ha;
      }
    }
    const real_t* z_rows = z_bar + (j * B + b0) * D;
    gemm(blas, b1 - b0, E, D, z_rows, w_u, 0, u_bar + (j * B + b0) * E);
    gemm_tn_acc(blas, D, D, b1 - b0, z_rows, x + (j * B + b0) * D, w_x_part);
    gemm_tn_acc(blas, D, E, b1 - b0, z_rows, u + (j * B + b0) * E, w_u_part);
    gemm(blas, b1 - b0, D, D, kbuf + b0 * D, w_c, 0, new_ + b0 * D);
  }
  for (long b = b0; b < b1; ++b) {
    const int hold = masks && 0 >= hmin && masks[b] == (real_t)0;
    for (long i = 0; i < D; ++i) x0_bar[b * D + i] = hold ? xcur[b * D + i] : new_[b * D + i];
  }
  END_PARALLEL_ROWS
  for (int p = 0; p < threads; ++p) {  /* a fixed order: the same sums for the same thread count */
    const real_t* s = partial + p * part;
    for (long i = 0; i < D; ++i) { gamma_bar[i] += s[i]; beta_bar[i] += s[D + i]; bias_bar[i] += s[2 * D + i]; }
    for (long i = 0; i < D * D; ++i) w_x_bar[i] += s[3 * D + i];
    for (long i = 0; i < D * E; ++i) w_u_bar[i] += s[3 * D + D * D + i];
  }
  free(partial);
}

/* The action encoder u = swish(LN(a V^T + c)) over all R = H B rows (a [R, A], V [E, A]), and what
   its adjoint and backward need: ua, na = LN's normalised input, rstd_a [R], swish' and swish'' of
   ha = gamma_a na + beta_a, and sa = swish'(ha) gamma_a rstd_a. */
void action_encoder(const real_t* a,      /* [R, A] the plan's actions, all steps */
                    const real_t* Vt,     /* [A, E] V^T */
                    const real_t* c,      /* [E] */
                    const real_t* gamma,  /* [E] */
                    const real_t* beta,   /* [E] */
                    double eps,
                    real_t* ua,           /* [R, E] */
                    real_t* na,           /* [R, E] */
                    real_t* rstd,         /* [R, 1] */
                    real_t* d1,           /* [R, E] */
                    real_t* d2,           /* [R, E] */
                    real_t* sa,           /* [R, E] */
                    long R, long E, long A, int threads) {
  PARALLEL_ROWS(R, threads)
  for (long r = b0; r < b1; ++r) {
    const real_t* restrict ar = a + r * A;
    real_t* restrict nr = na + r * E;
    real_t mean = 0, var = 0;
    SIMD for (long i = 0; i < E; ++i) nr[i] = c[i];
    for (long k = 0; k < A; ++k) { SIMD for (long i = 0; i < E; ++i) nr[i] += ar[k] * Vt[k * E + i]; }
    SIMD_SUM(mean) for (long i = 0; i < E; ++i) mean += nr[i];
    mean /= (real_t)E;
    SIMD_SUM(var) for (long i = 0; i < E; ++i) { const real_t d = nr[i] - mean; var += d * d; }
    var /= (real_t)E;
    const real_t rs = (real_t)1 / SQRT(var + (real_t)eps);
    rstd[r] = rs;
    ln_swish_row(nr, mean, rs, rs, gamma, beta, E, nr, ua + r * E, sa + r * E, d1 + r * E, d2 + r * E);
  }
  END_PARALLEL_ROWS
}

/* Back through the action encoder, given grad_u = Q (C W_u) [R, E]: gna = grad_u sa,
   ta = mean(gna na), qa = gna - na ta, and the plan gradient grad = qa (C V) [R, A] (VcT = (C V)^T [A, E]). */
void action_encoder_adjoint(const real_t* grad_u,  /* [R, E] */
                            const real_t* sa,      /* [R, E] */
                            const real_t* na,      /* [R, E] */
                            const real_t* VcT,     /* [A, E] (C V)^T */
                            real_t* gna,           /* [R, E] */
                            real_t* ta,            /* [R, 1] */
                            real_t* qa,            /* [R, E] */
                            real_t* grad,          /* [R, A] */
                            long R, long E, long A, int threads) {
  PARALLEL_ROWS(R, threads)
  for (long r = b0; r < b1; ++r) {
    const real_t* restrict gu = grad_u + r * E; const real_t* restrict sr = sa + r * E;
    const real_t* restrict nr = na + r * E;
    real_t* restrict gr = gna + r * E; real_t* restrict qr = qa + r * E;
    real_t acc = 0;
    SIMD_SUM(acc) for (long i = 0; i < E; ++i) { gr[i] = gu[i] * sr[i]; acc += gr[i] * nr[i]; }
    const real_t tt = acc / (real_t)E;
    ta[r] = tt;
    SIMD for (long i = 0; i < E; ++i) qr[i] = gr[i] - nr[i] * tt;
    for (long k = 0; k < A; ++k) {
      real_t g = 0;
      SIMD_SUM(g) for (long i = 0; i < E; ++i) g += qr[i] * VcT[k * E + i];
      grad[r * A + k] = g;
    }
  }
  END_PARALLEL_ROWS
}

/* The outer backward's start, given grad_bar [R, A] (the cotangent of the plan gradient):
   qa_bar = grad_bar (C V)^T; rho = mean(qa_bar na); gna_bar = qa_bar - na rho;
   na_bar = -(qa_bar ta + gna rho); grad_u_bar = gna_bar sa; sa_bar = gna_bar grad_u;
   tmp = sa_bar swish'; gamma_bar += tmp rstd (added into); r_bar = sum(tmp gamma);
   ha_bar = sa_bar gamma rstd swish''; Vc_bar += qa^T grad_bar [E, A] (added into). */
void action_encoder_backward(const real_t* grad_bar,  /* [R, A] */
                             const real_t* VcT,       /* [A, E] (C V)^T */
                             const real_t* na,        /* [R, E] */
                             const real_t* ta,        /* [R, 1] */
                             const real_t* gna,       /* [R, E] */
                             const real_t* sa,        /* [R, E] */
                             const real_t* grad_u,    /* [R, E] */
                             const real_t* d1,        /* [R, E] */
                             const real_t* d2,        /* [R, E] */
                             const real_t* rstd,      /* [R, 1] */
                             const real_t* gamma,     /* [E] */
                             const real_t* qa,        /* [R, E] */
                             real_t* grad_u_bar,      /* [R, E] */
                             real_t* na_bar,          /* [R, E] */
                             real_t* ha_bar,          /* [R, E] */
                             real_t* r_bar,           /* [R, 1] */
                             real_t* gamma_bar,       /* [E] added into */
                             real_t* Vc_bar,          /* [E, A] added into */
                             long R, long E, long A, int threads) {
  const long part = E + E * A;
  real_t* partial = calloc((size_t)threads * part, sizeof(real_t));
  PARALLEL_ROWS(R, threads)
  real_t* restrict gamma_part = partial + tid * part;
  real_t* restrict vc_part = gamma_part + E;
  for (long r = b0; r < b1; ++r) {
    const long o = r * E;
    const real_t* restrict gb = grad_bar + r * A;
    real_t* restrict qb = grad_u_bar + o;  /* holds qa_bar until overwritten below */
    real_t acc = 0;
    SIMD for (long i = 0; i < E; ++i) qb[i] = 0;
    for (long k = 0; k < A; ++k) { SIMD for (long i = 0; i < E; ++i) qb[i] += gb[k] * VcT[k * E + i]; }
    SIMD_SUM(acc) for (long i = 0; i < E; ++i) acc += qb[i] * na[o + i];
    const real_t rho = acc / (real_t)E, tt = ta[r], rs = rstd[r];
    real_t rb = 0;
    SIMD_SUM(rb) for (long i = 0; i < E; ++i) {
      const real_t nn = na[o + i], q = qb[i];
      const real_t gnb = q - nn * rho;
      na_bar[o + i] = -(q * tt + gna[o + i] * rho);
      const real_t sb = gnb * grad_u[o + i];
      const real_t tmp = sb * d1[o + i];
      gamma_part[i] += tmp * rs;
      rb += tmp * gamma[i];
      ha_bar[o + i] = sb * gamma[i] * rs * d2[o + i];
      qb[i] = gnb * sa[o + i];
    }
    r_bar[r] = rb;
    for (long k = 0; k < A; ++k)  /* vc_part is [A, E]: the loop over i vectorises */
      SIMD for (long i = 0; i < E; ++i) vc_part[k * E + i] += qa[o + i] * gb[k];
  }
  END_PARALLEL_ROWS
  for (int p = 0; p < threads; ++p) {
    for (long i = 0; i < E; ++i) gamma_bar[i] += partial[p * part + i];
    for (long i = 0; i < E; ++i)
      for (long k = 0; k < A; ++k) Vc_bar[i * A + k] += partial[p * part + E + k * E + i];
  }
  free(partial);
}

/* The outer backward's end, given ua_bar = z_bar W_u [R, E]: h = ha_bar + ua_bar swish';
   gamma_bar += h na, beta_bar += h (added into); za_bar = the LayerNorm input gradient of
   (na_bar + h gamma, r_bar); plan_bar = za_bar V [R, A]; V_bar += za_bar^T a [E, A] and c_bar += za_bar
   (summed over rows; added into). */
void action_encoder_backward_finish(const real_t* ua_bar,  /* [R, E] */
                                    const real_t* d1,      /* [R, E] */
                                    const real_t* ha_bar,  /* [R, E] */
                                    const real_t* na_bar,  /* [R, E] */
                                    const real_t* r_bar,   /* [R, 1] */
                                    const real_t* na,      /* [R, E] */
                                    const real_t* rstd,    /* [R, 1] */
                                    const real_t* gamma,   /* [E] */
                                    const real_t* Vt,      /* [A, E] V^T */
                                    const real_t* a,       /* [R, A] */
                                    real_t* plan_bar,      /* [R, A] */
                                    real_t* gamma_bar,     /* [E] added into */
                                    real_t* beta_bar,      /* [E] added into */
                                    real_t* V_bar,         /* [E, A] added into */
                                    real_t* c_bar,         /* [E] added into */
                                    long R, long E, long A, int threads) {
  const long part = 4 * E + E * A;  /* the sums, then this thread's za_bar row */
  real_t* partial = calloc((size_t)threads * part, sizeof(real_t));
  PARALLEL_ROWS(R, threads)
  real_t* restrict gamma_part = partial + tid * part;
  real_t* restrict beta_part = gamma_part + E;
  real_t* restrict c_part = gamma_part + 2 * E;
  real_t* restrict v_part = gamma_part + 3 * E;
  real_t* restrict zb = v_part + E * A;  /* za_bar of the current row */
  for (long r = b0; r < b1; ++r) {
    const long o = r * E;
    real_t sum_nb = 0, sum_nbn = 0;
    SIMD_SUM(sum_nb, sum_nbn) for (long i = 0; i < E; ++i) {
      const real_t h = ha_bar[o + i] + ua_bar[o + i] * d1[o + i], nn = na[o + i];
      gamma_part[i] += h * nn;
      beta_part[i] += h;
      const real_t nb = na_bar[o + i] + h * gamma[i];
      zb[i] = nb; sum_nb += nb; sum_nbn += nb * nn;
    }
    const real_t rs = rstd[r], mean_nb = sum_nb / (real_t)E, proj = sum_nbn / (real_t)E;
    const real_t coef = r_bar[r] * rs * rs / (real_t)E;
    const real_t* restrict ar = a + r * A;
    SIMD for (long i = 0; i < E; ++i) {
      zb[i] = (zb[i] - mean_nb - na[o + i] * proj) * rs - na[o + i] * coef;
      c_part[i] += zb[i];
    }
    for (long k = 0; k < A; ++k)  /* v_part is [A, E]: the loop over i vectorises */
      SIMD for (long i = 0; i < E; ++i) v_part[k * E + i] += zb[i] * ar[k];
    for (long k = 0; k < A; ++k) {
      real_t v = 0;
      SIMD_SUM(v) for (long i = 0; i < E; ++i) v += zb[i] * Vt[k * E + i];
      plan_bar[r * A + k] = v;
    }
  }
  END_PARALLEL_ROWS
  for (int p = 0; p < threads; ++p) {
    const real_t* q = partial + p * part;
    for (long i = 0; i < E; ++i) { gamma_bar[i] += q[i]; beta_bar[i] += q[E + i]; c_bar[i] += q[2 * E + i]; }
    for (long i = 0; i < E; ++i)
      for (long k = 0; k < A; ++k) V_bar[i * A + k] += q[3 * E + k * E + i];
  }
  free(partial);
}
