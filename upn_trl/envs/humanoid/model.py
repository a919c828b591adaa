"""The MuJoCo model of one humanoid task: Gymnasium's ``humanoid.xml`` in the point robot's arena,
scaled by :data:`~upn_trl.envs.ant_tasks.ARENA_SCALE`, composed with ``mujoco.MjSpec`` as the
ant's is (:mod:`upn_trl.envs.ant_mjcf`).

The humanoid is Gymnasium's as shipped (read from the installed ``gymnasium`` package): its
bodies, joints, motors, defaults and options stay; its floor and light go, and the arena takes
their place, its floor with the contact parameters of Gymnasium's (friction 1, 0.1, 0.1). Its geoms collide with the floor, the walls and the obstacle boxes, not with the
distractors or the goal marker (which collide with nothing). The model is physics only: the
images draw the point robot at the humanoid's centre of mass (:mod:`upn_trl.envs.humanoid.env`).
"""
from __future__ import annotations

import functools
import importlib.resources

import mujoco
import numpy as np

from upn_trl.envs import scene
from upn_trl.envs.ant_mjcf import scale_world_geoms
from upn_trl.envs.ant_tasks import ARENA_SCALE
from upn_trl.envs.mjcf import add_arena, add_flat_top_view


#: the contact parameters of Gymnasium's floor that the arena's floor takes over (its friction is 1, 0.1, 0.1)
_FLOOR_CONTACT = ("friction", "solref", "solimp", "margin", "gap")


@functools.lru_cache(maxsize=1)
def humanoid_xml() -> str:
    """The text of Gymnasium's ``envs/mujoco/assets/humanoid.xml`` (MJCF: XML, nothing executes)."""
    try:
        package = importlib.resources.files("gymnasium")
    except ModuleNotFoundError:
        raise ModuleNotFoundError("the humanoid tasks read Gymnasium's humanoid.xml: pip install gymnasium==1.4.0") from None
    return package.joinpath("envs", "mujoco", "assets", "humanoid.xml").read_text()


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
    model = mujoco.MjSpec.from_string(humanoid_xml())
    model.modelname = name
    gym_floor = model.geom("floor")
    contact = {key: np.array(getattr(gym_floor, key)) for key in _FLOOR_CONTACT}  # its friction is not MuJoCo's default
    contact["condim"] = gym_floor.condim
    for element in [*model.worldbody.geoms, *model.worldbody.lights]:  # Gymnasium's floor and light
        model.delete(element)
    add_flat_top_view(model, scene.VIEW_HALF * ARENA_SCALE, camera_height=ARENA_SCALE)
    add_arena(model, layout)
    scale_world_geoms(model, ARENA_SCALE)
    floor = model.geom("floor")
    floor.contype, floor.conaffinity = 1, 1  # Gymnasium's floor collides with the humanoid, as it touches it
    for key, value in contact.items():
        setattr(floor, key, value)
    return model


def build_humanoid_model(layout: dict[str, np.ndarray], name: str = "humanoid") -> mujoco.MjModel:
    """The compiled model of one humanoid task (:func:`build_humanoid_spec`)."""
    return build_humanoid_spec(layout, name).compile()
