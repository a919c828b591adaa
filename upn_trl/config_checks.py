"""Value checks for the composed configs of the entry points, run before any work.

Hydra rejects override keys its configs do not have (struct mode), but it takes any value:
``trainer.batch_size=abc`` arrives as a string, ``planner.planning_horizon=0`` as a number the
planner only refuses minutes later, after the dataset is collected. One function per entry point
(:func:`validate_train_config`, :func:`validate_evaluate_config`, :func:`validate_collect_config`)
checks keys, types and ranges and raises :class:`ConfigError`, whose one-line message starts with
the offending key; ``upn_trl.cli`` prints it and exits with status 2.

The sections built from a ``_target_`` (``model``, ``loss``, ``logger``, and ``planner`` apart from
the keys the trainer itself reads) take whatever arguments their target takes, so a research fork
can swap them; only the values the default components share are checked there.

Examples:
    >>> from omegaconf import OmegaConf
    >>> from upn_trl.config_checks import ConfigError, validate_collect_config
    >>> cfg = OmegaConf.create({"task": "point_fovg", "num_demos": 0, "num_val_demos": 1, "seed": 0,
    ...                         "out_dir": "data/x", "chunk_size": 8})
    >>> try:
    ...     validate_collect_config(cfg)
    ... except ConfigError as error:
    ...     print(error)
    num_demos=0: must be >= 1
"""
from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import Any

from hydra.utils import get_object
from omegaconf import DictConfig, ListConfig, MissingMandatoryValue, OmegaConf

from upn_trl.envs import SPLITS, TASK_NAMES
from upn_trl.envs.render import BACKENDS
from upn_trl.modules import min_image_size
from upn_trl.modules.planners.gdp_planner import PLAN_IMPLS

__all__ = ["ConfigError", "first_difference", "validate_collect_config", "validate_data_efficiency_config", "validate_evaluate_config",
           "validate_experts_config", "validate_latent_map_config", "validate_planning_steps_config", "validate_report_config",
           "validate_show_config", "validate_train_config", "validate_train_rl_config"]

_ABSENT = object()


class ConfigError(ValueError):
    """A config key that is unknown, missing, of the wrong type or of an impossible value."""


def _get(cfg: DictConfig, key: str, *, required: bool = True) -> Any:
    """The resolved value at ``key`` (containers as plain dicts / lists), or ``_ABSENT``."""
    try:
        value = OmegaConf.select(cfg, key, default=_ABSENT, throw_on_missing=True)
    except MissingMandatoryValue:
        raise ConfigError(f"{key}: missing mandatory value (set {key}=...)") from None
    if value is _ABSENT:
        if required:
            raise ConfigError(f"{key}: missing from the config")
        return _ABSENT
    if isinstance(value, (DictConfig, ListConfig)):
        return OmegaConf.to_container(value, resolve=True)
    return value


def first_difference(saved: Any, current: Any, *, where: str = "the checkpoint", prefix: str = "") -> str | None:
    """The first key (dotted, sorted order) where two nested configs differ, as
    ``"<key>=<saved> in <where>, <current> in this config"``; None when they are equal.

    Examples:
        >>> first_difference({"planner": {"optim_steps": 2}}, {"planner": {"optim_steps": 3}})
        'planner.optim_steps=2 in the checkpoint, 3 in this config'
    """
    if isinstance(saved, dict) and isinstance(current, dict):
        for key in sorted(set(saved) | set(current)):
            found = first_difference(saved.get(key), current.get(key), where=where,
                                     prefix=f"{prefix}.{key}" if prefix else str(key))
            if found:
                return found
        return None
    return None if saved == current else f"{prefix}={saved!r} in {where}, {current!r} in this config"


