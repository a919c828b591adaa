"""The spatial-distance baseline reward (Srinivas et al. 2018, Sec. 5.4): the agent knows the goal's
coordinates and is rewarded ``exp(-sigma * ||p_t - p_g||)``, which is not obstacle-aware."""
from __future__ import annotations

import torch
from tensordict import TensorDictBase
from torchrl.data import Composite

from upn_trl.rewards.goal_reward import GoalReward

SPATIAL_FORMS = ("exp", "negative_distance")


class SpatialDistanceReward(GoalReward):
    """Reward from the true distance between the end-effector (or point) and the goal.

    ``form="exp"``: ``exp(-sigma * goal_distance)``; ``form="negative_distance"``: ``-goal_distance``
    (the env's own reward, for the ``reward=env`` runs). The goal feature is the goal's coordinates
    (``goal_position``, metres), so the policy is conditioned on where the goal is.

    Args:
        sigma: decay per metre of the exponential form.
        form: ``"exp"`` or ``"negative_distance"``.
        distance_key, goal_position_key: observation keys of the env.
        goal_feature_key, env_reward_key, reward_key: see :class:`~upn_trl.rewards.GoalReward`.

    Examples:
        >>> from torchrl.envs import TransformedEnv
        >>> from upn_trl.envs import make_env
        >>> env = TransformedEnv(make_env("reacher3_hard_vg", image_size=48), SpatialDistanceReward(sigma=5.0))
        >>> env.rollout(2)["goal_feature"].shape
        torch.Size([1, 2, 2])
    """

    def __init__(self, sigma: float = 5.0, form: str = "exp", *, distance_key: str = "goal_distance",
                 goal_position_key: str = "goal_position", goal_feature_key: str = "goal_feature",
                 env_reward_key: str = "env_reward", reward_key: str = "reward"):
        super().__init__(goal_feature_key=goal_feature_key, env_reward_key=env_reward_key, reward_key=reward_key)
        if form not in SPATIAL_FORMS:
            raise ValueError(f"unknown spatial reward form {form!r}; known forms: {', '.join(SPATIAL_FORMS)}")
        if sigma <= 0:
            raise ValueError(f"sigma={sigma}: must be > 0")
        self.sigma, self.form = float(sigma), form
        self.distance_key, self.goal_position_key = distance_key, goal_position_key
        self.in_keys = [reward_key, distance_key, goal_position_key]

    def goal_features(self, tensordict: TensorDictBase) -> torch.Tensor:
        return tensordict.get(self.goal_position_key).float()

    def step_reward(self, next_tensordict: TensorDictBase, goal_feature: torch.Tensor,
                    step_input: TensorDictBase) -> torch.Tensor:
        distance = next_tensordict.get(self.distance_key).float()
        return torch.exp(-self.sigma * distance) if self.form == "exp" else -distance

    def feature_dim(self, observation_spec: Composite) -> int:
        return int(observation_spec[self.goal_position_key].shape[-1])
