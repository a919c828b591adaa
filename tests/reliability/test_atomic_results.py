"""Results JSON: a write that dies half-way leaves the previous file whole."""
from __future__ import annotations

import json
from pathlib import Path

import pytest

from upn_trl.evaluate import write_json


def test_interrupted_write_keeps_the_previous_results(tmp_path, monkeypatch):
    path = write_json({"upn": {"success_rate": 0.5}}, tmp_path / "eval.json")
    real_write_text = Path.write_text

    def write_half_then_die(self, text, *args, **kwargs):
        real_write_text(self, text[: len(text) // 2], *args, **kwargs)
        raise KeyboardInterrupt("killed while writing")

    monkeypatch.setattr(Path, "write_text", write_half_then_die)
    with pytest.raises(KeyboardInterrupt):
        write_json({"upn": {"success_rate": 0.9}}, path)
    monkeypatch.undo()
    assert json.loads(path.read_text()) == {"upn": {"success_rate": 0.5}}
    write_json({"upn": {"success_rate": 0.9}}, path)  # the next write replaces the leftover temp file
    assert json.loads(path.read_text()) == {"upn": {"success_rate": 0.9}}
