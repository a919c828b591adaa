"""The recursions of GDP's hand-written inner gradient as fused C kernels (``impl="fused"``, CPU):
the methods of :class:`~.torch_ops.TorchOps`, each one call into ``gdp_kernels.c`` (whose comments
state each kernel's math: the torch ops', in another summation order). One call runs every step of
a recursion, GEMMs included, with the batch's rows split over torch's threads; the two reversed
recursions also do the outer backward's statistics path and its finish.

Here the outputs are allocated and the kernels called by keyword (:mod:`.kernel_binding` checks
every tensor); the shapes in the comments are the kernels' (time-major ``[H, B, ...]``, the action
encoder's ``[R, ...]`` with ``R = H B``).
"""

from __future__ import annotations

import torch

from upn_trl.modules.planners.fast.kernel_binding import FusedKernels
from upn_trl.modules.planners.fast.params import Consts, Params, centred

__all__ = ["FusedOps"]


def _masks(masks_f: torch.Tensor, hmin: int, steps: int) -> torch.Tensor | None:
    """The ``[H, B, 1]`` 0/1 masks, or None (NULL) when every row is valid at every step."""
    return masks_f if hmin < steps else None


class FusedOps:
    """The recursions as the fused kernels ``kernels`` (:func:`~.kernel_binding.load_kernels`)."""

    def __init__(self, kernels: FusedKernels):
        self.kernels = kernels

    def action_encoder(self, p: Params, c: Consts, a):
        rows, embed_dim = a.shape[0], c.enc_w.shape[0]
        ua, na, d1a, d2a, sa = (a.new_empty(rows, embed_dim) for _ in range(5))
        rstd_a = a.new_empty(rows, 1)
        self.kernels.action_encoder(a=a.contiguous(), Vt=c.enc_w_t, c=p.enc_b.detach(), gamma=p.enc_gamma.detach(),
                                    beta=p.enc_beta.detach(), eps=p.enc_eps, ua=ua, na=na, rstd=rstd_a, d1=d1a,
                                    d2=d2a, sa=sa)
        return ua, na, rstd_a, d1a, d2a, sa

    def unroll(self, p: Params, c: Consts, ua, x0, masks, masks_f, hmin: int):
        steps, batch, _ = ua.shape
        latent_dim = x0.shape[-1]
        x_all = x0.new_empty(steps + 1, batch, latent_dim)
        x_all[0] = x0
        n, scale, d1, d2 = (x0.new_empty(steps, batch, latent_dim) for _ in range(4))
        rstd = x0.new_empty(steps, batch, 1)
        self.kernels.unroll(u=ua.contiguous(), w_u_t=c.w_u_t, bias=p.bias.detach(), w_x_t=c.w_x_t,
                            gamma=p.gamma.detach(), beta=p.beta.detach(), eps=p.eps, masks=_masks(masks_f, hmin, steps),
                            hmin=hmin, x=x_all, n=n, rstd=rstd, scale=scale, d1=d1, d2=d2)
        return x_all[:steps], x_all[steps], n, rstd, d1, d2, scale

    def adjoint(self, c: Consts, g, n, scale, masks, masks_f, hmin: int):
        steps, batch, _ = n.shape
        g_all, q_all = torch.empty_like(n), torch.empty_like(n)
        t_all, grad_u = n.new_empty(steps, batch, 1), n.new_empty(steps, batch, c.w_u_c.shape[1])
        self.kernels.adjoint(g_T=g.contiguous(), n=n, scale=scale, w_c=c.w_x_c, w_u_c=c.w_u_c,
                             masks=_masks(masks_f, hmin, steps), hmin=hmin, g=g_all, q=q_all, t=t_all, grad_u=grad_u)
        return g_all, q_all, t_all, grad_u.view(steps * batch, -1)

    def action_encoder_adjoint(self, c: Consts, grad_u, sa, na):
        rows, action_dim = na.shape[0], c.enc_w.shape[1]
        gna, qa = torch.empty_like(na), torch.empty_like(na)
        ta, grad = na.new_empty(rows, 1), na.new_empty(rows, action_dim)
        self.kernels.action_encoder_adjoint(grad_u=grad_u, sa=sa, na=na, VcT=c.enc_w_c_t, gna=gna, ta=ta, qa=qa,
                                            grad=grad)
        return gna, ta, qa, grad

    def action_encoder_backward(self, s: dict, c: Consts, grad_bar, gamma_a):
        na = s["na"]
        grad_u_bar, na_bar, ha_bar = (torch.empty_like(na) for _ in range(3))
        r_a_bar, gamma_a_bar = na.new_empty(na.shape[0], 1), torch.zeros_like(gamma_a)
        enc_w_c_bar = torch.zeros_like(c.enc_w)
        self.kernels.action_encoder_backward(
            grad_bar=grad_bar.contiguous(), VcT=c.enc_w_c_t, na=na, ta=s["ta"], gna=s["gna"], sa=s["sa"],
            grad_u=s["grad_u"], d1=s["d1a"], d2=s["d2a"], rstd=s["rstd_a"], gamma=gamma_a.contiguous(), qa=s["qa"],
            grad_u_bar=grad_u_bar, na_bar=na_bar, ha_bar=ha_bar, r_bar=r_a_bar, gamma_bar=gamma_a_bar,
            Vc_bar=enc_w_c_bar)
        return grad_u_bar, na_bar, ha_bar, r_a_bar, gamma_a_bar, centred(enc_w_c_bar)

    def adjoint_reversed_with_statistics(self, s: dict, c: Consts, grad_u_bar, gamma, masks, masks_f, hmin: int):
        n = s["n"]
        steps, batch, latent_dim = n.shape
        g_bar = n.new_empty(steps + 1, batch, latent_dim)  # g_bar[j + 1]: after step j
        h_bar, z_bar_stats = torch.empty_like(n), torch.empty_like(n)
        gamma_bar = torch.zeros_like(gamma)
        w_x_c_bar, w_u_c_bar = torch.zeros_like(c.w_x_c), torch.zeros_like(c.w_u_c)
        self.kernels.adjoint_reversed(
            grad_u_bar=grad_u_bar.view(steps, batch, -1), w_u_c_t=c.w_u_c_t, n=n, scale=s["scale"], w_c_t=c.w_x_c_t,
            masks=_masks(masks_f, hmin, steps), hmin=hmin, t=s["t"], g=s["g"], q=s["q"], d1=s["d1"], d2=s["d2"],
            rstd=s["rstd"], gamma=gamma.contiguous(), g_bar=g_bar, h_bar=h_bar, z_stats=z_bar_stats,
            gamma_bar=gamma_bar, w_c_bar=w_x_c_bar, w_u_c_bar=w_u_c_bar)
        return g_bar[steps], h_bar, z_bar_stats, gamma_bar, w_x_c_bar, w_u_c_bar

    def unroll_reversed_with_finish(self, s: dict, c: Consts, x_bar, z_bar_stats, h_bar, gamma_bar, masks, masks_f,
                                    hmin: int):
        n = s["n"]
        steps, batch, latent_dim = n.shape
        embed_dim = c.w_u.shape[1]
        z_bar, ua_bar = torch.empty_like(n), n.new_empty(steps, batch, embed_dim)
        x0_bar = n.new_empty(batch, latent_dim)
        beta_bar, bias_bar = torch.zeros_like(gamma_bar), torch.zeros_like(gamma_bar)
        w_x_bar, w_u_bar = torch.zeros_like(c.w_x_c), torch.zeros_like(c.w_u_c)
        self.kernels.unroll_reversed(
            x_bar_T=x_bar.contiguous(), z_stats=z_bar_stats, scale=s["scale"], n=n, d1=s["d1"], h_bar=h_bar,
            w_c=c.w_x_c, w_u=c.w_u, x=s["x"], u=s["ua"].view(steps, batch, embed_dim),
            masks=_masks(masks_f, hmin, steps), hmin=hmin, z_bar=z_bar, u_bar=ua_bar, x0_bar=x0_bar,
            gamma_bar=gamma_bar, beta_bar=beta_bar, bias_bar=bias_bar, w_x_bar=w_x_bar, w_u_bar=w_u_bar)
        return ua_bar.view(steps * batch, embed_dim), x0_bar, gamma_bar, beta_bar, bias_bar, w_x_bar, w_u_bar

    def action_encoder_backward_finish(self, s: dict, c: Consts, ua_bar, ha_bar, na_bar, r_a_bar, gamma_a,
                                       gamma_a_bar):
        na = s["na"]
        plan_bar = na.new_empty(na.shape[0], c.enc_w.shape[1])
        beta_a_bar, enc_b_bar = torch.zeros_like(gamma_a_bar), torch.zeros_like(gamma_a_bar)
        enc_w_bar = torch.zeros_like(c.enc_w)
        self.kernels.action_encoder_backward_finish(
            ua_bar=ua_bar.contiguous(), d1=s["d1a"], ha_bar=ha_bar, na_bar=na_bar, r_bar=r_a_bar, na=na,
            rstd=s["rstd_a"], gamma=gamma_a.contiguous(), Vt=c.enc_w_t, a=s["a"].contiguous(), plan_bar=plan_bar,
            gamma_bar=gamma_a_bar, beta_bar=beta_a_bar, V_bar=enc_w_bar, c_bar=enc_b_bar)
        return plan_bar, gamma_a_bar, beta_a_bar, enc_w_bar, enc_b_bar
