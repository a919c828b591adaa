"""The Hydra configs ship inside the package, and every entry point's primary config composes from
there (what a non-editable ``pip install .`` gives the entry points)."""
from __future__ import annotations

import configparser
import importlib
import pkgutil
from pathlib import Path

import pytest
from hydra import compose, initialize_config_module

import upn_trl
from upn_trl.config_path import CONFIG_DIR, CONFIG_MODULE

REPO = Path(__file__).resolve().parents[1]


def _entry_points() -> dict[str, str]:
    """``{module: primary config name}`` for every module whose ``main`` is an ``upn_trl.cli.entry_point``."""
    found = {}
    for info in pkgutil.walk_packages(upn_trl.__path__, "upn_trl."):
        module = importlib.import_module(info.name)
        config_name = getattr(getattr(module, "main", None), "config_name", None)
        if config_name is not None:
            found[info.name] = config_name
    return found


ENTRY_POINTS = _entry_points()


def test_the_entry_points_are_found():
    assert {"upn_trl.train", "upn_trl.evaluate", "upn_trl.collect", "upn_trl.train_rl", "upn_trl.report",
            "upn_trl.experiments.rl_table", "upn_trl.envs.experts", "upn_trl.envs.show"} <= set(ENTRY_POINTS)


@pytest.mark.parametrize("module", sorted(ENTRY_POINTS))
def test_primary_config_composes_from_the_package(module):
    with initialize_config_module(config_module=CONFIG_MODULE, version_base="1.3"):
        cfg = compose(ENTRY_POINTS[module])
    assert len(cfg) > 0


def test_package_data_ships_every_config():
    """setup.cfg's globs (relative to the package folder, as setuptools reads them) cover every
    yaml file, and nothing outside the configs' package is needed."""
    setup = configparser.ConfigParser()
    setup.read(REPO / "setup.cfg")
    patterns = [p.strip() for p in setup["options.package_data"][CONFIG_MODULE].split(",")]
    shipped = {path for pattern in patterns for path in CONFIG_DIR.glob(pattern)}
    assert shipped == set(CONFIG_DIR.rglob("*.yaml"))
    assert (CONFIG_DIR / "__init__.py").is_file()  # found by packages = find:


def test_top_level_configs_is_the_package_folder():
    """The README's ``configs/...`` paths and a fork's added yaml files are the package's."""
    top = REPO / "configs"
    assert top.is_symlink() and top.resolve() == CONFIG_DIR
