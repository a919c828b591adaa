"""Algorithm 1 with a hand-written inner gradient: :func:`gdp_plan_fast` (``impl="fast"``, torch
ops, any device) and :func:`gdp_plan_fused` (``impl="fused"``, the same recursions as fused C
kernels, CPU).

Both compute exactly what :func:`upn_trl.modules.planners.gdp.gdp_plan` computes (the tests in
``tests/modules/test_gdp_fast.py`` check plans and outer gradients against it, and gradcheck the
hand-written backward), but for :class:`~upn_trl.modules.dynamics.LatentDynamics` they replace
the inner ``torch.autograd.grad`` by the adjoint of the T-step unroll (:mod:`.torch_ops` states
its math). Under ``create_graph=True`` one plan update is one autograd node
(:class:`~.inner_gradient.InnerGradient`) whose backward is written by hand as well. Test-time
planning runs in inference mode.

Any other dynamics module is planned through with the reference :func:`gdp_plan`; a
``UserWarning`` says so once per dynamics class.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence

import torch
from torch.nn import functional as F

from upn_trl.modules.planners.fast.fused_ops import FusedOps
from upn_trl.modules.planners.fast.inner_gradient import InnerGradient
from upn_trl.modules.planners.fast.kernel_binding import FusedKernels, FusedKernelsUnavailable, load_kernels
from upn_trl.modules.planners.fast.params import (Consts, Params, consts_of, params_of, supports_fast_path,
                                                  transition_weight)
from upn_trl.modules.planners.fast.torch_ops import TorchOps, _normalised
from upn_trl.modules.planners.gdp import gdp_plan, horizon_mask, planning_loss, step_size_at

__all__ = ["fused_kernels_or_none", "gdp_plan_fast", "gdp_plan_fused"]

FUSED_DTYPES = (torch.float32, torch.float64)


def _plan_inference_torch_ops(p: Params, c: Consts, plan, x0, x_goal, masks, masks_f, hmin: int, *, num_steps: int,
                    step_sizes, huber_delta: float, grad_clip: float, return_losses: bool, plan_bound: float | None):
    """Test-time planning as torch ops (inference mode): the same math as
    :func:`~.inner_gradient.inner_gradient`, on buffers allocated once per call whose per-step views
    are taken once, so each of the ``num_steps`` updates is only the unavoidable per-step ops (no
    stacking, no per-update views, nothing the outer backward would need). Updates the time-major
    ``plan [H, B, A]`` in place; returns the per-update planning losses.

    A third statement of the adjoint, beside the torch ops and the C, kept for its speed: folded
    into training's forward (inner_gradient with TorchOps and an in-place step), one plan of T=50,
    40 updates took 1.5-1.6x as long on the CPU (B=1 and B=64, measured on one core)."""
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
        a.add_(grad.clamp_(-grad_clip, grad_clip), alpha=-float(step_size_at(step_sizes, update)))
        if plan_bound is not None:
            a.clamp_(-plan_bound, plan_bound)
    return losses


def _plan_inference_fused(kernels: FusedKernels, p: Params, c: Consts, plan, x0, x_goal, masks_f, hmin: int, *,
                          num_steps: int, step_sizes, huber_delta: float, grad_clip: float, return_losses: bool,
                          plan_bound: float | None):
    """Test-time planning with the fused kernels: each update is the forward of
    :func:`~.inner_gradient.inner_gradient` (the action encoder, the unroll, the adjoint and back
    through the encoder: :class:`~.fused_ops.FusedOps`' four calls) and an in-place step, on
    buffers allocated once, each kernel's arguments checked once
    (:class:`~.kernel_binding.BoundCall`): a plan is 4 x ``num_steps`` kernel calls, and checking
    and allocating at each of them took a plan (T=50, 40 updates, B=1, one core) from 7 ms to
    12 ms. Updates the time-major ``plan [H, B, A]`` in place; returns the per-update planning
    losses."""
    steps, batch, action_dim = plan.shape
    latent_dim, embed_dim = c.w_u.shape
    rows = steps * batch
    new = plan.new_empty
    a = plan.view(rows, action_dim)  # the kernels read the plan in place
    ua, na, d1a, d2a, sa, gna, qa = (new(rows, embed_dim) for _ in range(7))
    rstd_a, ta, grad = new(rows, 1), new(rows, 1), new(rows, action_dim)
    x_all = new(steps + 1, batch, latent_dim)
    x_all[0] = x0
    n, scale, d1, d2, g_all, q_all = (new(steps, batch, latent_dim) for _ in range(6))
    rstd, t_all, grad_u = new(steps, batch, 1), new(steps, batch, 1), new(steps, batch, embed_dim)
    g, latent = new(batch, latent_dim), x_all[steps]
    masks = masks_f if hmin < steps else None
    encode = kernels.action_encoder.bind(a=a, Vt=c.enc_w_t, c=p.enc_b, gamma=p.enc_gamma, beta=p.enc_beta,
                                         eps=p.enc_eps, ua=ua, na=na, rstd=rstd_a, d1=d1a, d2=d2a, sa=sa)
    unroll = kernels.unroll.bind(u=ua.view(steps, batch, embed_dim), w_u_t=c.w_u_t, bias=p.bias, w_x_t=c.w_x_t,
                                 gamma=p.gamma, beta=p.beta, eps=p.eps, masks=masks, hmin=hmin, x=x_all, n=n,
                                 rstd=rstd, scale=scale, d1=d1, d2=d2)
    adjoint = kernels.adjoint.bind(g_T=g, n=n, scale=scale, w_c=c.w_x_c, w_u_c=c.w_u_c, masks=masks, hmin=hmin,
                                   g=g_all, q=q_all, t=t_all, grad_u=grad_u)
    back = kernels.action_encoder_adjoint.bind(grad_u=grad_u.view(rows, embed_dim), sa=sa, na=na, VcT=c.enc_w_c_t,
                                               gna=gna, ta=ta, qa=qa, grad=grad)
    step = grad.view(steps, batch, action_dim)
    losses = []
    for update in range(num_steps):
        encode()
        unroll()
        if return_losses:
            losses.append(planning_loss(latent, x_goal, huber_delta))
        torch.sub(latent, x_goal, out=g).clamp_(-huber_delta, huber_delta)  # dL/dx_T of the summed Huber loss
        adjoint()
        back()
        plan.add_(step.clamp_(-grad_clip, grad_clip), alpha=-float(step_size_at(step_sizes, update)))
        if plan_bound is not None:
            plan.clamp_(-plan_bound, plan_bound)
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
    step_sizes: Sequence[float] | torch.Tensor = (0.5, 0.25),
    huber_delta: float = 0.85,
    grad_clip: float = 25.0,
    create_graph: bool = False,
    return_losses: bool = False,
    plan_bound: float | None = None,
    kernels: FusedKernels | None = None,
):
    """Algorithm 1, same arguments, returns and semantics as :func:`~upn_trl.modules.planners.gdp.gdp_plan`.

    For a :class:`~upn_trl.modules.dynamics.LatentDynamics` (see :func:`supports_fast_path`) the
    inner plan gradient is the hand-written adjoint, as torch ops (or, given ``kernels``, as those
    fused C kernels: :func:`gdp_plan_fused`); the steps past the largest horizon are never
    unrolled (they get no gradient, their actions stay as initialised). With
    ``create_graph=False`` everything runs under ``torch.inference_mode()``.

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
                  grad_clip=grad_clip, create_graph=create_graph, return_losses=return_losses, plan_bound=plan_bound)
    if not supports_fast_path(dynamics):
        if type(dynamics) not in _warned_fallback:
            _warned_fallback.add(type(dynamics))
            warnings.warn(f"the hand-written adjoint has no case for {type(dynamics).__name__}; "
                          "planning with the autograd reference gdp_plan", stacklevel=2)
        return gdp_plan(dynamics, x0, x_goal, init_plan, **kwargs)
    batch, plan_length = init_plan.shape[:2]
    if x0.shape[0] != batch or x_goal.shape[0] != batch:
        raise ValueError(f"x0 {list(x0.shape)}, x_goal {list(x_goal.shape)} and init_plan "
                         f"{list(init_plan.shape)} must share the batch size")
    weight = transition_weight(dynamics)  # W = [W_x, W_u], one autograd leaf
    ops = TorchOps() if kernels is None else FusedOps(kernels)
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
        p = params_of(dynamics)
        if not create_graph:
            p = Params(*(t.detach() if isinstance(t, torch.Tensor) else t for t in p))
        c = consts_of(p)
        plan = init_plan.transpose(0, 1)[:hmax]  # time-major active steps [H, B, A]
        # The inference path updates the plan in place: copy it, since for B=1 (or a single step)
        # the transposed slice is already contiguous and .contiguous() would alias init_plan.
        plan = plan.contiguous() if create_graph else plan.clone(memory_format=torch.contiguous_format)
        if not create_graph and hmax > 0:
            options = dict(num_steps=num_steps, step_sizes=step_sizes, huber_delta=huber_delta, grad_clip=grad_clip,
                           return_losses=return_losses, plan_bound=plan_bound)
            if kernels is None:
                losses = _plan_inference_torch_ops(p, c, plan, x0, x_goal, masks, masks_f, hmin, **options)
            else:
                losses = _plan_inference_fused(kernels, p, c, plan, x0, x_goal, masks_f, hmin, **options)
        for update in range(num_steps if create_graph or hmax == 0 else 0):
            if hmax == 0:
                latent = x0
            else:
                grad, latent = InnerGradient.apply(
                    plan, x0, x_goal, p.enc_w, p.enc_b, p.enc_gamma, p.enc_beta, weight, p.bias, p.gamma,
                    p.beta, p, c, masks, masks_f, hmin, huber_delta, ops)
                step_size, clipped = step_size_at(step_sizes, update), grad.clamp(-grad_clip, grad_clip)
                # a learned step size (a tensor) is differentiated through; a number keeps torch.add's rounding
                plan = (plan - step_size * clipped if isinstance(step_size, torch.Tensor)
                        else torch.add(plan, clipped, alpha=-step_size))
                if plan_bound is not None:
                    plan = plan.clamp(-plan_bound, plan_bound)
            if return_losses:
                with torch.no_grad():
                    losses.append(planning_loss(latent, x_goal, huber_delta))
        if num_steps == 0:
            result = init_plan
        elif hmax == plan_length:
            result = plan.transpose(0, 1).contiguous()
        else:  # the steps no horizon reaches keep their initial actions, clamped under plan_bound as
            # the reference clamps the whole plan at each update
            rest = init_plan[:, hmax:] if plan_bound is None else init_plan[:, hmax:].clamp(-plan_bound, plan_bound)
            result = torch.cat([plan.transpose(0, 1), rest], dim=1) if hmax else rest
    if not create_graph:
        result = result.clone()
        losses = [loss.clone() for loss in losses]
    if return_losses:
        return result, torch.stack(losses) if losses else x0.new_zeros(0, batch)
    return result


