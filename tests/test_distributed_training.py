"""Data-parallel training under torchrun (gloo, CPU): two ranks at half the batch each train the same
parameters as one process at the whole batch, and a rank killed mid-run brings the group back from
``checkpoints/latest`` under ``--max-restarts``."""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import torch

from cli_support import child_pids
from upn_trl.bench import data_parallel
from upn_trl.checkpoint import load_policy
from upn_trl.training.distributed import ProcessGroupRun



@pytest.fixture
def tiny(tiny_train_overrides, tiny_data) -> list[str]:
    """The tiny training run with validation and 'latest' every 2 updates, on the shared tiny data;
    one torch thread per rank in every set-up here, so each op splits its sums the same way."""
    return [*tiny_train_overrides, "trainer.total_updates=6", "trainer.val_every=2", "trainer.curriculum_updates=3",
            "trainer.adapt_threads=false", f"data.dir={tiny_data}"]


def _env() -> dict[str, str]:
    return {**os.environ, "OMP_NUM_THREADS": "1", "MUJOCO_GL": "egl", "HYDRA_FULL_ERROR": "0"}


def _torchrun(nproc: int, *extra: str) -> list[str]:
    return [sys.executable, "-m", "torch.distributed.run", "--standalone", f"--nproc_per_node={nproc}", *extra,
            "-m", "upn_trl.train"]


def _run(argv: list[str], cwd: Path) -> str:
    done = subprocess.run(argv, cwd=cwd, env=_env(), capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-3000:]
    return done.stdout


def _parameters(run: Path) -> dict[str, torch.Tensor]:
    policy, _ = load_policy(run / "checkpoints" / "latest")
    return {name: value.detach().clone() for name, value in policy.state_dict().items()}


def _assert_same_parameters(a: dict[str, torch.Tensor], b: dict[str, torch.Tensor]) -> None:
    assert a.keys() == b.keys()
    for name in a:
        torch.testing.assert_close(a[name], b[name], rtol=1e-4, atol=1e-5, msg=lambda m: f"{name}: {m}")


def test_two_ranks_at_half_the_batch_train_like_one_process(tiny, tmp_path):
    args = tiny
    _run([sys.executable, "-m", "upn_trl.train", *args, "trainer.num_threads=1", f"out_dir={tmp_path / 'one'}"], tmp_path)
    stdout = _run([*_torchrun(2), *args, "trainer.num_threads=2", f"out_dir={tmp_path / 'two'}"], tmp_path)

    assert len([line for line in stdout.splitlines() if line.startswith("{")]) == 1, "rank 0 alone prints the results"
    one, two = (tmp_path / "one" / "eval.json", tmp_path / "two" / "eval.json")
    _assert_same_parameters(_parameters(tmp_path / "one"), _parameters(tmp_path / "two"))
    results_one, results_two = json.loads(one.read_text()), json.loads(two.read_text())
    assert results_two["train"]["best_val_loss"] == pytest.approx(results_one["train"]["best_val_loss"], rel=1e-4)
    assert results_two["train"]["updates"] == 6


def _logged_steps(run: Path) -> int:
    files = list((run / "logs").rglob("train/loss_imitation.csv"))
    lines = files[0].read_text().splitlines() if files else []
    return max((int(line.split(",")[0]) for line in lines if line), default=-1)


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="finds torchrun's workers through /proc")
def test_a_killed_rank_restarts_the_group_from_latest(tiny, tmp_path):
    args = [*tiny, "trainer.num_threads=2"]
    _run([*_torchrun(2), *args, f"out_dir={tmp_path / 'whole'}"], tmp_path)

    killed = tmp_path / "killed"
    agent = subprocess.Popen([*_torchrun(2, "--max-restarts=1"), *args, f"out_dir={killed}"], cwd=tmp_path,
                             env=_env(), stdout=open(tmp_path / "killed.out", "w"),
                             stderr=open(tmp_path / "killed.err", "w"))
    deadline = time.time() + 240
    while _logged_steps(killed) < 3:  # past update 2's validation and 'latest'
        assert agent.poll() is None, (tmp_path / "killed.err").read_text()[-3000:]
        assert time.time() < deadline, "the run did not get there"
        time.sleep(0.02)
    workers = sorted(child_pids(agent.pid))  # torchrun's worker processes
    assert len(workers) == 2, workers
    os.kill(workers[-1], signal.SIGKILL)
    assert agent.wait(timeout=300) == 0, (tmp_path / "killed.err").read_text()[-3000:]

    assert "resuming from" in (tmp_path / "killed.out").read_text(), "the restarted group resumed from 'latest'"
    _assert_same_parameters(_parameters(tmp_path / "whole"), _parameters(killed))
    assert json.loads((killed / "eval.json").read_text())["train"]["updates"] == 6


def test_one_process_is_a_run_of_one(monkeypatch):
    monkeypatch.delenv("WORLD_SIZE", raising=False)
    run = ProcessGroupRun.from_environment()
    assert (run.rank, run.world_size, run.is_main, run.distributed) == (0, 1, True, False)
    module = torch.nn.Linear(2, 2)
    assert run.wrap(module) is module and run.all_agree(True) and not run.all_agree(False)
    assert run.any_rank(True) and not run.any_rank(False)
    assert run.main_first(lambda: 7) == 7
    assert ProcessGroupRun(rank=1, world_size=4, local_world_size=2).threads_per_rank(2) == 1
    assert ProcessGroupRun(world_size=2, local_world_size=2).threads_per_rank(8) == 4


def test_a_batch_that_does_not_split_over_the_ranks_is_one_line(tiny, tmp_path):
    done = subprocess.run([*_torchrun(2), *tiny, "trainer.batch_size=9",
                           f"out_dir={tmp_path / 'run'}"], cwd=tmp_path, env=_env(), capture_output=True, text=True,
                          timeout=300)
    assert done.returncode != 0
    assert "error: trainer.batch_size=9 must split evenly over the 2 torchrun processes" in done.stderr
    assert not (tmp_path / "run" / "checkpoints").exists()


def test_the_benchmark_times_one_and_two_processes_and_plots_them(tmp_path):
    rows = [data_parallel.updates_per_s(setting, "cpu", updates=1, warmup=0) for setting in ("1x1", "2x1")]
    assert [(row["processes"], row["threads_per_process"]) for row in rows] == [(1, 1), (2, 1)]
    assert all(row["updates_per_s"] > 0 and len(row["seconds"]) == 1 for row in rows)
    path = data_parallel.plot({"rows": rows, "size": "cpu", "batch": 64, "cores": 2}, tmp_path / "bench" / "dp.png")
    assert path.stat().st_size > 1000


def test_a_failed_benchmark_worker_raises_with_its_own_error():
    # an unknown size fails inside the torchrun worker (SIZES lookup); the error must carry its traceback's end
    with pytest.raises(RuntimeError, match=r"(?s)torchrun \(1x1, no_such_size size\) exited with .*no_such_size"):
        data_parallel.updates_per_s("1x1", "no_such_size", updates=1, warmup=0)
