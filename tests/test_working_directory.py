"""Every entry point leaves the working directory as it found it, except for what it is asked to
write there: Hydra's job log and config record go into the run's folder, or nowhere for a command
that has no run folder."""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent / "reliability"))
from rl_support import TINY_RL  # noqa: E402


def _run_in(cwd: Path, module: str, *args: str) -> set[str]:
    """Runs ``python -m module args`` in the fresh folder ``cwd``; returns what it left there."""
    cwd.mkdir()
    result = subprocess.run([sys.executable, "-m", module, *args], cwd=cwd, capture_output=True, text=True,
                            timeout=600, env={**os.environ, "OMP_NUM_THREADS": "1"})
    assert result.returncode == 0, result.stderr[-3000:]
    return {p.name for p in cwd.iterdir()}


@pytest.fixture(scope="module")
def train_run(tiny_data, tiny_train_overrides, tmp_path_factory):
    """A tiny ``upn_trl.train`` run from its own working directory: ``(cwd, entries left, run folder)``."""
    cwd = tmp_path_factory.mktemp("cwd") / "train"
    left = _run_in(cwd, "upn_trl.train", *tiny_train_overrides, "out_dir=run", f"data.dir={tiny_data}")
    return cwd, left, cwd / "run"


def test_train_writes_only_its_run_folder(train_run):
    cwd, left, run = train_run
    assert left == {"run"}
    assert (run / "train.log").is_file() and (run / ".hydra").is_dir()


def test_evaluate_writes_only_its_out_dir(train_run, tmp_path):
    _, _, run = train_run
    left = _run_in(tmp_path / "cwd", "upn_trl.evaluate", f"checkpoint={run / 'checkpoints' / 'best'}", "episodes=2",
                   "max_episode_steps=3", "baselines=false", "gif_episodes=0", f"out_dir={tmp_path / 'eval'}")
    assert left == set()
    assert sorted(p.name for p in (tmp_path / "eval").iterdir()) == ["test-gdp-steps2.json"]


@pytest.mark.parametrize("module, args, asked", [
    ("upn_trl.collect", ("num_demos=3", "num_val_demos=1", "out_dir=demos"), {"demos"}),
    ("upn_trl.report", ("out_dir=report",), {"report"}),
    ("upn_trl.train_rl", (*TINY_RL, "ppo.total_frames=40", "out_dir=rl"), {"rl"}),
])
def test_other_entry_points_write_only_what_they_are_asked_to(module, args, asked, tmp_path):
    assert _run_in(tmp_path / "cwd", module, *args) == asked
