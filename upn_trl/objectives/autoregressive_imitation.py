"""Behaviour cloning of the autoregressive imitation learner (AIL): the expert's action sequence."""

from __future__ import annotations

from dataclasses import dataclass

from tensordict import TensorDict, TensorDictBase
from tensordict.utils import NestedKey
from torchrl.objectives.common import LossModule

from upn_trl.modules.ail import AutoregressiveImitationPolicy
from upn_trl.objectives.imitation import masked_action_mse


class AutoregressiveImitationLoss(LossModule):
    """Mean squared error between the AIL's unrolled action sequence and the expert's over the
    valid steps of each sample's horizon: UPN's :class:`~upn_trl.objectives.ImitationLoss` with
    the RNN in place of the planner, trained on the same batches (the same horizon curriculum,
    supplementary "Details relevant to RIL and AIL training").

    ::

        â_1..T = AIL(o_t, o_g, s_t)                  # the RNN unrolled over the padded length T
        L_imitate = Σ_valid ||â_j - a*_j||² / (#valid · A)

    Args:
        policy (AutoregressiveImitationPolicy): the network trained.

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
    class _AcceptedKeys:
        """Configurable tensordict keys (change them with :meth:`set_keys`).

        Attributes:
            pixels: current image o_t. goal_pixels: goal image o_g. joint_state: s_t.
            expert_action: demonstrated actions ``[B, T, A]`` (zero-padded). mask: valid steps ``[B, T]``.
        """

        pixels: NestedKey = "pixels"
        goal_pixels: NestedKey = "goal_pixels"
        joint_state: NestedKey = "joint_state"
        expert_action: NestedKey = "expert_action"
        mask: NestedKey = "mask"

    tensor_keys: _AcceptedKeys
    default_keys = _AcceptedKeys
    out_keys = ["loss_imitation", "action_mse"]

    def __init__(self, policy: AutoregressiveImitationPolicy):
        super().__init__()
        self.policy = policy

    def _forward_value_estimator_keys(self, **kwargs) -> None:
        pass

    @property
    def in_keys(self):
        keys = self.tensor_keys
        return [keys.pixels, keys.goal_pixels, keys.joint_state, keys.expert_action, keys.mask]

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        keys = self.tensor_keys
        expert_action = tensordict.get(keys.expert_action)
        mask = tensordict.get(keys.mask)
        if expert_action.dim() != 3 or mask.shape != expert_action.shape[:2]:
            raise ValueError(f"mask {list(mask.shape)} must be [B, T] of expert_action [B, T, A] {list(expert_action.shape)}")
        plan = self.policy.plan(tensordict.get(keys.pixels), tensordict.get(keys.goal_pixels),
                                tensordict.get(keys.joint_state), plan_length=expert_action.shape[1])
        loss = masked_action_mse(plan, expert_action, mask)
        return TensorDict({"loss_imitation": loss, "action_mse": loss.detach()}, [])
