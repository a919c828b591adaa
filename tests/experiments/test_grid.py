"""The cell grid: finished cells are not redone, extensions run only new cells, damage is named."""

import json

import pytest

from upn_trl.experiments.grid import Cell, CellMismatchError, cell_path, run_grid


def _cells(calls, count=2, scale=1):
    def make(i):
        def run():
            calls.append(i)
            return {"value": i * scale}
        return Cell(f"task/c{i}", {"index": i, "scale": scale}, run)
    return [make(i) for i in range(count)]


def _mtimes(root):
    return {p: p.stat().st_mtime_ns for p in (root / "cells").rglob("*.json")}


def test_a_rerun_skips_finished_cells_and_an_extension_runs_only_the_new_ones(tmp_path):
    calls = []
    first = run_grid(_cells(calls), tmp_path)
    assert calls == [0, 1] and first.ran == ["task/c0", "task/c1"] and not first.skipped
    assert json.loads(cell_path(tmp_path, "task/c1").read_text())["result"] == {"value": 1}
    written = _mtimes(tmp_path)
    again = run_grid(_cells(calls), tmp_path)
    assert calls == [0, 1] and again.skipped == ["task/c0", "task/c1"] and not again.ran
    assert [r["result"] for r in again.records] == [r["result"] for r in first.records]
    assert _mtimes(tmp_path) == written  # nothing rewritten
    extended = run_grid(_cells(calls, count=3), tmp_path)
    assert calls == [0, 1, 2] and extended.ran == ["task/c2"] and len(extended.records) == 3
    assert {"wall_s", "cpu_s"} <= set(extended.records[2])


def test_a_corrupt_cell_json_is_named_kept_aside_and_redone(tmp_path, capsys):
    calls = []
    run_grid(_cells(calls), tmp_path)
    damaged = cell_path(tmp_path, "task/c0")
    damaged.write_text(damaged.read_text()[:20])  # truncated from outside
    outcome = run_grid(_cells(calls), tmp_path)
    assert calls == [0, 1, 0] and outcome.redid == ["task/c0"] and outcome.skipped == ["task/c1"]
    assert f"{damaged}: unreadable cell result (JSONDecodeError" in capsys.readouterr().err
    assert damaged.with_name("c0.json.corrupt").exists() and json.loads(damaged.read_text())["result"] == {"value": 0}


def test_a_cell_computed_with_other_settings_is_refused(tmp_path):
    run_grid(_cells([]), tmp_path)
    with pytest.raises(CellMismatchError, match=r"task/c0.json was computed with other settings \(scale=1 in the file, 2 in this config\)"):
        run_grid(_cells([], scale=2), tmp_path)


def test_a_cell_killed_while_running_leaves_no_result_and_runs_again(tmp_path):
    def dies():
        raise KeyboardInterrupt("killed")

    calls = []
    with pytest.raises(KeyboardInterrupt):
        run_grid([_cells(calls)[0], Cell("task/c1", {"index": 1, "scale": 1}, dies)], tmp_path)
    assert cell_path(tmp_path, "task/c0").exists() and not cell_path(tmp_path, "task/c1").exists()
    outcome = run_grid(_cells(calls), tmp_path)
    assert outcome.skipped == ["task/c0"] and outcome.ran == ["task/c1"] and calls == [0, 1]


def test_cell_ids_must_be_unique(tmp_path):
    cells = _cells([])
    with pytest.raises(ValueError, match="duplicates"):
        run_grid([cells[0], cells[0]], tmp_path)
