"""The limbed point robots (``point_fovg_limbs`` / ``point_vovg_limbs``, ``upn_trl.envs.limbs``): the
appearance bank, the tasks being the plain tasks plus an appearance, limbs that are drawn and never
simulated, the two renderers agreeing on them, and the old tasks' images unchanged to the byte."""
import hashlib
import os

os.environ.setdefault("MUJOCO_GL", "egl")

import mujoco  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
import torch  # noqa: E402
from torchrl.envs.utils import check_env_specs  # noqa: E402

from test_render import classify  # noqa: E402
from upn_trl.envs import expert_rollout, get_task, make_env, render_scenes, sample_layouts, scene  # noqa: E402
from upn_trl.envs.geometry import point_box_distance  # noqa: E402
from upn_trl.envs.layouts import layout_arrays  # noqa: E402
from upn_trl.envs.limbs import (  # noqa: E402
    LIMB_REACH, MAX_LIMBS, MIN_LIMB_GAP, MIN_LIMB_LENGTH, NUM_APPEARANCES, limb_bank, limb_tips)
from upn_trl.envs.mjcf import HIDDEN_GROUP, build_render_model, build_render_spec, build_spec  # noqa: E402
from upn_trl.envs.simulator import TaskSimulator, physics_model  # noqa: E402
from upn_trl.envs.tasks import TaskSpec  # noqa: E402

PLAIN = {"point_fovg_limbs": "point_fovg", "point_vovg_limbs": "point_vovg"}


def _without_appearance(layouts):
    return layouts.exclude("robot_appearance")


# ------------------------------------------------------------------------------ the bank

def test_bank_has_forty_appearances_within_the_ants_size():
    bank = limb_bank()
    assert len(bank) == NUM_APPEARANCES == 40
    assert np.bincount(bank.count, minlength=MAX_LIMBS + 1).tolist() == [8, 8, 8, 8, 8]
    # appearance 0: the ant from above, four legs in an X reaching as far as the ant's
    np.testing.assert_allclose(np.sort(np.mod(bank.angle[0], 2 * np.pi)), np.pi / 4 * np.array([1, 3, 5, 7]))
    np.testing.assert_allclose(bank.length[0] + bank.radius[0], LIMB_REACH)
    assert LIMB_REACH == pytest.approx(1.22 / 15)
    present = bank.present
    assert (bank.length + bank.radius[:, None])[present].max() <= LIMB_REACH + 1e-12
    assert bank.length[present].min() >= MIN_LIMB_LENGTH
    assert (bank.length[~present] == 0).all() and (bank.angle[~present] == 0).all()
    for a in range(len(bank)):
        angles = np.sort(bank.angle[a, : bank.count[a]])
        if len(angles) > 1:
            assert np.diff(np.r_[angles, angles[0] + 2 * np.pi]).min() >= MIN_LIMB_GAP
    assert not bank.radius.flags.writeable


#: sha256 (first 16 hex digits) of the bank's angles, lengths and radii, rounded to 1e-12
BANK_DIGEST = "3df5b3f996efc978"


def test_bank_is_the_same_everywhere():
    """Pinned: stored limbed datasets are rendered from these numbers."""
    bank = limb_bank()
    assert bank.count.tolist() == [4, 3, 1, 2, 0, 0, 4, 2, 4, 3, 0, 1, 3, 0, 2, 2, 3, 0, 4, 2, 4, 3, 4, 1, 2, 1, 2,
                                   1, 4, 3, 4, 0, 2, 1, 3, 1, 1, 0, 3, 0]
    digest = hashlib.sha256(np.concatenate([bank.angle.ravel(), bank.length.ravel(), bank.radius]).round(12).tobytes())
    assert digest.hexdigest()[:16] == BANK_DIGEST


# ------------------------------------------------------------------------------ tasks and layouts

