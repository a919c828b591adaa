"""Two writers on one output folder: the second is refused with one line naming the first's PID
(exit status 2) and changes nothing; a writer killed with SIGKILL leaves no stale lock, and a killed collection no worker processes."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from cli_support import child_pids, is_alive
from reliability_support import TINY, call_main, cli_env
from rl_support import TINY_RL
from upn_trl.collect import main as collect_main
from upn_trl.data import collect_demos
from upn_trl.experiments.latent_map import main as latent_map_main
from upn_trl.run_lock import FolderBusyError, hold_folder, lock_path
from upn_trl.train import main as train_main
from upn_trl.train_rl import main as train_rl_main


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


def _wait_until_unlocked(folder: Path, timeout: float = 30.0) -> None:
    """Until ``folder``'s beside-lock can be taken. The kill above lands as collect starts its
    worker pool: a worker between its fork and its exec still shares the lock's open file, and
    keeps the lock for that instant after the collector's death (its exec closes it)."""
    deadline = time.time() + timeout
    while True:
        try:
            with hold_folder(folder, beside=True):
                return
        except FolderBusyError:
            assert time.time() < deadline, f"{folder}'s lock still held {timeout} s after its holder was killed"
            time.sleep(0.05)


@pytest.fixture
def trained(tiny_run):
    """A finished tiny training run, to be left alone by the refused second writers."""
    return tiny_run


@pytest.mark.parametrize("writer", ["train", "collect", "train_rl", "latent_map"])
def test_a_second_writer_is_refused_with_the_holders_pid(writer, trained, tiny_data, tmp_path, monkeypatch, capsys):
    """Each CLI (run in this process, as ``python -m`` runs it) while another process writes its
    folder: train on a finished run it would otherwise resume, collect, train_rl, an experiment runner."""
    folders = {"train": trained, "collect": tmp_path / "demos", "train_rl": tmp_path / "rl", "latent_map": tmp_path / "runner"}
    folder = folders[writer]
    argv = {
        "train": (train_main, *TINY, f"out_dir={trained}", f"data.dir={tiny_data}", "trainer.total_updates=4"),
        "collect": (collect_main, "num_demos=3", "num_val_demos=1", f"out_dir={folder}"),
        "train_rl": (train_rl_main, *TINY_RL, f"out_dir={folder}"),
        "latent_map": (latent_map_main, f"out_dir={folder}", f"checkpoints=[{trained / 'checkpoints' / 'best'}]",
                       "num_poses=3"),
    }[writer]
    holder = _holder(folder, beside=writer == "collect")
    before = _run_files(trained)
    monkeypatch.chdir(tmp_path)
    try:
        code, _, err = call_main(*argv, monkeypatch=monkeypatch, capsys=capsys)
    finally:
        holder.kill()
        holder.wait()
    assert code == 2, err[-3000:]
    assert err == (f"error: {folder}: in use by another run (PID {holder.pid}, lock "
                   f"{lock_path(folder, beside=writer == 'collect').name}); wait for it to finish or choose "
                   f"another out_dir\n")
    assert not (tmp_path / "demos").exists() and not list(tmp_path.glob(".demos.partial-*"))
    assert _run_files(trained) == before


def _run_files(run: Path) -> dict[str, bytes]:
    """A run folder's files but the lock and Hydra's per-start config records (a refused start adds
    its own ``.hydra/<time>/``); Hydra's job log may be created by it, empty, but not written to."""
    files = {k: v for k, v in _tree(run).items() if k != ".lock" and not k.startswith(".hydra/")}
    if files.get("train.log") == b"":
        del files["train.log"]
    return files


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
    """``kill -9`` mid-collection leaves ``.demos.partial-*`` (and an unlocked ``.demos.lock``); the
    next collection into the folder removes both."""
    collect = subprocess.Popen([sys.executable, "-m", "upn_trl.collect", "num_demos=2000", "num_val_demos=1",
                                f"out_dir={tmp_path / 'demos'}"], cwd=tmp_path, stdout=subprocess.DEVNULL,
                               stderr=subprocess.DEVNULL, env=cli_env(OMP_NUM_THREADS="1"))
    deadline = time.time() + 120
    while not (list(tmp_path.glob(".demos.partial-*")) and len(child_pids(collect.pid, "spawn_main")) == 2):
        assert collect.poll() is None and time.time() < deadline
        time.sleep(0.05)
    workers = child_pids(collect.pid, "spawn_main")  # its two chunk workers (collect's default workers=2)
    collect.send_signal(signal.SIGKILL)
    collect.wait()
    assert list(tmp_path.glob(".demos.partial-*")) and not (tmp_path / "demos").exists()
    while any(is_alive(pid) for pid in workers):  # they exit with their parent, not wait on its queue for ever
        assert time.time() < deadline + 30, f"collection workers {[p for p in workers if is_alive(p)]} outlived their parent"
        time.sleep(0.05)
    _wait_until_unlocked(tmp_path / "demos")
    collect_demos("point_fovg", 2, 1, 0, tmp_path / "demos", progress=False)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["demos"]
