"""The baselines' losses: what they compare, masking, set_keys, and a few updates lowering them."""

import pytest
import torch
from tensordict import TensorDict

from upn_trl.modules import VAE, AutoregressiveImitationPolicy, ReactiveImitationPolicy
from upn_trl.objectives import AutoregressiveImitationLoss, ReactiveImitationLoss, VAELoss


def _batch(batch=4, plan_length=5, size=48, seed=0):
    g = torch.Generator().manual_seed(seed)
    horizon = torch.tensor([5, 3, 1, 2])[:batch]
    mask = torch.arange(plan_length)[None] < horizon[:, None]
    return TensorDict({
        "pixels": torch.randint(0, 256, (batch, 3, size, size), dtype=torch.uint8, generator=g),
        "goal_pixels": torch.randint(0, 256, (batch, 3, size, size), dtype=torch.uint8, generator=g),
        "joint_state": torch.randn(batch, 4, generator=g),
        "expert_action": (torch.rand(batch, plan_length, 2, generator=g) * 2 - 1) * mask[..., None],
        "mask": mask,
        "horizon": horizon,
    }, [batch])


def _losses():
    torch.manual_seed(0)
    return {
        "ril": ReactiveImitationLoss(ReactiveImitationPolicy(image_size=48, joint_state_dim=4, action_dim=2)),
        "ail": AutoregressiveImitationLoss(AutoregressiveImitationPolicy(image_size=48, joint_state_dim=4, action_dim=2,
                                                                         planning_horizon=5)),
        "vae": VAELoss(VAE(image_size=48, latent_dim=16)),
    }


def _total(out):
    return sum(value for key, value in out.items() if key.startswith("loss_"))


@pytest.mark.parametrize("name", ["ril", "ail", "vae"])
def test_a_few_updates_lower_the_loss_on_a_fixed_batch(name):
    loss = _losses()[name]
    batch = _batch()
    if name == "vae":  # images a VAE can learn from in a few steps: one grey level each (noise is not compressible)
        levels = torch.tensor([30, 90, 160, 220], dtype=torch.uint8)[:, None, None, None]
        batch["pixels"] = levels.expand_as(batch["pixels"]).clone()
        batch["goal_pixels"] = levels.flip(0).expand_as(batch["goal_pixels"]).clone()
    optimizer = torch.optim.Adam(loss.parameters(), lr=1e-2 if name == "vae" else 1e-3)
    values = []
    for _ in range(15):
        torch.manual_seed(0)  # the same VAE noise each time: only the model changes
        value = _total(loss(batch))
        values.append(float(value.detach()))
        optimizer.zero_grad()
        value.backward()
        optimizer.step()
    assert values[-1] < 0.7 * values[0], values


def test_ril_is_scored_on_the_first_expert_action_only():
    loss, batch = _losses()["ril"], _batch()
    reference = loss(batch)["loss_imitation"]
    later = batch.clone()
    later["expert_action"][:, 1:] = 100.0
    torch.testing.assert_close(loss(later)["loss_imitation"], reference)
    action = loss.policy.predict(batch["pixels"], batch["goal_pixels"], batch["joint_state"])
    torch.testing.assert_close(reference, (action - batch["expert_action"][:, 0]).pow(2).mean())


def test_ail_padded_steps_do_not_change_the_loss():
    loss, batch = _losses()["ail"], _batch()
    reference = loss(batch)["loss_imitation"]
    garbage = batch.clone()
    garbage["expert_action"] = torch.where(batch["mask"][..., None], batch["expert_action"], torch.full_like(batch["expert_action"], 100.0))
    torch.testing.assert_close(loss(garbage)["loss_imitation"], reference)
    with pytest.raises(ValueError, match="mask"):
        loss(batch.exclude("mask").set("mask", batch["mask"][:, :3]))


def test_ail_first_action_weight_reweights_the_first_step_only():
    base, batch = _losses()["ail"], _batch()
    weighted = AutoregressiveImitationLoss(base.policy, first_action_weight=3.0)
    plan = base.policy.plan(batch["pixels"], batch["goal_pixels"], batch["joint_state"], plan_length=5)
    error = (plan - batch["expert_action"]).pow(2).sum(-1) * batch["mask"]
    weight = batch["mask"].float()
    weight[:, 0] *= 3.0
    expected = (error[:, 0].sum() * 3.0 + error[:, 1:].sum()) / (weight.sum() * 2)
    out = weighted(batch)
    torch.testing.assert_close(out["loss_imitation"], expected)
    torch.testing.assert_close(out["action_mse"], base(batch)["loss_imitation"])  # the diagnostic stays the uniform mean
    with pytest.raises(ValueError, match="first_action_weight"):
        AutoregressiveImitationLoss(base.policy, first_action_weight=0.0)


def test_vae_loss_is_the_negative_elbo():
    loss = _losses()["vae"]
    with torch.no_grad():  # posterior N(0, I) whatever the image: KL 0
        for head in (loss.vae.posterior_mean, loss.vae.posterior_log_var):
            head.weight.zero_()
            head.bias.zero_()
    batch = _batch()
    torch.manual_seed(1)
    out = loss(batch)
    torch.testing.assert_close(out["loss_kl"], torch.tensor(0.0))
    torch.manual_seed(1)
    images = torch.cat([batch["pixels"], batch["goal_pixels"]])
    reconstruction, _, _ = loss.vae.reconstruct(images)
    expected = (reconstruction - images / 255.0).pow(2).flatten(1).sum(-1).mean()
    torch.testing.assert_close(out["loss_reconstruction"], expected)
    with torch.no_grad():
        loss.vae.posterior_mean.bias.fill_(1.0)  # mean 1 in 16 dims, unit variance: KL = 16 / 2
    torch.testing.assert_close(loss(batch)["loss_kl"], torch.tensor(8.0))


@pytest.mark.parametrize("name, renames", [
    ("ril", {"expert_action": "demo_action", "pixels": "rgb"}),
    ("ail", {"mask": "valid", "goal_pixels": "goal_rgb"}),
    ("vae", {"pixels": "rgb", "goal_pixels": "goal_rgb"}),
])
def test_set_keys_renames_inputs(name, renames):
    loss = _losses()[name]
    loss.set_keys(**renames)
    batch = _batch()
    for old, new in renames.items():
        batch.rename_key_(old, new)
        assert new in loss.in_keys
    assert torch.isfinite(_total(loss(batch)))


@pytest.mark.parametrize("name", ["ril", "ail", "vae"])
def test_in_keys_follow_set_keys_through_the_shared_base(name):
    from upn_trl.objectives.demo_loss import DemoLoss

    loss = _losses()[name]
    assert isinstance(loss, DemoLoss) and "pixels" in loss.in_keys
    loss.set_keys(pixels="rgb")
    assert "rgb" in loss.in_keys and "pixels" not in loss.in_keys
    with pytest.raises(ValueError, match="not an accepted tensordict key"):
        loss.set_keys(no_such_key="x")


def test_vae_refuses_the_pose_auxiliary_in_one_line():
    with pytest.raises(ValueError, match="the VAE has no pose auxiliary: set model.pose_decoder=false loss.pose_weight=0"):
        VAE(image_size=48, latent_dim=16, pose_decoder=True)
    with pytest.raises(ValueError, match="the VAE has no pose auxiliary"):
        VAELoss(VAE(image_size=48, latent_dim=16), pose_weight=1.0)
