"""The gradient-descent planner (Algorithm 1) with a hand-written inner gradient.

:func:`gdp_plan_fast` computes exactly what :func:`upn_trl.modules.planners.gdp.gdp_plan` computes (the
tests in ``tests/modules/test_gdp_fast.py`` check plans and outer gradients against it), but for
:class:`~upn_trl.modules.dynamics.LatentDynamics` it replaces the inner ``torch.autograd.grad``
by the adjoint of the T-step unroll written out as ordinary torch ops:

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
  swish in the same closed form, all steps at once.

Under ``create_graph=True`` one plan update is one autograd node (:class:`_InnerGradient`) whose
backward is written by hand as well: the reverse of the adjoint recursion (forward in time), then
of the unroll (backward in time), each a few ops per step, with every parameter gradient a single
GEMM over all steps. ``tests/modules/test_gdp_fast.py`` checks it with ``gradcheck``. The
reference instead differentiates autograd's own backward of LayerNorm a second time. The hold
past a sample's horizon is ``torch.lerp`` with a 0/1 weight (exact, and cheaper than ``where``).
Test-time planning (:func:`_plan_inference`) runs in inference mode on buffers allocated once.

On the CPU, training and test-time planning run these as fused C kernels
(:mod:`upn_trl.modules.planners.fast.gdp_kernels`; test time through :func:`_plan_inference_fused`): the
action encoder and its backward, and the four recursions (the unroll, the adjoint and the two
reversed recursions of the backward, with the backward's statistics path and finish and the
transition's action half folded in). One call per recursion runs every step, GEMMs included, with
the batch's rows split over torch's threads. The torch-op functions (``_action_encoder``,
``_unroll``, ``_adjoint``, ...) are the readable statement of the same math, and what runs on a
GPU or without a C compiler (``UPN_TRL_FUSED_KERNELS=0`` selects them); each dispatches to its
``*_fused`` counterpart when kernels are given.

Any other dynamics module is planned through with the reference :func:`gdp_plan`; a
``UserWarning`` says so once.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from functools import partial
from typing import NamedTuple

import torch
from torch import nn
from torch.autograd.function import once_differentiable
from torch.nn import functional as F

from upn_trl.modules.dynamics import LatentDynamics
from upn_trl.modules.planners.gdp import gdp_plan, horizon_mask, planning_loss, step_size_at
from upn_trl.modules.planners.fast.gdp_kernels import FusedKernels
from upn_trl.modules.planners.fast.gdp_kernels import kernels as fused_kernels

__all__ = ["gdp_plan_fast", "supports_fast_path"]


class _Params(NamedTuple):
    """The tensors of one :class:`LatentDynamics`, split the way the adjoint uses them."""

    enc_w: torch.Tensor  # V [E, A]
    enc_b: torch.Tensor  # c [E]
    enc_gamma: torch.Tensor
    enc_beta: torch.Tensor
    enc_eps: float
    w_x: torch.Tensor  # [D, D]: the latent half of the transition weight
    w_u: torch.Tensor  # [D, E]: the action half
    bias: torch.Tensor  # [D]
    gamma: torch.Tensor
    beta: torch.Tensor
    eps: float


def _fc_ln_swish_parts(block: nn.Module):
    """``(Linear, LayerNorm)`` of an FC+LN+swish block, or ``None`` when it is shaped otherwise."""
    if not isinstance(block, nn.Sequential) or len(block) != 3:
        return None
    linear, norm, act = block
    if not (isinstance(linear, nn.Linear) and linear.bias is not None):
        return None
    if not (isinstance(norm, nn.LayerNorm) and norm.elementwise_affine and norm.bias is not None):
        return None
    if len(norm.normalized_shape) != 1 or not isinstance(act, nn.SiLU):
        return None
    return linear, norm


def supports_fast_path(dynamics) -> bool:
    """True when :func:`gdp_plan_fast` has a hand-written adjoint for ``dynamics``: a
    :class:`LatentDynamics` built of the standard Linear + LayerNorm(affine) + SiLU blocks."""
    if not isinstance(dynamics, LatentDynamics):
        return False
    return _fc_ln_swish_parts(dynamics.action_encoder) is not None and _fc_ln_swish_parts(dynamics.transition) is not None


def _params(dynamics: LatentDynamics) -> _Params:
    enc_lin, enc_ln = _fc_ln_swish_parts(dynamics.action_encoder)
    lin, ln = _fc_ln_swish_parts(dynamics.transition)
    latent_dim = dynamics.latent_dim
    return _Params(
        enc_lin.weight, enc_lin.bias, enc_ln.weight, enc_ln.bias, enc_ln.eps,
        lin.weight[:, :latent_dim], lin.weight[:, latent_dim:], lin.bias, ln.weight, ln.bias, ln.eps,
    )


class _Consts(NamedTuple):
    """Per-planning-call constants derived from the (fixed) parameters, computed once, no graph."""

    w_x_t: torch.Tensor  # W_xᵀ, for the unroll
    w_x: torch.Tensor
    w_x_c: torch.Tensor  # C W_x (rows centred): LayerNorm's centring folded into the weight
    w_x_c_t: torch.Tensor
    w_u_t: torch.Tensor
    w_u: torch.Tensor
    w_u_c: torch.Tensor
    w_u_c_t: torch.Tensor
    enc_w_t: torch.Tensor
    enc_w: torch.Tensor
    enc_w_c: torch.Tensor
    enc_w_c_t: torch.Tensor


def _centred(w: torch.Tensor) -> torch.Tensor:
    """``C w`` with ``C = I - 11ᵀ/D`` (rows centred): LayerNorm's centring folded into a weight, and
    likewise the gradient of a weight used that way."""
    return w - w.mean(0, keepdim=True)


def _consts(p: _Params) -> _Consts:
    with torch.no_grad():
        w_x, w_u, enc_w = p.w_x.detach(), p.w_u.detach(), p.enc_w.detach()
        w_x_c, w_u_c, enc_w_c = (_centred(w).contiguous() for w in (w_x, w_u, enc_w))
        # the transposes the recursions use are contiguous: the fused kernels read them as rows
        return _Consts(w_x.t().contiguous(), w_x, w_x_c, w_x_c.t().contiguous(), w_u.t().contiguous(),
                       w_u.contiguous(), w_u_c, w_u_c.t().contiguous(),
                       enc_w.t().contiguous(), enc_w, enc_w_c, enc_w_c.t().contiguous())


def _swish_grads(h: torch.Tensor):
    """``σ(h)``, ``swish'(h) = σ (1 + h (1 - σ))`` and ``swish''(h) = σ (1 - σ) (2 + h (1 - 2σ))``."""
    s = torch.sigmoid(h)
    one_minus = 1 - s
    d1 = s * (1 + h * one_minus)
    d2 = s * one_minus * (2 + h * (1 - 2 * s))
    return d1, d2


