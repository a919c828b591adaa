"""Output folders that cannot be written: read-only, full, or past the process's file-size limit.
Each is one ``error:`` line naming the file or folder, exit status 2, and what was written before
is left as it was.

The read-only and full file systems are real ones: a small tmpfs mounted for the test (needs root
and a kernel that lets the container mount; skipped, with the reason, elsewhere). The file-size
limit (``RLIMIT_FSIZE``: writes past it fail with ``EFBIG``) needs neither and runs everywhere.
"""
from __future__ import annotations

import os
import resource
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from reliability_support import TINY, call_main, cli_env
from rl_support import TINY_RL
from upn_trl.checkpoint import verify_checkpoint
from upn_trl.collect import main as collect_main
from upn_trl.train import main as train_main
from upn_trl.train_rl import main as train_rl_main


def _mount_tmpfs(where: Path, size: str) -> None:
    where.mkdir(parents=True, exist_ok=True)
    if os.geteuid() != 0:
        pytest.skip("mounting a tmpfs needs root; the RLIMIT_FSIZE test below covers a full output without it")
    result = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(where)], capture_output=True,
                            text=True)
    if result.returncode:
        pytest.skip(f"cannot mount a tmpfs here ({result.stderr.strip() or result.returncode})")


@pytest.fixture
def tmpfs(tmp_path):
    """``mount(size, name)``: a fresh tmpfs of ``size`` at ``<tmp_path>/<name>``, unmounted afterwards."""
    mounted = []

    def mount(size: str, name: str = "mnt") -> Path:
        where = tmp_path / name
        _mount_tmpfs(where, size)
        mounted.append(where)
        return where

    yield mount
    for path in mounted:
        subprocess.run(["umount", "-l", str(path)], check=False)


def _files(root: Path) -> dict[str, bytes]:
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()}


def _one_line(code: int, err: str, prefix: str) -> None:
    lines = [line for line in err.strip().splitlines() if line.strip()]
    assert code == 2, err[-3000:]
    assert lines[-1].startswith(f"error: {prefix}"), err[-3000:]
    assert sum(line.startswith("error:") for line in lines) == 1 and "Traceback" not in err


def test_read_only_output_folders(tmpfs, tiny_run, tiny_data, tmp_path, monkeypatch, capsys):
    """train into a new folder, a resume of a finished run, collect and train_rl on a read-only
    file system (each CLI run in this process, as ``python -m`` runs it)."""
    mnt = tmpfs("16m")
    shutil.copytree(tiny_run, mnt / "run")
    before = _files(mnt / "run")
    subprocess.run(["mount", "-o", "remount,ro", str(mnt)], check=True)
    monkeypatch.chdir(tmp_path)
    for argv in [
        (train_main, *TINY, f"out_dir={mnt / 'new'}", f"data.dir={tiny_data}"),
        (train_main, *TINY, f"out_dir={mnt / 'run'}", f"data.dir={tiny_data}", "trainer.total_updates=4"),
        (collect_main, "num_demos=3", "num_val_demos=1", f"out_dir={mnt / 'demos'}"),
        (train_rl_main, *TINY_RL, f"out_dir={mnt / 'rl'}"),
    ]:
        code, _, err = call_main(*argv, monkeypatch=monkeypatch, capsys=capsys)
        _one_line(code, err, str(mnt))
        assert "read-only file system: cannot write there (choose another out_dir)" in err, argv
    assert _files(mnt / "run") == before
    assert sorted(p.name for p in mnt.iterdir()) == ["run"]


def test_a_full_disk_keeps_the_previous_checkpoints(tmpfs, tiny_run, tiny_data, tmp_path, monkeypatch, capsys):
    """A resumed run whose next checkpoint does not fit: refused before torchrl's memmap writes (which
    would die with SIGBUS), naming the folder; the previous ``best`` and ``latest`` stay whole. A
    collection that does not fit: refused naming the file, its partial folder removed."""
    mnt = tmpfs("5m")
    shutil.copytree(tiny_run, mnt / "run")
    checkpoints = mnt / "run" / "checkpoints"
    before = _files(checkpoints)
    filler = mnt / "filler"
    filler.write_bytes(b"\0" * (shutil.disk_usage(mnt).free - 2**20))  # leave 1 MiB: less than a checkpoint
    monkeypatch.chdir(tmp_path)
    code, _, err = call_main(train_main, *TINY, f"out_dir={mnt / 'run'}", f"data.dir={tiny_data}",
                             "trainer.total_updates=4", monkeypatch=monkeypatch, capsys=capsys)
    _one_line(code, err, f"{checkpoints}: no space left on device (free some space or choose another out_dir)")
    assert _files(checkpoints) == before
    verify_checkpoint(checkpoints / "best")
    verify_checkpoint(checkpoints / "latest")

    small = tmpfs("256k", "small")
    code, _, err = call_main(collect_main, "num_demos=300", "num_val_demos=1", "chunk_size=100",
                             f"out_dir={small / 'demos'}", monkeypatch=monkeypatch, capsys=capsys)
    _one_line(code, err, f"{small}/.demos.partial-")
    assert "no space left on device" in err
    assert list(small.iterdir()) == []  # no partial dataset, no lock left


def test_a_file_size_limit_is_one_line(tmp_path):
    """Past ``RLIMIT_FSIZE`` a write fails with ``EFBIG`` (Python ignores ``SIGXFSZ``): the same
    one-line report and clean-up as a full disk, for any user."""
    def limit() -> None:
        resource.setrlimit(resource.RLIMIT_FSIZE, (64 * 1024, 64 * 1024))

    result = subprocess.run([sys.executable, "-m", "upn_trl.collect", "num_demos=300", "num_val_demos=1", "chunk_size=100",
                             f"out_dir={tmp_path / 'demos'}"], cwd=tmp_path, capture_output=True, text=True, timeout=300,
                            env=cli_env(OMP_NUM_THREADS="1"), preexec_fn=limit)
    _one_line(result.returncode, result.stderr, f"{tmp_path}/.demos.partial-")
    assert "file too large for this file system or the process's file-size limit" in result.stderr
    assert list(tmp_path.iterdir()) == []
