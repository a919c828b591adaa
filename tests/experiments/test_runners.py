"""The experiment runners end to end on tiny sizes: cells, resume, results JSON and plots."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from upn_trl.config_checks import ConfigError
from upn_trl.experiments import data_efficiency, planning_steps

from experiment_support import tiny_experiment


def test_data_efficiency_runs_its_cells_and_writes_results_and_plot(experiment_runs):
    cfg, results = experiment_runs["data_efficiency"]
    out = Path(cfg.out_dir)
    assert results["ran"] == ["point_fovg/expert", "point_fovg/upn/n16-s0", "point_fovg/ril/n16-s0"]
    saved = json.loads((out / "results.json").read_text())
    entry = saved["summary"]["tasks"]["point_fovg"]
    assert set(entry["methods"]) == {"upn", "ril"} and entry["expert"]["success_rate"] == 1.0
    point = entry["methods"]["upn"][0]
    assert point["num_demos"] == 16 and point["success_rate"]["n"] == 1
    assert (out / "data_efficiency.png").stat().st_size > 1000
    cell = json.loads((out / "cells" / "point_fovg" / "ril" / "n16-s0.json").read_text())
    assert cell["cell"]["method"] == "ril" and (out / "runs" / "point_fovg" / "ril" / "n16-s0" / "eval.json").exists()
    assert cell["cpu_s"] > 0
    # the methods of one (size, seed) shared one dataset, and met the expert's test tasks
    assert [p.name for p in (out / "data").iterdir()] == ["point_fovg-n16-s0"]


def test_a_rerun_does_not_retrain_and_a_lost_cell_resumes_from_its_checkpoint(experiment_runs, monkeypatch, capsys):
    cfg, first = experiment_runs["data_efficiency"]
    cells = Path(cfg.out_dir) / "cells"
    written = {p: p.stat().st_mtime_ns for p in cells.rglob("*.json")}
    calls = []
    real = data_efficiency.train_and_evaluate
    monkeypatch.setattr(data_efficiency, "train_and_evaluate", lambda *a, **k: calls.append(a) or real(*a, **k))
    again = data_efficiency.run(cfg)
    assert calls == [] and again["skipped"] == first["ran"] and not again["ran"]
    assert {p: p.stat().st_mtime_ns for p in cells.rglob("*.json")} == written
    assert again["summary"] == first["summary"]
    # a cell killed after its training, before its JSON: it runs again and its training resumes, done
    (cells / "point_fovg" / "upn" / "n16-s0.json").unlink()
    capsys.readouterr()
    redone = data_efficiency.run(cfg)
    assert redone["ran"] == ["point_fovg/upn/n16-s0"] and len(calls) == 1
    assert "at update 2" in capsys.readouterr().out  # resumed from checkpoints/latest, no update left
    assert redone["summary"] == first["summary"]


def test_planning_steps_evaluates_one_checkpoint_at_each_step_count(experiment_runs):
    cfg, results = experiment_runs["planning_steps"]
    assert results["ran"] == ["point_fovg/expert", "point_fovg/train/n16-s0", "point_fovg/eval/n16-s0/steps1",
                              "point_fovg/eval/n16-s0/steps3"]
    summary = results["summary"]
    assert summary["train_plan_steps"] == 2 and [p["plan_steps"] for p in summary["sizes"][0]["points"]] == [1, 3]
    assert (Path(cfg.out_dir) / "planning_steps.png").stat().st_size > 1000
    assert planning_steps.comparison_steps({"sizes": [{"points": [{"plan_steps": s} for s in (10, 40, 80, 160)]}]}) == (40, 160)


def test_latent_map_writes_distances_correlations_and_a_png(experiment_runs):
    cfg, results = experiment_runs["latent_map"]
    (record,) = results["cells"]
    result = record["result"]
    assert result["task"] == "point_fovg" and len(result["latent_distance"]) == 8
    assert all(d >= 0 for d in result["latent_distance"])
    # every final pose is reachable, and a path is never shorter than the straight line
    assert all(p >= e - 0.02 for p, e in zip(result["path_length"], result["euclidean_distance"]))
    assert -1 <= result["spearman_latent_vs_path"] <= 1
    # the point robot's joint space is its plane
    assert result["joint_distance"] == pytest.approx(result["euclidean_distance"], abs=1e-6)
    assert result["spearman_latent_vs_joint"] == pytest.approx(result["spearman_latent_vs_euclidean"])
    assert Path(results["plots"]["point_fovg"]).stat().st_size > 1000


def test_latent_map_from_the_goal_measures_what_a_fixed_goal_reward_compares(experiment_runs):
    from upn_trl.envs import sample_layouts
    from upn_trl.experiments.latent_map import latent_map

    cfg = experiment_runs["latent_map"][0]
    checkpoint = cfg.checkpoints[0]
    with pytest.raises(ConfigError, match="from_pose='end': one of start, goal"):
        latent_map(checkpoint, num_poses=4, seed=0, layout_index=0, huber_delta=0.85, from_pose="end")
    result = latent_map(checkpoint, num_poses=4, seed=0, layout_index=0, huber_delta=0.85, from_pose="goal")
    layout = sample_layouts("point_fovg", split="test", num=1, seed=0)[0]
    assert result["from_pose"] == "goal" and result["start_qpos"] == pytest.approx(layout["goal_qpos"].tolist())
    to_goal = np.linalg.norm(np.asarray(result["final_position"]) - layout["goal_position"].numpy(), axis=-1)
    assert result["euclidean_distance"] == pytest.approx(to_goal.tolist(), abs=1e-5)
    assert all(d >= 0 for d in result["latent_distance"])


def test_latent_map_measures_an_arm_in_wrapped_joint_angles_and_probes_only_its_own_robot():
    from upn_trl.envs import get_task
    from upn_trl.experiments.latent_map import joint_space_distance, probed_task

    arm = get_task("reacher3_hard_fg")
    near_the_wrap = joint_space_distance(arm, np.array([[3.1, 0.0, 0.0]]), np.array([-3.1, 0.0, 0.0]))
    assert near_the_wrap == pytest.approx([2 * np.pi - 6.2])  # one pose apart by 0.08 rad, not 6.2
    assert joint_space_distance(arm, np.array([0.5, -0.5, 1.0]), np.zeros(3)) == pytest.approx(np.sqrt(1.5))
    assert probed_task("reacher3_vovg", None) == "reacher3_vovg"
    assert probed_task("reacher3_vovg", "reacher3_hard_fg") == "reacher3_hard_fg"
    with pytest.raises(ConfigError, match="task=point_fovg: a point with 0 links, and the checkpoint was trained on reacher3_vovg"):
        probed_task("reacher3_vovg", "point_fovg")


def test_transfer_probe_reads_each_robot_along_its_way_to_the_goal(experiment_runs):
    cfg, results = experiment_runs["transfer_probe"]
    robots = {record["result"]["robot"]: record["result"] for record in results["cells"]}
    assert list(robots) == ["point_fovg", "ant_fovg", "ant_fovg_true_size"]
    for robot, result in robots.items():
        distance = np.asarray(result["goal_distance"])
        assert distance.shape == (4, 3) and np.allclose(distance[:, -1], 0.0)  # the last stop is the goal
        # the point robot at its goal is the goal image: latent distance 0 there, and nowhere below 0
        assert np.asarray(result["latent_distance"]).min() >= 0
        assert -1 <= result["spearman_latent_vs_distance"] <= 1
    assert robots["point_fovg"]["latent_mean"][-1] == pytest.approx(0.0, abs=1e-6)
    assert robots["ant_fovg"]["metres_per_point_metre"] == 15.0
    assert Path(results["plots"]["transfer_probe"]).stat().st_size > 1000


def test_transfer_probe_refuses_what_it_cannot_probe(experiment_runs, tmp_path):
    from upn_trl.experiments import transfer_probe

    checkpoint = experiment_runs["transfer_probe"][0].checkpoints[0]
    with pytest.raises(ConfigError, match="^ant_tasks: unknown ant task 'ant_moon'"):
        transfer_probe.run(tiny_experiment("transfer_probe", tmp_path, f"checkpoints=[{checkpoint}]", "ant_tasks=[ant_moon]"))
    with pytest.raises(ConfigError, match=r"^fractions=\[1.0, 0.5\]: expected at least two increasing"):
        transfer_probe.run(tiny_experiment("transfer_probe", tmp_path, f"checkpoints=[{checkpoint}]", "fractions=[1.0,0.5]"))


def test_transfer_rl_runs_each_row_and_seed_once_and_names_missing_encoders(experiment_runs, capsys):
    from upn_trl.experiments import transfer_rl

    cfg, results = experiment_runs["transfer_rl"]
    assert [record["cell"]["row"] + str(record["cell"]["seed"]) for record in results["cells"]] == \
        ["upn0", "upn1", "spatial_ant0", "spatial_ant1"]
    rows = results["summary"]["rows"]
    for row in ("upn", "spatial_ant"):
        assert rows[row]["seeds"] == 2 and rows[row]["episodes"] == 4 and rows[row]["success_rate"]["n"] == 2
        assert rows[row]["final_distance"]["min"] <= rows[row]["final_distance"]["mean"] <= rows[row]["final_distance"]["max"]
        assert 0 <= rows[row]["random"]["success_rate"]["mean"] <= 1  # the ant has no expert: a random policy instead
    assert rows["upn"]["reward"] == "upn_point" and rows["spatial_ant"]["reward"] == "spatial"
    record = results["cells"][0]
    assert record["result"]["curves"]["final_distance"] and record["cell"]["encoder_digest"]
    assert results["summary"]["missing"] == {"gone": "python -m upn_trl.train --config-name upn_point_limbs"}
    assert Path(results["plots"]["transfer_rl"]).stat().st_size > 1000
    again = transfer_rl.run(cfg)  # every cell done: nothing reruns
    assert again["ran"] == [] and len(again["skipped"]) == 4
    assert "gone: encoder" in capsys.readouterr().out


def test_transfer_rl_gathers_the_kept_cells_of_a_row_whose_encoder_is_gone(experiment_runs, tmp_path):
    """Cells copied from another machine (report/cells/) rebuild the results without their encoder;
    the seeds that have no cell still wait for it, and a kept cell of other settings is refused."""
    import shutil

    from omegaconf import OmegaConf

    from upn_trl.experiments import transfer_rl
    from upn_trl.experiments.grid import CellMismatchError

    cfg, results = experiment_runs["transfer_rl"]
    kept = OmegaConf.merge(cfg, {"out_dir": str(tmp_path / "elsewhere")})
    shutil.copytree(Path(cfg.out_dir) / "cells", Path(kept.out_dir) / "cells")
    record = {**results["cells"][0], "cell": transfer_rl.cell_key(kept, "gone", 0, "digest-of-a-lost-encoder")}
    (Path(kept.out_dir) / "cells" / "gone-s0.json").write_text(json.dumps(record))
    again = transfer_rl.run(kept)
    assert again["ran"] == [] and sorted(again["skipped"]) == ["gone-s0", "spatial_ant-s0", "spatial_ant-s1", "upn-s0", "upn-s1"]
    assert again["summary"]["rows"]["gone"]["seeds"] == 1 and "gone" in again["summary"]["missing"]
    record["cell"]["overrides"] = ["reward=spatial_ant"]
    (Path(kept.out_dir) / "cells" / "gone-s0.json").write_text(json.dumps(record))
    with pytest.raises(CellMismatchError, match="gone-s0.json was computed with other settings"):
        transfer_rl.run(kept)


def test_transfer_rl_refuses_rows_it_cannot_run(experiment_runs, tmp_path):
    from upn_trl.experiments import transfer_rl
    from upn_trl.experiments.grid import compose_config

    def config(*overrides):
        return compose_config("experiments/transfer_ant", [f"out_dir={tmp_path}", *overrides])

    with pytest.raises(ConfigError, match="^claim_row='upn': not one of rows"):
        transfer_rl.run(config("claim_row=upn"))
    with pytest.raises(ConfigError, match="^compare_rows: 'vae' is not one of rows"):
        transfer_rl.run(config("compare_rows=[vae]"))
    with pytest.raises(ConfigError, match="^overrides: 'seed=3' is set by the runner"):
        transfer_rl.run(config("overrides=['seed=3']"))
    with pytest.raises(ConfigError, match="^train_config='ppo_moon': no such training config"):
        transfer_rl.run(config("train_config=ppo_moon"))


def test_runner_values_are_refused_in_train(tmp_path):
    cfg = tiny_experiment("data_efficiency", tmp_path, "+train.data.num_demos=5")
    with pytest.raises(ConfigError, match=r"^train.data.num_demos: set by the experiment runner"):
        data_efficiency.run(cfg)


def test_transfer_rl_report_shows_the_expert_of_a_robot_that_has_one(experiment_runs, tmp_path):
    """The 5-link reacher has an expert (the ant has none): its row sits beside the random policy's."""
    import json

    from upn_trl.experiments import transfer_rl

    cfg, results = experiment_runs["transfer_rl"]
    loaded = json.loads((Path(cfg.out_dir) / "results.json").read_text())
    body = transfer_rl.report_section(str(Path(cfg.out_dir) / "results.json"), tmp_path).body
    assert "random policy (the same tasks)" in body and "expert (the same tasks)" not in body
    loaded["summary"]["rows"]["upn"]["expert"] = {"mean": 0.86, "std": 0.05, "min": 0.8, "max": 0.9, "n": 2}
    (tmp_path / "results.json").write_text(json.dumps(loaded))
    body = transfer_rl.report_section(str(tmp_path / "results.json"), tmp_path).body
    assert "| expert (the same tasks) | 2 | 86.0% ± 5.0 (80.0–90.0) |" in body
