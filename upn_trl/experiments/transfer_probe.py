"""Does a point robot's encoder read the ant? The premise of the paper's point robot -> ant transfer
(Sec. 5.3), measured before any PPO: a reward ``exp(-sigma Huber(f(o_t), f(o_g)))`` can guide the ant
only if ``f`` places an image of the ant where it places the point robot at the same position.

    python -m upn_trl.experiments.transfer_probe checkpoints=[outputs/upn_point_limbs-s0/checkpoints/best]

For each point checkpoint and each robot (its own point task, then each ant task in ``ant_tasks``),
``num_tasks`` test tasks of ``seed``: the robot is moved along the straight line from the task's
start to its goal, stopping at each of ``fractions``; at each stop the current image ``o_t`` is
encoded and compared with the task's goal image ``o_g`` (the point robot at the goal, for the ant as
for the point robot). The ant stands in Gymnasium's start pose (``qpos0``, no noise) with its torso
at the stop. Per stop: the latent distance ``Huber_δ(f(o_t), f(o_g))`` summed over features (the
planner's and the reward's metric) and, for a model with a pose read-out (``model.pose_decoder``),
how far the read-out position lies from the true one. Over all stops: the Spearman rank correlation
of the latent distance with the true distance to the goal. The line may cross an obstacle: this
measures what the encoder reads from an image, not where the robot can go.

The claim is counted as supported for an ant task when the latent distance ranks the ant's stops
at least 0.9 times as well as the point robot's own (``ρ_ant >= 0.9 ρ_point``). Results:
``cells/*.json``, ``results.json`` and ``transfer_probe.png``.
"""
from __future__ import annotations

import functools
from pathlib import Path
from typing import Any

import numpy as np
import torch
from omegaconf import DictConfig
from scipy.stats import spearmanr

from upn_trl.checkpoint import CheckpointMismatchError, load_config, load_encoder
from upn_trl.cli import entry_point
from upn_trl.config_checks import ConfigError, validate_transfer_probe_config
from upn_trl.envs import get_task, render_scenes, sample_layouts
from upn_trl.envs.ant_mjcf import gymnasium_ant_model
from upn_trl.envs.ant_render import render_ant_scenes
from upn_trl.envs.ant_tasks import ARENA_SCALE, get_ant_task
from upn_trl.experiments.grid import Cell, print_outcome, run_experiment
from upn_trl.experiments.latent_map import checkpoint_digest
from upn_trl.experiments.verdicts import Claim, Section, load_results, md_table, not_run, verdict_of
from upn_trl.modules.planners.gdp import planning_loss
from upn_trl.plots import save_figure

TRANSFER_CLAIM = "A point robot's encoder reads the ant's position (the premise of point robot -> ant transfer)"
#: an ant task's rank correlation must reach this share of the point robot's own to count as read
RELATIVE_RHO = 0.9


def _stops(layouts, fractions: np.ndarray, scale: float) -> tuple[np.ndarray, np.ndarray]:
    """Torso / robot positions ``[T, F, 2]`` (the robot's metres) along each task's start -> goal line,
    and their distances to the goal ``[T, F]``."""
    start = layouts["init_qpos"].numpy()[:, :2].astype(np.float64) * scale
    goal = layouts["goal_qpos"].numpy()[:, :2].astype(np.float64) * scale
    positions = start[:, None] + fractions[None, :, None] * (goal - start)[:, None]
    return positions, np.linalg.norm(goal[:, None] - positions, axis=-1)


def _images(robot: str, layouts, positions: np.ndarray, image_size: int, own_task: str) -> torch.Tensor:
    """``o_t`` for every stop, ``[T * F, 3, H, W]`` (tasks outer, stops inner)."""
    num_tasks, num_stops = positions.shape[:2]
    repeated = layouts[np.repeat(np.arange(num_tasks), num_stops)].apply(lambda t: t.contiguous())
    flat = positions.reshape(-1, 2)
    if robot == own_task:
        return render_scenes(own_task, repeated, flat.astype(np.float32), image_size=image_size)
    qpos = np.tile(gymnasium_ant_model().qpos0, (len(flat), 1))
    qpos[:, :2] = flat
    return render_ant_scenes(robot, repeated, qpos, image_size)


