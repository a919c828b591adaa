"""PPO on a goal-reaching reward: ``python -m upn_trl.train_rl --config-name ppo_reacher_hard``.

The paper's RL experiments (Sec. 4.2, 5.3; supplementary "PPO Parameters"): the env's own reward is
replaced by a reward transform chosen with ``reward=`` (``upn`` / ``ril`` / ``ail`` / ``vae``: the
latent distance on that model's frozen encoder, :class:`~upn_trl.rewards.LatentDistanceReward`;
``spatial``: ``exp(-sigma * distance)``; ``env``: ``-distance``), and the policy sees
``joint_state ++ goal_feature`` (``goal_conditioned=false``: ``joint_state`` only, for one fixed
goal; ``policy_goal_key=goal_position``: the goal's coordinates instead of the reward's feature).
``reward.start_reward: r`` sets a latent reward's one sigma so that the median episode start of the
first training tasks reads ``r`` (:mod:`upn_trl.rewards.calibration`; ``eval.json`` records it under
``reward_calibration``; null, the default, keeps the configured sigma). TorchRL components throughout: a ``Collector`` (``ppo.workers: N``: a ``MultiSyncCollector``
of N processes), ``GAE``, ``ClipPPOLoss`` (``loss=``), the actor and critic of ``agent=`` (with
PPO1's running observation normalisation if ``agent.normalize_observations``), a
``torchrl.record.loggers`` logger (``logger=``, CSV by default). ``ppo.schedule: linear`` anneals
the learning rate and the clip range to 0, as PPO1's linear schedule does.
At the end the mean action is evaluated on ``eval.episodes`` held-out test tasks beside the expert
on the same tasks; ``<out_dir>/eval.json`` (written atomically) and the last printed line hold the
result, and the first ``eval.gif_episodes`` rollouts are saved as ``eval_rollouts.gif`` and logged
as a video.

Metrics (logger step = environment steps collected before the iteration): ``train/success_rate``
(episodes ending within 0.05 m of the goal), ``train/episode_reward`` (return of the reward the
agent learns from), ``train/episode_env_reward`` (the env's own, for analysis), the PPO losses and
``train/policy_std``.

Reliability (issue 7):

* Resume. ``<out_dir>/checkpoints/latest`` (every ``ppo.checkpoint_every`` iterations and at the
  end; published atomically and checksummed by :func:`upn_trl.checkpoint.save_components`) holds
  the actor and critic, the optimiser, the global RNG states and the progress (iterations, env
  steps). The collector's position is a function of the iteration alone: every iteration resets the
  envs (``reset_at_each_iter``) after seeding them with ``seed`` and the iteration index, so a run
  killed at any moment and started again with the same ``out_dir`` continues from its last
  checkpoint and ends, on CPU, with the same metrics as an uninterrupted run. The logs continue
  in place, without the steps past the checkpoint (:mod:`upn_trl.loggers`), as in ``upn_trl.train``;
  the resolved config is logged as hyperparameters.
* Ctrl-C lets the iteration under way finish, saves ``latest`` and stops with one line (exit status
  130); PPO updates that make a weight or the optimiser state non-finite stop the run before
  anything is logged or saved, and no checkpoint with a non-finite tensor is ever written (exit
  status 3); the run holds its
  ``out_dir``'s lock (:mod:`upn_trl.run_lock`).
* The config is checked by :func:`upn_trl.config_checks.validate_train_rl_config` before any work;
  a missing or corrupt encoder checkpoint, or one trained on other image sizes, is one
  ``error:`` line with exit status 2 (``upn_trl.cli``).
"""
from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

import torch
from hydra.utils import instantiate
from omegaconf import DictConfig, OmegaConf
from torch import nn
from torchrl.checkpoint import GlobalRNGState
from torchrl.objectives.value import GAE
from tqdm.auto import tqdm

