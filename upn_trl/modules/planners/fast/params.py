"""The tensors of a :class:`~upn_trl.modules.dynamics.LatentDynamics`, split the way the hand-written
adjoint uses them (:class:`Params`), and the constants it derives from them once per planning call
(:class:`Consts`)."""

from __future__ import annotations

from typing import NamedTuple

import torch
from torch import nn

from upn_trl.modules.dynamics import LatentDynamics

__all__ = ["Consts", "Params", "centred", "consts_of", "params_of", "supports_fast_path", "transition_weight"]


class Params(NamedTuple):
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
    """True when :func:`~upn_trl.modules.planners.fast.gdp_plan_fast` has a hand-written adjoint for ``dynamics``: a
    :class:`LatentDynamics` built of the standard Linear + LayerNorm(affine) + SiLU blocks."""
    if not isinstance(dynamics, LatentDynamics):
        return False
    return _fc_ln_swish_parts(dynamics.action_encoder) is not None and _fc_ln_swish_parts(dynamics.transition) is not None


def params_of(dynamics: LatentDynamics) -> Params:
    """The parameters of ``dynamics`` (which :func:`supports_fast_path`), as views of its weights."""
    enc_lin, enc_ln = _fc_ln_swish_parts(dynamics.action_encoder)
    lin, ln = _fc_ln_swish_parts(dynamics.transition)
    latent_dim = dynamics.latent_dim
    return Params(
        enc_lin.weight, enc_lin.bias, enc_ln.weight, enc_ln.bias, enc_ln.eps,
        lin.weight[:, :latent_dim], lin.weight[:, latent_dim:], lin.bias, ln.weight, ln.bias, ln.eps,
    )


def transition_weight(dynamics: LatentDynamics) -> nn.Parameter:
    """``W = [W_x, W_u]``, the transition's whole weight: one autograd leaf (``Params`` holds views)."""
    return _fc_ln_swish_parts(dynamics.transition)[0].weight


class Consts(NamedTuple):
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


def centred(w: torch.Tensor) -> torch.Tensor:
    """``C w`` with ``C = I - 11ᵀ/D`` (rows centred): LayerNorm's centring folded into a weight, and
    likewise the gradient of a weight used that way."""
    return w - w.mean(0, keepdim=True)


def consts_of(p: Params) -> Consts:
    """The derived weights of ``p`` (no graph); the transposes are contiguous: the fused kernels read
    them as rows."""
    with torch.no_grad():
        w_x, w_u, enc_w = p.w_x.detach(), p.w_u.detach(), p.enc_w.detach()
        w_x_c, w_u_c, enc_w_c = (centred(w).contiguous() for w in (w_x, w_u, enc_w))
        return Consts(w_x.t().contiguous(), w_x, w_x_c, w_x_c.t().contiguous(), w_u.t().contiguous(),
                      w_u.contiguous(), w_u_c, w_u_c.t().contiguous(),
                      enc_w.t().contiguous(), enc_w, enc_w_c, enc_w_c.t().contiguous())

