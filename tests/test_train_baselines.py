"""model=ril|ail|vae through the same trainer, checkpoints, evaluation and encoder loader as UPN."""

import json
from pathlib import Path

import pytest
import torch
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

from upn_trl.builders import build_policy, trained_module
from upn_trl.checkpoint import CheckpointMismatchError, load_encoder, load_metadata, load_planner, load_policy
from upn_trl.config_path import config_dir
from upn_trl.evaluate import policy_from_checkpoint
from upn_trl.modules import (
    UPN,
    VAE,
    AutoregressiveImitationPolicy,
    FrozenImageEncoder,
    GDPPlannerModule,
    ReactiveImitationPolicy,
)
from upn_trl.train import train, train_and_evaluate

MODELS = {"upn": GDPPlannerModule, "ril": ReactiveImitationPolicy, "ail": AutoregressiveImitationPolicy, "vae": VAE}


def _compose(*overrides, name="upn_point"):
    with initialize_config_dir(config_dir=config_dir(), version_base="1.3"):
        return compose(name, overrides=list(overrides))


@pytest.fixture(scope="module")
def runs(tiny_data, tiny_train_overrides, tmp_path_factory):
    """One tiny training run (2 updates) and evaluation per model, in this process."""
    root = tmp_path_factory.mktemp("baselines")
    out = {}
    for model in MODELS:
        cfg = _compose(*tiny_train_overrides, f"model={model}", f"out_dir={root / model}", f"data.dir={tiny_data}")
        out[model] = (cfg, train_and_evaluate(cfg))
    return out


def test_one_config_line_selects_model_loss_and_sampling():
    for model, loss, curriculum in [("upn", "ImitationLoss", 1000), ("ril", "ReactiveImitationLoss", 0),
                                    ("ail", "AutoregressiveImitationLoss", 1000), ("vae", "VAELoss", 1000)]:
        cfg = _compose(f"model={model}")
        assert cfg.loss._target_.endswith(loss)
        assert cfg.trainer.curriculum_updates == curriculum  # RIL: uniform horizons, as in the paper
        assert _compose(f"model={model}", "trainer.curriculum_updates=7").trainer.curriculum_updates == 7
    assert _compose("model=ail", "planner.planning_horizon=9").model.planning_horizon == 9  # UPN's plan length


@pytest.mark.parametrize("model", list(MODELS))
def test_each_model_trains_and_is_evaluated_like_upn(runs, model):
    cfg, results = runs[model]
    assert results["train"]["updates"] == 2 and results["train"]["best_update"] == 2
    on_disk = json.loads((Path(cfg.out_dir) / "eval.json").read_text())
    assert on_disk["train"]["best_val_loss"] == results["train"]["best_val_loss"]
    if model == "vae":
        assert results["evaluation"].startswith("skipped") and "vae" not in results
    else:
        assert 0.0 <= results[model]["success_rate"] <= 1.0 and results["episodes"] == 2
        assert results["expert"]["success_rate"] == 1.0  # the reference controllers ran on the same tasks
    logs = Path(cfg.out_dir, "logs")
    validation = {p.stem for p in logs.rglob("val/*.csv")}
    training = {p.stem for p in logs.rglob("train/*.csv")}
    if model == "vae":  # two loss terms: each logged, their sum validated
        assert validation == {"loss"} and {"loss_reconstruction", "loss_kl"} <= training
    else:
        assert validation == {"loss_imitation"} and "loss_imitation" in training


@pytest.mark.parametrize("model", list(MODELS))
def test_checkpoint_round_trip(runs, model):
    cfg, results = runs[model]
    path = results["train"]["best_checkpoint"]
    policy, config = load_policy(path)
    assert isinstance(policy, MODELS[model]) and not policy.training
    fresh = build_policy(cfg.model, cfg.planner, task="point_fovg", image_size=48)
    weights = trained_module(policy).state_dict()
    assert weights.keys() == trained_module(fresh).state_dict().keys()
    assert any(not torch.equal(a, b) for a, b in zip(weights.values(), trained_module(fresh).state_dict().values()))
    again, _ = load_policy(path)
    for a, b in zip(weights.values(), trained_module(again).state_dict().values()):
        assert torch.equal(a, b)
    assert (config["planner"] is None) == (model != "upn")  # planner settings are not a baseline's


@pytest.mark.parametrize("model", list(MODELS))
def test_load_encoder_gives_a_frozen_feature_map(runs, model):
    _, results = runs[model]
    encoder = load_encoder(results["train"]["best_checkpoint"])
    assert isinstance(encoder, FrozenImageEncoder) and encoder.image_size == 48 and encoder.feature_dim == 128
    assert not encoder.training and not any(p.requires_grad for p in encoder.parameters())
    pixels = torch.randint(0, 256, (2, 5, 3, 48, 48), dtype=torch.uint8)
    features = encoder(pixels)
    assert features.shape == (2, 5, 128) and features.dtype == torch.float32
    policy, _ = load_policy(results["train"]["best_checkpoint"])
    model_module = trained_module(policy)
    expected = {"upn": lambda x: model_module.encoder(x), "vae": lambda x: model_module.posterior(x)[0]}.get(
        model, lambda x: model_module.features.encoder(x))
    torch.testing.assert_close(features, expected(pixels))  # UPN: f_phi, the latent compared with the goal's


