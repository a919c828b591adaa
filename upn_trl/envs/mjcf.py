"""The MuJoCo model of one planar task, built as a ``mujoco.MjSpec``: arena, obstacles,
distractors, goal marker, robot.

One model per task. Walls and obstacle boxes collide with the robot (contype 1 / conaffinity 1
against the robot's contype 2 / conaffinity 1, so reacher links never collide with each other);
the floor, distractors and goal marker collide with nothing. Every material is emissive with the
headlight switched to black, so MuJoCo renders flat colours that match the OpenCV renderer
(:mod:`upn_trl.envs.render`). The ``top`` camera is orthographic and sees
``[-VIEW_HALF, VIEW_HALF]^2``.

The scene and each robot are added by their own function onto a spec, so new robots (an N-link
arm, an ant, a pusher) are composed the same way: a function that adds bodies, joints and
actuators to :func:`build_spec`'s arena. ``spec.to_xml()`` gives the MJCF text.

A limbed point robot's limbs (:mod:`upn_trl.envs.limbs`) are in the model MuJoCo renders
(:func:`build_render_spec`) and not in the one it simulates (:func:`build_spec`): visual-only geoms
on the robot's body, :data:`~upn_trl.envs.limbs.MAX_LIMBS` capsules (those an appearance does
not have in geom group :data:`HIDDEN_GROUP`) under a flat centre disc.
"""
from __future__ import annotations

import functools
import importlib.resources

import mujoco
import numpy as np

from upn_trl.envs import scene
from upn_trl.envs.limbs import MAX_LIMBS, MIN_LIMB_LENGTH, check_appearance, layout_appearance, limb_bank
from upn_trl.envs.tasks import TaskSpec

CAMERA_NAME = "top"

_G = mujoco.mjtGeom
_ROBOT = {"contype": 2, "conaffinity": 1}  # collides with the walls and obstacles only
_SOLID = {"contype": 1, "conaffinity": 1}
_VISUAL = {"contype": 0, "conaffinity": 0}
#: geoms in this group are not drawn: MuJoCo's default visual options show groups 0 to 2 only
HIDDEN_GROUP = 3
#: the contact parameters of a Gymnasium floor that the arena's floor takes over (its friction is 1, 0.1, 0.1)
_FLOOR_CONTACT = ("friction", "solref", "solimp", "margin", "gap")


def add_flat_material(model: mujoco.MjSpec, name: str, color) -> None:
    """An emissive material of RGB uint8 ``color``: rendered flat, whatever the lighting."""
    r, g, b = (int(c) / 255.0 for c in color)
    model.add_material(name=name, rgba=[r, g, b, 1.0], emission=1.0, specular=0.0, shininess=0.0, reflectance=0.0)


def _motor(model: mujoco.MjSpec, name: str, joint: str, gear: float) -> None:
    """A torque / force motor on ``joint``: force = ``gear`` x control, control limited to [-1, 1]."""
    actuator = model.add_actuator(name=name, target=joint, trntype=mujoco.mjtTrn.mjTRN_JOINT)
    actuator.set_to_motor()
    actuator.gear[0] = gear
    actuator.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
    actuator.ctrlrange = [-1.0, 1.0]


