"""The poking task: the UPN's imitation data for the paper's pushing experiment.

A poke task is a pushing scene (:func:`~upn_trl.envs.pusher.tasks.sample_push_layouts`: where the
object and the distractor start) with one random poke of the object
(:func:`~upn_trl.envs.pusher.poke.poke_rollout`): its direction is uniform, its length uniform in
:data:`POKE_LENGTH_RANGE`. A poke that moved the object less than :data:`MIN_POKE_DISPLACEMENT`, or
out of the camera's view (a goal image without the object), is drawn again, up to
:data:`MAX_POKE_TRIES` times (the paper keeps "successful" pokes); its goal is
where the poke ended (hindsight): ``goal_qpos``, the whole scene's state, and ``goal_position``,
the object's x, y. A task's demonstration is its poke, so the expert succeeds by construction.

Success at test time: the object within :data:`POKE_SUCCESS_DISTANCE` (0.05 m, the paper's general
threshold) of where the poke left it. Every kept poke moved the object more than that, so standing
still never succeeds.

Two tasks: ``poke`` (60-step pokes, CPU-sized) and ``poke_paper`` (the same pokes made slower,
100 steps, so that a plan can span the paper's horizon of 100 for 3D poking).
"""
from __future__ import annotations

import dataclasses

import numpy as np
import torch
from tensordict import TensorDict

from upn_trl.envs.pusher.poke import OBJECT_HEIGHT, ArmController, PokePhases, poke_rollout
from upn_trl.envs.pusher.scene import in_camera_view
from upn_trl.envs.pusher.simulator import start_qpos
from upn_trl.envs.pusher.tasks import ACTION_DIM, ARM_JOINTS, JOINT_STATE_DIM, sample_push_layouts
from upn_trl.envs.tasks import SPLITS, look_up

POKE_LENGTH_RANGE = (0.03, 0.12)  #: metres the hand's crossbar travels in contact with the object
MIN_POKE_DISPLACEMENT = 0.08  #: metres a kept poke moved the object (more than the success distance)
MAX_POKE_TRIES = 8  #: directions tried per task before the last poke is kept as it is
POKE_SUCCESS_DISTANCE = 0.05  #: metres from the poke's end position that count as reached
NQ = NV = 13  #: the arm's 7 hinges, then the object's, the goal marker's and the distractor's slides


@dataclasses.dataclass(frozen=True)
class PokeTaskSpec:
    """What the imitation pipeline needs to know of a poking task (the planar tasks' ``TaskSpec``
    says the same of theirs)."""

    name: str = "poke"
    phases: PokePhases = PokePhases()  #: control steps of each phase of its pokes
    robot: str = "pusher"
    nq: int = NQ
    nv: int = NV
    action_dim: int = ACTION_DIM
    joint_state_dim: int = JOINT_STATE_DIM  #: the arm's angles, then its velocities
    pose_dim: int = ARM_JOINTS
    success_distance: float = POKE_SUCCESS_DISTANCE
    prerender_images: bool = True  #: MuJoCo draws the perspective camera at a few hundred frames/s: a demo sampler renders every stored state once
    planner_edge_checks: bool = False  #: no C-space planner checks the pokes' paths: they are drawn, not planned (a dataset's manifest records it)

    @property
    def max_episode_steps(self) -> int:
        """A poke's length; MPC gets as long."""
        return self.phases.total


_POKE_TASKS = {spec.name: spec for spec in (
    PokeTaskSpec(),
    PokeTaskSpec("poke_paper", PokePhases(approach=32, descend=12, push=40, hold=16)),  # 100 steps
)}
POKE_TASK_NAMES = tuple(_POKE_TASKS)


def get_poke_task(name: str | PokeTaskSpec) -> PokeTaskSpec:
    """A poking task by name (a spec is returned as is)."""
    return look_up(_POKE_TASKS, name, PokeTaskSpec, "poke task")


def _kept(poke: dict) -> bool:
    """A poke that moved the object far enough and left it where the camera sees it."""
    end = np.array([*poke["object_end"], OBJECT_HEIGHT])
    return poke["displacement"] >= MIN_POKE_DISPLACEMENT and bool(in_camera_view(end))