def _normalised(z: torch.Tensor, mean: torch.Tensor, rstd: torch.Tensor) -> torch.Tensor:
    return (z - mean) * rstd


def _action_encoder(p: _Params, c: _Consts, a, kernels):
    """``u = swish(LN(a Vᵀ + c))`` for all steps' actions ``a [R, A]`` at once, and what its adjoint
    and backward need: ``(u, n_a (LN's normalised input), rstd_a [R, 1], swish', swish'',
    s_a = swish' γ_a r_a)``."""
    if kernels is not None:
        return _action_encoder_fused(kernels, p, c, a)
    za = torch.addmm(p.enc_b, a, c.enc_w_t)
    ha, mean_a, rstd_a = torch.native_layer_norm(za, (za.shape[-1],), p.enc_gamma, p.enc_beta, p.enc_eps)
    d1a, d2a = _swish_grads(ha)
    return F.silu(ha), _normalised(za, mean_a, rstd_a), rstd_a, d1a, d2a, d1a * p.enc_gamma * rstd_a


def _action_encoder_adjoint(c: _Consts, grad_u, sa, na, kernels):
    """From ``∂L/∂u`` (``grad_u [R, E]``) to the plan gradient through the encoder's swish and
    LayerNorm: ``(gn_a, t_a [R, 1], q_a, plan gradient [R, A])``."""
    if kernels is not None:
        return _action_encoder_adjoint_fused(kernels, c, grad_u, sa, na)
    gna = grad_u * sa
    ta = (gna * na).mean(-1, keepdim=True)
    qa = torch.addcmul(gna, na, ta, value=-1)
    return gna, ta, qa, qa @ c.enc_w_c


def _action_encoder_backward(s: dict, c: _Consts, grad_bar, gamma_a, kernels):
    """The outer backward's start, from the plan gradient's cotangent ``grad_bar [R, A]`` back
    through :func:`_action_encoder_adjoint`: ``(ū [R, E] of grad_u, n̄_a, h̄_a so far, r̄_a [R, 1],
    γ̄_a so far, V̄ so far)``."""
    if kernels is not None:
        return _action_encoder_backward_fused(kernels, s, c, grad_bar, gamma_a)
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
    return grad_u_bar, na_bar, ha_bar, r_a_bar, gamma_a_bar, _centred(s["qa"].t() @ grad_bar)


def _action_encoder_backward_finish(s: dict, c: _Consts, ua_bar, ha_bar, na_bar, r_a_bar, gamma_a, gamma_a_bar,
                                    kernels):
    """The outer backward's end, from ``ū`` of the transition's action half: ``(the plan's
    cotangent [R, A], γ̄_a, β̄_a, V̄ and c̄ of za = a Vᵀ + c)``."""
    if kernels is not None:
        return _action_encoder_backward_finish_fused(kernels, s, c, ua_bar, ha_bar, na_bar, r_a_bar, gamma_a,
                                                     gamma_a_bar)
    na = s["na"]
    ha_bar = ha_bar + ua_bar * s["d1a"]
    gamma_a_bar = gamma_a_bar + _rows_sum(ha_bar * na)
    za_bar = _layer_norm_input_grad(torch.addcmul(na_bar, ha_bar, gamma_a), r_a_bar, na, s["rstd_a"])
    return za_bar @ c.enc_w, gamma_a_bar, _rows_sum(ha_bar), za_bar.t() @ s["a"], za_bar.sum(0)


