"""Task registry of the ant in the point robot's arena: the paper's "point robot -> ant" transfer
(Srinivas et al. 2018, Sec. 5.3 and Appendix "Point Robot to Ant Transfer").

An ant task is a point task's scene (walls, obstacle boxes, distractor discs, goal marker, from
:mod:`upn_trl.envs.layouts`) scaled up by one factor, :data:`ARENA_SCALE`, with Gymnasium's ant
walking in it. Layouts stay in the point robot's units, so that the point renderer draws the same
arena; the ant's physics, its start and its goal are in metres of the scaled arena
(``point metres x ARENA_SCALE``).

Why ``ARENA_SCALE = 15``. Making the torso (radius 0.25 m) as large as the point robot in the image
(radius 0.04 m) would take 6.25, but the ant is mostly legs: at Gymnasium's start pose they stick
out 1.21 m from the torso's centre (:data:`ANT_REACH`), 0.2 m in the point arena's units, and the
fixed point layout then leaves no place where the ant fits (the point sampler's grid has no free
cell). The scale is the smallest at which the ant, as a disc of
:data:`ANT_REACH`, fits the fixed layout's free space as one connected region (measured on the
point sampler's 100 x 100 grid: 12 and 14 split it in two, 15 leaves 31% of the arena free in
one piece). The paper's arena is larger than the ant for the same reason. The price: the torso is
a disc of 0.017 point-metres (1.3 px at 84 px), under half the point robot's radius, and the ant
with its legs is about twice the point robot; the paper randomised the point robot's appearance
with limbs for this. Heights scale too: obstacles are 1.5 m tall, above the highest healthy
torso (1.0 m + its 0.25 m radius), so nothing the ant does is seen on top of one.

That torso is too small for a point robot's encoder to find: measured on the limbed point UPN
(``upn_trl.train --config-name upn_point_limbs``), its centre read-out misses a true-size ant by
4.6 m (median over 64 tasks) and its latent distance to the goal hardly falls as the ant nears it.
So the images draw the torso as the point robot's disc (:data:`TORSO_MARKER_RADIUS`, visual only,
above the legs, in both renderers): the legs stay the ant's, and are what the limbed appearances
taught the encoder to look past. ``ant_fovg_true_size`` / ``ant_vovg_true_size`` draw the torso at
its own size.

Starts and goals are the point sampler's (:func:`~upn_trl.envs.layouts.sample_layouts`) with the
ant's footprint as the robot's clearance (:meth:`AntTaskSpec.layout_spec`): the ant starts with
its legs clear of every box and wall, and its goal lies in the same free region.

What is kept from Gymnasium's ``Ant-v5``: ``ant.xml`` as shipped (joints, gear 150, armature,
damping, density, friction, RK4 at 0.01 s), ``frame_skip`` 5 (0.05 s a control step), the start
pose ``qpos0`` plus uniform noise of 0.1 on every coordinate but the torso's x, y (those are the
task's start) and Gaussian noise of 0.1 on the velocities, and the healthy range of the torso's
height, ``[0.2, 1.0]`` m with a finite state. Left out: its rewards (this env's reward is
``-goal_distance``) and the contact forces in its observation, which keeps the torso's x, y
(``exclude_current_positions_from_observation=False``: the starts vary, and the policy must see
where the ant is to head for its goal).
"""
from __future__ import annotations

import dataclasses

from upn_trl.envs import scene
from upn_trl.envs.tasks import TaskSpec, get_task, look_up

ARENA_SCALE = 15.0  #: metres of the ant's arena per metre of the point robot's (see the module docstring)
#: farthest an ant geom reaches from the torso's centre at Gymnasium's start pose (1.211 m, legs
#: straight out, capsule radius included), rounded up: the ant's clearance when tasks are drawn
ANT_REACH = 1.22
SUCCESS_DISTANCE = 0.5  #: metres, the paper's success threshold for the ant (Appendix)
HEALTHY_Z_RANGE = (0.2, 1.0)  #: Gymnasium Ant-v5's: the torso's height outside it is a fall
FRAME_SKIP = 5  #: Gymnasium Ant-v5's physics steps per control step
RESET_NOISE_SCALE = 0.1  #: Gymnasium Ant-v5's start-state noise
MAX_EPISODE_STEPS = 1500  #: the paper's horizon for the ant (its PPO table, "Ant (simple)")
LONG_HORIZON_STEPS = 8000  #: the paper's horizon for the long-horizon ant ("Ant (hard)")
#: metres of the ant's arena: the disc drawn over the torso (``AntTaskSpec.torso_marker``) is the point
#: robot's, the shape a point robot's encoder has learnt to follow
TORSO_MARKER_RADIUS = scene.POINT_RADIUS * ARENA_SCALE

