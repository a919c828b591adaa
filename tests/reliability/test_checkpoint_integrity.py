"""Checkpoints: a partial write never replaces a good one; truncated or corrupt files are refused."""
from __future__ import annotations

import json
import os
from pathlib import Path

import pytest
import torch
from omegaconf import OmegaConf

import upn_trl.checkpoint as checkpoint
from upn_trl.builders import build_planner
from upn_trl.checkpoint import (
    CHECKSUMS_NAME,
    CheckpointCorruptError,
    load_config,
    load_planner,
    load_progress,
    recover_checkpoint,
    save_checkpoint,
)

MODEL = {"_target_": "upn_trl.modules.UPN", "latent_dim": 16, "action_embed_dim": 8, "bias_transform_dim": 4}
PLANNER = {"_target_": "upn_trl.modules.GDPPlannerModule", "planning_horizon": 3, "optim_steps": 1,
           "step_sizes": [0.5], "huber_delta": 0.85, "grad_clip": 25.0, "warm_start": False, "impl": "fast"}
CONFIG = {"task": "point_fovg", "image_size": 48, "max_episode_steps": 4, "model": MODEL, "planner": PLANNER}


def _planner(seed: int):
    torch.manual_seed(seed)
    return build_planner(OmegaConf.create(MODEL), OmegaConf.create(PLANNER), task="point_fovg", image_size=48)


def _save(path: Path, seed: int, update: int) -> torch.nn.Module:
    planner = _planner(seed)
    optimizer = torch.optim.Adam(planner.model.parameters())
    save_checkpoint(path, planner, CONFIG, optimizer=optimizer, progress={"update": update})
    return planner


def _weights_equal(planner, path: Path) -> bool:
    loaded, _ = load_planner(path)
    return all(torch.equal(a, b) for a, b in zip(planner.model.state_dict().values(), loaded.model.state_dict().values()))


def _largest_file(path: Path) -> Path:
    return max((p for p in path.rglob("*.memmap")), key=lambda p: p.stat().st_size)


def _siblings(path: Path) -> list[str]:
    return sorted(p.name for p in path.parent.iterdir())


@pytest.fixture
def good(tmp_path):
    path = tmp_path / "checkpoints" / "latest"
    return path, _save(path, seed=0, update=2)


def test_checksums_cover_every_file(good):
    path, planner = good
    listed = json.loads((path / CHECKSUMS_NAME).read_text())["files"]
    on_disk = {p.relative_to(path).as_posix() for p in path.rglob("*") if p.is_file() and p.name != CHECKSUMS_NAME}
    assert set(listed) == on_disk and "manifest.json" in listed
    assert _weights_equal(planner, path)
    assert _siblings(path) == ["latest"], "no staging leftovers"


@pytest.mark.parametrize("damage", ["truncated", "flipped byte", "deleted", "manifest truncated", "no checksums"])
def test_damaged_checkpoint_is_refused_naming_the_file(good, damage):
    path, planner = good
    target = {"manifest truncated": path / "manifest.json", "no checksums": path / CHECKSUMS_NAME}.get(damage, _largest_file(path))
    data = target.read_bytes()
    if damage in ("truncated", "manifest truncated"):
        target.write_bytes(data[: len(data) // 2])
    elif damage == "flipped byte":
        target.write_bytes(data[:7] + bytes([data[7] ^ 0xFF]) + data[8:])
    else:
        target.unlink()
    match = {"truncated": "truncated", "manifest truncated": "truncated", "flipped byte": "sha256",
             "deleted": "missing", "no checksums": "missing"}[damage]
    for load in (lambda: load_planner(path), lambda: load_config(path),
                 lambda: load_progress(path, planner, torch.optim.Adam(planner.model.parameters()))):
        with pytest.raises(CheckpointCorruptError, match=match) as info:
            load()
        assert str(target) in str(info.value) and "\n" not in str(info.value)


def test_garbled_checksum_table_is_refused(good):
    path, _ = good
    (path / CHECKSUMS_NAME).write_text('{"files": {"manifest.json": ')
    with pytest.raises(CheckpointCorruptError, match=CHECKSUMS_NAME):
        load_planner(path)


def test_failed_write_keeps_the_previous_checkpoint(good, monkeypatch):
    """A save that dies before its checksums are written (torchrl has already written the files)."""
    path, planner = good

    def crash(_root):
        raise KeyboardInterrupt("killed while checksumming")

    monkeypatch.setattr(checkpoint, "_write_checksums", crash)
    with pytest.raises(KeyboardInterrupt):
        _save(path, seed=1, update=4)
    monkeypatch.undo()
    assert _weights_equal(planner, path), "the previous checkpoint is untouched"
    assert ".latest.new" in _siblings(path)  # the half-made one, as a kill would leave it
    recover_checkpoint(path)  # what the next save or the next train start does
    assert _siblings(path) == ["latest"] and _weights_equal(planner, path)


def test_kill_between_the_two_renames_is_recovered(good, monkeypatch):
    """The moment torchrl's own publish cannot survive: the old checkpoint moved aside, the new
    one not yet in place."""
    path, _ = good
    real_replace = os.replace

    def replace(src, dst):
        if Path(src).name == ".latest.new" and Path(dst) == path:
            raise KeyboardInterrupt("killed between the renames")
        real_replace(src, dst)

    monkeypatch.setattr(checkpoint.os, "replace", replace)
    with pytest.raises(KeyboardInterrupt):
        _save(path, seed=1, update=4)
    monkeypatch.undo()
    assert not path.exists() and {".latest.new", ".latest.old"} <= set(_siblings(path))
    with pytest.raises(FileNotFoundError, match="interrupted save"):
        load_planner(path)
    assert recover_checkpoint(path) == path
    assert _siblings(path) == ["latest"]
    assert checkpoint.load_metadata(path)[1] == {"update": 4}, "the complete new checkpoint is promoted"
    newer = _planner(1)
    assert _weights_equal(newer, path)


def test_incomplete_new_falls_back_to_old(good):
    """Killed between the renames while the new copy is damaged: the old one comes back."""
    path, planner = good
    new, old = path.with_name(".latest.new"), path.with_name(".latest.old")
    os.replace(path, old)
    new.mkdir()
    (new / "manifest.json").write_text("{")
    assert recover_checkpoint(path) == path
    assert _weights_equal(planner, path) and _siblings(path) == ["latest"]

