"""The training and evaluation entry points, end to end on tiny sizes."""

import json
import subprocess
import sys
from pathlib import Path

import pytest
import torch
from omegaconf import OmegaConf

from upn_trl.checkpoint import CheckpointMismatchError, load_planner

TINY = [
    "env.image_size=48",
    "data.num_demos=24",
    "data.num_val_demos=8",
    "trainer.batch_size=8",
    "trainer.num_threads=1",  # tiny ops; and two CLI runs go side by side on two cores
    "trainer.total_updates=6",
    "trainer.val_every=3",
    "trainer.val_batches=1",
    "trainer.log_every=1",
    "trainer.curriculum_updates=3",
    "planner.planning_horizon=5",
    "planner.optim_steps=2",
    "eval.episodes=3",
    "eval.max_episode_steps=6",
    "eval.gif_episodes=2",
]


def _run(module, *args, cwd):
    return subprocess.run([sys.executable, "-m", module, *args], cwd=cwd, capture_output=True, text=True, timeout=600)


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    root = tmp_path_factory.mktemp("train")
    result = _run("upn_trl.train", *TINY, f"out_dir={root}/run", f"data.dir={root}/data", cwd=root)
    assert result.returncode == 0, result.stderr[-3000:]
    return root, result


def test_main_job_prints_json_summary_last(trained):
    root, result = trained
    summary = json.loads(result.stdout.strip().splitlines()[-1])
    assert summary["task"] == "point_fovg"
    for method in ("upn", "expert", "greedy", "random"):
        assert 0.0 <= summary[method]["success_rate"] <= 1.0
        assert summary[method]["final_distance"] >= 0.0
    assert summary["episodes"] == 3
    assert (root / "run" / "eval.json").is_file()
    assert (root / "run" / "eval_rollouts.gif").stat().st_size > 0
    assert any((root / "run" / "logs").rglob("*.csv")), "CSV logs by default"
    threads = next((root / "run" / "logs").rglob("threads.csv")).read_text().split()  # the governor's count, logged
    assert threads and all(float(line.split(",")[1]) == 1.0 for line in threads)
    curves = root / "run" / "curves.png"  # the CSV logger's curves, drawn beside them
    assert summary["train"]["curves"] == str(curves) and curves.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_checkpoint_round_trip_and_task_mismatch(trained):
    root, _ = trained
    planner, config = load_planner(root / "run" / "checkpoints" / "best", optim_steps=7)
    assert config["task"] == "point_fovg" and planner.optim_steps == 7
    again, _ = load_planner(root / "run" / "checkpoints" / "best")
    for a, b in zip(planner.model.state_dict().values(), again.model.state_dict().values()):
        assert torch.equal(a, b)
    with pytest.raises(CheckpointMismatchError, match="trained on task 'point_fovg', not 'reacher3_fovg'"):
        load_planner(root / "run" / "checkpoints" / "best", task="reacher3_fovg")


def test_missing_checkpoint_is_named(tmp_path):
    with pytest.raises(FileNotFoundError, match="checkpoint not found"):
        load_planner(tmp_path / "nope")


def test_a_missing_training_checkpoint_names_the_command_that_writes_it(tmp_path):
    """A train config's ``out_dir/checkpoints/best`` that is not there: the error gives the train
    command (a config's own name, or a baseline trained from a UPN config); other paths get none."""
    from upn_trl.checkpoint import training_command

    assert training_command("outputs/upn_reacher-s0/checkpoints/best") == "python -m upn_trl.train --config-name upn_reacher"
    assert training_command(tmp_path / "ril_reacher_vovg-s2" / "checkpoints" / "latest") == (
        "python -m upn_trl.train --config-name upn_reacher_vovg model=ril name=ril_reacher_vovg seed=2")
    for other in ("outputs/upn_reacher/checkpoints/best", "outputs/mine-s0/checkpoints/best",
                  "outputs/upn_reacher-s0/best", "outputs/xyz_reacher-s0/checkpoints/best"):
        assert training_command(other) is None, other
    missing = tmp_path / "outputs" / "vae_poke-s0" / "checkpoints" / "best"
    with pytest.raises(FileNotFoundError, match=f"checkpoint not found: {missing} .*; python -m upn_trl.train "
                                                "--config-name upn_poke model=vae name=vae_poke writes it$"):
        load_planner(missing)


