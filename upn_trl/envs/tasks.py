"""Task registry of the planar UPN benchmarks: what each task distribution is (its layouts are
drawn by :mod:`upn_trl.envs.layouts`).

A *task* is a start configuration, a goal configuration and a scene (obstacle boxes, distractor
discs, the goal marker's colour). Task distributions (Srinivas et al. 2018, Sec. 5.1):

* ``point_fovg`` / ``reacherN_fovg``: one fixed obstacle layout; starts and goals vary.
* ``point_vovg`` / ``reacherN_vovg``: obstacle layouts and goals vary.
* ``reacher3_free``: the 3-link reacher with no obstacles and varying goals, PPO's sanity task.
* ``reacher3_hard_vg`` / ``reacher3_hard_fg``: the harder fixed obstacle layout of the paper's
  "Transfer to Harder Scenarios" (its Figure 2d and the RL table), with varying goals (``_vg``) or
  one fixed goal and varying starts (``_fg``). Four boxes close around the base leave narrow
  passages, so the privileged expert often runs out of its 100 steps or finds no collision-free
  path at its grid resolution: it is the task where RL on a latent-distance reward can beat it.
* ``point_fovg_limbs`` / ``point_vovg_limbs``: ``point_fovg`` / ``point_vovg`` with the point robot
  drawn in one of 40 limbed appearances (:mod:`upn_trl.envs.limbs`), one per task, recorded in its
  layout: the paper's training data for the point robot UPN whose reward transfers to the ant
  ("Point Robot to Ant Transfer"). The limbs are visual only (no collision, no mass): the tasks,
  their layouts' starts, goals and obstacles (the same draws as the plain tasks' for the same
  seed), physics and experts are the plain tasks'.
"""
from __future__ import annotations

import dataclasses
import re

import numpy as np

from upn_trl.envs import scene

SPLITS = ("train", "val", "test")
SUCCESS_DISTANCE = 0.05  #: metres, the paper's success threshold (Appendix, "Notion of success")
_REACHER_LINKS = (3, 4, 5)


#: share of the tasks sampled with the straight start-goal path blocked by an obstacle (the rest clear of all)
BLOCKED_FRACTION = 0.8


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
        planner_edge_checks: the expert's path also keeps each lattice step's midpoint free (a
            grid at twice the resolution). On the 4- and 5-link reachers' coarse grids (16 and 10
            cells, a 22.5-36 degree step) a step between two free cells swept the arm through an
            obstacle: the 4-link expert solved 38% of 100 test tasks without the check, 90% with it.
            Its tracker also cuts the path's long steps (:func:`~upn_trl.envs.experts.split_long_segments`),
            without which the 5-link expert stalled on every task (0%; 86% with both, 4-link 95%).
            The 3-link's 40 cells do without, so its demos stay the bytes its results were measured on.
        clearance: robot radius plus margin kept from obstacles by the planner (metres).
        fixed_layout: key of the fixed obstacle layout (in ``_FIXED_OBSTACLES``) the FOVG-style
            tasks use; the robot's name unless a task has its own.
        fixed_goal: every task of every split has the same goal (only the start varies).
        limbs: the point robot is drawn with a limbed appearance (:mod:`upn_trl.envs.limbs`), the
            layout's ``robot_appearance``; visual only.
        goal_distance_range: the point robot's start-goal distances the sampler accepts (metres,
            open interval; the reacher's are its own, in :mod:`upn_trl.envs.layouts`).
        blocked_fraction: share of tasks drawn with the straight start-goal path blocked.
        prerender_images: a demo sampler renders every stored state once, up front, instead of
            each batch's images (False: the OpenCV renderer draws a batch faster than a stored
            set of frames would fill memory).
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
    planner_edge_checks: bool = False
    fixed_layout: str = ""
    fixed_goal: bool = False
    limbs: bool = False
    goal_distance_range: tuple[float, float] = (0.35, 0.95)
    blocked_fraction: float = BLOCKED_FRACTION
    prerender_images: bool = False

    def __post_init__(self):
        if self.limbs and self.robot != "point":
            raise ValueError(f"{self.name}: only the point robot has limbed appearances, not the {self.robot}")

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
    # reacher3_hard_*: four boxes in a pinwheel around the base; the passages between them are
    # about one link wide, so most paths fold the arm through them
    "reacher_hard": (((0.12, 0.23), (0.12, 0.055)), ((-0.25, 0.12), (0.055, 0.12)),
                     ((-0.12, -0.25), (0.12, 0.055)), ((0.25, -0.12), (0.055, 0.12))),
    # reacher3_free: no obstacles, the sanity task on which PPO must learn to reach varying goals
    "free": (),
}


def _point_spec(name: str, varying: bool, *, limbs: bool = False) -> TaskSpec:
    # the limbs are visual only: the clearance stays the disc's
    return TaskSpec(
        name=name, robot="point", num_links=0, varying_obstacles=varying, max_episode_steps=50,
        num_obstacles=3, num_distractors=3, timestep=0.01, frame_skip=5, gear=4.0, damping=4.0,
        planner_cells=100, clearance=scene.POINT_RADIUS + 0.02, limbs=limbs,
    )


def _reacher_spec(name: str, num_links: int, varying: bool, *, fixed_layout: str = "reacher",
                  fixed_goal: bool = False) -> TaskSpec:
    cells = {3: 40, 4: 16, 5: 10}[num_links]
    return TaskSpec(
        name=name, robot="reacher", num_links=num_links, varying_obstacles=varying,
        max_episode_steps=100, num_obstacles=len(_FIXED_OBSTACLES[fixed_layout]), num_distractors=3,
        timestep=0.01, frame_skip=5, gear=1.0, damping=0.5, planner_cells=cells, planner_edge_checks=num_links >= 4,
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
_REGISTRY["reacher3_free"] = _reacher_spec("reacher3_free", 3, False, fixed_layout="free")
for _varying, _suffix in ((False, "fovg"), (True, "vovg")):
    _REGISTRY[f"point_{_suffix}_limbs"] = _point_spec(f"point_{_suffix}_limbs", _varying, limbs=True)

#: every registered task name
TASK_NAMES = tuple(_REGISTRY)


def look_up(registry: dict, name, spec_type: type, kind: str = "task"):
    """``registry[name]`` (a ``spec_type`` given as ``name`` is returned as is): the lookup every
    task registry here shares (planar, ant, humanoid, poking).

    Raises:
        ValueError: for an unknown name, listing the known ones.
    """
    if isinstance(name, spec_type):
        return name
    if name not in registry:
        raise ValueError(f"unknown {kind} {name!r}; known {kind}s: {', '.join(registry)}")
    return registry[name]


def get_task(name: str | TaskSpec) -> TaskSpec:
    """Look a task up by name (a :class:`TaskSpec` is returned as is).

    Raises:
        ValueError: for an unknown name, listing the known ones.
    """
    return look_up(_REGISTRY, name, TaskSpec)


def fixed_obstacles(spec: TaskSpec) -> tuple[np.ndarray, np.ndarray]:
    """The fixed layout's boxes: centres and half sizes ``[K, 2]`` (metres)."""
    boxes = np.asarray(_FIXED_OBSTACLES[spec.fixed_layout or spec.robot], dtype=np.float64).reshape(-1, 2, 2)
    return boxes[:, 0], boxes[:, 1]