@torch.no_grad()
def probe(checkpoint: str | Path, robot: str, *, num_tasks: int, seed: int, fractions: list[float],
          huber_delta: float) -> dict[str, Any]:
    """The cell's computation (see the module docstring): one checkpoint on one robot."""
    config = load_config(checkpoint)
    own_task, image_size = config["task"], int(config["image_size"])
    encoder = load_encoder(checkpoint)
    try:
        readout = load_encoder(checkpoint, readout="pose")
    except CheckpointMismatchError:  # no pose head: the latent alone
        readout = None
    if robot == own_task:
        layouts, scale = sample_layouts(own_task, "test", num_tasks, seed), 1.0
        goal_images = render_scenes(own_task, layouts, layouts["goal_qpos"], image_size=image_size)
    else:
        spec = get_ant_task(robot)
        layouts, scale = sample_layouts(spec.layout_spec, "test", num_tasks, seed), ARENA_SCALE
        goal_images = render_scenes(spec.point_spec, layouts, layouts["goal_qpos"], image_size=image_size)
    stops = np.asarray(fractions, np.float64)
    positions, distance = _stops(layouts, stops, scale)
    images = _images(robot, layouts, positions, image_size, own_task)
    goal_latent = encoder(goal_images).repeat_interleave(len(stops), 0)
    latent = planning_loss(encoder(images), goal_latent, huber_delta).numpy().reshape(distance.shape)
    result = {
        "robot": robot, "task": own_task, "checkpoint": str(checkpoint), "metres_per_point_metre": scale,
        "fractions": stops.tolist(), "goal_distance": distance.tolist(), "latent_distance": latent.astype(np.float64).tolist(),
        "latent_mean": latent.mean(0).tolist(), "latent_std": latent.std(0).tolist(),
        "spearman_latent_vs_distance": float(spearmanr(latent.ravel(), distance.ravel()).statistic),
    }
    if readout is not None:
        read = readout(images).numpy().astype(np.float64).reshape(*distance.shape, -1)[..., :2] * scale
        error = np.linalg.norm(read - positions, axis=-1)
        result["readout_error_median"] = np.median(error, 0).tolist()  # the robot's metres, per stop
    return result


def build_cells(cfg: DictConfig) -> list[Cell]:
    """One cell per (checkpoint, robot): its own point task first, then each ant task."""
    cells = []
    for checkpoint in cfg.checkpoints:
        task = load_config(checkpoint)["task"]
        if get_task(task).robot != "point":
            raise ConfigError(f"checkpoints: {checkpoint} is a {task} checkpoint; the ant is read by point robot encoders")
        digest = checkpoint_digest(checkpoint)
        for robot in [task, *cfg.ant_tasks]:
            key = {"robot": robot, "task": task, "checkpoint_digest": digest, "num_tasks": int(cfg.num_tasks),
                   "seed": int(cfg.seed), "fractions": [float(f) for f in cfg.fractions],
                   "huber_delta": float(cfg.huber_delta)}
            run = functools.partial(probe, checkpoint, robot, num_tasks=int(cfg.num_tasks), seed=int(cfg.seed),
                                    fractions=[float(f) for f in cfg.fractions], huber_delta=float(cfg.huber_delta))
            cells.append(Cell(f"{task}-{digest}/{robot}", key, run, group=digest))
    return cells


def _rows(records) -> dict[str, dict[str, Any]]:
    """Per checkpoint digest (in order): its own task's result and its ant tasks' results."""
    by_checkpoint: dict[str, dict[str, Any]] = {}
    for record in records:
        result, digest = record["result"], record["cell"]["checkpoint_digest"]
        entry = by_checkpoint.setdefault(digest, {"task": result["task"], "checkpoint": result["checkpoint"], "ants": []})
        if result["robot"] == result["task"]:
            entry["own"] = result
        else:
            entry["ants"].append(result)
    return by_checkpoint


def summarize(records) -> dict[str, Any]:
    """Per checkpoint and robot: the rank correlation, the latent distance at the start and at the
    goal, and the read-out's error at the goal (where the model has one)."""
    summary = {}
    for digest, entry in _rows(records).items():
        robots = {}
        for result in [entry["own"], *entry["ants"]]:
            robots[result["robot"]] = {
                "spearman_latent_vs_distance": result["spearman_latent_vs_distance"],
                "latent_at_start": result["latent_mean"][0], "latent_at_goal": result["latent_mean"][-1],
                "readout_error_at_goal": (result.get("readout_error_median") or [None])[-1],
            }
        summary[digest] = {"task": entry["task"], "checkpoint": entry["checkpoint"], "robots": robots}
    return {"checkpoints": summary}


