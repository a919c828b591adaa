"""The humanoid's decaying "stay on your feet" bonus, and PPO applying it to its batches."""
import sys
from pathlib import Path

import pytest
import torch
from tensordict import TensorDict

from upn_trl.rewards import StayUprightCurriculum

sys.path.insert(0, str(Path(__file__).parents[1] / "reliability"))
from rl_support import TINY_RL, compose_rl  # noqa: E402


def _batch():
    return TensorDict({"next": {"reward": torch.full((4, 1), 0.5),
                                "terminated": torch.tensor([[False], [False], [True], [False]])}}, [4])


def test_the_bonus_pays_steps_up_and_decays_with_training():
    curriculum = StayUprightCurriculum(bonus=2.0, decay_frames=1000)
    rewards = []
    for frames in (0, 250, 1000, 5000):
        curriculum.set_frames(frames)
        rewards.append(curriculum(_batch())["next", "reward"].squeeze(-1).tolist())
    assert rewards[0] == [2.5, 2.5, 0.5, 2.5]          # the full bonus, none for the step that fell
    assert rewards[1] == [2.0, 2.0, 0.5, 2.0]          # three quarters of it
    assert rewards[2] == rewards[3] == [0.5] * 4       # gone: the latent reward alone
    with pytest.raises(ValueError, match="decay_frames=0"):
        StayUprightCurriculum(decay_frames=0)
    with pytest.raises(ValueError, match="bonus=-1"):
        StayUprightCurriculum(bonus=-1)


def test_ppo_adds_it_to_each_batch_by_how_far_training_has_come(tmp_path):
    from upn_trl.train_rl import train_rl

    cfg = compose_rl(*TINY_RL, "env=humanoid_point_arena", "env.image_size=48", "ppo.total_frames=120",
                     "reward.curriculum={_target_:upn_trl.rewards.StayUprightCurriculum,bonus:1.0,decay_frames:80}",
                     f"out_dir={tmp_path / 'run'}")
    result = train_rl(cfg)
    assert result["task"] == "humanoid_fovg" and result["iterations"] == 3
    weights = sorted(tmp_path.glob("run/**/curriculum_weight.csv"))
    assert weights, "the curriculum's weight is logged"
    values = [float(line.split(",")[1]) for line in weights[0].read_text().split()]
    assert values == [1.0, 0.5, 0.0]   # after 0, 40 and 80 of the 80 decay steps
