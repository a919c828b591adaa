"""The reference GDP planner (Algorithm 1) against known systems."""

import pytest
import torch
from tensordict import TensorDict
from torch import nn

from upn_trl.modules import UPN, GDPPlannerModule, gdp_plan, planning_loss
from upn_trl.modules.planners.gdp import horizon_mask, relative_goal, rollout_latent, step_size_at


class LinearDynamics(nn.Module):
    """x' = x + B a: the final latent is x0 + B Σ_j a_j."""

    def __init__(self, control: torch.Tensor):
        super().__init__()
        self.control = nn.Parameter(control)

    def forward(self, latent, action):
        return latent + action @ self.control.T


def closed_form_plan(x0, x_goal, control, init_plan, horizon, num_steps, step_sizes):
    """In Huber's quadratic zone every valid step gets the same gradient Bᵀ r, r = x_T - x_g, so
    the plan and the residual follow a linear recursion."""
    plan = init_plan.clone()
    valid = (torch.arange(plan.shape[0]) < horizon).to(plan.dtype)[:, None]
    for update in range(num_steps):
        residual = x0 + (plan * valid).sum(0) @ control.T - x_goal
        plan = plan - step_size_at(step_sizes, update) * valid * (residual @ control)
    return plan


def test_matches_closed_form_on_linear_system():
    torch.manual_seed(0)
    dtype = torch.float64
    control = torch.randn(6, 2, dtype=dtype) * 0.1
    x0 = torch.randn(3, 6, dtype=dtype) * 0.1
    x_goal = torch.randn(3, 6, dtype=dtype) * 0.1
    init = (torch.rand(3, 5, 2, dtype=dtype) * 2 - 1) * 0.1
    horizon = torch.tensor([5, 3, 1])
    plan = gdp_plan(LinearDynamics(control), x0, x_goal, init, horizon=horizon, num_steps=7,
                    step_sizes=(0.5, 0.25), huber_delta=10.0, grad_clip=25.0)
    for b in range(3):
        expected = closed_form_plan(x0[b], x_goal[b], control, init[b], int(horizon[b]), 7, (0.5, 0.25))
        torch.testing.assert_close(plan[b], expected, rtol=1e-10, atol=1e-12)
    # masked steps are never touched
    assert torch.equal(plan[1, 3:], init[1, 3:]) and torch.equal(plan[2, 1:], init[2, 1:])


def test_planning_loss_falls_on_linear_system():
    torch.manual_seed(1)
    control = torch.randn(8, 2) * 0.3
    x_goal = (torch.rand(16, 2) * 4 - 2) @ control.T  # reachable: in the span of the controls
    plan, losses = gdp_plan(LinearDynamics(control), torch.zeros(16, 8), x_goal,
                            torch.rand(16, 10, 2) * 2 - 1, horizon=10, num_steps=30,
                            step_sizes=(0.05,), huber_delta=0.85, grad_clip=25.0, return_losses=True)
    assert losses.shape == (30, 16)
    assert (losses[-1] < 0.1 * losses[0]).all()


def test_gradient_clipping_bounds_each_update():
    control = torch.full((4, 1), 100.0, dtype=torch.float64)
    init = torch.zeros(1, 3, 1, dtype=torch.float64)
    plan = gdp_plan(LinearDynamics(control), torch.zeros(1, 4, dtype=torch.float64),
                    torch.full((1, 4), 50.0, dtype=torch.float64), init, horizon=3, num_steps=1,
                    step_sizes=(0.5,), huber_delta=0.85, grad_clip=25.0)
    # the raw gradient is -4 * 0.85 * 100 = -340; clipped to -25, times the step 0.5
    torch.testing.assert_close(plan, torch.full_like(plan, 12.5))


