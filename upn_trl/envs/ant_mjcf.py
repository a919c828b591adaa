"""The MuJoCo model of one ant task: Gymnasium's ``ant.xml`` in the point robot's arena, scaled by
:data:`~upn_trl.envs.ant_tasks.ARENA_SCALE`, composed with ``mujoco.MjSpec``.

The ant is Gymnasium's as shipped, in the scaled arena
(:func:`~upn_trl.envs.mjcf.gymnasium_robot_in_arena`, as the humanoid's). The floor collides with the ant as Gymnasium's
floor did (the ant's geoms have ``conaffinity`` 0, so they touch what has ``conaffinity`` 1: the
floor, walls and obstacle boxes, and not each other); distractors and the goal marker collide with
nothing. Colours are flat (emissive materials, no light), as in the planar scenes: the torso in the
point robot's colour, the legs in :data:`~upn_trl.envs.scene.ANT_LEG_COLOR`.
"""
from __future__ import annotations

import functools

import mujoco
import numpy as np

from upn_trl.envs import scene
from upn_trl.envs.ant_tasks import ARENA_SCALE, TORSO_MARKER_RADIUS
from upn_trl.envs.mjcf import add_flat_material, gymnasium_asset, gymnasium_robot_in_arena

TORSO_GEOM = "torso_geom"
TORSO_MARKER_BODY = "torso_marker"
#: the marker's height: above the obstacles' tops (1.5 m) and the highest healthy torso (1.25 m)
TORSO_MARKER_Z = 2.0
#: MuJoCo's default geom colour: a geom whose rgba differs from it shows its rgba, not its material's
_MUJOCO_DEFAULT_RGBA = [0.5, 0.5, 0.5, 1.0]


def ant_xml() -> str:
    """The text of Gymnasium's ``envs/mujoco/assets/ant.xml`` (MJCF: XML, nothing executes)."""
    return gymnasium_asset("ant.xml")


@functools.lru_cache(maxsize=1)
def gymnasium_ant_model() -> mujoco.MjModel:
    """Gymnasium's ant alone, compiled once (read-only use: its kinematics, its start pose ``qpos0``)."""
    return mujoco.MjModel.from_xml_string(ant_xml())


def build_ant_spec(layout: dict[str, np.ndarray], name: str = "ant", *, torso_marker: bool = False) -> mujoco.MjSpec:
    """The (uncompiled) model of one ant task.

    Args:
        layout: one task's layout as numpy arrays, in the point robot's units (a row of
            :func:`~upn_trl.envs.layouts.layout_arrays` of ant layouts).
        name: the model's name.
        torso_marker: add the torso marker (``AntTaskSpec.torso_marker``) for rendering: a
            visual-only flat disc on a mocap body (:data:`TORSO_MARKER_BODY`), which collides with
            nothing and weighs nothing; the renderer moves it over the torso before each frame.

    Returns:
        the ``mujoco.MjSpec``; ``.compile()`` gives the ``MjModel`` (``nq`` 15, ``nu`` 8).

    Examples:
        >>> from upn_trl.envs.layouts import layout_arrays, sample_layouts
        >>> from upn_trl.envs.ant_tasks import get_ant_task
        >>> layout = layout_arrays(sample_layouts(get_ant_task("ant_fovg").layout_spec, "test", 1, seed=0), 0)
        >>> build_ant_spec(layout).compile().nu
        8
    """
    model = gymnasium_robot_in_arena("ant.xml", layout, name, ARENA_SCALE)
    for geom in model.worldbody.geoms:  # the ant's default class gave them its colour
        geom.rgba = _MUJOCO_DEFAULT_RGBA

    add_flat_material(model, "ant_leg", scene.ANT_LEG_COLOR)
    arena = {geom.name for geom in model.worldbody.geoms}
    for geom in model.geoms:
        if geom.name not in arena:  # the ant's: its torso sphere and twelve leg capsules
            geom.material = "robot" if geom.name == TORSO_GEOM else "ant_leg"
            geom.rgba = _MUJOCO_DEFAULT_RGBA
    if torso_marker:
        marker = model.worldbody.add_body(name=TORSO_MARKER_BODY, mocap=True, pos=[0.0, 0.0, TORSO_MARKER_Z])
        marker.add_geom(name="torso_marker", type=mujoco.mjtGeom.mjGEOM_CYLINDER, material="robot",
                        size=[TORSO_MARKER_RADIUS, 0.01, 0.0], contype=0, conaffinity=0, mass=0.0,
                        rgba=_MUJOCO_DEFAULT_RGBA)
    return model


def build_ant_model(layout: dict[str, np.ndarray], name: str = "ant", *, torso_marker: bool = False) -> mujoco.MjModel:
    """The compiled model of one ant task (:func:`build_ant_spec`)."""
    return build_ant_spec(layout, name, torso_marker=torso_marker).compile()
