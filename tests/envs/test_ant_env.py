"""AntPointArenaEnv: specs, seeding, the image following the torso, falls, the two renderers, the
goal image, Gymnasium's physics kept, and how users reach it (``make_env``, ``env=ant_point_arena``)."""
import os

os.environ.setdefault("MUJOCO_GL", "egl")

import mujoco  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
import torch  # noqa: E402
from hydra import compose, initialize_config_dir  # noqa: E402
from torchrl.envs.utils import check_env_specs  # noqa: E402

from test_render import classify  # noqa: E402  (the planar renderers' agreement measure, same directory)
from upn_trl.config_checks.entry_points import validate_train_rl_config  # noqa: E402
from upn_trl.config_path import config_dir  # noqa: E402
from upn_trl.envs import AntPointArenaEnv, make_env, render_scenes, scene  # noqa: E402
from upn_trl.envs.ant_mjcf import ant_xml, build_ant_model  # noqa: E402
from upn_trl.envs.ant_render import render_ant_scenes  # noqa: E402
from upn_trl.envs.ant_simulator import healthy  # noqa: E402
from upn_trl.envs.ant_tasks import ARENA_SCALE, HEALTHY_Z_RANGE, SUCCESS_DISTANCE, get_ant_task  # noqa: E402
from upn_trl.envs.layouts import layout_arrays, sample_layouts  # noqa: E402
from upn_trl.envs.render import world_to_pixel  # noqa: E402

SIZE = 48


def _mask(image: torch.Tensor, layout, name: str) -> np.ndarray:
    """Pixels of ``image [3, H, W]`` at least half covered by the colour of ``name`` (``"robot"``,
    ``"legs"``, ...), told apart from every other colour of the task's scene (``layout``: one row of
    the layouts)."""
    colors = {"wall": scene.WALL_COLOR, "obstacle": scene.OBSTACLE_COLOR, "robot": scene.ROBOT_COLOR,
              "legs": scene.ANT_LEG_COLOR, "goal": tuple(layout["goal_color"].tolist())}
    colors.update({f"distractor_{k}": tuple(c) for k, c in enumerate(layout["distractor_color"].tolist())})
    labels = classify(image.permute(1, 2, 0).numpy(), np.array(list(colors.values()), dtype=np.float64))
    return labels == list(colors).index(name)


def _centroid(image: torch.Tensor, layout, name: str = "robot") -> np.ndarray:
    """(u, v) pixel centroid of :func:`_mask`."""
    rows, cols = np.nonzero(_mask(image, layout, name))
    assert len(rows), f"no {name} in the image"
    return np.array([cols.mean(), rows.mean()])


def _torso_pixel(xy: np.ndarray, size: int) -> np.ndarray:
    return world_to_pixel(np.asarray(xy, np.float64) / ARENA_SCALE, size)


@pytest.mark.parametrize("task, batch_size", [("ant_fovg", (2,)), ("ant_vovg", ())])
def test_check_env_specs(task, batch_size):
    env = make_env(task, seed=0, image_size=SIZE, batch_size=batch_size)
    assert isinstance(env, AntPointArenaEnv)
    check_env_specs(env)
    td = env.rollout(3, break_when_any_done=False)
    b = tuple(batch_size)
    assert td["next", "pixels"].shape == (*b, 3, 3, SIZE, SIZE) and td["next", "pixels"].dtype == torch.uint8
    assert td["next", "joint_state"].shape == (*b, 3, 29) and td["action"].shape == (*b, 3, 8)
    assert torch.allclose(td["next", "reward"], -td["next", "goal_distance"])
    assert env.max_episode_steps == 1500


def test_no_pixels_renders_nothing():
    env = make_env("ant_fovg", seed=0, image_size=SIZE, batch_size=(2,), pixels=False)
    check_env_specs(env)
    td = env.rollout(2)
    assert "pixels" not in td.keys() and "goal_pixels" not in td.keys() and env._goal_pixels is None
    assert td["next", "joint_state"].shape == (2, 2, 29)


