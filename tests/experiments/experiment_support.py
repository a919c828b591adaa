"""Helpers of the experiment tests (imported by their modules; fixtures are in conftest.py)."""
from __future__ import annotations

from pathlib import Path

import torch
from omegaconf import OmegaConf, open_dict

from upn_trl.experiments.grid import compose_config

#: Training values merged into every cell: 48 px, batch 8, 2 updates, plan horizon 5 with 2 steps.
TINY_TRAIN = {
    "env": {"image_size": 48},
    "data": {"num_val_demos": 8},
    "trainer": {"batch_size": 8, "total_updates": 2, "val_every": 2, "val_batches": 1, "log_every": 1},
    "planner": {"planning_horizon": 5, "optim_steps": 2},
    "eval": {"max_episode_steps": 4, "gif_episodes": 0},
}


def tiny_experiment(name: str, out_dir: Path, *overrides: str):
    """The composed ``experiments/<name>`` config with ``overrides`` and :data:`TINY_TRAIN` merged
    into its training values (tests cannot use Hydra's command-line ``+train...`` syntax)."""
    cfg = compose_config(f"experiments/{name}", [f"out_dir={out_dir}", *overrides])
    if "train" in cfg:
        with open_dict(cfg):
            cfg.train = OmegaConf.merge(cfg.train, TINY_TRAIN)
    return cfg


def tiny_rl_table(out_dir: Path, encoder_checkpoint: Path):
    """The ``rl_table`` config at the tiny PPO sizes of ``tests/reliability/rl_support.py``, every
    latent reward on ``encoder_checkpoint``, UPN imitation left missing."""
    import sys

    sys.path.insert(0, str(Path(__file__).parents[1] / "reliability"))
    from rl_support import TINY_RL

    cfg = compose_config("rl_table", [f"out_dir={out_dir}", "rl_rows=[ril,upn]", "expert_episodes=4",
                                      f"imitation.checkpoint={out_dir / 'no_upn'}"])
    cfg.rl_overrides = [o for o in TINY_RL if not o.startswith("reward=")]  # reward= is the row
    cfg.rl_overrides.append(f"++reward.transform.checkpoint={encoder_checkpoint}")  # ++: the expert cell composes the spatial row
    cfg.row_overrides = {"upn": ["reward.start_reward=0.22"]}  # not the config's encoder: the tiny one, its sigma scaled
    return cfg


def extra_section(results: str, figures_dir: Path):
    """A section from another results folder (as the RL experiments' would plug in): one claim
    whose verdict is computed from the file's ``success_rate``."""
    import json

    from upn_trl.experiments.verdicts import Claim, Section

    value = json.loads(Path(results).read_text())["success_rate"]
    verdict = "supported" if value > 0.5 else "not supported"
    return Section("Extra results", f"success {value:.2f}", [Claim("extra claim", verdict, f"success {value:.2f}")],
                   {"success_rate": value})


#: Tiny ant PPO (2 envs, 30-step episodes, one 60-step iteration, 2 test tasks) for transfer_rl.
TINY_ANT = ["env.image_size=48", "env.max_episode_steps=30", "ppo.num_envs=2", "ppo.workers=1", "ppo.frames_per_batch=60",
            "ppo.total_frames=60", "ppo.minibatch_size=30", "ppo.epochs=1", "ppo.checkpoint_every=1",
            "eval.episodes=2", "eval.max_episode_steps=30", "eval.gif_episodes=0"]


def tiny_transfer_rl(out_dir: Path, encoder_checkpoint: Path):
    """The ``experiments/transfer_ant`` grid at tiny PPO sizes: the spatial row and a latent row on
    ``encoder_checkpoint`` (a point UPN: the plumbing, not the result), 2 seeds; and a row whose
    encoder is missing."""
    cfg = compose_config("experiments/transfer_ant", [f"out_dir={out_dir}", "seeds=[0,1]", "claim_row=upn",
                                                      "compare_rows=[spatial_ant]"])
    cfg.rows = {"upn": ["reward=upn_point", f"reward.transform.checkpoint={encoder_checkpoint}"],
                "spatial_ant": ["reward=spatial_ant"],
                "gone": ["reward=upn_point", f"reward.transform.checkpoint={out_dir / 'no_encoder'}"]}
    cfg.encoders = {"gone": "python -m upn_trl.train --config-name upn_point_limbs"}
    cfg.overrides = TINY_ANT
    return cfg


def tiny_poke_checkpoint(root: Path, model: str = "upn") -> Path:
    """An untrained poke encoder's checkpoint, saved as training saves one (the probe's plumbing)."""
    from upn_trl.builders import build_policy
    from upn_trl.checkpoint import save_checkpoint
    from upn_trl.train import _model_config

    cfg = compose_config("upn_poke", [f"model={model}", "env.image_size=48", f"out_dir={root}"])
    torch.manual_seed(0)
    policy = build_policy(cfg.model, cfg.planner, task=cfg.env.task, image_size=cfg.env.image_size)
    return save_checkpoint(root / "checkpoints" / "best", policy, _model_config(cfg))
