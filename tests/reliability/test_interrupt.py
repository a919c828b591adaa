"""Ctrl-C (SIGINT) mid-training: ``latest`` saved at the end of the update under way, one
``error:`` line saying so, exit status 130; the saved run resumes from there."""
from __future__ import annotations

import signal
import subprocess
import sys
import time
from pathlib import Path

from reliability_support import TINY, cli_env, compose_train
from rl_support import TINY_RL
from upn_trl.checkpoint import load_components, load_metadata
from upn_trl.train import train as train_fn


def _start(module: str, args: list[str], cwd: Path, tag: str) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", module, *args], cwd=cwd, stdout=open(cwd / f"{tag}.out", "w"),
                            stderr=open(cwd / f"{tag}.err", "w"), env=cli_env(OMP_NUM_THREADS="1"))


def _interrupt_once(process: subprocess.Popen, run: Path, name: str, after: int) -> None:
    """SIGINT once the run's CSV log ``train/<name>.csv`` has a row at step >= ``after``."""
    deadline = time.time() + 240
    while True:
        files = list((run / "logs").rglob(f"train/{name}.csv")) if (run / "logs").is_dir() else []
        rows = [int(line.split(",")[0]) for line in files[0].read_text().splitlines() if line] if files else []
        if rows and max(rows) >= after:
            break
        assert process.poll() is None, "finished before it could be interrupted"
        assert time.time() < deadline
        time.sleep(0.05)
    process.send_signal(signal.SIGINT)
    process.wait(timeout=120)


def _error_line(err: str) -> str:
    lines = [line for line in err.strip().splitlines() if line.strip()]
    assert sum(line.startswith("error:") for line in lines) == 1 and "Traceback" not in err, err[-3000:]
    return lines[-1]


def test_sigint_saves_latest_and_exits_130(tiny_data, tmp_path, capsys):
    """train (between validations, so the save is the interrupt's own) and train_rl side by side."""
    run, rl = tmp_path / "run", tmp_path / "rl"
    train = _start("upn_trl.train", [*TINY, f"out_dir={run}", f"data.dir={tiny_data}", "trainer.total_updates=400",
                                     "trainer.val_every=200"], tmp_path, "train")
    ppo = _start("upn_trl.train_rl", [*TINY_RL, f"out_dir={rl}", "ppo.total_frames=40000", "ppo.checkpoint_every=1000"],
                 tmp_path, "rl")
    _interrupt_once(train, run, "loss_imitation", 3)
    _interrupt_once(ppo, rl, "policy_std", 40)

    assert train.returncode == 130, (tmp_path / "train.err").read_text()[-3000:]
    line = _error_line((tmp_path / "train.err").read_text())
    update = load_metadata(run / "checkpoints" / "latest")[1]["update"]
    assert update >= 4
    assert line == (f"error: interrupted (Ctrl-C) at update {update}: saved {run / 'checkpoints' / 'latest'}; "
                    f"run again with the same out_dir to resume")
    assert not (run / "eval.json").exists() and not (run / ".lock").exists()

    assert ppo.returncode == 130, (tmp_path / "rl.err").read_text()[-3000:]
    line = _error_line((tmp_path / "rl.err").read_text())
    progress = load_components(rl / "checkpoints" / "latest", {"progress": {}}, names=["progress"])["progress"]
    assert progress["iteration"] >= 2
    assert line == (f"error: interrupted (Ctrl-C) at iteration {progress['iteration']}: saved "
                    f"{rl / 'checkpoints' / 'latest'}; run again with the same out_dir to resume")

    train_cfg = compose_train(*TINY, f"out_dir={run}", f"data.dir={tiny_data}", f"trainer.total_updates={update + 1}",
                              "trainer.val_every=200")
    capsys.readouterr()
    assert train_fn(train_cfg)["updates"] == update + 1
    assert f"resuming from {run / 'checkpoints' / 'latest'} at update {update}" in capsys.readouterr().out
