"""The pushing scene and env (issue "3D control from a non-orthographic view"): specs, seeding, the
camera seeing the object move, Gymnasium's shaped reward on the same states, the task
distribution, and the scripted poker whose recorded actions replay to its recorded states."""
import os

os.environ.setdefault("MUJOCO_GL", "egl")

import gymnasium  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
import torch  # noqa: E402
from torchrl.envs import TransformedEnv  # noqa: E402
from torchrl.envs.utils import check_env_specs  # noqa: E402

from upn_trl.envs import make_env, sample_task_layouts  # noqa: E402
from upn_trl.envs.pusher import PushEnv, goal_qpos, sample_push_layouts  # noqa: E402
from upn_trl.envs.pusher.poke import PokePhases, poke_rollout  # noqa: E402
from upn_trl.envs.pusher.render import render_push_scenes  # noqa: E402
from upn_trl.envs.pusher.scene import push_model  # noqa: E402
from upn_trl.envs.pusher.simulator import OBJECT_SLIDES, PushSimulator  # noqa: E402
from upn_trl.envs.pusher.tasks import (  # noqa: E402
    GOAL_POSITION,
    MIN_DISTRACTOR_GAP,
    MIN_DISTRACTOR_GOAL_GAP,
    MIN_GOAL_GAP,
)
from upn_trl.rewards import ShapedPushReward  # noqa: E402

SIZE = 48


def _layout(layouts, i: int = 0) -> dict[str, np.ndarray]:
    return {key: value[i].numpy() for key, value in layouts.items()}


def test_env_specs_pass_with_and_without_pixels_and_with_the_shaped_reward():
    check_env_specs(PushEnv(seed=0, image_size=SIZE, batch_size=(2,)))
    check_env_specs(PushEnv(seed=0, image_size=SIZE, batch_size=(2,), pixels=False))
    check_env_specs(TransformedEnv(PushEnv(seed=0, image_size=SIZE, batch_size=(2,), pixels=False), ShapedPushReward()))


def test_make_env_builds_the_push_env_with_its_own_renderer():
    env = make_env("push", image_size=SIZE, batch_size=(2,))
    assert isinstance(env, PushEnv) and env.renderer == "mujoco"
    assert sample_task_layouts("push", "test", 3, seed=0)["object_start"].shape == (3, 2)
    with pytest.raises(ValueError, match="renderer='opencv'.*MuJoCo's renderer only"):
        make_env("push", image_size=SIZE, renderer="opencv")


def test_same_seed_same_tasks_and_trajectories_another_seed_other_tasks():
    actions = torch.rand(6, 2, 7, generator=torch.Generator().manual_seed(0)) * 2 - 1

    def run(seed):
        env = PushEnv(seed=seed, image_size=SIZE, batch_size=(2,))
        td = env.reset()
        frames, states = [td["pixels"]], [torch.cat([td["joint_state"], td["object_position"]], -1)]
        for action in actions:
            td = env.step(td.set("action", action))["next"]
            frames.append(td["pixels"])
            states.append(torch.cat([td["joint_state"], td["object_position"]], -1))
        return torch.stack(frames), torch.stack(states)

    first, again, other = run(3), run(3), run(4)
    assert torch.equal(first[0], again[0]) and torch.equal(first[1], again[1])
    assert not torch.equal(first[1][1:], other[1][1:])


def test_the_camera_sees_the_object_move_and_the_goal_image_shows_it_at_the_goal():
    env = PushEnv(seed=0, image_size=SIZE, batch_size=(1,))
    td = env.reset()
    qpos = env.sim.qpos
    moved = qpos.copy()
    moved[:, OBJECT_SLIDES] += (0.0, 0.1)  # 10 cm along x
    before, after = render_push_scenes(qpos, SIZE), render_push_scenes(moved, SIZE)
    assert torch.equal(before, td["pixels"])
    changed = (before.int() - after.int()).abs().sum(1) > 30
    assert 4 <= int(changed.sum()) < SIZE * SIZE // 4  # the object's pixels changed, not the whole view
    assert not torch.equal(td["pixels"], td["goal_pixels"])
    goal = goal_qpos(env.layouts)
    assert torch.equal(render_push_scenes(goal, SIZE), td["goal_pixels"])
    # the goal state: the object at the goal, the distractor where it is, the hand against the object
    # on the side it was pushed from (as a poke ends)
    assert np.allclose(goal[:, OBJECT_SLIDES], 0.0) and np.allclose(goal[:, 11:], qpos[:, 11:])
    sim = PushSimulator(env.layouts, np.random.default_rng(0))
    sim.set_state(0, goal[0], np.zeros(13))
    hand = sim.body_position("tips_arm")[0, :2]  # the wrist's origin: the crossbar's centre
    back = np.asarray(GOAL_POSITION) - np.asarray(env.layouts["object_start"][0])
    back /= np.linalg.norm(back)
    assert np.linalg.norm(hand - (np.asarray(GOAL_POSITION) - 0.07 * back)) < 0.03


