"""The GDP / CEM / MPPI sections of the benchmark (upn_trl.bench.planners), at tiny sizes: they run
and return their keys; the equal-time-budget target is computed as the issue defines it. And the
harness's place: ``python -m upn_trl.bench.run`` from any directory (a top-level ``benchmarks``
package, as torchrl's wheel installs one, no longer shadows it), imported by nothing else."""

from __future__ import annotations

import ast
import math
import os
import subprocess
import sys
from pathlib import Path

import upn_trl
from upn_trl.bench.planners import equal_time_target, latency, plot_success, success
from upn_trl.bench.run import print_planners


def test_latency_section_times_each_policy_on_a_real_observation():
    out = latency(None, num_envs=(2,), repeats=1, sampling=(1, 4, 2))
    assert out["weights"].startswith("random")
    assert set(out["2"]) == {"gdp", "cem", "mppi"}
    for row in out["2"].values():
        assert row["ms_per_action"] > 0 and math.isfinite(row["cpu_ms_per_action"]) and len(row["seconds"]) == 1
    assert "1 iterations x 4 candidates" in out["2"]["cem"]["config"]


def test_success_section_runs_every_setting_and_plots(tmp_path, capsys):
    out = success(None, gdp_steps=(1,), sampling_settings=((1, 4),), episodes=2, max_episode_steps=2,
                  latency_repeats=1)
    assert [(r["planner"], r["setting"]) for r in out["runs"]] == [
        ("gdp", {"steps": 1}), ("cem", {"iterations": 1, "candidates": 4}), ("mppi", {"iterations": 1, "candidates": 4})]
    for row in out["runs"]:
        assert 0 <= row["success_rate"] <= 1 and math.isfinite(row["final_distance"])
        assert row["ms_per_action_1env"] > 0 and row["ms_per_batched_action"] > 0 and row["batch"] == 2
    assert {"cem_best_success", "gdp_fraction_of_cem_time", "reached"} <= set(out["target"])
    png = plot_success(out, tmp_path / "plot.png")
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    print_planners({"success": out})
    assert "success vs planning time" in capsys.readouterr().out


def _row(planner, success_rate, ms):
    return dict(planner=planner, success_rate=success_rate, ms_per_action_1env=ms)


def test_equal_time_target_takes_the_cheapest_gdp_setting_reaching_cems_best():
    runs = [_row("cem", 0.5, 100.0), _row("cem", 0.5, 80.0), _row("cem", 0.3, 10.0), _row("mppi", 0.9, 1.0),
            _row("gdp", 0.4, 5.0), _row("gdp", 0.6, 30.0), _row("gdp", 0.5, 12.0)]
    t = equal_time_target(runs)
    assert (t["cem_best_success"], t["cem_ms"], t["gdp_ms"]) == (0.5, 80.0, 12.0)
    assert math.isclose(t["gdp_fraction_of_cem_time"], 0.15) and t["reached"]
    t = equal_time_target([_row("cem", 0.5, 80.0), _row("gdp", 0.4, 5.0)])
    assert t["gdp_ms"] is None and t["reached"] is False


def test_the_harness_runs_from_any_directory(tmp_path):
    # torchrl's wheel installs a top-level ``benchmarks`` package: a ``python -m benchmarks.run``
    # outside the repository root ran torchrl's. Ours is a subpackage, found from anywhere.
    package_root = str(Path(upn_trl.__file__).resolve().parents[1])
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(filter(None, [package_root, os.environ.get("PYTHONPATH")])))
    result = subprocess.run([sys.executable, "-m", "upn_trl.bench.run", "--help"], cwd=tmp_path, env=env,
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr[-2000:]
    assert "side-by-side benchmark of the planners" in result.stdout


def test_nothing_else_in_the_package_imports_the_harness():
    package = Path(upn_trl.__file__).resolve().parent
    offenders = []
    for path in package.rglob("*.py"):
        if package / "bench" in path.parents:
            continue
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            names = [a.name for a in node.names] if isinstance(node, ast.Import) else (
                [node.module or ""] if isinstance(node, ast.ImportFrom) else [])
            offenders += [f"{path.relative_to(package)}: {n}" for n in names if n.startswith("upn_trl.bench")]
    assert not offenders, offenders