def draw_pokes(split: str, num: int, seed: int, first: int = 0, task: str | PokeTaskSpec = "poke") -> TensorDict:
    """Tasks ``first, ..., first + num - 1`` of ``split`` with their pokes, in the format of
    :func:`~upn_trl.envs.expert_rollout`: ``qpos``/``qvel`` ``[N, L+1, 13]``, ``action``
    ``[N, L, 7]``, ``length``, ``success`` (the poke moved the object at least
    :data:`MIN_POKE_DISPLACEMENT` and left it in view), ``final_distance`` (0: the goal is the poke's end) and
    ``layouts`` (``object_start``, ``distractor_start``, ``init_qpos``, ``goal_qpos``,
    ``goal_position``, ``direction``, ``length``). Task ``i`` is a pure function of
    ``(seed, split, i)``."""
    phases = get_poke_task(task).phases
    scenes = sample_push_layouts(split, num, seed, first)  # checks split, num and first
    controller = ArmController()
    rows = []
    for j in range(num):
        layout = {key: value[j].numpy() for key, value in scenes.items()}
        rng = np.random.default_rng(np.random.SeedSequence(entropy=int(seed), spawn_key=(SPLITS.index(split), first + j, 1)))
        for _ in range(MAX_POKE_TRIES):
            direction, length = rng.uniform(-np.pi, np.pi), rng.uniform(*POKE_LENGTH_RANGE)
            poke = poke_rollout(layout, direction, length, phases, controller=controller)
            if _kept(poke):
                break
        rows.append((layout, direction, length, poke))
    pokes = [poke for *_, poke in rows]
    layouts = TensorDict({
        "object_start": scenes["object_start"], "distractor_start": scenes["distractor_start"],
        "init_qpos": torch.from_numpy(np.stack([start_qpos(layout) for layout, *_ in rows])).float(),
        "goal_qpos": torch.from_numpy(np.stack([poke["qpos"][-1] for poke in pokes])).float(),
        "goal_position": torch.from_numpy(np.stack([poke["object_end"] for poke in pokes])).float(),
        "direction": torch.tensor([direction for _, direction, _, _ in rows], dtype=torch.float64),  # replays exactly
        "length": torch.tensor([length for _, _, length, _ in rows], dtype=torch.float64),
    }, batch_size=[num])
    return _stack(pokes, layouts, success=torch.tensor([_kept(poke) for poke in pokes]))


def _stack(pokes: list[dict], layouts: TensorDict, success: torch.Tensor | None = None) -> TensorDict:
    """Pokes in :func:`~upn_trl.envs.expert_rollout`'s format, ``final_distance`` measured from
    each task's goal (``layouts["goal_position"]``) to where the object ended; ``success``, unless
    given, is ending within :data:`POKE_SUCCESS_DISTANCE` of it."""
    end = torch.from_numpy(np.stack([poke["object_end"] for poke in pokes])).float()
    final_distance = torch.linalg.vector_norm(end - layouts["goal_position"], dim=-1)
    num, steps = len(pokes), pokes[0]["action"].shape[0]
    return TensorDict({
        "qpos": torch.from_numpy(np.stack([poke["qpos"] for poke in pokes])),
        "qvel": torch.from_numpy(np.stack([poke["qvel"] for poke in pokes])),
        "action": torch.from_numpy(np.stack([poke["action"] for poke in pokes])),
        "length": torch.full((num,), steps, dtype=torch.int64),
        "success": final_distance < POKE_SUCCESS_DISTANCE if success is None else success,
        "final_distance": final_distance,
        "layouts": layouts,
    }, batch_size=[num])


def replay_pokes(layouts: TensorDict, task: str | PokeTaskSpec = "poke") -> TensorDict:
    """The pokes of poke tasks ``layouts`` run again (each layout keeps its ``direction`` and
    ``length``), in :func:`draw_pokes`' format; ``final_distance`` is the object's distance from
    each task's goal at the end (0 up to MuJoCo's determinism): the expert of the poking task."""
    controller, phases = ArmController(), get_poke_task(task).phases
    pokes = [poke_rollout({key: value[i].numpy() for key, value in layouts.items()}, float(layouts["direction"][i]),
                          float(layouts["length"][i]), phases, controller=controller) for i in range(layouts.shape[0])]
    return _stack(pokes, layouts)


def sample_poke_layouts(split: str, num: int, seed: int, first: int = 0, task: str | PokeTaskSpec = "poke") -> TensorDict:
    """The layouts of :func:`draw_pokes` (the goals need the pokes: they run)."""
    return draw_pokes(split, num, seed, first, task)["layouts"]
