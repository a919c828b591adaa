"""Smoke test of ``python -m upn_trl.collect``."""
import subprocess
import sys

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
