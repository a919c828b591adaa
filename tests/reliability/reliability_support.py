"""Helpers of the fault-injection suite (imported by its test modules; fixtures are in conftest.py)."""
from __future__ import annotations

import os
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from cli_support import call_main  # noqa: F401  (the suite's modules import it from here)
from hydra import compose, initialize_config_dir

from upn_trl.config_path import config_dir

# The tiny sizes of tests/test_train.py, with validation (and so checkpoints) every 2 updates.
TINY = [
    "env.image_size=48",
    "data.num_demos=24",
    "data.num_val_demos=8",
    "trainer.batch_size=8",
    "trainer.num_threads=1",  # tiny ops; and two CLI runs go side by side on two cores
    "trainer.total_updates=6",
    "trainer.val_every=2",
    "trainer.val_batches=1",
    "trainer.log_every=1",
    "trainer.curriculum_updates=3",
    "planner.planning_horizon=5",
    "planner.optim_steps=2",
    "eval.episodes=2",
    "eval.max_episode_steps=4",
    "eval.gif_episodes=1",
]


def compose_train(*overrides: str):
    """The composed ``upn_trl.train`` config, as ``python -m upn_trl.train <overrides>`` sees it."""
    with initialize_config_dir(config_dir=config_dir(), version_base="1.3"):
        return compose("upn_point", overrides=list(overrides))


def cli_env(**extra: str) -> dict[str, str]:
    """The environment for a CLI subprocess: ours (headless MuJoCo, offline wandb), Hydra's own
    error reports, ``extra`` on top."""
    env = dict(os.environ, **extra)
    env.pop("HYDRA_FULL_ERROR", None)
    return env


def run_cli(module: str, *args: str, cwd: Path, timeout: float = 300, **env: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", module, *args], cwd=cwd, capture_output=True, text=True,
                          timeout=timeout, env=cli_env(**env))


def run_clis(commands: dict[str, tuple], cwd: Path) -> dict[str, subprocess.CompletedProcess]:
    """Runs ``{name: (module, *args)}`` two at a time (the CI box has two cores); each start is
    mostly imports, so this halves the suite's time."""
    with ThreadPoolExecutor(max_workers=2) as pool:
        futures = {name: pool.submit(run_cli, module, *args, cwd=cwd, OMP_NUM_THREADS="1")
                   for name, (module, *args) in commands.items()}
        return {name: future.result() for name, future in futures.items()}
