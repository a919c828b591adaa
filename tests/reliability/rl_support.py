"""Tiny ``upn_trl.train_rl`` sizes shared by the RL tests (seconds per run on 2 cores)."""
from __future__ import annotations

from hydra import compose, initialize_config_dir

from upn_trl.config_path import config_dir

# 2 envs x 20 steps a batch (one 20-step episode each), 4 iterations, a checkpoint after each.
TINY_RL = [
    "reward=spatial",
    "env.image_size=48",
    "env.max_episode_steps=20",
    "ppo.num_envs=2",
    "ppo.workers=1",
    "ppo.schedule=constant",            # a resume with a longer total_frames then continues the same run
    "agent.normalize_observations=false",
    "ppo.frames_per_batch=40",
    "ppo.total_frames=160",
    "ppo.minibatch_size=20",
    "ppo.epochs=2",
    "ppo.checkpoint_every=1",
    "eval.episodes=2",
    "eval.max_episode_steps=5",
    "eval.gif_episodes=0",
]


def compose_rl(*overrides: str, config_name: str = "ppo_reacher_hard"):
    """The composed ``upn_trl.train_rl`` config, as ``python -m upn_trl.train_rl <overrides>`` sees it."""
    with initialize_config_dir(config_dir=config_dir(), version_base="1.3"):
        return compose(config_name, overrides=list(overrides))
