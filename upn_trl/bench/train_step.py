"""One measured section of the benchmark, run in its own process (``python -m upn_trl.bench.train_step
SECTION --json ...``) so that its peak RSS is its own. Prints one JSON line."""

from __future__ import annotations

import argparse
import json
import resource
import statistics
import time
from collections import Counter
from pathlib import Path

import torch
from tensordict import TensorDict

from upn_trl.bench.naive_upn import naive_imitation_loss
from upn_trl.modules import UPN, GDPPlannerModule
from upn_trl.objectives import ImitationLoss
from upn_trl.training.distributed import ProcessGroupRun
from upn_trl.training.threads import ThreadGovernor

SIZES = {
    # The paper's point-robot training size (supplementary): B=128, T=50, n_p=40, 84x84.
    "paper": dict(batch=128, plan_length=50, num_steps=40, image_size=84),
    # configs/upn_point.yaml (planner/gdp.yaml, trainer/cpu.yaml, env/point_fovg.yaml).
    "cpu": dict(batch=64, plan_length=16, num_steps=8, image_size=64),
}


def make_batch(batch, plan_length, image_size, seed=0):
    gen = torch.Generator().manual_seed(seed)
    horizon = torch.randint(1, plan_length + 1, (batch,), generator=gen)
    horizon[0] = plan_length
    return TensorDict({
        "pixels": torch.randint(0, 256, (batch, 3, image_size, image_size), generator=gen, dtype=torch.uint8),
        "goal_pixels": torch.randint(0, 256, (batch, 3, image_size, image_size), generator=gen, dtype=torch.uint8),
        "joint_state": torch.randn(batch, 4, generator=gen),
        "expert_action": torch.rand(batch, plan_length, 2, generator=gen) * 2 - 1,
        "mask": torch.arange(plan_length).unsqueeze(0) < horizon.unsqueeze(1),
        "horizon": horizon,
    }, [batch])


def use_device(device: str) -> torch.device:
    """The device to measure on; on CUDA with the options that help there (TF32 GEMMs and
    convolutions, cuDNN autotuning). The fused kernels are CPU-only: on CUDA measure ``fast``."""
    device = torch.device(device)
    if device.type == "cuda":
        torch.backends.cuda.matmul.allow_tf32 = True
        torch.backends.cudnn.allow_tf32 = True
        torch.backends.cudnn.benchmark = True
    return device


def synchronize(device) -> None:
    if torch.device(device).type == "cuda":
        torch.cuda.synchronize(device)


def make_update(impl, size, num_steps=None, seed=0, device="cpu", run=ProcessGroupRun()):
    """A closure doing one ImitationLoss + Adam update (impl: naive | reference | fast | fused).
    Under torchrun (``run``: :mod:`upn_trl.training.distributed`), this rank's slice of the batch
    through ``DistributedDataParallel``, as :func:`upn_trl.train.train` runs it."""
    cfg = SIZES[size]
    torch.manual_seed(seed)
    upn = UPN(image_size=cfg["image_size"], joint_state_dim=4, action_dim=2).to(device)
    steps = cfg["num_steps"] if num_steps is None else num_steps
    share = cfg["batch"] // run.world_size
    batch = make_batch(cfg["batch"], cfg["plan_length"], cfg["image_size"], seed)[run.rank * share:(run.rank + 1) * share]
    batch = batch.to(device)
    optim = torch.optim.Adam(upn.parameters(), lr=5e-4)
    if impl == "naive":
        loss_fn = lambda: naive_imitation_loss(upn, batch, steps)  # noqa: E731
    else:
        planner = GDPPlannerModule(upn, planning_horizon=cfg["plan_length"], optim_steps=steps, impl=impl)
        loss_module = run.wrap(ImitationLoss(planner))

        def loss_fn():
            with run.sharded_forward():
                return loss_module(batch)["loss_imitation"]

    def update():
        optim.zero_grad(set_to_none=True)
        loss = loss_fn()
        loss.backward()
        optim.step()
        return float(loss.detach())  # waits for the device: the update is timed whole

    return update


