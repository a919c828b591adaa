"""The learned latent distance on the arena (the paper's "Latent Space Visualization"): for a fixed
initial pose, the latent distance to about 150 random final poses, colour-mapped at each final
end-effector position, beside the Euclidean distance, the obstacle-aware path length and the
joint-space distance.

    python -m upn_trl.experiments.latent_map checkpoints=[outputs/upn_point-s0/checkpoints/best]

For each checkpoint (any model: the encoder comes from :func:`upn_trl.checkpoint.load_encoder`) one
cell, on its own task (or on ``task``, one of the same robot: e.g. the RL table's ``reacher3_hard_fg``
for a reacher VOVG encoder, the layout its reward is used on): a test layout (``layout_index`` of the test split of ``seed``), its initial
pose, and ``num_poses`` random collision-free final poses that the robot can reach from it. For a
final pose ``q`` the task is the one the planner would meet: the goal marker at ``q``'s end-effector
position, the current image ``o_t`` with the robot at the initial pose, the goal image ``o_g`` with
the robot at ``q``; the latent distance is ``Huber_δ(f(o_t), f(o_g))`` summed over features (the
planner's and the RL reward's metric). The obstacle-aware reference is the length of the expert's
shortest collision-free path (its configuration-space grid), in metres travelled by the
end-effector. The joint-space distance is the norm of the joint angles' differences (each wrapped
to [-pi, pi]; the point robot's: its Euclidean distance), what a latent trained to follow the robot's
pose follows. Spearman rank correlations of the latent distance with each reference say which one
it follows. ``from_pose=goal`` measures from the layout's goal pose instead, with the goal marker
kept at the layout's goal: what a fixed-goal reward compares (``exp(-sigma H(f(o_t), f(o_g)))``
with one ``o_g``). Results: ``cells/*.json``, ``results.json`` and ``latent_map_<task>.png``.
"""
from __future__ import annotations

import functools
import hashlib
from pathlib import Path
from typing import Any

import numpy as np
import torch
from omegaconf import DictConfig
from scipy.stats import spearmanr

from upn_trl.checkpoint import load_config, load_encoder, verify_checkpoint
from upn_trl.cli import entry_point
from upn_trl.config_checks import ConfigError, validate_latent_map_config
from upn_trl.envs import get_task, render_scenes, sample_layouts
from upn_trl.envs import scene
from upn_trl.envs.cspace import arm_cell_angles, arm_collision_free, arm_free_grid, label_components, point_free_grid
from upn_trl.envs.experts import plan_path
from upn_trl.envs.geometry import point_box_distance
from upn_trl.envs.render import world_to_pixel
from upn_trl.envs.simulator import robot_position
from upn_trl.envs.layouts import layout_arrays
from upn_trl.experiments.data_efficiency import TITLES
from upn_trl.experiments.grid import Cell, print_outcome, run_experiment
from upn_trl.plots import save_figure
from upn_trl.modules.planners.gdp import planning_loss
from upn_trl.experiments.verdicts import Claim, Section, load_results, md_table, not_run, verdict_of


def _component_of(spec, layout: dict[str, np.ndarray]):
    """A function ``qpos [N, nq] -> component label [N]`` on the expert's free configuration grid."""
    centers, halves = layout["obstacle_center"].astype(np.float64), layout["obstacle_half_size"].astype(np.float64)
    n = spec.planner_cells
    if spec.robot == "point":
        labels = label_components(point_free_grid(centers, halves, spec.clearance, scene.ARENA_HALF, n), periodic=False)

        def cells(q):
            return np.clip(np.round((q + scene.ARENA_HALF) / (2 * scene.ARENA_HALF) * n - 0.5), 0, n - 1).astype(int)
    else:
        labels = label_components(arm_free_grid(centers, halves, spec.link_lengths, spec.clearance, n), periodic=True)
        step = arm_cell_angles(n)[1] - arm_cell_angles(n)[0]

        def cells(q):
            return np.mod(np.round((np.mod(q + np.pi, 2 * np.pi)) / step), n).astype(int)
    return lambda qpos: labels[tuple(cells(np.asarray(qpos, np.float64)).T)]


