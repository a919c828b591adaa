"""train_rl: every PPO config composes; a few PPO iterations run end to end on the spatial and on a
latent (UPN-encoder) reward; the same seed gives the same metrics; bad rewards are named."""
from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest
import torch
from hydra.errors import HydraException

sys.path.insert(0, str(Path(__file__).parent / "reliability"))
from rl_support import TINY_RL, compose_rl  # noqa: E402
from upn_trl.envs.ant_tasks import ARENA_SCALE  # noqa: E402
from upn_trl.builders import build_planner  # noqa: E402
from upn_trl.checkpoint import CheckpointMismatchError, save_checkpoint  # noqa: E402
from upn_trl.config_checks import ConfigError, validate_train_rl_config  # noqa: E402
from upn_trl.train_rl import NONDETERMINISTIC_KEYS, train_rl  # noqa: E402

RL_CONFIGS = ["ppo_reacher_hard", "ppo_reacher_hard_fixed", "ppo_reacher_hard_paper", "ppo_reacher_hard_fixed_paper"]


@pytest.mark.parametrize("name", RL_CONFIGS)
def test_rl_configs_compose_and_validate(name):
    cfg = compose_rl(config_name=name)
    validate_train_rl_config(cfg)
    assert cfg.env.task == ("reacher3_hard_fg" if "fixed" in name else "reacher3_hard_vg")
    assert cfg.goal_conditioned == ("fixed" not in name)
    assert list(cfg.agent.hidden) == [128, 128, 128]
    # the paper's reward: exp(-Huber) of f(o_g) and f(o_t), the policy shown f(o_g)
    assert cfg.reward.transform.distance == "huber" and cfg.reward.transform.distance_power == 1.0
    assert cfg.reward.transform.policy_goal == "reward"
    if name.endswith("_paper"):  # supplementary, "PPO hyperparameters used for simpler RL experiments"
        assert (cfg.ppo.frames_per_batch, cfg.ppo.lr, cfg.ppo.total_frames, cfg.ppo.epochs, cfg.ppo.gae_lambda,
                cfg.ppo.minibatch_size) == (4096, 5e-5, 100_000_000, 1, 0.95, 256)


@pytest.mark.parametrize("name", ["ppo_ant", "ppo_ant_paper"])
def test_ant_configs_compose_with_the_papers_discount_and_horizon(name):
    cfg = compose_rl(config_name=name)
    validate_train_rl_config(cfg)
    assert cfg.env.task == "ant_fovg" and cfg.ppo.gamma == 0.999 and cfg.reward.transform.sigma == 0.5
    assert cfg.env.max_episode_steps == (1500 if name.endswith("_paper") else 500)
    assert (cfg.ppo.frames_per_batch, cfg.ppo.lr) == ((4096, 5e-5) if name.endswith("_paper") else (8000, 3e-4))
    latent = compose_rl("reward=upn_point", config_name=name)
    assert latent.reward.transform.form == "sigma2.5" and "sigma" not in latent.reward.transform
    assert latent.reward.transform.checkpoint == "outputs/upn_point_limbs-s0/checkpoints/best"
    pose = compose_rl("reward=upn_point_pose", config_name=name)
    validate_train_rl_config(pose)
    # the read-out is in point metres: spatial_ant's 0.5 per ant metre times the arena's scale
    assert pose.reward.transform.readout == "pose" and list(pose.reward.transform.sigmas) == [0.5 * ARENA_SCALE]


