"""The recursions of GDP's hand-written inner gradient as torch ops: the readable statement of the
math, and what ``impl="fast"`` runs (any device: the GPU path). ``fused_ops.py`` runs the same
math as C kernels (``impl="fused"``, CPU); :class:`TorchOps` and :class:`~.fused_ops.FusedOps`
have the same methods, which :mod:`.inner_gradient` calls.

* forward, per step: ``z = x W_xᵀ + (W_u u_j + b)``, ``h = LN(z)``, ``x' = swish(h)``, the masked
  hold ``x <- where(j < horizon, x', x)``; the action encodings ``u_j = swish(LN(V a_j + c))`` and
  their half ``W_u u_j + b`` of the transition are computed for all steps in one GEMM each;
* the LayerNorm statistics, swish derivatives and masks needed by the adjoint are computed once,
  batched over all steps, after the unroll;
* adjoint, per step (``g = dL/dx_{j+1}``, ``n`` the normalised ``z``, ``r`` its ``1/σ``)::

      gn = g * mask_j * swish'(h) * γ * r            # swish, LN scale and 1/σ folded together
      q  = gn - n * mean(gn * n)                      # LayerNorm backward, centring folded into W
      g <- where(mask_j, q @ (C W_x), g)              # C = I - 11ᵀ/D (C n = n)

  and the plan gradient is ``Q @ (C W_u)`` pushed through the action encoder's LayerNorm and
  swish in the same closed form, all steps at once;
* the outer backward (``create_graph=True``): the reverse of the adjoint recursion (forward in
  time) with the LayerNorms' statistics path, then of the unroll (backward in time), each a few
  ops per step, with every parameter gradient a single GEMM over all steps.

The hold past a sample's horizon is ``torch.lerp`` with a 0/1 weight (exact, and cheaper than
``where``). ``masks[j]`` is step j's ``[B, 1]`` 0/1 mask (only read for j >= hmin: every row is
valid before), ``masks_f`` all of them ``[H, B, 1]``; ``s`` is the dict of what the forward saved
(:func:`~.inner_gradient.inner_gradient`).
"""

from __future__ import annotations

import torch
from torch.nn import functional as F

from upn_trl.modules.planners.fast.params import Consts, Params, centred

__all__ = ["TorchOps"]


def _swish_grads(h: torch.Tensor):
    """``σ(h)``, ``swish'(h) = σ (1 + h (1 - σ))`` and ``swish''(h) = σ (1 - σ) (2 + h (1 - 2σ))``."""
    s = torch.sigmoid(h)
    one_minus = 1 - s
    d1 = s * (1 + h * one_minus)
    d2 = s * one_minus * (2 + h * (1 - 2 * s))
    return d1, d2


def _normalised(z: torch.Tensor, mean: torch.Tensor, rstd: torch.Tensor) -> torch.Tensor:
    return (z - mean) * rstd


def _action_encoder(p: Params, c: Consts, a):
    """``u = swish(LN(a Vᵀ + c))`` for all steps' actions ``a [R, A]`` at once, and what its adjoint
    and backward need: ``(u, n_a (LN's normalised input), rstd_a [R, 1], swish', swish'',
    s_a = swish' γ_a r_a)``."""
    za = torch.addmm(p.enc_b, a, c.enc_w_t)
    ha, mean_a, rstd_a = torch.native_layer_norm(za, (za.shape[-1],), p.enc_gamma, p.enc_beta, p.enc_eps)
    d1a, d2a = _swish_grads(ha)
    return F.silu(ha), _normalised(za, mean_a, rstd_a), rstd_a, d1a, d2a, d1a * p.enc_gamma * rstd_a


def _action_encoder_adjoint(c: Consts, grad_u, sa, na):
    """From ``∂L/∂u`` (``grad_u [R, E]``) to the plan gradient through the encoder's swish and
    LayerNorm: ``(gn_a, t_a [R, 1], q_a, plan gradient [R, A])``."""
    gna = grad_u * sa
    ta = (gna * na).mean(-1, keepdim=True)
    qa = torch.addcmul(gna, na, ta, value=-1)
    return gna, ta, qa, qa @ c.enc_w_c