def sample_final_poses(spec, layout: dict[str, np.ndarray], num: int, rng: np.random.Generator,
                       start_qpos: np.ndarray) -> np.ndarray:
    """``num`` random final poses ``[num, nq]``: collision-free (the expert's clearance) and in the
    connected component of free space of ``start_qpos``, so that a path to each exists."""
    component = _component_of(spec, layout)
    start = component(start_qpos[None])[0]
    centers, halves = layout["obstacle_center"].astype(np.float64), layout["obstacle_half_size"].astype(np.float64)
    found: list[np.ndarray] = []
    for _ in range(1000):
        if spec.robot == "point":
            limit = scene.ARENA_HALF - spec.clearance
            q = rng.uniform(-limit, limit, (4 * num, 2))
            ok = (point_box_distance(q, centers, halves) > spec.clearance).all(-1)
        else:
            q = rng.uniform(-np.pi, np.pi, (4 * num, spec.num_links))
            ok = arm_collision_free(q, centers, halves, spec.link_lengths, spec.clearance)
        ok &= component(q) == start
        found.extend(q[ok])
        if len(found) >= num:
            return np.stack(found[:num]).astype(np.float32)
    raise RuntimeError(f"{spec.name}: could not sample {num} reachable poses")  # pragma: no cover


def path_length(spec, layout: dict[str, np.ndarray], start_qpos: np.ndarray, goal_qpos: np.ndarray) -> float:
    """Metres the end-effector travels along the expert's shortest collision-free path from
    ``start_qpos`` to ``goal_qpos``."""
    waypoints = plan_path(spec, {**layout, "init_qpos": np.asarray(start_qpos), "goal_qpos": np.asarray(goal_qpos)})
    positions = robot_position(spec, waypoints)
    return float(np.linalg.norm(np.diff(positions, axis=0), axis=-1).sum())


#: whose image the latent distances are measured from: the layout's initial pose or its goal pose
FROM_POSES = ("start", "goal")


def joint_space_distance(spec, qpos: np.ndarray, other: np.ndarray) -> np.ndarray:
    """``||q - q'||`` ``[...]`` between configurations, the arm's angles wrapped (``q`` and ``q + 2 pi``
    are one pose); the point robot's is its Euclidean distance."""
    difference = np.asarray(qpos, np.float64) - np.asarray(other, np.float64)
    if spec.robot != "point":
        difference = np.mod(difference + np.pi, 2 * np.pi) - np.pi
    return np.linalg.norm(difference, axis=-1)


def checkpoint_digest(path: str | Path) -> str:
    """A short hash of a checkpoint's checksum table: which weights a cell was computed with."""
    path = verify_checkpoint(path)
    return hashlib.sha256((path / "checksums.json").read_bytes()).hexdigest()[:12]


@torch.no_grad()
def latent_map(checkpoint: str | Path, *, num_poses: int, seed: int, layout_index: int, huber_delta: float,
               task: str | None = None, from_pose: str = "start", batch_size: int = 64) -> dict[str, Any]:
    """The cell's computation (see the module docstring) on ``task`` (None: the checkpoint's own).
    ``from_pose="start"``: the planner's view, the paper's figure (the robot at the layout's initial
    pose against the goal image of each final pose, the goal marker at that pose's end-effector);
    ``"goal"``: a fixed-goal reward's view (the robot at each final pose against the layout's goal
    image, the marker at the layout's goal). Returns JSON-able arrays and correlations."""
    if from_pose not in FROM_POSES:
        raise ConfigError(f"from_pose={from_pose!r}: one of {', '.join(FROM_POSES)}")
    config = load_config(checkpoint)
    task, image_size = probed_task(config["task"], task), int(config["image_size"])
    spec = get_task(task)
    encoder = load_encoder(checkpoint)
    layouts = sample_layouts(task, split="test", num=layout_index + 1, seed=seed)[layout_index : layout_index + 1]
    layout = layout_arrays(layouts, 0)
    start_qpos = layout["init_qpos"] if from_pose == "start" else layout["goal_qpos"]
    poses = sample_final_poses(spec, layout, num_poses, np.random.default_rng([seed, layout_index]), start_qpos)
    final_positions = robot_position(spec, poses).astype(np.float32)
    start_position = robot_position(spec, start_qpos).astype(np.float32)
    tasks = layouts.expand(num_poses).clone()
    tasks["final_qpos"] = torch.from_numpy(poses)
    if from_pose == "start":  # each final pose is a task's goal
        tasks["goal_qpos"] = tasks["final_qpos"]
        tasks["goal_position"] = torch.from_numpy(final_positions)
    distances = []
    for begin in range(0, num_poses, batch_size):
        chunk = tasks[begin : begin + batch_size]
        current = render_scenes(task, chunk, chunk["init_qpos" if from_pose == "start" else "final_qpos"], image_size=image_size)
        goal = render_scenes(task, chunk, chunk["goal_qpos"], image_size=image_size)
        distances.append(planning_loss(encoder(current), encoder(goal), huber_delta))
    latent = torch.cat(distances).numpy().astype(np.float64)
    euclidean = np.linalg.norm(final_positions - start_position, axis=-1).astype(np.float64)
    path = np.array([path_length(spec, layout, start_qpos, q) for q in poses])
    joint = joint_space_distance(spec, poses, start_qpos)
    return {
        "task": task,
        "checkpoint": str(checkpoint),
        "model": str(config["model"].get("_target_")),
        "from_pose": from_pose,
        "start_qpos": start_qpos.tolist(),
        "start_position": start_position.tolist(),
        "final_qpos": poses.tolist(),
        "final_position": final_positions.tolist(),
        "latent_distance": latent.tolist(),
        "euclidean_distance": euclidean.tolist(),
        "path_length": path.tolist(),
        "joint_distance": joint.tolist(),
        "spearman_latent_vs_path": float(spearmanr(latent, path).statistic),
        "spearman_latent_vs_euclidean": float(spearmanr(latent, euclidean).statistic),
        "spearman_path_vs_euclidean": float(spearmanr(path, euclidean).statistic),
        "spearman_latent_vs_joint": float(spearmanr(latent, joint).statistic),
    }