@pytest.mark.parametrize("task", sorted(PLAIN))
def test_limbed_tasks_are_the_plain_tasks_plus_an_appearance(task):
    spec, plain = get_task(task), get_task(PLAIN[task])
    assert spec.limbs and not plain.limbs
    assert TaskSpec(**{**vars(spec), "name": plain.name, "limbs": False}) == plain
    limbed, layouts = sample_layouts(task, "train", 40, seed=1), sample_layouts(plain, "train", 40, seed=1)
    assert (_without_appearance(limbed) == layouts).all()
    appearance = limbed["robot_appearance"]
    assert appearance.dtype == torch.int64 and appearance.shape == (40,)
    assert 0 <= appearance.min() and appearance.max() < NUM_APPEARANCES
    assert len(set(appearance.tolist())) >= 15  # different tasks, different appearances
    assert "robot_appearance" not in layouts.keys()


def test_only_the_point_robot_has_limbs_and_bad_appearances_are_refused():
    reacher = get_task("reacher3_fovg")
    with pytest.raises(ValueError, match="only the point robot has limbed appearances"):
        TaskSpec(**{**vars(reacher), "limbs": True})
    layouts = sample_layouts("point_fovg_limbs", "test", 2, seed=0)
    with pytest.raises(ValueError, match="point_fovg_limbs draws limbed robots: its layouts need 'robot_appearance'"):
        render_scenes("point_fovg_limbs", _without_appearance(layouts), layouts["init_qpos"], 48)
    layouts["robot_appearance"][1] = NUM_APPEARANCES
    for backend in ("opencv", "mujoco"):
        with pytest.raises(ValueError, match=r"robot_appearance must be in \[0, 40\), got 40"):
            render_scenes("point_fovg_limbs", layouts, layouts["init_qpos"], 48, backend=backend)


# ------------------------------------------------------------------------------ old images unchanged

#: sha256 of the OpenCV images of 8 test tasks (start, then goal), computed before the limbs existed
#: (opencv-python 5.1.0); a change here changes every stored dataset's images
OLD_IMAGE_SHA256 = {
    ("point_fovg", 48): "42dbcfc3f23af499d2a78d8564cba86057f6eb06e75f851f4c5e5c0f31f963b9",
    ("point_fovg", 84): "c413063eaa54556691844f1fbcce9ba1b12508dc082b7a85686170424b63b70a",
    ("point_vovg", 84): "53e3843fbb224c5ba247f682049faef513af3b0c63cd8dba5606aac85b729be9",
    ("reacher3_vovg", 84): "bae986876e5969e3141537d0e17b55183f432939f1295d9d96ca722c8aa2ec9e",
}


@pytest.mark.parametrize("task, size", sorted(OLD_IMAGE_SHA256))
def test_old_tasks_render_byte_identically(task, size):
    layouts = sample_layouts(task, "test", 8, seed=0)
    digest = hashlib.sha256()
    for key in ("init_qpos", "goal_qpos"):
        digest.update(render_scenes(task, layouts, layouts[key], size).numpy().tobytes())
    assert digest.hexdigest() == OLD_IMAGE_SHA256[task, size]


def test_old_tasks_mujoco_models_are_unchanged():
    for task in ("point_fovg", "reacher3_vovg"):
        layout = layout_arrays(sample_layouts(task, "test", 1, seed=0), 0)
        assert build_render_spec(get_task(task), layout).to_xml() == build_spec(get_task(task), layout).to_xml()


@pytest.mark.parametrize("backend", ["opencv", "mujoco"])
def test_limbs_change_only_the_pixels_near_the_robot(backend):
    """The limbed tasks' images are the plain tasks' but within the limbs' reach of the robot, and
    those of an appearance without limbs are the plain tasks' to the byte."""
    limbed = sample_layouts("point_fovg_limbs", "test", 40, seed=0)
    plain = sample_layouts("point_fovg", "test", 40, seed=0)
    qpos = limbed["init_qpos"]
    a = render_scenes("point_fovg_limbs", limbed, qpos, 84, backend=backend).numpy()
    b = render_scenes("point_fovg", plain, qpos, 84, backend=backend).numpy()
    axis = (np.arange(84) + 0.5) / 84 * 2 * scene.VIEW_HALF - scene.VIEW_HALF
    x, y = np.meshgrid(axis, -axis)
    no_limbs = limb_bank().count[limbed["robot_appearance"].numpy()] == 0
    assert no_limbs.any() and (~no_limbs).any()
    for i in range(40):
        far = np.hypot(x - qpos[i, 0].item(), y - qpos[i, 1].item()) > LIMB_REACH + 0.02
        assert (a[i][:, far] == b[i][:, far]).all(), i
        assert (a[i] == b[i]).all() == bool(no_limbs[i]), i


