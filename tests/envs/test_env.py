"""PlanarTaskEnv: specs, batching, determinism, ParallelEnv, Collector."""
import functools

import pytest
import torch
from torchrl.collectors import Collector
from torchrl.envs import ParallelEnv
from torchrl.envs.utils import check_env_specs

from upn_trl.envs import make_env, render_scenes, sample_layouts

SIZE = 48


@pytest.mark.parametrize("task", ["point_fovg", "point_vovg", "reacher3_fovg", "reacher3_vovg"])
def test_check_env_specs(task):
    env = make_env(task, seed=0, image_size=SIZE, batch_size=(2,))
    check_env_specs(env)
    td = env.rollout(3)
    spec = env.spec_task
    assert td["next", "pixels"].shape == (2, 3, 3, SIZE, SIZE) and td["next", "pixels"].dtype == torch.uint8
    assert td["next", "joint_state"].shape == (2, 3, spec.joint_state_dim)
    assert td["next", "goal_distance"].shape == (2, 3, 1) and td["next", "success"].dtype == torch.bool
    assert torch.allclose(td["next", "reward"], -td["next", "goal_distance"])
    assert td["action"].shape[-1] == spec.action_dim


def test_unbatched_env_passes_specs():
    check_env_specs(make_env("point_fovg", image_size=SIZE, batch_size=()))


def test_goal_pixels_show_robot_at_goal():
    env = make_env("point_fovg", seed=1, image_size=SIZE, batch_size=(2,))
    td = env.reset()
    expected = render_scenes("point_fovg", env.layouts, env.layouts["goal_qpos"], SIZE)
    assert torch.equal(td["goal_pixels"], expected)
    assert not torch.equal(td["pixels"], td["goal_pixels"])


def test_step_images_are_the_scenes_drawn_afresh_after_a_partial_reset():
    # the env draws each layout's arena once a reset; a partial reset must redraw the new tasks'
    env = make_env("reacher3_vovg", seed=2, image_size=SIZE, batch_size=(3,))
    td = env.reset()
    first_layouts = env.layouts.clone()
    td = env.step(td.set("action", torch.ones(3, 3)))["next"]
    td = env.reset(td.set("_reset", torch.tensor([[True], [False], [True]])))
    assert not torch.equal(env.layouts["obstacle_center"][0], first_layouts["obstacle_center"][0])
    for _ in range(2):
        td = env.step(td.set("action", -torch.ones(3, 3)))["next"]
        assert torch.equal(td["pixels"], render_scenes("reacher3_vovg", env.layouts, env.sim.qpos, SIZE))
    assert torch.equal(td["goal_pixels"], render_scenes("reacher3_vovg", env.layouts, env.layouts["goal_qpos"], SIZE))


def test_seed_gives_same_tasks_and_trajectories():
    def run(seed):
        env = make_env("reacher3_vovg", seed=seed, image_size=SIZE, batch_size=(2,))
        torch.manual_seed(0)
        return env.rollout(6)

    a, b, c = run(5), run(5), run(6)
    assert torch.equal(a["next", "joint_state"], b["next", "joint_state"])
    assert torch.equal(a["next", "pixels"], b["next", "pixels"])
    assert not torch.equal(a["goal_pixels"], c["goal_pixels"])


def test_actions_move_the_robot_and_truncation():
    env = make_env("point_fovg", seed=0, image_size=SIZE, batch_size=(2,), max_episode_steps=4)
    td = env.reset()
    start = td["joint_state"][:, :2].clone()
    dones = []
    for _ in range(4):
        td = env.step(td.set("action", torch.ones(2, 2)))
        dones.append(td["next", "done"].clone())
        assert not td["next", "terminated"].any()
        td = td["next"]
    assert (td["joint_state"][:, :2] > start).all()  # pushed towards +x, +y
    assert td["truncated"].all() and not torch.stack(dones[:-1]).any()


def test_fixed_layouts_are_used():
    layouts = sample_layouts("point_vovg", "val", 3, seed=0)
    env = make_env("point_vovg", layouts=layouts, image_size=SIZE, batch_size=(3,))
    td = env.reset()
    assert torch.allclose(td["joint_state"][:, :2], layouts["init_qpos"])


def test_parallel_env_two_workers():
    env = ParallelEnv(2, functools.partial(make_env, "point_fovg", image_size=SIZE, batch_size=(1,)))
    try:
        td = env.rollout(3)
        assert td["next", "pixels"].shape == (2, 1, 3, 3, SIZE, SIZE)
        # workers draw their tasks from the same seed unless seeded apart
        env.set_seed(0)
        td = env.reset()
        assert not torch.equal(td["goal_pixels"][0], td["goal_pixels"][1])
    finally:
        env.close()


def test_collector():
    env = make_env("point_vovg", image_size=SIZE, batch_size=(2,))
    collector = Collector(env, policy=None, frames_per_batch=8, total_frames=16)
    batches = [batch for batch in collector]
    collector.shutdown()
    assert len(batches) == 2
    assert batches[0]["next", "pixels"].shape[-3:] == (3, SIZE, SIZE)
    assert batches[0].numel() == 8
