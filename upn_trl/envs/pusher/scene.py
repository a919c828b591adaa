"""The MuJoCo model of the pushing and poking scene: Gymnasium's Pusher (``pusher_v5.xml``, its
7-DoF arm, table, target object and goal marker, read from the installed package, not copied), plus
a distractor object and a fixed perspective camera, composed with ``mujoco.MjSpec``.

What is changed, and why:

* **A distractor**, a second cylinder of the object's size in another colour, on its own two slide
  joints (the paper's pushing task, after Finn et al. 2017, has a distractor beside the target).
  Its body comes after Gymnasium's, so Gymnasium's ``qpos`` indices stay: 0-6 the arm, 7-8 the
  object's ``(y, x)`` slides, 9-10 the goal's, 11-12 the distractor's.
* **The objects weigh what the arm's geoms do** (:data:`OBJECT_DENSITY`, the pusher's default
  density): Pusher-v5's object has density 0.01 (a mass of 8e-6 kg), and MuJoCo's soft contacts
  scale their force with the bodies' effective mass, so the arm's hand went through it: measured,
  a straight push of the hand's crossbar moved it 5 mm and left the crossbar 4.7 cm inside it
  (contact force 0.016 N); at the default density the same push moves it 18 cm.
* **A perspective camera** (:data:`CAMERA_NAME`) looking down at the table from the front right,
  not along an axis: the paper's "non-orthographic view".
* **No shadows, no multisampling**: software OpenGL drew the scene at 15 frames/s with Gymnasium's
  shadow-casting light and MuJoCo's 4x multisampling, at 360 with neither (48 px, one busy core).

Nothing else of Gymnasium's model changes: gravity 0, Euler at 0.01 s, joint ranges, damping,
armature, actuator ranges +-2, the goal marker.
"""
from __future__ import annotations

import functools

import mujoco
import numpy as np

from upn_trl.envs.mjcf import gymnasium_asset

CAMERA_NAME = "perspective"
#: the camera: where it is, the point it looks at (metres, world frame) and its vertical field of view
CAMERA_POSITION = (1.0, 0.3, 0.3)
CAMERA_TARGET = (0.38, -0.3, -0.3)
CAMERA_FOVY = 45.0
OBJECT_DENSITY = 300.0  #: kg/m^3, the pusher's default geom density (Pusher-v5's object: 0.01)
OBJECT_RADIUS = 0.05  #: the target object's and the distractor's radius (Pusher-v5's cylinder)
DISTRACTOR_RGBA = (0.15, 0.35, 0.9, 1.0)
DISTRACTOR_BODY = "distractor"


def pusher_xml() -> str:
    """The text of Gymnasium's ``envs/mujoco/assets/pusher_v5.xml`` (MJCF: XML, nothing executes)."""
    return gymnasium_asset("pusher_v5.xml")


def look_at(position, target) -> np.ndarray:
    """MuJoCo's ``xyaxes`` of a camera at ``position`` looking at ``target`` with the world's z up."""
    forward = np.asarray(target, float) - np.asarray(position, float)
    forward /= np.linalg.norm(forward)
    right = np.cross(forward, (0.0, 0.0, 1.0))
    right /= np.linalg.norm(right)
    return np.concatenate([right, np.cross(right, forward)])


def in_camera_view(points, margin: float = 0.85) -> np.ndarray:
    """bool ``[...]``: whether world points ``[..., 3]`` project inside the perspective camera's
    image, within ``margin`` of its half-width from the centre (a pinhole at
    :data:`CAMERA_POSITION` with :data:`CAMERA_FOVY`, square images)."""
    axes = look_at(CAMERA_POSITION, CAMERA_TARGET)
    right, up = axes[:3], axes[3:]
    offset = np.asarray(points, np.float64) - np.asarray(CAMERA_POSITION)
    depth = offset @ np.cross(up, right)
    half = margin * np.tan(np.radians(CAMERA_FOVY) / 2) * depth
    return (depth > 0) & (np.abs(offset @ right) < half) & (np.abs(offset @ up) < half)


def build_push_spec() -> mujoco.MjSpec:
    """The (uncompiled) scene: Gymnasium's pusher, the distractor, the camera (module docstring).

    Examples:
        >>> model = build_push_spec().compile()
        >>> model.nq, model.nu
        (13, 7)
    """
    model = mujoco.MjSpec.from_string(pusher_xml())
    model.modelname = "push"
    target = model.body("object")
    for geom in target.geoms:
        geom.density = OBJECT_DENSITY
    distractor = model.worldbody.add_body(name=DISTRACTOR_BODY, pos=list(target.pos))
    distractor.add_geom(type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[OBJECT_RADIUS, OBJECT_RADIUS, 0.0],
                        density=OBJECT_DENSITY, rgba=list(DISTRACTOR_RGBA), contype=1, conaffinity=0)
    for axis, name in (([0, 1, 0], "distractor_slidey"), ([1, 0, 0], "distractor_slidex")):
        distractor.add_joint(name=name, type=mujoco.mjtJoint.mjJNT_SLIDE, axis=axis, damping=0.5,
                             limited=True, range=[-10.3213, 10.3])
    for light in model.worldbody.lights:
        light.castshadow = False
    model.visual.quality.offsamples = 0
    model.worldbody.add_camera(name=CAMERA_NAME, pos=list(CAMERA_POSITION),
                               xyaxes=list(look_at(CAMERA_POSITION, CAMERA_TARGET)), fovy=CAMERA_FOVY)
    return model


@functools.lru_cache(maxsize=1)
def push_model() -> mujoco.MjModel:
    """The compiled scene, shared (read-only: every task has the same model, only its state differs)."""
    return build_push_spec().compile()
