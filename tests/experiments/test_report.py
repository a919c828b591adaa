"""The report on the tiny experiments' results: tables, plots, computed verdicts, pluggable sections."""
from __future__ import annotations

import json
from pathlib import Path

import pytest

from upn_trl import report
from upn_trl.experiments import data_efficiency, latent_map, planning_steps, rl_table_report, transfer_rl, verdicts
from upn_trl.config_checks import ConfigError, validate_report_config
from upn_trl.experiments.grid import compose_config

#: every section report.yaml builds, written out (not read from the config) so that a section the
#: config drops or renames fails here; each writes <name>.json and <name>.png (latent_map: one map per task;
#: plan_fidelity, whose runs are this machine's, is tested in test_plan_fidelity.py)
SECTIONS = ("data_efficiency", "data_efficiency_equal_updates", "data_efficiency_full", "data_efficiency_full_point_vovg",
            "data_efficiency_full_point_vovg_equal_time", "planning_steps", "latent_map", "rl_table", "transfer_probe",
            "transfer_rl", "transfer_push", "transfer_push_long", "transfer_reacher5", "transfer_humanoid", "push_probe")


def _report_config(out_dir, results, *extra):
    overrides = [f"out_dir={out_dir}"] + [f"sections.{name}.results={path}" for name, path in results.items()]
    if "plan_fidelity" not in results:  # its default runs are this machine's outputs/ (its own test: test_plan_fidelity.py)
        overrides += [f"sections.plan_fidelity.results={out_dir}/no_plan_fidelity.json", "sections.plan_fidelity.runs={}"]
    return compose_config("report", [*overrides, *extra])


def _results_paths(experiment_runs):
    paths = {name: Path(cfg.out_dir) / "results.json" for name, (cfg, _) in experiment_runs.items()}
    paths["data_efficiency_equal_updates"] = paths["data_efficiency"]  # the same experiment, another budget
    paths["data_efficiency_full"] = paths["data_efficiency"]
    paths["data_efficiency_full_point_vovg"] = paths["data_efficiency"]
    paths["data_efficiency_full_point_vovg_equal_time"] = paths["data_efficiency"]
    paths["transfer_push"] = paths["transfer_rl"]  # the same runner on other robots
    paths["transfer_push_long"] = paths["transfer_rl"]
    paths["transfer_reacher5"] = paths["transfer_rl"]
    paths["transfer_humanoid"] = paths["transfer_rl"]
    return paths


def _claims(readme: str) -> dict[str, str]:
    rows = [line.split(" | ") for line in readme.splitlines() if line.startswith("| ") and "**" in line]
    return {row[0].lstrip("| "): row[1].strip("*") for row in rows}


def test_report_from_the_tiny_runs(experiment_runs, tmp_path):
    path = report.build_report(_report_config(tmp_path / "report", _results_paths(experiment_runs)))
    readme = path.read_text()
    for figure in [f"{name}.png" for name in SECTIONS if name != "latent_map"] + ["latent_map_point_fovg.png"]:
        assert (tmp_path / "report" / figure).stat().st_size > 1000 and f"({figure})" in readme
    for name in SECTIONS:
        assert json.loads((tmp_path / "report" / f"{name}.json").read_text())
    claims = _claims(readme)
    assert f"{data_efficiency.DATA_EFFICIENCY_CLAIMS[0]} (at 6,300 updates each)" in claims
    assert len(claims) == 17 and set(claims.values()) <= {"supported", "partly supported", "not supported", "inconclusive"}
    # the latent-map verdict follows the numbers in the results file
    result = experiment_runs["latent_map"][1]["cells"][0]["result"]
    obstacle_aware = result["spearman_latent_vs_path"] > max(result["spearman_latent_vs_euclidean"], 0)
    assert claims[latent_map.LATENT_MAP_CLAIM] == ("supported" if obstacle_aware else "not supported")
    assert "| demos | UPN | RIL |" in readme and "| 16 |" in readme
    # a transfer claim names the train_rl config and the budget it ran at (one config, several budgets)
    transfer_cfg = experiment_runs["transfer_rl"][0]
    measured_on = ", ".join([transfer_cfg.train_config, *transfer_cfg.overrides])
    assert f"{transfer_rl.CLAIMS[0]} ({measured_on})" in claims and transfer_cfg.overrides


