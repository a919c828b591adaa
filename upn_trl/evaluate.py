"""MPC evaluation on held-out tasks: ``python -m upn_trl.evaluate checkpoint=... plan_steps=40``.

Every test task runs in one batched env; at each step the planner re-plans from the current image
and executes the first action (the paper's MPC, supplementary "Action-selection with MPC"). A
rollout succeeds if it ends within 0.05 m of the goal. The expert, the greedy straight-to-goal
controller and a random policy run on the same tasks for reference.

Any checkpoint of ``upn_trl.train`` with a policy evaluates the same way: a UPN by its GDP planner
as trained, or by the planner a ``planner=`` config names (``planner=cem`` / ``mppi``: TorchRL's
sampling planners on its latent model), an AIL by planning with its RNN and executing the first
action, an RIL reactively (the supplementary's action selection for each). A multi-robot
checkpoint (``upn_reacher_multi``) evaluates each robot's head on that robot's test tasks, its
results under ``robots.<task>``.
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

import imageio.v2 as imageio
import numpy as np
import torch
from hydra.utils import instantiate
from omegaconf import DictConfig, OmegaConf
from tensordict import TensorDictBase
from tqdm.auto import tqdm

from upn_trl.builders import model_name, planner_name, trained_module
from upn_trl.checkpoint import CheckpointMismatchError, load_policy
from upn_trl.cli import entry_point
from upn_trl.config_checks import ConfigError, validate_evaluate_config
from upn_trl.modules.multi_robot import MultiRobotModel, MultiRobotPlanner, robot_policies
from upn_trl.modules.planners import Planner
from upn_trl.modules.planners.gdp_planner import EVALUATE_OVERRIDES, TRAINED_KEYS
from upn_trl.envs import make_env, reference_rollouts, sample_task_layouts
from upn_trl.io import atomic_path, write_json  # noqa: F401  (write_json: results written here, importable from here)

SUCCESS_RADIUS = 0.05


def _summary(final_distance: torch.Tensor) -> dict[str, float]:
    final_distance = final_distance.reshape(-1).float()
    return {
        "success_rate": float((final_distance < SUCCESS_RADIUS).float().mean()),
        "final_distance": float(final_distance.mean()),
    }


@torch.no_grad()
def rollout_policy(env, policy, max_steps: int, *, progress: str | None = None) -> TensorDictBase:
    """Runs ``policy`` (or random actions when None) for ``max_steps`` in a batched env.

    With ``progress`` (its description), a tqdm bar on stderr counts the batched steps: an MPC
    evaluation of 200 tasks plans at every step and takes about a minute on the CPU."""
    with tqdm(total=max_steps, desc=progress, unit="step", disable=progress is None, leave=False,
              dynamic_ncols=True, mininterval=1.0) as bar:
        rollout = env.rollout(max_steps, policy=policy, break_when_any_done=False, auto_cast_to_device=True,
                              callback=lambda _env, _td: bar.update())
        bar.update(rollout.shape[-1] - bar.n)  # torchrl calls back after every step but the last
    return rollout


def save_rollout_gif(rollout: TensorDictBase, path: str | Path, num_episodes: int = 4, fps: int = 10) -> Path:
    """Writes a GIF: for each of the first ``num_episodes`` tasks, the observation beside the goal
    image, one row per task. ``rollout`` is ``[B, T]`` with ``pixels`` and ``goal_pixels``."""
    pixels = rollout["next", "pixels"][:num_episodes]  # [k, T, 3, H, W]
    goals = rollout["goal_pixels"][:num_episodes]
    frames = torch.cat([pixels, goals], dim=-1)  # side by side
    frames = frames.permute(1, 0, 3, 4, 2)  # [T, k, H, 2W, 3]
    frames = frames.reshape(frames.shape[0], -1, *frames.shape[3:]).cpu().numpy().astype(np.uint8)
    with atomic_path(path) as tmp:
        imageio.mimsave(tmp, list(frames), duration=1.0 / fps, loop=0)
    return Path(path)


def reference_results(task: str, layouts: TensorDictBase, *, seed: int, image_size: int, max_episode_steps: int,
                      renderer: str = "opencv", split: str = "test") -> dict[str, dict[str, float]]:
    """The reference controllers on the tasks ``layouts``: ``expert`` (privileged shortest-path
    planner; the poking task's: its poke), ``greedy`` (straight to the goal, where the task has
    one) and ``random`` (uniform actions from the global torch RNG), each as
    ``{"success_rate", "final_distance"}``."""
    episodes = layouts.shape[0]
    results = {name: _summary(rollout["final_distance"])
               for name, rollout in reference_rollouts(task, layouts, seed=seed).items()}
    random_env = make_env(task, seed=seed, image_size=image_size, batch_size=(episodes,), renderer=renderer,
                          split=split, max_episode_steps=max_episode_steps, layouts=layouts)
    random_env.set_seed(seed)
    results["random"] = _summary(rollout_policy(random_env, None, max_episode_steps)["next", "goal_distance"][:, -1])
    return results


def evaluate(
    planner,
    task: str,
    *,
    episodes: int,
    seed: int,
    image_size: int,
    max_episode_steps: int,
    renderer: str = "opencv",
    baselines: bool = True,
    gif_path: str | Path | None = None,
    gif_episodes: int = 4,
    split: str = "test",
    policy_name: str = "upn",
) -> dict[str, Any]:
    """MPC success rate of ``planner`` (any policy writing ``action``) on ``episodes`` held-out tasks,
    beside expert / greedy / random; the policy's summary is under ``policy_name``."""
    start = time.time()
    layouts = sample_task_layouts(task, split=split, num=episodes, seed=seed)
    env = make_env(task, seed=seed, image_size=image_size, batch_size=(episodes,), renderer=renderer,
                   split=split, max_episode_steps=max_episode_steps, layouts=layouts)
    rollout = rollout_policy(env, planner, max_episode_steps, progress=f"evaluate {policy_name} ({episodes} tasks)")
    results: dict[str, Any] = {"task": task, policy_name: _summary(rollout["next", "goal_distance"][:, -1])}
    if gif_path is not None and gif_episodes > 0:
        results["gif"] = str(save_rollout_gif(rollout, gif_path, gif_episodes))
    if baselines:
        results.update(reference_results(task, layouts, seed=seed, image_size=image_size,
                                         max_episode_steps=max_episode_steps, renderer=renderer, split=split))
    results["episodes"] = episodes
    results["eval_wall_s"] = round(time.time() - start, 1)
    return results


