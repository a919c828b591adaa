"""The auxiliary loss terms: zero where the model is exact, positive where it is not, and wired
into the imitation losses with their weights."""

import pytest
import torch
from tensordict import TensorDict
from torch import nn

from upn_trl.modules import UPN, AutoregressiveImitationPolicy, GDPPlannerModule, ReactiveImitationPolicy
from upn_trl.objectives import AutoregressiveImitationLoss, ImitationLoss, ReactiveImitationLoss
from upn_trl.objectives.auxiliary import latent_consistency_loss, latent_metric_loss, pose_loss, rollout_pose_loss


class _Shift(nn.Module):
    """Known dynamics: the latent moves by the action's first entry in every dimension."""

    def forward(self, latent, action):
        return latent + action[:, :1]


def test_consistency_is_zero_for_dynamics_that_reach_the_target_and_positive_otherwise():
    x0 = torch.zeros(3, 4)
    actions = torch.tensor([[[1.0, 0], [1.0, 0], [1.0, 0]]] * 3)
    mask = torch.tensor([[True, True, True], [True, True, False], [True, False, False]])
    reached = torch.tensor([3.0, 2.0, 1.0])[:, None].expand(3, 4)  # each sample's own horizon
    all_valid = torch.ones(3, dtype=torch.bool)
    assert float(latent_consistency_loss(_Shift(), x0, actions, mask, reached, all_valid, 0.85)) == 0.0
    wrong = reached + torch.tensor([0.0, 0.0, 0.5])[:, None]
    assert float(latent_consistency_loss(_Shift(), x0, actions, mask, wrong, all_valid, 0.85)) > 0.0
    # the wrong sample excluded (its goal lies beyond its horizon): zero again
    assert float(latent_consistency_loss(_Shift(), x0, actions, mask, wrong, torch.tensor([True, True, False]), 0.85)) == 0.0


def test_consistency_target_gets_no_gradient():
    target = torch.ones(2, 4, requires_grad=True)
    x0 = torch.zeros(2, 4, requires_grad=True)
    loss = latent_consistency_loss(_Shift(), x0, torch.zeros(2, 3, 2), torch.ones(2, 3, dtype=torch.bool),
                                   target, torch.ones(2, dtype=torch.bool), 0.85)
    loss.backward()
    assert target.grad is None and float(x0.grad.abs().sum()) > 0


def test_pose_loss_reads_only_the_pose_part_of_the_joint_state():
    decoder = nn.Linear(2, 2)
    with torch.no_grad():
        decoder.weight.copy_(torch.eye(2))
        decoder.bias.zero_()
    features = torch.randn(5, 2)
    joint_state = torch.cat([features, torch.randn(5, 3)], -1)  # velocities after the pose
    assert float(pose_loss(decoder, features, joint_state).detach()) == 0.0
    assert float(pose_loss(decoder, features + 1, joint_state).detach()) == pytest.approx(1.0)


def test_rollout_pose_is_zero_for_dynamics_whose_rollout_reads_as_the_expert_poses_and_counts_valid_steps_only():
    decoder = nn.Linear(4, 2)
    with torch.no_grad():
        decoder.weight.copy_(torch.eye(2, 4))
        decoder.bias.zero_()
    actions = torch.tensor([[[1.0, 0], [1.0, 0], [1.0, 0]]] * 2)
    mask = torch.tensor([[True, True, True], [True, False, False]])
    poses = torch.tensor([1.0, 2.0, 3.0])[None, :, None].expand(2, 3, 2)  # _Shift's latents after 1, 2, 3 steps
    next_joint_state = torch.cat([poses, torch.randn(2, 3, 3)], -1)     # velocities after the pose: not read
    x0 = torch.zeros(2, 4, requires_grad=True)
    assert float(rollout_pose_loss(decoder, _Shift(), x0, actions, mask, next_joint_state)) == 0.0
    wrong_late = next_joint_state.clone()
    wrong_late[1, 1:, :2] += 5.0  # masked steps of the second sample: not counted
    assert float(rollout_pose_loss(decoder, _Shift(), x0, actions, mask, wrong_late)) == 0.0
    wrong = next_joint_state.clone()
    wrong[0, 2, :2] += 1.0
    loss = rollout_pose_loss(decoder, _Shift(), x0, actions, mask, wrong)
    assert float(loss) == pytest.approx(1.0 / 4)  # one of the four valid steps off by 1 in both pose entries
    loss.backward()
    assert float(x0.grad.abs().sum()) > 0


def test_metric_is_zero_for_latents_whose_distances_scale_the_poses_and_positive_where_they_saturate():
    g = torch.Generator().manual_seed(0)
    poses = torch.randn(12, 3, generator=g)
    rotation, _ = torch.linalg.qr(torch.randn(8, 8, generator=g))
    isometric = 5.0 * torch.cat([poses, torch.zeros(12, 5)], -1) @ rotation + 2.0  # scaled, rotated, shifted
    assert float(latent_metric_loss(isometric, poses)) < 1e-10
    # a latent whose distances level off beyond a radius, as the reacher's trained by imitation do
    saturated = torch.cat([torch.tanh(poses), torch.zeros(12, 5)], -1)
    assert float(latent_metric_loss(saturated, poses)) > 1e-3