# ------------------------------------------------------------------------------ physics and models

def test_limbs_are_not_in_the_physics_model_and_weigh_nothing_where_drawn():
    spec = get_task("point_fovg_limbs")
    layouts = sample_layouts(spec, "test", 40, seed=0)
    appearance = layouts["robot_appearance"]
    i, j = 0, int(np.flatnonzero(appearance.numpy() != appearance[0].item())[0])
    first, other = layout_arrays(layouts, i), layout_arrays(layouts, j)
    # one model for tasks of different appearances (same obstacles), and it is the plain robot's
    model = physics_model(spec, first)
    assert physics_model(spec, other) is model
    plain = physics_model(get_task("point_fovg"), layout_arrays(sample_layouts("point_fovg", "test", 1, seed=0), 0))
    assert model.ngeom == plain.ngeom and model.nbody == plain.nbody
    assert all(not mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g).startswith("limb") for g in range(model.ngeom))
    # the rendering model has them: visual only, massless
    render = build_render_model(spec, first)
    assert render.ngeom == model.ngeom + MAX_LIMBS + 1
    np.testing.assert_allclose(render.body("robot").mass, model.body("robot").mass)
    for k in range(MAX_LIMBS):
        geom = render.geom(f"limb_{k}")
        assert (geom.contype[0], geom.conaffinity[0]) == (0, 0)
    # the same actions move limbed and plain robots alike
    plain_layouts = sample_layouts("point_fovg", "test", 40, seed=0)
    sims = TaskSimulator(spec, layouts), TaskSimulator("point_fovg", plain_layouts)
    actions = np.random.default_rng(0).uniform(-1, 1, (10, 40, 2))
    for action in actions:
        for sim in sims:
            sim.step(action)
    np.testing.assert_array_equal(sims[0].qpos, sims[1].qpos)


def test_render_model_places_the_limbs_of_its_appearance():
    spec = get_task("point_vovg_limbs")
    layouts = sample_layouts(spec, "test", 12, seed=0)
    bank = limb_bank()
    for i in range(12):
        layout = layout_arrays(layouts, i)
        model = build_render_model(spec, layout)
        data = mujoco.MjData(model)
        data.qpos[:] = layout["init_qpos"]
        mujoco.mj_forward(model, data)
        tips, present, radius = limb_tips(layout["robot_appearance"][None], layout["init_qpos"][None].astype(float))
        for k in range(MAX_LIMBS):
            geom = model.geom(f"limb_{k}")
            assert geom.group[0] == (0 if present[0, k] else HIDDEN_GROUP)
            if present[0, k]:
                center = (layout["init_qpos"] + tips[0, k]) / 2
                np.testing.assert_allclose(data.geom(f"limb_{k}").xpos, [*center, scene.LIMB_Z], atol=1e-6)
                length = bank.length[layout["robot_appearance"], k]
                np.testing.assert_allclose(geom.size[:2], [radius[0], length / 2], atol=1e-9)
        np.testing.assert_allclose(data.geom("robot_disc").xpos, [*layout["init_qpos"], scene.ROBOT_DISC_Z], atol=1e-6)


# ------------------------------------------------------------------------------ OpenCV against MuJoCo

def _isolated(layout, reach):
    """The robot's limbs touch no box, wall or disc (where colour blends are ambiguous)."""
    q = layout["init_qpos"]
    discs = [(layout["goal_position"], scene.GOAL_MARKER_RADIUS)]
    discs += list(zip(layout["distractor_position"], layout["distractor_radius"]))
    return (point_box_distance(q, layout["obstacle_center"], layout["obstacle_half_size"]).min() >= reach
            and np.abs(q).max() + reach <= scene.ARENA_HALF
            and all(np.linalg.norm(q - c) >= reach + r for c, r in discs))