def _action_encoder_backward(s: dict, c: Consts, grad_bar, gamma_a):
    """The outer backward's start, from the plan gradient's cotangent ``grad_bar [R, A]`` back
    through :func:`_action_encoder_adjoint`: ``(ū [R, E] of grad_u, n̄_a, h̄_a so far, r̄_a [R, 1],
    γ̄_a so far, V̄ so far)``."""
    qa_bar = grad_bar @ c.enc_w_c_t
    na = s["na"]
    rho_a = (qa_bar * na).mean(-1, keepdim=True)
    gna_bar = torch.addcmul(qa_bar, na, rho_a, value=-1)
    na_bar = -(qa_bar * s["ta"] + s["gna"] * rho_a)
    grad_u_bar = gna_bar * s["sa"]
    sa_bar = gna_bar * s["grad_u"]
    # sa = swish'(ha) γa ra
    tmp = sa_bar * s["d1a"]
    gamma_a_bar = _rows_sum(tmp * s["rstd_a"])
    r_a_bar = (tmp * gamma_a).sum(-1, keepdim=True)
    ha_bar = sa_bar * (gamma_a * s["rstd_a"]) * s["d2a"]
    return grad_u_bar, na_bar, ha_bar, r_a_bar, gamma_a_bar, centred(s["qa"].t() @ grad_bar)


def _action_encoder_backward_finish(s: dict, c: Consts, ua_bar, ha_bar, na_bar, r_a_bar, gamma_a, gamma_a_bar):
    """The outer backward's end, from ``ū`` of the transition's action half: ``(the plan's
    cotangent [R, A], γ̄_a, β̄_a, V̄ and c̄ of za = a Vᵀ + c)``."""
    na = s["na"]
    ha_bar = ha_bar + ua_bar * s["d1a"]
    gamma_a_bar = gamma_a_bar + _rows_sum(ha_bar * na)
    za_bar = _layer_norm_input_grad(torch.addcmul(na_bar, ha_bar, gamma_a), r_a_bar, na, s["rstd_a"])
    return za_bar @ c.enc_w, gamma_a_bar, _rows_sum(ha_bar), za_bar.t() @ s["a"], za_bar.sum(0)


def _unroll(p: Params, c: Consts, ua, x0, masks, masks_f, hmin: int):
    """The forward unroll from ``x0`` [B, D] with the action encodings ``ua`` [H, B, E], and what the
    adjoint needs from it, batched over steps: ``(x [H, B, D] (the latent before each step), the
    final latent, n, rstd [H, B, 1], swish', swish'', scale)`` (see the module docstring)."""
    steps, batch, embed_dim = ua.shape
    latent_dim = x0.shape[-1]
    # the action half of the transition, W_u u_j + b, for all steps in one GEMM
    pre = torch.addmm(p.bias, ua.reshape(-1, embed_dim), c.w_u_t).view(steps, batch, latent_dim)
    latent = x0
    xs, zs, hs, means, rstds = [], [], [], [], []
    for j, pre_j in enumerate(pre.unbind(0)):
        z = torch.addmm(pre_j, latent, c.w_x_t)
        h, mean, rstd = torch.native_layer_norm(z, (latent_dim,), p.gamma, p.beta, p.eps)
        xs.append(latent)
        nxt = F.silu(h)
        latent = nxt if j < hmin else torch.lerp(latent, nxt, masks[j])  # exact for a 0/1 weight
        zs.append(z)
        hs.append(h)
        means.append(mean)
        rstds.append(rstd)
    hs = torch.stack(hs)
    rstd = torch.stack(rstds)
    n = _normalised(torch.stack(zs), torch.stack(means), rstd)
    d1, d2 = _swish_grads(hs)
    scale = d1 * p.gamma * rstd  # gn = g * scale: swish', LN scale and 1/σ folded together
    if hmin < steps:
        scale = scale * masks_f
    return torch.stack(xs), latent, n, rstd, d1, d2, scale


def _adjoint(c: Consts, g, n, n_mean, scale, masks, masks_f, hmin: int):
    """The adjoint recursion from ``g = dL/dx_T``, backward in time: ``(g, q [H, B, D], t [H, B, 1])``
    per step (``g_j`` the cotangent entering step j), and ``∂L/∂u = Q (C W_u)`` [H B, E] of the
    action encodings."""
    steps, batch, latent_dim = n.shape
    n_mean_l, n_l, scale_l = n_mean.unbind(0), n.unbind(0), scale.unbind(0)
    gs, qs, ts = [None] * steps, [None] * steps, [None] * steps
    for j in range(steps - 1, -1, -1):
        gn = g * scale_l[j]
        t = (gn * n_mean_l[j]).sum(-1, keepdim=True)
        q = torch.addcmul(gn, n_l[j], t, value=-1)
        gs[j], qs[j], ts[j] = g, q, t
        if j == 0:
            break  # dL/dx0 is not needed for the plan
        step = q @ c.w_x_c
        g = step if j < hmin else torch.lerp(g, step, masks[j])
    q_all = torch.stack(qs)
    return torch.stack(gs), q_all, torch.stack(ts), q_all.view(steps * batch, latent_dim) @ c.w_u_c


