"""Collection and on-disk storage: round trip, determinism, atomicity, clear errors."""
import json
import os

import pytest
import torch

import upn_trl.data.collect as collect_module
from upn_trl.data import (
    FORMAT_VERSION,
    DatasetCorruptError,
    DatasetFormatError,
    DatasetMismatchError,
    DatasetNotFoundError,
    DemoDataset,
    collect_demos,
    ensure_dataset,
)
from upn_trl.envs import get_task

TASK = "point_fovg"
SEED = 3


def _files(root):
    return {p.relative_to(root).as_posix(): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()}


def _copy(src, dst):
    dst.mkdir()
    for rel, data in _files(src).items():
        (dst / rel).parent.mkdir(parents=True, exist_ok=True)
        (dst / rel).write_bytes(data)
    return dst


def test_round_trip_stores_the_expert_rollouts(tmp_path, monkeypatch):
    real_demonstrations = collect_module.demonstrations  # the expert's rollouts, on the chunk's layouts
    rollouts = []

    def recording_demonstrations(*args, **kwargs):
        rollouts.append(real_demonstrations(*args, **kwargs))
        return rollouts[-1]

    monkeypatch.setattr(collect_module, "demonstrations", recording_demonstrations)
    path = collect_demos(TASK, 7, 3, SEED, tmp_path / "ds", chunk_size=4, progress=False)
    assert len(rollouts) == 2 + 1  # train: 4 + 3, val: 3

    ds = DemoDataset.load(path)
    spec = get_task(TASK)
    assert ds.task == TASK and len(ds) == 10
    assert ds.manifest["counts"] == {"train": 7, "val": 3}
    assert ds.manifest["format_version"] == FORMAT_VERSION
    assert ds.manifest["seed"] == SEED
    for split, expected in (("train", torch.cat(rollouts[:2])), ("val", rollouts[2])):
        demos = ds.split(split).demos
        assert len(ds.split(split)) == expected.batch_size[0]
        torch.testing.assert_close(demos["qpos"], expected["qpos"].float())
        torch.testing.assert_close(demos["qvel"], expected["qvel"].float())
        torch.testing.assert_close(demos["joint_state"], torch.cat([expected["qpos"], expected["qvel"]], -1).float())
        torch.testing.assert_close(demos["action"], expected["action"].float())
        assert torch.equal(demos["length"], expected["length"])
        assert torch.equal(demos["success"], expected["success"])
        for key, value in expected["layouts"].items(include_nested=True, leaves_only=True):
            assert torch.equal(demos["layouts"][key], value), key
        assert demos["joint_state"].dtype == torch.float32
        assert demos["joint_state"].shape[-1] == spec.nq + spec.nv
    rate = ds.manifest["expert_success_rate"]
    successes = torch.cat([r["success"] for r in rollouts]).float().mean().item()
    assert rate["all"] == pytest.approx(successes)
    assert set(ds.manifest["created_by"]) >= {"upn_trl", "torch", "tensordict", "torchrl", "mujoco"}
    # the manifest lists every data file with its size and sha256
    files = ds.manifest["files"]
    assert {"train/qpos.memmap", "val/action.memmap", "train/meta.json"} <= set(files)
    assert any(rel.startswith("train/layouts/") for rel in files)
    for rel, entry in files.items():
        assert (path / rel).stat().st_size == entry["bytes"]
        assert len(entry["sha256"]) == 64


def test_same_seed_gives_byte_identical_files(point_dataset_path, tiny_collect_kwargs, tmp_path):
    again = collect_demos(out_dir=tmp_path / "again", **tiny_collect_kwargs)
    assert _files(again) == _files(point_dataset_path)
    other = collect_demos(out_dir=tmp_path / "other", **{**tiny_collect_kwargs, "seed": tiny_collect_kwargs["seed"] + 1})
    other_qpos = DemoDataset.load(other).split("train").demos["qpos"]
    assert not torch.equal(other_qpos, DemoDataset.load(again).split("train").demos["qpos"])


def test_worker_processes_write_the_same_files(point_dataset_path, tiny_collect_kwargs, tmp_path):
    parallel = collect_demos(out_dir=tmp_path / "parallel", workers=2, **tiny_collect_kwargs)
    assert _files(parallel) == _files(point_dataset_path)


