"""Task layouts: each task's start, goal, obstacles and appearance, drawn from its distribution
(:mod:`upn_trl.envs.tasks`).

Train / val / test tasks come from independent seed streams (``numpy.random.SeedSequence`` with
the split in the spawn key), so they are disjoint and fixed by the seed; task ``i`` of a split
does not depend on how many tasks are drawn. About ``TaskSpec.blocked_fraction`` of the tasks are sampled
so that the straight line from start to goal runs into an obstacle, which is what makes a greedy
controller fail and planning necessary.

A task draws candidate start / goal pairs (256 a try) and keeps the first that fits.
"""
from __future__ import annotations

import numpy as np
import torch
from tensordict import TensorDict

from upn_trl.envs import scene
from upn_trl.envs.cspace import (
    arm_cell_angles,
    arm_collision_free,
    arm_free_grid,
    label_components,
    point_cell_centers,
    point_free_grid,
)
from upn_trl.envs.geometry import arm_end_effector, point_box_distance, segments_hit_boxes
from upn_trl.envs.limbs import NUM_APPEARANCES
from upn_trl.envs.tasks import SPLITS, TaskSpec, fixed_obstacles, get_task


def _random_obstacles(spec: TaskSpec, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    k = spec.num_obstacles
    if spec.robot == "point":
        long_side = rng.uniform(0.1, 0.22, k)
        short_side = rng.uniform(0.03, 0.06, k)
        horizontal = rng.random(k) < 0.5
        half = np.where(horizontal[:, None], np.stack([long_side, short_side], -1), np.stack([short_side, long_side], -1))
        # keep >= 0.13 m between boxes and walls so the robot (0.08 m wide) can pass
        limit = scene.ARENA_HALF - 0.13 - half
        return rng.uniform(-limit, limit), half
    centers, halves = [], []
    while len(centers) < k:
        half = rng.uniform(0.04, 0.08, 2)
        radius, angle = rng.uniform(0.16, 0.34), rng.uniform(-np.pi, np.pi)
        center = radius * np.array([np.cos(angle), np.sin(angle)])
        if point_box_distance(np.zeros(2), center[None], half[None])[0] > 0.08:
            centers.append(center)
            halves.append(half)
    return np.stack(centers), np.stack(halves)


def _appearance(spec: TaskSpec, rng: np.random.Generator) -> dict:
    palette = np.asarray(scene.PALETTE, dtype=np.uint8)
    order = rng.permutation(len(palette))
    d = spec.num_distractors
    lim = scene.ARENA_HALF - 0.05
    return {
        "goal_color": palette[order[0]],
        "distractor_color": palette[order[1 : d + 1]],
        "distractor_position": rng.uniform(-lim, lim, (d, 2)),
        "distractor_radius": rng.uniform(0.025, 0.045, d),
    }


#: candidate start / goal pairs drawn per try
NUM_CANDIDATES = 256

_FIXED_FREE_SPACE: dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}


