"""The env PPO collects from: the task env with the configured reward transform, TorchRL's
collector over it, and the sizes of the policy's inputs."""
from __future__ import annotations

from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from functools import partial

from hydra.utils import instantiate
from omegaconf import DictConfig
from torchrl.collectors import Collector, MultiSyncCollector
from torchrl.envs import Compose, ExcludeTransform, RewardSum, TransformedEnv

from upn_trl.config_checks import ConfigError
from upn_trl.envs import make_env

#: what the policy can be conditioned on: the reward's goal feature (``f(o_g)`` for a latent reward,
#: the paper's) or the env's goal coordinates (a diagnostic for a latent reward: it separates reading
#: the goal from the reward's shape)
POLICY_GOAL_KEYS = ("goal_feature", "goal_position")


def build_reward(cfg: DictConfig):
    """The reward transform of ``cfg.reward`` (a new, stateless instance per env), after checking
    that a latent reward's encoder was trained on the env's image size."""
    transform = instantiate(cfg.reward.transform)
    encoder_config = getattr(transform, "encoder_config", None)
    if encoder_config is not None and int(encoder_config["image_size"]) != int(cfg.env.image_size):
        raise ConfigError(
            f"env.image_size={cfg.env.image_size}: the reward encoder ({cfg.reward.transform.checkpoint}) was "
            f"trained on {encoder_config['image_size']} px images; set env.image_size={encoder_config['image_size']}"
        )
    return transform


def make_rl_env(cfg: DictConfig, *, num_envs: int, split: str, seed: int, layouts=None,
                keep_pixels: bool = False) -> TransformedEnv:
    """The task env with the configured reward, the episode return (``episode_reward``) and no
    pixels in the output (the reward has used them; they would fill the batch), unless
    ``keep_pixels`` (for a GIF of a few rollouts). A reward that reads no image (the spatial one)
    gets an env that renders none."""
    reward = build_reward(cfg)
    pixels = keep_pixels or bool({"pixels", "goal_pixels"} & set(map(str, reward.in_keys)))
    env = make_env(cfg.env.task, seed=seed, image_size=cfg.env.image_size, batch_size=(num_envs,), split=split,
                   renderer=cfg.env.renderer, max_episode_steps=cfg.env.max_episode_steps, layouts=layouts,
                   pixels=pixels)
    transforms = [reward, RewardSum(in_keys=["reward"], out_keys=["episode_reward"])]
    if pixels and not keep_pixels:
        transforms.append(ExcludeTransform("pixels", "goal_pixels"))
    return TransformedEnv(env, Compose(*transforms))


def build_collector(cfg: DictConfig, env: TransformedEnv, actor):
    """TorchRL's collector of ``cfg.ppo``: with ``workers: 1`` a ``Collector`` stepping ``env`` in
    this process; with more, a ``MultiSyncCollector`` of that many processes, one thread each, each
    stepping ``num_envs / workers`` envs (``env`` only gave the specs). Every env resets at each
    iteration, so a batch is a function of the seed set before it."""
    workers = int(cfg.ppo.workers)
    if workers == 1:
        return Collector(env, actor, frames_per_batch=cfg.ppo.frames_per_batch, total_frames=-1,
                         reset_at_each_iter=True, auto_register_policy_transforms=False)  # the MLP keeps no state
    env.close()
    make = partial(make_rl_env, cfg, num_envs=cfg.ppo.num_envs // workers, split="train", seed=0)
    return MultiSyncCollector([make] * workers, actor, frames_per_batch=cfg.ppo.frames_per_batch, total_frames=-1,
                              reset_at_each_iter=True, num_sub_threads=1, cat_results="stack")


@contextmanager
def collecting(collector) -> Iterator:
    """``collector`` for the block, shut down however the block ends: an error or Ctrl-C in the
    training loop must not leave a ``MultiSyncCollector``'s worker processes running."""
    try:
        yield collector
    finally:
        collector.shutdown()


def policy_input_dims(env: TransformedEnv, goal_conditioned: bool, goal_key: str = "goal_feature",
                      observation_keys: Sequence[str] | None = None) -> dict[str, int]:
    """Observation key -> size of the policy's (and value's) input: ``observation_keys`` (``None``:
    ``joint_state``; a reward config's ``policy_observation_keys``), then the goal."""
    if goal_key not in POLICY_GOAL_KEYS:
        raise ValueError(f"policy_goal_key={goal_key!r}: one of {', '.join(POLICY_GOAL_KEYS)}")
    keys = tuple(observation_keys or ("joint_state",))
    missing = [key for key in keys if key not in env.observation_spec.keys()]
    if missing:
        raise ConfigError(f"reward.policy_observation_keys: the env has no observation {', '.join(missing)} "
                          f"(it has {', '.join(sorted(map(str, env.observation_spec.keys())))})")
    keys = (*keys, goal_key) if goal_conditioned else keys
    return {key: int(env.observation_spec[key].shape[-1]) for key in keys}