def test_where_children_cannot_start_the_workers_collect_in_this_process(point_dataset_path, tiny_collect_kwargs,
                                                                         tmp_path, monkeypatch):
    """Inside a loky worker (Hydra's joblib launcher) a spawned child cannot restore the 'loky' start
    method; collection then runs in-process, the same bytes."""
    import multiprocessing
    from concurrent import futures

    from upn_trl.data import collect

    monkeypatch.setattr(multiprocessing, "get_start_method", lambda allow_none=False: "loky")
    monkeypatch.setattr(futures, "ProcessPoolExecutor", lambda *a, **k: pytest.fail("started worker processes"))
    monkeypatch.setattr(collect, "ProcessPoolExecutor", lambda *a, **k: pytest.fail("started worker processes"))
    assert not collect.can_start_workers()
    inline = collect_demos(out_dir=tmp_path / "inline", workers=2, **tiny_collect_kwargs)
    assert _files(inline) == _files(point_dataset_path)


def test_missing_folder(tmp_path):
    with pytest.raises(DatasetNotFoundError, match="does not exist") as info:
        DemoDataset.load(tmp_path / "nowhere")
    assert str(tmp_path / "nowhere") in str(info.value)


def test_missing_manifest(point_dataset_path, tmp_path):
    broken = _copy(point_dataset_path, tmp_path / "broken")
    (broken / "manifest.json").unlink()
    with pytest.raises(DatasetNotFoundError, match="manifest.json") as info:
        DemoDataset.load(broken)
    assert str(broken) in str(info.value)


def test_truncated_file(point_dataset_path, tmp_path):
    broken = _copy(point_dataset_path, tmp_path / "broken")
    target = broken / "train" / "action.memmap"
    target.write_bytes(target.read_bytes()[:-8])
    with pytest.raises(DatasetCorruptError, match="truncated") as info:
        DemoDataset.load(broken)
    assert str(target) in str(info.value)


