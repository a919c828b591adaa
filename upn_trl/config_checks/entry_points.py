"""Validators of the single-run entry points: train, evaluate, collect, experts, show, train_rl."""
from __future__ import annotations

from hydra.utils import get_object
from omegaconf import DictConfig

from upn_trl.envs import SPLITS, get_task
from upn_trl.envs.render import BACKENDS
from upn_trl.modules import min_image_size
from upn_trl.modules.planners.gdp_planner import PLAN_IMPLS
from upn_trl.config_checks.values import ConfigError, _ABSENT, _bool, _choice, _get, _int, _known_keys, _number, _step_sizes, _string, _target, _task


def _planner(cfg, prefix: str = "planner") -> None:
    """The default planner's arguments; the trainer reads ``planning_horizon`` whatever the target."""
    _int(cfg, f"{prefix}.planning_horizon", min=1)
    _int(cfg, f"{prefix}.optim_steps", min=1, required=False)
    _step_sizes(cfg, f"{prefix}.step_sizes")
    _number(cfg, f"{prefix}.huber_delta", gt=0, required=False)
    _number(cfg, f"{prefix}.grad_clip", gt=0, nullable=True, required=False)
    _bool(cfg, f"{prefix}.warm_start", required=False)
    _number(cfg, f"{prefix}.init_scale", ge=0, required=False)
    _choice(cfg, f"{prefix}.impl", sorted(PLAN_IMPLS), required=False)


def _trainable_planner(cfg) -> None:
    """Training differentiates through ``planner.plan(...)``: the target must be a planner class
    (a :class:`~upn_trl.modules.planners.Planner`), not a test-time policy (``planner=cem``)."""
    _target(cfg, "planner")
    target_name = _get(cfg, "planner._target_")
    target = get_object(target_name)
    if not (isinstance(target, type) and callable(getattr(target, "plan", None))):
        raise ConfigError(f"planner._target_={target_name!r}: training differentiates through a planner's "
                          f"plan(...), which this one has not; it plans at test time: python -m upn_trl.evaluate "
                          f"checkpoint=... planner=<name>")


def _env(cfg) -> None:
    """The ``env`` section of the training configs (``upn_trl.train``, ``upn_trl.train_rl``)."""
    _known_keys(cfg, "env", ("task", "image_size", "renderer", "max_episode_steps"))
    _task(cfg, "env.task")
    _int(cfg, "env.image_size", min=min_image_size())
    _choice(cfg, "env.renderer", BACKENDS)
    _int(cfg, "env.max_episode_steps", min=1)


def _model(cfg) -> None:
    """The sizes the shipped models (UPN, RIL, AIL, VAE) take, where the model has them."""
    for key in ("latent_dim", "action_embed_dim", "bias_transform_dim", "hidden_dim", "planning_horizon"):
        _int(cfg, f"model.{key}", min=1, required=False)
    _bool(cfg, "model.coord_channels", required=False)
    _number(cfg, "loss.kl_weight", ge=0, required=False)


def _run(cfg, sections: tuple[str, ...]) -> None:
    """What every training entry point's config opens with: its top-level keys (``name``, ``seed``,
    ``out_dir`` and ``sections``), a name, a seed and an output folder."""
    _known_keys(cfg, None, ("name", "seed", "out_dir", *sections))
    _string(cfg, "name")
    _int(cfg, "seed", min=0)
    _string(cfg, "out_dir")


