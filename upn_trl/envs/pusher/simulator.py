"""Batched physics of pushing tasks: one ``MjData`` per task on the one shared model
(:func:`~upn_trl.envs.pusher.scene.push_model`: the scene is the same for every task).

Starts and steps follow Gymnasium's Pusher-v5: the arm at ``qpos`` 0 with velocities
``U(-0.005, 0.005)``, the objects at rest; ``FRAME_SKIP`` physics steps per control step, the
action clipped to ``[-1, 1]`` and scaled to the actuators' ``[-2, 2]``.
"""
from __future__ import annotations

import mujoco
import numpy as np
from tensordict import TensorDict

from upn_trl.envs.pusher.scene import DISTRACTOR_BODY, push_model
from upn_trl.envs.pusher.tasks import ARM_JOINTS, FRAME_SKIP, GOAL_POSITION
from upn_trl.envs.simulator import BatchedStates

#: ``qpos`` indices of the slides, each ``(y, x)`` as in Pusher-v5's model
OBJECT_SLIDES, GOAL_SLIDES, DISTRACTOR_SLIDES = slice(7, 9), slice(9, 11), slice(11, 13)
ARM_VELOCITY_NOISE = 0.005  #: Pusher-v5's start noise on the arm's velocities


def start_qpos(layout: dict[str, np.ndarray]) -> np.ndarray:
    """The start ``qpos [13]`` of one task: the arm at 0, the objects at their starts (slides are
    offsets from their bodies' model positions, Pusher-v5's goal position)."""
    qpos = np.zeros(push_model().nq)
    goal = np.asarray(GOAL_POSITION)
    qpos[OBJECT_SLIDES] = (np.asarray(layout["object_start"], np.float64) - goal)[::-1]
    qpos[DISTRACTOR_SLIDES] = (np.asarray(layout["distractor_start"], np.float64) - goal)[::-1]
    return qpos


class PushSimulator(BatchedStates):
    """Simulates a batch of pushing tasks.

    Args:
        layouts: TensorDict ``[B]`` of :func:`~upn_trl.envs.pusher.tasks.sample_push_layouts`.
        rng: draws the arm's start velocities.

    Examples:
        >>> from upn_trl.envs.pusher.tasks import sample_push_layouts
        >>> sim = PushSimulator(sample_push_layouts("test", 2, seed=0), np.random.default_rng(0))
        >>> sim.step(np.zeros((2, 7))); sim.qpos.shape
        (2, 13)
    """

    def __init__(self, layouts: TensorDict, rng: np.random.Generator):
        self.model = push_model()
        self.datas = [mujoco.MjData(self.model) for _ in range(layouts.shape[0])]
        self._bodies = {name: self.model.body(name).id for name in ("tips_arm", "object", "goal", DISTRACTOR_BODY)}
        self.replace(np.arange(layouts.shape[0]), layouts, rng)

    def __len__(self) -> int:
        return len(self.datas)

    def replace(self, indices, layouts: TensorDict, rng: np.random.Generator) -> None:
        """Start the tasks ``layouts`` (one per index) in the slots ``indices``."""
        for j, i in enumerate(np.asarray(indices, dtype=np.int64).reshape(-1)):
            layout = {key: value[j].numpy() for key, value in layouts.items()}
            qvel = np.zeros(self.model.nv)
            qvel[:ARM_JOINTS] = rng.uniform(-ARM_VELOCITY_NOISE, ARM_VELOCITY_NOISE, ARM_JOINTS)
            self.set_state(i, start_qpos(layout), qvel)

    def set_state(self, index: int, qpos: np.ndarray, qvel: np.ndarray) -> None:
        """Put task ``index`` in the state ``qpos [13]``, ``qvel [13]``."""
        d = self.datas[index]
        mujoco.mj_resetData(self.model, d)
        d.qpos[:], d.qvel[:] = qpos, qvel
        mujoco.mj_forward(self.model, d)

    def step(self, action: np.ndarray) -> None:
        """Apply ``action [B, 7]`` (clipped to ``[-1, 1]``, times 2) for ``FRAME_SKIP`` physics steps."""
        ctrl = 2.0 * np.clip(np.asarray(action, dtype=np.float64), -1.0, 1.0)
        for i, d in enumerate(self.datas):
            d.ctrl[:] = ctrl[i]
            mujoco.mj_step(self.model, d, nstep=FRAME_SKIP)
            # mj_step leaves the bodies where the last substep began; positions read the new state
            mujoco.mj_kinematics(self.model, d)

    def body_position(self, name: str) -> np.ndarray:
        """``[B, 3]``: where a body's frame is in the world, what Gymnasium's ``get_body_com`` reads
        (``data.body(name).xpos``, despite its name): ``"tips_arm"`` (the fingertip: the wrist's
        origin, at the hand's crossbar), ``"object"``, ``"goal"`` or the distractor."""
        body = self._bodies[name]
        return np.stack([d.xpos[body].copy() for d in self.datas])