def _n_mean(n: torch.Tensor) -> torch.Tensor:
    """``n / D``: the row means the adjoint takes (``t = sum(gn n) / D``), as one product per row."""
    return n / n.shape[-1]


def _layer_norm_input_grad(n_bar, r_bar, n, rstd):
    """``z̄`` of ``n = (z - mean(z)) r``, ``r = 1/σ(z)`` given the cotangents of n and r."""
    dim = n.shape[-1]
    centred = n_bar - n_bar.mean(-1, keepdim=True)
    proj = (n_bar * n).mean(-1, keepdim=True)
    z_bar = torch.addcmul(centred, n, proj, value=-1) * rstd
    if r_bar is not None:
        z_bar = torch.addcmul(z_bar, n, r_bar * rstd * rstd, value=-1.0 / dim)
    return z_bar


def _rows_sum(t: torch.Tensor) -> torch.Tensor:
    return t.reshape(-1, t.shape[-1]).sum(0)


def _adjoint_reversed(c: Consts, q_bar, n, n_mean, scale, masks, hmin: int):
    """The adjoint recursion reversed (forward in time) from ``q̄`` [H, B, D]: ``(ḡn, ρ [H, B, 1],
    ḡ entering steps 1..H-1 [H-1, B, D], ḡ after the last step)``."""
    steps = n.shape[0]
    q_tot, rhos, g_bars = [None] * steps, [None] * steps, []
    g_bar = None
    q_bar_l, n_mean_l, n_l, scale_l = q_bar.unbind(0), n_mean.unbind(0), n.unbind(0), scale.unbind(0)
    for j in range(steps):
        qb = q_bar_l[j] if j == 0 else torch.addmm(q_bar_l[j], g_bar, c.w_x_c_t)
        rho = (qb * n_mean_l[j]).sum(-1, keepdim=True)
        gn_bar = torch.addcmul(qb, n_l[j], rho, value=-1)
        q_tot[j], rhos[j] = gn_bar, rho
        new = gn_bar * scale_l[j]
        g_bar = new if (j == 0 or j < hmin) else torch.lerp(g_bar, new, masks[j])
        if j + 1 < steps:
            g_bars.append(g_bar)
    g_bars = torch.stack(g_bars) if g_bars else n[:0]
    return torch.stack(q_tot), torch.stack(rhos), g_bars, g_bar


def _statistics_backward(s: dict, gn_bar_all, rho_all, gamma, step_masks):
    """Cotangents through ``q = gn - n t`` and ``scale = m swish'(h) γ r`` for all steps at once:
    ``(h̄ [H, B, D], z̄ of the statistics path [H, B, D], γ̄ so far)``. It has zero mean over the
    latent, so ``z̄_j W_x = (z̄_stats_j + k_j) (C W_x)`` with ``k_j`` the unroll's own LayerNorm
    backward (:func:`_unroll_reversed`)."""
    n, rstd = s["n"], s["rstd"]
    # q̄ per step is ḡn + n ρ; n̄ of q = gn - n t: -q̄ t - gn ρ
    g_all = s["g"]
    qb_all = torch.addcmul(gn_bar_all, n, rho_all)
    n_bar = -(qb_all * s["t"] + (g_all * s["scale"]) * rho_all)
    scale_bar = gn_bar_all * g_all
    if step_masks is not None:
        scale_bar = scale_bar * step_masks
    tmp = scale_bar * s["d1"]
    gamma_bar = _rows_sum(tmp * rstd)
    r_bar = (tmp * gamma).sum(-1, keepdim=True)
    h_bar = scale_bar * (gamma * rstd) * s["d2"]
    z_bar_stats = _layer_norm_input_grad(torch.addcmul(n_bar, h_bar, gamma), r_bar, n, rstd)
    return h_bar, z_bar_stats, gamma_bar


def _unroll_backward_finish(s: dict, k_all, x_bars, h_bar, gamma_bar, step_masks):
    """``z̄`` of every step's transition pre-activation and the LayerNorm's γ̄, β̄ (all steps)."""
    n, d1 = s["n"], s["d1"]
    z_bar = k_all - k_all.mean(-1, keepdim=True)
    d1m = d1 if step_masks is None else d1 * step_masks
    h_bar_all = h_bar + x_bars * d1m  # swish' of the unroll's own output
    return z_bar, gamma_bar + _rows_sum(h_bar_all * n), _rows_sum(h_bar_all)