def test_rl_verdicts_are_computed_from_the_cells(experiment_runs, tmp_path):
    paths = _results_paths(experiment_runs)
    results = json.loads(paths["rl_table"].read_text())
    cells = results["summary"]["cells"]
    assert cells["varying"]["upn"]["status"] == "done" and cells["fixed"]["upn_imitation"]["status"] == "missing"
    (curve,) = cells["varying"]["upn"]["curves"]  # one seed's
    assert curve and all(0 <= success <= 1 for _, success in curve)
    assert cells["varying"]["upn"]["reward_calibration"]["sigma"] > 0  # the row's own overrides ran
    for column in cells:  # UPN-RL far above RIL-RL and the expert, on enough test tasks to tell
        for row, success in (("upn", 0.7), ("ril", 0.1), ("expert", 0.45)):
            cells[column][row].update(success_rate=success, episodes=1000)
    paths["rl_table"] = tmp_path / "rl.json"
    paths["rl_table"].write_text(json.dumps(results))
    readme = report.build_report(_report_config(tmp_path / "report", paths)).read_text()
    claims = _claims(readme)
    assert claims[rl_table_report.RL_TABLE_CLAIMS[0]] == "supported" and claims[rl_table_report.RL_TABLE_CLAIMS[1]] == "supported"
    assert "| UPN-RL | 70.00% | 69.84% | 70.00% | 71.12% |" in readme and "| RIL-RL | 10.00% | 0% |" in readme
    assert "| UPN-160 Imitation | missing |" in readme and "| UPN-RL | " in readme.split("Mean final distance")[1]
    assert "(the paper's: sigma 1): UPN-RL fixed " in readme  # the row's scaled sigma, named
    cells["fixed"]["upn"]["success_rate"] = 0.05  # below RIL-RL in one column: only partly
    paths["rl_table"].write_text(json.dumps(results))
    readme = report.build_report(_report_config(tmp_path / "report", paths)).read_text()
    assert _claims(readme)[rl_table_report.RL_TABLE_CLAIMS[0]] == "partly supported"


def test_differences_within_the_sampling_noise_decide_nothing():
    assert verdicts.compare(0.02, 0.0, 100, 100) == 0 and verdicts.compare(0.02, 0.0, 10_000, 10_000) == 1
    assert verdicts.compare(0.3, 0.5, 200, 200) == -1


def _with_success(results_path: Path, out: Path, values: dict[str, float]) -> Path:
    """A copy of a real data-efficiency results file with the methods' success rates replaced."""
    results = json.loads(results_path.read_text())
    results["summary"]["tasks"]["point_fovg"]["episodes"] = 1000  # enough test tasks for 0.02 to be a difference
    for method, value in values.items():
        point = results["summary"]["tasks"]["point_fovg"]["methods"][method][0]["success_rate"]
        point.update(values=[value], mean=value, min=value, max=value)
    out.write_text(json.dumps(results))
    return out


@pytest.mark.parametrize("upn, ril, verdict", [(0.6, 0.2, "supported"), (0.1, 0.4, "not supported"),
                                              (0.0, 0.0, "inconclusive"), (0.21, 0.2, "inconclusive")])
def test_data_efficiency_verdict_is_computed_from_the_numbers(experiment_runs, tmp_path, upn, ril, verdict):
    paths = _results_paths(experiment_runs)
    paths["data_efficiency"] = _with_success(paths["data_efficiency"], tmp_path / "de.json", {"upn": upn, "ril": ril})
    readme = report.build_report(_report_config(tmp_path / "report", paths)).read_text()
    assert _claims(readme)[data_efficiency.DATA_EFFICIENCY_CLAIMS[0]] == verdict
    assert f"| 16 | {100 * upn:.1f}% | {100 * ril:.1f}% |" in readme


def test_planning_steps_verdict_compares_160_with_40_steps(experiment_runs, tmp_path):
    paths = _results_paths(experiment_runs)
    results = json.loads(paths["planning_steps"].read_text())
    results["summary"]["episodes"] = 1000
    points = results["summary"]["sizes"][0]["points"]
    for point, steps, success in zip(points, (40, 160), (0.381, 0.6444)):
        point["plan_steps"] = steps
        point["success_rate"].update(values=[success], mean=success, min=success, max=success)
    paths["planning_steps"] = tmp_path / "ps.json"
    paths["planning_steps"].write_text(json.dumps(results))
    readme = report.build_report(_report_config(tmp_path / "report", paths)).read_text()
    assert _claims(readme)[planning_steps.PLANNING_STEPS_CLAIM] == "supported"
    assert "16 demos: 38.1% with 40 vs 64.4% with 160 steps" in readme


def test_missing_results_say_how_to_make_them_and_other_sections_plug_in(experiment_runs, tmp_path):
    extra = tmp_path / "extra.json"
    extra.write_text(json.dumps({"success_rate": 0.7}))
    paths = {"data_efficiency": tmp_path / "nope.json"}
    cfg = _report_config(tmp_path / "report", paths, "~sections.latent_map",
                         f"+sections.rl={{_target_: experiment_support.extra_section, results: {extra}}}")
    readme = report.build_report(cfg).read_text()
    assert f"_Not run yet: no `{tmp_path / 'nope.json'}`. Produce it with `python -m upn_trl.experiments.data_efficiency`._" in readme
    claims = _claims(readme)
    assert claims[data_efficiency.DATA_EFFICIENCY_CLAIMS[0]] == "not run" and claims["extra claim"] == "supported"
    assert readme.index("## Planning steps") < readme.index("## Extra results") and "Latent distance" not in readme
    assert json.loads((tmp_path / "report" / "rl.json").read_text()) == {"success_rate": 0.7}