@pytest.mark.parametrize("size, part", [(160, "robot"), (320, "limbs")])
def test_opencv_matches_mujoco_on_limbed_robots(size, part):
    """test_render's criterion (IoU >= 0.8 and centroids within 1 px of the pixels at least half
    covered by a colour) on the limbed robot as a whole (disc and limbs) at test_render's 160 px,
    and on its limbs alone at 320 px (at 160 px a limb's visible part is a few pixels: MuJoCo's 4
    anti-aliasing samples a pixel make the half-coverage mask of so small a shape too coarse)."""
    task, n = "point_vovg_limbs", 40
    layouts = sample_layouts(task, "test", n, seed=0)
    reach = LIMB_REACH + 0.02
    bank = limb_bank()
    keep = []
    for i in range(n):
        layout = {k: v.astype(np.float64) for k, v in layout_arrays(layouts, i).items()}
        if _isolated(layout, reach) and (part == "robot" or bank.count[layouts["robot_appearance"][i]] > 0):
            keep.append(i)
    assert len(keep) >= 12
    layouts = layouts[torch.tensor(keep)]
    qpos = layouts["init_qpos"]
    fast = render_scenes(task, layouts, qpos, size, backend="opencv").permute(0, 2, 3, 1).numpy()
    reference = render_scenes(task, layouts, qpos, size, backend="mujoco").permute(0, 2, 3, 1).numpy()
    colors = np.array([scene.ROBOT_COLOR, scene.LIMB_COLOR], dtype=np.float64)
    labels = [1] if part == "limbs" else [0, 1]
    axis = (np.arange(size) + 0.5) / size * 2 * scene.VIEW_HALF - scene.VIEW_HALF
    x, y = np.meshgrid(axis, -axis)
    for i in range(len(keep)):
        near = np.hypot(x - qpos[i, 0].item(), y - qpos[i, 1].item()) < reach
        a = np.isin(classify(fast[i], colors), labels) & near
        b = np.isin(classify(reference[i], colors), labels) & near
        assert a.sum() > 0 and b.sum() > 0, i
        iou = (a & b).sum() / (a | b).sum()
        shift = np.abs(np.argwhere(a).mean(0) - np.argwhere(b).mean(0)).max()
        assert iou >= 0.8, (i, iou)
        assert shift <= 1.0, (i, shift)


# ------------------------------------------------------------------------------ env, images, expert

@pytest.mark.parametrize("task", sorted(PLAIN))
def test_env_specs(task):
    check_env_specs(make_env(task, image_size=48, batch_size=(2,)))


def test_observation_and_goal_image_show_the_tasks_appearance():
    env = make_env("point_vovg_limbs", image_size=84, batch_size=(16,), seed=2)
    start = env.reset()
    layouts = env.layouts
    assert "robot_appearance" in layouts.keys()
    np.testing.assert_array_equal(start["pixels"], render_scenes(env.spec_task, layouts, layouts["init_qpos"], 84))
    goal = render_scenes(env.spec_task, layouts, layouts["goal_qpos"], 84)
    np.testing.assert_array_equal(start["goal_pixels"], goal)
    # another appearance, same task: another goal image wherever one of the two has limbs
    other = layouts.clone()
    other["robot_appearance"] = (other["robot_appearance"] + 1) % NUM_APPEARANCES
    differs = (render_scenes(env.spec_task, other, layouts["goal_qpos"], 84) != goal).flatten(1).any(1)
    count = limb_bank().count
    has_limbs = (count[layouts["robot_appearance"].numpy()] > 0) | (count[other["robot_appearance"].numpy()] > 0)
    np.testing.assert_array_equal(differs.numpy(), has_limbs)
    # the robot driven to its goal looks as the goal image does
    env.sim.replace(np.arange(16), layouts.clone().set("init_qpos", layouts["goal_qpos"].clone()))
    np.testing.assert_array_equal(env._render(), goal)


def test_expert_solves_the_limbed_tasks_as_the_plain_ones():
    limbed = sample_layouts("point_fovg_limbs", "test", 12, seed=5)
    plain = sample_layouts("point_fovg", "test", 12, seed=5)
    a, b = expert_rollout("point_fovg_limbs", limbed, seed=0), expert_rollout("point_fovg", plain, seed=0)
    np.testing.assert_array_equal(a["qpos"], b["qpos"])
    np.testing.assert_array_equal(a["success"], b["success"])
    assert a["success"].float().mean() >= 0.75
    assert (a["layouts", "robot_appearance"] == limbed["robot_appearance"]).all()
