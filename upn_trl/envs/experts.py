"""Privileged experts and the greedy baseline: demonstrations from the true simulator state.

The expert (cf. Srinivas et al. 2018, Appendix "Demo collection", which used per-layout HER
policies) plans a shortest path on a configuration-space grid around the obstacles grown by a
clearance (:mod:`upn_trl.envs.cspace`), then tracks it with a velocity-feed-forward controller
with lookahead along the path, producing forces / torques in [-1, 1]. A demo ends once the
robot has stayed settled at the goal for ``settle_steps`` steps. Where the expert fails, the
goal is relabelled to where the robot ended ("hindsight rendering" in the paper).

The greedy controller drives the point straight at the goal, or the reacher's end-effector
along the straight line (damped least squares on the Jacobian); it is what the obstacles are
there to defeat.

Run ``python -m upn_trl.envs.experts task=point_fovg num=200 seed=0`` for success rates as JSON.
"""
from __future__ import annotations

import json
import time

import numpy as np
import torch
from tensordict import TensorDict

from upn_trl.envs.cspace import (
    arm_cell_angles, arm_free_grid, periodic_edge_midpoints_free, point_cell_centers, point_free_grid, shortest_path,
)
from upn_trl.envs import scene
from upn_trl.envs.geometry import arm_jacobian
from upn_trl.envs.simulator import TaskSimulator, robot_position
from upn_trl.envs.layouts import layout_arrays, sample_layouts
from upn_trl.envs.tasks import SUCCESS_DISTANCE, TaskSpec, get_task

#: a demo counts as settled while within this distance of the goal and nearly at rest
SETTLE_DISTANCE = 0.6 * SUCCESS_DISTANCE
SETTLE_SPEED = 0.05  # m/s (point) or rad/s (reacher joints, max norm)

# Tracking gains: point (m, m/s) and reacher (rad, rad/s).
_GAINS = {
    "point": dict(lookahead=0.12, max_speed=0.9, approach_gain=4.0, velocity_gain=8.0),
    "reacher": dict(lookahead=0.35, max_speed=1.8, approach_gain=4.0, velocity_gain=0.2),
}


def _wrap(angle: np.ndarray) -> np.ndarray:
    return np.mod(angle + np.pi, 2 * np.pi) - np.pi


_FIXED_GRIDS: dict[str, tuple[np.ndarray, np.ndarray | None]] = {}


def _free_grid(spec: TaskSpec, layout: dict) -> tuple[np.ndarray, np.ndarray | None]:
    """The expert's free cells, and with ``spec.planner_edge_checks`` whether each lattice edge's
    midpoint is free (:func:`~upn_trl.envs.cspace.periodic_edge_midpoints_free`; else None)."""
    if not spec.varying_obstacles and spec.name in _FIXED_GRIDS:
        return _FIXED_GRIDS[spec.name]
    centers, halves = layout["obstacle_center"].astype(np.float64), layout["obstacle_half_size"].astype(np.float64)
    edge_free = None
    if spec.robot == "point":
        free = point_free_grid(centers, halves, spec.clearance, scene.ARENA_HALF, spec.planner_cells)
    else:
        free = arm_free_grid(centers, halves, spec.link_lengths, spec.clearance, spec.planner_cells)
        if spec.planner_edge_checks:
            fine = arm_free_grid(centers, halves, spec.link_lengths, spec.clearance, 2 * spec.planner_cells)
            edge_free = periodic_edge_midpoints_free(fine, spec.planner_cells, _arm_max_nonzero(spec))
    if not spec.varying_obstacles:
        _FIXED_GRIDS[spec.name] = free, edge_free
    return free, edge_free


def _arm_max_nonzero(spec: TaskSpec) -> int:
    """Joints that one lattice step of the arm's path may move at once (fewer for longer arms, whose
    lattices would otherwise grow as 3^N)."""
    return 3 if spec.num_links <= 3 else 2


