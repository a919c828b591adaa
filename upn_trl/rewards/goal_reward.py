"""Shared machinery of the goal-reaching reward transforms: goal feature cache, specs, env reward.

:class:`GoalReward` is the base of :class:`~upn_trl.rewards.LatentDistanceReward` and
:class:`~upn_trl.rewards.SpatialDistanceReward`. A subclass says how to compute the goal feature
of each env in the batch (:meth:`GoalReward.goal_features`, called once per episode, at reset) and
the reward of a step from the next observation, that cached feature and, where it needs them, the
step's input (the action: :meth:`GoalReward.step_reward`). The base class

* keeps the goal feature of every env in the batch and refreshes only the reset ones on a
  partial reset (``"_reset"`` mask), so a goal is computed once per episode;
* writes it (or what :meth:`GoalReward.observed_goal` makes of it) into the observation under
  ``goal_feature_key`` (the policy is goal-conditioned on it) and declares it in the observation
  spec;
* moves the env's own reward to ``env_reward_key`` (kept for analysis, declared in the observation
  spec, 0 at reset) and writes the new reward under ``reward_key``.
"""
from __future__ import annotations

import torch
from tensordict import TensorDictBase
from torchrl.data import Composite, TensorSpec, Unbounded
from torchrl.envs import Transform


class GoalReward(Transform):
    """Base class: replaces the env's reward by a goal-reaching reward (see the module docstring).

    Args:
        goal_feature_key: observation key the goal feature is written to.
        env_reward_key: key the env's own reward is kept under.
        reward_key: the reward key the agent learns from.
    """

    def __init__(self, goal_feature_key: str = "goal_feature", env_reward_key: str = "env_reward",
                 reward_key: str = "reward"):
        super().__init__(in_keys=[reward_key], out_keys=[reward_key, goal_feature_key, env_reward_key])
        self.goal_feature_key = goal_feature_key
        self.env_reward_key = env_reward_key
        self.reward_key = reward_key
        self._goal_feature: torch.Tensor | None = None
        self._observed_goal: torch.Tensor | None = None  # observed_goal(_goal_feature), once a reset

    # -- what a subclass provides ------------------------------------------------------------
    def goal_features(self, tensordict: TensorDictBase) -> torch.Tensor:
        """Goal features ``[*b, D]`` of the observations in ``tensordict`` (batch ``[*b]``)."""
        raise NotImplementedError

    def step_reward(self, next_tensordict: TensorDictBase, goal_feature: torch.Tensor,
                    step_input: TensorDictBase) -> torch.Tensor:
        """Reward ``[*b, 1]`` of the next observations given their goal features ``[*b, D]``;
        ``step_input`` is what the step was called with (the observations before it, the action)."""
        raise NotImplementedError

    def feature_dim(self, observation_spec: Composite) -> int:
        """Size D of the goal feature the observation gets (:meth:`observed_goal`'s), from the
        (untransformed) observation spec."""
        raise NotImplementedError

    def observed_goal(self, goal_feature: torch.Tensor) -> torch.Tensor:
        """What the policy sees of the cached goal feature ``[*b, D]``: the feature itself unless
        a subclass shows it another way (e.g. a read-out of it)."""
        return goal_feature

    # -- TorchRL Transform API -----------------------------------------------------------------
    def _reset(self, tensordict: TensorDictBase, tensordict_reset: TensorDictBase) -> TensorDictBase:
        batch = tensordict_reset.batch_size
        mask = tensordict.get("_reset", None) if tensordict is not None else None
        cache = self._goal_feature
        if cache is None or mask is None or cache.shape[:-1] != batch or bool(mask.all()):
            feature = self.goal_features(tensordict_reset)
        else:
            mask = mask.reshape(batch).to(cache.device)
            feature = cache.clone()
            if mask.any():
                feature[mask] = self.goal_features(tensordict_reset[mask.to(tensordict_reset.device)]).to(cache.device)
        self._goal_feature = feature.detach()
        self._observed_goal = self.observed_goal(self._goal_feature)
        tensordict_reset.set(self.goal_feature_key, self._observed_goal.to(tensordict_reset.device))
        tensordict_reset.set(self.env_reward_key, torch.zeros((*batch, 1), dtype=torch.float32, device=tensordict_reset.device))
        return tensordict_reset

    def _step(self, tensordict: TensorDictBase, next_tensordict: TensorDictBase) -> TensorDictBase:
        if self._goal_feature is None:
            raise RuntimeError(f"{type(self).__name__}: step before reset (the goal feature is computed at reset)")
        goal_feature = self._goal_feature.to(next_tensordict.device)
        next_tensordict.set(self.env_reward_key, next_tensordict.get(self.reward_key))
        reward = self.step_reward(next_tensordict, goal_feature, tensordict)
        next_tensordict.set(self.reward_key, reward.to(next_tensordict.device, torch.float32))
        next_tensordict.set(self.goal_feature_key, self._observed_goal.to(next_tensordict.device))
        return next_tensordict

    def transform_observation_spec(self, observation_spec: Composite) -> Composite:
        batch, device = observation_spec.shape, observation_spec.device
        observation_spec[self.goal_feature_key] = Unbounded(
            shape=(*batch, self.feature_dim(observation_spec)), dtype=torch.float32, device=device)
        observation_spec[self.env_reward_key] = Unbounded(shape=(*batch, 1), dtype=torch.float32, device=device)
        return observation_spec

    def transform_reward_spec(self, reward_spec: TensorSpec) -> TensorSpec:
        # torchrl passes the whole reward Composite; the reward keeps its shape, as float32
        spec = reward_spec[self.reward_key] if isinstance(reward_spec, Composite) else reward_spec
        new = Unbounded(shape=spec.shape, dtype=torch.float32, device=spec.device)
        if isinstance(reward_spec, Composite):
            reward_spec[self.reward_key] = new
            return reward_spec
        return new

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        raise NotImplementedError(
            f"{type(self).__name__} computes rewards inside an env (TransformedEnv(env, {type(self).__name__}(...)));"
            " it is stateful (one goal feature per env) and has no offline forward"
        )
