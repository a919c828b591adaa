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