def validate_train_config(cfg: DictConfig) -> None:
    """Checks the composed ``upn_trl.train`` config (``configs/upn_*.yaml``).

    Raises:
        ConfigError: naming the first unknown key, missing key, wrong type or impossible value.
    """
    _run(cfg, ("data", "eval", "env", "model", "planner", "loss", "trainer", "logger"))
    _trainable_planner(cfg)

    _env(cfg)

    _known_keys(cfg, "data", ("num_demos", "num_val_demos", "seed", "dir", "workers"))
    _int(cfg, "data.num_demos", min=1)
    _int(cfg, "data.num_val_demos", min=1)  # validation needs held-out demos
    _int(cfg, "data.seed", min=0)
    _string(cfg, "data.dir")
    _int(cfg, "data.workers", min=1)

    _known_keys(cfg, "trainer", ("batch_size", "lr", "max_grad_norm", "total_updates", "val_every",
                                 "val_batches", "curriculum_updates", "poisson_rate", "final_goal_fraction",
                                 "log_every", "max_skipped_updates", "num_threads",
                                 "lr_schedule", "warmup_updates", "final_lr_ratio", "checkpoint_every_s",
                                 "ema_decay", "hold_fraction", "first_action_weight"))
    _int(cfg, "trainer.num_threads", min=1)
    _int(cfg, "trainer.batch_size", min=1)
    _number(cfg, "trainer.lr", gt=0)
    _choice(cfg, "trainer.lr_schedule", ("constant", "cosine"), required=False)
    _int(cfg, "trainer.warmup_updates", min=0, required=False)
    _number(cfg, "trainer.final_lr_ratio", ge=0, le=1, required=False)
    _number(cfg, "trainer.max_grad_norm", gt=0, nullable=True)
    _int(cfg, "trainer.total_updates", min=1)
    _int(cfg, "trainer.val_every", min=1)
    _int(cfg, "trainer.val_batches", min=1)
    _int(cfg, "trainer.curriculum_updates", min=0)
    _number(cfg, "trainer.poisson_rate", ge=0)
    _number(cfg, "trainer.final_goal_fraction", ge=0, le=1)
    _number(cfg, "trainer.hold_fraction", ge=0, le=1, required=False)
    _number(cfg, "trainer.first_action_weight", gt=0, required=False)
    _int(cfg, "trainer.log_every", min=1)
    _int(cfg, "trainer.max_skipped_updates", min=1)
    _number(cfg, "trainer.checkpoint_every_s", gt=0)
    _number(cfg, "trainer.ema_decay", ge=0, le=0.99999, nullable=True, required=False)

    _known_keys(cfg, "eval", ("episodes", "seed", "max_episode_steps", "plan_steps", "gif_episodes"))
    _int(cfg, "eval.episodes", min=1)
    _int(cfg, "eval.seed", min=0, required=False)
    _int(cfg, "eval.max_episode_steps", min=1)
    _int(cfg, "eval.plan_steps", min=0)
    _int(cfg, "eval.gif_episodes", min=0)

    _planner(cfg)
    # Training plans over demonstration sub-sequences, and a demonstration is one of the task's
    # episodes: a longer horizon would only ever be padding. (At test time MPC replans every step, so
    # a plan may outrun a shorter eval.max_episode_steps.)
    horizon, task = _get(cfg, "planner.planning_horizon"), _get(cfg, "env.task")
    episode = get_task(task).max_episode_steps
    if horizon > episode:
        raise ConfigError(f"planner.planning_horizon={horizon}: longer than an episode of {task} ({episode} steps, "
                          f"the demonstrations' length); the plan's tail would only ever be padding")
    _model(cfg)
    _number(cfg, "loss.first_action_weight", gt=0, required=False)
    for section in ("model", "planner", "loss", "logger"):
        _target(cfg, section)


def validate_evaluate_config(cfg: DictConfig) -> None:
    """Checks the composed ``upn_trl.evaluate`` config (``configs/evaluate.yaml``).

    The checkpoint's existence and integrity are checked when it is loaded.

    Raises:
        ConfigError: naming the first unknown key, missing key, wrong type or impossible value.
    """
    _known_keys(cfg, None, ("checkpoint", "plan_steps", "planner", "impl", "episodes", "split",
                            "seed", "max_episode_steps", "baselines", "gif_episodes", "out_dir"))
    _string(cfg, "checkpoint")
    _int(cfg, "plan_steps", min=0, nullable=True)
    if _get(cfg, "planner", required=False) not in (_ABSENT, None):  # planner=<name>: a config of the group
        _target(cfg, "planner")
        for key in ("planning_horizon", "optim_steps", "num_candidates", "top_k"):
            _int(cfg, f"planner.{key}", min=1, nullable=True, required=False)
        _number(cfg, "planner.huber_delta", gt=0, nullable=True, required=False)
        candidates, top_k = (_get(cfg, f"planner.{key}", required=False) for key in ("num_candidates", "top_k"))
        if isinstance(candidates, int) and isinstance(top_k, int) and top_k > candidates:
            raise ConfigError(f"planner.top_k={top_k}: must be <= planner.num_candidates ({candidates})")
        _choice(cfg, "planner.impl", sorted(PLAN_IMPLS), required=False)
        if _get(cfg, "impl") is not None and _get(cfg, "planner.impl", required=False) is _ABSENT:
            raise ConfigError(f"impl={_get(cfg, 'impl')}: the chosen planner ({_get(cfg, 'planner._target_')}) "
                              f"takes no impl")
    _choice(cfg, "impl", (None, *sorted(PLAN_IMPLS)))
    _int(cfg, "episodes", min=1)
    _choice(cfg, "split", SPLITS)
    _int(cfg, "seed", min=0)
    _int(cfg, "max_episode_steps", min=1, nullable=True)
    _bool(cfg, "baselines")
    _int(cfg, "gif_episodes", min=0)
    _string(cfg, "out_dir", nullable=True)


