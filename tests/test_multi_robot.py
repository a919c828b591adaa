"""The multi-robot UPN: one shared encoder, a head per robot, trained jointly (issue: transfer across robots)."""

import json
import sys
from pathlib import Path

import pytest
import torch

sys.path.insert(0, str(Path(__file__).parent / "reliability"))
from rl_support import TINY_RL, compose_rl  # noqa: E402

from upn_trl.builders import build_loss, build_policy, trained_module  # noqa: E402
from upn_trl.experiments.grid import compose_config  # noqa: E402

ROBOTS = ("reacher3_fovg", "reacher4_fovg")
TINY = ["env.image_size=48", "data.num_demos=8", "data.num_val_demos=4", "trainer.batch_size=6",
        "trainer.num_threads=1", "trainer.total_updates=3", "trainer.val_every=3", "trainer.val_batches=1",
        "trainer.log_every=1", "trainer.curriculum_updates=1", "planner.planning_horizon=5", "planner.optim_steps=2",
        "eval.episodes=2", "eval.max_episode_steps=4", "eval.gif_episodes=1", "data.workers=1"]


def _policy_and_loss(*overrides):
    cfg = compose_config("upn_reacher_multi", [*TINY, *overrides])
    torch.manual_seed(0)
    policy = build_policy(cfg.model, cfg.planner, task=cfg.env.task, image_size=cfg.env.image_size)
    return cfg, policy, build_loss(cfg.loss, policy)


def _batch(robot: str, batch=3, plan=5, seed=0):
    from upn_trl.envs import task_spec

    spec, g = task_spec(robot), torch.Generator().manual_seed(seed)
    horizon = torch.full((batch,), plan)
    return {
        "pixels": torch.randint(0, 256, (batch, 3, 48, 48), dtype=torch.uint8, generator=g),
        "goal_pixels": torch.randint(0, 256, (batch, 3, 48, 48), dtype=torch.uint8, generator=g),
        "joint_state": torch.randn(batch, spec.joint_state_dim, generator=g),
        "goal_joint_state": torch.randn(batch, spec.joint_state_dim, generator=g),
        "next_joint_state": torch.randn(batch, plan, spec.joint_state_dim, generator=g),
        "expert_action": torch.rand(batch, plan, spec.action_dim, generator=g) * 2 - 1,
        "mask": torch.ones(batch, plan, dtype=torch.bool), "horizon": horizon,
    }


def _nested(robots=ROBOTS):
    from tensordict import TensorDict

    return TensorDict({robot: TensorDict(_batch(robot, seed=i), [3]) for i, robot in enumerate(robots)}, [])


def test_each_robot_has_its_own_head_sized_for_it_and_all_share_one_encoder():
    _, policy, _ = _policy_and_loss()
    model = trained_module(policy)
    assert model.robot_names == list(ROBOTS)
    for robot, actions in zip(ROBOTS, (3, 4)):
        head = model.head(robot)
        assert head.encoder is model.encoder and head.action_dim == actions
        assert policy.head(robot).model is head
    assert model.head("reacher3_fovg").dynamics is not model.head("reacher4_fovg").dynamics
    with pytest.raises(KeyError, match="no head for robot 'reacher5_fovg'"):
        model.head("reacher5_fovg")


def test_each_robots_samples_go_through_its_own_dynamics_and_every_robot_trains_the_encoder():
    _, policy, loss = _policy_and_loss()
    model = trained_module(policy)
    for robot in ROBOTS:  # one robot's loss alone: its head and the encoder get gradients, the other head none
        loss.zero_grad()
        loss.losses[robot](_nested()[robot])["loss_imitation"].backward()
        other = next(r for r in ROBOTS if r != robot)
        assert any(p.grad is not None and p.grad.abs().sum() > 0 for p in model.encoder.parameters())
        assert any(p.grad is not None and p.grad.abs().sum() > 0 for p in model.head(robot).dynamics.parameters())
        assert all(p.grad is None for p in model.head(other).dynamics.parameters())
    out = loss(_nested())
    separate = [float(loss.losses[r](_nested()[r])["loss_imitation"].detach()) for r in ROBOTS]
    assert float(out["loss_imitation"]) == pytest.approx(sum(separate) / 2)  # the robots weigh equally
    assert float(out["reacher4_fovg/loss"]) == pytest.approx(separate[1])
    with pytest.raises(KeyError, match="no sub-batch for robot"):
        loss(_nested(robots=ROBOTS[:1]))


def test_its_config_names_known_distinct_robots_and_the_images_of_one_of_them():
    from upn_trl.config_checks import ConfigError, validate_train_config

    validate_train_config(compose_config("upn_reacher_multi"))
    for overrides, message in ((["model.robots=[reacher3_fovg,reacher9]"], "^model.robots: unknown task 'reacher9'"),
                               (["model.robots=[reacher3_fovg,reacher3_fovg]"], "^model.robots=.*distinct task names"),
                               (["env=point_fovg"], "^env.task=point_fovg: must be one of model.robots")):
        with pytest.raises(ConfigError, match=message):
            validate_train_config(compose_config("upn_reacher_multi", overrides))


