"""Gymnasium's hand-shaped pushing reward (Pusher-v5's ``_get_rew``), the privileged baseline of the
paper's poking -> pushing transfer (Srinivas et al. 2018, Sec. 5.5: "a well shaped reward that is
described here", linking Gym's ``pusher.py``)."""
from __future__ import annotations

import torch
from tensordict import TensorDictBase
from torchrl.data import Composite

from upn_trl.rewards.goal_reward import GoalReward


class ShapedPushReward(GoalReward):
    """``-w_dist ||p_object - p_goal|| - w_near ||p_object - p_fingertip|| - w_ctrl ||u||^2``, with
    Pusher-v5's weights (1, 0.5, 0.1), its 3D body positions (``get_body_com``), and ``u`` the torque Pusher-v5 would
    apply: the env's action times ``action_scale`` (the push env's actions in ``[-1, 1]`` are its
    torques in ``[-2, 2]``, halved). The goal feature is the goal's position (fixed for pushing).

    Args:
        dist_weight, near_weight, control_weight: Pusher-v5's ``reward_dist_weight``,
            ``reward_near_weight``, ``reward_control_weight``.
        action_scale: torque per unit of the env's action.
        fingertip_key, object_key, goal_key, action_key: the push env's keys.
        goal_feature_key, env_reward_key, reward_key: see :class:`~upn_trl.rewards.GoalReward`.

    Examples:
        >>> from torchrl.envs import TransformedEnv
        >>> from upn_trl.envs.pusher import PushEnv
        >>> env = TransformedEnv(PushEnv(image_size=48, pixels=False), ShapedPushReward())
        >>> env.rollout(2)["next", "reward"].shape
        torch.Size([1, 2, 1])
    """

    def __init__(self, dist_weight: float = 1.0, near_weight: float = 0.5, control_weight: float = 0.1,
                 action_scale: float = 2.0, *, fingertip_key: str = "fingertip_position",
                 object_key: str = "object_position", goal_key: str = "goal_body_position",
                 action_key: str = "action", goal_feature_key: str = "goal_feature",
                 env_reward_key: str = "env_reward", reward_key: str = "reward"):
        super().__init__(goal_feature_key=goal_feature_key, env_reward_key=env_reward_key, reward_key=reward_key)
        for name, value in (("dist_weight", dist_weight), ("near_weight", near_weight),
                            ("control_weight", control_weight), ("action_scale", action_scale)):
            if not value >= 0:
                raise ValueError(f"{name}={value}: must be >= 0")
        self.dist_weight, self.near_weight = float(dist_weight), float(near_weight)
        self.control_weight, self.action_scale = float(control_weight), float(action_scale)
        self.fingertip_key, self.object_key, self.goal_key = fingertip_key, object_key, goal_key
        self.action_key = action_key
        self.in_keys = [reward_key, fingertip_key, object_key, goal_key]

    def goal_features(self, tensordict: TensorDictBase) -> torch.Tensor:
        return tensordict.get(self.goal_key).float()

    def step_reward(self, next_tensordict: TensorDictBase, goal_feature: torch.Tensor,
                    step_input: TensorDictBase) -> torch.Tensor:
        obj = next_tensordict.get(self.object_key).float()
        dist = torch.linalg.vector_norm(obj - next_tensordict.get(self.goal_key).float(), dim=-1, keepdim=True)
        near = torch.linalg.vector_norm(obj - next_tensordict.get(self.fingertip_key).float(), dim=-1, keepdim=True)
        torque = self.action_scale * step_input.get(self.action_key).float().to(obj.device)
        control = torque.square().sum(-1, keepdim=True)
        return -self.dist_weight * dist - self.near_weight * near - self.control_weight * control

    def feature_dim(self, observation_spec: Composite) -> int:
        return int(observation_spec[self.goal_key].shape[-1])
