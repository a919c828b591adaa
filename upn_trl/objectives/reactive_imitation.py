"""Behaviour cloning of the reactive imitation learner (RIL): the expert's next action."""

from __future__ import annotations

from dataclasses import dataclass

import torch
from tensordict import TensorDict, TensorDictBase

from upn_trl.objectives.demo_loss import DemoBatchKeys, DemoLoss, check_pose_weight
from upn_trl.modules.baselines.ril import ReactiveImitationPolicy
from upn_trl.objectives.auxiliary import pose_loss


class ReactiveImitationLoss(DemoLoss):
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
    class _AcceptedKeys(DemoBatchKeys):
        """Configurable tensordict keys (change them with :meth:`set_keys`): a demonstration
        batch's (:class:`~upn_trl.objectives.demo_loss.DemoBatchKeys`); of ``expert_action`` only
        the first step is used."""

    tensor_keys: _AcceptedKeys
    default_keys = _AcceptedKeys
    out_keys = ["loss_imitation", "action_mse"]

    def __init__(self, policy: ReactiveImitationPolicy, *, pose_weight: float = 0.0):
        super().__init__()
        self.pose_weight = check_pose_weight(pose_weight, policy.features.pose_decoder)
        self.policy = policy

    def used_keys(self) -> list[str]:
        return ["pixels", "goal_pixels", "joint_state", "expert_action"] + (["goal_joint_state"] if self.pose_weight else [])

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
