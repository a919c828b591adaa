"""Training checkpoints on ``torchrl.checkpoint`` (atomic directory writes, versioned manifest).

A checkpoint holds the UPN weights, the optimiser, the global RNG states, the trainer's progress
and the resolved config that built the model, so :func:`load_planner` can rebuild the planner
without the original config and can refuse a checkpoint from another task or model.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import torch
from omegaconf import OmegaConf
from torchrl.checkpoint import Checkpoint, GlobalRNGState

from upn_trl.builders import build_planner
from upn_trl.modules import GDPPlannerModule


class CheckpointMismatchError(ValueError):
    """A checkpoint was made for another task or model config than the one asked for."""


def save_checkpoint(
    path: str | Path,
    planner: GDPPlannerModule,
    config: dict[str, Any],
    *,
    optimizer: torch.optim.Optimizer | None = None,
    progress: dict[str, Any] | None = None,
) -> Path:
    """Writes a checkpoint directory atomically (the previous one at ``path`` stays until the new
    one is complete). ``config`` must hold ``task``, ``image_size``, ``model`` and ``planner``."""
    components: dict[str, Any] = {"model": planner.upn, "config": config, "progress": progress or {}}
    if optimizer is not None:
        components["optimizer"] = optimizer
        components["rng"] = GlobalRNGState()
    return Checkpoint(**components).save(Path(path), metadata={"task": config["task"]})


def _require(path: str | Path) -> Path:
    path = Path(path)
    if not (path / "manifest.json").is_file():
        raise FileNotFoundError(f"checkpoint not found: {path} (expected a checkpoint directory with manifest.json)")
    return path


def load_config(path: str | Path) -> dict[str, Any]:
    """The config a checkpoint was trained with."""
    result = Checkpoint(config={}).load(_require(path), components=["config"])
    return result.values["config"]


def load_progress(path: str | Path, planner: GDPPlannerModule, optimizer: torch.optim.Optimizer) -> dict[str, Any]:
    """Restores weights, optimiser and RNG states in place (for resuming) and returns the progress."""
    result = Checkpoint(model=planner.upn, optimizer=optimizer, rng=GlobalRNGState(), progress={}).load(_require(path))
    return result.values["progress"]


def load_planner(path: str | Path, *, task: str | None = None, **planner_overrides) -> tuple[GDPPlannerModule, dict]:
    """Rebuilds the planner a checkpoint was trained with and loads its weights.

    Args:
        path: checkpoint directory.
        task: if given, the task the caller will run the planner on; a checkpoint trained on another
            task (other action or joint-state sizes, other images) raises
            :class:`CheckpointMismatchError`.
        planner_overrides: replace planner arguments (``optim_steps=160``, ``impl="fast"`` ...).

    Returns:
        ``(planner, config)``.
    """
    config = load_config(path)
    if task is not None and task != config["task"]:
        raise CheckpointMismatchError(
            f"checkpoint {path} was trained on task {config['task']!r}, not {task!r}"
        )
    planner = build_planner(
        OmegaConf.create(config["model"]),
        OmegaConf.create(config["planner"]),
        task=config["task"],
        image_size=config["image_size"],
        **planner_overrides,
    )
    result = Checkpoint(model=planner.upn).load(Path(path), components=["model"], strict="error")
    if result.incompatible:
        raise CheckpointMismatchError(f"checkpoint {path} does not match its model config: {result.incompatible}")
    planner.eval()
    return planner, config
