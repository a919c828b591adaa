"""The compiled MuJoCo model of each task family has the bodies, geoms, sizes, contacts, actuators
and timestep that ``upn_trl.envs.scene`` and the task spec say, computed here from those numbers."""
import mujoco
import numpy as np
import pytest

from upn_trl.envs import get_task, sample_layouts, scene
from upn_trl.envs.mjcf import CAMERA_NAME, build_model
from upn_trl.envs.layouts import layout_arrays

TASKS = ["point_fovg", "point_vovg", "reacher3_fovg", "reacher3_vovg", "reacher4_fovg", "reacher5_vovg",
         "reacher3_hard_vg"]
TOL = 1e-6  # layout values are float32


def _check_geom(model, name, *, type, pos, size, material, collides):
    geom = model.geom(name)
    assert geom.type[0] == type, name
    np.testing.assert_allclose(geom.pos, pos, atol=TOL, err_msg=name)
    np.testing.assert_allclose(geom.size, size, atol=TOL, err_msg=name)
    assert model.material(int(geom.matid[0])).name == material, name
    contype, conaffinity = collides
    assert (geom.contype[0], geom.conaffinity[0]) == (contype, conaffinity), name


def _check_material(model, name, color):
    material = model.material(name)
    np.testing.assert_allclose(material.rgba, [*(np.asarray(color) / 255.0), 1.0], atol=TOL, err_msg=name)
    assert material.emission[0] == 1 and material.specular[0] == 0 and material.shininess[0] == 0
    assert material.reflectance[0] == 0


