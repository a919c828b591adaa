"""Random pokes of the target object by the arm's hand: the UPN's training data for pushing.

A poke, as the paper's poking data (after Agrawal et al. 2016), is a short straight push in a
random direction. Here the pusher is the arm itself, not a free-floating poker: the paper calls
this transfer "extrapolation of skills on the same robot", and a UPN whose images never showed the
arm could not reward its motion. A scripted controller makes the poke:

1. the hand rises to a point above the object's far side from the push (``APPROACH_HEIGHT``),
   behind it by ``PRE_POKE_GAP``, its prongs pointing along the push and its crossbar level;
2. it comes down to the object's centre height;
3. it moves straight along the push direction until its crossbar has pushed the object ``length``
   metres, and holds while the object slides to rest.

The hand follows the waypoints by damped-least-squares inverse kinematics on the tip's position
and the wrist's orientation, and a joint-space PD law whose torques are the recorded actions
(clipped to the actuators' range and halved: the push env's action scale). A poke is kept when the
object moved at least :data:`MIN_DISPLACEMENT` (the paper keeps "successful" pokes, an object
"nudged to a sufficiently different pose").
"""
from __future__ import annotations

import dataclasses

import mujoco
import numpy as np

from upn_trl.envs.pusher.scene import OBJECT_RADIUS, push_model
from upn_trl.envs.pusher.simulator import start_qpos
from upn_trl.envs.pusher.tasks import ARM_JOINTS, FRAME_SKIP

OBJECT_HEIGHT = -0.275  #: the objects' centres above the world origin (Pusher-v5's object body)
APPROACH_HEIGHT = -0.12  #: the hand's height while it moves over the scene: above both objects (top -0.225)
PRE_POKE_GAP = 0.2  #: metres from the object's centre to the tip before the push
CROSSBAR_OFFSET = 0.1  #: the hand's crossbar lies this far behind the tip (Pusher-v5's hand geometry)
CROSSBAR_RADIUS = 0.02
MIN_DISPLACEMENT = 0.03  #: metres the object must move for a poke to count
#: the arm's pose the inverse kinematics starts from: the elbow bent off its joint limit at 0
IK_SEED_POSE = np.array([0.0, 0.5, 0.0, -1.0, 0.0, -0.5, 0.0])
KP, KD = 30.0, 2.0  #: the PD law's gains (torque per radian, per radian/s)


@dataclasses.dataclass(frozen=True)
class PokePhases:
    """Control steps of each phase of a poke (0.05 s each)."""

    approach: int = 20
    descend: int = 8
    push: int = 24  # about 0.3 m/s: faster pushes sent the object sliding on for 10-20 cm
    hold: int = 8

    @property
    def total(self) -> int:
        return self.approach + self.descend + self.push + self.hold


class ArmController:
    """Inverse kinematics and PD control of the pusher arm's hand on one ``MjData``."""

    def __init__(self, model: mujoco.MjModel | None = None):
        self.model = model or push_model()
        self._scratch = mujoco.MjData(self.model)
        self._tip = self.model.body("tips_arm").id
        self._wrist = self.model.body("r_wrist_roll_link").id
        self._low, self._high = self.model.jnt_range[:ARM_JOINTS].T
        self._jacp = np.zeros((3, self.model.nv))
        self._jacr = np.zeros((3, self.model.nv))

    def inverse_kinematics(self, tip: np.ndarray, wrist_axes: np.ndarray, q0: np.ndarray, iterations: int = 100,
                           damping: float = 0.05, rotation_weight: float = 0.3) -> np.ndarray:
        """Arm angles ``[7]`` that put the tip body's centre at ``tip [3]`` with the wrist's frame
        near ``wrist_axes [3, 3]`` (columns: its x, y, z axes in the world), from ``q0``."""
        m, d = self.model, self._scratch
        q = np.asarray(q0, dtype=np.float64).copy()
        for _ in range(iterations):
            d.qpos[:ARM_JOINTS] = q
            mujoco.mj_fwdPosition(m, d)
            axes = d.xmat[self._wrist].reshape(3, 3)
            rotation_error = 0.5 * np.cross(axes.T, wrist_axes.T).sum(0)
            error = np.concatenate([tip - d.xipos[self._tip], rotation_weight * rotation_error])
            if np.linalg.norm(error) < 1e-3:
                break
            mujoco.mj_jacBodyCom(m, d, self._jacp, None, self._tip)
            mujoco.mj_jacBody(m, d, None, self._jacr, self._wrist)
            jac = np.concatenate([self._jacp[:, :ARM_JOINTS], rotation_weight * self._jacr[:, :ARM_JOINTS]])
            step = jac.T @ np.linalg.solve(jac @ jac.T + damping**2 * np.eye(6), error)
            q = np.clip(q + step, self._low, self._high)
        return q

    @staticmethod
    def torque(data: mujoco.MjData, target: np.ndarray) -> np.ndarray:
        """The PD law's torques ``[7]`` towards the arm angles ``target``, clipped to ``[-2, 2]``."""
        return np.clip(KP * (target - data.qpos[:ARM_JOINTS]) - KD * data.qvel[:ARM_JOINTS], -2.0, 2.0)


