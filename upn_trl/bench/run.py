"""The side-by-side benchmark of the planners: ``python -m upn_trl.bench.run [--quick] [--checkpoint PATH]``.

In one run (same seed): training updates/s of ImitationLoss + Adam with the naive transcription
(:mod:`upn_trl.bench.naive_upn`), ``impl="reference"``, ``impl="fast"`` (torch ops, as on a GPU) and
``impl="fused"`` (the C kernels) at the paper's size and at the default CPU config; ATen op events
and GEMM FLOPs per update (torch.profiler, measured at two small n_p and extrapolated linearly to
the configured n_p: every per-update cost is affine in n_p);
achieved GFLOP/s against this machine's sgemm rate for the same GEMM shapes; test-time planning
latency; GDP vs TorchRL's CEM / MPPI latency per action on the same latent model (1 and 64 envs,
image encoding included) and, with ``--checkpoint``, their MPC success rates vs planning time per
action (:mod:`upn_trl.bench.planners`, plot ``success_vs_time.png`` beside the JSON); renderer frames/s
when ``upn_trl/bench/render.py`` provides ``frames_per_second()``; PPO's env steps/s beside their limits
(:mod:`upn_trl.bench.rl_throughput`; ``--rl-only`` runs that section alone); the CPU-size update beside
one busy process, with and without ``trainer.adapt_threads`` (:mod:`upn_trl.bench.contention`;
``--contention-only``); updates/s against data-parallel processes under torchrun
(:mod:`upn_trl.bench.data_parallel`; ``--data-parallel-only``). Every measured section runs in its own
process (its peak RSS is its own). Writes ``outputs/bench/run.json`` and prints a table.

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
from functools import partial
from pathlib import Path

import torch

from upn_trl.bench import RESULTS_DIR
from upn_trl.bench.train_step import SIZES
from upn_trl.io import write_text
from upn_trl.runtime import malloc_environment

RESULTS = RESULTS_DIR / "run.json"
ENV = dict(os.environ, **malloc_environment())


def section(*args, timeout=1800, module="upn_trl.bench.train_step"):
    cmd = [sys.executable, "-m", module, *map(str, args)]
    t = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True, env=ENV, timeout=timeout)
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed:\n{proc.stderr[-3000:]}")
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    out["wall_s"] = time.perf_counter() - t
    out["command"] = " ".join(cmd[1:])
    print(f"  {out['command']}: {out['wall_s']:.1f} s", flush=True)
    return out


def save(results, path):
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    write_text(json.dumps(results, indent=1, default=str), path)


def device_name(device: str) -> str:
    if torch.device(device).type == "cuda":
        return torch.cuda.get_device_name(device)
    return platform.processor() or platform.machine()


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


def optional_hooks(args):
    hooks = {}
    render_file = Path(__file__).parent / "render.py"
    if render_file.exists():  # the renderer engineer's CLI, in its own process
        out = RESULTS.parent / "render_from_run.json"
        try:
            proc = subprocess.run([sys.executable, "-m", "upn_trl.bench.render", "--out", str(out)], env=ENV,
                                  capture_output=True, text=True, timeout=600)
            hooks["render"] = json.loads(out.read_text()) if proc.returncode == 0 else f"failed: {proc.stderr[-1000:]}"
        except Exception as err:  # reported in the results, not hidden
            hooks["render"] = f"failed: {type(err).__name__}: {err}"
    else:
        hooks["render"] = "upn_trl/bench/render.py not present; not run"
    return hooks


def reported_section(name, description, *args, module):
    """:func:`section` of ``module``, a failure reported in the results, not hidden or raised."""
    print(f"[{name}] {description}", flush=True)
    try:
        return section(*args, module=module)
    except Exception as err:
        return f"failed: {type(err).__name__}: {err}"


def rl_section():
    """PPO's env steps/s beside MuJoCo's, the renderer's and the encoder's rates, in its own process."""
    return reported_section("rl", "PPO collection throughput", module="upn_trl.bench.rl_throughput")


def contention_section():
    """The CPU-size update alone and beside one busy process, with the trainer's default
    (``trainer.adapt_threads``) and with the thread count fixed (:mod:`upn_trl.bench.contention`)."""
    return reported_section("contention", "one busy neighbour", "--settings", "default", "adapt_threads",
                            module="upn_trl.bench.contention")


def data_parallel_section(out):
    """The CPU-size update as 1 process x 1 / 2 threads and as 2 torchrun processes x 1 thread;
    the plot ``data_parallel.png`` beside the results ``out``."""
    return reported_section("data-parallel", "torchrun processes", "--plot", Path(out).with_name("data_parallel.png"),
                            module="upn_trl.bench.data_parallel")


def print_data_parallel(r):
    if isinstance(r, dict):
        from upn_trl.bench.data_parallel import print_table as print_data_parallel_table

        print_data_parallel_table(r)
    else:
        print(f"\ndata-parallel training: {r}")


def print_contention(r):
    if not isinstance(r, dict):
        print(f"\none busy neighbour: {r}")
        return
    print("\none busy neighbour (CPU-size update, fused; upd/s, and the slowdown against the same setting idle):")
    for row in r["rows"]:
        idle, busy = row["idle_updates_per_s"], row["busy_neighbour_updates_per_s"]
        name = {"default": "num_threads fixed", "adapt_threads": "trainer.adapt_threads"}.get(row["setting"], row["setting"])
        print(f"  {name:24} idle {idle:7.2f}   beside a busy process {busy:7.2f}   x{idle / busy:.2f} slower")


def print_rl(r):
    if isinstance(r, dict):
        from upn_trl.bench.rl_throughput import print_table as print_rl_table

        print_rl_table(r)
    else:
        print(f"\nPPO collection throughput: {r}")


def planner_sections(args):
    """GDP vs TorchRL's CEM / MPPI (:mod:`upn_trl.bench.planners`): latency per action always, success
    at equal time budgets with ``--checkpoint``, each in its own process."""
    ckpt = ["--checkpoint", args.checkpoint] if args.checkpoint else []
    out = {}
    print("[planners] latency", flush=True)
    try:
        sampling = ["--sampling", args.latency_sampling] if args.latency_sampling else []
        out["latency"] = section("latency", *ckpt, "--num-envs", args.latency_envs, *sampling, module="upn_trl.bench.planners")
    except Exception as err:  # reported in the results, not hidden
        out["latency"] = f"failed: {type(err).__name__}: {err}"
    if not args.checkpoint:
        out["success"] = "needs --checkpoint (a trained model); not run"
        return out
    print("[planners] success at equal time budgets", flush=True)
    try:
        out["success"] = section("success", *ckpt, "--episodes", args.episodes, "--gdp-steps", args.gdp_steps,
                                 "--sampling-settings", args.sampling_settings,
                                 "--plot", Path(args.out).with_name("success_vs_time.png"), module="upn_trl.bench.planners")
    except Exception as err:
        out["success"] = f"failed: {type(err).__name__}: {err}"
    return out


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="the CPU config only, 2 timed updates")
    parser.add_argument("--checkpoint", default=None,
                        help="a trained checkpoint folder (e.g. outputs/upn_point-s0/checkpoints/best): planner "
                             "latency with its weights, and success at equal time budgets")
    parser.add_argument("--episodes", type=int, default=64, help="test tasks per success-rate measurement")
    parser.add_argument("--gdp-steps", default="1,2,4,8", help="GDP planning-step counts for the success table")
    parser.add_argument("--sampling-settings", default="1x8,2x16,4x32",
                        help="CEM / MPPI iterations x candidates for the success table")
    parser.add_argument("--latency-envs", default="1,64", help="env counts of the planner latency section")
    parser.add_argument("--latency-sampling", default=None,
                        help="CEM / MPPI iterations x candidates of the latency section (default: what "
                             "upn_trl.evaluate planner=cem runs, 8x256: over a minute per call at 64 envs)")
    parser.add_argument("--planners-only", action="store_true", help="only the GDP / CEM / MPPI sections")
    parser.add_argument("--rl-only", action="store_true", help="only PPO's collection throughput (upn_trl.bench.rl_throughput)")
    parser.add_argument("--contention-only", action="store_true",
                        help="only the update beside one busy process (upn_trl.bench.contention)")
    parser.add_argument("--data-parallel-only", action="store_true",
                        help="only updates/s against torchrun processes (upn_trl.bench.data_parallel)")
    parser.add_argument("--device", default="cpu",
                        help="where the training-update and plan-latency sections run: cpu | cuda (TF32 on; the "
                             "other sections stay on the CPU)")
    parser.add_argument("--out", default=str(RESULTS))
    args = parser.parse_args()
    impls = ["naive", "reference", "fast", "fused"]
    sizes = ["cpu"] if args.quick else ["cpu", "paper"]
    device = args.device
    results = dict(machine=dict(platform=platform.platform(), cpus=os.cpu_count(), torch=torch.__version__,
                                threads=torch.get_num_threads(), device=device_name(device),
                                device_type=torch.device(device).type),
                   sizes={s: SIZES[s] for s in sizes},
                   train={}, profile={}, plan={})
    cache = {}
    only = [(name, run, show) for flag, name, run, show in (
        (args.rl_only, "rl_throughput", rl_section, print_rl),
        (args.contention_only, "contention", contention_section, print_contention),
        (args.data_parallel_only, "data_parallel", partial(data_parallel_section, args.out), print_data_parallel)) if flag]
    if only:  # one section alone
        for name, run, show in only:
            results[name] = run()
            save(results, args.out)
            show(results[name])
        print(f"\nwrote {args.out}")
        return
    if not args.planners_only:
        print("[compile] fused planner kernels", flush=True)
        results["compile"] = section("compile", "--impl", "fused")
        results["equivalence"] = {}
        for size in sizes:  # float64, one update: fused (the C kernels), then fast (torch ops) vs the reference
            for impl in ("fused", "fast"):
                print(f"[equivalence] {size}/{impl}", flush=True)
                results["equivalence"][f"{size}/{impl}"] = section("equivalence", "--impl", impl, "--size", size)
    for size in [] if args.planners_only else sizes:
        updates, warmup = (2, 1) if size == "paper" or args.quick else (4, 1)
        torch_op_census = None
        for impl in impls:
            key = f"{size}/{impl}"
            print(f"[train] {key}", flush=True)
            train = section("train", "--impl", impl, "--size", size, "--updates", updates, "--warmup", warmup,
                            "--device", device)
            p_lo = section("profile", "--impl", impl, "--size", size, "--num-steps", 1)
            p_hi = section("profile", "--impl", impl, "--size", size, "--num-steps", 2)
            n = SIZES[size]["num_steps"]
            # The profiler does not see the GEMMs inside the fused kernels; they are the torch-op
            # recursions' GEMMs (the same math, the same FLOPs), so the fused row is measured
            # against that census.
            census = (p_lo, p_hi)
            if impl == "fast":
                torch_op_census = census
            elif impl == "fused" and torch_op_census is not None:
                census = torch_op_census
            gemm_flops, gemm_s = gemm_model(*census, n, cache)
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
                gemm_census=f"{size}/fast" if census is torch_op_census and impl == "fused" else key,
            )
            save(results, args.out)  # partial results survive
    for impl in [] if args.planners_only else ["reference", "fast", "fused"]:
        for batch in (1, 64):
            print(f"[plan] {impl} B={batch}", flush=True)
            results["plan"][f"{impl}/B{batch}"] = section("plan", "--impl", impl, "--batch", batch, "--device", device)
    results["planners"] = planner_sections(args)
    save(results, args.out)
    if not args.planners_only:
        results["rl_throughput"] = rl_section()
        save(results, args.out)
        results["contention"] = contention_section()
        save(results, args.out)
        results["data_parallel"] = data_parallel_section(args.out)
        save(results, args.out)
    if not args.planners_only:
        print("[hooks]", flush=True)
        results["hooks"] = optional_hooks(args)
        save(results, args.out)
    print_table(results)
    print(f"\nwrote {args.out}")


def print_table(r):
    if r["train"]:
        print(f"\n{'config/impl':24} {'upd/s':>8} {'x naive':>8} {'peakMB':>8} {'ATen ev/upd':>12} {'top-lvl':>10} "
              f"{'GEMM GF/upd':>11} {'GF/s':>7} {'sgemm GF/s':>10} {'GEMM-only upd/s':>15}")
    for key, train in r["train"].items():
        prof = r["profile"][key]
        naive = r["train"][key.split("/")[0] + "/naive"]["updates_per_s"]
        print(f"{key:24} {train['updates_per_s']:8.3f} {train['updates_per_s'] / naive:8.2f} {train['peak_rss_mb']:8.0f} "
              f"{prof['aten_events_per_update']:12.0f} {prof['aten_top_level_per_update']:10.0f} "
              f"{prof['gemm_gflop_per_update']:11.1f} {prof['achieved_gemm_gflops']:7.1f} "
              f"{prof['sgemm_gflops_same_shapes']:10.1f} {prof['gemm_only_updates_per_s']:15.2f}")
    if r.get("machine", {}).get("device_type", "cpu") != "cpu":
        print(f"  (updates timed on {r['machine']['device']}; the sgemm reference is still this CPU's)")
    if any(p.get("gemm_census", key) != key for key, p in r["profile"].items()):
        print("  (fused: ATen events as profiled; its GEMM columns count the GEMMs inside the C kernels,\n"
              "   which the profiler does not see, by fast's census (its torch-op recursions): the same math)")
    if r.get("equivalence"):
        print("\nfloat64, one update, fused / fast vs reference (max relative difference):")
        for key, e in r["equivalence"].items():
            print(f"  {key:24} loss {e['loss_rel_diff']:.1e}   parameter gradients {e['max_grad_rel_diff']:.1e} "
                  f"(worst: {e['worst_parameter']})")
    if "compile" in r:
        c = r["compile"]
        print(f"\nfused planner kernels (impl=fused): build {c['cold_build_s']:.2f} s cold, "
              f"{c['warm_load_s']:.3f} s cached (no torch.compile is used)")
    if r["plan"]:
        print("\ntest-time planning, T=50, 40 updates (ms per plan, median; target <= 35 ms at B=1):")
    for key, plan in r["plan"].items():
        print(f"  {key:14} {plan['ms_per_plan']:9.1f} ms  (CPU {plan['cpu_ms_per_plan']:.1f} ms)   "
              f"peak {plan['peak_rss_mb']:.0f} MB")
    print_planners(r.get("planners", {}))
    if "rl_throughput" in r:
        print_rl(r["rl_throughput"])
    if "contention" in r:
        print_contention(r["contention"])
    if "data_parallel" in r:
        print_data_parallel(r["data_parallel"])
    if "hooks" in r:
        print("\nhooks:", json.dumps(r["hooks"], default=str)[:2000])


def print_planners(p):
    """The GDP / CEM / MPPI latency and success-vs-time tables."""
    lat = p.get("latency")
    if isinstance(lat, dict):
        print(f"\nplanning latency per action, encoding included (weights: {lat['weights']}); wall ms (CPU ms):")
        for n in [k for k in lat if k.isdigit()]:
            for name, row in lat[n].items():
                print(f"  {n:>3} env(s)  {name:5} {row['ms_per_action']:10.1f} ({row['cpu_ms_per_action']:.1f})  {row['config']}")
    elif lat is not None:
        print(f"\nplanning latency: {lat}")
    suc = p.get("success")
    if isinstance(suc, dict):
        print(f"\nsuccess vs planning time ({suc['episodes']} test tasks of {suc['task']}, T={suc['planning_horizon']}):")
        print(f"  {'planner':7} {'setting':26} {'success':>8} {'ms/action 1 env (CPU)':>22} "
              f"{'ms/batched action (CPU)':>24}")
        for row in suc["runs"]:
            setting = ", ".join(f"{k}={v}" for k, v in row["setting"].items())
            print(f"  {row['planner']:7} {setting:26} {row['success_rate']:8.3f} "
                  f"{row['ms_per_action_1env']:13.1f} ({row['cpu_ms_per_action_1env']:6.1f}) "
                  f"{row['ms_per_batched_action']:15.1f} ({row['cpu_ms_per_batched_action']:6.1f})")
        for key, clock in (("target", "wall"), ("target_cpu", "CPU")):
            t = suc.get(key, {})
            if t.get("gdp_ms") is not None:
                print(f"  target ({clock}, 1 env): GDP reaches CEM's best success {t['cem_best_success']:.3f} in "
                      f"{t['gdp_ms']:.1f} ms vs CEM's {t['cem_ms']:.1f} ms per action = "
                      f"{t['gdp_fraction_of_cem_time']:.3f} of CEM's time (target <= {t['target_fraction']}): "
                      f"{'met' if t['reached'] else 'not met'}")
            elif "cem_best_success" in t:
                print(f"  target ({clock}): no GDP setting reaches CEM's best success {t['cem_best_success']:.3f}: not met")
        if "plot" in suc:
            print(f"  plot: {suc['plot']}")
    elif suc is not None:
        print(f"\nsuccess at equal time budgets: {suc}")


if __name__ == "__main__":
    main()
