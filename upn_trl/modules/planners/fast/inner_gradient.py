"""One plan update's inner gradient ``∇_plan Σ_b L_plan`` by the hand-written adjoint, and the same
as one autograd node (:class:`InnerGradient`) whose backward, the second-order terms, is written
by hand too. Both run their recursions through ``ops``: :class:`~.torch_ops.TorchOps`
(``impl="fast"``) or :class:`~.fused_ops.FusedOps` (``impl="fused"``), the same math.
"""

from __future__ import annotations

import torch
from torch.autograd.function import once_differentiable

from upn_trl.modules.planners.fast.params import Consts, Params, centred

__all__ = ["InnerGradient", "inner_gradient"]


def inner_gradient(p: Params, c: Consts, plan, x0, x_goal, masks, masks_f, hmin: int, huber_delta: float, ops):
    """``∇_plan Σ_b L_plan`` for a time-major plan ``[H, B, A]`` (H = the largest horizon), the final
    latent, and what :class:`InnerGradient`'s backward needs. ``masks[j]`` is the ``[B, 1]`` 0/1
    mask of step j (only used for j >= hmin; all rows are valid before), ``masks_f`` all of them
    ``[H, B, 1]``; ``ops`` runs the recursions (torch ops or the fused kernels)."""
    steps, batch, action_dim = plan.shape
    # The action encoder, for all steps at once.
    a = plan.reshape(steps * batch, action_dim)
    ua, na, rstd_a, d1a, d2a, sa = ops.action_encoder(p, c, a)
    # Unroll: the transition's GEMMs, LayerNorm (mean and 1/σ come with it), swish, and the hold past
    # the horizon.
    x, latent, n, rstd, d1, d2, scale = ops.unroll(p, c, ua.view(steps, batch, -1), x0, masks, masks_f, hmin)
    # Adjoint: dL/dx_T of the summed Huber loss is the clamped residual.
    residual = latent - x_goal
    g_all, q_all, t_all, grad_u = ops.adjoint(c, residual.clamp(-huber_delta, huber_delta), n, scale, masks, masks_f,
                                              hmin)
    # Back through the action encoder, all steps at once.
    gna, ta, qa, grad = ops.action_encoder_adjoint(c, grad_u, sa, na)
    grad = grad.view(steps, batch, action_dim)
    saved = dict(
        a=a, na=na, rstd_a=rstd_a, d1a=d1a, d2a=d2a, ua=ua, grad_u=grad_u, gna=gna, ta=ta, qa=qa, sa=sa,
        x=x, n=n, rstd=rstd, d1=d1, d2=d2, scale=scale, g=g_all,
        q=q_all, t=t_all, clamp_ok=(residual >= -huber_delta) & (residual <= huber_delta),
    )
    return grad, latent, saved


class InnerGradient(torch.autograd.Function):
    """The plan gradient of one update (:func:`inner_gradient`) as one autograd node, whose
    backward (the second-order terms: the reverse of the unroll *and* of its adjoint) is written
    by hand, mostly batched over steps, so the outer backward costs a few ops per step.
    ``tests/modules/test_gdp_fast.py`` checks it with ``gradcheck``. (The reference instead
    differentiates autograd's own backward of LayerNorm a second time.)

    Inputs: ``plan [H, B, A], x0, x_goal, V, c, γ_a, β_a, W (the whole transition weight), b, γ, β``
    and, not differentiated, the :class:`Params` / :class:`Consts`, masks, hmin, δ and ``ops``.
    Outputs: the plan gradient ``[H, B, A]`` and the final latent (not differentiable).
    """

    @staticmethod
    def forward(ctx, plan, x0, x_goal, enc_w, enc_b, enc_gamma, enc_beta, weight, bias, gamma, beta,
                p, c, masks, masks_f, hmin, huber_delta, ops):
        grad, latent, saved = inner_gradient(p, c, plan, x0, x_goal, masks, masks_f, hmin, huber_delta, ops)
        ctx.saved = saved
        ctx.consts = (p, c, masks, masks_f, hmin, ops)
        ctx.mark_non_differentiable(latent)
        return grad, latent

    @staticmethod
    @once_differentiable
    def backward(ctx, grad_bar, _latent_bar):
        s = ctx.saved
        p, c, masks, masks_f, hmin, ops = ctx.consts
        steps, batch, action_dim = grad_bar.shape
        rows = steps * batch
        gamma_a, gamma = p.enc_gamma.detach(), p.gamma.detach()
        # -- the plan gradient G = qa @ (C V) --
        grad_bar = grad_bar.reshape(rows, action_dim)
        grad_u_bar, na_bar, ha_bar, r_a_bar, gamma_a_bar, enc_w_bar = ops.action_encoder_backward(
            s, c, grad_bar, gamma_a)
        # -- the adjoint recursion, reversed (runs forward in time), and through q = gn - n t and
        #    scale = m swish'(h) γ r the LayerNorms' statistics (n, r) --
        g_bar, h_bar, z_bar_stats, gamma_bar, w_x_c_bar, w_u_c_bar = ops.adjoint_reversed_with_statistics(
            s, c, grad_u_bar, gamma, masks, masks_f, hmin)
        # -- dL/dx_T and the clamp --
        x_bar = g_bar * s["clamp_ok"]
        x_goal_bar = -x_bar
        # -- the unroll, reversed --
        ua_bar, x0_bar, gamma_bar, beta_bar, bias_bar, w_x_bar, w_u_bar = ops.unroll_reversed_with_finish(
            s, c, x_bar, z_bar_stats, h_bar, gamma_bar, masks, masks_f, hmin)
        # the adjoint used C W_x and C W_u: their gradients, centred, join the unroll's
        w_x_bar = w_x_bar + centred(w_x_c_bar)
        w_u_bar = w_u_bar + centred(w_u_c_bar)
        # -- the action encoder u = swish(LN(a Vᵀ + c)) --
        plan_bar, gamma_a_bar, beta_a_bar, enc_w_bar2, enc_b_bar = ops.action_encoder_backward_finish(
            s, c, ua_bar, ha_bar, na_bar, r_a_bar, gamma_a, gamma_a_bar)
        plan_bar = plan_bar.view(steps, batch, action_dim)
        enc_w_bar = enc_w_bar + enc_w_bar2
        weight_bar = torch.cat([w_x_bar, w_u_bar], dim=1)
        return (plan_bar, x0_bar, x_goal_bar, enc_w_bar, enc_b_bar, gamma_a_bar, beta_a_bar, weight_bar,
                bias_bar, gamma_bar, beta_bar, None, None, None, None, None, None, None)
