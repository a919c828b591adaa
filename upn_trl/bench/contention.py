"""Training updates/s on an idle machine and beside one busy neighbour, per OpenMP wait policy.

    python -m upn_trl.bench.contention [--size cpu] [--updates 40] [--settings default OMP_WAIT_POLICY=PASSIVE ...]

On a 2-core machine, a second busy process (even at nice 19) takes one of the two cores the
training's OpenMP team spins on; with libgomp's default wait policy the team's threads spin for
the core they lost at every parallel region. The ``adapt_threads`` row is the trainer's answer
(``trainer.adapt_threads``, :mod:`upn_trl.training.threads`): one thread fewer while another process
keeps a core busy. Each row times :mod:`upn_trl.bench.train_step`'s
``train`` section (the fused kernels) in a fresh process with the setting's environment variables
(libgomp reads them once, when it loads), first alone, then beside a ``while True: pass`` process.
Prints a table; the last line is the JSON of the results.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time

from upn_trl.runtime import malloc_environment

DEFAULT_SETTINGS = ("default", "adapt_threads", "OMP_WAIT_POLICY=PASSIVE", "GOMP_SPINCOUNT=10000", "OMP_NUM_THREADS=1")
"""``adapt_threads``: the trainer's default (``trainer.adapt_threads``), its ThreadGovernor."""


def updates_per_s(setting: str, size: str, updates: int) -> float:
    env = dict(os.environ, **malloc_environment())
    flags = []
    if setting == "adapt_threads":
        flags = ["--adapt-threads"]
    elif setting != "default":
        for assignment in setting.split():
            key, value = assignment.split("=", 1)
            env[key] = value
    cmd = [sys.executable, "-m", "upn_trl.bench.train_step", "train", "--impl", "fused", "--size", size,
           "--updates", str(updates), "--warmup", "3", *flags]
    out = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=1200, check=True)
    return float(json.loads(out.stdout.strip().splitlines()[-1])["updates_per_s"])


def main(argv=None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", default="cpu")
    parser.add_argument("--updates", type=int, default=40)
    parser.add_argument("--settings", nargs="+", default=list(DEFAULT_SETTINGS),
                        help="'default', 'adapt_threads' or space-separated VAR=value assignments, one process each")
    args = parser.parse_args(argv)
    rows = []
    for setting in args.settings:
        idle = updates_per_s(setting, args.size, args.updates)
        neighbour = subprocess.Popen([sys.executable, "-c", "while True: pass"])
        try:
            time.sleep(1.0)
            busy = updates_per_s(setting, args.size, args.updates)
        finally:
            neighbour.kill()
            neighbour.wait()
        rows.append({"setting": setting, "idle_updates_per_s": idle, "busy_neighbour_updates_per_s": busy})
        print(f"  {setting:32} idle {idle:7.2f}   one busy neighbour {busy:7.2f} upd/s", flush=True)
    reference = rows[0]["idle_updates_per_s"]
    print(f"\nslowdown against the first row's idle rate ({reference:.2f} upd/s):")
    for row in rows:
        print(f"  {row['setting']:32} idle x{reference / row['idle_updates_per_s']:.2f}   "
              f"busy neighbour x{reference / row['busy_neighbour_updates_per_s']:.2f}")
    results = {"size": args.size, "cpus": os.cpu_count(), "rows": rows}
    print(json.dumps(results))
    return results


if __name__ == "__main__":
    main()