def test_a_multi_robot_sampler_gives_each_robot_its_share_of_the_batch(tmp_path):
    from upn_trl.data.multi_robot import demo_sampler, ensure_robot_datasets

    dataset = ensure_robot_datasets(ROBOTS, 4, 2, seed=0, root=tmp_path)
    assert {robot: dataset.datasets[robot].task for robot in ROBOTS} == dict(zip(ROBOTS, ROBOTS))
    sampler = demo_sampler(dataset.split("train"), batch_size=5, max_horizon=5, image_size=48, curriculum_updates=0,
                           poisson_rate=3.0, seed=0)
    batch = sampler.sample(0)
    assert {robot: batch[robot].batch_size[0] for robot in ROBOTS} == {"reacher3_fovg": 3, "reacher4_fovg": 2}
    assert batch["reacher4_fovg"]["expert_action"].shape[-1] == 4 and batch["reacher3_fovg"]["joint_state"].shape[-1] == 9
    again = demo_sampler(dataset.split("train"), batch_size=5, max_horizon=5, image_size=48, curriculum_updates=0,
                         poisson_rate=3.0, seed=0).sample(0)
    assert all(torch.equal(batch[r]["pixels"], again[r]["pixels"]) for r in ROBOTS)  # a function of (seed, update)


def test_upn_reacher_multi_trains_and_plans_each_robot_and_its_encoder_is_a_reward(tmp_path):
    from upn_trl.checkpoint import load_encoder
    from upn_trl.train import train_and_evaluate

    cfg = compose_config("upn_reacher_multi", [*TINY, f"out_dir={tmp_path}/run", f"data.dir={tmp_path}/data"])
    results = train_and_evaluate(cfg)
    assert set(results["robots"]) == set(ROBOTS)
    for robot in ROBOTS:
        assert 0 <= results["robots"][robot]["upn"]["success_rate"] <= 1 and results["robots"][robot]["task"] == robot
        assert (tmp_path / "run" / f"eval_rollouts_{robot}.gif").stat().st_size > 0
    assert json.loads((tmp_path / "run" / "eval.json").read_text())["robots"].keys() == results["robots"].keys()
    # the shared encoder reads any robot's image: what rewards the 5-link reacher
    encoder = load_encoder(tmp_path / "run" / "checkpoints" / "best")
    assert encoder(torch.zeros(2, 3, 48, 48, dtype=torch.uint8)).shape == (2, 128)


def test_ppo_on_the_five_link_reacher_is_rewarded_by_the_shared_encoder(tmp_path):
    from upn_trl.checkpoint import save_checkpoint
    from upn_trl.train import _model_config
    from upn_trl.train_rl import train_rl

    train_cfg, policy, _ = _policy_and_loss()
    checkpoint = save_checkpoint(tmp_path / "upn_multi", policy, _model_config(train_cfg))
    cfg = compose_rl(*TINY_RL, "reward=upn_multi", f"reward.transform.checkpoint={checkpoint}", "ppo.total_frames=40",
                     "ppo.workers=1", f"out_dir={tmp_path / 'run'}", config_name="ppo_reacher5")
    assert cfg.env.task == "reacher5_fovg" and cfg.ppo.gamma == 0.995
    result = train_rl(cfg)
    assert result["task"] == "reacher5_fovg" and result["reward"] == "upn_multi" and 0 <= result["success_rate"] <= 1
    assert 0 < result["episode_reward"] <= cfg.eval.max_episode_steps  # e^{-Huber} in (0, 1] per step


@pytest.mark.parametrize("model", ["ril", "ail", "vae"])
def test_the_baselines_take_the_multi_robot_form_too(model, tmp_path):
    """RIL and AIL: the paper's multi-head form (one encoder, a policy per robot); the VAE: one model
    trained on both robots' images."""
    from upn_trl.train import train_and_evaluate

    cfg, policy, loss = _policy_and_loss(f"model={model}")
    heads = [policy.head(robot) for robot in ROBOTS]
    if model == "vae":
        assert heads[0] is heads[1] and len(policy.robot_names) == 2  # one VAE, both robots' images
    else:
        assert heads[0] is not heads[1] and heads[0].image_encoder() is heads[1].image_encoder()
        assert [head.action_dim for head in heads] == [3, 4]
    cfg = compose_config("upn_reacher_multi", [*TINY, f"model={model}", f"out_dir={tmp_path}/run",
                                               f"data.dir={tmp_path}/data"])
    results = train_and_evaluate(cfg)
    if model == "vae":
        assert results["evaluation"].startswith("skipped")
    else:
        assert set(results["robots"]) == set(ROBOTS) and 0 <= results["robots"]["reacher4_fovg"][model]["success_rate"] <= 1


def test_the_evaluate_cli_runs_each_head_on_its_own_robots_tasks(tmp_path, monkeypatch, capsys):
    """``python -m upn_trl.evaluate checkpoint=<multi-robot>``: each head plans on its robot's test
    tasks (another test seed than training's, say); a planner= override is refused in one line."""
    from cli_support import call_main

    from upn_trl.checkpoint import save_checkpoint
    from upn_trl.evaluate import main as evaluate_main
    from upn_trl.train import _model_config

    train_cfg, policy, _ = _policy_and_loss()
    checkpoint = save_checkpoint(tmp_path / "upn_multi", policy, _model_config(train_cfg))
    code, out, err = call_main(evaluate_main, f"checkpoint={checkpoint}", "episodes=2", "max_episode_steps=3",
                               "seed=1", "plan_steps=3", "gif_episodes=0", f"out_dir={tmp_path / 'eval'}",
                               monkeypatch=monkeypatch, capsys=capsys)
    assert code == 0, err
    results = json.loads((tmp_path / "eval" / "test-gdp-steps3.json").read_text())
    assert set(results["robots"]) == set(ROBOTS) and results["plan_steps"] == 3
    for robot in ROBOTS:
        assert results["robots"][robot]["task"] == robot and results["robots"][robot]["episodes"] == 2
        assert 0 <= results["robots"][robot]["upn"]["success_rate"] <= 1 and "expert" in results["robots"][robot]
    code, _, err = call_main(evaluate_main, f"checkpoint={checkpoint}", "planner=cem", "episodes=1",
                             monkeypatch=monkeypatch, capsys=capsys)
    assert code != 0 and "multi-robot" in err and len(err.strip().splitlines()) == 1
