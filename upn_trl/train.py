"""Train a UPN by imitation through its planner: ``python -m upn_trl.train [--config-name upn_point]``.

The paper's comparisons train with the same loop, data and validation, selected by one config line:
``model=ril`` (reactive imitation, uniform horizons), ``model=ail`` (autoregressive imitation,
the same curriculum as UPN), ``model=vae`` (a VAE on the demonstration images; it has no policy,
so the MPC evaluation is skipped). The loss minimised is the sum of the loss module's ``loss_*``
entries.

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

Reliability:

* Resume. ``checkpoints/latest`` (written every ``trainer.val_every`` updates and at least every
  ``trainer.checkpoint_every_s`` seconds, published atomically
  and checksummed by :mod:`upn_trl.checkpoint`) holds the weights, the optimiser, the global RNG
  states and the progress (updates done, best validation loss, skipped updates). The sampler is a
  pure function of ``(seed, update index)``, so the update index is the whole curriculum position
  and the logger step. A run killed at any moment and started again with the same ``out_dir``
  continues from there and ends, on CPU, with the same weights and metrics as an uninterrupted run
  (``tests/reliability``). A resumed run must build the same model (task, image size, ``model``,
  ``planner``) as the checkpoint; ``trainer`` values may change (e.g. more ``total_updates``).
* Guarded updates. An update whose loss, planning-loss diagnostics or total gradient norm is not
  finite (a non-finite latent shows in all of them) takes no optimiser step and is counted in
  ``train/skipped_updates``; ``trainer.max_skipped_updates`` of them in a row stop the run with
  :class:`TrainingDivergedError` (``upn_trl.cli``: one line, exit status 3), the checkpoints as
  they were after the last validation. A step that makes a parameter or the optimiser state
  non-finite (from a finite loss and gradient: an overflowing step) stops the run at once, before
  the weight average or a checkpoint takes it in; no checkpoint with a non-finite tensor is ever
  published (:func:`upn_trl.checkpoint.save_components` refuses it).
* Ctrl-C. The first SIGINT lets the update under way finish, saves ``latest`` there and stops with
  one line (exit status 130, :mod:`upn_trl.training.interrupt`); a rerun resumes from it.
* One writer. The run holds ``<out_dir>/.lock`` (:mod:`upn_trl.run_lock`) from start to end: a
  second run on the same ``out_dir`` is refused with one line naming the first one's PID (exit
  status 2) instead of resuming or deleting its half-written checkpoints.
* The config is checked by :func:`upn_trl.config_checks.validate_train_config` before any work.

Data-parallel: ``torchrun --standalone --nproc_per_node=N -m upn_trl.train ...`` runs the same loop
on N processes, each on its slice of ``trainer.batch_size`` and ``trainer.num_threads / N`` torch
threads, with gradients averaged by ``DistributedDataParallel``; rank 0 alone writes
(:mod:`upn_trl.training.distributed` says who does what). Same seed, same parameters as one
process at the same global batch, within float rounding (``tests/test_distributed_training.py``).
"""

from __future__ import annotations

import json
import math
import time
from contextlib import nullcontext
from pathlib import Path
from typing import Any

import torch
from omegaconf import DictConfig, OmegaConf
from tensordict.nn import TensorDictModuleBase
from torchrl.record.loggers import Logger
from tqdm.auto import tqdm

from upn_trl.builders import build_loss, build_policy, model_name, robot_names, trained_module, uses_planner
from upn_trl.checkpoint import (
    load_metadata,
    load_policy,
    load_progress,
    recover_checkpoint,
    save_checkpoint,
)
from upn_trl.cli import entry_point
from upn_trl.config_checks import ConfigError, validate_train_config
from upn_trl.data import ensure_dataset
from upn_trl.data.multi_robot import demo_sampler, ensure_robot_datasets
from upn_trl.envs import task_spec
from upn_trl.evaluate import evaluate
from upn_trl.io import write_json
from upn_trl.loggers import log_rollout_gif, open_run_logger
from upn_trl.modules.multi_robot import MultiRobotModel, MultiRobotPlanner, robot_policies
from upn_trl.modules.planners.step_sizes import step_size_scalars
from upn_trl.run_lock import hold_folder
from upn_trl.runtime import configure_cpu
from upn_trl.training.distributed import ProcessGroupRun
from upn_trl.training.threads import ThreadGovernor
from upn_trl.training import (
    TrainingDivergedError,
    TrainingInterruptedError,
    WeightAverage,
    check_resumable,
    deferred_interrupt,
    first_nonfinite_state,
    learning_rate,
    total_loss,
    update_is_finite,
    validate,
    validation_batches,
    validation_name,
)
from upn_trl.training.curves import save_curves