def test_goal_distance_and_success_are_the_objects():
    env = PushEnv(seed=0, image_size=SIZE, batch_size=(2,), pixels=False)
    td = env.reset()
    expected = torch.linalg.vector_norm(td["object_position"][:, :2] - torch.tensor(GOAL_POSITION), dim=-1)
    torch.testing.assert_close(td["goal_distance"][:, 0], expected)
    qpos, qvel = env.sim.qpos, env.sim.qvel
    qpos[0, OBJECT_SLIDES] = (0.03, 0.0)  # 3 cm from the goal
    env.sim.set_state(0, qpos[0], qvel[0])
    td = env.step(td.set("action", torch.zeros(2, 7)))["next"]
    assert td["success"][:, 0].tolist() == [True, False]


def test_the_shaped_reward_is_gymnasiums_on_the_same_states():
    gym_env = gymnasium.make("Pusher-v5").unwrapped
    gym_env.reset(seed=0)
    env = TransformedEnv(PushEnv(seed=1, image_size=SIZE, batch_size=(4,), pixels=False), ShapedPushReward())
    td = env.reset()
    generator = torch.Generator().manual_seed(0)
    for _ in range(5):
        action = torch.rand(4, 7, generator=generator) * 2 - 1
        td = env.step(td.set("action", action))
        sim = env.base_env.sim
        for i in range(4):
            gym_env.set_state(sim.qpos[i, :11], sim.qvel[i, :11])  # Gymnasium's model has no distractor
            expected, _ = gym_env._get_rew(2.0 * action[i].numpy())
            assert td["next", "reward"][i, 0].item() == pytest.approx(expected, rel=1e-5, abs=1e-5)
        td = td["next"]


def test_task_distribution_keeps_pusher_v5s_start_range_and_the_gaps():
    layouts = sample_push_layouts("train", 300, seed=0)
    goal = torch.tensor(GOAL_POSITION)
    obj, distractor = layouts["object_start"], layouts["distractor_start"]
    assert (torch.linalg.vector_norm(obj - goal, dim=-1) > MIN_GOAL_GAP).all()
    assert (torch.linalg.vector_norm(distractor - obj, dim=-1) > MIN_DISTRACTOR_GAP).all()
    assert (torch.linalg.vector_norm(distractor - goal, dim=-1) > MIN_DISTRACTOR_GOAL_GAP).all()
    offset = obj - goal  # Pusher-v5: x offset in [-0.2, 0.2], y offset in [-0.3, 0]
    assert offset[:, 0].abs().max() <= 0.2 and offset[:, 1].min() >= -0.3 and offset[:, 1].max() <= 0.0
    assert torch.equal(sample_push_layouts("train", 5, seed=0)["object_start"], obj[:5])
    assert not torch.equal(sample_push_layouts("test", 5, seed=0)["object_start"], obj[:5])
    with pytest.raises(ValueError, match="unknown split"):
        sample_push_layouts("dev", 1, seed=0)


def test_a_poke_moves_the_object_and_its_actions_replay_to_its_states():
    layouts = sample_push_layouts("train", 1, seed=0)
    phases = PokePhases()
    poke = poke_rollout(_layout(layouts), direction=-np.pi / 2, length=0.06, phases=phases)
    assert poke["qpos"].shape == (phases.total + 1, push_model().nq) and poke["action"].shape == (phases.total, 7)
    assert np.abs(poke["action"]).max() <= 1.0
    assert poke["displacement"] >= 0.03
    # the object went the way it was pushed (-y), the distractor was not what moved
    travel = poke["qpos"][-1, OBJECT_SLIDES] - poke["qpos"][0, OBJECT_SLIDES]  # slides are (y, x)
    assert travel[0] < -0.03 and abs(travel[1]) < abs(travel[0])
    sim = PushSimulator(layouts, np.random.default_rng(0))
    sim.set_state(0, poke["qpos"][0], poke["qvel"][0])
    for t, action in enumerate(poke["action"]):
        sim.step(action[None])
        # float32 actions: the contacts amplify their rounding
        np.testing.assert_allclose(sim.qpos[0], poke["qpos"][t + 1], atol=1e-3)


