"""The planner contract (upn_trl.modules.planners.Planner) that ImitationLoss, checkpoints and
evaluation rely on: GDP meets it, the baselines and the sampling policies do not, and a planner
written against it alone (no GDPPlannerModule, no MPCPlannerBase) trains and is checkpointed."""

from __future__ import annotations

import pytest
import torch
from tensordict import TensorDict
from torch import nn

from upn_trl.builders import trained_module
from upn_trl.modules import VAE, UPN, AutoregressiveImitationPolicy, GDPPlannerModule, ReactiveImitationPolicy
from upn_trl.modules.planners import Planner, gdp_plan, latent_cem_policy
from upn_trl.objectives import ImitationLoss


def _upn():
    torch.manual_seed(0)
    return UPN(image_size=48, joint_state_dim=4, action_dim=2, latent_dim=16, action_embed_dim=8)


class ZeroInitGDP(nn.Module):
    """A planner written against the protocol alone: Algorithm 1 from zero actions."""

    def __init__(self, model: UPN, num_steps: int = 2, huber_delta: float = 0.85):
        super().__init__()
        self.model, self.num_steps, self.huber_delta = model, num_steps, huber_delta

    def plan(self, x0, x_goal, *, horizon, num_steps=None, init_plan=None, create_graph=False, plan_length=None,
             return_losses=False):
        if init_plan is None:
            length = plan_length or int(torch.as_tensor(horizon).max())
            init_plan = x0.new_zeros(x0.shape[0], length, self.model.action_dim)
        return gdp_plan(self.model.dynamics, x0, x_goal, init_plan, horizon=horizon,
                        num_steps=self.num_steps if num_steps is None else num_steps, huber_delta=self.huber_delta,
                        create_graph=create_graph, return_losses=return_losses)


def test_gdp_and_a_fork_s_planner_meet_the_contract_the_other_policies_do_not():
    upn = _upn()
    assert isinstance(GDPPlannerModule(upn), Planner) and isinstance(ZeroInitGDP(upn), Planner)
    others = [ReactiveImitationPolicy(48, 4, 2), AutoregressiveImitationPolicy(48, 4, 2, planning_horizon=3), VAE(48),
              latent_cem_policy(upn, planning_horizon=3, optim_steps=1, num_candidates=4, top_k=2), upn]
    assert not any(isinstance(policy, Planner) for policy in others)
    assert trained_module(ZeroInitGDP(upn)) is upn and trained_module(others[0]) is others[0]


def test_imitation_loss_trains_through_any_planner_of_the_contract():
    upn = _upn()
    batch = TensorDict({
        "pixels": torch.randint(0, 256, (3, 3, 48, 48), dtype=torch.uint8),
        "goal_pixels": torch.randint(0, 256, (3, 3, 48, 48), dtype=torch.uint8),
        "joint_state": torch.randn(3, 4),
        "expert_action": torch.rand(3, 4, 2) * 2 - 1,
        "mask": torch.tensor([[1, 1, 0, 0], [1, 1, 1, 1], [1, 0, 0, 0]]).bool(),
        "horizon": torch.tensor([2, 4, 1]),
        "start_step": torch.tensor([0, 0, 0]),
        "goal_step": torch.tensor([2, 4, 1]),
    }, [3])
    out = ImitationLoss(ZeroInitGDP(upn), consistency_weight=1.0)(batch)
    (out["loss_imitation"] + out["loss_consistency"]).backward()
    assert upn.encoder.convs[0].weight.grad.abs().sum() > 0 and upn.dynamics.transition[0].weight.grad.abs().sum() > 0


def test_imitation_loss_refuses_what_is_not_a_planner():
    with pytest.raises(TypeError, match=r"ImitationLoss needs a planner with model, huber_delta and plan\(\.\.\.\) "
                                        r".*got ReactiveImitationPolicy"):
        ImitationLoss(ReactiveImitationPolicy(48, 4, 2))


def test_the_planner_s_latent_env_is_on_the_model_s_device():
    upn = _upn().to("meta")  # a device other than the CPU, without one
    planner = GDPPlannerModule(upn, planning_horizon=3, optim_steps=1)
    assert planner.env.device == torch.device("meta") and planner.action_spec.device == torch.device("meta")
    assert GDPPlannerModule(_upn()).env.device == torch.device("cpu")