def _model_config(cfg: DictConfig) -> dict[str, Any]:
    """What a checkpoint needs to rebuild the policy (and to refuse another task's). ``planner`` is
    None for a model without one (RIL, AIL, VAE), so planner settings do not block their resume."""
    return {
        "task": cfg.env.task,
        "image_size": int(cfg.env.image_size),
        "max_episode_steps": int(cfg.env.max_episode_steps),
        "model": OmegaConf.to_container(cfg.model, resolve=True),
        "planner": OmegaConf.to_container(cfg.planner, resolve=True) if uses_planner(cfg.model) else None,
    }


def mean_horizon(batch) -> float:
    """The mean plan horizon of a batch (a multi-robot batch's: over every robot's samples)."""
    if "horizon" in batch.keys():
        return float(batch["horizon"].float().mean())
    horizons = torch.cat([batch[robot]["horizon"].reshape(-1) for robot in batch.keys()])
    return float(horizons.float().mean())


def _kept(ckpt_dir: Path, progress: dict[str, Any]) -> str:
    """What a stopped run leaves to resume from (every published checkpoint is finite)."""
    if (ckpt_dir / "latest").exists():
        return f"the last good checkpoint is {ckpt_dir / 'latest'} (update {progress['update']})"
    return "no checkpoint was written before"


def train(cfg: DictConfig, run: ProcessGroupRun = ProcessGroupRun()) -> dict[str, Any]:
    """Runs the training loop of ``cfg`` (resuming from ``<out_dir>/checkpoints/latest`` if there is
    one) and returns a summary (paths and the best validation loss). ``run``: this process's rank
    in a data-parallel run (one process by default).

    Raises:
        TrainingDivergedError: ``trainer.max_skipped_updates`` consecutive non-finite updates.
        CheckpointCorruptError, CheckpointMismatchError: a ``latest`` checkpoint that cannot be
            resumed from.
    """
    with _hold_run_folder(cfg, run):
        summary, logger = _train(cfg, run)
        if logger is not None:
            logger.close()
    return summary


def _hold_run_folder(cfg: DictConfig, run: ProcessGroupRun):
    """The run folder's lock (:mod:`upn_trl.run_lock`), held by the process that writes: rank 0."""
    return hold_folder(cfg.out_dir) if run.is_main else nullcontext()


