"""Task registry and task-layout sampling for the planar UPN benchmarks.

A *task* is a start configuration, a goal configuration and a scene (obstacle boxes, distractor
discs, the goal marker's colour). Task distributions (Srinivas et al. 2018, Sec. 5.1):

* ``point_fovg`` / ``reacherN_fovg``: one fixed obstacle layout; starts and goals vary.
* ``point_vovg`` / ``reacherN_vovg``: obstacle layouts and goals vary.
* ``reacher3_hard_vg`` / ``reacher3_hard_fg``: the harder fixed obstacle layout of the paper's
  "Transfer to Harder Scenarios" (its Figure 2d and the RL table), with varying goals (``_vg``) or
  one fixed goal and varying starts (``_fg``). Four boxes close around the base leave narrow
  passages, so the privileged expert often runs out of its 100 steps or finds no collision-free
  path at its grid resolution: it is the task where RL on a latent-distance reward can beat it.

Train / val / test tasks come from independent seed streams (``numpy.random.SeedSequence`` with
the split in the spawn key), so they are disjoint and fixed by the seed; task ``i`` of a split
does not depend on how many tasks are drawn. About ``BLOCKED_FRACTION`` of the tasks are sampled
so that the straight line from start to goal runs into an obstacle, which is what makes a greedy
controller fail and planning necessary.
"""
from __future__ import annotations

import dataclasses
import re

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

SPLITS = ("train", "val", "test")
BLOCKED_FRACTION = 0.8
SUCCESS_DISTANCE = 0.05  #: metres, the paper's success threshold (Appendix, "Notion of success")
_REACHER_LINKS = (3, 4, 5)


@dataclasses.dataclass(frozen=True)
class TaskSpec:
    """Static description of a task distribution.

    Attributes:
        name: registry name, e.g. ``"point_fovg"``.
        robot: ``"point"`` or ``"reacher"``.
        num_links: 0 for the point robot, N for reacherN.
        varying_obstacles: False for ``*_fovg``, True for ``*_vovg``.
        max_episode_steps: the paper's horizons (point 50, reacher 100).
        num_obstacles, num_distractors: boxes and distractor discs per scene.
        timestep, frame_skip: MuJoCo timestep and physics steps per control step.
        gear: actuator gear (an action of 1 is a force / torque of ``gear``).
        damping: joint damping.
        planner_cells: C-space grid cells per axis used by the expert.
        clearance: robot radius plus margin kept from obstacles by the planner (metres).
        fixed_layout: key of the fixed obstacle layout (in ``_FIXED_OBSTACLES``) the FOVG-style
            tasks use; the robot's name unless a task has its own.
        fixed_goal: every task of every split has the same goal (only the start varies).
    """

    name: str
    robot: str
    num_links: int
    varying_obstacles: bool
    max_episode_steps: int
    num_obstacles: int
    num_distractors: int
    timestep: float
    frame_skip: int
    gear: float
    damping: float
    planner_cells: int
    clearance: float
    fixed_layout: str = ""
    fixed_goal: bool = False

    @property
    def action_dim(self) -> int:
        return 2 if self.robot == "point" else self.num_links

    @property
    def nq(self) -> int:
        return self.action_dim

    @property
    def nv(self) -> int:
        return self.action_dim

    @property
    def joint_state_dim(self) -> int:
        """Size of the proprioceptive observation (:func:`~upn_trl.envs.simulator.joint_state`):
        ``(x, y, vx, vy)`` for the point robot, ``(cos q, sin q, dq)`` per hinge for the reacher."""
        return self.nq + self.nv if self.robot == "point" else 3 * self.num_links

    @property
    def pose_dim(self) -> int:
        """The pose: the joint state's first entries, the configuration an image shows (the point's
        ``(x, y)``, the reacher's ``(cos q, sin q)``); the velocities follow it."""
        return self.joint_state_dim - self.nv

    @property
    def control_dt(self) -> float:
        return self.timestep * self.frame_skip

    @property
    def link_lengths(self) -> np.ndarray:
        """Reacher link lengths ``[N]`` (empty for the point robot)."""
        return np.full(self.num_links, scene.REACH / max(self.num_links, 1))