def _unroll(p: _Params, c: _Consts, ua, x0, masks, masks_f, hmin: int, kernels):
    """The forward unroll from ``x0`` [B, D] with the action encodings ``ua`` [H, B, E], and what the
    adjoint needs from it, batched over steps: ``(x [H, B, D] (the latent before each step), the
    final latent, n, rstd [H, B, 1], swish', swish'', scale)`` (see the module docstring)."""
    if kernels is not None:
        return _unroll_fused(kernels, p, c, ua, x0, masks_f, hmin)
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


def _adjoint(c: _Consts, g, n, n_mean, scale, masks, masks_f, hmin: int, kernels):
    """The adjoint recursion from ``g = dL/dx_T``, backward in time: ``(g, q [H, B, D], t [H, B, 1])``
    per step (``g_j`` the cotangent entering step j), and ``∂L/∂u = Q (C W_u)`` [H B, E] of the
    action encodings."""
    steps, batch, latent_dim = n.shape
    if kernels is not None:
        return _adjoint_fused(kernels, c, g, n, scale, masks_f, hmin)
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


def _inner_gradient(p: _Params, c: _Consts, plan, x0, x_goal, masks, masks_f, hmin: int, huber_delta: float,
                    kernels=None):
    """``∇_plan Σ_b L_plan`` for a time-major plan ``[H, B, A]`` (H = the largest horizon), the final
    latent, and what :class:`_InnerGradient`'s backward needs. ``masks[j]`` is the ``[B, 1]`` 0/1
    mask of step j (only used for j >= hmin; all rows are valid before), ``masks_f`` all of them
    ``[H, B, 1]``. ``kernels``: the fused recursions (:mod:`upn_trl.modules.planners.fast.gdp_kernels`), or None
    for torch ops."""
    steps, batch, action_dim = plan.shape
    # The action encoder, for all steps at once.
    a = plan.reshape(steps * batch, action_dim)
    ua, na, rstd_a, d1a, d2a, sa = _action_encoder(p, c, a, kernels)
    # Unroll: the transition's GEMMs, LayerNorm (mean and 1/σ come with it), swish, and the hold past
    # the horizon.
    x, latent, n, rstd, d1, d2, scale = _unroll(p, c, ua.view(steps, batch, -1), x0, masks, masks_f, hmin, kernels)
    # Adjoint: dL/dx_T of the summed Huber loss is the clamped residual.
    residual = latent - x_goal
    n_mean = None if kernels is not None else n / n.shape[-1]  # the fused kernels use n itself
    g_all, q_all, t_all, grad_u = _adjoint(c, residual.clamp(-huber_delta, huber_delta), n, n_mean, scale, masks,
                                           masks_f, hmin, kernels)
    # Back through the action encoder, all steps at once.
    gna, ta, qa, grad = _action_encoder_adjoint(c, grad_u, sa, na, kernels)
    grad = grad.view(steps, batch, action_dim)
    saved = dict(
        a=a, na=na, rstd_a=rstd_a, d1a=d1a, d2a=d2a, ua=ua, grad_u=grad_u, gna=gna, ta=ta, qa=qa, sa=sa,
        x=x, n=n, n_mean=n_mean, rstd=rstd, d1=d1, d2=d2, scale=scale, g=g_all,
        q=q_all, t=t_all, clamp_ok=(residual >= -huber_delta) & (residual <= huber_delta),
    )
    return grad, latent, saved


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


def _adjoint_reversed(c: _Consts, q_bar, n, n_mean, scale, masks, hmin: int):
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


def _unroll_reversed(c: _Consts, x_bar, z_bar_stats, n, n_mean, scale, masks, hmin: int):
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


def _adjoint_reversed_with_statistics(s: dict, c: _Consts, grad_u_bar, gamma, masks, masks_f, hmin: int,
                                      kernels):
    """From ``ū`` [H B, E] (the cotangent of the adjoint's ``∂L/∂u``), the adjoint reversed and the
    statistics backward: ``(ḡ after the last step, h̄, z̄ of the statistics path, γ̄ so far, and the
    gradients of the adjoint's weights C W_x and C W_u: Σ_j q_jᵀ ḡ_j over steps 1..H-1, Qᵀ ū)``."""
    steps, batch, latent_dim = s["n"].shape
    if kernels is not None:
        return _adjoint_reversed_fused(kernels, s, c, grad_u_bar, gamma, masks_f, hmin)
    q_bar = (grad_u_bar @ c.w_u_c_t).view(steps, batch, latent_dim)
    gn_bar_all, rho_all, g_bars, g_bar = _adjoint_reversed(c, q_bar, s["n"], s["n_mean"], s["scale"], masks, hmin)
    step_masks = masks_f if hmin < steps else None
    h_bar, z_bar_stats, gamma_bar = _statistics_backward(s, gn_bar_all, rho_all, gamma, step_masks)
    # g_j = q_j (C W_x) for j >= 1
    w_x_c_bar = s["q"][1:].reshape(-1, latent_dim).t() @ g_bars.reshape(-1, latent_dim)
    w_u_c_bar = s["q"].view(-1, latent_dim).t() @ grad_u_bar
    return g_bar, h_bar, z_bar_stats, gamma_bar, w_x_c_bar, w_u_c_bar


