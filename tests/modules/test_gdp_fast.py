"""The hand-written-adjoint planner (impl="fast": torch ops; impl="fused": the C kernels) against
the autograd reference (impl="reference")."""

from __future__ import annotations

from functools import partial

import pytest
import torch
from torch import nn

from upn_trl.modules import UPN, GDPPlannerModule, LatentDynamics
from upn_trl.modules.planners.fast import FusedKernelsUnavailable, gdp_plan_fast, load_kernels, supports_fast_path
from upn_trl.modules.planners.gdp import gdp_plan
from upn_trl.objectives import ImitationLoss


def _dynamics(dtype, latent_dim=16, embed_dim=8, weight_scale=1.0, seed=0):
    torch.manual_seed(seed)
    dynamics = LatentDynamics(latent_dim, action_dim=2, action_embed_dim=embed_dim).to(dtype)
    with torch.no_grad():  # non-trivial LayerNorm affine parameters and biases
        for name, param in dynamics.named_parameters():
            if param.dim() > 1:
                param.mul_(weight_scale)
            else:
                param.add_(0.3 * torch.randn_like(param))
    return dynamics


def _inputs(dtype, batch, plan_length, latent_dim=16, seed=1):
    gen = torch.Generator().manual_seed(seed)
    x0 = torch.randn(batch, latent_dim, generator=gen, dtype=dtype).requires_grad_(True)
    x_goal = torch.randn(batch, latent_dim, generator=gen, dtype=dtype).requires_grad_(True)
    init_plan = torch.rand(batch, plan_length, 2, generator=gen, dtype=dtype) * 2 - 1
    target = torch.randn(batch, plan_length, 2, generator=gen, dtype=dtype)
    return x0, x_goal, init_plan, target


def _plan_and_grads(fn, dynamics, x0, x_goal, init_plan, target, **kwargs):
    plan, losses = fn(dynamics, x0, x_goal, init_plan, create_graph=True, return_losses=True, **kwargs)
    outer = (plan - target).pow(2).mean()
    grads = torch.autograd.grad(outer, [x0, x_goal, *dynamics.parameters()])
    return plan.detach(), losses, grads


def _assert_same(plan_fast, dynamics, inputs, atol, rtol, **kwargs):
    ref = _plan_and_grads(gdp_plan, dynamics, *inputs, **kwargs)
    fast = _plan_and_grads(plan_fast, dynamics, *inputs, **kwargs)
    torch.testing.assert_close(fast[0], ref[0], atol=atol, rtol=rtol)
    torch.testing.assert_close(fast[1], ref[1], atol=atol, rtol=rtol)
    names = ["x0", "x_goal"] + [n for n, _ in dynamics.named_parameters()]
    for name, g_fast, g_ref in zip(names, fast[2], ref[2]):
        assert g_ref.abs().max() > 0, f"the reference gradient of {name} is zero: the test is vacuous"
        torch.testing.assert_close(g_fast, g_ref, atol=atol, rtol=rtol, msg=lambda m: f"{name}: {m}")
    return ref


def _kernels(variant: str):
    """The fused kernels: ``fused`` as impl="fused" runs them (torch's MKL GEMM inside, torch's
    threads), ``fused_own_gemm_3_threads`` with the kernels' own GEMM loop and the batch's rows
    split unevenly over three threads; None for ``fast`` (torch ops)."""
    if variant == "fast":
        return None
    try:
        kernels = load_kernels()
    except FusedKernelsUnavailable as error:
        pytest.skip(str(error))
    return kernels if variant == "fused" else kernels.variant(blas=False, threads=3)


HAND_WRITTEN = ["fused", "fused_own_gemm_3_threads", "fast"]


@pytest.fixture(params=HAND_WRITTEN)
def plan_fast(request):
    """The hand-written adjoint with its recursions as fused CPU kernels (impl="fused"; also with
    their own GEMM on three threads) and as torch ops (impl="fast": the GPU's path)."""
    return partial(gdp_plan_fast, kernels=_kernels(request.param))


@pytest.mark.parametrize("horizon", [torch.tensor([6, 3, 1, 5]), torch.tensor([4, 2, 0, 3]), 6])
def test_float64_plans_and_gradients_match_reference(horizon, plan_fast):
    dynamics = _dynamics(torch.float64)
    _assert_same(plan_fast, dynamics, _inputs(torch.float64, 4, 6), atol=1e-8, rtol=1e-8,
                 horizon=horizon, num_steps=5, step_sizes=(0.5, 0.25))


