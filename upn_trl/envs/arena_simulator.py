"""Batched physics of a Gymnasium robot walking in the point robot's scaled arena (the ant, the
humanoid): one ``MjData`` per task, one compiled model per obstacle layout (shared through
:func:`~upn_trl.envs.simulator.physics_model`, as the planar tasks share theirs).

Starts, steps and falls follow the robot's Gymnasium env; the start position comes from the task's
layout, scaled into the robot's arena. A robot's simulator says how its model is built, how its
start is perturbed, the healthy range of its torso's height and its motors' control range.
"""
from __future__ import annotations

import mujoco
import numpy as np
from tensordict import TensorDict

from upn_trl.envs.ant_tasks import ARENA_SCALE
from upn_trl.envs.layouts import layout_arrays
from upn_trl.envs.simulator import BatchedStates, physics_model

#: MuJoCo's warnings of a state gone non-finite or huge: it then resets the data to ``qpos0`` (the
#: arena's centre) by itself, so the NaN never shows in the state this simulator reads
BLOW_UP_WARNINGS = (mujoco.mjtWarning.mjWARN_BADQPOS, mujoco.mjtWarning.mjWARN_BADQVEL,
                    mujoco.mjtWarning.mjWARN_BADQACC)


def healthy(qpos: np.ndarray, qvel: np.ndarray, z_range: tuple[float, float]) -> np.ndarray:
    """Gymnasium's ``is_healthy``, batched: a finite state with the torso's height (``qpos[..., 2]``)
    in ``z_range``. bool ``[...]``."""
    low, high = z_range
    finite = np.isfinite(qpos).all(-1) & np.isfinite(qvel).all(-1)
    with np.errstate(invalid="ignore"):
        return finite & (qpos[..., 2] >= low) & (qpos[..., 2] <= high)


class ArenaRobotSimulator(BatchedStates):
    """Simulates a batch of one robot's arena tasks (a subclass names the robot).

    Args:
        spec: the task spec (``layout_spec``, ``name``).
        layouts: TensorDict ``[B]`` of layouts (point robot's units, ``sample_layouts(spec.layout_spec, ...)``).
        rng: draws the start states' noise.
    """

    z_range: tuple[float, float]  #: the torso's healthy height range (metres)
    frame_skip: int  #: physics steps per control step
    control_scale: float = 1.0  #: motor control per unit of the env's action in [-1, 1]

    def __init__(self, spec, layouts: TensorDict, rng: np.random.Generator):
        self.spec = spec
        num = layouts.shape[0]
        self.models: list[mujoco.MjModel | None] = [None] * num
        self.datas: list[mujoco.MjData | None] = [None] * num
        self.start_xy = np.zeros((num, 2))
        self.blown_up = np.zeros(num, dtype=bool)  #: MuJoCo found the state non-finite since the reset
        self.replace(np.arange(num), layouts, rng)

    # -- what a robot provides -------------------------------------------------------------
    def build_model(self, layout: dict[str, np.ndarray]) -> mujoco.MjModel:
        """The compiled model of one task's layout."""
        raise NotImplementedError

    def start_noise(self, model: mujoco.MjModel, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        """``(qpos noise [nq], qvel [nv])`` of a start: Gymnasium's reset noise."""
        raise NotImplementedError

    # -- the batch -------------------------------------------------------------------------
    def __len__(self) -> int:
        return len(self.models)

    def replace(self, indices, layouts: TensorDict, rng: np.random.Generator) -> None:
        """Start new tasks in the slots ``indices``: slot ``indices[j]`` simulates ``layouts[j]``
        from its start (:meth:`reset`); its ``MjData`` is kept when its obstacles are."""
        indices = np.asarray(indices, dtype=np.int64).reshape(-1)
        arrays = layout_arrays(layouts)
        for j, i in enumerate(indices):
            model = physics_model(self.spec, {key: value[j] for key, value in arrays.items()}, build=self.build_model)
            if self.models[i] is not model:
                self.models[i], self.datas[i] = model, mujoco.MjData(model)
            self.start_xy[i] = arrays["init_qpos"][j].astype(np.float64) * ARENA_SCALE
        self.reset(indices, rng)

    def reset(self, indices, rng: np.random.Generator) -> None:
        """Gymnasium's start for the tasks at ``indices``, the torso's x, y at the task's start."""
        for i in indices:
            m, d = self.models[i], self.datas[i]
            mujoco.mj_resetData(m, d)
            noise, qvel = self.start_noise(m, rng)
            qpos = m.qpos0 + noise
            qpos[:2] = self.start_xy[i]
            self.set_state(i, qpos, qvel)
            self.blown_up[i] = False

    def set_state(self, index: int, qpos: np.ndarray, qvel: np.ndarray) -> None:
        """Put task ``index`` in the state ``qpos``, ``qvel`` (a test sets a fall this way)."""
        m, d = self.models[index], self.datas[index]
        d.qpos[:], d.qvel[:] = qpos, qvel
        mujoco.mj_forward(m, d)

    def step(self, action: np.ndarray) -> None:
        """Apply ``action [B, nu]`` (clipped to [-1, 1], times ``control_scale``) for one control step
        of ``frame_skip`` physics steps."""
        action = np.clip(np.asarray(action, dtype=np.float64), -1.0, 1.0) * self.control_scale
        for i, (m, d) in enumerate(zip(self.models, self.datas)):
            warnings = sum(d.warning[w].number for w in BLOW_UP_WARNINGS)
            d.ctrl[:] = action[i]
            mujoco.mj_step(m, d, nstep=self.frame_skip)
            self.blown_up[i] |= sum(d.warning[w].number for w in BLOW_UP_WARNINGS) > warnings
            # mj_step leaves the geoms where the last substep began; the images show the new state
            mujoco.mj_kinematics(m, d)

    @property
    def healthy(self) -> np.ndarray:
        """bool ``[B]``: :func:`healthy` of every task's state, and not :attr:`blown_up`."""
        return healthy(self.qpos, self.qvel, self.z_range) & ~self.blown_up