def hand_axes(direction: np.ndarray) -> np.ndarray:
    """The wrist frame that pokes along ``direction`` (a unit vector in the table's plane): its x
    axis (the prongs) along the push, its y axis (the crossbar) level."""
    x = np.array([direction[0], direction[1], 0.0])
    y = np.cross([0.0, 0.0, 1.0], x)
    return np.stack([x, y, np.cross(x, y)], 1)


def finished_push_pose(object_xy: np.ndarray, direction_xy: np.ndarray,
                       controller: ArmController | None = None) -> np.ndarray:
    """Arm angles ``[7]`` at the end of a push along ``direction_xy`` that left the object at
    ``object_xy``: the crossbar touching the object's back, as :func:`poke_rollout` ends."""
    controller = controller or ArmController()
    u = np.array([*np.asarray(direction_xy, np.float64), 0.0])
    u /= np.linalg.norm(u)
    tip = np.array([*np.asarray(object_xy, np.float64), OBJECT_HEIGHT])
    tip += (CROSSBAR_OFFSET - OBJECT_RADIUS - CROSSBAR_RADIUS) * u
    return controller.inverse_kinematics(tip, hand_axes(u), IK_SEED_POSE, iterations=300)


def poke_rollout(layout: dict[str, np.ndarray], direction: float, length: float,
                 phases: PokePhases = PokePhases(), controller: ArmController | None = None) -> dict[str, np.ndarray]:
    """One scripted poke of a task's target object.

    Args:
        layout: one task (``object_start``, ``distractor_start``: world x, y).
        direction: the push's angle in the table's plane (radians, from the world's x axis).
        length: metres the crossbar travels in contact with the object (it slides on a little).
        phases: steps of each phase.
        controller: reuse one across pokes (it holds scratch data).

    Returns:
        ``qpos [T + 1, 13]``, ``qvel [T + 1, 13]`` (the states, the start first), ``action
        [T, 7]`` (in ``[-1, 1]``), ``object_end`` (the object's x, y at the end) and
        ``displacement`` (metres the object moved).
    """
    controller = controller or ArmController()
    m = controller.model
    d = mujoco.MjData(m)
    d.qpos[:] = start_qpos(layout)
    mujoco.mj_forward(m, d)
    obj = d.xipos[m.body("object").id].copy()
    u = np.array([np.cos(direction), np.sin(direction), 0.0])
    axes = hand_axes(u)
    pre = obj - PRE_POKE_GAP * u
    pre[2] = OBJECT_HEIGHT
    above = pre.copy()
    above[2] = APPROACH_HEIGHT
    # the crossbar first touches the object with its centre OBJECT_RADIUS + CROSSBAR_RADIUS behind the
    # object's; it then goes on for ``length``, and the tip leads it by CROSSBAR_OFFSET
    end = obj + (length - OBJECT_RADIUS - CROSSBAR_RADIUS + CROSSBAR_OFFSET) * u
    end[2] = OBJECT_HEIGHT
    start = d.xipos[m.body("tips_arm").id].copy()
    target = controller.inverse_kinematics(above, axes, IK_SEED_POSE, iterations=300)
    qpos, qvel, actions = [d.qpos.copy()], [d.qvel.copy()], []
    segments = [(start, above, phases.approach), (above, pre, phases.descend), (pre, end, phases.push),
                (end, end, phases.hold)]
    for a, b, steps in segments:
        for k in range(steps):
            target = controller.inverse_kinematics(a + (b - a) * (k + 1) / steps, axes, target)
            torque = controller.torque(d, target)
            d.ctrl[:] = torque
            mujoco.mj_step(m, d, nstep=FRAME_SKIP)
            mujoco.mj_kinematics(m, d)
            qpos.append(d.qpos.copy())
            qvel.append(d.qvel.copy())
            actions.append(torque / 2.0)
    object_end = d.xpos[m.body("object").id][:2].copy()
    return {"qpos": np.stack(qpos), "qvel": np.stack(qvel), "action": np.stack(actions).astype(np.float32),
            "object_end": object_end, "displacement": float(np.linalg.norm(object_end - obj[:2]))}
