"""The fused CPU kernels' build and binding: built once per machine (cached, atomic), on torch's own
threads and GEMM; a binding that reads the C prototypes and refuses a wrong argument with one clear
error instead of corrupting memory; impl="fused" where it cannot run. (Their math is tested through
the planner: tests/modules/test_gdp_fast.py runs every equivalence test and the gradcheck with the
kernels, with their own GEMM on an uneven thread split, and with torch ops.)"""
from __future__ import annotations

import configparser
import fnmatch
import re
import warnings
from pathlib import Path

import pytest
import torch

from upn_trl.modules import UPN, GDPPlannerModule, LatentDynamics
from upn_trl.modules.planners.fast import FusedKernels, FusedKernelsUnavailable, gdp_plan_fused, load_kernels
from upn_trl.modules.planners.fast import gdp_fast, kernel_binding, kernel_build
from upn_trl.modules.planners.fast.kernel_binding import parse_prototypes
from upn_trl.modules.planners.gdp import gdp_plan

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def kernels():
    try:
        return load_kernels()
    except FusedKernelsUnavailable as error:
        pytest.skip(str(error))


def test_the_libraries_are_built_once_and_then_reused(tmp_path, kernels):
    first = kernel_build.build_libraries(tmp_path)
    assert set(first) == {torch.float32, torch.float64}
    stamps = {path: path.stat().st_mtime_ns for path in first.values()}
    assert kernel_build.build_libraries(tmp_path) == first
    assert all(path.stat().st_mtime_ns == stamp for path, stamp in stamps.items())
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(p.name for p in first.values())  # no temporary left
    assert isinstance(FusedKernels(first).unroll.kernel, kernel_binding.Kernel)


def test_the_kernels_run_on_torch_s_openmp_runtime_and_gemm(kernels):
    maps = Path("/proc/self/maps").read_text()
    runtimes = {line.split()[-1] for line in maps.splitlines() if re.search(r"/lib(gomp|omp|iomp5)[-.\w]*\.so", line)}
    assert len(runtimes) <= 1, f"a second OpenMP runtime is loaded beside torch's: {sorted(runtimes)}"
    if torch.backends.mkl.is_available():
        assert all(kernels._blas.values()), "torch is built with MKL but its GEMM was not found"


def test_the_c_source_ships_as_package_data():
    setup = configparser.ConfigParser()
    setup.read(REPO / "setup.cfg")
    patterns = setup["options.package_data"]["upn_trl.modules.planners.fast"].split()
    assert any(fnmatch.fnmatch(kernel_build.SOURCE.name, pattern) for pattern in patterns)
    assert kernel_build.SOURCE.is_file()


# -------------------------------------------------------------------- the prototypes

def test_every_kernel_the_planner_calls_is_read_from_the_c_source():
    prototypes = parse_prototypes(kernel_build.SOURCE.read_text())
    assert set(prototypes) == {"unroll", "adjoint", "adjoint_reversed", "unroll_reversed", "action_encoder",
                               "action_encoder_adjoint", "action_encoder_backward", "action_encoder_backward_finish"}
    unroll = prototypes["unroll"]
    assert unroll.rows == "B" and set(unroll.dims) == {"H", "B", "D", "E"} and set(unroll.scalars) == {"eps", "hmin"}
    shapes = {p.name: p.describe() for p in unroll.tensors}
    assert shapes["x"] == "[H + 1, B, D]" and shapes["masks"] == "[H, B, 1]" and shapes["work"] == "[B, D]"
    assert [p.name for p in unroll.tensors if p.nullable] == ["masks"]
    assert [p.name for p in unroll.tensors if p.scratch] == ["work"]
    assert len(unroll.argtypes) == 22  # every parameter, in the C order


@pytest.mark.parametrize("prototype, message", [
    ("void k(const real_t* a,\n         long R, int threads) {\n  PARALLEL_ROWS(R, threads)\n}",
     r"k: parameter a: its comment must open with its shape"),
    ("void k(const real_t* a, const real_t* b,  /* [R] */\n         long R, int threads) {\n  PARALLEL_ROWS(R, threads)\n}",
     r"k: a commented line must declare one parameter"),
    ("void k(const real_t* a,  /* [R, Q] */\n         long R, int threads) {\n  PARALLEL_ROWS(R, threads)\n}",
     r"k: each dimension in a shape must be a long parameter"),
    ("void k(const real_t* a,  /* [R, 2 * E] */\n         long R, long E, int threads) {\n}",
     r"k: parameter a: cannot read the dimension '2 \* E'"),
    ("void k(const real_t* a,  /* [R] */\n         real_t beta, long R, int threads) {\n  PARALLEL_ROWS(R, threads)\n}",
     r"k: the binding passes tensors .* not real_t beta"),
])
def test_a_prototype_out_of_form_is_refused_by_name(prototype, message):
    with pytest.raises(ValueError, match=message):
        parse_prototypes(prototype)


