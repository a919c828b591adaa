"""The run's logger (upn_trl.loggers): the resolved config as hyperparameters, the evaluation's
rollout GIF as a video (CSV: on disk; TensorBoard: read back from the event files), and a resumed
TensorBoard run that does not show the steps between the last checkpoint and a kill twice."""
from __future__ import annotations

import sys
from pathlib import Path

import pytest
import torch
from tensorboard.backend.event_processing.event_accumulator import IMAGES, SCALARS, EventAccumulator

sys.path.insert(0, str(Path(__file__).parent / "reliability"))
from reliability_support import compose_train  # noqa: E402
from rl_support import TINY_RL, compose_rl  # noqa: E402
import upn_trl.train as train_module  # noqa: E402
from upn_trl.data.sampler import DemoSampler  # noqa: E402
from upn_trl.train import train, train_and_evaluate  # noqa: E402
from upn_trl.train_rl import train_rl  # noqa: E402



@pytest.fixture
def tiny(tiny_train_overrides):
    """6 updates, validated (and checkpointed) after updates 3 and 6; a GIF of 2 rollouts."""
    return [*tiny_train_overrides, "trainer.total_updates=6", "trainer.val_every=3", "eval.gif_episodes=2"]


def _hparams_text(log_dir: Path) -> str:
    (path,) = log_dir.rglob("texts/hparams0.txt")
    return path.read_text()


def test_csv_logger_gets_the_config_and_the_rollout_video(tiny, tiny_data, tmp_path):
    run = tmp_path / "run"
    results = train_and_evaluate(compose_train(*tiny, f"out_dir={run}", f"data.dir={tiny_data}"), baselines=False)
    assert Path(results["gif"]).is_file()  # the GIF stays on disk
    (video_path,) = (run / "logs").rglob("videos/eval/rollouts_6.pt")  # logged at the last update
    video = torch.load(video_path)
    steps, size = 4, 48  # eval.max_episode_steps, env.image_size: 2 rollouts stacked, observation | goal
    assert video.dtype == torch.uint8 and video.shape == (1, steps, 3, 2 * size, 2 * size)
    text = _hparams_text(run / "logs")
    assert "trainer.total_updates: 6\n" in text and f"out_dir: {run}\n" in text
    assert "planner.step_sizes: [0.5, 0.25]" in text


def test_train_rl_logs_its_config_and_rollout_video(tmp_path):
    torch.set_num_threads(1)
    results = train_rl(compose_rl(*TINY_RL, "ppo.total_frames=40", "eval.gif_episodes=1", f"out_dir={tmp_path / 'rl'}"))
    assert results["gif"] == str(tmp_path / "rl" / "eval_rollouts.gif") and Path(results["gif"]).is_file()
    text = _hparams_text(tmp_path / "rl" / "logs")
    assert "reward.name: spatial\n" in text and "ppo.total_frames: 40\n" in text
    (video_path,) = (tmp_path / "rl" / "logs").rglob("videos/eval/rollouts_40.pt")  # step: env steps collected
    assert torch.load(video_path).shape == (1, 5, 3, 48, 2 * 48)  # eval.max_episode_steps; observation | goal


def _events(log_dir: Path) -> EventAccumulator:
    (run_dir,) = {p.parent for p in log_dir.rglob("events.out.tfevents.*") if p.parent.parent == log_dir}
    events = EventAccumulator(str(run_dir), size_guidance={SCALARS: 0, IMAGES: 0})
    events.Reload()
    return events


def test_resumed_tensorboard_run_logs_each_step_once(tiny, tiny_data, tmp_path, monkeypatch):
    """A run killed after logging update 4 (checkpoint at 3) and resumed: TensorBoard shows each
    of updates 0-5 once, and the rollout GIF at the end."""
    cfg = compose_train(*tiny, "logger=tensorboard", f"out_dir={tmp_path / 'run'}", f"data.dir={tiny_data}")
    opened = []
    real_open, real_sample = train_module.open_run_logger, DemoSampler.sample

    def open_and_keep(*args):
        opened.append(real_open(*args))
        return opened[-1]

    def killed_at_5(sampler, update):
        if update == 5 and sampler.curriculum_updates:  # the training sampler, not validation's
            opened[-1].flush()  # what the killed run had written reaches the disk
            raise KeyboardInterrupt("killed")
        return real_sample(sampler, update)

    monkeypatch.setattr(train_module, "open_run_logger", open_and_keep)
    monkeypatch.setattr(DemoSampler, "sample", killed_at_5)
    with pytest.raises(KeyboardInterrupt):
        train(cfg)
    monkeypatch.setattr(DemoSampler, "sample", real_sample)
    assert [e.step for e in _events(tmp_path / "run" / "logs").Scalars("train/loss_imitation")] == [0, 1, 2, 3, 4]

    train_and_evaluate(cfg, baselines=False)
    events = _events(tmp_path / "run" / "logs")
    assert [e.step for e in events.Scalars("train/loss_imitation")] == [0, 1, 2, 3, 4, 5]
    assert [e.step for e in events.Scalars("val/loss_imitation")] == [2, 5]
    (gif,) = events.Images("eval/rollouts")
    assert gif.step == 6 and gif.encoded_image_string.startswith(b"GIF89a")
