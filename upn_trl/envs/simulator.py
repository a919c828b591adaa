"""Batched MuJoCo physics: one ``MjModel`` / ``MjData`` per task of a batch of layouts."""
from __future__ import annotations

import mujoco
import numpy as np
import torch
from tensordict import TensorDict

from upn_trl.envs.geometry import arm_end_effector
from upn_trl.envs.mjcf import build_model
from upn_trl.envs.tasks import TaskSpec, get_task, layout_arrays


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


class TaskSimulator:
    """Simulates a batch of tasks, each in its own compiled MuJoCo model.

    Args:
        task: task name or spec.
        layouts: TensorDict ``[B]`` from :func:`~upn_trl.envs.tasks.sample_layouts`.

    Examples:
        >>> from upn_trl.envs.tasks import sample_layouts
        >>> sim = TaskSimulator("point_fovg", sample_layouts("point_fovg", "test", 2, seed=0))
        >>> sim.step(np.ones((2, 2))); sim.qpos.shape
        (2, 2)
    """

    def __init__(self, task, layouts: TensorDict):
        self.spec = get_task(task)
        self.models: list[mujoco.MjModel] = []
        self.datas: list[mujoco.MjData] = []
        for i in range(layouts.shape[0]):
            model = build_model(self.spec, layout_arrays(layouts, i))
            self.models.append(model)
            self.datas.append(mujoco.MjData(model))
        self.init_qpos = layouts["init_qpos"].numpy().astype(np.float64)
        self.reset()

    def __len__(self) -> int:
        return len(self.models)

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
    def qpos(self) -> np.ndarray:
        return np.stack([d.qpos.copy() for d in self.datas])

    @property
    def qvel(self) -> np.ndarray:
        return np.stack([d.qvel.copy() for d in self.datas])

    @property
    def position(self) -> np.ndarray:
        return robot_position(self.spec, self.qpos)
