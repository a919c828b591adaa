"""The MuJoCo model of one humanoid task: Gymnasium's ``humanoid.xml`` in the point robot's arena,
scaled by :data:`~upn_trl.envs.ant_tasks.ARENA_SCALE`, composed as the ant's is
(:func:`~upn_trl.envs.mjcf.gymnasium_robot_in_arena`).

The humanoid is Gymnasium's as shipped (read from the installed ``gymnasium`` package): its
bodies, joints, motors, defaults and options stay; its floor and light go, and the arena takes
their place, its floor with the contact parameters of Gymnasium's (friction 1, 0.1, 0.1). Its geoms collide with the floor, the walls and the obstacle boxes, not with the
distractors or the goal marker (which collide with nothing). The model is physics only: the
images draw the point robot at the humanoid's centre of mass (:mod:`upn_trl.envs.humanoid.env`).
"""
from __future__ import annotations

import mujoco
import numpy as np

from upn_trl.envs.ant_tasks import ARENA_SCALE
from upn_trl.envs.mjcf import gymnasium_asset, gymnasium_robot_in_arena


def humanoid_xml() -> str:
    """The text of Gymnasium's ``envs/mujoco/assets/humanoid.xml`` (MJCF: XML, nothing executes)."""
    return gymnasium_asset("humanoid.xml")


def build_humanoid_spec(layout: dict[str, np.ndarray], name: str = "humanoid") -> mujoco.MjSpec:
    """The (uncompiled) model of one humanoid task; ``layout`` in the point robot's units (a row of
    :func:`~upn_trl.envs.layouts.layout_arrays`).

    Examples:
        >>> from upn_trl.envs.layouts import layout_arrays, sample_layouts
        >>> from upn_trl.envs.humanoid.tasks import get_humanoid_task
        >>> layout = layout_arrays(sample_layouts(get_humanoid_task("humanoid_fovg").layout_spec, "test", 1, seed=0), 0)
        >>> build_humanoid_spec(layout).compile().nu
        17
    """
    return gymnasium_robot_in_arena("humanoid.xml", layout, name, ARENA_SCALE)


def build_humanoid_model(layout: dict[str, np.ndarray], name: str = "humanoid") -> mujoco.MjModel:
    """The compiled model of one humanoid task (:func:`build_humanoid_spec`)."""
    return build_humanoid_spec(layout, name).compile()
