"""HumanoidPointArenaEnv: specs, seeding, the image as the point robot at the centre of mass, falls,
Gymnasium's physics kept, bad input, and how users reach it (``make_env``, ``env=humanoid_point_arena``)."""
import os

os.environ.setdefault("MUJOCO_GL", "egl")

import mujoco  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
import torch  # noqa: E402
from torchrl.envs.utils import check_env_specs  # noqa: E402

from upn_trl.envs import HumanoidPointArenaEnv, make_env, render_scenes, sample_task_layouts  # noqa: E402
from upn_trl.envs.ant_tasks import ARENA_SCALE  # noqa: E402
from upn_trl.envs.humanoid.model import build_humanoid_model, humanoid_xml  # noqa: E402
from upn_trl.envs.humanoid.simulator import centre_of_mass  # noqa: E402
from upn_trl.envs.humanoid.tasks import HEALTHY_Z_RANGE, get_humanoid_task  # noqa: E402
from upn_trl.envs.layouts import layout_arrays, sample_layouts  # noqa: E402

SIZE = 48


@pytest.mark.parametrize("task, batch_size", [("humanoid_fovg", (2,)), ("humanoid_vovg", ())])
def test_check_env_specs(task, batch_size):
    env = make_env(task, seed=0, image_size=SIZE, batch_size=batch_size)
    assert isinstance(env, HumanoidPointArenaEnv)
    check_env_specs(env)
    td = env.rollout(3, break_when_any_done=False)
    b = tuple(batch_size)
    assert td["next", "pixels"].shape == (*b, 3, 3, SIZE, SIZE) and td["next", "joint_state"].shape == (*b, 3, 47)
    assert td["action"].shape == (*b, 3, 17) and torch.allclose(td["next", "reward"], -td["next", "goal_distance"])
    assert env.max_episode_steps == 4000


def test_seed_gives_same_tasks_and_trajectories():
    actions = torch.from_numpy(np.random.default_rng(0).uniform(-1, 1, (5, 2, 17))).float()

    def run(seed):
        env = make_env("humanoid_fovg", seed=seed, image_size=SIZE, batch_size=(2,))
        steps = [env.reset()]
        for action in actions:
            steps.append(env.step(steps[-1].set("action", action))["next"])
        return torch.stack([s["joint_state"] for s in steps]), torch.stack([s["pixels"] for s in steps])

    (states_a, pixels_a), (states_b, pixels_b), (states_c, _) = run(3), run(3), run(4)
    assert torch.equal(states_a, states_b) and torch.equal(pixels_a, pixels_b)
    assert not torch.allclose(states_a, states_c) and (states_a[-1] != states_a[0]).any()


def test_the_image_is_the_point_robot_at_the_centre_of_mass():
    env = make_env("humanoid_fovg", seed=0, image_size=SIZE, batch_size=(2,))
    td = env.reset()
    com = np.stack([centre_of_mass(d) for d in env.sim.datas])
    point = env.spec_task.point_spec
    expected = render_scenes(point, env.layouts, torch.from_numpy(com[:, :2] / ARENA_SCALE).float(), SIZE)
    assert torch.equal(td["pixels"], expected)
    assert torch.equal(td["goal_pixels"], render_scenes(point, env.layouts, env.layouts["goal_qpos"], SIZE))
    # the distance is the centre of mass's, in metres of the humanoid's arena
    goal = env.layouts["goal_position"].numpy() * ARENA_SCALE
    assert np.allclose(td["goal_distance"].numpy()[:, 0], np.linalg.norm(com[:, :2] - goal, axis=-1), atol=1e-4)
    # moving the humanoid moves the point robot in the image
    qpos = env.sim.qpos[0].copy()
    qpos[:2] += (3.0, 0.0)
    env.sim.set_state(0, qpos, env.sim.qvel[0])
    after = env.step(td.set("action", torch.zeros(2, 17)))["next", "pixels"]
    assert not torch.equal(after[0], td["pixels"][0])


