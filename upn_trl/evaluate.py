"""MPC evaluation on held-out tasks: ``python -m upn_trl.evaluate checkpoint=... plan_steps=40``.

Every test task runs in one batched env; at each step the planner re-plans from the current image
and executes the first action (the paper's MPC, supplementary "Action-selection with MPC"). A
rollout succeeds if it ends within 0.05 m of the goal. The expert, the greedy straight-to-goal
controller and a random policy run on the same tasks for reference.

Any checkpoint of ``upn_trl.train`` with a policy evaluates the same way: a UPN by its GDP planner
(or TorchRL's CEM / MPPI on its latent model), an AIL by planning with its RNN and executing the
first action, an RIL reactively (the supplementary's action selection for each).
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

import imageio.v2 as imageio
import numpy as np
import torch
from omegaconf import DictConfig
from tensordict import TensorDictBase
from torchrl.modules.planners import MPCPlannerBase
from tqdm.auto import tqdm

from upn_trl.builders import model_name
from upn_trl.checkpoint import CheckpointMismatchError, load_policy
from upn_trl.cli import entry_point
from upn_trl.config_checks import validate_evaluate_config
from upn_trl.modules.sampling_planners import latent_cem_policy, latent_mppi_policy
from upn_trl.envs import expert_rollout, greedy_rollout, make_env, sample_layouts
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
    planner), ``greedy`` (straight to the goal) and ``random`` (uniform actions from the global
    torch RNG), each as ``{"success_rate", "final_distance"}``."""
    episodes = layouts.shape[0]
    results = {
        "expert": _summary(expert_rollout(task, layouts, seed=seed)["final_distance"]),
        "greedy": _summary(greedy_rollout(task, layouts, seed=seed)["final_distance"]),
    }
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
    layouts = sample_layouts(task, split=split, num=episodes, seed=seed)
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


SAMPLING_PLANNERS = {"cem": latent_cem_policy, "mppi": latent_mppi_policy}


def policy_from_checkpoint(cfg: DictConfig):
    """The policy to evaluate: the checkpoint's GDP planner, or TorchRL's CEM / MPPI planner on the
    same latent model (``method=cem|mppi``), with ``plan_steps`` optimisation steps; for a baseline
    checkpoint (RIL, AIL) its own policy (``plan_steps=None``: they have no planning updates).

    Raises:
        CheckpointMismatchError: a VAE checkpoint (no policy), or ``plan_steps`` / ``impl`` /
            ``method=cem|mppi`` for a checkpoint without a planner.
    """
    overrides = {"impl": cfg.impl} if cfg.impl else {}
    if cfg.plan_steps is not None:
        overrides["optim_steps"] = int(cfg.plan_steps)
    planner, config = load_policy(cfg.checkpoint, **overrides)
    if not isinstance(planner, MPCPlannerBase):
        name = model_name(config["model"])
        if "action" not in getattr(planner, "out_keys", ()):
            raise CheckpointMismatchError(f"checkpoint {cfg.checkpoint} holds a {name} model, which has no policy to evaluate")
        if cfg.method != "gdp":
            raise CheckpointMismatchError(f"method={cfg.method} plans on a UPN's latent model; checkpoint {cfg.checkpoint} holds a {name} model")
        return planner, config, None
    if cfg.method == "gdp":
        return planner, config, planner.optim_steps
    if cfg.method not in SAMPLING_PLANNERS:
        raise ValueError(f"method must be one of gdp, {', '.join(SAMPLING_PLANNERS)}; got {cfg.method!r}")
    policy = SAMPLING_PLANNERS[cfg.method](
        planner.upn, planning_horizon=planner.planning_horizon, optim_steps=planner.optim_steps,
        huber_delta=planner.huber_delta, **cfg.sampling,
    )
    return policy, config, planner.optim_steps


@entry_point("evaluate")
def main(cfg: DictConfig) -> None:
    validate_evaluate_config(cfg)
    torch.manual_seed(cfg.seed)
    policy, config, plan_steps = policy_from_checkpoint(cfg)
    name = model_name(config["model"])
    out_dir = Path(cfg.out_dir or Path(cfg.checkpoint).parent / "eval")
    tag = f"{cfg.split}-{cfg.method}-steps{plan_steps}" if plan_steps is not None else f"{cfg.split}-{name}"
    results = evaluate(
        policy,
        config["task"],
        episodes=cfg.episodes,
        seed=cfg.seed,
        image_size=config["image_size"],
        max_episode_steps=cfg.max_episode_steps or config["max_episode_steps"],
        baselines=cfg.baselines,
        gif_path=out_dir / f"{tag}.gif",
        gif_episodes=cfg.gif_episodes,
        split=cfg.split,
        policy_name=name,
    )
    results["method"] = cfg.method if plan_steps is not None else name
    results["plan_steps"] = plan_steps
    write_json(results, out_dir / f"{tag}.json")
    print(json.dumps(results))


if __name__ == "__main__":
    main()
