"""The planner contract: what training (``ImitationLoss``), checkpoints (``upn_trl.builders``,
``upn_trl.checkpoint``) and evaluation (``upn_trl.evaluate``) rely on, and nothing more.

A planner holds the latent model it plans with and plans from a start latent to a goal latent,
differentiably when asked. :class:`~upn_trl.modules.planners.GDPPlannerModule` is one; a research
fork's planner is another as soon as it has these three members (no base class to inherit).
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import torch
from torch import nn

__all__ = ["Planner"]


@runtime_checkable
class Planner(Protocol):
    """A planner over a trained latent model.

    Attributes:
        model (nn.Module): the latent model planned with, the module a checkpoint stores (the
            planner itself holds no trained weights). ``ImitationLoss`` reads from it
            ``encode_with_features(pixels, goal_pixels, joint_state) -> (x0, x_goal, f(o_t))``,
            ``dynamics`` (``(latent [B, D], action [B, A]) -> latent``) and ``pose_decoder`` (a
            module or None), as :class:`~upn_trl.modules.UPN` has them.
        huber_delta (float): δ of the Huber distance the planner minimises; auxiliary losses that
            compare latents use the same one.

    Optionally, ``planning_goal(x0, x_goal, start_features, *, horizon, plan_length)`` gives the
    latent that ``plan`` is to reach from the start latent, the goal image's encoding and the current
    image's (:meth:`GDPPlannerModule.planning_goal`); without it, training plans to ``x_goal``.

    ``isinstance(x, Planner)`` checks that the three members exist (not their signatures).

    Examples:
        >>> from upn_trl.modules import UPN, GDPPlannerModule
        >>> isinstance(GDPPlannerModule(UPN(image_size=48, joint_state_dim=4, action_dim=2)), Planner)
        True
    """

    model: nn.Module
    huber_delta: float

    def plan(
        self,
        x0: torch.Tensor,
        x_goal: torch.Tensor,
        *,
        horizon: int | torch.Tensor,
        num_steps: int | None = None,
        init_plan: torch.Tensor | None = None,
        create_graph: bool = False,
        plan_length: int | None = None,
        return_losses: bool = False,
    ):
        """Plans from latent ``x0 [B, D]`` to ``x_goal [B, D]``: the plan ``[B, T, A]`` (and, with
        ``return_losses``, the planning loss after each update, ``[num_steps, B]``).

        Args:
            horizon: int, or LongTensor ``[B]`` of per-sample horizons (steps past a sample's
                horizon are not planned over).
            num_steps: plan updates (None: the planner's own number).
            init_plan: the initial plan ``[B, T, A]`` (None: the planner's own initialisation).
            create_graph: keep the graph through the planning, so an outer loss can be
                differentiated into ``x0``, ``x_goal`` and the model's parameters (training).
            plan_length: T when ``init_plan`` is not given (None: the largest horizon).
            return_losses: also return the per-update planning losses.
        """
        ...
