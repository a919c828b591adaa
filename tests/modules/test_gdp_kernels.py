"""The fused CPU kernels' build: cached per machine, atomic, on torch's own threads and GEMM, and a
clean fallback without a compiler. (Their math is tested through the planner:
tests/modules/test_gdp_fast.py runs every equivalence test with and without them, also with their
own GEMM on an uneven thread split, and gradchecks the backward each way.)"""
from __future__ import annotations

import re
import warnings
from pathlib import Path

import pytest
import torch

from upn_trl.modules import LatentDynamics
from upn_trl.modules.planners.fast import gdp_kernels
from upn_trl.modules.planners.gdp import gdp_plan
from upn_trl.modules.planners.fast.gdp_fast import gdp_plan_fast


def test_the_library_is_built_once_and_then_reused(tmp_path):
    first = gdp_kernels._build(tmp_path)
    stamp = first.stat().st_mtime_ns
    assert gdp_kernels._build(tmp_path) == first and first.stat().st_mtime_ns == stamp
    assert [p.name for p in tmp_path.iterdir()] == [first.name]  # no temporary left behind
    kernels = gdp_kernels.FusedKernels(first)
    assert kernels.supports(torch.zeros(2, 3), torch.zeros(3, dtype=torch.float32))
    assert not kernels.supports(torch.zeros(2, 3), torch.zeros(3, dtype=torch.float64))
    assert not kernels.supports(torch.zeros(3, 2).t())


def test_the_kernels_run_on_torch_s_openmp_runtime_and_gemm():
    kernels = gdp_kernels.kernels()
    assert kernels is not None
    maps = Path("/proc/self/maps").read_text()
    runtimes = {line.split()[-1] for line in maps.splitlines() if re.search(r"/lib(gomp|omp|iomp5)[-.\w]*\.so", line)}
    assert len(runtimes) <= 1, f"a second OpenMP runtime is loaded beside torch's: {sorted(runtimes)}"
    if torch.backends.mkl.is_available():
        assert all(kernels._blas.values()), "torch is built with MKL but its GEMM was not found"


@pytest.fixture
def fresh_kernel_state(monkeypatch, tmp_path):
    monkeypatch.setattr(gdp_kernels, "_loaded", None)
    monkeypatch.setattr(gdp_kernels, "_failed", False)
    monkeypatch.setenv("UPN_TRL_CACHE", str(tmp_path / "cache"))


def test_without_a_compiler_the_planner_warns_once_and_plans_with_torch_ops(fresh_kernel_state, monkeypatch):
    monkeypatch.setenv("CC", "no-such-compiler-here")
    with pytest.warns(UserWarning, match="fused planner kernels unavailable .*no C compiler"):
        assert gdp_kernels.kernels() is None
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # said once, not at every update
        assert gdp_kernels.kernels() is None
    torch.manual_seed(0)
    dynamics = LatentDynamics(8, action_dim=2, action_embed_dim=4).double()
    x0 = torch.randn(3, 8, dtype=torch.float64, requires_grad=True)
    goal, init = torch.randn(3, 8, dtype=torch.float64), torch.rand(3, 4, 2, dtype=torch.float64)
    plans = [fn(dynamics, x0, goal, init, horizon=torch.tensor([4, 2, 3]), num_steps=3, create_graph=True)
             for fn in (gdp_plan, gdp_plan_fast)]
    grads = [torch.autograd.grad(plan.square().sum(), x0)[0] for plan in plans]
    torch.testing.assert_close(plans[1], plans[0], atol=1e-10, rtol=1e-10)
    torch.testing.assert_close(grads[1], grads[0], atol=1e-10, rtol=1e-10)


def test_switched_off_by_the_environment(fresh_kernel_state, monkeypatch):
    monkeypatch.setenv("UPN_TRL_FUSED_KERNELS", "0")
    assert gdp_kernels.kernels() is None
    monkeypatch.setenv("UPN_TRL_FUSED_KERNELS", "1")
    assert gdp_kernels.kernels() is not None