def test_float64_with_clipping_active(plan_fast):
    dynamics = _dynamics(torch.float64, weight_scale=4.0)
    inputs = _inputs(torch.float64, 4, 6)
    horizon = torch.tensor([6, 2, 4, 5])
    grad_clip = 0.05
    # The clip must bind on some (not all) plan gradient entries, or the test checks nothing.
    x0, x_goal, init_plan, _ = inputs
    plan = init_plan.clone().requires_grad_(True)
    from upn_trl.modules.planners.gdp import horizon_mask, planning_loss, rollout_latent

    mask = horizon_mask(horizon, 6, 4)
    loss = planning_loss(rollout_latent(dynamics, x0, plan, mask), x_goal, 0.85).sum()
    (grad,) = torch.autograd.grad(loss, plan)
    clipped = grad.abs() > grad_clip
    assert 0 < clipped.sum() < mask.sum() * 2
    _assert_same(plan_fast, dynamics, inputs, atol=1e-8, rtol=1e-8, horizon=horizon, num_steps=5, grad_clip=grad_clip)


def test_float32_matches_reference(plan_fast):
    dynamics = _dynamics(torch.float32, latent_dim=32, embed_dim=16)
    inputs = _inputs(torch.float32, 5, 12, latent_dim=32)
    _assert_same(plan_fast, dynamics, inputs, atol=1e-5, rtol=1e-4, horizon=torch.tensor([12, 7, 12, 3, 9]), num_steps=6)


def test_no_create_graph_returns_detached_plan_equal_to_reference(plan_fast):
    dynamics = _dynamics(torch.float64)
    x0, x_goal, init_plan, _ = _inputs(torch.float64, 4, 6)
    kwargs = dict(horizon=torch.tensor([6, 3, 1, 5]), num_steps=5)
    ref, ref_losses = gdp_plan(dynamics, x0, x_goal, init_plan, return_losses=True, **kwargs)
    fast, fast_losses = plan_fast(dynamics, x0, x_goal, init_plan, return_losses=True, **kwargs)
    assert not fast.requires_grad
    torch.testing.assert_close(fast, ref, atol=1e-10, rtol=1e-10)
    torch.testing.assert_close(fast_losses, ref_losses, atol=1e-10, rtol=1e-10)
    # The steps past every horizon are never touched.
    short = plan_fast(dynamics, x0, x_goal, init_plan, horizon=3, num_steps=2)
    torch.testing.assert_close(short[:, 3:], init_plan[:, 3:])


def test_zero_steps_and_zero_horizon(plan_fast):
    dynamics = _dynamics(torch.float64)
    x0, x_goal, init_plan, _ = _inputs(torch.float64, 4, 6)
    for kwargs in (dict(horizon=6, num_steps=0), dict(horizon=0, num_steps=3)):
        ref, ref_losses = gdp_plan(dynamics, x0, x_goal, init_plan, return_losses=True, **kwargs)
        fast, fast_losses = plan_fast(dynamics, x0, x_goal, init_plan, return_losses=True, **kwargs)
        torch.testing.assert_close(fast, ref)
        torch.testing.assert_close(fast_losses, ref_losses)


@pytest.mark.parametrize("horizon", [torch.tensor([4, 2, 0, 3]), 6])
def test_plan_bound_matches_reference_and_binds(horizon, plan_fast):
    """Projected updates (``plan_bound``): the same plans, losses and outer gradients as the
    reference, every action inside the bound, and a plan the bound changed (or the test is vacuous)."""
    dynamics = _dynamics(torch.float64, weight_scale=4.0)
    x0, x_goal, init_plan, target = _inputs(torch.float64, 4, 6)
    inputs = (x0, x_goal, 1.5 * init_plan, target)  # some initial actions start outside the bound
    kwargs = dict(horizon=horizon, num_steps=5, plan_bound=0.8)
    ref = _assert_same(plan_fast, dynamics, inputs, atol=1e-8, rtol=1e-8, **kwargs)
    assert ref[0].abs().max() <= 0.8
    unbounded = gdp_plan(dynamics, *inputs[:3], horizon=horizon, num_steps=5)
    assert unbounded.abs().max() > 0.8 and not torch.allclose(unbounded, ref[0])
    at_test_time = plan_fast(dynamics, *inputs[:3], **kwargs)
    torch.testing.assert_close(at_test_time, ref[0], atol=1e-10, rtol=1e-10)


class _OtherDynamics(nn.Module):
    def __init__(self):
        super().__init__()
        self.linear = nn.Linear(16 + 2, 16)

    def forward(self, latent, action):
        return torch.tanh(self.linear(torch.cat([latent, action], -1)))