def test_evaluate_cli_with_more_plan_steps(trained):
    root, _ = trained
    result = _run("upn_trl.evaluate", f"checkpoint={root}/run/checkpoints/best", "plan_steps=4", "episodes=2",
                  "max_episode_steps=4", "baselines=false", f"out_dir={root}/eval", cwd=root)
    assert result.returncode == 0, result.stderr[-3000:]
    summary = json.loads(result.stdout.strip().splitlines()[-1])
    assert summary["plan_steps"] == 4 and summary["episodes"] == 2
    assert (root / "eval" / "test-gdp-steps4.json").is_file()


@pytest.mark.parametrize("planner", ["cem", "mppi"])
def test_evaluate_cli_swaps_in_torchrl_s_sampling_planners_by_config(trained, planner):
    root, _ = trained
    result = _run("upn_trl.evaluate", f"checkpoint={root}/run/checkpoints/best", f"planner={planner}",
                  "episodes=2", "max_episode_steps=3", "baselines=false", "planner.num_candidates=8",
                  "planner.top_k=2", f"out_dir={root}/eval", cwd=root)
    assert result.returncode == 0, result.stderr[-3000:]
    summary = json.loads(result.stdout.strip().splitlines()[-1])
    assert summary["planner"] == planner and summary["plan_steps"] == 2  # the checkpoint's planner's optim_steps
    assert 0.0 <= summary["upn"]["success_rate"] <= 1.0
    assert (root / "eval" / f"test-{planner}-steps2.json").is_file()


def _evaluate_config(*overrides):
    from hydra import compose, initialize_config_dir

    from upn_trl.config_path import config_dir

    with initialize_config_dir(config_dir(), version_base="1.3"):
        return compose("evaluate", overrides=list(overrides))


def test_a_chosen_planner_takes_the_checkpoint_s_values_for_the_keys_it_leaves_null(trained):
    from tensordict.nn import TensorDictSequential

    from upn_trl.config_checks import ConfigError
    from upn_trl.evaluate import policy_from_checkpoint

    root, _ = trained
    checkpoint = f"checkpoint={root}/run/checkpoints/best"
    policy, config, name, steps = policy_from_checkpoint(_evaluate_config(checkpoint, "planner=cem", "plan_steps=3"))
    cem = policy[1].module  # encoder, then the CEMPlanner (without gradients)
    assert isinstance(policy, TensorDictSequential) and name == "cem" and steps == 3
    assert (cem.planning_horizon, cem.optim_steps, cem.num_candidates) == (5, 3, 256)  # horizon 5: the checkpoint's
    assert cem.env.reward_spec.device == torch.device("cpu")
    own, _, name, steps = policy_from_checkpoint(_evaluate_config(checkpoint))
    assert name == "gdp" and steps == 2 and own.planning_horizon == 5 and own.restarts == 1
    restarted, _, _, _ = policy_from_checkpoint(_evaluate_config(checkpoint, "restarts=3"))
    assert restarted.restarts == 3 and restarted.optim_steps == 2 and restarted.plan_bound is None
    bounded, _, _, _ = policy_from_checkpoint(_evaluate_config(checkpoint, "plan_bound=1.0"))
    assert bounded.plan_bound == 1.0 and bounded.restarts == 1
    gdp, _, name, steps = policy_from_checkpoint(_evaluate_config(checkpoint, "planner=gdp", "impl=reference"))
    assert name == "gdp" and (gdp.planning_horizon, gdp.optim_steps, gdp.impl) == (16, 8, "reference")  # gdp.yaml's
    assert all(torch.equal(x, y) for x, y in zip(gdp.model.state_dict().values(), own.model.state_dict().values()))
    with pytest.raises(ConfigError, match=r"^planner.temperature=null: the checkpoint's planner has no temperature"):
        policy_from_checkpoint(_evaluate_config(checkpoint, "planner=mppi", "planner.temperature=null"))


def test_weight_average_is_an_ema_with_a_short_start():
    from upn_trl.modules import UPN, GDPPlannerModule
    from upn_trl.training import WeightAverage

    torch.manual_seed(0)
    planner = GDPPlannerModule(UPN(image_size=48, joint_state_dim=4, action_dim=2), planning_horizon=3, optim_steps=1)
    average = WeightAverage(planner, decay=0.9)
    weight = planner.model.dynamics.parameters().__next__()
    kept = average.policy.model.dynamics.parameters().__next__()
    start = kept.detach().clone()
    with torch.no_grad():
        weight.add_(1.0)
    average.update(0)  # d = min(0.9, 1/10) = 0.1: mostly the new weights
    assert torch.allclose(kept, 0.1 * start + 0.9 * weight)
    before = kept.detach().clone()
    average.update(1000)  # d = 0.9
    assert torch.allclose(kept, 0.9 * before + 0.1 * weight)
    assert not kept.requires_grad and weight.requires_grad