def test_outer_gradients_match_finite_differences():
    """Gradients through the whole planning loop (create_graph) w.r.t. the dynamics' weights."""
    torch.manual_seed(2)
    upn = UPN(image_size=44, joint_state_dim=2, action_dim=2, latent_dim=5, action_embed_dim=3).double()
    x0 = torch.randn(2, 5, dtype=torch.float64)
    x_goal = torch.randn(2, 5, dtype=torch.float64)
    init = torch.rand(2, 3, 2, dtype=torch.float64) * 2 - 1
    target = torch.randn(2, 3, 2, dtype=torch.float64)
    weight = upn.dynamics.transition[0].weight

    def outer_loss(w):
        upn.dynamics.transition[0].weight = w
        plan = gdp_plan(upn.dynamics, x0, x_goal, init, horizon=torch.tensor([3, 2]), num_steps=3,
                        step_sizes=(0.5, 0.25), huber_delta=0.85, grad_clip=25.0, create_graph=True)
        return ((plan - target) ** 2).sum()

    weight_leaf = weight.detach().clone().requires_grad_(True)
    del upn.dynamics.transition[0].weight
    assert torch.autograd.gradcheck(outer_loss, (weight_leaf,), eps=1e-6, atol=1e-5)


def test_horizon_mask_and_step_schedule():
    mask = horizon_mask(torch.tensor([1, 3]), 4, 2)
    assert mask.tolist() == [[True, False, False, False], [True, True, True, False]]
    assert [step_size_at((0.5, 0.25), i) for i in range(3)] == [0.5, 0.25, 0.25]


def test_planning_loss_is_summed_huber():
    a, b = torch.zeros(1, 3), torch.tensor([[0.5, 2.0, -1.0]])
    expected = 0.5 * 0.25 + 0.85 * (2.0 - 0.425) + 0.85 * (1.0 - 0.425)
    torch.testing.assert_close(planning_loss(a, b, 0.85), torch.tensor([expected]))


@pytest.mark.parametrize("bad", [dict(planning_horizon=0), dict(optim_steps=-1), dict(step_sizes=[0.5, -0.1]), dict(impl="magic"),
                                 dict(restarts=0), dict(restart_scale=-1.0), dict(plan_bound=0.0)])
def test_planner_rejects_impossible_settings(bad):
    with pytest.raises(ValueError, match=next(iter(bad)).split("_")[0]):
        GDPPlannerModule(UPN(image_size=44, joint_state_dim=4, action_dim=2), **bad)


def test_restarts_execute_the_plan_that_ends_nearest_the_goal():
    """With plans starting at zero, the first restart is the single plan itself, so the plan
    chosen among the restarts can only end nearer the goal; on a random model some other restart
    does end nearer."""
    torch.manual_seed(0)
    model = UPN(image_size=44, joint_state_dim=4, action_dim=2).eval()
    td = TensorDict({"pixels": torch.randint(0, 255, (8, 3, 44, 44), dtype=torch.uint8),
                     "goal_pixels": torch.randint(0, 255, (8, 3, 44, 44), dtype=torch.uint8),
                     "joint_state": torch.randn(8, 4)}, [8])
    kwargs = dict(planning_horizon=4, optim_steps=2, init_scale=0.0, impl="reference")
    single = GDPPlannerModule(model, **kwargs).full_plan(td)
    chosen = GDPPlannerModule(model, restarts=6, **kwargs).full_plan(td)
    assert chosen.shape == single.shape
    with torch.no_grad():
        x0, x_goal = model.encode(td["pixels"], td["goal_pixels"], td["joint_state"])
        mask = horizon_mask(4, 4, 8)

        def final_loss(plan):
            return planning_loss(rollout_latent(model.dynamics, x0, plan, mask), x_goal, 0.85)

        assert (final_loss(chosen) <= final_loss(single) + 1e-6).all()
        assert (final_loss(chosen) < final_loss(single) - 1e-6).any()


class DriftingDynamics(nn.Module):
    """x' = 0.9 x + B a: under zero actions the latent decays, so f(o_g) is not a fixed point."""

    def __init__(self, control: torch.Tensor):
        super().__init__()
        self.control = nn.Parameter(control)

    def forward(self, latent, action):
        return 0.9 * latent + action @ self.control.T


def test_relative_goal_adds_the_rollout_of_zero_actions_for_each_horizon():
    torch.manual_seed(3)
    dtype = torch.float64
    x0, x_goal, features = (torch.randn(3, 6, dtype=dtype) for _ in range(3))
    horizon = torch.tensor([4, 2, 0])
    goal = relative_goal(DriftingDynamics(torch.randn(6, 2, dtype=dtype)), x0, x_goal, features,
                         horizon_mask(horizon, 4, 3), action_dim=2)
    expected = x_goal - features + 0.9 ** horizon.to(dtype)[:, None] * x0
    torch.testing.assert_close(goal, expected, rtol=1e-12, atol=1e-12)


