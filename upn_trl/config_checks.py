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
from upn_trl.modules.planner import PLAN_IMPLS

__all__ = ["ConfigError", "validate_train_config", "validate_evaluate_config", "validate_collect_config"]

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
    _choice(cfg, f"{prefix}.impl", sorted(PLAN_IMPLS), required=False)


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

    _known_keys(cfg, "env", ("task", "image_size", "renderer", "max_episode_steps"))
    _task(cfg, "env.task")
    _int(cfg, "env.image_size", min=min_image_size())
    _choice(cfg, "env.renderer", BACKENDS)
    _int(cfg, "env.max_episode_steps", min=1)

    _known_keys(cfg, "data", ("num_demos", "num_val_demos", "seed", "dir"))
    _int(cfg, "data.num_demos", min=1)
    _int(cfg, "data.num_val_demos", min=1)  # validation needs held-out demos
    _int(cfg, "data.seed", min=0)
    _string(cfg, "data.dir")

    _known_keys(cfg, "trainer", ("batch_size", "lr", "max_grad_norm", "total_updates", "val_every",
                                 "val_batches", "curriculum_updates", "poisson_rate", "final_goal_fraction",
                                 "log_every", "max_skipped_updates", "num_threads"))
    _int(cfg, "trainer.num_threads", min=1)
    _int(cfg, "trainer.batch_size", min=1)
    _number(cfg, "trainer.lr", gt=0)
    _number(cfg, "trainer.max_grad_norm", gt=0, nullable=True)
    _int(cfg, "trainer.total_updates", min=1)
    _int(cfg, "trainer.val_every", min=1)
    _int(cfg, "trainer.val_batches", min=1)
    _int(cfg, "trainer.curriculum_updates", min=0)
    _number(cfg, "trainer.poisson_rate", ge=0)
    _number(cfg, "trainer.final_goal_fraction", ge=0, le=1)
    _int(cfg, "trainer.log_every", min=1)
    _int(cfg, "trainer.max_skipped_updates", min=1)

    _known_keys(cfg, "eval", ("episodes", "seed", "max_episode_steps", "plan_steps", "gif_episodes"))
    _int(cfg, "eval.episodes", min=1)
    _int(cfg, "eval.seed", min=0, required=False)
    _int(cfg, "eval.max_episode_steps", min=1)
    _int(cfg, "eval.plan_steps", min=0)
    _int(cfg, "eval.gif_episodes", min=0)

    _planner(cfg)
    _model(cfg)
    for section in ("model", "planner", "loss", "logger"):
        _target(cfg, section)


def validate_evaluate_config(cfg: DictConfig) -> None:
    """Checks the composed ``upn_trl.evaluate`` config (``configs/evaluate.yaml``).

    The checkpoint's existence and integrity are checked when it is loaded.

    Raises:
        ConfigError: naming the first unknown key, missing key, wrong type or impossible value.
    """
    _known_keys(cfg, None, ("checkpoint", "plan_steps", "method", "sampling", "impl", "episodes", "split",
                            "seed", "max_episode_steps", "baselines", "gif_episodes", "out_dir"))
    _string(cfg, "checkpoint")
    _int(cfg, "plan_steps", min=0, nullable=True)
    _choice(cfg, "method", ("gdp", "cem", "mppi"))
    _known_keys(cfg, "sampling", ("num_candidates", "top_k"))
    _int(cfg, "sampling.num_candidates", min=1)
    _int(cfg, "sampling.top_k", min=1)
    if _get(cfg, "sampling.top_k") > _get(cfg, "sampling.num_candidates"):
        raise ConfigError(f"sampling.top_k={_get(cfg, 'sampling.top_k')}: must be <= sampling.num_candidates "
                          f"({_get(cfg, 'sampling.num_candidates')})")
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