def _unroll_reversed_with_finish(s: dict, c: _Consts, x_bar, z_bar_stats, h_bar, gamma_bar, masks, masks_f,
                                 hmin: int, kernels):
    """The unroll reversed and its finish: ``(ū = z̄ W_u [H B, E] (the action encodings' cotangent),
    x̄0, γ̄, β̄, and the transition's b̄ = Σ z̄, W̄_x = z̄ᵀ X, W̄_u = z̄ᵀ U)``."""
    steps, batch, latent_dim = s["n"].shape
    if kernels is not None:
        return _unroll_reversed_fused(kernels, s, c, x_bar, z_bar_stats, h_bar, gamma_bar, masks_f, hmin)
    x_bars, k_all, x0_bar = _unroll_reversed(c, x_bar, z_bar_stats, s["n"], s["n_mean"], s["scale"], masks, hmin)
    step_masks = masks_f if hmin < steps else None
    z_bar, gamma_bar, beta_bar = _unroll_backward_finish(s, k_all, x_bars, h_bar, gamma_bar, step_masks)
    z_bar = z_bar.view(steps * batch, latent_dim)
    w_x_bar = z_bar.t() @ s["x"].reshape(-1, latent_dim)
    return z_bar @ c.w_u, x0_bar, gamma_bar, beta_bar, z_bar.sum(0), w_x_bar, z_bar.t() @ s["ua"]


# -- The same four recursions as fused CPU kernels ----------------------------------------------
# (upn_trl.modules.planners.fast.gdp_kernels: each kernel's C source states its math, which is the torch ops'
# above). One call runs every step of a recursion, GEMMs included, with the batch's rows split
# over torch's threads; the two reversed recursions also do the statistics path and the finish.


def _mask_rows(masks_f, hmin: int, steps: int):
    """The data pointer of the ``[H, B]`` 0/1 masks, or None when every row is valid at every step."""
    return masks_f.data_ptr() if hmin < steps else None


def _unroll_fused(kernels, p: _Params, c: _Consts, ua, x0, masks_f, hmin: int):
    steps, batch, embed_dim = ua.shape
    latent_dim = x0.shape[-1]
    x_all = x0.new_empty(steps + 1, batch, latent_dim)
    x_all[0] = x0
    n, scale, d1, d2 = (x0.new_empty(steps, batch, latent_dim) for _ in range(4))
    rstd = x0.new_empty(steps, batch, 1)
    work = x0.new_empty(batch, latent_dim)
    bias, gamma, beta = (t.detach().contiguous() for t in (p.bias, p.gamma, p.beta))
    kernels("unroll", ua.contiguous().data_ptr(), c.w_u_t.data_ptr(), bias.data_ptr(), embed_dim, c.w_x_t.data_ptr(),
            gamma.data_ptr(), beta.data_ptr(), p.eps, _mask_rows(masks_f, hmin, steps), hmin, x_all.data_ptr(),
            n.data_ptr(), rstd.data_ptr(), scale.data_ptr(), d1.data_ptr(), d2.data_ptr(), work.data_ptr(),
            dtype=x0.dtype, shape=n.shape)
    return x_all[:steps], x_all[steps], n, rstd, d1, d2, scale


def _adjoint_fused(kernels, c: _Consts, g, n, scale, masks_f, hmin: int):
    steps, batch, latent_dim = n.shape
    embed_dim = c.w_u_c.shape[1]
    g_all, q_all = torch.empty_like(n), torch.empty_like(n)
    t_all, grad_u = n.new_empty(steps, batch, 1), n.new_empty(steps * batch, embed_dim)
    work = n.new_empty(batch, latent_dim)
    kernels("adjoint", g.contiguous().data_ptr(), n.data_ptr(), scale.data_ptr(), c.w_x_c.data_ptr(),
            c.w_u_c.data_ptr(), embed_dim, _mask_rows(masks_f, hmin, steps), hmin, g_all.data_ptr(), q_all.data_ptr(),
            t_all.data_ptr(), grad_u.data_ptr(), work.data_ptr(), dtype=n.dtype, shape=n.shape)
    return g_all, q_all, t_all, grad_u


def _adjoint_reversed_fused(kernels, s: dict, c: _Consts, grad_u_bar, gamma, masks_f, hmin: int):
    n = s["n"]
    steps, batch, latent_dim = n.shape
    g_bar = n.new_empty(steps + 1, batch, latent_dim)  # g_bar[j + 1]: after step j
    h_bar, z_bar_stats = torch.empty_like(n), torch.empty_like(n)
    gamma_bar = torch.zeros_like(gamma)
    w_x_c_bar, w_u_c_bar = torch.zeros_like(c.w_x_c), torch.zeros_like(c.w_u_c)
    work = n.new_empty(batch, latent_dim)
    kernels("adjoint_reversed", grad_u_bar.contiguous().data_ptr(), c.w_u_c_t.data_ptr(), c.w_u_c.shape[1],
            n.data_ptr(), s["scale"].data_ptr(), c.w_x_c_t.data_ptr(), _mask_rows(masks_f, hmin, steps), hmin,
            s["t"].data_ptr(), s["g"].data_ptr(), s["q"].data_ptr(), s["d1"].data_ptr(), s["d2"].data_ptr(),
            s["rstd"].data_ptr(), gamma.contiguous().data_ptr(), g_bar.data_ptr(), h_bar.data_ptr(),
            z_bar_stats.data_ptr(), gamma_bar.data_ptr(), w_x_c_bar.data_ptr(), w_u_c_bar.data_ptr(), work.data_ptr(),
            dtype=n.dtype, shape=n.shape)
    return g_bar[steps], h_bar, z_bar_stats, gamma_bar, w_x_c_bar, w_u_c_bar