def add_arena(model: mujoco.MjSpec, layout: dict[str, np.ndarray]) -> None:
    """Add the floor, walls, obstacle boxes, distractor discs and the goal marker (and their
    materials, with ``robot`` and ``tip``) to ``model``'s world body, at the planar scene's size
    (:mod:`upn_trl.envs.scene`). A larger robot's scene scales these geoms afterwards
    (:mod:`upn_trl.envs.ant_mjcf`)."""
    world = model.worldbody
    for name, color in [("background", scene.BACKGROUND_COLOR), ("wall", scene.WALL_COLOR),
                        ("obstacle", scene.OBSTACLE_COLOR), ("robot", scene.ROBOT_COLOR), ("tip", scene.TIP_COLOR),
                        ("goal", layout["goal_color"])]:
        add_flat_material(model, name, color)
    for i, color in enumerate(layout["distractor_color"]):
        add_flat_material(model, f"distractor_{i}", color)

    v, a, t, h = scene.VIEW_HALF, scene.ARENA_HALF, scene.WALL_THICKNESS, scene.OBSTACLE_HEIGHT / 2
    flat = scene.FLAT_HALF_HEIGHT
    world.add_geom(name="floor", type=_G.mjGEOM_PLANE, size=[2 * v, 2 * v, 0.01], material="background", **_VISUAL)
    walls = [((0, a + t / 2), (a + t, t / 2)), ((0, -a - t / 2), (a + t, t / 2)),
             ((a + t / 2, 0), (t / 2, a)), ((-a - t / 2, 0), (t / 2, a))]
    for i, (center, half) in enumerate(walls):
        world.add_geom(name=f"wall_{i}", type=_G.mjGEOM_BOX, pos=[*center, h], size=[*half, h], material="wall", **_SOLID)
    for i, (center, half) in enumerate(zip(layout["obstacle_center"], layout["obstacle_half_size"])):
        world.add_geom(name=f"obstacle_{i}", type=_G.mjGEOM_BOX, pos=[*map(float, center), h],
                       size=[*map(float, half), h], material="obstacle", **_SOLID)
    for i, (position, radius) in enumerate(zip(layout["distractor_position"], layout["distractor_radius"])):
        world.add_geom(name=f"distractor_{i}", type=_G.mjGEOM_CYLINDER, pos=[*map(float, position), scene.DISTRACTOR_Z],
                       size=[float(radius), flat, 0.0], material=f"distractor_{i}", **_VISUAL)
    world.add_geom(name="goal_marker", type=_G.mjGEOM_CYLINDER,
                   pos=[*map(float, layout["goal_position"]), scene.GOAL_MARKER_Z],
                   size=[scene.GOAL_MARKER_RADIUS, flat, 0.0], material="goal", **_VISUAL)


def _add_point_robot(model: mujoco.MjSpec, spec: TaskSpec) -> None:
    """A 1 kg sphere on two slide joints, a motor on each."""
    body = model.worldbody.add_body(name="robot", pos=[0.0, 0.0, scene.BODY_Z])
    for axis_name, axis in (("x", [1.0, 0.0, 0.0]), ("y", [0.0, 1.0, 0.0])):
        body.add_joint(name=f"slide_{axis_name}", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=axis, damping=spec.damping)
    body.add_geom(name="robot", type=_G.mjGEOM_SPHERE, size=[scene.POINT_RADIUS, 0.0, 0.0], mass=1.0,
                  material="robot", **_ROBOT)
    for axis_name in ("x", "y"):
        _motor(model, f"motor_{axis_name}", f"slide_{axis_name}", spec.gear)


def _add_reacher(model: mujoco.MjSpec, spec: TaskSpec) -> None:
    """A chain of ``spec.num_links`` capsules on hinges about z, from a base disc at the origin,
    with a sphere tip and an ``end_effector`` site at the end of the last link; a motor per hinge."""
    lengths = spec.link_lengths
    model.worldbody.add_geom(name="base", type=_G.mjGEOM_CYLINDER, pos=[0.0, 0.0, scene.BODY_Z - 0.01],
                             size=[scene.BASE_RADIUS, 0.005, 0.0], material="robot", **_VISUAL)
    parent, pos = model.worldbody, [0.0, 0.0, scene.BODY_Z]
    for k, length in enumerate(map(float, lengths)):
        link = parent.add_body(name=f"link_{k}", pos=pos)
        link.add_joint(name=f"hinge_{k}", type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0.0, 0.0, 1.0],
                       damping=spec.damping, armature=0.002)
        link.add_geom(name=f"link_{k}", type=_G.mjGEOM_CAPSULE, fromto=[0.0, 0.0, 0.0, length, 0.0, 0.0],
                      size=[scene.LINK_RADIUS, 0.0, 0.0], material="robot", **_ROBOT)
        parent, pos = link, [length, 0.0, 0.0]
    tip = float(lengths[-1])
    parent.add_geom(name="tip", type=_G.mjGEOM_SPHERE, pos=[tip, 0.0, 0.0], size=[scene.TIP_RADIUS, 0.0, 0.0],
                    material="robot", **_ROBOT)
    # the collision sphere's rim would dip below the last capsule's top in the camera's view, so a
    # flat visual disc on top shows the tip's colour
    parent.add_geom(name="tip_disc", type=_G.mjGEOM_CYLINDER, pos=[tip, 0.0, scene.TIP_RADIUS + 0.005],
                    size=[scene.TIP_RADIUS, scene.FLAT_HALF_HEIGHT, 0.0], material="tip", **_VISUAL)
    parent.add_site(name="end_effector", pos=[tip, 0.0, 0.0])
    for k in range(spec.num_links):
        _motor(model, f"motor_{k}", f"hinge_{k}", spec.gear)


