"""Schema fields that carry their own range check, and the walk that applies them.

A schema (:mod:`upn_trl.config_checks.schemas`) is a dataclass registered with Hydra's ConfigStore:
Hydra merges the YAML into it, so an unknown key or a value of the wrong type fails while the
config is composed. What a type cannot say (``batch_size >= 1``, a finite learning rate, a known
task name) each field says in its metadata, with one of the constructors below; :func:`check_schema`
runs those checks, field by field, over a composed config.

A field without a default (``MISSING``) must be set by the YAML: the YAML holds the values and
their comments, the schema the types and the ranges, and the code reads ``cfg.<key>`` without a
fallback of its own.

Examples:
    >>> from dataclasses import dataclass
    >>> from omegaconf import OmegaConf
    >>> @dataclass
    ... class Demo:
    ...     batch_size: int = integer(min=1)
    >>> try:
    ...     check_schema(OmegaConf.merge(OmegaConf.structured(Demo), {"batch_size": 0}), Demo)
    ... except ConfigError as error:
    ...     print(error)
    batch_size=0: must be >= 1
"""
from __future__ import annotations

import dataclasses
import functools
import typing
from collections.abc import Callable, Sequence
from typing import Any

from omegaconf import MISSING, DictConfig

from upn_trl.envs import ENV_NAMES
from upn_trl.config_checks.values import (
    ConfigError,  # noqa: F401  (re-exported for the doctest above)
    _bool,
    _choice,
    _int,
    _known_keys,
    _number,
    _string,
    _task,
)

Check = Callable[[DictConfig, str], None]


def _field(check: Check, default: Any) -> Any:
    return dataclasses.field(default=default, metadata={"check": check})


def integer(*, min: int | None = None, nullable: bool = False, default: Any = MISSING) -> Any:
    """An integer ``>= min`` (or null, when ``nullable``)."""
    return _field(functools.partial(_int, min=min, nullable=nullable), default)


def number(*, gt: float | None = None, ge: float | None = None, le: float | None = None, nullable: bool = False,
           default: Any = MISSING) -> Any:
    """A finite number that float32 holds, in the given bounds (or null, when ``nullable``)."""
    return _field(functools.partial(_number, gt=gt, ge=ge, le=le, nullable=nullable), default)


def choice(options: Sequence[Any], *, default: Any = MISSING) -> Any:
    """One of ``options``."""
    return _field(functools.partial(_choice, choices=tuple(options)), default)


def text(*, nullable: bool = False, default: Any = MISSING) -> Any:
    """A non-empty string (or null, when ``nullable``)."""
    return _field(functools.partial(_string, nullable=nullable), default)


def flag(*, default: Any = MISSING) -> Any:
    """True or false."""
    return _field(_bool, default)


def task_name(*, default: Any = MISSING) -> Any:
    """A task with demonstrations (:data:`upn_trl.envs.IMITATION_TASK_NAMES`: the planar tasks and
    the poking task)."""
    return _field(_task, default)


def env_name(*, default: Any = MISSING) -> Any:
    """A task :func:`upn_trl.envs.make_env` builds an env for (:data:`upn_trl.envs.ENV_NAMES`): a
    planar task or an ant task, for the entry points that need an env and nothing planar."""
    return _field(functools.partial(_task, names=ENV_NAMES), default)


def section() -> Any:
    """A mapping the validators check, not this walk: a section built from its ``_target_`` (model,
    loss, logger, ...), which takes whatever arguments the target takes so that a research fork can
    swap it, or a mapping whose keys are tasks or methods."""
    return dataclasses.field(default_factory=dict, metadata={"checked_by": "validator"})


def section_list() -> Any:
    """A list the validators check (its items' range or names), typed by its annotation."""
    return dataclasses.field(default=MISSING, metadata={"checked_by": "validator"})


def check_schema(cfg: DictConfig, schema: type, prefix: str = "") -> None:
    """Runs every field's check of ``schema`` (a dataclass) on ``cfg``, nested schemas included, in
    field order, after refusing keys the schema has not (Hydra's ``+key=value`` may add them).

    Raises:
        ConfigError: from the first check that fails, naming the key.
    """
    hints = typing.get_type_hints(schema)
    _known_keys(cfg, prefix.rstrip(".") or None, [field.name for field in dataclasses.fields(schema)])
    for field in dataclasses.fields(schema):
        key = f"{prefix}{field.name}"
        kind = hints[field.name]
        if dataclasses.is_dataclass(kind):
            check_schema(cfg, kind, f"{key}.")
        elif "check" in field.metadata:
            field.metadata["check"](cfg, key)