def test_the_poke_upn_trains_and_is_evaluated_against_its_pokes(tmp_path):
    """upn_poke end to end: pokes collected and pre-rendered, MPC on held-out pokes beside the
    poke itself (the task's expert) and a random policy; the poking task has no greedy baseline."""
    args = [arg for arg in TINY if not arg.startswith(("env.", "eval.max_episode_steps"))]
    result = _run("upn_trl.train", "--config-name", "upn_poke", *args, "data.num_demos=6", "data.num_val_demos=2",
                  "eval.max_episode_steps=8", f"out_dir={tmp_path}/run", f"data.dir={tmp_path}/data", cwd=tmp_path)
    assert result.returncode == 0, result.stderr[-3000:]
    summary = json.loads(result.stdout.strip().splitlines()[-1])
    assert summary["task"] == "poke" and "greedy" not in summary
    assert summary["expert"] == {"success_rate": 1.0, "final_distance": 0.0}
    assert 0.0 <= summary["upn"]["success_rate"] <= 1.0 and summary["random"]["final_distance"] > 0.05


def test_an_evaluation_planner_keeps_the_goal_target_the_model_was_trained_for():
    """``planner=gdp`` names gdp.yaml's ``goal_target: absolute``; a checkpoint trained with the
    relative goal is still planned to it (and one that predates the key keeps the config's)."""
    from upn_trl.config_path import config_dir
    from upn_trl.evaluate import evaluation_planner
    from upn_trl.modules import UPN

    gdp_yaml = Path(config_dir()) / "planner" / "gdp.yaml"
    planner_cfg = OmegaConf.load(gdp_yaml)
    model = UPN(image_size=48, joint_state_dim=4, action_dim=2)
    relative, _ = evaluation_planner(planner_cfg, {"goal_target": "relative"}, model)
    older, _ = evaluation_planner(planner_cfg, {}, model)
    assert planner_cfg.goal_target == "absolute" and relative.goal_target == "relative" and older.goal_target == "absolute"
    for sampling in ("cem", "mppi"):  # the sampling planners' reward measures the same goal
        policy, _ = evaluation_planner(OmegaConf.load(gdp_yaml.with_name(f"{sampling}.yaml")),
                                       {"goal_target": "relative", "planning_horizon": 4, "optim_steps": 2,
                                        "huber_delta": 0.85}, model)
        assert policy[0].goal_target == "relative" and policy[0].planning_horizon == 4


def test_a_schedule_learned_with_the_model_is_trained_saved_and_planned_with(tmp_path):
    """``planner.learn_step_sizes=true``: training moves the step sizes from where ``step_sizes``
    starts them, the checkpoint holds them, and ``evaluate planner=gdp`` (gdp.yaml says false)
    still plans with the learned schedule."""
    from upn_trl.config_path import config_dir
    from upn_trl.evaluate import evaluation_planner

    initial = [0.5, 0.25, 0.25]
    result = _run("upn_trl.train", *TINY, "planner.optim_steps=3", "planner.learn_step_sizes=true",
                  f"planner.step_sizes=[{','.join(map(str, initial))}]", "eval.episodes=1",
                  f"out_dir={tmp_path}/run", f"data.dir={tmp_path}/data", cwd=tmp_path)
    assert result.returncode == 0, result.stderr[-3000:]
    planner, config = load_planner(tmp_path / "run" / "checkpoints" / "latest")
    learned = planner.model.plan_step_sizes().detach()
    assert config["planner"]["learn_step_sizes"] and learned.shape == (3,)
    assert (learned - torch.tensor(initial)).abs().min() > 1e-4, learned  # every update's step size moved
    evaluating, _ = evaluation_planner(OmegaConf.load(Path(config_dir()) / "planner" / "gdp.yaml"), config["planner"],
                                       planner.model, plan_steps=5)
    assert evaluating.learn_step_sizes and evaluating.schedule() == tuple(learned.tolist())
    logged = next((tmp_path / "run" / "logs").rglob("step_size_2.csv")).read_text().split()  # the logger's curve
    assert len(logged) == 6 and float(logged[0].split(",")[1]) == pytest.approx(0.25, abs=1e-3)
