"""Shapes, bad inputs and tied weights of the UPN networks."""

import pytest
import torch
from tensordict import TensorDict

from upn_trl.modules import (UPN, AutoregressiveImitationPolicy, ConvEncoder, GDPPlannerModule, ReactiveImitationPolicy,
                             min_image_size)
from upn_trl.modules.encoder import conv_output_size


def test_conv_stack_sizes_match_the_paper():
    assert conv_output_size(84) == 6  # 84 -> 20 -> 9 -> 7 -> 6
    assert min_image_size() == 44
    assert ConvEncoder(84).fc[0][0].in_features == 16 * 6 * 6


def test_encoder_rejects_small_images_and_wrong_inputs():
    with pytest.raises(ValueError, match="image_size=40 is too small"):
        ConvEncoder(40)
    encoder = ConvEncoder(48)
    with pytest.raises(ValueError, match=r"shape \[..., 3, 48, 48\]"):
        encoder(torch.zeros(2, 48, 48, 3, dtype=torch.uint8))
    with pytest.raises(ValueError, match="dtype"):
        encoder(torch.zeros(2, 3, 48, 48, dtype=torch.int64))


def test_pixels_scaled_by_1_over_255():
    encoder = ConvEncoder(48)
    images = torch.randint(0, 256, (2, 3, 48, 48), dtype=torch.uint8)
    torch.testing.assert_close(encoder(images), encoder(images.float()))
    first_conv = encoder.convs[0]
    expected = first_conv(images.float() / 255)
    torch.testing.assert_close(encoder.convs[:1](images.float() / 255), expected)


def test_upn_encodes_pixels_and_goal_pixels_with_one_encoder():
    upn = UPN(image_size=48, joint_state_dim=4, action_dim=2)
    image = torch.randint(0, 256, (1, 3, 48, 48), dtype=torch.uint8)
    _, goal_latent, features = upn.encode_with_features(image, image.clone(), torch.zeros(1, 4))
    torch.testing.assert_close(features, goal_latent)  # f(o_t) and x_g = f(o_g): the paper's tied encoders
    torch.testing.assert_close(goal_latent, upn.encoder(image))


def test_upn_encode_needs_matching_images_and_joint_state():
    upn = UPN(image_size=48, joint_state_dim=4, action_dim=2)
    pixels = torch.zeros(2, 3, 48, 48, dtype=torch.uint8)
    with pytest.raises(ValueError, match="joint_state must have 4"):
        upn.encode(pixels, pixels, torch.zeros(2, 6))
    with pytest.raises(ValueError, match="same shape"):
        upn.encode(pixels, pixels[:1], torch.zeros(2, 4))


def test_bias_transform_starts_at_0_1():
    upn = UPN(image_size=48, joint_state_dim=4, action_dim=2)
    assert torch.equal(upn.projection.bias_transform, torch.full((20,), 0.1))


def _observation(batch, size=48):
    return TensorDict({
        "pixels": torch.randint(0, 256, (batch, 3, size, size), dtype=torch.uint8),
        "goal_pixels": torch.randint(0, 256, (batch, 3, size, size), dtype=torch.uint8),
        "joint_state": torch.randn(batch, 4),
    }, [batch])


def test_planner_forward_writes_first_action_and_plan():
    torch.manual_seed(0)
    planner = GDPPlannerModule(UPN(image_size=48, joint_state_dim=4, action_dim=2), planning_horizon=6, optim_steps=3)
    td = planner(_observation(3))
    assert td["plan"].shape == (3, 6, 2)
    assert td["action"].shape == (3, 2)
    assert (td["action"].abs() <= 1).all()
    torch.testing.assert_close(td["action"], td["plan"][:, 0].clamp(-1, 1))


def test_planner_warm_start_shifts_previous_plan():
    torch.manual_seed(0)
    planner = GDPPlannerModule(UPN(image_size=48, joint_state_dim=4, action_dim=2), planning_horizon=5,
                               optim_steps=0, warm_start=True)
    td = _observation(2)
    previous = torch.rand(2, 5, 2)
    td["plan"] = previous.clone()
    out = planner(td)
    torch.testing.assert_close(out["plan"][:, :4], previous[:, 1:])  # zero updates: pure shift


def test_planner_runs_batched_over_extra_dims():
    planner = GDPPlannerModule(UPN(image_size=48, joint_state_dim=4, action_dim=2), planning_horizon=4, optim_steps=2)
    td = _observation(6).reshape(2, 3)
    assert planner(td)["action"].shape == (2, 3, 2)


