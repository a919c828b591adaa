"""Every JSON file the CLIs read, malformed or of the wrong shape or types (checksums regenerated,
as a hand edit or a hostile file would have them): one ``error:`` line naming the file, exit
status 2, and nothing written."""
from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from reliability_support import TINY, call_main
from upn_trl.checkpoint import CHECKSUMS_NAME
from upn_trl.checksums import write_manifest
from upn_trl.data.storage import MANIFEST_NAME, _data_files
from upn_trl.evaluate import main as evaluate_main
from upn_trl.report import main as report_main
from upn_trl.train import main as train_main

_CHECKPOINT_CASES = {
    # name: (file below the checkpoint, new content, expected message after "<file>: ")
    "checkpoint manifest": ("manifest.json", "{", "unreadable checkpoint manifest (JSONDecodeError"),
    "checkpoint manifest, wrong shape": ("manifest.json", "[1, 2]", "no component table"),
    "checksums": (CHECKSUMS_NAME, '{"files": ', "unreadable manifest (JSONDecodeError"),
    "config": ("components/*-config/value.json", "{", "unreadable checkpoint value (JSONDecodeError"),
    "config, wrong types": ("components/*-config/value.json",
                            '{"task": "point_fovg", "image_size": "48", "model": {}, "planner": null}',
                            "image_size='48', expected a positive integer"),
    "config, unknown task": ("components/*-config/value.json",
                             '{"task": "ant", "image_size": 48, "model": {"_target_": "x"}, "planner": null}',
                             "task='ant', expected a known task name"),
    "state-dict schema": ("components/*-model/state.json", '{"kind": ', "unreadable state-dict schema"),
    "tensor metadata": ("components/*-model/state/meta.json", "{", "unreadable tensordict metadata"),
}
_DATA_CASES = {
    "dataset manifest": (MANIFEST_NAME, "{", "unreadable manifest (JSONDecodeError"),
    "dataset manifest, wrong types": (MANIFEST_NAME, None, "counts='24', expected {'train': <int>, 'val': <int>}"),
    "split metadata": ("train/meta.json", '{"qpos": ', "unreadable tensordict metadata"),
    "layouts metadata, wrong shape": ("train/layouts/meta.json", "[]", "describes 'list', not a plain TensorDict"),
}


def _rewrite(root: Path, pattern: str, content: str) -> Path:
    (target,) = root.glob(pattern)
    target.write_text(content)
    return target


def _assert_one_line(code: int, err: str, prefix: str) -> None:
    lines = err.strip().splitlines()
    assert code == 2, err[-3000:]
    assert len(lines) == 1 and lines[0].startswith(f"error: {prefix}"), err[-3000:]


@pytest.mark.parametrize("case", list(_CHECKPOINT_CASES))
def test_malformed_checkpoint_file(case, tiny_run, tmp_path, monkeypatch, capsys):
    pattern, content, message = _CHECKPOINT_CASES[case]
    ckpt = tmp_path / "best"
    shutil.copytree(tiny_run / "checkpoints" / "best", ckpt)
    target = _rewrite(ckpt, pattern, content)
    if target.name != CHECKSUMS_NAME:
        write_manifest(ckpt, CHECKSUMS_NAME, [p.relative_to(ckpt) for p in ckpt.rglob("*")
                                              if p.is_file() and p.name != CHECKSUMS_NAME])
    monkeypatch.chdir(tmp_path)
    code, _, err = call_main(evaluate_main, f"checkpoint={ckpt}", "episodes=1", "baselines=false",
                             f"out_dir={tmp_path / 'eval'}", monkeypatch=monkeypatch, capsys=capsys)
    _assert_one_line(code, err, f"{target}: {message}")
    assert not (tmp_path / "eval").exists()


def test_progress_of_the_wrong_types_on_resume(tiny_run, tiny_data, tmp_path, monkeypatch, capsys):
    run = tmp_path / "run"
    shutil.copytree(tiny_run, run)
    latest = run / "checkpoints" / "latest"
    target = _rewrite(latest, "components/*-progress/value.json", '{"update": "2", "best_val_loss": 1.0}')
    write_manifest(latest, CHECKSUMS_NAME, [p.relative_to(latest) for p in latest.rglob("*")
                                            if p.is_file() and p.name != CHECKSUMS_NAME])
    before = {p: p.read_bytes() for p in (run / "checkpoints").rglob("*") if p.is_file()}
    monkeypatch.chdir(tmp_path)
    code, _, err = call_main(train_main, *TINY, f"out_dir={run}", f"data.dir={tiny_data}", "trainer.total_updates=4",
                             monkeypatch=monkeypatch, capsys=capsys)
    _assert_one_line(code, err, f"{target}: progress={{'update': '2', 'best_val_loss': 1.0}}, expected an object of numbers")
    assert {p: p.read_bytes() for p in (run / "checkpoints").rglob("*") if p.is_file()} == before


@pytest.mark.parametrize("case", list(_DATA_CASES))
def test_malformed_dataset_file(case, tiny_data, tmp_path, monkeypatch, capsys):
    pattern, content, message = _DATA_CASES[case]
    data = tmp_path / "data"
    shutil.copytree(tiny_data, data)
    manifest = json.loads((data / MANIFEST_NAME).read_text())
    if content is None:  # parses, wrong types
        content = json.dumps({**manifest, "counts": "24"})
    target = _rewrite(data, pattern, content)
    if target.name != MANIFEST_NAME:
        manifest.pop("files")
        write_manifest(data, MANIFEST_NAME, _data_files(data), fields=manifest)
    monkeypatch.chdir(tmp_path)
    code, _, err = call_main(train_main, *TINY, f"data.dir={data}", f"out_dir={tmp_path / 'out'}",
                             monkeypatch=monkeypatch, capsys=capsys)
    _assert_one_line(code, err, f"{target}: {message}")
    assert not (tmp_path / "out" / "checkpoints").exists()


@pytest.mark.parametrize("content, message", [
    ("{", "unreadable results (Expecting property name"),
    ('{"summary": {"cells": 3}}', "not the results this section reads (KeyError"),
    ('{"summary": []}', "not the results this section reads"),
])
def test_malformed_results_for_the_report(content, message, tmp_path, monkeypatch, capsys):
    results = tmp_path / "results.json"
    results.write_text(content)
    monkeypatch.chdir(tmp_path)
    code, _, err = call_main(report_main, f"out_dir={tmp_path / 'report'}", f"sections.latent_map.results={results}",
                             monkeypatch=monkeypatch, capsys=capsys)
    _assert_one_line(code, err, f"sections.latent_map.results: {results}")
    assert message in err
    assert not (tmp_path / "report" / "README.md").exists()


def test_a_results_path_that_is_a_folder(tmp_path, monkeypatch, capsys):
    """The issue's unreadable results file: an OSError, not a parse error."""
    monkeypatch.chdir(tmp_path)
    code, _, err = call_main(report_main, f"out_dir={tmp_path / 'report'}", f"sections.rl_table.results={tmp_path}",
                             monkeypatch=monkeypatch, capsys=capsys)
    _assert_one_line(code, err, f"sections.rl_table.results: {tmp_path}: unreadable results ([Errno 21] Is a directory")
