"""Training updates/s against the number of data-parallel processes (``torchrun``, gloo on CPU).

    python -m upn_trl.bench.data_parallel [--size cpu] [--updates 20] [--settings 1x1 1x2 2x1]

A setting ``PxT`` runs ``P`` processes of ``T`` torch threads each under ``torchrun --standalone``,
all training one global batch of the size's ``batch`` (each rank its ``1/P`` slice) with
:mod:`upn_trl.bench.train_step`'s synthetic batch, the fused kernels, ``ImitationLoss`` + Adam and
``DistributedDataParallel`` as :func:`upn_trl.train.train` builds them. ``1x2`` is what
``python -m upn_trl.train`` does on this 2-core machine; ``2x1`` is
``torchrun --nproc_per_node=2 -m upn_trl.train``. Both use the same two cores, so what ``2x1``
can gain is only what one process's two threads leave idle, minus the gradient all-reduce: the
curve is bounded by the cores, not by the method. Prints a table (and with ``--plot`` writes
updates/s against processes as a PNG); the last line is the JSON.
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from upn_trl.runtime import malloc_environment

DEFAULT_SETTINGS = ("1x1", "1x2", "2x1")


def _worker(size: str, updates: int, warmup: int, out: str) -> None:
    """One rank under torchrun: time ``updates`` DDP updates; rank 0 writes the medians to ``out``."""
    import torch

    from upn_trl.bench.train_step import make_update
    from upn_trl.training.distributed import ProcessGroupRun

    run = ProcessGroupRun.from_environment()
    update = make_update("fused", size, run=run)
    times = []
    for step in range(warmup + updates):
        start = time.perf_counter()
        update()
        run.barrier()  # the update ends when every rank is done
        if step >= warmup:
            times.append(time.perf_counter() - start)
    if run.is_main:
        Path(out).write_text(json.dumps({"median_s": statistics.median(times), "seconds": times,
                                         "threads_per_process": torch.get_num_threads()}))
    run.close()


def updates_per_s(setting: str, size: str, updates: int, warmup: int = 3) -> dict:
    processes, threads = (int(part) for part in setting.split("x"))
    env = dict(os.environ, **malloc_environment(), OMP_NUM_THREADS=str(threads))
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "result.json"
        cmd = [sys.executable, "-m", "torch.distributed.run", "--standalone", f"--nproc_per_node={processes}",
               "-m", "upn_trl.bench.data_parallel", "--worker", "--size", size, "--updates", str(updates),
               "--warmup", str(warmup), "--out", str(out)]
        done = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=1200)
        if done.returncode != 0:  # torchrun's summary names only the exit code: show the workers' last words before it
            lines = (done.stderr or done.stdout).strip().splitlines()
            starts = [i for i, line in enumerate(lines) if line.startswith("Traceback")]
            # a worker's traceback comes first, torchrun's own (ChildFailedError) last
            own = lines[:starts[-1]] if len(starts) > 1 else lines
            tail = "\n".join(own[-15:])
            raise RuntimeError(f"torchrun ({setting}, {size} size) exited with {done.returncode}:\n{tail}")
        result = json.loads(out.read_text())
    return {"setting": setting, "processes": processes, "threads_per_process": result["threads_per_process"],
            "updates_per_s": 1.0 / result["median_s"], "seconds": result["seconds"]}


def print_table(result: dict) -> None:
    rows = result["rows"]
    base = rows[0]["updates_per_s"]
    print(f"\ndata-parallel training ({result['size']} size, global batch {result['batch']}; torchrun, gloo):")
    print(f"  {'processes x threads':20} {'upd/s':>7} {'x ' + rows[0]['setting']:>8}")
    for row in rows:
        print(f"  {row['setting']:20} {row['updates_per_s']:7.2f} {row['updates_per_s'] / base:8.2f}")


def plot(result: dict, path: str | Path) -> Path:
    """Updates/s against processes, one line per thread count per process, written atomically."""
    from upn_trl.plots import save_figure
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(4.5, 3.2), dpi=100)
    for threads in sorted({row["threads_per_process"] for row in result["rows"]}):
        rows = sorted((r for r in result["rows"] if r["threads_per_process"] == threads), key=lambda r: r["processes"])
        ax.plot([r["processes"] for r in rows], [r["updates_per_s"] for r in rows], marker="o",
                label=f"{threads} thread{'s' if threads > 1 else ''} a process")
    ax.set_xlabel(f"torchrun processes ({result['cores']} cores)")
    ax.set_ylabel("updates/s (global batch %d)" % result["batch"])
    ax.set_xticks(sorted({row["processes"] for row in result["rows"]}))
    ax.set_ylim(bottom=0)
    ax.set_title(f"data-parallel training, {result['size']} size", fontsize=9)
    ax.legend(fontsize=8)
    return save_figure(fig, path, dpi=100)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", default="cpu")
    parser.add_argument("--updates", type=int, default=20)
    parser.add_argument("--warmup", type=int, default=3)
    parser.add_argument("--settings", nargs="+", default=list(DEFAULT_SETTINGS),
                        help="processes x threads each, e.g. 1x2 2x1")
    parser.add_argument("--plot", default=None, help="also write updates/s against processes to this PNG")
    parser.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--out", default=None, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.worker:
        _worker(args.size, args.updates, args.warmup, args.out)
        return
    from upn_trl.bench.train_step import SIZES

    result = {"size": args.size, "batch": SIZES[args.size]["batch"], "cores": os.cpu_count(),
              "rows": [updates_per_s(setting, args.size, args.updates, args.warmup) for setting in args.settings]}
    print_table(result)
    if args.plot:
        result["plot"] = str(plot(result, args.plot))
    print(json.dumps(result))


if __name__ == "__main__":
    main()
