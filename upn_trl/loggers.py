"""The ``torchrl.record.loggers`` logger of a run (``logger=csv|tensorboard|wandb``): continued in
place when the run resumes, given the resolved config as hyperparameters, and given the
evaluation's rollout GIF as a video. ``upn_trl.train`` and ``upn_trl.train_rl`` open theirs with
:func:`open_run_logger`.

Resuming. A run resumed from its checkpoint at step ``s`` logs steps ``>= s`` again (a killed run
may have logged some of them after that checkpoint), so each logger forgets them first:

* CSV: the same files, appended to; rows with step ``>= s`` (and a line a kill cut short) are
  dropped first.
* TensorBoard: a new events file in the same folder, which starts with the event
  ``SummaryWriter(purge_step=s)`` writes (a ``SessionLog`` START at step ``s``): TensorBoard then
  discards the earlier files' events at steps ``>= s``. torchrl's ``TensorboardLogger`` creates
  its writer without ``purge_step``, so the event is written into that writer here.
* wandb: runs here are offline, and offline runs cannot be resumed (docs/DESIGN.md), so a resumed
  run logs to a new offline run named ``<exp_name>-resumed-u<s>``: the name links it to the first
  run, and its steps continue from ``s``.

Videos. torchrl's ``log_video`` hands TensorBoard and wandb raw frames, which they encode with
moviepy (TensorBoard through ``moviepy.editor``, which moviepy 2 no longer has); moviepy is not a
dependency. The evaluation has already encoded the rollouts as a GIF, so :func:`log_rollout_gif`
gives those two loggers the GIF itself (TensorBoard: the animated image summary ``add_video``
would write; wandb: ``wandb.Video`` of the file) and every other logger, CSV included, the GIF's
frames through ``log_video``.
"""
from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import imageio.v2 as imageio
import numpy as np
import torch
from hydra.utils import instantiate
from omegaconf import DictConfig, OmegaConf
from tensorboard.compat.proto.event_pb2 import Event, SessionLog
from tensorboard.compat.proto.summary_pb2 import Summary
from torchrl.record.loggers import CSVLogger, Logger, TensorboardLogger, WandbLogger

from upn_trl.io import write_text


def open_run_logger(cfg: DictConfig, resumed_at: int) -> Logger:
    """The logger ``cfg.logger`` builds, continuing a run resumed at step ``resumed_at`` (0: a new
    run) as the module docstring says, with ``cfg`` logged as hyperparameters (:func:`hparams`).

    The CSV logger writes them to ``texts/hparams0.txt``, rewritten at every start (each start's
    full config is also in the run's ``.hydra/<time>/`` folder)."""
    target = str(cfg.logger.get("_target_", ""))
    if resumed_at and target.endswith("WandbLogger"):
        logger = instantiate(cfg.logger, exp_name=f"{cfg.logger.exp_name}-resumed-u{resumed_at}")
    else:
        logger = instantiate(cfg.logger)
    if isinstance(logger, CSVLogger):  # also at 0: a run killed before its first checkpoint
        truncate_csv_logs(Path(logger.experiment.log_dir) / "scalars", resumed_at)
    elif isinstance(logger, TensorboardLogger) and resumed_at:
        writer = logger.experiment.file_writer
        writer.add_event(Event(step=resumed_at, session_log=SessionLog(status=SessionLog.START)))
    logger.log_hparams(hparams(cfg))
    return logger


def _csv_row(line: str) -> tuple[int, float] | None:
    """``(step, value)`` of one line of torchrl's CSV logger, or None for a line a kill cut short."""
    step, _, value = line.partition(",")
    try:
        return int(step), float(value)
    except ValueError:
        return None


def read_csv_scalar(path: Path) -> list[tuple[int, float]]:
    """The ``(step, value)`` rows of one CSV logger file (a line a kill cut short is skipped)."""
    return [row for row in map(_csv_row, path.read_text().splitlines()) if row is not None]


def truncate_csv_logs(scalars_dir: Path, first_step: int) -> None:
    """Drops rows with step ``>= first_step`` (and a line a kill cut short) from every CSV file."""
    for path in scalars_dir.rglob("*.csv"):
        kept = [line + "\n" for line in path.read_text().splitlines()
                if (row := _csv_row(line)) is not None and row[0] < first_step]
        write_text("".join(kept), path)


def hparams(cfg: DictConfig) -> dict[str, Any]:
    """The resolved config as one flat mapping, keyed as overrides are (``trainer.lr``), with
    numbers, strings, booleans and None as they are and lists as JSON strings: the types every
    logger's ``log_hparams`` accepts (TensorBoard's refuses nested mappings and lists).

    Examples:
        >>> from omegaconf import OmegaConf
        >>> hparams(OmegaConf.create({"seed": 0, "trainer": {"lr": 3e-4}, "planner": {"step_sizes": [0.5, 0.25]}}))
        {'seed': 0, 'trainer.lr': 0.0003, 'planner.step_sizes': '[0.5, 0.25]'}
    """
    flat: dict[str, Any] = {}

    def visit(key: str, value: Any) -> None:
        if isinstance(value, dict):
            for child, item in value.items():
                visit(f"{key}.{child}" if key else str(child), item)
        else:
            flat[key] = json.dumps(value) if isinstance(value, list) else value

    visit("", OmegaConf.to_container(cfg, resolve=True))
    return flat


def log_rollout_gif(logger: Logger, gif_path: str | Path, *, step: int, name: str = "eval/rollouts") -> None:
    """Logs the rollout GIF at ``gif_path`` (``upn_trl.evaluate.save_rollout_gif``) as a video at
    ``step``, the way each logger can show it (module docstring)."""
    gif_path = Path(gif_path)
    if isinstance(logger, TensorboardLogger):
        height, width = imageio.mimread(gif_path)[0].shape[:2]
        image = Summary.Image(height=height, width=width, colorspace=3, encoded_image_string=gif_path.read_bytes())
        logger.experiment.file_writer.add_summary(Summary(value=[Summary.Value(tag=name, image=image)]), step)
    elif isinstance(logger, WandbLogger):
        import wandb

        logger.log_metrics({name: wandb.Video(str(gif_path), format="gif")}, step=step)
    else:
        frames = np.stack([frame[..., :3] for frame in imageio.mimread(gif_path)])  # [T, H, W, 3]
        logger.log_video(name, torch.from_numpy(frames).permute(0, 3, 1, 2).unsqueeze(0), step=step)
