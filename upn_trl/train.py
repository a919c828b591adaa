"""Train a UPN by imitation through its planner: ``python -m upn_trl.train [--config-name upn_point]``.

With no overrides this is the README's main job: collect the default demonstrations if they are
missing, train, validate on held-out demonstrations every ``trainer.val_every`` updates keeping the
best checkpoint, then evaluate the best checkpoint by MPC on held-out test tasks beside the expert,
the greedy straight-to-goal controller and a random policy. The last printed line is one JSON
object.

Why a plain loop rather than ``torchrl.trainers.Trainer``: that trainer is organised around a data
collector producing frames from an env; offline imitation from a fixed demonstration set has no
collector, and the loop below (sample, loss, step, validate, checkpoint) is short enough to read
whole. The pieces it uses are TorchRL's: the ``LossModule``, ``torchrl.checkpoint`` for atomic
checkpoints with RNG states, and ``torchrl.record.loggers`` chosen by ``logger=csv|wandb|tensorboard``.
"""

from __future__ import annotations

import json
import math
import time
from pathlib import Path
from typing import Any

import hydra
import torch
from hydra.utils import instantiate
from omegaconf import DictConfig, OmegaConf
from tqdm.auto import tqdm

from upn_trl.builders import build_planner
from upn_trl.checkpoint import load_planner, load_progress, save_checkpoint
from upn_trl.config_path import config_dir
from upn_trl.data import DemoSampler, ensure_dataset
from upn_trl.envs import get_task
from upn_trl.evaluate import evaluate, write_json


def _model_config(cfg: DictConfig) -> dict[str, Any]:
    """What a checkpoint needs to rebuild the planner (and to refuse another task's)."""
    return {
        "task": cfg.env.task,
        "image_size": int(cfg.env.image_size),
        "max_episode_steps": int(cfg.env.max_episode_steps),
        "model": OmegaConf.to_container(cfg.model, resolve=True),
        "planner": OmegaConf.to_container(cfg.planner, resolve=True),
    }


def _validation_batches(dataset, cfg: DictConfig) -> list:
    """A fixed set of held-out batches (uniform horizons), the same at every validation."""
    sampler = DemoSampler(
        dataset.split("val"),
        batch_size=cfg.trainer.batch_size,
        max_horizon=cfg.planner.planning_horizon,
        image_size=cfg.env.image_size,
        curriculum_updates=0,
        poisson_rate=cfg.trainer.poisson_rate,
        seed=cfg.seed + 1,
        final_goal_fraction=cfg.trainer.final_goal_fraction,
    )
    return [sampler.sample(i) for i in range(cfg.trainer.val_batches)]


def validate(loss_module, batches) -> float:
    """Mean imitation loss over the validation batches (the planner still needs gradients inside)."""
    losses = [float(loss_module(batch)["loss_imitation"].detach()) for batch in batches]
    return sum(losses) / len(losses)


def train(cfg: DictConfig) -> dict[str, Any]:
    """Runs the training loop of ``cfg`` and returns a summary (paths and the best validation loss)."""
    start = time.time()
    spec = get_task(cfg.env.task)
    out_dir = Path(cfg.out_dir)
    ckpt_dir = out_dir / "checkpoints"
    torch.manual_seed(cfg.seed)

    dataset = ensure_dataset(cfg.env.task, cfg.data.num_demos, cfg.data.num_val_demos, cfg.data.seed, cfg.data.dir)
    planner = build_planner(cfg.model, cfg.planner, task=spec.name, image_size=cfg.env.image_size)
    loss_module = instantiate(cfg.loss, planner=planner)
    optimizer = torch.optim.Adam(loss_module.parameters(), lr=cfg.trainer.lr)
    sampler = DemoSampler(
        dataset.split("train"),
        batch_size=cfg.trainer.batch_size,
        max_horizon=cfg.planner.planning_horizon,
        image_size=cfg.env.image_size,
        curriculum_updates=cfg.trainer.curriculum_updates,
        poisson_rate=cfg.trainer.poisson_rate,
        seed=cfg.seed,
        final_goal_fraction=cfg.trainer.final_goal_fraction,
    )
    val_batches = _validation_batches(dataset, cfg)
    logger = instantiate(cfg.logger)
    model_config = _model_config(cfg)

    progress = {"update": 0, "best_val_loss": math.inf, "best_update": -1}
    if (ckpt_dir / "latest" / "manifest.json").is_file():
        progress = load_progress(ckpt_dir / "latest", planner, optimizer)
        print(f"resuming from {ckpt_dir / 'latest'} at update {progress['update']}")

    total = cfg.trainer.total_updates
    bar = tqdm(range(progress["update"], total), initial=progress["update"], total=total, desc="train", dynamic_ncols=True, mininterval=2.0)
    for update in bar:
        batch = sampler.sample(update)
        out = loss_module(batch)
        optimizer.zero_grad(set_to_none=True)
        out["loss_imitation"].backward()
        grad_norm = torch.nn.utils.clip_grad_norm_(
            loss_module.parameters(), cfg.trainer.max_grad_norm if cfg.trainer.max_grad_norm else math.inf
        )
        optimizer.step()

        if update % cfg.trainer.log_every == 0:
            scalars = {f"train/{key}": float(value.detach()) for key, value in out.items()}
            scalars["train/grad_norm"] = float(grad_norm)
            scalars["train/mean_horizon"] = float(batch["horizon"].float().mean())
            for key, value in scalars.items():
                logger.log_scalar(key, value, step=update)
            bar.set_postfix(loss=f"{scalars['train/loss_imitation']:.3f}",
                            plan=f"{scalars['train/plan_loss_first']:.1f}->{scalars['train/plan_loss_last']:.1f}")

        if (update + 1) % cfg.trainer.val_every == 0 or update + 1 == total:
            val_loss = validate(loss_module, val_batches)
            logger.log_scalar("val/loss_imitation", val_loss, step=update)
            progress["update"] = update + 1
            if val_loss < progress["best_val_loss"]:
                progress.update(best_val_loss=val_loss, best_update=update + 1)
                save_checkpoint(ckpt_dir / "best", planner, model_config, progress=dict(progress))
            save_checkpoint(ckpt_dir / "latest", planner, model_config, optimizer=optimizer, progress=dict(progress))
            bar.write(f"update {update + 1}: val loss {val_loss:.4f} (best {progress['best_val_loss']:.4f} at {progress['best_update']})")

    return {
        "best_checkpoint": str(ckpt_dir / "best"),
        "best_val_loss": progress["best_val_loss"],
        "best_update": progress["best_update"],
        "updates": total,
        "train_wall_s": round(time.time() - start, 1),
    }


@hydra.main(config_path=config_dir(), config_name="upn_point", version_base="1.3")
def main(cfg: DictConfig) -> None:
    start = time.time()
    summary = train(cfg)
    planner, config = load_planner(summary["best_checkpoint"], optim_steps=int(cfg.eval.plan_steps))
    results = evaluate(
        planner,
        config["task"],
        episodes=cfg.eval.episodes,
        seed=cfg.seed,
        image_size=config["image_size"],
        max_episode_steps=cfg.eval.max_episode_steps,
        renderer=cfg.env.renderer,
        gif_path=Path(cfg.out_dir) / "eval_rollouts.gif",
        gif_episodes=cfg.eval.gif_episodes,
    )
    results["plan_steps"] = planner.optim_steps
    results["train"] = summary
    results["wall_s"] = round(time.time() - start, 1)
    write_json(results, Path(cfg.out_dir) / "eval.json")
    print(json.dumps(results))


if __name__ == "__main__":
    main()