def peak_rss_mb():
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def time_updates(impl, size, updates, warmup, device="cpu", adapt_threads=False):
    update = make_update(impl, size, device=device)
    rss0 = peak_rss_mb()
    # With adapt_threads, the trainer's ThreadGovernor after every update, reading the machine every
    # half second; the warm-up then lasts long enough (2 s) for it to have decided.
    governor = ThreadGovernor(torch.get_num_threads(), check_every_s=0.5) if adapt_threads else None
    warm_until = time.perf_counter() + (2.0 if governor else 0.0)
    done = 0
    while done < warmup or time.perf_counter() < warm_until:
        update()
        done += 1
        if governor:
            governor.check()
    times, cpu_times = [], []
    for _ in range(updates):
        t, c = time.perf_counter(), time.process_time()
        update()
        times.append(time.perf_counter() - t)
        cpu_times.append(time.process_time() - c)
        if governor:
            governor.check()
    med = statistics.median(times)
    # CPU seconds of this process too: on a shared machine wall time includes time descheduled.
    out = dict(impl=impl, size=size, seconds=times, updates_per_s=1.0 / med, cpu_seconds=cpu_times,
               updates_per_cpu_s=1.0 / statistics.median(cpu_times), peak_rss_mb=peak_rss_mb(), rss_before_mb=rss0)
    if torch.device(device).type == "cuda":
        out.update(device=torch.cuda.get_device_name(device), peak_cuda_mb=torch.cuda.max_memory_allocated(device) / 2**20)
    return out


def profile_update(impl, size, num_steps):
    """ATen op events, GEMM FLOPs and GEMM shapes of one update with ``num_steps`` plan updates."""
    from torch.profiler import ProfilerActivity, profile

    update = make_update(impl, size, num_steps=num_steps)
    update()
    with profile(activities=[ProfilerActivity.CPU], record_shapes=True, with_flops=True) as prof:
        update()
    events = prof.events()
    aten = [e for e in events if e.name.startswith("aten::")]
    top = [e for e in aten if e.cpu_parent is None or not e.cpu_parent.name.startswith("aten::")]
    gemms = Counter()
    flops = 0
    for e in aten:
        flops += getattr(e, "flops", 0) or 0
        if e.name in ("aten::mm", "aten::addmm", "aten::bmm") and e.input_shapes:
            # mm(mat1, mat2[, out]), bmm(b1, b2[, out]), addmm(input, mat1, mat2, beta, alpha[, out])
            shapes = [tuple(s) for s in e.input_shapes]
            mats = shapes[1:3] if e.name == "aten::addmm" else shapes[0:2]
            if len(mats) == 2 and all(mats):
                gemms[f"{e.name}:{mats[0]}x{mats[1]}"] += 1
    return dict(impl=impl, size=size, num_steps=num_steps, events=len(events), aten_events=len(aten),
                aten_top_level=len(top), flops=flops, gemms=dict(gemms))


def plan_latency(impl, batch, plan_length=50, num_steps=40, repeats=5, device="cpu"):
    torch.manual_seed(0)
    upn = UPN(image_size=64, joint_state_dim=4, action_dim=2)
    planner = GDPPlannerModule(upn, planning_horizon=plan_length, optim_steps=num_steps, impl=impl).to(device)
    x0, x_goal = torch.randn(batch, 128, device=device), torch.randn(batch, 128, device=device)
    init = torch.rand(batch, plan_length, 2, device=device) * 2 - 1
    with torch.no_grad():
        planner.plan(x0, x_goal, horizon=plan_length, init_plan=init)
        times, cpu_times = [], []
        for _ in range(repeats):
            t, c = time.perf_counter(), time.process_time()
            planner.plan(x0, x_goal, horizon=plan_length, init_plan=init)
            synchronize(device)
            times.append(time.perf_counter() - t)
            cpu_times.append(time.process_time() - c)
    return dict(impl=impl, batch=batch, plan_length=plan_length, num_steps=num_steps, seconds=times,
                ms_per_plan=1000 * statistics.median(times), cpu_ms_per_plan=1000 * statistics.median(cpu_times),
                peak_rss_mb=peak_rss_mb())