def test_falls_terminate():
    env = make_env("humanoid_fovg", seed=0, image_size=SIZE, batch_size=(3,), pixels=False)
    td = env.reset()
    qpos = env.sim.qpos
    lying = qpos[1].copy()
    lying[2] = 0.3  # the torso on the floor: below the healthy range
    env.sim.set_state(1, lying, np.zeros(23))
    env.sim.set_state(2, qpos[2], np.full(23, np.nan))  # a blown-up simulation
    out = env.step(td.set("action", torch.zeros(3, 17)))["next"]
    assert out["terminated"].squeeze(-1).tolist() == [False, True, True]
    assert all(torch.isfinite(value).all() for value in out.values() if value.is_floating_point())
    assert HEALTHY_Z_RANGE == (1.0, 2.0)
    # with its motors off it collapses within a second or two: Gymnasium's humanoid cannot stand unaided
    rollout = env.rollout(200, lambda td: td.set("action", torch.zeros(3, 17)), break_when_any_done=True)
    assert rollout["next", "terminated"][:, -1].any() and rollout.shape[-1] < 200


def test_physics_is_gymnasiums_humanoid():
    """Away from the walls, the humanoid in the arena moves as Gymnasium's humanoid.xml alone does."""
    spec = get_humanoid_task("humanoid_fovg")
    layout = layout_arrays(sample_layouts(spec.layout_spec, "test", 1, seed=0), 0)
    ours, gym = build_humanoid_model(layout), mujoco.MjModel.from_xml_string(humanoid_xml())
    assert ours.opt.timestep == gym.opt.timestep == 0.003 and np.array_equal(ours.actuator_gear, gym.actuator_gear)
    data_ours, data_gym = mujoco.MjData(ours), mujoco.MjData(gym)
    rng = np.random.default_rng(0)
    start = layout["init_qpos"].astype(np.float64) * ARENA_SCALE
    data_gym.qpos[:] = gym.qpos0 + rng.uniform(-0.01, 0.01, 24)
    data_ours.qpos[:] = data_gym.qpos
    data_ours.qpos[:2] += start
    for _ in range(20):
        data_ours.ctrl[:] = data_gym.ctrl[:] = rng.uniform(-0.4, 0.4, 17)
        mujoco.mj_step(ours, data_ours, 5)
        mujoco.mj_step(gym, data_gym, 5)
    moved = data_ours.qpos.copy()
    moved[:2] -= start
    np.testing.assert_allclose(moved, data_gym.qpos, atol=1e-7)
    assert np.abs(data_gym.qpos[2] - gym.qpos0[2]) > 0.01  # it moved, so the check means something


def test_bad_input_is_one_clear_error():
    with pytest.raises(ValueError, match="unknown humanoid task 'humanoid_moon'; known humanoid tasks: humanoid_fovg"):
        HumanoidPointArenaEnv("humanoid_moon")
    env = make_env("humanoid_fovg", seed=0, image_size=SIZE, batch_size=(2,), pixels=False)
    td = env.reset()
    with pytest.raises(Exception, match="17"):
        env.step(td.set("action", torch.zeros(2, 8)))
    layouts = sample_task_layouts("humanoid_fovg", "test", 2, seed=0)
    assert layouts.shape == (2,) and make_env("humanoid_fovg", layouts=layouts, batch_size=(2,), pixels=False)


def test_env_config_validates_for_ppo():
    from hydra import compose, initialize_config_dir

    from upn_trl.config_checks.entry_points import validate_train_rl_config
    from upn_trl.config_path import config_dir

    with initialize_config_dir(config_dir=config_dir(), version_base="1.3"):
        cfg = compose("ppo_reacher_hard", overrides=["env=humanoid_point_arena", "reward=spatial"])
    validate_train_rl_config(cfg)
    assert cfg.env.task == "humanoid_fovg" and cfg.env.max_episode_steps == 4000
