"""A trained PPO policy on held-out test tasks, beside the expert (or a random policy) on the same ones."""
from __future__ import annotations

from pathlib import Path
from typing import Any

import torch
from omegaconf import DictConfig
from tensordict import TensorDictBase
from torchrl.envs.utils import ExplorationType, set_exploration_type

from upn_trl.envs import TASK_NAMES, expert_rollout, sample_task_layouts
from upn_trl.evaluate import save_rollout_gif
from upn_trl.rl.envs import make_rl_env

def first_episode_end(rollout: TensorDictBase) -> dict[str, torch.Tensor]:
    """Per env ``[N, T]``, the ``("next", ...)`` values at the end of its first episode: the step
    where it is first done (the ant fell, or truncation), the last step if it never is. The rollout
    goes on past a done (``break_when_any_done=False``) with a new task in that env."""
    done = rollout["next", "done"].squeeze(-1)
    steps = torch.arange(done.shape[-1]).expand_as(done)
    end = torch.where(done, steps, done.shape[-1] - 1).min(-1).values  # [N]
    rows = torch.arange(done.shape[0])
    env_reward = rollout["next", "env_reward"].squeeze(-1)
    return {
        "steps": end + 1,
        "start_distance": rollout["goal_distance"].squeeze(-1)[:, 0],
        "success": rollout["next", "success"].squeeze(-1)[rows, end],
        "goal_distance": rollout["next", "goal_distance"].squeeze(-1)[rows, end],
        "episode_reward": rollout["next", "episode_reward"].squeeze(-1)[rows, end],
        "env_reward_sum": torch.where(steps <= end[:, None], env_reward, 0.0).sum(-1),
    }


@torch.no_grad()
def evaluate_policy(cfg: DictConfig, actor, *, episodes: int, seed: int, gif_path: Path | None = None) -> dict[str, Any]:
    """Success of the mean action on ``episodes`` held-out test tasks at the end of each one's first
    episode, beside a uniform random policy's success, final distance and steps to its first done
    on the same ones, and the expert's success (``None`` for a robot without one: the ant); with
    ``gif_path``, the first ``eval.gif_episodes`` of those rollouts run again with their
    pixels kept and are saved there as a GIF (``"gif"`` in the results)."""
    layouts = sample_task_layouts(cfg.env.task, split="test", num=episodes, seed=seed)
    env = make_rl_env(cfg, num_envs=episodes, split="test", seed=seed, layouts=layouts)
    with set_exploration_type(ExplorationType.DETERMINISTIC):
        rollout = env.rollout(cfg.eval.max_episode_steps, actor, break_when_any_done=False)
    env.close()
    gif = {}
    shown = min(int(cfg.eval.gif_episodes), episodes)
    if gif_path is not None and shown:
        gif_env = make_rl_env(cfg, num_envs=shown, split="test", seed=seed, layouts=layouts[:shown], keep_pixels=True)
        with set_exploration_type(ExplorationType.DETERMINISTIC):
            gif_rollout = gif_env.rollout(cfg.eval.max_episode_steps, actor, break_when_any_done=False)
        gif_env.close()
        gif["gif"] = str(save_rollout_gif(gif_rollout, gif_path, shown))
    end = first_episode_end(rollout)
    # uniform random actions on the same tasks: the floor every reward's policy is judged against
    env = make_rl_env(cfg, num_envs=episodes, split="test", seed=seed, layouts=layouts)
    torch.manual_seed(seed)
    random_end = first_episode_end(env.rollout(cfg.eval.max_episode_steps, break_when_any_done=False))
    env.close()
    baseline = {"random_success_rate": float(random_end["success"].float().mean()),
                "random_final_distance": float(random_end["goal_distance"].mean()),
                "random_episode_steps": float(random_end["steps"].float().mean()),
                "expert_success_rate": None}  # a robot without an expert: the ant, the pusher
    if cfg.env.task in TASK_NAMES:
        # the policy's horizon, not the task's default (the 5-link transfer's 250 steps, not 100)
        expert = expert_rollout(cfg.env.task, layouts, seed=seed, max_steps=int(cfg.eval.max_episode_steps))
        baseline["expert_success_rate"] = float(expert["success"].float().mean())
    return {
        "success_rate": float(end["success"].float().mean()),
        "start_distance": float(end["start_distance"].mean()),
        "final_distance": float(end["goal_distance"].mean()),
        "episode_steps": float(end["steps"].float().mean()),  # to the first done: a fall, or the horizon
        "episode_reward": float(end["episode_reward"].mean()),
        "episode_env_reward": float(end["env_reward_sum"].mean()),
        **baseline,
        "episodes": episodes,
        "split": "test",
        **gif,
    }