def _unroll_reversed_fused(kernels, s: dict, c: _Consts, x_bar, z_bar_stats, h_bar, gamma_bar, masks_f, hmin: int):
    n = s["n"]
    steps, batch, latent_dim = n.shape
    embed_dim = c.w_u.shape[1]
    z_bar, ua_bar = n.new_empty(steps * batch, latent_dim), n.new_empty(steps * batch, embed_dim)
    x0_bar = n.new_empty(batch, latent_dim)
    beta_bar, bias_bar = torch.zeros_like(gamma_bar), torch.zeros_like(gamma_bar)
    w_x_bar, w_u_bar = torch.zeros_like(c.w_x_c), torch.zeros_like(c.w_u_c)
    work = n.new_empty(3, batch, latent_dim)
    kernels("unroll_reversed", x_bar.contiguous().data_ptr(), z_bar_stats.data_ptr(), s["scale"].data_ptr(),
            n.data_ptr(), s["d1"].data_ptr(), h_bar.data_ptr(), c.w_x_c.data_ptr(), c.w_u.data_ptr(), embed_dim,
            s["x"].data_ptr(), s["ua"].data_ptr(), _mask_rows(masks_f, hmin, steps), hmin, z_bar.data_ptr(),
            ua_bar.data_ptr(), x0_bar.data_ptr(), gamma_bar.data_ptr(), beta_bar.data_ptr(), bias_bar.data_ptr(),
            w_x_bar.data_ptr(), w_u_bar.data_ptr(), work.data_ptr(), dtype=n.dtype, shape=n.shape)
    return ua_bar, x0_bar, gamma_bar, beta_bar, bias_bar, w_x_bar, w_u_bar


def _action_encoder_fused(kernels, p: _Params, c: _Consts, a):
    rows, action_dim = a.shape
    embed_dim = c.enc_w.shape[0]
    ua, na, d1a, d2a, sa = (a.new_empty(rows, embed_dim) for _ in range(5))
    rstd_a = a.new_empty(rows, 1)
    params = [t.detach().contiguous() for t in (p.enc_b, p.enc_gamma, p.enc_beta)]
    kernels("action_encoder", a.contiguous().data_ptr(), c.enc_w_t.data_ptr(), *(t.data_ptr() for t in params),
            p.enc_eps, ua.data_ptr(), na.data_ptr(), rstd_a.data_ptr(), d1a.data_ptr(), d2a.data_ptr(), sa.data_ptr(),
            dtype=a.dtype, shape=(rows, embed_dim, action_dim))
    return ua, na, rstd_a, d1a, d2a, sa


def _action_encoder_adjoint_fused(kernels, c: _Consts, grad_u, sa, na):
    (rows, embed_dim), action_dim = na.shape, c.enc_w.shape[1]
    gna, qa = torch.empty_like(na), torch.empty_like(na)
    ta, grad = na.new_empty(rows, 1), na.new_empty(rows, action_dim)
    kernels("action_encoder_adjoint", grad_u.data_ptr(), sa.data_ptr(), na.data_ptr(), c.enc_w_c_t.data_ptr(),
            gna.data_ptr(), ta.data_ptr(), qa.data_ptr(), grad.data_ptr(), dtype=na.dtype,
            shape=(rows, embed_dim, action_dim))
    return gna, ta, qa, grad


def _action_encoder_backward_fused(kernels, s: dict, c: _Consts, grad_bar, gamma_a):
    na = s["na"]
    (rows, embed_dim), action_dim = na.shape, c.enc_w.shape[1]
    grad_u_bar, na_bar, ha_bar = (torch.empty_like(na) for _ in range(3))
    r_a_bar, gamma_a_bar = na.new_empty(rows, 1), torch.zeros_like(gamma_a)
    enc_w_c_bar = torch.zeros_like(c.enc_w)
    kernels("action_encoder_backward", grad_bar.contiguous().data_ptr(), c.enc_w_c_t.data_ptr(), na.data_ptr(),
            s["ta"].data_ptr(), s["gna"].data_ptr(), s["sa"].data_ptr(), s["grad_u"].data_ptr(), s["d1a"].data_ptr(),
            s["d2a"].data_ptr(), s["rstd_a"].data_ptr(), gamma_a.contiguous().data_ptr(), s["qa"].data_ptr(),
            grad_u_bar.data_ptr(), na_bar.data_ptr(), ha_bar.data_ptr(), r_a_bar.data_ptr(), gamma_a_bar.data_ptr(),
            enc_w_c_bar.data_ptr(), dtype=na.dtype, shape=(rows, embed_dim, action_dim))
    return grad_u_bar, na_bar, ha_bar, r_a_bar, gamma_a_bar, _centred(enc_w_c_bar)


