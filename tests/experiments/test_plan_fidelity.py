"""The plan-fidelity diagnostic on the tiny planning-steps UPN: what it records, that its open-loop
execution is the env's, that a seed repeats it, and its bad input."""
from __future__ import annotations

from pathlib import Path

import pytest
import torch

from upn_trl.config_checks import ConfigError
from upn_trl.experiments import plan_fidelity

from experiment_support import tiny_experiment


@pytest.fixture(scope="module")
def checkpoint(experiment_runs):
    return experiment_runs["latent_map"][0].checkpoints[0]  # the planning-steps run's point UPN


def test_plan_fidelity_records_each_update_count_and_draws_them(checkpoint, tmp_path):
    cfg = tiny_experiment("plan_fidelity", tmp_path, f"checkpoint={checkpoint}", "task=null", "plan_steps=[0,3]",
                          "episodes=3", "num_threads=1")
    results = plan_fidelity.run(cfg)
    rows = results["summary"]["rows"]
    assert results["summary"]["task"] == "point_fovg" and [r["plan_steps"] for r in rows] == [0, 3]
    unplanned = rows[0]
    # no update: the plan is the U(-1, 1) initial plan, inside the bounds, executed as planned
    assert unplanned["out_of_bounds"] == 0 and unplanned["model_loss"] == pytest.approx(unplanned["model_loss_executed"])
    for row in rows:
        assert min(row[m] for m in plan_fidelity.MEASURES) >= 0 and 0 <= row["mpc_success_rate"] <= row["mpc_reached_rate"] <= 1 and row["mpc_final_speed"] >= 0
        assert row["open_loop_success"] in (0.0, 1 / 3, 2 / 3, 1.0)
    # the three tasks start where they start, whatever the plan
    starts = [record["result"]["start_loss"] for record in results["cells"]]
    assert starts[0] == pytest.approx(starts[1])
    assert Path(results["plots"]["plan_fidelity"]).stat().st_size > 1000


def test_the_open_loop_execution_is_the_envs_and_a_seed_repeats_the_cell(checkpoint):
    from upn_trl.checkpoint import load_planner
    from upn_trl.envs import make_env, sample_task_layouts

    result = plan_fidelity.plan_fidelity(checkpoint, plan_steps=0, task=None, episodes=3, seed=4, mpc=False)
    planner, config = load_planner(checkpoint)
    horizon = planner.planning_horizon
    layouts = sample_task_layouts("point_fovg", split="test", num=3, seed=4)
    env = make_env("point_fovg", seed=4, image_size=config["image_size"], batch_size=(3,), layouts=layouts)
    plan = planner.initial_plan(3, horizon, like=torch.zeros(1), generator=torch.Generator().manual_seed(4))
    actions = iter(plan.unbind(1))
    rollout = env.rollout(horizon, policy=lambda td: td.set("action", next(actions)), break_when_any_done=False)
    assert result["open_loop_distance"] == pytest.approx(rollout["next", "goal_distance"][:, -1].reshape(-1).tolist())
    again = plan_fidelity.plan_fidelity(checkpoint, plan_steps=0, task=None, episodes=3, seed=4, mpc=False)
    assert again == result
    other = plan_fidelity.plan_fidelity(checkpoint, plan_steps=0, task=None, episodes=3, seed=5, mpc=False)
    assert other["open_loop_distance"] != result["open_loop_distance"]


def test_the_mpc_outcome_is_what_evaluate_measures(checkpoint):
    from upn_trl.checkpoint import load_planner
    from upn_trl.envs import make_env, sample_task_layouts
    from upn_trl.evaluate import evaluate

    planner, config = load_planner(checkpoint, optim_steps=2)
    layouts = sample_task_layouts("point_fovg", split="test", num=3, seed=1)
    env = make_env("point_fovg", seed=1, image_size=config["image_size"], batch_size=(3,), layouts=layouts, max_episode_steps=10)
    outcome = plan_fidelity.mpc_outcome(planner, env, seed=1)
    torch.manual_seed(1)
    summary = evaluate(planner, "point_fovg", episodes=3, seed=1, image_size=config["image_size"], max_episode_steps=10,
                       baselines=False)["upn"]
    assert outcome["success_rate"] == summary["success_rate"]
    assert outcome["final_distance"] == pytest.approx(summary["final_distance"])
    assert 0 <= outcome["saturated_last_quarter"] <= 1 and outcome["success_rate"] <= outcome["reached_rate"]


def test_plan_fidelity_refuses_bad_update_counts_and_another_robots_task(checkpoint, tmp_path):
    cfg = tiny_experiment("plan_fidelity", tmp_path, f"checkpoint={checkpoint}", "plan_steps=[-1]")
    with pytest.raises(ConfigError, match=r"plan_steps=\[-1\]: expected a non-empty list of integers >= 0"):
        plan_fidelity.run(cfg)
    cfg = tiny_experiment("plan_fidelity", tmp_path, f"checkpoint={checkpoint}", "task=reacher3_hard_fg")
    with pytest.raises(ConfigError, match="task=reacher3_hard_fg: a reacher with 3 links, and the checkpoint was trained on point_fovg"):
        plan_fidelity.run(cfg)
    assert not (tmp_path / "results.json").exists()


def test_start_at_goal_starts_every_task_at_its_goal_and_is_recorded(checkpoint, tmp_path):
    from tensordict import TensorDict

    from upn_trl.envs import make_env, sample_task_layouts

    layouts = sample_task_layouts("point_fovg", split="test", num=3, seed=2)
    at_goal = plan_fidelity.start_at_goal(layouts, "point_fovg")
    assert not torch.equal(layouts["init_qpos"], at_goal["init_qpos"])  # the caller's layouts are left as they were
    first = make_env("point_fovg", seed=2, image_size=48, batch_size=(3,), layouts=at_goal).reset()
    assert first["goal_distance"].abs().max() < 1e-6
    cfg = tiny_experiment("plan_fidelity", tmp_path, f"checkpoint={checkpoint}", "task=null", "plan_steps=[0]",
                          "episodes=3", "num_threads=1", "start=goal", "mpc=false")
    summary = plan_fidelity.run(cfg)["summary"]
    assert summary["start"] == "goal"
    # the first frame is the goal's own image: no latent distance to begin with
    assert summary["rows"][0]["start_loss"] == pytest.approx(0.0, abs=1e-5)
    with pytest.raises(ConfigError, match="start=goal: poke's tasks have no goal pose to start from"):
        plan_fidelity.start_at_goal(TensorDict({"init_qpos": torch.zeros(2, 3)}, [2]), "poke")


def test_the_report_section_tabulates_each_run_and_names_a_missing_one(checkpoint, tmp_path):
    cfg = tiny_experiment("plan_fidelity", tmp_path, f"checkpoint={checkpoint}", "task=null", "plan_steps=[0,2]",
                          "episodes=2", "num_threads=1", "mpc=false")
    plan_fidelity.run(cfg)
    section = plan_fidelity.report_section(str(Path(cfg.out_dir) / "results.json"), tmp_path / "report", label="tiny",
                                           runs={"later": str(tmp_path / "missing.json")})
    assert section.claims == [] and set(section.summary) == {"tiny"}
    rows = [line for line in section.body.splitlines() if line.startswith(("| 0 |", "| 2 |"))]
    assert len(rows) == 2 and rows[0].endswith("| — | — | — |")  # no MPC columns without mpc
    assert "no MPC (`mpc=false`)" in section.body and "**later**: _not run yet (no `" in section.body
    assert (tmp_path / "report" / "plan_fidelity_0.png").stat().st_size > 1000
