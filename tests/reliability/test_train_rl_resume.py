"""train_rl killed with SIGKILL and started again with the same out_dir: same metrics as an
uninterrupted run; a bad config key or a missing encoder checkpoint is one error line, exit 2."""
from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

from reliability_support import cli_env, run_clis
from rl_support import TINY_RL
from upn_trl.checkpoint import load_components
from upn_trl.train_rl import NONDETERMINISTIC_KEYS


def _start(out_dir: Path, cwd: Path, tag: str) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "upn_trl.train_rl", *TINY_RL, f"out_dir={out_dir}"], cwd=cwd,
                            stdout=open(cwd / f"{tag}.out", "w"), stderr=open(cwd / f"{tag}.err", "w"),
                            env=cli_env(OMP_NUM_THREADS="1"))


def _iteration(run: Path) -> int:
    try:
        return load_components(run / "checkpoints" / "latest", {"progress": {}}, names=["progress"])["progress"]["iteration"]
    except (FileNotFoundError, ValueError):
        return 0


def _csv(run: Path, name: str) -> str:
    (path,) = (run / "logs").rglob(f"train/{name}.csv")
    return path.read_text()


def test_sigkill_then_resume_matches_uninterrupted_run(tmp_path):
    reference = _start(tmp_path / "reference", tmp_path, "reference")
    run = tmp_path / "victim"
    victim = _start(run, tmp_path, "first")
    deadline = time.time() + 400
    while _iteration(run) < 2:
        assert victim.poll() is None, (tmp_path / "first.err").read_text()[-2000:]
        assert time.time() < deadline, "the run did not get to its second checkpoint"
        time.sleep(0.05)
    victim.send_signal(signal.SIGKILL)
    victim.wait()
    assert victim.returncode == -signal.SIGKILL and not (run / "eval.json").exists()
    resumed_at = _iteration(run)
    assert 2 <= resumed_at < 4
    second = _start(run, tmp_path, "second")
    for process, tag in ((second, "second"), (reference, "reference")):
        process.wait(timeout=400)
        assert process.returncode == 0, (tmp_path / f"{tag}.err").read_text()[-3000:]
    assert f"resuming from {run / 'checkpoints' / 'latest'} at iteration {resumed_at}" in (tmp_path / "second.out").read_text()
    ref = json.loads((tmp_path / "reference" / "eval.json").read_text())
    got = json.loads((run / "eval.json").read_text())
    assert ({k: v for k, v in got.items() if k not in NONDETERMINISTIC_KEYS}
            == {k: v for k, v in ref.items() if k not in NONDETERMINISTIC_KEYS})
    for name in ("success_rate", "episode_reward", "loss_objective", "loss_critic", "policy_std"):
        assert _csv(run, name) == _csv(tmp_path / "reference", name)  # each iteration logged once, same values


def test_bad_key_and_missing_encoder_are_one_line_errors(tmp_path):
    results = run_clis({
        "bad_key": ("upn_trl.train_rl", "ppo.bogus=1"),
        "missing": ("upn_trl.train_rl", *TINY_RL, "reward=vae", f"reward.transform.checkpoint={tmp_path / 'nope'}",
                    f"out_dir={tmp_path / 'out'}"),
    }, cwd=tmp_path)
    for name, result in results.items():
        assert result.returncode == 2, (name, result.stderr[-2000:])
        lines = [line for line in result.stderr.splitlines() if line.startswith("error:")]
        assert len(lines) == 1 and "Traceback" not in result.stderr, (name, result.stderr[-2000:])
    assert "ppo.bogus" in results["bad_key"].stderr
    assert f"checkpoint not found: {tmp_path / 'nope'}" in results["missing"].stderr