@pytest.mark.parametrize("name", ["ppo_ant_long", "ppo_ant_long_paper"])
def test_long_horizon_ant_configs_take_the_papers_second_table(name):
    cfg = compose_rl(config_name=name)
    validate_train_rl_config(cfg)
    assert cfg.env.task == "ant_long" and cfg.ppo.gamma == 0.999875 and cfg.reward.transform.form == "mixture"
    assert cfg.env.max_episode_steps == (8000 if name.endswith("_paper") else 2000)
    if name.endswith("_paper"):  # supplementary, "PPO hyperparameters used for long-horizon ant RL experiment"
        assert (cfg.ppo.frames_per_batch, cfg.ppo.lr, cfg.ppo.total_frames, cfg.ppo.epochs, cfg.ppo.gae_lambda,
                cfg.ppo.minibatch_size) == (65536, 5e-5, 10_000_000_000, 3, 0.95, 1024)
    else:
        assert cfg.ppo.frames_per_batch == 32000 and cfg.ppo.frames_per_batch % cfg.ppo.num_envs == 0


def _scalars(run: Path, name: str) -> list[tuple[int, float]]:
    (path,) = (run / "logs").rglob(f"train/{name}.csv")
    return [(int(s), float(v)) for s, v in (line.split(",") for line in path.read_text().splitlines() if line)]