def limb_geom_poses(appearance: int) -> dict[str, np.ndarray]:
    """The limb capsules of one appearance in the robot body's frame: ``pos [MAX_LIMBS, 3]``,
    ``quat [MAX_LIMBS, 4]`` (the capsule's axis, z, along the limb), ``size [MAX_LIMBS, 3]`` (radius,
    half length), ``rbound [MAX_LIMBS]`` and ``group [MAX_LIMBS]`` (0, or :data:`HIDDEN_GROUP` for the
    columns the appearance has no limb in)."""
    bank, a = limb_bank(), int(check_appearance(appearance))
    # a hidden slot keeps a valid capsule: MuJoCo compiles no capsule of length 0
    half = np.where(bank.present[a], bank.length[a], MIN_LIMB_LENGTH) / 2
    angle, radius = bank.angle[a], bank.radius[a]
    direction = np.stack([np.cos(angle), np.sin(angle), np.zeros(MAX_LIMBS)], -1)
    pos = half[:, None] * direction
    pos[:, 2] = scene.LIMB_Z - scene.BODY_Z
    quat = np.zeros((MAX_LIMBS, 4))
    for k in range(MAX_LIMBS):
        mujoco.mju_quatZ2Vec(quat[k], direction[k])
    size = np.stack([np.full(MAX_LIMBS, radius), half, np.zeros(MAX_LIMBS)], -1)
    group = np.where(bank.present[a], 0, HIDDEN_GROUP)
    return {"pos": pos, "quat": quat, "size": size, "rbound": radius + half, "group": group}


def _add_limbs(model: mujoco.MjSpec, appearance: int) -> None:
    """The limbed appearance's visual-only geoms on the point robot's body: :data:`MAX_LIMBS`
    capsules above the obstacles (no collision, no mass), and a flat disc of the robot's colour and
    radius above them, where the camera sees the centre (:data:`~upn_trl.envs.scene.ROBOT_DISC_Z`)."""
    add_flat_material(model, "limb", scene.LIMB_COLOR)
    body = model.body("robot")
    poses = limb_geom_poses(appearance)
    for k in range(MAX_LIMBS):
        body.add_geom(name=f"limb_{k}", type=_G.mjGEOM_CAPSULE, pos=poses["pos"][k], quat=poses["quat"][k],
                      size=poses["size"][k], group=int(poses["group"][k]), mass=0.0, material="limb", **_VISUAL)
    body.add_geom(name="robot_disc", type=_G.mjGEOM_CYLINDER, pos=[0.0, 0.0, scene.ROBOT_DISC_Z - scene.BODY_Z],
                  size=[scene.POINT_RADIUS, scene.FLAT_HALF_HEIGHT, 0.0], mass=0.0, material="robot", **_VISUAL)


def add_flat_top_view(model: mujoco.MjSpec, view_half: float, camera_height: float) -> None:
    """Flat colours (no headlight, no shadows) and the orthographic ``top`` camera over
    ``[-view_half, view_half]^2``, at ``camera_height`` (above everything in the scene)."""
    model.visual.headlight.ambient = [0.0, 0.0, 0.0]
    model.visual.headlight.diffuse = [0.0, 0.0, 0.0]
    model.visual.headlight.specular = [0.0, 0.0, 0.0]
    model.visual.quality.shadowsize = 0
    model.visual.global_.offwidth = 1024
    model.visual.global_.offheight = 1024
    # looking straight down (the identity orientation: image x along world x, image y along world y)
    model.worldbody.add_camera(name=CAMERA_NAME, pos=[0.0, 0.0, camera_height], fovy=2 * view_half,
                               proj=mujoco.mjtProjection.mjPROJ_ORTHOGRAPHIC)


@functools.lru_cache(maxsize=None)
def gymnasium_asset(filename: str) -> str:
    """The text of Gymnasium's ``envs/mujoco/assets/<filename>`` (MJCF: XML, nothing executes),
    read from the installed package: the robots Gymnasium ships are used as they are, not copied."""
    try:
        package = importlib.resources.files("gymnasium")
    except ModuleNotFoundError:
        raise ModuleNotFoundError(f"this task reads Gymnasium's {filename}: pip install gymnasium==1.4.0") from None
    return package.joinpath("envs", "mujoco", "assets", filename).read_text()


