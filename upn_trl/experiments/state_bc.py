"""Behaviour cloning from the exact joint state: how imitable a task's expert demonstrations are
before any image is involved.

    python -m upn_trl.experiments.state_bc                                  # reacher3_fovg, (cos, sin) angles
    python -m upn_trl.experiments.state_bc angles=raw relative=false        # the same policy on raw angles, no g - q

A reactive MLP maps (the robot's joint state, the goal's pose[, the goal's pose relative to the
robot's]) to the expert's action, trained on the task's demonstrations (their states, never
images), then runs closed loop in the simulator on held-out test tasks of several test seeds.
It is a diagnostic for the image-based methods: if this policy, which sees the exact state, cannot
imitate the expert within a CPU budget, neither RIL nor UPN will from pixels; if it can, their
bottleneck is perception or the model. Writes ``<out_dir>/results.json`` and prints it.
"""
from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import torch
from omegaconf import DictConfig, OmegaConf
from torch import nn
from tqdm.auto import tqdm

from upn_trl.cli import entry_point
from upn_trl.config_checks import ConfigError
from upn_trl.data import ensure_dataset
from upn_trl.envs import get_task, sample_layouts
from upn_trl.envs.simulator import TaskSimulator, joint_state
from upn_trl.envs.tasks import SUCCESS_DISTANCE, TaskSpec
from upn_trl.io import write_json
from upn_trl.runtime import configure_cpu

ANGLES = ("sincos", "raw")


def state_features(spec: TaskSpec, qpos: np.ndarray, qvel: np.ndarray, goal_qpos: np.ndarray, *,
                   angles: str = "sincos", relative: bool = True, velocities: bool = True) -> np.ndarray:
    """The policy's input ``[..., F]``: the robot's joint state (its pose only without
    ``velocities``), the goal's pose and (``relative``) the goal's pose relative to the robot's.

    ``angles="sincos"`` encodes poses as :func:`~upn_trl.envs.simulator.joint_state` does (the
    reacher's hinges as ``(cos q, sin q)``, the relative pose as ``(cos, sin)(g - q)``); ``"raw"``
    uses the simulator's coordinates as they are (``q``, ``g``, ``g - q``). The point robot's
    coordinates are the same either way.
    """
    still = np.zeros_like(qvel)
    goal = np.broadcast_to(goal_qpos, qpos.shape)
    if angles == "raw":
        parts = [qpos] + ([qvel] if velocities else []) + [goal] + ([goal - qpos] if relative else [])
    else:
        robot = joint_state(spec, qpos, qvel)
        parts = [robot if velocities else robot[..., :spec.pose_dim], joint_state(spec, goal, still)[..., :spec.pose_dim]]
        if relative:
            parts.append(joint_state(spec, goal - qpos, still)[..., :spec.pose_dim])
    return np.concatenate(parts, -1).astype(np.float32)


def demo_pairs(spec: TaskSpec, demos, *, hold_steps: int, **options) -> tuple[torch.Tensor, torch.Tensor]:
    """(features, expert actions) of every demo step, plus ``hold_steps`` steps after each demo's
    end (the settled final state, the expert's zero action), towards the demo's (relabelled) goal.
    ``options``: :func:`state_features`' keyword arguments."""
    lengths = demos["length"].numpy()
    qpos, qvel, action = demos["qpos"].numpy(), demos["qvel"].numpy(), demos["action"].numpy()
    goals = demos["layouts"]["goal_qpos"].numpy()
    features, targets = [], []
    for i, length in enumerate(lengths):
        steps = min(int(length) + hold_steps, action.shape[1])
        features.append(state_features(spec, qpos[i, :steps], qvel[i, :steps], goals[i], **options))
        targets.append(action[i, :steps])
    return torch.from_numpy(np.concatenate(features)), torch.from_numpy(np.concatenate(targets))


def mlp(in_features: int, out_features: int, hidden: int, layers: int) -> nn.Sequential:
    blocks: list[nn.Module] = []
    width = in_features
    for _ in range(layers):
        blocks += [nn.Linear(width, hidden), nn.ReLU()]
        width = hidden
    return nn.Sequential(*blocks, nn.Linear(width, out_features))


