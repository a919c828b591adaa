"""MJCF (MuJoCo XML) for one planar task: arena, obstacles, distractors, goal marker, robot.

One model per task. Walls and obstacle boxes collide with the robot (contype 1 / conaffinity 1
against the robot's contype 2 / conaffinity 1, so reacher links never collide with each other);
the floor, distractors and goal marker collide with nothing. Every material is emissive with the
headlight switched to black, so MuJoCo renders flat colours that match the OpenCV renderer
(:mod:`upn_trl.envs.render`). The ``top`` camera is orthographic and sees
``[-VIEW_HALF, VIEW_HALF]^2``.
"""
from __future__ import annotations

import mujoco
import numpy as np

from upn_trl.envs import scene
from upn_trl.envs.tasks import TaskSpec

CAMERA_NAME = "top"


def _rgba(color) -> str:
    r, g, b = (int(c) / 255.0 for c in color)
    return f"{r:.6f} {g:.6f} {b:.6f} 1"


def _material(name: str, color) -> str:
    return f'<material name="{name}" rgba="{_rgba(color)}" emission="1" specular="0" shininess="0" reflectance="0"/>'


def _vec(values) -> str:
    return " ".join(f"{float(v):.6f}" for v in values)


def _walls() -> list[str]:
    a, t, h = scene.ARENA_HALF, scene.WALL_THICKNESS, scene.OBSTACLE_HEIGHT / 2
    boxes = [((0, a + t / 2), (a + t, t / 2)), ((0, -a - t / 2), (a + t, t / 2)),
             ((a + t / 2, 0), (t / 2, a)), ((-a - t / 2, 0), (t / 2, a))]
    return [
        f'<geom name="wall_{i}" type="box" pos="{_vec(c)} {h}" size="{_vec(s)} {h}" material="wall" '
        f'contype="1" conaffinity="1"/>'
        for i, (c, s) in enumerate(boxes)
    ]


def _point_robot(spec: TaskSpec) -> tuple[str, str]:
    body = f"""
    <body name="robot" pos="0 0 {scene.BODY_Z}">
      <joint name="slide_x" type="slide" axis="1 0 0" damping="{spec.damping}"/>
      <joint name="slide_y" type="slide" axis="0 1 0" damping="{spec.damping}"/>
      <geom name="robot" type="sphere" size="{scene.POINT_RADIUS}" mass="1" material="robot" contype="2" conaffinity="1"/>
    </body>"""
    actuators = "\n".join(
        f'<motor name="motor_{j}" joint="slide_{j}" gear="{spec.gear}" ctrllimited="true" ctrlrange="-1 1"/>'
        for j in ("x", "y")
    )
    return body, actuators


def _reacher_robot(spec: TaskSpec) -> tuple[str, str]:
    lengths = spec.link_lengths
    body = ""
    for k in reversed(range(spec.num_links)):
        length = lengths[k]
        tip = ""
        if k == spec.num_links - 1:
            # the collision sphere's rim would dip below the last capsule's top in the camera's
            # view, so a flat visual disc on top shows the tip's colour
            tip = (f'<geom name="tip" type="sphere" pos="{length} 0 0" size="{scene.TIP_RADIUS}" '
                   f'material="robot" contype="2" conaffinity="1"/>'
                   f'<geom name="tip_disc" type="cylinder" pos="{length} 0 {scene.TIP_RADIUS + 0.005}" '
                   f'size="{scene.TIP_RADIUS} {scene.FLAT_HALF_HEIGHT}" material="tip" contype="0" conaffinity="0"/>'
                   f'<site name="end_effector" pos="{length} 0 0"/>')
        pos = f"0 0 {scene.BODY_Z}" if k == 0 else f"{lengths[k - 1]} 0 0"
        body = f"""
    <body name="link_{k}" pos="{pos}">
      <joint name="hinge_{k}" type="hinge" axis="0 0 1" damping="{spec.damping}" armature="0.002"/>
      <geom name="link_{k}" type="capsule" fromto="0 0 0 {length} 0 0" size="{scene.LINK_RADIUS}" material="robot" contype="2" conaffinity="1"/>
      {tip}{body}
    </body>"""
    base = (f'<geom name="base" type="cylinder" pos="0 0 {scene.BODY_Z - 0.01}" '
            f'size="{scene.BASE_RADIUS} 0.005" material="robot" contype="0" conaffinity="0"/>')
    actuators = "\n".join(
        f'<motor name="motor_{k}" joint="hinge_{k}" gear="{spec.gear}" ctrllimited="true" ctrlrange="-1 1"/>'
        for k in range(spec.num_links)
    )
    return base + body, actuators