def _action_encoder_backward_finish_fused(kernels, s: dict, c: _Consts, ua_bar, ha_bar, na_bar, r_a_bar, gamma_a,
                                          gamma_a_bar):
    na = s["na"]
    (rows, embed_dim), action_dim = na.shape, c.enc_w.shape[1]
    plan_bar = na.new_empty(rows, action_dim)
    beta_a_bar, enc_b_bar = torch.zeros_like(gamma_a_bar), torch.zeros_like(gamma_a_bar)
    enc_w_bar = torch.zeros_like(c.enc_w)
    kernels("action_encoder_backward_finish", ua_bar.contiguous().data_ptr(), s["d1a"].data_ptr(), ha_bar.data_ptr(),
            na_bar.data_ptr(), r_a_bar.data_ptr(), na.data_ptr(), s["rstd_a"].data_ptr(),
            gamma_a.contiguous().data_ptr(), c.enc_w_t.data_ptr(), s["a"].contiguous().data_ptr(), plan_bar.data_ptr(),
            gamma_a_bar.data_ptr(), beta_a_bar.data_ptr(), enc_w_bar.data_ptr(), enc_b_bar.data_ptr(),
            dtype=na.dtype, shape=(rows, embed_dim, action_dim))
    return plan_bar, gamma_a_bar, beta_a_bar, enc_w_bar, enc_b_bar


class _InnerGradient(torch.autograd.Function):
    """The plan gradient of one update (:func:`_inner_gradient`) as one autograd node, whose
    backward (the second-order terms: the reverse of the unroll *and* of its adjoint) is written
    by hand, mostly batched over steps, so the outer backward costs a few ops per step.

    Inputs: ``plan [H, B, A], x0, x_goal, V, c, γ_a, β_a, W (the whole transition weight), b, γ, β``
    and, not differentiated, the :class:`_Params` / :class:`_Consts`, masks, hmin and δ.
    Outputs: the plan gradient ``[H, B, A]`` and the final latent (not differentiable).
    """

    @staticmethod
    def forward(ctx, plan, x0, x_goal, enc_w, enc_b, enc_gamma, enc_beta, weight, bias, gamma, beta,
                p, c, masks, masks_f, hmin, huber_delta, kernels):
        grad, latent, saved = _inner_gradient(p, c, plan, x0, x_goal, masks, masks_f, hmin, huber_delta, kernels)
        ctx.saved = saved
        ctx.consts = (p, c, masks, masks_f, hmin, kernels)
        ctx.mark_non_differentiable(latent)
        return grad, latent

    @staticmethod
    @once_differentiable
    def backward(ctx, grad_bar, _latent_bar):
        s = ctx.saved
        p, c, masks, masks_f, hmin, kernels = ctx.consts
        steps, batch, action_dim = grad_bar.shape
        rows = steps * batch
        gamma_a, gamma = p.enc_gamma.detach(), p.gamma.detach()
        # -- the plan gradient G = qa @ (C V) --
        grad_bar = grad_bar.reshape(rows, action_dim)
        grad_u_bar, na_bar, ha_bar, r_a_bar, gamma_a_bar, enc_w_bar = _action_encoder_backward(
            s, c, grad_bar, gamma_a, kernels)
        # -- the adjoint recursion, reversed (runs forward in time), and through q = gn - n t and
        #    scale = m swish'(h) γ r the LayerNorms' statistics (n, r) --
        g_bar, h_bar, z_bar_stats, gamma_bar, w_x_c_bar, w_u_c_bar = _adjoint_reversed_with_statistics(
            s, c, grad_u_bar, gamma, masks, masks_f, hmin, kernels)
        # -- dL/dx_T and the clamp --
        x_bar = g_bar * s["clamp_ok"]
        x_goal_bar = -x_bar
        # -- the unroll, reversed --
        ua_bar, x0_bar, gamma_bar, beta_bar, bias_bar, w_x_bar, w_u_bar = _unroll_reversed_with_finish(
            s, c, x_bar, z_bar_stats, h_bar, gamma_bar, masks, masks_f, hmin, kernels)
        # the adjoint used C W_x and C W_u: their gradients, centred, join the unroll's
        w_x_bar = w_x_bar + _centred(w_x_c_bar)
        w_u_bar = w_u_bar + _centred(w_u_c_bar)
        # -- the action encoder u = swish(LN(a Vᵀ + c)) --
        plan_bar, gamma_a_bar, beta_a_bar, enc_w_bar2, enc_b_bar = _action_encoder_backward_finish(
            s, c, ua_bar, ha_bar, na_bar, r_a_bar, gamma_a, gamma_a_bar, kernels)
        plan_bar = plan_bar.view(steps, batch, action_dim)
        enc_w_bar = enc_w_bar + enc_w_bar2
        weight_bar = torch.cat([w_x_bar, w_u_bar], dim=1)
        return (plan_bar, x0_bar, x_goal_bar, enc_w_bar, enc_b_bar, gamma_a_bar, beta_a_bar, weight_bar,
                bias_bar, gamma_bar, beta_bar, None, None, None, None, None, None, None)