def test_poke_tasks_are_seeded_kept_when_they_move_the_object_and_replay_exactly():
    from upn_trl.envs.pusher import draw_pokes, replay_pokes
    from upn_trl.envs.pusher.poke_tasks import MIN_POKE_DISPLACEMENT

    pokes = draw_pokes("train", 3, seed=0, first=2)
    assert torch.equal(pokes["qpos"], draw_pokes("train", 3, seed=0, first=2)["qpos"])
    assert torch.equal(pokes["qpos"][1], draw_pokes("train", 2, seed=0, first=3)["qpos"][0])  # task i: (seed, split, i)
    layouts = pokes["layouts"]
    moved = torch.linalg.vector_norm(layouts["goal_position"] - layouts["object_start"], dim=-1)
    assert bool(pokes["success"].all()) and bool((moved >= MIN_POKE_DISPLACEMENT).all())
    torch.testing.assert_close(layouts["goal_qpos"], pokes["qpos"][:, -1].float())
    replay = replay_pokes(layouts)  # the poking task's expert: its poke, run again
    assert torch.equal(replay["qpos"], pokes["qpos"]) and float(replay["final_distance"].max()) == 0.0


def test_poke_env_goal_is_where_the_poke_left_the_scene():
    from upn_trl.envs.pusher import PokeEnv, sample_poke_layouts

    layouts = sample_poke_layouts("test", 2, seed=0)
    env = make_env("poke", image_size=SIZE, batch_size=(2,), layouts=layouts)
    assert isinstance(env, PokeEnv)
    check_env_specs(env)
    td = env.reset()
    assert torch.equal(td["goal_pixels"], render_push_scenes(layouts["goal_qpos"].numpy(), SIZE))
    torch.testing.assert_close(td["goal_position"], layouts["goal_position"])
    assert not bool(td["success"].any())  # a kept poke moved the object farther than the success distance


def test_the_camera_sees_every_start_and_the_view_check_agrees_with_the_image():
    from upn_trl.envs.pusher.scene import in_camera_view

    layouts = sample_push_layouts("train", 200, seed=0)
    for key in ("object_start", "distractor_start"):
        starts = torch.cat([layouts[key], torch.full((200, 1), -0.275)], -1).numpy()
        assert in_camera_view(starts).all()
    env = PushEnv(seed=0, image_size=SIZE, batch_size=(1,))
    env.reset()
    qpos = env.sim.qpos
    far = qpos.copy()
    far[:, OBJECT_SLIDES] = (0.0, -1.0)  # x = -0.55: behind the camera's left edge
    assert not in_camera_view(np.array([[GOAL_POSITION[0] - 1.0, GOAL_POSITION[1], -0.275]]))[0]
    hidden = render_push_scenes(far, SIZE)
    moved = qpos.copy()
    moved[:, OBJECT_SLIDES] = (0.0, -0.9)
    assert torch.equal(hidden, render_push_scenes(moved, SIZE))  # out of view: moving it changes no pixel


def test_the_paper_sized_poking_task_has_pokes_as_long_as_its_planning_horizon():
    from hydra import compose, initialize_config_dir

    from upn_trl.config_checks import validate_train_config
    from upn_trl.config_path import config_dir
    from upn_trl.envs import task_spec
    from upn_trl.envs.pusher import draw_pokes

    assert task_spec("poke").max_episode_steps == 60 and task_spec("poke_paper").max_episode_steps == 100
    assert draw_pokes("train", 1, seed=0, task="poke_paper")["action"].shape == (1, 100, 7)
    with initialize_config_dir(config_dir(), version_base=None):
        for name, horizon in (("upn_poke", 20), ("upn_poke_paper", 100)):
            cfg = compose(name)
            validate_train_config(cfg)
            assert cfg.planner.planning_horizon == horizon
        validate_train_config(compose("upn_poke_paper"))
        rl = compose("ppo_push_paper")
        assert (rl.ppo.frames_per_batch, rl.ppo.total_frames, rl.ppo.gamma, rl.env.image_size) == (4096, 100_000_000, 0.99, 84)
