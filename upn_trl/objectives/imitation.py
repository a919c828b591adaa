"""The outer objective of UPN: imitation through the planner (Algorithm 2 of the paper)."""

from __future__ import annotations

from dataclasses import dataclass

import torch
from tensordict import TensorDict, TensorDictBase
from tensordict.utils import NestedKey

from upn_trl.modules.planners.protocol import Planner
from upn_trl.objectives.demo_loss import DemoBatchKeys, DemoLoss, check_pose_weight, check_weight
from upn_trl.objectives.auxiliary import (check_metric_reference, check_metric_scale, latent_consistency_loss, latent_metric_loss,
                                         pose_loss, rollout_pose_loss)
from upn_trl.objectives.reduction import masked_mean


def masked_action_mse(plan: torch.Tensor, expert_action: torch.Tensor, mask: torch.Tensor,
                      first_step_weight: float = 1.0) -> torch.Tensor:
    """``Σ_valid w_j ||â_j - a*_j||² / (Σ_valid w_j · A)``: the mean squared action error over the
    valid steps of plans ``[B, T, A]`` (``mask`` ``[B, T]``); padded steps do not count. Every
    ``w_j`` is 1 except the first step's, ``first_step_weight``.

    Examples:
        >>> import torch
        >>> plan, expert = torch.zeros(1, 3, 2), torch.tensor([[[1.0, 1.0], [2.0, 2.0], [9.0, 9.0]]])
        >>> float(masked_action_mse(plan, expert, torch.tensor([[True, True, False]])))
        2.5
        >>> float(masked_action_mse(plan, expert, torch.tensor([[True, True, False]]), first_step_weight=3.0))
        1.75
    """
    valid = mask.unsqueeze(-1).to(plan.dtype)
    squared_error = (plan - expert_action.to(plan.dtype)).pow(2) * valid
    if first_step_weight != 1.0:
        step_weight = torch.ones_like(valid)
        step_weight[:, 0] = first_step_weight
        squared_error, valid = squared_error * step_weight, valid * step_weight
    return masked_mean(squared_error.sum(), valid.sum() * plan.shape[-1])


