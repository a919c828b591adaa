"""Smoke test of ``python -m upn_trl.collect`` and of the config-folder lookup it relies on."""
import subprocess
import sys

import pytest

import upn_trl.config_path as config_path
from upn_trl.data import DemoDataset


def test_collect_cli_writes_a_loadable_dataset(tmp_path):
    out_dir = tmp_path / "cli_ds"
    result = subprocess.run(
        [sys.executable, "-m", "upn_trl.collect", "--config-name", "collect_point_fovg",
         "num_demos=4", "num_val_demos=2", "seed=1", "chunk_size=3", f"out_dir={out_dir}"],
        cwd=tmp_path, capture_output=True, text=True, timeout=120,
    )
    assert result.returncode == 0, result.stderr[-2000:]
    assert str(out_dir) in result.stdout and "train=4 val=2" in result.stdout
    ds = DemoDataset.load(out_dir)
    assert ds.task == "point_fovg" and ds.manifest["seed"] == 1 and ds.manifest["chunk_size"] == 3


def test_config_dir_points_at_the_repository_configs():
    assert (config_path.CONFIG_DIR / "collect_point_fovg.yaml").is_file()
    assert config_path.config_dir() == str(config_path.CONFIG_DIR)


def test_config_dir_missing_is_a_clear_error(tmp_path, monkeypatch):
    monkeypatch.setattr(config_path, "CONFIG_DIR", tmp_path / "no_configs")
    with pytest.raises(FileNotFoundError, match="editable install"):
        config_path.config_dir()