def test_log_metric_weighs_a_near_pair_s_error_as_much_as_a_far_pair_s():
    """One pair of close poses whose latent distance is a third of what it should be: the linear
    term barely notices it among the far pairs, the log term counts its ratio like any other's."""
    g = torch.Generator().manual_seed(0)
    poses = 3.0 * torch.randn(12, 3, generator=g)
    poses[1] = poses[0] + 0.05
    latents = poses.clone()
    latents[1] = poses[0] + 0.05 / 3
    linear, log = (float(latent_metric_loss(latents, poses, scale=scale)) for scale in ("linear", "log"))
    assert linear < 1e-5 and log > 100 * linear
    assert float(latent_metric_loss(poses.clone(), poses, scale="log")) < 1e-12
    with pytest.raises(ValueError, match="metric scale 'cubic': expected one of linear, log"):
        latent_metric_loss(latents, poses, scale="cubic")


def test_metric_gradient_is_finite_for_identical_frames():
    latents = torch.tensor([[1.0, 2.0], [1.0, 2.0], [0.0, 0.0]], requires_grad=True)  # a sample settled at its goal
    for scale in ("linear", "log"):
        latents.grad = None
        latent_metric_loss(latents, torch.tensor([[0.0], [0.0], [1.0]]), scale=scale).backward()
        assert torch.isfinite(latents.grad).all() and float(latents.grad.abs().sum()) > 0


def test_metric_weight_needs_a_pose_decoder_and_is_weighted():
    torch.manual_seed(0)
    plain = GDPPlannerModule(UPN(image_size=48, joint_state_dim=4, action_dim=2), planning_horizon=5, optim_steps=2)
    with pytest.raises(ValueError, match="metric_weight > 0 needs a model with a pose decoder"):
        ImitationLoss(plain, metric_weight=1.0)
    upn = UPN(image_size=48, joint_state_dim=4, pose_dim=2, action_dim=2, pose_decoder=True)
    planner = GDPPlannerModule(upn, planning_horizon=5, optim_steps=2)
    loss = ImitationLoss(planner, metric_weight=2.0)
    assert "goal_joint_state" in loss.in_keys
    out = loss(_batch())
    assert float(out["loss_metric"]) > 0
    torch.testing.assert_close(out["loss_metric"], 2 * ImitationLoss(planner, metric_weight=1.0)(_batch())["loss_metric"])
    log_scaled = ImitationLoss(planner, metric_weight=2.0, metric_scale="log")(_batch())["loss_metric"]
    assert float(log_scaled) > 0 and not torch.allclose(log_scaled, out["loss_metric"])
    with pytest.raises(ValueError, match="metric_scale 'cubic'"):
        ImitationLoss(planner, metric_weight=1.0, metric_scale="cubic")
    upn.zero_grad()
    out["loss_metric"].backward()
    assert float(upn.encoder.convs[0].weight.grad.abs().sum()) > 0


def test_position_metric_follows_the_batch_s_positions_and_needs_no_pose_decoder():
    torch.manual_seed(0)
    planner = GDPPlannerModule(UPN(image_size=48, joint_state_dim=4, action_dim=2), planning_horizon=5, optim_steps=2)
    loss = ImitationLoss(planner, metric_weight=1.0, metric_reference="position")
    assert {"position", "goal_position"} <= set(loss.in_keys) and "goal_joint_state" not in loss.in_keys
    batch = _batch()
    with pytest.raises(KeyError, match="metric_reference='position' reads 'position', which this batch has not"):
        loss(batch)
    g = torch.Generator().manual_seed(1)
    batch["position"], batch["goal_position"] = torch.randn(4, 2, generator=g), torch.randn(4, 2, generator=g)
    out = loss(batch)
    features = torch.cat([planner.model.encode_with_features(batch["pixels"], batch["goal_pixels"], batch["joint_state"])[i]
                          for i in (2, 1)])  # f(o_t) of the batch, then f(o_g): the term's latents
    positions = torch.cat([batch["position"], batch["goal_position"]])
    torch.testing.assert_close(out["loss_metric"], latent_metric_loss(features, positions))
    pose_reference = latent_metric_loss(features, torch.cat([batch["joint_state"][:, :2], batch["goal_joint_state"][:, :2]]))
    assert not torch.allclose(out["loss_metric"], pose_reference)
    with pytest.raises(ValueError, match="metric_reference 'tip': expected one of pose, position"):
        ImitationLoss(planner, metric_weight=1.0, metric_reference="tip")
    with pytest.raises(ValueError, match="metric_weight must be >= 0"):
        ImitationLoss(planner, metric_weight=-1.0, metric_reference="position")


