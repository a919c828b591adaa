"""The value checks every entry point's validator is built from: typed getters with ranges, known
keys, targets, tasks, lists; :class:`ConfigError`, the one-line error they raise."""
from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from typing import Any

from hydra.utils import get_object
from omegaconf import DictConfig, ListConfig, MissingMandatoryValue, OmegaConf

from upn_trl.envs import IMITATION_TASK_NAMES, TASK_NAMES


_ABSENT = object()

FLOAT32_MAX = 3.4028234663852886e38
"""The largest float32: a weight or rate past it is infinite in the tensors it multiplies."""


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
    if not math.isfinite(value):
        raise ConfigError(f"{key}={value}: must be a finite number")
    if abs(value) > FLOAT32_MAX:
        raise ConfigError(f"{key}={value}: overflows float32 (|value| <= {FLOAT32_MAX:.4g}), the tensors' precision")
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


def _task(cfg, key, names: Sequence[str] = IMITATION_TASK_NAMES) -> None:
    value = _get(cfg, key)
    if value not in names:
        raise ConfigError(f"{key}={value!r}: unknown task; known tasks: {', '.join(names)}")


def _step_sizes(cfg, key) -> None:
    value = _get(cfg, key, required=False)
    if value is _ABSENT:
        return
    if not isinstance(value, list) or not value or not all(_is_number(v) and 0 < v <= FLOAT32_MAX for v in value):
        raise ConfigError(f"{key}={value!r}: expected a non-empty list of positive finite numbers")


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
