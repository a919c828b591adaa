"""TorchRL's sampling planners on the UPN latent model (upn_trl.modules.planners.sampling_planners)."""

from __future__ import annotations

import torch
from tensordict import TensorDict

from upn_trl.modules import UPN
from upn_trl.modules.planners.sampling_planners import latent_mppi_policy


def test_mppi_actions_are_finite_when_every_return_is_very_negative():
    """A goal far in latent space makes each candidate's summed -Huber reward large and negative;
    TorchRL's exp(temperature * advantage) then underflows for every candidate (0/0 = NaN actions)
    unless the advantage is shifted by its maximum."""
    torch.manual_seed(0)
    upn = UPN(image_size=48, joint_state_dim=4, action_dim=2)
    policy = latent_mppi_policy(upn, planning_horizon=8, optim_steps=2, num_candidates=16, top_k=4)
    td = TensorDict({"pixels": torch.zeros(2, 3, 48, 48, dtype=torch.uint8),
                     "goal_pixels": torch.full((2, 3, 48, 48), 255, dtype=torch.uint8),
                     "joint_state": torch.zeros(2, 4)}, [2])
    # the premise: 8 steps at the start's distance sum to a return below log(float32 tiny) ~ -104
    with torch.no_grad():
        latent, goal = upn.encode(td["pixels"], td["goal_pixels"], td["joint_state"])
    assert float(torch.nn.functional.huber_loss(latent, goal, reduction="none", delta=0.85).sum(-1).min()) * 8 > 104
    action = policy(td)["action"]
    assert action.shape == (2, 2) and torch.isfinite(action).all()


def test_sampling_planners_reward_the_goal_latent_gdp_was_trained_for():
    """With ``goal_target="relative"`` the goal latent is GDP's relative goal over the planning
    horizon (x_g - f(o_t) + the zero-action rollout), not f(o_g); the policies still act."""
    from upn_trl.modules.planners import GDPPlannerModule
    from upn_trl.modules.planners.sampling_planners import LatentObservationEncoder, latent_cem_policy

    torch.manual_seed(0)
    upn = UPN(image_size=48, joint_state_dim=4, action_dim=2)
    td = TensorDict({"pixels": torch.randint(0, 255, (3, 3, 48, 48), dtype=torch.uint8),
                     "goal_pixels": torch.randint(0, 255, (3, 3, 48, 48), dtype=torch.uint8),
                     "joint_state": torch.randn(3, 4)}, [3])
    absolute = LatentObservationEncoder(upn)(td.clone())["goal_latent"]
    relative = LatentObservationEncoder(upn, goal_target="relative", planning_horizon=5)(td.clone())["goal_latent"]
    gdp = GDPPlannerModule(upn, planning_horizon=5, goal_target="relative")
    with torch.no_grad():
        x0, x_goal, features = upn.encode_with_features(td["pixels"], td["goal_pixels"], td["joint_state"])
        expected = gdp.planning_goal(x0, x_goal, features, horizon=5)
    torch.testing.assert_close(relative, expected)
    assert torch.allclose(absolute, x_goal) and not torch.allclose(relative, absolute, atol=1e-3)
    for make in (latent_cem_policy, latent_mppi_policy):
        action = make(upn, planning_horizon=5, optim_steps=2, num_candidates=8, top_k=2,
                      goal_target="relative")(td.clone())["action"]
        assert action.shape == (3, 2) and torch.isfinite(action).all()


def test_a_relative_goal_without_a_horizon_is_refused_in_one_line():
    from upn_trl.modules.planners.sampling_planners import LatentObservationEncoder

    upn = UPN(image_size=48, joint_state_dim=4, action_dim=2)
    for kwargs, message in (({"goal_target": "relative"}, "planning_horizon"), ({"goal_target": "nearest"}, "goal_target")):
        try:
            LatentObservationEncoder(upn, **kwargs)
        except ValueError as error:
            assert message in str(error) and "\n" not in str(error)
        else:
            raise AssertionError(f"{kwargs} was accepted")