def test_joint_state_shows_where_the_ant_is():
    """The starts vary, so the policy's joint state carries the torso's x, y: its distance to the goal
    is the env's goal_distance."""
    env = make_env("ant_fovg", seed=0, image_size=SIZE, batch_size=(4,), pixels=False)
    td = env.rollout(3, break_when_any_done=False)
    position = td["next", "joint_state"][..., :2]
    assert position[:, 0].std(0).min() > 1.0  # four starts spread over the 15 m arena
    distance = torch.linalg.norm(td["next", "goal_position"] - position, dim=-1, keepdim=True)
    assert torch.allclose(distance, td["next", "goal_distance"], atol=1e-4)


def test_seed_gives_same_tasks_and_trajectories():
    actions = torch.from_numpy(np.random.default_rng(0).uniform(-1, 1, (6, 2, 8))).float()

    def run(seed):
        env = make_env("ant_fovg", seed=seed, image_size=SIZE, batch_size=(2,))
        steps = [env.reset()]
        for action in actions:
            steps.append(env.step(steps[-1].set("action", action))["next"])
        return env, torch.stack([s["joint_state"] for s in steps]), torch.stack([s["pixels"] for s in steps])

    env_a, states_a, pixels_a = run(3)
    env_b, states_b, pixels_b = run(3)
    env_c, states_c, _ = run(4)
    assert torch.equal(states_a, states_b) and torch.equal(pixels_a, pixels_b)
    assert torch.equal(env_a.layouts["goal_position"], env_b.layouts["goal_position"])
    assert not torch.allclose(env_a.layouts["init_qpos"], env_c.layouts["init_qpos"])
    assert not torch.allclose(states_a, states_c)
    assert (states_a[-1] != states_a[0]).any()  # the ant did move


def test_image_follows_the_torso():
    size = 160
    env = make_env("ant_fovg", seed=0, image_size=size, batch_size=())
    td = env.reset()
    qpos = env.sim.qpos[0]
    before = td["pixels"]
    assert np.abs(_centroid(before, env.layouts[0]) - _torso_pixel(qpos[:2], size)).max() <= 0.5
    moved = qpos.copy()
    moved[:2] += (2.0, -1.5)  # metres: 0.13 / -0.1 point-metres, 20 / -15 px at 160 px
    env.sim.set_state(0, moved, env.sim.qvel[0])
    after = env.step(td.set("action", torch.zeros(8)))["next", "pixels"]
    torso = env.sim.qpos[0, :2]
    assert np.abs(_centroid(after, env.layouts[0]) - _torso_pixel(torso, size)).max() <= 0.5
    # the image changed around the old and the new place of the ant, and nowhere else
    changed = (before != after).any(0).numpy()
    axis = ((np.arange(size) + 0.5) / size * 2 - 1) * scene.VIEW_HALF * ARENA_SCALE
    x, y = np.meshgrid(axis, -axis)
    near = lambda xy, r: np.hypot(x - xy[0], y - xy[1]) < r  # noqa: E731
    assert changed[near(qpos[:2], 0.3)].mean() > 0.5 and changed[near(torso, 0.3)].mean() > 0.5
    assert not changed[~near(qpos[:2], 1.6) & ~near(torso, 1.6)].any()