def test_relative_goal_keeps_still_at_the_goal():
    """Started at its goal (the same image), the relative goal's planner keeps its zero initial plan
    however long it plans; the paper's goal moves it, since the model's rollout of zero actions does
    not end at f(o_g) (why long planning walked the reacher off its goal). The reference's rollout
    is bit for bit relative_goal's, so its gradient is exactly zero; the fast and fused rollouts
    round differently (by 1e-7, tested equal elsewhere), and on this untrained model, where the
    step size is too large for the curvature, gradient descent grows that noise."""
    torch.manual_seed(0)
    model = UPN(image_size=44, joint_state_dim=4, action_dim=2).eval()
    image = torch.randint(0, 255, (6, 3, 44, 44), dtype=torch.uint8)
    td = TensorDict({"pixels": image, "goal_pixels": image.clone(), "joint_state": torch.randn(6, 4)}, [6])
    kwargs = dict(planning_horizon=5, optim_steps=40, init_scale=0.0, impl="reference")
    assert torch.equal(GDPPlannerModule(model, goal_target="relative", **kwargs).full_plan(td), torch.zeros(6, 5, 2))
    assert GDPPlannerModule(model, **kwargs).full_plan(td).abs().max() > 0.01


def test_planner_rejects_an_unknown_goal_target():
    with pytest.raises(ValueError, match="goal_target must be one of \\['absolute', 'relative'\\], got 'nearest'"):
        GDPPlannerModule(UPN(image_size=44, joint_state_dim=4, action_dim=2), goal_target="nearest")


def test_learned_step_sizes_start_as_the_fixed_schedule_and_belong_to_the_model():
    """``learn_step_sizes=True`` adds a :class:`PlanStepSizes` to the model (what a checkpoint
    stores), starting at ``step_sizes``: it plans as the fixed schedule until training moves it,
    every planner on the model plans with the one schedule, and a moved schedule moves the plan."""
    from upn_trl.modules.planners.step_sizes import PlanStepSizes

    torch.manual_seed(0)
    model = UPN(image_size=44, joint_state_dim=4, action_dim=2).eval()
    td = TensorDict({"pixels": torch.randint(0, 255, (4, 3, 44, 44), dtype=torch.uint8),
                     "goal_pixels": torch.randint(0, 255, (4, 3, 44, 44), dtype=torch.uint8),
                     "joint_state": torch.randn(4, 4)}, [4])
    kwargs = dict(planning_horizon=5, optim_steps=4, step_sizes=[0.5, 0.3, 0.2], impl="reference")
    fixed = GDPPlannerModule(model, **kwargs)
    assert not hasattr(model, "plan_step_sizes")  # the paper's fixed schedule adds nothing to the model
    learned = GDPPlannerModule(model, learn_step_sizes=True, **kwargs)
    assert isinstance(model.plan_step_sizes, PlanStepSizes) and "plan_step_sizes.log_step_sizes" in model.state_dict()
    torch.testing.assert_close(model.plan_step_sizes(), torch.tensor([0.5, 0.3, 0.2]))
    plans = {}
    for name, planner in (("fixed", fixed), ("learned", learned)):
        torch.manual_seed(1)
        plans[name] = planner.full_plan(td)
    torch.testing.assert_close(plans["learned"], plans["fixed"], rtol=1e-5, atol=1e-6)
    other = GDPPlannerModule(model, learn_step_sizes=True, **{**kwargs, "step_sizes": [0.1]})
    assert other.schedule() == learned.schedule() and len(learned.schedule()) == 3
    with torch.no_grad():
        model.plan_step_sizes.log_step_sizes.add_(0.5)
    torch.manual_seed(1)
    assert (learned.full_plan(td) - plans["fixed"]).abs().max() > 1e-3
    with pytest.raises(ValueError, match="step sizes must be a non-empty list of positive numbers"):
        PlanStepSizes([0.5, 0.0])