def _plan_inference(p: _Params, c: _Consts, plan, x0, x_goal, masks, masks_f, hmin: int, *, num_steps: int,
                    step_sizes, huber_delta: float, grad_clip: float, return_losses: bool):
    """Test-time planning (inference mode): the same math as :func:`_inner_gradient`, on buffers
    allocated once per call whose per-step views are taken once, so each of the ``num_steps``
    updates is only the unavoidable per-step ops (no stacking, no per-update views). Updates the
    time-major ``plan [H, B, A]`` in place; returns the per-update planning losses."""
    steps, batch, action_dim = plan.shape
    latent_dim, embed_dim = c.w_u.shape
    rows = steps * batch
    masked = hmin < steps
    new = lambda *shape: plan.new_empty(shape)  # noqa: E731
    pre, z, n, scale, n_mean, q = (new(steps, batch, latent_dim) for _ in range(6))
    mean, rstd = new(steps, batch, 1), new(steps, batch, 1)
    pre_l, z_l, n_l, scale_l, n_mean_l, q_l = (t.unbind(0) for t in (pre, z, n, scale, n_mean, q))
    a = plan.view(rows, action_dim)
    means, rstds = [None] * steps, [None] * steps
    losses = []
    # The adjoint's per-step buffers: g_j (the GEMM's output) and a scratch gn.
    g_buf, gn = new(steps, batch, latent_dim), new(batch, latent_dim)
    g_l = g_buf.unbind(0)
    # For one plan (B=1) t_j = gn . m_j is a [1, D] x [D, 1] GEMM, one op instead of mul + sum.
    single = batch == 1
    if single:
        t_buf = new(steps, 1, 1)
        t_l, n_mean_cols = t_buf.unbind(0), [m.t() for m in n_mean_l]
    for update in range(num_steps):
        za = torch.addmm(p.enc_b, a, c.enc_w_t)
        ha, mean_a, rstd_a = torch.native_layer_norm(za, (embed_dim,), p.enc_gamma, p.enc_beta, p.enc_eps)
        torch.addmm(p.bias, F.silu(ha), c.w_u_t, out=pre.view(rows, latent_dim))
        latent = x0
        for j in range(steps):
            h, means[j], rstds[j] = torch.native_layer_norm(torch.addmm(pre_l[j], latent, c.w_x_t, out=z_l[j]),
                                                            (latent_dim,), p.gamma, p.beta, p.eps)
            nxt = F.silu(h, inplace=True)  # h is not needed again: it is rebuilt from n below
            latent = nxt if j < hmin else torch.lerp(latent, nxt, masks[j])
        torch.cat(means, out=mean.view(rows, 1))
        torch.cat(rstds, out=rstd.view(rows, 1))
        torch.mul(torch.sub(z, mean), rstd, out=n)
        h = torch.addcmul(p.beta, n, p.gamma)
        sig = torch.sigmoid(h)
        d1 = (h * (1 - sig)).add_(1).mul_(sig)
        torch.mul(d1, p.gamma * rstd if not masked else p.gamma * rstd * masks_f, out=scale)
        residual = latent - x_goal
        if return_losses:
            losses.append(planning_loss(latent, x_goal, huber_delta))
        g = residual.clamp_(-huber_delta, huber_delta)
        torch.div(n, latent_dim, out=n_mean)
        for j in range(steps - 1, -1, -1):
            torch.mul(g, scale_l[j], out=gn)
            t = torch.mm(gn, n_mean_cols[j], out=t_l[j]) if single else (gn * n_mean_l[j]).sum(-1, keepdim=True)
            qj = torch.addcmul(gn, n_l[j], t, value=-1, out=q_l[j])
            if j == 0:
                break
            step = torch.mm(qj, c.w_x_c, out=g_l[j])
            g = step if j < hmin else torch.lerp(g, step, masks[j])
        grad_u = torch.mm(q.view(rows, latent_dim), c.w_u_c)
        na = _normalised(za, mean_a, rstd_a)
        sig_a = torch.sigmoid(ha)
        gna = grad_u * ((ha * (1 - sig_a)).add_(1).mul_(sig_a) * p.enc_gamma * rstd_a)
        qa = torch.addcmul(gna, na, (gna * na).mean(-1, keepdim=True), value=-1)
        grad = torch.mm(qa, c.enc_w_c)
        a.add_(grad.clamp_(-grad_clip, grad_clip), alpha=-step_size_at(step_sizes, update))
    return losses


def _plan_inference_fused(kernels, p: _Params, c: _Consts, plan, x0, x_goal, masks, masks_f, hmin: int, *,
                          num_steps: int, step_sizes, huber_delta: float, grad_clip: float, return_losses: bool):
    """Test-time planning with the fused kernels: each update is training's forward
    (:func:`_inner_gradient`) and an in-place step, the same math as :func:`_plan_inference`."""
    losses = []
    for update in range(num_steps):
        grad, latent, _ = _inner_gradient(p, c, plan, x0, x_goal, masks, masks_f, hmin, huber_delta, kernels)
        if return_losses:
            losses.append(planning_loss(latent, x_goal, huber_delta))
        plan.add_(grad.clamp_(-grad_clip, grad_clip), alpha=-step_size_at(step_sizes, update))
    return losses


_warned_fallback: set[type] = set()


