"""Where the Hydra configs live, for every ``python -m upn_trl.<verb>`` entry point.

The configs are the repository's top-level ``configs/`` folder (the design card's layout), found
next to the ``upn_trl`` package. That works from a source checkout and from an editable install
(``pip install -e .``); a non-editable install copies only the package into site-packages, so the
folder is missing and :func:`config_dir` says so instead of letting Hydra fail later with a
"primary config not found" message.
"""
from __future__ import annotations

from pathlib import Path

import upn_trl

CONFIG_DIR: Path = Path(upn_trl.__file__).resolve().parent.parent / "configs"
"""Absolute path of the repository's top-level ``configs/`` folder (it may not exist)."""


def config_dir() -> str:
    """Return :data:`CONFIG_DIR` as the absolute string Hydra's ``config_path`` wants.

    Raises:
        FileNotFoundError: if the folder is missing, which happens for a non-editable install.

    Examples:
        >>> import hydra
        >>> from upn_trl.config_path import config_dir
        >>> @hydra.main(config_path=config_dir(), config_name="collect_point_fovg", version_base="1.3")
        ... def main(cfg): ...
    """
    if not CONFIG_DIR.is_dir():
        raise FileNotFoundError(
            f"Hydra config folder {CONFIG_DIR} not found: upn_trl's entry points read the "
            f"repository's top-level configs/ folder, which only a source checkout or an editable "
            f"install (pip install -e .) provides"
        )
    return str(CONFIG_DIR)
