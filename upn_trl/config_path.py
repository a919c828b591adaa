"""Where the Hydra configs live, for every ``python -m upn_trl.<verb>`` entry point.

The configs ship inside the package, in ``upn_trl/configs/``: a package (``upn_trl.configs``),
which Hydra's ``pkg://`` search path finds in a non-editable install as well as in a source
checkout or an editable one (``setup.cfg``'s ``package_data`` lists the yaml files). The
repository's top-level ``configs`` is a symlink to that folder, so the README's paths
(``configs/upn_point.yaml``) and the yaml files a research fork adds there are the ones the
entry points read.

The run folders: a config's ``hydra.run.dir`` is ``${upn.run_dir:${out_dir}}``, which refuses an
empty ``out_dir`` before Hydra creates the folder (``''`` would put the ``.hydra/`` record and the
job log into the working directory).
"""
from __future__ import annotations

from pathlib import Path

from omegaconf import OmegaConf

import upn_trl.configs
from upn_trl.config_checks.schemas import register_schemas

CONFIG_MODULE = "upn_trl.configs"
"""The configs' package, for ``hydra.initialize_config_module``."""

CONFIG_SEARCH_PATH = f"pkg://{CONFIG_MODULE}"
"""The configs as a Hydra ``config_path`` (what every entry point's ``hydra.main`` is given)."""

CONFIG_DIR: Path = Path(upn_trl.configs.__file__).resolve().parent
"""Absolute path of the same folder, for listing or reading its files (``configs/model/*.yaml``)."""


def config_dir() -> str:
    """:data:`CONFIG_DIR` as the absolute string ``hydra.initialize_config_dir`` wants.

    Examples:
        >>> from hydra import compose, initialize_config_dir
        >>> from upn_trl.config_path import config_dir
        >>> with initialize_config_dir(config_dir=config_dir(), version_base="1.3"):
        ...     cfg = compose("collect_point_fovg")
        >>> cfg.task
        'point_fovg'
    """
    return str(CONFIG_DIR)


def run_dir(out_dir: object) -> str:
    """The ``upn.run_dir`` resolver: ``out_dir`` as Hydra's run folder, refusing an empty one.

    Examples:
        >>> run_dir("outputs/run")
        'outputs/run'
    """
    if out_dir is None or not str(out_dir).strip():
        raise ValueError(f"out_dir={out_dir!r}: expected a non-empty string (the run's folder; an empty one would be "
                         f"the working directory)")
    return str(out_dir)


OmegaConf.register_new_resolver("upn.run_dir", run_dir, replace=True)
register_schemas()  # the typed configs the primary configs' defaults lists name first