def build_mjcf(spec: TaskSpec, layout: dict[str, np.ndarray]) -> str:
    """MJCF string of one task.

    Args:
        spec: the task distribution.
        layout: one task's layout as numpy arrays (a row of :func:`~upn_trl.envs.tasks.sample_layouts`,
            see :func:`~upn_trl.envs.tasks.layout_arrays`).

    Returns:
        the XML; ``mujoco.MjModel.from_xml_string`` compiles it.
    """
    h = scene.OBSTACLE_HEIGHT / 2
    materials = [
        _material("background", scene.BACKGROUND_COLOR), _material("wall", scene.WALL_COLOR),
        _material("obstacle", scene.OBSTACLE_COLOR), _material("robot", scene.ROBOT_COLOR),
        _material("tip", scene.TIP_COLOR), _material("goal", layout["goal_color"]),
    ]
    materials += [_material(f"distractor_{i}", c) for i, c in enumerate(layout["distractor_color"])]
    geoms = [f'<geom name="floor" type="plane" size="{2 * scene.VIEW_HALF} {2 * scene.VIEW_HALF} 0.01" '
             f'material="background" contype="0" conaffinity="0"/>']
    geoms += _walls()
    for i, (c, s) in enumerate(zip(layout["obstacle_center"], layout["obstacle_half_size"])):
        geoms.append(f'<geom name="obstacle_{i}" type="box" pos="{_vec(c)} {h}" size="{_vec(s)} {h}" '
                     f'material="obstacle" contype="1" conaffinity="1"/>')
    for i, (p, r) in enumerate(zip(layout["distractor_position"], layout["distractor_radius"])):
        geoms.append(f'<geom name="distractor_{i}" type="cylinder" pos="{_vec(p)} {scene.DISTRACTOR_Z}" '
                     f'size="{float(r):.6f} {scene.FLAT_HALF_HEIGHT}" material="distractor_{i}" contype="0" conaffinity="0"/>')
    geoms.append(f'<geom name="goal_marker" type="cylinder" pos="{_vec(layout["goal_position"])} {scene.GOAL_MARKER_Z}" '
                 f'size="{scene.GOAL_MARKER_RADIUS} {scene.FLAT_HALF_HEIGHT}" material="goal" contype="0" conaffinity="0"/>')
    robot, actuators = (_point_robot if spec.robot == "point" else _reacher_robot)(spec)
    nl = "\n    "
    return f"""<mujoco model="{spec.name}">
  <compiler angle="radian"/>
  <option timestep="{spec.timestep}" gravity="0 0 0"/>
  <visual>
    <headlight ambient="0 0 0" diffuse="0 0 0" specular="0 0 0"/>
    <quality shadowsize="0"/>
    <global offwidth="1024" offheight="1024"/>
  </visual>
  <asset>
    {nl.join(materials)}
  </asset>
  <worldbody>
    <camera name="{CAMERA_NAME}" pos="0 0 1" xyaxes="1 0 0 0 1 0" projection="orthographic" fovy="{2 * scene.VIEW_HALF}"/>
    {nl.join(geoms)}
    {robot}
  </worldbody>
  <actuator>
    {actuators}
  </actuator>
</mujoco>
"""


def build_model(spec: TaskSpec, layout: dict[str, np.ndarray]) -> mujoco.MjModel:
    """The compiled model of one task (:func:`build_mjcf`)."""
    return mujoco.MjModel.from_xml_string(build_mjcf(spec, layout))