# The fixed layouts of the FOVG tasks: (centre, half size) per box, metres.
_FIXED_OBSTACLES = {
    "point": (((-0.05, 0.12), (0.25, 0.04)), ((0.2, -0.18), (0.04, 0.2)), ((-0.27, -0.22), (0.1, 0.04))),
    "reacher": (((0.22, 0.1), (0.065, 0.06)), ((-0.15, -0.2), (0.07, 0.05))),
    # reacher3_hard_*: four boxes close around the base, narrow passages between them
    # reacher3_hard_*: four boxes in a pinwheel around the base; the passages between them are
    # about one link wide, so most paths fold the arm through them
    "reacher_hard": (((0.12, 0.23), (0.12, 0.055)), ((-0.25, 0.12), (0.055, 0.12)),
                     ((-0.12, -0.25), (0.12, 0.055)), ((0.25, -0.12), (0.055, 0.12))),
}


def _point_spec(name: str, varying: bool) -> TaskSpec:
    return TaskSpec(
        name=name, robot="point", num_links=0, varying_obstacles=varying, max_episode_steps=50,
        num_obstacles=3, num_distractors=3, timestep=0.01, frame_skip=5, gear=4.0, damping=4.0,
        planner_cells=100, clearance=scene.POINT_RADIUS + 0.02,
    )


def _reacher_spec(name: str, num_links: int, varying: bool, *, fixed_layout: str = "reacher",
                  fixed_goal: bool = False) -> TaskSpec:
    cells = {3: 40, 4: 16, 5: 10}[num_links]
    return TaskSpec(
        name=name, robot="reacher", num_links=num_links, varying_obstacles=varying,
        max_episode_steps=100, num_obstacles=len(_FIXED_OBSTACLES[fixed_layout]), num_distractors=3,
        timestep=0.01, frame_skip=5, gear=1.0, damping=0.5, planner_cells=cells,
        clearance=scene.TIP_RADIUS + 0.01, fixed_layout=fixed_layout, fixed_goal=fixed_goal,
    )


_REGISTRY: dict[str, TaskSpec] = {}
for _varying, _suffix in ((False, "fovg"), (True, "vovg")):
    _REGISTRY[f"point_{_suffix}"] = _point_spec(f"point_{_suffix}", _varying)
    for _n in _REACHER_LINKS:
        _REGISTRY[f"reacher{_n}_{_suffix}"] = _reacher_spec(f"reacher{_n}_{_suffix}", _n, _varying)
for _fixed_goal, _suffix in ((False, "vg"), (True, "fg")):
    _REGISTRY[f"reacher3_hard_{_suffix}"] = _reacher_spec(
        f"reacher3_hard_{_suffix}", 3, False, fixed_layout="reacher_hard", fixed_goal=_fixed_goal)

#: every registered task name
TASK_NAMES = tuple(_REGISTRY)


def get_task(name: str | TaskSpec) -> TaskSpec:
    """Look a task up by name (a :class:`TaskSpec` is returned as is).

    Raises:
        ValueError: for an unknown name, listing the known ones.
    """
    if isinstance(name, TaskSpec):
        return name
    if name not in _REGISTRY:
        raise ValueError(f"unknown task {name!r}; known tasks: {', '.join(TASK_NAMES)}")
    return _REGISTRY[name]


def _fixed_obstacles(spec: TaskSpec) -> tuple[np.ndarray, np.ndarray]:
    boxes = np.asarray(_FIXED_OBSTACLES[spec.fixed_layout or spec.robot], dtype=np.float64)
    return boxes[:, 0], boxes[:, 1]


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


def _choose_pair(blocked: np.ndarray, clear: np.ndarray, want_blocked: bool) -> int | None:
    candidates = np.flatnonzero(blocked if want_blocked else clear)
    return int(candidates[0]) if len(candidates) else None


_FIXED_FREE_SPACE: dict[str, tuple[np.ndarray, np.ndarray]] = {}


