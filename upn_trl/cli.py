"""How the ``python -m upn_trl.<verb>`` entry points end: one line on stderr and an exit status.

Hydra reports a bad override with a multi-line message and exit status 1, and an exception inside
the job as a trimmed traceback, also status 1, so a script driving the CLIs cannot tell a typo
from a crash. :func:`entry_point` replaces ``@hydra.main`` so that

* an input error (an unknown or malformed override, a config value :mod:`upn_trl.config_checks`
  refuses, a missing / corrupt / mismatched checkpoint or dataset, an output folder that already
  exists or that another run is writing) prints ``error: <one line>`` and exits with status :data:`EXIT_INPUT_ERROR` (2);
* an output folder that cannot be written (a read-only file system, no permission) or is full
  (``ENOSPC``, a quota or a file-size limit) is bad input too: one line naming the file or folder,
  status 2;
* a run that stopped on purpose (:class:`RunStoppedError`, e.g. training that kept producing
  non-finite updates, or a checkpoint that would hold non-finite weights) prints
  ``error: <one line>`` and exits with :data:`EXIT_RUN_STOPPED` (3);
* Ctrl-C (SIGINT): the training loops save ``latest`` at the end of the update under way and raise
  :class:`RunInterruptedError` saying so; that, or a ``KeyboardInterrupt`` anywhere else, prints one
  ``error:`` line and exits with :data:`EXIT_INTERRUPTED` (130, the shell's status for SIGINT);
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

import errno
import functools
import os
import re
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
from upn_trl.experiments.verdicts import UnreadableResultsError
from upn_trl.run_lock import FolderBusyError

EXIT_INPUT_ERROR = 2
"""Exit status for a bad config, override, checkpoint or dataset."""
EXIT_RUN_STOPPED = 3
"""Exit status for a run that stopped itself (:class:`RunStoppedError`)."""


EXIT_INTERRUPTED = 130
"""Exit status for a run interrupted by Ctrl-C (SIGINT): 128 + 2, as a shell reports it."""


class RunStoppedError(RuntimeError):
    """A run stopped on purpose, with a message saying why and what was kept."""


class RunInterruptedError(Exception):
    """A run interrupted by SIGINT after saving its progress; the message says what was saved."""


#: errno of an output that cannot be written, and what the message says about it.
OUTPUT_ERRNOS = {
    errno.EROFS: "read-only file system: cannot write there (choose another out_dir)",
    errno.EACCES: "permission denied: cannot write there (choose another out_dir)",
    errno.EPERM: "operation not permitted: cannot write there (choose another out_dir)",
    errno.ENOSPC: "no space left on device (free some space or choose another out_dir)",
    errno.EDQUOT: "disk quota exceeded (free some space or choose another out_dir)",
    errno.EFBIG: "file too large for this file system or the process's file-size limit (choose another out_dir)",
}


def output_error_line(error: OSError, where: str | None = None) -> str:
    """The one line for an unwritable or full output: the file (or the folder, for a full disk)
    first, then what is wrong. ``where`` (the run's ``out_dir``) names it when the OS gave no file.

    Examples:
        >>> import errno
        >>> output_error_line(OSError(errno.ENOSPC, "No space left on device", "/data/run/x.memmap"))
        '/data/run/x.memmap: no space left on device (free some space or choose another out_dir)'
    """
    detail = OUTPUT_ERRNOS[error.errno]
    if error.filename is not None:
        said = str(error.strerror or "")
        extra = f" ({said})" if said and said != os.strerror(error.errno) else ""
        return f"{error.filename}: {detail}{extra}"
    return f"{where or 'the output folder'}: {detail} (while writing a file under it)"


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
    UnreadableResultsError,  # a report section's results file (report.build_report names the section)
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
            line = re.sub(r"^\w+ raised while resolving interpolation: ", "", line.strip().rstrip("."))
            if line.startswith("full_key: hydra."):  # where in Hydra's own node: the message names the key
                continue
            if line and not line.startswith(_NOISE) and line not in parts:
                parts.append(line)
    return "; ".join(parts) or type(error).__name__


def _exit(line: str, status: int) -> None:
    sys.stdout.flush()
    print(f"error: {line}", file=sys.stderr)
    sys.exit(status)


@contextmanager
def _reported(out_dir: str | None = None) -> Iterator[None]:
    try:
        yield
    except INPUT_ERRORS as error:
        if _SHOW_TRACEBACKS:
            raise
        _exit(one_line(error), EXIT_INPUT_ERROR)
    except (RunStoppedError, NonFiniteCheckpointError) as error:
        if _SHOW_TRACEBACKS:
            raise
        _exit(one_line(error), EXIT_RUN_STOPPED)
    except RunInterruptedError as error:
        _exit(one_line(error), EXIT_INTERRUPTED)
    except KeyboardInterrupt:
        _exit("interrupted (Ctrl-C)", EXIT_INTERRUPTED)
    except Exception as error:
        cause = _output_error(error)
        if _SHOW_TRACEBACKS or cause is None:
            raise
        _exit(output_error_line(cause, out_dir), EXIT_INPUT_ERROR)


def _output_error(error: BaseException | None) -> OSError | None:
    """The unwritable- or full-output ``OSError`` that ``error`` is or was raised from (Hydra wraps
    the one its log file handler meets in a ``ValueError``), or None."""
    seen = set()
    while error is not None and id(error) not in seen:
        seen.add(id(error))
        if isinstance(error, OSError) and error.errno in OUTPUT_ERRNOS:
            return error
        error = error.__cause__ or error.__context__
    return None


def _out_dir(cfg: DictConfig) -> str | None:
    try:
        value = cfg.get("out_dir")
    except OmegaConfBaseException:
        return None
    return str(value) if value else None


def entry_point(config_name: str) -> Callable[[Callable[[DictConfig], Any]], Callable[..., Any]]:
    """``@hydra.main`` on the package's configs (:mod:`upn_trl.config_path`) with ``config_name`` as the default config,
    reporting input errors and stopped runs on one line (see the module docstring)."""

    def decorate(task: Callable[[DictConfig], Any]) -> Callable[..., Any]:
        @functools.wraps(task)
        def job(cfg: DictConfig) -> Any:
            with _reported(_out_dir(cfg)):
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

