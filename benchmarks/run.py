"""The side-by-side benchmark of the planners: ``python -m benchmarks.run [--quick] [--checkpoint PATH]``.

In one run (same seed): training updates/s of ImitationLoss + Adam with the naive transcription
(:mod:`benchmarks.naive_upn`), ``impl="reference"`` and ``impl="fast"`` at the paper's size and at
the default CPU config; ATen op events and GEMM FLOPs per update (torch.profiler, measured at two
small n_p and extrapolated linearly to the configured n_p: every per-update cost is affine in n_p);
achieved GFLOP/s against this machine's sgemm rate for the same GEMM shapes; test-time planning
latency; CEM/MPPI latency per action on the same latent model; renderer frames/s when
``benchmarks/render.py`` provides ``frames_per_second()``. Every measured section runs in its own
process (its peak RSS is its own). Writes ``benchmarks/results/run.json`` and prints a table.

All subprocesses get ``MALLOC_MMAP_THRESHOLD_``/``MALLOC_TRIM_THRESHOLD_`` so glibc keeps freed
memory instead of returning it to the kernel: on this VM first-touching fresh pages is slow enough
to dominate a training update (several-fold, for every implementation alike).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

import torch

from benchmarks.train_step import SIZES

RESULTS = Path(__file__).parent / "results" / "run.json"
ENV = dict(os.environ, MALLOC_MMAP_THRESHOLD_="33554432", MALLOC_TRIM_THRESHOLD_="68719476736")


def section(*args, timeout=1800):
    cmd = [sys.executable, "-m", "benchmarks.train_step", *map(str, args)]
    t = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True, env=ENV, timeout=timeout)
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed:\n{proc.stderr[-3000:]}")
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    out["wall_s"] = time.perf_counter() - t
    out["command"] = " ".join(cmd[1:])
    print(f"  {out['command']}: {out['wall_s']:.1f} s", flush=True)
    return out


def extrapolate(a, b, key, n):
    """Linear in n_p through the two profiled points."""
    return a[key] + (b[key] - a[key]) * (n - a["num_steps"]) / (b["num_steps"] - a["num_steps"])


def sgemm_seconds(shape_key, repeats=50):
    """Seconds per call of this machine's torch.mm for the shape ``name:(m, k)x(k, n)``."""
    dims = shape_key.rsplit(":", 1)[1]
    (m, k), (k2, n) = [tuple(int(v) for v in s.strip("()").split(",") if v.strip()) for s in dims.split("x")]
    a, b = torch.randn(m, k), torch.randn(k2, n)
    for _ in range(5):
        a @ b
    t = time.perf_counter()
    for _ in range(repeats):
        a @ b
    return (time.perf_counter() - t) / repeats, 2 * m * k * n


def gemm_model(p_lo, p_hi, num_steps, cache):
    """Extrapolated GEMM count per shape, their FLOPs and their time at the measured sgemm rate."""
    flops, seconds = 0.0, 0.0
    for key in set(p_lo["gemms"]) | set(p_hi["gemms"]):
        count = extrapolate({"num_steps": p_lo["num_steps"], "c": p_lo["gemms"].get(key, 0)},
                            {"num_steps": p_hi["num_steps"], "c": p_hi["gemms"].get(key, 0)}, "c", num_steps)
        if key not in cache:
            cache[key] = sgemm_seconds(key)
        sec, fl = cache[key]
        flops += count * fl
        seconds += count * sec
    return flops, seconds


def cem_mppi_latency(num_envs, repeats=3, checkpoint=None):
    """Latency per action of torchrl's CEM and MPPI on the same latent model (T=50)."""
    from tensordict import TensorDict
    from tensordict.nn import TensorDictModule
    from torch import nn
    from torchrl.modules.planners import CEMPlanner, MPPIPlanner
    from torchrl.objectives.value import TDLambdaEstimator

    from upn_trl.modules import UPN, LatentPlanningEnv

    torch.manual_seed(0)
    upn = UPN(image_size=64, joint_state_dim=4, action_dim=2)
    if checkpoint:
        state = torch.load(checkpoint, map_location="cpu")
        upn.load_state_dict(state.get("upn", state))
    env = LatentPlanningEnv(upn.dynamics, 128, 2)
    # MPPI weights candidates by an advantage: TD(lambda) with a zero value network, i.e. the
    # discounted sum of the latent env's rewards (-Huber to the goal) along each candidate.
    zero_value = nn.Linear(128, 1)
    nn.init.zeros_(zero_value.weight)
    nn.init.zeros_(zero_value.bias)
    value = TDLambdaEstimator(
        gamma=1.0, lmbda=1.0,
        value_network=TensorDictModule(zero_value, in_keys=["latent"], out_keys=["state_value"]),
        time_dim=-1,
    )
    planners = {
        "cem": CEMPlanner(env, planning_horizon=50, optim_steps=5, num_candidates=100, top_k=10),
        "mppi": MPPIPlanner(env, value, temperature=1.0, planning_horizon=50, optim_steps=5, num_candidates=100, top_k=10),
    }
    td = TensorDict({"latent": torch.randn(num_envs, 128), "goal_latent": torch.randn(num_envs, 128)}, [num_envs])
    out = {}
    for name, planner in planners.items():
        with torch.no_grad():
            planner(td.clone())
            t = time.perf_counter()
            for _ in range(repeats):
                planner(td.clone())
        out[name] = dict(ms_per_action=1000 * (time.perf_counter() - t) / repeats,
                         config="T=50, 5 iterations, 100 candidates, top 10")
    return out


