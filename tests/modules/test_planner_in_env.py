"""GDP as a policy inside a real TorchRL rollout and collector."""

import torch
from torchrl.collectors import Collector

from upn_trl.envs import make_env
from upn_trl.modules import UPN, GDPPlannerModule


def _planner(**kw):
    torch.manual_seed(0)
    return GDPPlannerModule(UPN(image_size=48, joint_state_dim=4, action_dim=2), planning_horizon=4, optim_steps=2, **kw)


def test_planner_drives_env_rollout():
    env = make_env("point_fovg", seed=0, image_size=48, batch_size=(3,))
    rollout = env.rollout(5, policy=_planner(warm_start=True), break_when_any_done=False)
    assert rollout["action"].shape == (3, 5, 2)
    assert rollout["plan"].shape == (3, 5, 4, 2)
    assert (rollout["action"].abs() <= 1).all()
    # the robot moved under the planner's forces
    assert not torch.allclose(rollout["next", "joint_state"][:, -1, :2], rollout["joint_state"][:, 0, :2])


def test_planner_in_collector():
    env = make_env("point_fovg", seed=0, image_size=48, batch_size=(2,))
    collector = Collector(env, _planner(), frames_per_batch=4, total_frames=4, auto_register_policy_transforms=False)
    for batch in collector:
        assert batch["action"].shape[-1] == 2 and batch.numel() == 4
    collector.shutdown()


def test_initial_plan_scale():
    like = torch.zeros(1)
    paper = _planner().initial_plan(256, 4, like=like)
    assert paper.shape == (256, 4, 2) and paper.abs().max() <= 1 and paper.abs().max() > 0.9
    half = _planner(init_scale=0.5).initial_plan(256, 4, like=like)
    assert half.abs().max() <= 0.5 and half.abs().max() > 0.45
    assert not _planner(init_scale=0.0).initial_plan(8, 4, like=like).any()
