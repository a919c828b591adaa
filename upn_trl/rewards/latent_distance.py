"""Latent-distance reward (Srinivas et al. 2018, Sec. 4.2 and supplementary "Exponential of distance
metrics for rewards"): ``r_t = sum_k w_k * exp(-sigma_k * Huber_delta(f(o_t), f(o_g)))``.

``f`` is any frozen image encoder (UPN, RIL, AIL, VAE): uint8 pixels ``[..., 3, H, W]`` -> float
features ``[..., D]``. The Huber distance is the planner's own
(:func:`upn_trl.modules.planners.gdp.planning_loss`: summed over feature dimensions), so the reward measures
what the UPN was trained to minimise. Two options that are not the paper's:

* ``distance="l2"`` uses the Euclidean norm ``||f(o_t) - f(o_g)||_2`` instead: it has a cusp at the
  goal, as the spatial reward ``exp(-5 d)`` has, where the summed Huber is quadratic (flat) in every
  dimension close to it.
* ``distance_power=p`` exponentiates ``d ** p``: with ``p = 2`` the reward stays flat near the goal and
  keeps changing far from it, where a UPN's latent distance saturates (``p = 1``: the paper's).
"""
from __future__ import annotations

from collections.abc import Sequence

import torch
from tensordict import TensorDictBase
from torch import nn
from torchrl.data import Bounded, Composite, TensorSpec

from upn_trl.modules.planners.gdp import planning_loss
from upn_trl.rewards.goal_reward import GoalReward

#: The paper's reward forms (supplementary, Table "sigmatable"), as ``(sigmas, weights)``:
#: ``sigma1`` (5-link reacher), ``sigma2.5`` (ant, simple) and ``mixture`` (ant hard, humanoid,
#: pushing: 0.6 e^{-H} + 0.4 e^{-2.5 H}).
REWARD_FORMS: dict[str, tuple[tuple[float, ...], tuple[float, ...]]] = {
    "sigma1": ((1.0,), (1.0,)),
    "sigma2.5": ((2.5,), (1.0,)),
    "mixture": ((1.0, 2.5), (0.6, 0.4)),
}

#: The distances between ``f(o_t)`` and ``f(o_g)`` a reward can exponentiate: the planner's summed
#: Huber (the paper's) or the Euclidean norm.
LATENT_DISTANCES = ("huber", "l2")


def latent_distance(feature: torch.Tensor, goal_feature: torch.Tensor, distance: str, huber_delta: float) -> torch.Tensor:
    """``[*b]`` distances between features ``[*b, D]``: ``sum_d Huber_delta`` (``"huber"``) or
    ``||.||_2`` (``"l2"``)."""
    if distance == "huber":
        return planning_loss(feature, goal_feature, huber_delta)
    return torch.linalg.vector_norm(feature - goal_feature, dim=-1)


def reward_form(form: str | None, sigmas: Sequence[float] | None, weights: Sequence[float] | None):
    """``(sigmas, weights)`` of a named form, or the explicit ones (one weight per sigma).

    Raises:
        ValueError: an unknown form, both or neither given, mismatched lengths, or sigma <= 0.
    """
    if (form is None) == (sigmas is None):
        raise ValueError("give either form= (one of " + ", ".join(REWARD_FORMS) + ") or sigmas= (and weights=)")
    if form is not None:
        if form not in REWARD_FORMS:
            raise ValueError(f"unknown reward form {form!r}; known forms: {', '.join(REWARD_FORMS)}")
        return REWARD_FORMS[form]
    sigmas = tuple(float(s) for s in sigmas)
    weights = tuple(float(w) for w in weights) if weights is not None else (1.0 / len(sigmas),) * len(sigmas)
    if not sigmas or len(sigmas) != len(weights) or min(sigmas) <= 0:
        raise ValueError(f"sigmas {sigmas} and weights {weights}: need one weight per sigma, every sigma > 0")
    return sigmas, weights