def evaluation_planner(planner_cfg, trained_cfg: dict, model, *, plan_steps: int | None = None,
                       overrides: dict | None = None):
    """The planner ``planner_cfg`` names (a ``configs/planner/`` entry), built around a checkpoint's
    trained ``model``: each of its keys left null takes the value of the checkpoint's own planner
    config ``trained_cfg`` (the horizon and Huber delta it was trained with, its number of
    updates); then ``plan_steps`` sets ``optim_steps``, and ``overrides`` (of
    :data:`~upn_trl.modules.planners.gdp_planner.EVALUATE_OVERRIDES`: ``impl``, ``restarts``,
    ``plan_bound``) set their keys. The keys of
    :data:`~upn_trl.modules.planners.gdp_planner.TRAINED_KEYS` (``goal_target``) always take the
    checkpoint's value where it has one: a model planned to another goal than the one it was
    trained for plans to nothing it learnt.

    Returns:
        ``(policy, optim_steps)``: the policy (eval mode), writing ``action``.

    Raises:
        ConfigError: a null key the checkpoint's planner does not have, or an override for a
            planner that takes no such key.
    """
    name = planner_name(planner_cfg)
    cfg = OmegaConf.to_container(OmegaConf.create(planner_cfg), resolve=True)
    for key in TRAINED_KEYS:  # what the model was trained for, not a choice of the evaluation
        if key in cfg and trained_cfg.get(key) is not None:
            cfg[key] = trained_cfg[key]
    for key, value in cfg.items():
        if value is None:
            if trained_cfg.get(key) is None:
                raise ConfigError(f"planner.{key}=null: the checkpoint's planner has no {key} to take; "
                                  f"set planner.{key}=...")
            cfg[key] = trained_cfg[key]
    if plan_steps is not None:
        cfg["optim_steps"] = int(plan_steps)
    for key, value in (overrides or {}).items():
        if key not in cfg:
            raise ConfigError(f"{key}={value}: planner={name} takes no {key} (it overrides a GDP planner's)")
        cfg[key] = value
    return instantiate(cfg, model=model).eval(), cfg.get("optim_steps")