def plot(results: dict[str, Any], path: str | Path) -> Path:
    """Latent distance to the goal against the share of the way travelled, one panel per checkpoint."""
    import matplotlib.pyplot as plt

    entries = list(_rows(results["cells"]).values())
    fig, axes = plt.subplots(1, len(entries), figsize=(5 * len(entries), 3.6), squeeze=False)
    for ax, entry in zip(axes[0], entries):
        for result in [entry["own"], *entry["ants"]]:
            mean, std = np.asarray(result["latent_mean"]), np.asarray(result["latent_std"])
            ax.plot(result["fractions"], mean, marker="o",
                    label=f"{result['robot']} (ρ={result['spearman_latent_vs_distance']:.2f})")
            ax.fill_between(result["fractions"], mean - std, mean + std, alpha=0.2)
        ax.set_xlabel("share of the way from start to goal")
        ax.set_ylabel("latent distance to the goal image")
        ax.set_title(Path(entry["checkpoint"]).parent.parent.name, fontsize=9)
        ax.legend(fontsize=8)
    fig.tight_layout()
    return save_figure(fig, path)


def run(cfg: DictConfig) -> dict[str, Any]:
    """Runs (or resumes) the probe of ``cfg`` and writes its results; returns them."""
    validate_transfer_probe_config(cfg)
    return run_experiment(cfg, "transfer_probe", build_cells(cfg), summarize,
                          lambda results, out_dir: {"transfer_probe": plot(results, out_dir / "transfer_probe.png")})


def report_section(results: str, figures_dir: Path) -> Section:
    """How well each point encoder reads the ant, beside how well it reads its own robot."""
    title = "Transfer across robots: does a point robot's encoder read the ant?"
    loaded = load_results(results)
    if loaded is None:
        return not_run(title, "python -m upn_trl.experiments.transfer_probe", results, [TRANSFER_CLAIM])
    figure = plot(loaded, Path(figures_dir) / "transfer_probe.png")
    parts = ["Each robot is moved along the straight line from a test task's start to its goal; at each stop the "
             "point encoder's latent distance to the goal image (the point robot at the goal) is measured. ρ: "
             "Spearman rank correlation of that distance with the true distance to the goal, over all stops. "
             f"An ant task counts as read when its ρ reaches {RELATIVE_RHO} times the point robot's own. "
             "Read-out error: how far the model's pose read-out places the robot from where it is, at the goal "
             "(the robot's metres; the ant's arena is 15 times the point robot's).",
             "", f"![transfer probe]({figure.name})", ""]
    rows, hits, total, notes = [], 0, 0, []
    for entry in _rows(loaded["cells"]).values():
        own_rho = entry["own"]["spearman_latent_vs_distance"]
        for result in [entry["own"], *entry["ants"]]:
            rho, error = result["spearman_latent_vs_distance"], result.get("readout_error_median")
            rows.append([Path(entry["checkpoint"]).parent.parent.name, result["robot"], f"{rho:.2f}",
                         f"{result['latent_mean'][0]:.2f}", f"{result['latent_mean'][-1]:.2f}",
                         "—" if error is None else f"{error[-1]:.2f} m"])
            if result is not entry["own"]:
                total += 1
                hits += rho >= RELATIVE_RHO * own_rho
                notes.append(f"{result['robot']}: ρ = {rho:.2f} vs {own_rho:.2f} on {entry['task']}")
    parts.append(md_table(["encoder", "robot", "ρ(latent, distance)", "latent at start", "latent at goal",
                           "read-out error at goal"], rows))
    claim = Claim(TRANSFER_CLAIM, verdict_of(hits, total), "; ".join(notes) or "no ant tasks")
    return Section(title, "\n".join(parts), [claim], loaded["summary"])


@entry_point("experiments/transfer_probe")
def main(cfg: DictConfig) -> None:
    print_outcome(cfg, run(cfg))


if __name__ == "__main__":
    main()