def _train(cfg: DictConfig, run: ProcessGroupRun) -> tuple[dict[str, Any], Logger | None]:
    """:func:`train`, returning the run's logger too (open, for the evaluation to log to; None on
    ranks other than 0)."""
    start = time.time()
    spec = task_spec(cfg.env.task)
    out_dir = Path(cfg.out_dir)
    ckpt_dir = out_dir / "checkpoints"
    torch.manual_seed(cfg.seed)

    robots = robot_names(cfg.model)  # a multi-robot UPN: one dataset per robot, in data.dir/<robot>
    if robots is None:
        dataset = run.main_first(lambda: ensure_dataset(cfg.env.task, cfg.data.num_demos, cfg.data.num_val_demos,
                                                        cfg.data.seed, cfg.data.dir, workers=cfg.data.workers))
    else:
        dataset = run.main_first(lambda: ensure_robot_datasets(robots, cfg.data.num_demos, cfg.data.num_val_demos,
                                                               cfg.data.seed, cfg.data.dir, workers=cfg.data.workers))
    policy = build_policy(cfg.model, cfg.planner, task=spec.name, image_size=cfg.env.image_size)
    loss_module = build_loss(cfg.loss, policy)
    # The validated, kept and evaluated weights: an exponential moving average of the trained ones
    # when trainer.ema_decay is set (it averages out the update-to-update noise without slowing
    # training as a decaying learning rate does), else the trained weights themselves.
    averaged = WeightAverage(policy, cfg.trainer.ema_decay) if cfg.trainer.ema_decay else None
    kept_policy = averaged.policy if averaged else policy
    kept_loss = build_loss(cfg.loss, kept_policy) if averaged else loss_module
    optimizer = torch.optim.Adam(loss_module.parameters(), lr=cfg.trainer.lr)
    trained_loss = run.wrap(loss_module)  # DistributedDataParallel under torchrun: averages the gradients
    sampler = demo_sampler(
        dataset.split("train"),
        batch_size=cfg.trainer.batch_size,
        max_horizon=cfg.planner.planning_horizon,
        image_size=cfg.env.image_size,
        curriculum_updates=cfg.trainer.curriculum_updates,
        poisson_rate=cfg.trainer.poisson_rate,
        seed=cfg.seed,
        final_goal_fraction=cfg.trainer.final_goal_fraction,
        hold_fraction=cfg.trainer.hold_fraction,
        rank=run.rank,
        world_size=run.world_size,
    )
    val_batches = validation_batches(dataset, cfg)
    model_config = _model_config(cfg)

    progress = {"update": 0, "best_val_loss": math.inf, "best_update": -1, "skipped_updates": 0, "skip_streak": 0}
    run.main_first(lambda: recover_checkpoint(ckpt_dir / "best"))
    latest = run.main_first(lambda: recover_checkpoint(ckpt_dir / "latest"))  # finishes a save a kill interrupted
    if latest is not None:
        saved_config, saved_progress = load_metadata(latest)
        check_resumable(latest, saved_config, model_config)
        progress.update(saved_progress)
    logger = open_run_logger(cfg, progress["update"]) if run.is_main else None
    if latest is not None:
        # Last before the loop: this also restores the RNG states saved after that validation.
        progress.update(load_progress(latest, policy, optimizer, averaged.trained_module if averaged else None))
        if run.is_main:
            print(f"resuming from {latest} at update {progress['update']}")

    total = cfg.trainer.total_updates
    progress["total_updates"] = total  # saved with it: a reader can tell a finished run's checkpoints from a half-trained one's
    val_name = validation_name(loss_module)
    max_skipped = cfg.trainer.max_skipped_updates
    bar = tqdm(range(progress["update"], total), initial=progress["update"], total=total, desc="train", dynamic_ncols=True, mininterval=2.0,
               disable=not run.is_main)
    def save_latest() -> None:
        save_checkpoint(ckpt_dir / "latest", policy, model_config, optimizer=optimizer, progress=dict(progress),
                        averaged_model=averaged.trained_module if averaged else None)

    last_save = time.monotonic()
    governor = ThreadGovernor(run.threads_per_rank(cfg.trainer.num_threads)) if cfg.trainer.adapt_threads else None
    with deferred_interrupt() as interrupted, bar:
        for update in bar:
            for group in optimizer.param_groups:
                group["lr"] = learning_rate(cfg.trainer, update)
            batch = sampler.sample(update)
            with run.sharded_forward():
                out = trained_loss(batch)
            optimizer.zero_grad(set_to_none=True)
            total_loss(out).backward()
            grad_norm = torch.nn.utils.clip_grad_norm_(
                loss_module.parameters(), cfg.trainer.max_grad_norm if cfg.trainer.max_grad_norm else math.inf
            )
            if run.all_agree(update_is_finite(out, grad_norm)):
                optimizer.step()
                poisoned = first_nonfinite_state(loss_module, optimizer)
                if poisoned is not None:  # before the average and any save can take it in
                    raise TrainingDivergedError(
                        f"training stopped at update {update}: the optimiser step (lr {optimizer.param_groups[0]['lr']:g}) "
                        f"made {poisoned} non-finite from a finite loss and gradient; nothing was saved after it; "
                        f"{_kept(ckpt_dir, progress)}"
                    )
                if averaged:
                    averaged.update(update)
                progress["skip_streak"] = 0
            else:
                optimizer.zero_grad(set_to_none=True)
                progress["skipped_updates"] += 1
                progress["skip_streak"] += 1
                if logger is not None and update % cfg.trainer.log_every:  # else it is logged with the other scalars below
                    logger.log_scalar("train/skipped_updates", progress["skipped_updates"], step=update)
                if progress["skip_streak"] == 1:
                    bar.write(f"update {update}: non-finite loss or gradient, update skipped")

            if logger is not None and update % cfg.trainer.log_every == 0:
                scalars = {f"train/{key}": float(value.detach()) for key, value in out.items()}
                scalars["train/grad_norm"] = float(grad_norm)
                scalars["train/lr"] = optimizer.param_groups[0]["lr"]
                scalars["train/mean_horizon"] = mean_horizon(batch)
                scalars["train/skipped_updates"] = float(progress["skipped_updates"])
                scalars["train/threads"] = float(torch.get_num_threads())
                scalars.update({f"train/{key}": value for key, value in step_size_scalars(trained_module(policy)).items()})
                for key, value in scalars.items():
                    logger.log_scalar(key, value, step=update)
                postfix = {"loss": f"{float(total_loss(out).detach()):.3f}"}
                if "train/plan_loss_first" in scalars:
                    postfix["plan"] = f"{scalars['train/plan_loss_first']:.1f}->{scalars['train/plan_loss_last']:.1f}"
                bar.set_postfix(postfix)

            if progress["skip_streak"] >= max_skipped:
                raise TrainingDivergedError(
                    f"training stopped at update {update}: {progress['skip_streak']} consecutive updates had a "
                    f"non-finite loss or gradient (trainer.max_skipped_updates={max_skipped}); {_kept(ckpt_dir, progress)}"
                )

            if (update + 1) % cfg.trainer.val_every == 0 or update + 1 == total:
                progress["update"] = update + 1
                if run.is_main:
                    val_loss = validate(kept_loss, val_batches, seed=cfg.seed + 1)
                    logger.log_scalar(val_name, val_loss, step=update)
                    if val_loss < progress["best_val_loss"]:
                        progress.update(best_val_loss=val_loss, best_update=update + 1)
                        save_checkpoint(ckpt_dir / "best", kept_policy, model_config, progress=dict(progress))
                    save_latest()
                    bar.write(f"update {update + 1}: val loss {val_loss:.4f} (best {progress['best_val_loss']:.4f} at {progress['best_update']})")
                run.barrier()  # the other ranks wait while rank 0 validates and writes
                last_save = time.monotonic()
            elif run.is_main and time.monotonic() - last_save >= cfg.trainer.checkpoint_every_s:
                # Between validations too, so a kill loses at most this many seconds of a long run
                # (the paper's config validates every 10,000 updates).
                progress["update"] = update + 1
                save_latest()
                last_save = time.monotonic()
            if governor is not None and (threads := governor.check()) is not None:
                bar.write(f"update {update + 1}: {threads} torch thread(s): other processes use "
                          f"{governor.others:.1f} of {governor.cores} cores")
            if run.any_rank(interrupted()):  # Ctrl-C: at the end of an update, where a checkpoint's state is consistent
                if progress["update"] != update + 1:
                    progress["update"] = update + 1
                    if run.is_main:
                        save_latest()
                run.barrier()
                raise TrainingInterruptedError(
                    f"interrupted (Ctrl-C) at update {update + 1}: saved {ckpt_dir / 'latest'}; run again with the "
                    f"same out_dir to resume"
                )

    curves = None if logger is None else save_curves(
        logger, [("loss", ["train/" + val_name.split("/", 1)[1], val_name])], out_dir / "curves.png",
        title=f"{cfg.name}: training and validation loss", x_label="update", mark_step=progress["best_update"])
    return {
        **({"curves": str(curves)} if curves else {}),
        "best_checkpoint": str(ckpt_dir / "best"),
        "best_val_loss": progress["best_val_loss"],
        "best_update": progress["best_update"],
        "updates": total,
        "skipped_updates": progress["skipped_updates"],
        "train_wall_s": round(time.time() - start, 1),
    }, logger


