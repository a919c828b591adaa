"""Task registry, layout sampling, splits and bad inputs."""
import pytest
import torch

from upn_trl.envs import TASK_NAMES, get_task, make_env, render_scenes, sample_layouts

MAIN_TASKS = ["point_fovg", "point_vovg", "reacher3_fovg", "reacher3_vovg"]


def test_registry_contains_main_and_transfer_tasks():
    for name in MAIN_TASKS + ["reacher4_vovg", "reacher5_fovg"]:
        assert name in TASK_NAMES
    spec = get_task("reacher5_vovg")
    assert (spec.num_links, spec.action_dim, spec.nq, spec.joint_state_dim, spec.pose_dim) == (5, 5, 5, 15, 10)
    point = get_task("point_fovg")
    assert (point.robot, point.num_links, point.action_dim, point.max_episode_steps) == ("point", 0, 2, 50)
    assert not point.varying_obstacles and get_task("point_vovg").varying_obstacles


def test_unknown_task_names_it_and_lists_known():
    with pytest.raises(ValueError, match="unknown task 'pointy'.*point_fovg"):
        get_task("pointy")
    with pytest.raises(ValueError, match="pointy"):
        make_env("pointy")


def test_bad_image_size_and_renderer():
    layouts = sample_layouts("point_fovg", "test", 1, seed=0)
    with pytest.raises(ValueError, match="image_size"):
        make_env("point_fovg", image_size=32)
    with pytest.raises(ValueError, match="image_size"):
        render_scenes("point_fovg", layouts, layouts["init_qpos"], image_size=43)
    with pytest.raises(ValueError, match="renderer backend 'vulkan'"):
        make_env("point_fovg", renderer="vulkan")
    with pytest.raises(ValueError, match="split"):
        sample_layouts("point_fovg", "holdout", 1, seed=0)


@pytest.mark.parametrize("task", MAIN_TASKS)
def test_same_seed_same_tasks_and_prefix_stable(task):
    a = sample_layouts(task, "train", 4, seed=3)
    b = sample_layouts(task, "train", 2, seed=3)
    c = sample_layouts(task, "train", 2, seed=4)
    assert (a[:2] == b).all()
    assert not torch.equal(a["goal_qpos"][:2], c["goal_qpos"])


@pytest.mark.parametrize("task", ["point_fovg", "point_vovg", "reacher3_vovg"])
def test_splits_are_disjoint(task):
    splits = {s: sample_layouts(task, s, 8, seed=0) for s in ("train", "val", "test")}
    goals = {s: {tuple(g.tolist()) for g in l["goal_qpos"]} for s, l in splits.items()}
    assert not goals["train"] & goals["val"] and not goals["train"] & goals["test"] and not goals["val"] & goals["test"]
    obstacles = {s: {tuple(o.flatten().tolist()) for o in l["obstacle_center"]} for s, l in splits.items()}
    if get_task(task).varying_obstacles:
        assert not obstacles["train"] & obstacles["test"]
    else:  # FOVG: one layout shared by every split
        assert len(obstacles["train"] | obstacles["test"]) == 1


def test_layout_fields_and_blocked_fraction():
    layouts = sample_layouts("point_vovg", "test", 40, seed=0)
    assert layouts["init_qpos"].shape == (40, 2) and layouts["obstacle_center"].shape == (40, 3, 2)
    assert layouts["goal_color"].dtype == torch.uint8
    # goal colour never repeats among the distractors
    same = (layouts["distractor_color"] == layouts["goal_color"][:, None]).all(-1)
    assert not same.any()
    assert 0.6 <= layouts["blocked"].float().mean() <= 0.95


def test_reacher_joint_state_is_one_value_per_pose_and_keeps_velocities():
    import numpy as np
    from upn_trl.envs.simulator import joint_state

    spec = get_task("reacher3_fovg")
    qpos, qvel = np.array([[0.3, -2.0, 1.0]]), np.array([[0.5, 0.0, -1.0]])
    state = joint_state(spec, qpos, qvel)
    assert state.shape == (1, spec.joint_state_dim)
    np.testing.assert_allclose(joint_state(spec, qpos + 2 * np.pi * np.array([1, -2, 3]), qvel), state, atol=1e-12)
    np.testing.assert_allclose(state[:, spec.pose_dim:], qvel)
    torch_state = joint_state(spec, torch.from_numpy(qpos), torch.from_numpy(qvel))
    np.testing.assert_allclose(torch_state.numpy(), state)
    point = get_task("point_fovg")
    np.testing.assert_allclose(joint_state(point, qpos[:, :2], qvel[:, :2]), [[0.3, -2.0, 0.5, 0.0]])


def test_layouts_drawn_in_chunks_are_the_layouts_drawn_at_once():
    whole = sample_layouts("reacher3_vovg", "train", 5, seed=2)
    assert (sample_layouts("reacher3_vovg", "train", 3, seed=2, first=2) == whole[2:]).all()
    with pytest.raises(ValueError, match="first >= 0"):
        sample_layouts("reacher3_vovg", "train", 3, seed=2, first=-1)


def test_obstacle_free_reacher_has_no_obstacles_and_its_expert_reaches_every_goal():
    from upn_trl.envs import expert_rollout

    layouts = sample_layouts("reacher3_free", "test", 32, seed=0)
    assert layouts["obstacle_center"].shape == (32, 0, 2) and not layouts["blocked"].any()
    assert bool(expert_rollout("reacher3_free", layouts)["success"].all())