def _free_space(spec: TaskSpec, centers: np.ndarray, halves: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Free C-space cells, their component labels and the free cells' indices, where starts and
    goals may be sampled (kept for the fixed layouts)."""
    if not spec.varying_obstacles and spec.name in _FIXED_FREE_SPACE:
        return _FIXED_FREE_SPACE[spec.name]
    if spec.robot == "point":
        free = point_free_grid(centers, halves, spec.clearance + 0.01, scene.ARENA_HALF, spec.planner_cells)
    else:
        free = arm_free_grid(centers, halves, spec.link_lengths, spec.clearance, spec.planner_cells)
    result = (free, label_components(free, periodic=spec.robot == "reacher"), np.argwhere(free))
    if not spec.varying_obstacles:
        _FIXED_FREE_SPACE[spec.name] = result
    return result


# Each robot draws candidate pairs (configurations [2, M, nq] and whether the two lie in one free
# component, [M]) and picks the first that fits: far enough apart, collision-free, and with the
# straight line between the two blocked by an obstacle or clear of them, as the task wants. The
# costly tests run on the candidates that passed the cheap ones (the same pick, several times
# faster: an env reset draws a layout per env).

def _first_wanted(start, goal, ok, centers, halves, want_blocked: bool, blocked_inflate: float,
                  clear_inflate: float) -> int | None:
    """Index of the first candidate in ``ok`` whose line start -> goal hits a box grown by
    ``blocked_inflate`` (``want_blocked``) or misses every box grown by ``clear_inflate``."""
    idx = np.flatnonzero(ok)
    hits = segments_hit_boxes(start[idx], goal[idx], centers, halves,
                              blocked_inflate if want_blocked else clear_inflate).any(-1)
    found = idx[hits if want_blocked else ~hits]
    return int(found[0]) if len(found) else None


def _draw_point(spec, space, rng, num_candidates, goal_qpos=None):
    _, labels, cells = space
    if len(cells) < 2:
        return None
    axis = point_cell_centers(scene.ARENA_HALF, spec.planner_cells)
    half_cell = 0.5 * (axis[1] - axis[0])
    idx = rng.integers(len(cells), size=(2, num_candidates))
    cell_pairs = cells[idx]  # [2, M, 2]
    points = axis[cell_pairs] + rng.uniform(-half_cell, half_cell, cell_pairs.shape)
    same = labels[tuple(cell_pairs[0].T)] == labels[tuple(cell_pairs[1].T)]
    return points, same


def _pick_point(spec, points, same, centers, halves, want_blocked):
    start, goal = points[0], points[1]
    dist = np.linalg.norm(goal - start, axis=-1)
    low, high = spec.goal_distance_range
    ok = same & (dist > low) & (dist < high)
    i = _first_wanted(start, goal, ok, centers, halves, want_blocked, 0.0, scene.POINT_RADIUS + 0.01)
    return None if i is None else (start[i], goal[i], start[i], goal[i])


def _draw_reacher(spec, space, rng, num_candidates, goal_qpos=None):
    """Start / goal pairs (or starts for the given ``goal_qpos``)."""
    _, labels, cells = space
    if len(cells) < 2:
        return None
    angles = arm_cell_angles(spec.planner_cells)
    half_cell = np.pi / spec.planner_cells
    idx = rng.integers(len(cells), size=(2, num_candidates))
    cell_pairs = cells[idx]
    qpos = angles[cell_pairs] + rng.uniform(-half_cell, half_cell, cell_pairs.shape)
    qpos = np.mod(qpos + np.pi, 2 * np.pi) - np.pi
    if goal_qpos is not None:
        qpos[1] = goal_qpos
        goal_cell = np.mod(np.round((goal_qpos + np.pi) / (2 * np.pi) * spec.planner_cells), spec.planner_cells)
        cell_pairs[1] = goal_cell.astype(cell_pairs.dtype)
    return qpos, labels[tuple(cell_pairs[0].T)] == labels[tuple(cell_pairs[1].T)]


def _pick_reacher(spec, qpos, same, centers, halves, want_blocked):
    ee = arm_end_effector(qpos, spec.link_lengths)
    dist = np.linalg.norm(ee[1] - ee[0], axis=-1)
    ok = same & (dist > 0.2) & (dist < 0.75) & (np.linalg.norm(ee[1], axis=-1) > 0.1)
    idx = np.flatnonzero(ok)
    ok[idx] = arm_collision_free(qpos[:, idx], centers, halves, spec.link_lengths, spec.clearance - 0.005).all(0)
    i = _first_wanted(ee[0], ee[1], ok, centers, halves, want_blocked, -0.015, scene.TIP_RADIUS + 0.02)
    return None if i is None else (qpos[0, i], qpos[1, i], ee[0, i], ee[1, i])


_PAIRS = {"point": (_draw_point, _pick_point), "reacher": (_draw_reacher, _pick_reacher)}


# The one goal (joint angles) of each ``fixed_goal`` layout: of 16 goals drawn from
# reacher3_hard_vg's val split (seed 7), the one the expert reached least often from 40 random
# starts (55%); its end-effector sits at (0.080, -0.339) m, behind the lower box.
_FIXED_GOALS: dict[str, tuple[float, ...]] = {"reacher_hard": (-0.4744, -1.1668, -0.1803)}


def _fixed_goal_qpos(spec: TaskSpec) -> np.ndarray | None:
    if not spec.fixed_goal:
        return None
    if spec.robot != "reacher" or spec.varying_obstacles:
        raise ValueError(f"{spec.name}: a fixed goal needs the reacher with fixed obstacles")
    return np.asarray(_FIXED_GOALS[spec.fixed_layout], dtype=np.float64)


def _sample_task(spec: TaskSpec, rng: np.random.Generator) -> dict:
    """One task from its own random stream."""
    # drawn even where no obstacle can block the way, so that every task stream reads the same draws
    want_blocked = bool(rng.random() < spec.blocked_fraction) and spec.num_obstacles > 0
    draw, pick = _PAIRS[spec.robot]
    fixed_goal = _fixed_goal_qpos(spec)
    for _ in range(100):
        centers, halves = _random_obstacles(spec, rng) if spec.varying_obstacles else fixed_obstacles(spec)
        drawn = draw(spec, _free_space(spec, centers, halves), rng, NUM_CANDIDATES, fixed_goal)
        pair = None if drawn is None else pick(spec, *drawn, centers, halves, want_blocked)
        if pair is not None:
            break
    else:  # pragma: no cover - the layouts above always admit pairs
        raise RuntimeError(f"could not sample a start/goal pair for {spec.name}")
    init_qpos, goal_qpos, _, goal_position = pair
    task = {
        "init_qpos": init_qpos,
        "goal_qpos": goal_qpos,
        "goal_position": goal_position,
        "obstacle_center": centers,
        "obstacle_half_size": halves,
        "blocked": np.asarray(want_blocked),
        **_appearance(spec, rng),
    }
    if spec.limbs:  # drawn last, so that the rest of the task is the plain point task's
        task["robot_appearance"] = np.asarray(rng.integers(NUM_APPEARANCES), dtype=np.int64)
    return task


def sample_layouts(task: str | TaskSpec, split: str, num: int, seed: int, first: int = 0) -> TensorDict:
    """Draw ``num`` tasks of a split: its tasks ``first, ..., first + num - 1``.

    Args:
        task: task name or spec.
        split: ``"train"``, ``"val"`` or ``"test"``.
        num: number of tasks.
        seed: base seed; the same (task, split, seed) gives the same tasks, and task ``i``
            does not depend on ``num``.
        first: index of the first task drawn (``sample_layouts(..., num=n, first=k)`` is
            ``sample_layouts(..., num=k + n)[k:]``), so that chunks can be drawn apart.

    Returns:
        TensorDict of batch ``[num]`` on CPU with ``init_qpos`` / ``goal_qpos`` ``[nq]``,
        ``goal_position`` ``[2]`` (metres; point centre / end-effector at ``goal_qpos``),
        ``obstacle_center`` / ``obstacle_half_size`` ``[K, 2]``, ``distractor_position``
        ``[D, 2]``, ``distractor_radius`` ``[D]``, ``distractor_color`` ``[D, 3]`` uint8,
        ``goal_color`` ``[3]`` uint8 and ``blocked`` (bool: sampled with the straight path blocked);
        a limbed task (``spec.limbs``) adds ``robot_appearance`` (int64, its index into
        :func:`~upn_trl.envs.limbs.limb_bank`), and its other fields are those of the same task
        without limbs.

    Examples:
        >>> layouts = sample_layouts("point_fovg", split="test", num=4, seed=0)
        >>> layouts["init_qpos"].shape
        torch.Size([4, 2])
    """
    spec = get_task(task)
    if split not in SPLITS:
        raise ValueError(f"unknown split {split!r}; expected one of {SPLITS}")
    if num < 1 or first < 0:
        raise ValueError(f"need num >= 1 and first >= 0, got num={num}, first={first}")
    split_index = SPLITS.index(split)
    tasks = []
    for i in range(first, first + num):
        seq = np.random.SeedSequence(entropy=int(seed), spawn_key=(split_index, i))
        tasks.append(_sample_task(spec, np.random.default_rng(seq)))
    stacked = {k: np.stack([t[k] for t in tasks]) for k in tasks[0]}
    out = {}
    for key, value in stacked.items():
        if value.dtype == np.float64:
            value = value.astype(np.float32)
        out[key] = torch.from_numpy(np.ascontiguousarray(value))
    return TensorDict(out, batch_size=[num])


def layout_arrays(layouts: TensorDict, index: int | None = None) -> dict[str, np.ndarray]:
    """Layouts as a dict of numpy arrays (all tasks, or the task at ``index``)."""
    arrays = {key: value.detach().cpu().numpy() for key, value in layouts.items()}
    if index is None:
        return arrays
    return {key: value[index] for key, value in arrays.items()}