class LatentDistanceReward(GoalReward):
    """Reward from the distance between the encodings of the observation and the goal image.

    ``reward = sum_k w_k exp(-sigma_k * sum_d Huber_delta(f(o_t) - f(o_g)))`` (or, ``distance="l2"``,
    ``exp(-sigma_k ||f(o_t) - f(o_g)||_2)``; either raised to ``distance_power``) after every step (the
    env's own reward moves to ``env_reward_key``); ``f(o_g)`` is computed once per episode, at
    reset, and written into the observation under ``goal_feature_key`` so the policy can be
    goal-conditioned on it. The encoder is frozen: no gradients (``requires_grad_(False)``,
    ``torch.no_grad``) and eval mode, whatever ``train()`` is called on this transform.

    Args:
        encoder: any ``nn.Module`` mapping uint8 pixels ``[N, 3, H, W]`` to features ``[N, D]``.
        form: a named form of :data:`REWARD_FORMS` (``"sigma1"``, ``"sigma2.5"``, ``"mixture"``);
            or give ``sigmas`` (and ``weights``) instead.
        huber_delta: delta of the Huber distance (0.85, the planner's).
        distance: ``"huber"`` (the paper's: the planner's Huber, summed over dimensions) or ``"l2"``
            (the Euclidean norm; ``huber_delta`` unused).
        distance_power: ``p`` of ``exp(-sigma d ** p)`` (1: the paper's).
        pixels_key, goal_pixels_key: observation keys of the current and goal images.
        goal_feature_key, env_reward_key, reward_key: see :class:`~upn_trl.rewards.GoalReward`.
        feature_dim: D, the size of the goal feature the policy sees; found by encoding one blank
            image when not given.
        observation_feature_key: also write ``f(o_t)`` into the observation under this key (at
            reset and after every step), for a policy that sees the current image through the
            frozen encoder (the paper's pushing policy sees the image, not ``f(o_g)``); ``None``
            writes nothing.
        goal_head: the policy sees ``goal_head(f(o_g))`` under ``goal_feature_key`` instead of
            ``f(o_g)`` (the paper's), e.g. the pose read-out a reacher UPN trains beside its latent:
            the goal in the coordinates of the policy's own joint state. The reward still
            compares the latents. ``None``: ``f(o_g)``.

    Examples:
        >>> import torch
        >>> from torchrl.envs import TransformedEnv
        >>> from upn_trl.envs import make_env
        >>> from upn_trl.modules import ConvEncoder
        >>> env = TransformedEnv(make_env("reacher3_hard_vg", image_size=48, batch_size=(2,)),
        ...                      LatentDistanceReward(ConvEncoder(image_size=48), form="sigma1"))
        >>> td = env.rollout(3)
        >>> td["next", "reward"].shape, td["goal_feature"].shape
        (torch.Size([2, 3, 1]), torch.Size([2, 3, 128]))
    """

    def __init__(self, encoder: nn.Module, form: str | None = "sigma1", *, sigmas: Sequence[float] | None = None,
                 weights: Sequence[float] | None = None, huber_delta: float = 0.85, pixels_key: str = "pixels",
                 goal_pixels_key: str = "goal_pixels", goal_feature_key: str = "goal_feature",
                 env_reward_key: str = "env_reward", reward_key: str = "reward", feature_dim: int | None = None,
                 observation_feature_key: str | None = None, goal_head: nn.Module | None = None,
                 distance: str = "huber", distance_power: float = 1.0):
        super().__init__(goal_feature_key=goal_feature_key, env_reward_key=env_reward_key, reward_key=reward_key)
        if goal_head is not None and observation_feature_key is not None:
            raise ValueError("goal_head and observation_feature_key: give one or the other (the policy sees "
                             "either a read-out of f(o_g) or f(o_t) itself)")
        self.observation_feature_key = observation_feature_key
        if observation_feature_key is not None:
            self.out_keys = [*self.out_keys, observation_feature_key]
        if sigmas is not None:
            form = None
        sigmas, weights = reward_form(form, sigmas, weights)
        if huber_delta <= 0:
            raise ValueError(f"huber_delta={huber_delta}: must be > 0")
        if distance not in LATENT_DISTANCES:
            raise ValueError(f"distance={distance!r}: one of {', '.join(LATENT_DISTANCES)}")
        if distance_power <= 0:
            raise ValueError(f"distance_power={distance_power}: must be > 0")
        self.distance, self.distance_power = distance, float(distance_power)
        self.encoder = encoder.requires_grad_(False).eval()
        self.goal_head = goal_head.requires_grad_(False).eval() if goal_head is not None else None
        self.register_buffer("sigmas", torch.tensor(sigmas, dtype=torch.float32))
        self.register_buffer("weights", torch.tensor(weights, dtype=torch.float32))
        self.huber_delta = float(huber_delta)
        self.pixels_key, self.goal_pixels_key = pixels_key, goal_pixels_key
        self._feature_dim = feature_dim
        self.in_keys = [reward_key, pixels_key, goal_pixels_key]

    def train(self, mode: bool = True):
        super().train(mode)
        self.encoder.eval()  # frozen: e.g. a VAE's sampling or dropout must not switch on
        if self.goal_head is not None:
            self.goal_head.eval()
        return self

    @torch.no_grad()
    def encode(self, pixels: torch.Tensor) -> torch.Tensor:
        """Features ``[*b, D]`` of images ``[*b, 3, H, W]``, on the images' device."""
        device = next(iter(self.encoder.parameters()), self.sigmas).device
        batch = pixels.shape[:-3]
        features = self.encoder(pixels.reshape(-1, *pixels.shape[-3:]).to(device))
        return features.reshape(*batch, features.shape[-1]).to(pixels.device, torch.float32)

    def goal_features(self, tensordict: TensorDictBase) -> torch.Tensor:
        return self.encode(tensordict.get(self.goal_pixels_key))

    @torch.no_grad()
    def observed_goal(self, goal_feature: torch.Tensor) -> torch.Tensor:
        if self.goal_head is None:
            return goal_feature
        device = next(iter(self.goal_head.parameters()), goal_feature).device
        return self.goal_head(goal_feature.to(device)).to(goal_feature.device, torch.float32)

    def step_reward(self, next_tensordict: TensorDictBase, goal_feature: torch.Tensor,
                    step_input: TensorDictBase) -> torch.Tensor:
        feature = self.encode(next_tensordict.get(self.pixels_key))
        if self.observation_feature_key is not None:
            next_tensordict.set(self.observation_feature_key, feature)
        return self.reward(feature, goal_feature)

    def _reset(self, tensordict: TensorDictBase, tensordict_reset: TensorDictBase) -> TensorDictBase:
        tensordict_reset = super()._reset(tensordict, tensordict_reset)
        if self.observation_feature_key is not None:
            tensordict_reset.set(self.observation_feature_key, self.encode(tensordict_reset.get(self.pixels_key)))
        return tensordict_reset

    def transform_observation_spec(self, observation_spec: Composite) -> Composite:
        observation_spec = super().transform_observation_spec(observation_spec)
        if self.observation_feature_key is not None:
            observation_spec[self.observation_feature_key] = observation_spec[self.goal_feature_key].clone()
        return observation_spec

    def powered_distance(self, feature: torch.Tensor, goal_feature: torch.Tensor) -> torch.Tensor:
        """``d ** p`` ``[*b]`` for features ``[*b, D]``, ``d`` the Huber or L2 distance: what the sigmas scale."""
        distance = latent_distance(feature, goal_feature, self.distance, self.huber_delta)
        return distance if self.distance_power == 1.0 else distance ** self.distance_power

    def reward(self, feature: torch.Tensor, goal_feature: torch.Tensor) -> torch.Tensor:
        """``sum_k w_k exp(-sigma_k d ** p)`` ``[*b, 1]`` for features ``[*b, D]``, ``d`` the Huber or L2 distance."""
        distance = self.powered_distance(feature, goal_feature).unsqueeze(-1)  # [*b, 1]
        sigmas, weights = self.sigmas.to(distance.device), self.weights.to(distance.device)
        return (weights * torch.exp(-sigmas * distance)).sum(-1, keepdim=True)

    def feature_dim(self, observation_spec: Composite) -> int:
        if self._feature_dim is None:
            pixel_spec = observation_spec[self.pixels_key]
            blank = torch.zeros((1, *pixel_spec.shape[-3:]), dtype=pixel_spec.dtype, device=pixel_spec.device)
            self._feature_dim = int(self.observed_goal(self.encode(blank)).shape[-1])
        return self._feature_dim

    def transform_reward_spec(self, reward_spec: TensorSpec) -> TensorSpec:
        reward_spec = super().transform_reward_spec(reward_spec)
        spec = reward_spec[self.reward_key] if isinstance(reward_spec, Composite) else reward_spec
        new = Bounded(0.0, float(self.weights.sum()), shape=spec.shape, dtype=torch.float32, device=spec.device)
        if isinstance(reward_spec, Composite):
            reward_spec[self.reward_key] = new
            return reward_spec
        return new