def validate_collect_config(cfg: DictConfig) -> None:
    """Checks the composed ``upn_trl.collect`` config (``configs/collect_*.yaml``).

    Raises:
        ConfigError: naming the first unknown key, missing key, wrong type or impossible value.
    """
    _known_keys(cfg, None, ("task", "num_demos", "num_val_demos", "seed", "out_dir", "chunk_size", "workers"))
    _task(cfg, "task")
    _int(cfg, "num_demos", min=1)
    _int(cfg, "num_val_demos", min=0)
    _int(cfg, "seed", min=0)
    _string(cfg, "out_dir")
    _int(cfg, "chunk_size", min=1)
    _int(cfg, "workers", min=1)


def validate_experts_config(cfg: DictConfig) -> None:
    """Checks the composed ``python -m upn_trl.envs.experts`` config (``configs/experts.yaml``).

    Raises:
        ConfigError: naming the first unknown key, missing key, wrong type or impossible value.
    """
    _known_keys(cfg, None, ("task", "num", "seed", "split"))
    _task(cfg, "task")
    _int(cfg, "num", min=1)
    _int(cfg, "seed", min=0)
    _choice(cfg, "split", SPLITS)


def validate_show_config(cfg: DictConfig) -> None:
    """Checks the composed ``python -m upn_trl.envs.show`` config (``configs/show.yaml``).

    Raises:
        ConfigError: naming the first unknown key, missing key, wrong type or impossible value.
    """
    _known_keys(cfg, None, ("task", "num", "seed", "split", "image_size", "backend", "scale", "out"))
    _task(cfg, "task")
    _int(cfg, "num", min=1)
    _int(cfg, "seed", min=0)
    _choice(cfg, "split", SPLITS)
    _int(cfg, "image_size", min=8)
    _choice(cfg, "backend", BACKENDS)
    _int(cfg, "scale", min=1)
    _string(cfg, "out", nullable=True)


def validate_train_rl_config(cfg: DictConfig) -> None:
    """Checks the composed ``upn_trl.train_rl`` config (``configs/ppo_*.yaml``).

    The ``reward.transform``, ``agent``, ``loss`` and ``logger`` sections take whatever arguments
    their ``_target_`` takes; their targets must import. A latent reward's checkpoint is checked
    when it is loaded (missing / corrupt / other image size: one line, exit status 2).

    Raises:
        ConfigError: naming the first unknown key, missing key, wrong type or impossible value.
    """
    _run(cfg, ("goal_conditioned", "env", "reward", "agent", "loss", "ppo", "logger", "eval"))
    _bool(cfg, "goal_conditioned")
    _env(cfg)
    _known_keys(cfg, "reward", ("name", "transform"))
    _string(cfg, "reward.name")
    _number(cfg, "reward.transform.huber_delta", gt=0, required=False)
    _number(cfg, "reward.transform.sigma", gt=0, required=False)
    _known_keys(cfg, "ppo", ("num_envs", "frames_per_batch", "total_frames", "epochs", "minibatch_size", "lr",
                             "max_grad_norm", "gamma", "gae_lambda", "checkpoint_every", "num_threads", "workers",
                             "schedule"))
    _choice(cfg, "ppo.schedule", ("constant", "linear"))
    for key in ("num_envs", "frames_per_batch", "total_frames", "epochs", "minibatch_size", "checkpoint_every",
                "num_threads", "workers"):
        _int(cfg, f"ppo.{key}", min=1)
    if _get(cfg, "ppo.frames_per_batch") % _get(cfg, "ppo.num_envs"):
        raise ConfigError(f"ppo.frames_per_batch={_get(cfg, 'ppo.frames_per_batch')}: must be a multiple of "
                          f"ppo.num_envs ({_get(cfg, 'ppo.num_envs')})")
    if _get(cfg, "ppo.num_envs") % _get(cfg, "ppo.workers"):
        raise ConfigError(f"ppo.workers={_get(cfg, 'ppo.workers')}: must divide ppo.num_envs "
                          f"({_get(cfg, 'ppo.num_envs')}), each worker steps as many envs")
    _number(cfg, "ppo.lr", gt=0)
    _number(cfg, "ppo.max_grad_norm", gt=0, nullable=True)
    _number(cfg, "ppo.gamma", gt=0, le=1)
    _number(cfg, "ppo.gae_lambda", ge=0, le=1)
    _known_keys(cfg, "eval", ("episodes", "max_episode_steps", "gif_episodes"))
    _int(cfg, "eval.episodes", min=1)
    _int(cfg, "eval.max_episode_steps", min=1)
    _int(cfg, "eval.gif_episodes", min=0)
    for section in ("reward.transform", "agent", "loss", "logger"):
        _target(cfg, section)