from upn_trl.checkpoint import load_components, recover_checkpoint, save_components
from upn_trl.cli import entry_point
from upn_trl.config_checks import validate_train_rl_config
from upn_trl.evaluate import write_json
from upn_trl.loggers import log_rollout_gif, open_run_logger
from upn_trl.modules.observation_norm import update_observation_norms
from upn_trl.rewards.calibration import calibrate_reward
from upn_trl.rl import (
    anneal,
    build_collector,
    collecting,
    episode_metrics,
    evaluate_policy,
    make_rl_env,
    policy_input_dims,
    ppo_update,
)
from upn_trl.run_lock import hold_folder
from upn_trl.runtime import configure_cpu
from upn_trl.training import (
    TrainingDivergedError,
    TrainingInterruptedError,
    check_resumable,
    deferred_interrupt,
    first_nonfinite_state,
)
from upn_trl.training.curves import save_curves


#: what ``eval.json`` holds that two runs of one seed do not share: timings, and the curves' path (in the out_dir)
NONDETERMINISTIC_KEYS = ("collect_env_steps_per_s", "collect_env_steps_per_cpu_s", "ppo_iterations_per_cpu_s",
                         "collect_wall_s", "update_wall_s", "train_wall_s", "wall_s", "curves")


def _run_config(cfg: DictConfig) -> dict[str, Any]:
    """What a resumed run must share with its checkpoint."""
    return json.loads(json.dumps({
        "task": cfg.env.task,
        "image_size": int(cfg.env.image_size),
        "reward": OmegaConf.to_container(cfg.reward, resolve=True),
        "agent": OmegaConf.to_container(cfg.agent, resolve=True),
        "goal_conditioned": bool(cfg.goal_conditioned),
        "policy_goal_key": str(cfg.policy_goal_key),
        "num_envs": int(cfg.ppo.num_envs),
        "frames_per_batch": int(cfg.ppo.frames_per_batch),
        "workers": int(cfg.ppo.workers),  # which env steps which seed
        "schedule": str(cfg.ppo.schedule),
    }))


def _comparable(run_config: dict[str, Any]) -> dict[str, Any]:
    """``run_config`` with the reward's checkpoint path resolved, so that a run started with
    ``outputs/x`` resumes when given ``$PWD/outputs/x`` (and a checkpoint saved with either form),
    and without the reward's keys left null (``policy_observation_keys``, ``curriculum``: the
    defaults; runs saved before those keys existed resume)."""
    reward = run_config.get("reward", {})
    if isinstance(reward, dict):
        reward = {key: value for key, value in reward.items() if value is not None}
        run_config = {**run_config, "reward": reward}
    transform = run_config.get("reward", {}).get("transform", {})
    if not isinstance(transform, dict) or not isinstance(transform.get("checkpoint"), str):
        return run_config
    path = str(Path(transform["checkpoint"]).expanduser().resolve())
    return {**run_config, "reward": {**run_config["reward"], "transform": {**transform, "checkpoint": path}}}


def _iteration_seed(seed: int, iteration: int) -> int:
    """The env seed of an iteration: the collector's position is a function of (seed, iteration)."""
    return seed * 1_000_003 + iteration


def train_rl(cfg: DictConfig) -> dict[str, Any]:
    """Runs PPO as configured (resuming from ``<out_dir>/checkpoints/latest``), evaluates, writes
    ``<out_dir>/eval.json`` and returns its content; holds ``<out_dir>``'s lock throughout
    (:mod:`upn_trl.run_lock`)."""
    with hold_folder(cfg.out_dir):
        return _train_rl(cfg)