def plan_path(spec: TaskSpec, layout: dict) -> np.ndarray:
    """Waypoints ``[P, nq]`` from ``init_qpos`` to ``goal_qpos`` around the obstacles.

    Point: positions in metres. Reacher: joint angles, unwrapped so that consecutive waypoints
    differ by less than pi and the first is ``init_qpos`` itself. Where the grid finds no path
    the straight segment is returned (the expert will then fail and be relabelled).
    """
    init = layout["init_qpos"].astype(np.float64)
    goal = layout["goal_qpos"].astype(np.float64)
    free, edge_free = _free_grid(spec, layout)
    n = spec.planner_cells
    if spec.robot == "point":
        axis = point_cell_centers(scene.ARENA_HALF, n)
        to_cell = lambda q: np.clip(np.round((q + scene.ARENA_HALF) / (2 * scene.ARENA_HALF) * n - 0.5), 0, n - 1).astype(int)
        cells = shortest_path(free, to_cell(init), to_cell(goal), periodic=False)
        if cells is None:
            return np.stack([init, goal])
        return np.concatenate([init[None], axis[cells[1:-1]], goal[None]])
    angles = arm_cell_angles(n)
    to_cell = lambda q: np.mod(np.round((_wrap(q) + np.pi) / (2 * np.pi) * n), n).astype(int)
    cells = shortest_path(free, to_cell(init), to_cell(goal), periodic=True, max_nonzero=_arm_max_nonzero(spec),
                          edge_free=edge_free)
    if cells is None:
        return np.stack([init, init + _wrap(goal - init)])
    waypoints = [init]
    for q in list(angles[cells[1:-1]]) + [goal]:
        waypoints.append(waypoints[-1] + _wrap(q - waypoints[-1]))
    return np.stack(waypoints)


def split_long_segments(path: np.ndarray, lookahead: float) -> np.ndarray:
    """``path`` ``[P, D]`` with each segment longer than ``2 * lookahead`` cut into equal pieces no
    longer than ``lookahead``; shorter segments, and so paths that have none, are left as they are.

    :class:`_PathTracker` advances to the waypoint nearest the robot and aims ``lookahead`` beyond
    it. On a segment longer than twice that, the aim point lies nearer the segment's start than
    its end, so the robot settles on it and never advances: the 5-link reacher's 36-degree lattice
    steps (0.89 rad across two joints) stopped every demo there (0% of 100 test tasks; 86% split).
    The 3-link's and the point robot's paths have no such segment (the longest 0.40 rad and
    0.021 m in 9,000 tasks each, against 0.7 and 0.24).
    """
    pieces = [path[:1]]
    for start, end in zip(path[:-1], path[1:]):
        length = np.linalg.norm(end - start)
        count = int(np.ceil(length / lookahead)) if length > 2 * lookahead else 1
        pieces.append(start + np.arange(1, count + 1)[:, None] / count * (end - start))
    return np.concatenate(pieces)


class _PathTracker:
    """Vectorised lookahead tracking of padded waypoint paths ``[B, P, D]``."""

    def __init__(self, paths: list[np.ndarray], lookahead: float, split_long: bool = False):
        if split_long:
            paths = [split_long_segments(p, lookahead) for p in paths]
        length = max(len(p) for p in paths)
        self.paths = np.stack([np.concatenate([p, np.repeat(p[-1:], length - len(p), 0)]) for p in paths])
        seg = np.linalg.norm(np.diff(self.paths, axis=1), axis=-1)
        self.arc = np.concatenate([np.zeros((len(paths), 1)), np.cumsum(seg, 1)], 1)  # [B, P]
        self.progress = np.zeros(len(paths), dtype=int)
        self.lookahead = lookahead

    def targets(self, q: np.ndarray, window: int = 12) -> tuple[np.ndarray, np.ndarray]:
        """Lookahead target ``[B, D]`` and remaining path length ``[B]`` from configurations ``q``."""
        b, p = self.arc.shape
        idx = np.clip(self.progress[:, None] + np.arange(window)[None], 0, p - 1)
        candidates = np.take_along_axis(self.paths, idx[..., None], 1)
        nearest = idx[np.arange(b), np.linalg.norm(candidates - q[:, None], axis=-1).argmin(1)]
        self.progress = np.maximum(self.progress, nearest)
        s = np.take_along_axis(self.arc, self.progress[:, None], 1)[:, 0] + self.lookahead
        end = self.arc[:, -1]
        # interpolate the point at arc length s along each path
        j = np.clip((self.arc < s[:, None]).sum(1), 1, p - 1)
        s0 = np.take_along_axis(self.arc, (j - 1)[:, None], 1)[:, 0]
        s1 = np.take_along_axis(self.arc, j[:, None], 1)[:, 0]
        w = np.clip((s - s0) / np.maximum(s1 - s0, 1e-9), 0, 1)[:, None]
        p0 = self.paths[np.arange(b), j - 1]
        p1 = self.paths[np.arange(b), j]
        target = np.where((s >= end)[:, None], self.paths[:, -1], p0 + w * (p1 - p0))
        here = self.paths[np.arange(b), self.progress]
        remaining = end - np.take_along_axis(self.arc, self.progress[:, None], 1)[:, 0] + np.linalg.norm(q - here, axis=-1)
        return target, remaining


