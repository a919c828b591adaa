"""How the ``python -m upn_trl.<verb>`` entry points end: one line on stderr and an exit status.

Hydra reports a bad override with a multi-line message and exit status 1, and an exception inside
the job as a trimmed traceback, also status 1, so a script driving the CLIs cannot tell a typo
from a crash. :func:`entry_point` replaces ``@hydra.main`` so that

* an input error (an unknown or malformed override, a config value :mod:`upn_trl.config_checks`
  refuses, a missing / corrupt / mismatched checkpoint or dataset, an output folder that already
  exists or that another run is writing) prints ``error: <one line>`` and exits with status :data:`EXIT_INPUT_ERROR` (2);
* a run that stopped on purpose (:class:`RunStoppedError`, e.g. training that kept producing
  non-finite updates) prints ``error: <one line>`` and exits with :data:`EXIT_RUN_STOPPED` (3);
* anything else is a bug and propagates with its full traceback (status 1);
* ``--help`` (which lists the config groups), ``--cfg job`` and Hydra's other flags work as usual.

``HYDRA_FULL_ERROR=1`` in the environment shows the full traceback of input errors too.

Errors are caught in two places: inside the job (Hydra would otherwise print "Error executing job
with overrides ..." first) and around Hydra's own config composition, which fails before the job.

Examples:
    >>> from upn_trl.cli import entry_point
    >>> @entry_point("collect_point_fovg")
    ... def main(cfg):
    ...     print(cfg.task)
    >>> # python -m mymodule num_demos=0    ->  one ``error:`` line, exit status 2
"""
from __future__ import annotations

import functools
import os
import sys
from collections.abc import Callable, Iterator
from typing import Any
from contextlib import contextmanager

import hydra
from hydra.errors import HydraException
from omegaconf import DictConfig
from omegaconf.errors import OmegaConfBaseException

from upn_trl.checkpoint import CheckpointCorruptError, CheckpointMismatchError, NonFiniteCheckpointError
from upn_trl.config_checks import ConfigError
from upn_trl.config_path import CONFIG_SEARCH_PATH
from upn_trl.data import DatasetCorruptError, DatasetFormatError, DatasetMismatchError
from upn_trl.run_lock import FolderBusyError

EXIT_INPUT_ERROR = 2
"""Exit status for a bad config, override, checkpoint or dataset."""
EXIT_RUN_STOPPED = 3
"""Exit status for a run that stopped itself (:class:`RunStoppedError`)."""


class RunStoppedError(RuntimeError):
    """A run stopped on purpose, with a message saying why and what was kept."""


INPUT_ERRORS: tuple[type[BaseException], ...] = (
    ConfigError,
    HydraException,  # override parse / composition / missing config group / instantiation errors
    OmegaConfBaseException,  # unresolvable interpolations, missing mandatory values, struct keys
    FileNotFoundError,  # a missing checkpoint or dataset
    FileExistsError,  # collect refuses to overwrite an existing dataset folder
    CheckpointCorruptError,
    CheckpointMismatchError,
    DatasetCorruptError,
    DatasetFormatError,
    DatasetMismatchError,
    FolderBusyError,  # another run writes the same output folder
)

# Whether the user asked for full tracebacks; read once, before :func:`entry_point` sets the variable.
_SHOW_TRACEBACKS = os.environ.get("HYDRA_FULL_ERROR") == "1"
_NOISE = ("object_type=", "reference_type=", "Set the environment variable HYDRA_FULL_ERROR")


def one_line(error: BaseException) -> str:
    """The message of ``error`` (and of an OmegaConf error that caused it) on one line."""
    messages = [str(error)]
    cause = error.__cause__
    if isinstance(cause, OmegaConfBaseException) and str(cause) not in messages[0]:
        messages.append(str(cause))
    parts = []
    for message in messages:
        for line in message.splitlines():
            line = line.strip().rstrip(".")
            if line and not line.startswith(_NOISE) and line not in parts:
                parts.append(line)
    return "; ".join(parts) or type(error).__name__


@contextmanager
def _reported() -> Iterator[None]:
    try:
        yield
    except INPUT_ERRORS as error:
        if _SHOW_TRACEBACKS:
            raise
        print(f"error: {one_line(error)}", file=sys.stderr)
        sys.exit(EXIT_INPUT_ERROR)
    except (RunStoppedError, NonFiniteCheckpointError) as error:
        if _SHOW_TRACEBACKS:
            raise
        print(f"error: {one_line(error)}", file=sys.stderr)
        sys.exit(EXIT_RUN_STOPPED)


def entry_point(config_name: str) -> Callable[[Callable[[DictConfig], Any]], Callable[..., Any]]:
    """``@hydra.main`` on the package's configs (:mod:`upn_trl.config_path`) with ``config_name`` as the default config,
    reporting input errors and stopped runs on one line (see the module docstring)."""

    def decorate(task: Callable[[DictConfig], Any]) -> Callable[..., Any]:
        @functools.wraps(task)
        def job(cfg: DictConfig) -> Any:
            with _reported():
                return task(cfg)

        hydra_main = hydra.main(config_path=CONFIG_SEARCH_PATH, config_name=config_name, version_base="1.3")(job)

        @functools.wraps(task)
        def main(cfg: DictConfig | None = None) -> Any:
            # Hydra then re-raises a composition error instead of printing its own multi-line
            # report and exiting with status 1.
            os.environ["HYDRA_FULL_ERROR"] = "1"
            with _reported():
                return hydra_main(cfg)

        main.config_name = config_name  # the primary config, for tests and tools that list the entry points
        return main

    return decorate