def optional_hooks(args):
    hooks = {}
    render_file = Path(__file__).parent / "render.py"
    if render_file.exists():  # the renderer engineer's CLI, in its own process
        out = RESULTS.parent / "render_from_run.json"
        try:
            proc = subprocess.run([sys.executable, "-m", "benchmarks.render", "--out", str(out)], env=ENV,
                                  capture_output=True, text=True, timeout=600)
            hooks["render"] = json.loads(out.read_text()) if proc.returncode == 0 else f"failed: {proc.stderr[-1000:]}"
        except Exception as err:  # reported in the results, not hidden
            hooks["render"] = f"failed: {type(err).__name__}: {err}"
    else:
        hooks["render"] = "benchmarks/render.py not present; not run"
    hooks["sampling_planners"] = {}
    for n in (1, 64):
        try:
            hooks["sampling_planners"][n] = cem_mppi_latency(n, checkpoint=args.checkpoint)
        except Exception as err:  # reported in the results, not hidden
            hooks["sampling_planners"][n] = f"failed: {type(err).__name__}: {err}"
    if not args.checkpoint:
        hooks["success_rates"] = "needs --checkpoint (a trained model); not run"
    return hooks


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="the CPU config only, 2 timed updates")
    parser.add_argument("--checkpoint", default=None, help="a trained UPN state dict, for the CEM/MPPI hooks")
    parser.add_argument("--out", default=str(RESULTS))
    args = parser.parse_args()
    impls = ["naive", "reference", "fast"]
    sizes = ["cpu"] if args.quick else ["cpu", "paper"]
    results = dict(machine=dict(platform=platform.platform(), cpus=os.cpu_count(), torch=torch.__version__,
                                threads=torch.get_num_threads()), sizes={s: SIZES[s] for s in sizes},
                   train={}, profile={}, plan={})
    cache = {}
    for size in sizes:
        updates, warmup = (2, 1) if size == "paper" or args.quick else (4, 1)
        for impl in impls:
            key = f"{size}/{impl}"
            print(f"[train] {key}", flush=True)
            train = section("train", "--impl", impl, "--size", size, "--updates", updates, "--warmup", warmup)
            p_lo = section("profile", "--impl", impl, "--size", size, "--num-steps", 1)
            p_hi = section("profile", "--impl", impl, "--size", size, "--num-steps", 2)
            n = SIZES[size]["num_steps"]
            gemm_flops, gemm_s = gemm_model(p_lo, p_hi, n, cache)
            sec = 1.0 / train["updates_per_s"]
            results["train"][key] = train
            results["profile"][key] = dict(
                profiled=[p_lo, p_hi],
                events_per_update=extrapolate(p_lo, p_hi, "events", n),
                aten_events_per_update=extrapolate(p_lo, p_hi, "aten_events", n),
                aten_top_level_per_update=extrapolate(p_lo, p_hi, "aten_top_level", n),
                profiler_gflop_per_update=extrapolate(p_lo, p_hi, "flops", n) / 1e9,
                gemm_gflop_per_update=gemm_flops / 1e9,
                achieved_gemm_gflops=gemm_flops / 1e9 / sec,
                sgemm_gflops_same_shapes=gemm_flops / 1e9 / gemm_s,
                gemm_only_updates_per_s=1.0 / gemm_s,
            )
            Path(args.out).parent.mkdir(parents=True, exist_ok=True)
            Path(args.out).write_text(json.dumps(results, indent=1, default=str))  # partial results survive
    for impl in ["reference", "fast"]:
        for batch in (1, 64):
            print(f"[plan] {impl} B={batch}", flush=True)
            results["plan"][f"{impl}/B{batch}"] = section("plan", "--impl", impl, "--batch", batch)
    print("[hooks]", flush=True)
    results["hooks"] = optional_hooks(args)
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(results, indent=1, default=str))
    print_table(results)
    print(f"\nwrote {args.out}")


def print_table(r):
    print(f"\n{'config/impl':18} {'upd/s':>8} {'x naive':>8} {'peakMB':>8} {'ATen ev/upd':>12} {'top-lvl':>10} "
          f"{'GEMM GF/upd':>11} {'GF/s':>7} {'sgemm GF/s':>10} {'GEMM-only upd/s':>15}")
    for key, train in r["train"].items():
        prof = r["profile"][key]
        naive = r["train"][key.split("/")[0] + "/naive"]["updates_per_s"]
        print(f"{key:18} {train['updates_per_s']:8.3f} {train['updates_per_s'] / naive:8.2f} {train['peak_rss_mb']:8.0f} "
              f"{prof['aten_events_per_update']:12.0f} {prof['aten_top_level_per_update']:10.0f} "
              f"{prof['gemm_gflop_per_update']:11.1f} {prof['achieved_gemm_gflops']:7.1f} "
              f"{prof['sgemm_gflops_same_shapes']:10.1f} {prof['gemm_only_updates_per_s']:15.2f}")
    print("\ntest-time planning, T=50, 40 updates (ms per plan, median):")
    for key, plan in r["plan"].items():
        print(f"  {key:14} {plan['ms_per_plan']:9.1f} ms   peak {plan['peak_rss_mb']:.0f} MB")
    print("\nhooks:", json.dumps(r["hooks"], default=str)[:2000])


if __name__ == "__main__":
    main()
