"""Behaviour cloning of the autoregressive imitation learner (AIL): the expert's action sequence."""

from __future__ import annotations

from dataclasses import dataclass

import torch
from tensordict import TensorDict, TensorDictBase
from tensordict.utils import NestedKey

from upn_trl.objectives.demo_loss import DemoBatchKeys, DemoLoss, check_pose_weight
from upn_trl.modules.baselines.ail import AutoregressiveImitationPolicy
from upn_trl.objectives.auxiliary import pose_loss
from upn_trl.objectives.imitation import masked_action_mse


class AutoregressiveImitationLoss(DemoLoss):
    """Mean squared error between the AIL's unrolled action sequence and the expert's over the
    valid steps of each sample's horizon: UPN's :class:`~upn_trl.objectives.ImitationLoss` with
    the RNN in place of the planner, trained on the same batches (the same horizon curriculum,
    supplementary "Details relevant to RIL and AIL training").

    ::

        â_1..T = AIL(o_t, o_g, s_t)                  # the RNN unrolled over the padded length T
        L_imitate = Σ_valid w_j ||â_j - a*_j||² / (Σ_valid w_j · A)     # w_1 = first_action_weight, else 1

    Args:
        policy (AutoregressiveImitationPolicy): the network trained.
        first_action_weight (float): weight of the sequence's first step in the mean (1: the
            paper's uniform mean), as :class:`~upn_trl.objectives.ImitationLoss` has it: the first
            action is the one MPC executes.
        pose_weight (float): weight of :func:`~upn_trl.objectives.auxiliary.pose_loss` on the current
            and the goal image (0: off, the paper's); needs ``model.pose_decoder=true``.

    Returns, from ``forward``: a TensorDict with ``loss_imitation`` (to minimise) and the detached
    diagnostic ``action_mse``.

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> policy = AutoregressiveImitationPolicy(image_size=48, joint_state_dim=4, action_dim=2, planning_horizon=4)
        >>> batch = TensorDict({
        ...     "pixels": torch.zeros(2, 3, 48, 48, dtype=torch.uint8),
        ...     "goal_pixels": torch.zeros(2, 3, 48, 48, dtype=torch.uint8),
        ...     "joint_state": torch.zeros(2, 4),
        ...     "expert_action": torch.zeros(2, 4, 2),
        ...     "mask": torch.tensor([[1, 1, 0, 0], [1, 1, 1, 1]]).bool(),
        ... }, [2])
        >>> AutoregressiveImitationLoss(policy)(batch)["loss_imitation"].backward()
    """

    @dataclass
    class _AcceptedKeys(DemoBatchKeys):
        """Configurable tensordict keys (change them with :meth:`set_keys`): a demonstration
        batch's (:class:`~upn_trl.objectives.demo_loss.DemoBatchKeys`, ``expert_action``
        zero-padded) and mask: the valid steps ``[B, T]``."""

        mask: NestedKey = "mask"

    tensor_keys: _AcceptedKeys
    default_keys = _AcceptedKeys
    out_keys = ["loss_imitation", "action_mse"]

    def __init__(self, policy: AutoregressiveImitationPolicy, *, first_action_weight: float = 1.0,
                 pose_weight: float = 0.0):
        super().__init__()
        if first_action_weight <= 0:
            raise ValueError(f"first_action_weight must be > 0, got {first_action_weight}")
        self.first_action_weight = float(first_action_weight)
        self.pose_weight = check_pose_weight(pose_weight, policy.features.pose_decoder)
        self.policy = policy

    def used_keys(self) -> list[str]:
        return ["pixels", "goal_pixels", "joint_state", "expert_action", "mask"] + (
            ["goal_joint_state"] if self.pose_weight else [])

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        keys = self.tensor_keys
        expert_action = tensordict.get(keys.expert_action)
        mask = tensordict.get(keys.mask)
        if expert_action.dim() != 3 or mask.shape != expert_action.shape[:2]:
            raise ValueError(f"mask {list(mask.shape)} must be [B, T] of expert_action [B, T, A] {list(expert_action.shape)}")
        joint_state = tensordict.get(keys.joint_state)
        plan, image_features = self.policy.plan_with_features(
            tensordict.get(keys.pixels), tensordict.get(keys.goal_pixels), joint_state, plan_length=expert_action.shape[1])
        action_mse = masked_action_mse(plan, expert_action, mask)
        loss = action_mse if self.first_action_weight == 1.0 else masked_action_mse(
            plan, expert_action, mask, first_step_weight=self.first_action_weight)
        out = {"loss_imitation": loss, "action_mse": action_mse.detach()}
        if self.pose_weight:
            states = torch.stack([joint_state, tensordict.get(keys.goal_joint_state)])
            out["loss_pose"] = self.pose_weight * pose_loss(self.policy.features.pose_decoder, image_features, states)
        return TensorDict(out, [])
