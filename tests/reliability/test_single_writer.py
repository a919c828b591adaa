"""Two writers on one output folder: the second is refused with one line naming the first's PID
(exit status 2) and changes nothing; a writer killed with SIGKILL leaves no stale lock."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from reliability_support import TINY, run_clis
from rl_support import TINY_RL
from upn_trl.run_lock import FolderBusyError, hold_folder, lock_path


def _tree(root: Path) -> dict[str, bytes]:
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()}


def _holder(folder: Path, *, beside: bool = False) -> subprocess.Popen:
    """Another process holding ``folder``'s lock (as a run does) until it is killed."""
    code = ("import sys, time; from upn_trl.run_lock import hold_folder\n"
            f"with hold_folder({str(folder)!r}, beside={beside}):\n"
            "    print('held', flush=True); time.sleep(600)")
    process = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    assert process.stdout.readline().strip() == "held"
    return process


@pytest.fixture
def trained(tiny_run):
    """A finished tiny training run, to be left alone by the refused second writers."""
    return tiny_run


def test_second_writers_are_refused_with_the_holders_pid(trained, tiny_data, tmp_path):
    """train (a finished run the second start would resume), collect, train_rl and a runner, each
    while another process writes the folder."""
    demos, rl, runner = tmp_path / "demos", tmp_path / "rl", tmp_path / "runner"
    holders = [_holder(trained), _holder(demos, beside=True), _holder(rl), _holder(runner)]
    before = _run_files(trained)
    try:
        results = run_clis({
            "train": ("upn_trl.train", *TINY, f"out_dir={trained}", f"data.dir={tiny_data}", "trainer.total_updates=4"),
            "collect": ("upn_trl.collect", "num_demos=3", "num_val_demos=1", f"out_dir={demos}"),
            "train_rl": ("upn_trl.train_rl", *TINY_RL, f"out_dir={rl}"),
            "latent_map": ("upn_trl.experiments.latent_map", f"out_dir={runner}",
                           f"checkpoints=[{trained / 'checkpoints' / 'best'}]", "num_poses=3"),
        }, cwd=tmp_path)
    finally:
        for holder in holders:
            holder.kill()
            holder.wait()
    for (name, result), holder, folder in zip(results.items(), holders, (trained, demos, rl, runner)):
        lines = result.stderr.strip().splitlines()
        assert result.returncode == 2, (name, result.stderr[-3000:])
        assert len(lines) == 1, (name, result.stderr[-3000:])
        assert lines[0] == (f"error: {folder}: in use by another run (PID {holder.pid}, lock "
                            f"{lock_path(folder, beside=folder == demos).name}); wait for it to finish or choose "
                            f"another out_dir"), name
    assert not demos.exists() and not list(tmp_path.glob(".demos.partial-*"))
    assert _run_files(trained) == before


def _run_files(run: Path) -> dict[str, bytes]:
    """A run folder's files but the lock, Hydra's per-start config records and its job log (which a
    refused start also writes to)."""
    return {k: v for k, v in _tree(run).items() if k not in (".lock", "train.log") and not k.startswith(".hydra/")}


def test_a_killed_holder_leaves_no_stale_lock(tmp_path):
    holder = _holder(tmp_path / "run")
    with pytest.raises(FolderBusyError, match=rf"PID {holder.pid}"):
        with hold_folder(tmp_path / "run"):
            pass
    holder.send_signal(signal.SIGKILL)
    holder.wait()
    with hold_folder(tmp_path / "run") as path:  # taken at once: the kernel released the dead one's lock
        assert path.read_text() == f"{os.getpid()}\n"
    assert not path.exists()  # a normal release removes the file


def test_a_killed_collection_leaves_no_partial_folder_after_the_next_one(tmp_path):
    from upn_trl.data import collect_demos
    debris = tmp_path / f".demos.partial-999999-deadbeef"
    (debris / "train").mkdir(parents=True)
    collect_demos("point_fovg", 2, 1, 0, tmp_path / "demos", progress=False)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["demos"]
