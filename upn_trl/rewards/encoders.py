"""Frozen feature encoders for the latent-distance rewards, loaded from training checkpoints."""
from __future__ import annotations

from pathlib import Path
from typing import Any

from torch import nn

from upn_trl.checkpoint import load_config, load_encoder
from upn_trl.modules.encoder import FrozenImageEncoder


def load_feature_encoder(path: str | Path, *, readout: str = "latent") -> tuple[nn.Module, dict[str, Any]]:
    """The image encoder ``f`` of a checkpoint (uint8 ``[N, 3, H, W]`` -> ``[N, D]``, frozen, eval
    mode) and the config it was trained with (``task``, ``image_size``, ...).

    Any model's checkpoint (:func:`upn_trl.checkpoint.load_encoder`): a UPN's ``f`` is the goal
    branch of ``UPN.encode`` (``x_g = f(o_g)``); RIL's and AIL's their conv encoder; a VAE's the
    posterior mean. ``readout="pose"``: the UPN's linear pose read-out after ``f`` instead.

    Raises:
        FileNotFoundError, CheckpointCorruptError, CheckpointMismatchError: see
            :func:`upn_trl.checkpoint.load_encoder`.
    """
    return load_encoder(path, readout=readout), load_config(path)


def latent_reward_from_checkpoint(checkpoint: str | Path, *, readout: str = "latent", policy_goal: str = "reward",
                                  **reward_kwargs):
    """A :class:`~upn_trl.rewards.LatentDistanceReward` on the frozen encoder of ``checkpoint``
    (the ``reward=upn|ril|ail|vae`` configs' target). The checkpoint's config is kept as
    ``transform.encoder_config`` (``image_size``: the env must render images of that size).
    ``readout="pose"`` measures the distance between the poses read out of ``f(o_t)`` and ``f(o_g)``
    (the ``reward=upn_pose`` config). ``policy_goal``: what the policy sees of the goal image, the
    feature the reward compares (``"reward"``: ``f(o_g)`` for the latent reward, the paper's) or
    the pose read out of ``f(o_g)`` (``"pose"``; a UPN trained with ``model.pose_decoder: true``)."""
    from upn_trl.rewards.latent_distance import LatentDistanceReward

    if policy_goal not in ("reward", "pose"):
        raise ValueError(f"policy_goal={policy_goal!r}: one of reward, pose")
    if policy_goal == "pose" and readout != "pose":
        # one load for both: f for the reward, the linear read-out after it for the policy's goal
        posed, config = load_feature_encoder(checkpoint, readout="pose")
        latent, reward_kwargs["goal_head"] = posed.encoder
        encoder = FrozenImageEncoder(latent, image_size=posed.image_size, feature_dim=reward_kwargs["goal_head"].in_features)
    else:
        encoder, config = load_feature_encoder(checkpoint, readout=readout)
    transform = LatentDistanceReward(encoder, **reward_kwargs)
    transform.encoder_config = config
    return transform