def train_and_evaluate(cfg: DictConfig, *, baselines: bool = True,
                       run: ProcessGroupRun = ProcessGroupRun()) -> dict[str, Any]:
    """:func:`train`, then the MPC evaluation of the best checkpoint on held-out test tasks; writes
    ``<out_dir>/eval.json`` and returns its content. What ``python -m upn_trl.train`` runs, and
    what the experiment runners run per cell (they evaluate the expert once per task, so they pass
    ``baselines=False``).

    The policy's success rates are under its model's name (``upn``, ``ril``, ``ail``). A VAE has no
    policy: its results hold the training summary and ``evaluation: skipped (...)``. The rollout GIF
    also goes to the run's logger, as the video ``eval/rollouts`` at the last update
    (:func:`upn_trl.loggers.log_rollout_gif`).
    """
    with _hold_run_folder(cfg, run):
        return _train_and_evaluate(cfg, baselines=baselines, run=run)


def _evaluate(cfg: DictConfig, policy, task: str, config: dict[str, Any], baselines: bool, name: str, logger,
              summary: dict[str, Any], gif_name: str = "eval_rollouts.gif") -> dict[str, Any]:
    """The MPC evaluation of ``policy`` on ``cfg.eval.episodes`` test tasks of ``task``; the rollout
    GIF goes to ``<out_dir>/<gif_name>`` and to the logger."""
    results = evaluate(
        policy,
        task,
        episodes=cfg.eval.episodes,
        seed=cfg.eval.seed,
        image_size=config["image_size"],
        max_episode_steps=cfg.eval.max_episode_steps,
        renderer=cfg.env.renderer,
        baselines=baselines,
        gif_path=Path(cfg.out_dir) / gif_name,
        gif_episodes=cfg.eval.gif_episodes,
        policy_name=name,
    )
    if getattr(policy, "optim_steps", None) is not None:  # a gradient-descent planner's test-time steps
        results["plan_steps"] = int(policy.optim_steps)
    if "gif" in results:  # the GIF stays on disk too
        log_rollout_gif(logger, results["gif"], step=summary["updates"])
    return results


