"""Test-session settings (headless MuJoCo rendering, no network for wandb) and the fixtures shared
across test folders: one tiny point-robot dataset and the tiny training sizes."""

import os

# Set before anything imports mujoco's renderer or wandb.
os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault("WANDB_MODE", "offline")

from pathlib import Path  # noqa: E402

import pytest  # noqa: E402
import torch  # noqa: E402

from upn_trl.data import ensure_dataset  # noqa: E402

# Two cores: keep tests from oversubscribing them (worker processes set one thread each). On a
# machine shared with other jobs, OMP_NUM_THREADS=1 keeps the tests at one thread (two threads spin
# and slow down many times over when another process holds a core).
torch.set_num_threads(int(os.environ.get("OMP_NUM_THREADS") or min(2, os.cpu_count() or 1)))

#: Training sizes that run in about a second: 48 px, batch 8, 2 updates, plan horizon 5 with 2 steps.
TINY_TRAIN = [
    "env.image_size=48",
    "data.num_demos=24",
    "data.num_val_demos=8",
    "trainer.batch_size=8",
    "trainer.total_updates=2",
    "trainer.val_every=2",
    "trainer.val_batches=1",
    "trainer.log_every=1",
    "trainer.curriculum_updates=1",
    "planner.planning_horizon=5",
    "planner.optim_steps=2",
    "eval.episodes=2",
    "eval.max_episode_steps=4",
    "eval.gif_episodes=0",
]


@pytest.fixture(scope="session")
def tiny_data(tmp_path_factory) -> Path:
    """The point_fovg dataset the tiny overrides ask for (24 train + 8 val demos), collected once."""
    path = tmp_path_factory.mktemp("tiny_data") / "point_fovg-n24-s0"
    ensure_dataset("point_fovg", 24, 8, 0, str(path))
    return path


@pytest.fixture(scope="session")
def tiny_train_overrides() -> list[str]:
    """:data:`TINY_TRAIN`, for test folders that cannot import this file."""
    return list(TINY_TRAIN)