def test_tiny_ppo_end_to_end_and_same_seed_same_metrics(tmp_path):
    torch.set_num_threads(1)
    runs = []
    for tag in ("a", "b"):
        cfg = compose_rl(*TINY_RL, f"out_dir={tmp_path / tag}")
        validate_train_rl_config(cfg)
        runs.append(train_rl(cfg))
    result = json.loads((tmp_path / "a" / "eval.json").read_text())
    assert result["iterations"] == 4 and result["env_steps"] == 160 and result["reward"] == "spatial"
    assert 0.0 <= result["success_rate"] <= 1.0 and 0.0 <= result["expert_success_rate"] <= 1.0
    for name in ("success_rate", "episode_reward", "loss_objective", "loss_critic", "policy_std"):
        rows = _scalars(tmp_path / "a", name)
        assert [s for s, _ in rows] == [0, 40, 80, 120]  # logger step = env steps before the iteration
        assert rows == _scalars(tmp_path / "b", name)
    assert (tmp_path / "a" / "checkpoints" / "latest" / "checksums.json").is_file()
    assert (tmp_path / "a" / "curves.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert _without_timing(runs[0]) == _without_timing(runs[1])


def _untrained_upn_checkpoint(path: Path, image_size: int = 48) -> Path:
    from reliability_support import compose_train
    from upn_trl.train import _model_config

    train_cfg = compose_train("env=reacher3_hard_vg", f"env.image_size={image_size}")
    planner = build_planner(train_cfg.model, train_cfg.planner, task="reacher3_hard_vg", image_size=image_size)
    return save_checkpoint(path, planner, _model_config(train_cfg))


def test_ppo_on_a_latent_reward_keeps_the_encoder_frozen(tmp_path):
    torch.set_num_threads(1)
    ckpt = _untrained_upn_checkpoint(tmp_path / "upn")
    cfg = compose_rl(*TINY_RL, "reward=upn", f"reward.transform.checkpoint={ckpt}", "reward.transform.form=mixture",
                     "ppo.total_frames=40", f"out_dir={tmp_path / 'run'}")
    result = train_rl(cfg)
    assert result["reward"] == "upn" and result["iterations"] == 1
    rewards = _scalars(tmp_path / "run", "episode_reward")
    assert 0.0 < rewards[0][1] <= 20.0  # 20 steps of a reward in (0, 1]

    bad = compose_rl(*TINY_RL, "reward=upn", f"reward.transform.checkpoint={ckpt}", "env.image_size=52",
                     f"out_dir={tmp_path / 'bad'}")
    with pytest.raises(ConfigError, match="env.image_size=52: the reward encoder .* was trained on 48 px images"):
        train_rl(bad)
    missing = compose_rl(*TINY_RL, "reward=upn", f"reward.transform.checkpoint={tmp_path / 'none'}",
                         f"out_dir={tmp_path / 'missing'}")
    with pytest.raises(HydraException, match="checkpoint not found"):  # the CLI's one-line input error
        train_rl(missing)


def test_start_reward_sets_the_one_sigma_at_which_the_median_start_reads_it(tmp_path):
    """reward.start_reward=r: the latent reward's sigma is set from the encoder's start distances
    on the run's first training tasks, recorded in eval.json; the config passed in is left alone;
    a mixture, a spatial reward or r = 1 are refused by name."""
    from upn_trl.envs import make_env
    from upn_trl.rewards.calibration import calibrate_reward, start_distances
    from upn_trl.rl.envs import build_reward

    torch.set_num_threads(1)
    ckpt = _untrained_upn_checkpoint(tmp_path / "upn")
    cfg = compose_rl(*TINY_RL, "reward=upn", f"reward.transform.checkpoint={ckpt}", "reward.start_reward=0.3",
                     "ppo.num_envs=4", "ppo.frames_per_batch=80", "ppo.total_frames=80", f"out_dir={tmp_path / 'run'}")
    calibrated, record = calibrate_reward(cfg, num_envs=4, seed=7)
    assert "sigmas" not in cfg.reward.transform and list(calibrated.reward.transform.sigmas) == [record["sigma"]]
    reward = build_reward(calibrated)
    distances = start_distances(reward, make_env("reacher3_hard_vg", seed=7, image_size=48, batch_size=(4,), split="train"))
    assert float(distances.median()) == pytest.approx(record["start_distance_median"], rel=1e-3)
    median_start = torch.exp(-reward.sigmas * distances.median())  # the reward is monotone in the distance
    assert float(median_start) == pytest.approx(0.3, rel=2e-3)  # sigma has three significant digits
    assert calibrate_reward(cfg, num_envs=4, seed=7)[1] == record  # the same tasks, the same sigma
    assert calibrate_reward(cfg, num_envs=4, seed=8)[1] != record

    result = train_rl(cfg)
    from upn_trl.train_rl import _iteration_seed

    assert result["reward_calibration"] == calibrate_reward(cfg, num_envs=4, seed=_iteration_seed(cfg.seed, 0))[1]

    mixture = compose_rl(*TINY_RL, "reward=upn", f"reward.transform.checkpoint={ckpt}", "reward.transform.form=mixture",
                         "reward.start_reward=0.3")
    with pytest.raises(ConfigError, match=r"reward.start_reward=0.3: sets one sigma, and the reward has 2"):
        calibrate_reward(mixture, num_envs=2, seed=0)
    with pytest.raises(ConfigError, match="only a latent-distance reward is scaled this way"):
        calibrate_reward(compose_rl(*TINY_RL, "reward.start_reward=0.3"), num_envs=2, seed=0)
    with pytest.raises(ConfigError, match=r"reward.start_reward=1.0: must be in \(0, 1\)"):
        calibrate_reward(compose_rl(*TINY_RL, "reward=upn", f"reward.transform.checkpoint={ckpt}",
                                    "reward.start_reward=1"), num_envs=2, seed=0)


def test_resume_accepts_the_reward_checkpoint_given_relative_then_absolute(tmp_path, monkeypatch, capsys):
    """The same encoder named as outputs/x and as $PWD/outputs/x is one run; another encoder is not."""
    torch.set_num_threads(1)
    monkeypatch.chdir(tmp_path)
    _untrained_upn_checkpoint(tmp_path / "upn")
    relative = compose_rl(*TINY_RL, "reward=upn", "reward.transform.checkpoint=upn", "ppo.total_frames=40",
                          "ppo.checkpoint_every=1", "out_dir=run")
    assert train_rl(relative)["iterations"] == 1
    absolute = compose_rl(*TINY_RL, "reward=upn", f"reward.transform.checkpoint={tmp_path / 'upn'}",
                          "ppo.total_frames=80", "ppo.checkpoint_every=1", "out_dir=run")
    assert train_rl(absolute)["iterations"] == 2
    assert f"resuming from {tmp_path / 'run' / 'checkpoints' / 'latest'} at iteration 1" in capsys.readouterr().out
    _untrained_upn_checkpoint(tmp_path / "other")
    other = compose_rl(*TINY_RL, "reward=upn", "reward.transform.checkpoint=other", "ppo.total_frames=120",
                       "out_dir=run")
    with pytest.raises(CheckpointMismatchError, match="cannot resume"):
        train_rl(other)


def test_policy_goal_key_conditions_the_policy_on_the_goal_coordinates(tmp_path):
    """policy_goal_key=goal_position: the latent reward stays, the policy reads the goal's x, y instead of f(o_g)."""
    torch.set_num_threads(1)
    ckpt = _untrained_upn_checkpoint(tmp_path / "upn")
    cfg = compose_rl(*TINY_RL, "reward=upn", f"reward.transform.checkpoint={ckpt}", "policy_goal_key=goal_position",
                     "ppo.total_frames=40", "ppo.checkpoint_every=1", f"out_dir={tmp_path / 'run'}")
    result = train_rl(cfg)
    assert result["policy_goal_key"] == "goal_position" and result["reward"] == "upn"
    from upn_trl.checkpoint import load_components

    saved = load_components(tmp_path / "run" / "checkpoints" / "latest", {"config": {}}, names=["config"])["config"]
    assert saved["policy_goal_key"] == "goal_position"  # a resume under the other key is refused
    from upn_trl.rl import make_rl_env, policy_input_dims

    env = make_rl_env(cfg, num_envs=2, split="train", seed=0)
    joints = int(env.observation_spec["joint_state"].shape[-1])  # the 3-link reacher's angles and velocities
    assert policy_input_dims(env, True, "goal_position") == {"joint_state": joints, "goal_position": 2}
    assert policy_input_dims(env, True)["goal_feature"] == 128 and list(policy_input_dims(env, False)) == ["joint_state"]
    with pytest.raises(ConfigError, match="policy_goal_key='goal_pixels'"):
        validate_train_rl_config(compose_rl(*TINY_RL, "policy_goal_key=goal_pixels"))


def test_tiny_ppo_on_the_ant_ends_episodes_when_it_falls_and_has_no_expert(tmp_path):
    """env=ant_point_arena through the same train_rl: the spatial reward (no pixels), 30-step episodes."""
    torch.set_num_threads(1)
    cfg = compose_rl(*TINY_RL, "env=ant_point_arena", "env.max_episode_steps=30", "ppo.frames_per_batch=60",
                     "ppo.total_frames=60", "ppo.minibatch_size=30", "eval.max_episode_steps=30",
                     f"out_dir={tmp_path / 'ant'}")
    validate_train_rl_config(cfg)
    result = train_rl(cfg)
    assert result["task"] == "ant_fovg" and result["expert_success_rate"] is None and result["env_steps"] == 60
    assert 0.0 <= result["success_rate"] <= 1.0 and result["final_distance"] > 0.0
    # no expert: a random policy on the same tasks instead, from the same start distances
    assert 0.0 <= result["random_success_rate"] <= 1.0 and result["random_final_distance"] > 0.0
    assert 1 <= result["episode_steps"] <= 30 and 1 <= result["random_episode_steps"] <= 30
    assert result["start_distance"] > 0.0


def test_evaluation_reads_each_env_at_the_end_of_its_first_episode():
    from tensordict import TensorDict

    from upn_trl.rl import first_episode_end

    done = torch.tensor([[0, 1, 0, 1], [0, 0, 0, 0]], dtype=torch.bool)[..., None]  # env 0 falls at step 1
    value = torch.arange(8.0).reshape(2, 4, 1)
    rollout = TensorDict({"goal_distance": value + 10, "next": {"done": done, "success": value > 4, "goal_distance": value,
                                   "episode_reward": value, "env_reward": torch.ones(2, 4, 1)}}, batch_size=[2, 4])
    end = first_episode_end(rollout)
    assert end["goal_distance"].tolist() == [1.0, 7.0] and end["success"].tolist() == [False, True]
    assert end["env_reward_sum"].tolist() == [2.0, 4.0] and end["steps"].tolist() == [2, 4]
    assert end["start_distance"].tolist() == [10.0, 14.0]


def test_bad_rl_config_values_are_named():
    with pytest.raises(ConfigError, match=r"ppo.frames_per_batch=41: must be a multiple of ppo.num_envs \(2\)"):
        validate_train_rl_config(compose_rl(*TINY_RL, "ppo.frames_per_batch=41"))
    with pytest.raises(ConfigError, match="env.task='reacher9': unknown task"):
        validate_train_rl_config(compose_rl(*TINY_RL, "env.task=reacher9"))
    with pytest.raises(ConfigError, match="ppo.gamma=1.5: must be <= 1"):
        validate_train_rl_config(compose_rl(*TINY_RL, "ppo.gamma=1.5"))
    with pytest.raises(ConfigError, match="reward.transform.distance='l1'"):
        validate_train_rl_config(compose_rl(*TINY_RL, "reward=upn", "reward.transform.distance=l1"))
    with pytest.raises(ConfigError, match="reward.transform.distance_power=0"):
        validate_train_rl_config(compose_rl(*TINY_RL, "reward=upn", "reward.transform.distance_power=0"))


def _without_timing(result: dict) -> dict:
    return {k: v for k, v in result.items() if k not in NONDETERMINISTIC_KEYS}


def test_two_collector_workers_collect_whole_batches_and_resume(tmp_path):
    """ppo.workers=2 (TorchRL's MultiSyncCollector, one env a process): the configured frames per
    batch, and a run stopped after two iterations and resumed ends as the uninterrupted one."""
    torch.set_num_threads(1)
    two = [*TINY_RL, "ppo.workers=2"]
    whole = train_rl(compose_rl(*two, f"out_dir={tmp_path / 'whole'}"))
    assert (whole["iterations"], whole["env_steps"]) == (4, 160)
    assert [s for s, _ in _scalars(tmp_path / "whole", "loss_objective")] == [0, 40, 80, 120]
    first = train_rl(compose_rl(*two, "ppo.total_frames=80", f"out_dir={tmp_path / 'split'}"))
    assert first["iterations"] == 2
    resumed = train_rl(compose_rl(*two, f"out_dir={tmp_path / 'split'}"))
    assert _without_timing(resumed) == _without_timing(whole)
    for name in ("success_rate", "episode_reward", "loss_objective", "loss_critic"):
        assert _scalars(tmp_path / "split", name) == _scalars(tmp_path / "whole", name)
    with pytest.raises(ConfigError, match=r"ppo.workers=3: must divide ppo.num_envs \(2\)"):
        validate_train_rl_config(compose_rl(*TINY_RL, "ppo.workers=3"))


def test_linear_schedule_and_observation_norm(tmp_path):
    """ppo.schedule=linear scales the learning rate and the clip range by 1 - iteration / iterations;
    agent.normalize_observations keeps one running mean / std for actor and critic, saved with them."""
    from torch import nn
    from torchrl.data import Bounded

    from upn_trl.checkpoint import load_components
    from upn_trl.modules.actor_critic import build_actor_critic
    from upn_trl.modules.observation_norm import RunningNorm

    torch.set_num_threads(1)
    cfg = compose_rl(*TINY_RL, "ppo.schedule=linear", "agent.normalize_observations=true", f"out_dir={tmp_path}")
    train_rl(cfg)
    assert [v for _, v in _scalars(tmp_path, "lr")] == pytest.approx([cfg.ppo.lr * f for f in (1, 0.75, 0.5, 0.25)])
    assert [v for _, v in _scalars(tmp_path, "clip_epsilon")] == pytest.approx([0.2 * f for f in (1, 0.75, 0.5, 0.25)])
    actor, critic = build_actor_critic(Bounded(-1, 1, (3,)), {"joint_state": 9, "goal_feature": 2},
                                       normalize_observations=True)
    load_components(tmp_path / "checkpoints" / "latest", {"agent": nn.ModuleDict({"actor": actor, "critic": critic})},
                    names=["agent"])
    norms = [m for m in (*actor.modules(), *critic.modules()) if isinstance(m, RunningNorm)]
    assert len(norms) == 2 and norms[0] is norms[1]  # one normaliser, shared
    assert float(norms[0].count) == 160  # every collected step, once
    assert float(norms[0].var.min()) > 0 and not torch.equal(norms[0].mean, torch.zeros_like(norms[0].mean))
    with pytest.raises(ConfigError, match="ppo.schedule='cosine'"):
        validate_train_rl_config(compose_rl(*TINY_RL, "ppo.schedule=cosine"))


def test_running_norm_matches_the_whole_batch_statistics():
    from upn_trl.modules.observation_norm import RunningNorm

    data = torch.randn(300, 4, dtype=torch.float64) * torch.tensor([1.0, 10.0, 0.1, 3.0]) + 7.0
    norm = RunningNorm(["x"], 4, clip=5.0)
    for chunk in data.split(77):
        norm.update(chunk)
    torch.testing.assert_close(norm.mean, data.mean(0))
    torch.testing.assert_close(norm.var, data.var(0, unbiased=False))
    out = norm(data.float())
    torch.testing.assert_close(out.mean(0), torch.zeros(4), atol=1e-5, rtol=0)
    assert float(norm(torch.full((1, 4), 1e6)).max()) == 5.0  # clipped


def test_ppo_learns_to_reach_on_the_obstacle_free_reacher(tmp_path):
    """The sanity task at a tiny budget (320k env steps, about half a minute): the mean action ends
    far nearer its goals than a random policy does on the same held-out tasks."""
    from upn_trl.envs import sample_layouts
    from upn_trl.rl import make_rl_env

    torch.set_num_threads(1)
    cfg = compose_rl("ppo.num_envs=32", "ppo.workers=1", "ppo.frames_per_batch=3200", "ppo.total_frames=320000",
                     "ppo.checkpoint_every=100", "eval.episodes=50", "eval.gif_episodes=0", "env.image_size=48",
                     f"out_dir={tmp_path}", config_name="ppo_reacher")
    validate_train_rl_config(cfg)
    assert (cfg.env.task, cfg.reward.name, cfg.ppo.schedule, cfg.agent.normalize_observations) == (
        "reacher3_free", "spatial", "linear", True)
    result = train_rl(cfg)
    layouts = sample_layouts(cfg.env.task, split="test", num=50, seed=cfg.seed)
    env = make_rl_env(cfg, num_envs=50, split="test", seed=cfg.seed, layouts=layouts)
    torch.manual_seed(0)
    random = env.rollout(cfg.eval.max_episode_steps, break_when_any_done=False)
    random_distance = float(random["next", "goal_distance"][:, -1].mean())
    assert result["final_distance"] < 0.6 * random_distance, (result["final_distance"], random_distance)


def test_push_configs_compose_and_a_tiny_shaped_run_sees_the_positions(tmp_path):
    """ppo_push: the pusher's fixed goal, the paper's discount, and the policy keys each reward names."""
    torch.set_num_threads(1)
    cfg = compose_rl(config_name="ppo_push")
    validate_train_rl_config(cfg)
    assert cfg.env.task == "push" and cfg.env.renderer == "mujoco" and not cfg.goal_conditioned
    assert cfg.ppo.gamma == 0.99 and cfg.env.max_episode_steps == 200
    for reward in ("upn_poke", "vae_poke"):
        latent = compose_rl(f"reward={reward}", config_name="ppo_push")
        validate_train_rl_config(latent)
        assert latent.reward.transform.form == "mixture"
        assert list(latent.reward.policy_observation_keys) == ["joint_state", "observation_feature"]
    cfg = compose_rl(*TINY_RL[1:], "env=push", "reward=shaped", "goal_conditioned=false", f"out_dir={tmp_path / 'push'}")
    validate_train_rl_config(cfg)
    result = train_rl(cfg)
    assert result["task"] == "push" and result["expert_success_rate"] is None and result["env_steps"] == 160
    assert result["start_distance"] > 0.17  # Pusher-v5's starts: farther than 0.17 m from the goal
    agent = json.loads((tmp_path / "push" / "eval.json").read_text())
    assert agent["random_episode_steps"] == 5


def test_policy_observation_keys_name_a_missing_observation():
    from upn_trl.rl import make_rl_env, policy_input_dims

    cfg = compose_rl(*TINY_RL[1:], "env=push", "reward=shaped", "goal_conditioned=false")
    env = make_rl_env(cfg, num_envs=1, split="train", seed=0)
    keys = ["joint_state", "fingertip_position", "object_position"]
    assert policy_input_dims(env, False, observation_keys=keys) == {"joint_state": 14, "fingertip_position": 3,
                                                                  "object_position": 3}
    with pytest.raises(ConfigError, match="reward.policy_observation_keys: the env has no observation object_pose"):
        policy_input_dims(env, False, observation_keys=["joint_state", "object_pose"])
    with pytest.raises(ConfigError, match=r"reward.policy_observation_keys=\[\]"):
        validate_train_rl_config(compose_rl("reward.policy_observation_keys=[]", config_name="ppo_push"))


def test_a_tiny_push_run_on_a_latent_reward_sees_the_image_through_the_encoder(tmp_path):
    """reward=upn_poke: the policy reads the arm's joints and f(o_t), written by the reward transform."""
    from upn_trl.rl import make_rl_env, policy_input_dims

    torch.set_num_threads(1)
    ckpt = _untrained_upn_checkpoint(tmp_path / "upn")  # any 48 px encoder: the reward reads images only
    cfg = compose_rl(*TINY_RL[1:], "env=push", "reward=upn_poke", f"reward.transform.checkpoint={ckpt}",
                     "goal_conditioned=false", "ppo.total_frames=40", f"out_dir={tmp_path / 'run'}")
    env = make_rl_env(cfg, num_envs=1, split="train", seed=0)
    assert policy_input_dims(env, False, observation_keys=cfg.reward.policy_observation_keys) == {
        "joint_state": 14, "observation_feature": 128}
    env.close()
    result = train_rl(cfg)
    assert result["reward"] == "upn_poke" and result["iterations"] == 1
    assert 0.0 < _scalars(tmp_path / "run", "episode_reward")[0][1] <= 20.0  # 20 steps of a reward in (0, 1]


def test_the_expert_beside_a_policy_has_the_policys_horizon():
    """The expert row of an RL evaluation runs as many steps as the policy does (the 5-link
    transfer's 250, not the task's default 100); a random policy's row sits beside it."""
    from torchrl.envs.utils import RandomPolicy

    from upn_trl.rl import evaluate_policy
    from upn_trl.rl.envs import make_rl_env

    cfg = compose_rl(*TINY_RL)
    env = make_rl_env(cfg, num_envs=8, split="test", seed=0)
    actor = RandomPolicy(env.full_action_spec)  # shaped for the 8 tasks evaluated below
    env.close()
    results = {}
    for steps in (3, 100):
        cfg.eval.max_episode_steps = steps
        result = evaluate_policy(cfg, actor, episodes=8, seed=0)
        results[steps] = result["expert_success_rate"]
        assert 0.0 <= result["random_success_rate"] <= 1.0 and result["random_final_distance"] > 0.0
        assert result["random_episode_steps"] == min(steps, cfg.env.max_episode_steps)
    assert results[3] == 0.0 < results[100]  # no expert reaches a goal 0.35-0.95 m away in 3 steps