def test_coord_channels_add_two_input_channels():
    encoder = ConvEncoder(48, coord_channels=True)
    assert encoder.convs[0].in_channels == 5
    assert encoder(torch.zeros(2, 3, 48, 48, dtype=torch.uint8)).shape == (2, 128)
    assert encoder.coords[0, 0, 0] == -1 and encoder.coords[0, 0, -1] == 1  # x grows to the right


def test_channels_last_encoder_computes_the_nchw_function():
    # The conv stack runs in NHWC for speed; features and weight gradients equal the NCHW ones,
    # and a state_dict from an NCHW encoder loads into it.
    torch.manual_seed(0)
    encoder = ConvEncoder(48)
    assert encoder.convs[0].weight.is_contiguous(memory_format=torch.channels_last)
    nchw = ConvEncoder(48)
    nchw.convs.to(memory_format=torch.contiguous_format)
    nchw.load_state_dict({k: v.contiguous() for k, v in encoder.state_dict().items()})
    images = torch.randint(0, 256, (4, 3, 48, 48), dtype=torch.uint8)

    def nchw_forward(pixels):
        return nchw.fc(nchw.convs(pixels.float() / 255).flatten(1))

    out, expected = encoder(images), nchw_forward(images)
    torch.testing.assert_close(out, expected, rtol=1e-5, atol=1e-5)
    out.square().sum().backward()
    expected.square().sum().backward()
    torch.testing.assert_close(encoder.convs[0].weight.grad, nchw.convs[0].weight.grad, rtol=1e-4, atol=1e-5)
    reloaded = ConvEncoder(48)
    reloaded.load_state_dict(nchw.state_dict())
    assert reloaded.convs[0].weight.is_contiguous(memory_format=torch.channels_last)
    torch.testing.assert_close(reloaded(images), expected, rtol=1e-5, atol=1e-5)


def test_planner_to_moves_its_latent_envs_specs_with_the_weights():
    upn = UPN(image_size=48, joint_state_dim=4, action_dim=2)
    planner = GDPPlannerModule(upn, planning_horizon=4, optim_steps=2, impl="reference")
    assert planner.env.device == torch.device("cpu")
    moved = planner.to("meta")  # a second device this CPU machine has
    assert moved is planner and next(planner.parameters()).device.type == "meta"
    assert planner.env.device.type == "meta" and planner.env.action_spec.device.type == "meta"
    planner.to(torch.float64)  # a dtype-only move leaves the device alone
    assert planner.env.device.type == "meta"


@pytest.mark.parametrize("build", [
    lambda **kw: UPN(image_size=48, joint_state_dim=4, pose_dim=2, action_dim=2, **kw),
    lambda **kw: ReactiveImitationPolicy(image_size=48, joint_state_dim=4, pose_dim=2, action_dim=2, **kw),
    lambda **kw: AutoregressiveImitationPolicy(image_size=48, joint_state_dim=4, pose_dim=2, action_dim=2,
                                               planning_horizon=3, **kw),
])
def test_joint_velocities_false_reads_the_pose_and_not_the_velocities(build):
    def outputs(model, joint_state):
        pixels = torch.full((3, 3, 48, 48), 100, dtype=torch.uint8)
        if isinstance(model, UPN):
            return model.encode(pixels, pixels, joint_state)[0]
        return model.features(pixels, pixels, joint_state)

    torch.manual_seed(0)
    joint_state = torch.randn(3, 4)
    faster = joint_state + torch.tensor([0.0, 0.0, 1.0, -1.0])  # same pose, other velocities
    moved = joint_state + torch.tensor([0.5, 0.0, 0.0, 0.0])    # another pose
    pose_only, full = build(joint_velocities=False), build()
    torch.testing.assert_close(outputs(pose_only, faster), outputs(pose_only, joint_state))
    assert not torch.allclose(outputs(pose_only, moved), outputs(pose_only, joint_state))
    assert not torch.allclose(outputs(full, faster), outputs(full, joint_state))
    with pytest.raises(ValueError, match="joint_state must have 4 features"):
        outputs(pose_only, joint_state[:, :2])  # the pose alone is not a joint state


def test_joint_velocities_false_needs_the_pose_size():
    with pytest.raises(ValueError, match="joint_velocities=False needs the task's pose_dim"):
        UPN(image_size=48, joint_state_dim=4, action_dim=2, joint_velocities=False)
    with pytest.raises(ValueError, match="joint_velocities=False needs the task's pose_dim"):
        ReactiveImitationPolicy(image_size=48, joint_state_dim=4, action_dim=2, joint_velocities=False)