def closed_loop(policy: nn.Module, spec: TaskSpec, layouts, *, steps: int, **options) -> dict[str, float]:
    """Runs ``policy`` (reading :func:`state_features` with the keyword arguments ``options``) on the
    simulator from the layouts' initial states; success within
    :data:`~upn_trl.envs.tasks.SUCCESS_DISTANCE` of the goal at the end."""
    sim = TaskSimulator(spec, layouts)
    goals = layouts["goal_qpos"].numpy().astype(np.float64)
    with torch.no_grad():
        for _ in range(steps):
            inputs = state_features(spec, sim.qpos, sim.qvel, goals, **options)
            sim.step(policy(torch.from_numpy(inputs)).numpy())
    distance = np.linalg.norm(sim.position - layouts["goal_position"].numpy(), axis=-1)
    return {"success_rate": float((distance < SUCCESS_DISTANCE).mean()), "final_distance": float(distance.mean())}


def check_config(cfg: DictConfig) -> None:
    if cfg.angles not in ANGLES:
        raise ConfigError(f"angles must be one of {', '.join(ANGLES)}, got {cfg.angles!r}")
    for key in ("updates", "batch_size", "hidden", "layers", "episodes", "data.num_demos"):
        value = OmegaConf.select(cfg, key)
        if not isinstance(value, int) or isinstance(value, bool) or value < 1:
            raise ConfigError(f"{key} must be a positive integer, got {value!r}")
    if not cfg.test_seeds:
        raise ConfigError("test_seeds must list at least one test seed")


def run(cfg: DictConfig) -> dict[str, Any]:
    """Trains the state policy and evaluates it on every test seed; returns (and writes) the results."""
    check_config(cfg)
    spec = get_task(cfg.task)
    torch.manual_seed(cfg.seed)
    dataset = ensure_dataset(cfg.task, cfg.data.num_demos, cfg.data.num_val_demos, cfg.data.seed, cfg.data.dir)
    options = {"angles": cfg.angles, "relative": bool(cfg.relative), "velocities": bool(cfg.velocities)}
    features, targets = demo_pairs(spec, dataset.split("train").demos, hold_steps=cfg.hold_steps, **options)
    policy = mlp(features.shape[1], spec.action_dim, cfg.hidden, cfg.layers)
    optimizer = torch.optim.Adam(policy.parameters(), lr=cfg.lr)
    generator = torch.Generator().manual_seed(cfg.seed)
    losses = []
    for update in tqdm(range(cfg.updates), desc="state bc", mininterval=2.0):
        if update == int(cfg.updates * cfg.lr_drop_at):  # a step decay: the last 30% at lr * lr_drop
            for group in optimizer.param_groups:
                group["lr"] = cfg.lr * cfg.lr_drop
        index = torch.randint(0, len(features), (cfg.batch_size,), generator=generator)
        loss = (policy(features[index]) - targets[index]).square().mean()
        optimizer.zero_grad(set_to_none=True)
        loss.backward()
        optimizer.step()
        if update % 100 == 0 or update + 1 == cfg.updates:
            losses.append([update, float(loss.detach())])
    policy.eval()
    per_seed = {}
    for test_seed in cfg.test_seeds:
        layouts = sample_layouts(spec, "test", cfg.episodes, int(test_seed))
        per_seed[str(test_seed)] = closed_loop(policy, spec, layouts, steps=cfg.max_episode_steps, **options)
    rates = [r["success_rate"] for r in per_seed.values()]
    results = {"task": cfg.task, **options, "pairs": len(features),
               "updates": cfg.updates, "batch_size": cfg.batch_size, "episodes": cfg.episodes,
               "success_rate": {"mean": float(np.mean(rates)), "min": min(rates), "max": max(rates)},
               "test_seeds": per_seed, "train_loss": losses,
               "config": OmegaConf.to_container(cfg, resolve=True)}
    write_json(results, Path(cfg.out_dir) / "results.json")
    return results


@entry_point("experiments/state_bc")
def main(cfg: DictConfig) -> None:
    configure_cpu(cfg.num_threads)
    results = run(cfg)
    print(json.dumps({key: results[key] for key in ("task", "angles", "relative", "velocities", "success_rate", "test_seeds")}))


if __name__ == "__main__":
    main()