def policy_from_checkpoint(cfg: DictConfig):
    """The policy to evaluate: the checkpoint's own planner (``planner`` unset), or the planner
    ``cfg.planner`` configures (:func:`evaluation_planner`) on the checkpoint's latent model, with
    ``plan_steps`` optimisation steps, ``impl``, ``restarts`` and ``plan_bound``; for a baseline checkpoint (RIL, AIL) its own
    policy (no planning updates).

    Returns:
        ``(policy, config, planner name or None, plan_steps or None)``: the name results are filed
        under (``gdp``, ``cem``, ``mppi``: the planner's ``short_name``) and its updates, None for a
        baseline. A multi-robot checkpoint's policy is its :class:`MultiRobotPlanner` (or
        :class:`MultiRobotModel` of RIL / AIL heads), planning with its own planner.

    Raises:
        CheckpointMismatchError: a VAE checkpoint (no policy), or ``plan_steps`` / ``impl`` /
            ``restarts`` / ``plan_bound`` / ``planner`` for a checkpoint without a planner.
        ConfigError: see :func:`evaluation_planner`.
    """
    chosen = cfg.get("planner")
    overrides = {key: cfg.get(key) for key in EVALUATE_OVERRIDES if cfg.get(key) is not None}
    own_overrides = {}
    if chosen is None:
        own_overrides = dict(overrides)
        if cfg.plan_steps is not None:
            own_overrides["optim_steps"] = int(cfg.plan_steps)
    policy, config = load_policy(cfg.checkpoint, **own_overrides)
    if isinstance(policy, (MultiRobotModel, MultiRobotPlanner)):
        return _multi_robot_policy(cfg, policy, config)
    if not isinstance(policy, Planner):
        name = model_name(config["model"])
        if "action" not in getattr(policy, "out_keys", ()):
            raise CheckpointMismatchError(f"checkpoint {cfg.checkpoint} holds a {name} model, which has no policy to evaluate")
        if chosen is not None:
            raise CheckpointMismatchError(f"planner={planner_name(chosen)} plans on a UPN's latent model; checkpoint "
                                          f"{cfg.checkpoint} holds a {name} model")
        return policy, config, None, None
    if chosen is None:
        return policy, config, planner_name(config["planner"]), getattr(policy, "optim_steps", None)
    chosen_policy, steps = evaluation_planner(chosen, config["planner"], trained_module(policy),
                                              plan_steps=cfg.plan_steps, overrides=overrides)
    return chosen_policy, config, planner_name(chosen), steps


def _multi_robot_policy(cfg: DictConfig, policy, config: dict):
    """:func:`policy_from_checkpoint` for a multi-robot checkpoint: it plans with its own planner
    (``plan_steps``, ``impl``, ``restarts`` and ``plan_bound`` apply to every head)."""
    if cfg.get("planner") is not None:
        raise ConfigError(f"planner={planner_name(cfg.planner)}: checkpoint {cfg.checkpoint} holds a multi-robot "
                          f"model, which plans with its own planner only; leave planner unset")
    heads = robot_policies(policy, config["task"]).values()
    if not all("action" in getattr(head, "out_keys", ()) for head in heads):
        raise CheckpointMismatchError(f"checkpoint {cfg.checkpoint} holds a multi-robot "
                                      f"{model_name(config['model'])} model, which has no policy to evaluate")
    if isinstance(policy, MultiRobotPlanner):
        return policy, config, planner_name(config["planner"]), getattr(next(iter(heads)), "optim_steps", None)
    return policy, config, None, None


@entry_point("evaluate")
def main(cfg: DictConfig) -> None:
    validate_evaluate_config(cfg)
    torch.manual_seed(cfg.seed)
    policy, config, planner, plan_steps = policy_from_checkpoint(cfg)
    name = model_name(config["model"])
    out_dir = Path(cfg.out_dir or Path(cfg.checkpoint).parent / "eval")
    tag = f"{cfg.split}-{planner}-steps{plan_steps}" if planner is not None else f"{cfg.split}-{name}"
    # a multi-robot checkpoint: each robot's head on that robot's test tasks, under robots.<task>
    multi_robot = isinstance(policy, (MultiRobotModel, MultiRobotPlanner))
    per_robot = {}
    for task, head in robot_policies(policy, config["task"]).items():
        robot_tag = f"{tag}-{task}" if multi_robot else tag
        per_robot[task] = evaluate(
            head,
            task,
            episodes=cfg.episodes,
            seed=cfg.seed,
            image_size=config["image_size"],
            max_episode_steps=cfg.max_episode_steps or config["max_episode_steps"],
            baselines=cfg.baselines,
            gif_path=out_dir / f"{robot_tag}.gif",
            gif_episodes=cfg.gif_episodes,
            split=cfg.split,
            policy_name=name,
        )
    results = {"task": config["task"], "robots": per_robot} if multi_robot else per_robot[config["task"]]
    results["planner"] = planner if planner is not None else name
    results["plan_steps"] = plan_steps
    write_json(results, out_dir / f"{tag}.json")
    print(json.dumps(results))


if __name__ == "__main__":
    main()