class ImitationLoss(DemoLoss):
    """Mean squared error between GDP's plan and the expert's actions over the valid steps,
    back-propagated through every planning update (``create_graph=True``) into the encoder,
    the embodiment projection and the latent dynamics.

    ::

        x̂_t, x_g = encode(o_t, o_g, q_t)
        â = GDP(x̂_t, x_g, horizon)                   # n_p differentiable gradient steps (to the
                                                   # planner's planning_goal: x_g, the paper's)
        L_imitate = Σ_valid ||â_j - a*_j||² / (#valid · A)

    Args:
        planner (Planner): any :class:`~upn_trl.modules.planners.protocol.Planner`: its ``model``
            encodes the observations, its ``plan`` is differentiated through (``create_graph``),
            its ``huber_delta`` measures the consistency term (``GDPPlannerModule``: the UPN and
            the planner's hyperparameters).
        num_steps (int, optional): plan updates during training (the planner's
            ``optim_steps`` by default).
        first_action_weight (float): weight of the plan's first step in the mean (1: the paper's
            uniform mean). MPC executes only the first action, and later steps' targets are
            noisier (the further future of one demonstration), so a weight above 1 spends more of
            the gradient on what is executed; the later steps still shape the latent space.
        pose_weight (float): weight of :func:`~upn_trl.objectives.auxiliary.pose_loss` on the
            current and the goal image (0: off, the paper's); needs a UPN built with
            ``pose_decoder=True``, and ``goal_joint_state`` in the batch.
        rollout_pose_weight (float): weight of
            :func:`~upn_trl.objectives.auxiliary.rollout_pose_loss` (0: off, the paper's): the pose
            decoder reads the expert's next poses back from the latents the dynamics reach under
            the expert's actions; needs ``pose_decoder=True`` and ``next_joint_state`` in the batch.
        consistency_weight (float): weight of
            :func:`~upn_trl.objectives.auxiliary.latent_consistency_loss` (0: off, the paper's):
            the dynamics rolled out under the expert's actions should reach ``x_g = f(o_g)`` on the
            samples whose goal frame the horizon reaches (``start_step + horizon >= goal_step``).
        metric_weight (float): weight of
            :func:`~upn_trl.objectives.auxiliary.latent_metric_loss` (0: off, the paper's): the
            distances between ``f(o_t)`` and ``f(o_g)`` of all the batch's frames, pair by pair,
            proportional to those between the poses they show; needs ``pose_decoder=True`` (its
            output size is the pose's) and ``goal_joint_state`` in the batch.
        metric_reference (str): what that term's distances follow: ``"pose"`` (the pose the
            joint state starts with: ``(cos q, sin q)`` for the reacher, so joint-space distance) or
            ``"position"`` (the point whose distance to the goal decides success: the reacher's end
            effector; reads ``position`` / ``goal_position``, needs no pose decoder).
        metric_scale (str): how that term compares a pair's distances: ``"linear"`` (their
            relative sizes; far pairs dominate) or ``"log"`` (their ratio; near pairs count alike).

    Returns, from ``forward``: a TensorDict with ``loss_imitation`` (to minimise), ``loss_pose``,
    ``loss_rollout_pose``, ``loss_consistency`` and ``loss_metric`` when their weights are set (already weighted; the trainer minimises the
    sum of the ``loss_*`` entries) and detached diagnostics: ``plan_loss_first`` /
    ``plan_loss_last`` (mean planning loss at the first and the last inner update, so a user can
    see the planner learning to plan) and ``action_mse``.

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> from upn_trl.modules import UPN, GDPPlannerModule
        >>> planner = GDPPlannerModule(UPN(image_size=48, joint_state_dim=4, action_dim=2),
        ...                            planning_horizon=4, optim_steps=2)
        >>> loss = ImitationLoss(planner)
        >>> batch = TensorDict({
        ...     "pixels": torch.zeros(3, 3, 48, 48, dtype=torch.uint8),
        ...     "goal_pixels": torch.zeros(3, 3, 48, 48, dtype=torch.uint8),
        ...     "joint_state": torch.zeros(3, 4),
        ...     "expert_action": torch.zeros(3, 4, 2),
        ...     "mask": torch.tensor([[1, 1, 0, 0], [1, 1, 1, 1], [1, 0, 0, 0]]).bool(),
        ...     "horizon": torch.tensor([2, 4, 1]),
        ... }, [3])
        >>> loss(batch)["loss_imitation"].backward()
    """

    @dataclass
    class _AcceptedKeys(DemoBatchKeys):
        """Configurable tensordict keys (change them with :meth:`set_keys`): a demonstration
        batch's (:class:`~upn_trl.objectives.demo_loss.DemoBatchKeys`), and

        Attributes:
            mask: valid steps ``[B, T]``. horizon: steps to plan over ``[B]``. start_step,
            goal_step: the frames' indices in their demonstration (read with ``consistency_weight``).
            next_joint_state: the joint states the expert's actions led to ``[B, T, S]`` (read with
            ``rollout_pose_weight``). position, goal_position: the robot's success point at the
            two frames ``[B, 2]`` (read with ``metric_reference="position"``).
        """

        mask: NestedKey = "mask"
        horizon: NestedKey = "horizon"
        start_step: NestedKey = "start_step"
        goal_step: NestedKey = "goal_step"
        next_joint_state: NestedKey = "next_joint_state"
        position: NestedKey = "position"
        goal_position: NestedKey = "goal_position"

    tensor_keys: _AcceptedKeys
    default_keys = _AcceptedKeys
    out_keys = ["loss_imitation", "plan_loss_first", "plan_loss_last", "action_mse"]

    def __init__(self, planner: Planner, *, num_steps: int | None = None, first_action_weight: float = 1.0,
                 pose_weight: float = 0.0, consistency_weight: float = 0.0, rollout_pose_weight: float = 0.0,
                 metric_weight: float = 0.0, metric_scale: str = "linear", metric_reference: str = "pose"):
        super().__init__()
        if not isinstance(planner, Planner):
            raise TypeError(f"ImitationLoss needs a planner with model, huber_delta and plan(...) "
                            f"(upn_trl.modules.planners.Planner), got {type(planner).__name__}")
        if first_action_weight <= 0:
            raise ValueError(f"first_action_weight must be > 0, got {first_action_weight}")
        self.pose_weight = check_pose_weight(pose_weight, getattr(planner.model, "pose_decoder", None))
        self.rollout_pose_weight = check_pose_weight(rollout_pose_weight, getattr(planner.model, "pose_decoder", None),
                                                     name="rollout_pose_weight")
        self.metric_reference = check_metric_reference(metric_reference, name="metric_reference")
        self.metric_weight = (  # the pose's size is the pose decoder's output's; a position is 2 numbers
            check_pose_weight(metric_weight, getattr(planner.model, "pose_decoder", None), name="metric_weight")
            if metric_reference == "pose" else check_weight(metric_weight, "metric_weight"))
        self.metric_scale = check_metric_scale(metric_scale, name="metric_scale")
        self.planner = planner
        self.num_steps = num_steps
        self.first_action_weight = float(first_action_weight)
        self.consistency_weight = check_weight(consistency_weight, "consistency_weight")

    def used_keys(self) -> list[str]:
        keys = ["pixels", "goal_pixels", "joint_state", "expert_action", "mask", "horizon"]
        if self.pose_weight or (self.metric_weight and self.metric_reference == "pose"):
            keys.append("goal_joint_state")
        if self.metric_weight and self.metric_reference == "position":
            keys += ["position", "goal_position"]
        if self.consistency_weight:
            keys += ["start_step", "goal_step"]
        if self.rollout_pose_weight:
            keys.append("next_joint_state")
        return keys

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        keys = self.tensor_keys
        expert_action = tensordict.get(keys.expert_action)
        mask = tensordict.get(keys.mask)
        horizon = tensordict.get(keys.horizon)
        if mask.shape != expert_action.shape[:2]:
            raise ValueError(f"mask {list(mask.shape)} must be [B, T] of expert_action {list(expert_action.shape)}")
        if int(horizon.max()) > expert_action.shape[1]:
            raise ValueError(f"horizon {int(horizon.max())} is longer than the padded plan length {expert_action.shape[1]}")
        model = self.planner.model
        joint_state = tensordict.get(keys.joint_state)
        x0, x_goal, features = model.encode_with_features(tensordict.get(keys.pixels), tensordict.get(keys.goal_pixels), joint_state)
        planning_goal = getattr(self.planner, "planning_goal", None)  # optional (protocol.Planner)
        target = x_goal if planning_goal is None else planning_goal(x0, x_goal, features, horizon=horizon,
                                                                     plan_length=expert_action.shape[1])
        plan, plan_losses = self.planner.plan(
            x0,
            target,
            horizon=horizon,
            num_steps=self.num_steps,
            plan_length=expert_action.shape[1],
            create_graph=True,
            return_losses=True,
        )
        action_mse = masked_action_mse(plan, expert_action, mask)
        loss = action_mse if self.first_action_weight == 1.0 else masked_action_mse(
            plan, expert_action, mask, first_step_weight=self.first_action_weight)
        out = {
            "loss_imitation": loss,
            "plan_loss_first": plan_losses[0].mean() if len(plan_losses) else loss.new_zeros(()),
            "plan_loss_last": plan_losses[-1].mean() if len(plan_losses) else loss.new_zeros(()),
            "action_mse": action_mse.detach(),
        }
        if self.pose_weight:
            frames = torch.stack([features, x_goal])
            states = torch.stack([joint_state, tensordict.get(keys.goal_joint_state)])
            out["loss_pose"] = self.pose_weight * pose_loss(model.pose_decoder, frames, states)
        if self.metric_weight:
            if self.metric_reference == "position":
                if keys.position not in tensordict.keys(include_nested=True):
                    raise KeyError(f"metric_reference='position' reads {keys.position!r}, which this batch has not "
                                   f"(a planar task's DemoSampler gives it; the poking task's has no robot position)")
                poses = torch.cat([tensordict.get(keys.position), tensordict.get(keys.goal_position)])
            else:
                pose_dim = model.pose_decoder.out_features
                poses = torch.cat([joint_state[..., :pose_dim], tensordict.get(keys.goal_joint_state)[..., :pose_dim]])
            out["loss_metric"] = self.metric_weight * latent_metric_loss(torch.cat([features, x_goal]), poses,
                                                                          scale=self.metric_scale)
        if self.rollout_pose_weight:
            out["loss_rollout_pose"] = self.rollout_pose_weight * rollout_pose_loss(
                model.pose_decoder, model.dynamics, x0, expert_action, mask, tensordict.get(keys.next_joint_state))
        if self.consistency_weight:
            reached = tensordict.get(keys.start_step) + horizon >= tensordict.get(keys.goal_step)
            out["loss_consistency"] = self.consistency_weight * latent_consistency_loss(
                model.dynamics, x0, expert_action, mask, x_goal, reached, self.planner.huber_delta)
        return TensorDict(out, [])
