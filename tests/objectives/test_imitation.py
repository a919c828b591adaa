"""ImitationLoss: masking, keys, gradients through the planner."""

import torch
from tensordict import TensorDict

from upn_trl.modules import UPN, GDPPlannerModule
from upn_trl.objectives import ImitationLoss


def _batch(batch=4, horizon_len=5, size=48, seed=0):
    g = torch.Generator().manual_seed(seed)
    horizon = torch.tensor([5, 3, 1, 2])[:batch]
    mask = torch.arange(horizon_len)[None] < horizon[:, None]
    return TensorDict({
        "pixels": torch.randint(0, 256, (batch, 3, size, size), dtype=torch.uint8, generator=g),
        "goal_pixels": torch.randint(0, 256, (batch, 3, size, size), dtype=torch.uint8, generator=g),
        "joint_state": torch.randn(batch, 4, generator=g),
        "expert_action": (torch.rand(batch, horizon_len, 2, generator=g) * 2 - 1) * mask[..., None],
        "mask": mask,
        "horizon": horizon,
    }, [batch])


def _loss(seed=0, **kw):
    torch.manual_seed(seed)
    planner = GDPPlannerModule(UPN(image_size=48, joint_state_dim=4, action_dim=2), planning_horizon=5, optim_steps=3)
    return ImitationLoss(planner, **kw)


def test_padded_steps_do_not_change_the_loss():
    batch = _batch()
    loss = _loss()
    torch.manual_seed(5)
    reference = loss(batch)["loss_imitation"]
    garbage = batch.clone()
    garbage["expert_action"] = torch.where(batch["mask"][..., None], batch["expert_action"], torch.full_like(batch["expert_action"], 100.0))
    torch.manual_seed(5)
    torch.testing.assert_close(loss(garbage)["loss_imitation"], reference)


def test_gradients_reach_encoder_projection_and_dynamics_through_the_planner():
    loss = _loss()
    out = loss(_batch())
    out["loss_imitation"].backward()
    upn = loss.planner.model
    for name, module in [("encoder", upn.encoder), ("projection", upn.projection), ("dynamics", upn.dynamics)]:
        grads = [p.grad for p in module.parameters()]
        assert all(g is not None for g in grads), name
        assert sum(float(g.abs().sum()) for g in grads) > 0, name


def test_reports_planning_loss_at_first_and_last_update():
    out = _loss()(_batch())
    assert set(out.keys()) >= {"loss_imitation", "plan_loss_first", "plan_loss_last", "action_mse"}
    assert not out["plan_loss_first"].requires_grad
    assert out["plan_loss_first"] > 0


def test_set_keys_renames_inputs():
    loss = _loss()
    loss.set_keys(expert_action="demo_action", pixels="rgb")
    batch = _batch().rename_key_("expert_action", "demo_action").rename_key_("pixels", "rgb")
    assert "demo_action" in loss.in_keys
    assert torch.isfinite(loss(batch)["loss_imitation"])


def test_a_few_updates_lower_the_loss_on_a_fixed_batch():
    loss = _loss()
    batch = _batch()
    optimizer = torch.optim.Adam(loss.parameters(), lr=1e-3)
    torch.manual_seed(0)
    first = None
    for _ in range(30):
        torch.manual_seed(0)  # same initial plan each time: only the model changes
        value = loss(batch)["loss_imitation"]
        first = float(value.detach()) if first is None else first
        optimizer.zero_grad()
        value.backward()
        optimizer.step()
    assert float(value.detach()) < 0.7 * first


def test_first_action_weight_reweights_the_executed_step_only():
    batch = _batch()
    loss = _loss(first_action_weight=3.0)
    torch.manual_seed(5)
    out = loss(batch)
    torch.manual_seed(5)  # the same initial plan
    x0, x_goal = loss.planner.model.encode(batch["pixels"], batch["goal_pixels"], batch["joint_state"])
    plan = loss.planner.plan(x0, x_goal, horizon=batch["horizon"], plan_length=5)
    error = (plan - batch["expert_action"]).pow(2) * batch["mask"][..., None]
    weight = torch.ones(4, 5, 1)
    weight[:, 0] = 3.0
    expected = (error * weight).sum() / ((batch["mask"][..., None] * weight).sum() * 2)
    torch.testing.assert_close(out["loss_imitation"], expected)
    # the reported action MSE stays the unweighted mean, comparable across weights
    torch.testing.assert_close(out["action_mse"], error.sum() / (batch["mask"].sum() * 2))


def test_relative_goal_trains_through_its_zero_action_rollout():
    """With ``goal_target="relative"`` the planner plans to ``f(o_g) - f(o_t) + x̂_T(0)``: the loss
    differs from the paper's goal's on the same batch and model, and its gradient reaches the
    encoder and the dynamics; a sample already at its goal, whose expert keeps still, costs nothing."""
    batch = _batch()
    torch.manual_seed(0)
    model = UPN(image_size=48, joint_state_dim=4, action_dim=2)
    losses = {target: ImitationLoss(GDPPlannerModule(model, planning_horizon=5, optim_steps=3, init_scale=0.0,
                                                     goal_target=target)) for target in ("absolute", "relative")}
    relative = losses["relative"](batch)["loss_imitation"]
    assert not torch.isclose(relative, losses["absolute"](batch)["loss_imitation"])
    relative.backward()
    for module in (model.encoder, model.dynamics):
        assert sum(float(p.grad.abs().sum()) for p in module.parameters()) > 0
    at_goal = batch.clone()
    at_goal["goal_pixels"] = at_goal["pixels"].clone()
    at_goal["expert_action"] = torch.zeros_like(at_goal["expert_action"])
    assert float(losses["relative"](at_goal)["loss_imitation"].detach()) == 0.0
    assert float(losses["absolute"](at_goal)["loss_imitation"].detach()) > 0.0