def equivalence(impl, size, dtype=torch.float64, seed=0):
    """Max relative difference, ``impl`` (fast or fused) vs reference, of the imitation loss and of
    every parameter gradient of one update at ``size``, in float64 (the issue's meaningful
    comparison: at the paper's size float32 rounding is amplified by the ill-conditioned outer
    gradient)."""
    cfg = SIZES[size]
    batch = make_batch(cfg["batch"], cfg["plan_length"], cfg["image_size"], seed)
    batch["joint_state"], batch["expert_action"] = batch["joint_state"].to(dtype), batch["expert_action"].to(dtype)
    grads, losses = {}, {}
    for name in ("reference", impl):
        torch.manual_seed(seed)
        upn = UPN(image_size=cfg["image_size"], joint_state_dim=4, action_dim=2).to(dtype)
        planner = GDPPlannerModule(upn, planning_horizon=cfg["plan_length"], optim_steps=cfg["num_steps"], impl=name)
        torch.manual_seed(seed)  # the same initial plan
        loss = ImitationLoss(planner)(batch)["loss_imitation"]
        grads[name] = dict(zip([n for n, _ in upn.named_parameters()], torch.autograd.grad(loss, list(upn.parameters()))))
        losses[name] = float(loss)
    rel = {name: float((grads[impl][name] - g).abs().max() / g.abs().max().clamp_min(1e-300))
           for name, g in grads["reference"].items()}
    worst = max(rel, key=rel.get)
    return dict(impl=impl, size=size, dtype=str(dtype), loss_reference=losses["reference"],
                loss_rel_diff=abs(losses[impl] - losses["reference"]) / abs(losses["reference"]),
                max_grad_rel_diff=rel[worst], worst_parameter=worst, peak_rss_mb=peak_rss_mb())


def kernel_build_seconds():
    """Cold (empty cache) and warm (cached) build-and-load time of the fused planner kernels."""
    import tempfile

    from upn_trl.modules.planners.fast import FusedKernels
    from upn_trl.modules.planners.fast.kernel_build import build_libraries

    with tempfile.TemporaryDirectory() as cache:
        times = []
        for _ in range(2):  # the first compiles into the empty cache, the second finds it there
            t = time.perf_counter()
            FusedKernels(build_libraries(Path(cache)))
            times.append(time.perf_counter() - t)
    return dict(impl="fused", cold_build_s=times[0], warm_load_s=times[1], peak_rss_mb=peak_rss_mb())


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("section", choices=["train", "profile", "plan", "compile", "equivalence"])
    parser.add_argument("--impl", required=True, choices=["naive", "reference", "fast", "fused"],
                        help="naive (the paper's pseudo-code) | reference | fast (torch ops) | fused (C kernels)")
    parser.add_argument("--size", default="cpu", choices=sorted(SIZES))
    parser.add_argument("--updates", type=int, default=3)
    parser.add_argument("--warmup", type=int, default=1)
    parser.add_argument("--num-steps", type=int, default=2)
    parser.add_argument("--batch", type=int, default=1)
    parser.add_argument("--device", default="cpu", help="train and plan only: cpu | cuda (TF32 on)")
    parser.add_argument("--adapt-threads", action="store_true", help="train only: the trainer's ThreadGovernor")
    args = parser.parse_args()
    device = use_device(args.device)
    torch.manual_seed(0)
    if args.section == "compile":
        out = kernel_build_seconds()
    elif args.section == "equivalence":
        out = equivalence(args.impl, args.size)
    elif args.section == "train":
        out = time_updates(args.impl, args.size, args.updates, args.warmup, device, args.adapt_threads)
    elif args.section == "profile":
        out = profile_update(args.impl, args.size, args.num_steps)
    else:
        out = plan_latency(args.impl, args.batch, device=device)
    out["torch_threads"] = torch.get_num_threads()
    print(json.dumps(out))


if __name__ == "__main__":
    main()