ANT_NQ = 15  #: free joint (x, y, z, quaternion w, x, y, z) and 8 hinges
ANT_NV = 14  #: free joint (linear, angular velocity) and 8 hinges
ANT_ACTION_DIM = 8  #: one motor per hinge


@dataclasses.dataclass(frozen=True)
class AntTaskSpec:
    """Static description of an ant task distribution.

    Attributes:
        name: registry name, e.g. ``"ant_fovg"``.
        point_task: the point task whose arena and obstacle layouts (fixed or varying) it uses.
        max_episode_steps: the paper's horizon, 1500 control steps.
        torso_marker: draw the torso as the point robot's disc (:data:`TORSO_MARKER_RADIUS`), not at
            its own 0.25 m (see the module docstring); images only, the physics is the same.
        goal_distance_range, blocked_fraction: the point task's start-goal distances (point metres)
            and share of blocked straight paths, where this task draws its own (the long-horizon ant's
            far goals around the obstacles); ``None``: the point task's.

    Examples:
        >>> spec = get_ant_task("ant_fovg")
        >>> spec.point_task, spec.joint_state_dim, spec.action_dim
        ('point_fovg', 29, 8)
    """

    name: str
    point_task: str
    max_episode_steps: int = MAX_EPISODE_STEPS
    torso_marker: bool = True
    goal_distance_range: tuple[float, float] | None = None
    blocked_fraction: float | None = None

    action_dim = ANT_ACTION_DIM
    nq = ANT_NQ
    nv = ANT_NV

    @property
    def joint_state_dim(self) -> int:
        """``qpos`` (15: the torso's x, y, height and orientation quaternion, 8 hinge angles), then
        ``qvel`` (14): Gymnasium's Ant-v5 observation with the torso's position kept, before its
        contact forces (:func:`upn_trl.envs.ant_env.ant_joint_state`)."""
        return self.nq + self.nv

    @property
    def point_spec(self) -> TaskSpec:
        """The point task the arena comes from."""
        return get_task(self.point_task)

    @property
    def layout_spec(self) -> TaskSpec:
        """The point task's spec with the ant's footprint as the robot's clearance (point metres):
        the task distribution :func:`~upn_trl.envs.layouts.sample_layouts` draws ant tasks from."""
        own = {key: value for key in ("goal_distance_range", "blocked_fraction")
               if (value := getattr(self, key)) is not None}
        return dataclasses.replace(self.point_spec, name=self.name, clearance=ANT_REACH / ARENA_SCALE, **own)


_REGISTRY = {}
for _point in ("point_fovg", "point_vovg"):
    _name = _point.replace("point", "ant")
    _REGISTRY[_name] = AntTaskSpec(_name, _point)
    _REGISTRY[f"{_name}_true_size"] = AntTaskSpec(f"{_name}_true_size", _point, torso_marker=False)
#: the long-horizon ant (the paper's "Ant (hard)", Sec. 5.3 "Using UPN rewards for long horizon tasks"): a
#: far goal, 10.5 to 15.5 m away (the point robot's 0.7 to 1.2), always behind an obstacle, 8000 steps
_REGISTRY["ant_long"] = AntTaskSpec("ant_long", "point_fovg", max_episode_steps=LONG_HORIZON_STEPS,
                                    goal_distance_range=(0.7, 1.2), blocked_fraction=1.0)

#: every registered ant task name
ANT_TASK_NAMES = tuple(_REGISTRY)


def get_ant_task(name: str | AntTaskSpec) -> AntTaskSpec:
    """Look an ant task up by name (an :class:`AntTaskSpec` is returned as is).

    Raises:
        ValueError: for an unknown name, listing the known ones.
    """
    return look_up(_REGISTRY, name, AntTaskSpec, "ant task")