@pytest.mark.parametrize("task", TASKS)
def test_compiled_model_matches_the_scene_and_the_task(task):
    spec = get_task(task)
    layout = layout_arrays(sample_layouts(task, "test", 1, seed=3), 0)
    model = build_model(spec, layout)
    G = mujoco.mjtGeom

    # sizes, physics options
    assert (model.nq, model.nv, model.nu) == (spec.nq, spec.nv, spec.action_dim)
    assert model.opt.timestep == spec.timestep and np.all(model.opt.gravity == 0)
    np.testing.assert_allclose(model.vis.headlight.ambient, 0)
    np.testing.assert_allclose(model.vis.headlight.diffuse, 0)
    np.testing.assert_allclose(model.vis.headlight.specular, 0)
    assert model.vis.quality.shadowsize == 0 and model.vis.global_.offwidth == 1024 and model.vis.global_.offheight == 1024

    # the camera: orthographic, straight down, seeing [-VIEW_HALF, VIEW_HALF]^2
    camera = model.camera(CAMERA_NAME)
    np.testing.assert_allclose(camera.pos, [0, 0, 1])
    np.testing.assert_allclose(camera.quat, [1, 0, 0, 0])
    assert model.cam_projection[camera.id] == mujoco.mjtProjection.mjPROJ_ORTHOGRAPHIC
    assert camera.fovy[0] == pytest.approx(2 * scene.VIEW_HALF)

    # materials
    for name, color in [("background", scene.BACKGROUND_COLOR), ("wall", scene.WALL_COLOR),
                        ("obstacle", scene.OBSTACLE_COLOR), ("robot", scene.ROBOT_COLOR), ("tip", scene.TIP_COLOR),
                        ("goal", layout["goal_color"])]:
        _check_material(model, name, color)
    for i, color in enumerate(layout["distractor_color"]):
        _check_material(model, f"distractor_{i}", color)

    # the scene: floor, walls, obstacles (these collide with the robot), distractors, goal marker
    v, a, t, h = scene.VIEW_HALF, scene.ARENA_HALF, scene.WALL_THICKNESS, scene.OBSTACLE_HEIGHT / 2
    flat = scene.FLAT_HALF_HEIGHT
    _check_geom(model, "floor", type=G.mjGEOM_PLANE, pos=[0, 0, 0], size=[2 * v, 2 * v, 0.01], material="background",
                collides=(0, 0))
    walls = [([0, a + t / 2], [a + t, t / 2]), ([0, -a - t / 2], [a + t, t / 2]),
             ([a + t / 2, 0], [t / 2, a]), ([-a - t / 2, 0], [t / 2, a])]
    for i, (center, half) in enumerate(walls):
        _check_geom(model, f"wall_{i}", type=G.mjGEOM_BOX, pos=[*center, h], size=[*half, h], material="wall",
                    collides=(1, 1))
    assert len(layout["obstacle_center"]) == spec.num_obstacles
    for i, (center, half) in enumerate(zip(layout["obstacle_center"], layout["obstacle_half_size"])):
        _check_geom(model, f"obstacle_{i}", type=G.mjGEOM_BOX, pos=[*center, h], size=[*half, h], material="obstacle",
                    collides=(1, 1))
    assert len(layout["distractor_position"]) == spec.num_distractors
    for i, (position, radius) in enumerate(zip(layout["distractor_position"], layout["distractor_radius"])):
        _check_geom(model, f"distractor_{i}", type=G.mjGEOM_CYLINDER, pos=[*position, scene.DISTRACTOR_Z],
                    size=[radius, flat, 0], material=f"distractor_{i}", collides=(0, 0))
    _check_geom(model, "goal_marker", type=G.mjGEOM_CYLINDER, pos=[*layout["goal_position"], scene.GOAL_MARKER_Z],
                size=[scene.GOAL_MARKER_RADIUS, flat, 0], material="goal", collides=(0, 0))

    # actuators: one motor per joint, gear spec.gear, controls limited to [-1, 1]
    joints = ["slide_x", "slide_y"] if spec.robot == "point" else [f"hinge_{k}" for k in range(spec.num_links)]
    assert model.njnt == len(joints)
    for k, joint in enumerate(joints):
        actuator = model.actuator(f"motor_{'xy'[k] if spec.robot == 'point' else k}")
        assert actuator.trntype[0] == mujoco.mjtTrn.mjTRN_JOINT and model.joint(int(actuator.trnid[0])).name == joint
        np.testing.assert_allclose(actuator.gear, [spec.gear, 0, 0, 0, 0, 0])
        assert actuator.ctrllimited[0] == 1 and list(actuator.ctrlrange) == [-1, 1]
        assert actuator.gaintype[0] == mujoco.mjtGain.mjGAIN_FIXED and actuator.gainprm[0] == 1
        assert actuator.biastype[0] == mujoco.mjtBias.mjBIAS_NONE and actuator.dyntype[0] == mujoco.mjtDyn.mjDYN_NONE
        assert model.joint(joint).damping[0] == spec.damping

    # the robot
    if spec.robot == "point":
        body = model.body("robot")
        np.testing.assert_allclose(body.pos, [0, 0, scene.BODY_Z])
        assert body.mass[0] == pytest.approx(1.0)
        for joint, axis in (("slide_x", [1, 0, 0]), ("slide_y", [0, 1, 0])):
            assert model.joint(joint).type[0] == mujoco.mjtJoint.mjJNT_SLIDE and model.joint(joint).bodyid[0] == body.id
            np.testing.assert_allclose(model.joint(joint).axis, axis)
        _check_geom(model, "robot", type=G.mjGEOM_SPHERE, pos=[0, 0, 0], size=[scene.POINT_RADIUS, 0, 0],
                    material="robot", collides=(2, 1))
        assert model.nbody == 2 and model.nsite == 0
    else:
        lengths = spec.link_lengths
        _check_geom(model, "base", type=G.mjGEOM_CYLINDER, pos=[0, 0, scene.BODY_Z - 0.01],
                    size=[scene.BASE_RADIUS, 0.005, 0], material="robot", collides=(0, 0))
        r = scene.LINK_RADIUS
        for k, length in enumerate(lengths):
            body = model.body(f"link_{k}")
            assert body.parentid[0] == (0 if k == 0 else model.body(f"link_{k - 1}").id)
            np.testing.assert_allclose(body.pos, [0, 0, scene.BODY_Z] if k == 0 else [lengths[k - 1], 0, 0])
            joint = model.joint(f"hinge_{k}")
            assert joint.type[0] == mujoco.mjtJoint.mjJNT_HINGE and joint.bodyid[0] == body.id
            np.testing.assert_allclose(joint.axis, [0, 0, 1])
            assert joint.armature[0] == pytest.approx(0.002)
            # a capsule from the joint to the next one: centred half-way, half-length L/2
            _check_geom(model, f"link_{k}", type=G.mjGEOM_CAPSULE, pos=[length / 2, 0, 0], size=[r, length / 2, 0],
                        material="robot", collides=(2, 1))
            capsule_mass = 1000.0 * (np.pi * r ** 2 * length + 4 / 3 * np.pi * r ** 3)  # MuJoCo's default density
            tip_sphere = 4 / 3 * np.pi * scene.TIP_RADIUS ** 3
            tip_disc = np.pi * scene.TIP_RADIUS ** 2 * 2 * flat  # visual only, but it has mass too
            tip_mass = 1000.0 * (tip_sphere + tip_disc) if k == len(lengths) - 1 else 0.0
            assert body.mass[0] == pytest.approx(capsule_mass + tip_mass, rel=1e-6)
        last = model.body(f"link_{len(lengths) - 1}").id
        _check_geom(model, "tip", type=G.mjGEOM_SPHERE, pos=[lengths[-1], 0, 0], size=[scene.TIP_RADIUS, 0, 0],
                    material="robot", collides=(2, 1))
        _check_geom(model, "tip_disc", type=G.mjGEOM_CYLINDER, pos=[lengths[-1], 0, scene.TIP_RADIUS + 0.005],
                    size=[scene.TIP_RADIUS, flat, 0], material="tip", collides=(0, 0))
        assert model.geom("tip").bodyid[0] == last and model.site("end_effector").bodyid[0] == last
        np.testing.assert_allclose(model.site("end_effector").pos, [lengths[-1], 0, 0])
        assert model.nbody == 1 + spec.num_links and model.nsite == 1

    # nothing else: the geoms named above are all there are
    robot_geoms = 1 if spec.robot == "point" else 1 + spec.num_links + 2
    assert model.ngeom == 1 + 4 + spec.num_obstacles + spec.num_distractors + 1 + robot_geoms