def test_other_dynamics_fall_back_to_reference_with_a_warning(plan_fast, monkeypatch):
    from upn_trl.modules.planners.fast import gdp_fast

    monkeypatch.setattr(gdp_fast, "_warned_fallback", set())  # warned once per class and process
    torch.manual_seed(0)
    dynamics = _OtherDynamics().double()
    assert not supports_fast_path(dynamics) and supports_fast_path(_dynamics(torch.float64))
    x0, x_goal, init_plan, _ = _inputs(torch.float64, 4, 6)
    with pytest.warns(UserWarning, match="autograd reference"):
        fast = plan_fast(dynamics, x0, x_goal, init_plan, horizon=4, num_steps=3)
    torch.testing.assert_close(fast, gdp_plan(dynamics, x0, x_goal, init_plan, horizon=4, num_steps=3))


def _batch(batch, plan_length, image_size, seed=0):
    from tensordict import TensorDict

    gen = torch.Generator().manual_seed(seed)
    horizon = torch.randint(1, plan_length + 1, (batch,), generator=gen)
    mask = torch.arange(plan_length).unsqueeze(0) < horizon.unsqueeze(1)
    return TensorDict({
        "pixels": torch.randint(0, 256, (batch, 3, image_size, image_size), generator=gen, dtype=torch.uint8),
        "goal_pixels": torch.randint(0, 256, (batch, 3, image_size, image_size), generator=gen, dtype=torch.uint8),
        "joint_state": torch.randn(batch, 4, generator=gen, dtype=torch.float64),
        "expert_action": torch.rand(batch, plan_length, 2, generator=gen, dtype=torch.float64) * 2 - 1,
        "mask": mask,
        "horizon": horizon,
    }, [batch])


@pytest.mark.parametrize("learn_step_sizes", [False, True])
@pytest.mark.parametrize("impl", ["fused", "fast"])
def test_imitation_loss_gradients_match_reference_through_planner_module(impl, learn_step_sizes):
    """Through the planner module, with the paper's fixed step sizes and with a schedule learned
    with the model (whose gradient then flows through every plan update)."""
    if impl == "fused":
        _kernels("fused")  # skips where the kernels cannot be built
    torch.manual_seed(0)
    upn = UPN(image_size=48, joint_state_dim=4, action_dim=2, latent_dim=32, action_embed_dim=16).double()
    batch = _batch(3, 5, 48)
    results = {}
    for name in ("reference", impl):
        planner = GDPPlannerModule(upn, planning_horizon=5, optim_steps=4, impl=name, learn_step_sizes=learn_step_sizes,
                                   step_sizes=[0.5, 0.25, 0.25, 0.25])
        torch.manual_seed(1)  # the same U(-1, 1) initial plan
        loss = ImitationLoss(planner)(batch)
        upn.zero_grad()
        loss["loss_imitation"].backward()
        results[name] = (loss, {n: p.grad.clone() for n, p in upn.named_parameters() if p.grad is not None})
    (ref_loss, ref_grads), (fast_loss, fast_grads) = results["reference"], results[impl]
    for key in ("loss_imitation", "plan_loss_first", "plan_loss_last"):
        torch.testing.assert_close(fast_loss[key], ref_loss[key], atol=1e-10, rtol=1e-10)
    assert ref_grads.keys() == fast_grads.keys()
    assert any(n.startswith("encoder.") for n in ref_grads) and any(n.startswith("dynamics.") for n in ref_grads)
    if learn_step_sizes:  # one gradient per update's step size, none of them zero
        assert ref_grads["plan_step_sizes.log_step_sizes"].abs().min() > 0
    for name in ref_grads:
        torch.testing.assert_close(fast_grads[name], ref_grads[name], atol=1e-8, rtol=1e-7, msg=lambda m: f"{name}: {m}")


@pytest.mark.parametrize("impl", ["fused", "fast"])
def test_planner_module_forward_matches_reference(impl):
    from tensordict import TensorDict

    if impl == "fused":
        _kernels("fused")
    torch.manual_seed(0)
    upn = UPN(image_size=48, joint_state_dim=4, action_dim=2)
    td = TensorDict({"pixels": torch.zeros(2, 3, 48, 48, dtype=torch.uint8),
                     "goal_pixels": torch.full((2, 3, 48, 48), 255, dtype=torch.uint8),
                     "joint_state": torch.zeros(2, 4)}, [2])
    out = {}
    for name in ("reference", impl):
        torch.manual_seed(3)
        out[name] = GDPPlannerModule(upn, planning_horizon=6, optim_steps=5, impl=name)(td.clone())
    torch.testing.assert_close(out[impl]["plan"], out["reference"]["plan"], atol=1e-5, rtol=1e-5)
    torch.testing.assert_close(out[impl]["action"], out["reference"]["action"], atol=1e-5, rtol=1e-5)