_warned_unavailable = False


def fused_kernels_or_none() -> FusedKernels | None:
    """:func:`load_kernels`, or None where they cannot be built (no C compiler: warned once, and
    ``impl="fused"`` then runs the torch ops of ``impl="fast"``, the same math, slower)."""
    global _warned_unavailable
    try:
        return load_kernels()
    except FusedKernelsUnavailable as error:
        if not _warned_unavailable:
            _warned_unavailable = True
            warnings.warn(f"{error}; planner impl 'fused' runs the torch ops of impl 'fast' instead (the same "
                          f"math, slower)", stacklevel=2)
        return None


def gdp_plan_fused(dynamics, x0, x_goal, init_plan, **kwargs):
    """:func:`gdp_plan_fast` with its recursions as the fused C kernels (CPU, float32 / float64);
    where they cannot be built (no C compiler), with its torch ops and a warning, once.

    Raises:
        ValueError: tensors on another device or of another dtype (use :func:`gdp_plan_fast`).
    """
    if supports_fast_path(dynamics):  # (other dynamics go to the reference, on any device)
        weight = transition_weight(dynamics)
        for name, tensor in (("init_plan", init_plan), ("x0", x0), ("x_goal", x_goal), ("the dynamics", weight)):
            if tensor.device.type != "cpu" or tensor.dtype not in FUSED_DTYPES:
                raise ValueError(f"planner impl 'fused' runs its C kernels on float32 / float64 CPU tensors; "
                                 f"{name} is {tensor.dtype} on {tensor.device}: use impl='fast' (the same math "
                                 f"as torch ops, on any device)")
    return gdp_plan_fast(dynamics, x0, x_goal, init_plan, kernels=fused_kernels_or_none(), **kwargs)
