"""Experts succeed, greedy fails where the straight path is blocked, demo format."""
import numpy as np
import pytest
import torch

from upn_trl.envs import SUCCESS_DISTANCE, expert_rollout, get_task, greedy_rollout, sample_layouts
from upn_trl.envs.experts import SETTLE_DISTANCE, split_long_segments
from upn_trl.envs.simulator import robot_position


@pytest.mark.parametrize("task,num,min_rate", [("point_fovg", 8, 0.85), ("point_vovg", 8, 0.85),
                                                ("reacher3_fovg", 6, 0.6), ("reacher3_vovg", 6, 0.6),
                                                # 38% of 100 test tasks before its path's steps were checked at their midpoints
                                                ("reacher4_fovg", 20, 0.8),
                                                # 0% before the tracker split its path's long steps
                                                ("reacher5_fovg", 20, 0.6)])
def test_expert_succeeds_and_greedy_fails_when_blocked(task, num, min_rate):
    layouts = sample_layouts(task, "test", num, seed=0)
    expert = expert_rollout(task, layouts)
    greedy = greedy_rollout(task, layouts)
    assert expert["success"].float().mean() >= min_rate
    blocked = layouts["blocked"]
    assert blocked.any()
    assert greedy["success"][blocked].float().mean() <= 0.5
    assert expert["success"][blocked].float().mean() > greedy["success"][blocked].float().mean()


def test_demo_format_padding_settling_and_relabelling():
    task = "point_vovg"
    spec = get_task(task)
    layouts = sample_layouts(task, "train", 6, seed=1)
    demos = expert_rollout(task, layouts, max_steps=40, settle_steps=4)
    assert demos["qpos"].shape == (6, 41, 2) and demos["action"].shape == (6, 40, 2)
    assert demos["action"].abs().max() <= 1.0
    goal = demos["layouts"]["goal_position"].numpy()
    for i in range(6):
        n = int(demos["length"][i])
        assert (demos["action"][i, n:] == 0).all()
        assert (demos["qpos"][i, n:] == demos["qpos"][i, n]).all()
        final = robot_position(spec, demos["qpos"][i, n].numpy())
        if demos["success"][i]:
            assert n < 40  # ended early, settled
            last = robot_position(spec, demos["qpos"][i, n - 3 : n + 1].numpy())
            assert (np.linalg.norm(last - goal[i], axis=-1) < SETTLE_DISTANCE).all()
        else:  # hindsight relabelling: the goal is where the robot ended
            assert np.linalg.norm(final - goal[i]) < 1e-5
        assert np.linalg.norm(final - goal[i]) < SUCCESS_DISTANCE
    # a horizon too short to arrive forces failures, which get relabelled
    short = expert_rollout(task, layouts, max_steps=3)
    assert not short["success"].any()
    assert not torch.allclose(short["layouts"]["goal_qpos"], layouts["goal_qpos"])
    assert torch.equal(short["layouts"]["obstacle_center"], layouts["obstacle_center"])


def test_split_long_segments_cuts_only_the_steps_the_tracker_would_stall_on():
    lookahead = 0.35
    path = np.array([[0.0, 0.0], [0.3, 0.4], [0.3, 0.4], [1.2, 0.4], [1.2, 1.0]])  # steps 0.5, 0, 0.9, 0.6
    split = split_long_segments(path, lookahead)
    # the 0.9 step (over twice the lookahead) becomes three of 0.3; 0.6 (under twice) stays whole
    np.testing.assert_allclose(split, [[0, 0], [0.3, 0.4], [0.3, 0.4], [0.6, 0.4], [0.9, 0.4], [1.2, 0.4], [1.2, 1.0]],
                               atol=1e-12)
    steps = np.linalg.norm(np.diff(split, axis=0), axis=1)
    assert steps.max() <= 2 * lookahead
    short = path[:3]
    assert split_long_segments(short, lookahead) is not short and np.array_equal(split_long_segments(short, lookahead), short)
