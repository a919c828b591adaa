"""The gradient-descent planner (Algorithm 1) with a hand-written inner gradient.

:func:`gdp_plan_fast` computes exactly what :func:`upn_trl.modules.gdp.gdp_plan` computes (the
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

Because these are plain differentiable torch ops, ``create_graph=True`` needs nothing special:
the outer loss (imitation) is back-propagated through them by autograd *once* (first order).
The reference differentiates autograd's own backward of LayerNorm a second time, which is what
makes it slow (hundreds of thousands of tiny ops per training update).

Any other dynamics module is planned through with the reference :func:`gdp_plan`; a
``UserWarning`` says so once.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from typing import NamedTuple

import torch
from torch import nn
from torch.nn import functional as F

from upn_trl.modules.dynamics import LatentDynamics
from upn_trl.modules.gdp import gdp_plan, horizon_mask, planning_loss, step_size_at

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


def _layer_norm_stats(z: torch.Tensor, eps: float) -> tuple[torch.Tensor, torch.Tensor]:
    """``(n, 1/σ)`` of a LayerNorm over the last dim: ``n = (z - mean) / σ`` (biased variance)."""
    centred = z - z.mean(-1, keepdim=True)  # two passes: torch.var_mean is slow on CPU here
    rstd = torch.rsqrt((centred * centred).mean(-1, keepdim=True) + eps)
    return centred * rstd, rstd


def _swish_grad(h: torch.Tensor) -> torch.Tensor:
    """``d swish(h) / dh = σ(h) (1 + h (1 - σ(h)))``."""
    s = torch.sigmoid(h)
    return s * (1 + h * (1 - s))


def _plan_gradient(p: _Params, plan: torch.Tensor, x0, x_goal, masks, masks_f, hmin: int, huber_delta: float):
    """``∇_plan Σ_b L_plan`` for a time-major plan ``[H, B, A]`` (H = the largest horizon), and
    the final latent. ``masks[j]`` is the ``[B, 1]`` bool mask of step j (used for j >= hmin)."""
    steps, batch, action_dim = plan.shape
    latent_dim, embed_dim = p.w_u.shape
    # Action encoder and the action half of the transition, for all steps in one GEMM each.
    za = torch.addmm(p.enc_b, plan.reshape(steps * batch, action_dim), p.enc_w.t())
    ha = F.layer_norm(za, (embed_dim,), p.enc_gamma, p.enc_beta, p.enc_eps)
    pre = torch.addmm(p.bias, F.silu(ha), p.w_u.t()).view(steps, batch, latent_dim)
    w_x_t = p.w_x.t()
    # Unroll.
    latent = x0
    zs, hs = [], []
    for j, pre_j in enumerate(pre.unbind(0)):
        z = torch.addmm(pre_j, latent, w_x_t)
        h = F.layer_norm(z, (latent_dim,), p.gamma, p.beta, p.eps)
        nxt = F.silu(h)
        latent = nxt if j < hmin else torch.where(masks[j], nxt, latent)
        zs.append(z)
        hs.append(h)
    # What the adjoint needs from the forward, batched over all steps.
    n, rstd = _layer_norm_stats(torch.stack(zs), p.eps)
    scale = _swish_grad(torch.stack(hs)) * p.gamma * rstd
    if hmin < steps:
        scale = scale * masks_f
    n_mean = n / latent_dim
    w_x_c = p.w_x - p.w_x.mean(0, keepdim=True)  # C W_x
    # Adjoint: dL/dx_T of the summed Huber loss is the clamped residual.
    g = (latent - x_goal).clamp(-huber_delta, huber_delta)
    scale, n, n_mean = scale.unbind(0), n.unbind(0), n_mean.unbind(0)
    qs = [None] * steps
    for j in range(steps - 1, -1, -1):
        gn = g * scale[j]
        q = torch.addcmul(gn, n[j], (gn * n_mean[j]).sum(-1, keepdim=True), value=-1)
        qs[j] = q
        if j == 0:
            break  # dL/dx0 is not needed for the plan
        step = q @ w_x_c
        g = step if j < hmin else torch.where(masks[j], step, g)
    # Back through the action half of the transition and the action encoder, all steps at once.
    w_u_c = p.w_u - p.w_u.mean(0, keepdim=True)
    grad_u = torch.stack(qs).view(steps * batch, latent_dim) @ w_u_c
    na, rstd_a = _layer_norm_stats(za, p.enc_eps)
    gna = grad_u * (_swish_grad(ha) * p.enc_gamma * rstd_a)
    qa = torch.addcmul(gna, na, (gna * na).sum(-1, keepdim=True), value=-1.0 / embed_dim)
    enc_w_c = p.enc_w - p.enc_w.mean(0, keepdim=True)
    return (qa @ enc_w_c).view(steps, batch, action_dim), latent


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
    """Algorithm 1, same arguments, returns and semantics as :func:`~upn_trl.modules.gdp.gdp_plan`.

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
    masks = list(mask_tm.unbind(0))
    masks_f = mask_tm.to(init_plan.dtype)
    losses = []
    # Test time runs in inference mode (less per-op bookkeeping); the result is cloned out of it.
    with torch.enable_grad() if create_graph else torch.inference_mode():
        if not create_graph:
            x0, x_goal, init_plan = x0.detach(), x_goal.detach(), init_plan.detach()
        p = _params(dynamics)
        if not create_graph:
            p = _Params(*(t.detach() if isinstance(t, torch.Tensor) else t for t in p))
        plan = init_plan.transpose(0, 1)[:hmax].contiguous()  # time-major active steps [H, B, A]
        for update in range(num_steps):
            if hmax == 0:
                latent = x0
            else:
                grad, latent = _plan_gradient(p, plan, x0, x_goal, masks, masks_f, hmin, huber_delta)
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