# -------------------------------------------------------------------- the checked calls

def _encoder_adjoint_args(rows=5, embed=8, actions=2, dtype=torch.float32):
    gen = torch.Generator().manual_seed(0)
    new = lambda *shape: torch.randn(*shape, generator=gen, dtype=dtype)  # noqa: E731
    return dict(grad_u=new(rows, embed), sa=new(rows, embed), na=new(rows, embed), VcT=new(actions, embed),
                gna=new(rows, embed), ta=new(rows, 1), qa=new(rows, embed), grad=new(rows, actions))


@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
def test_a_checked_call_computes_what_its_comment_says(kernels, dtype):
    args = _encoder_adjoint_args(dtype=dtype)
    kernels.action_encoder_adjoint(**args)
    gna = args["grad_u"] * args["sa"]
    ta = (gna * args["na"]).mean(-1, keepdim=True)
    qa = gna - args["na"] * ta
    tol = dict(atol=1e-5, rtol=1e-5) if dtype == torch.float32 else {}
    torch.testing.assert_close(args["qa"], qa, **tol)
    torch.testing.assert_close(args["grad"], qa @ args["VcT"].t(), **tol)


@pytest.mark.parametrize("change, error, message", [
    (dict(sa=lambda t: t.double()), TypeError,
     r"^action_encoder_adjoint: argument 'sa' is torch.float64; this call's tensors are torch.float32 "
     r"\(from 'grad_u'\)$"),
    (dict(na=lambda t: t[:, :7].contiguous()), ValueError,
     r"^action_encoder_adjoint: argument 'na' has shape \[5, 7\]; the kernel reads \[R, E\] = \[5, 8\] "),
    (dict(grad=lambda t: t.t().contiguous().t()), ValueError,
     r"^action_encoder_adjoint: argument 'grad' is not contiguous \(strides \(1, 5\)\)"),
    (dict(ta=lambda t: t.reshape(5)), ValueError,
     r"^action_encoder_adjoint: argument 'ta' has shape \[5\]; the kernel reads \[R, 1\]$"),
    (dict(qa=lambda t: t.to("meta")), ValueError,
     r"^action_encoder_adjoint: argument 'qa' is on meta; the kernels run on the CPU$"),
    (dict(gna=lambda t: None), TypeError, r"^action_encoder_adjoint: argument 'gna' is None; only \[\] may be$"),
    (dict(VcT=lambda t: t.numpy()), TypeError, r"^action_encoder_adjoint: argument 'VcT' must be a tensor, got ndarray$"),
    (dict(grad_u=lambda t: t.half()), TypeError,
     r"^action_encoder_adjoint: argument 'grad_u' must be a tensor of torch.float32 or torch.float64, got torch.float16$"),
])
def test_the_binding_refuses_a_wrong_argument_by_name(kernels, change, error, message):
    args = _encoder_adjoint_args()
    for name, edit in change.items():
        args[name] = edit(args[name])
    with pytest.raises(error, match=message):
        kernels.action_encoder_adjoint(**args)


def test_the_binding_refuses_missing_unknown_and_ill_typed_arguments(kernels):
    args = _encoder_adjoint_args()
    with pytest.raises(TypeError, match=r"action_encoder_adjoint\(\) missing 1 required keyword-only argument: 'grad'"):
        kernels.action_encoder_adjoint(**{k: v for k, v in args.items() if k != "grad"})
    with pytest.raises(TypeError, match=r"action_encoder_adjoint\(\) got an unexpected keyword argument 'R'"):
        kernels.action_encoder_adjoint(**args, R=5)  # dimensions come from the shapes, never the caller
    with pytest.raises(TypeError, match=r"action_encoder_adjoint\(\) takes 0 positional arguments"):
        kernels.action_encoder_adjoint(*args.values())  # by name only: no order to get wrong
    steps, batch, latent, embed = 3, 2, 4, 5
    new = lambda *shape: torch.zeros(*shape)  # noqa: E731
    unroll = dict(u=new(steps, batch, embed), w_u_t=new(embed, latent), bias=new(latent), w_x_t=new(latent, latent),
                  gamma=new(latent), beta=new(latent), eps=1e-5, masks=None, hmin=1.5, x=new(steps + 1, batch, latent),
                  n=new(steps, batch, latent), rstd=new(steps, batch, 1), scale=new(steps, batch, latent),
                  d1=new(steps, batch, latent), d2=new(steps, batch, latent))
    with pytest.raises(TypeError, match=r"^unroll: argument 'hmin' must be an int, got 1.5$"):
        kernels.unroll(**unroll)
    unroll["hmin"], unroll["x"] = steps, new(steps, batch, latent)
    with pytest.raises(ValueError, match=r"^unroll: argument 'x' has shape \[3, 2, 4\]; the kernel reads "
                                         r"\[H \+ 1, B, D\] = \[4, 2, 4\]"):
        kernels.unroll(**unroll)
    unroll["x"] = new(steps + 1, batch, latent)
    kernels.unroll(**unroll)  # masks=None (NULL) is allowed: every row valid
    assert torch.isfinite(unroll["x"]).all() and (unroll["rstd"] > 0).all()


