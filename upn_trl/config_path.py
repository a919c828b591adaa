"""Where the Hydra configs live, for every ``python -m upn_trl.<verb>`` entry point.

The configs are moving from the repository's top-level ``configs/`` folder into the package
(``upn_trl/configs/``), so that a non-editable install ships them. Until the move is done the
package's folder is preferred and the top-level one is the fallback.
"""
from __future__ import annotations

from pathlib import Path

import upn_trl

_PACKAGED = Path(upn_trl.__file__).resolve().parent / "configs"
_TOP_LEVEL = Path(upn_trl.__file__).resolve().parent.parent / "configs"

CONFIG_DIR: Path = _PACKAGED if _PACKAGED.is_dir() else _TOP_LEVEL
"""Absolute path of the Hydra config folder (it may not exist)."""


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
