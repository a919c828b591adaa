"""Behaviour cloning of the reactive imitation learner (RIL): the expert's next action."""

from __future__ import annotations

from dataclasses import dataclass

import torch
from tensordict import TensorDict, TensorDictBase
from tensordict.utils import NestedKey
from torchrl.objectives.common import LossModule

from upn_trl.modules.baselines.ril import ReactiveImitationPolicy
from upn_trl.objectives.auxiliary import pose_loss


class ReactiveImitationLoss(LossModule):
    """Mean squared error between the RIL's action for ``(o_t, o_g, s_t)`` and the expert's action
    at ``t``, the first step of the sampled sub-sequence (supplementary, "Details relevant to RIL
    and AIL training"; the paper samples RIL's goals uniformly, ``configs/model/ril.yaml`` turns
    the horizon curriculum off).

    ::

        â_t = RIL(o_t, o_g, s_t)
        L_imitate = ||â_t - a*_t||² / A

    Args:
        policy (ReactiveImitationPolicy): the network trained.
        pose_weight (float): weight of :func:`~upn_trl.objectives.auxiliary.pose_loss` on the current
            and the goal image (0: off, the paper's); needs ``model.pose_decoder=true``.

    Returns, from ``forward``: a TensorDict with ``loss_imitation`` (to minimise) and the detached
    diagnostic ``action_mse``.

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> loss = ReactiveImitationLoss(ReactiveImitationPolicy(image_size=48, joint_state_dim=4, action_dim=2))
        >>> batch = TensorDict({
        ...     "pixels": torch.zeros(3, 3, 48, 48, dtype=torch.uint8),
        ...     "goal_pixels": torch.zeros(3, 3, 48, 48, dtype=torch.uint8),
        ...     "joint_state": torch.zeros(3, 4),
        ...     "expert_action": torch.zeros(3, 4, 2),
        ... }, [3])
        >>> loss(batch)["loss_imitation"].backward()
    """

    @dataclass
    class _AcceptedKeys:
        """Configurable tensordict keys (change them with :meth:`set_keys`).

        Attributes:
            pixels: current image o_t. goal_pixels: goal image o_g. joint_state: s_t.
            expert_action: demonstrated actions ``[B, T, A]`` from ``t`` on (only the first is used).
        """

        pixels: NestedKey = "pixels"
        goal_pixels: NestedKey = "goal_pixels"
        joint_state: NestedKey = "joint_state"
        expert_action: NestedKey = "expert_action"
        goal_joint_state: NestedKey = "goal_joint_state"

    tensor_keys: _AcceptedKeys
    default_keys = _AcceptedKeys
    out_keys = ["loss_imitation", "action_mse"]

    def __init__(self, policy: ReactiveImitationPolicy, *, pose_weight: float = 0.0):
        super().__init__()
        if pose_weight < 0:
            raise ValueError(f"pose_weight must be >= 0, got {pose_weight}")
        if pose_weight and policy.features.pose_decoder is None:
            raise ValueError("pose_weight > 0 needs a policy with a pose decoder (model.pose_decoder=true)")
        self.policy = policy
        self.pose_weight = float(pose_weight)

    def _forward_value_estimator_keys(self, **kwargs) -> None:
        pass

    @property
    def in_keys(self):
        keys = self.tensor_keys
        pose = [keys.goal_joint_state] if self.pose_weight else []
        return [keys.pixels, keys.goal_pixels, keys.joint_state, keys.expert_action, *pose]

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        keys = self.tensor_keys
        expert_action = tensordict.get(keys.expert_action)
        if expert_action.dim() != 3:
            raise ValueError(f"expert_action must be [B, T, A], got {list(expert_action.shape)}")
        joint_state = tensordict.get(keys.joint_state)
        action, image_features = self.policy.predict_with_features(
            tensordict.get(keys.pixels), tensordict.get(keys.goal_pixels), joint_state)
        loss = (action - expert_action[:, 0].to(action.dtype)).pow(2).mean()
        out = {"loss_imitation": loss, "action_mse": loss.detach()}
        if self.pose_weight:
            states = torch.stack([joint_state, tensordict.get(keys.goal_joint_state)])
            out["loss_pose"] = self.pose_weight * pose_loss(self.policy.features.pose_decoder, image_features, states)
        return TensorDict(out, [])
