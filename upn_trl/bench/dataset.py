"""Dataset size and speed: bytes per demo, collection time, sampler throughput.

Run from any directory::

    python -m upn_trl.bench.dataset                 # full: 1,000 point demos, 200 reacher demos
    python -m upn_trl.bench.dataset --quick         # smaller counts, for a smoke run

Prints a table and writes ``outputs/bench/dataset.json``. Targets (from the design notes):
the paper's 40,000-demo reacher3_vovg set under 1 GB on disk, 1,000 point demos collected in
under 2 minutes, a B=128 64x64 batch sampled in well under 50 ms.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import tempfile
import time
from pathlib import Path

import torch

from upn_trl.bench import RESULTS_DIR
from upn_trl.data import DemoDataset, DemoSampler, collect_demos
from upn_trl.envs import render_scenes

PAPER_DATASET_SIZES = {"point_fovg": 10_000, "point_vovg": 20_000, "reacher3_fovg": 20_000, "reacher3_vovg": 40_000}


def _folder_bytes(path: Path) -> int:
    return sum(p.stat().st_size for p in path.rglob("*") if p.is_file())


def measure_collection(task: str, num_demos: int, num_val_demos: int, work_dir: Path) -> dict:
    """Collect ``num_demos`` + ``num_val_demos`` demos; return time, bytes per demo and the extrapolation."""
    start = time.perf_counter()
    path = collect_demos(task, num_demos, num_val_demos, seed=0, out_dir=work_dir / task, progress=False)
    seconds = time.perf_counter() - start
    start = time.perf_counter()
    dataset = DemoDataset.load(path)
    load_seconds = time.perf_counter() - start
    total = num_demos + num_val_demos
    bytes_per_demo = _folder_bytes(path) / total
    paper_demos = PAPER_DATASET_SIZES[task]
    return {
        "task": task,
        "num_demos": total,
        "collect_seconds": seconds,
        "torch_threads": torch.get_num_threads(),
        "demos_per_second": total / seconds,
        "load_verify_seconds": load_seconds,
        "bytes_per_demo": bytes_per_demo,
        "paper_num_demos": paper_demos,
        "paper_dataset_gb": bytes_per_demo * paper_demos / 1e9,
        "expert_success_rate": dataset.manifest["expert_success_rate"]["all"],
        "path": str(path),
    }


def _best_seconds_per_call(function, calls: int, rounds: int = 5) -> float:
    """Fastest round's mean seconds per call (like ``timeit``: the other rounds measured noise)."""
    best = float("inf")
    for _ in range(rounds):
        start = time.perf_counter()
        for call in range(calls):
            function(call)
        best = min(best, (time.perf_counter() - start) / calls)
    return best


def measure_sampler(path: str, image_size: int, batch_size: int = 128, max_horizon: int = 24,
                    num_batches: int = 20) -> dict:
    """Batches per second of ``DemoSampler.sample``, and how much of a batch is the envs' rendering.

    ``render_ms`` times the one ``render_scenes`` call of 2B images a batch makes; the rest
    (``ms_per_batch - render_ms``) is this package's index math and gathering.
    """
    split = DemoDataset.load(path).split("train")
    sampler = DemoSampler(split, batch_size=batch_size, max_horizon=max_horizon, image_size=image_size,
                          curriculum_updates=num_batches // 2, poisson_rate=3.0, seed=0)
    sampler.sample(0)  # warm-up
    seconds = _best_seconds_per_call(sampler.sample, num_batches)
    demos = split.demos[torch.arange(2 * batch_size) % len(split)]
    layouts, qpos = demos["layouts"], demos["qpos"][:, 0]
    render_seconds = _best_seconds_per_call(
        lambda _: render_scenes(split.task, layouts, qpos, image_size=image_size), num_batches
    )
    return {"task": split.task, "batch_size": batch_size, "image_size": image_size,
            "ms_per_batch": seconds * 1e3, "batches_per_second": 1 / seconds,
            "render_ms": render_seconds * 1e3, "index_and_gather_ms": (seconds - render_seconds) * 1e3}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer demos (smoke run)")
    parser.add_argument("--threads", type=int, nargs="+", default=[1, 2],
                        help="torch.set_num_threads values to time the sampler with (the CI machine has 2 cores)")
    args = parser.parse_args()
    point_demos, reacher_demos = (100, 20) if args.quick else (1000, 200)

    work_dir = Path(tempfile.mkdtemp(prefix="upn_dataset_bench_"))
    try:
        collections = [
            measure_collection("point_fovg", point_demos, 0, work_dir),
            measure_collection("reacher3_vovg", reacher_demos, 0, work_dir),
        ]
        samplers = []
        for threads in args.threads:
            torch.set_num_threads(threads)
            for c in collections:
                for image_size in (64, 84):
                    samplers.append({"torch_threads": threads, **measure_sampler(c["path"], image_size)})
    finally:
        shutil.rmtree(work_dir)

    print(f"{'task':<15}{'demos':>7}{'collect s':>11}{'demo/s':>9}{'bytes/demo':>12}{'paper set':>11}{'paper GB':>10}{'expert ok':>10}")
    for c in collections:
        print(f"{c['task']:<15}{c['num_demos']:>7}{c['collect_seconds']:>11.1f}{c['demos_per_second']:>9.0f}"
              f"{c['bytes_per_demo']:>12.0f}{c['paper_num_demos']:>11}{c['paper_dataset_gb']:>10.3f}"
              f"{c['expert_success_rate']:>10.2f}")
    print()
    print(f"{'task':<15}{'threads':>8}{'B':>5}{'image':>7}{'ms/batch':>10}{'batch/s':>9}{'render ms':>11}{'rest ms':>9}")
    for s in samplers:
        print(f"{s['task']:<15}{s['torch_threads']:>8}{s['batch_size']:>5}{s['image_size']:>7}{s['ms_per_batch']:>10.1f}"
              f"{s['batches_per_second']:>9.1f}{s['render_ms']:>11.1f}{s['index_and_gather_ms']:>9.1f}")

    RESULTS_DIR.mkdir(parents=True, exist_ok=True)
    result = {
        "quick": args.quick,
        "load_average": os.getloadavg(),
        "cpu_count": os.cpu_count(),
        "machine": platform.platform(),
        "collection": [{k: v for k, v in c.items() if k != "path"} for c in collections],
        "sampler": samplers,
    }
    print(f"\nload average during the run (1, 5, 15 min): {result['load_average']}; timings on a busy machine are upper bounds")
    out = RESULTS_DIR / "dataset.json"
    out.write_text(json.dumps(result, indent=2) + "\n")
    print(f"\nwrote {out}")


if __name__ == "__main__":
    main()