def _batch(batch=4, horizon_len=5, size=48):
    g = torch.Generator().manual_seed(0)
    horizon = torch.tensor([5, 3, 1, 5])[:batch]
    mask = torch.arange(horizon_len)[None] < horizon[:, None]
    return TensorDict({
        "pixels": torch.randint(0, 256, (batch, 3, size, size), dtype=torch.uint8, generator=g),
        "goal_pixels": torch.randint(0, 256, (batch, 3, size, size), dtype=torch.uint8, generator=g),
        "joint_state": torch.randn(batch, 4, generator=g),
        "goal_joint_state": torch.randn(batch, 4, generator=g),
        "expert_action": (torch.rand(batch, horizon_len, 2, generator=g) * 2 - 1) * mask[..., None],
        "mask": mask,
        "horizon": horizon,
        "start_step": torch.tensor([0, 4, 2, 0]),
        "goal_step": torch.tensor([5, 7, 3, 30]),  # the last sample's goal lies beyond its horizon
        "next_joint_state": torch.randn(batch, horizon_len, 4, generator=g),
    }, [batch])


def test_imitation_loss_adds_weighted_auxiliary_terms_that_train_the_decoder_and_dynamics():
    torch.manual_seed(0)
    upn = UPN(image_size=48, joint_state_dim=4, pose_dim=2, action_dim=2, pose_decoder=True)
    planner = GDPPlannerModule(upn, planning_horizon=5, optim_steps=2)
    plain = ImitationLoss(planner)(_batch())
    loss = ImitationLoss(planner, pose_weight=2.0, consistency_weight=3.0, rollout_pose_weight=4.0)
    out = loss(_batch())
    assert "next_joint_state" in loss.in_keys and "next_joint_state" not in ImitationLoss(planner).in_keys
    assert not {"loss_pose", "loss_consistency", "loss_rollout_pose"} & set(plain.keys())
    assert float(out["loss_pose"]) > 0 and float(out["loss_consistency"]) > 0 and float(out["loss_rollout_pose"]) > 0
    half = ImitationLoss(planner, pose_weight=1.0, consistency_weight=1.5, rollout_pose_weight=2.0)(_batch())
    for key in ("loss_pose", "loss_consistency", "loss_rollout_pose"):
        torch.testing.assert_close(out[key], 2 * half[key])
    upn.zero_grad()
    (out["loss_pose"] + out["loss_consistency"]).backward()
    assert float(upn.pose_decoder.weight.grad.abs().sum()) > 0
    assert float(upn.dynamics.transition[0].weight.grad.abs().sum()) > 0


def test_pose_weight_without_a_decoder_is_refused():
    planner = GDPPlannerModule(UPN(image_size=48, joint_state_dim=4, action_dim=2), planning_horizon=5, optim_steps=2)
    with pytest.raises(ValueError, match="pose decoder"):
        ImitationLoss(planner, pose_weight=1.0)
    with pytest.raises(ValueError, match="rollout_pose_weight > 0 needs a model with a pose decoder"):
        ImitationLoss(planner, rollout_pose_weight=1.0)
    with pytest.raises(ValueError, match="pose_decoder"):
        UPN(image_size=48, joint_state_dim=4, action_dim=2, pose_decoder=True)


@pytest.mark.parametrize("policy_cls, loss_cls, extra", [
    (ReactiveImitationPolicy, ReactiveImitationLoss, {}),
    (AutoregressiveImitationPolicy, AutoregressiveImitationLoss, {"planning_horizon": 5}),
])
def test_baselines_take_the_pose_term_too(policy_cls, loss_cls, extra):
    torch.manual_seed(0)
    policy = policy_cls(image_size=48, joint_state_dim=4, pose_dim=2, action_dim=2, pose_decoder=True, **extra)
    out = loss_cls(policy, pose_weight=1.0)(_batch())
    assert float(out["loss_pose"]) > 0
    out["loss_pose"].backward()
    assert float(policy.features.pose_decoder.weight.grad.abs().sum()) > 0
    assert float(policy.features.encoder.fc[0][0].weight.grad.abs().sum()) > 0
    with pytest.raises(ValueError, match="pose decoder"):
        loss_cls(policy_cls(image_size=48, joint_state_dim=4, action_dim=2, **extra), pose_weight=1.0)


def test_rollout_pose_trains_the_dynamics_and_the_decoder_not_the_planner_path_only():
    torch.manual_seed(0)
    upn = UPN(image_size=48, joint_state_dim=4, pose_dim=2, action_dim=2, pose_decoder=True)
    planner = GDPPlannerModule(upn, planning_horizon=5, optim_steps=2)
    out = ImitationLoss(planner, rollout_pose_weight=1.0)(_batch())
    upn.zero_grad()
    out["loss_rollout_pose"].backward()
    assert float(upn.pose_decoder.weight.grad.abs().sum()) > 0
    assert float(upn.dynamics.transition[0].weight.grad.abs().sum()) > 0
    assert float(upn.projection.project[0].weight.grad.abs().sum()) > 0  # through x̂_t, where the rollout starts