def _is_int(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _int(cfg, key, *, min: int | None = None, nullable: bool = False, required: bool = True) -> None:
    value = _get(cfg, key, required=required)
    if value is _ABSENT or (nullable and value is None):
        return
    if not _is_int(value):
        raise ConfigError(f"{key}={value!r}: expected an integer{' or null' if nullable else ''}")
    if min is not None and value < min:
        raise ConfigError(f"{key}={value}: must be >= {min}")


def _number(cfg, key, *, gt: float | None = None, ge: float | None = None, le: float | None = None,
            nullable: bool = False, required: bool = True) -> None:
    value = _get(cfg, key, required=required)
    if value is _ABSENT or (nullable and value is None):
        return
    if not _is_number(value):
        raise ConfigError(f"{key}={value!r}: expected a number{' or null' if nullable else ''}")
    if gt is not None and not value > gt:
        raise ConfigError(f"{key}={value}: must be > {gt}")
    if ge is not None and not value >= ge:
        raise ConfigError(f"{key}={value}: must be >= {ge}")
    if le is not None and not value <= le:
        raise ConfigError(f"{key}={value}: must be <= {le}")


def _choice(cfg, key, choices: Sequence[Any], *, required: bool = True) -> None:
    value = _get(cfg, key, required=required)
    if value is not _ABSENT and value not in choices:
        raise ConfigError(f"{key}={value!r}: must be one of {', '.join(repr(c) for c in choices)}")


def _string(cfg, key, *, nullable: bool = False) -> None:
    value = _get(cfg, key)
    if nullable and value is None:
        return
    if not isinstance(value, str) or not value:
        raise ConfigError(f"{key}={value!r}: expected a non-empty string{' or null' if nullable else ''}")


def _bool(cfg, key, *, required: bool = True) -> None:
    value = _get(cfg, key, required=required)
    if value is not _ABSENT and not isinstance(value, bool):
        raise ConfigError(f"{key}={value!r}: expected true or false")


def _known_keys(cfg, section: str | None, known: Iterable[str]) -> None:
    node = cfg if section is None else _get(cfg, section)
    if section is not None and not isinstance(node, dict):
        raise ConfigError(f"{section}={node!r}: expected a config group (a mapping)")
    known = set(known)
    for key in node:
        if key not in known:
            full = key if section is None else f"{section}.{key}"
            raise ConfigError(f"{full}: unknown key (known keys here: {', '.join(sorted(known))})")


def _target(cfg, section: str) -> None:
    """The ``_target_`` of ``section`` names something importable (checked now, not after the
    dataset is collected)."""
    key = f"{section}._target_"
    _string(cfg, key)
    value = _get(cfg, key)
    try:
        get_object(value)
    except Exception as error:  # ImportError, AttributeError, ...: whatever the import raises
        reason = str(error).strip().splitlines()[0] if str(error).strip() else type(error).__name__
        raise ConfigError(f"{key}={value!r}: cannot be imported ({reason})") from None


def _task(cfg, key) -> None:
    value = _get(cfg, key)
    if value not in TASK_NAMES:
        raise ConfigError(f"{key}={value!r}: unknown task; known tasks: {', '.join(TASK_NAMES)}")


def _step_sizes(cfg, key) -> None:
    value = _get(cfg, key, required=False)
    if value is _ABSENT:
        return
    if not isinstance(value, list) or not value or not all(_is_number(v) and v > 0 for v in value):
        raise ConfigError(f"{key}={value!r}: expected a non-empty list of positive numbers")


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


def validate_train_config(cfg: DictConfig) -> None:
    """Checks the composed ``upn_trl.train`` config (``configs/upn_*.yaml``).

    Raises:
        ConfigError: naming the first unknown key, missing key, wrong type or impossible value.
    """
    _known_keys(cfg, None, ("name", "seed", "out_dir", "data", "eval", "env", "model", "planner", "loss",
                            "trainer", "logger"))
    _string(cfg, "name")
    _int(cfg, "seed", min=0)
    _string(cfg, "out_dir")
    _trainable_planner(cfg)

    _env(cfg)

    _known_keys(cfg, "data", ("num_demos", "num_val_demos", "seed", "dir"))
    _int(cfg, "data.num_demos", min=1)
    _int(cfg, "data.num_val_demos", min=1)  # validation needs held-out demos
    _int(cfg, "data.seed", min=0)
    _string(cfg, "data.dir")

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
    _known_keys(cfg, None, ("task", "num_demos", "num_val_demos", "seed", "out_dir", "chunk_size"))
    _task(cfg, "task")
    _int(cfg, "num_demos", min=1)
    _int(cfg, "num_val_demos", min=0)
    _int(cfg, "seed", min=0)
    _string(cfg, "out_dir")
    _int(cfg, "chunk_size", min=1)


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
    _known_keys(cfg, None, ("name", "seed", "out_dir", "goal_conditioned", "env", "reward", "agent", "loss", "ppo",
                            "logger", "eval"))
    _string(cfg, "name")
    _int(cfg, "seed", min=0)
    _string(cfg, "out_dir")
    _bool(cfg, "goal_conditioned")
    _env(cfg)
    _known_keys(cfg, "reward", ("name", "transform"))
    _string(cfg, "reward.name")
    _number(cfg, "reward.transform.huber_delta", gt=0, required=False)
    _number(cfg, "reward.transform.sigma", gt=0, required=False)
    _known_keys(cfg, "ppo", ("num_envs", "frames_per_batch", "total_frames", "epochs", "minibatch_size", "lr",
                             "max_grad_norm", "gamma", "gae_lambda", "checkpoint_every", "num_threads"))
    for key in ("num_envs", "frames_per_batch", "total_frames", "epochs", "minibatch_size", "checkpoint_every",
                "num_threads"):
        _int(cfg, f"ppo.{key}", min=1)
    if _get(cfg, "ppo.frames_per_batch") % _get(cfg, "ppo.num_envs"):
        raise ConfigError(f"ppo.frames_per_batch={_get(cfg, 'ppo.frames_per_batch')}: must be a multiple of "
                          f"ppo.num_envs ({_get(cfg, 'ppo.num_envs')})")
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


def _int_list(cfg, key, *, min: int, unique: bool = True) -> list[int]:
    value = _get(cfg, key)
    if not isinstance(value, list) or not value or not all(_is_int(v) and v >= min for v in value):
        raise ConfigError(f"{key}={value!r}: expected a non-empty list of integers >= {min}")
    if unique and len(set(value)) != len(value):
        raise ConfigError(f"{key}={value!r}: has repeated values")
    return value


def _string_list(cfg, key, *, empty: bool = True) -> list[str]:
    value = _get(cfg, key)
    if not isinstance(value, list) or (not empty and not value) or not all(isinstance(v, str) and v for v in value):
        raise ConfigError(f"{key}={value!r}: expected a {'' if empty else 'non-empty '}list of strings")
    return value


def _tasks(cfg, key) -> list[str]:
    tasks = _string_list(cfg, key, empty=False)
    for task in tasks:
        if task not in TASK_NAMES:
            raise ConfigError(f"{key}: unknown task {task!r}; known tasks: {', '.join(TASK_NAMES)}")
    return tasks


def _per_task(cfg, key, tasks: Sequence[str]) -> dict:
    value = _get(cfg, key)
    if not isinstance(value, dict):
        raise ConfigError(f"{key}={value!r}: expected a mapping from task name to a value")
    for task in tasks:
        if task not in value:
            raise ConfigError(f"{key}.{task}: missing (every task in tasks needs one)")
    return value


def _mapping(cfg, key) -> dict:
    value = _get(cfg, key)
    if not isinstance(value, dict):
        raise ConfigError(f"{key}={value!r}: expected a mapping (config values merged into the training configs)")
    return value


#: Training-config keys an experiment runner sets per cell, which its ``train`` values may not set.
RUNNER_KEYS = ("name", "seed", "out_dir", "data.num_demos", "data.seed", "data.dir", "eval.episodes", "eval.seed")


def _train_values(cfg, key) -> dict:
    values = _mapping(cfg, key)
    for reserved in RUNNER_KEYS:
        if OmegaConf.select(OmegaConf.create(values), reserved, default=_ABSENT) is not _ABSENT:
            raise ConfigError(f"{key}.{reserved}: set by the experiment runner for each cell (use the experiment's own keys)")
    return values


def _train_config_name(cfg, key) -> None:
    from upn_trl.config_path import CONFIG_DIR

    name = _get(cfg, key)
    if not isinstance(name, str) or not (CONFIG_DIR / f"{name}.yaml").is_file():
        raise ConfigError(f"{key}={name!r}: no such training config in {CONFIG_DIR}")


def _policy_methods(cfg, key) -> list[str]:
    """Model config options that have a policy to evaluate (``configs/model/<name>.yaml``, not vae)."""
    from upn_trl.config_path import CONFIG_DIR

    methods = _string_list(cfg, key, empty=False)
    known = sorted(p.stem for p in (CONFIG_DIR / "model").glob("*.yaml"))
    for method in methods:
        if method not in known:
            raise ConfigError(f"{key}: unknown method {method!r}; model configs: {', '.join(known)}")
        if method == "vae":
            raise ConfigError(f"{key}: 'vae' has no policy to evaluate (train it with upn_trl.train model=vae)")
    if len(set(methods)) != len(methods):
        raise ConfigError(f"{key}={methods!r}: has repeated values")
    return methods


def validate_data_efficiency_config(cfg: DictConfig) -> None:
    """Checks the composed ``upn_trl.experiments.data_efficiency`` config
    (``configs/experiments/data_efficiency*.yaml``); each cell's training config is then checked by
    :func:`validate_train_config` before any cell runs.

    Raises:
        ConfigError: naming the first unknown key, missing key, wrong type or impossible value.
    """
    _known_keys(cfg, None, ("name", "out_dir", "seed", "num_threads", "tasks", "methods", "num_demos", "seeds",
                            "episodes", "train_configs", "train", "task_train", "method_train"))
    _string(cfg, "name")
    _string(cfg, "out_dir")
    _int(cfg, "seed", min=0)
    _int(cfg, "num_threads", min=1)
    tasks = _tasks(cfg, "tasks")
    _policy_methods(cfg, "methods")
    _per_task(cfg, "num_demos", tasks)
    _per_task(cfg, "train_configs", tasks)
    for task in tasks:
        _int_list(cfg, f"num_demos.{task}", min=1)
        _train_config_name(cfg, f"train_configs.{task}")
    _int_list(cfg, "seeds", min=0)
    _int(cfg, "episodes", min=1)
    _train_values(cfg, "train")
    task_train = _mapping(cfg, "task_train")
    for task in task_train:
        _train_values(cfg, f"task_train.{task}")
    method_train = _mapping(cfg, "method_train")
    for method in method_train:
        _train_values(cfg, f"method_train.{method}")
    # A curriculum set for every method would also replace the uniform sampling model=ril selects.
    if "ril" in _get(cfg, "methods"):
        for key in ("train", *(f"task_train.{task}" for task in task_train)):
            if OmegaConf.select(OmegaConf.create(_get(cfg, key)), "trainer.curriculum_updates", default=None) is not None:
                raise ConfigError(f"{key}.trainer.curriculum_updates: would replace RIL's uniform sampling too; "
                                  f"set it per method in method_train")


def validate_planning_steps_config(cfg: DictConfig) -> None:
    """Checks the composed ``upn_trl.experiments.planning_steps`` config
    (``configs/experiments/planning_steps*.yaml``); the training configs are then checked by
    :func:`validate_train_config`.

    Raises:
        ConfigError: naming the first unknown key, missing key, wrong type or impossible value.
    """
    _known_keys(cfg, None, ("name", "out_dir", "seed", "num_threads", "task", "train_config", "num_demos", "seeds",
                            "test_plan_steps", "episodes", "train"))
    _string(cfg, "name")
    _string(cfg, "out_dir")
    _int(cfg, "seed", min=0)
    _int(cfg, "num_threads", min=1)
    _task(cfg, "task")
    _train_config_name(cfg, "train_config")
    _int_list(cfg, "num_demos", min=1)
    _int_list(cfg, "seeds", min=0)
    _int_list(cfg, "test_plan_steps", min=1)
    _int(cfg, "episodes", min=1)
    _train_values(cfg, "train")


def validate_latent_map_config(cfg: DictConfig) -> None:
    """Checks the composed ``upn_trl.experiments.latent_map`` config
    (``configs/experiments/latent_map.yaml``); the checkpoints' existence and integrity are checked
    when they are read.

    Raises:
        ConfigError: naming the first unknown key, missing key, wrong type or impossible value.
    """
    _known_keys(cfg, None, ("name", "out_dir", "checkpoints", "num_poses", "seed", "layout_index", "huber_delta",
                            "num_threads"))
    _string(cfg, "name")
    _string(cfg, "out_dir")
    _string_list(cfg, "checkpoints", empty=False)
    _int(cfg, "num_poses", min=3)
    _int(cfg, "seed", min=0)
    _int(cfg, "layout_index", min=0)
    _number(cfg, "huber_delta", gt=0)
    _int(cfg, "num_threads", min=1)


def validate_report_config(cfg: DictConfig) -> None:
    """Checks the composed ``upn_trl.report`` config (``configs/report.yaml``).

    Raises:
        ConfigError: naming the first unknown key, missing key, wrong type or impossible value.
    """
    _known_keys(cfg, None, ("out_dir", "sections"))
    _string(cfg, "out_dir")
    sections = _mapping(cfg, "sections")
    if not sections:
        raise ConfigError("sections: empty (the report needs at least one section)")
    for name in sections:
        _target(cfg, f"sections.{name}")
        _string(cfg, f"sections.{name}.results")
