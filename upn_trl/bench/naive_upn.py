"""A naive eager transcription of the paper's pseudo-code (Algorithms 1 and 2): the baseline that
``python -m upn_trl.bench.run`` measures the library's planners against. It is deliberately written
the way the pseudo-code reads (per-step module calls, ``torch.cat`` of latent and action encoding,
``torch.autograd.grad(create_graph=True)`` for every plan update, the horizon as a multiplicative
mask) and uses the same :class:`~upn_trl.modules.UPN` weights, so its numbers are comparable.
Nothing in ``upn_trl`` imports it."""

from __future__ import annotations

import torch
from torch.nn import functional as F


def naive_plan(upn, x0, x_goal, init_plan, horizon, num_steps, step_sizes=(0.5, 0.25), huber_delta=0.85, grad_clip=25.0):
    """Algorithm 1, transcribed: for each update, unroll g over the plan, Huber to the goal,
    ``autograd.grad`` with ``create_graph=True``, clipped step. Returns the plan and the losses."""
    plan = init_plan.requires_grad_(True)
    mask = (torch.arange(plan.shape[1]).unsqueeze(0) < horizon.unsqueeze(1)).to(plan.dtype)
    losses = []
    for i in range(num_steps):
        x = x0
        for j in range(plan.shape[1]):
            x_next = upn.dynamics.transition(torch.cat([x, upn.dynamics.action_encoder(plan[:, j])], dim=-1))
            m = mask[:, j : j + 1]
            x = m * x_next + (1 - m) * x
        loss = F.huber_loss(x, x_goal, reduction="none", delta=huber_delta).sum(-1)
        grad = torch.autograd.grad(loss.sum(), plan, create_graph=True)[0]
        alpha = step_sizes[min(i, len(step_sizes) - 1)]
        plan = plan - alpha * torch.clamp(grad, -grad_clip, grad_clip)
        losses.append(loss.detach())
    return plan, torch.stack(losses)


def naive_imitation_loss(upn, batch, num_steps):
    """Algorithm 2's outer loss: MSE between the plan and the expert's actions on valid steps."""
    x0, x_goal = upn.encode(batch["pixels"], batch["goal_pixels"], batch["joint_state"])
    expert = batch["expert_action"]
    init_plan = torch.rand_like(expert) * 2 - 1
    plan, _ = naive_plan(upn, x0, x_goal, init_plan, batch["horizon"], num_steps)
    valid = batch["mask"].unsqueeze(-1).to(plan.dtype)
    return ((plan - expert) ** 2 * valid).sum() / (valid.sum() * plan.shape[-1])