def _train_rl(cfg: DictConfig) -> dict[str, Any]:
    start = time.time()
    out_dir = Path(cfg.out_dir)
    ckpt = out_dir / "checkpoints" / "latest"
    # before anything is built from cfg.reward: the collector's workers and the evaluation build it again
    cfg, calibration = calibrate_reward(cfg, num_envs=cfg.ppo.num_envs, seed=_iteration_seed(cfg.seed, 0))
    torch.manual_seed(cfg.seed)
    env = make_rl_env(cfg, num_envs=cfg.ppo.num_envs, split="train", seed=_iteration_seed(cfg.seed, 0))
    # _partial_: the specs and modules passed in are objects, not config values
    actor, critic = instantiate(cfg.agent, _partial_=True)(action_spec=env.action_spec_unbatched,
                                                           input_dims=policy_input_dims(
                                                               env, cfg.goal_conditioned, cfg.policy_goal_key,
                                                               cfg.reward.get("policy_observation_keys")))
    agent = nn.ModuleDict({"actor": actor, "critic": critic})
    loss_module = instantiate(cfg.loss, _partial_=True)(actor_network=actor, critic_network=critic)
    advantage = GAE(gamma=cfg.ppo.gamma, lmbda=cfg.ppo.gae_lambda, value_network=critic, average_gae=False)
    optimizer = torch.optim.Adam(loss_module.parameters(), lr=cfg.ppo.lr)
    run_config = _run_config(cfg)

    progress = {"iteration": 0, "frames": 0}
    latest = recover_checkpoint(ckpt)  # finishes a save a kill interrupted
    if latest is not None:
        saved = load_components(latest, {"config": {}, "progress": {}}, names=["config", "progress"])
        check_resumable(latest, _comparable(saved["config"]), _comparable(run_config))
        progress.update(saved["progress"])
    logger = open_run_logger(cfg, progress["frames"])
    if latest is not None:
        # Last before the loop: this also restores the RNG states saved after that iteration.
        load_components(latest, {"agent": agent, "optimizer": optimizer, "rng": GlobalRNGState()},
                        names=["agent", "optimizer", "rng"])
        print(f"resuming from {latest} at iteration {progress['iteration']} ({progress['frames']} env steps)")

    fpb = cfg.ppo.frames_per_batch
    iterations = max(1, cfg.ppo.total_frames // fpb)
    # a reward term that follows training's progress (the humanoid's decaying bonus for staying up)
    curriculum = instantiate(cfg.reward.curriculum) if cfg.reward.get("curriculum") else None
    collector = build_collector(cfg, env, actor)
    batches = iter(collector)
    first_iteration = progress["iteration"]
    bar = tqdm(total=iterations * fpb, initial=progress["frames"], desc="ppo", unit="step", dynamic_ncols=True,
               mininterval=2.0)

    def save() -> None:
        save_components(ckpt, {"agent": agent, "optimizer": optimizer, "rng": GlobalRNGState(),
                               "progress": dict(progress), "config": run_config}, metadata={"task": cfg.env.task})

    collect_s = update_s = collect_cpu_s = update_cpu_s = 0.0  # CPU seconds too: wall time on a shared machine says little
    with collecting(collector), deferred_interrupt() as interrupted, bar:
        for iteration in range(progress["iteration"], iterations):
            tick, cpu_tick = time.perf_counter(), time.process_time()
            collector.set_seed(_iteration_seed(cfg.seed, iteration))
            batch = next(batches)
            if cfg.ppo.workers > 1:  # [workers, envs per worker, T] -> [envs, T], as one collector gives
                batch = batch.reshape(-1, batch.shape[-1])
            collect_s += time.perf_counter() - tick
            collect_cpu_s += time.process_time() - cpu_tick
            tick, cpu_tick = time.perf_counter(), time.process_time()
            scalars = episode_metrics(batch)
            if curriculum is not None:
                curriculum.set_frames(progress["frames"])
                batch = curriculum(batch)
                scalars["train/curriculum_weight"] = curriculum.weight
            scalars.update(anneal(cfg, optimizer, loss_module, iteration, iterations))
            scalars.update(ppo_update(batch, loss_module, advantage, optimizer, epochs=cfg.ppo.epochs,
                                      minibatch_size=cfg.ppo.minibatch_size, max_grad_norm=cfg.ppo.max_grad_norm))
            update_observation_norms(agent, batch)  # for the next batch: this one was collected under the old
            update_s += time.perf_counter() - tick
            update_cpu_s += time.process_time() - cpu_tick
            if cfg.ppo.workers > 1:  # the workers' copies of the actor (in one process it is the actor)
                collector.update_policy_weights_()
            poisoned = first_nonfinite_state(loss_module, optimizer)
            if poisoned is not None:  # before the logs and a checkpoint take it in
                kept = (f"the last good checkpoint is {ckpt} (iteration {progress['iteration']})" if ckpt.exists()
                        else "no checkpoint was written before")
                raise TrainingDivergedError(f"PPO stopped at iteration {iteration}: its updates made {poisoned} "
                                            f"non-finite (ppo.lr={cfg.ppo.lr}); nothing was saved after it; {kept}")
            scalars["train/policy_std"] = float(batch["scale"].mean())
            for key, value in scalars.items():
                logger.log_scalar(key, value, step=progress["frames"])
            progress = {"iteration": iteration + 1, "frames": progress["frames"] + batch.numel()}
            bar.update(batch.numel())
            if "train/success_rate" in scalars:
                bar.set_postfix(success=f"{scalars['train/success_rate']:.2f}", ret=f"{scalars['train/episode_reward']:.1f}")
            saved = (iteration + 1) % cfg.ppo.checkpoint_every == 0 or iteration + 1 == iterations
            if saved:
                save()
            if interrupted():  # Ctrl-C: after a whole iteration, where a checkpoint's state is consistent
                if not saved:
                    save()
                raise TrainingInterruptedError(
                    f"interrupted (Ctrl-C) at iteration {progress['iteration']}: saved {ckpt}; run again with the "
                    f"same out_dir to resume"
                )
    bar.close()
    curves = save_curves(logger, [("success rate", ["train/success_rate"]), ("episode return", ["train/episode_reward"])],
                         out_dir / "curves.png", title=f"{cfg.name} ({cfg.reward.name} reward)", x_label="env steps")
    train_wall_s = time.time() - start
    done_here = progress["iteration"] - first_iteration
    timing = {
        "collect_env_steps_per_s": round(done_here * fpb / collect_s, 1) if collect_s else None,
        "collect_env_steps_per_cpu_s": round(done_here * fpb / collect_cpu_s, 1) if collect_cpu_s else None,
        "ppo_iterations_per_cpu_s": round(done_here / (collect_cpu_s + update_cpu_s), 4) if done_here else None,
        "collect_wall_s": round(collect_s, 1), "update_wall_s": round(update_s, 1),  # where train_wall_s went
    }

    results = {"task": cfg.env.task, "reward": cfg.reward.name, "goal_conditioned": bool(cfg.goal_conditioned),
               "policy_goal_key": str(cfg.policy_goal_key),
               **({"reward_calibration": calibration} if calibration else {}),
               **evaluate_policy(cfg, actor, episodes=cfg.eval.episodes, seed=cfg.seed,
                                 gif_path=out_dir / "eval_rollouts.gif"),
               "env_steps": progress["frames"], "iterations": progress["iteration"],
               **({"curves": str(curves)} if curves else {}),
               **timing,
               "train_wall_s": round(train_wall_s, 1), "wall_s": round(time.time() - start, 1)}
    if "gif" in results:  # the GIF stays on disk too
        log_rollout_gif(logger, results["gif"], step=progress["frames"])
    logger.close()  # flushes TensorBoard's events, finishes a wandb run
    write_json(results, out_dir / "eval.json")
    return results


@entry_point("ppo_reacher_hard")
def main(cfg: DictConfig) -> None:
    validate_train_rl_config(cfg)
    configure_cpu(cfg.ppo.num_threads)
    print(json.dumps(train_rl(cfg)))


if __name__ == "__main__":
    main()