def gdp_plan_fast(
    dynamics,
    x0: torch.Tensor,
    x_goal: torch.Tensor,
    init_plan: torch.Tensor,
    *,
    horizon: torch.Tensor | int,
    num_steps: int = 40,
    step_sizes: Sequence[float] = (0.5, 0.25),
    huber_delta: float = 0.85,
    grad_clip: float = 25.0,
    create_graph: bool = False,
    return_losses: bool = False,
):
    """Algorithm 1, same arguments, returns and semantics as :func:`~upn_trl.modules.planners.gdp.gdp_plan`.

    For a :class:`~upn_trl.modules.dynamics.LatentDynamics` (see :func:`supports_fast_path`) the
    inner plan gradient is the hand-written adjoint described in this module's docstring; the
    steps past the largest horizon are never unrolled (they get no gradient, their actions stay
    as initialised). With ``create_graph=False`` everything runs under ``torch.inference_mode()``.

    For any other dynamics module this calls :func:`gdp_plan` (autograd) and warns once per
    dynamics class.

    Examples:
        >>> import torch
        >>> from upn_trl.modules import LatentDynamics
        >>> g = LatentDynamics(16, action_dim=2, action_embed_dim=8)
        >>> plan = gdp_plan_fast(g, torch.zeros(3, 16), torch.ones(3, 16), torch.zeros(3, 5, 2),
        ...                      horizon=torch.tensor([5, 3, 1]), num_steps=4)
        >>> plan.shape
        torch.Size([3, 5, 2])
    """
    kwargs = dict(horizon=horizon, num_steps=num_steps, step_sizes=step_sizes, huber_delta=huber_delta,
                  grad_clip=grad_clip, create_graph=create_graph, return_losses=return_losses)
    if not supports_fast_path(dynamics):
        if type(dynamics) not in _warned_fallback:
            _warned_fallback.add(type(dynamics))
            warnings.warn(f"gdp_plan_fast has no hand-written adjoint for {type(dynamics).__name__}; "
                          "planning with the autograd reference gdp_plan", stacklevel=2)
        return gdp_plan(dynamics, x0, x_goal, init_plan, **kwargs)
    batch, plan_length = init_plan.shape[:2]
    if x0.shape[0] != batch or x_goal.shape[0] != batch:
        raise ValueError(f"x0 {list(x0.shape)}, x_goal {list(x_goal.shape)} and init_plan "
                         f"{list(init_plan.shape)} must share the batch size")
    horizon_t = torch.as_tensor(horizon, device=init_plan.device).reshape(-1).expand(batch)
    hmin = min(max(int(horizon_t.min()), 0), plan_length) if batch else 0
    hmax = min(max(int(horizon_t.max()), 0), plan_length) if batch else 0
    mask_tm = horizon_mask(horizon_t, hmax, batch, device=init_plan.device).t().unsqueeze(-1)  # [H, B, 1]
    masks_f = mask_tm.to(init_plan.dtype).contiguous()  # contiguous: the fused kernels read its rows
    masks = list(masks_f.unbind(0))  # per step [B, 1], 0/1 weights of torch.lerp (cheaper than where)
    losses = []
    # Test time runs in inference mode (less per-op bookkeeping); the result is cloned out of it.
    with torch.enable_grad() if create_graph else torch.inference_mode():
        if not create_graph:
            x0, x_goal, init_plan = x0.detach(), x_goal.detach(), init_plan.detach()
        p = _params(dynamics)
        if not create_graph:
            p = _Params(*(t.detach() if isinstance(t, torch.Tensor) else t for t in p))
        c = _consts(p)
        weight = _fc_ln_swish_parts(dynamics.transition)[0].weight  # W = [W_x, W_u], one autograd leaf
        # The recursions as fused CPU kernels where they can be built (the same math).
        kernels = fused_kernels() if FusedKernels.supports(init_plan, x0, x_goal, weight) else None
        plan = init_plan.transpose(0, 1)[:hmax]  # time-major active steps [H, B, A]
        # The inference path updates the plan in place: copy it, since for B=1 (or a single step)
        # the transposed slice is already contiguous and .contiguous() would alias init_plan.
        plan = plan.contiguous() if create_graph else plan.clone(memory_format=torch.contiguous_format)
        if not create_graph and hmax > 0:
            inference = _plan_inference if kernels is None else partial(_plan_inference_fused, kernels)
            losses = inference(p, c, plan, x0, x_goal, masks, masks_f, hmin, num_steps=num_steps,
                               step_sizes=step_sizes, huber_delta=huber_delta, grad_clip=grad_clip,
                               return_losses=return_losses)
        for update in range(num_steps if create_graph or hmax == 0 else 0):
            if hmax == 0:
                latent = x0
            else:
                grad, latent = _InnerGradient.apply(
                    plan, x0, x_goal, p.enc_w, p.enc_b, p.enc_gamma, p.enc_beta, weight, p.bias, p.gamma,
                    p.beta, p, c, masks, masks_f, hmin, huber_delta, kernels)
                plan = torch.add(plan, grad.clamp(-grad_clip, grad_clip), alpha=-step_size_at(step_sizes, update))
            if return_losses:
                with torch.no_grad():
                    losses.append(planning_loss(latent, x_goal, huber_delta))
        if num_steps == 0 or hmax == 0:
            result = init_plan
        elif hmax == plan_length:
            result = plan.transpose(0, 1).contiguous()
        else:
            result = torch.cat([plan.transpose(0, 1), init_plan[:, hmax:]], dim=1)
    if not create_graph:
        result = result.clone()
        losses = [loss.clone() for loss in losses]
    if return_losses:
        return result, torch.stack(losses) if losses else x0.new_zeros(0, batch)
    return result
