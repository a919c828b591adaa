"""Batched MuJoCo physics: one ``MjData`` per task of a batch of layouts, one compiled ``MjModel``
per distinct obstacle layout.

A task's physics depends on its obstacles alone: the goal marker and the distractor discs collide
with nothing and belong to the world body, so they add no mass either (:mod:`upn_trl.envs.mjcf`).
Tasks whose obstacles are the same therefore share one compiled model, and the models of recent
layouts are kept (:func:`physics_model`): on the fixed-obstacle tasks a reset compiles nothing
after the first. Compiling was 1.3 ms a task, a third of a reacher reset. A limbed task's limbs
(:mod:`upn_trl.envs.limbs`) are not in these models at all, only in the one MuJoCo renders
(:func:`~upn_trl.envs.mjcf.build_render_model`), so tasks of different appearances share a model
without one's limbs showing in another's.
"""
from __future__ import annotations

from collections import OrderedDict

import mujoco
import numpy as np
import torch
from tensordict import TensorDict

from upn_trl.envs.geometry import arm_end_effector
from upn_trl.envs.mjcf import build_model
from upn_trl.envs.layouts import layout_arrays
from upn_trl.envs.tasks import TaskSpec, get_task


def robot_position(spec: TaskSpec, qpos: np.ndarray) -> np.ndarray:
    """The point whose distance to the goal decides success, ``[..., 2]``.

    The point robot's centre or the reacher's end-effector (metres).
    """
    qpos = np.asarray(qpos, dtype=np.float64)
    if spec.robot == "point":
        return qpos[..., :2]
    return arm_end_effector(qpos, spec.link_lengths)


def joint_state(spec: TaskSpec, qpos, qvel):
    """The proprioceptive observation ``s_t`` the policies read, ``[..., spec.joint_state_dim]``
    (numpy arrays or torch tensors in, the same out). The pose comes first (its first
    ``spec.pose_dim`` entries, what an image shows), then the velocities.

    The point robot: its position and velocity. The reacher: ``(cos q, sin q, dq)`` per hinge, as
    Gymnasium's Reacher observes its joints. The hinges turn without limit, so raw angles wander
    over several turns (|q| up to 7 rad in the demonstrations), and one pose has many values; a
    policy cloned from the exact state imitated the reacher expert to 75% success with (cos, sin),
    36% with raw angles (``python -m upn_trl.experiments.state_bc [angles=raw]``, README).
    """
    if spec.robot == "point":
        parts = (qpos, qvel)
    else:
        parts = (qpos.cos(), qpos.sin(), qvel) if hasattr(qpos, "cos") else (np.cos(qpos), np.sin(qpos), qvel)
    return np.concatenate(parts, -1) if isinstance(qpos, np.ndarray) else torch.cat(parts, -1)


#: compiled models kept, most recently used last (a fixed-obstacle task needs one)
MODEL_CACHE_SIZE = 64
_MODELS: OrderedDict[tuple, mujoco.MjModel] = OrderedDict()


def physics_key(spec: TaskSpec, layout: dict[str, np.ndarray]) -> tuple:
    """What a task's dynamics depend on: the task distribution and its obstacle boxes."""
    return (spec.name, np.asarray(layout["obstacle_center"], np.float32).tobytes(),
            np.asarray(layout["obstacle_half_size"], np.float32).tobytes())


def physics_model(spec: TaskSpec, layout: dict[str, np.ndarray], build=None) -> mujoco.MjModel:
    """The compiled model that simulates ``layout``, shared by every task with its obstacles (only
    its visual-only geoms, the goal marker and distractors, show the first such layout's).
    Treat it as read-only: the simulators of many tasks step it.

    ``build(layout)`` compiles a model for another robot's tasks (the ant's,
    :func:`~upn_trl.envs.ant_mjcf.build_ant_model`); ``spec.name`` keeps their models apart."""
    key = physics_key(spec, layout)
    model = _MODELS.get(key)
    if model is None:
        model = _MODELS[key] = build_model(spec, layout) if build is None else build(layout)
        if len(_MODELS) > MODEL_CACHE_SIZE:
            _MODELS.popitem(last=False)
    else:
        _MODELS.move_to_end(key)
    return model


class BatchedStates:
    """The state of every task of a simulator that keeps one ``MjData`` per task (``self.datas``):
    the planar, ant and pusher simulators alike."""

    datas: list[mujoco.MjData]

    @property
    def qpos(self) -> np.ndarray:
        """``[B, nq]``, a copy."""
        return np.stack([d.qpos.copy() for d in self.datas])

    @property
    def qvel(self) -> np.ndarray:
        """``[B, nv]``, a copy."""
        return np.stack([d.qvel.copy() for d in self.datas])


class TaskSimulator(BatchedStates):
    """Simulates a batch of tasks: one ``MjData`` each, on the shared model of its obstacles
    (:func:`physics_model`).

    Args:
        task: task name or spec.
        layouts: TensorDict ``[B]`` from :func:`~upn_trl.envs.layouts.sample_layouts`.

    Examples:
        >>> from upn_trl.envs.layouts import sample_layouts
        >>> sim = TaskSimulator("point_fovg", sample_layouts("point_fovg", "test", 2, seed=0))
        >>> sim.step(np.ones((2, 2))); sim.qpos.shape
        (2, 2)
    """

    def __init__(self, task, layouts: TensorDict):
        self.spec = get_task(task)
        num = layouts.shape[0]
        self.models: list[mujoco.MjModel | None] = [None] * num
        self.datas: list[mujoco.MjData | None] = [None] * num
        self.init_qpos = np.zeros((num, self.spec.nq))
        self.replace(np.arange(num), layouts)

    def __len__(self) -> int:
        return len(self.models)

    def replace(self, indices, layouts: TensorDict) -> None:
        """Start new tasks in the slots ``indices``: slot ``indices[j]`` simulates ``layouts[j]`` from
        its start configuration, at rest (its ``MjData`` is kept when its obstacles are)."""
        indices = np.asarray(indices, dtype=np.int64).reshape(-1)
        arrays = layout_arrays(layouts)
        for j, i in enumerate(indices):
            model = physics_model(self.spec, {key: value[j] for key, value in arrays.items()})
            if self.models[i] is not model:
                self.models[i], self.datas[i] = model, mujoco.MjData(model)
            self.init_qpos[i] = arrays["init_qpos"][j]
        self.reset(indices)

    def reset(self, indices=None) -> None:
        """Put tasks (all, or ``indices``) back at their start configuration, at rest."""
        for i in range(len(self)) if indices is None else indices:
            d = self.datas[i]
            mujoco.mj_resetData(self.models[i], d)
            d.qpos[:] = self.init_qpos[i]
            mujoco.mj_forward(self.models[i], d)

    def step(self, action: np.ndarray) -> None:
        """Apply ``action`` ``[B, A]`` (clipped to [-1, 1]) for one control step (``frame_skip`` physics steps)."""
        action = np.clip(np.asarray(action, dtype=np.float64), -1.0, 1.0)
        for i, (m, d) in enumerate(zip(self.models, self.datas)):
            d.ctrl[:] = action[i]
            mujoco.mj_step(m, d, nstep=self.spec.frame_skip)

    @property
    def position(self) -> np.ndarray:
        return robot_position(self.spec, self.qpos)