def _unroll_reversed(c: Consts, x_bar, z_bar_stats, n, n_mean, scale, masks, hmin: int):
    """The unroll reversed (backward in time) from ``x̄ = dL/dx_T``: ``(x̄ entering each step
    [H, B, D], k [H, B, D], x̄0)`` with ``k_j`` step j's LayerNorm backward (module docstring)."""
    steps = n.shape[0]
    x_bars, ks = [None] * steps, [None] * steps
    z_stats_l, scale_l, n_l, scale_n_l = z_bar_stats.unbind(0), scale.unbind(0), n.unbind(0), (scale * n_mean).unbind(0)
    for j in range(steps - 1, -1, -1):
        x_bars[j] = x_bar
        e = torch.addcmul(z_stats_l[j], x_bar, scale_l[j])
        tau = (x_bar * scale_n_l[j]).sum(-1, keepdim=True)
        k = torch.addcmul(e, n_l[j], tau, value=-1)
        ks[j] = k
        new = k @ c.w_x_c
        x_bar = new if j < hmin else torch.lerp(x_bar, new, masks[j])
    return torch.stack(x_bars), torch.stack(ks), x_bar


def _adjoint_reversed_with_statistics(s: dict, c: Consts, grad_u_bar, gamma, masks, masks_f, hmin: int):
    """From ``ū`` [H B, E] (the cotangent of the adjoint's ``∂L/∂u``), the adjoint reversed and the
    statistics backward: ``(ḡ after the last step, h̄, z̄ of the statistics path, γ̄ so far, and the
    gradients of the adjoint's weights C W_x and C W_u: Σ_j q_jᵀ ḡ_j over steps 1..H-1, Qᵀ ū)``."""
    steps, batch, latent_dim = s["n"].shape
    q_bar = (grad_u_bar @ c.w_u_c_t).view(steps, batch, latent_dim)
    gn_bar_all, rho_all, g_bars, g_bar = _adjoint_reversed(c, q_bar, s["n"], _n_mean(s["n"]), s["scale"], masks, hmin)
    step_masks = masks_f if hmin < steps else None
    h_bar, z_bar_stats, gamma_bar = _statistics_backward(s, gn_bar_all, rho_all, gamma, step_masks)
    # g_j = q_j (C W_x) for j >= 1
    w_x_c_bar = s["q"][1:].reshape(-1, latent_dim).t() @ g_bars.reshape(-1, latent_dim)
    w_u_c_bar = s["q"].view(-1, latent_dim).t() @ grad_u_bar
    return g_bar, h_bar, z_bar_stats, gamma_bar, w_x_c_bar, w_u_c_bar


def _unroll_reversed_with_finish(s: dict, c: Consts, x_bar, z_bar_stats, h_bar, gamma_bar, masks, masks_f,
                                 hmin: int):
    """The unroll reversed and its finish: ``(ū = z̄ W_u [H B, E] (the action encodings' cotangent),
    x̄0, γ̄, β̄, and the transition's b̄ = Σ z̄, W̄_x = z̄ᵀ X, W̄_u = z̄ᵀ U)``."""
    steps, batch, latent_dim = s["n"].shape
    x_bars, k_all, x0_bar = _unroll_reversed(c, x_bar, z_bar_stats, s["n"], _n_mean(s["n"]), s["scale"], masks, hmin)
    step_masks = masks_f if hmin < steps else None
    z_bar, gamma_bar, beta_bar = _unroll_backward_finish(s, k_all, x_bars, h_bar, gamma_bar, step_masks)
    z_bar = z_bar.view(steps * batch, latent_dim)
    w_x_bar = z_bar.t() @ s["x"].reshape(-1, latent_dim)
    return z_bar @ c.w_u, x0_bar, gamma_bar, beta_bar, z_bar.sum(0), w_x_bar, z_bar.t() @ s["ua"]


class TorchOps:
    """The recursions as torch ops, under the names :mod:`.inner_gradient` calls."""

    action_encoder = staticmethod(_action_encoder)
    action_encoder_adjoint = staticmethod(_action_encoder_adjoint)
    action_encoder_backward = staticmethod(_action_encoder_backward)
    action_encoder_backward_finish = staticmethod(_action_encoder_backward_finish)
    unroll = staticmethod(_unroll)
    adjoint_reversed_with_statistics = staticmethod(_adjoint_reversed_with_statistics)
    unroll_reversed_with_finish = staticmethod(_unroll_reversed_with_finish)

    @staticmethod
    def adjoint(c: Consts, g, n, scale, masks, masks_f, hmin: int):
        """The adjoint recursion from ``g = dL/dx_T`` (see :func:`_adjoint`)."""
        return _adjoint(c, g, n, _n_mean(n), scale, masks, masks_f, hmin)