def test_an_unreadable_results_file_is_named_and_the_previous_report_kept(experiment_runs, tmp_path):
    paths = _results_paths(experiment_runs)
    path = report.build_report(_report_config(tmp_path / "report", paths))
    before = path.read_text()
    broken = tmp_path / "broken.json"
    broken.write_text(paths["planning_steps"].read_text()[:50])
    with pytest.raises(ConfigError, match=f"^sections.planning_steps.results: {broken}: unreadable results"):
        report.build_report(_report_config(tmp_path / "report", {**paths, "planning_steps": broken}))
    assert path.read_text() == before


def test_planning_steps_note_puts_the_papers_reacher_vovg_numbers_where_they_belong():
    assert planning_steps._paper_planning_steps_note("reacher3_vovg").startswith("Rows marked (paper)")
    note = planning_steps._paper_planning_steps_note("point_fovg")
    assert "only on reacher VOVG" in note and "38.1% with 40 steps" in note and "64.4% with 160 steps" in note


def test_imitation_row_note_says_how_many_steps_the_upn_was_trained_with():
    cells = {"fixed": {"upn_imitation": {"status": "done", "plan_steps": 160, "trained_plan_steps": 8}},
             "varying": {"upn_imitation": {"status": "missing"}}}
    assert "plans with 160 steps at test time, on a UPN trained with 8" in rl_table_report._imitation_row_note(cells)
    assert rl_table_report._imitation_row_note({"fixed": {"upn_imitation": {"status": "done", "plan_steps": 160}}}) == ""


def test_kept_sections_come_from_the_last_build_while_the_others_are_rebuilt(experiment_runs, tmp_path):
    paths = _results_paths(experiment_runs)
    out = tmp_path / "report"
    first = report.build_report(_report_config(out, paths)).read_text()
    stored = json.loads((out / report.SECTIONS_FILE).read_text())
    assert set(stored) == {*SECTIONS, "plan_fidelity"}
    rl_summary = (out / "rl_table.json").read_text()
    # rl_table's results are gone from this machine; planning_steps reran with other numbers
    results = json.loads(paths["planning_steps"].read_text())
    results["summary"]["sizes"][0]["points"][0]["success_rate"].update(values=[0.5], mean=0.5, min=0.5, max=0.5)
    paths["planning_steps"] = tmp_path / "ps.json"
    paths["planning_steps"].write_text(json.dumps(results))
    paths["rl_table"] = tmp_path / "gone.json"
    readme = report.build_report(_report_config(out, paths, "keep=[rl_table]")).read_text()

    section = lambda text, title: text[text.index(f"## {title}"):]  # noqa: E731 (the last section)
    rl_title = stored["rl_table"]["title"]
    assert section(readme, rl_title) == section(first, rl_title), "the kept section is as it was"
    assert f'Kept as an earlier build wrote them (`keep`): "{rl_title}".' in readme
    assert (out / "rl_table.json").read_text() == rl_summary
    assert "50.0%" in readme and "Not run yet" not in readme
    for claim in stored["rl_table"]["claims"]:
        assert _claims(readme)[claim["text"]] == claim["verdict"]

    with pytest.raises(ConfigError, match="^keep: 'nope' is not a section"):
        validate_report_config(_report_config(out, paths, "keep=[nope]"))
    (out / report.SECTIONS_FILE).write_text("[1, 2")
    with pytest.raises(ConfigError, match="^keep: .*sections.json: not a sections file"):
        report.build_report(_report_config(out, paths, "keep=[rl_table]"))


def test_a_reference_row_adds_the_claim_that_the_upn_reward_approaches_it():
    """The pusher's claim (transfer_push.yaml): UPN-RL approaches the privileged shaped reward, judged
    only where the shaped reward itself beats a random policy."""

    def row(success, random=0.0, episodes=300):
        spread = lambda v: {"mean": v, "std": 0.0, "min": v, "max": v, "n": 3}  # noqa: E731
        return {"success_rate": spread(success), "start_distance": spread(0.3), "final_distance": spread(0.1),
                "episodes": episodes, "random": {"success_rate": spread(random), "final_distance": spread(0.3)}}

    config = {"claim_row": "upn_poke", "compare_rows": [], "reference_row": "shaped"}
    verdict = lambda rows: transfer_rl._claims(rows, config)[2].verdict  # noqa: E731
    assert verdict({"upn_poke": row(0.55), "shaped": row(0.6)}) == "supported"
    assert verdict({"upn_poke": row(0.1), "shaped": row(0.6)}) == "not supported"
    assert verdict({"upn_poke": row(0.0), "shaped": row(0.0)}) == "inconclusive"  # the reference learnt nothing
    assert transfer_rl._claims({"upn_poke": row(0.1)}, config)[2].verdict == "not run"
    assert len(transfer_rl._claims({"upn_poke": row(0.1)}, {**config, "reference_row": None})) == 2
