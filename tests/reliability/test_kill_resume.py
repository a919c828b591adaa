"""SIGKILL mid-run, start again with the same out_dir: same weights and metrics as an uninterrupted run."""
from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import torch

from reliability_support import TINY, cli_env, compose_train
from upn_trl.checkpoint import CheckpointCorruptError, CheckpointMismatchError, load_metadata, load_planner
from upn_trl.train import train

# eval.json entries that are timings or paths, not results
_NOT_RESULTS = {"eval_wall_s", "wall_s", "train_wall_s", "gif", "best_checkpoint", "curves"}


def _results(value):
    if isinstance(value, dict):
        return {k: _results(v) for k, v in value.items() if k not in _NOT_RESULTS}
    return value


def _train(out_dir: Path, data: Path, cwd: Path, tag: str) -> subprocess.Popen:
    """Starts ``python -m upn_trl.train``; its stdout and stderr go to ``<cwd>/<tag>.out|.err``
    (files, not pipes: nothing blocks while the test only polls)."""
    # One thread per process: the two runs go side by side on two cores, and the sums inside each
    # op are split the same way in both.
    return subprocess.Popen(
        [sys.executable, "-m", "upn_trl.train", *TINY, f"out_dir={out_dir}", f"data.dir={data}"],
        cwd=cwd, stdout=open(cwd / f"{tag}.out", "w"), stderr=open(cwd / f"{tag}.err", "w"),
        env=cli_env(OMP_NUM_THREADS="1"),
    )


def _finish(process: subprocess.Popen, cwd: Path, tag: str) -> str:
    process.wait(timeout=300)
    assert process.returncode == 0, (cwd / f"{tag}.err").read_text()[-3000:]
    return (cwd / f"{tag}.out").read_text()


def _csv_steps(run: Path, name: str = "loss_imitation") -> list[int]:
    files = list((run / "logs").rglob(f"train/{name}.csv"))
    if not files:
        return []
    return [int(line.split(",")[0]) for line in files[0].read_text().splitlines() if line]


def _kill_once_logged(process: subprocess.Popen, run: Path, step: int) -> int:
    """SIGKILLs ``process`` once it has logged update ``step`` (validation, and the 'latest'
    checkpoint, come every 2 updates: an even ``step`` has one just behind it, and the resumed run
    redoes logged work, which must not show twice in the logs). Returns the update it will resume at."""
    deadline = time.time() + 240
    while max(_csv_steps(run), default=-1) < step:
        assert process.poll() is None, "finished before it could be killed"
        assert time.time() < deadline, "the run did not get there"
        time.sleep(0.05)
    process.send_signal(signal.SIGKILL)
    process.wait()
    assert process.returncode == -signal.SIGKILL
    assert not (run / "eval.json").exists()
    return load_metadata(run / "checkpoints" / "latest")[1]["update"]


def test_sigkill_then_resume_matches_uninterrupted_run(tiny_data, tmp_path):
    reference = _train(tmp_path / "reference", tiny_data, tmp_path, "reference")
    run = tmp_path / "victim"
    latest = run / "checkpoints" / "latest"
    assert _kill_once_logged(_train(run, tiny_data, tmp_path, "first"), run, step=2) == 2
    assert _kill_once_logged(_train(run, tiny_data, tmp_path, "second"), run, step=4) == 4
    assert f"resuming from {latest} at update 2" in (tmp_path / "second.out").read_text()
    assert f"resuming from {latest} at update 4" in _finish(_train(run, tiny_data, tmp_path, "third"), tmp_path, "third")
    _finish(reference, tmp_path, "reference")

    ref = json.loads((tmp_path / "reference" / "eval.json").read_text())
    got = json.loads((tmp_path / "victim" / "eval.json").read_text())
    assert _results(got) == _results(ref)
    for name in ("best", "latest"):
        a, _ = load_planner(tmp_path / "reference" / "checkpoints" / name)
        b, _ = load_planner(tmp_path / "victim" / "checkpoints" / name)
        for (key, x), y in zip(a.model.state_dict().items(), b.model.state_dict().values()):
            assert torch.equal(x, y), f"{name}: {key} differs"
    assert load_metadata(tmp_path / "victim" / "checkpoints" / "latest")[1] == \
        load_metadata(tmp_path / "reference" / "checkpoints" / "latest")[1]
    # The CSV log continued in place: every step once, the same values as the reference's.
    assert _csv_steps(tmp_path / "victim") == list(range(6))
    # Each of the three starts kept its own Hydra config record; none overwrote another's.
    assert len(list((run / ".hydra").glob("*/config.yaml"))) == 3
    for csv in (tmp_path / "reference" / "logs").rglob("*.csv"):
        twin = tmp_path / "victim" / csv.relative_to(tmp_path / "reference")
        assert twin.read_text() == csv.read_text(), csv.name


def test_resume_refuses_a_corrupt_or_foreign_latest(tiny_data, tmp_path):
    """Never a silent restart from scratch nor a silent load of damaged or mismatched state."""
    base = [*TINY, f"out_dir={tmp_path / 'run'}", f"data.dir={tiny_data}", "trainer.total_updates=2"]
    train(compose_train(*base))
    latest = tmp_path / "run" / "checkpoints" / "latest"
    with pytest.raises(CheckpointMismatchError, match=r"cannot resume from .*latest: planner.optim_steps=2 in the checkpoint, 3 in this config"):
        train(compose_train(*base, "trainer.total_updates=4", "planner.optim_steps=3"))
    target = max(latest.rglob("*.memmap"), key=lambda p: p.stat().st_size)
    target.write_bytes(target.read_bytes()[:-1])
    with pytest.raises(CheckpointCorruptError, match="truncated") as info:
        train(compose_train(*base, "trainer.total_updates=4"))
    assert str(target) in str(info.value)