def test_a_bound_call_is_checked_once_and_reruns_on_the_same_tensors(kernels):
    args = _encoder_adjoint_args()
    with pytest.raises(ValueError, match=r"^action_encoder_adjoint: argument 'grad' is not contiguous"):
        kernels.action_encoder_adjoint.bind(**dict(args, grad=args["grad"].t().contiguous().t()))
    bound = kernels.action_encoder_adjoint.bind(**args)
    bound()
    first = args["grad"].clone()
    args["grad_u"].mul_(2)  # new contents, same tensor
    bound()
    torch.testing.assert_close(args["grad"], 2 * first)


# -------------------------------------------------------------------- where fused cannot run

def test_fused_refuses_tensors_off_the_cpu_or_of_another_dtype(kernels):
    dynamics = LatentDynamics(8, action_dim=2, action_embed_dim=4)
    x0, goal, init = torch.zeros(3, 8), torch.zeros(3, 8), torch.zeros(3, 4, 2)
    with pytest.raises(ValueError, match=r"impl 'fused' runs its C kernels on float32 / float64 CPU tensors; "
                                         r"x_goal is torch.float32 on meta: use impl='fast'"):
        gdp_plan_fused(dynamics, x0, goal.to("meta"), init, horizon=4, num_steps=1)
    with pytest.raises(ValueError, match=r"x0 is torch.bfloat16 on cpu: use impl='fast'"):
        gdp_plan_fused(dynamics, x0.bfloat16(), goal, init, horizon=4, num_steps=1)


@pytest.fixture
def no_compiler(monkeypatch, tmp_path):
    monkeypatch.setattr(kernel_binding, "_loaded", None)
    monkeypatch.setattr(kernel_binding, "_failure", None)
    monkeypatch.setattr(gdp_fast, "_warned_unavailable", False)
    monkeypatch.setenv("UPN_TRL_CACHE", str(tmp_path / "cache"))
    monkeypatch.setenv("CC", "no-such-compiler-here")


def test_without_a_compiler_fused_warns_once_and_runs_the_torch_ops(no_compiler):
    with pytest.raises(FusedKernelsUnavailable, match=r"cannot be built here: no C compiler \(no-such-compiler-here\)"):
        load_kernels()
    torch.manual_seed(0)
    upn = UPN(image_size=48, joint_state_dim=4, action_dim=2, latent_dim=8, action_embed_dim=4).double()
    with pytest.warns(UserWarning, match=r"no C compiler .*impl 'fused' runs the torch ops of impl 'fast'"):
        planner = GDPPlannerModule(upn, planning_horizon=4, optim_steps=3, impl="fused")  # said when built
    x0 = torch.randn(3, 8, dtype=torch.float64, requires_grad=True)
    goal, init = torch.randn(3, 8, dtype=torch.float64), torch.rand(3, 4, 2, dtype=torch.float64)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # said once, not at every update
        plan = planner.plan(x0, goal, horizon=torch.tensor([4, 2, 3]), init_plan=init, create_graph=True)
    ref = gdp_plan(upn.dynamics, x0, goal, init, horizon=torch.tensor([4, 2, 3]), num_steps=3, create_graph=True)
    torch.testing.assert_close(plan, ref, atol=1e-10, rtol=1e-10)
    grads = [torch.autograd.grad(p.square().sum(), x0)[0] for p in (plan, ref)]
    torch.testing.assert_close(grads[0], grads[1], atol=1e-10, rtol=1e-10)
