"""Task registry of the humanoid in the point robot's arena: the paper's "Transfer from Point Robot
to a Humanoid" (Srinivas et al. 2018, Sec. 5.4).

As for the ant (:mod:`upn_trl.envs.ant_tasks`), a humanoid task is a point task's scene (walls,
obstacle boxes, distractors, goal marker) scaled up by :data:`ARENA_SCALE`, with Gymnasium's
``humanoid.xml`` walking in it; layouts stay in the point robot's units. Unlike the ant, the images
never show the humanoid: the paper "assume[s] that we have access to the 2D co-ordinate position of
the center of mass of the humanoid" and re-renders the humanoid as the point robot at that
position, so the point robot's encoder reads it as its own robot. So the scale is the ant's, 15:
the humanoid (0.55 m around its centre of mass, the bounding spheres of its geoms when it stands,
:data:`HUMANOID_REACH`) fits the fixed layout's free space with room to walk, and the obstacles,
1.5 m tall, stand as high as its chest.

What is kept from Gymnasium's ``Humanoid-v5``: ``humanoid.xml`` as shipped (17 motors with gear
100 and control range [-0.4, 0.4], RK4 at 0.003 s), ``frame_skip`` 5 (0.015 s a control step), the
start ``qpos0`` plus uniform noise of 0.01 on every coordinate but the torso's x, y (those are the
task's start) and on the velocities, and the healthy range of the torso's height, ``[1.0, 2.0]`` m
with a finite state (below it the humanoid has fallen). Left out: its rewards (this env's reward is
``-goal_distance``, of the centre of mass) and the inertia, velocity, actuator and contact-force
terms of its observation, which keeps the torso's x, y.
"""
from __future__ import annotations

import dataclasses

from upn_trl.envs.ant_tasks import ARENA_SCALE
from upn_trl.envs.tasks import TaskSpec, get_task, look_up

#: metres from the humanoid's centre of mass to the farthest bounding sphere of its geoms at
#: Gymnasium's start pose (0.534 m), rounded up: its clearance from walls and boxes when tasks are drawn
HUMANOID_REACH = 0.55
SUCCESS_DISTANCE = 0.5  #: metres of the centre of mass from the goal: the ant's threshold (the paper gives none for the humanoid)
HEALTHY_Z_RANGE = (1.0, 2.0)  #: Gymnasium Humanoid-v5's: the torso's height outside it is a fall
FRAME_SKIP = 5  #: Gymnasium Humanoid-v5's physics steps per control step
RESET_NOISE_SCALE = 1e-2  #: Gymnasium Humanoid-v5's start-state noise
MAX_EPISODE_STEPS = 4000  #: the paper's horizon for the humanoid (supplementary, its environment table)
CONTROL_RANGE = 0.4  #: humanoid.xml's motor control range: the env's action in [-1, 1] times this

HUMANOID_NQ = 24  #: free joint (x, y, z, quaternion w, x, y, z) and 17 hinges
HUMANOID_NV = 23
HUMANOID_ACTION_DIM = 17


@dataclasses.dataclass(frozen=True)
class HumanoidTaskSpec:
    """Static description of a humanoid task distribution.

    Attributes:
        name: registry name, e.g. ``"humanoid_fovg"``.
        point_task: the point task whose arena and obstacle layouts (fixed or varying) it uses.
        max_episode_steps: the paper's horizon, 4000 control steps.

    Examples:
        >>> spec = get_humanoid_task("humanoid_fovg")
        >>> spec.point_task, spec.joint_state_dim, spec.action_dim
        ('point_fovg', 47, 17)
    """

    name: str
    point_task: str
    max_episode_steps: int = MAX_EPISODE_STEPS

    action_dim = HUMANOID_ACTION_DIM
    nq = HUMANOID_NQ
    nv = HUMANOID_NV

    @property
    def joint_state_dim(self) -> int:
        """``qpos`` (24: the torso's x, y, height and orientation quaternion, 17 hinge angles), then
        ``qvel`` (23): the leading part of Gymnasium's Humanoid-v5 observation, with the torso's
        position kept."""
        return self.nq + self.nv

    @property
    def point_spec(self) -> TaskSpec:
        """The point task the arena comes from."""
        return get_task(self.point_task)

    @property
    def layout_spec(self) -> TaskSpec:
        """The point task's spec with the humanoid's footprint as the robot's clearance (point
        metres): the task distribution its tasks are drawn from."""
        return dataclasses.replace(self.point_spec, name=self.name, clearance=HUMANOID_REACH / ARENA_SCALE)


_REGISTRY = {name: HumanoidTaskSpec(name, point) for name, point in
             (("humanoid_fovg", "point_fovg"), ("humanoid_vovg", "point_vovg"))}

#: every registered humanoid task name
HUMANOID_TASK_NAMES = tuple(_REGISTRY)


def get_humanoid_task(name: str | HumanoidTaskSpec) -> HumanoidTaskSpec:
    """Look a humanoid task up by name (a :class:`HumanoidTaskSpec` is returned as is).

    Raises:
        ValueError: for an unknown name, listing the known ones.
    """
    return look_up(_REGISTRY, name, HumanoidTaskSpec, "humanoid task")
