"""The imitation baselines (RIL, AIL), the VAE and the frozen encoder: shapes, keys, contracts."""

import pytest
import torch
from tensordict import TensorDict

from upn_trl.modules import (
    VAE,
    AutoregressiveImitationPolicy,
    ConvDecoder,
    ConvEncoder,
    FrozenImageEncoder,
    ReactiveImitationPolicy,
)


def _observation(batch=3, size=48, seed=0):
    g = torch.Generator().manual_seed(seed)
    return TensorDict({
        "pixels": torch.randint(0, 256, (batch, 3, size, size), dtype=torch.uint8, generator=g),
        "goal_pixels": torch.randint(0, 256, (batch, 3, size, size), dtype=torch.uint8, generator=g),
        "joint_state": torch.randn(batch, 4, generator=g),
    }, [batch])


def test_ril_writes_one_clipped_action_per_observation():
    torch.manual_seed(0)
    policy = ReactiveImitationPolicy(image_size=48, joint_state_dim=4, action_dim=2)
    with torch.no_grad():
        policy.head.bias.fill_(3.0)  # outside the action space
    td = policy(_observation())
    assert td["action"].shape == (3, 2) and policy.out_keys == ["action"]
    raw = policy.predict(td["pixels"], td["goal_pixels"], td["joint_state"])
    assert (raw > 1).any() and torch.equal(td["action"], raw.clamp(-1, 1))


def test_ril_sees_the_goal_and_the_joint_state():
    policy = ReactiveImitationPolicy(image_size=48, joint_state_dim=4, action_dim=2)
    obs, other = _observation(seed=0), _observation(seed=1)
    base = policy.predict(obs["pixels"], obs["goal_pixels"], obs["joint_state"])
    assert not torch.allclose(base, policy.predict(obs["pixels"], other["goal_pixels"], obs["joint_state"]))
    assert not torch.allclose(base, policy.predict(obs["pixels"], obs["goal_pixels"], other["joint_state"]))
    with pytest.raises(ValueError, match="joint_state must have 4"):
        policy.predict(obs["pixels"], obs["goal_pixels"], torch.zeros(3, 6))


def test_ail_is_causal_and_executes_the_first_planned_action():
    torch.manual_seed(0)
    policy = AutoregressiveImitationPolicy(image_size=48, joint_state_dim=4, action_dim=2, planning_horizon=6)
    obs = _observation()
    short = policy.plan(obs["pixels"], obs["goal_pixels"], obs["joint_state"], plan_length=3)
    long = policy.plan(obs["pixels"], obs["goal_pixels"], obs["joint_state"], plan_length=9)
    torch.testing.assert_close(short, long[:, :3])  # the unroll length does not change earlier actions
    assert not torch.allclose(long[:, 0], long[:, 1])  # one action per step, not a constant
    td = policy(obs)
    assert td["plan"].shape == (3, 6, 2)
    torch.testing.assert_close(td["action"], td["plan"][:, 0].clamp(-1, 1))


def test_baseline_policies_run_over_extra_batch_dims():
    obs = _observation(batch=6).reshape(2, 3)
    assert ReactiveImitationPolicy(image_size=48, joint_state_dim=4, action_dim=2)(obs.clone())["action"].shape == (2, 3, 2)
    ail = AutoregressiveImitationPolicy(image_size=48, joint_state_dim=4, action_dim=2, planning_horizon=4)
    assert ail(obs.clone())["plan"].shape == (2, 3, 4, 2)


@pytest.mark.parametrize("size", [44, 48, 84])
def test_decoder_reverses_the_conv_stack_to_the_input_size(size):
    out = ConvDecoder(size, latent_dim=8)(torch.randn(2, 8))
    assert out.shape == (2, 3, size, size)
    assert ((out > 0) & (out < 1)).all()  # sigmoid output


def test_vae_reconstructs_samples_and_encodes_the_posterior_mean():
    torch.manual_seed(0)
    vae = VAE(image_size=48, latent_dim=16)
    pixels = _observation()["pixels"]
    reconstruction, mean, log_var = vae.reconstruct(pixels)
    assert reconstruction.shape == pixels.shape and mean.shape == log_var.shape == (3, 16)
    again, _, _ = vae.reconstruct(pixels)
    assert not torch.equal(reconstruction, again)  # z is sampled
    features = vae.image_encoder()(pixels)
    torch.testing.assert_close(features, mean)  # the feature space is the posterior mean
    torch.testing.assert_close(vae(TensorDict({"pixels": pixels}, [3]))["vae_mean"], mean)


def test_frozen_encoder_stays_frozen():
    frozen = FrozenImageEncoder(ConvEncoder(48), image_size=48, feature_dim=128)
    assert not frozen.training and not any(p.requires_grad for p in frozen.parameters())
    parent = torch.nn.Sequential(frozen).train()
    assert not frozen.training and not frozen.encoder.training
    out = frozen(torch.zeros(2, 4, 3, 48, 48, dtype=torch.uint8))
    assert out.shape == (2, 4, 128) and not out.requires_grad and parent is not None
    with pytest.raises(ValueError, match=r"\[..., 3, 48, 48\]"):
        frozen(torch.zeros(2, 3, 64, 64, dtype=torch.uint8))
