"""Builds the components named by a Hydra config, filling what the task determines.

A research fork swaps a component by pointing its config's ``_target_`` elsewhere; the sizes that
follow from the task (image size, joint-state and action dimensions) are filled here, in one place.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from hydra.utils import instantiate
from omegaconf import DictConfig, OmegaConf

from upn_trl.envs import get_task
from upn_trl.modules import GDPPlannerModule, min_image_size


def task_dims(task: str, image_size: int) -> dict[str, int]:
    """The model sizes a task fixes: ``image_size``, ``joint_state_dim`` and ``action_dim``.

    Raises:
        ValueError: for an unknown task or an image too small for the encoder.
    """
    spec = get_task(task)
    if image_size < min_image_size():
        raise ValueError(f"env.image_size={image_size} is too small for the encoder (needs at least {min_image_size()})")
    return {"image_size": int(image_size), "joint_state_dim": spec.joint_state_dim, "action_dim": spec.action_dim}


def _as_config(cfg: Mapping[str, Any] | DictConfig) -> DictConfig:
    return cfg if isinstance(cfg, DictConfig) else OmegaConf.create(dict(cfg))


def build_planner(model_cfg, planner_cfg, *, task: str, image_size: int, **planner_overrides) -> GDPPlannerModule:
    """Instantiates the UPN (``model_cfg``) and the planner around it (``planner_cfg``).

    Args:
        model_cfg: config with ``_target_`` (default ``upn_trl.modules.UPN``) and its sizes.
        planner_cfg: config with ``_target_`` (default ``upn_trl.modules.GDPPlannerModule``).
        task: task name, which fixes the joint-state and action sizes.
        image_size: side of the images.
        planner_overrides: replace planner arguments (e.g. ``optim_steps`` at test time).
    """
    upn = instantiate(_as_config(model_cfg), **task_dims(task, image_size))
    return instantiate(_as_config(planner_cfg), upn=upn, **planner_overrides)
