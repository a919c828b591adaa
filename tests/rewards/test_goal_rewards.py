"""LatentDistanceReward / SpatialDistanceReward: the formula, specs, one goal encoding per episode,
a frozen encoder, batched and partial resets, ParallelEnv."""
from __future__ import annotations

import math

import pytest
import torch
from tensordict import TensorDict
from torch import nn
from torchrl.envs import ParallelEnv, TransformedEnv
from torchrl.envs.utils import check_env_specs, step_mdp

from upn_trl.envs import make_env
from upn_trl.modules import ConvEncoder
from upn_trl.rewards import REWARD_FORMS, LatentDistanceReward, SpatialDistanceReward

TASK, SIZE = "reacher3_hard_vg", 48


class ChannelMeanEncoder(nn.Module):
    """A hand-built linear encoder with known features: per-channel mean brightness times a scale,
    and the mean of the top half of the image (so the arm's pose moves the features)."""

    def __init__(self, scale: float = 100.0):
        super().__init__()
        self.scale = nn.Parameter(torch.tensor(scale))
        self.calls = 0
        self.images = 0

    def forward(self, pixels):
        self.calls += 1
        self.images += pixels.shape[0]
        x = pixels.float() / 255.0
        half = x[..., : x.shape[-2] // 2, :]
        return self.scale * torch.cat([x.mean((-1, -2)), half.mean((-1, -2))], -1)


def _huber(x, delta):
    x = x.abs()
    return torch.where(x <= delta, 0.5 * x**2, delta * (x - 0.5 * delta))


def _env(transform, batch=2, seed=0):
    return TransformedEnv(make_env(TASK, seed=seed, image_size=SIZE, batch_size=(batch,)), transform)


@pytest.mark.parametrize("form", sorted(REWARD_FORMS))
def test_reward_matches_the_formula_on_known_features(form):
    encoder = ChannelMeanEncoder()
    env = _env(LatentDistanceReward(encoder, form=form, huber_delta=0.05))
    td = env.rollout(4, break_when_any_done=False)
    f = lambda p: encoder(p.reshape(-1, *p.shape[-3:])).reshape(*p.shape[:-3], -1)  # noqa: E731
    with torch.no_grad():
        distance = _huber(f(td["next", "pixels"]) - f(td["goal_pixels"]), 0.05).sum(-1, keepdim=True)
    sigmas, weights = REWARD_FORMS[form]
    expected = sum(w * torch.exp(-s * distance) for s, w in zip(sigmas, weights))
    torch.testing.assert_close(td["next", "reward"], expected)
    assert (expected < 0.999 * sum(weights)).all()  # the features differ: not a trivial reward of 1
    assert torch.equal(td["next", "env_reward"], -td["next", "goal_distance"])  # the env's own, kept
    torch.testing.assert_close(td["goal_feature"], f(td["goal_pixels"]).detach())


def test_explicit_sigmas_and_bad_forms():
    t = LatentDistanceReward(ChannelMeanEncoder(), sigmas=[2.0, 4.0], weights=[0.25, 0.75])
    feature, goal = torch.tensor([[1.0, 0.5]]), torch.zeros(1, 2)
    h = 0.85 * (1 - 0.425) + 0.5 * 0.5**2  # Huber_0.85 summed over the two dims: linear, quadratic
    assert t.reward(feature, goal).item() == pytest.approx(0.25 * math.exp(-2 * h) + 0.75 * math.exp(-4 * h))
    with pytest.raises(ValueError, match="unknown reward form 'sigma3'"):
        LatentDistanceReward(ChannelMeanEncoder(), form="sigma3")
    with pytest.raises(ValueError, match="one weight per sigma"):
        LatentDistanceReward(ChannelMeanEncoder(), sigmas=[1.0, 2.0], weights=[1.0])


def test_l2_distance_is_the_euclidean_norm_and_has_a_cusp_at_the_goal():
    t = LatentDistanceReward(ChannelMeanEncoder(), sigmas=[0.5], distance="l2")
    goal = torch.zeros(1, 2)
    assert t.reward(torch.tensor([[3.0, 4.0]]), goal).item() == pytest.approx(math.exp(-0.5 * 5.0))
    # a step of 1e-3 from the goal costs a first-order drop (sigma * 1e-3), not the Huber's second-order one
    near = torch.tensor([[1e-3, 0.0]])
    assert 1 - t.reward(near, goal).item() == pytest.approx(0.5e-3, rel=1e-2)
    huber = LatentDistanceReward(ChannelMeanEncoder(), sigmas=[0.5])
    assert 1 - huber.reward(near, goal).item() < 1e-6
    with pytest.raises(ValueError, match="distance='l1': one of huber, l2"):
        LatentDistanceReward(ChannelMeanEncoder(), distance="l1")


def test_distance_power_exponentiates_the_distance():
    squared = LatentDistanceReward(ChannelMeanEncoder(), sigmas=[0.1], distance="l2", distance_power=2.0)
    feature, goal = torch.tensor([[3.0, 4.0], [0.3, 0.4]]), torch.zeros(2, 2)
    torch.testing.assert_close(squared.reward(feature, goal), torch.tensor([[math.exp(-2.5)], [math.exp(-0.025)]]))
    with pytest.raises(ValueError, match="distance_power=0.0: must be > 0"):
        LatentDistanceReward(ChannelMeanEncoder(), distance_power=0.0)


@pytest.mark.parametrize("make", [lambda: LatentDistanceReward(ConvEncoder(image_size=SIZE)),
                                  lambda: SpatialDistanceReward(sigma=5.0)], ids=["latent", "spatial"])
def test_specs_pass_check_env_specs(make):
    env = _env(make())
    check_env_specs(env)
    assert env.observation_spec["goal_feature"].shape[-1] in (128, 2)
    assert "env_reward" in env.observation_spec.keys()


def test_goal_encoded_once_per_episode_and_partial_reset_refreshes_only_the_reset_envs():
    encoder = ChannelMeanEncoder()
    transform = LatentDistanceReward(encoder)
    env = _env(transform, batch=3)
    env.observation_spec  # the spec's one probe of the feature size happens here
    encoder.calls = encoder.images = 0
    td = env.reset()
    assert (encoder.calls, encoder.images) == (1, 3)  # three goals, one batched call
    for _ in range(4):
        td = step_mdp(env.step(env.rand_action(td)))
    # every step encodes the three current images, never the goals again
    assert (encoder.calls, encoder.images) == (5, 3 + 4 * 3)
    before = transform._goal_feature.clone()
    partial = td.clone()
    partial["_reset"] = torch.tensor([[False], [True], [False]])
    after = env.reset(partial)
    assert (encoder.calls, encoder.images) == (6, 3 + 4 * 3 + 1)  # only env 1's new goal
    assert torch.equal(after["goal_feature"][[0, 2]], before[[0, 2]])
    with torch.no_grad():
        new_goal = encoder(after["goal_pixels"][1:2])
    torch.testing.assert_close(after["goal_feature"][1:2], new_goal)
    assert not torch.equal(after["goal_feature"][1], before[1])  # a new task was drawn


def test_gradients_never_reach_the_encoder():
    encoder = ChannelMeanEncoder()
    transform = LatentDistanceReward(encoder)
    transform.train()
    assert not encoder.training and not encoder.scale.requires_grad
    env = _env(transform)
    td = env.rollout(3)
    assert not td["goal_feature"].requires_grad and not td["next", "reward"].requires_grad
    policy_head = nn.Linear(td["goal_feature"].shape[-1], 1)
    loss = (policy_head(td["goal_feature"]) * td["next", "reward"]).sum()
    loss.backward()
    assert policy_head.weight.grad is not None and encoder.scale.grad is None


def test_spatial_reward_is_exp_of_the_true_distance():
    env = _env(SpatialDistanceReward(sigma=3.0))
    td = env.rollout(3)
    torch.testing.assert_close(td["next", "reward"], torch.exp(-3.0 * td["next", "goal_distance"]))
    torch.testing.assert_close(td["goal_feature"], td["goal_position"])
    env = _env(SpatialDistanceReward(form="negative_distance"))
    td = env.rollout(2)
    assert torch.equal(td["next", "reward"], td["next", "env_reward"])


def _tiny_env():
    torch.set_num_threads(1)
    return make_env(TASK, seed=0, image_size=SIZE, batch_size=(1,))


def test_under_parallel_env():
    env = TransformedEnv(ParallelEnv(2, _tiny_env, mp_start_method="fork"), LatentDistanceReward(ChannelMeanEncoder()))
    try:
        check_env_specs(env)
        td = env.rollout(3, break_when_any_done=False)
        assert td["next", "reward"].shape == (2, 1, 3, 1)
        assert td["goal_feature"].shape == (2, 1, 3, 6)
    finally:
        env.close()


def test_observation_feature_is_the_encoding_of_the_current_image_at_reset_and_after_each_step():
    """observation_feature_key: the policy can see o_t through the frozen encoder (the pusher's)."""
    encoder = ChannelMeanEncoder()
    env = _env(LatentDistanceReward(encoder, form="sigma1", observation_feature_key="observation_feature"))
    check_env_specs(env)
    rollout = env.rollout(3)
    torch.testing.assert_close(rollout["observation_feature"], encoder(rollout["pixels"].flatten(0, 1)).reshape(2, 3, -1))
    torch.testing.assert_close(rollout["next", "observation_feature"],
                               encoder(rollout["next", "pixels"].flatten(0, 1)).reshape(2, 3, -1))
    assert "observation_feature" not in _env(LatentDistanceReward(encoder, form="sigma1")).rollout(1).keys()


def test_goal_head_shows_the_policy_a_read_out_of_the_goal_while_the_reward_compares_latents():
    """goal_head: the policy sees head(f(o_g)) (e.g. the pose read-out); the reward is unchanged."""
    encoder, head = ChannelMeanEncoder(), nn.Linear(6, 2)
    env = _env(LatentDistanceReward(encoder, form="sigma1", goal_head=head))
    check_env_specs(env)
    rollout = env.rollout(3)
    goal_latent = encoder(rollout["goal_pixels"].flatten(0, 1)).reshape(2, 3, -1)
    with torch.no_grad():
        torch.testing.assert_close(rollout["goal_feature"], head(goal_latent))
        torch.testing.assert_close(rollout["next", "goal_feature"], head(goal_latent))
        latent = encoder(rollout["next", "pixels"].flatten(0, 1)).reshape(2, 3, -1)
        expected = torch.exp(-_huber(latent - goal_latent, 0.85).sum(-1, keepdim=True))  # the latents, not the read-outs
    torch.testing.assert_close(rollout["next", "reward"], expected)
    with pytest.raises(ValueError, match="goal_head and observation_feature_key"):
        LatentDistanceReward(encoder, form="sigma1", goal_head=head, observation_feature_key="observation_feature")