def test_falls_terminate(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # MuJoCo logs the blow-up below to MUJOCO_LOG.TXT in the working directory
    env = make_env("ant_fovg", seed=0, image_size=SIZE, batch_size=(3,), max_episode_steps=50)
    td = env.reset()
    qpos = env.sim.qpos
    upside_down_high = qpos[1].copy()
    upside_down_high[2], upside_down_high[3:7] = 1.6, (0.0, 1.0, 0.0, 0.0)  # flipped, thrown above the range
    env.sim.set_state(1, upside_down_high, np.zeros(14))
    env.sim.set_state(2, qpos[2], np.full(14, np.nan))  # a blown-up simulation
    out = env.step(td.set("action", torch.zeros(3, 8)))["next"]
    assert out["terminated"].squeeze(-1).tolist() == [False, True, True]
    assert torch.equal(out["done"], out["terminated"]) and not out["truncated"].any()
    assert all(torch.isfinite(value).all() for value in out.values() if value.is_floating_point())
    assert out["joint_state"][1, 2] > HEALTHY_Z_RANGE[1]  # x, y, then the torso's height
    # the torso's sphere (0.25 m) keeps it above 0.2 m on the floor, so the low end is checked on states
    standing = qpos[0]
    heights = [0.19, 0.2, 1.0, 1.01]
    states = np.stack([np.r_[standing[:2], z, standing[3:]] for z in [*heights, np.nan]])
    assert healthy(states, np.zeros((5, 14))).tolist() == [False, True, True, False, False]
    # a standing ant with its motors off stays in the healthy range, episode-long, until truncated
    env = make_env("ant_fovg", seed=0, image_size=SIZE, batch_size=(2,), max_episode_steps=20, pixels=False)
    motors_off = lambda td: td.set("action", torch.zeros(2, 8))  # noqa: E731  (random actions can flip it)
    rollout = env.rollout(25, motors_off, break_when_any_done=True)
    assert rollout.shape == (2, 20) and not rollout["next", "terminated"].any()
    assert rollout["next", "truncated"][:, -1].all() and not rollout["next", "done"][:, :-1].any()
    z = rollout["next", "joint_state"][..., 2]
    assert (z > HEALTHY_Z_RANGE[0]).all() and (z < HEALTHY_Z_RANGE[1]).all()


def test_success_and_distance_in_metres():
    env = make_env("ant_fovg", seed=0, image_size=SIZE, batch_size=(2,), pixels=False)
    td = env.reset()
    goal = env.layouts["goal_position"].numpy().astype(np.float64) * ARENA_SCALE
    assert np.allclose(td["goal_position"].numpy(), goal, atol=1e-5)
    assert np.allclose(td["goal_distance"].numpy()[:, 0], np.linalg.norm(env.sim.qpos[:, :2] - goal, axis=-1), atol=1e-4)
    assert not td["success"].any() and (td["goal_distance"] > 2.0).all()  # tasks start >= 0.35 point-m apart
    at_goal = env.sim.qpos[0].copy()
    at_goal[:2] = goal[0] + (SUCCESS_DISTANCE * 0.5, 0.0)
    env.sim.set_state(0, at_goal, np.zeros(14))
    out = env.step(td.set("action", torch.zeros(2, 8)))["next"]
    assert out["success"].squeeze(-1).tolist() == [True, False]
    assert out["goal_distance"][0, 0] < SUCCESS_DISTANCE and torch.equal(out["reward"], -out["goal_distance"])


def test_goal_image_is_the_point_robot_at_the_goal():
    size = 160
    env = make_env("ant_fovg", seed=1, image_size=size, batch_size=(2,))
    td = env.reset()
    expected = render_scenes("point_fovg", env.layouts, env.layouts["goal_qpos"], size)
    assert torch.equal(td["goal_pixels"], expected)
    for b in range(2):
        goal = env.layouts["goal_position"][b].numpy()
        layout = env.layouts[b]
        assert np.abs(_centroid(td["goal_pixels"][b], layout) - world_to_pixel(goal, size)).max() <= 0.5
        # the observation shows the ant (legs around its torso) where the goal image shows the point
        torso = _torso_pixel(env.sim.qpos[b, :2], size)
        rows, cols = np.nonzero(_mask(td["pixels"][b], layout, "legs"))
        assert (np.hypot(cols - torso[0], rows - torso[1]) < 1.3 / ARENA_SCALE * size / (2 * scene.VIEW_HALF)).sum() > 20
        assert np.abs(_centroid(td["pixels"][b], layout) - torso).max() <= 0.5


@pytest.mark.parametrize("task", ["ant_fovg", "ant_fovg_true_size"])  # torso marker / the torso itself
def test_opencv_matches_mujoco(task):
    """The planar renderers' measure (tests/envs/test_render.py): per object colour, IoU of the
    pixels at least half covered and the shift of their centroids. The arena is checked at that
    test's 160 px; the ant at 480 px, since at 84 px its legs are under a pixel wide (at 480 px the
    torso is 7 px and a leg 2.3 px in radius; the planar obstacles themselves are 0.95 px apart there)."""
    spec = get_ant_task(task)
    env = make_env(spec.name, seed=2, image_size=SIZE, batch_size=(4,), pixels=False)
    td = env.reset()
    rng = np.random.default_rng(0)
    for _ in range(12):  # settled, two of them with their legs in motion
        td = env.step(td.set("action", torch.from_numpy(rng.uniform(-0.6, 0.6, (4, 8)) * [[0], [0], [1], [1]]).float()))
        td = td["next"]
    assert env.sim.healthy.all()
    qpos = env.sim.qpos
    results = []
    for size, checked in ((160, ("wall", "obstacle")), (480, ("torso", "legs"))):
        fast = render_ant_scenes(spec, env.layouts, qpos, size, backend="opencv").permute(0, 2, 3, 1).numpy()
        reference = render_ant_scenes(spec, env.layouts, qpos, size, backend="mujoco").permute(0, 2, 3, 1).numpy()
        axis = ((np.arange(size) + 0.5) / size * 2 - 1) * scene.VIEW_HALF * ARENA_SCALE
        x, y = np.meshgrid(axis, -axis)
        for b in range(4):
            layout = env.layouts[b]
            objects = {"wall": scene.WALL_COLOR, "obstacle": scene.OBSTACLE_COLOR, "torso": scene.ROBOT_COLOR,
                       "legs": scene.ANT_LEG_COLOR, "goal": tuple(layout["goal_color"].tolist())}
            objects.update({f"distractor_{k}": tuple(c) for k, c in enumerate(layout["distractor_color"].tolist())})
            colors = np.array(list(objects.values()), dtype=np.float64)
            labels_fast, labels_ref = classify(fast[b], colors), classify(reference[b], colors)
            near_ant = np.hypot(x - qpos[b, 0], y - qpos[b, 1]) < 1.5  # metres: the ant and its legs
            for name in checked:  # the discs are checked by tests/envs/test_render.py
                j = list(objects).index(name)
                a, r = labels_fast == j, labels_ref == j
                if name in ("torso", "legs"):
                    a, r = a & near_ant, r & near_ant
                assert a.sum() > 0 and r.sum() > 0, (b, name)
                iou = (a & r).sum() / (a | r).sum()
                shift = np.abs(np.argwhere(a).mean(0) - np.argwhere(r).mean(0)).max()
                results.append((b, name, round(float(iou), 3), round(float(shift), 3)))
    print(results)
    for b, name, iou, shift in results:
        assert iou >= 0.8 and shift <= 1.0, (b, name, iou, shift)


def test_torso_marker_is_the_point_robots_disc_and_only_an_image():
    """ant_fovg draws the torso as the point robot's disc over the legs; ant_fovg_true_size at its own
    0.25 m. Same tasks, same physics: the images differ only around the torso."""
    marked, true_size = (make_env(task, seed=3, image_size=84, batch_size=(3,)) for task in ("ant_fovg", "ant_fovg_true_size"))
    a, b = marked.reset(), true_size.reset()
    assert np.array_equal(marked.sim.qpos, true_size.sim.qpos)
    torch.testing.assert_close(a["goal_pixels"], b["goal_pixels"])
    point_disc = np.pi * (scene.POINT_RADIUS * 84 / (2 * scene.VIEW_HALF)) ** 2  # pixels
    for n in range(3):
        layout = marked.layouts[n]
        torso = _torso_pixel(marked.sim.qpos[n, :2], 84)
        assert abs(_mask(a["pixels"][n], layout, "robot").sum() - point_disc) <= 0.35 * point_disc
        assert _mask(b["pixels"][n], layout, "robot").sum() < 0.3 * point_disc
        assert np.abs(_centroid(a["pixels"][n], layout) - torso).max() <= 0.5
        rows, cols = np.nonzero((a["pixels"][n] != b["pixels"][n]).any(0).numpy())
        assert len(rows) and np.hypot(cols + 0.5 - torso[0], rows + 0.5 - torso[1]).max() <= 5.0


def test_long_horizon_ant_has_far_goals_behind_obstacles():
    from upn_trl.envs.geometry import segments_hit_boxes

    env = make_env("ant_long", seed=1, image_size=SIZE, batch_size=(8,), pixels=False)
    env.reset()
    assert env.max_episode_steps == 8000
    layouts = env.layouts
    start, goal = layouts["init_qpos"].numpy(), layouts["goal_qpos"].numpy()
    distance = np.linalg.norm(goal - start, axis=-1) * ARENA_SCALE
    assert (distance > 10.5).all() and (distance < 18.0).all()
    assert layouts["blocked"].all()
    assert segments_hit_boxes(start, goal, layouts["obstacle_center"][0].numpy(),
                              layouts["obstacle_half_size"][0].numpy(), 0.0).any(-1).all()
    # the plain ant's tasks from the same stream are nearer
    plain = sample_layouts(get_ant_task("ant_fovg").layout_spec, "test", 8, seed=1)
    assert np.median(np.linalg.norm((plain["goal_qpos"] - plain["init_qpos"]).numpy(), axis=-1)) * ARENA_SCALE < 10.5


def test_physics_is_gymnasiums_ant():
    """Away from the walls, the ant in the arena moves as Gymnasium's ant.xml alone does."""
    spec = get_ant_task("ant_fovg")
    layout = layout_arrays(sample_layouts(spec.layout_spec, "test", 1, seed=0), 0)
    ours, gym = build_ant_model(layout), mujoco.MjModel.from_xml_string(ant_xml())
    assert ours.opt.timestep == gym.opt.timestep == 0.01 and ours.opt.integrator == gym.opt.integrator
    assert np.array_equal(ours.actuator_gear, gym.actuator_gear) and ours.actuator_gear[0, 0] == 150
    data_ours, data_gym = mujoco.MjData(ours), mujoco.MjData(gym)
    rng = np.random.default_rng(0)
    start = layout["init_qpos"].astype(np.float64) * ARENA_SCALE
    data_gym.qpos[:] = gym.qpos0 + rng.uniform(-0.1, 0.1, 15)
    data_ours.qpos[:] = data_gym.qpos
    data_ours.qpos[:2] += start
    for _ in range(30):
        data_ours.ctrl[:] = data_gym.ctrl[:] = rng.uniform(-0.5, 0.5, 8)
        mujoco.mj_step(ours, data_ours, 5)
        mujoco.mj_step(gym, data_gym, 5)
    moved = data_ours.qpos.copy()
    moved[:2] -= start
    np.testing.assert_allclose(moved, data_gym.qpos, atol=1e-9)
    assert np.abs(data_gym.qpos[:2] - gym.qpos0[:2]).max() > 0.05  # it walked, so the check means something


def test_partial_reset_redraws_only_the_masked_tasks():
    env = make_env("ant_vovg", seed=0, image_size=SIZE, batch_size=(3,), pixels=False)
    td = env.reset()
    env.step(td.set("action", torch.zeros(3, 8)))
    layouts, qpos = env.layouts.clone(), env.sim.qpos
    env.reset(td.set("_reset", torch.tensor([[False], [True], [False]])))
    for b in (0, 2):
        assert torch.equal(env.layouts[b]["init_qpos"], layouts[b]["init_qpos"])
        assert np.array_equal(env.sim.qpos[b], qpos[b])
    assert not torch.equal(env.layouts[1]["obstacle_center"], layouts[1]["obstacle_center"])
    start = env.layouts[1]["init_qpos"].numpy().astype(np.float64) * ARENA_SCALE
    assert np.allclose(env.sim.qpos[1, :2], start)  # back at a start, of the new task


def test_env_config_validates_for_ppo():
    with initialize_config_dir(config_dir=config_dir(), version_base="1.3"):
        cfg = compose("ppo_reacher_hard", overrides=["env=ant_point_arena"])
    validate_train_rl_config(cfg)
    assert cfg.env.task == "ant_fovg" and cfg.env.max_episode_steps == 1500
    env = make_env(cfg.env.task, image_size=cfg.env.image_size, batch_size=(1,), renderer=cfg.env.renderer,
                   max_episode_steps=cfg.env.max_episode_steps, pixels=False)
    assert isinstance(env, AntPointArenaEnv) and env.max_episode_steps == 1500