def probed_task(trained_task: str, task: str | None) -> str:
    """The task a cell probes: ``task``, or the checkpoint's own where None.

    Raises:
        ConfigError: ``task`` is another robot than the checkpoint's (its encoder never saw it)."""
    if task is None:
        return trained_task
    trained, probed = get_task(trained_task), get_task(task)
    if (trained.robot, trained.num_links) != (probed.robot, probed.num_links):
        raise ConfigError(f"task={task}: a {probed.robot} with {probed.num_links} links, and the checkpoint was "
                          f"trained on {trained_task} (a {trained.robot} with {trained.num_links}); give a task of its robot")
    return task


def background(task: str, result: dict[str, Any], layout_seed: int, layout_index: int, image_size: int = 256) -> np.ndarray:
    """The arena of the cell's layout at ``image_size`` pixels, robot at the initial pose, no goal marker."""
    layouts = sample_layouts(task, split="test", num=layout_index + 1, seed=layout_seed)[layout_index : layout_index + 1].clone()
    layouts["goal_position"] = torch.full_like(layouts["goal_position"], 10.0)  # off the image
    image = render_scenes(task, layouts, torch.tensor([result["start_qpos"]], dtype=torch.float32), image_size=image_size)
    return image[0].permute(1, 2, 0).numpy()


def plot(result: dict[str, Any], image: np.ndarray, path: str | Path) -> Path:
    """Panels on the arena image: latent distance, Euclidean distance, obstacle-aware path length and
    (for an arm, whose joint space is not its end-effector's plane) joint-space distance, each colour-mapped at the final end-effector positions (lighter: larger, as in the
    paper's figure), the initial position starred."""
    import matplotlib.pyplot as plt

    size = image.shape[0]
    xy = world_to_pixel(np.asarray(result["final_position"]), size)
    start = world_to_pixel(np.asarray(result["start_position"]), size)
    panels = [("latent distance", result["latent_distance"], None),
              ("Euclidean distance (m)", result["euclidean_distance"], result["spearman_latent_vs_euclidean"]),
              ("shortest-path length (m)", result["path_length"], result["spearman_latent_vs_path"])]
    if "joint_distance" in result and get_task(result["task"]).robot != "point":  # results written before it lack it
        panels.append(("joint-space distance (rad)", result["joint_distance"], result["spearman_latent_vs_joint"]))
    fig, axes = plt.subplots(1, len(panels), figsize=(4 * len(panels), 4.2))
    for ax, (title, values, rho) in zip(axes, panels):
        ax.imshow(image)
        points = ax.scatter(xy[:, 0], xy[:, 1], c=values, cmap="Blues_r", s=28, edgecolors="k", linewidths=0.3)
        ax.scatter([start[0]], [start[1]], marker="*", s=220, c="tab:red", edgecolors="k", linewidths=0.6)
        fig.colorbar(points, ax=ax, fraction=0.046, pad=0.04)
        ax.set_title(title if rho is None else f"{title}\nSpearman with latent: {rho:.2f}", fontsize=10)
        ax.set_axis_off()
    fig.suptitle(f"{TITLES.get(result['task'], result['task'])}: latent distance from the starred pose", fontsize=11)
    return save_figure(fig, path)


