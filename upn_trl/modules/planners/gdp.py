"""The gradient-descent planner (GDP): Algorithm 1 of the paper, as a plain function.

This is the readable reference. Faster implementations of the same math live beside it and are
tested against it.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import torch
from torch.nn import functional as F

Dynamics = Callable[[torch.Tensor, torch.Tensor], torch.Tensor]


def planning_loss(final_latent: torch.Tensor, goal_latent: torch.Tensor, huber_delta: float) -> torch.Tensor:
    """Per-sample planning loss ``L_plan = sum_d Huber_delta(x̂_{T+1} - x_g)``, shape ``[B]``.

    The Huber loss (the supplementary's "most important" trick) keeps inner-loop gradients
    well behaved. Summing (not averaging) over latent dimensions keeps each sample's gradient
    independent of the batch size and at the scale where the paper's clip value of 25 matters.
    """
    return F.huber_loss(final_latent, goal_latent, reduction="none", delta=huber_delta).sum(-1)


def horizon_mask(horizon: torch.Tensor | int, plan_length: int, batch_size: int, device=None) -> torch.Tensor:
    """``mask[b, j] = j < horizon[b]``: the valid steps of each sample's plan, ``[B, T]`` bool."""
    horizon = torch.as_tensor(horizon, device=device).reshape(-1).expand(batch_size)
    steps = torch.arange(plan_length, device=horizon.device)
    return steps.unsqueeze(0) < horizon.unsqueeze(1)


def rollout_latent(dynamics: Dynamics, x0: torch.Tensor, actions: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
    """Unrolls ``dynamics`` from ``x0`` [B, D] under ``actions`` [B, T, A] and returns the latent
    reached after each sample's own horizon (a dynamic RNN: past the horizon the state is held)."""
    latent = x0
    for step in range(actions.shape[1]):
        next_latent = dynamics(latent, actions[:, step])
        latent = torch.where(mask[:, step : step + 1], next_latent, latent)
    return latent


#: What L_plan compares the plan's last latent with (``GDPPlannerModule(goal_target=...)``):
#: ``absolute``, f(o_g) itself (the paper's); ``relative``, :func:`relative_goal`.
GOAL_TARGETS = ("absolute", "relative")


def relative_goal(dynamics: Dynamics, x0: torch.Tensor, x_goal: torch.Tensor, start_features: torch.Tensor,
                  mask: torch.Tensor, action_dim: int) -> torch.Tensor:
    """The goal latent of ``goal_target="relative"`` (not the paper's), ``[B, D]``:
    ``x_g - f(o_t) + x̂_T(0)``, where ``x̂_T(0)`` is the model's rollout from ``x0`` under zero
    actions for each sample's horizon (``mask`` ``[B, T]``).

    L_plan then asks a plan to move the latent, relative to doing nothing, by as much as the goal
    image's encoding differs from the current one's: ``x̂_T(a) - x̂_T(0) ≈ f(o_g) - f(o_t)``. Why:
    with the paper's goal, the rollout of zero actions from the goal itself need not end at f(o_g)
    (``x0`` is the embodiment projection of f(o_t), not f(o_t)), so L_plan's minimum need not be
    at the goal and long planning walks the arm off a goal it has reached (README, "Why it falls
    at 160"). Here, at the goal (``f(o_t) = f(o_g)``) zero actions are L_plan's exact minimum.
    """
    zeros = x0.new_zeros(x0.shape[0], mask.shape[1], action_dim)
    return x_goal - start_features + rollout_latent(dynamics, x0, zeros, mask)


def planning_goal(goal_target: str, dynamics: Dynamics, x0: torch.Tensor, x_goal: torch.Tensor,
                  start_features: torch.Tensor, *, horizon: int | torch.Tensor, action_dim: int,
                  plan_length: int | None = None) -> torch.Tensor:
    """The latent a plan from ``x0`` is to reach, ``[B, D]``: ``x_goal`` itself
    (``goal_target="absolute"``, the paper's) or :func:`relative_goal` over each sample's
    ``horizon`` (``plan_length``: T, default the largest horizon). GDP trains and acts with it; the
    sampling planners reward the distance to it."""
    if goal_target == "absolute":
        return x_goal
    if plan_length is None:
        plan_length = int(torch.as_tensor(horizon).max())
    mask = horizon_mask(horizon, plan_length, x0.shape[0], device=x0.device)
    return relative_goal(dynamics, x0, x_goal, start_features, mask, action_dim)


def step_size_at(step_sizes: Sequence[float] | torch.Tensor, update: int) -> float | torch.Tensor:
    """The paper's schedule: ``step_sizes[i]`` for update i, the last value for the rest
    (``[0.5, 0.25]``: 0.5 for the first update, 0.25 after). A tensor of step sizes (a schedule
    learned with the model, :class:`~upn_trl.modules.planners.step_sizes.PlanStepSizes`) gives its
    entry as a 0-d tensor, so that the outer loss differentiates through it."""
    value = step_sizes[min(update, len(step_sizes) - 1)]
    return value if isinstance(value, torch.Tensor) else float(value)


def gdp_plan(
    dynamics: Dynamics,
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
):
    """Plans by gradient descent in latent space (Algorithm 1).

    ::

        for i in 0 .. n_p-1:
            x̂ <- x0;  for j < horizon: x̂ <- g(x̂, â_j)          # unroll the latent model
            L_plan = Huber_delta(x̂, x_goal)                        # distance to the goal latent
            â <- â - α_i * clip(∇_â L_plan, -c, c)                 # one gradient step on the plan
            â <- clip(â, -b, b)                                    # only with plan_bound b (not the paper's)

    Args:
        dynamics: any differentiable ``(latent [B, D], action [B, A]) -> latent [B, D]``.
        x0 (Tensor): start latent ``[B, D]`` (for UPN: the embodiment projection of f(o_t)).
        x_goal (Tensor): goal latent ``[B, D]`` (f(o_g)).
        init_plan (Tensor): initial plan ``[B, T, A]`` (the paper draws it from U(-1, 1)).
        horizon (int or LongTensor [B]): steps each sample plans over (<= T); the steps after it
            are masked: they do not move the latent and get no gradient.
        num_steps (int): n_p, the number of plan updates (40).
        step_sizes: α_i schedule (0.5 first, then 0.25; :func:`step_size_at`); a tensor (a learned
            schedule) is differentiated through under ``create_graph``.
        huber_delta (float): δ of the Huber planning loss (0.85).
        grad_clip (float): clip-by-value limit of the plan gradient (25).
        create_graph (bool): keep the graph of every update so an outer loss can be
            back-propagated through the whole planning computation (training); False at test time.
        return_losses (bool): also return the per-update planning losses ``[num_steps, B]``.
        plan_bound (float or None): projected gradient descent: after each update the plan is
            clamped to ``[-plan_bound, plan_bound]``, the action box the model was trained on, so
            that the plan the model scores is the one the robot executes. None (the paper's): the
            updates are unconstrained, and the env clips what it executes.

    Returns:
        the plan ``[B, T, A]`` after ``num_steps`` updates (and the losses if asked).
    """
    batch, plan_length = init_plan.shape[:2]
    if x0.shape[0] != batch or x_goal.shape[0] != batch:
        raise ValueError(f"x0 {list(x0.shape)}, x_goal {list(x_goal.shape)} and init_plan "
                         f"{list(init_plan.shape)} must share the batch size")
    mask = horizon_mask(horizon, plan_length, batch, device=init_plan.device)
    losses = []
    plan = init_plan
    with torch.enable_grad():
        if not plan.requires_grad:
            plan = plan.detach().requires_grad_(True)
        for update in range(num_steps):
            final_latent = rollout_latent(dynamics, x0, plan, mask)
            loss = planning_loss(final_latent, x_goal, huber_delta)
            (grad,) = torch.autograd.grad(loss.sum(), plan, create_graph=create_graph)
            plan = plan - step_size_at(step_sizes, update) * grad.clamp(-grad_clip, grad_clip)
            if plan_bound is not None:
                plan = plan.clamp(-plan_bound, plan_bound)
            if not create_graph:
                plan = plan.detach().requires_grad_(True)
            losses.append(loss.detach())
    if not create_graph:
        plan = plan.detach()
    if return_losses:
        return plan, torch.stack(losses) if losses else x0.new_zeros(0, batch)
    return plan
