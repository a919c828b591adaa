"""One sigma per encoder: the latent reward's scale set from what the encoder reads at an episode's start.

Each encoder's latent distance has its own scale. On this repository's reacher encoders the summed
Huber distance between ``f(o_0)`` and ``f(o_g)`` at an episode's start is about 30, so the paper's
``exp(-H)`` reads about e^-30 there and is flat over most of an episode (README, "RL"). Comparing
encoders by PPO on a reward that is flat for some and graded for others measures the scale, not
the encoder. :func:`calibrate_reward` instead picks, for each encoder, the one sigma at which the
median start reads ``start_reward`` (``reward.start_reward`` in a ``train_rl`` config; e.g.
``0.22``, about e^-1.5: the rule that made the reacher UPN's reward learnable), on the first batch
of training tasks the run collects from. Off (``null``) by default: the configured sigmas, the paper's.
"""
from __future__ import annotations

import copy
import math

import torch
from omegaconf import DictConfig, OmegaConf, open_dict

from upn_trl.config_checks import ConfigError
from upn_trl.envs import make_env
from upn_trl.rewards.latent_distance import LatentDistanceReward


@torch.no_grad()
def start_distances(reward: LatentDistanceReward, env) -> torch.Tensor:
    """``[num_envs]`` latent distances ``d ** p`` between ``f(o_0)`` and ``f(o_g)`` of one reset of
    ``env`` (an env that renders ``pixels`` and ``goal_pixels``), as ``reward`` measures them."""
    reset = env.reset()
    return reward.powered_distance(reward.encode(reset.get(reward.pixels_key)),
                                   reward.encode(reset.get(reward.goal_pixels_key))).reshape(-1)


def sigma_for_start_reward(distances: torch.Tensor, start_reward: float) -> float:
    """The sigma at which ``exp(-sigma * median(distances))`` equals ``start_reward``, to three
    significant digits (so that the same tasks give the same config whatever float rounding the
    thread count brings; a resumed run compares configs)."""
    if not 0 < start_reward < 1:
        raise ConfigError(f"reward.start_reward={start_reward}: must be in (0, 1) (e.g. 0.22, about e^-1.5)")
    median = float(distances.median())
    if not median > 0:
        raise ConfigError(f"reward.start_reward: the encoder puts every episode start at the goal (median latent "
                          f"distance {median:g}); its latent cannot be scaled")
    return float(f"{-math.log(start_reward) / median:.3g}")


def calibrate_reward(cfg: DictConfig, *, num_envs: int, seed: int) -> tuple[DictConfig, dict[str, float]]:
    """``cfg`` with ``reward.transform`` given the one sigma of ``reward.start_reward`` (measured on
    ``num_envs`` training tasks drawn with ``seed``), and the record of it (``sigma``,
    ``start_distance_median``); ``cfg`` itself and an empty record where ``reward.start_reward`` is
    null.

    Raises:
        ConfigError: the reward is not a latent distance, or it has several sigmas (a mixture).
    """
    start_reward = OmegaConf.select(cfg, "reward.start_reward")
    if start_reward is None:
        return cfg, {}
    from upn_trl.rl.envs import build_reward  # the reward as the run builds it (its image-size check included)

    reward = build_reward(cfg)
    if not isinstance(reward, LatentDistanceReward):
        raise ConfigError(f"reward.start_reward={start_reward}: only a latent-distance reward is scaled this way "
                          f"(reward={cfg.reward.name} builds a {type(reward).__name__})")
    if reward.sigmas.numel() != 1:
        raise ConfigError(f"reward.start_reward={start_reward}: sets one sigma, and the reward has "
                          f"{reward.sigmas.numel()} ({reward.sigmas.tolist()}); give one (form: sigma1)")
    env = make_env(cfg.env.task, seed=seed, image_size=cfg.env.image_size, batch_size=(num_envs,), split="train",
                   renderer=cfg.env.renderer, max_episode_steps=cfg.env.max_episode_steps)
    distances = start_distances(reward, env)
    env.close()
    sigma = sigma_for_start_reward(distances, float(start_reward))
    cfg = copy.deepcopy(cfg)
    with open_dict(cfg):
        cfg.reward.transform.sigmas = [sigma]
        cfg.reward.transform.weights = [1.0]
    return cfg, {"sigma": sigma, "start_distance_median": float(f"{float(distances.median()):.4g}")}