def test_flipped_bytes(point_dataset_path, tmp_path):
    broken = _copy(point_dataset_path, tmp_path / "broken")
    target = broken / "val" / "qpos.memmap"
    data = bytearray(target.read_bytes())
    data[len(data) // 2] ^= 0xFF
    target.write_bytes(bytes(data))
    with pytest.raises(DatasetCorruptError, match="sha256") as info:
        DemoDataset.load(broken)
    assert str(target) in str(info.value)
    assert "\n" not in str(info.value)


def test_deleted_and_unlisted_files(point_dataset_path, tmp_path):
    broken = _copy(point_dataset_path, tmp_path / "deleted")
    (broken / "train" / "length.memmap").unlink()
    with pytest.raises(DatasetNotFoundError, match="length.memmap"):
        DemoDataset.load(broken)
    extra = _copy(point_dataset_path, tmp_path / "extra")
    (extra / "train" / "stray.memmap").write_bytes(b"x")
    with pytest.raises(DatasetCorruptError, match="stray.memmap"):
        DemoDataset.load(extra)


def test_wrong_format_version_and_bad_json(point_dataset_path, tmp_path):
    old = _copy(point_dataset_path, tmp_path / "old")
    manifest = json.loads((old / "manifest.json").read_text())
    manifest["format_version"] = FORMAT_VERSION + 1
    (old / "manifest.json").write_text(json.dumps(manifest))
    with pytest.raises(DatasetFormatError, match="format version") as info:
        DemoDataset.load(old)
    assert str(old / "manifest.json") in str(info.value)
    garbled = _copy(point_dataset_path, tmp_path / "garbled")
    (garbled / "manifest.json").write_text("{not json")
    with pytest.raises(DatasetCorruptError, match="manifest"):
        DemoDataset.load(garbled)


def test_interrupted_collection_leaves_nothing(tmp_path, monkeypatch):
    real_demonstrations = collect_module.demonstrations
    calls = []

    def failing_demonstrations(*args, **kwargs):
        calls.append(1)
        if len(calls) == 2:
            raise KeyboardInterrupt  # like Ctrl-C in the middle of a collection
        return real_demonstrations(*args, **kwargs)

    monkeypatch.setattr(collect_module, "demonstrations", failing_demonstrations)
    out_dir = tmp_path / "parent" / "ds"
    with pytest.raises(KeyboardInterrupt):
        collect_demos(TASK, 6, 2, SEED, out_dir, chunk_size=3, progress=False)
    assert not out_dir.exists()
    assert list(out_dir.parent.iterdir()) == []  # the temporary sibling is removed too
    with pytest.raises(DatasetNotFoundError):
        DemoDataset.load(out_dir)


def test_collect_never_overwrites(point_dataset_path, tiny_collect_kwargs):
    before = _files(point_dataset_path)
    with pytest.raises(FileExistsError, match="already exists"):
        collect_demos(out_dir=point_dataset_path, **tiny_collect_kwargs)
    assert _files(point_dataset_path) == before


def test_ensure_dataset(tmp_path, monkeypatch):
    out_dir = tmp_path / "ds"
    dataset = ensure_dataset(TASK, 4, 2, SEED, out_dir, progress=False)
    assert dataset.path == out_dir.absolute() and dataset.manifest["counts"] == {"train": 4, "val": 2}

    def no_expert(*args, **kwargs):
        raise AssertionError("ensure_dataset re-collected an existing dataset")

    monkeypatch.setattr(collect_module, "demonstrations", no_expert)
    assert ensure_dataset(TASK, 4, 2, SEED, out_dir, progress=False).path == dataset.path
    with pytest.raises(DatasetMismatchError, match="asked for"):
        ensure_dataset(TASK, 5, 2, SEED, out_dir, progress=False)
    (out_dir / "train" / "qpos.memmap").write_bytes(b"")
    with pytest.raises(DatasetCorruptError, match="qpos.memmap"):
        ensure_dataset(TASK, 4, 2, SEED, out_dir, progress=False)
    assert (out_dir / "train" / "qpos.memmap").stat().st_size == 0  # left alone, not overwritten
    no_manifest = tmp_path / "no_manifest"
    no_manifest.mkdir()
    with pytest.raises(DatasetNotFoundError, match="manifest"):
        ensure_dataset(TASK, 4, 2, SEED, no_manifest, progress=False)


def test_ensure_dataset_refuses_demos_of_another_expert(tmp_path, monkeypatch):
    out_dir = tmp_path / "ds"
    settings = ensure_dataset(TASK, 3, 1, SEED, out_dir, progress=False).manifest["expert"]
    assert settings == {"edge_checks": False, "split_steps": False}
    manifest = json.loads((out_dir / "manifest.json").read_text())
    del manifest["expert"]  # as the datasets written before the manifest recorded the expert
    (out_dir / "manifest.json").write_text(json.dumps(manifest))
    assert ensure_dataset(TASK, 3, 1, SEED, out_dir, progress=False).path == out_dir.absolute()
    # the same folder asked of the 4- and 5-link reachers' expert, which checks its path's edges
    # and splits its long steps
    coarse = {"edge_checks": True, "split_steps": True}
    monkeypatch.setattr(collect_module, "expert_settings", lambda task: coarse)
    with pytest.raises(DatasetMismatchError, match=r"from an expert with \{'edge_checks': False, 'split_steps': False\}.*delete the folder"):
        ensure_dataset(TASK, 3, 1, SEED, out_dir, progress=False)
    # a dataset of the expert that checked edges but did not yet split steps is refused too
    manifest["expert"] = {"edge_checks": True}
    (out_dir / "manifest.json").write_text(json.dumps(manifest))
    with pytest.raises(DatasetMismatchError, match=r"'edge_checks': True, 'split_steps': False\}"):
        ensure_dataset(TASK, 3, 1, SEED, out_dir, progress=False)


def test_empty_validation_split(tmp_path):
    ds = DemoDataset.load(collect_demos(TASK, 3, 0, SEED, tmp_path / "ds", progress=False))
    assert len(ds.split("val")) == 0 and len(ds.split("train")) == 3
    assert ds.manifest["expert_success_rate"]["val"] is None


def test_bad_arguments(tmp_path):
    with pytest.raises(ValueError, match="unknown task"):
        collect_demos("no_such_task", 4, 1, 0, tmp_path / "a", progress=False)
    with pytest.raises(ValueError, match="num_demos"):
        collect_demos(TASK, 0, 1, 0, tmp_path / "b", progress=False)
    assert not (tmp_path / "a").exists() and not (tmp_path / "b").exists()