def _free_space(spec: TaskSpec, centers: np.ndarray, halves: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Free C-space cells and their component labels where starts and goals may be sampled."""
    if not spec.varying_obstacles and spec.name in _FIXED_FREE_SPACE:
        return _FIXED_FREE_SPACE[spec.name]
    if spec.robot == "point":
        free = point_free_grid(centers, halves, spec.clearance + 0.01, scene.ARENA_HALF, spec.planner_cells)
    else:
        free = arm_free_grid(centers, halves, spec.link_lengths, spec.clearance, spec.planner_cells)
    result = (free, label_components(free, periodic=spec.robot == "reacher"))
    if not spec.varying_obstacles:
        _FIXED_FREE_SPACE[spec.name] = result
    return result


def _point_start_goal(spec, centers, halves, rng, want_blocked, num_candidates=256):
    free, labels = _free_space(spec, centers, halves)
    cells = np.argwhere(free)
    if len(cells) < 2:
        return None
    axis = point_cell_centers(scene.ARENA_HALF, spec.planner_cells)
    half_cell = 0.5 * (axis[1] - axis[0])
    idx = rng.integers(len(cells), size=(2, num_candidates))
    cell_pairs = cells[idx]  # [2, M, 2]
    points = axis[cell_pairs] + rng.uniform(-half_cell, half_cell, cell_pairs.shape)
    start, goal = points[0], points[1]
    same = labels[tuple(cell_pairs[0].T)] == labels[tuple(cell_pairs[1].T)]
    dist = np.linalg.norm(goal - start, axis=-1)
    ok = same & (dist > 0.35) & (dist < 0.95)
    blocked = ok & segments_hit_boxes(start, goal, centers, halves, 0.0).any(-1)
    clear = ok & ~segments_hit_boxes(start, goal, centers, halves, scene.POINT_RADIUS + 0.01).any(-1)
    i = _choose_pair(blocked, clear, want_blocked)
    return None if i is None else (start[i], goal[i], start[i], goal[i])


def _reacher_start_goal(spec, centers, halves, rng, want_blocked, num_candidates=256, goal_qpos=None):
    """A start / goal pair (or a start for the given ``goal_qpos``) in one free component."""
    free, labels = _free_space(spec, centers, halves)
    cells = np.argwhere(free)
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
    ok = labels[tuple(cell_pairs[0].T)] == labels[tuple(cell_pairs[1].T)]
    ok &= arm_collision_free(qpos, centers, halves, spec.link_lengths, spec.clearance - 0.005).all(0)
    ee = arm_end_effector(qpos, spec.link_lengths)
    dist = np.linalg.norm(ee[1] - ee[0], axis=-1)
    ok &= (dist > 0.2) & (dist < 0.75) & (np.linalg.norm(ee[1], axis=-1) > 0.1)
    blocked = ok & segments_hit_boxes(ee[0], ee[1], centers, halves, -0.015).any(-1)
    clear = ok & ~segments_hit_boxes(ee[0], ee[1], centers, halves, scene.TIP_RADIUS + 0.02).any(-1)
    i = _choose_pair(blocked, clear, want_blocked)
    return None if i is None else (qpos[0, i], qpos[1, i], ee[0, i], ee[1, i])


# The one goal (joint angles) of each ``fixed_goal`` layout: of 16 goals drawn from
# reacher3_hard_vg's val split (seed 7), the one the expert reached least often from 40 random
# starts (55%); its end-effector sits at (0.080, -0.339) m, behind the lower box.
_FIXED_GOALS: dict[str, tuple[float, ...]] = {"reacher_hard": (-0.4744, -1.1668, -0.1803)}


def _fixed_goal_qpos(spec: TaskSpec) -> np.ndarray:
    return np.asarray(_FIXED_GOALS[spec.fixed_layout], dtype=np.float64)


def _sample_task(spec: TaskSpec, rng: np.random.Generator) -> dict:
    want_blocked = bool(rng.random() < BLOCKED_FRACTION)
    sample_pair = _point_start_goal if spec.robot == "point" else _reacher_start_goal
    if spec.fixed_goal:
        if spec.robot != "reacher" or spec.varying_obstacles:
            raise ValueError(f"{spec.name}: a fixed goal needs the reacher with fixed obstacles")
        goal_qpos = _fixed_goal_qpos(spec)
        sample_pair = lambda *args: _reacher_start_goal(*args, goal_qpos=goal_qpos)  # noqa: E731
    for _ in range(100):
        centers, halves = _random_obstacles(spec, rng) if spec.varying_obstacles else _fixed_obstacles(spec)
        pair = sample_pair(spec, centers, halves, rng, want_blocked)
        if pair is not None:
            break
    else:  # pragma: no cover - the layouts above always admit pairs
        raise RuntimeError(f"could not sample a start/goal pair for {spec.name}")
    init_qpos, goal_qpos, _, goal_position = pair
    return {
        "init_qpos": init_qpos,
        "goal_qpos": goal_qpos,
        "goal_position": goal_position,
        "obstacle_center": centers,
        "obstacle_half_size": halves,
        "blocked": np.asarray(want_blocked),
        **_appearance(spec, rng),
    }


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
        ``goal_color`` ``[3]`` uint8 and ``blocked`` (bool: sampled with the straight path blocked).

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