def test_pose_readout_encoder_and_reward(runs, tiny_data, tiny_train_overrides, tmp_path):
    """readout="pose": f then the model's linear pose head (reward=upn_pose); a model without one is refused."""
    from torchrl.envs import TransformedEnv
    from torchrl.envs.utils import check_env_specs

    from upn_trl.envs import make_env
    from upn_trl.rewards import latent_reward_from_checkpoint

    with pytest.raises(CheckpointMismatchError, match="without a pose read-out"):
        load_encoder(runs["upn"][1]["train"]["best_checkpoint"], readout="pose")
    with pytest.raises(ValueError, match="unknown readout 'joints'"):
        load_encoder(runs["upn"][1]["train"]["best_checkpoint"], readout="joints")
    cfg = _compose(*tiny_train_overrides, "model=upn_pose_aux", f"out_dir={tmp_path / 'pose'}", f"data.dir={tiny_data}")
    path = train(cfg)["best_checkpoint"]
    encoder = load_encoder(path, readout="pose")
    assert encoder.feature_dim == 2  # the point robot's pose: x, y
    pixels = torch.randint(0, 256, (3, 3, 48, 48), dtype=torch.uint8)
    module = trained_module(load_policy(path)[0])
    torch.testing.assert_close(encoder(pixels), module.pose_decoder(module.encoder(pixels)))
    env = TransformedEnv(make_env("point_fovg", image_size=48, batch_size=(2,)),
                         latent_reward_from_checkpoint(path, readout="pose", form="sigma1"))
    check_env_specs(env)
    rollout = env.rollout(3)
    assert rollout["goal_feature"].shape == (2, 3, 2)
    expected = torch.exp(-(torch.nn.functional.huber_loss(
        encoder(rollout["next", "pixels"]), rollout["goal_feature"], delta=0.85, reduction="none").sum(-1, keepdim=True)))
    torch.testing.assert_close(rollout["next", "reward"], expected)
    # policy_goal="pose": the latent reward (reward=upn), the policy shown the goal's pose read-out
    latent = load_encoder(path)
    env = TransformedEnv(make_env("point_fovg", image_size=48, batch_size=(2,)),
                         latent_reward_from_checkpoint(path, policy_goal="pose", form="sigma1"))
    check_env_specs(env)
    rollout = env.rollout(3)
    torch.testing.assert_close(rollout["goal_feature"], encoder(rollout["goal_pixels"]))
    expected = torch.exp(-(torch.nn.functional.huber_loss(
        latent(rollout["next", "pixels"]), latent(rollout["goal_pixels"]), delta=0.85, reduction="none").sum(-1, keepdim=True)))
    torch.testing.assert_close(rollout["next", "reward"], expected)
    with pytest.raises(ValueError, match="policy_goal='joints': one of reward, pose"):
        latent_reward_from_checkpoint(path, policy_goal="joints")


def test_baselines_have_no_planner_to_override(runs):
    path = runs["ril"][1]["train"]["best_checkpoint"]
    with pytest.raises(CheckpointMismatchError, match="holds a ril model, which has no planner: optim_steps does not apply"):
        load_policy(path, optim_steps=40)
    with pytest.raises(CheckpointMismatchError, match="has no planner"):
        load_planner(path)
    cem = OmegaConf.load(Path(config_dir()) / "planner" / "cem.yaml")
    evaluate_cfg = OmegaConf.create({"checkpoint": path, "impl": None, "plan_steps": None, "planner": cem})
    with pytest.raises(CheckpointMismatchError, match="planner=cem plans on a UPN's latent model; checkpoint .* holds a ril"):
        policy_from_checkpoint(evaluate_cfg)
    own = OmegaConf.create({"checkpoint": path, "impl": None, "plan_steps": None})  # planner unset: the checkpoint's
    vae_cfg = OmegaConf.merge(own, {"checkpoint": runs["vae"][1]["train"]["best_checkpoint"]})
    with pytest.raises(CheckpointMismatchError, match="holds a vae model, which has no policy to evaluate"):
        policy_from_checkpoint(vae_cfg)
    policy, _, planner, steps = policy_from_checkpoint(own)
    assert isinstance(policy, ReactiveImitationPolicy) and planner is None and steps is None


def test_a_baseline_resumes_and_ignores_planner_settings(runs, tiny_data, tiny_train_overrides, capsys):
    cfg, _ = runs["ail"]
    more = _compose(*tiny_train_overrides, "model=ail", f"out_dir={cfg.out_dir}", f"data.dir={tiny_data}",
                    "trainer.total_updates=4", "planner.optim_steps=3")
    summary = train(more)
    assert "at update 2" in capsys.readouterr().out and summary["updates"] == 4
    assert load_metadata(summary["best_checkpoint"].replace("best", "latest"))[1]["update"] == 4
    other = _compose(*tiny_train_overrides, "model=ril", f"out_dir={cfg.out_dir}", f"data.dir={tiny_data}",
                     "trainer.total_updates=6")
    with pytest.raises(CheckpointMismatchError, match="cannot resume .*model"):
        train(other)


def test_upn_checkpoints_keep_their_format(runs):
    """The UPN path is unchanged: its checkpoint stores the UPN networks and the planner config."""
    _, results = runs["upn"]
    planner, config = load_planner(results["train"]["best_checkpoint"], optim_steps=5)
    assert isinstance(planner.model, UPN) and planner.optim_steps == 5 and config["planner"]["optim_steps"] == 2
    assert results["plan_steps"] == 2
