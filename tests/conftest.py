"""Test-session settings: headless MuJoCo rendering and no network for wandb."""

import os

# Set before anything imports mujoco's renderer or wandb.
os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault("WANDB_MODE", "offline")

import torch  # noqa: E402

# Two cores: keep tests from oversubscribing them (worker processes set one thread each).
torch.set_num_threads(min(2, os.cpu_count() or 1))