def _train_and_evaluate(cfg: DictConfig, *, baselines: bool, run: ProcessGroupRun) -> dict[str, Any]:
    start = time.time()
    summary, logger = _train(cfg, run)
    if not run.is_main:  # rank 0 evaluates
        return {"train": summary}
    name = model_name(cfg.model)
    if uses_planner(cfg.model):
        policy, config = load_policy(summary["best_checkpoint"], optim_steps=int(cfg.eval.plan_steps))
    else:
        policy, config = load_policy(summary["best_checkpoint"])
    heads = robot_policies(policy, config["task"])
    multi_robot = isinstance(policy, (MultiRobotModel, MultiRobotPlanner))
    if not all(isinstance(head, TensorDictModuleBase) and "action" in head.out_keys for head in heads.values()):
        results = {"task": config["task"], "model": name,
                   "evaluation": f"skipped: a {name} model has no policy to run by MPC"}
        print(f"{name}: no policy, MPC evaluation skipped")
    elif multi_robot:  # each robot's head on that robot's test tasks
        results = {"task": config["task"], "model": name,
                   "robots": {robot: _evaluate(cfg, head, robot, config, baselines, name, logger, summary,
                                               gif_name=f"eval_rollouts_{robot}.gif") for robot, head in heads.items()}}
    else:
        results = _evaluate(cfg, policy, config["task"], config, baselines, name, logger, summary)
    logger.close()
    results["train"] = summary
    results["wall_s"] = round(time.time() - start, 1)
    write_json(results, Path(cfg.out_dir) / "eval.json")
    return results


@entry_point("upn_point")
def main(cfg: DictConfig) -> None:
    validate_train_config(cfg)
    run = ProcessGroupRun.from_environment()  # torchrun's ranks, or this one process
    if cfg.trainer.batch_size % run.world_size:
        run.close()
        raise ConfigError(f"trainer.batch_size={cfg.trainer.batch_size} must split evenly over the {run.world_size} "
                          f"torchrun processes (each takes an equal slice of the batch)")
    configure_cpu(run.threads_per_rank(cfg.trainer.num_threads))
    try:
        results = train_and_evaluate(cfg, run=run)
    finally:
        run.close()
    if run.is_main:
        print(json.dumps(results))


if __name__ == "__main__":
    main()