def _velocity_action(spec: TaskSpec, v_des: np.ndarray, qvel: np.ndarray, velocity_gain: float) -> np.ndarray:
    """Force / torque (in action units) for a desired velocity: damping feed-forward plus feedback."""
    return np.clip((spec.damping * v_des + velocity_gain * (v_des - qvel)) / spec.gear, -1.0, 1.0)


def _limit(direction: np.ndarray, speed: np.ndarray, point: bool) -> np.ndarray:
    norm = np.linalg.norm(direction, axis=-1, keepdims=True) if point else np.abs(direction).max(-1, keepdims=True)
    return direction / np.maximum(norm, 1e-9) * speed[:, None]


def _rollout(spec: TaskSpec, layouts: TensorDict, controller, max_steps: int, settle_steps: int) -> TensorDict:
    n = layouts.shape[0]
    sim = TaskSimulator(spec, layouts)
    goal_position = layouts["goal_position"].numpy().astype(np.float64)
    qpos = np.zeros((n, max_steps + 1, spec.nq))
    qvel = np.zeros((n, max_steps + 1, spec.nv))
    action = np.zeros((n, max_steps, spec.action_dim))
    qpos[:, 0], qvel[:, 0] = sim.qpos, sim.qvel
    length = np.full(n, max_steps)
    active = np.ones(n, dtype=bool)
    settled = np.zeros(n, dtype=int)
    for t in range(max_steps):
        a = controller(qpos[:, t], qvel[:, t])
        a[~active] = 0.0
        sim.step(a)
        action[:, t] = a
        qpos[:, t + 1], qvel[:, t + 1] = sim.qpos, sim.qvel
        # finished demos repeat their last state
        qpos[~active, t + 1], qvel[~active, t + 1] = qpos[~active, t], qvel[~active, t]
        distance = np.linalg.norm(robot_position(spec, qpos[:, t + 1]) - goal_position, axis=-1)
        speed = np.linalg.norm(qvel[:, t + 1], axis=-1) if spec.robot == "point" else np.abs(qvel[:, t + 1]).max(-1)
        settled = np.where((distance < SETTLE_DISTANCE) & (speed < SETTLE_SPEED), settled + 1, 0)
        done = active & (settled >= settle_steps)
        length[done] = t + 1
        active &= ~done
        if not active.any():
            qpos[:, t + 2 :], qvel[:, t + 2 :] = qpos[:, t + 1 : t + 2], qvel[:, t + 1 : t + 2]
            break
    final_qpos = qpos[np.arange(n), length]
    final_distance = np.linalg.norm(robot_position(spec, final_qpos) - goal_position, axis=-1)
    success = final_distance < SUCCESS_DISTANCE
    relabelled = layouts.clone()
    relabelled["goal_qpos"][~torch.from_numpy(success)] = torch.from_numpy(final_qpos[~success]).float()
    relabelled["goal_position"][~torch.from_numpy(success)] = torch.from_numpy(
        robot_position(spec, final_qpos[~success])).float()
    return TensorDict(
        {
            "qpos": torch.from_numpy(qpos).float(),
            "qvel": torch.from_numpy(qvel).float(),
            "action": torch.from_numpy(action).float(),
            "length": torch.from_numpy(length).long(),
            "success": torch.from_numpy(success),
            "final_distance": torch.from_numpy(final_distance).float(),
            "layouts": relabelled,
        },
        batch_size=[n],
    )


def expert_rollout(task, layouts: TensorDict, seed: int = 0, max_steps: int | None = None, settle_steps: int = 5) -> TensorDict:
    """Roll the privileged expert out on every task of ``layouts``.

    Args:
        task: task name or spec.
        layouts: TensorDict ``[N]`` from :func:`~upn_trl.envs.layouts.sample_layouts`.
        seed: unused by the (deterministic) expert; kept so that all rollouts share a signature.
        max_steps: episode limit L (default ``spec.max_episode_steps``).
        settle_steps: a demo ends after the robot stayed settled at the goal this many steps.

    Returns:
        TensorDict ``[N]``: ``qpos`` ``[N, L+1, nq]``, ``qvel`` ``[N, L+1, nv]``, ``action``
        ``[N, L, A]``, ``length`` (valid transitions; the padding repeats the last state with
        action 0), ``success`` (before relabelling), ``final_distance`` (metres) and
        ``layouts`` (goals relabelled to the final state where the expert failed).

    Examples:
        >>> layouts = sample_layouts("point_fovg", "test", 4, seed=0)
        >>> expert_rollout("point_fovg", layouts)["action"].shape
        torch.Size([4, 50, 2])
    """
    spec = get_task(task)
    max_steps = max_steps or spec.max_episode_steps
    gains = _GAINS[spec.robot]
    arrays = layout_arrays(layouts)
    paths = [plan_path(spec, {k: v[i] for k, v in arrays.items()}) for i in range(layouts.shape[0])]
    tracker = _PathTracker(paths, gains["lookahead"], split_long=spec.planner_edge_checks)
    goal_qpos = np.stack([p[-1] for p in paths])
    point = spec.robot == "point"

    def controller(q, qd):
        target, remaining = tracker.targets(q)
        speed = np.minimum(gains["max_speed"], gains["approach_gain"] * remaining)
        v_des = _limit(target - q, speed, point)
        near = remaining < gains["lookahead"]
        v_des[near] = gains["approach_gain"] * (goal_qpos - q)[near]
        return _velocity_action(spec, v_des, qd, gains["velocity_gain"])

    return _rollout(spec, layouts, controller, max_steps, settle_steps)