@pytest.mark.parametrize("variant", HAND_WRITTEN)
@pytest.mark.parametrize("horizon", [torch.tensor([4, 2, 0, 3]), torch.tensor([4, 4, 4, 4])])
def test_inner_gradient_backward_passes_gradcheck(horizon, variant):
    """The hand-written backward of one plan update (the second-order terms) against finite
    differences, for every differentiable input at once (float64), with the recursions as torch
    ops and as the fused kernels."""
    from upn_trl.modules.planners.fast.fused_ops import FusedOps
    from upn_trl.modules.planners.fast.inner_gradient import InnerGradient
    from upn_trl.modules.planners.fast.params import Params, consts_of
    from upn_trl.modules.planners.fast.torch_ops import TorchOps
    from upn_trl.modules.planners.gdp import horizon_mask

    kernels = _kernels(variant)
    ops = TorchOps() if kernels is None else FusedOps(kernels)

    dynamics = _dynamics(torch.float64, latent_dim=8, embed_dim=4)
    batch, steps = 4, 4
    x0, x_goal, init_plan, _ = _inputs(torch.float64, batch, steps, latent_dim=8)
    plan = init_plan.transpose(0, 1).contiguous().requires_grad_(True)
    masks_f = horizon_mask(horizon, steps, batch).t().unsqueeze(-1).double().contiguous()
    hmin = int(horizon.min())
    params = [dynamics.action_encoder[0].weight, dynamics.action_encoder[0].bias, dynamics.action_encoder[1].weight,
              dynamics.action_encoder[1].bias, dynamics.transition[0].weight, dynamics.transition[0].bias,
              dynamics.transition[1].weight, dynamics.transition[1].bias]

    def inner(plan, x0, x_goal, *tensors):
        # the derived constants (C W_x, ...) are rebuilt from the perturbed parameters
        enc_w, enc_b, enc_gamma, enc_beta, weight, bias, gamma, beta = tensors
        p = Params(enc_w, enc_b, enc_gamma, enc_beta, 1e-5, weight[:, :8], weight[:, 8:], bias, gamma, beta, 1e-5)
        return InnerGradient.apply(plan, x0, x_goal, *tensors, p, consts_of(p), list(masks_f.unbind(0)), masks_f,
                                   hmin, 0.85, ops)[0]

    assert torch.autograd.gradcheck(inner, (plan, x0, x_goal, *params), eps=1e-6, atol=1e-6, rtol=1e-5)


def test_test_time_planning_matches_reference_in_float32_with_per_sample_horizons(plan_fast):
    dynamics = _dynamics(torch.float32, latent_dim=32, embed_dim=16)
    x0, x_goal, init_plan, _ = _inputs(torch.float32, 5, 12, latent_dim=32)
    kwargs = dict(horizon=torch.tensor([12, 7, 12, 3, 9]), num_steps=6, return_losses=True)
    ref, ref_losses = gdp_plan(dynamics, x0, x_goal, init_plan, **kwargs)
    fast, fast_losses = plan_fast(dynamics, x0, x_goal, init_plan, **kwargs)
    torch.testing.assert_close(fast, ref, atol=1e-5, rtol=1e-4)
    torch.testing.assert_close(fast_losses, ref_losses, atol=1e-5, rtol=1e-4)
    assert not init_plan.requires_grad and torch.equal(init_plan, _inputs(torch.float32, 5, 12, latent_dim=32)[2])


@pytest.mark.parametrize("dtype,tol", [(torch.float64, 1e-10), (torch.float32, 1e-5)])
@pytest.mark.parametrize("horizon", [12, 7])
def test_test_time_planning_of_one_plan_matches_reference(dtype, tol, horizon, plan_fast):
    """B=1 takes its own adjoint step in the torch-op path (t_j as a [1, D] x [D, 1] GEMM) and runs
    on one kernel thread in the fused path; it must also leave the caller's init_plan alone (for
    B=1 the time-major view of it is contiguous, so a careless copy aliases it)."""
    dynamics = _dynamics(dtype, latent_dim=32, embed_dim=16)
    x0, x_goal, init_plan, _ = _inputs(dtype, 1, 12, latent_dim=32)
    before = init_plan.clone()
    kwargs = dict(horizon=horizon, num_steps=6, return_losses=True)
    ref, ref_losses = gdp_plan(dynamics, x0.detach(), x_goal.detach(), init_plan, **kwargs)
    fast, fast_losses = plan_fast(dynamics, x0.detach(), x_goal.detach(), init_plan, **kwargs)
    assert torch.equal(init_plan, before)
    assert (ref - init_plan).abs().max() > 0.1  # the plan moved: the comparison is not vacuous
    torch.testing.assert_close(fast, ref, atol=tol, rtol=tol)
    torch.testing.assert_close(fast_losses, ref_losses, atol=tol, rtol=tol)
