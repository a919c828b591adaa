"""Batched physics of ant tasks: one ``MjData`` per task, one compiled model per obstacle layout
(shared through :func:`~upn_trl.envs.simulator.physics_model`, as the planar tasks share theirs).

Starts, steps and falls follow Gymnasium's ``Ant-v5`` (:mod:`upn_trl.envs.ant_tasks` says what is
kept); the start position comes from the task's layout, scaled into the ant's arena.
"""
from __future__ import annotations

import mujoco
import numpy as np
from tensordict import TensorDict

from upn_trl.envs.ant_mjcf import build_ant_model
from upn_trl.envs.ant_tasks import (
    ARENA_SCALE,
    FRAME_SKIP,
    HEALTHY_Z_RANGE,
    RESET_NOISE_SCALE,
    AntTaskSpec,
    get_ant_task,
)
from upn_trl.envs.layouts import layout_arrays
from upn_trl.envs.simulator import BatchedStates, physics_model

#: MuJoCo's warnings of a state gone non-finite or huge: it then resets the data to ``qpos0`` (the
#: arena's centre) by itself, so the NaN never shows in the state this simulator reads
_BLOW_UP_WARNINGS = (mujoco.mjtWarning.mjWARN_BADQPOS, mujoco.mjtWarning.mjWARN_BADQVEL,
                     mujoco.mjtWarning.mjWARN_BADQACC)


def healthy(qpos: np.ndarray, qvel: np.ndarray) -> np.ndarray:
    """Gymnasium Ant-v5's ``is_healthy``, batched: a finite state with the torso's height in
    :data:`~upn_trl.envs.ant_tasks.HEALTHY_Z_RANGE`. bool ``[...]`` from ``qpos [..., 15]``,
    ``qvel [..., 14]``."""
    low, high = HEALTHY_Z_RANGE
    finite = np.isfinite(qpos).all(-1) & np.isfinite(qvel).all(-1)
    with np.errstate(invalid="ignore"):
        return finite & (qpos[..., 2] >= low) & (qpos[..., 2] <= high)


class AntSimulator(BatchedStates):
    """Simulates a batch of ant tasks.

    Args:
        task: ant task name or spec.
        layouts: TensorDict ``[B]`` of ant layouts (point robot's units,
            ``sample_layouts(spec.layout_spec, ...)``).
        rng: draws the start states' noise.

    Examples:
        >>> from upn_trl.envs.layouts import sample_layouts
        >>> spec = get_ant_task("ant_fovg")
        >>> sim = AntSimulator(spec, sample_layouts(spec.layout_spec, "test", 2, seed=0), np.random.default_rng(0))
        >>> sim.step(np.zeros((2, 8))); sim.qpos.shape, bool(sim.healthy.all())
        ((2, 15), True)
    """

    def __init__(self, task: str | AntTaskSpec, layouts: TensorDict, rng: np.random.Generator):
        self.spec = get_ant_task(task)
        num = layouts.shape[0]
        self.models: list[mujoco.MjModel | None] = [None] * num
        self.datas: list[mujoco.MjData | None] = [None] * num
        self.start_xy = np.zeros((num, 2))
        self.blown_up = np.zeros(num, dtype=bool)  #: MuJoCo found the state non-finite since the reset
        self.replace(np.arange(num), layouts, rng)

    def __len__(self) -> int:
        return len(self.models)

    def replace(self, indices, layouts: TensorDict, rng: np.random.Generator) -> None:
        """Start new tasks in the slots ``indices``: slot ``indices[j]`` simulates ``layouts[j]``
        from its start (:meth:`reset`); its ``MjData`` is kept when its obstacles are."""
        indices = np.asarray(indices, dtype=np.int64).reshape(-1)
        arrays = layout_arrays(layouts)
        for j, i in enumerate(indices):
            model = physics_model(self.spec, {key: value[j] for key, value in arrays.items()}, build=build_ant_model)
            if self.models[i] is not model:
                self.models[i], self.datas[i] = model, mujoco.MjData(model)
            self.start_xy[i] = arrays["init_qpos"][j].astype(np.float64) * ARENA_SCALE
        self.reset(indices, rng)

    def reset(self, indices, rng: np.random.Generator) -> None:
        """Gymnasium's start for the tasks at ``indices``: ``qpos0 + U(-0.1, 0.1)`` on every
        coordinate but the torso's x, y (the task's start), velocities ``0.1 N(0, 1)``."""
        for i in indices:
            m, d = self.models[i], self.datas[i]
            mujoco.mj_resetData(m, d)
            qpos = m.qpos0 + rng.uniform(-RESET_NOISE_SCALE, RESET_NOISE_SCALE, m.nq)
            qvel = RESET_NOISE_SCALE * rng.standard_normal(m.nv)
            qpos[:2] = self.start_xy[i]
            self.set_state(i, qpos, qvel)
            self.blown_up[i] = False

    def set_state(self, index: int, qpos: np.ndarray, qvel: np.ndarray) -> None:
        """Put task ``index`` in the state ``qpos [15]``, ``qvel [14]`` (a test sets a fall this way)."""
        m, d = self.models[index], self.datas[index]
        d.qpos[:], d.qvel[:] = qpos, qvel
        mujoco.mj_forward(m, d)

    def step(self, action: np.ndarray) -> None:
        """Apply ``action [B, 8]`` (clipped to [-1, 1]) for one control step of ``FRAME_SKIP`` physics steps."""
        action = np.clip(np.asarray(action, dtype=np.float64), -1.0, 1.0)
        for i, (m, d) in enumerate(zip(self.models, self.datas)):
            warnings = sum(d.warning[w].number for w in _BLOW_UP_WARNINGS)
            d.ctrl[:] = action[i]
            mujoco.mj_step(m, d, nstep=FRAME_SKIP)
            self.blown_up[i] |= sum(d.warning[w].number for w in _BLOW_UP_WARNINGS) > warnings
            # mj_step leaves the geoms where the last substep began; the images show the new state
            mujoco.mj_kinematics(m, d)

    @property
    def healthy(self) -> np.ndarray:
        """bool ``[B]``: :func:`healthy` of every task's state, and not :attr:`blown_up`."""
        return healthy(self.qpos, self.qvel) & ~self.blown_up