def greedy_rollout(task, layouts: TensorDict, seed: int = 0, max_steps: int | None = None, settle_steps: int = 5) -> TensorDict:
    """Straight-to-goal baseline with :func:`expert_rollout`'s arguments and output.

    Point: a desired velocity along the straight line to the goal. Reacher: the end-effector's
    straight-line velocity mapped to joint velocities by damped least squares,
    ``J^T (J J^T + lambda^2 I)^-1 v``.
    """
    spec = get_task(task)
    max_steps = max_steps or spec.max_episode_steps
    gains = _GAINS[spec.robot]
    goal_position = layouts["goal_position"].numpy().astype(np.float64)

    def controller(q, qd):
        if spec.robot == "point":
            error = goal_position - q
            speed = np.minimum(gains["max_speed"], gains["approach_gain"] * np.linalg.norm(error, axis=-1))
            return _velocity_action(spec, _limit(error, speed, True), qd, gains["velocity_gain"])
        error = goal_position - robot_position(spec, q)
        speed = np.minimum(0.35, 3.0 * np.linalg.norm(error, axis=-1))
        v_ee = _limit(error, speed, True)
        jac = arm_jacobian(q, spec.link_lengths)
        jjt = jac @ np.swapaxes(jac, -1, -2) + (0.05 ** 2) * np.eye(2)
        dq = (np.swapaxes(jac, -1, -2) @ np.linalg.solve(jjt, v_ee[..., None]))[..., 0]
        dq = _limit(dq, np.minimum(np.abs(dq).max(-1), gains["max_speed"]), False)
        return _velocity_action(spec, dq, qd, gains["velocity_gain"])

    return _rollout(spec, layouts, controller, max_steps, settle_steps)


def success_rates(task: str, num: int = 200, seed: int = 0, split: str = "test") -> dict:
    """Expert and greedy success rates on ``num`` tasks of ``split``, with the expert's mean length
    and run time (what ``python -m upn_trl.envs.experts`` prints)."""
    spec = get_task(task)
    layouts = sample_layouts(spec, split, num, seed)
    start = time.perf_counter()
    expert = expert_rollout(spec, layouts, seed=seed)
    expert_seconds = time.perf_counter() - start
    greedy = greedy_rollout(spec, layouts, seed=seed)
    blocked = layouts["blocked"]
    return {
        "task": spec.name, "split": split, "num": num, "seed": seed,
        "expert_success": expert["success"].float().mean().item(),
        "greedy_success": greedy["success"].float().mean().item(),
        "greedy_success_blocked": greedy["success"][blocked].float().mean().item(),
        "blocked_fraction": blocked.float().mean().item(),
        "expert_mean_length": expert["length"].float().mean().item(),
        "expert_seconds": round(expert_seconds, 2),
    }


CONFIG_NAME = "experts"


def _print_success_rates(cfg) -> None:
    from upn_trl.config_checks import validate_experts_config  # imported late: see main

    validate_experts_config(cfg)
    print(json.dumps(success_rates(cfg.task, cfg.num, cfg.seed, cfg.split)))


def main() -> None:
    """``python -m upn_trl.envs.experts task=point_fovg num=200``: :func:`success_rates` as one JSON
    line (Hydra, ``configs/experts.yaml``; a bad value is one ``error:`` line, exit status 2)."""
    # Imported here, not at the top: upn_trl.cli and upn_trl.config_checks import the training code
    # (checkpoints, modules), which envs/ does not, and they import upn_trl.envs, which imports this module.
    from upn_trl.cli import entry_point

    entry_point(CONFIG_NAME)(_print_success_rates)()


main.config_name = CONFIG_NAME


if __name__ == "__main__":
    main()