def scale_world_geoms(model: mujoco.MjSpec, factor: float) -> None:
    """Scale the positions and sizes of every world geom (the arena) by ``factor``, heights included."""
    for geom in model.worldbody.geoms:
        geom.pos = np.asarray(geom.pos) * factor
        geom.size = np.asarray(geom.size) * factor


def gymnasium_robot_in_arena(filename: str, layout: dict[str, np.ndarray], name: str, scale: float) -> mujoco.MjSpec:
    """Gymnasium's robot ``filename`` (``ant.xml``, ``humanoid.xml``) in the point robot's arena,
    scaled by ``scale``: its bodies, joints, actuators, defaults and options stay; its floor and
    light go. The arena is :func:`add_arena`'s at the point robot's size, then scaled (positions and
    sizes of every world geom, heights included), under the flat ``top`` view. The arena's floor
    collides with the robot, as Gymnasium's did, and takes its contact parameters (friction,
    solver settings, margin, condim), which are not MuJoCo's defaults."""
    model = mujoco.MjSpec.from_string(gymnasium_asset(filename))
    model.modelname = name
    gym_floor = model.geom("floor")
    contact = {key: np.array(getattr(gym_floor, key)) for key in _FLOOR_CONTACT}
    contact["condim"] = gym_floor.condim
    for element in [*model.worldbody.geoms, *model.worldbody.lights]:  # Gymnasium's floor and light
        model.delete(element)
    add_flat_top_view(model, scene.VIEW_HALF * scale, camera_height=scale)
    add_arena(model, layout)
    scale_world_geoms(model, scale)
    floor = model.geom("floor")
    floor.contype, floor.conaffinity = 1, 1
    for key, value in contact.items():
        setattr(floor, key, value)
    return model


_ROBOTS = {"point": _add_point_robot, "reacher": _add_reacher}


def build_spec(spec: TaskSpec, layout: dict[str, np.ndarray]) -> mujoco.MjSpec:
    """The (uncompiled) model of one task.

    Args:
        spec: the task distribution.
        layout: one task's layout as numpy arrays (a row of :func:`~upn_trl.envs.layouts.sample_layouts`,
            see :func:`~upn_trl.envs.layouts.layout_arrays`).

    Returns:
        the ``mujoco.MjSpec``; ``.compile()`` gives the ``MjModel``, ``.to_xml()`` the MJCF.
    """
    model = mujoco.MjSpec()
    model.modelname = spec.name
    model.compiler.degree = False  # angles in radians
    model.option.timestep = spec.timestep
    model.option.gravity = [0.0, 0.0, 0.0]
    add_flat_top_view(model, scene.VIEW_HALF, camera_height=1.0)
    add_arena(model, layout)
    _ROBOTS[spec.robot](model, spec)
    return model


def build_model(spec: TaskSpec, layout: dict[str, np.ndarray]) -> mujoco.MjModel:
    """The compiled model of one task (:func:`build_spec`)."""
    return build_spec(spec, layout).compile()


def build_render_spec(spec: TaskSpec, layout: dict[str, np.ndarray]) -> mujoco.MjSpec:
    """The model MuJoCo's renderer draws one task with: :func:`build_spec`'s, plus a limbed task's
    limbs (the layout's ``robot_appearance``); the same model for every other task.

    Examples:
        >>> from upn_trl.envs.layouts import layout_arrays, sample_layouts
        >>> from upn_trl.envs.tasks import get_task
        >>> layout = layout_arrays(sample_layouts("point_fovg_limbs", "test", 1, seed=0), 0)
        >>> model = build_render_spec(get_task("point_fovg_limbs"), layout).compile()
        >>> int(model.geom("limb_0").contype[0]), float(model.body("robot").mass[0])
        (0, 1.0)
    """
    model = build_spec(spec, layout)
    if spec.limbs:
        _add_limbs(model, int(layout_appearance(layout, spec.name)))
    return model


def build_render_model(spec: TaskSpec, layout: dict[str, np.ndarray]) -> mujoco.MjModel:
    """The compiled :func:`build_render_spec`."""
    return build_render_spec(spec, layout).compile()