def build_cells(cfg: DictConfig) -> list[Cell]:
    """One cell per checkpoint, keyed by its task and a digest of its weights (a retrained
    checkpoint at the same path is a new cell; one checkpoint per task)."""
    cells, tasks = [], {}
    for checkpoint in cfg.checkpoints:
        task = probed_task(load_config(checkpoint)["task"], cfg.get("task"))
        if task in tasks:
            raise ConfigError(f"checkpoints: {tasks[task]} and {checkpoint} are both {task} checkpoints; give one per task")
        tasks[task] = checkpoint
        digest = checkpoint_digest(checkpoint)
        key = {"task": task, "checkpoint_digest": digest, "num_poses": int(cfg.num_poses), "seed": int(cfg.seed),
               "from_pose": str(cfg.from_pose),
               "layout_index": int(cfg.layout_index), "huber_delta": float(cfg.huber_delta)}

        def run(checkpoint=checkpoint, task=task) -> dict[str, Any]:
            return latent_map(checkpoint, num_poses=int(cfg.num_poses), seed=int(cfg.seed), task=task,
                              from_pose=str(cfg.from_pose),
                              layout_index=int(cfg.layout_index), huber_delta=float(cfg.huber_delta))

        cells.append(Cell(f"{task}-{digest}" + ("" if cfg.from_pose == "start" else f"-from-{cfg.from_pose}"), key, run))
    return cells


def summarize(records) -> dict[str, Any]:
    """Per task: the rank correlations of the latent distance with the references."""
    keys = ("checkpoint", "model", "spearman_latent_vs_path", "spearman_latent_vs_euclidean", "spearman_path_vs_euclidean",
            "spearman_latent_vs_joint")
    return {"tasks": {r["result"]["task"]: {k: r["result"].get(k) for k in keys} | {"num_poses": len(r["result"]["latent_distance"])}
                      for r in records}}


def plots(results: dict[str, Any], out_dir: Path, *, seed: int, layout_index: int) -> dict[str, Path]:
    """``latent_map_<task>.png`` for each cell."""
    written = {}
    for record in results["cells"]:
        result = record["result"]
        image = background(result["task"], result, seed, layout_index)
        written[result["task"]] = plot(result, image, out_dir / f"latent_map_{result['task']}.png")
    return written


def run(cfg: DictConfig) -> dict[str, Any]:
    """Runs (or resumes) the experiment of ``cfg`` and writes its results; returns them."""
    validate_latent_map_config(cfg)
    return run_experiment(cfg, "latent_map", build_cells(cfg), summarize,
                          functools.partial(plots, seed=int(cfg.seed), layout_index=int(cfg.layout_index)))



LATENT_MAP_CLAIM = "The learned latent distance is obstacle-aware"


def report_section(results: str, figures_dir: Path) -> Section:
    """The latent distance on the arena (the paper's latent-space visualisation), per robot."""
    title = "Latent distance on the arena"
    loaded = load_results(results)
    if loaded is None:
        return not_run(title, "python -m upn_trl.experiments.latent_map checkpoints=[...]", results, [LATENT_MAP_CLAIM])
    summary = loaded["summary"]
    parts = ["Latent distance from the starred initial pose to random final poses, colour-mapped at each final "
             "end-effector position (lighter: larger), beside the Euclidean distance and the length of the "
             "shortest collision-free path. An obstacle-aware latent distance ranks the poses like the path length "
             "(a positive Spearman rank correlation) more than like the Euclidean distance; the claim is counted "
             "as supported for a robot when ρ(latent, path) > max(ρ(latent, Euclidean), 0). The joint-space "
             "distance (an arm's wrapped joint angles) is what a latent that follows the robot's pose follows."]
    rows, hits, notes = [], 0, []
    for record in loaded["cells"]:
        result = record["result"]
        task = result["task"]
        image = background(task, result, int(record["cell"]["seed"]), int(record["cell"]["layout_index"]))
        figure = plot(result, image, Path(figures_dir) / f"latent_map_{task}.png")
        parts += ["", f"![latent map {task}]({figure.name})"]
        path_rho, euclid_rho = result["spearman_latent_vs_path"], result["spearman_latent_vs_euclidean"]
        joint_rho = result.get("spearman_latent_vs_joint")
        rows.append([TITLES.get(task, task), str(len(result["latent_distance"])), f"{path_rho:.2f}",
                     f"{euclid_rho:.2f}", "—" if joint_rho is None else f"{joint_rho:.2f}",
                     f"{result['spearman_path_vs_euclidean']:.2f}"])
        hits += path_rho > max(euclid_rho, 0.0)
        notes.append(f"{task}: ρ(latent, path) = {path_rho:.2f} vs ρ(latent, Euclidean) = {euclid_rho:.2f}")
    parts += ["", md_table(["robot", "poses", "ρ(latent, path length)", "ρ(latent, Euclidean)", "ρ(latent, joint space)",
                            "ρ(path, Euclidean)"], rows)]
    claim = Claim(LATENT_MAP_CLAIM, verdict_of(hits, len(rows)), "; ".join(notes) or "no checkpoints")
    return Section(title, "\n".join(parts), [claim], summary)


@entry_point("experiments/latent_map")
def main(cfg: DictConfig) -> None:
    print_outcome(cfg, run(cfg))


if __name__ == "__main__":
    main()
